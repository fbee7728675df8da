"""collect-demos: scripted-expert demonstrations into data/demos/<task>.zarr."""

from __future__ import annotations

import time
from pathlib import Path

import polars as pl

from pipeline import paths
from pipeline.dag import spec
from pipeline.errors import PipelineError
from pipeline.io import atomic_path
from pipeline.param_loader import check_choice, load_params, validate
from pipeline.param_schema import DemosConfig, SimConfig
from pipeline.progress import console, progress
from pipeline.sim import TASKS
from pipeline.sim.collect import run_episodes
from pipeline.sim.env import EnvConfig
from pipeline.seeds import DEMO_SEED_BASE
from pipeline.store import EpisodeStoreWriter

SPEC = spec("collect-demos")

EPISODE_SCHEMA = {"episode_id": pl.Int64, "seed": pl.Int64, "length": pl.Int64, "success": pl.Boolean}


def run(task: str, params: Path = Path("params.yaml")) -> None:
    p = load_params(params, SPEC.params_for())
    check_choice("task", task, TASKS)
    sim = validate(SimConfig, p["sim"], "sim")
    demos = validate(DemosConfig, p["demos"], "demos")
    env_cfg = EnvConfig(task=task, image_size=sim.image_size, max_steps=sim.steps_for(task))
    max_attempts = int(demos.n * demos.max_attempts_factor)
    seeds = [DEMO_SEED_BASE + i for i in range(max_attempts)]
    noise = demos.noise_for(task)
    t0 = time.perf_counter()
    kept = failed = steps = 0
    out = paths.demos(task)
    with atomic_path(out) as tmp:
        writer = EpisodeStoreWriter(
            tmp,
            attrs={"task": task, "image_size": sim.image_size, "noise": noise, "kind": "demos"},
        )
        with progress() as bar:
            job = bar.add_task(f"demos {task}", total=demos.n, info="")
            episodes = run_episodes(env_cfg, seeds, noise, demos.workers)
            for ep in episodes:
                steps += ep["length"]
                if not ep["success"]:
                    failed += 1
                else:
                    row = {"episode_id": kept, "seed": ep["seed"], "length": ep["length"], "success": True}
                    writer.add(ep["arrays"], row)
                    kept += 1
                rate = steps / (time.perf_counter() - t0)
                bar.update(job, completed=kept, info=f"failed {failed} | {rate:.0f} steps/s")
                if kept == demos.n:
                    break
            if hasattr(episodes, "close"):
                episodes.close()
        if kept < demos.n:
            raise PipelineError(
                f"only {kept} of {demos.n} demos succeeded in {max_attempts} attempts for {task}; "
                f"lower demos.noise.{task} ({noise}) or raise demos.max_attempts_factor"
            )
        writer.root.attrs.update({"failed_attempts": failed, "attempts": kept + failed})
        writer.close(schema=EPISODE_SCHEMA)
    wall = time.perf_counter() - t0
    console.print(
        f"[green]{task}: kept {kept} demos ({steps} steps incl. {failed} failed attempts) "
        f"in {wall:.1f} s, {steps / wall:.1f} env steps/s -> {out}"
    )
