import csv
import json

import numpy as np
import yaml

from pipeline.core import paths
from pipeline.stages import train_policy
from pipeline.stores.episodes import EpisodeStoreWriter
from tests.policy.test_model import TINY


def fake_demos(root, n_eps=3, size=32):
    rng = np.random.default_rng(0)
    w = EpisodeStoreWriter(root / "data/demos/lift.zarr")
    for i in range(n_eps):
        t = 12 + i
        w.add(
            {
                "agentview_image": rng.integers(0, 255, (t, size, size, 3), dtype=np.uint8),
                "robot0_eye_in_hand_image": rng.integers(0, 255, (t, size, size, 3), dtype=np.uint8),
                "proprio": rng.normal(size=(t, 9)).astype(np.float32),
                "action": rng.uniform(-1, 1, (t, 7)).astype(np.float32),
                "state": rng.normal(size=(t, 5)),
            },
            {"episode_id": i, "seed": i, "length": t, "success": True},
        )
    w.close()


PARAMS = {
    "seeds": [0],
    "compute": {"threads": 1, "device": "cpu"},
    "policy": {**TINY, "train": {**TINY["train"], "epochs": 2, "warmup_steps": 1}},
}


def test_train_policy_outputs_and_determinism(tmp_path):
    """Two trainings with the same seed write byte-identical model dirs (so a retrain leaves
    every downstream DVC stage cached); the wall time goes to a separate metrics file."""
    contents = []
    for run in ("a", "b"):
        d = tmp_path / run
        d.mkdir()
        fake_demos(d)
        (d / "params.yaml").write_text(yaml.safe_dump(PARAMS))
        with paths.use_root(d):
            train_policy.run("lift", "flow", d / "params.yaml")
        out = d / "models/policy/s0/lift-flow"
        assert {p.name for p in out.iterdir()} >= {
            "model.pt",
            "config.json",
            "normalizer.json",
            "train_curve.csv",
            "summary.json",
        }
        rows = list(csv.DictReader(open(d / "reports/train/s0/lift-flow.csv")))
        assert [int(r["epoch"]) for r in rows] == [1, 2]
        summary = json.loads((out / "summary.json").read_text())
        assert summary["demos"] == 3 and "train_seconds" not in summary
        timing = json.loads((d / "reports/timings/s0/train-policy-lift-flow.json").read_text())
        assert timing["train_seconds"] >= 0 and timing["threads"] == 1 and timing["device"] == "cpu"
        contents.append({f.relative_to(out): f.read_bytes() for f in sorted(out.rglob("*")) if f.is_file()})
    assert contents[0].keys() == contents[1].keys()
    for name in contents[0]:
        assert contents[0][name] == contents[1][name], f"{name} differs between two same-seed trainings"


def test_per_policy_training_overrides(tmp_path):
    """policy.diffusion.train overrides policy.train for the diffusion policy only: the two heads
    can train on different budgets from one params file."""
    fake_demos(tmp_path)
    pol = {**PARAMS["policy"], "diffusion": {**PARAMS["policy"]["diffusion"], "train": {"epochs": 1, "lr": 5e-4}}}
    (tmp_path / "params.yaml").write_text(yaml.safe_dump({**PARAMS, "policy": pol}))
    with paths.use_root(tmp_path):
        train_policy.run("lift", "diffusion", tmp_path / "params.yaml")
        train_policy.run("lift", "flow", tmp_path / "params.yaml")
    epochs = {
        k: [int(r["epoch"]) for r in csv.DictReader(open(tmp_path / f"reports/train/s0/lift-{k}.csv"))]
        for k in ("flow", "diffusion")
    }
    assert epochs == {"flow": [1, 2], "diffusion": [1]}
