"""Simulation layer: robosuite env factory, scripted experts and perturbations."""

from pipeline.sim.tasks import TASK_SPECS

TASKS = tuple(TASK_SPECS)
