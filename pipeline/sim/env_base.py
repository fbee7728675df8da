"""What every sim backend's env shares: the task and its spec, the step counter, the
perturbation stack that `reset` undoes, and the action check. A backend implements `_reset`,
`_step`, `render`, `proprio`, `success`, `state` and `close`, and the shift hooks it supports
(`shift_camera`, `scale_lights`, `shift_block`); the perturbations act only through those."""

from __future__ import annotations

import numpy as np

from pipeline.core.errors import PipelineError
from pipeline.sim.tasks import spec


class BaseTaskEnv:
    """Seeded resets, clipped and checked actions, and perturbations that a reset undoes."""

    def __init__(self, cfg):
        self.cfg = cfg
        self.task = cfg.task
        self.spec = spec(cfg.task)
        self.t = 0
        self.perturbations: list = []

    # -- episode control -------------------------------------------------------------
    def reset(self, seed: int):
        """Reset to the initial state drawn from `seed`; undoes every perturbation first."""
        for p in reversed(self.perturbations):
            p.undo(self)
        self.perturbations = []
        out = self._reset(int(seed))
        self.t = 0
        return out

    def step(self, action: np.ndarray):
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (self.action_dim,):
            raise PipelineError(f"{self.task} actions must have shape ({self.action_dim},), got {action.shape}")
        out = self._step(np.clip(action, -1.0, 1.0))
        self.t += 1
        return out

    def add_perturbation(self, perturbation) -> None:
        perturbation.apply(self)
        self.perturbations.append(perturbation)

    @property
    def action_dim(self) -> int:
        return self.spec.action_dim

    # -- the backend's part ------------------------------------------------------------
    def _reset(self, seed: int):
        raise NotImplementedError

    def _step(self, action: np.ndarray):
        raise NotImplementedError

    def shift_camera(self, camera: str, offset) -> None:
        raise PipelineError(f"task {self.task!r} cannot move its cameras")

    def scale_lights(self, factor: float):
        raise PipelineError(f"task {self.task!r} has no lights to dim")

    def shift_block(self, mass_scale: float, friction: float):
        raise PipelineError(f"task {self.task!r} has no block to shift (block_shift is Push-T's)")
