"""RND-OE (pipeline/scores/RND_OE.py): FIPER's nets (orthogonal init, zero biases, LeakyReLU,
a frozen target), the unsquared L2 score on O_t alone, early stopping on held-out calls,
separation of shifted embeddings, and a save/load round trip."""

import math

import numpy as np
import pytest
import torch

from pipeline.core.errors import PipelineError
from pipeline.scores import get_method, make_method

HP = dict(
    target=[32, 64],
    predictor=[32, 64, 32],
    out_dim=16,
    epochs=30,
    batch_size=64,
    lr=1e-3,
    weight_decay=1e-5,
    min_lr=1e-6,
    holdout=0.2,
    patience=5,
)


def test_nets_are_initialised_as_fipers():
    m = make_method("RND_OE", **HP).fit(np.random.default_rng(0).normal(size=(40, 6)), np.zeros((40, 4, 2)))
    m2 = make_method("RND_OE", **{**HP, "epochs": 1}).fit(np.zeros((40, 6)), np.zeros((40, 4, 2)))
    target = [x for x in m2.nets["target"] if isinstance(x, torch.nn.Linear)]
    assert [(x.in_features, x.out_features) for x in target] == [(6, 32), (32, 64), (64, 16)]
    pred = [x for x in m.nets["predictor"] if isinstance(x, torch.nn.Linear)]
    assert [(x.in_features, x.out_features) for x in pred] == [(6, 32), (32, 64), (64, 32), (32, 16)]
    assert all(isinstance(x, torch.nn.LeakyReLU) for x in list(m.nets["target"])[1::2])
    for layer in target:  # untrained: orthogonal rows (or columns) scaled by sqrt 2, zero bias
        w = layer.weight.detach().double()
        gram = w @ w.T if w.shape[0] <= w.shape[1] else w.T @ w
        np.testing.assert_allclose(gram.numpy(), 2.0 * np.eye(len(gram)), atol=1e-5)
        assert float(layer.bias.abs().max()) == 0.0
    assert not any(p.requires_grad for p in m.nets["target"].parameters())


def test_the_score_is_the_unsquared_distance_on_obs_only():
    rng = np.random.default_rng(1)
    o = rng.normal(size=(50, 6)).astype(np.float32)
    m = make_method("RND_OE", **HP).fit(o, rng.normal(size=(50, 4, 2)))
    with torch.no_grad():
        x = torch.from_numpy(o[:5])
        want = torch.sqrt(((m.nets["predictor"](x) - m.nets["target"](x)) ** 2).sum(-1)).numpy()
    np.testing.assert_allclose(m.score(o[:5], rng.normal(size=(5, 4, 2))), want, rtol=1e-5)
    # the actions do not enter
    np.testing.assert_array_equal(m.score(o[:5], np.zeros((5, 4, 2))), m.score(o[:5], np.ones((5, 4, 2))))


def test_early_stopping_keeps_the_best_held_out_epoch():
    rng = np.random.default_rng(2)
    m = make_method("RND_OE", **{**HP, "epochs": 200, "patience": 3, "lr": 3e-2}).fit(
        rng.normal(size=(60, 6)), np.zeros((60, 4, 2))
    )
    assert m.state["val_calls"] == 12 and 1 <= m.state["best_epoch"] <= m.state["epochs_run"] <= 200
    assert m.state["epochs_run"] - m.state["best_epoch"] <= 3
    assert math.isfinite(m.state["val_loss"])


def test_shifted_embeddings_score_higher_and_round_trip(tmp_path):
    rng = np.random.default_rng(3)
    o = rng.normal(size=(600, 8)).astype(np.float32)
    m = make_method("RND_OE", **{**HP, "epochs": 60}).fit(o, np.zeros((600, 4, 2)))
    inside = m.score(rng.normal(size=(200, 8)), np.zeros((200, 4, 2)))
    shifted = m.score(rng.normal(size=(200, 8)) + 3.0, np.zeros((200, 4, 2)))
    assert np.median(shifted) > 2 * np.median(inside)
    m.save(tmp_path / "m")
    again = get_method("RND_OE").load(tmp_path / "m")
    np.testing.assert_array_equal(again.score(o[:7], np.zeros((7, 4, 2))), m.score(o[:7], np.zeros((7, 4, 2))))


def test_bad_params_name_the_field():
    with pytest.raises(PipelineError, match="scores.RND_OE.holdout"):
        make_method("RND_OE", **{**HP, "holdout": 1.5})
    with pytest.raises(PipelineError, match="scores.RND_OE.target"):
        make_method("RND_OE", **{**HP, "target": []})
