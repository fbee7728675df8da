"""Per-step latency of every exported detector's `step` at batch 1, beside the policy's own
`sample` at n=1 and n=256, measured side by side in one run on this machine.

Each method steps through real recorded policy calls (O_t, A_t) of the ID rollouts. STAC's
`step` is the MMD^2 between two batches of B chunks (B = --stac-samples, the paper's 256);
its total cost also includes sampling those B chunks, so a `STAC+sampling` row adds the
policy's sample(n=B) minus sample(n=1). Ratios are to logpZO's median. Prints the table and
keeps a copy in reports/latency.csv (no stage reads it: latency belongs to the machine).

    python benchmarks/latency.py [--task can] [--policy flow] [--calls 300]
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
import polars as pl
import torch

from pipeline.core import paths
from pipeline.core.errors import PipelineError
from pipeline.core.params import load_params
from pipeline.detector.fused import load_detector
from pipeline.policy.model import Policy
from pipeline.scores import METHOD_NAMES
from pipeline.stores.episodes import EpisodeStore


def per_call(fn, calls: int, warmup: int = 5) -> np.ndarray:
    for i in range(warmup):
        fn(i)
    ts = np.empty(calls)
    for i in range(calls):
        t = time.perf_counter()
        fn(i)
        ts[i] = time.perf_counter() - t
    return ts


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--task", default="can")
    ap.add_argument("--policy", default="flow")
    ap.add_argument("--calls", type=int, default=300, help="timed calls per method")
    ap.add_argument("--policy-calls", type=int, default=20, help="timed sample() calls per n")
    ap.add_argument("--stac-samples", type=int, default=256)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--params", default="params.yaml", help="the profile whose fusions are timed too")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    store = EpisodeStore(paths.rollouts(args.task, args.policy, "id"))
    n = min(args.calls + 5, store.array("obs").shape[0])
    obs, act = np.asarray(store.array("obs")[:n]), np.asarray(store.array("action")[:n])
    policy = Policy.load(paths.policy(args.task, args.policy))
    rng = np.random.default_rng(0)
    size = int(EpisodeStore(paths.demos(args.task)).array(f"{policy.cameras[0]}_image").shape[1])
    o = {c: rng.integers(0, 255, (policy.cfg.obs_horizon, size, size, 3), dtype=np.uint8) for c in policy.cameras}
    o["proprio"] = rng.normal(size=(policy.cfg.obs_horizon, policy.proprio_dim)).astype(np.float32)
    gen = torch.Generator().manual_seed(0)
    _, b1 = policy.sample(o, args.stac_samples, generator=gen)
    batches = [b1.numpy(), policy.sample(o, args.stac_samples, generator=gen)[1].numpy()]
    rows = []
    fusions = [f["name"] for f in (load_params(args.params, ["fusions"]).get("fusions") or [])]
    for m in [*METHOD_NAMES, *fusions]:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                det = load_detector(paths.detector(args.task, args.policy, m), policy=policy)
        except PipelineError as exc:
            print(f"skip {m}: {exc}")
            continue
        det.reset()
        ts = per_call(lambda i: det.step(obs[i % n], act[i % n], samples=batches[i % 2]), args.calls)  # noqa: B023
        rows.append(
            {
                "name": m,
                "what": f"detector.step (B={args.stac_samples})"
                if m in ("STAC", "ACE") or m in fusions
                else "detector.step",
                "median_ms": 1000 * float(np.median(ts)),
                "p95_ms": 1000 * float(np.percentile(ts, 95)),
            }
        )
    sample = {}
    for k in (1, args.stac_samples):
        ts = per_call(lambda i: policy.sample(o, k, generator=gen), args.policy_calls, warmup=2)  # noqa: B023
        sample[k] = ts
        rows.append(
            {
                "name": f"policy sample n={k}",
                "what": "Policy.sample",
                "median_ms": 1000 * float(np.median(ts)),
                "p95_ms": 1000 * float(np.percentile(ts, 95)),
            }
        )
    stac = next((r for r in rows if r["name"] == "STAC"), None)
    if stac is not None:
        extra = 1000 * (np.median(sample[args.stac_samples]) - np.median(sample[1]))
        rows.append(
            {
                "name": "STAC+sampling",
                "what": f"step + sample(n={args.stac_samples}) - sample(n=1)",
                "median_ms": stac["median_ms"] + extra,
                "p95_ms": stac["p95_ms"] + extra,
            }
        )
    base = next((r["median_ms"] for r in rows if r["name"] == "logpZO"), float("nan"))
    df = pl.DataFrame(rows).with_columns(
        (pl.col("median_ms") / base).round(1).alias("ratio_to_logpZO"),
        pl.col("median_ms").round(3),
        pl.col("p95_ms").round(3),
    )
    print(f"{args.task}-{args.policy}, {args.threads} thread(s), {args.calls} calls per method")
    with pl.Config(tbl_rows=-1, tbl_width_chars=120, tbl_hide_dataframe_shape=True):
        print(df)
    out = paths.latency()
    out.parent.mkdir(parents=True, exist_ok=True)
    df.write_csv(out)
    print(f"-> {out} (for your records; no stage reads it)")


if __name__ == "__main__":
    main()
