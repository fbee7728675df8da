"""Env steps/s with on-demand rendering (the T_O=2 frames before each policy call every
H'=8 steps) vs rendering both cameras at every step, measured in one run; then milliseconds
per frame pair (both cameras) with robosuite's full visual meshes vs the light ones
(`sim.mesh_detail`, pipeline/sim/light_meshes.py), alternating, best of `--repeats`.

    python benchmarks/render_throughput.py [--task can] [--steps 400] [--detail 0.1]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pipeline.sim.env import EnvConfig, TaskEnv, make_env
from pipeline.sim.experts import make_expert


def measure(env, task: str, steps: int, mode: str, t_o: int = 2, h_exec: int = 8) -> float:
    expert = make_expert(task, noise=0.05)
    done = 0
    t0 = time.perf_counter()
    seed = 0
    while done < steps:
        env.reset(seed)
        expert.reset(np.random.default_rng(seed))
        seed += 1
        for t in range(env.cfg.max_steps):
            # a policy call happens at t = k*h_exec; it observes steps t-t_o+1 .. t
            observed = (t % h_exec) in {(-i) % h_exec for i in range(t_o)}
            if mode == "every" or (mode == "on_demand" and observed):
                env.render()
            env.step(expert.act(env))
            done += 1
            if env.success() or done >= steps:
                break
    return done / (time.perf_counter() - t0)


def frame_ms(envs: dict[float, TaskEnv], frames: int, repeats: int) -> dict[float, float]:
    """Best ms per render() call (every camera) of each env, the envs alternating per repeat."""
    best = dict.fromkeys(envs, np.inf)
    for r in range(repeats + 1):  # repeat 0 warms up
        for detail, env in envs.items():
            t0 = time.perf_counter()
            for _ in range(frames):
                env.render()
            if r:
                best[detail] = min(best[detail], (time.perf_counter() - t0) / frames * 1e3)
    return best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--task", default="can")
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--image-size", type=int, default=84)
    ap.add_argument("--detail", type=float, default=0.1, help="sim.mesh_detail of the light meshes")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    env = make_env(args.task, image_size=args.image_size)
    env.reset(0)
    env.step(np.zeros(7))  # warm up (numba, GL)
    physics = measure(env, args.task, args.steps, "none")
    on_demand = measure(env, args.task, args.steps, "on_demand")
    every = measure(env, args.task, args.steps, "every")
    print(f"task={args.task} image={args.image_size} steps={args.steps}")
    print(f"physics only          : {physics:7.1f} env steps/s")
    print(f"on-demand render (T_O=2 per H'=8): {on_demand:7.1f} env steps/s")
    print(f"render every step     : {every:7.1f} env steps/s")
    print(f"ratio on-demand / every-step: {on_demand / every:.2f}x")
    env.close()
    envs = {d: TaskEnv(EnvConfig(task=args.task, image_size=64, mesh_detail=d)) for d in (1.0, args.detail)}
    for env in envs.values():
        env.reset(0)
        env.step(np.zeros(env.action_dim))
    ms = frame_ms(envs, 40, args.repeats)
    print(f"64 px frames, every camera, full meshes : {ms[1.0]:6.1f} ms")
    print(f"64 px frames, mesh_detail {args.detail:<4}        : {ms[args.detail]:6.1f} ms")
    print(f"ratio full / light meshes: {ms[1.0] / ms[args.detail]:.2f}x")


if __name__ == "__main__":
    main()
