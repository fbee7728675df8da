"""Which lever makes the CPU-sized diffusion policy work: for each variant of the params'
`policy` section, train a diffusion policy on the task's demos and measure its success on the
same seeded ID rollouts (the rollouts stage's first seeds), with a Wilson 95 % interval, the
training time and the final loss, all measured in one run, one after another (never two torch
jobs at once).

Variants that only change sampling (`sampler`, `sample_steps`, `clip_sample`) reuse the weights
of the variant trained with the same training params. The rollouts execute the first of
`--samples` chunks per call (the pipeline draws B = rollouts.stac_samples; success depends only
on the executed chunk, so B = 1 gives the same success in distribution, at less cost).

    python benchmarks/diffusion_levers.py [--task can] [--episodes 30] [--variants eps sample ...]
    make bench-diffusion      # every variant, ~50 min on 2 cores
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import json
import tempfile
import time
from pathlib import Path

from stats import wilson  # benchmarks/stats.py

from pipeline.core import paths
from pipeline.core.params import load_params, validate
from pipeline.core.seeds import ROLLOUT_SEED_BASE
from pipeline.core.task_schema import PolicyConfig, RolloutsConfig, SimConfig
from pipeline.policy.train import train_policy
from pipeline.rollout.collection import Recorded, make_spec
from pipeline.rollout.episode import run_rollouts
from pipeline.stages.train_policy import demo_path_reference
from pipeline.stores.episodes import EpisodeStore

# name -> overrides of the params' `policy` section (nested dicts merge key by key). Each
# variant states its prediction type and sampler, so it means the same whatever the profile
# sets; the rest (nets, 16 epochs, lr, EMA, clipping) comes from params.yaml.
EPS = {"prediction": "epsilon", "sampler": "ddim", "sample_steps": 10}  # the CPU profile before issue 18
SAMPLE = {"prediction": "sample", "sampler": "ddim", "sample_steps": 10}
VARIANTS: dict[str, dict] = {
    "eps": {"diffusion": EPS},
    "eps-noclip": {"diffusion": {**EPS, "clip_sample": False}},
    "eps-ddpm100": {"diffusion": {**EPS, "sampler": "ddpm"}},
    "eps-epochs32": {"diffusion": {**EPS, "train": {"epochs": 32}}},
    "eps-lr1e-4": {"diffusion": {**EPS, "train": {"lr": 1.0e-4}}},
    "sample": {"diffusion": SAMPLE},
    "sample-ddim5": {"diffusion": {**SAMPLE, "sample_steps": 5}},  # the CPU profile now
    "sample-ddpm100": {"diffusion": {**SAMPLE, "sampler": "ddpm"}},
    "sample-ema0.999": {"diffusion": {**SAMPLE, "train": {"ema_decay": 0.999}}},
    "sample-T50": {"diffusion": {**SAMPLE, "train_steps": 50}},
}
SAMPLING_KEYS = ("sampler", "sample_steps", "clip_sample")


def merged(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in over.items():
        out[k] = merged(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) and v else v
    return out


def training_key(policy: dict) -> str:
    """The variant's params minus the sampling-only ones: equal keys share trained weights."""
    d = copy.deepcopy(policy)
    for k in SAMPLING_KEYS:
        d["diffusion"].pop(k)
    return json.dumps(d, sort_keys=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--task", default="can")
    ap.add_argument("--episodes", type=int, default=30)
    ap.add_argument("--samples", type=int, default=1, help="chunks drawn per call (the first is executed)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    args = ap.parse_args()
    p = load_params("params.yaml", ["seed", "compute", "sim", "policy", "rollouts"])
    sim, rcfg = validate(SimConfig, p["sim"], "sim"), validate(RolloutsConfig, p["rollouts"], "rollouts")
    store = EpisodeStore(paths.demos(args.task), f"collect-demos --task {args.task}")
    seeds = [ROLLOUT_SEED_BASE["id"] + i for i in range(args.episodes)]
    trained: dict[str, tuple[Path, float, float]] = {}
    rows = []
    with tempfile.TemporaryDirectory(prefix="dp-levers-") as tmp:
        for name in args.variants:
            pol = merged(p["policy"], VARIANTS[name])
            cfg = validate(PolicyConfig, pol, "policy")
            key = training_key(pol)
            if key not in trained:
                result = train_policy(
                    store,
                    "diffusion",
                    cfg,
                    seed=int(p["seed"]),
                    threads=int(p["compute"]["threads"]),
                    label=name,
                    action_paths=demo_path_reference(args.task, store, cfg),
                )
                d = Path(tmp) / f"w{len(trained)}"
                result.policy.save(d)
                trained[key] = (d, result.seconds, result.curve[-1]["loss"])
            wdir, train_s, loss = trained[key]
            vdir = Path(tmp) / name  # the trained weights under this variant's sampling params
            vdir.mkdir(exist_ok=True)
            (vdir / "model.pt").write_bytes((wdir / "model.pt").read_bytes())
            (vdir / "normalizer.json").write_bytes((wdir / "normalizer.json").read_bytes())
            meta = json.loads((wdir / "config.json").read_text())
            meta["config"] = cfg.model_dump()
            (vdir / "config.json").write_text(json.dumps(meta))
            spec = make_spec(args.task, "diffusion", "id", sim, rcfg, Recorded(), policy_dir=vdir)
            spec = dataclasses.replace(spec, stac_samples=args.samples)
            t0 = time.perf_counter()
            eps = list(run_rollouts(spec, [(s, False) for s in seeds], args.workers))
            roll_s = time.perf_counter() - t0
            k = sum(e["success"] for e in eps)
            lo, hi = wilson(k, len(eps))
            rows.append((name, train_s, loss, k, len(eps), lo, hi, roll_s))
            print(
                f"[{name}] success {k}/{len(eps)} = {k / len(eps):.2f} [{lo:.2f}, {hi:.2f}], train {train_s:.0f} s, "
                f"final loss {loss:.4f}, rollouts {roll_s:.0f} s",
                flush=True,
            )
    print(f"\ntask={args.task}, {args.episodes} ID rollouts (seeds {seeds[0]}..{seeds[-1]}), B={args.samples}")
    print(f"{'variant':>16s} {'success':>8s} {'95% CI':>14s} {'train s':>8s} {'loss':>8s} {'rollout s':>9s}")
    for name, train_s, loss, k, n, lo, hi, roll_s in rows:
        print(f"{name:>16s} {k / n:8.2f} {f'[{lo:.2f}, {hi:.2f}]':>14s} {train_s:8.0f} {loss:8.4f} {roll_s:9.0f}")


if __name__ == "__main__":
    main()
