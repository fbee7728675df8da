"""Atomic outputs: write into a temporary sibling, then rename into place.

A killed stage therefore leaves either the old artifact or none, never half of a new one.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from pathlib import Path
from typing import Iterator


@contextlib.contextmanager
def atomic_path(target: Path | str) -> Iterator[Path]:
    """Yield a temporary path next to `target`; on success move it onto `target`.

    Works for files and directories. On an exception the temporary path is removed.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmpdir = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
    tmp = tmpdir / target.name
    try:
        yield tmp
        if not tmp.exists():
            raise RuntimeError(f"atomic write of {target} produced nothing")
        if target.is_dir() and not target.is_symlink():
            old = tmpdir / (target.name + ".old")
            os.replace(target, old)
            os.replace(tmp, target)
        else:
            if target.exists() or target.is_symlink():
                target.unlink()
            os.replace(tmp, target)
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)


def write_text_atomic(target: Path | str, text: str) -> None:
    with atomic_path(target) as tmp:
        tmp.write_text(text)
