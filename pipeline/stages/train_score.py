"""train-score: fit one score method on the demo features (successful data only)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import torch

from pipeline.io import atomic_path
from pipeline.params import check_choice, load_params
from pipeline.policy.model import KINDS
from pipeline.progress import console
from pipeline.scores import METHOD_NAMES, make_method
from pipeline.sim import TASKS
from pipeline.stages.embed_demos import features_path
from pipeline.store import EpisodeStore

PARAMS = ["seed", "scores.{method}"]


def score_model_dir(task: str, policy: str, method: str) -> Path:
    return Path("models/scores") / f"{task}-{policy}-{method}"


def params_for(method: str) -> list[str]:
    return [k.format(method=method) for k in PARAMS]


def run(task: str, policy: str, method: str, params: Path = Path("params.yaml")) -> None:
    check_choice("task", task, TASKS)
    check_choice("policy", policy, KINDS)
    check_choice("method", method, METHOD_NAMES)
    p = load_params(params, params_for(method))
    hparams = p["scores"][method] or {}
    torch.set_num_threads(2)
    store = EpisodeStore(features_path(task, policy))
    obs, act = np.asarray(store.array("obs")[:]), np.asarray(store.array("action")[:])
    t0 = time.perf_counter()
    model = make_method(method, seed=int(p["seed"]), **hparams).fit(obs, act)
    out = score_model_dir(task, policy, method)
    with atomic_path(out) as tmp:
        model.save(tmp)
    console.print(f"[green]{task}-{policy}-{method}: fitted on {len(obs)} demo calls in {time.perf_counter() - t0:.1f} s -> {out}")
