"""Assemble the report from evaluation tables, bands, scores and rollout metadata."""

from __future__ import annotations

import html
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import polars as pl

from pipeline.calibration.conformal import CurveTransform, band_from_dict, band_key, first_exceedance
from pipeline.core import paths
from pipeline.core.schema import ConformalConfig
from pipeline.evaluation.bootstrap import CI_METRICS, SeedData, bootstrap_setting, paired_difference, significant
from pipeline.evaluation.calibration_size import calibration_size_sweep, summarize_sweep
from pipeline.evaluation.metrics import METRICS
from pipeline.evaluation.recalibration import recalibration_stream, summarize_stream
from pipeline.report import claims_section, figures
from pipeline.report.claims_section import DASH
from pipeline.report.ranking import control_of, headline, is_control, rank_methods
from pipeline.scores import get_method
from pipeline.sim.tasks import spec as task_spec
from pipeline.stores.schema import ID_ONLY


@dataclass(frozen=True)
class ScoreStudies:
    """The settings of the report's per-method studies: the calibration-size sweep
    (pipeline/evaluation/calibration_size.py) and the online-recalibration replay
    (pipeline/evaluation/recalibration.py)."""

    conformal: ConformalConfig
    mean_fraction: float
    sizes: list[int]
    draws: int
    recalibration_max_width: int | None = None
    recalibration_bin: int = 5


@dataclass
class ReportInputs:
    tasks: list[str]
    policies: list[str]
    conditions: list[str]
    methods: list[str]  # score methods, then fusions: every detector the tables compare
    alpha: float
    modulation: str
    eval: dict[tuple[str, str, str], pl.DataFrame]  # (task, policy, method) -> eval table
    bands: dict[tuple[str, str, str], dict]
    scores: dict[tuple[str, str, str], pl.DataFrame]
    splits: dict[tuple[str, str], pl.DataFrame]
    episodes: dict[tuple[str, str, str], pl.DataFrame]  # (task, policy, condition) -> rollout episodes
    frames: dict[tuple[str, str, str], tuple[np.ndarray, np.ndarray, list[int]]] = field(default_factory=dict)
    decisions: dict[tuple[str, str, str], pl.DataFrame] = field(default_factory=dict)  # (task, policy, method)
    n_boot: int = 1000
    physical_examples: int = 3
    bar_metrics: list[str] = field(
        default_factory=lambda: ["balanced_accuracy", "weighted_accuracy", "tpr", "tnr", "detection_time"]
    )
    sweep: ScoreStudies | None = None  # the calibration-size sweep; None: no such section
    fusions: dict[str, dict] = field(
        default_factory=dict
    )  # fusion name -> {"of", "rule", "window"}; listed in `methods` too

    @property
    def score_methods(self) -> list[str]:
        """The methods with one score per call (not fusions): the score-level analyses read them."""
        return [m for m in self.methods if m not in self.fusions]


def summarize(df: pl.DataFrame, alpha: float, modulation: str, regime: str = ID_ONLY) -> pl.DataFrame:
    """Mean and SE over split seeds per (method, condition) at one alpha/modulation/calibration regime."""
    sel = df.filter((pl.col("alpha") == alpha) & (pl.col("modulation") == modulation) & (pl.col("regime") == regime))
    aggs = []
    for m in METRICS:
        v = pl.col(m).filter(pl.col(m).is_not_nan())
        aggs += [v.mean().alias(m), (v.std(ddof=1) / v.count().sqrt()).alias(f"{m}_se")]
    return sel.group_by("method", "condition", maintain_order=True).agg(
        *aggs, pl.col("n_mean").mean(), pl.col("n_width").mean()
    )


def _clean(x):
    return None if x is None or (isinstance(x, float) and not math.isfinite(x)) else x


def seed_data(dec: pl.DataFrame, sc: pl.DataFrame) -> list[SeedData]:
    """One method's decisions and scores of one condition (one regime and modulation) as the
    bootstrap's per-split-seed inputs."""
    per_seed = []
    for (seed,), g in dec.sort("split_seed", "episode_id").group_by(["split_seed"], maintain_order=True):
        curves = _curves(sc, seed)
        per_seed.append(
            SeedData(
                g["failed"].to_numpy(),
                g["flagged"].to_numpy(),
                g["flag_t_env"].to_numpy(),
                g["length"].to_numpy(),
                g["max_score"].to_numpy(),
                [curves.get(int(e), np.zeros(0)) for e in g["episode_id"]],
                float(g["reference_step"][0]),
            )
        )
    return per_seed


def setting_uncertainty(inp: ReportInputs, task: str, policy: str, cond: str) -> tuple[dict, dict]:
    """Bootstrap replicates and 95 % CIs of every method of one setting (ID-only band, main
    modulation, main alpha), paired across methods: see pipeline/evaluation/bootstrap.py."""
    data = {}
    for m in inp.methods:
        dec = inp.decisions.get((task, policy, m))
        if dec is None:
            continue
        dec = dec.filter(
            (pl.col("regime") == ID_ONLY) & (pl.col("modulation") == inp.modulation) & (pl.col("condition") == cond)
        )
        data[m] = seed_data(dec, inp.scores[(task, policy, m)].filter(pl.col("condition") == cond))
    return bootstrap_setting(data, inp.n_boot)


def _curves(sc: pl.DataFrame, seed: int) -> dict[int, np.ndarray]:
    """Episode -> score curve; a fusion's scores depend on the split seed's bands, so its table
    has a `split_seed` column and gives that seed's curves."""
    if "split_seed" in sc.columns:
        sc = sc.filter(pl.col("split_seed") == seed)
    sc = sc.sort("episode_id", "call")
    return {int(e): g["score"].to_numpy() for (e,), g in sc.group_by(["episode_id"], maintain_order=True)}


def metrics_json(inp: ReportInputs, uncertainty: dict | None = None) -> dict:
    """Headline metrics per task/policy/condition/method (means over split seeds), with
    `<metric>_ci` (95 % stratified bootstrap) and `balanced_accuracy_minus_control_ci` (the margin
    over the length-only control) when
    the CIs were computed."""
    out: dict = {}
    uncertainty = uncertainty or {}
    for task in inp.tasks:
        for policy in inp.policies:
            for method in inp.methods:
                s = summarize(inp.eval[(task, policy, method)], inp.alpha, inp.modulation)
                for r in s.iter_rows(named=True):
                    node = out.setdefault(task, {}).setdefault(policy, {}).setdefault(r["condition"], {})
                    entry = {m: _clean(r[m]) for m in METRICS}
                    reps, ci = uncertainty.get((task, policy, r["condition"]), ({}, {}))
                    if method in ci:
                        entry.update({f"{k}_ci": [_clean(v[0]), _clean(v[1])] for k, v in ci[method].items()})
                        control = control_of(list(reps))
                        if control is not None and method != control:
                            d = paired_difference(reps, method, control, "balanced_accuracy")
                            entry["balanced_accuracy_minus_control_ci"] = [_clean(d[0]), _clean(d[1])]
                    node[method] = entry
    return out


def significance_table(summary: pl.DataFrame, reps: dict, ci: dict, metric: str = "balanced_accuracy") -> pl.DataFrame:
    """Methods by `metric` (best first) with their 95 % CI, the paired CI of the gap to the next
    method and to the length-only control, and whether each excludes zero."""
    vals = {
        r["method"]: r[metric]
        for r in summary.iter_rows(named=True)
        if r[metric] is not None and math.isfinite(r[metric])
    }
    ranked = sorted((m for m in vals if not is_control(m)), key=lambda m: -vals[m])
    order = ranked + [m for m in vals if is_control(m)]  # the control takes no rank: listed last
    control = control_of(list(reps))
    rows = []
    for i, m in enumerate(order):
        lo, hi = ci.get(m, {}).get(metric, (float("nan"), float("nan")))
        row = {
            "rank": str(i + 1) if i < len(ranked) else "control",
            "method": m,
            metric: vals[m],
            "ci_low": lo,
            "ci_high": hi,
        }
        if i + 1 < len(ranked) and m in reps and order[i + 1] in reps:
            d = paired_difference(reps, m, order[i + 1], metric)
            row.update(gap_to_next_low=d[0], gap_to_next_high=d[1], beats_next=significant(d))
        else:
            row.update(gap_to_next_low=float("nan"), gap_to_next_high=float("nan"), beats_next=False)
        if control is not None and m in reps and m != control:
            d = paired_difference(reps, m, control, metric)
            row.update(minus_control_low=d[0], minus_control_high=d[1], beats_control=significant(d))
        else:
            row.update(minus_control_low=float("nan"), minus_control_high=float("nan"), beats_control=False)
        rows.append(row)
    return pl.DataFrame(rows)


@dataclass
class _Page:
    """What the report accumulates while it walks the settings: HTML pieces and CSV rows."""

    tables: list[str] = field(default_factory=list)
    sections: list[str] = field(default_factory=list)
    bar_rows: list[dict] = field(default_factory=list)
    alpha_rows: list[dict] = field(default_factory=list)
    calib_rows: list[dict] = field(default_factory=list)
    topcount: dict[str, list[int]] = field(default_factory=dict)
    n_settings: int = 0
    uncertainty: dict = field(default_factory=dict)


def _success_table(inp: ReportInputs, plot_dir: Path) -> str:
    rows = [
        {"task": t, "policy": p, "condition": c, "rollouts": len(ep), "success_rate": float(ep["success"].mean())}
        for (t, p, c), ep in inp.episodes.items()
    ]
    success = pl.DataFrame(rows)
    success.write_csv(plot_dir / "success_rate.csv")
    return _table("Success rate (Table success_rate)", success)


def _success_length(ep: pl.DataFrame) -> tuple[float, float] | None:
    """Mean and SE of the step at which successes complete (their length when rollouts stop)."""
    lens = ep.filter(pl.col("success"))["success_step"].to_numpy().astype(float)
    if not len(lens):
        return None
    return float(lens.mean()), float(lens.std(ddof=1) / np.sqrt(len(lens))) if len(lens) > 1 else float("nan")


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


def _setting(inp: ReportInputs, page: _Page, task: str, policy: str, cond: str, sums: dict, fig_dir, pdf_dir) -> None:
    """One (task, policy, condition): significance and CI tables, bars, ranks, score curves."""
    setting = f"{task}-{policy}-{cond}"
    summary = pl.concat([s.filter(pl.col("condition") == cond) for s in sums.values()])
    reps, ci = setting_uncertainty(inp, task, policy, cond)
    page.uncertainty[(task, policy, cond)] = (reps, ci)
    summary = _with_ci(summary, ci)
    page.tables.append(
        _table(
            f"Balanced accuracy with 95 % bootstrap CIs and paired gaps, {setting} "
            f"(beats_next: the gap to the next rank excludes 0; beats_control: the margin "
            f"over the length-only control excludes 0)",
            significance_table(summary, reps, ci),
        )
    )
    page.tables.append(_table(f"Length-robust metrics with 95 % bootstrap CIs, {setting}", _ci_table(summary, ci)))
    sl = _success_length(inp.episodes[(task, policy, cond)])
    figures.barplots(summary, inp.bar_metrics, setting, fig_dir / f"bars-{setting}.png", sl, pdf_dir)
    for r in summary.iter_rows(named=True):
        page.bar_rows.append({"setting": setting, **{k: r[k] for k in ["method", *METRICS]}})
    page.n_settings += 1
    rows = summary.iter_rows(named=True)
    ranks = rank_methods({r["method"]: r["balanced_accuracy"] for r in rows if not is_control(r["method"])})
    for m, rk in ranks.items():
        page.topcount[m][0] += rk == 1
        page.topcount[m][1] += rk <= 3
    page.sections.append(_fig(f"Metrics, {setting}", f"figures/bars-{setting}.png"))
    page.sections.append(_score_curves_figure(inp, task, policy, cond, fig_dir, pdf_dir))


def _alpha_and_calibration_rows(inp: ReportInputs, page: _Page, task: str, policy: str) -> None:
    for m in inp.methods:
        df = inp.eval[(task, policy, m)].filter(
            (pl.col("regime") == ID_ONLY) & (pl.col("modulation") == inp.modulation)
        )
        g = df.group_by("condition", "alpha").agg(pl.col("tpr").mean(), pl.col("tnr").mean()).sort("condition", "alpha")
        page.alpha_rows += [{"task": task, "policy": policy, "method": m, **r} for r in g.iter_rows(named=True)]
        c = (
            df.filter(pl.col("alpha") == inp.alpha)
            .group_by("condition")
            .agg(pl.col("n_mean").mean(), pl.col("n_width").mean())
            .sort("condition")
        )
        if m == inp.methods[0]:
            page.calib_rows += [{"task": task, "policy": policy, **r} for r in c.iter_rows(named=True)]


def _task_policy(inp: ReportInputs, page: _Page, task: str, policy: str, fig_dir: Path, pdf_dir: Path) -> None:
    """Every condition of one (task, policy), then its alpha ablation, calibration studies and
    physical interpretation."""
    sums = {m: summarize(inp.eval[(task, policy, m)], inp.alpha, inp.modulation) for m in inp.methods}
    for cond in inp.conditions:
        _setting(inp, page, task, policy, cond, sums, fig_dir, pdf_dir)
    _alpha_and_calibration_rows(inp, page, task, policy)
    at = pl.DataFrame(page.alpha_rows).filter((pl.col("task") == task) & (pl.col("policy") == policy))
    lead = headline(inp.score_methods)
    figures.alpha_ablation(at, fig_dir / f"alpha-{task}-{policy}.png", highlight=lead, pdf_dir=pdf_dir)
    page.sections.append(
        _fig(f"Alpha ablation, {task}-{policy} ({lead} highlighted)", f"figures/alpha-{task}-{policy}.png")
    )
    if inp.sweep is not None:
        page.tables.append(_calibration_size_section(inp, task, policy, fig_dir, pdf_dir, page.sections))
        page.tables += [
            _recalibration_section(inp, task, policy, cond, fig_dir, pdf_dir, page.sections)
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


def build(inp: ReportInputs, out: Path, claims: dict | None = None) -> dict:
    """Write figures/, plots/, index.html and return metrics.json's content; `claims`
    (reports/claims.json) opens the page."""
    fig_dir, pdf_dir, plot_dir = out / "figures", out / "pdf", out / "plots"
    plot_dir.mkdir(parents=True, exist_ok=True)
    first = claims_section.section(claims, fig_dir, pdf_dir) if claims is not None else ""
    page = _Page(topcount={m: [0, 0] for m in inp.methods})
    page.tables.append(_success_table(inp, plot_dir))
    for task in inp.tasks:
        for policy in inp.policies:
            _task_policy(inp, page, task, policy, fig_dir, pdf_dir)
    pl.DataFrame(page.bar_rows).write_csv(plot_dir / "metrics.csv")
    pl.DataFrame(page.alpha_rows).sort("task", "policy", "method", "condition", "alpha").write_csv(
        plot_dir / "alpha_ablation.csv"
    )
    calib = pl.DataFrame(page.calib_rows)
    page.tables.append(_table("Calibration counts (mean-set and width-set sizes, mean over split seeds)", calib))
    top = pl.DataFrame(
        [{"method": m, "top1": v[0], "top3": v[1], "settings": page.n_settings} for m, v in page.topcount.items()]
    )
    top = top.sort("top1", "top3", descending=True, maintain_order=True)
    page.tables.append(_table("Top-1 / top-3 counts by balanced accuracy", top))
    page.tables.append(LATENCY_NOTE)
    (out / "index.html").write_text(_page(inp, page.tables, page.sections, first))
    return metrics_json(inp, page.uncertainty)


def _calibration_size_section(
    inp: ReportInputs, task: str, policy: str, fig_dir: Path, pdf_dir: Path, sections: list[str]
) -> str:
    """The calibration-size sweep of every method: its figure (appended to `sections`) and table."""
    sw = inp.sweep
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
    summary = summarize_sweep(rows)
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
        f"Calibration-size sweep, {task}-{policy}: TPR and TNR at alpha={inp.alpha} against the number "
        f"of calibration successes (mean over split seeds x draws, with the 2.5-97.5 % range: the spread "
        f"of which successes one calibrates on), and the share of +inf bands (never flags) with its "
        f"Wilson 95 % CI",
        summary,
        folded=True,
    )


def _recalibration_section(
    inp: ReportInputs, task: str, policy: str, cond: str, fig_dir: Path, pdf_dir: Path, sections: list[str]
) -> str:
    """The online-recalibration replay on one shifted condition: figure and table."""
    sw = inp.sweep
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
    if not rows:
        return _table(f"Online recalibration, {task}-{policy}-{cond}", pl.DataFrame())
    summary = summarize_stream(pl.concat(rows), sw.recalibration_bin)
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
        f"Online recalibration, {task}-{policy}-{cond} (alpha={inp.alpha}; rates per bin of successes "
        f"already added, pooled over split seeds, with Wilson 95 % CIs that ignore the dependence "
        f"within a seed's stream)",
        summary.drop("added_from"),
    )


def _with_ci(summary: pl.DataFrame, ci: dict) -> pl.DataFrame:
    """Add <metric>_lo / <metric>_hi (bootstrap CI bounds, NaN where none) to a summary."""
    cols = {}
    for k in CI_METRICS:
        cols[f"{k}_lo"] = [ci.get(m, {}).get(k, (float("nan"),) * 2)[0] for m in summary["method"]]
        cols[f"{k}_hi"] = [ci.get(m, {}).get(k, (float("nan"),) * 2)[1] for m in summary["method"]]
    return summary.with_columns(*[pl.Series(k, v, dtype=pl.Float64) for k, v in cols.items()])


def _ci_table(summary: pl.DataFrame, ci: dict) -> pl.DataFrame:
    rows = []
    for r in summary.iter_rows(named=True):
        row = {"method": r["method"]}
        for k in ("auroc", "time_matched_auroc", "earliness", "twa", "detection_time"):
            row[k] = r[k]
            row[f"{k}_ci"] = f"[{r[f'{k}_lo']:.3f}, {r[f'{k}_hi']:.3f}]"
        rows.append(row)
    return pl.DataFrame(rows)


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
    title = f"{name} ({f['of'][0]} {f['rule'].upper()} {f['of'][1]}, w={f['window']}; fused level)"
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
    return f'<section><h3>{html.escape(title)}</h3><img src="{html.escape(src)}" alt="{html.escape(title)}"></section>'


MISSING_NOTE = (
    "— : no value: a rate with an empty denominator (no failure, or no flag, in that test set), "
    "an interval with too few finite replicates, or a band that was +inf (too few width-set successes)."
)


def _table(title: str, df: pl.DataFrame, folded: bool = False) -> str:
    """A table under its title; `folded` puts a long one inside <details> (its figure stays visible)."""
    if df.is_empty():
        return f"<h2>{html.escape(title)}</h2><p>(empty)</p>"
    head = "".join(f"<th>{html.escape(c)}</th>" for c in df.columns)

    def cell(v):
        if v is None or (isinstance(v, float) and not math.isfinite(v)):
            return DASH
        if isinstance(v, float):
            return f"{v:.3f}"
        return html.escape(str(v))

    body = "".join("<tr>" + "".join(f"<td>{cell(v)}</td>" for v in r) + "</tr>" for r in df.iter_rows())
    table = f"<table><tr>{head}</tr>{body}</table>"
    if folded:
        return f"<details><summary><b>{html.escape(title)}</b> ({df.height} rows)</summary>{table}</details>"
    return f"<h2>{html.escape(title)}</h2>{table}"


def _page(inp: ReportInputs, tables: list[str], sections: list[str], first: str = "") -> str:
    style = (
        "body{font-family:sans-serif;max-width:1200px;margin:auto;padding:1em}img{max-width:100%}"
        "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 6px;font-size:12px}"
    )
    return (
        "<!DOCTYPE html><html><head><meta charset='utf-8'><title>FAIL-Detect report</title>"
        f"<style>{style}</style></head><body><h1>FAIL-Detect report</h1>"
        f"<p>tasks: {', '.join(inp.tasks)}; policies: {', '.join(inp.policies)}; "
        f"conditions: {', '.join(inp.conditions)}; "
        f"main alpha = {inp.alpha}, modulation = {inp.modulation}, ID-only band unless noted.</p>"
        + first
        + f"<h2>Training seed {paths.current_seed()} in detail</h2>"
        + "".join(tables)
        + f"<p><small>{html.escape(MISSING_NOTE)}</small></p>"
        + "<h2>Figures</h2>"
        + "".join(sections)
        + "</body></html>\n"
    )


__all__ = ["ReportInputs", "build", "summarize", "metrics_json"]
