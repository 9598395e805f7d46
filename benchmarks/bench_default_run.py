"""The default ``fuzzypdc run``, warm: wall time in total and per section, beside baselines.

Rows, all measured in this run:

- ``import``: ``python -c "import fuzzypdc"``, the floor of any command (median of 3);
- ``fuzzypdc run --quiet``: the real command (a fresh process, warm numba cache), wall time;
- per section: the study with its worker (`fuzzypdc.study.runner.compute_study`,
  ``background=True``, as ``fuzzypdc run`` sets it), and the same study computed in order in
  one process (``background=False``: the baseline, the previous behaviour), each
  section's wall time from the progress hook (``report``: results.json, the figures, the
  pages), and the ratio baseline / figure.

Before any number is printed the two studies' ``results.json`` are compared, every number,
string and flag except the timings (the keys in `IGNORED`): a difference stops the run (exit
2).  The first study run also warms the numba cache of a fresh checkout; its time is not used.
Timings from a loaded machine (``load_average`` above the core count) are not comparable.

    PYTHONPATH=src .venv/bin/python benchmarks/bench_default_run.py [--quick] [--out FILE]
        [--baseline-src OTHER/src]

``--baseline-src`` also times ``fuzzypdc run`` of another checkout (main, say) right after this
one's, and compares the two ``results.json`` (timings aside): the row "baseline checkout".

``--quick`` skips the ``fuzzypdc run`` row and the warm-up (about 3 minutes instead of 5 on two
free cores).  Writes ``benchmarks/results/default_run.json`` by default.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time

from _harness import machine as _machine

from fuzzypdc.io import write_json

OUT = pathlib.Path(__file__).resolve().parent / "results" / "default_run.json"
SRC = pathlib.Path(__file__).resolve().parent.parent / "src"
TARGET_S = 30.0
#: Keys of results.json that hold timings (or the solver's iteration record), not results.
IGNORED = {
    "elapsed_seconds",
    "elapsed_s",
    "elapsed",
    "timings",
    "build_time",
    "solve_time",
    "total_time",
    "generated",
}

# Runs in a fresh interpreter: one study, section times from the progress hook.
_CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
from pathlib import Path
from fuzzypdc.report import study as rs
from fuzzypdc.study.config import load_config
out, background = Path(sys.argv[1]), sys.argv[2] == "1"
marks = []
step = rs._Progress.step
def mark(self, label):
    marks.append((label, time.perf_counter()))
    return step(self, label)
rs._Progress.step = mark
# CPU seconds of the worker process, read from /proc before the pool is shut down (the worker
# is the forkserver's child: its time never reaches this process's rusage)
from fuzzypdc.study import runner
worker_cpu = []
exit_ = runner._Background.__exit__
def count(self, *exc):
    import os
    tick = os.sysconf("SC_CLK_TCK")
    for proc in (getattr(self._pool, "_processes", None) or {}).values():
        try:
            with open(f"/proc/{proc.pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            worker_cpu.append((int(fields[11]) + int(fields[12])) / tick)
        except OSError:
            pass
    return exit_(self, *exc)
runner._Background.__exit__ = count
t_import = time.perf_counter() - t0
config = load_config()
t_start = time.perf_counter()
rs.run_study(config, out, force=True, quiet=True, background=background)
t_end = time.perf_counter()
sections, prev = {}, t_start
for label, t in marks:
    sections[label] = t - prev
    prev = t
import resource
ru = resource.getrusage(resource.RUSAGE_SELF)
print(json.dumps({"import": t_import, "study": t_end - t_start, "sections": sections,
                  "cpu_main": ru.ru_utime + ru.ru_stime, "cpu_worker": sum(worker_cpu)}))
"""


def _env(src: pathlib.Path = SRC) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(src) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def study_run(out: pathlib.Path, *, background: bool, src: pathlib.Path = SRC) -> dict:
    """One study in a fresh process: total and per-section wall times [s], CPU seconds."""
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", _CHILD, str(out), "1" if background else "0"],
        env=_env(src),
        capture_output=True,
        text=True,
        check=False,
    )
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"the study failed:\n{proc.stderr[-4000:]}")
    doc = json.loads(proc.stdout.strip().splitlines()[-1])
    doc["process_wall"] = wall
    return doc


def command_run(out: pathlib.Path, src: pathlib.Path = SRC) -> float:
    """Wall time [s] of ``python -m fuzzypdc.cli run --out OUT --quiet --force`` on ``src``."""
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "fuzzypdc.cli", "run", "--out", str(out), "--quiet", "--force"],
        env=_env(src),
        check=True,
        capture_output=True,
    )
    return time.perf_counter() - t0


def import_floor(repeats: int = 3) -> float:
    """Median wall time [s] of ``python -c "import fuzzypdc"``."""
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import fuzzypdc"], env=_env(), check=True)
        samples.append(time.perf_counter() - t0)
    return sorted(samples)[len(samples) // 2]


def differences(a, b, path: str = "") -> list:
    """Every place where two results.json documents differ, timings aside."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            if k in IGNORED:
                continue
            if k not in a or k not in b:
                out.append(f"{path}/{k}: present in one only")
            else:
                out.extend(differences(a[k], b[k], f"{path}/{k}"))
        return out
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: length {len(a)} vs {len(b)}"]
        out = []
        for i, (x, y) in enumerate(zip(a, b)):
            out.extend(differences(x, y, f"{path}[{i}]"))
        return out
    return [] if a == b else [f"{path}: {a!r} vs {b!r}"]


def machine() -> dict:
    """`_harness.machine` with the versions this benchmark depends on."""
    return _machine(("numpy", "scipy", "cvxpy", "clarabel", "numba", "matplotlib"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="no command row, no warm-up")
    ap.add_argument("--out", type=pathlib.Path, default=OUT, help="JSON file to write")
    ap.add_argument(
        "--baseline-src",
        type=pathlib.Path,
        default=None,
        help="the src folder of another checkout (e.g. main): its fuzzypdc run is timed right "
        "after this one's, and the two results.json are compared (timings aside)",
    )
    args = ap.parse_args(argv)
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="bench_default_run_"))
    load_start = list(os.getloadavg())
    try:
        if not args.quick:
            study_run(tmp / "warm", background=True)  # numba cache of a fresh checkout
        floor = import_floor()
        fast = study_run(tmp / "background", background=True)
        base = study_run(tmp / "serial", background=False)
        new = json.loads((tmp / "background" / "results.json").read_text())
        old = json.loads((tmp / "serial" / "results.json").read_text())
        diff = differences(old, new)
        if diff:
            print(f"results.json differ in {len(diff)} place(s), timings aside:")
            print("\n".join(diff[:40]))
            return 2
        command = None if args.quick else command_run(tmp / "command")
        other, other_diff, other_study = None, None, None
        if args.baseline_src is not None:
            other_study = study_run(
                tmp / "baseline_study", background=True, src=args.baseline_src.resolve()
            )
        if args.baseline_src is not None:
            if command is not None:
                other = command_run(tmp / "baseline", args.baseline_src.resolve())
            theirs = json.loads((tmp / "baseline_study" / "results.json").read_text())
            other_diff = differences(theirs, new)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    rows = []
    for label in base["sections"]:  # "report": results.json, the figures and the pages
        b, f = base["sections"][label], fast["sections"].get(label, float("nan"))
        rows.append({"row": label, "figure_s": f, "baseline_s": b, "ratio": b / f if f else None})
    rows.append(
        {
            "row": "study + report (in process)",
            "figure_s": fast["study"],
            "baseline_s": base["study"],
            "ratio": base["study"] / fast["study"],
        }
    )
    rows.append(
        {
            "row": "process (import + study + report)",
            "figure_s": fast["process_wall"],
            "baseline_s": base["process_wall"],
            "ratio": base["process_wall"] / fast["process_wall"],
        }
    )
    rows.append(
        {
            "row": "CPU: this process + the worker",
            "figure_s": fast["cpu_main"] + fast["cpu_worker"],
            "baseline_s": base["cpu_main"],
            "ratio": base["cpu_main"] / (fast["cpu_main"] + fast["cpu_worker"]),
            "main_s": fast["cpu_main"],
            "worker_s": fast["cpu_worker"],
        }
    )
    if other_study is not None:
        for label, key in (
            ("wall, baseline checkout", "process_wall"),
            ("CPU, baseline checkout", None),
        ):
            mine = fast[key] if key else fast["cpu_main"] + fast["cpu_worker"]
            theirs = (
                other_study[key] if key else other_study["cpu_main"] + other_study["cpu_worker"]
            )
            rows.append(
                {"row": label, "figure_s": mine, "baseline_s": theirs, "ratio": theirs / mine}
            )
    head = f"{'row':<36} {'background [s]':>15} {'in order [s]':>13} {'ratio':>7}"
    print(head)
    print("-" * len(head))
    for r in rows:
        print(f"{r['row']:<36} {r['figure_s']:>15.2f} {r['baseline_s']:>13.2f} {r['ratio']:>7.2f}")
    print(f"import fuzzypdc (floor): {floor:.2f} s")
    if command is not None:
        met = "met" if command <= TARGET_S else "not met"
        print(f"fuzzypdc run --quiet: {command:.1f} s (target <= {TARGET_S:g} s: {met})")
    if other is not None:
        print(
            f"fuzzypdc run --quiet of {args.baseline_src}: {other:.1f} s "
            f"(ratio {other / command:.2f})"
        )
    if other_diff is not None:
        print(
            f"results.json of {args.baseline_src}: "
            + ("identical, timings aside" if not other_diff else f"differ in {len(other_diff)}")
        )
        print("\n".join(other_diff[:40]))
    print("results.json: identical to the in-order study, timings aside")
    info = machine()
    info["load_average_start"] = load_start
    print(
        f"load average {load_start} at the start, {info['load_average']} at the end, "
        f"on {info['cores']} cores"
    )
    doc = {
        "what": __doc__.splitlines()[0],
        "baseline": "the same study computed in order in one process (background=False)",
        "quick": args.quick,
        "rows": rows,
        "import_floor_s": floor,
        "command_s": command,
        "baseline_src": None if args.baseline_src is None else str(args.baseline_src),
        "baseline_command_s": other,
        "baseline_differences": other_diff,
        "target_s": TARGET_S,
        "target_met": None if command is None else command <= TARGET_S,
        "machine": info,
    }
    write_json(args.out, doc)  # atomic; non-finite numbers as null
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
