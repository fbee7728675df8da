"""Scripted experts of the one-arm tasks (lift, can, square) and the registry of every task's
expert. The base class and the action convention are in pipeline/sim/expert_base.py."""

from __future__ import annotations

import numpy as np

from pipeline.core.errors import PipelineError
from pipeline.sim.expert_base import CLOSE, OPEN, Expert, wrap, yaw_of_quat_xyzw
from pipeline.sim.pusht_expert import PushTExpert
from pipeline.sim.transport_expert import TransportExpert


class LiftExpert(Expert):
    """Above the cube, descend, close, lift."""

    def _act(self, env):
        cube = np.asarray(env.obs["cube_pos"])
        if self.phase == 0:
            a, err = self._move(env, cube + [0, 0, 0.06], OPEN)
            if err < 0.012 or self.timer > 60:
                self._advance()
        elif self.phase == 1:
            a, err = self._move(env, cube + [0, 0, -0.005], OPEN)
            if err < 0.008 or self.timer > 40:
                self._advance()
        elif self.phase == 2:
            a, _ = self._move(env, cube + [0, 0, -0.005], CLOSE)
            if self.timer >= 6:
                self._advance()
        else:
            a, _ = self._move(env, cube + [0, 0, 0.2], CLOSE)
        return a


class CanExpert(Expert):
    """Grasp the can, lift to z~1.05, carry over its bin, lower, open, retreat up."""

    carry_z = 1.05

    def _act(self, env):
        can = np.asarray(env.obs["Can_pos"])
        e = env.env
        goal = np.asarray(e.target_bin_placements[e.object_to_id["can"]])
        eef = np.asarray(env.obs["robot0_eef_pos"])
        if self.phase == 0:  # above can
            a, err = self._move(env, can + [0, 0, 0.08], OPEN)
            if err < 0.012 or self.timer > 80:
                self._advance()
        elif self.phase == 1:  # descend
            a, err = self._move(env, can + [0, 0, 0.0], OPEN)
            if err < 0.008 or self.timer > 50:
                self._advance()
        elif self.phase == 2:  # close
            a, _ = self._move(env, can, CLOSE)
            if self.timer >= 8:
                self._advance()
        elif self.phase == 3:  # lift
            a, err = self._move(env, np.array([eef[0], eef[1], self.carry_z]), CLOSE)
            if eef[2] > self.carry_z - 0.02 or self.timer > 60:
                self._advance()
        elif self.phase == 4:  # carry over bin
            a, err = self._move(env, np.array([goal[0], goal[1], self.carry_z]), CLOSE)
            if np.linalg.norm((eef - goal)[:2]) < 0.015 or self.timer > 100:
                self._advance()
        elif self.phase == 5:  # lower
            a, err = self._move(env, np.array([goal[0], goal[1], goal[2] + 0.12]), CLOSE)
            if err < 0.015 or self.timer > 40:
                self._advance()
        elif self.phase == 6:  # open
            a, _ = self._move(env, np.array([goal[0], goal[1], goal[2] + 0.12]), OPEN)
            if self.timer >= 8:
                self._advance()
        else:  # retreat up: success needs the gripper away from the can
            a, _ = self._move(env, np.array([goal[0], goal[1], self.carry_z + 0.1]), OPEN)
        return a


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

    def _act(self, env):
        handle, center = self._nut(env)
        sim = env.sim
        peg = np.asarray(sim.data.body_xpos[sim.model.body_name2id("peg1")])
        eef = np.asarray(env.obs["robot0_eef_pos"])
        # grasp point: a little further out along the handle than the handle site
        out = handle - center
        out[2] = 0.0
        out /= max(np.linalg.norm(out), 1e-6)
        grasp = handle + self.grasp_out * out
        # yaw of the nut axis (centre -> handle) and the gripper yaw
        nut_yaw = float(np.arctan2(out[1], out[0]))
        grip_yaw = yaw_of_quat_xyzw(np.asarray(env.obs["robot0_eef_quat"]))
        if self.phase == self.ALIGN:  # align gripper yaw perpendicular to the handle, above it
            want = wrap(nut_yaw - grip_yaw)
            want = wrap(want + np.pi) if abs(want) > np.pi / 2 else want
            a, err = self._move(env, grasp + [0, 0, 0.08], OPEN, yaw=want)
            if (err < 0.012 and abs(want) < 0.05) or self.timer > 100:
                self._advance()
        elif self.phase == self.DESCEND:
            a, err = self._move(env, grasp + [0, 0, self.grasp_depth], OPEN)
            if err < 0.007 or self.timer > 50:
                self._advance()
        elif self.phase == self.GRASP:
            a, _ = self._move(env, grasp + [0, 0, self.grasp_depth], CLOSE)
            if self.timer >= 8:
                self._advance()
        elif self.phase == self.LIFT:
            a, _ = self._move(env, np.array([eef[0], eef[1], peg[2] + 0.20]), CLOSE)
            if eef[2] > peg[2] + 0.18 or self.timer > 50:
                if handle[2] < peg[2] + 0.10 and self.regrasps < self.max_regrasps:
                    self.regrasps += 1  # the nut stayed on the table: open and try again
                    self._goto(self.ALIGN)
                else:
                    self._advance()
        elif self.phase in (self.CENTRE, self.LOWER):  # yaw to a multiple of 90 deg (never 0), centre
            cands = np.array([np.pi / 2, np.pi, -np.pi / 2])
            target_yaw = cands[np.argmin([abs(wrap(c - nut_yaw)) for c in cands])]
            dyaw = wrap(target_yaw - nut_yaw)
            offset = eef - center
            centre = self.phase == self.CENTRE
            z = peg[2] + (0.20 if centre else 0.07)
            target = np.array([peg[0] + offset[0], peg[1] + offset[1], z])
            a, err = self._move(env, target, CLOSE, yaw=dyaw, max_u=0.6 if centre else 0.3)
            xy = np.linalg.norm((center - peg)[:2])
            if centre and ((xy < 0.004 and abs(dyaw) < 0.03) or self.timer > 120):
                self._advance()
            elif not centre and (abs(eef[2] - z) < 0.01 or self.timer > 40):
                self._advance()
        elif self.phase == self.RELEASE:
            a, _ = self._move(env, eef, OPEN)
            if self.timer >= 8:
                self._advance()
        elif self.phase == self.CHECK:  # rise a little; seated, or press the high side down
            a, _ = self._move(env, np.array([eef[0], eef[1], peg[2] + 0.12]), OPEN)
            if self.timer >= 10:
                if env.success() or self.presses >= self.max_presses:
                    self._goto(self.RETREAT)
                else:
                    self.presses += 1
                    self._advance()
        elif self.phase in (self.ABOVE_HIGH, self.PRESS, self.RISE):
            rim = [center + 0.7 * (handle - center), center - 0.7 * (handle - center)]
            high = max(rim, key=lambda p: p[2])
            if self.phase == self.ABOVE_HIGH:  # closed fingers above the rim's high side
                a, err = self._move(env, high + [0, 0, 0.05], CLOSE)
                if err < 0.01 or self.timer > 40:
                    self._advance()
            elif self.phase == self.PRESS:
                a, _ = self._move(env, np.array([high[0], high[1], peg[2] - 0.02]), CLOSE, max_u=0.5)
                if self.timer >= 20:
                    self._advance()
            else:
                a, _ = self._move(env, np.array([eef[0], eef[1], peg[2] + 0.12]), CLOSE)
                if self.timer >= 10:
                    self._goto(self.CHECK)
        else:  # retreat
            a, _ = self._move(env, np.array([eef[0], eef[1], peg[2] + 0.25]), OPEN)
        return a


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
