"""The authors' networks (`arch: unet`, DER's full covariance, NatPN's radial flow and budget):
hand-computed layouts and losses, the synthetic contract of tests/scores/test_contract.py, and
the params checks a user meets."""

import math

import numpy as np
import pytest
import torch
from scipy.stats import multivariate_t
from sklearn.metrics import roc_auc_score

from pipeline.core.errors import PipelineError
from pipeline.scores import get_method, make_method
from pipeline.scores.DER import niw_full_nll, niw_nll
from pipeline.scores.flows import fm_loss
from pipeline.scores.NatPN import RadialFlow
from pipeline.scores.unets import ObsUNet, ObsUNetConfig, obs_layout
from tests.conftest import method_hparams
from tests.scores.test_contract import IDENTITY, data  # noqa: F401  (the shared synthetic data)

SMALL = {"down_dims": [16, 32], "kernel_size": 3, "time_dim": 16}
FAST = {"epochs": 10, "batch_size": 128, "lr": 1e-3}
TRAIN = 1000  # of the contract's 2,000 training rows: half the CPU time
AUTHORS = {
    "logpZO": {"arch": "unet", "unet": {**SMALL, "row": 8}},
    "logpO": {"arch": "unet", "unet": {**SMALL, "row": 8}},
    "CFM": {
        "arch": "unet",
        "unet": {**SMALL, "row": 8},
        "consistency": 0.01,
        "consistency_style": "endpoint",
        "delta": 5e-3,
    },
    "RND": {"arch": "unet", "unet": SMALL},
    "DER": {"arch": "unet", "covariance": "full", "reg": 0.0, "unet": {**SMALL, "row": 8}},
    "DER-full-mlp": {"covariance": "full", "reg": 0.0},
    "NatPN": {"encoder": "tabular", "flow": "radial", "budget": "normal", "flow_weight": 0.0, "transforms": 8},
}
# measured on this synthetic mean shift (seed 0, 10 epochs, 1,000 rows): logpZO 0.95, logpO 0.95,
# DER with the full covariance on our MLP 0.88 (0.94 on 2,000 rows); the rest below
THRESHOLD = {"logpZO": 0.9, "logpO": 0.9, "DER-full-mlp": 0.8}
# Measured, not separating (1,000 rows; on 2,000): CFM 0.41 (0.49; 0.59 at 30 epochs), RND 0.44
# (0.42; 0.39 at 30), DER 0.29 (0.52), NatPN 0.63 (0.61; on 2,000 rows its tabular encoder alone
# 0.58, the radial flow alone 0.65, the budget alone 0.98). The
# UNet variants read O_t (RND: as FiLM conditioning) through GroupNorm, which may normalise a
# global shift away; logpZO and logpO must reproduce O_t itself and see it. Strict xfails:
# the day one separates, it fails and moves into THRESHOLD (docs/DESIGN.md, deviations table).
MISSES = {"CFM", "RND", "DER", "NatPN"}


def _auroc(variant, data):  # noqa: F811
    name = variant.split("-")[0]
    hp = method_hparams(name, **FAST, **AUTHORS[variant])
    if name == "NatPN":
        hp["clusters"] = 16
    o, a = data["train"]
    m = make_method(name, seed=0, **hp).fit(o[:TRAIN], a[:TRAIN], action_norm=IDENTITY)
    s_id, s_ood = m.score(*data["id"]), m.score(*data["shift"])
    assert np.isfinite(s_id).all() and np.isfinite(s_ood).all()
    auroc = roc_auc_score(np.r_[np.zeros(300), np.ones(300)], np.r_[s_id, s_ood])
    print(f"{variant} (the authors' nets): AUROC {auroc:.3f}")
    return m, auroc


@pytest.mark.parametrize("variant", sorted(THRESHOLD))
def test_the_authors_nets_keep_the_contract(variant, data, tmp_path):  # noqa: F811
    torch.set_num_threads(1)
    m, auroc = _auroc(variant, data)
    assert auroc >= THRESHOLD[variant], auroc
    m.save(tmp_path / variant)
    again = get_method(m.name).load(tmp_path / variant)
    np.testing.assert_array_equal(again.score(*data["id"]), m.score(*data["id"]))


@pytest.mark.parametrize("variant", sorted(MISSES))
@pytest.mark.xfail(strict=True, reason="measured: the authors' net does not separate the synthetic mean shift")
def test_the_authors_nets_that_miss_a_global_shift(variant, data):  # noqa: F811
    torch.set_num_threads(1)
    assert _auroc(variant, data)[1] >= 0.7


def test_the_authors_reshape_of_o_t():
    # can's 274 features in rows of 10: 28 rows (a multiple of 4 for three UNet levels), 280 in all
    assert obs_layout(274, 10, 4) == (28, 280)
    assert obs_layout(40, 10, 4) == (4, 40)  # no padding needed
    assert obs_layout(37, 10, 2) == (4, 40)  # 4 rows: already even
    assert obs_layout(21, 10, 4) == (4, 40)  # 3 rows -> 4
    net = ObsUNet(37, ObsUNetConfig(**SMALL, row=10))
    x = torch.zeros(3, 40)
    assert net(x, torch.full((3,), 0.5)).shape == (3, 40)


def test_the_full_niw_nll_is_the_student_t_predictive():
    """The NLL with Psi = L L^T equals scipy's multivariate t (dof nu - p + 1, shape
    Psi (kappa + 1) / (kappa dof)) row by row, and reduces to the diagonal NLL for a diagonal L."""
    g = torch.Generator().manual_seed(0)
    n, p = 4, 3
    y, mu = torch.randn(n, p, generator=g, dtype=torch.float64), torch.randn(n, p, generator=g, dtype=torch.float64)
    a = torch.randn(n, p, p, generator=g, dtype=torch.float64)
    L = torch.tril(a, -1) + torch.diag_embed(torch.rand(n, p, generator=g, dtype=torch.float64) + 0.5)
    kappa = torch.tensor([0.5, 1.0, 2.0, 7.0], dtype=torch.float64)
    nu = torch.tensor([4.5, 5.0, 8.0, 20.0], dtype=torch.float64)
    want = []
    for i in range(n):
        dof = float(nu[i]) - p + 1
        shape = (L[i] @ L[i].T).numpy() * (float(kappa[i]) + 1) / (float(kappa[i]) * dof)
        want.append(-multivariate_t(loc=mu[i].numpy(), shape=shape, df=dof).logpdf(y[i].numpy()))
    got = [
        float(niw_full_nll(y[i : i + 1], mu[i : i + 1], L[i : i + 1], kappa[i : i + 1], nu[i : i + 1], 0.0))
        for i in range(n)
    ]
    np.testing.assert_allclose(got, want, rtol=1e-10)
    psi = torch.rand(n, p, generator=g, dtype=torch.float64) + 0.3
    np.testing.assert_allclose(
        float(niw_full_nll(y, mu, torch.diag_embed(psi.sqrt()), kappa, nu, 0.0)),
        float(niw_nll(y, mu, psi, kappa, nu, 0.0)),
        rtol=1e-12,
    )


def test_the_radial_flows_log_det_is_its_jacobians():
    torch.manual_seed(0)
    flow = RadialFlow(3, 4).double()
    z = torch.randn(5, 3, dtype=torch.float64)
    y, log_det = flow(z)
    for i in range(5):
        jac = torch.autograd.functional.jacobian(lambda v: flow(v[None])[0][0], z[i])
        assert abs(float(torch.linalg.slogdet(jac)[1]) - float(log_det[i])) < 1e-10
    want = -0.5 * (y**2).sum(-1) - 1.5 * math.log(2 * math.pi) + log_det
    torch.testing.assert_close(flow.log_prob(z), want)


def test_the_endpoint_consistency_weight_is_a_fixed_share_of_the_loss():
    """beta = c L_FM / L_f (detached), so the loss's value is (1 + c) L_FM, whatever L_f."""
    torch.manual_seed(0)
    net = ObsUNet(16, ObsUNetConfig(**SMALL, row=4))
    x0 = torch.randn(32, 16)
    plain = fm_loss(net, x0, torch.Generator().manual_seed(3))
    both = fm_loss(net, x0, torch.Generator().manual_seed(3), consistency=0.01, delta=5e-3, style="endpoint")
    assert float(both) == pytest.approx(1.01 * float(plain), rel=1e-6)


def test_rnd_unet_scores_sum_the_per_step_distances(data):  # noqa: F811
    hp = method_hparams("RND", **{**FAST, "epochs": 1}, **AUTHORS["RND"])
    m = make_method("RND", seed=0, **hp).fit(*data["train"])
    o, a = data["id"][0][:5], data["id"][1][:5]
    x = m.tensor(np.concatenate([o, a.reshape(5, -1)], 1))
    from pipeline.scores.base import Standardizer

    x = m.tensor(Standardizer.from_state(m.state["scaler"])(x.numpy()))
    act, obs = x[:, o.shape[1] :].reshape(5, 16, 7), x[:, : o.shape[1]]
    with torch.no_grad():
        diff = m.nets["predictor"](act, obs) - m.nets["target"](act, obs)  # [5, H, Da]
    want = np.sqrt((diff.numpy() ** 2).sum(-1)).sum(-1)
    np.testing.assert_allclose(m.score(o, a), want, rtol=1e-5)


@pytest.mark.parametrize(
    "name, over, message",
    [
        ("logpZO", {"arch": "cnn"}, r"scores\.logpZO\.arch"),
        ("CFM", {"unet": {**SMALL, "kernel_size": 4, "row": 8}}, r"scores\.CFM\.unet\.kernel_size: .*odd"),
        ("RND", {"unet": {**SMALL, "time_dim": 15}}, r"scores\.RND\.unet\.time_dim: .*even"),
        ("DER", {"arch": "unet", "covariance": "diagonal"}, r"scores\.DER: .*set covariance: full"),
        ("NatPN", {"flow": "planar"}, r"scores\.NatPN\.flow"),
        ("CFM", {"consistency_style": "curvature"}, r"scores\.CFM\.consistency_style"),
    ],
)
def test_bad_architecture_params_are_refused(name, over, message):
    with pytest.raises(PipelineError, match=message):
        make_method(name, **method_hparams(name, **over))


def test_a_chunk_the_unet_cannot_halve_is_refused():
    hp = method_hparams(
        "RND", **{**FAST, "epochs": 1}, arch="unet", unet={"down_dims": [8, 8, 8], "kernel_size": 3, "time_dim": 8}
    )
    with pytest.raises(PipelineError, match="multiple of 4, got H = 6"):
        make_method("RND", **hp).fit(np.zeros((4, 5), np.float32), np.zeros((4, 6, 2), np.float32))
