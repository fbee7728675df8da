"""Resumable checkpoints of the simulation stages (collect-demos, rollouts, monitor).

Finished work is kept as chunk stores in `.<output name>.partial/` next to the output, valid
for one fingerprint: the stage's inputs (params, policy weights, detector) and the source of
the `pipeline` package, so that neither other params nor edited code ever reuse a chunk.
Every job depends only on its seed, so a resumed run's merged output equals an uninterrupted
run's. Chunks are written atomically and verify themselves (pipeline/stores/episodes.py).
"""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

from pipeline.core.errors import Interrupted

PACKAGE = Path(__file__).resolve().parent


def code_digest() -> str:
    h = hashlib.sha256()
    for f in sorted(PACKAGE.rglob("*.py")):
        h.update(f.relative_to(PACKAGE).as_posix().encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def fingerprint(*parts: str | bytes) -> str:
    h = hashlib.sha256(code_digest().encode())
    for part in parts:
        h.update(part if isinstance(part, bytes) else part.encode())
    return h.hexdigest()[:16]


class Checkpoints:
    """The chunk directory of one output; stale checkpoints (another fingerprint) are dropped."""

    def __init__(self, out: Path, fingerprint: str):
        self.dir = out.parent / f".{out.name}.partial"
        stamp = self.dir / "fingerprint"
        if self.dir.exists() and (not stamp.exists() or stamp.read_text().strip() != fingerprint):
            shutil.rmtree(self.dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        stamp.write_text(fingerprint)

    def chunk(self, i: int) -> Path:
        return self.dir / f"chunk-{i:05d}.zarr"

    def done(self, i: int) -> bool:
        return (self.chunk(i) / "manifest.json").exists()

    def clear(self) -> None:
        shutil.rmtree(self.dir, ignore_errors=True)

    def interrupted(self, what: str) -> Interrupted:
        return Interrupted(
            f"interrupted: {what} checkpointed in {self.dir}; run the same command "
            f"(or dvc repro) again to resume from them"
        )
