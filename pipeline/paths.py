"""The catalogue of artifacts: every path the pipeline reads or writes, as a function of
(task, policy, condition, method), under one root.

Stages, the monitor command and the benchmarks take their paths from here and from nowhere
else, so no module needs to know another stage's file layout. The root is the working
directory unless `FAIL_DETECT_ROOT` is set or a caller enters `use_root(path)` (tests do).
dvc.yaml spells the same paths with `${item.*}`; tests/test_dvc_yaml.py checks that they agree.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import Iterator

ROOT_ENV = "FAIL_DETECT_ROOT"
_root: Path | None = None


def root() -> Path:
    if _root is not None:
        return _root
    return Path(os.environ.get(ROOT_ENV, "."))


@contextlib.contextmanager
def use_root(path: Path | str) -> Iterator[Path]:
    """Resolve every artifact under `path` inside the block."""
    global _root
    old, _root = _root, Path(path)
    try:
        yield _root
    finally:
        _root = old


def demos(task: str) -> Path:
    return root() / "data/demos" / f"{task}.zarr"


def policy(task: str, policy: str) -> Path:
    return root() / "models/policy" / f"{task}-{policy}"


def train_curve(task: str, policy: str) -> Path:
    """The training curve, outside the model dir (DVC outputs may not nest)."""
    return root() / "reports/train" / f"{task}-{policy}.csv"


def train_timing(task: str, policy: str) -> Path:
    """Wall-clock facts of a training run: a `cache: false` metrics file, never inside the model."""
    return root() / "reports/timings" / f"train-policy-{task}-{policy}.json"


def rollouts(task: str, policy: str, condition: str) -> Path:
    return root() / "data/rollouts" / f"{task}-{policy}-{condition}.zarr"


def monitor(task: str, policy: str, condition: str) -> Path:
    return root() / "data/monitor" / f"{task}-{policy}-{condition}.zarr"


def features(task: str, policy: str) -> Path:
    return root() / "data/features" / f"{task}-{policy}.zarr"


def score_model(task: str, policy: str, method: str) -> Path:
    return root() / "models/scores" / f"{task}-{policy}-{method}"


def scores(task: str, policy: str, method: str) -> Path:
    return root() / "data/scores" / f"{task}-{policy}-{method}.parquet"


def splits(task: str, policy: str) -> Path:
    return root() / "data/splits" / f"{task}-{policy}.parquet"


def evaluation(task: str, policy: str, method: str) -> Path:
    return root() / "reports/eval" / f"{task}-{policy}-{method}.parquet"


def bands(task: str, policy: str, method: str) -> Path:
    return root() / "reports/bands" / f"{task}-{policy}-{method}.json"


def detector(task: str, policy: str, method: str) -> Path:
    return root() / "models/detectors" / f"{task}-{policy}-{method}"


def reports() -> Path:
    return root() / "reports"


def metrics() -> Path:
    return reports() / "metrics.json"


def latency() -> Path:
    """Written by benchmarks/latency.py only; no stage reads it."""
    return reports() / "latency.csv"
