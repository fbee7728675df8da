"""robomimic's HDF5 demo layout, read and written with h5py (robomimic itself pins old
dependencies, so it is not one of ours). The layout, as robomimic documents it:

    data                      attrs: total (state-action samples), env_args (JSON: env_name,
                                     type, env_kwargs with robots and controller_configs)
    data/demo_<i>             attrs: num_samples, model_file (the MJCF XML)
    data/demo_<i>/states      [T, D] flattened MuJoCo states (time, qpos, qvel)
    data/demo_<i>/actions     [T, Da] env actions
    data/demo_<i>/rewards, dones  [T]
    data/demo_<i>/obs/<key>   [T, ...] observations (optional: states are the source of truth)
    mask/<filter key>         names of the demos in a subset (e.g. train, valid, 20_percent)

Pure I/O and checks: no simulator here (pipeline/sim/replay.py replays the states)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pipeline.core.errors import PipelineError

ENV_TYPE_ROBOSUITE = 1  # robomimic's EnvType.ROBOSUITE_TYPE


@dataclass
class RobomimicDemo:
    name: str
    states: np.ndarray  # [T, D]
    actions: np.ndarray  # [T, Da]
    model_file: str
    obs: dict[str, np.ndarray] = field(default_factory=dict)


def env_args(
    env_name: str, robot: str | list[str], control_freq: int, camera_names: list[str], image_size: int
) -> dict:
    """The `env_args` a robosuite-made dataset records (robomimic's env metadata)."""
    return {
        "env_name": env_name,
        "type": ENV_TYPE_ROBOSUITE,
        "env_kwargs": {
            "robots": [robot] if isinstance(robot, str) else list(robot),
            "controller_configs": {"type": "OSC_POSE"},
            "control_freq": control_freq,
            "camera_names": list(camera_names),
            "camera_heights": image_size,
            "camera_widths": image_size,
            "has_renderer": False,
            "has_offscreen_renderer": True,
            "use_object_obs": True,
            "use_camera_obs": True,
            "reward_shaping": False,
            "ignore_done": True,
        },
    }


def controller_type(controller_configs: dict) -> str | None:
    """The arm controller of robomimic's v0.1 flat config ({"type": "OSC_POSE", ...}) or of
    robosuite 1.5's composite one ({"type": "BASIC", "body_parts": {"right": {"type": ...}}})."""
    if not isinstance(controller_configs, dict):
        return None
    parts = controller_configs.get("body_parts")
    if isinstance(parts, dict):
        arm = parts.get("right") or parts.get("single") or next(iter(parts.values()), {})
        return arm.get("type") if isinstance(arm, dict) else None
    return controller_configs.get("type")


def check_env(args: dict, env_name: str, robot: str | list[str], controller: str, path: Path | str) -> None:
    """Refuse a file recorded in another env, with other robots or controller (`robot`: one
    name, or the list of a multi-arm task's robots)."""
    kwargs = args.get("env_kwargs", {})
    robots = kwargs.get("robots")
    robots = [robots] if isinstance(robots, str) else list(robots or [])
    got = {
        "env": args.get("env_name"),
        "robot": robots[0] if len(robots) == 1 else robots,
        "controller": controller_type(kwargs.get("controller_configs", {})),
    }
    want = {"env": env_name, "robot": robot, "controller": controller}
    bad = {k: (got[k], want[k]) for k in want if got[k] != want[k]}
    if bad:
        detail = ", ".join(f"{k} {g!r} (this task needs {w!r})" for k, (g, w) in bad.items())
        raise PipelineError(f"{path}: recorded in another setting: {detail}")


def write(path: Path | str, args: dict, demos: list[RobomimicDemo], masks: dict[str, list[str]] | None = None) -> None:
    import h5py

    with h5py.File(path, "w") as f:
        data = f.create_group("data")
        data.attrs["total"] = int(sum(len(d.actions) for d in demos))
        data.attrs["env_args"] = json.dumps(args)
        for d in demos:
            g = data.create_group(d.name)
            g.attrs["num_samples"] = int(len(d.actions))
            g.attrs["model_file"] = d.model_file
            g.create_dataset("states", data=np.asarray(d.states, np.float64))
            g.create_dataset("actions", data=np.asarray(d.actions, np.float64))
            rewards = np.zeros(len(d.actions))
            rewards[-1:] = 1.0  # a successful demo: the last step reaches the goal
            g.create_dataset("rewards", data=rewards)
            g.create_dataset("dones", data=(np.arange(len(d.actions)) == len(d.actions) - 1).astype(np.int64))
            for key, value in d.obs.items():
                g.create_dataset(f"obs/{key}", data=value)
        for key, names in (masks or {}).items():
            f.create_dataset(f"mask/{key}", data=np.array([n.encode() for n in names], dtype="S"))


def read(path: Path | str, filter_key: str | None = None) -> tuple[dict, list[RobomimicDemo]]:
    """The env args and the demos (in demo_<i> order, or the filter key's subset). A missing
    group, attribute or dataset is an error that names it."""
    import h5py

    path = Path(path)
    if not path.is_file():
        raise PipelineError(f"robomimic file not found: {path} (demos.robomimic.<task>.path)")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise PipelineError(f"{path} is not an HDF5 file: {exc}") from None
    with f:
        if "data" not in f:
            raise PipelineError(f"{path}: no 'data' group: not robomimic's layout")
        data = f["data"]
        if "env_args" not in data.attrs:
            raise PipelineError(f"{path}: data has no 'env_args' attribute")
        args = json.loads(data.attrs["env_args"])
        names = sorted((k for k in data if k.startswith("demo_")), key=lambda k: int(k.split("_")[1]))
        if filter_key is not None:
            if f"mask/{filter_key}" not in f:
                known = ", ".join(f["mask"]) if "mask" in f else "none"
                raise PipelineError(f"{path}: no filter key {filter_key!r} (known: {known})")
            names = [n.decode() if isinstance(n, bytes) else str(n) for n in f[f"mask/{filter_key}"][()]]
        if not names:
            raise PipelineError(f"{path}: no demos" + (f" under filter key {filter_key!r}" if filter_key else ""))
        demos = []
        for n in names:
            if n not in data:
                raise PipelineError(f"{path}: the filter key names {n!r}, which is not in data")
            g = data[n]
            for key in ("states", "actions"):
                if key not in g:
                    raise PipelineError(f"{path}: data/{n} has no '{key}' dataset")
            if "model_file" not in g.attrs:
                raise PipelineError(f"{path}: data/{n} has no 'model_file' attribute")
            states, actions = np.asarray(g["states"], np.float64), np.asarray(g["actions"], np.float64)
            if states.ndim != 2 or actions.ndim != 2 or len(states) != len(actions) or not len(actions):
                raise PipelineError(
                    f"{path}: data/{n}: states {states.shape} and actions {actions.shape} must be "
                    f"[T, D] and [T, Da] with the same T > 0"
                )
            obs = {k: np.asarray(v) for k, v in g["obs"].items()} if "obs" in g else {}
            demos.append(RobomimicDemo(n, states, actions, str(g.attrs["model_file"]), obs))
    return args, demos
