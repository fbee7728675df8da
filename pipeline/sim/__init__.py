"""Simulation layer: robosuite env factory, scripted experts and perturbations."""

TASKS = ("lift", "can", "square")
