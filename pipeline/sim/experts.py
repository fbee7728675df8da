"""Scripted experts of the one-arm tasks (lift, can, square) and the registry of every task's
expert. The base class and the action convention are in pipeline/sim/expert_base.py."""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from pipeline.core.errors import PipelineError
from pipeline.sim.expert_base import CLOSE, OPEN, Expert, Phase, after, settled, wrap, yaw_of_quat_xyzw
from pipeline.sim.pusht_expert import PushTExpert
from pipeline.sim.transport_expert import TransportExpert


class LiftExpert(Expert):
    """Above the cube, descend, close, lift."""

    PLAN = (
        Phase("above", lambda ex, env, cube: (cube + [0, 0, 0.06], OPEN, {}), settled(0.012, 60)),
        Phase("descend", lambda ex, env, cube: (cube + [0, 0, -0.005], OPEN, {}), settled(0.008, 40)),
        Phase("close", lambda ex, env, cube: (cube + [0, 0, -0.005], CLOSE, {}), after(6)),
        Phase("lift", lambda ex, env, cube: (cube + [0, 0, 0.2], CLOSE, {})),
    )

    def _state(self, env):
        return np.asarray(env.obs["cube_pos"])


class _CanState(NamedTuple):
    can: np.ndarray
    goal: np.ndarray  # the can's bin
    eef: np.ndarray


def _over_goal(dz: float, grip: float) -> Callable:
    return lambda ex, env, s: (np.array([s.goal[0], s.goal[1], s.goal[2] + dz]), grip, {})


def _at_carry_height(xy: Callable, grip: float, dz: float = 0.0) -> Callable:
    return lambda ex, env, s: (np.array([*xy(s)[:2], ex.carry_z + dz]), grip, {})


class CanExpert(Expert):
    """Grasp the can, lift to z~1.05, carry over its bin, lower, open, retreat up."""

    carry_z = 1.05
    PLAN = (
        Phase("above", lambda ex, env, s: (s.can + [0, 0, 0.08], OPEN, {}), settled(0.012, 80)),
        Phase("descend", lambda ex, env, s: (s.can + [0, 0, 0.0], OPEN, {}), settled(0.008, 50)),
        Phase("close", lambda ex, env, s: (s.can, CLOSE, {}), after(8)),
        Phase(
            "lift",
            _at_carry_height(lambda s: s.eef, CLOSE),
            lambda ex, env, s, err, t: s.eef[2] > ex.carry_z - 0.02 or t > 60,
        ),
        Phase(
            "carry over the bin",
            _at_carry_height(lambda s: s.goal, CLOSE),
            lambda ex, env, s, err, t: np.linalg.norm((s.eef - s.goal)[:2]) < 0.015 or t > 100,
        ),
        Phase("lower", _over_goal(0.12, CLOSE), settled(0.015, 40)),
        Phase("open", _over_goal(0.12, OPEN), after(8)),
        # retreat up: success needs the gripper away from the can
        Phase("retreat", _at_carry_height(lambda s: s.goal, OPEN, dz=0.1)),
    )

    def _state(self, env):
        e = env.env
        goal = np.asarray(e.target_bin_placements[e.object_to_id["can"]])
        return _CanState(np.asarray(env.obs["Can_pos"]), goal, np.asarray(env.obs["robot0_eef_pos"]))


class _NutState(NamedTuple):
    handle: np.ndarray
    center: np.ndarray
    peg: np.ndarray
    eef: np.ndarray
    grasp: np.ndarray  # a little further out along the handle than the handle site
    nut_yaw: float  # of the nut axis (centre -> handle)
    grip_yaw: float


def _align_yaw(s: _NutState) -> float:
    """The yaw command that turns the gripper perpendicular to the handle."""
    want = wrap(s.nut_yaw - s.grip_yaw)
    return wrap(want + np.pi) if abs(want) > np.pi / 2 else want


def _peg_yaw(s: _NutState) -> float:
    """The yaw that turns the nut to the nearest multiple of 90 degrees (never 0)."""
    cands = np.array([np.pi / 2, np.pi, -np.pi / 2])
    target_yaw = cands[np.argmin([abs(wrap(c - s.nut_yaw)) for c in cands])]
    return wrap(target_yaw - s.nut_yaw)


def _over_peg(height: float, max_u: float) -> Callable:
    """Centre the nut over the peg at `height` above it, yawed for the peg."""

    def target(ex, env, s):
        offset = s.eef - s.center
        goal = np.array([s.peg[0] + offset[0], s.peg[1] + offset[1], s.peg[2] + height])
        return goal, CLOSE, {"yaw": _peg_yaw(s), "max_u": max_u}

    return target


def _high_rim(s: _NutState) -> np.ndarray:
    rim = [s.center + 0.7 * (s.handle - s.center), s.center - 0.7 * (s.handle - s.center)]
    return max(rim, key=lambda p: p[2])


def _above_eef(dz_over_peg: float, grip: float) -> Callable:
    return lambda ex, env, s: (np.array([s.eef[0], s.eef[1], s.peg[2] + dz_over_peg]), grip, {})


def _after_lift(ex: SquareExpert, env, s: _NutState) -> int:
    if s.handle[2] < s.peg[2] + 0.10 and ex.regrasps < ex.max_regrasps:
        ex.regrasps += 1  # the nut stayed on the table: open and try again
        return ex.ALIGN
    return ex.LIFT + 1


def _after_check(ex: SquareExpert, env, s: _NutState) -> int:
    if env.success() or ex.presses >= ex.max_presses:
        return ex.RETREAT
    ex.presses += 1
    return ex.CHECK + 1


class SquareExpert(Expert):
    """Grasp the nut handle, yaw it to a multiple of 90 degrees (not 0), centre over peg1,
    lower, release. Clearance on the peg is ~7 mm, so alignment phases are precise.

    Two recoveries, both on privileged state, lift success from ~0.86 to ~0.98:
    - a lift that left the handle on the table (the fingers landed beside it) re-grasps;
    - a nut that jammed tilted on the peg top (its rim catches the peg while lowering and
      it tips 20-35 deg in the grasp) is pressed down on its high side after the release.
    """

    ALIGN, DESCEND, GRASP, LIFT, CENTRE, LOWER, RELEASE, CHECK, ABOVE_HIGH, PRESS, RISE, RETREAT = range(12)
    precise_phases = frozenset({CENTRE, LOWER})
    grasp_out = 0.01  # metres beyond the handle site, along the handle
    grasp_depth = -0.005  # metres relative to the handle site
    max_regrasps = 2
    max_presses = 2
    PLAN = (
        Phase(
            "align",  # gripper yaw perpendicular to the handle, above it
            lambda ex, env, s: (s.grasp + [0, 0, 0.08], OPEN, {"yaw": _align_yaw(s)}),
            lambda ex, env, s, err, t: (err < 0.012 and abs(_align_yaw(s)) < 0.05) or t > 100,
        ),
        Phase("descend", lambda ex, env, s: (s.grasp + [0, 0, ex.grasp_depth], OPEN, {}), settled(0.007, 50)),
        Phase("grasp", lambda ex, env, s: (s.grasp + [0, 0, ex.grasp_depth], CLOSE, {}), after(8)),
        Phase(
            "lift",
            _above_eef(0.20, CLOSE),
            lambda ex, env, s, err, t: s.eef[2] > s.peg[2] + 0.18 or t > 50,
            _after_lift,
        ),
        Phase(
            "centre",
            _over_peg(0.20, max_u=0.6),
            lambda ex, env, s, err, t: (np.linalg.norm((s.center - s.peg)[:2]) < 0.004 and abs(_peg_yaw(s)) < 0.03)
            or t > 120,
        ),
        Phase(
            "lower",
            _over_peg(0.07, max_u=0.3),
            lambda ex, env, s, err, t: abs(s.eef[2] - (s.peg[2] + 0.07)) < 0.01 or t > 40,
        ),
        Phase("release", lambda ex, env, s: (s.eef, OPEN, {}), after(8)),
        # rise a little; seated, or press the high side down
        Phase("check", _above_eef(0.12, OPEN), after(10), _after_check),
        # closed fingers above the rim's high side
        Phase("above the high side", lambda ex, env, s: (_high_rim(s) + [0, 0, 0.05], CLOSE, {}), settled(0.01, 40)),
        Phase(
            "press",
            lambda ex, env, s: (np.array([*_high_rim(s)[:2], s.peg[2] - 0.02]), CLOSE, {"max_u": 0.5}),
            after(20),
        ),
        Phase("rise", _above_eef(0.12, CLOSE), after(10), lambda ex, env, s: ex.CHECK),
        Phase("retreat", _above_eef(0.25, OPEN)),
    )

    def __init__(self, noise: float = 0.0, rng: np.random.Generator | None = None):
        super().__init__(noise, rng)
        self.regrasps = self.presses = 0

    def reset(self, rng: np.random.Generator) -> None:
        super().reset(rng)
        self.regrasps = self.presses = 0

    def _nut(self, env):
        e = env.env
        sim = env.sim
        handle = np.asarray(sim.data.site_xpos[sim.model.site_name2id("SquareNut_handle_site")])
        center = np.asarray(sim.data.body_xpos[e.obj_body_id["SquareNut"]])
        return handle, center

    def _state(self, env) -> _NutState:
        handle, center = self._nut(env)
        sim = env.sim
        peg = np.asarray(sim.data.body_xpos[sim.model.body_name2id("peg1")])
        out = handle - center
        out[2] = 0.0
        out /= max(np.linalg.norm(out), 1e-6)
        return _NutState(
            handle,
            center,
            peg,
            np.asarray(env.obs["robot0_eef_pos"]),
            handle + self.grasp_out * out,
            float(np.arctan2(out[1], out[0])),
            yaw_of_quat_xyzw(np.asarray(env.obs["robot0_eef_quat"])),
        )


EXPERTS = {
    "lift": LiftExpert,
    "can": CanExpert,
    "square": SquareExpert,
    "transport": TransportExpert,
    "pusht": PushTExpert,
}
# tool_hang has none yet (docs/DESIGN.md, "Simulation"): its demos come from robomimic (demos.source: robomimic)


def make_expert(task: str, noise: float = 0.0, rng: np.random.Generator | None = None) -> Expert | PushTExpert:
    if task not in EXPERTS:
        hint = " (tool_hang: import robomimic's demos with demos.source: robomimic)" if task == "tool_hang" else ""
        raise PipelineError(f"no scripted expert for task {task!r}; choose one of {', '.join(EXPERTS)}{hint}")
    return EXPERTS[task](noise=noise, rng=rng)
