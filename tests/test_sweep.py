"""Tests of study.sweep: config, resumable output, failures, pool and Dask backends, figures."""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
import warnings
from concurrent.futures import Future
from pathlib import Path

import numpy as np
import pytest

from fuzzypdc.cli.commands import sweep as sweep_command
from fuzzypdc.errors import ConfigError, InvalidInputError
from fuzzypdc.study.sweep import (
    CONFIG_KEYS,
    SweepSpec,
    _execute,
    _run_point,
    read_records,
    register_point,
    resolve_point,
    run_sweep,
    toy_point,
)

#: Two workers everywhere: the test machines have two cores.
N_WORKERS = 2

#: Seconds to wait for the interrupted subprocess to write its first records, and to exit.
SUBPROCESS_TIMEOUT = 60.0

GRID_X = [-1.0, -0.5, 0.0, 0.5, 1.0, 1.5]
GRID_Y = [-0.5, 0.5]


def _toy_spec(**fixed) -> SweepSpec:
    return SweepSpec(name="toy", point="toy", grid={"x": GRID_X, "y": GRID_Y}, fixed=fixed)


def _markers(marker_dir: Path, prefix: str = "ran-") -> dict[str, int]:
    """Executions per point, counted from the toy point's marker files."""
    counts: dict[str, int] = {}
    for f in marker_dir.iterdir():
        if f.name.startswith(prefix):
            key = f.name[len(prefix) :].rsplit("-", 2)[0]
            counts[key] = counts.get(key, 0) + 1
    return counts


def _key(params: dict) -> str:
    return f"{params['x']!r}_{params.get('y', 0.0)!r}"


def _file_ids(path: Path) -> list[str]:
    return [json.loads(line)["id"] for line in path.read_text().splitlines() if line.strip()]


def _comparable(records) -> dict[str, tuple]:
    """What must not depend on the backend: params, status, result, error type and message."""
    out = {}
    for r in records:
        err = r["error"]
        out[r["id"]] = (
            json.dumps(r["params"], sort_keys=True),
            r["status"],
            json.dumps(r["result"], sort_keys=True),
            None if err is None else (err["type"], err["message"]),
        )
    return out


@pytest.fixture(scope="module")
def dask_cluster():
    distributed = pytest.importorskip("distributed")
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "Port .* is already in use", UserWarning)
        cluster = distributed.LocalCluster(
            n_workers=N_WORKERS,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            silence_logs=40,
        )
    try:
        yield cluster
    finally:
        cluster.close()


# ------------------------------------------------------------------------------------- config


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "sweep.toml"
    path.write_text(textwrap.dedent(text))
    return path


def test_unknown_config_key_names_key_file_and_accepted_keys(tmp_path):
    path = _write(
        tmp_path,
        """
        name = "t"
        point = "toy"
        n_sample = 3
        [grid]
        x = [0.0, 1.0]
        """,
    )
    with pytest.raises(ConfigError, match="n_sample") as info:
        SweepSpec.from_toml(path)
    message = str(info.value)
    assert str(path) in message
    assert all(key in message for key in CONFIG_KEYS)


@pytest.mark.parametrize(
    ("body", "match"),
    [
        ("[grid]\nx = []", "grid.x: expected a non-empty list"),
        ("[random]\nx = [0.0, 1.0]\n", "n_samples"),
        ("n_samples = 4\n[random]\nx = [0.0, 1.0]\n", "seed"),
        ("n_samples = 4\nseed = 1\n[random]\nx = [1.0, 0.0]\n", "random.x"),
        ("[grid]\nx = [0.0]\n[random]\ny = [0.0, 1.0]", "exactly one of"),
        ("seed = 3\n[grid]\nx = [0.0]", "seed: only for a 'random' sweep"),
        ("[grid]\nx = [0.0]\n[fixed]\nx = 1.0", "both swept and fixed"),
        ('[grid]\n"not valid" = [0.0]', "identifier"),
    ],
)
def test_bad_config_values_are_config_errors_naming_the_key(tmp_path, body, match):
    path = _write(tmp_path, f'name = "t"\npoint = "toy"\n{body}\n')
    with pytest.raises(ConfigError, match=match) as info:
        SweepSpec.from_toml(path)
    assert str(path) in str(info.value)


def test_ids_are_stable_and_cover_point_params_and_fixed():
    a = _toy_spec(sleep=0.0).points()
    b = _toy_spec(sleep=0.0).points()
    c = _toy_spec(sleep=0.001).points()
    assert [p.id for p in a] == [p.id for p in b]
    assert len({p.id for p in a}) == len(GRID_X) * len(GRID_Y)
    assert not {p.id for p in a} & {p.id for p in c}
    # Grid order: last parameter fastest.
    assert [p.params for p in a[:2]] == [{"x": -1.0, "y": -0.5}, {"x": -1.0, "y": 0.5}]


def test_random_sample_is_seeded_in_range_and_extends():
    def spec(n, seed):
        return SweepSpec(
            name="r",
            point="toy",
            random={"x": [-2.0, -1.0], "y": [3.0, 4.0]},
            n_samples=n,
            seed=seed,
        )

    five, eight, other = spec(5, 7).points(), spec(8, 7).points(), spec(5, 8).points()
    assert [p.id for p in eight[:5]] == [p.id for p in five]
    assert [p.params for p in other] != [p.params for p in five]
    xs = np.array([p.params["x"] for p in eight])
    ys = np.array([p.params["y"] for p in eight])
    assert np.all((xs >= -2.0) & (xs < -1.0)) and np.all((ys >= 3.0) & (ys < 4.0))


def test_unknown_point_and_bad_signature_are_config_errors(tmp_path):
    with pytest.raises(ConfigError, match="not a registered point"):
        resolve_point("no-such-point")
    with pytest.raises(ConfigError, match="cannot import module"):
        resolve_point("no_such_module_xyz:f")
    spec = SweepSpec(name="t", point="toy", grid={"x": [0.0], "gain": [1.0]})
    with pytest.raises(ConfigError, match="gain"):
        run_sweep(spec, tmp_path / "out.jsonl", progress=False)
    assert not (tmp_path / "out.jsonl").exists()


def test_import_path_resolves_and_registry_refuses_a_taken_name():
    assert resolve_point("fuzzypdc.study.sweep:toy_point") is resolve_point("toy")
    with pytest.raises(InvalidInputError, match="already taken"):

        @register_point("toy")
        def other(*, x):
            return {}


# ---------------------------------------------------------------------------- output handling


def test_existing_output_is_not_overwritten_without_resume_or_force(tmp_path):
    out = tmp_path / "out.jsonl"
    out.write_text("precious\n")
    spec = SweepSpec(name="t", point="toy", grid={"x": [0.0, 0.5]})
    with pytest.raises(InvalidInputError, match="exists.*resume.*force"):
        run_sweep(spec, out, progress=False)
    assert out.read_text() == "precious\n"
    # --force replaces a sweep's records only, never a file that is not a sweep record file.
    with pytest.raises(InvalidInputError, match="not a sweep record file"):
        run_sweep(spec, out, force=True, n_workers=1, progress=False)
    assert out.read_text() == "precious\n"
    out.write_text(
        json.dumps(
            {
                "id": "p00000-0",
                "index": 0,
                "params": {"x": 9.0},
                "status": "ok",
                "result": {},
                "error": None,
                "duration": 0.0,
                "worker": None,
            }
        )
        + "\n"
    )
    result = run_sweep(spec, out, force=True, n_workers=1, progress=False)
    assert result.n_ok == 2
    assert sorted(_file_ids(out)) == sorted(p.id for p in spec.points())


def test_resume_refuses_records_of_another_sweep(tmp_path):
    out = tmp_path / "out.jsonl"
    run_sweep(_toy_spec(), out, n_workers=N_WORKERS, max_points=2, progress=False)
    before = out.read_bytes()
    with pytest.raises(InvalidInputError, match="not a point of sweep"):
        run_sweep(_toy_spec(sleep=0.001), out, resume=True, progress=False)
    assert out.read_bytes() == before


# ------------------------------------------------------------------------ failures and deaths


def test_raising_and_nonfinite_points_are_recorded_and_the_rest_finish(tmp_path):
    out = tmp_path / "out.jsonl"
    spec = _toy_spec(fail_above=1.2, nonfinite_above=0.8)
    result = run_sweep(spec, out, n_workers=N_WORKERS, progress=False)
    by_x = {}
    for rec in result.records:
        by_x.setdefault(rec["params"]["x"], []).append(rec)
    assert result.n_points == len(result.records) == len(GRID_X) * len(GRID_Y)
    for x, recs in by_x.items():
        for rec in recs:
            if x > 1.2:
                assert rec["status"] == "error"
                assert rec["error"]["type"] == "InfeasibleLMIError"
                assert "x=1.5" in rec["error"]["message"]
                assert "toy_point" in rec["error"]["traceback"]
                assert rec["result"] is None
            elif x > 0.8:
                assert rec["status"] == "error"
                assert rec["error"]["type"] == "FloatingPointError"
                assert "result['value']" in rec["error"]["message"]
            else:
                assert rec["status"] == "ok", rec
                assert rec["result"]["value"] == pytest.approx(x * x + rec["params"]["y"])
    assert result.n_failed == 2 * len(GRID_Y) and result.n_ok == 4 * len(GRID_Y)
    assert result.summary()["errors"] == {"InfeasibleLMIError": 2, "FloatingPointError": 2}
    assert read_records(out) == result.records


def test_a_dying_worker_has_its_point_rescheduled_on_the_pool(tmp_path):
    """Each y-block has a point that kills its worker while a point of the same block is known
    to be running on the other worker (blocked at a gate that never opens, on its first run).

    The breakage terminates the other worker and fails every future in flight; the contract
    (see `_execute`): what reached the parent is kept, the cut-off and queued points run again,
    nothing finished runs twice.
    """
    markers = tmp_path / "m"
    markers.mkdir()
    spec = SweepSpec(
        name="t",
        point="toy",
        grid={"y": GRID_Y, "x": GRID_X},  # y outer: each block of x holds its dying point
        fixed={
            "die_at": 0.5,
            "die_when_blocked": True,
            "block_above": 1.2,  # x = 1.5, after the dying point in each block
            "block_times": 1,
            "gate": str(tmp_path / "never"),
            "marker_dir": str(markers),
        },
    )
    result = run_sweep(spec, tmp_path / "out.jsonl", n_workers=N_WORKERS, progress=False)
    assert result.n_ok == len(result.records) == len(GRID_X) * len(GRID_Y), result.summary()
    assert sorted(_file_ids(tmp_path / "out.jsonl")) == sorted(r["id"] for r in result.records)
    # It really died, once per y, each time while the blocked point was in flight ...
    assert len(list(markers.glob("died-*"))) == len(GRID_Y)
    assert _markers(markers, "blocked-") == {_key({"x": 1.5, "y": y}): 1 for y in GRID_Y}
    # ... which was cut off and rescheduled; every point (dying and blocked ones included)
    # finished exactly once: no result that reached the parent was lost and run again.
    counts = _markers(markers)
    assert {_key(r["params"]): counts.get(_key(r["params"])) for r in result.records} == {
        _key(r["params"]): 1 for r in result.records
    }


def test_a_point_that_always_kills_its_worker_is_recorded_after_the_retries(tmp_path):
    markers = tmp_path / "m"
    markers.mkdir()
    spec = SweepSpec(
        name="t",
        point="toy",
        grid={"x": [0.0, 0.25, 0.5, 0.75]},
        fixed={"die_at": 0.5, "die_times": 100, "marker_dir": str(markers)},
    )
    retries = 0
    result = run_sweep(
        spec, tmp_path / "out.jsonl", n_workers=N_WORKERS, retries=retries, progress=False
    )
    status = {r["params"]["x"]: r["status"] for r in result.records}
    assert status == {0.0: "ok", 0.25: "ok", 0.5: "error", 0.75: "ok"}
    dead = next(r for r in result.records if r["status"] == "error")
    assert dead["error"]["type"] == "WorkerDied"
    # Once in the crowd, then alone 1 + retries times.
    assert len(list(markers.glob("died-*"))) <= 2 + retries


# --------------------------------------------------------------------------- interrupt, resume


def test_resume_after_a_torn_write_recomputes_no_finished_point(tmp_path):
    markers = tmp_path / "m"
    markers.mkdir()
    out = tmp_path / "out.jsonl"
    spec = _toy_spec(marker_dir=str(markers))
    first = run_sweep(spec, out, n_workers=N_WORKERS, max_points=5, progress=False)
    assert first.n_run == 5 and first.n_remaining == len(GRID_X) * len(GRID_Y) - 5
    done_first = set(_file_ids(out))
    # A crash in the middle of writing the sixth record.
    with out.open("a") as fh:
        fh.write('{"id": "p00005-')
    with pytest.warns(RuntimeWarning, match="truncated last record"):
        second = run_sweep(spec, out, n_workers=N_WORKERS, resume=True, progress=False)
    assert second.n_skipped == 5 and second.n_run == len(GRID_X) * len(GRID_Y) - 5
    ids = _file_ids(out)
    assert sorted(ids) == sorted(p.id for p in spec.points())  # each exactly once
    assert done_first <= set(ids)
    counts = _markers(markers)
    assert all(counts[_key(p.params)] == 1 for p in spec.points())
    # Nothing left: a third resume runs nothing.
    third = run_sweep(spec, out, resume=True, progress=False)
    assert third.n_run == 0 and third.n_ok == len(ids)


def test_sigint_then_resume_loses_and_recomputes_no_finished_point(tmp_path):
    """Points 3.. wait at a gate, so the sweep cannot finish before the signal: SIGINT goes
    once the three free points are recorded, and the gate opens only after it (the running
    points must finish for the interrupt to return; no point is submitted after the signal)."""
    markers = tmp_path / "m"
    markers.mkdir()
    out = tmp_path / "out.jsonl"
    gate = tmp_path / "gate"
    n_points, n_free = 12, 3
    grid = {"x": [i / 10 for i in range(n_points)]}
    fixed = {"marker_dir": str(markers), "block_above": 0.25, "gate": str(gate)}
    spec = SweepSpec(name="t", point="toy", grid=grid, fixed=fixed)
    by_id = {p.id: p for p in spec.points()}
    free = {p.id for p in spec.points()[:n_free]}
    script = textwrap.dedent(
        f"""
        from fuzzypdc.study.sweep import SweepSpec, run_sweep
        if __name__ == "__main__":
            spec = SweepSpec(name="t", point="toy", grid={grid!r}, fixed={fixed!r})
            run_sweep(spec, {str(out)!r}, n_workers={N_WORKERS}, progress=False)
        """
    )
    proc = subprocess.Popen([sys.executable, "-c", script], stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + SUBPROCESS_TIMEOUT
        while not (out.exists() and len(_file_ids(out)) >= n_free):
            if time.monotonic() > deadline or proc.poll() is not None:
                pytest.fail(f"the sweep did not record {n_free} points (exit {proc.poll()})")
            time.sleep(0.02)
        # The others wait at the gate: exactly the free points are recorded.
        assert set(_file_ids(out)) == free
        os.kill(proc.pid, signal.SIGINT)
        gate.touch()
        _, stderr = proc.communicate(timeout=SUBPROCESS_TIMEOUT)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode != 0, stderr.decode()
    assert b"KeyboardInterrupt" in stderr
    done_before = set(_file_ids(out))
    # The records before the interrupt are kept; what was in flight (at most the window of
    # 2 * n_workers points) was awaited or cancelled, and nothing was submitted after it.
    assert free <= done_before
    assert len(done_before) <= n_free + 2 * N_WORKERS < n_points
    assert all(r["status"] == "ok" for r in read_records(out))
    # Every point that ran before the interrupt was recorded (running ones were awaited).
    ran_before = _markers(markers)
    assert ran_before == {_key(by_id[i].params): 1 for i in done_before}
    for f in markers.iterdir():
        f.unlink()
    result = run_sweep(spec, out, n_workers=N_WORKERS, resume=True, progress=False)
    ids = _file_ids(out)
    assert sorted(ids) == sorted(by_id)
    assert result.n_skipped == len(done_before) and result.n_ok == n_points
    counts = _markers(markers)
    assert counts == {_key(by_id[i].params): 1 for i in set(by_id) - done_before}


class _CtrlCWhileSubmitting:
    """A backend hit by Ctrl-C half-way through its first submit, the point already handed over
    (so it will run): the interrupt must wait until that point is tracked, then record it."""

    window = 1

    def __init__(self) -> None:
        self.n_submitted = 0
        self.submit_returned = False

    def submit(self, fn, point, fixed):
        self.n_submitted += 1
        future: Future = Future()
        future.set_result(_run_point(fn, point, fixed))
        signal.raise_signal(signal.SIGINT)
        for _ in range(1000):  # bytecodes at which Python runs the handler
            pass
        self.submit_returned = True
        return future

    def wait(self, futures):
        raise AssertionError("the held interrupt is raised before waiting")

    def interrupt(self, futures):
        return [f for f in futures if f.done()]

    def outcome(self, future):
        return future.result()


def test_ctrl_c_during_a_submit_is_held_until_the_point_is_tracked():
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    spec = SweepSpec(name="t", point="toy", grid={"x": [0.0, 0.5]})
    backend, emitted = _CtrlCWhileSubmitting(), []
    with pytest.raises(KeyboardInterrupt):
        _execute(backend, toy_point, {}, spec.points(), emitted.append, retries=0)
    assert backend.submit_returned and backend.n_submitted == 1
    assert [r["id"] for r in emitted] == [spec.points()[0].id]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored


# ---------------------------------------------------------------------------------- Dask


def test_local_pool_and_dask_clusters_give_the_same_records(tmp_path, dask_cluster):
    spec = _toy_spec(fail_above=1.2)
    pool = run_sweep(spec, tmp_path / "pool.jsonl", n_workers=N_WORKERS, progress=False)
    tcp = run_sweep(
        spec, tmp_path / "tcp.jsonl", scheduler=dask_cluster.scheduler_address, progress=False
    )
    local = run_sweep(
        spec, tmp_path / "local.jsonl", scheduler="local", n_workers=N_WORKERS, progress=False
    )
    assert dask_cluster.scheduler_address.startswith("tcp://127.0.0.1:")
    assert pool.backend == "pool" and local.backend == "dask-local"
    assert _comparable(pool.records) == _comparable(tcp.records) == _comparable(local.records)
    assert pool.n_failed == tcp.n_failed == 2
    # The points really ran in worker processes, not in the test process.
    for result in (pool, tcp, local):
        pids = {int(r["worker"].rsplit(":", 1)[1]) for r in result.records if r["worker"]}
        assert pids and os.getpid() not in pids
    assert _comparable(read_records(tmp_path / "tcp.jsonl")) == _comparable(pool.records)


def test_dask_reschedules_the_point_of_a_dying_worker(tmp_path, dask_cluster):
    markers = tmp_path / "m"
    markers.mkdir()
    spec = SweepSpec(
        name="t",
        point="toy",
        grid={"x": [0.0, 0.25, 0.5]},
        fixed={"die_at": 0.25, "marker_dir": str(markers)},
    )
    result = run_sweep(
        spec, tmp_path / "out.jsonl", scheduler=dask_cluster.scheduler_address, progress=False
    )
    assert result.n_ok == 3
    assert len(list(markers.glob("died-*"))) == 1


def test_n_workers_with_a_scheduler_address_is_refused(tmp_path):
    with pytest.raises(InvalidInputError, match="n_workers"):
        run_sweep(_toy_spec(), tmp_path / "o.jsonl", scheduler="tcp://127.0.0.1:1", n_workers=2)
    with pytest.raises(InvalidInputError, match="scheduler"):
        run_sweep(_toy_spec(), tmp_path / "o.jsonl", scheduler="cluster-please")


# ---------------------------------------------------------------------------------- CLI


def _cli(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="fuzzypdc")
    sweep_command.add_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(argv)
    return args.run(args)  # how fuzzypdc.cli dispatches


def test_cli_bad_config_exits_2_naming_key_and_file(tmp_path, capsys):
    path = _write(tmp_path, 'name = "t"\npoint = "toy"\nworkers = 3\n[grid]\nx = [0.0]\n')
    code = _cli(["sweep", "--config", str(path), "--out", str(tmp_path / "o.jsonl")])
    err = capsys.readouterr().err
    assert code == 2
    assert "workers" in err and str(path) in err
    assert not (tmp_path / "o.jsonl").exists()


def test_cli_runs_resumes_and_prints_json(tmp_path, capsys):
    path = _write(
        tmp_path,
        """
        name = "cli"
        point = "toy"
        [grid]
        x = [0.0, 0.5, 2.0]
        [fixed]
        fail_above = 1.0
        """,
    )
    out = str(tmp_path / "o.jsonl")
    base = ["sweep", "--config", str(path), "--out", out, "--workers", "2", "--quiet"]
    assert _cli([*base, "--max-points", "2", "--json"]) == 0
    first = json.loads(capsys.readouterr().out)
    assert (first["n_run"], first["n_remaining"]) == (2, 1)
    assert _cli(base) == 2  # exists, neither --resume nor --force
    assert "--resume" in capsys.readouterr().err
    assert _cli([*base, "--resume", "--json"]) == 0
    second = json.loads(capsys.readouterr().out)
    assert (second["n_run"], second["n_skipped"], second["n_failed"]) == (1, 2, 1)
    assert second["errors"] == {"InfeasibleLMIError": 1}


# ------------------------------------------------------------------------------- figures


def test_figures_show_the_feasibility_and_decay_rate_of_the_records(tmp_path):
    plots_sweep = pytest.importorskip("fuzzypdc.report.plots.sweep")
    xs = [-1.0, -0.5, 0.0, 0.5, 1.0]
    spec = SweepSpec(
        name="f", point="toy", grid={"x": xs, "y": [-0.9, 0.0, 0.9]}, fixed={"fail_above": 0.75}
    )
    # The figures only read records: make them in-process with the workers' own wrapper.
    records = [_run_point(toy_point, p, dict(spec.fixed)) for p in spec.points()]
    assert {r["status"] for r in records} == {"ok", "error"}
    fig = plots_sweep.feasibility_heatmap(records, x="x", y="y")
    Z = np.ma.filled(fig.axes[0].images[0].get_array(), np.nan)
    for i, y in enumerate([-0.9, 0.0, 0.9]):
        for j, x in enumerate(xs):
            # x > 0.75 raised InfeasibleLMIError: drawn infeasible.
            expected = float(x <= 0.75 and np.hypot(x, y) <= 1.0)
            assert Z[i, j] == expected, (x, y)
    _, _, D = plots_sweep.sweep_grid(records, "decay_rate", x="x", y="y")
    assert D[1, 2] == pytest.approx(1.0)  # x = y = 0
    assert np.isnan(D[0, 0])  # outside the disc: no decay rate
    heat = plots_sweep.sweep_heatmap(records, "decay_rate")
    heat.savefig(tmp_path / "decay.png")
    assert (tmp_path / "decay.png").stat().st_size > 0
    dist = plots_sweep.metric_distributions(records, ["value", "decay_rate"], by="y")
    assert len(dist.axes) == 2
    assert [t.get_text() for t in dist.axes[0].get_xticklabels()] == ["-0.9", "0.0", "0.9"]
    with pytest.raises(InvalidInputError, match="no finite values"):
        plots_sweep.metric_distributions(records, ["no_such_metric"])
