"""report: figures, tables and reports/index.html from every (task, policy, method) listed in
params (never a folder glob: stale outputs of dropped sweep values stay on disk), plus
reports/metrics.json (task/policy/condition/method at the main alpha, ID-only band)."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np
import polars as pl

from pipeline.config import ConformalConfig, ReportConfig
from pipeline.io import atomic_path, write_text_atomic
from pipeline.params import load_params, validate
from pipeline.progress import console
from pipeline.report.build import ReportInputs, build
from pipeline.stages.evaluate import bands_path, eval_path
from pipeline.stages.rollouts import rollouts_path
from pipeline.stages.score import scores_path
from pipeline.stages.split import splits_path
from pipeline.store import EpisodeStore

PARAMS = ["tasks", "policies", "conditions", "methods", "conformal", "report"]
REPORTS = Path("reports")
OUTPUTS = ("index.html", "figures", "pdf", "plots")  # each replaced atomically
LATENCY = Path("reports/latency.csv")


def gather(p: dict) -> ReportInputs:
    conf = validate(ConformalConfig, p["conformal"], "conformal")
    rep = validate(ReportConfig, p["report"], "report")
    tasks, policies, conditions, methods = p["tasks"], p["policies"], p["conditions"], p["methods"]
    inp = ReportInputs(tasks, policies, conditions, methods, conf.alpha, rep.main_modulation, {}, {}, {}, {}, {},
                       physical_examples=rep.physical_examples, bar_metrics=rep.bar_metrics)
    for t in tasks:
        for pol in policies:
            inp.splits[(t, pol)] = pl.read_parquet(splits_path(t, pol))
            for c in conditions:
                store = EpisodeStore(rollouts_path(t, pol, c))
                inp.episodes[(t, pol, c)] = store.episodes
                fpath = store.path / "frames"
                if (fpath / "zarr.json").exists():
                    f = EpisodeStore(fpath)
                    inp.frames[(t, pol, c)] = (np.asarray(f.array("agentview")[:]), f.episode_ends, f.episodes["episode_id"].to_list())
            for m in methods:
                inp.eval[(t, pol, m)] = pl.read_parquet(eval_path(t, pol, m))
                inp.bands[(t, pol, m)] = json.loads(bands_path(t, pol, m).read_text())
                inp.scores[(t, pol, m)] = pl.read_parquet(scores_path(t, pol, m))
    if LATENCY.exists():
        inp.latency = pl.read_csv(LATENCY)
    return inp


def run(params: Path = Path("params.yaml")) -> None:
    os.environ["SOURCE_DATE_EPOCH"] = "0"
    p = load_params(params, PARAMS)
    inp = gather(p)
    REPORTS.mkdir(exist_ok=True)
    with tempfile.TemporaryDirectory(dir=REPORTS, prefix=".report-") as staging:
        metrics = build(inp, Path(staging))
        for name in OUTPUTS:
            with atomic_path(REPORTS / name) as tmp:
                os.replace(Path(staging) / name, tmp)
    write_text_atomic(REPORTS / "metrics.json", json.dumps(metrics, indent=1, sort_keys=True) + "\n")
    console.print(f"[green]report -> {REPORTS / 'index.html'}, {REPORTS / 'figures'}, {REPORTS / 'metrics.json'}")
