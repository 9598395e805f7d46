"""Files written safely (atomic replacement, report folders that never clobber a user's work)
and the one converter of numpy data to JSON (`to_jsonable`).

Everything written here gets the mode `open` and `os.mkdir` would give it: ``0o666`` (files) or
``0o777`` (folders) less the user's umask, and a replaced file keeps its mode.  Temporaries carry
their writer's pid in their name (``.NAME.tmp-PID-TOKEN``), so that one left behind by a writer
that was killed is removed by the next write to the same path.
"""

from __future__ import annotations

import dataclasses
import errno
import fcntl
import json
import math
import os
import re
import secrets
import shutil
import socket
import time
from collections.abc import Mapping
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from fuzzypdc.errors import InvalidInputError

__all__ = ["atomic_write_text", "atomic_write_bytes", "write_json", "to_jsonable", "report_dir"]

#: Longest wait for the lock of a report folder's swap [s]; it is held for a few renames only.
LOCK_TIMEOUT = 120.0


def atomic_write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file and `os.replace` (all or nothing).

    A new file gets ``0o666`` less the umask and a replaced file keeps its mode, as with `open`.
    The temporary ``.NAME.tmp-PID-TOKEN`` is removed on any exception (KeyboardInterrupt and
    SystemExit included); one left by a killed writer is removed by the next write to ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale_temp_files(path)
    try:
        mode = os.stat(path).st_mode & 0o777
    except FileNotFoundError:
        mode = None
    tmp = None
    try:
        fd, tmp = _create_temp_file(path)
        with os.fdopen(fd, "wb") as fh:
            if mode is not None:
                os.fchmod(fh.fileno(), mode)
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if tmp is not None:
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


# ---------------------------------------------------------------- temporaries and their owners
# Kept above `report_dir` so that functions added at the end of the module do not collide.

#: ``.NAME.tmp-PID-TOKEN`` (a temporary being written) or ``.NAME.old-PID-TOKEN`` (the folder
#: being replaced, for the instant of the swap); the rest of the name after ``.NAME.``.
_TEMP_NAME = re.compile(r"(tmp|old)-(\d+)-([0-9a-f]+)")


def _temp_name(path: Path, kind: str, token: str) -> Path:
    return path.with_name(f".{path.name}.{kind}-{os.getpid()}-{token}")


def _siblings(path: Path):
    """``(kind, pid, token, path)`` of each temporary of ``path`` in its folder."""
    prefix = f".{path.name}."
    try:
        entries = list(os.scandir(path.parent))
    except OSError:
        return []
    out = []
    for entry in entries:
        if entry.name.startswith(prefix):
            m = _TEMP_NAME.fullmatch(entry.name[len(prefix) :])
            if m:
                out.append((m[1], int(m[2]), m[3], Path(entry.path)))
    return out


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # EPERM: a live process of another user
        return True
    return True


def _create_temp_file(path: Path):
    """A new, empty ``.NAME.tmp-PID-TOKEN`` beside ``path``; return ``(fd, name)``."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC
    while True:
        tmp = _temp_name(path, "tmp", secrets.token_hex(4))
        try:
            return os.open(tmp, flags, 0o666), tmp
        except FileExistsError:
            continue


def _remove_stale_temp_files(path: Path) -> None:
    for kind, pid, _token, tmp in _siblings(path):
        if kind == "tmp" and not _pid_alive(pid) and not tmp.is_dir():
            tmp.unlink(missing_ok=True)


def _remove_tree(path: Path) -> None:
    """Remove a folder (or a file or a link standing in its place); never raise."""
    try:
        if path.is_symlink() or not path.is_dir():
            path.unlink(missing_ok=True)
        else:
            shutil.rmtree(path, ignore_errors=True)
    except OSError:
        pass


def _lock_owner(folder: Path):
    """Hold an exclusive `fcntl.flock` on ``folder`` for as long as the returned fd is open.

    The kernel drops the lock when its process dies, however it dies, so a temporary whose lock
    can be taken has no owner left.  None where the file system cannot lock a folder.
    """
    fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    return fd


def _owner_gone(folder: Path, pid: int) -> bool:
    """Whether the writer of the temporary ``folder`` is gone (its lock is free)."""
    try:
        fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
    except FileNotFoundError:
        return False
    except OSError:
        return not _pid_alive(pid)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    except OSError:  # no folder locks on this file system: fall back to the pid
        return not _pid_alive(pid)
    finally:
        os.close(fd)
    return True


_LOCK_LINE = re.compile(rb"\A(\d+ \S+ \S+\n?)?\Z")


def lock_owner_line() -> bytes:
    """What a fuzzypdc lock file holds: ``pid host start-time``."""
    return f"{os.getpid()} {socket.gethostname()} {time.strftime('%Y-%m-%dT%H:%M:%S%z')}\n".encode()


def check_lock_file(fd: int, path: Path, name: str) -> None:
    """Refuse a lock path that holds something else than a fuzzypdc owner line.

    A user's file that happens to be called like the lock is never truncated or deleted.
    """
    head = os.pread(fd, 4097, 0)
    if not _LOCK_LINE.match(head):
        raise InvalidInputError(
            f"{name}: {path} exists and is not a fuzzypdc lock file; fuzzypdc keeps its lock "
            "there while it writes, so move that file away (or choose another output) and run "
            "again"
        )


@contextmanager
def _swap_lock(final: Path, name: str):
    """Hold the lock file ``.NAME.lock`` beside ``final``; the file is gone once released.

    The holder unlinks the file before it lets go; a waiter that then gets the lock of the
    unlinked file sees that the path no longer names its file and starts again.
    """
    lock = final.with_name(f".{final.name}.lock")
    deadline = time.monotonic() + LOCK_TIMEOUT
    pause = 0.001
    while True:
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666)
        except OSError as exc:
            raise _unwritable(name, final.parent, exc) from exc
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            if time.monotonic() > deadline:
                raise InvalidInputError(
                    f"{name}: another run has held {lock} for over {LOCK_TIMEOUT:.0f} s; if no "
                    f"fuzzypdc run writes {final}, delete {lock} and run again"
                ) from None
            time.sleep(pause)
            pause = min(2 * pause, 0.05)
            continue
        except BaseException:
            os.close(fd)
            raise
        try:
            held = os.fstat(fd)
            now = os.stat(lock)
            same = (held.st_dev, held.st_ino) == (now.st_dev, now.st_ino)
        except FileNotFoundError:
            same = False
        except BaseException:
            os.close(fd)
            raise
        if same:
            try:
                check_lock_file(fd, lock, name)
            except BaseException:
                os.close(fd)  # not ours: neither written to nor removed
                raise
            os.ftruncate(fd, 0)
            os.pwrite(fd, lock_owner_line(), 0)
            break
        os.close(fd)
    try:
        yield
    finally:
        try:
            os.unlink(lock)
        except OSError:
            pass
        os.close(fd)


def _clean_stale_report_temps(final: Path) -> None:
    """Remove the temporaries of ``final`` whose writer is gone (call with the swap lock held).

    A writer killed between the two renames of a forced swap leaves ``final`` missing, the old
    report as ``.NAME.old-PID-TOKEN`` and the new one as ``.NAME.tmp-PID-TOKEN``: the old report
    is put back, so nothing the user had is lost.
    """
    temps = _siblings(final)
    tmp_of = {(pid, token): path for kind, pid, token, path in temps if kind == "tmp"}
    gone = {}
    for kind, pid, token, path in temps:
        sibling = tmp_of.get((pid, token))
        if kind == "tmp" or sibling is not None:
            gone[path] = _owner_gone(sibling or path, pid)
        else:
            gone[path] = not _pid_alive(pid)
    if not os.path.lexists(final):
        for kind, pid, token, path in temps:
            if kind == "old" and gone[path] and (pid, token) in tmp_of:
                os.rename(path, final)
                break
    for _kind, _pid, _token, path in temps:
        if gone[path] and os.path.lexists(path):
            _remove_tree(path)


def _unwritable(name: str, folder: Path, exc: OSError) -> InvalidInputError:
    blocking = [p for p in (folder, *folder.parents) if p.exists() and not p.is_dir()]
    if blocking:
        return InvalidInputError(
            f"{name}: cannot create the report folder under {blocking[-1]}, which is a file, not "
            f"a folder; choose another {name}"
        )
    return InvalidInputError(
        f"{name}: cannot write the report folder in {folder} ({exc.strerror or exc}); choose a "
        f"folder you can write to"
    )


def _check_target(final: Path, shown, *, force: bool, name: str) -> None:
    """Refuse a target that is not a folder, or a non-empty folder without ``force``."""
    if os.path.lexists(final) and not final.is_dir():
        raise InvalidInputError(
            f"{name}: {shown} exists and is not a folder; choose another {name}"
        )
    if final.is_dir() and not force:
        try:
            empty = not any(final.iterdir())
        except OSError as exc:
            raise InvalidInputError(
                f"{name}: cannot read the folder {shown} ({exc.strerror or exc}); choose "
                f"another {name}"
            ) from exc
        if not empty:
            raise InvalidInputError(
                f"{name}: the folder {shown} exists and is not empty; pass --force to replace "
                f"it or choose another {name}"
            )
    if force and final.is_dir() and not _is_report_folder(final):
        raise InvalidInputError(
            f"{name}: {shown} is a folder that fuzzypdc did not write (no {REPORT_MARKER} and "
            f"no {' or '.join(_REPORT_FILES)}); --force replaces only fuzzypdc's own report "
            f"folders; move it away or choose another {name}"
        )


#: Every report folder carries this file, so that ``--force`` replaces only folders it wrote.
REPORT_MARKER = ".fuzzypdc-report"
#: What folders written before the marker existed hold (a study report or a comparison).
_REPORT_FILES = ("results.json", "comparison.json")


def _is_report_folder(folder: Path) -> bool:
    try:
        if not any(folder.iterdir()):
            return True
    except OSError:
        return False
    return any((folder / f).is_file() for f in (REPORT_MARKER, *_REPORT_FILES))


def _mark_report(folder: Path) -> None:
    (folder / REPORT_MARKER).write_text(
        "written by fuzzypdc; `--force` replaces this folder as a whole\n", encoding="utf-8"
    )


def _report_target(path, name: str) -> Path:
    """The absolute, resolved report folder; refuse the root and the working folder."""
    final = Path(os.path.realpath(path))
    cwd = Path(os.path.realpath(os.getcwd()))
    if final.parent == final or final == cwd or final in cwd.parents:
        where = "the current folder" if final == cwd else "the current folder or above it"
        raise InvalidInputError(
            f"{name}: {path} is {where}; the report folder replaces its target as a whole, so "
            f"give a new folder such as {name} {Path(path) / 'fuzzypdc-report'}"
        )
    return final


@contextmanager
def report_dir(path, *, force: bool = False, name: str = "--out"):
    """Build a report folder in a temporary sibling and move it into place only when complete.

    An existing non-empty folder is refused (and never touched) unless ``force``; with ``force``
    the old folder is replaced only after the new one is complete, so a failed run leaves the old
    report intact.  Every check runs, and the temporary is created, before the caller's work.

    Safe under concurrency and faults:

    1. The swap runs under an exclusive lock on ``.NAME.lock`` beside the folder (gone once
       released), so N concurrent writers leave exactly one complete folder; without ``force``, a
       writer whose folder was created meanwhile fails with `InvalidInputError`.
    2. The temporary ``.NAME.tmp-PID-TOKEN`` is removed on any exception, KeyboardInterrupt and
       SystemExit included.  Its writer holds a `fcntl.flock` on it, so one left by a killed
       writer (SIGKILL) is recognised and removed on the next run into the same folder.
    3. The folder is created ``0o777`` less the umask, as `os.mkdir` would.

    Parameters
    ----------
    path : path-like
        The report folder; symbolic links are followed (the folder they name is replaced).
    force : bool, keyword-only
        Replace an existing non-empty folder.
    name : str, keyword-only
        Name of ``path`` in the messages (the CLI option).

    Yields
    ------
    pathlib.Path
        The temporary folder to write into.

    Raises
    ------
    InvalidInputError
        ``path`` is not a folder, is non-empty without ``force``, contains the working folder, or
        cannot be written.
    """
    final = _report_target(path, name)
    _check_target(final, path, force=force, name=name)
    try:
        final.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _unwritable(name, final.parent, exc) from exc
    token = secrets.token_hex(4)
    tmp = _temp_name(final, "tmp", token)
    owner = None
    try:
        with _swap_lock(final, name):
            _clean_stale_report_temps(final)
            _check_target(final, path, force=force, name=name)
            try:
                os.mkdir(tmp, 0o777)
            except OSError as exc:
                raise _unwritable(name, final.parent, exc) from exc
            owner = _lock_owner(tmp)
            _mark_report(tmp)
        yield tmp
        with _swap_lock(final, name):
            old = _swap(tmp, final, _temp_name(final, "old", token), path, force=force, name=name)
    except BaseException:
        _remove_tree(tmp)
        raise
    finally:
        if owner is not None:
            os.close(owner)
    if old is not None:
        _remove_tree(old)


def _swap(tmp: Path, final: Path, old: Path, shown, *, force: bool, name: str):
    """Rename ``tmp`` to ``final`` (the old folder to ``old`` first with ``force``).

    Without ``force`` the rename itself refuses a non-empty ``final``, so a folder created
    meanwhile is never touched.  Whatever interrupts the two renames, ``final`` is left holding
    the old or the new report.  Returns ``old`` if the old folder must still be removed.
    """
    moved = False
    try:
        if force and os.path.lexists(final):
            os.rename(final, old)
            moved = True
        os.rename(tmp, final)
    except BaseException as exc:
        if os.path.lexists(old):
            if not os.path.lexists(final):
                os.rename(old, final)
            elif not os.path.lexists(tmp):
                _remove_tree(old)  # interrupted after the swap: the new report is in place
        if isinstance(exc, OSError) and exc.errno in (errno.ENOTEMPTY, errno.EEXIST):
            raise InvalidInputError(
                f"{name}: the folder {shown} was created by another run while this one worked; "
                f"this report was not kept; pass --force to replace it or choose another {name}"
            ) from exc
        if isinstance(exc, OSError) and exc.errno in (errno.ENOTDIR, errno.EISDIR):
            raise InvalidInputError(
                f"{name}: {shown} was replaced by something that is not a folder while this run "
                f"worked; this report was not kept; choose another {name}"
            ) from exc
        raise
    return old if moved else None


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
        folder is always protected.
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
        without ``force``/``keep``); it is, or contains, the current folder or a protected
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
            name = "the current folder" if other == Path.cwd().resolve() else str(other)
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
        if kind == "file" and not out.is_file():
            raise InvalidInputError(
                f"{option}: {out} exists and is not a regular file (a device, a pipe or a "
                f"socket); fuzzypdc never replaces one; choose another {option}"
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
    import tempfile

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
    if not p.is_file():
        raise ConfigError(
            f"{option}: {p} is not a regular file (a pipe, a device or a socket); expected "
            f"{expected}"
        )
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

    if not enabled or sys.stdout is None:  # no standard output at all: nothing to keep clean
        yield
        return
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no descriptor 1 (closed by the caller): nothing to keep clean
        saved = None
    if saved is not None:
        try:
            os.dup2(2, 1)
        except OSError:  # no descriptor 2 either: leave descriptor 1 as it is
            os.close(saved)
            saved = None
    python_stdout = sys.stdout
    sys.stdout = sys.stderr if sys.stderr is not None else open(os.devnull, "w")  # noqa: SIM115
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
