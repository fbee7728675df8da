"""One shared contract for every score method on a synthetic ID distribution.

O: a correlated Gaussian (d_O = 64). A: a smooth function of O over the horizon plus noise.
OOD: a mean shift of O (for methods that see O), or jerky chunks inconsistent with O (for
SPARC, which sees only A). AUROC thresholds: >= 0.9 for learned density / one-class methods,
>= 0.7 for the others. STAC's and ACE's scores are recorded by the rollouts (test_stac.py,
test_ace.py).
"""

import numpy as np
import pytest
import torch
from sklearn.metrics import roc_auc_score

from pipeline.core.errors import PipelineError
from pipeline.scores import METHOD_NAMES, get_method, make_method
from tests.conftest import method_hparams

D, H, DA = 64, 16, 7
FAST = {"epochs": 10, "hidden": 128, "batch_size": 128}
HPARAMS = {
    "logpZO": FAST,
    "logpO": FAST,
    "CFM": {**FAST, "epochs": 25},
    "RND": FAST,
    "RND_OE": {"target": [64, 128], "predictor": [64, 128, 64], "out_dim": 32, "epochs": 30, "lr": 1e-3},
    "DER": FAST,
    "NatPN": {**FAST, "clusters": 16, "transforms": 2},
    "SPARC": {},
    "PCA_kmeans": {"clusters": 16},
    "kNN": {},
}
# density (logpZO, logpO) and one-class (RND, CFM) methods need 0.9 (RND_OE 0.85); second-order (DER, NatPN)
# and post-hoc (SPARC, PCA_kmeans, kNN) methods 0.7
THRESHOLD = {
    "logpZO": 0.9,
    "logpO": 0.9,
    "CFM": 0.9,
    "RND": 0.9,
    "RND_OE": 0.85,  # FIPER's RND-OE sees raw O (no standardizer): 0.873 here at 30 epochs, 0.884 at 60
    "NatPN": 0.7,
    "PCA_kmeans": 0.7,
    "DER": 0.7,
    "SPARC": 0.7,
    "kNN": 0.7,
}


IDENTITY = {"low": [-1.0] * DA, "high": [1.0] * DA}  # a policy normalizer that changes nothing


def synthetic(n, rng, shift=0.0, jerky=False):
    mix = np.random.default_rng(123).normal(size=(D, D)) / np.sqrt(D)
    w = np.random.default_rng(321).normal(size=(D, DA)) / np.sqrt(D)
    o = rng.normal(size=(n, D)) @ mix + shift
    base = np.tanh(o @ w)  # [n, DA]
    ramp = np.linspace(0, 1, H)[None, :, None]
    a = base[:, None, :] * (0.5 + 0.5 * ramp) + 0.02 * rng.normal(size=(n, H, DA))
    if jerky:
        a = rng.uniform(-1, 1, size=(n, H, DA))
    return o.astype(np.float32), a.astype(np.float32)


@pytest.fixture(scope="module")
def data():
    rng = np.random.default_rng(0)
    return {
        "train": synthetic(2000, rng),
        "id": synthetic(300, rng),
        "shift": synthetic(300, rng, shift=0.8),
        "jerky": synthetic(300, rng, jerky=True),
    }


# STAC's and ACE's scores are recorded per call by the rollouts (test_stac.py, test_ace.py);
# VFD compares against the policy's own head (test_vfd.py); duration is the length-only
# control, blind to O and A by design (tests/scores/test_duration.py)
@pytest.mark.parametrize("name", [m for m in METHOD_NAMES if m not in ("STAC", "ACE", "VFD", "duration")])
def test_contract(name, data, tmp_path):
    torch.set_num_threads(1)
    m = make_method(name, seed=0, **method_hparams(name, **HPARAMS[name])).fit(*data["train"], action_norm=IDENTITY)
    ood = data["jerky"] if get_method(name).uses == "action" else data["shift"]
    s_id, s_ood = m.score(*data["id"]), m.score(*ood)
    assert s_id.shape == (300,) and np.isfinite(s_id).all() and np.isfinite(s_ood).all()
    auroc = roc_auc_score(np.r_[np.zeros(300), np.ones(300)], np.r_[s_id, s_ood])
    print(f"{name}: AUROC {auroc:.3f}")
    assert auroc >= THRESHOLD[name], auroc
    # save/load round-trip gives identical scores
    m.save(tmp_path / name)
    again = get_method(name).load(tmp_path / name)
    np.testing.assert_array_equal(again.score(*data["id"]), s_id)
    # dimension mismatch is a clear error
    o, a = data["id"]
    with pytest.raises(PipelineError, match="do not match"):
        again.score(o[:, :10], a)


def test_logpo_ode_mode_orders_like_one_step(data):
    m = make_method("logpO", seed=0, **method_hparams("logpO", mode="ode", ode_steps=4, **FAST)).fit(*data["train"])
    s_id, s_ood = m.score(*data["id"][:1], data["id"][1]), m.score(*data["shift"])
    assert roc_auc_score(np.r_[np.zeros(300), np.ones(300)], np.r_[s_id, s_ood]) >= 0.9


def test_unknown_method_and_bad_shapes():
    with pytest.raises(PipelineError, match="unknown score method"):
        get_method("Mahalanobis")
    m = make_method("SPARC", **method_hparams("SPARC"))
    with pytest.raises(PipelineError, match="observations but"):
        m.fit(np.zeros((5, 3)), np.zeros((4, 16, 7)))
    with pytest.raises(PipelineError, match=r"\[N, H, Da\]"):
        m.fit(np.zeros((5, 3)), np.zeros((5, 16)))


@pytest.mark.parametrize("name", METHOD_NAMES)
def test_configs_refuse_unknown_keys_and_need_every_field(name):
    good = method_hparams(name)
    with pytest.raises(PipelineError, match=rf"params scores\.{name}: unknown key 'hiden' \(allowed: "):
        make_method(name, **good, hiden=64)
    for key in good:
        partial = {k: v for k, v in good.items() if k != key}
        with pytest.raises(PipelineError, match=rf"scores\.{name}\.{key}: required key is missing"):
            make_method(name, **partial)


@pytest.mark.parametrize(
    "name, key, value",
    [
        ("RND", "epochs", 0),
        ("RND", "lr", -1.0),
        ("RND", "hidden", "abc"),
        ("PCA_kmeans", "variance", 1.5),
        ("logpO", "mode", "exact"),
        ("DER", "activation", "relu"),
        ("SPARC", "dims", [0, 0]),
        ("DER", "epistemic", "sigma"),
        ("STAC", "units", "cm"),
    ],
)
def test_configs_refuse_bad_values(name, key, value):
    with pytest.raises(PipelineError, match=rf"scores\.{name}\.{key}"):
        make_method(name, **method_hparams(name, **{key: value}))


def test_sparc_dims_past_the_action_dimension_are_refused():
    m = make_method("SPARC", **method_hparams("SPARC", dims=[0, 1, 99]))
    with pytest.raises(
        PipelineError, match=r"scores.SPARC.dims: \[0, 1, 99\] has an index past the action dimension 7"
    ):
        m.fit(np.zeros((4, 3)), np.zeros((4, 16, 7)), action_norm={"low": [-1.0] * 7, "high": [1.0] * 7})


def test_sparc_reference_values():
    """The published algorithm's values (padding level 4, cut-off 10 Hz, threshold 0.05), 100 Hz."""
    from pipeline.scores.SPARC import sparc

    t = np.linspace(0, 1, 100)
    min_jerk = 30 * t**2 - 60 * t**3 + 30 * t**4
    bell = np.exp(-((t - 0.5) ** 2) / (2 * 0.15**2))
    jitter = bell + np.random.default_rng(0).normal(0, 0.1, 100)
    got = sparc(np.stack([min_jerk, bell, jitter]), fs=100.0)
    np.testing.assert_allclose(got, [-1.40, -1.41, -1.70], atol=0.005)


def test_sparc_takes_the_speed_of_unnormalized_commands():
    """A chunk holding the same env-unit command at every step is a constant speed profile (the
    smoothest, SPARC = the arc length of a pure DC spectrum), whatever the normalizer; in
    normalized units the same chunk would shift zero and change the profile's shape."""
    norm = {"low": [0.0, -2.0, -1.0, 0, 0, 0, 0], "high": [2.0, 0.0, 1.0, 1, 1, 1, 1]}
    m = make_method("SPARC", **method_hparams("SPARC", dims=[0, 1, 2]))
    m.fit(np.zeros((2, 3)), np.zeros((2, 16, 7)), action_norm=norm)
    env = np.zeros((1, 16, 7))
    env[0, :, 0] = np.linspace(0.0, 1.0, 16)  # speeding up along x from rest, in env units
    low, high = np.array(norm["low"]), np.array(norm["high"])
    normalized = ((env - (high + low) / 2) / ((high - low) / 2)).astype(np.float32)
    from pipeline.scores.SPARC import sparc

    want = -sparc(np.linspace(0.0, 1.0, 16)[None], fs=method_hparams("SPARC")["fs"])
    np.testing.assert_allclose(m.score(np.zeros((1, 3), np.float32), normalized), want, rtol=1e-5)


def test_methods_declare_how_they_are_thresholded():
    for name in METHOD_NAMES:
        cls = get_method(name)
        assert cls.threshold in ("functional", "constant") and isinstance(cls.streams, bool), name
    assert get_method("STAC").threshold == "constant" and get_method("STAC").streams
    assert get_method("logpZO").threshold == "functional" and not get_method("logpZO").streams
