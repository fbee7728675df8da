"""Ctrl-C (SIGINT to the process group, as a terminal sends it) stops the simulation stages
within seconds with exit 130 and a message naming the checkpoints; the rerun resumes from
them. For the rollouts (both backends; the Ray run resumes on the process pool, which its
checkpoints allow) the resumed store is compared with an uninterrupted run's; the demos'
resume is compared in bytes in process (tests/stages/test_collect_demos.py, which also
checks that only the attempts after the checkpoints run again), so here it is only checked
to finish whole. Two workers, so the pool is real."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from pipeline.stores.episodes import EpisodeStore
from tests.conftest import policy_project, run_env

# one xdist worker for the module: its uninterrupted reference runs are shared (see below)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("interrupts")]

PARAMS = {
    "scores": {"STAC": {"units": "env"}, "ACE": {"cell_fraction": 0.03}},
    "sim": {"image_size": 32, "max_steps": {"lift": 100}},
    "demos": {
        "n": 4,
        "workers": 2,
        "noise": {"lift": 0.07},
        "max_attempts_factor": 5.0,
        "source": "scripted",
        "robomimic": {},
        "replay_tolerance": 0.05,
    },
    "compute": {"device": "cpu"},
    "ray": {"address": "", "num_gpus_per_worker": 0},
    "rollouts": {
        "n": {"id": 6},  # one checkpoint per episode: the interrupt comes after the first, five are left
        "workers": 2,
        "backend": "processes",
        "stop_on_success": True,
        "stac_samples": 4,
        "frames_for": 0,
        "checkpoint_every": 1,
        "max_steps": {"lift": 40},
        "success_coverage": 0.95,
        "perturbations": {},
    },
}
STAGES = {
    "rollouts": (
        ["rollouts", "--task", "lift", "--policy", "flow", "--condition", "id"],
        "data/rollouts/s0/.lift-flow-id.zarr.partial",
        "data/rollouts/s0/lift-flow-id.zarr",
    ),
    "collect-demos": (["collect-demos", "--task", "lift"], "data/demos/.lift.zarr.partial", "data/demos/lift.zarr"),
}
STAGES["rollouts-ray"] = STAGES["rollouts"]  # the same stage on the Ray backend (a local instance)
BACKEND = {"rollouts-ray": "ray"}


def params_for(stage: str) -> dict:
    return {**PARAMS, "rollouts": {**PARAMS["rollouts"], "backend": BACKEND.get(stage, "processes")}}


def _cli(cwd, args, **kw):
    return subprocess.Popen(
        [sys.executable, "-m", "pipeline", *args],
        cwd=cwd,
        env=run_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kw,
    )


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory, tiny_flow_policy):
    """The rollouts' store from one uninterrupted run on the process pool: the Ray variant is
    compared with it too (the Ray backend's bytes on a private instance), which saves a Ray run."""
    done = {}

    def store(stage: str) -> Path:
        args, _, out = STAGES[stage]
        key = tuple(args)
        if key not in done:
            ref = policy_project(tmp_path_factory.mktemp("ref"), PARAMS, tiny_flow_policy)  # the process pool
            proc = _cli(ref, args)
            assert proc.wait(timeout=600) == 0, proc.communicate()[1][-2000:]
            done[key] = ref / out
        return done[key]

    return store


@pytest.mark.parametrize("stage", sorted(STAGES))
def test_ctrl_c_exits_130_names_checkpoints_and_resumes(tmp_path, stage, uninterrupted, tiny_flow_policy):
    if BACKEND.get(stage) == "ray":
        pytest.importorskip("ray", reason="the Ray backend needs the extra: pip install -e '.[ray]'")
    args, partial, out = STAGES[stage]
    reference = uninterrupted(stage) if stage.startswith("rollouts") else None
    policy_project(tmp_path / "run", params_for(stage), tiny_flow_policy)

    proc = _cli(tmp_path / "run", args, start_new_session=True)
    first = tmp_path / "run" / partial / "chunk-00000.zarr" / "manifest.json"
    deadline = time.time() + 300
    while not first.exists() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, "finished before it could be interrupted: " + proc.communicate()[1][-2000:]
    t0 = time.time()
    os.killpg(proc.pid, signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        pytest.fail("Ctrl-C did not stop the stage within 20 s")
    assert proc.returncode == 130, err[-2000:]
    assert time.time() - t0 < 10
    assert "checkpointed in" in err and partial in err and "Traceback" not in err, err[-2000:]
    assert not (tmp_path / "run" / out).exists()
    kept = sorted((tmp_path / "run" / partial).glob("chunk-*.zarr"))
    assert kept  # what was finished is kept

    if BACKEND.get(stage) == "ray":  # a Ray run's checkpoints resume on the process pool (the same bytes)
        (tmp_path / "run" / "params.yaml").write_text(yaml.safe_dump(params_for("rollouts")))
    again = _cli(tmp_path / "run", args)
    assert again.wait(timeout=600) == 0, again.communicate()[1][-2000:]
    assert not (tmp_path / "run" / partial).exists()
    got = EpisodeStore(tmp_path / "run" / out)
    if reference is None:  # the demos: all of them, each a success (the bytes: see the docstring)
        assert got.n_episodes == PARAMS["demos"]["n"] and got.episodes["success"].all()
        return
    want = EpisodeStore(reference)
    assert want.episodes.equals(got.episodes) and want.keys == got.keys
    for key in want.keys:
        np.testing.assert_array_equal(want.read(key), got.read(key))


def test_a_killed_worker_stops_the_stage_instead_of_hanging(tmp_path, tiny_flow_policy):
    args, partial, out = STAGES["rollouts"]
    policy_project(tmp_path, PARAMS, tiny_flow_policy)
    proc = _cli(tmp_path, args)
    first = tmp_path / partial / "chunk-00000.zarr" / "manifest.json"
    deadline = time.time() + 300
    while not first.exists() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    children = subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True, text=True).stdout.split()
    workers = [c for c in children if "spawn_main" in (Path("/proc") / c / "cmdline").read_text(errors="ignore")]
    assert workers, children
    os.kill(int(workers[0]), signal.SIGKILL)
    try:
        _, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail("the stage hung after a worker was killed")
    assert proc.returncode == 2 and "a worker process died" in err and "Traceback" not in err, err[-2000:]
    assert not (tmp_path / out).exists() and any((tmp_path / partial).glob("chunk-*.zarr"))
