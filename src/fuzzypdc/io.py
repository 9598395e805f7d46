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


# --------------------------------------------------------------------------------------------
# boundary checks of the command line: output paths before any work, input files readable
# --------------------------------------------------------------------------------------------

__all__ += ["check_output_path", "check_input_file", "stdout_to_stderr"]


def check_output_path(
    path,
    *,
    option: str = "--out",
    kind: str = "file",
    force: bool = False,
    keep: bool = False,
    keep_option: str | None = None,
    protect=(),
    replaces: bool = True,
) -> Path:
    """Refuse at once an output path that the command could not write, or should not.

    Called by every command before its work starts, so that a bad ``--out`` costs nothing.

    Parameters
    ----------
    path : path-like
        The output: a file (``kind="file"``) or a folder (``kind="folder"``).
    option : str, keyword-only
        Name of the option in messages, e.g. ``"--out"`` or ``"--figures"``.
    kind : {"file", "folder"}, keyword-only
        What the command writes at ``path``.
    force : bool, keyword-only
        The user asked to replace an existing output.
    keep : bool, keyword-only
        An existing output is continued, not replaced (``sweep --resume``): it may exist.
    keep_option : str, optional, keyword-only
        The option that sets ``keep`` (``"--resume"``), suggested when the output exists.
    protect : iterable of path-like, keyword-only
        Paths the output must neither be nor contain (the configuration file); the current
        directory is always protected.
    replaces : bool, keyword-only
        The command replaces the output as a whole (a report folder, a file); False for a folder
        that files are only added to (``sweep --figures``), which may then hold anything.

    Returns
    -------
    pathlib.Path
        ``path`` as given.

    Raises
    ------
    InvalidInputError
        The path is empty; it exists (a file where a folder is meant or the other way round, or
        without ``force``/``keep``); it is, or contains, the current directory or a protected
        path; its parent is missing, is not a folder, or is not writable.
    """
    if kind not in ("file", "folder"):
        raise ValueError(f"kind: expected 'file' or 'folder' but found {kind!r}")
    if path is None or str(path).strip() == "":
        raise InvalidInputError(f"{option}: expected a path but found an empty string")
    out = Path(path)
    what = "file" if kind == "file" else "folder"
    resolved = out.resolve()
    protected = (Path.cwd(), *(Path(p) for p in protect if p is not None)) if replaces else ()
    for other in protected:
        other = other.resolve()
        if resolved == other or resolved in other.parents:
            name = "the current directory" if other == Path.cwd().resolve() else str(other)
            raise InvalidInputError(
                f"{option}: {out} is or contains {name}; writing the {what} there would "
                f"delete or overwrite what you have; choose a new {what} such as "
                f"{option} {_suggest(kind)}"
            )
    if out.is_symlink() and not out.exists():
        raise InvalidInputError(f"{option}: {out} is a broken symbolic link; remove it first")
    if out.exists():
        if kind == "file" and out.is_dir():
            raise InvalidInputError(
                f"{option}: {out} is a folder; expected a file path such as {out / 'sweep.jsonl'}"
            )
        if kind == "folder" and not out.is_dir():
            raise InvalidInputError(
                f"{option}: {out} exists and is not a folder; choose another {option}"
            )
        empty_folder = kind == "folder" and not any(out.iterdir())
        if not (force or keep or empty_folder):
            resume = f"{keep_option} to continue it, " if keep_option else ""
            raise InvalidInputError(
                f"{option}: {out} exists; pass {resume}--force to replace it, or choose another "
                f"{option}"
            )
        if not os.access(out, os.W_OK):
            raise InvalidInputError(f"{option}: {out} exists and is not writable")
    parent = out.parent
    if not parent.exists():
        raise InvalidInputError(
            f"{option}: the folder {parent} does not exist; create it first "
            f"(mkdir -p {parent}) or choose another {option}"
        )
    if not parent.is_dir():
        raise InvalidInputError(
            f"{option}: {parent} is a file, not a folder, so {out} cannot be written; "
            f"choose another {option}"
        )
    _check_writable_folder(parent, option=option, out=out)
    return out


def _suggest(kind: str) -> str:
    return "results.jsonl" if kind == "file" else "fuzzypdc-report"


def _check_writable_folder(folder: Path, *, option: str, out: Path) -> None:
    """Create and remove a probe file in ``folder`` (``os.access`` says yes to root everywhere)."""
    try:
        fd, probe = tempfile.mkstemp(prefix=".fuzzypdc-probe-", dir=folder)
    except OSError as exc:
        raise InvalidInputError(
            f"{option}: cannot write {out}: the folder {folder} is not writable "
            f"({exc.strerror or exc}); choose another {option}"
        ) from None
    os.close(fd)
    os.unlink(probe)


def check_input_file(path, *, option: str = "--config", expected: str = "a TOML file") -> Path:
    """Refuse at once an input file that cannot be read as UTF-8 text.

    Parameters
    ----------
    path : path-like
    option : str, keyword-only
        Name of the option in messages.
    expected : str, keyword-only
        What the file should be, in messages.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    ConfigError
        No such file; a folder; unreadable; binary (a NUL byte); not UTF-8 (e.g. Latin-1, with
        the offset of the first bad byte).
    """
    from fuzzypdc.errors import ConfigError

    if path is None or str(path).strip() == "":
        raise ConfigError(f"{option}: expected a path to {expected} but found an empty string")
    p = Path(path)
    if not p.exists():
        raise ConfigError(f"{option}: no file {p}; expected {expected}")
    if p.is_dir():
        raise ConfigError(f"{option}: {p} is a folder; expected {expected}")
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise ConfigError(
            f"{option}: cannot read {p} ({exc.strerror or exc}); check its permissions"
        ) from None
    if b"\x00" in data:
        raise ConfigError(f"{option}: {p} is a binary file (it has NUL bytes); expected {expected}")
    try:
        data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"{option}: {p} is not UTF-8 text (byte 0x{data[exc.start]:02x} at offset "
            f"{exc.start}); expected {expected} in UTF-8: re-save it as UTF-8 "
            "(e.g. iconv -f latin1 -t utf-8)"
        ) from None
    return p


@contextmanager
def stdout_to_stderr(enabled: bool = True):
    """Send everything written to standard output to standard error while the block runs.

    Redirects the process-level descriptor 1 (C libraries such as IPOPT write there, not to
    `sys.stdout`) and `sys.stdout`; both are flushed, C buffers included, and restored on exit,
    so that what is printed afterwards (one JSON document) is alone on standard output.
    """
    import sys

    if not enabled:
        yield
        return
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no descriptor 1 (closed by the caller): nothing to keep clean
        saved = None
    if saved is not None:
        os.dup2(2, 1)
    python_stdout = sys.stdout
    sys.stdout = sys.stderr
    try:
        yield
    finally:
        try:
            sys.stdout.flush()
        finally:
            sys.stdout = python_stdout
            _flush_c_stdout()
            if saved is not None:
                os.dup2(saved, 1)
                os.close(saved)


def _flush_c_stdout() -> None:
    """``fflush(NULL)``: C streams buffered while descriptor 1 was redirected go there now."""
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):  # no C library to flush (not POSIX): nothing buffered
        pass
