"""report: figures, tables and reports/index.html from every (task, policy, method) listed in
params (never a folder glob: stale outputs of dropped sweep values stay on disk), plus
reports/metrics.json (task/policy/condition/method at the main alpha, ID-only band)."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

from pipeline.core import paths, portable
from pipeline.core.config import CalibrationConfig, ConformalConfig, ReportConfig
from pipeline.core.errors import PipelineError
from pipeline.core.io import atomic_path, read_json, read_parquet, write_text_atomic
from pipeline.core.params import load_params, validate
from pipeline.core.progress import console
from pipeline.core.seeds import check_training_seeds
from pipeline.dag import spec
from pipeline.evaluation.inputs import ReportInputs, ScoreStudies
from pipeline.evaluation.ranking import fusions_of
from pipeline.evaluation.report_stats import compute
from pipeline.report.build import build
from pipeline.sim.tasks import spec as task_spec
from pipeline.stores.episodes import EpisodeStore
from pipeline.stores.rollout_stores import open_rollouts
from pipeline.stores.tables import load_scores, load_splits

SPEC = spec("report")
OUTPUTS = ("index.html", "figures", "pdf", "plots")  # each replaced atomically


def gather(p: dict) -> ReportInputs:
    conf = validate(ConformalConfig, p["conformal"], "conformal")
    rep = validate(ReportConfig, p["report"], "report")
    tasks, policies, conditions, methods = p["tasks"], p["policies"], p["conditions"], p["methods"]
    fusions = {
        f.name: {"of": list(f.of or ()), "rule": f.rule, "window": f.window, "style": f.style} for f in fusions_of(p)
    }
    cal = validate(CalibrationConfig, p["calibration"], "calibration")
    sweep = ScoreStudies(
        conf,
        cal.mean_fraction,
        rep.sweep_sizes(),
        rep.calibration_draws,
        rep.recalibration_max_width,
        rep.recalibration_bin,
    )
    inp = ReportInputs(
        tasks,
        policies,
        conditions,
        [*methods, *fusions],
        conf.alpha,
        rep.main_modulation,
        {},
        {},
        {},
        {},
        {},
        physical_examples=rep.physical_examples,
        bar_metrics=rep.bar_metrics,
        sweep=sweep,
        fusions=fusions,
    )
    for t in tasks:
        for pol in policies:
            inp.splits[(t, pol)] = load_splits(paths.splits(t, pol))
            for c in conditions:
                store = open_rollouts(t, pol, c)
                inp.episodes[(t, pol, c)] = store.episodes
                fpath = store.path / "frames"
                if (fpath / "zarr.json").exists():
                    f = EpisodeStore(fpath, "rollouts")
                    inp.frames[(t, pol, c)] = (
                        f.read(task_spec(t).figure_camera),
                        f.episode_ends,
                        f.episodes["episode_id"].to_list(),
                    )
            for m in methods:
                inp.eval[(t, pol, m)] = read_parquet(paths.evaluation(t, pol, m), "evaluate")
                inp.bands[(t, pol, m)] = read_json(paths.bands(t, pol, m), "evaluate")
                inp.decisions[(t, pol, m)] = read_parquet(paths.decisions(t, pol, m), "evaluate")
                inp.scores[(t, pol, m)] = load_scores(paths.scores(t, pol, m))
            for m in fusions:
                inp.eval[(t, pol, m)] = read_parquet(paths.evaluation(t, pol, m), "evaluate-fusion")
                inp.bands[(t, pol, m)] = read_json(paths.bands(t, pol, m), "evaluate-fusion")
                inp.decisions[(t, pol, m)] = read_parquet(paths.decisions(t, pol, m), "evaluate-fusion")
                inp.scores[(t, pol, m)] = read_parquet(paths.fused_scores(t, pol, m), "evaluate-fusion")
    return inp


def run(params: Path = Path("params.yaml")) -> None:
    os.environ["SOURCE_DATE_EPOCH"] = "0"
    p = load_params(params, SPEC.params_for())
    seeds = check_training_seeds(p["seeds"])
    with paths.use_seed(seeds[0]):  # the first seed's results, shown in detail
        inp = gather(p)  # (params validated before any file is read)
        claims = read_json(paths.claims(), "across-seeds")
        if claims.get("seeds") != seeds:
            raise PipelineError(
                f"{paths.claims()} covers seeds {claims.get('seeds')}, params seeds are {seeds}: re-run across-seeds"
            )
        reports = paths.reports()
        reports.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=reports, prefix=".report-") as staging:
            stats = compute(inp)  # every number first (pipeline/evaluation), then the page
            build(inp, stats, Path(staging), claims)
            metrics = stats.metrics
            for name in OUTPUTS:
                with atomic_path(reports / name) as tmp:
                    os.replace(Path(staging) / name, tmp)
    metrics["cpu_level"] = portable.record()  # pipeline/core/portable.py
    write_text_atomic(paths.metrics(), json.dumps(metrics, indent=1, sort_keys=True) + "\n")
    console.print(f"[green]report -> {reports / 'index.html'}, {reports / 'figures'}, {paths.metrics()}")
