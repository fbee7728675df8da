"""Pydantic configs for each params section, validated at the stage boundary."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, field_validator

from pipeline.sim import TASKS

# Documented, disjoint seed ranges for initial states (env reset seeds).
DEMO_SEED_BASE = 0
ROLLOUT_SEED_BASE = {"id": 100_000, "ood": 200_000, "light": 300_000}


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class SimConfig(Strict):
    image_size: int = Field(84, ge=16, le=512)
    max_steps: dict[str, int] = {"lift": 400, "can": 400, "square": 400}

    @field_validator("max_steps")
    @classmethod
    def _known_tasks(cls, v: dict[str, int]) -> dict[str, int]:
        for task, steps in v.items():
            if task not in TASKS:
                raise ValueError(f"unknown task {task!r} in max_steps")
            if steps < 1:
                raise ValueError(f"max_steps for {task} must be >= 1")
        return v

    def steps_for(self, task: str) -> int:
        return self.max_steps.get(task, 400)


class DemosConfig(Strict):
    n: int = Field(50, ge=1, description="successful demos to keep per task")
    workers: int = Field(2, ge=1, le=64)
    noise: dict[str, float] = {"lift": 0.07, "can": 0.06, "square": 0.04}
    max_attempts_factor: float = Field(2.0, ge=1.0, description="give up after n * factor episodes")

    def noise_for(self, task: str) -> float:
        return float(self.noise.get(task, 0.0))
