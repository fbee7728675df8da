import math

import numpy as np
import pytest

from pipeline.errors import PipelineError
from pipeline.metrics import detection_metrics, mean_se


def test_hand_computed():
    failed = np.array([1, 1, 1, 0, 0], bool)
    flagged = np.array([1, 1, 0, 1, 0], bool)
    t = np.array([10, 30, -1, 5, -1])
    m = detection_metrics(flagged, failed, t, max_score=np.array([5, 4, 1, 3, 2.0]))
    assert m["tpr"] == pytest.approx(2 / 3) and m["tnr"] == pytest.approx(0.5)
    assert m["balanced_accuracy"] == pytest.approx((2 / 3 + 0.5) / 2)
    beta = 2 / 5  # share of successes (the paper's definition)
    assert m["weighted_accuracy"] == pytest.approx(beta * 2 / 3 + (1 - beta) * 0.5)
    assert m["detection_time"] == pytest.approx(20.0)  # true positives only
    assert m["fpr_test_successes"] == pytest.approx(0.5)
    # max scores: failures {5,4,1} vs successes {3,2}: 4 of 6 pairs ordered
    assert m["auroc"] == pytest.approx(4 / 6)


def test_edge_cases_give_nan_with_notes():
    m = detection_metrics(np.zeros(3, bool), np.zeros(3, bool), np.zeros(3), np.zeros(3))
    assert math.isnan(m["tpr"]) and m["tnr"] == 1.0 and math.isnan(m["auroc"])
    assert "no failures" in m["note"] and "no true positives" in m["note"]
    m = detection_metrics(np.zeros(2, bool), np.ones(2, bool), np.zeros(2), np.zeros(2))
    assert m["tpr"] == 0.0 and math.isnan(m["tnr"]) and "no successes" in m["note"]
    m = detection_metrics(np.zeros(0, bool), np.zeros(0, bool), np.zeros(0), np.zeros(0))
    assert math.isnan(m["tpr"]) and math.isnan(m["weighted_accuracy"])


def test_mismatched_lengths():
    with pytest.raises(PipelineError, match="differ in length"):
        detection_metrics(np.zeros(3, bool), np.zeros(2, bool), np.zeros(3), np.zeros(3))


def test_mean_se():
    assert mean_se([1.0, 2.0, 3.0]) == pytest.approx((2.0, 1.0 / math.sqrt(3)))
    m, se = mean_se([1.0, float("nan")])
    assert m == 1.0 and math.isnan(se)
    assert all(math.isnan(x) for x in mean_se([]))
