"""benchmarks/pusht_shifts.py: the paired statistics it reports for a shift against no shift."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import pusht_shifts as S  # noqa: E402


def test_mcnemar_counts_the_discordant_pairs_and_tests_their_split():
    a = np.array([1, 1, 1, 1, 0, 0, 1, 0], float)  # no shift
    b = np.array([0, 0, 0, 1, 1, 0, 1, 0], float)  # shifted: 3 lost, 1 gained
    lost, gained, p = S.mcnemar(a, b)
    assert (lost, gained) == (3, 1)
    assert abs(p - 10 / 16) < 1e-12  # two-sided exact binomial: 2 * P(X <= 1 | n = 4) = 2 * 5/16
    assert S.mcnemar(a, a) == (0, 0, 1.0)


def test_paired_ratio_brackets_the_ratio_and_is_degenerate_when_nothing_changes():
    rng = np.random.default_rng(1)
    a = (rng.random(200) < 0.8).astype(float)
    b = a * (rng.random(200) < 0.75)  # loses about a quarter of the successes
    lo, hi = S.paired_ratio(a, b)
    assert lo < b.mean() / a.mean() < hi and hi < 1
    assert S.paired_ratio(a, a) == (1.0, 1.0)


def test_the_bump_sizes_scale_the_tasks_bump():
    assert S.SETTINGS["bump x1"]["offset"] == list(S.TASK_BUMP)
    assert S.SETTINGS["bump x0.5"]["offset"] == [3.0, 2.0, 1.0]
