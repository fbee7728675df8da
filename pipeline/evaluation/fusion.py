"""Decisions and metrics of one fusion (pipeline/calibration/fusion.py) over every split, band kind,
modulation and alpha, in the same tables the evaluate stage writes for a method. Pure:
polars tables in, polars tables (and band dicts) out."""

from __future__ import annotations

import warnings

import numpy as np
import polars as pl

from pipeline.calibration.conformal import band_key, pad_curves
from pipeline.calibration.fusion import (
    component_alpha,
    conformal_level,
    exceedances,
    first_true,
    fuse,
    fused_score,
    windowed,
)
from pipeline.core.errors import PipelineError
from pipeline.core.schema import ConformalConfig, FusionConfig
from pipeline.evaluation.metrics import time_matched_auroc
from pipeline.evaluation.table import (
    DECISION_SCHEMA,
    calibrate,
    cells,
    check_tested,
    decision_rows,
    metric_rows,
    no_band_rows,
    seen_curves,
)
from pipeline.scores import get_method

FUSED_SCORES_SCHEMA = {
    "split_seed": pl.Int64,
    "episode_id": pl.Int64,
    "condition": pl.Utf8,
    "call": pl.Int64,
    "t_env": pl.Int64,
    "score": pl.Float64,
}


def evaluate_fusion(
    fusion: FusionConfig,
    scores: dict[str, pl.DataFrame],
    splits: pl.DataFrame,
    cfg: ConformalConfig,
    main_modulation: str,
) -> tuple[pl.DataFrame, dict, pl.DataFrame, pl.DataFrame]:
    """The fusion's evaluation rows (as `evaluate_method`'s; `h` is NaN, the note says where a
    component's band is +inf), its components' bands ({method: {band_key: band}}, calibrated
    at the components' alphas, of the first split seed that calibrates both), the decisions at
    the main alpha, and the fused per-call scores of the ID-only band's test rollouts at
    `main_modulation`, per split seed (the report's AUROC CIs and figures read them)."""
    a, b = fusion.of
    alphas = np.asarray(cfg.all_alphas())
    comp = np.array([component_alpha(x, fusion.rule) for x in alphas])
    main = int(np.argmin(np.abs(alphas - cfg.alpha)))
    conditions = splits["condition"].unique(maintain_order=True).to_list()
    seen = {m: seen_curves(m, scores[m], conditions, cfg) for m in fusion.of}
    kinds = {m: get_method(m).threshold for m in fusion.of}
    rows, bands, decisions, fused_rows = [], {m: {} for m in fusion.of}, [], []
    for cell in cells(splits):
        for m in fusion.of:
            check_tested(m, cell, seen[m][0])
        test_t = [seen[a][1][cell.cond][e] for e in cell.test_ids]
        tests = {m: pad_curves([seen[m][0][cell.cond][e] for e in cell.test_ids]) for m in fusion.of}
        if [len(seen[a][0][cell.cond][e]) for e in cell.test_ids] != [
            len(seen[b][0][cell.cond][e]) for e in cell.test_ids
        ]:
            raise PipelineError(
                f"{fusion.name}: {a} and {b} have different numbers of calls for the same {cell.cond} "
                f"rollouts; re-run score for both"
            )
        lengths = [len(t) for t in test_t]
        for modulation in cfg.modulations:
            base = {
                "method": fusion.name,
                "condition": cell.cond,
                "band": cell.band_kind,
                "modulation": modulation,
                "split_seed": cell.seed,
                "n_mean": len(cell.mean_ids),
                "n_width": len(cell.width_ids),
            }
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    fitted = {
                        m: calibrate(
                            kinds[m],
                            [seen[m][0][cell.cal_cond][e] for e in cell.mean_ids],
                            [seen[m][0][cell.cal_cond][e] for e in cell.width_ids],
                            comp,
                            modulation,
                            cfg,
                        )
                        for m in fusion.of
                    }
            except PipelineError as exc:
                empty = np.full(len(cell.test_ids), np.nan)
                rows += no_band_rows(
                    base,
                    alphas,
                    cell,
                    empty,
                    {"time_matched_auroc": float("nan"), "reference_step": cell.reference_step},
                    exc,
                )
                decisions += decision_rows(base, cell, np.full(len(cell.test_ids), -1), test_t, empty)
                continue
            fired = fuse(
                windowed(exceedances(tests[a], fitted[a]), fusion.window),
                windowed(exceedances(tests[b], fitted[b]), fusion.window),
                fusion.rule,
            )
            first = first_true(fired)
            level = fused_score(
                conformal_level(tests[a], fitted[a], comp[main]),
                conformal_level(tests[b], fitted[b], comp[main]),
                fusion.rule,
                fusion.window,
            )
            curves = [row[:n] for row, n in zip(level, lengths)]
            max_score = np.array([np.max(c) if len(c) else np.nan for c in curves])
            matched = {
                "time_matched_auroc": time_matched_auroc(curves, cell.failed),
                "reference_step": cell.reference_step,
            }
            inf = {m: ~np.isfinite(fitted[m].h) for m in fusion.of}
            never = (inf[a] | inf[b]) if fusion.rule == "and" else (inf[a] & inf[b])
            rows += metric_rows(
                base, alphas, np.full(len(alphas), np.nan), first, cell, test_t, max_score, matched, never
            )
            decisions += decision_rows(base, cell, first[main], test_t, max_score)
            key = band_key(cell.band_kind, cell.cond, modulation)
            if key not in bands[a] and cell.cond == cell.cal_cond:
                for m in fusion.of:
                    fitted[m].split_seed = int(cell.seed)
                    bands[m][key] = fitted[m].to_dict()
            if cell.band_kind == "id_only" and modulation == main_modulation:
                fused_rows += [
                    {
                        "split_seed": int(cell.seed),
                        "episode_id": int(e),
                        "condition": cell.cond,
                        "call": k,
                        "t_env": int(t[k]),
                        "score": float(c[k]),
                    }
                    for e, c, t in zip(cell.test_ids, curves, test_t)
                    for k in range(len(c))
                ]
    meta = {
        "rule": fusion.rule,
        "window": fusion.window,
        "of": list(fusion.of),
        "component_alphas": dict(zip(map(str, alphas.tolist()), comp.tolist())),
    }
    return (
        pl.DataFrame(rows),
        {"fusion": meta, **bands},
        pl.DataFrame(decisions, schema=DECISION_SCHEMA),
        pl.DataFrame(fused_rows, schema=FUSED_SCORES_SCHEMA),
    )
