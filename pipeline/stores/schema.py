"""The tables of every store, in one place: the episode tables of demos, rollouts (monitored
and external ones included) and the rollouts' frames, and the calibration splits' table. A rollout
row keeps null, never -1, for "none"."""

from __future__ import annotations

import polars as pl

DEMO_EPISODES = {"episode_id": pl.Int64, "seed": pl.Int64, "length": pl.Int64, "success": pl.Boolean}
ROLLOUT_EPISODES = {
    "episode_id": pl.Int64,
    "seed": pl.Int64,  # the env reset seed; -1 for external rollouts (not ours to seed)
    "condition": pl.Utf8,
    "length": pl.Int64,
    "success": pl.Boolean,
    "success_step": pl.Int64,  # null for a failure
    "bump_step": pl.Int64,  # the step the shift began (null: none)
    "detected_call": pl.Int64,  # first flagged call of the online monitor (null: none / not monitored)
    "detected_step": pl.Int64,
}
FRAME_EPISODES = {"episode_id": pl.Int64}

ROLES = ("cal_mean", "cal_width", "cal_unused", "test")
# the calibration regimes: ID-only calibration, or per shifted condition (the splits', eval
# tables' and decisions' `regime` column; `regime` in detector.json)
REGIMES = ("id_only", "setting_dependent")
ID_ONLY, SETTING_DEPENDENT = REGIMES
# length: env steps the rollout ran; success_step: the env step of its first success (-1: failure)
SPLIT_SCHEMA = {
    "episode_id": pl.Int64,
    "condition": pl.Utf8,
    "role": pl.Utf8,
    "split_seed": pl.Int64,
    "regime": pl.Utf8,
    "success": pl.Boolean,
    "length": pl.Int64,
    "success_step": pl.Int64,
}


def _none_if_negative(x: int | None) -> int | None:
    return x if x is not None and x >= 0 else None


def rollout_row(
    episode_id: int,
    seed: int,
    condition: str,
    length: int,
    success: bool,
    success_step: int | None = None,
    bump_step: int | None = None,
    detected_call: int | None = None,
    detected_step: int | None = None,
) -> dict:
    """One row of ROLLOUT_EPISODES; -1 (the recorders' "none") becomes null."""
    return {
        "episode_id": episode_id,
        "seed": seed,
        "condition": condition,
        "length": length,
        "success": success,
        "success_step": _none_if_negative(success_step),
        "bump_step": _none_if_negative(bump_step),
        "detected_call": _none_if_negative(detected_call),
        "detected_step": _none_if_negative(detected_step),
    }
