"""evaluate: conformal decisions and metrics for one method, for every alpha, modulation,
band kind and split seed -> reports/eval/<task>-<policy>-<method>.parquet (long format),
the calibrated bands of the first split seed that gives each -> reports/bands/<task>-<policy>-<method>.json,
and the runtime detector at conformal.alpha -> models/detectors/<task>-<policy>-<method>/.

The detector holds the ID-only band of the first split seed that calibrates one, with
report.main_modulation, so its decisions are exactly the evaluated ones (tests/test_detector.py)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import polars as pl

from pipeline import paths
from pipeline.conformal import band_from_dict, band_key
from pipeline.dag import spec
from pipeline.detector import FailureDetector
from pipeline.errors import PipelineError
from pipeline.eval_table import evaluate_method
from pipeline.io import atomic_path, write_text_atomic
from pipeline.param_loader import check_choice, load_params, validate
from pipeline.param_schema import ConformalConfig
from pipeline.policy import KINDS
from pipeline.policy.model import Policy
from pipeline.progress import console
from pipeline.scores import METHOD_NAMES
from pipeline.scores.base import ScoreMethod
from pipeline.sim import TASKS

SPEC = spec("evaluate")
DETECTOR_BAND = "id_only"


def build_detector(task: str, policy: str, method: str, bands: dict, alpha: float, modulation: str) -> FailureDetector:
    key = band_key(DETECTOR_BAND, "id", modulation)
    if key not in bands:
        raise PipelineError(f"no split seed gave an {key!r} band (too few calibration successes?); "
                            f"bands: {', '.join(bands) or 'none'}")
    pdir = paths.policy(task, policy)
    pmeta = Policy.read_meta(pdir)
    model = ScoreMethod.load(paths.score_model(task, policy, method))
    band = band_from_dict(bands[key])
    fingerprint = json.dumps({"band": bands[key], "alpha": alpha, "score": model.hparams, "policy": pmeta}, sort_keys=True)
    meta = {
        "task": task,
        "policy_kind": policy,
        "band_kind": DETECTOR_BAND,
        "modulation": modulation,
        "split_seed": band.split_seed,  # the first split seed that gave this band
        "params_hash": hashlib.sha256(fingerprint.encode()).hexdigest()[:16],
        "policy": {
            "dir": str(pdir),
            "model_sha256": hashlib.sha256((pdir / "model.pt").read_bytes()).hexdigest(),
            "obs_dim": pmeta["obs_dim"],
            "action_dim": pmeta["action_dim"],
            "pred_horizon": pmeta["config"]["pred_horizon"],
            "action_horizon": pmeta["config"]["action_horizon"],
            "cameras": pmeta["cameras"],
        },
    }
    return FailureDetector.from_band(model, band, alpha, meta)


def run(task: str, policy: str, method: str, params: Path = Path("params.yaml")) -> None:
    check_choice("task", task, TASKS)
    check_choice("policy", policy, KINDS)
    check_choice("method", method, METHOD_NAMES)
    p = load_params(params, SPEC.params_for())
    cfg = validate(ConformalConfig, p["conformal"], "conformal")
    scores = pl.read_parquet(paths.scores(task, policy, method))
    splits = pl.read_parquet(paths.splits(task, policy))
    df, bands = evaluate_method(method, scores, splits, cfg)
    df = df.with_columns(pl.lit(task).alias("task"), pl.lit(policy).alias("policy"))
    with atomic_path(paths.evaluation(task, policy, method)) as tmp:
        df.write_parquet(tmp)
    write_text_atomic(paths.bands(task, policy, method), json.dumps(bands, indent=1))
    try:
        det = build_detector(task, policy, method, bands, cfg.alpha, p["report"]["main_modulation"])
    except PipelineError as exc:  # no calibration possible: the artifact says why, load() raises it
        with atomic_path(paths.detector(task, policy, method)) as tmp:
            tmp.mkdir(parents=True)
            (tmp / "detector.json").write_text(json.dumps({"format_version": 1, "unavailable": str(exc)}, indent=1))
        console.print(f"[yellow]warning: no detector exported for {task}-{policy}-{method}: {exc}")
        return
    with atomic_path(paths.detector(task, policy, method)) as tmp:
        det.save(tmp)
    h = det.meta["calibration"]["h"]
    console.print(f"[green]detector at alpha={cfg.alpha:g} (h={h}) -> {paths.detector(task, policy, method)}")
    if not det.meta["finite"]:
        console.print(f"[yellow]warning: the exported threshold is +inf somewhere (too few width-set successes for alpha={cfg.alpha:g})")
    main = df.filter((pl.col("alpha") == cfg.alpha) & (pl.col("band") == "id_only") & (pl.col("modulation") == cfg.modulations[0]))
    summary = main.group_by("condition").agg(pl.col("tpr").mean(), pl.col("tnr").mean(), pl.col("detection_time").mean()).sort("condition")
    console.print(f"[green]{task}-{policy}-{method} at alpha={cfg.alpha} (id_only, {cfg.modulations[0]}):")
    console.print(summary)
