"""A study spread over machines with DVC itself (README, "Past one machine"), on a tiny lift
profile of its own: the mechanism (outputs and run-cache through one remote, per-seed stages
restored by the deciding machine) does not depend on how well the policy does, and at this size
each machine's chain costs DVC's per-stage bookkeeping, not computation. The smoke build's tests
(tests/test_e2e.py) check what the stages compute; this one checks what DVC re-runs where."""

import json
import shutil
import subprocess

import numpy as np
import polars as pl
import pytest
import yaml

from pipeline.core.profiles import profile_params
from pipeline.stores.schema import ID_ONLY
from tests.conftest import cli_in_process, dvc, run_env
from tests.test_e2e import git_commit, ran_stages, stale

pytestmark = pytest.mark.slow

# every claim of the paper, and the ones a user asks next, per condition (issue 50's list): the
# claims are named whatever the study's size; a method or fusion missing makes them "undefined"
CLAIM_NAMES = (
    "FPR <= alpha",
    "is the best method (id",
    "one method is the best (ood",
    "learned scores beat post-hoc ones (the paper's nine scores",
    "learned scores beat post-hoc ones (every score here",
    "the best learned score beats the best post-hoc one",
    "beats the length-only control (id",
    "beats the length-only control (ood",
    "the best method's balanced accuracy is about 0.78",
    "is top-1 as often as in the paper",
    "detects later than",
    "OOD is harder than ID",
    "a combination of the scores beats the best single method (id",
)


def of_seed(stage: str, n: int) -> bool:
    """A per-seed stage of training seed n: `<name>@<axes>-<n>`, or `evaluate-all@<n>`."""
    return stage.endswith((f"-{n}", f"@{n}"))


def tiny_study(smoke: dict) -> dict:
    """The smoke profile cut to one method, 2 demos, a 4-step policy and 4 + 3 short rollouts:
    8 stages per seed. Seed 0 is the only seed so far (machine A's)."""
    p = dict(smoke)
    p.update(methods=["logpZO"], fusions=[], seeds=[0])
    p["sim"] = {**p["sim"], "image_size": 32, "max_steps": {"lift": 40}}
    p["demos"] = {**p["demos"], "n": 2}
    p["policy"] = {**p["policy"], "crop": 32, "train": {**p["policy"]["train"], "epochs": 1, "max_steps": 4}}
    p["rollouts"] = {
        **p["rollouts"],
        "n": {"id": 4, "ood": 3},
        "max_steps": {"lift": 40},
        "frames_for": 1,
        "monitor_n": {"id": 1, "ood": 1},
    }
    p["calibration"] = {**p["calibration"], "split_seeds": [0], "n_pool": 3, "small_width_set": "undefined"}
    p["report"] = {**p["report"], "physical_examples": 1, "calibration_sizes": ["all"], "calibration_draws": 1}
    return p


def machine_a(project) -> dict:
    """Machine A: the tiny profile's seed 0 from scratch, committed and pushed with its run-cache
    to a local directory remote; returns its params."""
    p = tiny_study(profile_params("smoke", project))
    (project / "params.yaml").write_text(yaml.safe_dump(p))
    (project / "dvc.lock").unlink(missing_ok=True)  # (the committed lock is the default profile's)
    dvc(project, "repro")
    dvc(project, "remote", "add", "-d", "shared", str(project.parent / "dvc-remote"))
    git_commit(project, "machine A: seed 0")
    dvc(project, "push", "--run-cache")
    return p


def machine_b(project, p: dict) -> None:
    """Machine B: a clone that lists only seed 1 runs that seed's chain and nothing of seed 0's
    (its demos come from the remote), then pushes."""
    clone = project.parent / "machine-b"
    subprocess.run(["git", "clone", "-q", str(project), str(clone)], env=run_env(), check=True, capture_output=True)
    (clone / "params.yaml").write_text(yaml.safe_dump({**p, "seeds": [1]}))
    ran, _ = ran_stages(dvc(clone, "repro", "--pull"))  # --pull: missing outputs and the run-cache
    assert ran and all(of_seed(s, 1) or s in ("across-seeds", "report") for s in ran), ran
    assert "train-policy@lift-flow-1" in ran and not any(s.startswith("collect-demos") for s in ran), ran
    dvc(clone, "push", "--run-cache")
    shutil.rmtree(clone)


def check_per_seed_points(project, p: dict, setting: dict) -> None:
    """Each seed's point value in claims.json is that seed's own eval table's."""
    per_seed = setting["methods"]["id"]["logpZO"]["balanced_accuracy"]["per_seed"]
    assert len(per_seed) == 2
    for s, value in zip((0, 1), per_seed):
        ev = pl.read_parquet(project / f"reports/eval/s{s}/lift-flow-logpZO.parquet").filter(
            (pl.col("alpha") == p["conformal"]["alpha"])
            & (pl.col("modulation") == p["report"]["main_modulation"])
            & (pl.col("regime") == ID_ONLY)
            & (pl.col("condition") == "id")
        )
        expected = ev["balanced_accuracy"].drop_nans().drop_nulls().mean()
        if expected is None:  # no rollout of that kind at this size: the study says so with null
            assert value is None or np.isnan(value), value
        else:
            assert value == pytest.approx(expected, abs=1e-6)


def test_a_study_over_two_machines_and_a_third_seed(project):
    """Machines A (seed 0) and B (seed 1) each run their seed's chain and push outputs and
    run-cache to one remote; machine C (A's checkout with `seeds: [0, 1]`) pulls, and its `dvc
    repro` runs only the two stages that read every seed, restoring seed 1's from the run-cache.
    Then the claims are decided across both seeds, and listing a third seed makes only that
    seed's stages (and the two that read every seed) stale."""
    p = machine_a(project)
    machine_b(project, p)

    p["seeds"] = [0, 1]
    (project / "params.yaml").write_text(yaml.safe_dump(p))
    ran, restored = ran_stages(dvc(project, "repro", "--pull"))
    assert ran == {"across-seeds", "report"}, ran
    assert "train-policy@lift-flow-1" in restored and all(of_seed(s, 1) for s in restored), restored

    claims = json.loads((project / "reports/claims.json").read_text())
    setting = claims["settings"]["lift"]["flow"]
    assert claims["seeds"] == [0, 1] and setting["n_seeds"] == 2
    verdicts = {"supported", "contradicted", "consistent", "undecided", "undefined"}
    assert {c["verdict"] for c in setting["claims"]} <= verdicts
    names = " | ".join(c["claim"] for c in setting["claims"])
    for part in CLAIM_NAMES:
        assert part in names, (part, names)
    assert claims["rules"]["fpr_margin"] == p["claims"]["fpr_margin"]
    check_per_seed_points(project, p, setting)
    html = (project / "reports/index.html").read_text()
    assert html.index("decided across training seeds") < html.index("Training seed 0 in detail")
    table = cli_in_process(["results"], project)
    assert table.returncode == 0 and "| lift-flow |" in table.stdout and "dvc.lock md5" in table.stdout

    p["seeds"] = [0, 1, 2]
    (project / "params.yaml").write_text(yaml.safe_dump(p))
    changed = stale(project)
    assert changed and all(of_seed(s, 2) or s in ("across-seeds", "report") for s in changed), changed
    assert "train-policy@lift-flow-2" in changed
