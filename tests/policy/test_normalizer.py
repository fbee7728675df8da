import numpy as np
import torch

from pipeline.policy.normalizer import MinMaxNormalizer


def test_round_trip_and_range():
    x = np.random.default_rng(0).normal(size=(200, 5)) * [1, 10, 0.1, 3, 0]
    n = MinMaxNormalizer.fit(x)
    y = n.normalize(x)
    assert np.allclose(y[:, :4].min(0), -1, atol=1e-5) and np.allclose(y[:, :4].max(0), 1, atol=1e-5)
    assert np.allclose(y[:, 4], 0)  # a constant dim maps to 0 instead of dividing by 0
    np.testing.assert_allclose(n.unnormalize(y), x, atol=1e-4)
    t = torch.as_tensor(x, dtype=torch.float32)
    np.testing.assert_allclose(n.unnormalize(n.normalize(t)).numpy(), x, atol=1e-4)
    m = MinMaxNormalizer.from_dict(n.to_dict())
    np.testing.assert_array_equal(m.normalize(x), y)
