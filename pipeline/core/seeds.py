"""Documented, disjoint ranges of env reset seeds, so that no rollout ever replays a demo's
initial state and each condition's episodes are reproducible on their own: episode i of a
condition always starts from seed `ROLLOUT_SEED_BASE[condition] + i`."""

DEMO_SEED_BASE = 0
ROLLOUT_SEED_BASE = {"id": 100_000, "ood": 200_000, "light": 300_000, "object": 400_000}
