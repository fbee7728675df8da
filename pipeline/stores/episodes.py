"""Episode stores: flat zarr v3 arrays plus `meta/episode_ends`, as diffusion_policy's
replay buffer lays them out, and a polars table of per-episode metadata beside them.

Layout of `<name>.zarr/`:
  data/<key>          [N_total, ...] every step (or policy call) of every episode, concatenated
  meta/episode_ends   [E] int64, exclusive end index of each episode
  episodes.parquet    one row per episode (episode_id, seed, ...)
  manifest.json       written last: every file of the store with its size, the episode and
                      step counts; opening a store checks it, so a missing, truncated or
                      unfinished store is an error, never zeros. Chunks carry a CRC32C
                      checksum (zarr's crc32c codec), checked whenever a chunk is decoded.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np
import polars as pl
import zarr
from zarr.codecs import Crc32cCodec, ZstdCodec

from pipeline.core import portable
from pipeline.core.errors import PipelineError
from pipeline.core.io import atomic_path, damaged
from pipeline.stores.schema import FRAME_EPISODES

EPISODES_FILE = "episodes.parquet"
MANIFEST_FILE = "manifest.json"
MANIFEST_VERSION = 1


def _files(path: Path) -> dict[str, int]:
    """Size of every file of the store proper (a nested store such as frames/ has its own)."""
    out = {}
    for sub in ("data", "meta"):
        for f in sorted((path / sub).rglob("*")):
            if f.is_file():
                out[f.relative_to(path).as_posix()] = f.stat().st_size
    for name in ("zarr.json", EPISODES_FILE):
        out[name] = (path / name).stat().st_size
    return out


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
        # which CPU level computed these episodes (pipeline/core/portable.py)
        self.root.attrs.update({"cpu_level": portable.record(), **(attrs or {})})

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
                self.data.create_array(
                    key,
                    shape=(0, *value.shape[1:]),
                    chunks=chunks,
                    dtype=value.dtype,
                    compressors=[ZstdCodec(), Crc32cCodec()],
                )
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

    def extend(self, store: EpisodeStore) -> None:
        """Append every episode of another store (its arrays and table rows), in order."""
        arrays = {k: store.read(k) for k in store.keys}
        for i, row in enumerate(store.episodes.iter_rows(named=True)):
            a, b = store.bounds(i)
            self.add({k: v[a:b] for k, v in arrays.items()}, row)

    def close(self, schema: dict[str, Any] | None = None) -> None:
        ends = np.asarray(self.ends, dtype=np.int64)
        self.meta_group.create_array("episode_ends", data=ends, chunks=(max(len(ends), 1),))
        pl.DataFrame(self.rows, schema=schema).write_parquet(self.path / EPISODES_FILE)
        manifest = {
            "version": MANIFEST_VERSION,
            "n_episodes": len(ends),
            "n_steps": self.n_steps,
            "arrays": sorted(self.data.array_keys()),
            "files": _files(self.path),
        }
        (self.path / MANIFEST_FILE).write_text(json.dumps(manifest, indent=1))


class EpisodeStore:
    """Read side of a store: lazy arrays, episode slicing and the episode table."""

    def __init__(self, path: Path | str, producer: str = "the stage that writes it"):
        self.path = Path(path)
        self.producer = producer
        if not (self.path / "zarr.json").exists():
            raise PipelineError(f"episode store not found: {self.path} (run {producer})")
        manifest = self._verify()
        try:
            self.root = zarr.open_group(str(self.path), mode="r")
            self.episode_ends = np.asarray(self.root["meta/episode_ends"][:], dtype=np.int64)
            self.episodes = pl.read_parquet(self.path / EPISODES_FILE)
        except Exception as exc:  # zarr, numcodecs and polars raise many types on damage
            raise damaged(self.path, producer, exc) from exc
        self.attrs = dict(self.root.attrs)
        ends = self.episode_ends
        if (
            len(ends) != manifest["n_episodes"]
            or (len(ends) and int(ends[-1]) != manifest["n_steps"])
            or len(self.episodes) != len(ends)
            or np.any(np.diff(np.r_[0, ends]) < 0)
        ):
            raise self._broken(
                f"episode_ends ({len(ends)}) and episodes.parquet ({len(self.episodes)} rows) "
                f"disagree with the manifest ({manifest['n_episodes']} episodes)"
            )
        for key in manifest["arrays"]:
            if self.root["data"][key].shape[0] != manifest["n_steps"]:
                raise self._broken(
                    f"array {key!r} has {self.root['data'][key].shape[0]} rows, not {manifest['n_steps']}"
                )

    def _broken(self, what: str) -> PipelineError:
        return PipelineError(
            f"episode store {self.path} is damaged or incomplete: {what}; "
            f"rebuild it ({self.producer}, or dvc repro --force that stage)"
        )

    def _verify(self) -> dict:
        """Check the manifest: every recorded file present with its recorded size, no unrecorded array."""
        mpath = self.path / MANIFEST_FILE
        if not mpath.exists():
            raise self._broken("no manifest.json (the writer never finished, or it predates manifests)")
        try:
            manifest = json.loads(mpath.read_text())
            files = manifest["files"]
        except (ValueError, KeyError, TypeError) as exc:
            raise self._broken(f"unreadable manifest.json ({exc})") from exc
        for name, size in files.items():
            f = self.path / name
            if not f.is_file():
                raise self._broken(f"{name} is missing")
            if f.stat().st_size != size:
                raise self._broken(f"{name} has {f.stat().st_size} bytes, the manifest records {size}")
        extra = sorted(set(_files(self.path)) - set(files))
        if extra:
            raise self._broken(f"files not in the manifest: {', '.join(extra[:3])}")
        return manifest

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

    def read(self, key: str, start: int | None = None, stop: int | None = None) -> np.ndarray:
        """Rows [start, stop) of one array as numpy; a chunk that fails its checksum is an error."""
        arr = self.array(key)
        try:
            return np.asarray(arr[start:stop])
        except Exception as exc:
            raise damaged(self.path / "data" / key, self.producer, exc) from exc

    def bounds(self, i: int) -> tuple[int, int]:
        start = int(self.episode_ends[i - 1]) if i > 0 else 0
        return start, int(self.episode_ends[i])

    def episode(self, i: int, key: str) -> np.ndarray:
        s, e = self.bounds(i)
        return self.read(key, s, e)

    def lengths(self) -> np.ndarray:
        return np.diff(np.concatenate([[0], self.episode_ends]))

    def episode_index(self) -> np.ndarray:
        """Episode position of every flat row."""
        return np.repeat(np.arange(self.n_episodes), self.lengths())


def write_store(
    path: Path,
    episodes: Iterable[tuple[dict[str, np.ndarray], dict[str, Any]]],
    schema: dict[str, Any],
    attrs: dict[str, Any],
    frames: Iterable[tuple[dict[str, np.ndarray], dict[str, Any]]] = (),
) -> None:
    """The one way a store is written: (arrays, row) per episode, atomically, with an optional
    nested `frames/` store (rows of `FRAME_EPISODES`)."""
    with atomic_path(path) as tmp:
        w = EpisodeStoreWriter(tmp, attrs=attrs)
        for arrays, row in episodes:
            w.add(arrays, row)
        w.close(schema=schema)
        fw = None
        for arrays, row in frames:
            fw = fw or EpisodeStoreWriter(tmp / "frames")
            fw.add(arrays, row)
        if fw is not None:
            fw.close(schema=FRAME_EPISODES)


def merge_stores(
    chunks: list[Path],
    out: Path,
    schema: dict[str, Any],
    attrs: dict[str, Any],
    producer: str,
    totals: Callable[[list[EpisodeStore]], dict[str, Any]] | None = None,
) -> EpisodeStore:
    """Checkpoint chunk stores concatenated in order into `out`, atomically, their frames/
    too; `totals(chunk stores)` gives attrs computed from the chunks (e.g. attempt counts)."""
    with atomic_path(out) as tmp:
        w = EpisodeStoreWriter(tmp, attrs=attrs)
        fw = None
        stores = []
        for chunk in chunks:
            stores.append(EpisodeStore(chunk, producer))
            w.extend(stores[-1])
            if (chunk / "frames" / "zarr.json").exists():
                fw = fw or EpisodeStoreWriter(tmp / "frames")
                fw.extend(EpisodeStore(chunk / "frames", producer))
        if totals is not None:
            w.root.attrs.update(totals(stores))
        w.close(schema=schema)
        if fw is not None:
            fw.close(schema=FRAME_EPISODES)
    return EpisodeStore(out, producer)
