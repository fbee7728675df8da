"""ACE (FIPER's action-chunk entropy): the spread of the B chunks the policy samples at each
call (pipeline/chunks/entropy.py). Post-hoc and per call: the rollouts record each call's ACE
(it needs all B chunks, which are not stored), with the bandwidth `scores.ACE.bandwidth`
(so the rollouts stage declares it). Online, the detector is given the B chunks in env units
and converts them with the policy's action normalizer, which the model keeps from its fit;
the float operations are the rollouts', so online scores equal the recorded ones."""

from __future__ import annotations

import numpy as np
from pydantic import Field

from pipeline.chunks.entropy import chunk_entropy
from pipeline.core.errors import PipelineError
from pipeline.scores.base import MethodConfig, ScoreMethod


class ACEConfig(MethodConfig):
    """B is `rollouts.stac_samples` (the same chunks STAC compares)."""

    bandwidth: float = Field(gt=0, description="kernel bandwidth per action dim, in normalized [-1, 1] units")


class ACE(ScoreMethod):
    name = "ACE"
    family = "post-hoc"
    Config = ACEConfig
    uses = "samples"
    streams = True  # a call's score needs that call's B sampled chunks
    needs_action_norm = True

    def _fit(self, obs, actions) -> None:
        self.state["fit_samples"] = len(obs)  # nothing to learn; calibration is in evaluate

    def _score(self, obs, actions, ace=None, **_):
        if ace is None:
            raise PipelineError(
                "ACE scores need the per-call entropies the rollouts record (`ace`); "
                "rollouts recorded before ACE existed lack them: re-run rollouts"
            )
        if len(ace) != len(obs):
            raise PipelineError(f"ACE: {len(ace)} entropies for {len(obs)} calls")
        return np.asarray(ace, dtype=np.float64)

    def stream_step(self, state, obs, action, samples, executed):
        samples = self._samples(samples)
        # float32 as the rollouts record it, so online scores equal the offline ones
        return float(np.float32(chunk_entropy(self.normalized(samples), self.cfg.bandwidth))), state
