"""Decide a committed study's claims again under today's rules, from the per-seed values its
claims file keeps (`methods.<cond>.<method>.<metric>.per_seed`):

    python -m tools.redecide docs/locks/study-can-bee9b10.claims.json [--out NEW.json] [--margin 0.025]
        [--params params.yaml]

Every interval and verdict rests on the per-seed values alone (t intervals, pipeline/evaluation/
claims.py), so they are recomputed exactly; what needs the rollout-level replicates (P(A > B),
rank shares, the rollout variance component and the "twice the rollouts" power line) cannot be,
and is left out (null). Which detectors are fusions and which of those are combinations (read
against the best single method) the claims file does not say: they come from `fusions` of a
params file (the study's profile: every profile shares the default's), restricted to the
detectors the study ran; a detector neither a method nor a fusion there is refused. Prints the
claims table as `python -m pipeline results` does."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from pipeline.core.errors import PipelineError
from pipeline.core.params import load_params
from pipeline.evaluation.ranking import claimed, control_of, fusions_of, groups, headline
from pipeline.evaluation.study import SEP, Rules, decide_claims
from pipeline.report.claims_section import claims_markdown
from pipeline.scores import REGISTRY

N_FLAT = 10  # replicates per seed, all equal to its value: no rollout-level information


def points_of(setting: dict) -> list[dict]:
    """points[s][(cond, method) key][metric] from a setting's per-seed values."""
    n = setting["n_seeds"]
    out: list[dict] = [{} for _ in range(n)]
    for cond, per_method in setting["methods"].items():
        for method, metrics in per_method.items():
            for metric, summary in metrics.items():
                for s, v in enumerate(summary["per_seed"]):
                    out[s].setdefault(f"{cond}{SEP}{method}", {})[metric] = np.nan if v is None else float(v)
    return out


def detectors_of(ran: list[str], params: dict | None) -> tuple[list[str], tuple[str, ...], tuple[str, ...]]:
    """(detectors in the across-seeds stage's order: params' methods then its fusions, the
    fusions, the combinations) among the detectors a study ran. Without params: the detectors
    outside the method registry are the fusions, and no combination is known."""
    if params is None:
        return ran, tuple(m for m in ran if m not in REGISTRY), ()
    fused = [f for f in fusions_of(params) if f.name in ran]
    order = [m for m in params["methods"] if m in ran] + [f.name for f in fused]
    unknown = sorted(set(ran) - set(order))
    if unknown:
        raise PipelineError(
            f"the study ran {unknown}, which are neither methods nor fusions of the params file: "
            "pass --params with the study's profile"
        )
    combos = tuple(f.name for f in fused if f.style == "combined" or len(f.of or ()) > 2)
    return order, tuple(f.name for f in fused), combos


def redecide(
    claims: dict, margin: float, difference: float = 0.05, max_seeds: int = 50, params: dict | None = None
) -> dict:
    out = {**claims, "rules": {"fpr_margin": margin, "difference": difference, "max_seeds": max_seeds}}
    out["settings"] = {}
    for task, per_policy in claims["settings"].items():
        for policy, setting in per_policy.items():
            points = points_of(setting)
            pools = [{k: {m: np.full(N_FLAT, v) for m, v in per.items()} for k, per in p.items()} for p in points]
            methods, fusions, combinations = detectors_of(list(setting["methods"]["id"]), params)
            scores = [m for m in methods if m in REGISTRY]
            late = claimed(methods, "late")
            rules = Rules(
                alpha=claims["alpha"],
                fpr_margin=margin,
                difference=difference,
                max_seeds=max_seeds,
                control=control_of(methods),
                best=tuple(claimed(methods, "best")),
                late=late[0] if late else None,
                reference=headline(scores),
                groups={"the paper's nine scores": groups(methods, True), "every score here": groups(methods, False)},
                fusions=fusions,
                combinations=combinations,
            )
            new = decide_claims(points, pools, rules, headline(scores), n_boot=200)
            new["prob_improvement"], new["rank_shares"] = None, None  # need the rollout replicates
            for claim in new["claims"]:  # P(combination > best single) as well
                for per in (claim.get("numbers") or {}).get("per_combination", {}).values():
                    per["p_better"] = None
            for pw in new["power"].values():
                pw["rollout_var"] = pw["seed_var"] = pw["seeds_needed_twice_the_rollouts"] = None
            out["settings"].setdefault(task, {})[policy] = new
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("claims", type=Path)
    ap.add_argument("--out", type=Path, default=None, help="write the re-decided claims here")
    ap.add_argument("--margin", type=float, default=0.025, help="claims.fpr_margin")
    ap.add_argument(
        "--params", type=Path, default=Path("params.yaml"), help="its methods and fusions name the detectors"
    )
    args = ap.parse_args()
    params = load_params(args.params, ["methods", "fusions"])
    try:
        new = redecide(json.loads(args.claims.read_text()), args.margin, params=params)
    except PipelineError as e:
        raise SystemExit(f"error: {e}") from None
    if args.out:
        args.out.write_text(json.dumps(new, indent=1, sort_keys=True) + "\n")
    print(claims_markdown(new, f"Re-decided by `python -m tools.redecide {args.claims}` (today's rules)."), end="")


if __name__ == "__main__":
    main()
