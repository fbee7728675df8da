"""Push-T: the trained policy's success under each candidate shift, against no shift, on the same
seeds, under the stages' CPU pins (benchmarks/pinned.py).

Choose the view shift's size from this, on rollouts only (never on detection results): issue 53
asks for an OOD success of roughly 0.5-0.9x the ID success. Every setting runs the same N
episodes (the rollouts stage's first ID reset seeds, so the differences are paired), with the
policy of `dvc repro` on the Push-T profile (`python -m pipeline profile pusht`), or the weights
in `--policy-dir` (e.g. a variant benchmarks/policy_levers.py kept with `--weights`).
Prints each setting's success with a Wilson 95 % interval and, against no shift, the ratio with
a paired bootstrap 95 % interval over episodes and McNemar's exact test on the discordant pairs.
The rollouts draw `--samples` chunks per call and execute the first, as policy_levers.py does.

    python benchmarks/pusht_shifts.py [--episodes 100] [--only "bump x0.5" "bump x1"]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np
import pinned  # benchmarks/pinned.py
from scipy.stats import binomtest
from stats import wilson  # benchmarks/stats.py

from pipeline.core.params import load_params, validate
from pipeline.core.seeds import ROLLOUT_SEED_BASE
from pipeline.core.task_config import RolloutsConfig, SimConfig
from pipeline.rollout.collection import Recorded, make_spec
from pipeline.rollout.episode import run_rollouts
from pipeline.sim.tasks import spec

PUSHT_BUMP = spec("pusht").bump  # the task's camera bump: (px, px, degrees) at its trigger step
TASK_BUMP = tuple(PUSHT_BUMP.offset_for("authors"))


def bump(scale: float) -> dict:
    return {"name": "camera_bump", "offset": [scale * x for x in TASK_BUMP], "trigger_step": PUSHT_BUMP.trigger_step}


SETTINGS = {
    "none": None,
    **{f"bump x{s:g}": bump(s) for s in (0.25, 0.5, 0.625, 0.75, 1.0, 2.0)},
    "mass x0.25": {"name": "block_shift", "mass_scale": 0.25, "friction": 0.0},
    "friction 0.5": {"name": "block_shift", "mass_scale": 1.0, "friction": 0.5},
    "mass x0.25 + friction 0.5": {"name": "block_shift", "mass_scale": 0.25, "friction": 0.5},
}


def paired_ratio(a: np.ndarray, b: np.ndarray, reps: int = 4000) -> tuple[float, float]:
    """A 95 % bootstrap interval of mean(b) / mean(a), resampling episodes (pairs) together."""
    rng = np.random.default_rng(0)
    idx = rng.integers(0, len(a), (reps, len(a)))
    den = a[idx].mean(axis=1)
    ratios = b[idx].mean(axis=1)[den > 0] / den[den > 0]
    return float(np.quantile(ratios, 0.025)), float(np.quantile(ratios, 0.975))


def mcnemar(a: np.ndarray, b: np.ndarray) -> tuple[int, int, float]:
    """Episodes lost (a succeeded, b failed), gained, and the exact two-sided p of their split."""
    lost, gained = int(((a == 1) & (b == 0)).sum()), int(((a == 0) & (b == 1)).sum())
    p = binomtest(lost, lost + gained, 0.5).pvalue if lost + gained else 1.0
    return lost, gained, float(p)


def main() -> None:
    pinned.reexec()  # roll out as the stages do
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--samples", type=int, default=2, help="chunks drawn per call (the first is executed)")
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--policy-dir", type=Path, default=None, help="default: the rollouts stage's policy")
    ap.add_argument("--only", nargs="*", help=f"settings to run besides `none` (default: all of {list(SETTINGS)})")
    args = ap.parse_args()
    unknown = sorted(set(args.only or []) - set(SETTINGS))
    if unknown:
        raise SystemExit(f"unknown settings {unknown}; choose from {list(SETTINGS)}")
    p = load_params(args.params, ["sim", "rollouts", "scores"])
    sim = validate(SimConfig, p["sim"], "sim")
    cfg = validate(RolloutsConfig, p["rollouts"], "rollouts")
    base = make_spec("pusht", "flow", "id", sim, cfg, Recorded.from_scores(p["scores"]), policy_dir=args.policy_dir)
    base = dataclasses.replace(base, stac_samples=args.samples)
    seeds = [ROLLOUT_SEED_BASE["id"] + i for i in range(args.episodes)]
    print(f"{args.episodes} rollouts per setting (seeds {seeds[0]}..{seeds[-1]}), B={args.samples}, {pinned.state()}")
    results: dict[str, np.ndarray] = {}
    for name, pert in SETTINGS.items():
        if args.only and name not in args.only and name != "none":
            continue
        shifted = dataclasses.replace(base, perturbation=pert)
        t0 = time.perf_counter()
        ok = np.array([ep["success"] for ep in run_rollouts(shifted, [(s, False) for s in seeds], args.workers)], float)
        results[name] = ok
        lo, hi = wilson(int(ok.sum()), len(ok))
        line = f"{name:26s} success {ok.mean():.2f} [{lo:.2f}, {hi:.2f}]"
        if name != "none" and results["none"].sum() > 0:
            rlo, rhi = paired_ratio(results["none"], ok)
            lost, gained, pval = mcnemar(results["none"], ok)
            ratio = ok.mean() / results["none"].mean()
            line += f"  x{ratio:.2f} [{rlo:.2f}, {rhi:.2f}] of no shift; lost {lost} / gained {gained}"
            line += f", McNemar p = {pval:.3g}"
        print(f"{line}  ({time.perf_counter() - t0:.0f} s)", flush=True)


if __name__ == "__main__":
    main()
