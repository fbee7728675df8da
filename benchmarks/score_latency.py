"""Per-call scoring latency of every trained score model at batch 1 and batch 256, on the
real rollout features of one task/policy, measured side by side in one run.

    python benchmarks/score_latency.py [--task can] [--policy flow]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import polars as pl
import torch

from pipeline.scores import METHOD_NAMES
from pipeline.scores.base import ScoreMethod
from pipeline.stages.rollouts import rollouts_path
from pipeline.stages.train_score import score_model_dir
from pipeline.stages.report import LATENCY
from pipeline.store import EpisodeStore


def timed(fn, repeats: int) -> float:
    fn()
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return float(np.median(ts))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--task", default="can")
    ap.add_argument("--policy", default="flow")
    ap.add_argument("--repeats", type=int, default=20)
    args = ap.parse_args()
    torch.set_num_threads(1)
    s = EpisodeStore(rollouts_path(args.task, args.policy, "id"))
    obs, act = np.asarray(s.array("obs")[:256]), np.asarray(s.array("action")[:256])
    stac, ep = np.asarray(s.array("stac")[:256]), s.episode_index()[:256]
    print(f"{'method':11s} {'batch 1 (ms)':>13s} {'batch 256 (ms)':>15s}")
    rows = []
    for m in METHOD_NAMES:
        model = ScoreMethod.load(score_model_dir(args.task, args.policy, m))
        one = timed(lambda: model.score(obs[:1], act[:1], stac=stac[:1], episode_index=ep[:1]), args.repeats)
        many = timed(lambda: model.score(obs, act, stac=stac, episode_index=ep), max(3, args.repeats // 4))
        print(f"{m:11s} {1000 * one:13.2f} {1000 * many:15.2f}")
        rows.append({"method": m, "batch1_ms": round(1000 * one, 3), "batch256_ms": round(1000 * many, 3)})
    pl.DataFrame(rows).write_csv(LATENCY)  # the report's latency table reads this
    print(f"-> {LATENCY}")


if __name__ == "__main__":
    main()
