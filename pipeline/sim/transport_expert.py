"""Scripted expert for TwoArmTransport: two Pandas facing each other across two tables.

robot0 (the -y table) lifts the lid off the start bin, sets it down beside the bin, picks the
hammer by its handle and holds it over the gap between the tables. Meanwhile robot1 (the +y
table) drops the trash cube into the trash bin, then takes the hammer's handle next to
robot0's grasp; robot0 lets go and backs off, and robot1 lowers the hammer into the target
bin. Each arm is its own phase machine; the hand-over is where they wait on each other.
Actions are 14-d: robot0's 7 then robot1's, each in its own base frame (`_move_arm`).
"""

from __future__ import annotations

import numpy as np

from pipeline.sim.expert_base import CLOSE, OPEN, Expert, wrap, yaw_of_quat_xyzw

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
        a0 = self._arm0(env)
        a1 = self._arm1(env)
        self.t[0] += 1
        self.t[1] += 1
        return np.concatenate([a0, a1])

    def _arm0(self, env):
        e = env.env
        p, t = self.p[0], self.t[0]
        eef = np.asarray(env.obs["robot0_eef_pos"])
        lid = np.asarray(e.transport.lid_handle_pos)
        centre, _ = self._handle(env)
        grasp, axis = self._grasp(env, 0)
        flat = np.array([axis[0], axis[1], 0.0])
        if p == self.LID_ABOVE:
            a, err = self._cmd(env, 0, lid + [0, 0, 0.06], OPEN)
            if err < 0.012 or t > 80:
                self._go(0, p + 1)
        elif p == self.LID_DOWN:
            a, err = self._cmd(env, 0, lid + [0, 0, -0.005], OPEN)
            if err < 0.008 or t > 50:
                self._go(0, p + 1)
        elif p == self.LID_GRASP:
            a, _ = self._cmd(env, 0, lid + [0, 0, -0.005], CLOSE)
            if t >= 8:
                self._go(0, p + 1)
        elif p == self.LID_UP:
            a, _ = self._cmd(env, 0, np.array([eef[0], eef[1], CARRY_Z]), CLOSE)
            if eef[2] > CARRY_Z - 0.02 or t > 60:
                self._go(0, p + 1)
        elif p == self.LID_AWAY:
            a, _ = self._cmd(env, 0, np.array([*self.lid_drop, CARRY_Z]), CLOSE)
            if np.linalg.norm(eef[:2] - self.lid_drop) < 0.02 or t > 100:
                self._go(0, p + 1)
        elif p == self.LID_LOWER:
            a, err = self._cmd(env, 0, np.array([*self.lid_drop, 1.0]), CLOSE)
            if err < 0.03 or t > 30:
                self._go(0, p + 1)
        elif p == self.LID_OPEN:
            a, _ = self._cmd(env, 0, np.array([*self.lid_drop, 1.0]), OPEN)
            if t >= 10:
                self._go(0, p + 1)
        elif p == self.HAM_ABOVE:  # over the bin's walls first, turning the fingers across the handle
            a, err = self._cmd(env, 0, self._over(eef, grasp + [0, 0, 0.10]), OPEN, yaw=self._yaw_to(env, 0, flat))
            if (
                np.linalg.norm(eef - grasp - [0, 0, 0.10]) < 0.012 and abs(self._yaw_to(env, 0, flat)) < 0.05
            ) or t > 150:
                self._go(0, p + 1)
        elif p == self.HAM_DOWN:
            a, err = self._cmd(
                env, 0, self._frozen(0, "grasp", grasp + [0, 0, -0.005]), OPEN, yaw=self._yaw_to(env, 0, flat)
            )
            if err < 0.008 or t > 60:
                self._go(0, p + 1)
        elif p == self.HAM_GRASP:
            a, _ = self._cmd(env, 0, self._frozen(0, "grasp", grasp + [0, 0, -0.005]), CLOSE)
            if t >= 8:
                self._go(0, p + 1)
        elif p == self.HAM_UP:  # up, and 3 cm away from the wall the head lies against (it would drag it down)
            start = self._frozen(0, "lift", eef - 0.03 * flat)  # (axis points to the head)
            a, _ = self._cmd(env, 0, np.array([start[0], start[1], CARRY_Z]), CLOSE)
            if eef[2] > CARRY_Z - 0.02 or t > 60:
                if centre[2] < CARRY_Z - 0.12 and self.regrasps < self.max_regrasps:
                    self.regrasps += 1  # the hammer stayed in the bin (the fingers landed on it): again
                    self._go(0, self.HAM_ABOVE)
                else:
                    self._go(0, p + 1)
        elif p == self.HAM_HOLD:  # bring the handle's centre to the hand-over point and keep it there
            target = eef + (self.handover - centre)
            a, _ = self._cmd(env, 0, target, CLOSE, yaw=0.0, max_u=0.6)
            if self.p[1] == self.TAKE_HOLD and self.t[1] >= 8:
                self._go(0, p + 1)
        elif p == self.HAM_OPEN:
            a, _ = self._cmd(env, 0, eef, OPEN)
            if t >= 10:
                self._go(0, p + 1)
        else:  # back off towards robot0's own table, up and out of robot1's way
            a, _ = self._cmd(env, 0, np.array([eef[0], -0.35, CARRY_Z + 0.05]), OPEN)
        return a

    def _arm1(self, env):
        e = env.env
        p, t = self.p[1], self.t[1]
        eef = np.asarray(env.obs["robot1_eef_pos"])
        trash = np.asarray(e.transport.trash_pos)
        trash_bin = np.asarray(e.transport.trash_bin_pos)
        target_bin = np.asarray(e.transport.target_bin_pos)
        centre, _ = self._handle(env)
        grasp, axis = self._grasp(env, 1)
        flat = np.array([axis[0], axis[1], 0.0])
        if p == self.TR_ABOVE:  # over the target bin's wall first
            a, err = self._cmd(env, 1, self._over(eef, trash + [0, 0, 0.06]), OPEN)
            if np.linalg.norm(eef - trash - [0, 0, 0.06]) < 0.012 or t > 100:
                self._go(1, p + 1)
        elif p == self.TR_DOWN:
            a, err = self._cmd(env, 1, trash + [0, 0, -0.002], OPEN)
            if err < 0.008 or t > 50:
                self._go(1, p + 1)
        elif p == self.TR_GRASP:
            a, _ = self._cmd(env, 1, trash + [0, 0, -0.002], CLOSE)
            if t >= 8:
                self._go(1, p + 1)
        elif p == self.TR_UP:
            a, _ = self._cmd(env, 1, np.array([eef[0], eef[1], CARRY_Z]), CLOSE)
            if eef[2] > CARRY_Z - 0.02 or t > 60:
                self._go(1, p + 1)
        elif p == self.TR_OVER:
            a, _ = self._cmd(env, 1, np.array([trash_bin[0], trash_bin[1], CARRY_Z]), CLOSE)
            if np.linalg.norm((eef - trash_bin)[:2]) < 0.02 or t > 100:
                self._go(1, p + 1)
        elif p == self.TR_OPEN:
            a, _ = self._cmd(env, 1, np.array([trash_bin[0], trash_bin[1], CARRY_Z]), OPEN)
            if t >= 10:
                self._go(1, p + 1)
        elif p == self.WAIT:  # above the hand-over point until robot0 holds the hammer there
            a, _ = self._cmd(env, 1, self.handover + [0.0, 0.15, 0.12], OPEN)
            held = self.p[0] == self.HAM_HOLD and np.linalg.norm(centre - self.handover) < 0.02
            if held:
                self._go(1, p + 1)
        elif p == self.TAKE_ABOVE:
            a, err = self._cmd(env, 1, grasp + [0, 0, 0.08], OPEN, yaw=self._yaw_to(env, 1, flat))
            if (err < 0.012 and abs(self._yaw_to(env, 1, flat)) < 0.05) or t > 120:
                self._go(1, p + 1)
        elif p == self.TAKE_DOWN:
            a, err = self._cmd(
                env,
                1,
                self._frozen(1, "grasp", grasp + [0, 0, -0.003]),
                OPEN,
                yaw=self._yaw_to(env, 1, flat),
                max_u=0.5,
            )
            if err < 0.006 or t > 60:
                self._go(1, p + 1)
        elif p == self.TAKE_GRASP:
            a, _ = self._cmd(env, 1, self._frozen(1, "grasp", grasp + [0, 0, -0.003]), CLOSE)
            if t >= 8:
                self._go(1, p + 1)
        elif p == self.TAKE_HOLD:  # hold still while robot0 opens and backs off
            a, _ = self._cmd(env, 1, eef, CLOSE)
            if self.p[0] == self.HAM_BACK and self.t[0] >= 15:
                self._go(1, p + 1)
        elif p == self.CARRY:  # the handle's centre over the bin
            over = eef + (target_bin - centre)
            a, _ = self._cmd(env, 1, np.array([over[0], over[1], CARRY_Z]), CLOSE, max_u=0.6)
            if np.linalg.norm((centre - target_bin)[:2]) < 0.03 or t > 150:
                self._go(1, p + 1)
        elif p == self.PLACE:
            a, err = self._cmd(env, 1, np.array([eef[0], eef[1], target_bin[2] + 0.16]), CLOSE)
            if err < 0.02 or t > 50:
                self._go(1, p + 1)
        elif p == self.DROP:
            a, _ = self._cmd(env, 1, eef, OPEN)
            if t >= 10:
                self._go(1, p + 1)
        else:
            a, _ = self._cmd(env, 1, np.array([eef[0], eef[1], CARRY_Z]), OPEN)
        return a
