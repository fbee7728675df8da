"""The simulation layer: the task table, the robosuite and Push-T envs behind one base, the
scripted experts, the perturbations (distribution shifts) and the expert worker pool.

May import: `pipeline.core`, `pipeline.parallel`, `pipeline.sources` (robomimic demos to replay)."""

from pipeline.sim.tasks import TASK_SPECS

TASKS = tuple(TASK_SPECS)
