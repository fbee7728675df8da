"""Failure-score methods behind one registry and one protocol (see base.ScoreMethod)."""

from __future__ import annotations

import importlib

from pipeline.errors import PipelineError

# name -> "module:Class"; imported lazily because torch/sklearn/zuko are heavy
REGISTRY = {
    "logpZO": "logpzo:LogpZO",
    "logpO": "logpo:LogpO",
    "RND": "rnd:RND",
    "CFM": "cfm:CFM",
    "DER": "der:DER",
    "NatPN": "natpn:NatPN",
    "SPARC": "sparc:SPARC",
    "STAC": "stac:STAC",
    "PCA_kmeans": "pca_kmeans:PCAKmeans",
}
METHOD_NAMES = tuple(REGISTRY)


def get_method(name: str):
    """The ScoreMethod class registered under `name`."""
    if name not in REGISTRY:
        raise PipelineError(f"unknown score method {name!r}; choose one of {', '.join(METHOD_NAMES)}")
    module, cls = REGISTRY[name].split(":")
    return getattr(importlib.import_module(f"pipeline.scores.{module}"), cls)


def make_method(name: str, seed: int = 0, **hparams):
    return get_method(name)(seed=seed, **hparams)
