"""One method's or one fusion's evaluation, from its stored inputs to its written outputs: load
the scores, splits and score models, compute the table, bands and decisions
(`table.evaluate_method`, `fusion.evaluate_fusion`), build the runtime detector and write
everything through `outputs`. The `evaluate` and `evaluate-fusion` commands run one each; the
`evaluate-all` stage runs every one of a training seed in one process, with the same bytes."""

from __future__ import annotations

import polars as pl

from pipeline.calibration.combination import Standardizer
from pipeline.calibration.conformal import band_from_dict, band_key, min_width_set
from pipeline.calibration.fusion import component_alpha, fusion_named
from pipeline.core import paths
from pipeline.core.config import FusionConfig
from pipeline.core.progress import console
from pipeline.detector.export import DETECTOR_REGIME, build_detector, detector_meta, policy_record
from pipeline.detector.fused import FUSION_FILE, FusedDetector
from pipeline.detector.single import META_FILE
from pipeline.evaluation.fusion import evaluate_fusion
from pipeline.evaluation.outputs import print_summary, write_detector, write_evaluation
from pipeline.evaluation.ranking import fusions_of
from pipeline.evaluation.table import evaluate_method, evaluation_params
from pipeline.scores.base import ScoreMethod
from pipeline.stores.tables import check_scored, check_split_seeds, load_scores, load_splits


def uncalibrated_reason(df: pl.DataFrame, alpha: float, modulation: str) -> str:
    """Why no split seed gave an ID-only band: the calibration counts of each split seed."""
    rows = df.filter(
        (pl.col("regime") == DETECTOR_REGIME)
        & (pl.col("condition") == "id")
        & (pl.col("modulation") == modulation)
        & (pl.col("alpha") == alpha)
    ).sort("split_seed")
    counts = ", ".join(
        f"seed {r['split_seed']}: {r['n_mean']} mean-set / {r['n_width']} width-set" for r in rows.iter_rows(named=True)
    )
    return (
        f"too few calibration successes for alpha={alpha:g}: a band needs at least 1 mean-set and "
        f"{min_width_set(alpha)} width-set successes; found {counts or 'no split seeds'}"
    )


def method_run(task: str, policy: str, method: str, p: dict) -> None:
    """Validate everything, compute, then write: an error leaves every previous output in place.
    The one documented degraded case, too few calibration successes, exports an "unavailable"
    detector whose message gives the counts (FailureDetector.load raises it). `p`: the
    evaluation's params (conformal, calibration.split_seeds, report.main_modulation)."""
    cfg, modulation, seeds = evaluation_params(p)
    prec = policy_record(task, policy)  # the detector's policy must exist and load
    model = ScoreMethod.load(paths.score_model(task, policy, method))
    scores = load_scores(paths.scores(task, policy, method))
    splits = load_splits(paths.splits(task, policy))
    check_scored(scores, splits, paths.scores(task, policy, method))
    check_split_seeds(splits, seeds)
    df, bands, decisions = evaluate_method(method, scores, splits, cfg)
    df = df.with_columns(pl.lit(task).alias("task"), pl.lit(policy).alias("policy"))
    key = band_key(DETECTOR_REGIME, "id", modulation)
    det = build_detector(task, policy, model, bands[key], cfg.alpha, modulation, prec) if key in bands else None
    write_evaluation(task, policy, method, df, bands, decisions)
    reason = uncalibrated_reason(df, cfg.alpha, modulation) if det is None else ""
    write_detector(task, policy, method, det, META_FILE, reason)
    if det is not None:
        console.print(
            f"[green]detector at alpha={cfg.alpha:g} (h={det.meta['calibration']['h']}) -> "
            f"{paths.detector(task, policy, method)}"
        )
        if not det.meta["finite"]:
            console.print(
                f"[yellow]warning: the exported threshold is +inf somewhere (too few width-set successes "
                f"for alpha={cfg.alpha:g}: {uncalibrated_reason(df, cfg.alpha, modulation)})"
            )
    print_summary(df, f"{task}-{policy}-{method}", cfg.alpha, modulation)


def fusion_run(task: str, policy: str, fusion: str, p: dict) -> None:
    """Validate everything, compute, then write (an error leaves earlier outputs in place). `p`:
    the evaluation's params plus `methods` and `fusions`."""
    f = fusion_named(fusions_of(p), fusion)
    assert f.of is not None  # fusions_of fills in every method
    cfg, modulation, seeds = evaluation_params(p)
    prec = policy_record(task, policy)
    models = {m: ScoreMethod.load(paths.score_model(task, policy, m)) for m in f.of}
    splits = load_splits(paths.splits(task, policy))
    check_split_seeds(splits, seeds)
    scores = {}
    for m in f.of:
        scores[m] = load_scores(paths.scores(task, policy, m))
        check_scored(scores[m], splits, paths.scores(task, policy, m))
    df, bands, decisions, fused = evaluate_fusion(f, scores, splits, cfg, modulation)
    df = df.with_columns(pl.lit(task).alias("task"), pl.lit(policy).alias("policy"))
    alpha_c = component_alpha(cfg.alpha, f.rule, len(f.of))
    det = _detector(task, policy, f, models, bands, cfg.alpha, alpha_c, modulation, prec)
    write_evaluation(task, policy, f.name, df, bands, decisions, {paths.fused_scores(task, policy, f.name): fused})
    reason = f"no split seed calibrated every one of {', '.join(f.of)} at alpha={alpha_c:g} (see their warnings)"
    write_detector(task, policy, f.name, det, FUSION_FILE, reason)
    if det is not None:
        how = (
            f"{f.rule} of the standardized ({f.standardize}) scores, calibrated as one at alpha={cfg.alpha:g}"
            if f.style == "combined"
            else f"{f.rule}, {f.style} window {f.window}; each at alpha={alpha_c:g}"
        )
        console.print(f"[green]{f.name} ({len(f.of)} methods: {how}) -> {paths.detector(task, policy, f.name)}")
    print_summary(df, f"{task}-{policy}-{f.name}", cfg.alpha, modulation)


def _detector(
    task: str,
    policy: str,
    f: FusionConfig,
    models: dict[str, ScoreMethod],
    bands: dict,
    alpha: float,
    alpha_c: float,
    modulation: str,
    prec: dict,
) -> FusedDetector | None:
    """The runtime detector of the ID-only band at the main modulation (None where a split
    seed calibrated no band for it)."""
    assert f.of is not None
    key = band_key(DETECTOR_REGIME, "id", modulation)
    own = f.name if f.style == "combined" else None
    if not all(key in bands[m] for m in [*f.of, *([own] if own else [])]):
        return None
    # a combined style's detector has one band, at alpha; the others one band per method, at alpha_c
    at, band_of = (
        (alpha_c, {m: bands[m][key] for m in f.of}) if own is None else (alpha, dict.fromkeys(f.of, bands[own][key]))
    )
    metas = {m: detector_meta(task, policy, models[m], band_of[m], at, modulation, prec) for m in f.of}
    meta = {k: metas[f.of[0]][k] for k in ("task", "policy_kind", "regime", "modulation", "split_seed")}
    if own is not None:
        std = {m: Standardizer.from_dict(bands[m][key]) for m in f.of}
        return FusedDetector.combined(
            f.name,
            models,
            std,
            band_from_dict(bands[own][key]),
            alpha,
            f.rule,
            metas,
            {**meta, "standardize": f.standardize},
        )
    return FusedDetector.from_bands(
        f.name,
        models,
        {m: band_from_dict(bands[m][key]) for m in f.of},
        alpha_c,
        f.rule,
        f.window,
        metas,
        {**meta, "alpha": alpha, "style": f.style, "threshold_style": f.threshold},
    )
