import contextlib
import io
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from pipeline.core import portable  # noqa: E402  (imports no numerical library)

os.environ.setdefault("MUJOCO_GL", "egl")
# Tests that call a stage in-process compute at the level `python -m pipeline` pins (numpy and
# torch read these when they load, which is after this file); one OpenMP/BLAS thread per
# process, which also suits `make test`'s two workers on 2 cores.
if not portable.unpinned():
    os.environ.update(portable.PINS)
# OpenMP threads that sleep, not spin, while they wait (bytes do not depend on it)
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
ROOT = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent


def pytest_collection_modifyitems(items):
    """Every test that reads the session's smoke reproduction runs on one xdist worker (group
    "smoke"), so that it is built once; the other worker takes the rest meanwhile."""
    for item in items:
        if "smoke_build" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.xdist_group("smoke"))


@pytest.fixture(scope="session")
def lift_env():
    from pipeline.sim.env import make_env

    env = make_env("lift", image_size=64, max_steps=120)
    yield env
    env.close()


def project_copy(dst: Path) -> Path:
    """Copy the tracked project files into `dst` and make it a fresh git repo."""
    files = subprocess.run(
        ["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT, check=True, capture_output=True, text=True
    ).stdout.split()
    for rel in files:
        src = ROOT / rel
        if src.is_file():
            (dst / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst / rel)
    subprocess.run(["git", "init", "-q"], cwd=dst, check=True)
    return dst


def run_env() -> dict:
    env = dict(os.environ)
    env["PATH"] = f"{VENV_BIN}{os.pathsep}{env.get('PATH', '')}"
    for key, value in (
        ("GIT_AUTHOR_NAME", "test"),
        ("GIT_AUTHOR_EMAIL", "test@example.com"),
        ("GIT_COMMITTER_NAME", "test"),
        ("GIT_COMMITTER_EMAIL", "test@example.com"),
    ):
        env.setdefault(key, value)  # dvc exp commits experiment refs
    return env


@pytest.fixture(scope="module")
def tiny_flow_policy(tmp_path_factory) -> Path:
    """One tiny untrained flow policy, saved once per module: its init draws from torch's global
    RNG, so runs whose bytes a test compares must all load this one copy."""
    from tests.policy.test_model import tiny_policy

    path = tmp_path_factory.mktemp("policy") / "lift-flow"
    tiny_policy("flow").eval().save(path)
    return path


def policy_project(root: Path, params: dict, policy: Path) -> Path:
    """A project root holding `params` as params.yaml and a copy of `policy` as lift-flow's."""
    import yaml

    root.mkdir(parents=True, exist_ok=True)
    (root / "params.yaml").write_text(yaml.safe_dump(params))
    shutil.copytree(policy, root / "models/policy/s0/lift-flow")
    return root


@pytest.fixture
def project(tmp_path):
    return project_copy(tmp_path / "proj")


def dvc(project, *args, timeout=1500):
    r = subprocess.run(["dvc", *args], cwd=project, env=run_env(), capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return r.stdout


@pytest.fixture(scope="session")
def smoke_build(tmp_path_factory) -> Path:
    """One `dvc repro` of the smoke profile for the whole session, in a temporary project copy:
    the end-to-end tests and the damaged-input tests read it instead of each building their own.
    Read it only; a test that changes files works on `smoke_copy`."""
    project = project_copy(tmp_path_factory.mktemp("smoke") / "proj")
    from pipeline.core.profiles import render

    (project / "params.yaml").write_text(render("smoke", project))
    # the committed lock holds the default profile's stages, which this profile does not define:
    # DVC re-reads and rewrites the whole lock after every stage (in round-trip YAML, ~0.2 s per
    # 10 KB), so starting without it saves ~5 s on each of the smoke profile's stages
    (project / "dvc.lock").unlink(missing_ok=True)
    dvc(project, "repro")
    return project


def smoke_outputs(smoke_build: Path, root: Path, folders: tuple[str, ...]) -> Path:
    """The smoke reproduction's `folders` and params.yaml copied into `root`, without DVC's and
    git's files: for tests that run stages on its outputs directly."""
    for folder in folders:
        shutil.copytree(smoke_build / folder, root / folder)
    shutil.copy(smoke_build / "params.yaml", root / "params.yaml")
    return root


@pytest.fixture
def smoke_copy(smoke_build, tmp_path) -> Path:
    """A private copy of the session's smoke reproduction (its DVC cache and git repo included)."""
    return Path(shutil.copytree(smoke_build, tmp_path / "proj", symlinks=True))


def method_hparams(name: str, **overrides) -> dict:
    """A score method's `scores.<name>` section of the default profile, with overrides (tests
    shrink epochs and widths; every key stays explicit, as the configs require)."""
    import yaml

    base = yaml.safe_load((ROOT / "params.yaml").read_text())["scores"][name] or {}
    return {**base, **overrides}


def id_rollout_row(episode: int, length: int, success_step: int) -> dict:
    """One ID rollout's row of a rollout store's episode table (ROLLOUT_EPISODES), reset seed =
    episode, never bumped or monitored; `success_step` -1 for a failure."""
    return {
        "episode_id": episode,
        "seed": episode,
        "condition": "id",
        "length": length,
        "success": success_step >= 0,
        "success_step": success_step,
        "bump_step": -1,
        "detected_call": None,
        "detected_step": None,
    }


@dataclass(frozen=True)
class CliResult:
    returncode: int
    stdout: str
    stderr: str


def cli_in_process(args: list[str], cwd: Path) -> CliResult:
    """`python -m pipeline ARGS` in this process: the same Typer app and error handling, without
    the ~3 s of interpreter start and imports per call. For tests of failures that happen before
    any worker starts (bad params, damaged inputs); tests/test_cli.py runs the real entry point."""
    from pipeline.cli import main

    out, err, old = io.StringIO(), io.StringIO(), os.getcwd()
    code = 0
    try:
        os.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            main(args)
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    finally:
        os.chdir(old)
    return CliResult(code, out.getvalue(), err.getvalue())
