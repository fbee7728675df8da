"""The split stage checks that every ID width set can hold a finite band at the main alpha:
too few successes stop it with the counts (no silent +inf band counted as TNR 1), or, with
`calibration.small_width_set: undefined`, it warns and writes the splits."""

import numpy as np
import polars as pl
import pytest
import yaml

from pipeline.calibration.splits import width_set_shortfalls
from pipeline.core import paths
from pipeline.core.errors import PipelineError
from pipeline.stages import split
from pipeline.stores.episodes import EpisodeStoreWriter
from pipeline.stores.schema import ROLLOUT_EPISODES
from tests.conftest import id_rollout_row

CALIBRATION = {
    "split_seeds": [0, 1],
    "n_pool": 12,
    "mean_fraction": 0.5,
    "ood_pool_fraction": 0.5,
    "pool_failures": "test",
    "small_width_set": "error",
}


def write_rollouts(path, successes: int, n: int = 16) -> None:
    w = EpisodeStoreWriter(path)
    for e in range(n):
        w.add(
            {"obs": np.zeros((2, 3), np.float32), "t_env": np.array([0, 8], np.int64)},
            id_rollout_row(e, 16, 12 if e < successes else -1),
        )
    w.close(schema=ROLLOUT_EPISODES)


@pytest.fixture
def root(tmp_path):
    with paths.use_root(tmp_path):
        yield tmp_path


def run(root, successes: int, alpha: float, **calibration) -> None:
    write_rollouts(paths.rollouts("lift", "flow", "id"), successes)
    p = {"conditions": ["id"], "calibration": {**CALIBRATION, **calibration}, "conformal": {"alpha": alpha}}
    (root / "params.yaml").write_text(yaml.safe_dump(p))
    split.run("lift", "flow", root / "params.yaml")


def test_enough_width_set_successes_write_the_splits(root):
    run(root, successes=16, alpha=0.25)  # a pool of 12 successes: 6 mean, 6 width; 0.25 needs 3
    df = pl.read_parquet(paths.splits("lift", "flow"))
    assert width_set_shortfalls(df, 3) == {} and width_set_shortfalls(df, 7) == {0: 6, 1: 6}


def test_too_few_width_set_successes_stop_the_stage_with_the_counts(root):
    # 4 successes of 16: each pool of 12 draws 2-4 of them, half to the width set; 0.05 needs 19
    with pytest.raises(PipelineError) as e:
        run(root, successes=4, alpha=0.05)
    msg = str(e.value)
    assert "lift-flow: a band at alpha=0.05 needs at least 19 width-set successes, found split seed 0:" in msg
    assert "split seed 1:" in msg and "calibration.n_pool (now 12)" in msg and "small_width_set" in msg
    assert not paths.splits("lift", "flow").exists()


def test_undefined_goes_on_and_says_so(root, capsys):
    run(root, successes=4, alpha=0.05, small_width_set="undefined")
    assert paths.splits("lift", "flow").exists()
    said = " ".join(capsys.readouterr().err.split())  # rich wraps the console's lines
    assert "needs at least 19 width-set successes" in said and "undefined" in said, said


@pytest.mark.parametrize("alpha", [0.0, 1.5, "0.1"])
def test_a_bad_alpha_is_named_before_anything_is_read(root, alpha):
    (root / "params.yaml").write_text(
        yaml.safe_dump({"conditions": ["id"], "calibration": CALIBRATION, "conformal": {"alpha": alpha}})
    )
    with pytest.raises(PipelineError, match=r"conformal.alpha must be in \(0, 1\)"):
        split.run("lift", "flow", root / "params.yaml")
