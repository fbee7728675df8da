"""Push-T end to end on a tiny profile: every stage from demos -> policy -> rollouts (ID, the
view bump and the block shift) -> evaluate, in DAG order in this process (tests/test_e2e.py runs
the same stages through `dvc repro` on lift), with 2-d actions and proprio and one top-down camera;
2 demos and 3 rollouts per condition (a calibration pool needs 2 and must leave a test rollout).
Numbers mean nothing at this size; the test checks that every stage runs and writes what the
next one reads."""

import pytest

from pipeline.core.profiles import profile_params
from pipeline.stores.episodes import EpisodeStore
from tests.test_e2e import run_to_evaluate

METHODS = ["logpZO", "STAC", "SPARC", "duration"]


def tiny_pusht(pusht: dict) -> dict:
    p = dict(pusht)
    p.update(conditions=["id", "ood", "object"], methods=METHODS, fusions=[])
    p["sim"] = {**p["sim"], "image_size": 32}
    p["demos"] = {**p["demos"], "n": 2}
    p["policy"] = {
        **p["policy"],
        "crop": 32,
        "encoder": {"channels": [8, 16], "blocks": 1, "keypoints": 8, "feature_dim": 16},
        "unet": {"down_dims": [16, 32], "kernel_size": 3, "time_emb_dim": 16},
        "train": {**p["policy"]["train"], "epochs": 1, "max_steps": 4},
    }
    p["rollouts"] = {
        **p["rollouts"],
        "n": {"id": 3, "ood": 3, "object": 3},
        "max_steps": {"pusht": 48},
        "frames_for": 1,
        "checkpoint_every": 2,
        "stac_samples": 4,
        "monitor_n": {"id": 1, "ood": 1},
        "perturbations": {
            "ood": {"name": "camera_bump", "trigger_step": 16},
            "object": {"name": "block_shift", "mass_scale": 0.25, "friction": 0.5},
        },
    }
    p["calibration"] = {
        **p["calibration"],
        "split_seeds": [0],
        "n_pool": 2,
        "mean_fraction": 0.5,
        "small_width_set": "undefined",
    }
    return p


@pytest.mark.slow
def test_pusht_tiny_repro(project):
    p = tiny_pusht(profile_params("pusht", project))
    demos, meta = run_to_evaluate(project, p, "pusht", METHODS)
    assert demos.n_episodes == 2 and demos.episodes["success"].all()
    assert demos.read("action").shape[1] == 2 and demos.read("proprio").shape[1] == 2
    assert set(demos.keys) >= {"top_image", "action", "proprio", "state"}
    assert meta["action_dim"] == 2 and meta["proprio_dim"] == 2 and meta["cameras"] == ["top"]
    for cond in ("id", "ood", "object"):
        store = EpisodeStore(project / f"data/rollouts/s0/pusht-flow-{cond}.zarr")
        assert store.n_episodes == 3 and store.read("action").shape[-1] == 2
        assert (store.episodes["length"] == 48).all()
        assert "top" in EpisodeStore(store.path / "frames").keys  # the figure camera
    assert EpisodeStore(project / "data/rollouts/s0/pusht-flow-ood.zarr").attrs["perturbation"]["name"] == "camera_bump"
    assert (
        EpisodeStore(project / "data/rollouts/s0/pusht-flow-object.zarr").attrs["perturbation"]["name"] == "block_shift"
    )
    for m in METHODS:
        assert (project / f"reports/eval/s0/pusht-flow-{m}.parquet").exists()
