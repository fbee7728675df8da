"""Scripted expert for TwoArmTransport: two Pandas facing each other across two tables.

robot0 (the -y table) lifts the lid off the start bin, sets it down beside the bin, picks the
hammer by its handle and holds it over the gap between the tables. Meanwhile robot1 (the +y
table) drops the trash cube into the trash bin, then takes the hammer's handle next to
robot0's grasp; robot0 lets go and backs off, and robot1 lowers the hammer into the target
bin. Each arm is its own phase machine; the hand-over is where they wait on each other.
Actions are 14-d: robot0's 7 then robot1's, each in its own base frame (`_move_arm`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from pipeline.sim.expert_base import CLOSE, OPEN, Expert, Phase, after, settled, wrap, yaw_of_quat_xyzw

CARRY_Z = 1.15  # clears the bins' walls (top at ~0.96)


class TransportExpert(Expert):
    # robot0
    (
        LID_ABOVE,
        LID_DOWN,
        LID_GRASP,
        LID_UP,
        LID_AWAY,
        LID_LOWER,
        LID_OPEN,
        HAM_ABOVE,
        HAM_DOWN,
        HAM_GRASP,
        HAM_UP,
        HAM_HOLD,
        HAM_OPEN,
        HAM_BACK,
    ) = range(14)
    # robot1
    (
        TR_ABOVE,
        TR_DOWN,
        TR_GRASP,
        TR_UP,
        TR_OVER,
        TR_OPEN,
        WAIT,
        TAKE_ABOVE,
        TAKE_DOWN,
        TAKE_GRASP,
        TAKE_HOLD,
        CARRY,
        PLACE,
        DROP,
        DONE,
    ) = range(15)
    handover = np.array([0.0, -0.02, 1.12])  # the handle's centre during the hand-over
    near_head, handover_gap = (
        0.06,
        0.09,
    )  # from the handle's centre towards the head (it starts at 0.10); the hands' gap
    lid_drop = np.array([-0.17, -0.45])  # where the lid goes, on robot0's table beside the bin
    max_regrasps = 2

    def __init__(self, noise: float = 0.0, rng: np.random.Generator | None = None):
        super().__init__(noise, rng)
        self.reset(self.rng)

    def reset(self, rng: np.random.Generator) -> None:
        super().reset(rng)
        self.p = [0, 0]
        self.t = [0, 0]
        self.fixed: dict[tuple[int, str], np.ndarray] = {}  # points frozen when a move began
        self.regrasps = 0

    def _go(self, arm: int, phase: int) -> None:
        self.p[arm] = phase
        self.t[arm] = 0
        if phase in (self.HAM_ABOVE, self.TAKE_ABOVE):  # a new grasp: forget the old points
            self.fixed = {k: v for k, v in self.fixed.items() if k[0] != arm}

    def _frozen(self, arm: int, key: str, point: np.ndarray) -> np.ndarray:
        """`point` as it was when this move began: fingers that touch the handle must not chase
        it down (or push a held hammer over)."""
        return self.fixed.setdefault((arm, key), np.array(point))

    def _precise(self, phase: int) -> bool:
        return self.p[0] in (self.HAM_DOWN, self.HAM_HOLD) or self.p[1] in (self.TAKE_ABOVE, self.TAKE_DOWN)

    def _cmd(self, env, arm: int, target: np.ndarray, grip: float, yaw: float = 0.0, max_u: float = 1.0):
        """One arm's command, position and yaw only. (Keeping the hands pointing straight down
        was tried: robot0's level hand let an off-centre hammer turn in its grasp, robot1's let
        it slip out during the carry; 42 and 22 of 50 seeds against 45 without.)"""
        return self._move_arm(env, arm, target, grip, yaw=yaw, max_u=max_u)

    @staticmethod
    def _over(eef: np.ndarray, target: np.ndarray) -> np.ndarray:
        """`target`, or the point at carry height above it while the hand is still far from it
        sideways: the bins' walls are in the way of a straight line."""
        return np.array([target[0], target[1], CARRY_Z]) if np.linalg.norm((eef - target)[:2]) > 0.03 else target

    @staticmethod
    def _handle(env):
        """(the handle's centre, the unit handle axis towards the head) of the hammer."""
        e = env.env
        sim = env.sim
        bid = sim.model.body_name2id(e.transport.payload.root_body)
        axis = np.asarray(sim.data.body_xmat[bid]).reshape(3, 3)[:, 2]
        return np.asarray(sim.data.body_xpos[bid]), axis / np.linalg.norm(axis)

    def _grasp(self, env, arm: int) -> tuple[np.ndarray, np.ndarray]:
        """(arm `arm`'s grasp point, the handle axis towards the head). The head is heavy (the centre
        of mass is 6 cm from the handle's centre towards it) and faces either arm: the arm on the
        head's side holds at the centre of mass, the other 9 cm from it, near the handle's centre."""
        centre, axis = self._handle(env)
        along = self.near_head if arm == self._head_side(axis) else self.near_head - self.handover_gap
        return centre + along * axis, axis

    @staticmethod
    def _head_side(axis: np.ndarray) -> int:
        """The arm on the head's side (robot0 is on the -y side)."""
        return 0 if axis[1] < 0 else 1

    @staticmethod
    def _yaw_to(env, arm: int, line: np.ndarray) -> float:
        """The yaw command that turns arm `arm`'s fingers across a horizontal line's direction."""
        grip_yaw = yaw_of_quat_xyzw(np.asarray(env.obs[f"robot{arm}_eef_quat"]))
        want = wrap(float(np.arctan2(line[1], line[0])) - grip_yaw)
        return wrap(want + np.pi) if abs(want) > np.pi / 2 else want

    def _act(self, env):
        a0 = self._arm_step(env, 0, self.ARM0, self._arm0_state(env))
        a1 = self._arm_step(env, 1, self.ARM1, self._arm1_state(env))  # sees robot0's phase of this step
        self.t[0] += 1
        self.t[1] += 1
        return np.concatenate([a0, a1])

    def _arm_step(self, env, arm: int, plan: tuple[Phase, ...], s) -> np.ndarray:
        """One step of arm `arm`'s plan (each arm is its own phase machine)."""
        p, t = self.p[arm], self.t[arm]
        ph = plan[min(p, len(plan) - 1)]
        target, grip, opts = ph.target(self, env, s)
        a, err = self._cmd(env, arm, target, grip, **opts)
        if ph.done is not None and ph.done(self, env, s, err, t):
            self._go(arm, ph.then(self, env, s) if ph.then is not None else p + 1)
        return a

    def _arm0_state(self, env) -> _Arm0State:
        centre, _ = self._handle(env)
        grasp, axis = self._grasp(env, 0)
        eef = np.asarray(env.obs["robot0_eef_pos"])
        flat = np.array([axis[0], axis[1], 0.0])
        return _Arm0State(eef, np.asarray(env.env.transport.lid_handle_pos), centre, grasp, flat)

    def _arm1_state(self, env) -> _Arm1State:
        tr = env.env.transport
        centre, _ = self._handle(env)
        grasp, axis = self._grasp(env, 1)
        eef = np.asarray(env.obs["robot1_eef_pos"])
        flat = np.array([axis[0], axis[1], 0.0])
        bins = np.asarray(tr.trash_pos), np.asarray(tr.trash_bin_pos), np.asarray(tr.target_bin_pos)
        return _Arm1State(eef, *bins, centre, grasp, flat)


class _Arm0State(NamedTuple):
    eef: np.ndarray
    lid: np.ndarray  # the lid's handle
    centre: np.ndarray  # the hammer handle's centre
    grasp: np.ndarray  # robot0's grasp point on the handle
    flat: np.ndarray  # the handle axis, horizontal


class _Arm1State(NamedTuple):
    eef: np.ndarray
    trash: np.ndarray
    trash_bin: np.ndarray
    target_bin: np.ndarray
    centre: np.ndarray
    grasp: np.ndarray
    flat: np.ndarray


def _carry_above(ex, s) -> np.ndarray:
    return np.array([s.eef[0], s.eef[1], CARRY_Z])


def _lifted(ex, env, s, err, t) -> bool:
    return s.eef[2] > CARRY_Z - 0.02 or t > 60


def _after_hammer_lift(ex: TransportExpert, env, s: _Arm0State) -> int:
    if s.centre[2] < CARRY_Z - 0.12 and ex.regrasps < ex.max_regrasps:
        ex.regrasps += 1  # the hammer stayed in the bin (the fingers landed on it): again
        return ex.HAM_ABOVE
    return ex.HAM_UP + 1


def _hammer_lift_target(ex: TransportExpert, env, s: _Arm0State):
    """Up, and 3 cm away from the wall the head lies against (it would drag it down; the axis
    points to the head)."""
    start = ex._frozen(0, "lift", s.eef - 0.03 * s.flat)
    return np.array([start[0], start[1], CARRY_Z]), CLOSE, {}


def _carry_to_bin(ex: TransportExpert, env, s: _Arm1State):
    """The handle's centre over the target bin, at carry height."""
    over = s.eef + (s.target_bin - s.centre)
    return np.array([over[0], over[1], CARRY_Z]), CLOSE, {"max_u": 0.6}


TransportExpert.ARM0 = (
    Phase("lid above", lambda ex, env, s: (s.lid + [0, 0, 0.06], OPEN, {}), settled(0.012, 80)),
    Phase("lid down", lambda ex, env, s: (s.lid + [0, 0, -0.005], OPEN, {}), settled(0.008, 50)),
    Phase("lid grasp", lambda ex, env, s: (s.lid + [0, 0, -0.005], CLOSE, {}), after(8)),
    Phase("lid up", lambda ex, env, s: (_carry_above(ex, s), CLOSE, {}), _lifted),
    Phase(
        "lid away",
        lambda ex, env, s: (np.array([*ex.lid_drop, CARRY_Z]), CLOSE, {}),
        lambda ex, env, s, err, t: np.linalg.norm(s.eef[:2] - ex.lid_drop) < 0.02 or t > 100,
    ),
    Phase("lid lower", lambda ex, env, s: (np.array([*ex.lid_drop, 1.0]), CLOSE, {}), settled(0.03, 30)),
    Phase("lid open", lambda ex, env, s: (np.array([*ex.lid_drop, 1.0]), OPEN, {}), after(10)),
    Phase(
        "hammer above",  # over the bin's walls first, turning the fingers across the handle
        lambda ex, env, s: (ex._over(s.eef, s.grasp + [0, 0, 0.10]), OPEN, {"yaw": ex._yaw_to(env, 0, s.flat)}),
        lambda ex, env, s, err, t: (
            np.linalg.norm(s.eef - s.grasp - [0, 0, 0.10]) < 0.012 and abs(ex._yaw_to(env, 0, s.flat)) < 0.05
        )
        or t > 150,
    ),
    Phase(
        "hammer down",
        lambda ex, env, s: (
            ex._frozen(0, "grasp", s.grasp + [0, 0, -0.005]),
            OPEN,
            {"yaw": ex._yaw_to(env, 0, s.flat)},
        ),
        settled(0.008, 60),
    ),
    Phase("hammer grasp", lambda ex, env, s: (ex._frozen(0, "grasp", s.grasp + [0, 0, -0.005]), CLOSE, {}), after(8)),
    Phase("hammer up", _hammer_lift_target, _lifted, _after_hammer_lift),
    Phase(
        "hold",  # bring the handle's centre to the hand-over point and keep it there
        lambda ex, env, s: (s.eef + (ex.handover - s.centre), CLOSE, {"yaw": 0.0, "max_u": 0.6}),
        lambda ex, env, s, err, t: ex.p[1] == ex.TAKE_HOLD and ex.t[1] >= 8,
    ),
    Phase("open", lambda ex, env, s: (s.eef, OPEN, {}), after(10)),
    # back off towards robot0's own table, up and out of robot1's way
    Phase("back", lambda ex, env, s: (np.array([s.eef[0], -0.35, CARRY_Z + 0.05]), OPEN, {})),
)
TransportExpert.ARM1 = (
    Phase(
        "trash above",  # over the target bin's wall first
        lambda ex, env, s: (ex._over(s.eef, s.trash + [0, 0, 0.06]), OPEN, {}),
        lambda ex, env, s, err, t: np.linalg.norm(s.eef - s.trash - [0, 0, 0.06]) < 0.012 or t > 100,
    ),
    Phase("trash down", lambda ex, env, s: (s.trash + [0, 0, -0.002], OPEN, {}), settled(0.008, 50)),
    Phase("trash grasp", lambda ex, env, s: (s.trash + [0, 0, -0.002], CLOSE, {}), after(8)),
    Phase("trash up", lambda ex, env, s: (_carry_above(ex, s), CLOSE, {}), _lifted),
    Phase(
        "over the trash bin",
        lambda ex, env, s: (np.array([s.trash_bin[0], s.trash_bin[1], CARRY_Z]), CLOSE, {}),
        lambda ex, env, s, err, t: np.linalg.norm((s.eef - s.trash_bin)[:2]) < 0.02 or t > 100,
    ),
    Phase("trash open", lambda ex, env, s: (np.array([s.trash_bin[0], s.trash_bin[1], CARRY_Z]), OPEN, {}), after(10)),
    Phase(
        "wait",  # above the hand-over point until robot0 holds the hammer there
        lambda ex, env, s: (ex.handover + [0.0, 0.15, 0.12], OPEN, {}),
        lambda ex, env, s, err, t: ex.p[0] == ex.HAM_HOLD and np.linalg.norm(s.centre - ex.handover) < 0.02,
    ),
    Phase(
        "take above",
        lambda ex, env, s: (s.grasp + [0, 0, 0.08], OPEN, {"yaw": ex._yaw_to(env, 1, s.flat)}),
        lambda ex, env, s, err, t: (err < 0.012 and abs(ex._yaw_to(env, 1, s.flat)) < 0.05) or t > 120,
    ),
    Phase(
        "take down",
        lambda ex, env, s: (
            ex._frozen(1, "grasp", s.grasp + [0, 0, -0.003]),
            OPEN,
            {"yaw": ex._yaw_to(env, 1, s.flat), "max_u": 0.5},
        ),
        settled(0.006, 60),
    ),
    Phase("take grasp", lambda ex, env, s: (ex._frozen(1, "grasp", s.grasp + [0, 0, -0.003]), CLOSE, {}), after(8)),
    Phase(
        "take hold",  # hold still while robot0 opens and backs off
        lambda ex, env, s: (s.eef, CLOSE, {}),
        lambda ex, env, s, err, t: ex.p[0] == ex.HAM_BACK and ex.t[0] >= 15,
    ),
    Phase(
        "carry",
        _carry_to_bin,
        lambda ex, env, s, err, t: np.linalg.norm((s.centre - s.target_bin)[:2]) < 0.03 or t > 150,
    ),
    Phase(
        "place",
        lambda ex, env, s: (np.array([s.eef[0], s.eef[1], s.target_bin[2] + 0.16]), CLOSE, {}),
        settled(0.02, 50),
    ),
    Phase("drop", lambda ex, env, s: (s.eef, OPEN, {}), after(10)),
    Phase("done", lambda ex, env, s: (_carry_above(ex, s), OPEN, {})),
)
