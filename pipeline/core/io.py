"""Atomic outputs and guarded reads.

Writes go into a temporary sibling that is then swapped into place, so a killed stage leaves
either the old artifact or the new one, never half of one. Directories are swapped with
Linux's renameat2(RENAME_EXCHANGE), so a concurrent reader never finds the target missing and
two concurrent writers both succeed (the last swap wins). Reads of upstream artifacts go
through `read_json` / `read_parquet` / `load_torch`, which turn a missing or damaged file into
a `PipelineError` naming the file and the stage that rebuilds it, instead of a traceback.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from pipeline.core.errors import PipelineError

_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _libc_renameat2():
    try:
        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return None
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    return fn


_RENAMEAT2 = _libc_renameat2()


def exchange(a: Path, b: Path) -> bool:
    """Atomically swap two existing paths. False where the OS or filesystem cannot (then the
    caller falls back to two renames); raises FileNotFoundError when either is missing."""
    if _RENAMEAT2 is None:
        return False
    rc = _RENAMEAT2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE)
    if rc == 0:
        return True
    err = ctypes.get_errno()
    if err == errno.ENOENT:
        raise FileNotFoundError(err, os.strerror(err), str(b))
    if err in (errno.EINVAL, errno.ENOSYS, errno.EPERM, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _install(tmp: Path, target: Path, trash: Path) -> None:
    """Move `tmp` onto `target`; the replaced artifact (if any) ends up at `trash`."""
    for _ in range(100):
        if tmp.is_file() and not target.is_dir():
            os.replace(tmp, target)  # atomic for files
            return
        try:
            if exchange(tmp, target):
                os.replace(tmp, trash)  # tmp now holds the old artifact
                return
        except FileNotFoundError:
            try:
                os.rename(tmp, target)  # no target yet
                return
            except OSError as exc:  # another writer created it meanwhile: swap with theirs
                if exc.errno not in (errno.ENOTEMPTY, errno.EEXIST, errno.EISDIR, errno.ENOTDIR):
                    raise
                continue
        # no atomic exchange here: two renames (a reader may briefly see no target)
        with contextlib.suppress(FileNotFoundError):
            os.replace(target, trash)
        try:
            os.rename(tmp, target)
            return
        except OSError as exc:
            if exc.errno not in (errno.ENOTEMPTY, errno.EEXIST, errno.EISDIR, errno.ENOTDIR):
                raise
    raise OSError(f"could not install {target}: other writers kept replacing it")


@contextlib.contextmanager
def atomic_path(target: Path | str) -> Iterator[Path]:
    """Yield a temporary path next to `target`; on success swap it onto `target`.

    Works for files and directories. On an exception the temporary path is removed and
    `target` is untouched.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmpdir = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
    tmp = tmpdir / target.name
    try:
        yield tmp
        if not tmp.exists():
            raise RuntimeError(f"atomic write of {target} produced nothing")
        _install(tmp, target, tmpdir / (target.name + ".old"))
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)


def write_text_atomic(target: Path | str, text: str) -> None:
    with atomic_path(target) as tmp:
        tmp.write_text(text)


def damaged(path: Path | str, producer: str, exc: BaseException) -> PipelineError:
    detail = str(exc).splitlines()[0][:200] if str(exc) else ""
    return PipelineError(
        f"cannot read {path} ({type(exc).__name__}{': ' + detail if detail else ''}): "
        f"it is damaged or incomplete; rebuild it with the {producer} stage (dvc repro --force it)"
    )


def require(path: Path | str, producer: str) -> Path:
    path = Path(path)
    if not path.exists():
        raise PipelineError(f"missing input {path} (run the {producer} stage, or dvc repro)")
    return path


def read_json(path: Path | str, producer: str) -> Any:
    try:
        return json.loads(require(path, producer).read_text())
    except PipelineError:
        raise
    except (OSError, ValueError) as exc:
        raise damaged(path, producer, exc) from exc


def read_parquet(path: Path | str, producer: str):
    import polars as pl

    try:
        return pl.read_parquet(require(path, producer))
    except PipelineError:
        raise
    except Exception as exc:  # polars raises several types for a damaged file
        raise damaged(path, producer, exc) from exc


def load_torch(path: Path | str, producer: str) -> Any:
    import torch

    try:
        return torch.load(require(path, producer), weights_only=True)
    except PipelineError:
        raise
    except Exception as exc:  # torch raises RuntimeError, UnpicklingError, EOFError, ...
        raise damaged(path, producer, exc) from exc
