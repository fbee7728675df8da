"""robosuite's control substeps without the Python around them: the same floating-point
operations, in the same order, on the same arrays, so every state, observation and frame is
byte-identical to stock robosuite (tests/sim/test_fast_control.py pins that on seeded episodes).

An env step is 25 MuJoCo substeps, and stock robosuite runs its whole controller stack at each
one: the robot's and the composite controller's action limits rebuilt from every part (three
times a substep), every site looked up by name, four Jacobians where two give the same numbers,
the arm's base pose read twice, and the gripper's command recomputed though it changes only at
a policy step. Measured on the can task: ~75 % of an env step was this Python, MuJoCo ~17 %.

Only the first substep of an env step (`policy_step`: the controllers take the new goal and the
robot records its proprioceptive history) runs robosuite's own code. The other substeps run
`_Arm.substep` below, which is OSC's `update` + `run_controller` for the configuration this
project uses (OSC_POSE deltas in the arm's base frame, fixed impedance, no interpolator, lite
physics) and leaves the controller's attributes as stock robosuite would. Any other
configuration keeps stock robosuite (`FastControl.supported` says why not), so the path can
never silently compute something else.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np


def _index(indices) -> slice | np.ndarray:
    """A run of consecutive indices as a slice (a view, ~3x cheaper than fancy indexing with
    the same values), anything else as an index array."""
    idx = np.asarray(indices, dtype=np.intp)
    if idx.size and np.array_equal(idx, np.arange(idx[0], idx[0] + idx.size)):
        return slice(int(idx[0]), int(idx[0]) + idx.size)
    return idx


@dataclass
class _Arm:
    """One OSC arm: ids, index arrays, MuJoCo's arrays and scratch buffers, resolved once per
    controller (robosuite looks each up by name at every substep)."""

    ctl: object
    model: object  # mujoco.MjModel
    data: object  # mujoco.MjData
    ref_id: int
    center_id: int
    qpos: slice | np.ndarray
    qvel: slice | np.ndarray
    actuators: np.ndarray
    low: np.ndarray
    high: np.ndarray

    def __post_init__(self) -> None:
        nv = self.data.qvel.shape[0]
        d = self.data
        self.jacp, self.jacr = np.zeros((3, nv)), np.zeros((3, nv))
        self.jacp_center, self.jacr_center = np.zeros((3, nv)), np.zeros((3, nv))
        self.full_mass = np.ndarray(shape=(nv, nv), dtype=np.float64, order="C")
        # views of MjData's buffers (stable for the life of `data`)
        self.site_xpos, self.site_xmat, self.d_qpos, self.d_qvel = d.site_xpos, d.site_xmat, d.qpos, d.qvel
        self.qM, self.qfrc_bias, self.ctrl = d.qM, d.qfrc_bias, d.ctrl

    def substep(self, opspace, orientation_error, nullspace_torques) -> None:
        c, model, data, qvel, dof = self.ctl, self.model, self.data, self.d_qvel, self.qvel
        # CompositeController.update_state: the arm's base pose (the controller's origin)
        c.origin_pos = np.array(self.site_xpos[self.center_id])
        c.origin_ori = np.array(self.site_xmat[self.center_id].reshape([3, 3]))
        # Controller.update (lite physics: no forward) and _update_single_reference
        c.ref_pos[:] = self.site_xpos[self.ref_id]
        c.ref_ori_mat[:, :] = self.site_xmat[self.ref_id].reshape([3, 3])
        mujoco.mj_jacSite(model, data, self.jacp, self.jacr, self.ref_id)
        c.ref_pos_vel[:] = np.dot(self.jacp, qvel)
        c.ref_ori_vel[:] = np.dot(self.jacr, qvel)
        c.J_pos[:, :] = self.jacp[:, dof]
        c.J_ori[:, :] = self.jacr[:, dof]
        c.J_full[:3] = c.J_pos
        c.J_full[3:] = c.J_ori
        c.joint_pos = np.array(self.d_qpos[self.qpos])
        c.joint_vel = np.array(qvel[dof])
        mujoco.mj_fullM(model, self.full_mass, self.qM)
        # Fortran order, as robosuite's `[idx, :][:, idx]` leaves it: numba compiles `opspace` per
        # layout, and the C-ordered copy of the same numbers gives other bits (measured)
        c.mass_matrix = np.asfortranarray(
            self.full_mass[dof, dof] if isinstance(dof, slice) else self.full_mass[dof][:, dof]
        )
        # OperationalSpaceController.run_controller, input frame "base", no interpolators
        desired_world_pos = c.origin_pos + np.dot(c.origin_ori, c.goal_pos)
        ori_error = orientation_error(np.dot(c.origin_ori, c.goal_ori), c.ref_ori_mat)
        position_error = desired_world_pos - c.ref_pos
        mujoco.mj_jacSite(model, data, self.jacp_center, self.jacr_center, self.center_id)
        vel_pos_error = -(c.ref_pos_vel - np.dot(self.jacp_center, qvel))
        desired_force = np.multiply(position_error, c.kp[0:3]) + np.multiply(vel_pos_error, c.kd[0:3])
        vel_ori_error = -(c.ref_ori_vel - np.dot(self.jacr_center, qvel))
        desired_torque = np.multiply(ori_error, c.kp[3:6]) + np.multiply(vel_ori_error, c.kd[3:6])
        lambda_full, lambda_pos, lambda_ori, nullspace = opspace(c.mass_matrix, c.J_full, c.J_pos, c.J_ori)
        if c.uncoupling:
            wrench = np.concatenate([np.dot(lambda_pos, desired_force), np.dot(lambda_ori, desired_torque)])
        else:
            wrench = np.dot(lambda_full, np.concatenate([desired_force, desired_torque]))
        c.torques = np.dot(c.J_full.T, wrench) + self.qfrc_bias[dof]
        c.torques += nullspace_torques(c.mass_matrix, nullspace, c.initial_joint, c.joint_pos, c.joint_vel)
        c.new_update = True
        # FixedBaseRobot.control: clip into the actuators' range and write the command
        self.ctrl[self.actuators] = np.clip(c.torques, self.low, self.high)


@dataclass
class _Gripper:
    """A gripper's command is fixed between policy steps; only its joint readings move."""

    ctl: object
    data: object  # mujoco.MjData
    qpos: slice | np.ndarray
    qvel: slice | np.ndarray

    def __post_init__(self) -> None:
        self.d_qpos, self.d_qvel = self.data.qpos, self.data.qvel  # views, as _Arm's

    def substep(self, *_) -> None:
        c = self.ctl
        c.joint_pos = np.array(self.d_qpos[self.qpos])
        c.joint_vel = np.array(self.d_qvel[self.qvel])
        c.new_update = True


class FastControl:
    """Installed on one robosuite env (`install`); rebuilds its plan whenever robosuite
    replaces the sim or the controllers (every reset reloads them)."""

    def __init__(self, env):
        from robosuite.utils import control_utils

        self.env = env
        self._stock = type(env)._pre_action.__get__(env)
        self._numba = (control_utils.opspace_matrices, control_utils.orientation_error, control_utils.nullspace_torques)
        self._key: tuple | None = None
        self._parts: list = []
        self.supported, self.reason = self._check()

    # -- what this path covers -------------------------------------------------------------
    def _check(self) -> tuple[bool, str]:
        from robosuite.robots.fixed_base_robot import FixedBaseRobot

        env = self.env
        if not env.lite_physics:
            return False, "lite_physics is off (the controllers then call forward themselves)"
        if int(round(env.control_timestep / env.model_timestep)) < 2:
            return False, "one substep per env step: nothing to save"
        for robot in env.robots:
            if type(robot) is not FixedBaseRobot:
                return False, f"{type(robot).__name__} is not a fixed-base robot"
            for part, ctl in robot.composite_controller.part_controllers.items():
                why = _unsupported(robot, part, ctl)
                if why:
                    return False, why
        return True, ""

    def _plan(self) -> None:
        env = self.env
        sim = env.sim
        model, data = sim.model._model, sim.data._data
        parts = []
        for robot in env.robots:
            cc = robot.composite_controller
            for part, ctl in cc.part_controllers.items():
                if not robot._enabled_parts.get(part, False):
                    continue
                if part in cc.grippers:
                    parts.append(_Gripper(ctl, data, _index(ctl.qpos_index), _index(ctl.qvel_index)))
                    continue
                actuators = np.asarray(robot._ref_actuators_indexes_dict[part])
                parts.append(
                    _Arm(
                        ctl=ctl,
                        model=model,
                        data=data,
                        ref_id=sim.model.site_name2id(ctl.ref_name),
                        center_id=sim.model.site_name2id(f"{ctl.naming_prefix}{ctl.part_name}_center"),
                        qpos=_index(ctl.qpos_index),
                        qvel=_index(ctl.qvel_index),
                        actuators=actuators,
                        low=sim.model.actuator_ctrlrange[actuators, 0],
                        high=sim.model.actuator_ctrlrange[actuators, 1],
                    )
                )
        self._parts = parts

    def _identity(self) -> tuple:
        sim = self.env.sim
        return (id(sim), id(sim.data._data), *(id(r.composite_controller) for r in self.env.robots))

    # -- the substep -------------------------------------------------------------------------
    def pre_action(self, action, policy_step: bool = False) -> None:
        if policy_step:
            self._stock(action, policy_step)
            if self._key != self._identity():  # a reset reloaded the controllers: check and plan again
                self._key = self._identity()
                self.supported, self.reason = self._check()
                if self.supported:
                    self._plan()
            return
        if not self.supported:
            self._stock(action, policy_step)
            return
        for part in self._parts:
            part.substep(*self._numba)


def _unsupported(robot, part: str, ctl) -> str:
    from robosuite.controllers.parts.arm.osc import OperationalSpaceController
    from robosuite.controllers.parts.gripper.simple_grip import SimpleGripController

    cc = robot.composite_controller
    if part in cc.grippers:
        if type(ctl) is not SimpleGripController or ctl.interpolator is not None:
            return f"gripper {part!r}: only robosuite's SimpleGripController without interpolator"
        return ""
    if type(ctl) is not OperationalSpaceController:
        return f"part {part!r}: {type(ctl).__name__} (only OSC is covered)"
    if ctl.interpolator_pos is not None or ctl.interpolator_ori is not None:
        return f"part {part!r}: OSC with an interpolator"
    if ctl.input_ref_frame != "base":
        return f"part {part!r}: OSC input frame {ctl.input_ref_frame!r} (only 'base')"
    if ctl.impedance_mode != "fixed":
        return f"part {part!r}: impedance mode {ctl.impedance_mode!r} (only 'fixed')"
    if not isinstance(ctl.ref_name, str):
        return f"part {part!r}: several reference sites"
    return ""


def install(env) -> FastControl:
    """Route `env`'s control substeps through FastControl where it covers the configuration;
    `.supported` and `.reason` say whether it does (stock robosuite otherwise)."""
    fast = FastControl(env)
    if fast.supported:
        fast._plan()
        fast._key = fast._identity()
        env._pre_action = fast.pre_action
    return fast


__all__ = ["FastControl", "install"]
