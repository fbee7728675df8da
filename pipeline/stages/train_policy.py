"""train-policy: fit a flow-matching or diffusion policy on the demos of one task."""

from __future__ import annotations

import csv
import json
from pathlib import Path

from pipeline.config import PolicyConfig
from pipeline.io import atomic_path
from pipeline.params import check_choice, load_params, validate
from pipeline.policy.model import KINDS
from pipeline.policy.train import train_policy
from pipeline.progress import console
from pipeline.sim import TASKS
from pipeline.stages.collect_demos import demos_path
from pipeline.store import EpisodeStore

PARAMS = ["seed", "policy"]


def policy_dir(task: str, policy: str) -> Path:
    return Path("models/policy") / f"{task}-{policy}"


def curve_path(task: str, policy: str) -> Path:
    """The training curve registered as a DVC plot (outside the model dir: DVC outs may not nest)."""
    return Path("reports/train") / f"{task}-{policy}.csv"


def _write_curve(path: Path, curve: list[dict]) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=["epoch", "step", "loss", "lr"])
        w.writeheader()
        w.writerows(curve)


def run(task: str, policy: str, params: Path = Path("params.yaml")) -> None:
    p = load_params(params, PARAMS)
    check_choice("task", task, TASKS)
    check_choice("policy", policy, KINDS)
    cfg = validate(PolicyConfig, p["policy"], "policy")
    store = EpisodeStore(demos_path(task))
    result = train_policy(store, policy, cfg, seed=int(p["seed"]), label=f"{task}-{policy}")
    out = policy_dir(task, policy)
    with atomic_path(out) as tmp:
        result.policy.save(tmp)
        _write_curve(tmp / "train_curve.csv", result.curve)
        summary = {
            "train_seconds": round(result.seconds, 1),
            "steps": result.curve[-1]["step"] if result.curve else 0,
            "final_loss": result.curve[-1]["loss"] if result.curve else None,
            "demos": store.n_episodes,
            "parameters": sum(x.numel() for x in result.policy.parameters()),
        }
        (tmp / "summary.json").write_text(json.dumps(summary, indent=2))
    with atomic_path(curve_path(task, policy)) as tmp:
        _write_curve(tmp, result.curve)
    console.print(f"[green]{task}-{policy}: {summary} -> {out}")
