"""kNN (pipeline/scores/kNN.py): hand-computed distances, each feature mode, a row's score
independent of its batch, the online step equal to the offline score, and bad params."""

import numpy as np
import pytest

from pipeline.core.errors import PipelineError
from pipeline.scores import make_method

H, DA = 4, 2


def chunks(n):
    return np.zeros((n, H, DA), np.float32)


BANK = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 4.0]], np.float32)


@pytest.mark.parametrize("k, want", [(1, [0.0, 1.0, 3.0]), (2, [3.0, np.sqrt(10.0), 4.0])])
def test_raw_distances_by_hand(k, want):
    m = make_method("kNN", k=k, features="raw").fit(BANK, chunks(3))
    q = np.array([[0.0, 0.0], [3.0, 1.0], [3.0, 4.0]], np.float32)
    np.testing.assert_allclose(m.score(q, chunks(3)), want, rtol=1e-6)


def test_l2_features_compare_directions_only():
    """Unit-length rows: a point twice as far along a demo's direction is at distance 0; a
    right angle to every demo direction is at distance sqrt(2)."""
    bank = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], np.float32)
    m = make_method("kNN", k=1, features="l2").fit(bank, chunks(2))
    s = m.score(np.array([[2.0, 0.0, 0.0], [0.0, 0.0, 5.0]], np.float32), chunks(2))
    np.testing.assert_allclose(s, [0.0, np.sqrt(2.0)], atol=1e-6)


def test_standardized_features_use_the_demos_scale():
    """z-scored with the demos' statistics: a unit step along a dimension of std 10 counts 0.1."""
    rng = np.random.default_rng(0)
    bank = np.c_[rng.normal(0, 10, 500), rng.normal(0, 1, 500)].astype(np.float32)
    m = make_method("kNN", k=1, features="standardized").fit(bank, chunks(500))
    far_wide = m.score(np.array([[60.0, 0.0]], np.float32), chunks(1))[0]
    far_narrow = m.score(np.array([[0.0, 6.0]], np.float32), chunks(1))[0]
    assert far_wide == pytest.approx(far_narrow, rel=0.35)  # both ~6 demo std away from the cloud's edge


def test_batch_independent_round_trip_and_online(tmp_path):
    from pipeline.scores import get_method

    rng = np.random.default_rng(1)
    bank, q = rng.normal(size=(200, 8)).astype(np.float32), rng.normal(size=(30, 8)).astype(np.float32)
    m = make_method("kNN", k=3, features="l2").fit(bank, chunks(200))
    full = m.score(q, chunks(30))
    single = np.array([m.score(q[i : i + 1], chunks(1))[0] for i in range(30)])
    np.testing.assert_array_equal(full, single)
    m.save(tmp_path / "knn")
    again = get_method("kNN").load(tmp_path / "knn")
    np.testing.assert_array_equal(again.score(q, chunks(30)), full)
    online = [again.stream_step(None, q[i], chunks(1)[0], None, 2)[0] for i in range(30)]
    np.testing.assert_array_equal(np.asarray(online), full)


def test_k_past_the_demos_and_bad_values_are_refused():
    with pytest.raises(PipelineError, match="scores.kNN.k is 5 but the demos give only 3 embeddings"):
        make_method("kNN", k=5, features="raw").fit(BANK, chunks(3))
    with pytest.raises(PipelineError, match=r"scores\.kNN\.k"):
        make_method("kNN", k=0, features="raw")
    with pytest.raises(PipelineError, match=r"scores\.kNN\.features"):
        make_method("kNN", k=1, features="cosine")
