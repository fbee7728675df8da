"""Golden test for the evaluation table: a small fixed input whose rows were worked out by
hand, for one band method (logpZO) and for STAC (constant threshold on cumulative scores).

Calibration (one split seed, ID only, alpha = 0.25, min_active 1):
- logpZO mean set [1,1,1], [3,3,3] -> mu = 2, s = 1 for both modulations (tfunc: the
  largest |D - mu| is 1 at every call). Width set [2,2,2], [2,3,2], [2,2,4] -> S = 0, 1, 2;
  rank ceil(4 * 0.75) = 3 -> h = 2, upper = 4 at every call (held past the band's end).
- STAC finals 2, 3 (mean) and 1, 4, 5 (width), pooled: rank ceil(6 * 0.75) = 5 -> h = 5.
Test rollouts (calls every 8 env steps): two failures, three successes.
- logpZO: failure [1,5,6] flags at call 1 (t = 8), failure [1,2,3,3] never, success
  [3,4.5] flags at call 1 (a false positive), [1,1] and [.5,.5,.5] never. TPR 1/2, TNR 2/3,
  detection time 8, weighted accuracy (3/5)(1/2) + (2/5)(2/3) = 17/30. AUROC of the max
  scores (6, 3 vs 4.5, 1, .5): 5 of 6 pairs ordered.
- STAC: failure [0,3,6] flags at call 2 (t = 16), [0,1,2,3] never, success [0,5.5] flags,
  [0,1] and [0,0,0] never: the same TPR and TNR, detection time 16, AUROC 5/6.
"""

import numpy as np
import polars as pl
import pytest

from pipeline.core.config import ConformalConfig
from pipeline.evaluation.summary import summarize_split_seeds
from pipeline.evaluation.table import evaluate_method
from pipeline.stores.schema import SPLIT_SCHEMA

CAL_MEAN = {10: [1, 1, 1], 11: [3, 3, 3]}
CAL_WIDTH = {12: [2, 2, 2], 13: [2, 3, 2], 14: [2, 2, 4]}
TEST = {0: ([1, 5, 6], False), 1: ([1, 2, 3, 3], False), 2: ([3, 4.5], True), 3: ([1, 1], True), 4: ([0.5] * 3, True)}
STAC_CAL_MEAN = {10: [0, 1, 2], 11: [0, 2, 3]}
STAC_CAL_WIDTH = {12: [0, 1, 1], 13: [0, 2, 4], 14: [0, 1, 5]}
STAC_TEST = {0: [0, 3, 6], 1: [0, 1, 2, 3], 2: [0, 5.5], 3: [0, 1], 4: [0, 0, 0]}


def scores_table(curves: dict[int, list[float]]) -> pl.DataFrame:
    rows = [
        {"episode_id": e, "condition": "id", "call": k, "t_env": 8 * k, "score": float(v)}
        for e, c in curves.items()
        for k, v in enumerate(c)
    ]
    return pl.DataFrame(
        rows,
        schema={"episode_id": pl.Int64, "condition": pl.Utf8, "call": pl.Int64, "t_env": pl.Int64, "score": pl.Float64},
    )


def splits_table() -> pl.DataFrame:
    roles = {**{e: "cal_mean" for e in CAL_MEAN}, **{e: "cal_width" for e in CAL_WIDTH}, **{e: "test" for e in TEST}}
    success = {**{e: True for e in [*CAL_MEAN, *CAL_WIDTH]}, **{e: s for e, (_, s) in TEST.items()}}
    curves = {**CAL_MEAN, **CAL_WIDTH, **{e: c for e, (c, _) in TEST.items()}}
    return pl.DataFrame(
        [
            {
                "episode_id": e,
                "condition": "id",
                "role": r,
                "split_seed": 0,
                "regime": band,
                "success": success[e],
                "length": 8 * len(curves[e]),
                "success_step": 8 * len(curves[e]) if success[e] else -1,
            }
            for band in ("id_only", "setting_dependent")
            for e, r in roles.items()
        ],
        schema=SPLIT_SCHEMA,
    )


CFG = ConformalConfig(
    alpha=0.25,
    alphas=[0.25],
    modulations=["tfunc", "const"],
    min_active=1,
    quantile="rank",
    legacy_sign=False,
    transform="none",
    smooth=1,
    robust_quantile=0.5,
)


@pytest.mark.parametrize(
    "method, curves, h, detection_time",
    [
        ("logpZO", {**CAL_MEAN, **CAL_WIDTH, **{e: c for e, (c, _) in TEST.items()}}, 2.0, 8.0),
        ("STAC", {**STAC_CAL_MEAN, **STAC_CAL_WIDTH, **STAC_TEST}, 5.0, 16.0),
    ],
)
def test_rows_match_the_hand_computed_values(method, curves, h, detection_time):
    df, bands, _ = evaluate_method(method, scores_table(curves), splits_table(), CFG)
    assert len(df) == 2 * 2  # band kinds x modulations, one split seed, one condition, one alpha
    for row in df.iter_rows(named=True):
        assert (row["n_mean"], row["n_width"], row["n_test"], row["n_failures"]) == (2, 3, 5, 2)
        assert row["h"] == pytest.approx(h)
        assert row["tpr"] == pytest.approx(1 / 2) and row["tnr"] == pytest.approx(2 / 3)
        assert row["balanced_accuracy"] == pytest.approx(7 / 12)
        assert row["weighted_accuracy"] == pytest.approx(17 / 30)
        assert row["fpr_test_successes"] == pytest.approx(1 / 3)
        assert row["detection_time"] == pytest.approx(detection_time)
        assert row["auroc"] == pytest.approx(5 / 6)
        assert row["n_flagged"] == 2
    kind = "constant" if method == "STAC" else "functional"
    band = bands["id_only/id/tfunc"]
    assert band["kind"] == kind and band["split_seed"] == 0
    if kind == "functional":
        np.testing.assert_allclose(band["mu"], [2, 2, 2]) and np.testing.assert_allclose(
            band["s"], [[1, 1, 1]] * len(band["alphas"])
        )
    else:
        assert band["threshold"] == [5.0]


def test_a_band_too_small_for_alpha_makes_no_decisions():
    """3 width-set successes give a finite band at alpha = 0.25 (rank 3 of 3) but not at 0.2
    (rank 4): the 0.2 rows' decision metrics are undefined, not TPR 0 and TNR 1; AUROC stays."""
    cfg = CFG.model_copy(update={"alphas": [0.25, 0.2]})
    curves = {**CAL_MEAN, **CAL_WIDTH, **{e: c for e, (c, _) in TEST.items()}}
    df, _, _ = evaluate_method("logpZO", scores_table(curves), splits_table(), cfg)
    finite, undefined = df.filter(pl.col("alpha") == 0.25), df.filter(pl.col("alpha") == 0.2)
    assert finite["tnr"].to_list() == pytest.approx([2 / 3] * len(finite))
    assert len(undefined) == 4 and np.isinf(undefined["h"].to_numpy()).all()
    for k in ("tpr", "tnr", "balanced_accuracy", "weighted_accuracy", "fpr_test_successes", "twa", "earliness"):
        assert np.isnan(undefined[k].to_numpy()).all(), k
    assert undefined["auroc"].to_list() == pytest.approx([5 / 6] * 4) and (undefined["n_flagged"] == 0).all()
    assert all("a band at alpha=0.2 needs at least 4 width-set successes, found 3" in n for n in undefined["note"])
    summary = summarize_split_seeds(df, 0.2, "tfunc")
    assert summary["n_undefined"].to_list() == [1] and summary["tnr"].is_null().all()
