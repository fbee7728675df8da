"""What an evaluating stage (evaluate, evaluate-fusion) writes, in one place: the evaluation
table, the bands, the decisions, any extra tables, and the runtime detector, or, where no
split seed calibrated one, a note saying why (FailureDetector.load and load_detector raise it).
Each file is written atomically, after everything was computed."""

from __future__ import annotations

import json
from pathlib import Path

import polars as pl

from pipeline.core import paths
from pipeline.core.io import atomic_path, write_text_atomic
from pipeline.core.progress import console
from pipeline.detector.export import DETECTOR_REGIME
from pipeline.detector.single import FORMAT_VERSION


def write_evaluation(
    task: str,
    policy: str,
    name: str,
    df: pl.DataFrame,
    bands: dict,
    decisions: pl.DataFrame,
    extra: dict[Path, pl.DataFrame] | None = None,
) -> None:
    """reports/eval, reports/bands and reports/decisions under `name`, plus `extra` tables."""
    tables = {paths.evaluation(task, policy, name): df, paths.decisions(task, policy, name): decisions, **(extra or {})}
    for path, table in tables.items():
        with atomic_path(path) as tmp:
            table.write_parquet(tmp)
    write_text_atomic(paths.bands(task, policy, name), json.dumps(bands, indent=1))


def write_detector(task: str, policy: str, name: str, detector, meta_file: str, unavailable: str) -> None:
    """The exported detector under models/detectors/, or its "unavailable" note when `detector`
    is None (the message a user gets on loading it)."""
    with atomic_path(paths.detector(task, policy, name)) as tmp:
        if detector is None:
            tmp.mkdir(parents=True)
            note = {"format_version": FORMAT_VERSION, "unavailable": unavailable}
            (tmp / meta_file).write_text(json.dumps(note, indent=1))
            console.print(f"[yellow]warning: no detector exported for {task}-{policy}-{name}: {unavailable}")
        else:
            detector.save(tmp)


def print_summary(df: pl.DataFrame, label: str, alpha: float, modulation: str) -> None:
    """TPR, TNR and detection time per condition at the main alpha, ID-only band."""
    main = df.filter(
        (pl.col("alpha") == alpha) & (pl.col("regime") == DETECTOR_REGIME) & (pl.col("modulation") == modulation)
    )
    summary = (
        main.group_by("condition")
        .agg(pl.col("tpr").mean(), pl.col("tnr").mean(), pl.col("detection_time").mean())
        .sort("condition")
    )
    console.print(f"[green]{label} at alpha={alpha} ({DETECTOR_REGIME}, {modulation}):")
    console.print(summary)
