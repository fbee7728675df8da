"""The `ray` backend of `ordered_map` (pipeline/parallel/workers.py): one Ray actor per worker.

Each actor runs the stage's initializer once (its env, GL context and policy), then jobs one
at a time. Results come back in job order through `ray.util.ActorPool`. A worker process
that dies (killed, out of memory, a node lost) is restarted by Ray, which re-runs the
initializer and retries the job it held: the job depends only on its seed, so its result is
the one it would have given, and no job is lost or yielded twice. After `RETRIES` deaths on
the same job the map stops with an error (a crash that repeats is a bug, not bad luck).

`address` "" starts a private local Ray instance sized to the workers and shuts it down at
the end; any other address (`auto`, `ray://head:10001`) joins an existing cluster, whose
nodes need this project installed (the same commit) and the same GL setup.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from pipeline.core.errors import PipelineError

RETRIES = 3  # restarts of one worker, and retries of one job, before the map gives up
ENV_VARS = ("MUJOCO_GL", "PYOPENGL_PLATFORM", "CUBLAS_WORKSPACE_CONFIG")  # passed on to the workers


def _import_ray():
    try:
        import ray
    except ImportError:
        raise PipelineError(
            "rollouts.backend is ray, but Ray is not installed: pip install -e '.[ray]' "
            "(or set rollouts.backend: processes)"
        ) from None
    return ray


class Worker:
    """One Ray actor: the stage's per-worker state, then jobs."""

    def __init__(self, func: Callable[[Any], Any], initializer: Callable[..., None], initargs: tuple):
        self.func = func
        initializer(*initargs)

    def run(self, job: Any) -> Any:
        return self.func(job)


def _start(ray, address: str, workers: int, num_gpus: float) -> bool:
    """Connect to (or start) Ray; True when this call started it, so must shut it down."""
    if ray.is_initialized():
        return False
    env = {k: os.environ[k] for k in ENV_VARS if k in os.environ}
    opts: dict[str, Any] = dict(
        runtime_env={"env_vars": env} if env else None,
        log_to_driver=False,
        include_dashboard=False,
        configure_logging=True,
        logging_level="ERROR",
    )
    if address:
        ray.init(address=address, **opts)
    else:
        # a private instance: as many CPU slots as workers (the process pool's behaviour), and
        # the GPUs torch sees when workers ask for some
        gpus = None if num_gpus > 0 else 0
        ray.init(num_cpus=workers, num_gpus=gpus, **opts)
    have = ray.cluster_resources()
    if have.get("CPU", 0) < 1 or (num_gpus > 0 and have.get("GPU", 0) < num_gpus):
        ray.shutdown()
        raise PipelineError(
            f"the Ray cluster at {address or 'local'} has {have.get('CPU', 0):g} CPUs and "
            f"{have.get('GPU', 0):g} GPUs; a worker needs 1 CPU and ray.num_gpus_per_worker "
            f"= {num_gpus:g} GPUs"
        )
    return True


def ray_ordered_map(
    func: Callable[[Any], Any],
    jobs: Sequence[Any],
    workers: int,
    initializer: Callable[..., None],
    initargs: tuple,
    address: str = "",
    num_gpus: float = 0.0,
) -> Iterator[Any]:
    """Yield func(job) in job order, computed by `workers` Ray actors (see the module doc)."""
    ray = _import_ray()
    from ray.exceptions import ActorDiedError, RayActorError
    from ray.util import ActorPool

    started = _start(ray, address, workers, num_gpus)
    actor_cls = ray.remote(Worker).options(
        num_cpus=1, num_gpus=num_gpus, max_restarts=RETRIES, max_task_retries=RETRIES
    )
    actors = [actor_cls.remote(func, initializer, initargs) for _ in range(min(workers, len(jobs)))]
    try:
        pool = ActorPool(actors)
        yield from pool.map(lambda actor, job: actor.run.remote(job), list(jobs))
    except (ActorDiedError, RayActorError) as exc:
        raise PipelineError(
            f"a Ray worker died {RETRIES + 1} times on the same job, or could not start ({type(exc).__name__}); "
            "finished work is kept: fix the cause (see the worker logs in the Ray session directory, "
            "/tmp/ray/session_latest/logs) and run the same command again to resume"
        ) from None
    finally:  # an interrupt, an error, or the consumer stopped early: no actor outlives the map
        for actor in actors:
            ray.kill(actor, no_restart=True)
        if started:
            ray.shutdown()
