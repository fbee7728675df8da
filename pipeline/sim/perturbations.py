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
from pipeline.sim.tasks import PAPER_BUMP_METRES, spec

BUMP_VARIANTS = ("authors", "paper")


@dataclass
class CameraBump:
    """Move a camera by `offset` metres in its parent body's frame (MuJoCo's `cam_pos`; every
    camera bumped by default hangs from the world)."""

    camera: str
    offset: tuple[float, float, float]
    trigger_step: int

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


def _bump_defaults(task: str, kwargs: dict) -> dict:
    """camera_bump's options with the task's defaults (pipeline/sim/tasks.py) filled in.
    `variant: authors` (default) is the authors' code: shouldercamera0 +0.10 m and sideview
    +0.02 m along x; `variant: paper` is the paper's "10 cm" for every task, along the default
    offset's direction."""
    variant = kwargs.pop("variant", "authors")
    if variant not in BUMP_VARIANTS:
        raise PipelineError(f"camera_bump variant must be one of {', '.join(BUMP_VARIANTS)}, got {variant!r}")
    bump = spec(task).bump
    offset = np.asarray(bump.offset, dtype=float)
    if variant == "paper":
        offset = offset / np.linalg.norm(offset) * PAPER_BUMP_METRES
    kwargs.setdefault("camera", bump.camera)
    kwargs.setdefault("offset", tuple(float(x) for x in offset))
    kwargs.setdefault("trigger_step", bump.trigger_step)
    if kwargs["camera"] not in spec(task).cameras:
        raise PipelineError(f"camera_bump: task {task!r} has no camera {kwargs['camera']!r} "
                            f"(its cameras: {', '.join(spec(task).cameras)})")
    kwargs["offset"] = tuple(float(x) for x in kwargs["offset"])
    if len(kwargs["offset"]) != 3:
        raise PipelineError(f"camera_bump offset needs 3 values (metres), got {list(kwargs['offset'])}")
    return kwargs


def make_perturbation(name: str, task: str, **kwargs):
    """Build a registered perturbation; camera_bump takes the task's camera, offset and trigger
    step unless given."""
    if name not in REGISTRY:
        raise PipelineError(f"unknown perturbation {name!r}; choose one of {', '.join(REGISTRY)}")
    if name == "camera_bump":
        kwargs = _bump_defaults(task, dict(kwargs))
    try:
        return REGISTRY[name](**kwargs)
    except TypeError as exc:
        raise PipelineError(f"bad options for perturbation {name!r}: {exc}") from None
