"""One task-policy's results across training seeds, and the paper's claims decided on them, as
a pure function of per-seed inputs (the across-seeds stage reads the files).

Per training seed the inputs are, for every (condition, method): the point values of each
metric on that seed's actual test rollouts (the mean over split seeds, as its eval table
reports) and its rollout-level bootstrap replicates (pipeline/evaluation/bootstrap.py, the same
replicate draws for every method and condition of a seed). Every interval and claim is decided
on the per-seed values (t intervals, pipeline/evaluation/claims.py); `across_seeds.two_level`
(seeds, then one replicate per drawn seed, paired across methods and conditions) gives the
probabilities of improvement and rank shares, and each seed's replicates the rollout variance
component of the power statement.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from pipeline.evaluation import claims as rules
from pipeline.evaluation.across_seeds import (
    prob_improvement,
    rank_shares,
    seeds_needed,
    summarize_seeds,
    t_interval,
    two_level,
)
from pipeline.evaluation.metrics import METRICS

BAL = "balanced_accuracy"
SEP = "\t"  # (condition, method) as one key of the pooled bootstrap
UNIT_INTERVAL = frozenset(METRICS) - {"detection_time"}  # shares and accuracies: intervals clipped to [0, 1]
ONE_SEED = "one training seed: the seed-to-seed spread is unknown, so no interval"


@dataclass(frozen=True)
class Rules:
    """What the claims are decided with, fixed before a study (params `claims`), and which
    methods they are about (read from the methods' attributes by the caller)."""

    alpha: float
    fpr_margin: float = 0.025
    difference: float = 0.05  # the balanced-accuracy difference the power statement is about
    max_seeds: int = 50
    control: str | None = None
    best: tuple[str, ...] = ()
    late: str | None = None
    reference: str | None = None
    groups: dict[str, tuple[list[str], list[str]]] = field(default_factory=dict)  # name -> (learned, post-hoc)
    fusions: tuple[str, ...] = ()  # the detectors that are fusions (the rest are single methods)
    combinations: tuple[
        str, ...
    ] = ()  # combined statistics and fusions of > 2 methods: read against the best single one


def _nan_to_none(x):
    if isinstance(x, dict):
        return {k: _nan_to_none(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_nan_to_none(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return None if not math.isfinite(float(x)) else round(float(x), 6)
    if isinstance(x, np.integer):
        return int(x)
    return x


def _var(x: np.ndarray) -> float:
    """The sample variance of the finite values; NaN (without a warning) below two."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    return float(np.var(x, ddof=1)) if len(x) > 1 else float("nan")


def _split(flat: dict) -> dict:
    out: dict = {}
    for key, per_metric in flat.items():
        cond, method = key.split(SEP)
        out.setdefault(cond, {})[method] = per_metric
    return out


def per_seed_values(points: list[dict]) -> dict:
    """condition -> method -> metric -> [S] per-seed values."""
    out: dict = {}
    for key in points[0]:
        cond, method = key.split(SEP)
        out.setdefault(cond, {})[method] = {k: np.array([p[key][k] for p in points], float) for k in points[0][key]}
    return out


def _difference_power(points: list[dict], pools: list[dict], a: str, b: str, cond: str, r: Rules) -> dict:
    """The paired difference a - b per seed, its variance and its components (seeds; rollouts,
    from each seed's own replicates), and the seeds a t test needs to resolve `r.difference`
    at today's variance and with twice the rollouts per seed."""
    key_a, key_b = f"{cond}{SEP}{a}", f"{cond}{SEP}{b}"
    d = np.array([p[key_a][BAL] - p[key_b][BAL] for p in points], float)
    inner = np.array([_var(pool[key_a][BAL] - pool[key_b][BAL]) for pool in pools])
    rollout_var = float(np.mean(inner[np.isfinite(inner)])) if np.isfinite(inner).any() else float("nan")
    total = _var(d)
    seed_var = max(0.0, total - rollout_var) if np.isfinite(total) else float("nan")
    need = seeds_needed(total, r.difference, max_seeds=r.max_seeds)
    twice = seeds_needed(seed_var + rollout_var / 2, r.difference, max_seeds=r.max_seeds)
    resolvable = lambda n: n if n is not None else f"not resolvable at this variance within {r.max_seeds} seeds"  # noqa: E731
    return {
        "pair": [a, b],
        "difference": float(np.mean(d)),
        "delta": r.difference,
        "var_per_seed": total,
        "seed_var": seed_var,
        "rollout_var": rollout_var,
        "seeds_needed": resolvable(need) if np.isfinite(total) else None,
        "seeds_needed_twice_the_rollouts": resolvable(twice) if np.isfinite(seed_var + rollout_var) else None,
    }


def _summaries(points: list[dict], pools: list[dict]) -> dict:
    """condition -> method -> metric -> SeedSummary fields (t intervals on the per-seed values)."""
    summary: dict = {}
    for key in points[0]:
        cond, method = key.split(SEP)
        summary.setdefault(cond, {})[method] = {
            metric: asdict(
                summarize_seeds(
                    [p[key][metric] for p in points],
                    [_var(pool[key][metric]) for pool in pools],
                    bounds=(0.0, 1.0) if metric in UNIT_INTERVAL else None,
                )
            )
            for metric in points[0][key]
        }
    return summary


def _verdicts(
    per_seed: dict, detectors: dict, r: Rules, headline: str | None, n_seeds: int, pairwise: dict
) -> list[rules.Verdict]:
    """Every claim, in the table's order (the combination claims last, one per condition); with
    one training seed, a claim the t tests could not decide says why."""
    ids = detectors["id"]
    verdicts = [
        rules.fpr_at_most_alpha(per_seed, r.alpha, r.fpr_margin, ids),
        rules.best_of(per_seed, r.best, ids),
        rules.best_method(per_seed, ids, "id"),
    ]
    for name, (learned, post_hoc) in r.groups.items():
        learned, post_hoc = [m for m in learned if m in ids], [m for m in post_hoc if m in ids]
        verdicts.append(
            rules.group_difference(
                per_seed, learned, post_hoc, f"learned scores beat post-hoc ones ({name}; id, group means)"
            )
        )
        verdicts.append(
            rules.best_against_best(
                per_seed, learned, post_hoc, f"the best learned score beats the best post-hoc one ({name}; id)"
            )
        )
    verdicts += [
        rules.beats_control(per_seed, [m for m in ids if m != r.control], r.control),
        rules.best_balanced_accuracy(per_seed, ids, "id"),
        rules.top1_counts(per_seed, ids, list(detectors), headline),
        rules.detects_later(per_seed, r.late or "(none)", r.reference or "(none)")
        if r.late in per_seed["id"] and r.reference in per_seed["id"]
        else rules.Verdict(
            f"{r.late or '(none)'} detects later than {r.reference or '(none)'} (id)",
            "undefined",
            "",
            why="a method was not run",
        ),
    ]
    if "ood" in detectors:
        ood = detectors["ood"]
        verdicts += [
            rules.ood_harder(per_seed, [m for m in ids if m in ood]),
            rules.best_method(per_seed, ood, "ood"),
            rules.beats_control(per_seed, [m for m in ood if m != r.control], r.control, "ood"),
            rules.best_balanced_accuracy(per_seed, ood, "ood"),
        ]
    for c in detectors:
        singles = [m for m in detectors[c] if m not in r.fusions]
        verdicts.append(rules.combination_beats_best(per_seed, r.combinations, singles, c, prob=pairwise[c]))
    for v in verdicts:
        if n_seeds < 2 and v.verdict in ("undecided", "consistent") and not v.why:
            v.verdict, v.why = "undecided", ONE_SEED
    return verdicts


def decide_claims(
    points: list[dict], pools: list[dict], r: Rules, headline: str | None = None, n_boot: int = 2000, seed: int = 0
) -> dict:
    """points[s][(cond, method) key][metric] -> float and pools[s][key][metric] -> [B] for each
    training seed s; returns the summaries (t intervals on the per-seed values), pairwise
    probabilities and rank shares (the two-level bootstrap), power and the claims (JSON-able,
    NaN as None)."""
    n_seeds = len(points)
    reps = _split(two_level(pools, n_boot, np.random.default_rng(seed)))
    summary = _summaries(points, pools)
    per_seed = per_seed_values(points)
    means = {c: {m: per[BAL]["mean"] for m, per in ms.items()} for c, ms in summary.items()}
    detectors = {c: [m for m in summary[c] if m != r.control] for c in summary}
    pairwise = {
        c: {a: {b: prob_improvement(reps[c], a, b, BAL) for b in ds if b != a} for a in ds}
        for c, ds in detectors.items()
    }
    ranks = {c: rank_shares({m: reps[c][m] for m in ds}, BAL) for c, ds in detectors.items()}
    power = {}
    for c, ds in detectors.items():
        ordered = sorted(ds, key=lambda m: -np.nan_to_num(means[c][m], nan=-np.inf))
        if len(ordered) >= 2:
            power[c] = _difference_power(points, pools, ordered[0], ordered[1], c, r)
    verdicts = _verdicts(per_seed, detectors, r, headline, n_seeds, pairwise)
    return _nan_to_none(
        {
            "n_seeds": n_seeds,
            "methods": summary,
            "prob_improvement": pairwise,
            "rank_shares": ranks,
            "power": power,
            "claims": [v.to_dict() for v in verdicts],
        }
    )


def compare_policies(by_policy: dict[str, tuple[list[dict], list[dict]]], method: str, cond: str = "id") -> dict:
    """'`method` detects better with the first policy than with the second': the t interval of
    the per-seed difference in `cond` balanced accuracy between two policies trained with the
    same seeds (training seed s of both shares the demos and the rollouts' reset seeds)."""
    (a, (pts_a, _)), (b, (pts_b, _)) = by_policy.items()
    claim = f"{method} detects better with the {a} policy than with the {b} policy ({cond}, {BAL})"
    key = f"{cond}{SEP}{method}"
    rule = "the 95 % t interval of the per-seed difference between the policies: above 0 supports, below 0 contradicts"
    if len(pts_a) != len(pts_b) or key not in pts_a[0] or key not in pts_b[0]:
        why = "the two policies did not run the same seeds and method"
        return rules.Verdict(claim, "undefined", rule, why=why).to_dict()
    d = np.array([pa[key][BAL] - pb[key][BAL] for pa, pb in zip(pts_a, pts_b)], float)
    lo, hi = t_interval(d)
    verdict = rules.Verdict(
        claim,
        rules.side(lo, hi),
        rule,
        {"difference": float(np.nanmean(d)), "ci": [lo, hi], "groups": {"first": [a], "second": [b]}},
    )
    if len(pts_a) < 2:
        verdict.why = ONE_SEED
    return _nan_to_none(verdict.to_dict())


__all__ = ["SEP", "Rules", "compare_policies", "decide_claims", "per_seed_values"]
