"""Render the report: figures, the CSV plot data and index.html, from the loaded results
(pipeline/evaluation/inputs.py) and the numbers computed from them (pipeline/evaluation/
report_stats.py). Nothing here estimates anything: it draws and lays out."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import polars as pl

from pipeline.calibration.conformal import CurveTransform, band_from_dict, band_key, first_exceedance
from pipeline.core import paths
from pipeline.evaluation.inputs import ReportInputs
from pipeline.evaluation.metrics import METRICS
from pipeline.evaluation.ranking import headline
from pipeline.evaluation.report_stats import ReportStats, SettingStats, TaskPolicyStats
from pipeline.report import claims_section, figures, tables, templates
from pipeline.scores import get_method
from pipeline.sim.tasks import spec as task_spec
from pipeline.stores.schema import ID_ONLY


@dataclass
class _Page:
    """What the report accumulates while it walks the settings: HTML pieces and CSV rows."""

    tables: list[str] = field(default_factory=list)
    sections: list[str] = field(default_factory=list)
    bar_rows: list[dict] = field(default_factory=list)


def _success_table(stats: ReportStats, plot_dir: Path) -> str:
    stats.success.write_csv(plot_dir / "success_rate.csv")
    return _table(
        "Success rate", stats.success, note="The policy's success rate per condition (plots/success_rate.csv)."
    )


def _method_curves(inp: ReportInputs, task: str, policy: str, m: str, cond: str) -> tuple:
    """(curves, threshold curve, threshold label, panel title) of one method's test rollouts
    of the split seed its plotted band was calibrated on."""
    sp = inp.splits[(task, policy)]
    method = get_method(m)
    label = "constant threshold" if method.threshold == "constant" else "CP band"
    title = m + (" (cumulative)" if method.cumulative else "")
    b = inp.bands[(task, policy, m)].get(band_key(ID_ONLY, "id", inp.modulation))
    seed0 = b["split_seed"] if b is not None else sp["split_seed"].min()
    test = sp.filter(
        (pl.col("split_seed") == seed0)
        & (pl.col("regime") == ID_ONLY)
        & (pl.col("condition") == cond)
        & (pl.col("role") == "test")
    )
    sc = inp.scores[(task, policy, m)].filter(pl.col("condition") == cond)
    fails = dict(zip(test["episode_id"].to_list(), (~test["success"]).to_list()))
    tf = band_from_dict(b).transform if b is not None else CurveTransform()
    if not tf.identity:
        parts = ([tf.kind] if tf.kind != "none" else []) + ([f"mean of {tf.window} calls"] if tf.window > 1 else [])
        title += f" ({', '.join(parts)})"
    curves = [
        (g["t_env"].to_numpy(), tf.apply(g["score"].to_numpy()), fails[int(eid)])
        for (eid,), g in sc.filter(pl.col("episode_id").is_in(list(fails)))
        .sort("episode_id", "call")
        .group_by(["episode_id"], maintain_order=True)
    ]
    return curves, _band_upper(b, inp.alpha), label, title


def _score_curves_figure(inp: ReportInputs, task: str, policy: str, cond: str, fig_dir: Path, pdf_dir: Path) -> str:
    setting = f"{task}-{policy}-{cond}"
    curves, uppers, labels, titles = {}, {}, {}, {}
    for m in inp.methods:
        make = _fused_curves if m in inp.fusions else _method_curves
        curves[m], uppers[m], labels[m], titles[m] = make(inp, task, policy, m, cond)
    figures.score_curves(curves, uppers, setting, fig_dir / f"scores-{setting}.png", pdf_dir, labels, titles)
    return _fig(
        f"Score curves with the CP band, {setting} (alpha={inp.alpha}, ID-only band)", f"figures/scores-{setting}.png"
    )


def _setting(
    inp: ReportInputs, page: _Page, task: str, policy: str, cond: str, st: SettingStats, fig_dir, pdf_dir
) -> None:
    """One (task, policy, condition): significance and CI tables, bars, score curves."""
    setting = f"{task}-{policy}-{cond}"
    summary = st.summary
    page.tables.append(
        _table(
            f"Balanced accuracy and paired gaps, {setting}",
            _significance_view(st.significance),
            note="95 % stratified bootstrap intervals over this seed's test rollouts (one draw per "
            "rollout, shared by the split seeds). Beats the next: the paired gap to the next rank "
            "excludes 0; beats length-only: the margin over the length-only control excludes 0.",
        )
    )
    page.tables.append(
        _table(
            f"Length-robust metrics, {setting}",
            _ci_table(summary),
            note="Each with its 95 % bootstrap interval over this seed's test rollouts.",
        )
    )
    figures.barplots(summary, inp.bar_metrics, setting, fig_dir / f"bars-{setting}.png", st.success_length, pdf_dir)
    for r in summary.iter_rows(named=True):
        page.bar_rows.append({"setting": setting, **{k: r[k] for k in ["method", *METRICS]}})
    page.sections.append(_fig(f"Metrics, {setting}", f"figures/bars-{setting}.png"))
    page.sections.append(_score_curves_figure(inp, task, policy, cond, fig_dir, pdf_dir))


def _task_policy(
    inp: ReportInputs, page: _Page, task: str, policy: str, tp: TaskPolicyStats, fig_dir: Path, pdf_dir: Path
) -> None:
    """Every condition of one (task, policy), then its alpha ablation, calibration studies and
    physical interpretation."""
    for cond in inp.conditions:
        _setting(inp, page, task, policy, cond, tp.settings[cond], fig_dir, pdf_dir)
    at = pl.DataFrame(tp.alpha_rows)
    lead = headline(inp.score_methods)
    figures.alpha_ablation(at, fig_dir / f"alpha-{task}-{policy}.png", highlight=lead, pdf_dir=pdf_dir)
    page.sections.append(
        _fig(f"Alpha ablation, {task}-{policy} ({lead} highlighted)", f"figures/alpha-{task}-{policy}.png")
    )
    if inp.sweep is not None:
        page.tables.append(_calibration_size_section(inp, task, policy, tp.sweep, fig_dir, pdf_dir, page.sections))
        page.tables += [
            _recalibration_section(inp, task, policy, cond, tp.recalibration[cond], fig_dir, pdf_dir, page.sections)
            for cond in inp.conditions
            if cond != "id"
        ]
    figures.physical(_physical_examples(inp, task, policy), fig_dir / f"physical-{task}-{policy}.png", pdf_dir)
    page.sections.append(
        _fig(
            f"Physical interpretation, {task}-{policy}: {lead} at the detection time",
            f"figures/physical-{task}-{policy}.png",
        )
    )


LATENCY_NOTE = (
    "<h2>Per-step scoring latency</h2><p>Absent from this report: latency is a property of "
    "the machine, not of the pipeline's inputs, so no stage measures it. Run "
    "<code>python benchmarks/latency.py</code> after <code>dvc repro</code>; it prints the table "
    "(detectors vs the policy, per step at batch 1).</p>"
)


def build(inp: ReportInputs, stats: ReportStats, out: Path, claims: dict | None = None) -> None:
    """Write figures/, plots/ and index.html of `inp` and its `stats`; `claims`
    (reports/claims.json) opens the page."""
    fig_dir, pdf_dir, plot_dir = out / "figures", out / "pdf", out / "plots"
    plot_dir.mkdir(parents=True, exist_ok=True)
    first = claims_section.section(claims, fig_dir, pdf_dir) if claims is not None else ""
    page = _Page()
    page.tables.append(_success_table(stats, plot_dir))
    for task in inp.tasks:
        for policy in inp.policies:
            _task_policy(inp, page, task, policy, stats.by[(task, policy)], fig_dir, pdf_dir)
    pl.DataFrame(page.bar_rows).write_csv(plot_dir / "metrics.csv")
    alpha_rows = [r for tp in stats.by.values() for r in tp.alpha_rows]
    pl.DataFrame(alpha_rows).sort("task", "policy", "method", "condition", "alpha").write_csv(
        plot_dir / "alpha_ablation.csv"
    )
    calib = pl.DataFrame([r for tp in stats.by.values() for r in tp.calib_rows])
    page.tables.append(
        _table("Calibration counts", calib, note="Mean-set and width-set sizes, the mean over split seeds.")
    )
    top = pl.DataFrame(
        [{"method": m, "top1": v[0], "top3": v[1], "settings": stats.n_settings} for m, v in stats.topcount.items()]
    )
    top = top.sort("top1", "top3", descending=True, maintain_order=True)
    page.tables.append(_table("Top-1 / top-3 counts by balanced accuracy", top))
    page.tables.append(LATENCY_NOTE)
    (out / "index.html").write_text(_page(inp, page.tables, page.sections, first))


def _calibration_size_section(
    inp: ReportInputs,
    task: str,
    policy: str,
    summary: pl.DataFrame,
    fig_dir: Path,
    pdf_dir: Path,
    sections: list[str],
) -> str:
    """The calibration-size sweep of every method: its figure (appended to `sections`) and table."""
    sw = inp.sweep
    name = f"calibration-size-{task}-{policy}"
    figures.calibration_size(summary, f"{task}-{policy}", fig_dir / f"{name}.png", pdf_dir)
    sections.append(
        _fig(
            f"Calibration-size sweep, {task}-{policy} (alpha={inp.alpha}, ID-only band; bars: "
            f"2.5-97.5 % over split seeds and {sw.draws} draws)",
            f"figures/{name}.png",
        )
    )
    return _table(
        f"Calibration-size sweep, {task}-{policy}",
        summary,
        folded=True,
        note=f"TPR and TNR at alpha = {inp.alpha} against the number of calibration successes: the mean over "
        "split seeds x draws with the 2.5-97.5 % range (the spread of which successes one calibrates on; "
        "shown in the [95 % CI] columns), and the share of +inf bands (never flags) with its Wilson 95 % CI.",
    )


def _recalibration_section(
    inp: ReportInputs,
    task: str,
    policy: str,
    cond: str,
    summary: pl.DataFrame | None,
    fig_dir: Path,
    pdf_dir: Path,
    sections: list[str],
) -> str:
    """The online-recalibration replay on one shifted condition: figure and table."""
    sw = inp.sweep
    if summary is None:
        return _table(f"Online recalibration, {task}-{policy}-{cond}", pl.DataFrame())
    name = f"recalibration-{task}-{policy}-{cond}"
    window = "all" if sw.recalibration_max_width is None else f"the latest {sw.recalibration_max_width}"
    figures.recalibration(summary, f"{task}-{policy}-{cond}", inp.alpha, fig_dir / f"{name}.png", pdf_dir)
    sections.append(
        _fig(
            f"Online recalibration, {task}-{policy}-{cond}: each {cond} test rollout decided by the "
            f"ID-only band, each success then added to its width set (keeping {window})",
            f"figures/{name}.png",
        )
    )
    return _table(
        f"Online recalibration, {task}-{policy}-{cond}",
        summary.drop("added_from"),
        note=f"alpha = {inp.alpha}; rates per bin of successes already added, pooled over split seeds, "
        "with Wilson 95 % intervals that ignore the dependence within a seed's stream.",
    )


def _ci_table(summary: pl.DataFrame) -> pl.DataFrame:
    """The length-robust metrics, each with its interval bounds (one "v [lo, hi]" cell each)."""
    metrics = ("auroc", "time_matched_auroc", "earliness", "twa", "detection_time")
    return summary.select("method", *[c for k in metrics for c in (k, f"{k}_lo", f"{k}_hi")])


def _significance_view(sig: pl.DataFrame) -> pl.DataFrame:
    """The significance table with its CI bounds named after the metric they bound."""
    metric = next(
        (
            c
            for c in sig.columns
            if c not in ("rank", "method") and not c.startswith(("ci_", "gap_", "beats_", "minus_"))
        ),
        None,
    )
    if metric is None:
        return sig
    return sig.rename({"ci_low": f"{metric}_low", "ci_high": f"{metric}_high"})


def _fused_curves(inp: ReportInputs, task: str, policy: str, name: str, cond: str) -> tuple[list, None, str, str]:
    """A fusion's panel: its fused score (the conformal level, pipeline/calibration/fusion.py) of the test
    rollouts of the first split seed, with no threshold line (it flags on its methods' bands)."""
    f = inp.fusions[name]
    sc = inp.scores[(task, policy, name)].filter(pl.col("condition") == cond)
    seed = int(sc["split_seed"].min()) if sc.height else 0
    sp = inp.splits[(task, policy)]
    test = sp.filter(
        (pl.col("split_seed") == seed)
        & (pl.col("regime") == ID_ONLY)
        & (pl.col("condition") == cond)
        & (pl.col("role") == "test")
    )
    fails = dict(zip(test["episode_id"].to_list(), (~test["success"]).to_list()))
    sc = sc.filter(pl.col("split_seed") == seed).sort("episode_id", "call")
    curves = [
        (g["t_env"].to_numpy(), g["score"].to_numpy(), fails[int(e)])
        for (e,), g in sc.group_by(["episode_id"], maintain_order=True)
        if int(e) in fails
    ]
    if f.get("style") == "combined":
        title = f"{name} ({f['rule']} of {len(f['of'])} standardized scores)"
        return curves, None, "its own band over the combined statistic", title
    of = (
        f" {f['rule'].upper()} ".join(f["of"])
        if len(f["of"]) <= 3
        else f"{f['rule'].upper()} of {len(f['of'])} methods"
    )
    title = f"{name} ({of}, w={f['window']}; fused level)"
    return curves, None, "flags on its methods' bands", title


def _band_upper(band: dict | None, alpha: float) -> np.ndarray | None:
    """The threshold curve at `alpha` (one value for a constant band); None where none is finite."""
    if band is None:
        return None
    up = band_from_dict(band).upper(alpha)
    return up if np.isfinite(up).all() else None


def _physical_examples(inp: ReportInputs, task: str, policy: str) -> list[dict]:
    method = headline(inp.score_methods)
    band = inp.bands[(task, policy, method)].get(band_key(ID_ONLY, "id", inp.modulation))
    up = _band_upper(band, inp.alpha)
    tf = band_from_dict(band).transform if band is not None else CurveTransform()
    out = []
    for cond in inp.conditions:
        if (task, policy, cond) not in inp.frames:
            continue
        frames, ends, eids = inp.frames[(task, policy, cond)]
        ep = inp.episodes[(task, policy, cond)]
        failed = dict(zip(ep["episode_id"].to_list(), (~ep["success"]).to_list()))
        sc = inp.scores[(task, policy, method)].filter(pl.col("condition") == cond)
        for j, eid in enumerate(eids):
            if len(out) >= inp.physical_examples or not failed.get(eid):
                continue
            g = sc.filter(pl.col("episode_id") == eid).sort("call")
            s, t = tf.apply(g["score"].to_numpy()), g["t_env"].to_numpy()
            k = int(first_exceedance(s[None], up)[0]) if up is not None else -1
            start = int(ends[j - 1]) if j else 0
            frame = frames[start + (k if k >= 0 else len(s) - 1)]
            out.append(
                {
                    "t_env": t,
                    "score": s,
                    "upper": up,
                    "flag_index": k,
                    "frame": frame,
                    "camera": task_spec(task).figure_camera,
                    "title": f"{cond} episode {eid} (failure)",
                }
            )
    return out


def _fig(title: str, src: str) -> str:
    return templates.render("figure", title=title, src=src)


MISSING_NOTE = (
    "— : no value: a rate with an empty denominator (no failure, or no flag, in that test set), "
    "an interval with too few finite replicates, or a band that was +inf on every split seed (too few "
    "width-set successes for that alpha: no decisions, so TPR and TNR are undefined; the eval table's note "
    "gives the counts)."
)


def _table(title: str, df: pl.DataFrame, folded: bool = False, note: str = "") -> str:
    """A table under its one-line title and its explanation (`note`), in readable cells
    (pipeline/report/tables.py); `folded` puts a long one inside <details> (its figure stays visible)."""
    heads, rows = tables.readable(df)
    return templates.render(
        "table", title=title, note=note, empty=df.is_empty(), folded=folded, columns=heads, rows=rows
    )


def _page(inp: ReportInputs, tables: list[str], sections: list[str], first: str = "") -> str:
    return templates.render(
        "page",
        style=templates.STYLE,
        tasks=inp.tasks,
        policies=inp.policies,
        conditions=inp.conditions,
        alpha=inp.alpha,
        modulation=inp.modulation,
        first=first,
        seed=paths.current_seed(),
        tables=tables,
        note=MISSING_NOTE,
        sections=sections,
    )


__all__ = ["build"]
