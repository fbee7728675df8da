"""VFD (pipeline/scores/VFD.py): zero when the twin equals the policy head, higher on
observations the demos did not cover, batch-independent, round-trips, and for either head."""

import numpy as np
import pytest
import torch
from sklearn.metrics import roc_auc_score

from pipeline.core.errors import PipelineError
from pipeline.core.io import read_json
from pipeline.scores import get_method, make_method
from tests.conftest import method_hparams
from tests.policy.test_model import tiny_policy

H, DA = 16, 7


def saved_policy(tmp_path, kind="flow"):
    policy = tiny_policy(kind).eval()
    policy.save(tmp_path / kind)
    return policy, {"meta": read_json(tmp_path / kind / "config.json", "t"), "weights": policy.state_dict()}


def features(n, d, rng, shift=0.0):
    o = rng.normal(size=(n, d)).astype(np.float32) + shift
    a = np.tanh(o[:, :DA])[:, None, :] * np.linspace(0.5, 1, H)[None, :, None] + 0.05 * rng.normal(size=(n, H, DA))
    return o, a.astype(np.float32)


def vfd(**kw):
    return make_method("VFD", seed=0, **method_hparams("VFD", **{"epochs": 2, "batch_size": 64, **kw}))


def test_the_same_head_twice_scores_zero_and_a_row_does_not_depend_on_its_batch(tmp_path):
    policy, pol = saved_policy(tmp_path)
    rng = np.random.default_rng(0)
    o, a = features(64, policy.obs_dim, rng)
    m = vfd().fit(o, a, policy=pol)
    s = m.score(o, a)
    assert s.shape == (64,) and np.isfinite(s).all() and (s > 0).all()
    np.testing.assert_allclose(m.score(o[:1], a[:1]), s[:1], rtol=1e-5)
    m.nets["twin"].load_state_dict(m.nets["policy"].state_dict())
    assert np.abs(m.score(o, a)).max() == 0.0


@pytest.mark.parametrize("kind", ["flow", "diffusion"])
def test_two_trained_heads_disagree_more_off_the_demos(tmp_path, kind):
    """The policy head is itself a trained twin (seed offset 1), compared with another (seed
    offset 2): both learn the demo map, so they agree on it and drift apart on shifted O."""
    torch.set_num_threads(1)
    policy, pol = saved_policy(tmp_path, kind)
    rng = np.random.default_rng(1)
    o, a = features(1500, policy.obs_dim, rng)
    first = vfd(epochs=15, seed_offset=1).fit(o, a, policy=pol)
    pol["weights"] = {**pol["weights"], **{f"head.net.{k}": v for k, v in first.nets["twin"].state_dict().items()}}
    m = vfd(epochs=15, seed_offset=2).fit(o, a, policy=pol)
    (oi, ai), (oo, ao) = features(200, policy.obs_dim, rng), features(200, policy.obs_dim, rng, shift=3.0)
    auroc = roc_auc_score(np.r_[np.zeros(200), np.ones(200)], np.r_[m.score(oi, ai), m.score(oo, ao)])
    assert auroc > 0.8, auroc
    m.save(tmp_path / "vfd")
    again = get_method("VFD").load(tmp_path / "vfd")
    np.testing.assert_array_equal(again.score(oi, ai), m.score(oi, ai))


def test_it_needs_the_policy_and_matching_features(tmp_path):
    policy, pol = saved_policy(tmp_path)
    rng = np.random.default_rng(2)
    o, a = features(32, policy.obs_dim, rng)
    with pytest.raises(PipelineError, match="needs the policy"):
        vfd().fit(o, a)
    with pytest.raises(PipelineError, match="re-run embed-demos"):
        vfd().fit(o[:, :5], a, policy=pol)
    with pytest.raises(PipelineError, match="scores.VFD.seed_offset"):
        vfd(seed_offset=0)
