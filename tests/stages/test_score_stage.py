"""The score stage on a small real rollout store: every method reads what it needs (the
recorded STAC divergences and ACE entropies included), and a store recorded before ACE
existed gets a message that says to re-run the rollouts."""

import numpy as np
import polars as pl
import pytest
import yaml

from pipeline.core import paths
from pipeline.core.errors import PipelineError
from pipeline.evaluation.scoring import ReadOnce
from pipeline.scores import make_method
from pipeline.stages import score, score_all
from pipeline.stores.episodes import EpisodeStoreWriter
from pipeline.stores.schema import ROLLOUT_EPISODES
from tests.conftest import id_rollout_row, method_hparams

D, H, DA = 6, 16, 7
NORM = {"low": [-1.0] * DA, "high": [1.0] * DA}


def write_store(path, rng, keys=("obs", "action", "stac", "ace", "t_env")):
    w = EpisodeStoreWriter(path)
    for e, n in enumerate((3, 5)):
        arrays = {
            "obs": rng.normal(size=(n, D)).astype(np.float32),
            "action": rng.normal(size=(n, H, DA)).astype(np.float32),
            "stac": rng.random(n).astype(np.float32),
            "ace": rng.random(n).astype(np.float32),
            "t_env": 8 * np.arange(n, dtype=np.int64),
        }
        w.add(
            {k: v for k, v in arrays.items() if k in keys},
            id_rollout_row(e, 8 * n, 8 * n),
        )
    w.close(schema=ROLLOUT_EPISODES)


@pytest.fixture
def root(tmp_path):
    rng = np.random.default_rng(0)
    for c in ("id", "ood"):
        write_store(tmp_path / f"data/rollouts/s0/lift-flow-{c}.zarr", rng)
    for m, hp in (("ACE", {"cell_fraction": 0.03}), ("STAC", {"units": "env"})):
        norm = {**NORM, "paths": {"dims": [0, 1, 2], "delta": True, "range": [1.0, 1.0, 1.0]}}
        make_method(m, **hp).fit(rng.normal(size=(4, D)), rng.normal(size=(4, H, DA)), action_norm=norm).save(
            tmp_path / f"models/scores/s0/lift-flow-{m}"
        )
    (tmp_path / "params.yaml").write_text(
        yaml.safe_dump({"compute": {"threads": 1, "device": "cpu"}, "conditions": ["id", "ood"]})
    )
    with paths.use_root(tmp_path):
        yield tmp_path


def test_recorded_scores_come_through(root):
    from pipeline.stores.episodes import EpisodeStore

    score.run("lift", "flow", "ACE", root / "params.yaml")
    score.run("lift", "flow", "STAC", root / "params.yaml")
    ace = pl.read_parquet(paths.scores("lift", "flow", "ACE")).filter(pl.col("condition") == "id")
    np.testing.assert_array_equal(
        ace["score"].to_numpy(), EpisodeStore(root / "data/rollouts/s0/lift-flow-id.zarr").read("ace")
    )
    stac = pl.read_parquet(paths.scores("lift", "flow", "STAC")).filter(pl.col("condition") == "id")
    assert stac.height == 8 and (stac.filter(pl.col("episode_id") == 1)["call"].to_list() == list(range(5)))


def test_a_store_without_ace_says_re_run_rollouts(root):
    write_store(
        root / "data/rollouts/s0/lift-flow-id.zarr", np.random.default_rng(1), keys=("obs", "action", "stac", "t_env")
    )
    with pytest.raises(PipelineError, match="re-run rollouts"):
        score.run("lift", "flow", "ACE", root / "params.yaml")


def test_score_all_writes_each_methods_bytes_of_the_score_command(root):
    """score-all decodes each store once for every method (ReadOnce) and writes what `score`
    writes method by method; a method that changed its inputs in place would not reach the next."""
    logpzo = make_method("logpZO", **method_hparams("logpZO", hidden=16, layers=1, epochs=1, batch_size=32))
    rng = np.random.default_rng(2)
    logpzo.fit(rng.normal(size=(16, D)).astype(np.float32), rng.normal(size=(16, H, DA)).astype(np.float32))
    logpzo.save(root / "models/scores/s0/lift-flow-logpZO")
    methods = ["logpZO", "ACE", "STAC"]
    for m in methods:
        score.run("lift", "flow", m, root / "params.yaml")
    one_by_one = {m: paths.scores("lift", "flow", m).read_bytes() for m in methods}
    p = yaml.safe_load((root / "params.yaml").read_text())
    p.update(tasks=["lift"], policies=["flow"], methods=methods)
    (root / "params.yaml").write_text(yaml.safe_dump(p))
    for m in methods:
        paths.scores("lift", "flow", m).unlink()
    score_all.run(root / "params.yaml")
    assert {m: paths.scores("lift", "flow", m).read_bytes() for m in methods} == one_by_one


def test_read_once_hands_out_copies(root):
    from pipeline.stores.episodes import EpisodeStore

    store = ReadOnce(EpisodeStore(root / "data/rollouts/s0/lift-flow-id.zarr"))
    first = store.read("obs")
    first[:] = 0.0
    assert not np.array_equal(store.read("obs"), first) and store.n_episodes == 2
