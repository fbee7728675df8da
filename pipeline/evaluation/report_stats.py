"""Every number the report shows of the training seed it details, computed before anything is
drawn: per setting (task, policy, condition) the split-seed summaries with their bootstrap CIs,
the significance table and the successes' length; per task-policy the alpha ablation, the
calibration counts, the calibration-size sweep and the online-recalibration replay; the top-1 /
top-3 counts; and metrics.json's content. The report (pipeline/report/build.py) only renders it."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import polars as pl

from pipeline.evaluation.bootstrap import paired_difference
from pipeline.evaluation.calibration_size import calibration_size_sweep, summarize_sweep
from pipeline.evaluation.inputs import ReportInputs, ScoreStudies
from pipeline.evaluation.metrics import METRICS, UNDEFINED_WITHOUT_BAND
from pipeline.evaluation.ranking import control_of, is_control, rank_methods
from pipeline.evaluation.recalibration import recalibration_stream, summarize_stream
from pipeline.evaluation.significance import significance_table, with_ci
from pipeline.evaluation.summary import finite_or_none, summarize_split_seeds
from pipeline.evaluation.uncertainty import setting_uncertainty
from pipeline.stores.schema import ID_ONLY


@dataclass
class SettingStats:
    """One (task, policy, condition)."""

    summary: pl.DataFrame  # every method's summary, with <metric>_lo / _hi
    reps: dict
    ci: dict
    significance: pl.DataFrame
    success_length: tuple[float, float] | None  # mean and SE of the successes' completion step


@dataclass
class TaskPolicyStats:
    settings: dict[str, SettingStats]  # by condition, in params order
    alpha_rows: list[dict]
    calib_rows: list[dict]
    sweep: pl.DataFrame | None = None  # the calibration-size summary; None: no sweep configured
    recalibration: dict[str, pl.DataFrame | None] = field(default_factory=dict)  # shifted condition -> summary


@dataclass
class ReportStats:
    success: pl.DataFrame
    by: dict[tuple[str, str], TaskPolicyStats]
    topcount: dict[str, list[int]]  # method -> [top-1 count, top-3 count]
    n_settings: int
    metrics: dict  # metrics.json's content (less the CPU level the stage adds)


def _mean(column: pl.Series) -> float:
    return float(column.mean())  # type: ignore[arg-type]  # a bool or numeric column's mean


def success_table(inp: ReportInputs) -> pl.DataFrame:
    rows = [
        {"task": t, "policy": p, "condition": c, "rollouts": len(ep), "success_rate": _mean(ep["success"])}
        for (t, p, c), ep in inp.episodes.items()
    ]
    return pl.DataFrame(rows)


def _studies(inp: ReportInputs) -> ScoreStudies:
    if inp.sweep is None:
        raise ValueError("the report's calibration studies need ReportInputs.sweep")
    return inp.sweep


def success_length(ep: pl.DataFrame) -> tuple[float, float] | None:
    """Mean and SE of the step at which successes complete (their length when rollouts stop)."""
    lens = ep.filter(pl.col("success"))["success_step"].to_numpy().astype(float)
    if not len(lens):
        return None
    spread = float(lens.std(ddof=1) / np.sqrt(len(lens))) if len(lens) > 1 else float("nan")
    return float(lens.mean()), spread


def without_undefined(ci: dict, summary: pl.DataFrame) -> dict:
    """No interval for a metric a method leaves undefined on every split seed (its band +inf on
    each: no decisions). The decisions tables count such a split seed as never flagging, so the
    bootstrap would give it the interval of a detector that never fires, e.g. [0.5, 0.5]."""
    undefined = set(summary.filter(pl.col("n_undefined") == pl.col("n_split_seeds"))["method"].to_list())
    nan = (float("nan"), float("nan"))
    return {
        m: {k: (nan if m in undefined and k in UNDEFINED_WITHOUT_BAND else v) for k, v in c.items()}
        for m, c in ci.items()
    }


def setting_stats(inp: ReportInputs, task: str, policy: str, cond: str, sums: dict) -> SettingStats:
    summary = pl.concat([s.filter(pl.col("condition") == cond) for s in sums.values()])
    decisions = {m: inp.decisions[(task, policy, m)] for m in inp.methods if (task, policy, m) in inp.decisions}
    scores = {m: inp.scores[(task, policy, m)] for m in decisions}
    reps, ci = setting_uncertainty(decisions, scores, inp.methods, inp.modulation, cond, inp.n_boot)
    ci = without_undefined(ci, summary)
    summary = with_ci(summary, ci)
    return SettingStats(
        summary, reps, ci, significance_table(summary, reps, ci), success_length(inp.episodes[(task, policy, cond)])
    )


def alpha_and_calibration_rows(inp: ReportInputs, task: str, policy: str) -> tuple[list[dict], list[dict]]:
    """The alpha ablation (mean TPR and TNR per condition and alpha) of every method, and the
    calibration counts (mean-set and width-set sizes) of the first."""
    alpha_rows, calib_rows = [], []
    for m in inp.methods:
        df = inp.eval[(task, policy, m)].filter(
            (pl.col("regime") == ID_ONLY) & (pl.col("modulation") == inp.modulation)
        )
        g = df.group_by("condition", "alpha").agg(pl.col("tpr").mean(), pl.col("tnr").mean()).sort("condition", "alpha")
        alpha_rows += [{"task": task, "policy": policy, "method": m, **r} for r in g.iter_rows(named=True)]
        c = (
            df.filter(pl.col("alpha") == inp.alpha)
            .group_by("condition")
            .agg(pl.col("n_mean").mean(), pl.col("n_width").mean())
            .sort("condition")
        )
        if m == inp.methods[0]:
            calib_rows += [{"task": task, "policy": policy, **r} for r in c.iter_rows(named=True)]
    return alpha_rows, calib_rows


def sweep_summary(inp: ReportInputs, task: str, policy: str) -> pl.DataFrame:
    """The calibration-size sweep of every score method."""
    sw = _studies(inp)
    rows = pl.concat(
        [
            calibration_size_sweep(
                m,
                inp.scores[(task, policy, m)],
                inp.splits[(task, policy)],
                sw.conformal,
                inp.modulation,
                sw.mean_fraction,
                sw.sizes,
                sw.draws,
            )
            for m in inp.score_methods
        ],
        how="diagonal_relaxed",
    )
    return summarize_sweep(rows)


def recalibration_summary(inp: ReportInputs, task: str, policy: str, cond: str) -> pl.DataFrame | None:
    """The online-recalibration replay on one shifted condition; None where no method has one."""
    sw = _studies(inp)
    rows = [
        recalibration_stream(
            m,
            inp.scores[(task, policy, m)],
            inp.splits[(task, policy)],
            sw.conformal,
            inp.modulation,
            cond,
            sw.recalibration_max_width,
        )
        for m in inp.score_methods
    ]
    rows = [r for r in rows if not r.is_empty()]
    return summarize_stream(pl.concat(rows), sw.recalibration_bin) if rows else None


def metrics_json(inp: ReportInputs, uncertainty: dict | None = None) -> dict:
    """Headline metrics per task/policy/condition/method (means over split seeds), with
    `<metric>_ci` (95 % stratified bootstrap) and `balanced_accuracy_minus_control_ci` (the margin
    over the length-only control) when the CIs were computed."""
    out: dict = {}
    uncertainty = uncertainty or {}
    for task in inp.tasks:
        for policy in inp.policies:
            for method in inp.methods:
                s = summarize_split_seeds(inp.eval[(task, policy, method)], inp.alpha, inp.modulation)
                for r in s.iter_rows(named=True):
                    node = out.setdefault(task, {}).setdefault(policy, {}).setdefault(r["condition"], {})
                    entry = {m: finite_or_none(r[m]) for m in METRICS}
                    if r["n_undefined"]:  # split seeds whose band was +inf: their decision metrics are undefined
                        entry["undefined_split_seeds"] = int(r["n_undefined"])
                    reps, ci = uncertainty.get((task, policy, r["condition"]), ({}, {}))
                    if method in ci:
                        entry.update(
                            {f"{k}_ci": [finite_or_none(v[0]), finite_or_none(v[1])] for k, v in ci[method].items()}
                        )
                        control = control_of(list(reps))
                        defined = not (r["n_undefined"] and r["n_undefined"] == r["n_split_seeds"])
                        if control is not None and method != control and defined:
                            d = paired_difference(reps, method, control, "balanced_accuracy")
                            entry["balanced_accuracy_minus_control_ci"] = [finite_or_none(d[0]), finite_or_none(d[1])]
                    node[method] = entry
    return out


def _tally(topcount: dict[str, list[int]], summary: pl.DataFrame) -> None:
    ranks = rank_methods(
        {r["method"]: r["balanced_accuracy"] for r in summary.iter_rows(named=True) if not is_control(r["method"])}
    )
    for m, rk in ranks.items():
        topcount[m][0] += rk == 1
        topcount[m][1] += rk <= 3


def task_policy_stats(inp: ReportInputs, task: str, policy: str, topcount: dict) -> TaskPolicyStats:
    sums = {m: summarize_split_seeds(inp.eval[(task, policy, m)], inp.alpha, inp.modulation) for m in inp.methods}
    settings = {cond: setting_stats(inp, task, policy, cond, sums) for cond in inp.conditions}
    for s in settings.values():
        _tally(topcount, s.summary)
    alpha_rows, calib_rows = alpha_and_calibration_rows(inp, task, policy)
    out = TaskPolicyStats(settings, alpha_rows, calib_rows)
    if inp.sweep is not None:
        out.sweep = sweep_summary(inp, task, policy)
        out.recalibration = {c: recalibration_summary(inp, task, policy, c) for c in inp.conditions if c != "id"}
    return out


def compute(inp: ReportInputs) -> ReportStats:
    """Everything the report of `inp` shows, in the order it shows it."""
    topcount = {m: [0, 0] for m in inp.methods}
    by = {(t, p): task_policy_stats(inp, t, p, topcount) for t in inp.tasks for p in inp.policies}
    uncertainty = {(t, p, c): (s.reps, s.ci) for (t, p), tp in by.items() for c, s in tp.settings.items()}
    return ReportStats(
        success_table(inp),
        by,
        topcount,
        sum(len(tp.settings) for tp in by.values()),
        metrics_json(inp, uncertainty),
    )


__all__ = ["ReportStats", "SettingStats", "TaskPolicyStats", "compute", "metrics_json"]
