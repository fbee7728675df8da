"""One method's scores of every recorded policy call of a task-policy's rollouts (every condition
in params `conditions`), from its fitted score model to data/scores/<task>-<policy>-<method>.parquet.
The `score` command runs one method; the `score-all` stage every method of a training seed in one
process, with the same bytes (a method's score draws no random numbers of its own at scoring time:
CFM's and logpO's noise is drawn once per model and stored with it)."""

from __future__ import annotations

import numpy as np
import polars as pl

from pipeline.core import paths
from pipeline.core.config import ComputeConfig
from pipeline.core.errors import PipelineError
from pipeline.core.io import atomic_path
from pipeline.core.params import validate
from pipeline.core.progress import console
from pipeline.scores.base import ScoreMethod
from pipeline.stores.episodes import EpisodeStore
from pipeline.stores.rollout_stores import open_rollouts
from pipeline.stores.tables import SCORES_SCHEMA


class ReadOnce:
    """An episode store whose whole-array reads are decoded once and handed out as copies:
    score-all scores every method of a seed on the same obs, actions and t_env, and decoding
    them from zarr for each method cost more than scoring with the light methods. Copies, so
    that no method can change what the next one reads."""

    def __init__(self, store: EpisodeStore):
        self.store = store
        self._arrays: dict[str, np.ndarray] = {}

    def read(self, key: str) -> np.ndarray:
        if key not in self._arrays:
            self._arrays[key] = self.store.read(key)
        return self._arrays[key].copy()

    def __getattr__(self, name: str):
        return getattr(self.store, name)


def score_store(model: ScoreMethod, store: EpisodeStore | ReadOnce, condition: str) -> pl.DataFrame:
    obs, act = store.read("obs"), store.read("action")
    ep = store.episode_index()
    t_env = store.read("t_env")
    # the per-call statistic the method declares, as the rollouts recorded it (absent in a store
    # recorded before the method existed: the method then says what to re-run)
    stat = type(model).records
    recorded = {stat.key: store.read(stat.key)} if stat is not None and stat.key in store.keys else {}
    scores = model.score(obs, act, episode_index=ep, t_env=t_env, **recorded)
    starts = np.r_[0, store.episode_ends[:-1]]
    return pl.DataFrame(
        {
            "episode_id": store.episodes["episode_id"].to_numpy()[ep],
            "condition": [condition] * len(ep),
            "call": np.arange(len(ep)) - starts[ep],
            "t_env": t_env,
            "score": scores,
        },
        schema=SCORES_SCHEMA,
    )


def score_run(task: str, policy: str, method: str, p: dict, stores: dict | None = None) -> None:
    """Score every condition's rollouts, check every score is finite, write atomically. `p`: the
    params `compute` and `conditions`; `stores`: condition -> an opened store to reuse (score-all
    passes the same `ReadOnce` stores to every method of a task-policy)."""
    device = validate(ComputeConfig, p["compute"], "compute").apply()
    model = ScoreMethod.load(paths.score_model(task, policy, method)).to(device)
    stores = stores or {}
    frames = [score_store(model, stores.get(c) or open_rollouts(task, policy, c), c) for c in p["conditions"]]
    df = pl.concat(frames)
    bad = int((~np.isfinite(df["score"].to_numpy())).sum())
    if bad:
        raise PipelineError(
            f"{method} gave {bad} NaN or infinite scores of {len(df)} on the {task}-{policy} rollouts; "
            f"its model is unusable: check scores.{method} and re-run train-score"
        )
    out = paths.scores(task, policy, method)
    with atomic_path(out) as tmp:
        df.write_parquet(tmp)
    console.print(f"[green]{task}-{policy}-{method}: {len(df)} scored calls -> {out}")
