"""Documented, disjoint ranges of env reset seeds, so that no rollout ever replays a demo's
initial state and each condition's episodes are reproducible on their own: episode i of a
condition always starts from seed `ROLLOUT_SEED_BASE[condition] + i`."""

DEMO_SEED_BASE = 0
DEMO_SEEDS_PER_DRAW = 10_000  # demos.seed = k: attempt i starts from DEMO_SEED_BASE + k * 10_000 + i
MAX_DEMO_DRAW = (100_000 - DEMO_SEED_BASE) // DEMO_SEEDS_PER_DRAW - 1  # below the first rollout seed


def demo_seed(draw: int, attempt: int) -> int:
    """The reset seed of demo attempt `attempt` in demo draw `draw` (`demos.seed`). The demos do
    not depend on the training seed (params `seeds`), so training seeds share one demo set."""
    if not 0 <= attempt < DEMO_SEEDS_PER_DRAW:
        raise ValueError(f"demo attempt {attempt} is outside [0, {DEMO_SEEDS_PER_DRAW})")
    return DEMO_SEED_BASE + draw * DEMO_SEEDS_PER_DRAW + attempt


# ood_hard: a second, harsher view shift (Push-T's profile: the full camera bump, which leaves
# too few successes to calibrate on; its `ood` is half of it)
ROLLOUT_SEED_BASE = {"id": 100_000, "ood": 200_000, "light": 300_000, "object": 400_000, "ood_hard": 500_000}


def check_training_seeds(value) -> list[int]:
    """params `seeds`: a non-empty list of distinct non-negative integers (the training seeds)."""
    from pipeline.core.errors import PipelineError

    if not isinstance(value, list) or not value:
        raise PipelineError(f"params seeds must be a non-empty list of training seeds such as [0, 1, 2], got {value!r}")
    bad = [s for s in value if isinstance(s, bool) or not isinstance(s, int) or s < 0]
    if bad:
        raise PipelineError(f"params seeds: every training seed must be a non-negative integer, got {bad[0]!r}")
    if len(set(value)) != len(value):
        dup = next(s for s in value if value.count(s) > 1)
        raise PipelineError(f"params seeds: training seed {dup} is listed twice")
    return list(value)
