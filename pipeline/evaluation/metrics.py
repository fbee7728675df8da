"""Detection metrics with failure as the positive class, as pure functions.

Edge cases (no failures, no successes, nothing flagged) give NaN and a note, never a crash.
"""

from __future__ import annotations

import math

import numpy as np
from sklearn.metrics import roc_auc_score

from pipeline.core.errors import PipelineError

UNDEFINED_NOTE = "undefined: the band is +inf"  # an eval row's note where the threshold cannot flag (no decisions)
# the metrics a threshold that cannot flag leaves undefined (AUROC and the counts need no threshold)
UNDEFINED_WITHOUT_BAND = (
    "tpr",
    "tnr",
    "balanced_accuracy",
    "weighted_accuracy",
    "detection_time",
    "fpr_test_successes",
    "earliness",
    "twa",
)

METRICS = (
    "tpr",
    "tnr",
    "balanced_accuracy",
    "weighted_accuracy",
    "detection_time",
    "auroc",
    "fpr_test_successes",
    "time_matched_auroc",
    "earliness",
    "twa",
)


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


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a proportion k / n (95 % at z = 1.96), clipped to [0, 1];
    NaN for n = 0."""
    if n == 0:
        return float("nan"), float("nan")
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def _auroc_ties(pos: np.ndarray, neg: np.ndarray) -> float:
    """P(pos > neg) + P(pos = neg) / 2 over all pairs (the Mann-Whitney AUROC)."""
    diff = pos[:, None] - neg[None, :]
    return float(((diff > 0).sum() + 0.5 * (diff == 0).sum()) / diff.size)


def running_max(curves: list[np.ndarray]) -> list[np.ndarray]:
    return [np.maximum.accumulate(np.asarray(c, dtype=np.float64)) if len(c) else np.zeros(0) for c in curves]


def live_calls(curves: list[np.ndarray], failed: np.ndarray):
    """Per call k where failures and successes both still run: (running max scores at k,
    indices of the running failures, indices of the running successes). The time-matched
    AUROC, and its bootstrap in pipeline/evaluation/bootstrap.py, both iterate over these."""
    failed = np.asarray(failed, dtype=bool)
    peak = running_max(curves)
    lengths = np.array([len(c) for c in peak])
    for k in range(int(lengths.max(initial=0))):
        live = lengths > k
        f, s = np.nonzero(live & failed)[0], np.nonzero(live & ~failed)[0]
        if len(f) and len(s):
            yield np.array([c[k] if len(c) > k else np.nan for c in peak]), f, s


def time_matched_auroc(curves: list[np.ndarray], failed: np.ndarray) -> float:
    """Length-free ranking: at each call k, the AUROC of the running max score up to k of the
    failures against the successes *still running at k*, averaged over the calls where both
    classes run. A score that only counts elapsed time ties every pair (0.5); rollouts that
    end early at success cannot help a method, because they leave the comparison.
    NaN when no call has both classes running."""
    if len(curves) != len(failed):
        raise PipelineError(f"metric inputs differ in length: {len(curves)} curves, {len(failed)} labels")
    per_call = [_auroc_ties(at[f], at[s]) for at, f, s in live_calls(curves, failed)]
    return float(np.mean(per_call)) if per_call else float("nan")


def earliness(flagged: np.ndarray, failed: np.ndarray, flag_t_env: np.ndarray, reference_step: float) -> float:
    """Share of failures flagged strictly before `reference_step`, the median env step at which
    the calibration successes complete: a flag a length-only rule cannot raise. NaN without failures."""
    flagged, failed = np.asarray(flagged, dtype=bool), np.asarray(failed, dtype=bool)
    if not failed.any() or not np.isfinite(reference_step):
        return float("nan")
    early = flagged & (np.asarray(flag_t_env, dtype=np.float64) < reference_step)
    return float(early[failed].mean())


def twa(flagged: np.ndarray, failed: np.ndarray, flag_t_env: np.ndarray, lengths: np.ndarray) -> float:
    """Time-weighted accuracy as FIPER's evaluation code defines it: the mean credit of the
    failures (1 - t / (T_max - 1) for a failure first flagged at env step t, 0 for one never
    flagged), averaged half and half with the share of successes never flagged. T_max is the
    longest rollout among those given, so an early flag is worth more on one time scale for
    all. NaN without failures or without successes, as balanced accuracy is."""
    failed = np.asarray(failed, dtype=bool)
    if not failed.any() or failed.all():
        return float("nan")
    credit = twa_credit(flagged, failed, flag_t_env, lengths)
    return float(0.5 * credit[failed].mean() + 0.5 * credit[~failed].mean())


def twa_credit(flagged: np.ndarray, failed: np.ndarray, flag_t_env: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Each rollout's TWA credit [N] (see `twa`): a failure's time credit, a success's 1 or 0;
    TWA is half the failures' mean credit plus half the successes'."""
    flagged, failed = np.asarray(flagged, dtype=bool), np.asarray(failed, dtype=bool)
    t = np.asarray(flag_t_env, dtype=np.float64)
    lengths = np.asarray(lengths, dtype=np.float64)
    span = max(float(lengths.max()) - 1.0, 1.0) if len(lengths) else 1.0
    early = 1.0 - np.clip(t / span, 0.0, 1.0)
    return np.where(failed, np.where(flagged, early, 0.0), (~flagged).astype(np.float64))
