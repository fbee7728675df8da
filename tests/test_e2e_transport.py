"""Transport end to end on a tiny profile: every stage from demos -> policy -> rollouts (ID and
the shouldercamera0 bump) -> evaluate, in DAG order in this process (tests/test_e2e.py runs
the same stages through `dvc repro` on lift), for two arms (14-d actions, 18-d proprio, four cameras),
1 demo and 3 rollouts per condition (a calibration pool needs 2 and must leave a test rollout).
Numbers mean nothing at this size; the test checks that
every stage runs and writes what the next one reads."""

import pytest

from pipeline.core.profiles import profile_params
from pipeline.stores.episodes import EpisodeStore
from tests.sim.test_experts import demo_noise
from tests.test_e2e import run_to_evaluate

METHODS = ["logpZO", "STAC", "duration"]


def tiny_transport(smoke: dict) -> dict:
    p = dict(smoke)
    p.update(tasks=["transport"], policies=["flow"], conditions=["id", "ood"], methods=METHODS, fusions=[])
    p["sim"] = {**p["sim"], "image_size": 32}
    p["demos"] = {**p["demos"], "n": 1, "workers": 1}  # one env to open (~6 s each for two arms)
    p["policy"] = {
        **p["policy"],
        "cameras": {"transport": ["shouldercamera0", "robot0_eye_in_hand", "robot1_eye_in_hand"]},
        "crop": 32,
        "train": {**p["policy"]["train"], "epochs": 1, "max_steps": 4},
    }
    p["rollouts"] = {
        **p["rollouts"],
        "n": {"id": 3, "ood": 3},
        "workers": 1,
        "max_steps": {"transport": 64},
        "frames_for": 1,
        "checkpoint_every": 2,
        "perturbations": {"ood": {"name": "camera_bump", "trigger_step": 16}},
        "monitor_n": {"id": 1, "ood": 1},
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
def test_transport_tiny_repro(project):
    p = tiny_transport(profile_params("smoke", project))
    demos, meta = run_to_evaluate(project, p, "transport", METHODS)
    assert demos.n_episodes == 1 and demos.episodes["success"].all()
    # the expert's seed-0 hand-over at the default demo noise, first try (tests/sim/test_experts.py
    # simulates only the other hammer orientation, seed 2, for that reason)
    assert demos.episodes["seed"].to_list() == [0] and demos.attrs["failed_attempts"] == 0
    assert demos.attrs["noise"] == demo_noise("transport")
    assert demos.read("action").shape[1] == 14 and demos.read("proprio").shape[1] == 18
    assert {"shouldercamera0_image", "shouldercamera1_image", "robot1_eye_in_hand_image"} <= set(demos.keys)
    assert meta["action_dim"] == 14 and meta["proprio_dim"] == 18
    assert meta["cameras"] == ["shouldercamera0", "robot0_eye_in_hand", "robot1_eye_in_hand"]
    for cond in ("id", "ood"):
        store = EpisodeStore(project / f"data/rollouts/s0/transport-flow-{cond}.zarr")
        assert store.n_episodes == p["rollouts"]["n"][cond] and store.read("action").shape[-1] == 14
        assert (store.episodes["length"] == 64).all()
        frames = EpisodeStore(store.path / "frames")
        assert "shouldercamera0" in frames.keys  # the figure camera
    ood = EpisodeStore(project / "data/rollouts/s0/transport-flow-ood.zarr")
    assert ood.attrs["perturbation"]["name"] == "camera_bump"
    for m in METHODS:
        assert (project / f"reports/eval/s0/transport-flow-{m}.parquet").exists()
