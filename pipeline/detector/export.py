"""What an exported detector records besides its band: its policy (dirs, hashes, shapes) and
a fingerprint of what calibrated it. Shared by the evaluate and evaluate-fusion stages."""

from __future__ import annotations

import hashlib
import json

from pipeline.calibration.conformal import band_from_dict
from pipeline.core import paths
from pipeline.core.io import load_torch
from pipeline.detector.single import FailureDetector, weights_digest
from pipeline.policy.model import Policy
from pipeline.scores.base import ScoreMethod
from pipeline.stores.schema import ID_ONLY

DETECTOR_REGIME = ID_ONLY  # detectors hold the ID-only band: a deployment knows no shift in advance


def policy_record(task: str, policy: str) -> dict:
    """What the detector records of its policy (read and checked before anything is written)."""
    pdir = paths.policy(task, policy)
    pmeta = Policy.read_meta(pdir)
    return {
        "meta": pmeta,
        "dir": str(pdir),
        "model_sha256": hashlib.sha256((pdir / "model.pt").read_bytes()).hexdigest(),
        "weights_digest": weights_digest(load_torch(pdir / "model.pt", "train-policy")),
    }


def detector_meta(
    task: str, policy: str, model: ScoreMethod, band_dict: dict, alpha: float, modulation: str, prec: dict
) -> dict:
    pmeta = prec["meta"]
    fingerprint = json.dumps(
        {"band": band_dict, "alpha": alpha, "score": model.hparams, "policy": pmeta}, sort_keys=True
    )
    return {
        "task": task,
        "policy_kind": policy,
        "regime": DETECTOR_REGIME,
        "modulation": modulation,
        "split_seed": band_dict.get("split_seed"),  # the first split seed that gave this band
        "params_hash": hashlib.sha256(fingerprint.encode()).hexdigest()[:16],
        "policy": {
            "dir": prec["dir"],
            "model_sha256": prec["model_sha256"],
            "weights_digest": prec["weights_digest"],
            "obs_dim": pmeta["obs_dim"],
            "action_dim": pmeta["action_dim"],
            "pred_horizon": pmeta["config"]["pred_horizon"],
            "action_horizon": pmeta["config"]["action_horizon"],
            "cameras": pmeta["cameras"],
        },
    }


def build_detector(
    task: str, policy: str, model: ScoreMethod, band_dict: dict, alpha: float, modulation: str, prec: dict
) -> FailureDetector:
    meta = detector_meta(task, policy, model, band_dict, alpha, modulation, prec)
    return FailureDetector.from_band(model, band_from_dict(band_dict), alpha, meta)
