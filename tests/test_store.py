import numpy as np
import pytest

from pipeline.errors import PipelineError
from pipeline.io import atomic_path
from pipeline.store import EpisodeStore, EpisodeStoreWriter


def test_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    eps = [
        {"img": rng.integers(0, 255, (n, 8, 8, 3), dtype=np.uint8), "x": rng.normal(size=(n, 4)).astype(np.float32)}
        for n in (5, 3, 7)
    ]
    w = EpisodeStoreWriter(tmp_path / "s.zarr", chunk_len=4, attrs={"task": "lift"})
    for i, ep in enumerate(eps):
        w.add(ep, {"episode_id": i, "seed": 10 + i})
    w.close()
    s = EpisodeStore(tmp_path / "s.zarr")
    np.testing.assert_array_equal(s.episode_ends, [5, 8, 15])
    assert s.n_episodes == 3 and s.attrs["task"] == "lift"
    for i, ep in enumerate(eps):
        for k, v in ep.items():
            np.testing.assert_array_equal(s.episode(i, k), v)
    assert s.episodes["seed"].to_list() == [10, 11, 12]
    np.testing.assert_array_equal(s.episode_index(), [0] * 5 + [1] * 3 + [2] * 7)


def test_writer_rejects_inconsistent_episodes(tmp_path):
    w = EpisodeStoreWriter(tmp_path / "s.zarr")
    with pytest.raises(ValueError, match="differ in length"):
        w.add({"a": np.zeros(3), "b": np.zeros(4)}, {})
    w.add({"a": np.zeros((3, 2))}, {})
    with pytest.raises(ValueError, match="shape"):
        w.add({"a": np.zeros((3, 5))}, {})


def test_missing_store_is_clear(tmp_path):
    with pytest.raises(PipelineError, match="not found"):
        EpisodeStore(tmp_path / "nope.zarr")


def test_atomic_path_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "out.zarr"
    with atomic_path(target) as tmp:
        tmp.mkdir()
        (tmp / "a").write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.mkdir()
            (tmp / "a").write_text("new")
            raise RuntimeError("killed")
    assert (target / "a").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.zarr"]
