"""Which lever makes a CPU-sized policy succeed: for each variant of the params' `policy`
section (and optionally fewer demos), train the policy on the task's demos and measure its
success on the same seeded ID rollouts (the rollouts stage's first seeds), with a Wilson 95 %
interval, the training time and the final loss, all measured in one run, one after another
(never two torch jobs at once), under the CPU pins of the stages (benchmarks/pinned.py), so a
variant trains the weights its stage would.

Variants that only change sampling or execution (`sampler`, `sample_steps`, `clip_sample`,
`action_horizon`) reuse the weights of the variant trained with the same training params. The
rollouts execute the first of `--samples` chunks per call (the pipeline draws B =
rollouts.stac_samples; success depends only on the executed chunk, so B = 2, the fewest the
rollouts' ACE statistic accepts, gives the same success in distribution, at less cost).
`--thresholds` re-runs the rollouts at other Push-T success coverages (same seeds, same
trajectories: only the success flag moves). `--weights DIR` keeps each trained variant's weights
under DIR (one folder per training params, with its training time and loss), so a later run of
other execution or sampling variants reuses them instead of training again. A variant's
`lr_floor` ends the cosine schedule above 0 (a lever the policy params do not have yet:
train_policy's `lr_floor` argument, 0 in the stages). A variant's `image_size` has the collect-demos
stage collect its demos again at that size (kept under `--weights`) and renders its rollouts so.

    python benchmarks/policy_levers.py --set diffusion            # make bench-diffusion, ~50 min
    python benchmarks/policy_levers.py --set pusht --thresholds 0.95   # on the Push-T profile
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import hashlib
import json
import tempfile
import time
from pathlib import Path

import pinned  # benchmarks/pinned.py
import yaml
from stats import wilson  # benchmarks/stats.py

from pipeline.core import paths, portable
from pipeline.core.params import load_params, validate
from pipeline.core.seeds import ROLLOUT_SEED_BASE
from pipeline.core.task_config import PolicyConfig, RolloutsConfig, SimConfig
from pipeline.policy.train import train_policy
from pipeline.rollout.collection import Recorded, make_spec
from pipeline.rollout.episode import run_rollouts
from pipeline.stages import collect_demos
from pipeline.stages.train_policy import demo_path_reference
from pipeline.stores.episodes import EpisodeStore, write_store


@dataclasses.dataclass(frozen=True)
class Variant:
    policy: dict  # overrides of the params' `policy` section (nested dicts merge key by key)
    demos: int | None = None  # train on the store's first `demos` episodes (None: all)
    lr_floor: float = 0.0  # the cosine schedule ends at this fraction of the lr (the stages': 0)
    image_size: int | None = None  # render demos and rollouts at this size (None: sim.image_size)


# Each diffusion variant states its prediction type and sampler, so it means the same whatever
# the profile sets; the rest (nets, epochs, lr, EMA, clipping) comes from params.yaml.
EPS = {"prediction": "epsilon", "sampler": "ddim", "sample_steps": 10}  # the CPU profile before issue 18
SAMPLE = {"prediction": "sample", "sampler": "ddim", "sample_steps": 10}
E16 = {"train": {"epochs": 16}}
SETS: dict[str, tuple[str, dict[str, Variant]]] = {
    "diffusion": (
        "diffusion",
        {
            "eps": Variant({"diffusion": EPS}),
            "eps-noclip": Variant({"diffusion": {**EPS, "clip_sample": False}}),
            "eps-ddpm100": Variant({"diffusion": {**EPS, "sampler": "ddpm"}}),
            "eps-epochs32": Variant({"diffusion": {**EPS, "train": {"epochs": 32}}}),
            "eps-lr1e-4": Variant({"diffusion": {**EPS, "train": {"lr": 1.0e-4}}}),
            "sample": Variant({"diffusion": SAMPLE}),
            "sample-ddim5": Variant({"diffusion": {**SAMPLE, "sample_steps": 5}}),
            "sample-ddpm100": Variant({"diffusion": {**SAMPLE, "sampler": "ddpm"}}),
            "sample-ema0.999": Variant({"diffusion": {**SAMPLE, "train": {"ema_decay": 0.999}}}),
            "sample-T50": Variant({"diffusion": {**SAMPLE, "train_steps": 50}}),
        },
    ),
    # Push-T's flow policy (issue 37: ID success >= 0.5); `demos` variants need a store with
    # that many demos (collect-demos with demos.n at least that). Each states its epochs, so it
    # means the same whatever the profile sets (`base`: the profile before issue 37; then 200
    # demos for 12 and 16 epochs; since issue 53, 300 demos for 16 epochs: `demos300`).
    "pusht": (
        "flow",
        {
            "base": Variant(E16, demos=100),
            "action4": Variant({**E16, "action_horizon": 4}, demos=100),
            "epochs32": Variant({"train": {"epochs": 32}}, demos=100),
            "epochs32-action4": Variant({"train": {"epochs": 32}, "action_horizon": 4}, demos=100),
            "epochs32-steps10": Variant({"train": {"epochs": 32}, "flow": {"sample_steps": 10}}, demos=100),
            "demos200": Variant(E16, demos=200),
            "demos200-action4": Variant({**E16, "action_horizon": 4}, demos=200),
            "demos200-steps10": Variant({**E16, "flow": {"sample_steps": 10}}, demos=200),
            "demos200-epochs12": Variant({"train": {"epochs": 12}}, demos=200),
            "demos200-epochs8": Variant({"train": {"epochs": 8}}, demos=200),
            "crop56": Variant({**E16, "crop": 56}, demos=100),
            "obs2": Variant({**E16, "obs_horizon": 2}, demos=100),
            # issue 53: the levers at the profile's 200 demos and 16 epochs not measured before
            "demos200-ema0.999": Variant({"train": {"epochs": 16, "ema_decay": 0.999}}, demos=200),
            "demos200-epochs24": Variant({"train": {"epochs": 24}}, demos=200),
            "demos300": Variant(E16, demos=300),
            "demos200-obs2": Variant({**E16, "obs_horizon": 2}, demos=200),
            "demos200-lrfloor0.1": Variant(E16, demos=200, lr_floor=0.1),
            "demos300-epochs12": Variant({"train": {"epochs": 12}}, demos=300),  # the profile's demos, 3/4 the steps
            # smaller frames: the demos re-collected at 48 px (crop = image size: no crop shift, as at 64)
            "demos200-img48": Variant({**E16, "crop": 48}, demos=200, image_size=48),
            "demos300-img48": Variant({**E16, "crop": 48}, demos=300, image_size=48),
        },
    ),
}
EXECUTION_KEYS = ("action_horizon",)
SAMPLING_KEYS = {"diffusion": ("sampler", "sample_steps", "clip_sample"), "flow": ("sample_steps",)}


def merged(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in over.items():
        out[k] = merged(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) and v else v
    return out


def training_key(
    kind: str,
    policy: dict,
    demos: int | None,
    seed: int,
    store: EpisodeStore,
    lr_floor: float = 0.0,
    image_size: int | None = None,
) -> str:
    """The variant's params minus the sampling/execution ones, with the training seed and the
    demo store's episode bounds: equal keys share trained weights. The bounds name the demo draw
    (the scripted expert sees no pixels, so a store at `image_size` has the same episodes); the
    image size itself is its own key."""
    d = copy.deepcopy(policy)
    for k in EXECUTION_KEYS:
        d.pop(k)
    for k in SAMPLING_KEYS[kind]:
        d[kind].pop(k)
    store_id = hashlib.sha256(store.episode_ends.tobytes()).hexdigest()[:16]
    level = portable.record()["level"]  # weights trained unpinned are another draw
    key = {"policy": d, "demos": demos, "seed": seed, "store": store_id, "cpu": level}
    extra = ({"lr_floor": lr_floor} if lr_floor else {}) | ({"image_size": image_size} if image_size else {})
    return json.dumps(key | extra, sort_keys=True)


def first_demos(store: EpisodeStore, n: int | None, tmp: Path) -> EpisodeStore:
    """The store itself, or a copy of its first `n` episodes (the demo seeds are per episode, so
    these are the episodes a smaller collect-demos run would have made)."""
    if n is None or n == store.n_episodes:
        return store
    if n > store.n_episodes:
        raise SystemExit(f"a variant wants {n} demos; the store has {store.n_episodes} (raise demos.n and re-collect)")
    arrays = {k: store.read(k, 0, int(store.episode_ends[n - 1])) for k in store.keys}
    rows = store.episodes.head(n).iter_rows(named=True)

    def episodes():
        for i, row in enumerate(rows):
            a, b = store.bounds(i)
            yield {k: v[a:b] for k, v in arrays.items()}, row

    out = tmp / f"demos{n}"
    write_store(out, episodes(), schema=store.episodes.schema, attrs=store.attrs)
    return EpisodeStore(out)


def sized_demos(task: str, size: int, n: int, params_file: Path, keep: Path, tmp: Path) -> EpisodeStore:
    """The task's demos collected again by the collect-demos stage with `sim.image_size: size` and
    `demos.n: n` (the same demo draw, so the same episodes at other pixels), kept under `keep` for
    a later run. A kept store of more demos at that size serves by its first `n` episodes (the
    demo seeds are per episode), so 200 demos at 48 px after 300 collect nothing."""
    kept = sorted(
        (int(d.name.rsplit("-", 1)[1]), d)
        for d in keep.glob(f"demos-{task}-{size}px-*")
        if (d / "done").exists() and d.name.rsplit("-", 1)[1].isdigit()
    )
    larger = [(m, d) for m, d in kept if m >= n]
    root = larger[0][1] if larger else keep / f"demos-{task}-{size}px-{n}"
    with paths.use_root(root):
        out = paths.demos(task)
        if not (root / "done").exists():
            raw = yaml.safe_load(params_file.read_text())
            raw["sim"]["image_size"], raw["demos"]["n"] = size, n
            root.mkdir(parents=True, exist_ok=True)
            (root / "params.yaml").write_text(yaml.safe_dump(raw, sort_keys=False))
            collect_demos.run(task, root / "params.yaml")
            (root / "done").write_text("")
        store = EpisodeStore(out, f"collect-demos --task {task} at {size} px")
    sub = tmp / f"{size}px"
    sub.mkdir(parents=True, exist_ok=True)
    return first_demos(store, n, sub)


def trained_weights(weights: Path, key: str, train) -> tuple[Path, float, float]:
    """The weights of these training params under `weights` (trained by `train()` -> (policy,
    seconds, loss) when absent), with the training time and final loss they were measured at."""
    d = weights / hashlib.sha256(key.encode()).hexdigest()[:16]
    meta = d / "levers.json"
    if not meta.exists():
        policy, seconds, loss = train()
        policy.save(d)
        meta.write_text(json.dumps({"key": json.loads(key), "seconds": seconds, "loss": loss}, indent=1))
    m = json.loads(meta.read_text())
    return d, float(m["seconds"]), float(m["loss"])


def success(spec, seeds: list[int], workers: int) -> tuple[int, int, float]:
    t0 = time.perf_counter()
    eps = list(run_rollouts(spec, [(s, False) for s in seeds], workers))
    return sum(e["success"] for e in eps), len(eps), time.perf_counter() - t0


def variant_dir(tmp: Path, name: str, wdir: Path, cfg: PolicyConfig) -> Path:
    """The trained weights under this variant's sampling and execution params."""
    vdir = tmp / name
    vdir.mkdir(exist_ok=True)
    for f in ("model.pt", "normalizer.json"):
        (vdir / f).write_bytes((wdir / f).read_bytes())
    meta = json.loads((wdir / "config.json").read_text())
    meta["config"] = cfg.model_dump()
    (vdir / "config.json").write_text(json.dumps(meta))
    return vdir


def parse() -> argparse.Namespace:
    ap = argparse.ArgumentParser()
    ap.add_argument("--set", default="diffusion", choices=list(SETS))
    ap.add_argument("--task", default=None, help="default: can for diffusion, pusht for pusht")
    ap.add_argument("--episodes", type=int, default=30)
    ap.add_argument("--samples", type=int, default=2, help="chunks drawn per call (the first is executed; ACE needs 2)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--variants", nargs="+", default=None)
    ap.add_argument("--thresholds", nargs="*", type=float, default=[], help="other Push-T success coverages")
    ap.add_argument("--seed", type=int, default=0, help="the training seed")
    ap.add_argument("--weights", type=Path, default=None, help="keep (and reuse) trained weights here")
    return ap.parse_args()


def main() -> None:
    pinned.reexec()  # train and roll out as the stages do
    args = parse()
    kind, variants = SETS[args.set]
    task = args.task or ("pusht" if args.set == "pusht" else "can")
    names = args.variants or list(variants)
    unknown = sorted(set(names) - set(variants))
    if unknown:
        raise SystemExit(f"unknown variants {unknown} for --set {args.set}; choose from {list(variants)}")
    p = load_params("params.yaml", ["compute", "sim", "policy", "rollouts", "scores"])
    sim, rcfg = validate(SimConfig, p["sim"], "sim"), validate(RolloutsConfig, p["rollouts"], "rollouts")
    recorded = Recorded.from_scores(p["scores"])  # what the rollouts stage records per call
    full = EpisodeStore(paths.demos(task), f"collect-demos --task {task}")
    seeds = [ROLLOUT_SEED_BASE["id"] + i for i in range(args.episodes)]
    coverages = [rcfg.success_coverage, *args.thresholds] if task == "pusht" else [rcfg.success_coverage]
    trained: dict[str, tuple[Path, float, float]] = {}
    rows = []
    with tempfile.TemporaryDirectory(prefix="policy-levers-") as tmp:
        keep = args.weights or Path(tmp) / "weights"
        for name in names:
            v = variants[name]
            cfg = validate(PolicyConfig, merged(p["policy"], v.policy), "policy")
            key = training_key(kind, cfg.model_dump(), v.demos, args.seed, full, v.lr_floor, v.image_size)
            if key not in trained:

                def train(v=v, cfg=cfg, name=name):
                    if v.image_size:  # a store of exactly v.demos demos at that size
                        store = sized_demos(
                            task, v.image_size, v.demos or full.n_episodes, Path("params.yaml"), keep, Path(tmp)
                        )
                    else:
                        store = first_demos(full, v.demos, Path(tmp))
                    r = train_policy(
                        store,
                        kind,
                        cfg,
                        seed=args.seed,
                        threads=int(p["compute"]["threads"]),
                        label=name,
                        cameras=cfg.cameras_for(task),
                        action_paths=demo_path_reference(task, store, cfg),
                        lr_floor=v.lr_floor,
                    )
                    return r.policy, r.seconds, r.curve[-1]["loss"]

                trained[key] = trained_weights(keep, key, train)
            wdir, train_s, loss = trained[key]
            vdir = variant_dir(Path(tmp), name, wdir, cfg)
            for cov in coverages:
                r = rcfg.model_copy(update={"success_coverage": cov})
                vsim = sim.model_copy(update={"image_size": v.image_size}) if v.image_size else sim
                spec = make_spec(task, kind, "id", vsim, r, recorded, policy_dir=vdir)
                k, n, roll_s = success(dataclasses.replace(spec, stac_samples=args.samples), seeds, args.workers)
                lo, hi = wilson(k, n)
                rows.append((name, cov, train_s, loss, k, n, lo, hi, roll_s))
                print(f"[{name}] coverage>{cov}: {k}/{n} = {k / n:.2f} [{lo:.2f}, {hi:.2f}], train {train_s:.0f} s, "
                      f"loss {loss:.4f}, rollouts {roll_s:.0f} s", flush=True)  # fmt: skip
    print(
        f"\ntask={task}, policy={kind}, {args.episodes} ID rollouts (seeds {seeds[0]}..{seeds[-1]}), B={args.samples}, "
        f"training seed {args.seed}, {pinned.state()}"
    )
    print(f"| variant | success at | success | 95 % CI | train s | final loss | rollouts s |\n|{'---|' * 7}")
    for name, cov, train_s, loss, k, n, lo, hi, roll_s in rows:
        print(f"| {name} | {cov} | {k / n:.2f} | [{lo:.2f}, {hi:.2f}] | {train_s:.0f} | {loss:.4f} | {roll_s:.0f} |")


if __name__ == "__main__":
    main()
