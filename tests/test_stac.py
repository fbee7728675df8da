import numpy as np
import pytest

from pipeline.scores.STAC import STAC, cumulative_by_episode
from pipeline.mmd import rbf_mmd2, stac_divergence


def test_mmd_hand_computed():
    # pooled {0, 1}: off-diagonal squared distances {1, 1} -> sigma^2 = 1
    assert rbf_mmd2(np.array([[0.0]]), np.array([[1.0]])) == pytest.approx(2 - 2 / np.e)
    # pooled {0, 0, 3}: off-diag sq dists {0, 0, 9, 9, 9, 9} -> median 9; Kxy = e^-1
    x, y = np.array([[0.0], [0.0]]), np.array([[3.0]])
    assert rbf_mmd2(x, y) == pytest.approx(1 + 1 - 2 * np.exp(-1))
    z = np.random.default_rng(0).normal(size=(10, 4))
    assert rbf_mmd2(z, z) == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(ValueError, match="dims differ"):
        rbf_mmd2(np.zeros((2, 3)), np.zeros((2, 4)))


def test_divergence_uses_overlapping_steps():
    rng = np.random.default_rng(0)
    prev = rng.normal(size=(8, 16, 7))
    new = np.concatenate([prev[:, 8:], rng.normal(size=(8, 8, 7))], axis=1)  # consistent continuation
    assert stac_divergence(prev, new, 8) == pytest.approx(0.0, abs=1e-12)
    assert stac_divergence(None, new, 8) == 0.0
    assert stac_divergence(prev, rng.normal(size=(8, 16, 7)) + 3, 8) > 0.1


def test_cumulative_by_episode():
    v = np.array([1.0, 2, 3, 10, 20, 5])
    ep = np.array([0, 0, 0, 1, 1, 2])
    np.testing.assert_allclose(cumulative_by_episode(v, ep), [1, 3, 6, 10, 30, 5])
    s = STAC().fit(np.zeros((3, 2)), np.zeros((3, 4, 1)))
    np.testing.assert_allclose(s.score(np.zeros((6, 2)), np.zeros((6, 4, 1)), stac=v, episode_index=ep), [1, 3, 6, 10, 30, 5])
