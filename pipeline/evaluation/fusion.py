"""Decisions and metrics of one fusion (pipeline/calibration/fusion.py, combination.py) over every
split, calibration regime, modulation and alpha, in the same tables the evaluate stage writes for
a method. Pure: polars tables in, polars tables (and band dicts) out."""

from __future__ import annotations

import numpy as np
import polars as pl

from pipeline.calibration.combination import combine_curves, fit_standardizer
from pipeline.calibration.conformal import CurveTransform, first_exceedance, pad_curves
from pipeline.calibration.fusion import (
    combine,
    component_alpha,
    conformal_level,
    exceedances,
    first_true,
    fuse,
    fused_score,
    normalised,
    windowed,
)
from pipeline.core.config import ConformalConfig, FusionConfig
from pipeline.core.errors import PipelineError
from pipeline.evaluation.metrics import time_matched_auroc
from pipeline.evaluation.table import (
    Cell,
    Decided,
    Evaluand,
    calibrate,
    check_tested,
    curve_transform,
    curves_by_episode,
    evaluate,
    seen_curves,
)
from pipeline.scores import get_method
from pipeline.stores.schema import ID_ONLY

FUSED_SCORES_SCHEMA = {
    "split_seed": pl.Int64,
    "episode_id": pl.Int64,
    "condition": pl.Utf8,
    "call": pl.Int64,
    "t_env": pl.Int64,
    "score": pl.Float64,
}


def fiper_curves(
    scores: pl.DataFrame, conditions: list[str], window: int
) -> tuple[dict[str, dict[int, np.ndarray]], dict[str, dict[int, np.ndarray]]]:
    """As `seen_curves`, for FIPER's style: each raw score curve's moving sum over `window` calls."""
    tf = fiper_transform(window)
    curves = {c: curves_by_episode(scores, c) for c in conditions}
    return (
        {c: {e: tf.apply(v[0]) for e, v in cur.items()} for c, cur in curves.items()},
        {c: {e: v[1] for e, v in cur.items()} for c, cur in curves.items()},
    )


def fiper_transform(window: int) -> CurveTransform:
    """FIPER's windowing of a raw score: the sum over the last `window` calls."""
    return CurveTransform("none", window, "sum")


class FusionEvaluand(Evaluand):
    """The methods' bands, each at the component alpha of the fusion's rule, combined in the
    fusion's style (pipeline/calibration/fusion.py); the fused score is what AUROC reads. Style
    `combined` standardizes and combines the curves first, then calibrates one band
    (pipeline/calibration/combination.py)."""

    def __init__(
        self,
        fusion: FusionConfig,
        scores: dict[str, pl.DataFrame],
        splits: pl.DataFrame,
        cfg: ConformalConfig,
        main_modulation: str,
    ):
        self.fusion, self.name, self.main_modulation = fusion, fusion.name, main_modulation
        assert fusion.of is not None  # load_fusions fills in every method
        self.of = list(fusion.of)
        alphas = np.asarray(cfg.all_alphas())
        self.comp = np.array([component_alpha(x, fusion.rule, len(self.of)) for x in alphas])
        self.main = int(np.argmin(np.abs(alphas - cfg.alpha)))
        self.alpha = float(cfg.alpha)
        conditions = splits["condition"].unique(maintain_order=True).to_list()
        self.fiper = fusion.style == "fiper"
        self.kinds: dict[str, str]
        if self.fiper:
            assert fusion.threshold is not None  # FusionSpec requires it of the fiper style
            self.seen = {m: fiper_curves(scores[m], conditions, fusion.window) for m in self.of}
            self.kinds = {m: fusion.threshold for m in self.of}
            self.transform: CurveTransform | None = fiper_transform(fusion.window)
        else:
            self.seen = {m: seen_curves(m, scores[m], conditions, cfg) for m in self.of}
            self.kinds = {m: get_method(m).threshold for m in self.of}
            self.transform = None  # each method's own
        self.transforms = {m: curve_transform(get_method(m).threshold, cfg) for m in self.of}
        self.fused_rows: list[dict] = []

    def prepare(self, cell: Cell) -> list[np.ndarray]:
        a = self.of[0]
        curves = {m: self.seen[m][0][cell.cond] for m in self.of}
        for m in self.of:
            check_tested(m, cell, self.seen[m][0])
            if [len(curves[a][e]) for e in cell.test_ids] != [len(curves[m][e]) for e in cell.test_ids]:
                raise PipelineError(
                    f"{self.name}: {a} and {m} have different numbers of calls for the same {cell.cond} "
                    f"rollouts; re-run score for both"
                )
        self.tests = {m: pad_curves([curves[m][e] for e in cell.test_ids]) for m in self.of}
        self.test_t = [self.seen[a][1][cell.cond][e] for e in cell.test_ids]
        return self.test_t

    def no_band(self, cell: Cell) -> tuple[np.ndarray, dict]:
        nan = {"time_matched_auroc": float("nan"), "reference_step": cell.reference_step}
        return np.full(len(cell.test_ids), np.nan), nan

    def flag_cell(self, cell: Cell, modulation: str, alphas: np.ndarray, cfg: ConformalConfig) -> Decided:
        if self.fusion.style == "combined":
            return self._combined(cell, modulation, alphas, cfg)
        f, tests = self.fusion, self.tests
        fitted = {
            m: calibrate(
                self.kinds[m],
                [self.seen[m][0][cell.cal_cond][e] for e in cell.mean_ids],
                [self.seen[m][0][cell.cal_cond][e] for e in cell.width_ids],
                self.comp,
                modulation,
                cfg,
                self.transform,
            )
            for m in self.of
        }
        if self.fiper:  # the windows are in the curves: a method fires where its sum exceeds, at that call
            a, b = self.of
            fired = fuse([exceedances(tests[m], fitted[m]) for m in self.of], f.rule)
            level = combine(self._normalised(tests[a], fitted[a]), self._normalised(tests[b], fitted[b]), f.rule)
        else:
            fired = fuse([windowed(exceedances(tests[m], fitted[m]), f.window) for m in self.of], f.rule)
            level = fused_score(
                [conformal_level(tests[m], fitted[m], self.comp[self.main]) for m in self.of], f.rule, f.window
            )
        max_score, matched = self._scored(level, cell)
        inf = np.stack([~np.isfinite(fitted[m].h) for m in self.of])
        never = inf.any(0) if f.rule == "and" else inf.all(0)
        return Decided(first_true(fired), np.full(len(alphas), np.nan), max_score, matched, never, fitted, self.comp)

    def _scored(self, level: np.ndarray, cell: Cell) -> tuple[np.ndarray, dict]:
        """Keep the fused per-call scores of the cell's test rollouts; their max and AUROC."""
        self.curves = [row[: len(t)] for row, t in zip(level, self.test_t)]
        max_score = np.array([np.max(c) if len(c) else np.nan for c in self.curves])
        matched = {
            "time_matched_auroc": time_matched_auroc(self.curves, cell.failed),
            "reference_step": cell.reference_step,
        }
        return max_score, matched

    def _combined(self, cell: Cell, modulation: str, alphas: np.ndarray, cfg: ConformalConfig) -> Decided:
        """Standardize each component on the mean set, combine, and calibrate the combined
        curves as one score by the functional band (pipeline/calibration/combination.py)."""
        f, seen = self.fusion, {m: self.seen[m][0] for m in self.of}
        assert f.standardize is not None  # FusionConfig requires it of the combined style
        std = {
            m: fit_standardizer(
                pad_curves([seen[m][cell.cal_cond][e] for e in cell.mean_ids]),
                f.standardize,
                self.alpha,
                cfg.min_active,
                cfg.robust_quantile,
                cfg.legacy_sign,
                self.transforms[m],
            )
            for m in self.of
        }

        def combined(ids: list[int], cond: str) -> list[np.ndarray]:
            curves = combine_curves([std[m].z(pad_curves([seen[m][cond][e] for e in ids])) for m in self.of], f.rule)
            return [row[: len(seen[self.of[0]][cond][e])] for row, e in zip(curves, ids)]

        band = calibrate(
            "functional",
            combined(cell.mean_ids, cell.cal_cond),
            combined(cell.width_ids, cell.cal_cond),
            alphas,
            modulation,
            cfg,
            CurveTransform(),
        )
        level = pad_curves(combined(cell.test_ids, cell.cond))
        first = first_exceedance(level, band.upper_curves(max(level.shape[1], 1)))
        max_score, matched = self._scored(level, cell)
        return Decided(first, band.h, max_score, matched, None, {**std, self.name: band})

    def _normalised(self, curves: np.ndarray, band) -> np.ndarray:
        """[N, K] windowed curves over the band's upper curve at the main component alpha."""
        upper = band.upper_curves(max(curves.shape[1], 1))[self.main, : curves.shape[1]]
        return normalised(curves, upper[None, :])

    def after(self, cell: Cell, modulation: str, decided: Decided) -> None:
        if cell.regime != ID_ONLY or modulation != self.main_modulation:
            return
        self.fused_rows += [
            {
                "split_seed": int(cell.seed),
                "episode_id": int(e),
                "condition": cell.cond,
                "call": k,
                "t_env": int(t[k]),
                "score": float(c[k]),
            }
            for e, c, t in zip(cell.test_ids, self.curves, self.test_t)
            for k in range(len(c))
        ]


def evaluate_fusion(
    fusion: FusionConfig,
    scores: dict[str, pl.DataFrame],
    splits: pl.DataFrame,
    cfg: ConformalConfig,
    main_modulation: str,
) -> tuple[pl.DataFrame, dict, pl.DataFrame, pl.DataFrame]:
    """The fusion's evaluation rows (as `evaluate_method`'s; `h` is NaN, the note says where a
    component's band is +inf; a combined statistic's own h), its components' bands ({method:
    {band_key: band}}, calibrated at the components' alphas, of the first split seed that
    calibrates every one; style combined: the components' standardizers and, under the
    fusion's name, the combined statistic's band), the decisions at
    the main alpha, and the fused per-call scores of the ID-only band's test rollouts at
    `main_modulation`, per split seed (the report's AUROC CIs and figures read them)."""
    evaluand = FusionEvaluand(fusion, scores, splits, cfg, main_modulation)
    df, bands, decisions = evaluate(evaluand, splits, cfg)
    alphas = np.asarray(cfg.all_alphas())
    meta: dict[str, object] = {
        "rule": fusion.rule,
        "window": fusion.window,
        "style": fusion.style,
        "threshold": fusion.threshold,
        "of": evaluand.of,
        "component_alphas": dict(zip(map(str, alphas.tolist()), evaluand.comp.tolist())),
    }
    own: dict[str, dict] = {}
    if fusion.style == "combined":  # (the other styles' bands files keep their bytes)
        meta["standardize"] = fusion.standardize
        own = {fusion.name: bands.get(fusion.name, {})}
    return (
        df,
        {"fusion": meta, **{m: bands.get(m, {}) for m in evaluand.of}, **own},
        decisions,
        pl.DataFrame(evaluand.fused_rows, schema=FUSED_SCORES_SCHEMA),
    )
