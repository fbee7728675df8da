"""The rollouts stage's stores, opened by the stages that read them (split, score, report): one
place names the command that writes a store, for the error a missing or unreadable one raises."""

from __future__ import annotations

from pipeline.core import paths
from pipeline.stores.episodes import EpisodeStore


def open_rollouts(task: str, policy: str, condition: str) -> EpisodeStore:
    """The current training seed's rollouts of `task`-`policy` under `condition`."""
    return EpisodeStore(
        paths.rollouts(task, policy, condition), f"rollouts --task {task} --policy {policy} --condition {condition}"
    )
