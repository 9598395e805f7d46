"""Files written safely: atomic replacement, report folders that never clobber a user's work."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from fuzzypdc.errors import InvalidInputError

__all__ = ["atomic_write_text", "atomic_write_bytes", "write_json", "to_jsonable", "report_dir"]


def atomic_write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file and `os.replace` (all or nothing)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path, text: str) -> Path:
    """Text version of `atomic_write_bytes` (UTF-8)."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def to_jsonable(obj):
    """Convert numpy arrays and scalars (recursively) to JSON types; non-finite floats to None."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        return f if np.isfinite(f) else None
    return obj


def write_json(path, obj) -> Path:
    """Write ``obj`` as indented JSON, atomically, after `to_jsonable`."""
    return atomic_write_text(path, json.dumps(to_jsonable(obj), indent=2, allow_nan=False) + "\n")


@contextmanager
def report_dir(path, *, force: bool = False):
    """Build a report folder in a temporary sibling and move it into place only when complete.

    An existing non-empty folder is refused unless ``force``; with ``force`` the old folder is
    replaced only after the new one is complete, so a failed run leaves the old report intact.

    Yields
    ------
    pathlib.Path
        The temporary folder to write into.
    """
    final = Path(path)
    if final.exists() and not final.is_dir():
        raise InvalidInputError(f"--out: {final} exists and is not a folder; choose another path")
    if final.is_dir() and any(final.iterdir()) and not force:
        raise InvalidInputError(
            f"--out: the folder {final} exists and is not empty; pass --force to replace it "
            f"or choose another --out"
        )
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.tmp-", dir=final.parent))
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    old = None
    if final.exists():
        old = final.with_name(f".{final.name}.old-{os.getpid()}")
        os.replace(final, old)
    os.replace(tmp, final)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
