"""Damaged upstream artifacts fail closed: the session's smoke reproduction (tests/conftest.py,
`smoke_build`) is copied once; each case damages one file of a copy, runs one stage through the CLI, and
expects exit 2, one line naming the problem, no traceback, no hang, and every file of the
project byte-identical afterwards (nothing replaced, nothing left behind)."""

import hashlib
import shutil
import subprocess
import sys

import numpy as np
import polars as pl
import pytest
import yaml

from tests.conftest import cli_in_process, run_env, smoke_outputs

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def built(smoke_build, tmp_path_factory):
    """The session's smoke reproduction: its artifacts and params, without DVC's and git's files."""
    root = smoke_outputs(smoke_build, tmp_path_factory.mktemp("built"), ("data", "models", "reports"))
    shutil.rmtree(root / "reports/timings", ignore_errors=True)
    return root


def chunk(store: str) -> str:
    return f"{store}/data/obs/c/0/0"


def truncate(path, keep=0.5):
    raw = path.read_bytes()
    path.write_bytes(raw[: int(len(raw) * keep)])


def flip_byte(path):
    raw = bytearray(path.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    path.write_bytes(bytes(raw))


def nan_score(path):
    df = pl.read_parquet(path)
    df.with_columns(
        pl.when(pl.int_range(pl.len()) == 3).then(np.nan).otherwise(pl.col("score")).alias("score")
    ).write_parquet(path)


def drop_episode(path):
    df = pl.read_parquet(path)
    df.filter(~((pl.col("condition") == "id") & (pl.col("episode_id") == df["episode_id"].max()))).write_parquet(path)


def null_role(path):
    df = pl.read_parquet(path)
    df.with_columns(
        pl.when(pl.int_range(pl.len()) == 0).then(None).otherwise(pl.col("role")).alias("role")
    ).write_parquet(path)


def edit_params(**dotted):
    def apply(root):
        path = root / "params.yaml"
        p = yaml.safe_load(path.read_text())
        for key, value in dotted.items():
            *parents, last = key.split(".")
            node = p
            for k in parents:
                node = node[k]
            node[last] = value
        path.write_text(yaml.safe_dump(p))

    return apply


ROLL = "data/rollouts/s0/lift-flow-id.zarr"
EVAL = ["evaluate", "--task", "lift", "--policy", "flow", "--method", "logpZO"]
SCORE = ["score", "--task", "lift", "--policy", "flow", "--method", "logpZO"]
TRAIN = ["train-score", "--task", "lift", "--policy", "flow", "--method"]
CASES = {
    "deleted rollout chunk": (lambda r: (r / chunk(ROLL)).unlink(), SCORE, "data/obs/c/0/0 is missing"),
    "truncated rollout chunk": (lambda r: truncate(r / chunk(ROLL)), SCORE, "the manifest records"),
    "flipped byte in a rollout chunk": (lambda r: flip_byte(r / chunk(ROLL)), SCORE, "cannot read"),
    "no episode_ends": (
        lambda r: shutil.rmtree(r / ROLL / "meta/episode_ends"),
        ["split", "--task", "lift", "--policy", "flow"],
        "meta/episode_ends/",
    ),
    "no manifest": (lambda r: (r / ROLL / "manifest.json").unlink(), SCORE, "no manifest.json"),
    "truncated rollout episodes.parquet": (
        lambda r: truncate(r / ROLL / "episodes.parquet"),
        ["split", "--task", "lift", "--policy", "flow"],
        "episodes.parquet has",
    ),
    "truncated demos chunk": (
        lambda r: truncate(r / "data/demos/lift.zarr/data/action/c/0/0"),
        ["train-policy", "--task", "lift", "--policy", "flow"],
        "the manifest records",
    ),
    "truncated features chunk": (
        lambda r: truncate(r / chunk("data/features/s0/lift-flow.zarr")),
        [*TRAIN, "RND"],
        "the manifest records",
    ),
    "truncated scores parquet": (
        lambda r: truncate(r / "data/scores/s0/lift-flow-logpZO.parquet"),
        EVAL,
        "cannot read",
    ),
    "NaN in scores": (
        lambda r: nan_score(r / "data/scores/s0/lift-flow-logpZO.parquet"),
        EVAL,
        "1 scores are NaN or infinite",
    ),
    "a test episode not scored": (
        lambda r: drop_episode(r / "data/scores/s0/lift-flow-logpZO.parquet"),
        EVAL,
        "have no scores",
    ),
    "null role in splits": (
        lambda r: null_role(r / "data/splits/s0/lift-flow.parquet"),
        EVAL,
        "missing values in role",
    ),
    "truncated splits parquet": (lambda r: truncate(r / "data/splits/s0/lift-flow.parquet"), EVAL, "cannot read"),
    "corrupt score nets.pt": (lambda r: truncate(r / "models/scores/s0/lift-flow-logpZO/nets.pt"), EVAL, "nets.pt"),
    "corrupt score.json": (lambda r: truncate(r / "models/scores/s0/lift-flow-logpZO/score.json"), SCORE, "score.json"),
    "missing score model": (
        lambda r: shutil.rmtree(r / "models/scores/s0/lift-flow-logpZO"),
        EVAL,
        "no trained score model",
    ),
    "corrupt policy model.pt": (
        lambda r: truncate(r / "models/policy/s0/lift-flow/model.pt"),
        ["rollouts", "--task", "lift", "--policy", "flow", "--condition", "id"],
        "model.pt",
    ),
    "corrupt policy model.pt (evaluate)": (
        lambda r: truncate(r / "models/policy/s0/lift-flow/model.pt"),
        EVAL,
        "model.pt",
    ),
    "missing policy": (lambda r: shutil.rmtree(r / "models/policy/s0/lift-flow"), EVAL, "no trained policy"),
    "corrupt policy config.json": (
        lambda r: truncate(r / "models/policy/s0/lift-flow/config.json"),
        ["embed-demos", "--task", "lift", "--policy", "flow"],
        "config.json",
    ),
    "score epochs 0": (edit_params(**{"scores.RND.epochs": 0}), [*TRAIN, "RND"], "scores.RND.epochs"),
    "score lr -1": (edit_params(**{"scores.RND.lr": -1.0}), [*TRAIN, "RND"], "scores.RND.lr"),
    "score lr that diverges": (
        edit_params(**{"scores.RND.lr": 1.0e30}),
        [*TRAIN, "RND"],
        "scores.RND: training diverged",
    ),
    "score hidden 'abc'": (edit_params(**{"scores.logpZO.hidden": "abc"}), [*TRAIN, "logpZO"], "scores.logpZO.hidden"),
    "SPARC dims past the action": (
        edit_params(**{"scores.SPARC.dims": [0, 1, 99]}),
        [*TRAIN, "SPARC"],
        "scores.SPARC.dims",
    ),
    "missing scores file": (
        lambda r: (r / "data/scores/s0/lift-flow-logpZO.parquet").unlink(),
        EVAL,
        "missing input data/scores/s0/lift-flow-logpZO.parquet",
    ),
}


def digest(root):
    return {
        f.relative_to(root).as_posix(): hashlib.sha256(f.read_bytes()).hexdigest()
        for f in sorted(root.rglob("*"))
        if f.is_file()
    }


@pytest.mark.parametrize("case", sorted(CASES))
def test_damaged_input_exits_2_and_touches_nothing(built, tmp_path, case):
    damage, args, message = CASES[case]
    root = tmp_path / "proj"
    shutil.copytree(built, root)
    damage(root)
    before = digest(root)
    r = cli_in_process(args, root)
    err = r.stderr.strip().splitlines()
    assert r.returncode == 2, r.stderr[-3000:]
    assert "Traceback" not in r.stderr and err and message in err[-1], r.stderr[-3000:]
    assert err[-1].startswith("error: ")
    assert digest(root) == before


def test_the_entry_point_fails_closed_as_in_process(built, tmp_path):
    """One case through `python -m pipeline` in a subprocess: the exit code and the one error
    line are the real entry point's, not only the in-process runner's."""
    damage, args, message = CASES["missing scores file"]
    root = tmp_path / "proj"
    shutil.copytree(built, root)
    damage(root)
    before = digest(root)
    r = subprocess.run(
        [sys.executable, "-m", "pipeline", *args], cwd=root, env=run_env(), capture_output=True, text=True, timeout=180
    )
    assert r.returncode == 2 and r.stderr.strip().splitlines()[-1] == cli_in_process(args, root).stderr.strip()
    assert message in r.stderr and "Traceback" not in r.stderr
    assert digest(root) == before
