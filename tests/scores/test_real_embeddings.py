"""Methods on a small stored fixture of *real* policy embeddings (can-flow, default profile,
seed 0, this project's machine; rollouts stopped at success): 2,000 demo calls (O, A) to fit
on, 600 ID rollout calls and 600 OOD calls after the camera bump (O and the executed chunk A)
to score, stored as float16. Per-call AUROC, ID vs shifted.

DER's test is a strict xfail: on these embeddings its evidence head gives shifted inputs as
much evidence as ID ones (issue 16, docs/DESIGN.md). The day DER separates them, the xfail
turns into a failure and this marker must go."""

from pathlib import Path

import numpy as np
import pytest
import torch
from sklearn.metrics import roc_auc_score

from pipeline.scores import make_method
from tests.conftest import method_hparams

FIXTURE = Path(__file__).parents[1] / "fixtures" / "can_flow_embeddings.npz"


@pytest.fixture(scope="module")
def emb():
    d = np.load(FIXTURE)
    return {k: d[k].astype(np.float32) for k in d.files}


def auroc(name, emb, **overrides):
    torch.set_num_threads(1)
    m = make_method(name, seed=0, **method_hparams(name, epochs=10, **overrides)).fit(
        emb["demo_obs"], emb["demo_action"]
    )
    s_id, s_ood = m.score(emb["id_obs"], emb["id_action"]), m.score(emb["ood_obs"], emb["ood_action"])
    return roc_auc_score(np.r_[np.zeros(len(s_id)), np.ones(len(s_ood))], np.r_[s_id, s_ood])


@pytest.mark.parametrize("name", ["logpZO", "RND"])
def test_observation_methods_see_the_camera_bump(name, emb):
    assert auroc(name, emb) >= 0.65  # measured 0.74 (logpZO), 0.73 (RND)


@pytest.mark.xfail(strict=True, reason="issue 16: DER's evidence does not fall on shifted real embeddings")
def test_der_scores_shifted_embeddings_higher(emb):
    assert auroc("DER", emb) >= 0.65  # measured 0.59
