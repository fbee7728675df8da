"""duration: the length-only control. Score = the env steps elapsed before the call (t_env),
the same for every rollout at a given call. It knows nothing about observations or actions,
so whatever it detects comes from episode length alone; a method's result is read as its
margin over this control. Post-hoc, no training; it goes through the same split, band,
metrics, detector and report as every method.

With rollouts that stop at success, the band past the calibration successes' lengths flags
every rollout that is still running, i.e. length; with every rollout run to the horizon
(`rollouts.stop_on_success: false`) all curves are equal and it never flags (AUROC 0.5)."""

from __future__ import annotations

import numpy as np

from pipeline.core.errors import PipelineError
from pipeline.scores.base import MethodConfig, ScoreMethod


class DurationConfig(MethodConfig):
    """No hyperparameters: `scores.duration: {}`."""


class Duration(ScoreMethod):
    name = "duration"
    family = "control"
    Config = DurationConfig
    uses = "time"
    control = True  # a baseline to read others against, not a failure detector

    def _fit(self, obs, actions) -> None:
        self.state["fit_samples"] = len(obs)  # nothing to learn

    def _score(self, obs, actions, t_env=None, **_):
        if t_env is None:
            raise PipelineError("duration scores need each call's env step (`t_env`)")
        t_env = np.asarray(t_env, dtype=np.float64)
        if t_env.shape != (len(obs),):
            raise PipelineError(f"duration: {t_env.shape} env steps for {len(obs)} calls")
        return t_env

    def stream_start(self):
        return 0  # env steps executed before this call

    def stream_step(self, state, obs, action, samples, executed):
        return float(state), state + int(executed)
