"""ACE (pipeline/chunks/entropy.py, pipeline/scores/ACE.py) against hand-computed values."""

import numpy as np
import pytest

from pipeline.chunks.entropy import chunk_entropy
from pipeline.core.errors import PipelineError
from pipeline.scores import get_method


def test_identical_chunks_give_the_minimum_zero():
    chunk = np.random.default_rng(0).normal(size=(1, 16, 7))
    assert chunk_entropy(np.repeat(chunk, 8, axis=0), 0.1) == 0.0


def test_two_chunks_hand_computed():
    # B = 2, H = 1, Da = 2; a = (0, 0), b = (0.2, 0): mean squared difference 0.02;
    # kernel exp(-0.02 / (2 * 0.1^2)) = e^-1; density of each = (1 + e^-1) / 2
    x = np.array([[[0.0, 0.0]], [[0.2, 0.0]]])
    assert chunk_entropy(x, 0.1) == pytest.approx(-np.log((1 + np.exp(-1)) / 2), rel=1e-12)


def test_spread_chunks_give_more_and_far_apart_ones_reach_log_b():
    rng = np.random.default_rng(1)
    base = rng.normal(size=(1, 16, 7)) * 0.3
    tight = base + 0.01 * rng.normal(size=(8, 16, 7))
    loose = base + 0.1 * rng.normal(size=(8, 16, 7))
    far = np.arange(8, dtype=float)[:, None, None] * np.ones((8, 16, 7))  # every pair 1 apart per dim
    e = [chunk_entropy(x, 0.1) for x in (tight, loose, far)]
    assert 0 < e[0] < e[1] < e[2]
    assert e[2] == pytest.approx(np.log(8), abs=1e-9)
    # two modes of 4 identical chunks each: log 2
    two = np.concatenate([np.zeros((4, 16, 7)), np.ones((4, 16, 7))])
    assert chunk_entropy(two, 0.1) == pytest.approx(np.log(2), abs=1e-9)


def test_bad_inputs_are_errors():
    with pytest.raises(ValueError, match="B >= 2"):
        chunk_entropy(np.zeros((1, 16, 7)), 0.1)
    with pytest.raises(ValueError, match="bandwidth"):
        chunk_entropy(np.zeros((2, 16, 7)), 0.0)


def fitted(low=-2.0, high=2.0):
    return get_method("ACE")(seed=0, bandwidth=0.1).fit(
        np.zeros((4, 3)), np.zeros((4, 16, 7)), action_norm={"low": [low] * 7, "high": [high] * 7}
    )


def test_the_method_reads_the_recorded_values_and_streams_the_same_from_env_chunks():
    """Offline: the rollouts' per-call values as they are. Online: env-unit chunks through the
    kept normalizer give exactly what the rollouts record (float32 as stored)."""
    from pipeline.policy.normalizer import MinMaxNormalizer

    model = fitted()
    norm = MinMaxNormalizer(np.full(7, -2.0, np.float32), np.full(7, 2.0, np.float32))
    rng = np.random.default_rng(2)
    batches = [rng.normal(size=(8, 16, 7)).astype(np.float32) * s for s in (0.05, 0.2, 1.0)]
    recorded = np.array([np.float32(chunk_entropy(norm.normalize(b), 0.1)) for b in batches], np.float32)
    np.testing.assert_array_equal(model.score(np.zeros((3, 3)), np.zeros((3, 16, 7)), ace=recorded), recorded)
    state = model.stream_start()
    online = []
    for b in batches:
        v, state = model.stream_step(state, np.zeros(3), np.zeros((16, 7)), b, 8)
        online.append(v)
    np.testing.assert_array_equal(np.array(online, np.float32), recorded)
    assert online[0] < online[1] < online[2]


def test_the_method_explains_what_is_missing():
    model = fitted()
    with pytest.raises(PipelineError, match="re-run rollouts"):
        model.score(np.zeros((2, 3)), np.zeros((2, 16, 7)))
    with pytest.raises(PipelineError, match="samples"):
        model.stream_step(None, np.zeros(3), np.zeros((16, 7)), None, 8)
    with pytest.raises(PipelineError, match="action normalizer"):
        get_method("ACE")(seed=0, bandwidth=0.1).fit(np.zeros((4, 3)), np.zeros((4, 16, 7)))
    with pytest.raises(PipelineError, match="scores.ACE.bandwidth"):
        get_method("ACE")(seed=0, bandwidth=-1)
