"""Fault tests of study.sweep: who owns the output, what a foreign file is, who dies with whom.

Every schedule is staged with files (the toy point's ``gate`` and its ``blocked-`` markers), never
with sleeps: a sweep is known to hold its output once one of its points waits at the gate (the
lock is taken before any point runs), and it cannot finish before the test opens the gate.  The
waits are bounded (`FAULT_TIMEOUT`, `DEATH_TIMEOUT`) and fail with a message instead of hanging.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import textwrap
import time
from concurrent.futures import Future
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import pytest

from fuzzypdc.cli import main as cli_main
from fuzzypdc.errors import ConfigError, InvalidInputError
from fuzzypdc.study import sweep as sweep_module
from fuzzypdc.study.sweep import (
    RECORD_KEYS,
    SweepSpec,
    _is_alive,
    _OutputLock,
    _process_start_time,
    _run_point,
    read_records,
    run_sweep,
    toy_point,
)

#: Two workers: the test machines have two cores.
N_WORKERS = 2

#: Seconds within which the processes of a killed sweep must be gone (the issue's bound).
DEATH_TIMEOUT = 5.0

#: Longest wait for a staged state (a point at the gate, a sweep that finishes) [s].
FAULT_TIMEOUT = 120.0

#: Seconds a test lets a Dask client try an address where no scheduler listens.
CONNECT_TIMEOUT = 0.5

N_POINTS = 6


# ------------------------------------------------------------------------------------ helpers


def _spec() -> SweepSpec:
    return SweepSpec(name="faults", point="toy", grid={"x": [i / 10 for i in range(N_POINTS)]})


def _record_line(index: int = 0) -> bytes:
    """A record of `_spec` exactly as the sweep writes it."""
    point = _spec().points()[index]
    record = _run_point(toy_point, point, {})
    return (json.dumps({k: record[k] for k in RECORD_KEYS}) + "\n").encode()


def _gated_config(tmp_path: Path, *, block_above: float = -1.0) -> tuple[Path, Path, Path]:
    """A sweep config whose points with ``x > block_above`` wait for the gate file."""
    gate, markers = tmp_path / "gate", tmp_path / "markers"
    markers.mkdir(exist_ok=True)
    config = tmp_path / "sweep.toml"
    config.write_text(
        textwrap.dedent(
            f"""
            name = "gated"
            point = "toy"
            [grid]
            x = {[i / 10 for i in range(N_POINTS)]!r}
            [fixed]
            block_above = {block_above!r}
            gate = {str(gate)!r}
            marker_dir = {str(markers)!r}
            gate_timeout = {FAULT_TIMEOUT!r}
            """
        )
    )
    return config, gate, markers


def _start_cli(args: list[str], **popen) -> subprocess.Popen:
    code = "import sys; from fuzzypdc.cli import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.Popen([sys.executable, "-c", code, *args], **popen)


def _wait_for(condition, what: str, proc: subprocess.Popen | None = None) -> None:
    deadline = time.monotonic() + FAULT_TIMEOUT
    while not condition():
        if proc is not None and proc.poll() is not None:
            pytest.fail(f"waiting for {what}: the sweep exited with {proc.returncode}")
        if time.monotonic() > deadline:
            pytest.fail(f"waited {FAULT_TIMEOUT:g} s for {what}")
        time.sleep(0.01)


def _n_blocked(markers: Path) -> int:
    return sum(1 for _ in markers.glob("blocked-*"))


def _ids(path: Path) -> list[str]:
    return [json.loads(line)["id"] for line in path.read_text().splitlines() if line.strip()]


def _cli(argv: list[str], capsys) -> tuple[int, str]:
    code = cli_main(argv)
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return code, err


def _group_processes(pgid: int) -> dict[int, str]:
    """Live (not zombie) processes of process group ``pgid``: pid -> command line."""
    try:
        import psutil
    except ImportError:
        psutil = None
    found: dict[int, str] = {}
    if psutil is not None:
        for proc in psutil.process_iter(["pid"]):
            try:
                if os.getpgid(proc.pid) == pgid and proc.status() != psutil.STATUS_ZOMBIE:
                    found[proc.pid] = " ".join(proc.cmdline())
            except (psutil.Error, ProcessLookupError):
                continue
        return found
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] not in ("Z", "X"):
            found[int(entry.name)] = cmdline
    return found


# --------------------------------------------------------------------------- processes


@pytest.mark.skipif(sys.platform != "linux", reason="process groups read from /proc or psutil")
@pytest.mark.parametrize("backend", ["pool", "dask-local"])
def test_kill_9_of_a_sweep_leaves_no_process_and_releases_its_stdout(tmp_path, backend):
    if backend == "dask-local":
        pytest.importorskip("distributed")
    config, gate, markers = _gated_config(tmp_path)
    out = tmp_path / "out.jsonl"
    args = ["sweep", "--config", str(config), "--out", str(out), "--workers", str(N_WORKERS)]
    if backend == "dask-local":
        args += ["--scheduler", "local"]
    proc = _start_cli(
        [*args, "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    try:
        _wait_for(lambda: _n_blocked(markers) >= N_WORKERS, "both workers at the gate", proc)
        group = _group_processes(proc.pid)
        commands = " ".join(group.values())
        # The helpers the issue found alive: the forkserver, the resource tracker, the workers.
        assert "resource_tracker" in commands
        if backend == "pool":
            assert "forkserver" in commands
        assert len(group) >= 2 + N_WORKERS
        os.kill(proc.pid, signal.SIGKILL)
        # stdout and stderr reach EOF only when no process holds them any more.
        proc.communicate(timeout=DEATH_TIMEOUT)
        deadline = time.monotonic() + DEATH_TIMEOUT
        while _group_processes(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert _group_processes(proc.pid) == {}
    finally:
        gate.touch()
        for pid in _group_processes(proc.pid):
            os.kill(pid, signal.SIGKILL)
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


def test_an_aborted_pool_kills_its_running_workers_instead_of_awaiting_them(tmp_path):
    gate, markers = tmp_path / "gate", tmp_path / "markers"
    markers.mkdir()
    fixed = {
        "block_above": -1.0,
        "gate": str(gate),
        "marker_dir": str(markers),
        "gate_timeout": FAULT_TIMEOUT,
    }
    point = _spec().points()[1]
    backend = sweep_module._PoolBackend(1)
    try:
        future = backend.submit(toy_point, point, fixed)
        _wait_for(lambda: _n_blocked(markers) >= 1, "the point at the gate")
        worker_pid = int(next(markers.glob("blocked-*")).name.rsplit("-", 2)[1])
        backend.close(abort=True)  # the gate is shut: returns only because the worker is killed
        # Killed, not finished: awaited, the point would have become a TimeoutError record.
        assert isinstance(future.exception(timeout=0), BrokenProcessPool)
        assert not _is_alive(worker_pid, None) or _process_state(worker_pid) == "Z"
    finally:
        gate.touch()
        backend.close()


class _Terminated(KeyboardInterrupt):
    """What the CLI raises on SIGTERM: a KeyboardInterrupt subclass."""


class _BackendStoppedWhileWaiting:
    """A backend whose first wait is cut by ``exc`` while one point runs."""

    window = 1

    def __init__(self, exc: BaseException) -> None:
        self.exc = exc
        self.interrupted = False

    def submit(self, fn, point, fixed):
        return Future()  # never finishes: it is the point still running

    def wait(self, futures):
        raise self.exc

    def interrupt(self, futures):
        self.interrupted = True
        return []


@pytest.mark.parametrize(("exc", "awaits"), [(KeyboardInterrupt(), True), (_Terminated(), False)])
def test_ctrl_c_awaits_the_running_points_but_termination_does_not(exc, awaits):
    backend = _BackendStoppedWhileWaiting(exc)
    with pytest.raises(type(exc)):
        sweep_module._execute(backend, toy_point, {}, _spec().points(), [].append, retries=0)
    assert backend.interrupted is awaits


def _process_state(pid: int) -> str | None:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return None


def _sleeper() -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"])


@pytest.mark.skipif(sys.platform != "linux", reason="process start times read from /proc")
def test_a_worker_dies_when_the_sweep_process_ends():
    parent = _sleeper()
    code = textwrap.dedent(
        f"""
        import sys
        from fuzzypdc.study.sweep import _init_worker, _process_start_time
        _init_worker({parent.pid}, _process_start_time({parent.pid}))
        print("ready", flush=True)
        sys.stdin.read()
        """
    )
    worker = subprocess.Popen(
        [sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE
    )
    try:
        assert worker.stdout.readline() == b"ready\n"
        assert worker.poll() is None  # alive while its sweep is
        parent.kill()
        parent.wait()
        assert worker.wait(timeout=DEATH_TIMEOUT) == -signal.SIGKILL
    finally:
        for p in (parent, worker):
            if p.poll() is None:
                p.kill()
                p.wait()


@pytest.mark.skipif(sys.platform != "linux", reason="process start times read from /proc")
def test_a_worker_whose_sweep_pid_was_reused_dies_at_once():
    other = _sleeper()
    try:
        start = _process_start_time(other.pid)
        assert _is_alive(other.pid, start)
        # The same pid with another start time is another process: the sweep is gone.
        assert not _is_alive(other.pid, str(int(start) + 1))
        code = (
            "from fuzzypdc.study.sweep import _init_worker; "
            f"_init_worker({other.pid}, '{int(start) + 1}'); print('survived')"
        )
        done = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, timeout=FAULT_TIMEOUT
        )
        assert done.returncode == -signal.SIGKILL and b"survived" not in done.stdout
    finally:
        other.kill()
        other.wait()


# ---------------------------------------------------------------------------------- lock


def test_a_second_sweep_on_a_held_output_is_refused_naming_the_holder(tmp_path):
    out = tmp_path / "out.jsonl"
    with _OutputLock(out, wait=False, on_wait=print) as lock:
        assert lock.path.exists()
        with pytest.raises(InvalidInputError) as info:
            run_sweep(_spec(), out, n_workers=1, progress=False)
        message = str(info.value)
        assert str(out) in message and f"process {os.getpid()}" in message
        assert "--wait" in message
        assert not out.exists()
    assert not lock.path.exists()  # released and removed
    assert run_sweep(_spec(), out, n_workers=1, progress=False).n_ok == N_POINTS
    assert not lock.path.exists()


def test_a_sweep_through_a_symbolic_link_shares_the_lock_of_its_target(tmp_path):
    out = tmp_path / "out.jsonl"
    out.write_bytes(b"")
    link = tmp_path / "link.jsonl"
    link.symlink_to(out)
    with _OutputLock(link, wait=False, on_wait=print):
        with pytest.raises(InvalidInputError, match="another sweep is writing"):
            run_sweep(_spec(), out, resume=True, n_workers=1, progress=False)
    assert out.read_bytes() == b""


def test_a_stale_lock_file_of_a_killed_sweep_is_taken_over(tmp_path):
    out = tmp_path / "out.jsonl"
    stale = tmp_path / "out.jsonl.lock"
    stale.write_text("999999 somewhere 2020-01-01T00:00:00\n")  # nobody holds it
    result = run_sweep(_spec(), out, n_workers=1, progress=False)
    assert result.n_ok == N_POINTS and not stale.exists()


def test_two_concurrent_sweeps_on_one_file_the_second_is_refused(tmp_path, capsys):
    config, gate, markers = _gated_config(tmp_path)
    out = tmp_path / "out.jsonl"
    args = ["sweep", "--config", str(config), "--out", str(out), "--workers", str(N_WORKERS)]
    first = _start_cli([*args, "--quiet"], stderr=subprocess.PIPE)
    try:
        # A point waits at the gate, so the first sweep holds the output and cannot finish.
        _wait_for(lambda: _n_blocked(markers) >= 1, "the first sweep at the gate", first)
        for extra in ([], ["--resume"], ["--force"]):
            code, err = _cli([*args, "--quiet", *extra], capsys)
            assert code == 2, err
            assert str(out) in err and f"process {first.pid}" in err
        gate.touch()
        _, stderr = first.communicate(timeout=FAULT_TIMEOUT)
    finally:
        gate.touch()
        if first.poll() is None:
            first.kill()
            first.communicate()
    assert first.returncode == 0, stderr.decode()
    ids = _ids(out)
    assert len(ids) == len(set(ids)) == N_POINTS  # no duplicate, none missing
    assert not (tmp_path / "out.jsonl.lock").exists()


def test_with_wait_a_second_sweep_runs_after_the_first_and_duplicates_nothing(tmp_path):
    config, gate, markers = _gated_config(tmp_path)
    out = tmp_path / "out.jsonl"
    args = ["sweep", "--config", str(config), "--out", str(out), "--workers", str(N_WORKERS)]
    first = _start_cli([*args, "--quiet"], stderr=subprocess.PIPE)
    second_err = tmp_path / "second.err"
    second = None
    try:
        _wait_for(lambda: _n_blocked(markers) >= 1, "the first sweep at the gate", first)
        with second_err.open("wb") as err_fh:
            second = _start_cli(
                [*args, "--resume", "--wait", "--json"], stdout=subprocess.PIPE, stderr=err_fh
            )
        _wait_for(
            lambda: b"waiting for the sweep" in second_err.read_bytes(),
            "the second sweep to wait for the first",
            second,
        )
        assert second.poll() is None
        gate.touch()
        _, first_err = first.communicate(timeout=FAULT_TIMEOUT)
        second_out, _ = second.communicate(timeout=FAULT_TIMEOUT)
    finally:
        gate.touch()
        for p in (first, second):
            if p is not None and p.poll() is None:
                p.kill()
                p.communicate()
    assert first.returncode == 0, first_err.decode()
    assert second.returncode == 0, second_err.read_text()
    assert f"process {first.pid}" in second_err.read_text()
    summary = json.loads(second_out)
    # The second found every point done by the first: it ran none again.
    assert (summary["n_run"], summary["n_skipped"]) == (0, N_POINTS)
    ids = _ids(out)
    assert len(ids) == len(set(ids)) == N_POINTS


# ----------------------------------------------------------------------- foreign files

RECORD = _record_line(0)

#: Files that are not sweep record files: name -> content.  None of them may be modified.
FOREIGN = {
    "one-line-text": b"precious\n",
    "one-line-no-newline": b"precious",
    "binary": bytes(range(256)),
    "latin-1": "caf\xe9 cr\xe8me\n".encode("latin-1"),
    "json-list": b"[1, 2, 3]\n",
    "json-object-not-a-record": b'{"a": 1}\n',
    "toml-config": b'name = "t"\npoint = "toy"\n',
    "record-keys-of-wrong-types": b'{"id": 1, "index": "0", "params": [], "status": "ok", '
    b'"result": null, "error": null, "duration": null, "worker": null}\n',
}

#: Sweep files damaged before their end: refused by --resume, untouched.
DAMAGED = {
    "complete-foreign-last-line": RECORD + b'{"id": "p00001-x"}\n',
    "foreign-last-line-without-newline": RECORD + b"garbage",
    "foreign-line-in-the-middle": RECORD + b"garbage\n" + _record_line(1),
}


@pytest.mark.parametrize("name", sorted(FOREIGN) + sorted(DAMAGED))
def test_resume_refuses_a_file_that_is_not_a_sweep_record_file_and_leaves_it(tmp_path, name):
    content = {**FOREIGN, **DAMAGED}[name]
    out = tmp_path / "out.jsonl"
    out.write_bytes(content)
    with pytest.raises(InvalidInputError, match="not a sweep record") as info:
        run_sweep(_spec(), out, resume=True, n_workers=1, progress=False)
    assert str(out) in str(info.value) and "untouched" in str(info.value)
    assert out.read_bytes() == content
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.jsonl"]  # no lock left


@pytest.mark.parametrize("name", sorted(FOREIGN))
def test_force_refuses_a_file_that_is_not_a_sweep_record_file(tmp_path, name, capsys):
    out = tmp_path / "out.jsonl"
    out.write_bytes(FOREIGN[name])
    config = tmp_path / "sweep.toml"
    config.write_text('name = "t"\npoint = "toy"\n[grid]\nx = [0.0]\n')
    for mode in ("--force", "--resume"):
        code, err = _cli(
            ["sweep", "--config", str(config), "--out", str(out), "--quiet", mode], capsys
        )
        assert code == 2 and str(out) in err and "not a sweep record file" in err
    assert out.read_bytes() == FOREIGN[name]


def test_a_torn_last_line_is_dropped_but_a_complete_foreign_one_is_refused(tmp_path):
    spec = _spec()
    torn = tmp_path / "torn.jsonl"
    torn.write_bytes(RECORD + _record_line(1)[:20])  # a crash while writing the second record
    with pytest.warns(RuntimeWarning, match="truncated last record"):
        result = run_sweep(spec, torn, resume=True, n_workers=1, progress=False)
    assert (result.n_skipped, result.n_run) == (1, N_POINTS - 1)
    assert sorted(_ids(torn)) == sorted(p.id for p in spec.points())
    # The same bytes with their newline are a complete line that is no record: refused.
    foreign = tmp_path / "foreign.jsonl"
    foreign.write_bytes(RECORD + _record_line(1)[:20] + b"\n")
    with pytest.raises(InvalidInputError, match="line 2 is not a sweep record"):
        run_sweep(spec, foreign, resume=True, n_workers=1, progress=False)
    assert foreign.read_bytes() == RECORD + _record_line(1)[:20] + b"\n"


def test_a_last_record_without_its_newline_is_kept_and_the_newline_added(tmp_path):
    spec = _spec()
    out = tmp_path / "out.jsonl"
    out.write_bytes(RECORD.rstrip(b"\n"))
    result = run_sweep(spec, out, resume=True, n_workers=1, progress=False)
    assert (result.n_skipped, result.n_run) == (1, N_POINTS - 1)
    assert out.read_bytes().startswith(RECORD)
    assert sorted(_ids(out)) == sorted(p.id for p in spec.points())
    assert [r["id"] for r in read_records(out)] == [p.id for p in spec.points()]


def test_read_records_refuses_a_foreign_file(tmp_path):
    out = tmp_path / "notes.txt"
    out.write_bytes(FOREIGN["one-line-text"])
    with pytest.raises(InvalidInputError, match="not a sweep record file"):
        read_records(out)


# ------------------------------------------------------------------------ output paths


def test_an_output_that_is_a_directory_is_refused(tmp_path, capsys):
    config = tmp_path / "sweep.toml"
    config.write_text('name = "t"\npoint = "toy"\n[grid]\nx = [0.0]\n')
    directory = tmp_path / "results"
    directory.mkdir()
    for extra in ([], ["--resume"], ["--force"]):
        code, err = _cli(
            ["sweep", "--config", str(config), "--out", str(directory), "--quiet", *extra], capsys
        )
        assert code == 2 and str(directory) in err
    assert list(directory.iterdir()) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results", "sweep.toml"]


def test_an_output_under_a_file_is_refused_and_nothing_created(tmp_path, capsys):
    config = tmp_path / "sweep.toml"
    config.write_text('name = "t"\npoint = "toy"\n[grid]\nx = [0.0]\n')
    blocker = tmp_path / "plain"
    blocker.write_text("x")
    out = blocker / "sub" / "o.jsonl"
    code, err = _cli(["sweep", "--config", str(config), "--out", str(out), "--quiet"], capsys)
    assert code == 2 and str(blocker) in err
    assert blocker.read_text() == "x"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plain", "sweep.toml"]


def test_sweeps_too_large_to_hold_and_absurd_worker_counts_are_refused(tmp_path):
    grid = {name: list(range(100)) for name in ("a", "b", "c", "d")}
    with pytest.raises(ConfigError, match=r"grid: 100 \(a\) x .* = 100000000 points"):
        SweepSpec(name="t", point="toy", grid=grid)
    with pytest.raises(ConfigError, match="n_samples"):
        SweepSpec(name="t", point="toy", random={"x": [0.0, 1.0]}, n_samples=10**9, seed=0)
    for n_workers in (0, 10**6, 2.0, True):
        with pytest.raises(InvalidInputError, match="n_workers"):
            run_sweep(_spec(), tmp_path / "o.jsonl", n_workers=n_workers, progress=False)
    with pytest.raises(InvalidInputError, match="wait"):
        run_sweep(_spec(), tmp_path / "o.jsonl", wait="yes", progress=False)
    assert list(tmp_path.iterdir()) == []


def test_a_config_that_is_not_utf8_is_a_config_error_naming_it(tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_bytes('name = "\u00e9"\npoint = "toy"\n[grid]\nx = [1.0]\n'.encode("latin-1"))
    with pytest.raises(ConfigError, match="sweep.toml.*UTF-8"):
        SweepSpec.from_toml(path)


def _closed_port_address() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    return f"tcp://127.0.0.1:{port}"


def test_a_failed_scheduler_connect_leaves_no_file_and_no_directory(tmp_path, monkeypatch, capsys):
    pytest.importorskip("distributed")
    monkeypatch.setattr(sweep_module, "SCHEDULER_CONNECT_TIMEOUT", CONNECT_TIMEOUT)
    address = _closed_port_address()
    out = tmp_path / "new" / "dir" / "out.jsonl"
    with pytest.raises(InvalidInputError, match="cannot start or reach"):
        run_sweep(_spec(), out, scheduler=address, progress=False)
    assert list(tmp_path.iterdir()) == []
    # Through the CLI too, and a plain rerun is not blocked by a leftover.
    out = tmp_path / "out.jsonl"
    config = tmp_path / "sweep.toml"
    config.write_text('name = "t"\npoint = "toy"\n[grid]\nx = [0.0, 0.5]\n')
    argv = ["sweep", "--config", str(config), "--out", str(out), "--quiet"]
    code, err = _cli([*argv, "--scheduler", address], capsys)
    assert code == 2 and address in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sweep.toml"]
    code, err = _cli([*argv, "--workers", "1"], capsys)
    assert code == 0, err
    assert len(_ids(out)) == 2


def test_a_failed_scheduler_connect_with_force_keeps_the_old_records(tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr(sweep_module, "SCHEDULER_CONNECT_TIMEOUT", CONNECT_TIMEOUT)
    out = tmp_path / "out.jsonl"
    run_sweep(_spec(), out, n_workers=1, max_points=2, progress=False)
    before = out.read_bytes()
    with pytest.raises(InvalidInputError, match="cannot start or reach"):
        run_sweep(_spec(), out, scheduler=_closed_port_address(), force=True, progress=False)
    assert out.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.jsonl"]


@pytest.mark.parametrize(
    "text",
    ["\nDear diary, a blank line first\n", None],
    ids=["blank-first-line", "record-then-notes"],
)
def test_force_never_overwrites_a_file_that_is_not_all_records(tmp_path, text):
    """--force replaces a sweep record file; a file with any other line is left byte-identical."""
    from fuzzypdc.study.sweep import SweepSpec, run_sweep

    spec = SweepSpec(name="t", point="toy", grid={"x": [0.1]})
    out = tmp_path / "out.jsonl"
    if text is None:  # a real record file, then the user's own notes appended to it
        run_sweep(spec, out, n_workers=1, progress=False)
        text = out.read_text(encoding="utf-8") + "my analysis of these results\n"
    out.write_text(text, encoding="utf-8")
    before = out.read_bytes()
    with pytest.raises(InvalidInputError, match="left untouched"):
        run_sweep(spec, out, n_workers=1, force=True, progress=False)
    assert out.read_bytes() == before
