"""Fusion (pipeline/calibration/fusion.py, pipeline/evaluation/fusion.py): AND / OR with windows on hand-made
flags, a golden evaluation on the hand-computed tables of tests/evaluation/test_table.py, and the
false-positive bound of each rule over seeded trials."""

import numpy as np
import polars as pl
import pytest

from pipeline.calibration.conformal import CurveTransform, FunctionalBand, functional_band
from pipeline.calibration.fusion import (
    combine,
    component_alpha,
    conformal_level,
    exceedances,
    first_true,
    fuse,
    fused_score,
    load_fusions,
    normalised,
    running_max,
    windowed,
)
from pipeline.core.config import FusionConfig
from pipeline.core.errors import PipelineError
from pipeline.evaluation.fusion import evaluate_fusion
from pipeline.evaluation.summary import summarize_split_seeds
from pipeline.scores import METHOD_NAMES
from tests.evaluation.test_table import (
    CAL_MEAN,
    CAL_WIDTH,
    CFG,
    STAC_CAL_MEAN,
    STAC_CAL_WIDTH,
    STAC_TEST,
    TEST,
    scores_table,
    splits_table,
)

T, F = True, False


def test_windows_and_rules_on_hand_made_flags():
    a = np.array([[T, F, F, F, F], [F, F, F, F, T]])
    b = np.array([[F, F, T, F, F], [F, F, F, F, T]])
    np.testing.assert_array_equal(windowed(a, 1), a)
    np.testing.assert_array_equal(windowed(a, 3), [[T, T, T, F, F], [F, F, F, F, T]])
    # window 1: the two fire at different calls in episode 0, together at the last call of episode 1
    np.testing.assert_array_equal(first_true(fuse([windowed(a, 1), windowed(b, 1)], "and")), [-1, 4])
    # window 3: a's call-0 exceedance still counts at call 2, when b fires
    np.testing.assert_array_equal(first_true(fuse([windowed(a, 3), windowed(b, 3)], "and")), [2, 4])
    np.testing.assert_array_equal(first_true(fuse([windowed(a, 2), windowed(b, 2)], "and")), [-1, 4])
    np.testing.assert_array_equal(first_true(fuse([windowed(a, 1), windowed(b, 1)], "or")), [0, 4])
    np.testing.assert_array_equal(first_true(np.zeros((2, 0), bool)), [-1, -1])
    assert windowed(a, 10).shape == a.shape  # a window longer than the episode
    with pytest.raises(PipelineError, match="window"):
        windowed(a, 0)
    with pytest.raises(PipelineError, match="rule"):
        fuse([a, b], "xor")


def test_component_alphas_and_running_max():
    assert component_alpha(0.05, "and") == 0.05 and component_alpha(0.05, "or") == 0.025
    np.testing.assert_array_equal(running_max(np.array([[1.0, 3.0, 2.0, 0.0, np.nan]]), 2), [[1, 3, 3, 2, 0]])


def test_conformal_level_counts_the_width_scores_exceeded():
    band = FunctionalBand(
        mu=np.array([1.0, 2.0]),
        s=np.array([1.0, 2.0]),
        h=np.array([1.5]),
        alphas=np.array([0.2]),
        active=np.array([3, 3]),
        n_mean=3,
        n_width=4,
        width_scores=[np.array([0.0, 1.0, 2.0, 3.0])],
    )
    # z = (D - mu) / s: call 0 (1 - 1) / 1 = 0 exceeds none; call 1 (8 - 2) / 2 = 3 exceeds 3 of 4; padding is NaN
    np.testing.assert_array_equal(conformal_level(np.array([[1.0, 8.0, np.nan]]), band, 0.2), [[0.0, 0.75, np.nan]])
    np.testing.assert_array_equal(
        fused_score([np.array([[0.0, 0.75]]), np.array([[0.5, 0.25]])], "and", 1), [[0.0, 0.25]]
    )
    np.testing.assert_array_equal(
        fused_score([np.array([[0.0, 0.75]]), np.array([[0.5, 0.25]])], "or", 2), [[0.5, 0.75]]
    )


def golden_scores() -> dict[str, pl.DataFrame]:
    return {
        "logpZO": scores_table({**CAL_MEAN, **CAL_WIDTH, **{e: c for e, (c, _) in TEST.items()}}),
        "STAC": scores_table({**STAC_CAL_MEAN, **STAC_CAL_WIDTH, **STAC_TEST}),
    }


def test_and_on_the_golden_tables():
    """Both at alpha = 0.25 (logpZO upper 4, STAC threshold 5). logpZO exceeds at calls 1-2 of
    failure 0 and call 1 of success 2; STAC at call 2 of failure 0 and call 1 of success 2. AND
    (window 1) flags failure 0 at call 2 (t = 16) and success 2 at call 1: TPR 1/2, TNR 2/3."""
    f = FusionConfig(name="both", of=["logpZO", "STAC"], rule="and", window=1, style="flags")
    df, bands, decisions, fused = evaluate_fusion(f, golden_scores(), splits_table(), CFG, "tfunc")
    assert len(df) == 2 * 2
    for row in df.iter_rows(named=True):
        assert row["method"] == "both" and row["tpr"] == pytest.approx(1 / 2) and row["tnr"] == pytest.approx(2 / 3)
        assert row["detection_time"] == pytest.approx(16.0) and not row["note"]
    assert bands["logpZO"]["id_only/id/tfunc"]["h"] == [2.0] and bands["STAC"]["id_only/id/tfunc"]["threshold"] == [5.0]
    assert bands["fusion"]["component_alphas"] == {"0.25": 0.25}
    d = decisions.filter((pl.col("regime") == "id_only") & (pl.col("modulation") == "tfunc")).sort("episode_id")
    assert d["flagged"].to_list() == [T, F, T, F, F] and d["flag_t_env"].to_list() == [16.0, -1.0, 8.0, -1.0, -1.0]
    # fused scores: one row per call of each ID-only test rollout
    assert fused.height == sum(len(c) for c, _ in TEST.values()) and fused["split_seed"].unique().to_list() == [0]


def test_or_allocates_half_of_alpha_and_says_when_it_cannot_flag():
    """At alpha/2 = 0.125 neither width set is large enough (rank 4 of 3 scores, 6 of 5 finals):
    both thresholds are +inf, the OR never flags, and the rows say so."""
    f = FusionConfig(name="either", of=["logpZO", "STAC"], rule="or", window=1, style="flags")
    df, bands, _, _ = evaluate_fusion(f, golden_scores(), splits_table(), CFG, "tfunc")
    assert bands["fusion"]["component_alphas"] == {"0.25": 0.125}
    assert (df["n_flagged"] == 0).all() and df["note"].str.contains("+inf", literal=True).all()
    # no decisions: undefined, with the components' alpha in the reason (not the fusion's 0.25)
    assert df["tpr"].is_nan().all() and df["tnr"].is_nan().all()
    assert df["note"].str.contains("a band at alpha=0.125 needs at least 7 width-set successes", literal=True).all()
    summary = summarize_split_seeds(df, 0.25, "tfunc")
    assert (summary["n_undefined"] == df.filter(pl.col("regime") == "id_only")["split_seed"].n_unique()).all()


def test_fipers_window_is_a_moving_sum_and_its_scores_are_normalised():
    np.testing.assert_array_equal(CurveTransform("none", 3, "sum").apply(np.array([1.0, 2, 3, 4])), [1, 3, 6, 9])
    np.testing.assert_array_equal(CurveTransform("none", 1, "sum").apply(np.array([1.0, 2])), [1, 2])
    # over the threshold: 2/4, 6/4; a zero threshold: above it +inf, at it 0; +inf never flags; NaN stays
    got = normalised(np.array([2.0, 6.0, 0.5, 0.0, 3.0, np.nan]), np.array([4.0, 4.0, 0.0, 0.0, np.inf, 4.0]))
    np.testing.assert_array_equal(got, [0.5, 1.5, np.inf, 0.0, 0.0, np.nan])
    a, b = np.array([0.5, 2.0, np.nan]), np.array([1.5, 1.2, 0.3])
    np.testing.assert_array_equal(combine(a, b, "and"), [0.5, 1.2, 0.3])
    np.testing.assert_array_equal(combine(a, b, "or"), [1.5, 2.0, 0.3])


def test_fiper_and_on_the_golden_tables():
    """Window 2, FIPER's peak threshold at alpha = 0.25: the rank quantile of 5 calibration
    peaks is their maximum. logpZO's windowed calibration sums peak at 2, 6, 4, 5, 6 -> 6;
    STAC's at 3, 5, 2, 6, 6 -> 6. Failure 0: sums (1, 6, 11) and (0, 3, 9), normalised
    (1/6, 1, 11/6) and (0, 1/2, 3/2), min (0, 1/2, 3/2): an alarm at call 2 (t = 16). Failure 1
    reaches min 5/6, success 2 reaches min(7.5/6, 5.5/6) = 0.917: neither exceeds 1. TPR 1/2, TNR 1."""
    f = FusionConfig(name="fiper", of=["logpZO", "STAC"], rule="and", window=2, style="fiper", threshold="peak")
    df, bands, decisions, fused = evaluate_fusion(f, golden_scores(), splits_table(), CFG, "tfunc")
    for row in df.iter_rows(named=True):
        assert row["tpr"] == pytest.approx(1 / 2) and row["tnr"] == pytest.approx(1.0)
        assert row["detection_time"] == pytest.approx(16.0)
    for m in ("logpZO", "STAC"):
        band = bands[m]["id_only/id/tfunc"]
        assert band["threshold"] == [6.0] and band["statistic"] == "max"
        assert band["transform"] == {"kind": "none", "window": 2, "aggregate": "sum"}
    assert bands["fusion"]["style"] == "fiper" and bands["fusion"]["threshold"] == "peak"
    d = decisions.filter((pl.col("regime") == "id_only") & (pl.col("modulation") == "tfunc")).sort("episode_id")
    assert d["flagged"].to_list() == [T, F, F, F, F]
    ep0 = fused.filter(pl.col("episode_id") == 0).sort("call")["score"].to_list()
    np.testing.assert_allclose(ep0, [0.0, 0.5, 1.5])
    ep2 = fused.filter(pl.col("episode_id") == 2).sort("call")["score"].to_list()
    np.testing.assert_allclose(ep2, [0.0, 5.5 / 6])


def test_a_fiper_fusion_needs_its_threshold_style():
    ok = {"name": "F", "of": ["RND", "ACE"], "rule": "and", "window": 3}
    with pytest.raises(PipelineError, match="needs threshold"):
        load_fusions([{**ok, "style": "fiper"}], ["RND", "ACE"], METHOD_NAMES)
    with pytest.raises(PipelineError, match="leave threshold out"):
        load_fusions([{**ok, "style": "flags", "threshold": "peak"}], ["RND", "ACE"], METHOD_NAMES)
    with pytest.raises(PipelineError, match="style"):
        load_fusions([ok], ["RND", "ACE"], METHOD_NAMES)


def test_mismatched_calls_are_an_error():
    f = FusionConfig(name="both", of=["logpZO", "STAC"], rule="and", window=1, style="flags")
    s = golden_scores()
    s["STAC"] = s["STAC"].filter(~((pl.col("episode_id") == 0) & (pl.col("call") == 2)))
    with pytest.raises(PipelineError, match="different numbers of calls"):
        evaluate_fusion(f, s, splits_table(), CFG, "tfunc")


ALPHA, TRIALS, K = 0.2, 1500, 6


def successes(rng, n):
    return rng.normal(size=(n, 1)) + 0.5 * rng.normal(size=(n, K))


@pytest.mark.parametrize(
    "rule, per_method, bound", [("or", ALPHA / 2, ALPHA), ("and", ALPHA, ALPHA), ("or", ALPHA, None)]
)
def test_false_positive_rate_over_seeded_trials(rule, per_method, bound):
    """Two methods with independent success curves (the union bound's worst case), bands from
    10 mean-set and 30 width-set successes, a fresh success tested: OR at alpha/2 each and AND
    at alpha each keep FPR <= alpha; OR at alpha each does not (about 1 - 0.8^2 = 0.36)."""
    rng = np.random.default_rng(0)
    alarms = 0
    for _ in range(TRIALS):
        over = []
        for _m in range(2):
            band = functional_band(successes(rng, 10), successes(rng, 30), [per_method], "tfunc")
            over.append(windowed(exceedances(successes(rng, 1), band)[0], 3))
        alarms += bool(first_true(fuse([over[0], over[1]], rule))[0] >= 0)
    rate = alarms / TRIALS
    se = np.sqrt(ALPHA * (1 - ALPHA) / TRIALS)
    if bound is None:
        assert rate > ALPHA + 5 * se, rate
    else:
        assert rate <= bound + 3 * se, rate


def test_params_are_checked():
    ok = [{"name": "FIPER", "of": ["RND", "ACE"], "rule": "and", "window": 3, "style": "fiper", "threshold": "peak"}]
    assert load_fusions(ok, ["RND", "ACE"], METHOD_NAMES)[0].window == 3
    assert load_fusions(None, [], METHOD_NAMES) == []
    bad = [
        ([{**ok[0], "name": "RND"}], ["RND", "ACE"], "is a score method's name"),
        (ok + ok, ["RND", "ACE"], "used twice"),
        (ok, ["RND"], "'ACE', which is not in methods"),
        ([{**ok[0], "rule": "xor"}], ["RND", "ACE"], "fusions[0].rule"),
        ([{**ok[0], "of": ["RND", "RND"]}], ["RND", "ACE"], "of must be distinct"),
        ([{**ok[0], "window": 0}], ["RND", "ACE"], "fusions[0].window"),
        ({"name": "x"}, ["RND"], "must be a list"),
    ]
    for raw, methods, msg in bad:
        with pytest.raises(PipelineError, match=msg.replace("[", r"\[").replace("]", r"\]").replace("(", r"\(")):
            load_fusions(raw, methods, METHOD_NAMES)


@pytest.mark.parametrize("kind", ["functional", "constant"])
def test_the_level_at_one_call_equals_the_level_of_the_whole_curve(kind):
    """The fused detector's O(1) level per call is the offline level, bit for bit, past the
    band's end and at NaN padding too."""
    from pipeline.calibration.conformal import FunctionalBand
    from pipeline.calibration.fusion import conformal_level, conformal_level_at
    from pipeline.evaluation.table import calibrate
    from tests.detector.test_single import CFG

    rng = np.random.default_rng(3)
    mean, width = [rng.normal(size=12).cumsum() for _ in range(6)], [rng.normal(size=15).cumsum() for _ in range(9)]
    band = calibrate(kind, mean, width, np.array([0.1, 0.2]), "tfunc", CFG)
    assert isinstance(band, FunctionalBand) == (kind == "functional")
    curves = rng.normal(size=(4, 30)).cumsum(1)
    curves[0, 20:] = np.nan
    full = conformal_level(curves, band, 0.2)
    for n in range(4):
        for k in range(30):
            got = conformal_level_at(curves[n, k], k, band, 0.2)
            assert (np.isnan(got) and np.isnan(full[n, k])) or got == full[n, k], (n, k)
