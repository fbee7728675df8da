"""Episode stores: flat zarr v3 arrays plus `meta/episode_ends`, as diffusion_policy's
replay buffer lays them out, and a polars table of per-episode metadata beside them.

Layout of `<name>.zarr/`:
  data/<key>          [N_total, ...] every step (or policy call) of every episode, concatenated
  meta/episode_ends   [E] int64, exclusive end index of each episode
  episodes.parquet    one row per episode (episode_id, seed, ...)
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import polars as pl
import zarr

from pipeline.errors import PipelineError

EPISODES_FILE = "episodes.parquet"


class EpisodeStoreWriter:
    """Append whole episodes to a new store; arrays grow as episodes arrive."""

    def __init__(self, path: Path | str, chunk_len: int = 256, attrs: dict[str, Any] | None = None):
        self.path = Path(path)
        self.root = zarr.open_group(str(self.path), mode="w")
        self.data = self.root.require_group("data")
        self.meta_group = self.root.require_group("meta")
        self.chunk_len = chunk_len
        self.ends: list[int] = []
        self.rows: list[dict[str, Any]] = []
        if attrs:
            self.root.attrs.update(attrs)

    @property
    def n_steps(self) -> int:
        return self.ends[-1] if self.ends else 0

    def add(self, arrays: dict[str, np.ndarray], row: dict[str, Any]) -> None:
        lengths = {k: len(v) for k, v in arrays.items()}
        if len(set(lengths.values())) != 1:
            raise ValueError(f"episode arrays differ in length: {lengths}")
        n = next(iter(lengths.values()))
        start = self.n_steps
        for key, value in arrays.items():
            value = np.asarray(value)
            if key not in self.data:
                if start:
                    raise ValueError(f"array {key!r} appeared after the first episode")
                chunks = (self.chunk_len, *value.shape[1:])
                self.data.create_array(key, shape=(0, *value.shape[1:]), chunks=chunks, dtype=value.dtype)
            arr = self.data[key]
            if arr.shape[1:] != value.shape[1:]:
                raise ValueError(f"{key}: shape {value.shape[1:]} != store {arr.shape[1:]}")
            arr.resize((start + n, *value.shape[1:]))
            if n:
                arr[start : start + n] = value
        missing = set(self.data.array_keys()) - set(arrays)
        if missing:
            raise ValueError(f"episode lacks arrays {sorted(missing)}")
        self.ends.append(start + n)
        self.rows.append(row)

    def close(self, schema: dict[str, Any] | None = None) -> None:
        ends = np.asarray(self.ends, dtype=np.int64)
        self.meta_group.create_array("episode_ends", data=ends, chunks=(max(len(ends), 1),))
        pl.DataFrame(self.rows, schema=schema).write_parquet(self.path / EPISODES_FILE)


class EpisodeStore:
    """Read side of a store: lazy arrays, episode slicing and the episode table."""

    def __init__(self, path: Path | str):
        self.path = Path(path)
        if not (self.path / "zarr.json").exists():
            raise PipelineError(f"episode store not found: {self.path} (run the stage that writes it)")
        self.root = zarr.open_group(str(self.path), mode="r")
        self.episode_ends = np.asarray(self.root["meta/episode_ends"][:], dtype=np.int64)
        self.episodes = pl.read_parquet(self.path / EPISODES_FILE)
        self.attrs = dict(self.root.attrs)

    @property
    def n_episodes(self) -> int:
        return len(self.episode_ends)

    @property
    def keys(self) -> list[str]:
        return sorted(self.root["data"].array_keys())

    def array(self, key: str) -> zarr.Array:
        if key not in self.root["data"]:
            raise PipelineError(f"{self.path} has no array {key!r}; it has {', '.join(self.keys)}")
        return self.root["data"][key]

    def bounds(self, i: int) -> tuple[int, int]:
        start = int(self.episode_ends[i - 1]) if i > 0 else 0
        return start, int(self.episode_ends[i])

    def episode(self, i: int, key: str) -> np.ndarray:
        s, e = self.bounds(i)
        return np.asarray(self.array(key)[s:e])

    def lengths(self) -> np.ndarray:
        return np.diff(np.concatenate([[0], self.episode_ends]))

    def episode_index(self) -> np.ndarray:
        """Episode position of every flat row."""
        return np.repeat(np.arange(self.n_episodes), self.lengths())
