"""Distribution shifts applied during a rollout, behind a registry.

Each perturbation has `apply(env)` and `undo(env)`. Because `hard_reset=False` keeps the
MuJoCo model alive across episodes, `TaskEnv.reset` undoes every applied perturbation.
A perturbation is scheduled by `trigger_step`: it applies at the first policy call at or
after that env step.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from pipeline.errors import PipelineError

# The paper bumps the camera at the first policy call after t=50 (t=15 for Can).
DEFAULT_BUMP_STEP = {"lift": 50, "can": 15, "square": 50}


@dataclass
class CameraBump:
    """Move a camera by `offset` metres (world frame; agentview's parent is the world)."""

    camera: str = "agentview"
    offset: tuple[float, float, float] = (0.0, 0.0, 0.10)
    trigger_step: int = 50

    def apply(self, env) -> None:
        cid = env.sim.model.camera_name2id(self.camera)
        env.sim.model.cam_pos[cid] += np.asarray(self.offset)
        env.sim.forward()

    def undo(self, env) -> None:
        cid = env.sim.model.camera_name2id(self.camera)
        env.sim.model.cam_pos[cid] -= np.asarray(self.offset)
        env.sim.forward()


@dataclass
class DimLights:
    """Scale every light's diffuse and ambient colour: a lighting shift for both cameras."""

    factor: float = 0.35
    trigger_step: int = 0

    def apply(self, env) -> None:
        m = env.sim.model
        self._saved = (m.light_diffuse.copy(), m.light_ambient.copy())
        m.light_diffuse[:] = m.light_diffuse * self.factor
        m.light_ambient[:] = m.light_ambient * self.factor
        env.sim.forward()

    def undo(self, env) -> None:
        m = env.sim.model
        m.light_diffuse[:], m.light_ambient[:] = self._saved
        env.sim.forward()


REGISTRY: dict[str, Callable[..., object]] = {"camera_bump": CameraBump, "dim_lights": DimLights}


def make_perturbation(name: str, task: str, **kwargs):
    """Build a registered perturbation; camera_bump defaults to the paper's trigger step."""
    if name not in REGISTRY:
        raise PipelineError(f"unknown perturbation {name!r}; choose one of {', '.join(REGISTRY)}")
    if name == "camera_bump":
        kwargs.setdefault("trigger_step", DEFAULT_BUMP_STEP[task])
        if "offset" in kwargs:
            kwargs["offset"] = tuple(float(x) for x in kwargs["offset"])
    try:
        return REGISTRY[name](**kwargs)
    except TypeError as exc:
        raise PipelineError(f"bad options for perturbation {name!r}: {exc}") from None
