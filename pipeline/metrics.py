"""Detection metrics with failure as the positive class, as pure functions.

Edge cases (no failures, no successes, nothing flagged) give NaN and a note, never a crash.
"""

from __future__ import annotations

import numpy as np
from sklearn.metrics import roc_auc_score

from pipeline.errors import PipelineError

METRICS = ("tpr", "tnr", "balanced_accuracy", "weighted_accuracy", "detection_time", "auroc", "fpr_test_successes")


def detection_metrics(flagged: np.ndarray, failed: np.ndarray, flag_t_env: np.ndarray, max_score: np.ndarray) -> dict:
    """flagged/failed: bool [N]; flag_t_env: env step of the first flag ([N], any value where
    not flagged); max_score: per-rollout max score [N] for AUROC."""
    flagged = np.asarray(flagged, dtype=bool)
    failed = np.asarray(failed, dtype=bool)
    n = len(failed)
    lengths = {"flagged": len(flagged), "failed": n, "flag_t_env": len(flag_t_env), "max_score": len(max_score)}
    if len(set(lengths.values())) != 1:
        raise PipelineError(f"metric inputs differ in length: {lengths}")
    n_fail, n_succ = int(failed.sum()), int((~failed).sum())
    notes = []
    tp = int((flagged & failed).sum())
    tn = int((~flagged & ~failed).sum())
    if n_fail:
        tpr = tp / n_fail
    else:
        tpr = float("nan")
        notes.append("no failures in the test set")
    if n_succ:
        tnr = tn / n_succ
    else:
        tnr = float("nan")
        notes.append("no successes in the test set")
    beta = n_succ / n if n else float("nan")
    if tp:
        det = float(np.mean(np.asarray(flag_t_env, dtype=np.float64)[flagged & failed]))
    else:
        det = float("nan")
        notes.append("no true positives: detection time undefined")
    ms = np.asarray(max_score, dtype=np.float64)
    if n_fail and n_succ and np.isfinite(ms).all():
        auroc = float(roc_auc_score(failed, ms))
    else:
        auroc = float("nan")
    return {
        "tpr": tpr,
        "tnr": tnr,
        "balanced_accuracy": (tpr + tnr) / 2,
        "weighted_accuracy": beta * tpr + (1 - beta) * tnr,
        "detection_time": det,
        "auroc": auroc,
        "fpr_test_successes": 1 - tnr,
        "n_test": n,
        "n_failures": n_fail,
        "n_flagged": int(flagged.sum()),
        "note": "; ".join(notes),
    }


def mean_se(values) -> tuple[float, float]:
    """Mean and standard error over split seeds, ignoring NaN; SE is NaN with < 2 values."""
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    if len(v) == 0:
        return float("nan"), float("nan")
    if len(v) == 1:
        return float(v[0]), float("nan")
    return float(v.mean()), float(v.std(ddof=1) / np.sqrt(len(v)))
