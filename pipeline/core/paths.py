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
import string
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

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


@dataclass(frozen=True)
class Artifact:
    """One kind of artifact: `root()/folder/name`, where `name` may hold `{task}`, `{policy}`,
    `{condition}` and `{method}`. Call it with those values, positionally in the order they
    appear in `name` or by keyword: `paths.scores("can", "flow", "logpZO")`."""

    folder: str
    name: str
    doc: str = ""

    @property
    def axes(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(f for _, f, _, _ in string.Formatter().parse(self.name) if f))

    def __call__(self, *args: str, **kwargs: str) -> Path:
        if len(args) > len(self.axes):
            raise TypeError(f"{self.name} takes {len(self.axes)} values ({', '.join(self.axes)}), got {len(args)}")
        values = {**dict(zip(self.axes, args)), **kwargs}
        missing = [a for a in self.axes if a not in values]
        if missing:
            raise TypeError(f"{self.name} needs {', '.join(missing)}")
        return root() / self.folder / self.name.format(**values)


# collect-demos
demos = Artifact("data/demos", "{task}.zarr", "scripted-expert demos")
robomimic_files = Artifact("data", "robomimic", "robomimic HDF5 files to import (demos.source: robomimic)")
# policy external: logged calls of a policy we did not train (pipeline/sources/external.py)
external_files = Artifact("data", "external", "bring-your-own rollouts, demo embeddings and policy.json per task")
# train-policy (the curve and the timing sit outside the model: DVC outs may not nest)
policy = Artifact("models/policy", "{task}-{policy}", "a trained policy")
train_curve = Artifact("reports/train", "{task}-{policy}.csv", "the loss curve, a DVC plot")
train_timing = Artifact(
    "reports/timings", "train-policy-{task}-{policy}.json", "wall-clock facts (a metrics file outside the model dir)"
)
# rollouts, and the monitor command
rollouts = Artifact("data/rollouts", "{task}-{policy}-{condition}.zarr", "closed-loop rollouts")
monitor = Artifact("data/monitor", "{task}-{policy}-{condition}.zarr", "rollouts with a detector online")
# embed-demos, train-score, score
features = Artifact("data/features", "{task}-{policy}.zarr", "demo windows through the policy encoder")
score_model = Artifact("models/scores", "{task}-{policy}-{method}", "a fitted score method")
scores = Artifact("data/scores", "{task}-{policy}-{method}.parquet", "per-call scores of every rollout")
# split
splits = Artifact("data/splits", "{task}-{policy}.parquet", "calibration roles per split seed")
# evaluate
evaluation = Artifact("reports/eval", "{task}-{policy}-{method}.parquet", "the evaluation table")
bands = Artifact("reports/bands", "{task}-{policy}-{method}.json", "calibrated bands")
decisions = Artifact(
    "reports/decisions", "{task}-{policy}-{method}.parquet", "per-test-rollout decisions at the main alpha"
)
detector = Artifact("models/detectors", "{task}-{policy}-{method}", "an exported runtime detector")
# evaluate-fusion (its tables, bands and detector use the paths above, the fusion's name as the method)
fused_scores = Artifact(
    "reports/fused", "{task}-{policy}-{fusion}.parquet", "a fusion's per-call scores per split seed"
)
# report (latency.csv is written by benchmarks/latency.py only; no stage reads it)
reports = Artifact(".", "reports", "the report folder")
metrics = Artifact("reports", "metrics.json", "headline metrics")
latency = Artifact("reports", "latency.csv", "per-step latency of the detectors on this machine")
