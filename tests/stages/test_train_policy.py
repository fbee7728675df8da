import csv
import json

import numpy as np
import torch
import yaml

from pipeline.stages import train_policy
from pipeline.store import EpisodeStoreWriter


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
    "seed": 0,
    "policy": {
        "crop": 28,
        "encoder": {"channels": [8, 8], "keypoints": 4, "feature_dim": 8},
        "unet": {"down_dims": [16, 32], "kernel_size": 3, "time_emb_dim": 16},
        "train": {"epochs": 2, "batch_size": 8, "warmup_steps": 1, "threads": 1},
    },
}


def test_train_policy_outputs_and_determinism(tmp_path, monkeypatch):
    weights = []
    for run in ("a", "b"):
        d = tmp_path / run
        d.mkdir()
        fake_demos(d)
        (d / "params.yaml").write_text(yaml.safe_dump(PARAMS))
        monkeypatch.chdir(d)
        train_policy.run("lift", "flow", d / "params.yaml")
        out = d / "models/policy/lift-flow"
        assert {p.name for p in out.iterdir()} >= {"model.pt", "config.json", "normalizer.json", "train_curve.csv", "summary.json"}
        rows = list(csv.DictReader(open(d / "reports/train/lift-flow.csv")))
        assert [int(r["epoch"]) for r in rows] == [1, 2]
        assert json.loads((out / "summary.json").read_text())["demos"] == 3
        weights.append(torch.load(out / "model.pt"))
    for k in weights[0]:
        torch.testing.assert_close(weights[0][k], weights[1][k], rtol=0, atol=0)
