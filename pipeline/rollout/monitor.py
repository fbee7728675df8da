"""Worker set-up for monitored rollouts: each worker loads the exported detector next to its
policy and runs it inside the loop. Kept apart from pipeline/rollout/episode.py so that plain
rollouts import no score-method code (and an edit to a method never re-runs them)."""

from __future__ import annotations

from pipeline.detector.fused import load_detector
from pipeline.rollout import episode
from pipeline.rollout.episode import RolloutSpec


def init_monitored_worker(spec: RolloutSpec) -> None:
    episode.init_worker(spec)
    episode.attach_detector(load_detector(spec.monitor_dir, policy=episode.worker_policy()))
