"""Env factory (`open_env`) and the robosuite env, with on-demand rendering and fast render settings.

Rendering two cameras is ~70 % of a rollout's cost on the CPU, so the env never renders
inside `step`: callers ask for frames with `render()` only at the steps a policy observes.
Fast settings: reflections off, no multisampling (MSAA 4x doubled the cost of a 64 px frame
on llvmpipe: 42 -> 23 ms), one llvmpipe thread per process (the workers already use every
core), and `hard_reset=False` keeps one model and GL context alive across episodes
(docs/DESIGN.md, "Simulation"). Demos and rollouts must share these settings.
"""

from __future__ import annotations

import gc
import os
from dataclasses import dataclass

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("LP_NUM_THREADS", "1")  # llvmpipe: read when the GL driver loads

import numpy as np

from pipeline.core.errors import PipelineError
from pipeline.sim import TASKS, light_meshes
from pipeline.sim.env_base import BaseTaskEnv
from pipeline.sim.fast_control import install as install_fast_control
from pipeline.sim.tasks import spec

DEFAULT_MAX_STEPS = 400  # robomimic horizon of the one-arm tasks


@dataclass
class EnvConfig:
    """`cameras` None: every camera of the task (pipeline/sim/tasks.py)."""

    task: str
    image_size: int = 84
    max_steps: int = DEFAULT_MAX_STEPS
    cameras: tuple[str, ...] | None = None
    success_coverage: float = 0.95  # Push-T only: goal coverage counted as success (gym-pusht's threshold)
    # robosuite only: the byte-identical fast path (control substeps, unread observables off); False: stock
    lean: bool = True
    # robosuite only: the share of faces kept in the visual-only meshes (1: robosuite's meshes;
    # pipeline/sim/light_meshes.py): frames only, never physics
    mesh_detail: float = 1.0

    def __post_init__(self) -> None:
        if self.task not in TASKS:
            raise PipelineError(f"unknown task {self.task!r}; choose one of {', '.join(TASKS)}")
        if self.cameras is None:
            self.cameras = spec(self.task).cameras
        unknown = [c for c in self.cameras if c not in spec(self.task).cameras]
        if unknown:
            raise PipelineError(
                f"task {self.task!r} has no camera {unknown[0]!r} (cameras: {', '.join(spec(self.task).cameras)})"
            )
        if not 16 <= self.image_size <= 512:
            raise PipelineError(f"image_size must be in [16, 512], got {self.image_size}")
        if self.max_steps < 1:
            raise PipelineError(f"max_steps must be >= 1, got {self.max_steps}")
        if not 0 < self.success_coverage <= 1:
            raise PipelineError(f"success_coverage must be in (0, 1], got {self.success_coverage}")
        if not 0 < self.mesh_detail <= 1:
            raise PipelineError(f"sim.mesh_detail must be in (0, 1], got {self.mesh_detail}")


def _quiet_robosuite() -> None:
    """Write robosuite's private macro file once so it stops warning on every import."""
    import importlib.util
    import shutil

    spec = importlib.util.find_spec("robosuite")
    if spec is None or not spec.submodule_search_locations:
        return
    base = spec.submodule_search_locations[0]
    private = os.path.join(base, "macros_private.py")
    if not os.path.exists(private):
        try:
            shutil.copyfile(os.path.join(base, "macros.py"), private)
            with open(private, "a") as fh:
                fh.write('\nCONSOLE_LOGGING_LEVEL = "ERROR"\n')
        except OSError:
            pass


def _lighter_env_open() -> None:
    """Two pieces of robosuite's env construction that change nothing this project computes,
    skipped (~2 s of every env open, i.e. of every worker and test that opens one):
    - `RobotModel.set_mujoco_model()` compiles each robot's MJCF on its own (its meshes parsed
      again) into `mujoco_model`, which nothing reads; the env's model is compiled from the full
      XML as before;
    - the offscreen render context is built with multisampling, which `_fast_render` then frees
      and rebuilds without: it is built without it from the start.
    Frames and states are byte-identical with and without (tests/sim/test_env.py)."""
    from robosuite.models.robots.robot_model import RobotModel
    from robosuite.utils.binding_utils import MjRenderContext

    if getattr(RobotModel.set_mujoco_model, "_light", False):
        return

    def set_mujoco_model(self, mujoco_model=None):
        self.mujoco_model = mujoco_model

    build = MjRenderContext._set_mujoco_context_and_buffers

    def set_context_and_buffers(self):
        self.model._model.vis.quality.offsamples = 0
        build(self)

    set_mujoco_model._light = True
    RobotModel.set_mujoco_model = set_mujoco_model
    MjRenderContext._set_mujoco_context_and_buffers = set_context_and_buffers


def _observe_only(env, keep: tuple[str, ...]) -> None:
    """Turn off every observable outside `keep`. robosuite updates each observable at every
    substep (27 for can, of which the pipeline reads 4); a disabled one is neither computed nor
    returned, and no sensor reads another's value here, so the kept ones are unchanged."""
    missing = [k for k in keep if k not in env._observables]
    if missing:
        raise PipelineError(f"robosuite's {type(env).__name__} has no observable {missing[0]!r}")
    for name in env._observables:
        if name not in keep:
            env.modify_observable(name, "enabled", False)
    kept = [obs for obs in env._observables.values() if obs.is_enabled()]

    def update_observables(force: bool = False) -> None:  # robosuite's loop, minus the no-op calls
        for obs in kept:
            obs.update(timestep=env.model_timestep, obs_cache=env._obs_cache, force=force)

    env._update_observables = update_observables


class TaskEnv(BaseTaskEnv):
    """One robosuite task with seeded resets, on-demand frames and privileged state."""

    def __init__(self, cfg: EnvConfig):
        _quiet_robosuite()
        _lighter_env_open()
        import logging

        import mujoco
        import robosuite as suite
        from robosuite import load_composite_controller_config

        logging.getLogger("robosuite").setLevel(logging.ERROR)
        super().__init__(cfg)
        controller = load_composite_controller_config(robot="Panda")  # OSC_POSE arm, delta
        robots = self.spec.robots
        self.env = suite.make(
            self.spec.env_name,
            robots=robots[0] if len(robots) == 1 else list(robots),
            controller_configs=controller,
            **dict(self.spec.env_kwargs),
            has_renderer=False,
            has_offscreen_renderer=True,
            use_camera_obs=False,
            use_object_obs=True,
            control_freq=20,
            horizon=cfg.max_steps,
            ignore_done=True,
            hard_reset=False,
            reward_shaping=False,
            seed=0,
        )
        self.sim = self.env.sim
        self._mujoco = mujoco
        self.control = None
        if cfg.lean:
            self.control = install_fast_control(self.env)
            _observe_only(self.env, self.spec.observed)
        self.obs: dict[str, np.ndarray] = {}
        self._fast_render()
        if cfg.mesh_detail < 1:
            self._lighter_meshes(cfg.mesh_detail)
        self._closed = False

    def _lighter_meshes(self, detail: float) -> None:
        model = self.sim.model._model
        light_meshes.simplify(model, detail)
        ctx = self.sim._render_context_offscreen
        if ctx is not None:  # its meshes were uploaded when it was built
            ctx.gl_ctx.make_current()
            light_meshes.upload(model, ctx.con)

    def _fast_render(self) -> None:
        ctx = self.sim._render_context_offscreen
        if ctx is None:
            return
        ctx.scn.flags[self._mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        if ctx.con.offSamples != 0:  # rebuild the offscreen buffer without multisampling
            vis = self.sim.model._model.vis
            vis.quality.offsamples = 0
            ctx.gl_ctx.make_current()
            ctx.con.free()
            ctx._set_mujoco_context_and_buffers()

    # -- episode control -------------------------------------------------------------
    def _reset(self, seed: int) -> dict[str, np.ndarray]:
        # robosuite's placement samplers hold a reference to env.rng: reseed it in place.
        self.env.rng.bit_generator.state = np.random.default_rng(seed).bit_generator.state
        self.obs = self.env.reset()
        self._fast_render()
        return self.obs

    def _step(self, action: np.ndarray) -> dict[str, np.ndarray]:
        self.obs, _, _, _ = self.env.step(action)
        return self.obs

    def shift_camera(self, camera: str, offset) -> None:
        """Camera bump: move `camera` by `offset` metres in its parent body's frame (`cam_pos`)."""
        cid = self.sim.model.camera_name2id(camera)
        self.sim.model.cam_pos[cid] += np.asarray(offset, dtype=np.float64)
        self.sim.forward()

    def scale_lights(self, factor: float):
        """Scale every light's diffuse and ambient colour; returns the exact undo."""
        m = self.sim.model
        saved = (m.light_diffuse.copy(), m.light_ambient.copy())
        m.light_diffuse[:] = m.light_diffuse * factor
        m.light_ambient[:] = m.light_ambient * factor
        self.sim.forward()

        def undo() -> None:
            m.light_diffuse[:], m.light_ambient[:] = saved
            self.sim.forward()

        return undo

    # -- observations ------------------------------------------------------------------
    def render(self) -> dict[str, np.ndarray]:
        """Upright uint8 frames [S, S, 3] for every camera, rendered now."""
        s = self.cfg.image_size
        # robosuite renders into whichever GL context is current; with several envs in one
        # process (tests, notebooks) that may be another env's, so make ours current, and keep
        # the garbage collector from closing another env (which switches contexts) meanwhile.
        enabled = gc.isenabled()
        gc.disable()
        try:
            self.sim._render_context_offscreen.gl_ctx.make_current()
            return {cam: np.ascontiguousarray(self.sim.render(s, s, camera_name=cam)[::-1]) for cam in self.cfg.cameras}
        finally:
            if enabled:
                gc.enable()

    def proprio(self) -> np.ndarray:
        """Per arm, in robot order: eef pos, eef quat (sign fixed), gripper qpos."""
        parts = []
        for r in range(len(self.spec.robots)):
            quat = np.asarray(self.obs[f"robot{r}_eef_quat"], dtype=np.float64)
            if quat[np.argmax(np.abs(quat))] < 0:  # q and -q are the same rotation: pick one
                quat = -quat
            parts += [self.obs[f"robot{r}_eef_pos"], quat, self.obs[f"robot{r}_gripper_qpos"]]
        return np.concatenate(parts).astype(np.float32)

    def success(self) -> bool:
        return bool(self.env._check_success())

    def state(self) -> np.ndarray:
        return self.sim.get_state().flatten().astype(np.float64)

    def close(self) -> None:
        """Free the GL resources with this env's own context current. An env that is only
        garbage-collected frees its MuJoCo render context in whatever context is current, i.e.
        another env's, whose frames are then garbage (measured: every later frame differed)."""
        if getattr(self, "_closed", True):
            return
        self._closed = True
        ctx = self.sim._render_context_offscreen
        if ctx is not None:
            ctx.gl_ctx.make_current()
            ctx.con.free()
        self.env.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # interpreter shutdown: nothing left to protect
            pass


def open_env(cfg: EnvConfig):
    """The env for `cfg.task`'s backend: TaskEnv (robosuite) or PushTTaskEnv (gym-pusht); both
    have reset(seed), step, render, proprio, success, state, add_perturbation and close."""
    if spec(cfg.task).backend == "pusht":
        from pipeline.sim.pusht_env import PushTTaskEnv

        return PushTTaskEnv(cfg)
    return TaskEnv(cfg)


def make_env(task: str, image_size: int = 84, max_steps: int = DEFAULT_MAX_STEPS):
    return open_env(EnvConfig(task=task, image_size=image_size, max_steps=max_steps))
