"""The tiny end-to-end run: `dvc repro` on the smoke profile in a temporary copy, which always
calibrates a finite band (the smoke policy succeeds often enough), then: the exported detector
against reports/eval, the monitor, offline `dvc plots show`, and the invalidation rules (alpha
re-runs only evaluate and report; one method's hyperparameters re-run only that method's
stages; a code edit re-runs exactly the stages that import it), and the shared-remote round
trip (push, clone, pull: nothing to re-run). A study over machines: tests/test_e2e_machines.py."""

import itertools
import json
import shutil
import subprocess

import polars as pl
import pytest
import yaml

from pipeline.stores.episodes import EpisodeStore
from pipeline.stores.schema import ID_ONLY
from tests.conftest import VENV_BIN, dvc, run_env
from tests.test_plots_offline import REMOTE


def check_exported_detector(project, p):
    """The evaluate stage's detector, stepped through the ID test rollouts of the split seed it
    was calibrated on, gives that split's TPR and TNR in reports/eval."""
    import numpy as np

    from pipeline.detector.fused import load_detector

    task, pol, alpha = p["tasks"][0], p["policies"][0], p["conformal"]["alpha"]
    # STAC's streaming sum is checked in tests/detector/test_single.py; combined_mean is the
    # smoke profile's exact combination of logpZO and RND_OE (pipeline/calibration/combination.py)
    for method in ("logpZO", "RND_OE", "combined_mean"):
        det = load_detector(project / f"models/detectors/s0/{task}-{pol}-{method}")
        seed0 = det.meta["split_seed"]  # the first split seed that gave a band
        assert det.meta["alpha"] == alpha and seed0 in p["calibration"]["split_seeds"]
        store = EpisodeStore(project / f"data/rollouts/s0/{task}-{pol}-id.zarr")
        splits = pl.read_parquet(project / f"data/splits/s0/{task}-{pol}.parquet").filter(
            (pl.col("split_seed") == seed0)
            & (pl.col("regime") == ID_ONLY)
            & (pl.col("condition") == "id")
            & (pl.col("role") == "test")
        )
        ids = store.episodes["episode_id"].to_list()
        flagged, failed = [], []
        for eid, success in zip(splits["episode_id"], splits["success"]):
            i = ids.index(eid)
            det.reset()
            obs, act = store.episode(i, "obs"), store.episode(i, "action")
            flagged.append(any(det.step(obs[k], act[k]).flagged for k in range(len(obs))))
            failed.append(not success)
        flagged, failed = np.array(flagged), np.array(failed)
        row = pl.read_parquet(project / f"reports/eval/s0/{task}-{pol}-{method}.parquet").filter(
            (pl.col("split_seed") == seed0)
            & (pl.col("regime") == ID_ONLY)
            & (pl.col("condition") == "id")
            & (pl.col("modulation") == p["report"]["main_modulation"])
            & (pl.col("alpha") == alpha)
        )
        assert len(row) == 1
        if failed.any():
            assert np.isclose((flagged & failed).sum() / failed.sum(), row["tpr"][0]), method
        if (~failed).any():
            assert np.isclose((~flagged & ~failed).sum() / (~failed).sum(), row["tnr"][0]), method


def check_calibrated(project, p):
    """The smoke profile always calibrates: every method's ID-only band is finite at the main
    alpha on every split seed (the split stage stops when a width set is too small for it), and
    every exported detector is available."""

    task, pol, alpha = p["tasks"][0], p["policies"][0], p["conformal"]["alpha"]
    for m in p["methods"]:
        ev = pl.read_parquet(project / f"reports/eval/s0/{task}-{pol}-{m}.parquet").filter(
            (pl.col("regime") == "id_only") & (pl.col("condition") == "id") & (pl.col("alpha") == alpha)
        )
        assert ev["h"].is_finite().all(), (m, ev.select("split_seed", "h", "n_mean", "n_width", "note"))
        det = json.loads((project / f"models/detectors/s0/{task}-{pol}-{m}/detector.json").read_text())
        assert "unavailable" not in det and det["finite"], (m, det.get("unavailable"))


def check_code_edits_invalidate_their_stages(project):
    """A comment-only edit re-runs the stages that import the file, and only those."""
    p = yaml.safe_load((project / "params.yaml").read_text())
    task, pol = p["tasks"][0], p["policies"][0]
    for rel, expect in (
        ("pipeline/sim/perturbations.py", {f"rollouts@{task}-{pol}-{c}-0" for c in p["conditions"]}),
        (
            "pipeline/scores/logpZO.py",
            {f"train-score@{task}-{pol}-logpZO-0", "score-all@0", "evaluate-all@0"},
        ),
    ):
        path = project / rel
        original = path.read_text()
        path.write_text(original + "# a comment-only edit\n")
        changed = stale(project)
        path.write_text(original)
        assert expect <= changed, (rel, changed)
        if rel.startswith("pipeline/scores"):  # (every fusion reads the method registry)
            assert all(
                s.endswith("-logpZO-0") or s in ("score-all@0", "evaluate-all@0", "across-seeds", "report")
                for s in changed
            ), changed
        else:
            assert not any(s.startswith(("collect-demos", "train-policy", "embed-demos")) for s in changed), changed
    assert stale(project) == set()


def check_shared_remote(project, remote):
    """The README's team workflow: push every artifact and the run-cache to a shared remote;
    a fresh clone pulls them and `dvc repro` has nothing to run."""
    dvc(project, "push", "--run-cache")
    assert any(remote.rglob("*")), "nothing was pushed"
    clone = project.parent / "clone"
    subprocess.run(["git", "clone", "-q", str(project), str(clone)], env=run_env(), check=True, capture_output=True)
    dvc(clone, "pull", "--run-cache")
    assert stale(clone) == set()
    out = dvc(clone, "repro")
    assert "Running stage" not in out, out[-2000:]
    assert (clone / "reports/metrics.json").read_bytes() == (project / "reports/metrics.json").read_bytes()
    shutil.rmtree(clone)


def run_to_evaluate(project, params: dict, task: str, methods: list[str]) -> tuple[EpisodeStore, dict]:
    """Write `params`, run every stage from collect-demos to evaluate-all for the flow policy on
    `task` and `methods` (params must list the same: evaluate-all reads them), fanned out as
    dvc.yaml's matrices are, in the stage table's (the DAG's) order, in this process; return the
    task's demo store and the trained policy's config.json.
    The tiny per-task tests use it: the smoke test above already runs the same stages through
    `dvc repro`, and each DVC stage costs ~10 s of process start and bookkeeping."""
    import importlib

    from pipeline.core import paths
    from pipeline.dag import STAGES

    (project / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    values = {"task": [task], "policy": ["flow"], "condition": params["conditions"], "method": methods}
    last = [s.name for s in STAGES].index("evaluate-all")
    with paths.use_root(project):
        for spec in STAGES[: last + 1]:
            if not spec.dvc:
                continue
            run = importlib.import_module(f"pipeline.stages.{spec.module}").run
            axes = [a for a in spec.axes if a != "seed"]  # seed 0: the stages resolve it themselves
            for combo in itertools.product(*(values[a] for a in axes)):
                run(**dict(zip(axes, combo)), params=project / "params.yaml")
    meta = json.loads((project / f"models/policy/s0/{task}-flow/config.json").read_text())
    return EpisodeStore(project / f"data/demos/{task}.zarr"), meta


def run_monitor(project, condition: str) -> subprocess.CompletedProcess:
    """`python -m pipeline monitor` on the smoke profile's lift-flow rollouts of `condition`."""
    args = ["monitor", "--task", "lift", "--policy", "flow", "--condition", condition]
    return subprocess.run(
        [str(VENV_BIN / "python"), "-m", "pipeline", *args],
        cwd=project,
        env=run_env(),
        capture_output=True,
        text=True,
        timeout=600,
    )


def stale(project) -> set[str]:
    return set(json.loads(dvc(project, "status", "--json") or "{}"))


@pytest.mark.slow
def test_dvc_repro_smoke_and_invalidation(smoke_copy):
    project = smoke_copy
    assert stale(project) == set()
    p = yaml.safe_load((project / "params.yaml").read_text())
    for task in p["tasks"]:
        assert (project / f"data/demos/{task}.zarr/meta/episode_ends").exists()
        for pol in p["policies"]:
            assert (project / f"models/policy/s0/{task}-{pol}/model.pt").exists()
            for cond in p["conditions"]:
                assert (project / f"data/rollouts/s0/{task}-{pol}-{cond}.zarr/episodes.parquet").exists()
            for m in p["methods"]:
                assert (project / f"reports/eval/s0/{task}-{pol}-{m}.parquet").exists()
    metrics = json.loads((project / "reports/metrics.json").read_text())
    fusions = [f["name"] for f in p["fusions"]]
    assert set(metrics[p["tasks"][0]][p["policies"][0]]["id"]) == set(p["methods"]) | set(fusions)
    for f in fusions:
        assert (project / f"models/detectors/s0/lift-flow-{f}/fusion.json").exists()
    assert (project / "reports/index.html").exists()
    check_calibrated(project, p)
    check_exported_detector(project, p)
    monitor = run_monitor(project, "ood")
    assert monitor.returncode == 0, monitor.stderr[-3000:]
    monitored = EpisodeStore(project / "data/monitor/s0/lift-flow-ood.zarr")
    assert monitored.n_episodes == p["rollouts"]["monitor_n"]["ood"] and "det_flag" in monitored.keys
    assert stale(project) == set()  # the monitor is not a DVC stage
    # (a fusion's monitor: tests/detector/test_fused.py, against its offline decisions)
    page = project / "plots/index.html"
    dvc(project, "plots", "show", "-o", "plots")
    assert "vegaEmbed(" in page.read_text() and not REMOTE.search(page.read_text())
    shutil.rmtree(project / "plots")

    check_code_edits_invalidate_their_stages(project)
    # (a same-seed retrain writes the same policy bytes, so nothing downstream re-runs:
    # tests/stages/test_train_policy.py checks the bytes, which saves a retrain here)

    original = (project / "params.yaml").read_text()
    p["conformal"]["alpha"] = 0.5
    (project / "params.yaml").write_text(yaml.safe_dump(p))
    changed = stale(project)
    # the split stage checks its width sets against alpha; it writes the same splits, so it
    # re-runs nothing downstream of it
    allowed = {"split@lift-flow-0", "evaluate-all@0", "across-seeds", "report"}
    assert "evaluate-all@0" in changed and changed <= allowed, changed

    p = yaml.safe_load(original)
    p["scores"]["RND_OE"]["epochs"] = 3
    (project / "params.yaml").write_text(yaml.safe_dump(p))
    changed = stale(project)
    # RND_OE's own stages (dvc status lists the first stale stage of a chain: the fusion that reads
    # RND_OE's scores re-run after them, when those scores change) and the report
    assert changed and all(
        s.endswith("-RND_OE-0") or s in ("score-all@0", "evaluate-all@0", "across-seeds", "report") for s in changed
    ), changed
    assert any(s.startswith("train-score@") for s in changed)

    # one condition's rollout count re-runs that condition's rollouts only (rollouts.n.<condition>)
    p = yaml.safe_load(original)
    p["rollouts"]["n"]["ood"] += 1
    (project / "params.yaml").write_text(yaml.safe_dump(p))
    assert stale(project) == {"rollouts@lift-flow-ood-0"}

    # the README's sweep workflow: experiments on a committed baseline, compared with exp show
    (project / "params.yaml").write_text(original)
    remote = project.parent / "dvc-remote"
    dvc(project, "remote", "add", "-d", "shared", str(remote))
    for args in (["add", "-A"], ["commit", "-qm", "baseline"]):
        subprocess.run(["git", *args], cwd=project, env=run_env(), check=True, capture_output=True)
    check_shared_remote(project, remote)
    dvc(project, "exp", "run", "--queue", "-S", "conformal.alpha=0.2,0.5")
    assert dvc(project, "queue", "status").count("Queued") == 2
    dvc(project, "queue", "remove", "--all")
    # a report-only key, so the experiment re-runs one stage (what alpha re-runs is checked above)
    out = dvc(project, "exp", "run", "-S", "report.physical_examples=1")
    ran = {line.split("'")[1] for line in out.splitlines() if line.startswith("Running stage '")}
    assert ran == {"report"}, ran
    shown = json.loads(dvc(project, "exp", "show", "--json"))
    assert "physical_examples" in json.dumps(shown)


def ran_stages(out: str) -> tuple[set[str], set[str]]:
    """The stages a `dvc repro` ran, and those it restored from the run-cache, from its log."""
    ran = {line.split("'")[1] for line in out.splitlines() if line.startswith("Running stage '")}
    restored = {line.split("'")[1] for line in out.splitlines() if "is cached - skipping run" in line}
    return ran, restored


def git_commit(project, message: str) -> None:
    for args in (["add", "-A"], ["commit", "-qm", message]):
        subprocess.run(["git", *args], cwd=project, env=run_env(), check=True, capture_output=True)
