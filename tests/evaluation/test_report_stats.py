"""What the report's statistics say where a method could not decide."""

import numpy as np
import polars as pl

from pipeline.evaluation.report_stats import without_undefined


def test_no_interval_where_every_split_seed_is_undefined():
    """A method whose band was +inf on every split seed gets no interval for the decision
    metrics (the bootstrap would give a never-firing detector's [0.5, 0.5]); AUROC keeps its
    interval, and a method undefined on some split seeds only keeps all of them."""
    summary = pl.DataFrame({"method": ["a", "b"], "n_undefined": [2, 1], "n_split_seeds": [2, 2]})
    ci = {
        "a": {"balanced_accuracy": (0.5, 0.5), "tnr": (1.0, 1.0), "auroc": (0.6, 0.8)},
        "b": {"balanced_accuracy": (0.6, 0.7)},
    }
    out = without_undefined(ci, summary)
    assert np.isnan(out["a"]["balanced_accuracy"]).all() and np.isnan(out["a"]["tnr"]).all()
    assert out["a"]["auroc"] == (0.6, 0.8) and out["b"] == ci["b"]
