"""evaluate-all: every task-policy's methods and fusions of one training seed, in one process,
each exactly as the `evaluate` and `evaluate-fusion` commands compute and write it (the same
functions, pipeline/evaluation/runs.py: the same files, the same bytes).

Why one stage per seed: an evaluation computes in ~1-3 s, and a DVC stage of its own costs
~6-17 s of process start and lock bookkeeping (more as the lock grows), so a seed's 13 methods
and 6 fusions as 19 stages spent most of their time outside the computation. What re-runs: any
change to the seed's scores, splits, score models or policies, or to the evaluation's params,
re-runs the seed's whole evaluation (a minute); other seeds' stay cached."""

from __future__ import annotations

from pathlib import Path

from pipeline.core.params import check_choices, load_params
from pipeline.core.progress import console
from pipeline.dag import spec
from pipeline.evaluation.ranking import fusions_of
from pipeline.evaluation.runs import fusion_run, method_run
from pipeline.evaluation.table import evaluation_params
from pipeline.policy import KINDS
from pipeline.scores import METHOD_NAMES
from pipeline.sim import TASKS

SPEC = spec("evaluate-all")


def run(params: Path = Path("params.yaml")) -> None:
    """Methods first, then fusions, task-policy by task-policy. Every output folder exists
    afterwards, even one no evaluation writes to (a profile without fusions): DVC caches each."""
    p = load_params(params, SPEC.params_for())
    check_choices("task", p["tasks"], TASKS)
    check_choices("policy", p["policies"], KINDS)
    check_choices("method", p["methods"], METHOD_NAMES)
    evaluation_params(p)  # every params error before the first evaluation writes anything
    fusions = [f.name for f in fusions_of(p)]
    jobs = [(t, pol, name) for t in p["tasks"] for pol in p["policies"] for name in (*p["methods"], *fusions)]
    for i, (task, policy, name) in enumerate(jobs, 1):
        console.rule(f"{i}/{len(jobs)}: {task}-{policy}-{name}")
        (fusion_run if name in fusions else method_run)(task, policy, name, p)
    SPEC.make_output_folders()  # the seed's folders, as the stage table names them
