"""kNN: the distance of O_t to its k-th nearest neighbour among the demo embeddings (Sun et
al., 2022, "Out-of-distribution detection with deep nearest neighbors"), a standard OOD
baseline the paper lacks. Post-hoc: nothing is trained; the fit keeps the demo embeddings.

`features` says how embeddings are compared: "l2" (each row scaled to unit length, as Sun et
al. do), "standardized" (z-scored per dimension with the demos' statistics) or "raw". The
search is sklearn's exact brute-force NearestNeighbors, so a row's score does not depend on
the batch it is scored in and the online detector reproduces the offline scores."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field
from sklearn.neighbors import NearestNeighbors

from pipeline.core.errors import PipelineError
from pipeline.scores.base import MethodConfig, ScoreMethod, Standardizer


class KNNConfig(MethodConfig):
    k: int = Field(ge=1, description="which neighbour's distance is the score (1 = the nearest)")
    features: Literal["l2", "standardized", "raw"] = Field(description="how embeddings are compared")


class KNN(ScoreMethod):
    name = "kNN"
    Config = KNNConfig
    family = "post-hoc"

    def _features(self, obs: np.ndarray) -> np.ndarray:
        if self.cfg.features == "l2":
            return (obs / np.maximum(np.linalg.norm(obs, axis=1, keepdims=True), 1e-12)).astype(np.float32)
        if self.cfg.features == "standardized":
            return self.scaler(obs)
        return obs

    def _fit(self, obs, actions) -> None:
        if self.cfg.k > len(obs):
            raise PipelineError(f"scores.kNN.k is {self.cfg.k} but the demos give only {len(obs)} embeddings")
        self.scaler = Standardizer().fit(obs)
        self.state["scaler"] = self.scaler.state()
        self.bank = self._features(obs)
        self._index()

    def _index(self) -> None:
        self.index = NearestNeighbors(n_neighbors=self.cfg.k, algorithm="brute").fit(self.bank)

    def _score(self, obs, actions, **_):
        dist, _ = self.index.kneighbors(self._features(obs))
        return dist[:, -1]

    def _save_extra(self, d: Path) -> None:
        np.save(d / "bank.npy", self.bank)

    def _load_extra(self, d: Path) -> None:
        self.scaler = Standardizer.from_state(self.state["scaler"])
        self.bank = np.load(d / "bank.npy")
        self._index()
