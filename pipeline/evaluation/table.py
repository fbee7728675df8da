"""Decisions and metrics for one method's scores under every split, calibration regime, modulation
and alpha. Pure: polars tables in, polars table (and band dicts) out."""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import polars as pl

from pipeline.calibration.conformal import (
    CurveTransform,
    Threshold,
    band_key,
    constant_band,
    first_exceedance,
    functional_band,
    min_width_set,
    pad_curves,
    step_band,
)
from pipeline.core.config import ConformalConfig
from pipeline.core.errors import PipelineError
from pipeline.core.params import validate
from pipeline.evaluation.metrics import (
    UNDEFINED_NOTE,
    UNDEFINED_WITHOUT_BAND,
    detection_metrics,
    earliness,
    time_matched_auroc,
    twa,
)
from pipeline.scores import get_method
from pipeline.stores.schema import ID_ONLY, REGIMES


def evaluation_params(p: dict) -> tuple[ConformalConfig, str, list[int]]:
    """The conformal config, the main modulation and the split seeds of an evaluating stage,
    checked against each other."""
    cfg = validate(ConformalConfig, p["conformal"], "conformal")
    modulation = p["report"]["main_modulation"]
    if modulation not in cfg.modulations:
        raise PipelineError(
            f"report.main_modulation {modulation!r} is not in conformal.modulations "
            f"(allowed: {', '.join(cfg.modulations)})"
        )
    seeds = p["calibration"]["split_seeds"]
    if not isinstance(seeds, list) or not seeds or len(set(seeds)) != len(seeds):
        raise PipelineError(f"calibration.split_seeds must be a non-empty list of distinct seeds, got {seeds!r}")
    return cfg, modulation, seeds


def curves_by_episode(scores: pl.DataFrame, condition: str) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """episode_id -> (score curve by call, t_env by call)."""
    df = scores.filter(pl.col("condition") == condition).sort("episode_id", "call")
    out = {}
    for (eid,), g in df.group_by(["episode_id"], maintain_order=True):
        out[int(eid)] = (g["score"].to_numpy(), g["t_env"].to_numpy())
    return out


def curve_transform(shape: str, cfg: ConformalConfig) -> CurveTransform:
    """The map score curves go through before a band (conformal.transform, conformal.smooth);
    cumulative scores under a constant threshold are compared as they are."""
    return CurveTransform(cfg.transform, cfg.smooth) if shape == "functional" else CurveTransform()


def calibrate(
    shape: str,
    cal_mean: list[np.ndarray],
    cal_width: list[np.ndarray],
    alphas: np.ndarray,
    modulation: str,
    cfg: ConformalConfig,
    transform: CurveTransform | None = None,
) -> Threshold:
    """The band a threshold shape calls for, from the calibration successes' curves (already
    through `transform`; None: a method's own, `curve_transform`): "constant" on their final
    scores, "peak" on their maxima (FIPER's), "step" per call (FIPER's per-step quantile),
    "functional" FAIL-Detect's band."""
    if shape in ("constant", "peak"):
        pick = (lambda c: c[-1]) if shape == "constant" else np.max
        scores = np.array([pick(c) for c in cal_mean + cal_width if len(c)])
        stat = "final" if shape == "constant" else "max"
        return constant_band(scores, alphas, cfg.quantile, len(cal_mean), stat, transform or CurveTransform())
    if shape == "step":
        curves = [c for c in cal_mean + cal_width if len(c)]
        n_mean = sum(1 for c in cal_mean if len(c))
        return step_band(curves, alphas, cfg.quantile, cfg.min_active, n_mean, transform or CurveTransform())
    if shape == "functional":
        band = functional_band(
            pad_curves(cal_mean),
            pad_curves(cal_width),
            alphas,
            modulation,
            cfg.min_active,
            cfg.quantile,
            cfg.legacy_sign,
            cfg.robust_quantile,
        )
        band.transform = transform or curve_transform(shape, cfg)
        return band
    raise PipelineError(f"unknown threshold kind {shape!r} (known: functional, constant, peak, step)")


def calibrate_and_flag(
    shape: str,
    cal_mean: list[np.ndarray],
    cal_width: list[np.ndarray],
    test: list[np.ndarray],
    alphas: np.ndarray,
    modulation: str,
    cfg: ConformalConfig,
) -> tuple[np.ndarray, Threshold]:
    """First flagged call per test curve per alpha ([n_alpha, N], -1 if never) and the band."""
    tests = pad_curves(test)
    band = calibrate(shape, cal_mean, cal_width, alphas, modulation, cfg)
    return first_exceedance(tests, band.upper_curves(max(tests.shape[1], 1))), band


DECISION_SCHEMA = {
    "method": pl.Utf8,
    "condition": pl.Utf8,
    "regime": pl.Utf8,
    "modulation": pl.Utf8,
    "split_seed": pl.Int64,
    "episode_id": pl.Int64,
    "failed": pl.Boolean,
    "flagged": pl.Boolean,
    "flag_t_env": pl.Float64,
    "length": pl.Int64,
    "max_score": pl.Float64,
    "reference_step": pl.Float64,
}


@dataclass(frozen=True)
class Cell:
    """One (split seed, calibration regime, condition): who calibrates the band and who tests it."""

    seed: int
    regime: str
    cond: str
    cal_cond: str  # the condition the band is calibrated on (id for the ID-only band)
    mean_ids: list[int]
    width_ids: list[int]
    test_ids: list[int]
    failed: np.ndarray
    lengths: np.ndarray
    reference_step: float  # median success step of the calibration successes (earliness)


def cells(splits: pl.DataFrame) -> Iterator[Cell]:
    """Every (split seed, calibration regime, condition) of a split table, in the evaluate tables' order."""
    conditions = splits["condition"].unique(maintain_order=True).to_list()
    for seed in splits["split_seed"].unique(maintain_order=True).to_list():
        for regime in REGIMES:
            sp = splits.filter((pl.col("split_seed") == seed) & (pl.col("regime") == regime))
            for cond in conditions:
                cal_cond = "id" if regime == ID_ONLY else cond
                cal = sp.filter(pl.col("condition") == cal_cond)
                test = sp.filter((pl.col("condition") == cond) & (pl.col("role") == "test"))
                cal_succ = cal.filter(pl.col("role").is_in(["cal_mean", "cal_width"]))["success_step"].to_numpy()
                yield Cell(
                    seed,
                    regime,
                    cond,
                    cal_cond,
                    cal.filter(pl.col("role") == "cal_mean")["episode_id"].to_list(),
                    cal.filter(pl.col("role") == "cal_width")["episode_id"].to_list(),
                    test["episode_id"].to_list(),
                    ~test["success"].to_numpy(),
                    test["length"].to_numpy(),
                    float(np.median(cal_succ)) if len(cal_succ) else float("nan"),
                )


def seen_curves(
    method: str, scores: pl.DataFrame, conditions: list[str], cfg: ConformalConfig
) -> tuple[dict[str, dict[int, np.ndarray]], dict[str, dict[int, np.ndarray]]]:
    """Per condition, episode -> the curve a band sees (through the method's transform), and
    episode -> its t_env per call."""
    tf = curve_transform(get_method(method).threshold, cfg)
    curves = {c: curves_by_episode(scores, c) for c in conditions}
    return (
        {c: {e: tf.apply(v[0]) for e, v in cur.items()} for c, cur in curves.items()},
        {c: {e: v[1] for e, v in cur.items()} for c, cur in curves.items()},
    )


def check_tested(method: str, cell: Cell, curves: dict[str, dict[int, np.ndarray]]) -> None:
    missing = [e for e in cell.test_ids if e not in curves[cell.cond]]
    if missing:
        raise PipelineError(f"{method}: no scores for {len(missing)} {cell.cond} test rollouts (re-run score)")


def metric_rows(
    base: dict,
    alphas: np.ndarray,
    h: np.ndarray,
    first: np.ndarray,
    cell: Cell,
    test_t: list[np.ndarray],
    max_score: np.ndarray,
    matched: dict,
    never: np.ndarray | None = None,
    band_alphas: np.ndarray | None = None,
) -> list[dict]:
    """One row per alpha from each test rollout's first flagged call ([n_alpha, N], -1: never).
    `never` [n_alpha]: where the threshold cannot flag (default: where h is +inf); `band_alphas`:
    the alpha each band was calibrated at (default: alpha; a fusion's components: theirs)."""
    never = ~np.isfinite(h) if never is None else never
    band_alphas = alphas if band_alphas is None else band_alphas
    rows = []
    for i, a in enumerate(alphas):
        flagged = first[i] >= 0
        t_flag = np.array([t[k] if k >= 0 else -1 for t, k in zip(test_t, first[i])], dtype=np.float64)
        m = detection_metrics(flagged, cell.failed, t_flag, max_score)
        m.update(
            matched,
            earliness=earliness(flagged, cell.failed, t_flag, cell.reference_step),
            twa=twa(flagged, cell.failed, t_flag, cell.lengths),
        )
        if never[i]:
            m = undefined_decisions(m, float(band_alphas[i]), base.get("n_width"))
        rows.append({**base, "alpha": float(a), "h": float(h[i]), **m})
    return rows


def undefined_decisions(m: dict, band_alpha: float, n_width: int | None) -> dict:
    """A threshold that cannot flag (a +inf band: too few width-set successes for the alpha it
    was calibrated at, `band_alpha`) makes no decisions: its decision metrics are undefined (NaN),
    not TPR 0 and TNR 1; AUROC and the counts need no threshold and stay."""
    found = "" if n_width is None else f", found {n_width}"
    needed = min_width_set(band_alpha)
    why = f"{UNDEFINED_NOTE} (a band at alpha={band_alpha:g} needs at least {needed} width-set successes{found})"
    out = {k: (float("nan") if k in UNDEFINED_WITHOUT_BAND else v) for k, v in m.items()}
    out["note"] = "; ".join(x for x in [m["note"], why] if x)
    return out


def matched_metrics(curves: list[np.ndarray], cell: Cell) -> dict:
    """The metrics of a cell that need no threshold: time-matched AUROC, the reference step."""
    return {"time_matched_auroc": time_matched_auroc(curves, cell.failed), "reference_step": cell.reference_step}


def no_band_rows(
    base: dict, alphas: np.ndarray, cell: Cell, max_score: np.ndarray, matched: dict, exc: Exception
) -> list[dict]:
    """No decision is possible: decision metrics are NaN; AUROC needs no band."""
    n = len(cell.test_ids)
    m = detection_metrics(np.zeros(n, bool), cell.failed, np.zeros(n), max_score)
    m = {k: (float("nan") if isinstance(v, float) and k != "auroc" else v) for k, v in m.items()}
    m.update(matched, earliness=float("nan"), twa=float("nan"))
    return [{**base, "alpha": float(a), "h": float("nan"), **m, "note": f"no band: {exc}"} for a in alphas]


@dataclass
class Decided:
    """What a detector decided on one cell at one modulation: the first flagged call per test
    rollout per alpha ([n_alpha, N], -1: never), the threshold's h per alpha (NaN where it has
    none), each test rollout's max score, the time-matched metrics, where the threshold cannot
    flag (None: where h is +inf), the bands to keep ({name: band}) and the alpha each band was
    calibrated at (None: alpha; a fusion's components are calibrated at their own)."""

    first: np.ndarray
    h: np.ndarray
    max_score: np.ndarray
    matched: dict
    never: np.ndarray | None
    bands: dict
    band_alphas: np.ndarray | None = None  # the alpha each band was calibrated at (None: alpha)


class Evaluand:
    """One detector under evaluation: a method, or a fusion of two. `evaluate` runs every cell
    of a split table through it and writes the same tables for both."""

    name: str

    def prepare(self, cell: Cell) -> list[np.ndarray]:
        """Check the cell's test rollouts are scored; their t_env per call."""
        raise NotImplementedError

    def no_band(self, cell: Cell) -> tuple[np.ndarray, dict]:
        """(max score per test rollout, time-matched metrics) where no band can be calibrated."""
        raise NotImplementedError

    def flag_cell(self, cell: Cell, modulation: str, alphas: np.ndarray, cfg: ConformalConfig) -> Decided:
        """Calibrate on the cell's calibration successes and decide its test rollouts; raises
        PipelineError where no band can be calibrated."""
        raise NotImplementedError

    def after(self, cell: Cell, modulation: str, decided: Decided) -> None:
        """A hook after each decided cell (a fusion keeps its fused scores)."""


def evaluate(evaluand: Evaluand, splits: pl.DataFrame, cfg: ConformalConfig) -> tuple[pl.DataFrame, dict, pl.DataFrame]:
    """One row per condition x calibration regime x modulation x alpha x split seed; the bands of the
    first split seed that calibrates each (calibration regime, condition, modulation), keyed by `band_key`
    ({name: {key: band}}); and the per-test-rollout decisions at the main alpha (`cfg.alpha`),
    which the report resamples for bootstrap CIs (flagged is False where no band could be
    calibrated)."""
    alphas = np.asarray(cfg.all_alphas())
    main = int(np.argmin(np.abs(alphas - cfg.alpha)))
    rows: list[dict] = []
    bands: dict[str, dict] = {}
    decisions: list[dict] = []
    for cell in cells(splits):
        test_t = evaluand.prepare(cell)
        for modulation in cfg.modulations:
            base = {
                "method": evaluand.name,
                "condition": cell.cond,
                "regime": cell.regime,
                "modulation": modulation,
                "split_seed": cell.seed,
                "n_mean": len(cell.mean_ids),
                "n_width": len(cell.width_ids),
            }
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    d = evaluand.flag_cell(cell, modulation, alphas, cfg)
            except PipelineError as exc:
                max_score, matched = evaluand.no_band(cell)
                rows += no_band_rows(base, alphas, cell, max_score, matched, exc)
                decisions += decision_rows(base, cell, np.full(len(cell.test_ids), -1), test_t, max_score)
                continue
            key = band_key(cell.regime, cell.cond, modulation)
            for name, band in d.bands.items():  # the first split seed with a band: figures, detector
                if key not in bands.get(name, {}) and cell.cond == cell.cal_cond:
                    band.split_seed = int(cell.seed)
                    bands.setdefault(name, {})[key] = band.to_dict()
            decisions += decision_rows(base, cell, d.first[main], test_t, d.max_score)
            rows += metric_rows(
                base, alphas, d.h, d.first, cell, test_t, d.max_score, d.matched, d.never, d.band_alphas
            )
            evaluand.after(cell, modulation, d)
    return pl.DataFrame(rows), bands, pl.DataFrame(decisions, schema=DECISION_SCHEMA)


class MethodEvaluand(Evaluand):
    """A score method: its curves through its transform, its own threshold kind."""

    def __init__(self, method: str, scores: pl.DataFrame, splits: pl.DataFrame, cfg: ConformalConfig):
        self.name = method
        self.kind = get_method(method).threshold
        conditions = splits["condition"].unique(maintain_order=True).to_list()
        self.seen, self.times = seen_curves(method, scores, conditions, cfg)  # what the band sees
        self.raw = {c: curves_by_episode(scores, c) for c in conditions}

    def prepare(self, cell: Cell) -> list[np.ndarray]:
        check_tested(self.name, cell, self.seen)
        curves = [self.raw[cell.cond][e][0] for e in cell.test_ids]
        self.max_score = np.array([np.max(c) if len(c) else np.nan for c in curves])
        self.matched = {
            "time_matched_auroc": time_matched_auroc(curves, cell.failed),
            "reference_step": cell.reference_step,
        }
        return [self.times[cell.cond][e] for e in cell.test_ids]

    def no_band(self, cell: Cell) -> tuple[np.ndarray, dict]:
        return self.max_score, self.matched

    def flag_cell(self, cell: Cell, modulation: str, alphas: np.ndarray, cfg: ConformalConfig) -> Decided:
        seen = self.seen
        first, band = calibrate_and_flag(
            self.kind,
            [seen[cell.cal_cond][e] for e in cell.mean_ids],
            [seen[cell.cal_cond][e] for e in cell.width_ids],
            [seen[cell.cond][e] for e in cell.test_ids],
            alphas,
            modulation,
            cfg,
        )
        return Decided(first, band.h, self.max_score, self.matched, None, {self.name: band})


def evaluate_method(
    method: str, scores: pl.DataFrame, splits: pl.DataFrame, cfg: ConformalConfig
) -> tuple[pl.DataFrame, dict, pl.DataFrame]:
    """`evaluate` of one method; its bands as {band_key: band}."""
    df, bands, decisions = evaluate(MethodEvaluand(method, scores, splits, cfg), splits, cfg)
    return df, bands.get(method, {}), decisions


def decision_rows(
    base: dict, cell: Cell, first: np.ndarray, test_t: list[np.ndarray], max_score: np.ndarray
) -> list[dict]:
    keep = {k: base[k] for k in ("method", "condition", "regime", "modulation", "split_seed")}
    return [
        {
            **keep,
            "episode_id": int(e),
            "failed": bool(f),
            "flagged": bool(k >= 0),
            "flag_t_env": float(t[k]) if k >= 0 else -1.0,
            "length": int(n),
            "max_score": float(ms),
            "reference_step": cell.reference_step,
        }
        for e, f, k, t, n, ms in zip(cell.test_ids, cell.failed, first, test_t, cell.lengths, max_score)
    ]
