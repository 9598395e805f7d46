"""Parameter sweeps that scale out: a local process pool by default, a Dask cluster when given.

A sweep is a grid or a seeded random sample over named parameters.  Each point is one call of a
*point function* (a design, a batch of simulations, anything that returns a JSON-able dict).
Every finished point is appended at once to a JSON-lines file (flushed and fsynced), so an
interrupted sweep resumes where it stopped and loses no finished point.

Point functions
---------------
A point function takes keyword arguments (the swept parameters and the ``fixed`` ones) and returns
a dict of JSON-able values (numbers, strings, bools, None, lists, dicts; numpy scalars and arrays
are converted).  A raised exception or a non-finite number in the result makes the point an
``"error"`` record; the sweep goes on.  Register one by name::

    from fuzzypdc.study.sweep import register_point

    @register_point("design")
    def design_point(*, v_R_max: float, omega_R_max: float) -> dict:
        ...

or name it in the config by import path, ``point = "mypackage.mymodule:my_function"``, so user
code can be swept without registering.  The function must be defined at module level (it is sent
to worker processes by reference); on a remote Dask cluster its module must be importable on the
workers.  A fuzzypdc module that registers a point adds its name to ``_POINT_PROVIDERS`` so that
the name resolves without the user importing that module first.

Config (TOML), strict keys::

    name = "toy-grid"
    point = "toy"                 # a registered name or "module:function"

    [grid]                        # or [random] with n_samples and seed
    x = [0.0, 0.5, 1.0]
    y = [-1.0, 0.0, 1.0]

    [fixed]                       # constant keyword arguments of every point
    sleep = 0.0

A random sweep replaces ``[grid]`` by ``[random]`` with ``param = [low, high]`` (uniform) and the
top-level keys ``n_samples`` and ``seed``.
"""

from __future__ import annotations

import hashlib
import importlib
import inspect
import itertools
import json
import logging
import math
import multiprocessing
import os
import pickle
import signal
import socket
import sys
import threading
import time
import tomllib
import traceback
import warnings
from collections import deque
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor
from concurrent.futures import wait as _futures_wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fuzzypdc.errors import ConfigError, InfeasibleLMIError, InvalidInputError
from fuzzypdc.io import check_lock_file, lock_owner_line, to_jsonable

__all__ = [
    "SweepSpec",
    "SweepPoint",
    "SweepResult",
    "register_point",
    "registered_points",
    "resolve_point",
    "run_sweep",
    "read_records",
    "toy_point",
]

#: Keys accepted at the top level of a sweep config.
CONFIG_KEYS = ("name", "point", "grid", "random", "n_samples", "seed", "fixed")

#: Keys of one JSON-lines record, in the order they are written.
RECORD_KEYS = ("id", "index", "params", "status", "result", "error", "duration", "worker")

#: Most points a sweep may have: its points and their records are held in memory.  Split a
#: larger study into several sweeps (each with its own output).
MAX_POINTS = 1_000_000

#: Seconds a Dask client tries to reach a scheduler address before the sweep is refused.
SCHEDULER_CONNECT_TIMEOUT = 20.0

#: Lines of traceback kept in an error record (the tail, where the cause is).
TRACEBACK_TAIL_LINES = 25

#: Registered point names -> module whose import registers them.  A fuzzypdc module that
#: registers a point function adds one line here, e.g. ``"design": "fuzzypdc.ts.analysis"``.
_POINT_PROVIDERS: dict[str, str] = {
    "design": "fuzzypdc.study.points",
    "montecarlo": "fuzzypdc.study.points",
}

_REGISTRY: dict[str, Callable[..., dict]] = {}


# --------------------------------------------------------------------------------------------
# Registry
# --------------------------------------------------------------------------------------------


def register_point(name: str) -> Callable[[Callable[..., dict]], Callable[..., dict]]:
    """Register a point function under ``name`` (decorator).

    Parameters
    ----------
    name : str
        The name used as ``point = "<name>"`` in a sweep config.  It may not contain ``":"``
        (reserved for ``module:function`` import paths).

    Returns
    -------
    decorator : callable
        Registers the function and returns it unchanged.

    Raises
    ------
    InvalidInputError
        If ``name`` is empty, contains ``":"``, or is already taken by a different function.
    """
    if not isinstance(name, str) or not name or ":" in name:
        raise InvalidInputError(
            f"register_point: expected a non-empty name without ':' but found {name!r}"
        )

    def decorator(fn: Callable[..., dict]) -> Callable[..., dict]:
        old = _REGISTRY.get(name)
        # Re-importing a module (spawned workers, reloads) registers the same function again.
        if old is not None and _qualified_name(old) != _qualified_name(fn):
            raise InvalidInputError(
                f"register_point: the name {name!r} is already taken by {_qualified_name(old)}; "
                f"choose another name for {_qualified_name(fn)}"
            )
        _REGISTRY[name] = fn
        return fn

    return decorator


def registered_points() -> list[str]:
    """Names of the registered point functions (known providers included), sorted."""
    return sorted(set(_REGISTRY) | set(_POINT_PROVIDERS))


def resolve_point(point: str) -> Callable[..., dict]:
    """Return the point function named ``point``: a registered name or ``"module:function"``.

    Raises
    ------
    ConfigError
        If the name is not registered or the import path does not lead to a callable.
    """
    if ":" in point:
        module_name, _, attr = point.partition(":")
        try:
            module = importlib.import_module(module_name)
        except ImportError as exc:
            raise ConfigError(
                f"point {point!r}: cannot import module {module_name!r} ({exc}); "
                "check the spelling and that the module is on the Python path"
            ) from exc
        fn: Any = module
        for part in attr.split("."):
            fn = getattr(fn, part, None)
        if not callable(fn):
            raise ConfigError(f"point {point!r}: module {module_name!r} has no callable {attr!r}")
        return fn
    if point not in _REGISTRY and point in _POINT_PROVIDERS:
        importlib.import_module(_POINT_PROVIDERS[point])
    if point not in _REGISTRY:
        raise ConfigError(
            f"point {point!r}: not a registered point function; registered: "
            f"{', '.join(registered_points())}; or give an import path 'module:function'"
        )
    return _REGISTRY[point]


# --------------------------------------------------------------------------------------------
# Spec
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SweepPoint:
    """One point of a sweep.

    Attributes
    ----------
    index : int
        Position in the sweep (grid order, last parameter fastest; or sample number).
    id : str
        ``"p<index>-<hash>"``, the hash covering the point function, the parameters and the
        fixed arguments, so that a resume against a changed config is detected.
    params : dict
        The swept parameters of this point.
    """

    index: int
    id: str
    params: dict


@dataclass(frozen=True)
class SweepSpec:
    """What to sweep: a point function over a grid or a seeded random sample.

    Parameters
    ----------
    name : str
        A label for progress bars and summaries.
    point : str
        A registered point-function name (``"toy"``, ...) or ``"module:function"``.
    grid : dict of str to list, optional
        Values of each parameter; the points are the Cartesian product (last key fastest).
    random : dict of str to [low, high], optional
        Uniform ranges; needs ``n_samples`` and ``seed``.  Exactly one of ``grid`` and
        ``random`` is given.
    n_samples : int, optional
        Number of random points.
    seed : int, optional
        Seed of ``numpy.random.default_rng``; the same seed gives the same points, and a larger
        ``n_samples`` with the same seed extends the sample (the first points are unchanged).
    fixed : dict, optional
        Constant keyword arguments passed to every point.
    source : str, keyword-only
        Where the values came from (a file name), used in error messages.

    Raises
    ------
    ConfigError
        On a bad value; the message names the key.
    """

    name: str
    point: str
    grid: dict[str, list] | None = None
    random: dict[str, list[float]] | None = None
    n_samples: int | None = None
    seed: int | None = None
    fixed: dict[str, Any] = field(default_factory=dict)
    source: str = field(default="SweepSpec", kw_only=True, repr=False, compare=False)

    def __post_init__(self) -> None:
        _validate_spec(self, self.source)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, source: str = "<dict>") -> SweepSpec:
        """Build a spec from a mapping with the config keys, refusing unknown keys.

        Parameters
        ----------
        data : mapping
            Keys among ``CONFIG_KEYS``.
        source : str
            Where the mapping came from, for messages (a file name).
        """
        if not isinstance(data, Mapping):
            raise ConfigError(f"{source}: expected a table of sweep keys but found {data!r}")
        unknown = sorted(set(data) - set(CONFIG_KEYS))
        if unknown:
            raise ConfigError(
                f"{source}: unknown key(s) {', '.join(map(repr, unknown))}; "
                f"accepted keys: {', '.join(CONFIG_KEYS)}"
            )
        for key in ("name", "point"):
            if key not in data:
                raise ConfigError(f"{source}: missing required key {key!r}")
        kwargs = {k: data[k] for k in CONFIG_KEYS if k in data}
        return cls(**kwargs, source=source)

    @classmethod
    def from_toml(cls, path: str | os.PathLike) -> SweepSpec:
        """Read a sweep config from a TOML file (see the module docstring for the format).

        Raises
        ------
        ConfigError
            If the file cannot be read or parsed, has an unknown key or a bad value; the message
            names the file and the key.
        """
        path = Path(path)
        try:
            with path.open("rb") as fh:
                data = tomllib.load(fh)
        except OSError as exc:
            raise ConfigError(f"{path}: cannot read the sweep config ({exc})") from exc
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"{path}: not valid TOML ({exc})") from exc
        except UnicodeDecodeError as exc:
            raise ConfigError(
                f"{path}: not a UTF-8 text file ({exc.reason} at byte {exc.start}); a sweep "
                "config is TOML, which is UTF-8: save it as UTF-8"
            ) from exc
        return cls.from_dict(data, source=str(path))

    @property
    def parameters(self) -> list[str]:
        """Names of the swept parameters, in config order."""
        return list((self.grid if self.grid is not None else self.random) or {})

    def points(self) -> list[SweepPoint]:
        """All points of the sweep, with stable ids."""
        if self.grid is not None:
            names = list(self.grid)
            combos: Iterable[tuple] = itertools.product(*(self.grid[n] for n in names))
            params_list = [dict(zip(names, combo)) for combo in combos]
        else:
            assert self.random is not None and self.n_samples is not None  # validated
            names = list(self.random)
            low = np.array([self.random[n][0] for n in names], dtype=float)
            high = np.array([self.random[n][1] for n in names], dtype=float)
            rng = np.random.default_rng(self.seed)
            values = rng.uniform(low, high, size=(self.n_samples, len(names)))
            params_list = [{n: float(v) for n, v in zip(names, row)} for row in values]
        return [
            SweepPoint(index=i, id=self._point_id(i, params), params=params)
            for i, params in enumerate(params_list)
        ]

    def _point_id(self, index: int, params: dict) -> str:
        payload = json.dumps(
            {"point": self.point, "params": params, "fixed": self.fixed},
            sort_keys=True,
            separators=(",", ":"),
        )
        digest = hashlib.sha256(payload.encode()).hexdigest()[:12]
        return f"p{index:05d}-{digest}"


# --------------------------------------------------------------------------------------------
# Result
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SweepResult:
    """The records of a sweep and how the run went.

    Attributes
    ----------
    records : list of dict
        One record per point (the latest one when a point was rerun), sorted by ``index``.  Keys:
        ``id, index, params, status ("ok" or "error"), result (dict or None), error (None or
        {"type", "message", "traceback"}), duration [s], worker ("host:pid" or None)``.
    n_points : int
        Points of the sweep.
    n_ok, n_failed : int
        Records with status ``"ok"`` / ``"error"`` (resumed ones included).
    n_run : int
        Points computed by this call.
    n_skipped : int
        Points found finished in the output file and not recomputed.
    n_remaining : int
        Points not run (``max_points`` reached).
    elapsed : float  [s]
        Wall time of this call, pool or cluster start-up included.
    points_per_second : float  [1/s]
        ``n_run / elapsed``.
    out_path : Path
        The JSON-lines file.
    backend : str
        ``"pool"``, ``"dask-local"`` or the scheduler address.
    """

    records: list[dict]
    n_points: int
    n_ok: int
    n_failed: int
    n_run: int
    n_skipped: int
    n_remaining: int
    elapsed: float
    points_per_second: float
    out_path: Path
    backend: str

    @property
    def success(self) -> bool:
        """True when every point is done and none failed."""
        return self.n_failed == 0 and self.n_remaining == 0

    def to_table(self) -> dict[str, list]:
        """Column-oriented table: ``id, index, status``, one column per parameter, one per
        result key (None where missing), ``error_type, error_message, duration, worker``.

        ``pandas.DataFrame(result.to_table())`` gives a data frame.
        """
        return records_to_table(self.records)

    def summary(self) -> dict[str, Any]:
        """A JSON-able summary (what ``fuzzypdc sweep --json`` prints)."""
        errors: dict[str, int] = {}
        for rec in self.records:
            if rec["status"] == "error":
                errors[rec["error"]["type"]] = errors.get(rec["error"]["type"], 0) + 1
        return {
            "out": str(self.out_path),
            "backend": self.backend,
            "n_points": self.n_points,
            "n_ok": self.n_ok,
            "n_failed": self.n_failed,
            "n_run": self.n_run,
            "n_skipped": self.n_skipped,
            "n_remaining": self.n_remaining,
            "elapsed": self.elapsed,
            "points_per_second": self.points_per_second,
            "errors": errors,
        }


def records_to_table(records: Sequence[dict]) -> dict[str, list]:
    """Column-oriented table of sweep records (see `SweepResult.to_table`)."""
    param_keys: dict[str, None] = {}
    result_keys: dict[str, None] = {}
    for rec in records:
        param_keys.update(dict.fromkeys(rec["params"]))
        result_keys.update(dict.fromkeys(rec.get("result") or {}))
    table: dict[str, list] = {"id": [], "index": [], "status": []}
    table.update({k: [] for k in param_keys})
    table.update({k: [] for k in result_keys if k not in table})
    for extra in ("error_type", "error_message", "duration", "worker"):
        table[extra] = []
    for rec in records:
        result = rec.get("result") or {}
        error = rec.get("error") or {}
        table["id"].append(rec["id"])
        table["index"].append(rec["index"])
        table["status"].append(rec["status"])
        for k in param_keys:
            table[k].append(rec["params"].get(k))
        for k in result_keys:
            if k not in param_keys:
                table[k].append(result.get(k))
        table["error_type"].append(error.get("type"))
        table["error_message"].append(error.get("message"))
        table["duration"].append(rec.get("duration"))
        table["worker"].append(rec.get("worker"))
    return table


# --------------------------------------------------------------------------------------------
# Running
# --------------------------------------------------------------------------------------------


def run_sweep(
    spec: SweepSpec,
    out_path: str | os.PathLike,
    *,
    scheduler: str | None = None,
    n_workers: int | None = None,
    resume: bool = False,
    force: bool = False,
    retry_failed: bool = False,
    retries: int = 2,
    max_points: int | None = None,
    progress: bool = True,
    wait: bool = False,
) -> SweepResult:
    """Run a sweep, appending one JSON-lines record per finished point to ``out_path``.

    Parameters
    ----------
    spec : SweepSpec
        What to sweep.
    out_path : path
        The JSON-lines output.  An existing file is never overwritten unless ``force``.
    scheduler : None, "local" or str
        None: a local process pool (``forkserver`` processes where available, else ``spawn``;
        never ``fork``).  ``"local"``: start a
        ``dask.distributed.LocalCluster`` on 127.0.0.1.  ``"tcp://HOST:PORT"`` (any
        ``scheme://`` address): connect a ``dask.distributed.Client`` to that scheduler.
    n_workers : int, optional
        Worker processes of the pool or the LocalCluster; default all cores.  Not allowed with
        a scheduler address (the cluster decides).
    resume : bool
        Read the existing records (a truncated last line from a crash is dropped, with a
        warning), skip the finished points, run the rest.
    force : bool
        Overwrite an existing output (its records are lost).
    retry_failed : bool
        With ``resume``, run again the points whose record is an error; the new record is
        appended and wins.
    retries : int
        Local pool: a point whose worker process died is run again, alone, up to ``retries``
        times before it is recorded as ``"WorkerDied"``; points that were running on the other
        workers at that moment are cut off and run again too (see `_execute`).  Dask: the
        ``retries`` of ``Client.submit`` and, for ``"local"``, the scheduler's
        ``allowed-failures`` (a remote scheduler uses its own setting).
    max_points : int, optional
        Run at most this many new points, then stop (the rest is left for a resume).
    progress : bool
        Show a tqdm progress bar (points done, failed, rate) on stderr.
    wait : bool
        When another sweep is writing ``out_path``: False refuses at once
        (`InvalidInputError` naming the file and the process holding it), True waits until it
        is done (saying so on stderr when ``progress``), then goes on as if started then.

    Returns
    -------
    SweepResult

    Raises
    ------
    ConfigError
        If the point function is unknown or does not take the swept/fixed parameters.
    InvalidInputError
        If the output exists without ``resume`` or ``force``, is not a sweep record file, holds
        records of another sweep, is being written by another sweep (without ``wait``), or an
        option is bad.

    Notes
    -----
    The output is owned while the sweep runs: an exclusive ``flock`` on the sibling file
    ``<out_path>.lock`` is taken before any work and removed at the end, so two sweeps never
    write one file.  A file that is not a sweep record file is never modified, whatever the
    options: every line must be a record, the last one may be torn only if it has no newline.
    The output is created (or, with ``force``, replaced) when the first record arrives, so a
    sweep that stops before computing a point leaves no file behind.
    """
    start = time.perf_counter()
    out_path = Path(out_path)
    _check_run_options(scheduler, n_workers, resume, force, retries, max_points, wait)
    _check_out_path(out_path)
    if scheduler is None:
        _start_forkserver(_point_module(spec.point))
    lock = _OutputLock(out_path, wait=wait, on_wait=_say if progress else _quiet)
    try:
        with lock:
            fn = resolve_point(spec.point)
            all_points = spec.points()
            _check_point_signature(fn, spec, all_points[0])
            _check_picklable(fn, spec.point)
            previous, plan = _prepare_output(out_path, spec, all_points, resume=resume, force=force)
            n_todo, n_remaining, new_records = _run_points(
                spec,
                fn,
                all_points,
                previous,
                out_path,
                plan,
                scheduler=scheduler,
                n_workers=n_workers,
                retry_failed=retry_failed,
                retries=retries,
                max_points=max_points,
                progress=progress,
            )
    finally:
        if not out_path.exists():  # nothing written: no directory of ours left behind either
            lock.remove_created_dirs()

    elapsed = time.perf_counter() - start
    merged = {**previous, **new_records}
    records = sorted(merged.values(), key=lambda r: r["index"])
    n_ok = sum(r["status"] == "ok" for r in records)
    return SweepResult(
        records=records,
        n_points=len(all_points),
        n_ok=n_ok,
        n_failed=len(records) - n_ok,
        n_run=len(new_records),
        n_skipped=len(all_points) - n_todo - n_remaining,
        n_remaining=n_remaining,
        elapsed=elapsed,
        points_per_second=len(new_records) / elapsed if elapsed > 0 else 0.0,
        out_path=out_path,
        backend=_backend_name(scheduler),
    )


def _run_points(
    spec,
    fn,
    all_points,
    previous,
    out_path,
    plan,
    *,
    scheduler,
    n_workers,
    retry_failed,
    retries,
    max_points,
    progress,
) -> tuple[int, int, dict[str, dict]]:
    """Run the points not finished in ``previous``; return (to do, left over, new records)."""
    finished = {pid for pid, rec in previous.items() if rec["status"] == "ok" or not retry_failed}
    todo = [p for p in all_points if p.id not in finished]
    n_remaining = 0
    if max_points is not None and len(todo) > max_points:
        n_remaining = len(todo) - max_points
        todo = todo[:max_points]
    new_records: dict[str, dict] = {}
    if not todo:
        return 0, n_remaining, new_records
    with (
        _RecordWriter(out_path, plan) as writer,
        _Progress(spec.name, len(todo), enabled=progress) as bar,
    ):

        def emit(record: dict) -> None:
            writer.write(record)
            new_records[record["id"]] = record
            bar.update(record["status"] == "ok")

        backend = _make_backend(scheduler, n_workers, retries, preload=fn.__module__)
        try:
            _execute(backend, fn, spec.fixed, todo, emit, retries=retries)
        except BaseException:
            backend.close(abort=True)
            raise
        backend.close()
    return len(todo), n_remaining, new_records


def _backend_name(scheduler: str | None) -> str:
    if scheduler is None:
        return "pool"
    return "dask-local" if scheduler == "local" else scheduler


def _say(message: str) -> None:
    print(f"fuzzypdc sweep: {message}", file=sys.stderr, flush=True)


def _quiet(message: str) -> None:
    pass


def read_records(path: str | os.PathLike) -> list[dict]:
    """Read the records of a sweep output, the latest per id, sorted by index.

    A truncated last line (a crash while writing) is ignored; a bad line elsewhere raises
    `InvalidInputError` naming the file and the line.
    """
    records, _ = _read_jsonl(Path(path))
    latest: dict[str, dict] = {}
    for rec in records:
        latest[rec["id"]] = rec
    return sorted(latest.values(), key=lambda r: r["index"])


# --------------------------------------------------------------------------------------------
# Built-in point
# --------------------------------------------------------------------------------------------


@register_point("toy")
def toy_point(
    *,
    x: float,
    y: float = 0.0,
    fail_above: float | None = None,
    nonfinite_above: float | None = None,
    die_at: float | None = None,
    die_times: int = 1,
    die_when_blocked: bool = False,
    block_above: float | None = None,
    block_times: int | None = None,
    gate: str | None = None,
    gate_timeout: float = 60.0,
    marker_dir: str | None = None,
    sleep: float = 0.0,
) -> dict:
    """A synthetic point with a closed form, for tests, examples and timing the engine.

    It mimics a design: feasible inside the unit disc, ``x**2 + y**2 <= 1``, with the "decay
    rate" ``1 - sqrt(x**2 + y**2)`` there (None outside).  The other options stage failures and
    schedules for tests, with files as the only shared state (the points run in other processes).

    Parameters
    ----------
    x, y : float
        The point.
    fail_above : float, optional
        Raise `InfeasibleLMIError` when ``x > fail_above`` (a failing point).
    nonfinite_above : float, optional
        Return a NaN when ``x > nonfinite_above`` (a non-finite result, recorded as an error).
    die_at : float, optional
        When ``x == die_at``, kill the worker process (``os._exit``) on the first ``die_times``
        executions; files ``died-...`` in ``marker_dir`` count them, so a later run succeeds.
    die_times : int
        See ``die_at``.
    die_when_blocked : bool
        With ``die_at``: before dying, wait until a point with the same ``y`` is blocked at the
        gate (its ``blocked-...`` file is in ``marker_dir``), so that the death is known to
        overlap a point running on another worker.
    block_above : float, optional
        When ``x > block_above``, wait until the file ``gate`` exists before computing; only on
        the first ``block_times`` executions if given (counted by files
        ``blocked-<x>_<y>-<pid>-<n>`` in ``marker_dir``, written when the wait starts).
    block_times : int, optional
        See ``block_above``; None blocks every execution.
    gate : str, optional
        Path of the gate file that ``block_above`` waits for.
    gate_timeout : float  [s]
        Longest wait for the gate (or, with ``die_when_blocked``, for a blocked point); then
        `TimeoutError`, so that a staged schedule that did not happen fails instead of hanging.
    marker_dir : str, optional
        Write one file ``ran-<x>_<y>-<pid>-<ns>`` per execution (to count executions).
    sleep : float  [s]
        Wait this long first (a slow point).

    Returns
    -------
    dict
        ``value = x**2 + y``, ``feasible`` (bool), ``decay_rate`` (float or None).
    """
    if sleep > 0:
        time.sleep(sleep)
    needs_markers = (die_at is not None) or (block_above is not None and block_times is not None)
    if needs_markers and marker_dir is None:
        raise InvalidInputError(
            "toy: die_at and block_times count executions in files; expected a marker_dir but "
            "found None"
        )
    if die_at is not None and x == die_at:
        stem = f"died-{x!r}_{y!r}"
        n_died = sum(1 for _ in Path(marker_dir).glob(f"{stem}-*"))
        if n_died < die_times:
            if die_when_blocked:
                pattern = f"blocked-*_{y!r}-*"
                _wait_until(
                    lambda: any(Path(marker_dir).glob(pattern)),
                    gate_timeout,
                    f"a point with y={y!r} blocked at the gate ({marker_dir}/{pattern})",
                )
            (Path(marker_dir) / f"{stem}-{n_died}").touch()
            os._exit(3)
    if block_above is not None and x > block_above:
        if gate is None:
            raise InvalidInputError("toy: block_above needs the path of a gate file; found None")
        stem = f"blocked-{x!r}_{y!r}"
        n_blocked = 0 if marker_dir is None else sum(1 for _ in Path(marker_dir).glob(f"{stem}-*"))
        if block_times is None or n_blocked < block_times:
            if marker_dir is not None:
                (Path(marker_dir) / f"{stem}-{os.getpid()}-{n_blocked}").touch()
            _wait_until(lambda: Path(gate).exists(), gate_timeout, f"the gate file {gate}")
    if marker_dir is not None:
        (Path(marker_dir) / f"ran-{x!r}_{y!r}-{os.getpid()}-{time.time_ns()}").touch()
    if fail_above is not None and x > fail_above:
        raise InfeasibleLMIError(f"toy: infeasible for x={x!r} > fail_above={fail_above!r}")
    radius = math.hypot(x, y)
    feasible = radius <= 1.0
    value = math.nan if nonfinite_above is not None and x > nonfinite_above else x * x + y
    return {"value": value, "feasible": feasible, "decay_rate": 1.0 - radius if feasible else None}


def _wait_until(condition: Callable[[], bool], timeout: float, what: str) -> None:
    """Poll ``condition`` every few milliseconds for at most ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise TimeoutError(
                f"toy: waited {timeout:g} s for {what} and it did not come; the staged schedule "
                "did not happen (create it, or raise gate_timeout)"
            )
        time.sleep(0.005)


# --------------------------------------------------------------------------------------------
# Private helpers: validation
# --------------------------------------------------------------------------------------------


def _qualified_name(fn: Callable) -> str:
    return f"{getattr(fn, '__module__', '?')}.{getattr(fn, '__qualname__', repr(fn))}"


def _validate_spec(spec: SweepSpec, source: str) -> None:
    def bad(key: str, expected: str, found: Any) -> ConfigError:
        return ConfigError(f"{source}: {key}: expected {expected} but found {found!r}")

    if not isinstance(spec.name, str) or not spec.name:
        raise bad("name", "a non-empty string", spec.name)
    if not isinstance(spec.point, str) or not spec.point:
        raise bad("point", "a point-function name or 'module:function'", spec.point)
    if (spec.grid is None) == (spec.random is None):
        raise ConfigError(
            f"{source}: expected exactly one of the tables 'grid' and 'random' but found "
            f"{'both' if spec.grid is not None else 'neither'}"
        )
    if not isinstance(spec.fixed, Mapping):
        raise bad("fixed", "a table of constant arguments", spec.fixed)
    for k, v in spec.fixed.items():
        _check_json_value(source, f"fixed.{k}", v)
    object.__setattr__(spec, "fixed", dict(spec.fixed))
    if spec.grid is not None:
        _validate_grid(spec, source, bad)
    else:
        _validate_random(spec, source, bad)
    clash = sorted(set(spec.parameters) & set(spec.fixed))
    if clash:
        raise ConfigError(
            f"{source}: parameter(s) {', '.join(map(repr, clash))} both swept and fixed; "
            "keep each in one table"
        )


def _validate_grid(spec: SweepSpec, source: str, bad: Callable) -> None:
    if not isinstance(spec.grid, Mapping) or not spec.grid:
        raise bad("grid", "a non-empty table of parameter = [values]", spec.grid)
    for key in ("n_samples", "seed"):
        if getattr(spec, key) is not None:
            raise ConfigError(f"{source}: {key}: only for a 'random' sweep, not with 'grid'")
    grid: dict[str, list] = {}
    for name, values in spec.grid.items():
        _check_param_name(source, "grid", name)
        if not isinstance(values, list | tuple) or len(values) == 0:
            raise bad(f"grid.{name}", "a non-empty list of values", values)
        for v in values:
            _check_json_value(source, f"grid.{name}", v)
        grid[name] = list(values)
    n_points = math.prod(len(v) for v in grid.values())
    if n_points > MAX_POINTS:
        sizes = " x ".join(f"{len(v)} ({k})" for k, v in grid.items())
        raise ConfigError(
            f"{source}: grid: {sizes} = {n_points} points, more than the {MAX_POINTS} a sweep "
            "holds; expected fewer values, or split the grid into several sweeps"
        )
    object.__setattr__(spec, "grid", grid)


def _validate_random(spec: SweepSpec, source: str, bad: Callable) -> None:
    if not isinstance(spec.random, Mapping) or not spec.random:
        raise bad("random", "a non-empty table of parameter = [low, high]", spec.random)
    ranges: dict[str, list[float]] = {}
    for name, bounds in spec.random.items():
        _check_param_name(source, "random", name)
        ok = (
            isinstance(bounds, list | tuple)
            and len(bounds) == 2
            and all(_is_number(b) and math.isfinite(b) for b in bounds)
            and bounds[0] < bounds[1]
        )
        if not ok:
            raise bad(f"random.{name}", "[low, high] with finite numbers low < high", bounds)
        ranges[name] = [float(bounds[0]), float(bounds[1])]
    object.__setattr__(spec, "random", ranges)
    if spec.n_samples is None or not _is_int(spec.n_samples) or spec.n_samples < 1:
        raise bad("n_samples", "a positive integer (random sweeps need it)", spec.n_samples)
    if spec.n_samples > MAX_POINTS:
        raise bad(
            "n_samples", f"at most {MAX_POINTS} (split larger samples into sweeps)", spec.n_samples
        )
    if spec.seed is None or not _is_int(spec.seed) or spec.seed < 0:
        raise bad("seed", "an integer >= 0 (random sweeps are seeded, e.g. seed = 0)", spec.seed)


def _check_param_name(source: str, table: str, name: Any) -> None:
    if not isinstance(name, str) or not name.isidentifier():
        raise ConfigError(
            f"{source}: {table}: parameter names become keyword arguments; expected a Python "
            f"identifier but found {name!r}"
        )


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _check_json_value(source: str, key: str, value: Any) -> None:
    try:
        json.dumps(value, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ConfigError(
            f"{source}: {key}: expected numbers, strings, booleans, lists or tables "
            f"(finite, JSON-able) but found {value!r}"
        ) from exc


def _check_run_options(scheduler, n_workers, resume, force, retries, max_points, wait) -> None:
    if scheduler is not None and (
        not isinstance(scheduler, str) or (scheduler != "local" and "://" not in scheduler)
    ):
        raise InvalidInputError(
            f"scheduler: expected None (local pool), 'local' (a Dask LocalCluster) or an "
            f"address like 'tcp://HOST:PORT' but found {scheduler!r}"
        )
    if n_workers is not None:
        most = _max_workers()
        if not _is_int(n_workers) or not 1 <= n_workers <= most:
            raise InvalidInputError(
                f"n_workers: expected an integer from 1 to {most} (worker processes on this "
                f"machine of {os.cpu_count() or 1} cores) but found {n_workers!r}"
            )
        if scheduler not in (None, "local"):
            raise InvalidInputError(
                f"n_workers: the cluster at {scheduler} has its own workers; drop n_workers "
                "(it applies to the local pool and to scheduler='local')"
            )
    if resume and force:
        raise InvalidInputError(
            "resume and force: expected at most one (resume keeps the records, force drops them)"
        )
    if not _is_int(retries) or retries < 0:
        raise InvalidInputError(f"retries: expected an integer >= 0 but found {retries!r}")
    if max_points is not None and (not _is_int(max_points) or max_points < 0):
        raise InvalidInputError(f"max_points: expected an integer >= 0 but found {max_points!r}")
    if not isinstance(wait, bool):
        raise InvalidInputError(f"wait: expected True or False but found {wait!r}")


def _max_workers() -> int:
    """Most local worker processes: a few per core (points that wait), never thousands."""
    return max(64, 8 * (os.cpu_count() or 1))


def _check_point_signature(fn: Callable, spec: SweepSpec, sample: SweepPoint) -> None:
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):
        return  # builtins without a signature: let the call decide
    try:
        sig.bind(**spec.fixed, **sample.params)
    except TypeError as exc:
        accepted = ", ".join(
            p.name
            for p in sig.parameters.values()
            if p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD)
        )
        raise ConfigError(
            f"point {spec.point!r}: the swept and fixed parameters do not fit its signature "
            f"({exc}); it accepts: {accepted}"
        ) from exc


def _check_picklable(fn: Callable, point: str) -> None:
    try:
        pickle.dumps(fn)
    except Exception as exc:  # pickle raises several types
        raise InvalidInputError(
            f"point {point!r}: the function cannot be sent to worker processes ({exc}); define "
            "it at module level in an importable module"
        ) from exc


# --------------------------------------------------------------------------------------------
# Private helpers: output file
# --------------------------------------------------------------------------------------------

#: How every record line starts (`_RecordWriter` writes the keys in `RECORD_KEYS` order); a
#: last line without its newline is a torn write only if it is a prefix of such a line.
_RECORD_LINE_START = b'{"id": "'

#: Statuses a record can have.
_STATUSES = ("ok", "error")


def _check_out_path(out_path: Path) -> None:
    """Refuse an output that cannot be a sweep's JSON-lines file, before any work."""
    if out_path.is_dir():
        raise InvalidInputError(
            f"{out_path}: is a directory; expected the path of the sweep's JSON-lines file, "
            f"for example {out_path / 'sweep.jsonl'}"
        )
    if out_path.exists() and not out_path.is_file():
        raise InvalidInputError(
            f"{out_path}: is not a regular file (a device, a socket or a pipe); expected the "
            "path of the sweep's JSON-lines file; choose another output"
        )
    for parent in out_path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise InvalidInputError(
                    f"{out_path}: {parent} is a file, not a directory; choose an output in a "
                    "directory"
                )
            break
    if out_path.exists() and not os.access(out_path, os.W_OK):
        raise InvalidInputError(
            f"{out_path}: is not writable; change its permissions or choose another output"
        )


class _OutputLock:
    """Exclusive ownership of a sweep output: ``flock`` on the sibling file ``<out>.lock``.

    The lock file holds the owner's ``pid``, host and start time, so a refused sweep can say
    who holds the output.  It is removed on release; a lock file left by a killed sweep is not
    locked and is simply taken over.  Removing it under the lock is safe because a process that
    locked a file meanwhile unlinked checks, once it holds the lock, that the path still names
    that file, and starts again if not.  Without ``fcntl`` (Windows) there is no lock.
    """

    def __init__(self, out_path: Path, *, wait: bool, on_wait: Callable[[str], None]) -> None:
        self.out_path = out_path
        # Next to the file itself: two sweeps reaching it through different links share a lock.
        target = out_path.resolve()
        self.path = target.with_name(target.name + ".lock")
        self._wait = wait
        self._on_wait = on_wait
        self._fd: int | None = None
        self._created_dirs: list[Path] = []

    def __enter__(self) -> _OutputLock:
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX
            return self
        self._make_parents()
        try:
            while True:
                fd = self._open()
                try:
                    if self._lock(fcntl, fd) and self._still_linked(fd):
                        break
                except BaseException:
                    os.close(fd)
                    raise
                os.close(fd)
        except BaseException:
            self._remove_created_dirs()
            raise
        try:
            check_lock_file(fd, self.path, str(self.out_path))
        except BaseException:
            os.close(fd)  # a user's file of that name: neither truncated nor removed
            self._remove_created_dirs()
            raise
        self._fd = fd
        os.ftruncate(fd, 0)
        os.pwrite(fd, lock_owner_line(), 0)
        return self

    def __exit__(self, *exc_info) -> None:
        self.release()

    def release(self) -> None:
        """Remove the lock file and unlock (idempotent)."""
        if self._fd is None:
            return
        try:
            self.path.unlink()
        except OSError:
            pass  # already gone; the lock is released by closing anyway
        os.close(self._fd)
        self._fd = None

    def remove_created_dirs(self) -> None:
        """Remove the parent directories this lock created, if they are empty."""
        self._remove_created_dirs()

    def _make_parents(self) -> None:
        missing = [p for p in reversed(self.out_path.parents) if not p.exists()]
        try:
            self.out_path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InvalidInputError(
                f"{self.out_path}: cannot create its directory ({exc}); choose a writable place"
            ) from exc
        self._created_dirs = missing

    def _remove_created_dirs(self) -> None:
        for directory in reversed(self._created_dirs):
            try:
                directory.rmdir()
            except OSError:
                break  # not empty (or not ours any more): keep it and its parents
        self._created_dirs = []

    def _open(self) -> int:
        try:
            return os.open(self.path, os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0), 0o666)
        except OSError as exc:
            raise InvalidInputError(
                f"{self.out_path}: cannot create the lock file {self.path} ({exc}); a sweep "
                "locks its output while it writes it; choose an output in a writable directory"
            ) from exc

    def _lock(self, fcntl, fd: int) -> bool:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return True
        except BlockingIOError:
            pass
        owner = self._owner(fd)
        if not self._wait:
            raise InvalidInputError(
                f"{self.out_path}: another sweep is writing this file ({owner}, per "
                f"{self.path}); wait for it to finish, pass wait=True (--wait) to run after it, "
                "or choose another output"
            )
        self._on_wait(
            f"{self.out_path}: waiting for the sweep that is writing it ({owner}) to finish"
        )
        fcntl.flock(fd, fcntl.LOCK_EX)
        return True

    def _still_linked(self, fd: int) -> bool:
        try:
            st = os.stat(self.path)
        except FileNotFoundError:
            return False
        own = os.fstat(fd)
        return (st.st_dev, st.st_ino) == (own.st_dev, own.st_ino)

    @staticmethod
    def _owner(fd: int) -> str:
        try:
            text = os.pread(fd, 512, 0).decode("utf-8", "replace").split()
        except OSError:
            text = []
        if len(text) >= 3 and text[0].isdigit():
            return f"process {text[0]} on {text[1]}, since {text[2]}"
        return "a process that is starting"


def _parse_record(line: bytes) -> dict:
    """The record on one line, or ValueError saying why the line is not one."""
    rec = json.loads(line)
    if not isinstance(rec, dict):
        raise ValueError(f"expected a JSON object but found {type(rec).__name__}")
    missing = [k for k in RECORD_KEYS if k not in rec]
    if missing:
        raise ValueError(f"missing record key(s) {', '.join(missing)}")
    if not (
        isinstance(rec["id"], str)
        and _is_int(rec["index"])
        and isinstance(rec["params"], dict)
        and rec["status"] in _STATUSES
    ):
        raise ValueError("id, index, params or status is not of a record's type")
    return rec


def _read_jsonl(path: Path) -> tuple[list[dict], int]:
    """Records of ``path`` and the byte length of its valid part (a torn last line excluded).

    A sweep record file has one record per line (`RECORD_KEYS`), each line ending with a
    newline, except maybe the last one: a write cut short by a crash, recognised by having no
    newline and being the start of a record line.  Anything else is not a sweep record file
    (`InvalidInputError`); nothing here modifies the file.
    """
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InvalidInputError(f"{path}: cannot read the sweep records ({exc})") from exc
    records: list[dict] = []
    pos = 0
    lineno = 0
    while pos < len(data):
        newline = data.find(b"\n", pos)
        end = len(data) if newline < 0 else newline + 1
        line = data[pos:end]
        lineno += 1
        if line.strip():
            try:
                rec = _parse_record(line)
            except ValueError as exc:
                if newline < 0 and _is_torn_record(line):
                    return records, pos  # the last line, torn by a crash while writing
                raise _not_a_record_file(path, lineno, exc, first=not records) from exc
            records.append(rec)
        pos = end
    return records, pos


def _is_torn_record(line: bytes) -> bool:
    n = min(len(line), len(_RECORD_LINE_START))
    return line[:n] == _RECORD_LINE_START[:n]


def _not_a_record_file(path: Path, lineno: int, exc: Exception, *, first: bool):
    if first:
        return InvalidInputError(
            f"{path}: is not a sweep record file (line {lineno}: {exc}; expected one JSON record "
            f"per line with the keys {', '.join(RECORD_KEYS)}); it was left untouched; choose "
            "another output"
        )
    return InvalidInputError(
        f"{path}: line {lineno} is not a sweep record ({exc}); the file is damaged before its "
        "last line, so it is not resumed and was left untouched; repair it or choose another "
        "output"
    )


def _is_record(line: bytes) -> bool:
    try:
        _parse_record(line)
    except ValueError:
        return False
    return True


@dataclass(frozen=True)
class _OutputPlan:
    """What the first record write does to the output (nothing is written before it).

    ``mode``: ``"create"`` (a new file, refused if one appeared meanwhile), ``"replace"``
    (``force``: the old records are dropped) or ``"append"`` (``resume``: the file is cut to
    ``valid_end`` bytes, dropping a torn last line, and a missing final newline is added).
    """

    mode: str
    valid_end: int = 0


def _prepare_output(
    out_path: Path, spec: SweepSpec, points: list[SweepPoint], *, resume: bool, force: bool
) -> tuple[dict[str, dict], _OutputPlan]:
    """Check the output file; return the records already in it (latest per id) and the plan.

    The file is not modified here: `_RecordWriter` applies the plan when the first record
    arrives, so a sweep that fails before computing a point (a scheduler that cannot be
    reached, Ctrl-C) leaves the output as it found it.
    """
    if not out_path.exists():
        return {}, _OutputPlan("create")
    if force:
        try:
            _read_jsonl(out_path)  # every line a record (a torn last one allowed), or refused
        except InvalidInputError as exc:
            raise InvalidInputError(
                f"{exc}; force=True (--force) overwrites only a sweep record file, so it was "
                "left untouched; choose another output, or remove the file yourself if it is "
                "really to be replaced"
            ) from None
        return {}, _OutputPlan("replace")
    if not resume:
        raise InvalidInputError(
            f"{out_path}: the output exists; pass resume=True (--resume) to continue that sweep, "
            "force=True (--force) to overwrite it, or choose another output"
        )
    records, valid_end = _read_jsonl(out_path)
    known = {p.id for p in points}
    latest: dict[str, dict] = {}
    for rec in records:
        if rec["id"] not in known:
            raise InvalidInputError(
                f"{out_path}: holds record {rec['id']!r}, which is not a point of sweep "
                f"{spec.name!r} as configured now (the point function, parameters or fixed "
                "arguments changed); use another output, or force=True (--force) to start over"
            )
        latest[rec["id"]] = rec
    size = out_path.stat().st_size
    if valid_end < size:
        warnings.warn(
            f"{out_path}: dropped a truncated last record ({size - valid_end} bytes, a write cut "
            "short by a crash); that point runs again",
            RuntimeWarning,
            stacklevel=3,
        )
    return latest, _OutputPlan("append", valid_end)


class _RecordWriter:
    """Append-only JSON-lines writer: one flushed, fsynced line per record.

    The file is opened (created, replaced, or cut back to its valid part, see `_OutputPlan`)
    when the first record is written, not before.
    """

    def __init__(self, path: Path, plan: _OutputPlan) -> None:
        self._path = path
        self._plan = plan
        self._fh = None
        self.n_written = 0

    def __enter__(self) -> _RecordWriter:
        return self

    def __exit__(self, *exc_info) -> None:
        if self._fh is not None:
            self._fh.close()

    def write(self, record: dict) -> None:
        line = json.dumps({k: record.get(k) for k in RECORD_KEYS}, allow_nan=False)
        if self._fh is None:
            self._fh = self._open()
        self._fh.write((line + "\n").encode("utf-8"))
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self.n_written += 1

    def _open(self):
        try:
            if self._plan.mode == "create":
                return self._path.open("xb")
            if self._plan.mode == "replace":
                return self._path.open("wb")
            fh = self._path.open("r+b")
        except FileExistsError as exc:
            raise InvalidInputError(
                f"{self._path}: a file appeared there while the sweep started (another program "
                "wrote it); it was left untouched; choose another output"
            ) from exc
        except OSError as exc:
            raise InvalidInputError(f"{self._path}: cannot write the records ({exc})") from exc
        fh.truncate(self._plan.valid_end)
        fh.seek(self._plan.valid_end)
        if self._plan.valid_end:
            fh.seek(self._plan.valid_end - 1)
            if fh.read(1) != b"\n":
                fh.write(b"\n")
        return fh


class _Progress:
    """tqdm bar with the ok / failed counts; tqdm shows done/total and the rate."""

    def __init__(self, name: str, total: int, *, enabled: bool) -> None:
        from tqdm import tqdm

        self._bar = tqdm(
            total=total, desc=name, unit="pt", disable=not enabled, mininterval=0.2, leave=True
        )
        self.n_ok = 0
        self.n_failed = 0

    def __enter__(self) -> _Progress:
        return self

    def __exit__(self, *exc_info) -> None:
        self._bar.close()

    def update(self, ok: bool) -> None:
        if ok:
            self.n_ok += 1
        else:
            self.n_failed += 1
        self._bar.set_postfix(ok=self.n_ok, failed=self.n_failed, refresh=False)
        self._bar.update(1)


# --------------------------------------------------------------------------------------------
# Private helpers: execution (the same loop and point wrapper for both backends)
# --------------------------------------------------------------------------------------------


def _run_point(fn: Callable[..., dict], point: SweepPoint, fixed: dict) -> dict:
    """Run one point in a worker; every exception becomes an error record."""
    t0 = time.perf_counter()
    worker = f"{socket.gethostname()}:{os.getpid()}"
    try:
        result = fn(**fixed, **point.params)
        if not isinstance(result, Mapping):
            raise TypeError(
                f"point function returned {type(result).__name__}; expected a dict of results"
            )
        result = to_jsonable(dict(result), strict=True, where="result")
    except Exception as exc:
        tail = traceback.format_exc().splitlines()[-TRACEBACK_TAIL_LINES:]
        return _record(
            point,
            "error",
            error={"type": type(exc).__name__, "message": str(exc), "traceback": "\n".join(tail)},
            duration=time.perf_counter() - t0,
            worker=worker,
        )
    return _record(point, "ok", result=result, duration=time.perf_counter() - t0, worker=worker)


def _record(point: SweepPoint, status: str, *, result=None, error=None, duration=None, worker=None):
    return {
        "id": point.id,
        "index": point.index,
        "params": point.params,
        "status": status,
        "result": result,
        "error": error,
        "duration": duration,
        "worker": worker,
    }


def _error_record(point: SweepPoint, error_type: str, message: Any) -> dict:
    """An error record made by the parent (the point's worker did not return one)."""
    error = {"type": error_type, "message": str(message), "traceback": ""}
    return _record(point, "error", error=error)


def _init_worker(parent_pid: int, parent_start: str | None) -> None:
    """Initializer of a pool worker: ignore Ctrl-C, and die with the sweep process.

    Ctrl-C goes to the whole process group; the parent alone decides how to stop.  A worker
    must not outlive the sweep (after a ``kill -9`` it would hold the parent's stdout and keep
    the forkserver and the resource tracker alive, which exit once the workers are gone): a
    daemon thread waits for the sweep process to end, then kills the worker.  The worker's
    parent is the forkserver, not the sweep, so ``PR_SET_PDEATHSIG`` alone would not do; it is
    set too, for a forkserver that dies.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _set_parent_death_signal()
    pidfd = None
    if hasattr(os, "pidfd_open"):
        try:
            pidfd = os.pidfd_open(parent_pid)
        except ProcessLookupError:
            _kill_self()
        except OSError:
            pidfd = None  # an old kernel: poll instead
    if not _is_alive(parent_pid, parent_start):
        _kill_self()  # the sweep died before this worker started (its pid may be reused)
    threading.Thread(
        target=_watch_parent,
        args=(parent_pid, parent_start, pidfd),
        name="fuzzypdc-sweep-watchdog",
        daemon=True,
    ).start()


#: Seconds between two checks of the sweep process where it cannot be waited for (no pidfd).
_WATCHDOG_POLL = 0.2


def _watch_parent(parent_pid: int, parent_start: str | None, pidfd: int | None) -> None:
    if pidfd is not None:
        import select

        select.select([pidfd], [], [])  # readable once the process has ended
    else:
        while _is_alive(parent_pid, parent_start):
            time.sleep(_WATCHDOG_POLL)
    _kill_self()


def _kill_self() -> None:
    os.kill(os.getpid(), signal.SIGKILL)


def _set_parent_death_signal() -> None:
    """Linux: SIGKILL this process when its parent (the forkserver) ends; elsewhere nothing."""
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        pr_set_pdeathsig = 1
        libc.prctl(pr_set_pdeathsig, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):  # pragma: no cover - no libc prctl
        pass


def _proc_stat(pid: int) -> list[str] | None:
    """Fields 3.. of ``/proc/<pid>/stat`` (state, ppid, ..., starttime), None if unreadable."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = stat.rsplit(")", 1)[-1].split()  # the command name may hold spaces and ')'
    return fields if len(fields) > 19 else None


def _process_start_time(pid: int) -> str | None:
    """The start time of ``pid`` (clock ticks since boot, field 22 of proc(5)), or None."""
    fields = _proc_stat(pid)
    return None if fields is None else fields[19]


def _is_alive(pid: int, start: str | None) -> bool:
    """True while process ``pid`` runs and is the one that started at ``start`` (if known)."""
    if start is not None:
        fields = _proc_stat(pid)
        return fields is not None and fields[19] == start and fields[0] not in ("Z", "X")
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class _WorkerLost(Exception):
    """A pool worker process died while the point was in flight."""


class _PoolBackend:
    def __init__(self, n_workers: int | None, *, preload: str | None = None) -> None:
        self.n_workers = n_workers or os.cpu_count() or 1
        self.window = 2 * self.n_workers
        # Never fork: the parent runs threads (tqdm, Dask clients).  forkserver has spawn's
        # rules (picklable points, a main guard) and starts workers faster; spawn elsewhere.
        methods = multiprocessing.get_all_start_methods()
        method = "forkserver" if "forkserver" in methods else "spawn"
        self._ctx = multiprocessing.get_context(method)
        if method == "forkserver" and _preloadable(preload):
            # The forkserver imports the point's module once, when it starts (the first pool
            # of this process), and every worker forked from it has it: otherwise each worker
            # of each pool imports it (and numpy, scipy, ...) itself.  Python 3.11 does not
            # preload "__main__" by default as documented (its main path is never passed);
            # it stays first in the list for versions that do.
            self._ctx.set_forkserver_preload(["__main__", preload])
        self._pool = self._new_pool()

    def _new_pool(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(
            max_workers=self.n_workers,
            mp_context=self._ctx,
            initializer=_init_worker,
            initargs=(os.getpid(), _process_start_time(os.getpid())),
        )

    def submit(self, fn, point, fixed):
        try:
            return self._pool.submit(_run_point, fn, point, fixed)
        except BrokenProcessPool as exc:
            # The pool broke since the last wait: this point is lost like those in flight.
            future: Future = Future()
            future.set_exception(exc)
            return future

    def wait(self, futures):
        done, _ = _futures_wait(list(futures), return_when=FIRST_COMPLETED)
        return done

    def outcome(self, future) -> dict:
        try:
            return future.result()
        except BrokenProcessPool as exc:
            raise _WorkerLost(str(exc)) from exc

    def drain(self, futures):
        return _futures_wait(list(futures)).done

    def restart(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)
        self._pool = self._new_pool()

    def interrupt(self, futures) -> list:
        for fut in futures:
            fut.cancel()
        done = _futures_wait(list(futures)).done
        return [f for f in done if not f.cancelled()]

    def close(self, *, abort: bool = False) -> None:
        """Shut the pool down; ``abort`` kills the workers first instead of awaiting them.

        Aborting is for a sweep that stops on an exception (a second Ctrl-C, SIGTERM raised as
        an exception, a failed write): what still runs will not be recorded, so waiting for it
        would only delay the exit by the longest point.
        """
        if abort:
            for process in list((getattr(self._pool, "_processes", None) or {}).values()):
                try:
                    process.kill()
                except (OSError, ValueError, AttributeError):
                    pass  # already gone
        self._pool.shutdown(wait=True, cancel_futures=True)


class _DaskBackend:
    def __init__(self, scheduler: str, n_workers: int | None, retries: int) -> None:
        import dask
        import distributed

        self._distributed = distributed
        self._retries = retries
        self._cluster = None
        try:
            if scheduler == "local":
                with (
                    dask.config.set({"distributed.scheduler.allowed-failures": retries}),
                    warnings.catch_warnings(),
                ):
                    # The scheduler's HTTP server binds 127.0.0.1 too; another cluster may hold
                    # the default port, which is harmless.
                    warnings.filterwarnings("ignore", "Port .* is already in use", UserWarning)
                    self._cluster = distributed.LocalCluster(
                        n_workers=n_workers or os.cpu_count() or 1,
                        threads_per_worker=1,
                        processes=True,
                        host="127.0.0.1",
                        dashboard_address=None,
                        silence_logs=logging.ERROR,
                    )
                self._client = distributed.Client(self._cluster)
            else:
                self._client = distributed.Client(scheduler, timeout=SCHEDULER_CONNECT_TIMEOUT)
        except (OSError, TimeoutError) as exc:
            if self._cluster is not None:
                self._cluster.close()
            raise InvalidInputError(
                f"scheduler {scheduler!r}: cannot start or reach the Dask cluster ({exc}); check "
                "the address, or use scheduler='local'"
            ) from exc
        n_threads = sum(self._client.nthreads().values())
        self.window = max(8 * n_threads, 16)

    def submit(self, fn, point, fixed):
        return self._client.submit(_run_point, fn, point, fixed, retries=self._retries, pure=False)

    def wait(self, futures):
        return self._distributed.wait(list(futures), return_when="FIRST_COMPLETED").done

    def outcome(self, future) -> dict:
        # The scheduler already rescheduled the point when its worker died; KilledWorker means
        # it died on `allowed-failures` workers, which is this point's record.
        return future.result()

    def drain(self, futures):
        return self._distributed.wait(list(futures)).done

    def restart(self) -> None:  # never needed: the scheduler reschedules
        pass

    def interrupt(self, futures) -> list:
        finished = [f for f in futures if f.status == "finished"]
        self._client.cancel([f for f in futures if f.status != "finished"])
        return finished

    def close(self, *, abort: bool = False) -> None:
        # Closing the client releases its futures either way; the scheduler stops them.
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()


def _point_module(point: str) -> str | None:
    """The module of a point function, without importing it (None when unknown)."""
    if ":" in point:
        return point.partition(":")[0]
    if point in _REGISTRY:
        return getattr(_REGISTRY[point], "__module__", None)
    return _POINT_PROVIDERS.get(point)


def _start_forkserver(module: str | None) -> None:
    """Start the pool's forkserver now, preloading ``module`` (see `_PoolBackend`).

    The forkserver imports the point's module while this process resolves the point and
    prepares the output (both import it; at the same time, not one after the other).  Nothing
    happens where there is no forkserver, or when this process already started it.
    """
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return
    from multiprocessing import forkserver

    if _preloadable(module):
        multiprocessing.get_context("forkserver").set_forkserver_preload(["__main__", module])
    forkserver.ensure_running()


def _preloadable(module: str | None) -> bool:
    """Only the package's own point modules are preloaded: the forkserver survives a failed
    import of a preloaded module only for ImportError, and a user's module is the user's."""
    return bool(module) and (module == "fuzzypdc" or module.startswith("fuzzypdc."))


def _make_backend(
    scheduler: str | None, n_workers: int | None, retries: int, *, preload: str | None = None
):
    if scheduler is None:
        return _PoolBackend(n_workers, preload=preload)
    return _DaskBackend(scheduler, n_workers, retries)


def _execute(
    backend, fn: Callable, fixed: dict, todo: list[SweepPoint], emit: Callable, *, retries: int
) -> None:
    """Run ``todo`` on ``backend``, calling ``emit(record)`` for each finished point.

    When a pool worker dies, every point in flight is a suspect; suspects then run one at a
    time, so a death is charged to the point that caused it, which is recorded as
    ``"WorkerDied"`` after ``retries`` more deaths.

    What a death costs the other points (`ProcessPoolExecutor` breaks as a whole: it fails
    every future in flight and terminates the surviving workers):

    - a point whose result reached the parent is recorded and never runs again (the executor
      reads every result already sent before it declares the pool broken);
    - a point still running on another worker is cut off and runs again, alone: once more per
      breakage, its result being lost if it had computed it but not yet sent it;
    - a point queued but not started runs for the first time after the restart.

    So every point is recorded exactly once, and the dying point runs once per death plus
    once.  Avoiding the extra runs would take a pool that survives a worker's death.

    Ctrl-C (SIGINT) stops the sweep while it waits for a point (see `_SigintGuard`): points not
    started are cancelled, running ones are awaited and recorded, then KeyboardInterrupt is
    raised again.  A second Ctrl-C stops that wait too.  A subclass of KeyboardInterrupt (the
    CLI raises one for SIGTERM) stops at once: the points in flight are not awaited, and the
    caller kills the workers (`_PoolBackend.close`); they run again on resume.
    """
    pending = deque(todo)
    in_flight: dict[Any, SweepPoint] = {}
    try:
        with _SigintGuard() as guard:
            _execute_loop(backend, fn, fixed, pending, in_flight, emit, guard, retries=retries)
    except KeyboardInterrupt as exc:
        if type(exc) is not KeyboardInterrupt:
            raise  # terminated, not interrupted: do not wait for the running points
        # Keep what already ran: points not started are cancelled, running ones are recorded.
        for fut in backend.interrupt(list(in_flight)):
            try:
                emit(backend.outcome(fut))
            except Exception:  # noqa: S110 - a point lost at interruption simply runs on resume
                pass
        raise


class _SigintGuard:
    """Context: Ctrl-C (SIGINT) raises KeyboardInterrupt only while the sweep waits.

    Raised anywhere else, it could fall between a submission and its bookkeeping (a point that
    runs but that nobody awaits or records) or between taking a finished point and writing its
    record.  Outside `wait` the interrupt is held and raised when the next wait starts (or when
    the context ends); a second Ctrl-C while one is held raises at once.  Only in the main
    thread with Python's default handler: elsewhere the signal is not the sweep's to handle.
    """

    def __init__(self) -> None:
        self._saved: Any = None
        self._waiting = False
        self._held = False

    def __enter__(self) -> _SigintGuard:
        if (
            threading.current_thread() is threading.main_thread()
            and signal.getsignal(signal.SIGINT) is signal.default_int_handler
        ):
            self._saved = signal.signal(signal.SIGINT, self._handler)
        return self

    def __exit__(self, exc_type, *exc_info) -> None:
        if self._saved is not None:
            signal.signal(signal.SIGINT, self._saved)
            self._saved = None
        if self._held and exc_type is None:
            raise KeyboardInterrupt

    def _handler(self, signum, frame) -> None:
        if self._waiting or self._held:
            raise KeyboardInterrupt
        self._held = True

    def wait(self, wait: Callable[[], Any]) -> Any:
        """Call ``wait()``, interruptible; first raise an interrupt held since the last wait."""
        if self._held:
            raise KeyboardInterrupt
        self._waiting = True
        try:
            return wait()
        finally:
            self._waiting = False


def _execute_loop(backend, fn, fixed, pending, in_flight, emit, guard, *, retries: int) -> None:
    """The scheduling loop of `_execute`; ``in_flight`` is left with the points still running."""
    suspects: deque[SweepPoint] = deque()
    deaths: dict[str, int] = {}
    while pending or suspects or in_flight:
        if suspects:
            if not in_flight:
                point = suspects.popleft()
                in_flight[backend.submit(fn, point, fixed)] = point
        else:
            while pending and len(in_flight) < backend.window:
                point = pending.popleft()
                in_flight[backend.submit(fn, point, fixed)] = point
        alone = len(in_flight) == 1
        lost: list[SweepPoint] = []
        for fut in guard.wait(lambda: backend.wait(in_flight)):
            point = in_flight.pop(fut)
            try:
                emit(backend.outcome(fut))
            except _WorkerLost:
                lost.append(point)
            except Exception as exc:  # infrastructure errors: KilledWorker, pickling, ...
                died = type(exc).__name__ == "KilledWorker"
                emit(_error_record(point, "WorkerDied" if died else type(exc).__name__, exc))
        if lost:
            # The pool is broken: every other future fails too; collect them, then restart.
            for fut in backend.drain(in_flight):
                point = in_flight.pop(fut)
                try:
                    emit(backend.outcome(fut))
                except _WorkerLost:
                    lost.append(point)
            backend.restart()
            for point in lost:
                if alone:
                    deaths[point.id] = deaths.get(point.id, 0) + 1
                if deaths.get(point.id, 0) > retries:
                    message = (
                        f"the worker process died while running this point, "
                        f"{deaths[point.id]} time(s) alone; not retried further"
                    )
                    emit(_error_record(point, "WorkerDied", message))
                else:
                    suspects.append(point)
