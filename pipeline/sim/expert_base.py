"""The scripted experts' base: a phase machine on privileged state emitting OSC_POSE deltas.

Actions are 7-d per arm: position delta (units of 5 cm), axis-angle delta (units of 0.5 rad) in
the robot base frame, and the gripper (-1 open, +1 closed). Optional Gaussian noise on each
arm's six pose dims gives demo diversity; the *executed* (noisy, clipped) action is recorded.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from pipeline.core.errors import PipelineError

POS_SCALE = 0.05  # metres per unit action
ROT_SCALE = 0.5  # radians per unit action
OPEN, CLOSE = -1.0, 1.0


def yaw_of_quat_xyzw(q: np.ndarray) -> float:
    x, y, z, w = q
    return float(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


def wrap(a: float) -> float:
    return float((a + np.pi) % (2 * np.pi) - np.pi)


@dataclass(frozen=True)
class Phase:
    """One phase of a scripted plan, as data: where the hand goes and when the phase is over.

    `target(expert, env, s)` gives (position, grip, move options) from the step's privileged
    state `s`; `done(expert, env, s, err, t)` says whether the phase is over after `t` steps
    in it (`err`: the hand's distance to the target); the plan then goes to the next phase, or
    to `then(expert, env, s)`. A phase without `done` (the last) holds."""

    name: str
    target: Callable[..., tuple[np.ndarray, float, dict]]
    done: Callable[..., bool] | None = None
    then: Callable[..., int] | None = None


def settled(tol: float, timeout: int) -> Callable[..., bool]:
    """Done when the hand is within `tol` metres of the target, or after `timeout` steps."""
    return lambda ex, env, s, err, t: err < tol or t > timeout


def after(steps: int) -> Callable[..., bool]:
    """Done after `steps` steps (a grasp or a release)."""
    return lambda ex, env, s, err, t: t >= steps


def plan_indices(plan: tuple[Phase, ...]) -> dict[str, int]:
    """Phase name -> its index in the plan (what `phase` counts)."""
    return {ph.name: i for i, ph in enumerate(plan)}


class Expert:
    """Base phase machine. A subclass gives its `PLAN` (a tuple of `Phase`) and the per-step
    privileged state `_state(env)`, or implements `_act(env) -> action` itself: the noiseless
    7-d OSC_POSE command (usually from `_move`), to which `act` adds the demo noise."""

    gain = 12.0  # proportional gain on position error, in action units per metre
    PLAN: ClassVar[tuple[Phase, ...]] = ()

    def __init__(self, noise: float = 0.0, rng: np.random.Generator | None = None):
        if noise < 0:
            raise PipelineError(f"expert noise must be >= 0, got {noise}")
        self.noise = noise
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.phase = 0
        self.timer = 0

    def reset(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.phase = 0
        self.timer = 0

    def _goto(self, phase: int) -> None:
        self.phase = phase
        self.timer = 0

    def _advance(self) -> None:
        self._goto(self.phase + 1)

    def _move(self, env, target: np.ndarray, grip: float, yaw: float = 0.0, max_u: float = 1.0):
        eef = np.asarray(env.obs["robot0_eef_pos"])
        u = np.clip((target - eef) * self.gain, -max_u, max_u)
        a = np.zeros(7)
        a[:3] = u
        a[5] = np.clip(yaw / ROT_SCALE, -1, 1)
        a[6] = grip
        return a, float(np.linalg.norm(target - eef))

    precise_phases: frozenset[int] = frozenset()  # phases near contact get a tenth of the noise

    def act(self, env) -> np.ndarray:
        phase = self.phase
        a = self._act(env)
        self.timer += 1
        if self.noise > 0:
            scale = 0.1 if self._precise(phase) else 1.0
            for arm in range(len(a) // 7):  # the six pose dims of each arm, never the gripper
                a[7 * arm : 7 * arm + 6] += self.rng.normal(0.0, self.noise * scale, 6)
        return np.clip(a, -1.0, 1.0)

    def _precise(self, phase: int) -> bool:
        return phase in self.precise_phases

    def _state(self, env) -> Any:
        """The privileged state this step's phase reads (positions of the objects)."""
        return None

    def _act(self, env) -> np.ndarray:
        """One step of `PLAN`: move towards the phase's target, then end the phase if it is done."""
        s = self._state(env)
        ph = self.PLAN[min(self.phase, len(self.PLAN) - 1)]
        target, grip, opts = ph.target(self, env, s)
        a, err = self._move(env, target, grip, **opts)
        if ph.done is not None and ph.done(self, env, s, err, self.timer):
            self._goto(ph.then(self, env, s) if ph.then is not None else self.phase + 1)
        return a

    def _move_arm(self, env, arm: int, target: np.ndarray, grip: float, yaw: float = 0.0, max_u: float = 1.0):
        """`_move` for arm `arm` of a multi-arm robot set: the world-frame position error turned
        into that robot's base frame (a base turned about z: the yaw command is unchanged)."""
        eef = np.asarray(env.obs[f"robot{arm}_eef_pos"])
        sim = env.sim
        rot = np.asarray(sim.data.body_xmat[sim.model.body_name2id(f"robot{arm}_base")]).reshape(3, 3)
        u = np.clip(rot.T @ ((target - eef) * self.gain), -max_u, max_u)
        a = np.zeros(7)
        a[:3] = u
        a[5] = np.clip(yaw / ROT_SCALE, -1, 1)
        a[6] = grip
        return a, float(np.linalg.norm(target - eef))
