"""Files written safely (atomic replacement, report folders that never clobber a user's work)
and the one converter of numpy data to JSON (`to_jsonable`)."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import tempfile
from collections.abc import Mapping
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


def to_jsonable(obj, *, strict: bool = False, where: str = "value"):
    """The one numpy-to-JSON converter of fuzzypdc: plain JSON types, recursively.

    - numpy arrays become (nested) lists, numpy scalars Python ``bool``/``int``/``float``;
    - a non-finite float (``inf``, ``nan``) becomes None, as the ``results.json`` contract says
      (``fuzzypdc/report/results.schema.json``: non-finite numbers are written as null);
    - an object with a ``to_dict()`` method (the frozen result dataclasses) is replaced by what it
      returns; any other dataclass becomes ``{"type": class name, field: value, ...}``;
    - mappings become dicts with string keys, tuples and lists become lists;
    - strings, None and other values pass unchanged (``json.dumps`` refuses what it cannot write).

    Parameters
    ----------
    obj : object
    strict : bool, keyword-only
        For data that must be exact (sweep records): a non-finite float raises
        `FloatingPointError`, a non-string key or a value of another type raises `TypeError`.
    where : str, keyword-only
        Name of ``obj`` in the messages of ``strict`` mode, e.g. ``"result"``.

    Returns
    -------
    object
        Made of dict, list, str, int, float, bool and None only (unless not ``strict`` and an
        unknown type passed through).
    """
    if obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist(), strict=strict, where=where)
    if isinstance(obj, bool | np.bool_):
        return bool(obj)
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        f = float(obj)
        if math.isfinite(f):
            return f
        if strict:
            raise FloatingPointError(f"{where} is {f}; expected a finite number")
        return None
    if isinstance(obj, Mapping):
        out = {}
        for k, v in obj.items():
            if strict and not isinstance(k, str):
                raise TypeError(f"{where}: expected string keys but found {k!r}")
            out[str(k)] = to_jsonable(v, strict=strict, where=f"{where}[{k!r}]")
        return out
    if isinstance(obj, list | tuple):
        return [to_jsonable(v, strict=strict, where=f"{where}[{i}]") for i, v in enumerate(obj)]
    if callable(getattr(obj, "to_dict", None)):
        return to_jsonable(obj.to_dict(), strict=strict, where=where)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        fields = {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)}
        return to_jsonable({"type": type(obj).__name__, **fields}, strict=strict, where=where)
    if strict:
        raise TypeError(
            f"{where}: expected a JSON-able value (number, string, bool, None, list, dict) but "
            f"found {type(obj).__name__}"
        )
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
