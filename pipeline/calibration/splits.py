"""Calibration splits: pure functions from episode tables to role assignments."""

from __future__ import annotations

import numpy as np
import polars as pl

from pipeline.core.errors import PipelineError
from pipeline.stores.schema import ID_ONLY, SPLIT_SCHEMA

POOL_FAILURES = ("test", "unused")  # where a calibration pool's failures go


def split_condition(
    episodes: pl.DataFrame, pool_size: int, mean_fraction: float, seed: int, pool_failures: str = "unused"
) -> list[str]:
    """Roles for one condition's rollouts: a shuffled pool of `pool_size`; its successes go to
    the mean set (mean_fraction) and the width set (the rest); its failures are test rollouts
    (`pool_failures="test"`: calibration uses successes only, so they are free test data) or
    unused; every rollout outside the pool is a test rollout."""
    if pool_failures not in POOL_FAILURES:
        raise PipelineError(f"pool_failures must be one of {', '.join(POOL_FAILURES)}, got {pool_failures!r}")
    n = len(episodes)
    if pool_size >= n:
        raise PipelineError(
            f"calibration pool ({pool_size}) must be smaller than the {n} rollouts, to leave a test set"
        )
    rng = np.random.default_rng(seed)
    order = rng.permutation(n)
    success = episodes["success"].to_numpy()
    roles = np.array(["test"] * n, dtype=object)
    pool = order[:pool_size]
    pool_succ = pool[success[pool]]
    n_mean = int(round(mean_fraction * len(pool_succ)))
    roles[pool_succ[:n_mean]] = "cal_mean"
    roles[pool_succ[n_mean:]] = "cal_width"
    roles[pool[~success[pool]]] = "test" if pool_failures == "test" else "cal_unused"
    return roles.tolist()


def make_splits(
    tables: dict[str, pl.DataFrame],
    n_pool: int,
    mean_fraction: float,
    ood_pool_fraction: float,
    seeds: list[int],
    pool_failures: str = "unused",
) -> pl.DataFrame:
    """Rows (episode_id, condition, role, split_seed, band, success, length, success_step) for
    both calibration regimes (the `band` column); `tables` are the rollouts' episode tables
    (episode_id, success, length, success_step).

    id_only: ID rollouts are split into pool and test; every shifted rollout is a test rollout.
    setting_dependent: each shifted condition also carves its own pool out of its rollouts.
    """
    if "id" not in tables:
        raise PipelineError("splits need the in-distribution ('id') rollouts")
    rows = []
    for seed in seeds:
        id_roles = split_condition(tables["id"], n_pool, mean_fraction, seed, pool_failures)
        for cond, table in tables.items():
            ids = table["episode_id"].to_list()
            lengths = table["length"].to_list()
            success_steps = table["success_step"].fill_null(-1).to_list()
            if cond == "id":
                by_regime = {"id_only": id_roles, "setting_dependent": id_roles}
            else:
                pool = max(2, int(round(ood_pool_fraction * len(table))))
                by_regime = {
                    "id_only": ["test"] * len(table),
                    "setting_dependent": split_condition(table, pool, mean_fraction, seed + 10_007, pool_failures),
                }
            for regime, roles in by_regime.items():
                rows += [
                    {
                        "episode_id": e,
                        "condition": cond,
                        "role": r,
                        "split_seed": seed,
                        "regime": regime,
                        "success": s,
                        "length": n,
                        "success_step": t,
                    }
                    for e, r, s, n, t in zip(ids, roles, table["success"].to_list(), lengths, success_steps)
                ]
    return pl.DataFrame(rows, schema=SPLIT_SCHEMA)


def width_set_shortfalls(splits: pl.DataFrame, needed: int) -> dict[int, int]:
    """{split seed: width-set successes} of the ID-only regime's ID pool where fewer than
    `needed` (the smallest width set with a finite band at the main alpha) were drawn."""
    width = splits.filter((pl.col("regime") == ID_ONLY) & (pl.col("condition") == "id"))
    counts = {int(s): 0 for s in width["split_seed"].unique().to_list()}
    for (seed,), g in width.filter(pl.col("role") == "cal_width").group_by(["split_seed"]):
        counts[int(seed)] = len(g)
    return {s: n for s, n in sorted(counts.items()) if n < needed}
