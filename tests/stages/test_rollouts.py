"""Rollouts on lift with a tiny untrained policy: store contract, bump, resume, determinism."""

import shutil

import numpy as np
import pytest
import yaml

from pipeline.core import paths
from pipeline.core.errors import PipelineError
from pipeline.rollout import collection
from pipeline.stages import rollouts
from pipeline.stores.episodes import EpisodeStore
from tests.policy.test_model import tiny_policy

PARAMS = {
    "compute": {"device": "cpu"},
    "ray": {"address": "", "num_gpus_per_worker": 0},
    "scores": {"STAC": {"units": "env"}, "ACE": {"cell_fraction": 0.03}},
    "sim": {"image_size": 32, "max_steps": {"lift": 40}},
    "rollouts": {
        "n": {"id": 3, "ood": 2},
        "workers": 1,
        "backend": "processes",
        "stop_on_success": True,
        "stac_samples": 4,
        "frames_for": 2,
        "checkpoint_every": 1,
        "max_steps": {},
        "success_coverage": 0.95,
        "perturbations": {"ood": {"name": "camera_bump", "offset": [0.0, 0.0, 0.1], "trigger_step": 16}},
    },
}


@pytest.fixture
def workdir(tmp_path):
    tiny_policy("flow").eval().save(tmp_path / "models/policy/s0/lift-flow")
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(PARAMS))
    with paths.use_root(tmp_path):
        yield tmp_path


def arrays(store):
    return {k: store.array(k)[:] for k in store.keys}


def check_ace_from_kept_samples(store: EpisodeStore, root) -> None:
    """The first `frames_for` rollouts keep each call's B chunks (env units): ACE recomputed
    from them here, by FIPER's recipe written out independently of pipeline/chunks/entropy.py,
    equals the recorded per-call values."""
    import json

    frames = EpisodeStore(store.path / "frames")
    paths = json.loads((root / "models/policy/s0/lift-flow/normalizer.json").read_text())["action_paths"]
    cells = 0.03 * np.where(np.asarray(paths["range"]) > 0, paths["range"], max(paths["range"]))
    for i in range(frames.n_episodes):
        samples = frames.episode(i, "samples")  # [K, B, H, Da]
        assert samples.shape[1:] == (PARAMS["rollouts"]["stac_samples"], 16, 7)
        mine = []
        for batch in samples.astype(np.float64):
            path = np.cumsum(batch[:, :, :3], axis=1)  # lift: x, y, z deltas
            lo, hi = path.min(axis=(0, 1)), path.max(axis=(0, 1))
            cell = np.floor((path - (lo - 0.01 * (hi - lo))) / cells).astype(int)
            bits = []
            for h in range(path.shape[1]):
                _, n = np.unique(cell[:, h], axis=0, return_counts=True)
                bits.append(-(n / n.sum() * np.log2(n / n.sum())).sum())
            mine.append(np.float32(np.mean(bits)))
        np.testing.assert_array_equal(np.array(mine, np.float32), store.episode(i, "ace"))


@pytest.mark.slow
def test_rollout_store_bump_and_resume(workdir, monkeypatch):
    rollouts.run("lift", "flow", "ood", workdir / "params.yaml")
    s = EpisodeStore(workdir / "data/rollouts/s0/lift-flow-ood.zarr")
    assert s.n_episodes == 2 and s.keys == ["ace", "action", "obs", "stac", "t_env"]
    ep = s.episodes
    assert ep["bump_step"].to_list() == [16, 16] and ep["condition"].to_list() == ["ood", "ood"]
    for i in range(2):
        t = s.episode(i, "t_env")
        np.testing.assert_array_equal(t, np.arange(len(t)) * 8)  # one call every H' = 8 steps
        assert s.episode(i, "action").shape == (len(t), 16, 7) and s.episode(i, "stac")[0] == 0.0
    assert list(s.lengths()) == [5, 5] and ep["length"].to_list() == [40, 40]
    frames = EpisodeStore(s.path / "frames").episode(0, "agentview")
    assert np.abs(frames[2].astype(int) - frames[1]).mean() > 3 * np.abs(frames[1].astype(int) - frames[0]).mean()
    check_ace_from_kept_samples(s, workdir)
    reference = arrays(s)
    # a run killed before the merge leaves its chunks; a restart redoes only missing ones
    shutil.rmtree(s.path)

    def killed(*a, **k):
        raise KeyboardInterrupt

    merge = collection._merge
    monkeypatch.setattr(collection, "_merge", killed)
    with pytest.raises(KeyboardInterrupt):
        rollouts.run("lift", "flow", "ood", workdir / "params.yaml")
    partial = workdir / "data/rollouts/s0/.lift-flow-ood.zarr.partial"
    chunks = sorted(partial.glob("chunk-*.zarr"))
    assert len(chunks) == 2
    shutil.rmtree(chunks[1])
    monkeypatch.setattr(collection, "_merge", merge)
    calls = []
    orig = collection.run_rollouts
    monkeypatch.setattr(
        collection,
        "run_rollouts",
        lambda spec, jobs, w, init, backend: calls.append(jobs) or orig(spec, jobs, w, init, backend),
    )
    rollouts.run("lift", "flow", "ood", workdir / "params.yaml")
    assert [s for s, _ in calls[0]] == [200001]  # only the missing episode ran again
    again = arrays(EpisodeStore(workdir / "data/rollouts/s0/lift-flow-ood.zarr"))
    for k in reference:
        np.testing.assert_array_equal(again[k], reference[k])
    assert not partial.exists()


def test_unknown_condition_is_clear(workdir):
    with pytest.raises(PipelineError, match="no entry in rollouts.perturbations"):
        rollouts.run("lift", "flow", "snow", workdir / "params.yaml")
