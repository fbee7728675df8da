"""Distribution shifts applied during a rollout, behind a registry.

Each perturbation has `apply(env)` and `undo(env)` and acts through the env's own methods
(`shift_camera`, `scale_lights`, `shift_block`), so one registry serves robosuite and Push-T.
Because `hard_reset=False` keeps the MuJoCo model alive across episodes, every env's `reset`
undoes the applied perturbations.
A perturbation is scheduled by `trigger_step`: it applies at the first policy call at or
after that env step.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pipeline.core.errors import PipelineError
from pipeline.sim.tasks import spec

BUMP_VARIANTS = ("authors", "paper")


@dataclass
class CameraBump:
    """Move a camera by `offset` metres in its parent body's frame (MuJoCo's `cam_pos`; every
    camera bumped by default hangs from the world)."""

    camera: str
    offset: tuple[float, float, float]
    trigger_step: int

    def apply(self, env) -> None:
        env.shift_camera(self.camera, np.asarray(self.offset))

    def undo(self, env) -> None:
        env.shift_camera(self.camera, -np.asarray(self.offset))


@dataclass
class DimLights:
    """Scale every light's diffuse and ambient colour: a lighting shift for both cameras."""

    factor: float = 0.35
    trigger_step: int = 0

    def apply(self, env) -> None:
        self._undo = env.scale_lights(self.factor)

    def undo(self, env) -> None:
        self._undo()


@dataclass
class BlockShift:
    """Push-T's object shift: the block's mass times `mass_scale` (its moment of inertia kept,
    so a push turns it differently) and a pusher-block friction coefficient (0 in gym-pusht)."""

    mass_scale: float = 1.0
    friction: float = 0.0
    trigger_step: int = 0

    def __post_init__(self) -> None:
        if not self.mass_scale > 0:
            raise PipelineError(f"block_shift mass_scale must be > 0, got {self.mass_scale}")
        if self.friction < 0:
            raise PipelineError(f"block_shift friction must be >= 0, got {self.friction}")

    def apply(self, env) -> None:
        self._undo = env.shift_block(self.mass_scale, self.friction)

    def undo(self, env) -> None:
        self._undo()


REGISTRY: dict[str, Callable[..., object]] = {
    "camera_bump": CameraBump,
    "dim_lights": DimLights,
    "block_shift": BlockShift,
}
BACKEND_ONLY = {"dim_lights": "robosuite", "block_shift": "pusht"}  # the others work on every task


def _bump_defaults(task: str, kwargs: dict) -> dict:
    """camera_bump's options with the task's defaults (pipeline/sim/tasks.py) filled in.
    `variant: authors` (default) is the authors' code: shouldercamera0 +0.10 m and sideview
    +0.02 m along x; `variant: paper` is the paper's "10 cm" for every robosuite task, along the
    default offset's direction (a task whose bump has no paper size, such as Push-T's in pixels
    and degrees, has one variant)."""
    variant = kwargs.pop("variant", "authors")
    if variant not in BUMP_VARIANTS:
        raise PipelineError(f"camera_bump variant must be one of {', '.join(BUMP_VARIANTS)}, got {variant!r}")
    bump = spec(task).bump
    kwargs.setdefault("camera", bump.camera)
    kwargs.setdefault("offset", bump.offset_for(variant))
    kwargs.setdefault("trigger_step", bump.trigger_step)
    if kwargs["camera"] not in spec(task).cameras:
        raise PipelineError(
            f"camera_bump: task {task!r} has no camera {kwargs['camera']!r} "
            f"(its cameras: {', '.join(spec(task).cameras)})"
        )
    kwargs["offset"] = tuple(float(x) for x in kwargs["offset"])
    if len(kwargs["offset"]) != 3:
        raise PipelineError(f"camera_bump offset needs 3 values (the task's units), got {list(kwargs['offset'])}")
    return kwargs


def make_perturbation(name: str, task: str, **kwargs):
    """Build a registered perturbation; camera_bump takes the task's camera, offset and trigger
    step unless given."""
    if name not in REGISTRY:
        raise PipelineError(f"unknown perturbation {name!r}; choose one of {', '.join(REGISTRY)}")
    backend = BACKEND_ONLY.get(name)
    if backend is not None and spec(task).backend != backend:
        raise PipelineError(f"perturbation {name!r} needs a {backend} task; {task!r} is {spec(task).backend}")
    if name == "camera_bump":
        kwargs = _bump_defaults(task, dict(kwargs))
    try:
        return REGISTRY[name](**kwargs)
    except TypeError as exc:
        raise PipelineError(f"bad options for perturbation {name!r}: {exc}") from None
