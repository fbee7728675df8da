"""score-all: every task-policy's score methods of one training seed scored in one process, each
exactly as the `score` command scores it (pipeline/evaluation/scoring.py: the same bytes).

Why one stage per seed: a method's scoring takes seconds and a DVC stage of its own ~6-17 s of
start-up and lock bookkeeping. What re-runs: a change to any of the seed's score models or
rollouts (one method's `scores.<method>` retrains that method only, then re-scores the seed's
methods, a minute or two); other seeds' stay cached."""

from __future__ import annotations

from pathlib import Path

from pipeline.core.config import ComputeConfig
from pipeline.core.params import check_choices, load_params, validate
from pipeline.core.progress import console
from pipeline.dag import spec
from pipeline.evaluation.scoring import ReadOnce, score_run
from pipeline.policy import KINDS
from pipeline.scores import METHOD_NAMES
from pipeline.sim import TASKS
from pipeline.stores.rollout_stores import open_rollouts

SPEC = spec("score-all")


def run(params: Path = Path("params.yaml")) -> None:
    p = load_params(params, SPEC.params_for())
    check_choices("task", p["tasks"], TASKS)
    check_choices("policy", p["policies"], KINDS)
    check_choices("method", p["methods"], METHOD_NAMES)
    validate(ComputeConfig, p["compute"], "compute")  # before the first method's scores are written
    pairs = [(t, pol) for t in p["tasks"] for pol in p["policies"]]
    n, i = len(pairs) * len(p["methods"]), 0
    for task, policy in pairs:  # each condition's store decoded once for all the methods
        stores = {c: ReadOnce(open_rollouts(task, policy, c)) for c in p["conditions"]}
        for method in p["methods"]:
            i += 1
            console.rule(f"{i}/{n}: {task}-{policy}-{method}")
            score_run(task, policy, method, p, stores)
    SPEC.make_output_folders()  # the seed's folders, as the stage table names them
