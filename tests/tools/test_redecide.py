"""Re-deciding a committed study from its per-seed values (tools/redecide.py): the intervals are
the t intervals of those values, and the power statement is the iterated t calculation."""

import json
import re

import numpy as np
import pytest

from pipeline.core.errors import PipelineError
from pipeline.evaluation.across_seeds import t_interval
from tests.conftest import ROOT
from tools.redecide import redecide

CAN = ROOT / "docs" / "locks" / "study-can-bee9b10.claims.json"


def test_a_committed_study_re_decided_from_its_per_seed_values():
    old = json.loads(CAN.read_text())
    new = redecide(old, margin=0.025)
    s = new["settings"]["can"]["flow"]
    bal = s["methods"]["id"]["RND_OE"]["balanced_accuracy"]
    assert bal["per_seed"] == pytest.approx(
        old["settings"]["can"]["flow"]["methods"]["id"]["RND_OE"]["balanced_accuracy"]["per_seed"]
    )
    assert bal["ci"] == pytest.approx(list(t_interval(bal["per_seed"], bounds=(0.0, 1.0))), abs=1e-6)
    assert s["power"]["id"]["seeds_needed"] == 5 and s["power"]["ood"]["seeds_needed"] == 21
    claims = {c["claim"]: c for c in s["claims"]}
    group = claims["the best learned score beats the best post-hoc one (every score here; id)"]
    d = np.array(s["methods"]["id"]["RND_OE"]["balanced_accuracy"]["per_seed"]) - np.array(
        s["methods"]["id"]["PCA_kmeans"]["balanced_accuracy"]["per_seed"]
    )
    assert group["numbers"]["ci"] == pytest.approx(list(t_interval(d)), abs=1e-6) and group["verdict"] == "undecided"
    assert s["prob_improvement"] is None  # needs the rollout replicates the claims file does not keep


STUDY_CAN = ROOT / "docs" / "locks" / "study-can-ce67d4c.claims.json"


def test_issue_54s_can_study_re_decided_gives_its_own_table_bar_the_replicates():
    """Every interval and verdict the study reported follows from its per-seed values alone:
    re-deciding them (with the profile's fusions, so the combination claims are asked) prints the
    same table, less P(combination > best), which needs the rollout replicates."""
    from pipeline.core.params import load_params
    from pipeline.report.claims_section import claims_markdown

    study = json.loads(STUDY_CAN.read_text())
    params = load_params(ROOT / "profiles" / "default.yaml", ["methods", "fusions"])
    new = redecide(study, margin=study["rules"]["fpr_margin"], params=params)
    strip = re.compile(r"; P\(better\) [0-9.]+")
    assert claims_markdown(new, "") == strip.sub("", claims_markdown(study, ""))
    combos = [c for c in new["settings"]["can"]["flow"]["claims"] if "per_combination" in (c.get("numbers") or {})]
    per = [p for c in combos for p in c["numbers"]["per_combination"].values()]
    assert len(combos) == 2 and per and all(p["p_better"] is None for p in per)


def test_a_detector_neither_a_method_nor_a_fusion_of_the_params_is_refused():
    from tools.redecide import detectors_of

    params = {"methods": ["logpZO", "duration"], "fusions": []}
    with pytest.raises(PipelineError, match=r"\['mystery'\]"):
        detectors_of(["logpZO", "duration", "mystery"], params)
    assert detectors_of(["duration", "logpZO"], params) == (["logpZO", "duration"], (), ())  # the stage's order
