"""Matplotlib figures of the report. Each function takes tables/arrays and writes one PNG
(plus a PDF copy); output bytes are deterministic (no timestamps, fixed metadata)."""

from __future__ import annotations

import math
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import polars as pl  # noqa: E402

from pipeline.report.ranking import family_sizes, ordered_methods, top_colors  # noqa: E402

os.environ.setdefault("SOURCE_DATE_EPOCH", "0")
plt.rcParams.update({"svg.hashsalt": "fail-detect", "font.size": 8, "figure.dpi": 100})
LABELS = {
    "balanced_accuracy": "balanced acc.",
    "weighted_accuracy": "weighted acc.",
    "tpr": "TPR",
    "tnr": "TNR",
    "detection_time": "detection time (env steps)",
    "time_matched_auroc": "time-matched AUROC",
    "earliness": "earliness",
    "twa": "TWA",
    "auroc": "AUROC",
}


def save(fig, png: Path, pdf_dir: Path | None = None) -> None:
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, metadata={"Software": None}, bbox_inches="tight")
    if pdf_dir is not None:
        pdf_dir.mkdir(parents=True, exist_ok=True)
        fig.savefig(
            pdf_dir / (png.stem + ".pdf"),
            metadata={"CreationDate": None, "ModDate": None, "Producer": None, "Creator": None},
            bbox_inches="tight",
        )
    plt.close(fig)


def score_curves(
    curves: dict[str, list[tuple[np.ndarray, np.ndarray, bool]]],
    uppers: dict[str, np.ndarray | None],
    title: str,
    png: Path,
    pdf_dir: Path | None = None,
    labels: dict[str, str] | None = None,
    titles: dict[str, str] | None = None,
) -> None:
    """curves[method] = [(t_env, score, failed), ...]; uppers[method] = the threshold by call (one
    value for a constant threshold); labels[method] names the threshold in the legend and
    titles[method] is the panel title (both default to the band and the method name)."""
    labels, titles = labels or {}, titles or {}
    methods = ordered_methods(list(curves))
    cols = 3
    rows = math.ceil(len(methods) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.3 * cols, 2.3 * rows), squeeze=False)
    for ax, m in zip(axes.flat, methods):
        for t, s, failed in curves[m]:
            ax.plot(t, s, color="tab:red" if failed else "tab:blue", alpha=0.5, lw=0.8)
        up = uppers.get(m)
        if up is not None and len(up):
            kmax = max((len(t) for t, _, _ in curves[m]), default=len(up))
            tt = max(curves[m], key=lambda c: len(c[0]))[0] if curves[m] else np.arange(len(up))
            upk = np.concatenate([up, np.full(max(0, kmax - len(up)), up[-1])])[:kmax]
            ax.plot(tt[: len(upk)], upk, color="black", lw=1.5, ls="--", label=labels.get(m, "CP band"))
            ax.legend(loc="upper left", fontsize=6)
        ax.set_title(titles.get(m, m))
        ax.set_xlabel("env step")
    for ax in list(axes.flat)[len(methods) :]:
        ax.axis("off")
    fig.suptitle(f"{title}: test rollouts (red = failure, blue = success)")
    fig.tight_layout()
    save(fig, png, pdf_dir)


def barplots(
    summary: pl.DataFrame,
    metrics: list[str],
    title: str,
    png: Path,
    success_len: tuple[float, float] | None,
    pdf_dir: Path | None = None,
) -> None:
    """summary: one row per method with <metric> and either <metric>_lo/_hi (bootstrap CI, drawn
    as error bars) or <metric>_se columns."""
    methods = ordered_methods(summary["method"].to_list())
    fig, axes = plt.subplots(1, len(metrics), figsize=(3.0 * len(metrics), 2.6), squeeze=False)
    for ax, metric in zip(axes[0], metrics):
        vals = {r["method"]: r[metric] for r in summary.iter_rows(named=True)}
        colors = top_colors(vals, higher_is_better=metric != "detection_time")
        x = np.arange(len(methods))
        y = [vals[m] if vals[m] is not None and np.isfinite(vals[m]) else 0.0 for m in methods]
        if f"{metric}_lo" in summary.columns:
            rows = {r["method"]: r for r in summary.iter_rows(named=True)}

            def gap(m, side, rows=rows, metric=metric, y=y):
                b = rows[m][f"{metric}_{side}"]
                return abs(b - y[methods.index(m)]) if b is not None and np.isfinite(b) else 0.0

            e = np.array([[gap(m, "lo") for m in methods], [gap(m, "hi") for m in methods]])
        else:
            ses = {r["method"]: r[f"{metric}_se"] for r in summary.iter_rows(named=True)}
            e = [ses[m] if ses[m] is not None and np.isfinite(ses[m]) else 0.0 for m in methods]
        ax.bar(x, y, yerr=e, color=[colors[m] for m in methods], edgecolor="black", lw=0.5, capsize=2)
        ax.set_xticks(x, methods, rotation=70)
        ax.set_title(LABELS.get(metric, metric))
        if metric == "detection_time" and success_len is not None:
            mean, se = success_len
            ax.axhline(mean, color="black", ls="--", lw=1)
            if np.isfinite(se):
                ax.axhspan(mean - se, mean + se, color="grey", alpha=0.2)
        elif metric != "detection_time":
            ax.set_ylim(0, 1.05)
        bounds = np.cumsum(family_sizes(methods))[:-1]
        for b in bounds:
            ax.axvline(b - 0.5, color="grey", lw=0.5)
    bars = "95 % bootstrap CI over test rollouts" if f"{metrics[0]}_lo" in summary.columns else "SE over split seeds"
    fig.suptitle(title + f"  (top-1/2/3: red/cyan/green; error bars: {bars})")
    fig.tight_layout()
    save(fig, png, pdf_dir)


def alpha_ablation(table: pl.DataFrame, png: Path, highlight: str | None = None, pdf_dir: Path | None = None) -> None:
    """table rows: method, condition, alpha, tpr, tnr (means over split seeds)."""
    conds = table["condition"].unique(maintain_order=True).to_list()
    fig, axes = plt.subplots(1, len(conds), figsize=(4 * len(conds), 3), squeeze=False)
    for ax, cond in zip(axes[0], conds):
        for m in ordered_methods(table["method"].unique().to_list()):
            g = table.filter((pl.col("condition") == cond) & (pl.col("method") == m)).sort("alpha")
            lw, al = (2.0, 1.0) if m == highlight else (0.8, 0.4)
            ax.plot(g["alpha"], g["tpr"], "-o", ms=2, lw=lw, alpha=al, label=f"{m} TPR" if m == highlight else None)
            ax.plot(g["alpha"], g["tnr"], "--s", ms=2, lw=lw, alpha=al, label=f"{m} TNR" if m == highlight else None)
        a = np.sort(table["alpha"].unique().to_numpy())
        ax.plot(a, 1 - a, color="black", lw=0.8, ls=":", label="1 - alpha")
        ax.set_xlabel("alpha")
        ax.set_title(f"{cond}: TPR (solid) / TNR (dashed)")
        ax.legend(fontsize=6)
    fig.tight_layout()
    save(fig, png, pdf_dir)


def calibration_size(summary: pl.DataFrame, title: str, png: Path, pdf_dir: Path | None = None) -> None:
    """summary rows (pipeline/evaluation/calibration_size.py): method, condition, size, n_cal, tpr/tnr with
    _lo/_hi ranges, infinite_share. One column per condition: TPR, TNR and the share of +inf
    bands against the number of calibration successes."""
    conds = summary["condition"].unique(maintain_order=True).to_list()
    sizes = summary["size"].unique(maintain_order=True).to_list()
    fig, axes = plt.subplots(3, len(conds), figsize=(4 * len(conds), 7), squeeze=False, sharex=True)
    methods = ordered_methods(summary["method"].unique().to_list())
    for j, cond in enumerate(conds):
        for k, m in enumerate(methods):
            g = summary.filter((pl.col("condition") == cond) & (pl.col("method") == m))
            x = np.array([sizes.index(v) for v in g["size"]], dtype=float) + (k - len(methods) / 2) * 0.03
            for i, metric in enumerate(("tpr", "tnr")):
                y = g[metric].to_numpy()
                err = np.vstack([y - g[f"{metric}_lo"].to_numpy(), g[f"{metric}_hi"].to_numpy() - y])
                axes[i, j].errorbar(x, y, yerr=np.clip(err, 0, None), fmt="-o", ms=2, lw=0.8, capsize=1.5, label=m)
            axes[2, j].plot(x, g["infinite_share"].to_numpy(), "-o", ms=2, lw=0.8, label=m)
        for i, lab in enumerate(("TPR", "TNR", "share of +inf bands")):
            axes[i, j].set_ylabel(lab)
            axes[i, j].set_ylim(-0.05, 1.05)
        axes[0, j].set_title(f"{title}: {cond} test rollouts")
        axes[2, j].set_xticks(range(len(sizes)), sizes)
        axes[2, j].set_xlabel("calibration successes (mean + width set)")
    axes[0, -1].legend(fontsize=5, ncol=2)
    fig.tight_layout()
    save(fig, png, pdf_dir)


def recalibration(summary: pl.DataFrame, title: str, alpha: float, png: Path, pdf_dir: Path | None = None) -> None:
    """summary rows (pipeline/evaluation/recalibration.py): method, added_from, fpr/tpr with _lo/_hi. The
    false-alarm rate on shifted successes and the detection rate on failures against the
    number of shifted successes already added to the width set."""
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.2), squeeze=False)
    for m in ordered_methods(summary["method"].unique().to_list()):
        g = summary.filter(pl.col("method") == m).sort("added_from")
        for ax, metric in zip(axes[0], ("fpr", "tpr")):
            ax.plot(g["added_from"], g[metric], "-o", ms=2, lw=0.8, label=m)
    axes[0, 0].axhline(alpha, color="black", lw=0.8, ls=":", label="alpha")
    for ax, lab in zip(axes[0], ("false alarms on successes (FPR)", "detected failures (TPR)")):
        ax.set_xlabel("shifted successes added before the episode")
        ax.set_ylabel(lab)
        ax.set_ylim(-0.05, 1.05)
    axes[0, 0].set_title(f"{title}: online recalibration")
    axes[0, 1].legend(fontsize=5, ncol=2)
    fig.tight_layout()
    save(fig, png, pdf_dir)


def physical(examples: list[dict], png: Path, pdf_dir: Path | None = None) -> None:
    """examples: dicts with t_env, score, upper, flag_index, frame (the figure camera's image), camera, title."""
    n = max(1, len(examples))
    fig, axes = plt.subplots(2, n, figsize=(3.2 * n, 5), squeeze=False)
    for i, ex in enumerate(examples):
        ax = axes[0, i]
        ax.plot(ex["t_env"], ex["score"], color="tab:red")
        if ex["upper"] is not None:
            up = ex["upper"][: len(ex["t_env"])]
            ax.plot(ex["t_env"][: len(up)], up, "k--", lw=1)
        k = ex["flag_index"]
        if k >= 0:
            ax.axvline(ex["t_env"][k], color="black", lw=1)
        ax.set_title(ex["title"])
        ax.set_xlabel("env step")
        axes[1, i].imshow(ex["frame"])
        axes[1, i].set_title(f"{ex['camera']} at t={ex['t_env'][k] if k >= 0 else ex['t_env'][-1]}")
        axes[1, i].axis("off")
    if not examples:
        axes[0, 0].text(0.5, 0.5, "no detected failure with stored frames", ha="center")
        axes[0, 0].axis("off")
        axes[1, 0].axis("off")
    fig.tight_layout()
    save(fig, png, pdf_dir)
