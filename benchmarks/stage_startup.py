"""What a stage pays before it computes anything: the wall time of importing each stage's
module, and of the heavy libraries alone, in fresh processes under the CPU pins, in one run.

    python benchmarks/stage_startup.py [--repeats 3]

A training seed runs ~45 stages, most of them short (evaluate, score: ~10 s each on 2 cores),
so their start-up is a real share of a seed's cost. Best of `--repeats` per line.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pipeline.core import portable  # noqa: E402
from pipeline.dag import STAGES  # noqa: E402

LIBRARIES = ("numpy", "polars", "scipy", "sklearn.metrics", "torch", "zarr", "mujoco", "robosuite")


def _wall(module: str, repeats: int) -> float:
    env = {**os.environ, **portable.PINS, "PYTHONHASHSEED": "0", "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", f"import {module}"], cwd=ROOT, env=env, check=True)
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    base = _wall("sys", args.repeats)
    print(f"bare interpreter: {base:.2f} s (subtracted below)")
    print(f"{'import':34s} {'seconds':>8s}")
    for lib in LIBRARIES:
        print(f"{lib:34s} {_wall(lib, args.repeats) - base:8.2f}")
    for module in sorted({s.module for s in STAGES if s.dvc}):
        name = f"pipeline.stages.{module}"
        print(f"{name:34s} {_wall(name, args.repeats) - base:8.2f}")


if __name__ == "__main__":
    main()
