"""The tables passed between stages (scores, splits), their schemas, and loaders that check
them: a damaged, stale or hand-edited table is an error naming the file, never a silently
shifted threshold. Schemas live here so that writer and reader share one definition."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import polars as pl

from pipeline.core.errors import PipelineError
from pipeline.core.io import read_parquet
from pipeline.stores.schema import REGIMES, ROLES, SPLIT_SCHEMA

SCORES_SCHEMA = {"episode_id": pl.Int64, "condition": pl.Utf8, "call": pl.Int64, "t_env": pl.Int64, "score": pl.Float64}


def _bad(path: Path | str, producer: str, what: str) -> PipelineError:
    return PipelineError(f"{path}: {what}; rebuild it with the {producer} stage (dvc repro --force it)")


def check_schema(df: pl.DataFrame, schema: dict, path: Path | str, producer: str) -> None:
    got = dict(df.schema)
    if got != schema:
        want = ", ".join(f"{k}: {v}" for k, v in schema.items())
        have = ", ".join(f"{k}: {v}" for k, v in got.items())
        raise _bad(path, producer, f"columns are ({have}), expected ({want})")
    nulls = [c for c in df.columns if df[c].null_count()]
    if nulls:
        raise _bad(path, producer, f"missing values in {', '.join(nulls)}")


def load_scores(path: Path | str, producer: str = "score") -> pl.DataFrame:
    """A score table: the schema, finite scores, and calls numbered 0..n-1 in order per episode."""
    df = read_parquet(path, producer)
    check_schema(df, SCORES_SCHEMA, path, producer)
    bad = int((~np.isfinite(df["score"].to_numpy())).sum())
    if bad:
        raise _bad(path, producer, f"{bad} scores are NaN or infinite")
    calls = df.group_by("condition", "episode_id").agg(
        (pl.col("call").sort() == pl.int_range(pl.len())).all().alias("ok"),
        pl.col("t_env").sort_by("call").diff().min().alias("dt"),
    )
    if not calls["ok"].all() or (calls["dt"].drop_nulls() <= 0).any():
        raise _bad(path, producer, "calls are not numbered 0..n-1 with increasing t_env in every episode")
    return df


def load_splits(path: Path | str, producer: str = "split") -> pl.DataFrame:
    """A split table: the schema, known roles and calibration regimes, one row per episode per split."""
    df = read_parquet(path, producer)
    check_schema(df, SPLIT_SCHEMA, path, producer)
    roles = set(df["role"].unique().to_list()) - set(ROLES)
    bands = set(df["regime"].unique().to_list()) - set(REGIMES)
    if roles or bands:
        raise _bad(path, producer, f"unknown roles {sorted(roles)} or calibration regimes {sorted(bands)}")
    if df.select("episode_id", "condition", "split_seed", "regime").is_duplicated().any():
        raise _bad(path, producer, "an episode appears twice in one split")
    return df


def check_scored(scores: pl.DataFrame, splits: pl.DataFrame, scores_path: Path | str) -> None:
    """Every rollout the splits use (calibration or test) has its scores."""
    used = splits.filter(pl.col("role") != "cal_unused").select("condition", "episode_id").unique()
    missing = used.join(scores.select("condition", "episode_id").unique(), on=["condition", "episode_id"], how="anti")
    if len(missing):
        first = missing.sort("condition", "episode_id").row(0, named=True)
        raise PipelineError(
            f"{scores_path}: {len(missing)} rollouts in the splits have no scores (first: {first['condition']} "
            f"episode {first['episode_id']}); the scores are stale: re-run score (dvc repro)"
        )


def check_split_seeds(splits: pl.DataFrame, seeds: list[int]) -> None:
    """The split table holds exactly the split seeds params name."""
    in_file = sorted(splits["split_seed"].unique().to_list())
    if in_file != sorted(seeds):
        raise PipelineError(
            f"data/splits has split seeds {in_file} but calibration.split_seeds is {seeds}: re-run split"
        )
