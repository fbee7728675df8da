"""evaluate: conformal decisions and metrics for one method, for every alpha, modulation,
band kind and split seed -> reports/eval/<task>-<policy>-<method>.parquet (long format)
and the calibrated bands of the first split seed -> reports/bands/<task>-<policy>-<method>.json."""

from __future__ import annotations

import json
from pathlib import Path

import polars as pl

from pipeline.config import ConformalConfig
from pipeline.evaluate import evaluate_method
from pipeline.io import atomic_path, write_text_atomic
from pipeline.params import check_choice, load_params, validate
from pipeline.policy.model import KINDS
from pipeline.progress import console
from pipeline.scores import METHOD_NAMES
from pipeline.sim import TASKS
from pipeline.stages.score import scores_path
from pipeline.stages.split import splits_path

PARAMS = ["conformal"]


def eval_path(task: str, policy: str, method: str) -> Path:
    return Path("reports/eval") / f"{task}-{policy}-{method}.parquet"


def bands_path(task: str, policy: str, method: str) -> Path:
    return Path("reports/bands") / f"{task}-{policy}-{method}.json"


def run(task: str, policy: str, method: str, params: Path = Path("params.yaml")) -> None:
    check_choice("task", task, TASKS)
    check_choice("policy", policy, KINDS)
    check_choice("method", method, METHOD_NAMES)
    p = load_params(params, PARAMS)
    cfg = validate(ConformalConfig, p["conformal"], "conformal")
    scores = pl.read_parquet(scores_path(task, policy, method))
    splits = pl.read_parquet(splits_path(task, policy))
    df, bands = evaluate_method(method, scores, splits, cfg)
    df = df.with_columns(pl.lit(task).alias("task"), pl.lit(policy).alias("policy"))
    with atomic_path(eval_path(task, policy, method)) as tmp:
        df.write_parquet(tmp)
    write_text_atomic(bands_path(task, policy, method), json.dumps(bands, indent=1))
    main = df.filter((pl.col("alpha") == cfg.alpha) & (pl.col("band") == "id_only") & (pl.col("modulation") == cfg.modulations[0]))
    summary = main.group_by("condition").agg(pl.col("tpr").mean(), pl.col("tnr").mean(), pl.col("detection_time").mean()).sort("condition")
    console.print(f"[green]{task}-{policy}-{method} at alpha={cfg.alpha} (id_only, {cfg.modulations[0]}):")
    console.print(summary)
