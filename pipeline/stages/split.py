"""split: calibration roles for every rollout and split seed -> data/splits/<task>-<policy>.parquet."""

from __future__ import annotations

from pathlib import Path

import polars as pl

from pipeline.calibration.conformal import min_width_set
from pipeline.calibration.splits import make_splits, width_set_shortfalls
from pipeline.core import paths
from pipeline.core.config import CalibrationConfig
from pipeline.core.errors import PipelineError
from pipeline.core.io import atomic_path
from pipeline.core.params import check_choice, load_params, validate
from pipeline.core.progress import console
from pipeline.dag import spec
from pipeline.policy import KINDS
from pipeline.sim import TASKS
from pipeline.stores.rollout_stores import open_rollouts
from pipeline.stores.schema import ID_ONLY

SPEC = spec("split")


def run(task: str, policy: str, params: Path = Path("params.yaml")) -> None:
    check_choice("task", task, TASKS)
    check_choice("policy", policy, KINDS)
    p = load_params(params, SPEC.params_for())
    cfg = validate(CalibrationConfig, p["calibration"], "calibration")
    alpha = p["conformal"]["alpha"]
    if isinstance(alpha, bool) or not isinstance(alpha, int | float) or not 0 < alpha < 1:
        raise PipelineError(f"conformal.alpha must be in (0, 1), got {alpha!r}")
    tables = {c: open_rollouts(task, policy, c).episodes for c in p["conditions"]}
    df = make_splits(tables, cfg.n_pool, cfg.mean_fraction, cfg.ood_pool_fraction, cfg.split_seeds, cfg.pool_failures)
    check_width_sets(df, f"{task}-{policy}", alpha, cfg)
    out = paths.splits(task, policy)
    with atomic_path(out) as tmp:
        df.write_parquet(tmp)
    counts = (
        df.filter((pl.col("regime") == ID_ONLY) & (pl.col("condition") == "id")).group_by("split_seed", "role").len()
    )
    console.print(f"[green]{task}-{policy}: splits for {len(cfg.split_seeds)} seeds -> {out}")
    console.print(counts.pivot(on="role", index="split_seed", values="len").sort("split_seed"))


def check_width_sets(df: pl.DataFrame, label: str, alpha: float, cfg: CalibrationConfig) -> None:
    """Too few ID width-set successes for a finite band at the main alpha: an error naming the
    counts (calibration.small_width_set: error), or a warning and undefined metrics there."""
    needed = min_width_set(alpha)
    short = width_set_shortfalls(df, needed)
    if not short:
        return
    found = ", ".join(f"split seed {s}: {n}" for s, n in short.items())
    msg = (
        f"{label}: a band at alpha={alpha:g} needs at least {needed} width-set successes, found {found} "
        f"(of {len(cfg.split_seeds)} split seeds)"
    )
    if cfg.small_width_set == "error":
        raise PipelineError(
            f"{msg}; more ID successes in the pool: raise calibration.n_pool (now {cfg.n_pool}) or rollouts.n.id, "
            "or raise conformal.alpha (calibration.small_width_set: undefined goes on with those split seeds' "
            "decision metrics undefined)"
        )
    console.print(f"[yellow]warning: {msg}: their decision metrics are undefined (calibration.small_width_set)")
