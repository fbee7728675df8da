"""Point estimates of one training seed: each metric's mean and standard error over the split
seeds of an eval table (one row per split seed), at one alpha, modulation and regime."""

from __future__ import annotations

import math

import polars as pl

from pipeline.evaluation.metrics import METRICS, UNDEFINED_NOTE
from pipeline.stores.schema import ID_ONLY


def summarize_split_seeds(df: pl.DataFrame, alpha: float, modulation: str, regime: str = ID_ONLY) -> pl.DataFrame:
    """Mean and SE over split seeds per (method, condition) at one alpha/modulation/calibration regime,
    over the split seeds where each metric is defined; `n_undefined`: the split seeds whose band was
    +inf (no decisions: the note says so, pipeline/evaluation/table.py)."""
    sel = df.filter((pl.col("alpha") == alpha) & (pl.col("modulation") == modulation) & (pl.col("regime") == regime))
    aggs = []
    for m in METRICS:
        v = pl.col(m).filter(pl.col(m).is_not_nan())
        aggs += [v.mean().alias(m), (v.std(ddof=1) / v.count().sqrt()).alias(f"{m}_se")]
    return sel.group_by("method", "condition", maintain_order=True).agg(
        *aggs,
        pl.col("n_mean").mean(),
        pl.col("n_width").mean(),
        pl.col("note").str.contains(UNDEFINED_NOTE, literal=True).sum().alias("n_undefined"),
        pl.len().alias("n_split_seeds"),
    )


def finite_or_none(x):
    """A JSON-able value: None for a missing or non-finite float."""
    return None if x is None or (isinstance(x, float) and not math.isfinite(x)) else x


__all__ = ["finite_or_none", "summarize_split_seeds"]
