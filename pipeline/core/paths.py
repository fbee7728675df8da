"""The catalogue of artifacts: every path the pipeline reads or writes, as a function of
(task, policy, condition, method) and the training seed, under one root.

Stages, the monitor command and the benchmarks take their paths from here and from nowhere
else, so no module needs to know another stage's file layout. The root is the working
directory unless `FAIL_DETECT_ROOT` is set or a caller enters `use_root(path)` (tests do).

Everything downstream of a policy belongs to one training seed and lives in that seed's folder
(`models/policy/s1/can-flow`, `data/rollouts/s1/can-flow-id.zarr`); the demos and the report are
shared. The seed is a context like the root: `use_seed(n)` (the CLI enters it from `--seed`),
else `FAIL_DETECT_SEED`, else 0; `artifact(..., seed=n)` names another seed's. `use_seed` also
exports it to the environment, so that worker processes spawned inside the block resolve the
same seed.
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
SEED_ENV = "FAIL_DETECT_SEED"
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


def current_seed() -> int:
    """The training seed whose artifacts are resolved now."""
    raw = os.environ.get(SEED_ENV, "0")
    if not raw.isdigit():
        raise ValueError(f"{SEED_ENV} must be a non-negative integer, got {raw!r}")
    return int(raw)


@contextlib.contextmanager
def use_seed(n: int) -> Iterator[int]:
    """Resolve every per-seed artifact under training seed `n` inside the block (and in the
    processes started inside it)."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 0:
        raise ValueError(f"a training seed must be a non-negative integer, got {n!r}")
    old = os.environ.get(SEED_ENV)
    os.environ[SEED_ENV] = str(n)
    try:
        yield n
    finally:
        if old is None:
            os.environ.pop(SEED_ENV, None)
        else:
            os.environ[SEED_ENV] = old


def seed_folder(n: int | str) -> str:
    """A training seed's folder name under each per-seed artifact's folder: s0, s1, ..."""
    return f"s{n}"


@dataclass(frozen=True)
class Artifact:
    """One kind of artifact: `root()/folder/name`, where `name` may hold `{task}`, `{policy}`,
    `{condition}` and `{method}`. Call it with those values, positionally in the order they
    appear in `name` or by keyword: `paths.scores("can", "flow", "logpZO")`."""

    folder: str
    name: str
    doc: str = ""
    per_seed: bool = False  # under folder/s<seed>/ (the current training seed's)

    @property
    def axes(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(f for _, f, _, _ in string.Formatter().parse(self.name) if f))

    def __call__(self, *args: str, seed: int | str | None = None, **kwargs: str) -> Path:
        """`seed` picks a training seed other than the current one (per-seed artifacts only;
        a string such as dvc.yaml's `${item.seed}` is written as it is)."""
        if len(args) > len(self.axes):
            raise TypeError(f"{self.name} takes {len(self.axes)} values ({', '.join(self.axes)}), got {len(args)}")
        values = {**dict(zip(self.axes, args)), **kwargs}
        missing = [a for a in self.axes if a not in values]
        if missing:
            raise TypeError(f"{self.name} needs {', '.join(missing)}")
        name = self.name.format(**values)
        if not self.per_seed:
            if seed is not None:
                raise TypeError(f"{self.folder}/{self.name} is shared by every training seed: no seed")
            return root() / self.folder / name
        return root() / self.folder / seed_folder(current_seed() if seed is None else seed) / name


# collect-demos
demos = Artifact("data/demos", "{task}.zarr", "scripted-expert demos")
robomimic_files = Artifact("data", "robomimic", "robomimic HDF5 files to import (demos.source: robomimic)")
# policy external: logged calls of a policy we did not train (pipeline/sources/external.py)
external_files = Artifact("data", "external", "bring-your-own rollouts, demo embeddings and policy.json per task")
# train-policy (the curve and the timing sit outside the model: DVC outs may not nest)
policy = Artifact("models/policy", "{task}-{policy}", "a trained policy", per_seed=True)
train_curve = Artifact("reports/train", "{task}-{policy}.csv", "the loss curve, a DVC plot", per_seed=True)
train_timing = Artifact(
    "reports/timings",
    "train-policy-{task}-{policy}.json",
    "wall-clock facts (a metrics file outside the model dir)",
    per_seed=True,
)
# rollouts, and the monitor command
rollouts = Artifact("data/rollouts", "{task}-{policy}-{condition}.zarr", "closed-loop rollouts", per_seed=True)
monitor = Artifact("data/monitor", "{task}-{policy}-{condition}.zarr", "rollouts with a detector online", per_seed=True)
# embed-demos, train-score, score
features = Artifact("data/features", "{task}-{policy}.zarr", "demo windows through the policy encoder", per_seed=True)
score_model = Artifact("models/scores", "{task}-{policy}-{method}", "a fitted score method", per_seed=True)
scores = Artifact("data/scores", "{task}-{policy}-{method}.parquet", "per-call scores of every rollout", per_seed=True)
# split
splits = Artifact("data/splits", "{task}-{policy}.parquet", "calibration roles per split seed", per_seed=True)
# evaluate
evaluation = Artifact("reports/eval", "{task}-{policy}-{method}.parquet", "the evaluation table", per_seed=True)
bands = Artifact("reports/bands", "{task}-{policy}-{method}.json", "calibrated bands", per_seed=True)
decisions = Artifact(
    "reports/decisions",
    "{task}-{policy}-{method}.parquet",
    "per-test-rollout decisions at the main alpha",
    per_seed=True,
)
detector = Artifact("models/detectors", "{task}-{policy}-{method}", "an exported runtime detector", per_seed=True)
# evaluate-fusion (its tables, bands and detector use the paths above, the fusion's name as the method)
fused_scores = Artifact(
    "reports/fused", "{task}-{policy}-{fusion}.parquet", "a fusion's per-call scores per split seed", per_seed=True
)
# across-seeds
claims = Artifact("reports", "claims.json", "results across training seeds and the paper's claims decided on them")
# report (latency.csv is written by benchmarks/latency.py only; no stage reads it)
reports = Artifact(".", "reports", "the report folder")
metrics = Artifact("reports", "metrics.json", "headline metrics")
latency = Artifact("reports", "latency.csv", "per-step latency of the detectors on this machine")
