"""Env steps/s with on-demand rendering (the T_O=2 frames before each policy call every
H'=8 steps) vs rendering both cameras at every step, measured in one run.

    python benchmarks/render_throughput.py [--task can] [--steps 400]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pipeline.sim.env import make_env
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


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--task", default="can")
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--image-size", type=int, default=84)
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


if __name__ == "__main__":
    main()
