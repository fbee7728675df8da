"""Per-task facts of the simulation layer: backend, env, robots, cameras, horizons, OOD bump.

Kept free of simulator imports so that params validation can read it cheaply. Two backends:
`robosuite` (MuJoCo arms, pipeline/sim/env.py) and `pusht` (gym-pusht's 2-D pushing task,
pipeline/sim/pusht_env.py). Cameras are
robomimic's image keys for the task (the policy observes a subset, `policy.cameras`); the
first is the figure camera, whose frames the report shows. The camera bump is the authors'
per task (docs/DESIGN.md, "Simulation"): a shift of `cam_pos`, i.e. in the camera's parent
body frame (the world for every camera bumped here)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

ARM_ACTION_DIM = 7  # OSC_POSE delta (6) + gripper (1) per Panda
ARM_PROPRIO_DIM = 9  # eef pos (3) + eef quat (4) + gripper qpos (2) per Panda
PUSHT_DIM = 2  # Push-T: the pusher's target (action) and position (proprio), both in [-1, 1]
PAPER_BUMP_METRES = 0.10  # the paper's "10 cm" camera bump


@dataclass(frozen=True)
class CameraBumpDefault:
    camera: str
    offset: tuple[float, float, float]  # robosuite: metres in the camera's parent frame; pusht: (x px, y px, degrees)
    trigger_step: int
    paper_size: float | None = PAPER_BUMP_METRES  # the `paper` variant's length; None: one variant only

    def offset_for(self, variant: str) -> tuple[float, ...]:
        """`authors`: the authors' offset; `paper`: the paper's size along the same direction
        (a task whose bump has one variant gives its offset for both)."""
        offset = np.asarray(self.offset, dtype=float)
        if variant == "paper" and self.paper_size is not None:
            offset = offset / np.linalg.norm(offset) * self.paper_size
        return tuple(float(x) for x in offset)


@dataclass(frozen=True)
class TaskSpec:
    env_name: str
    robots: tuple[str, ...]
    cameras: tuple[str, ...]
    max_steps: int  # robomimic's horizon for the task
    bump: CameraBumpDefault
    env_kwargs: tuple[tuple[str, object], ...] = ()
    backend: str = "robosuite"
    object_obs: tuple[str, ...] = ()  # the object observables the scripted expert reads (env.obs)

    @property
    def observed(self) -> tuple[str, ...]:
        """Every robosuite observable the pipeline reads: proprio (`TaskEnv.proprio`) and the
        expert's object positions; the others are switched off (pipeline/sim/env.py)."""
        arms = tuple(f"robot{r}_{k}" for r in range(len(self.robots)) for k in ("eef_pos", "eef_quat", "gripper_qpos"))
        return arms + self.object_obs

    @property
    def figure_camera(self) -> str:
        return self.cameras[0]

    @property
    def action_dim(self) -> int:
        return PUSHT_DIM if self.backend == "pusht" else ARM_ACTION_DIM * len(self.robots)

    @property
    def proprio_dim(self) -> int:
        return PUSHT_DIM if self.backend == "pusht" else ARM_PROPRIO_DIM * len(self.robots)

    @property
    def position_dims(self) -> tuple[int, ...]:
        """The action dims that move the end effector's position: each arm's OSC x, y, z deltas,
        or Push-T's pusher target (x, y). ACE bins the chunk's path over these dims."""
        if self.backend == "pusht":
            return tuple(range(PUSHT_DIM))
        return tuple(ARM_ACTION_DIM * r + i for r in range(len(self.robots)) for i in range(3))

    @property
    def delta_positions(self) -> bool:
        """True where `position_dims` are displacements (the path is their cumulative sum along
        the chunk), False where they are positions (Push-T's targets)."""
        return self.backend != "pusht"


_AGENTVIEW = ("agentview", "robot0_eye_in_hand")
# The paper: "10 cm at the first step after t = 50 (t = 15 for can)". The project moves agentview
# up (z) for the one-arm tasks; the authors' code moves shouldercamera0 and sideview along x.
TASK_SPECS: dict[str, TaskSpec] = {
    "lift": TaskSpec(
        "Lift",
        ("Panda",),
        _AGENTVIEW,
        400,
        CameraBumpDefault("agentview", (0.0, 0.0, 0.10), 50),
        object_obs=("cube_pos",),
    ),
    "can": TaskSpec(
        "PickPlaceCan",
        ("Panda",),
        _AGENTVIEW,
        400,
        CameraBumpDefault("agentview", (0.0, 0.0, 0.10), 15),
        object_obs=("Can_pos",),
    ),
    "square": TaskSpec(
        "NutAssemblySquare", ("Panda",), _AGENTVIEW, 400, CameraBumpDefault("agentview", (0.0, 0.0, 0.10), 50)
    ),
    "transport": TaskSpec(
        "TwoArmTransport",
        ("Panda", "Panda"),
        ("shouldercamera0", "shouldercamera1", "robot0_eye_in_hand", "robot1_eye_in_hand"),
        700,
        CameraBumpDefault("shouldercamera0", (0.10, 0.0, 0.0), 50),
        (("env_configuration", "opposed"),),
    ),
    "tool_hang": TaskSpec(
        "ToolHang",
        ("Panda",),
        ("sideview", "robot0_eye_in_hand"),
        700,
        CameraBumpDefault("sideview", (0.02, 0.0, 0.0), 50),
    ),
    # Push-T: one top-down view; its bump shifts and turns the rendered view (pipeline/sim/pusht_env.py)
    "pusht": TaskSpec(
        "gym_pusht/PushT-v0",
        (),
        ("top",),
        300,
        CameraBumpDefault("top", (6.0, 4.0, 2.0), 30, paper_size=None),
        backend="pusht",
    ),
}

# The paper's wording ("10 cm") for every robosuite task, against the authors' code (0.02 m for tool_hang).


def spec(task: str) -> TaskSpec:
    from pipeline.core.errors import PipelineError

    if task not in TASK_SPECS:
        raise PipelineError(f"unknown task {task!r}; choose one of {', '.join(TASK_SPECS)}")
    return TASK_SPECS[task]


def all_cameras() -> tuple[str, ...]:
    return tuple(dict.fromkeys(c for s in TASK_SPECS.values() for c in s.cameras))
