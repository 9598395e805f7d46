"""Start-up time of the ``fuzzypdc`` command, beside the interpreter and ``import fuzzypdc``.

Three commands, each a fresh process with the same interpreter and environment, timed wall
clock (spawn to exit) and measured in the same run, interleaved so that a change of load hits
all three alike:

- ``python -c pass``: the interpreter alone (the floor no Python command can go below);
- ``python -c "import fuzzypdc"``: the package root (PEP 562 lazy exports);
- ``fuzzypdc --help``: the console script next to the interpreter (or ``python -m
  fuzzypdc.cli`` when there is none), which builds the whole parser.

Before anything is timed the outputs are checked: ``--help`` exits 0 and prints the usage line
and every command of `fuzzypdc.cli.COMMANDS`, and a process that builds the parser has loaded
neither numpy, cvxpy, numba nor matplotlib; a failed check stops the run (exit 2).  Every figure
is the median of the repeats with its interquartile range; the ratios are to ``python -c pass``
of the same run.  The target (issue 16): ``fuzzypdc --help`` in at most 0.3 s.  Timings from a
loaded machine (``load_average`` above the core count) are not comparable.

    PYTHONPATH=src .venv/bin/python benchmarks/bench_startup.py [--quick] [--out FILE]

writes ``benchmarks/results/startup.json`` by default.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import subprocess
import sys
import time

from _harness import machine as _machine
from _harness import summary as stats

from fuzzypdc.io import write_json

TARGET_HELP_S = 0.3
HEAVY = ("numpy", "cvxpy", "numba", "matplotlib")
OUT = pathlib.Path(__file__).resolve().parent / "results" / "startup.json"

#: Builds the parser as ``fuzzypdc --help`` does and prints the heavy modules it loaded.
_PROBE = (
    "import sys, fuzzypdc.cli as c; c._parser(); "
    f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))"
)


def help_command() -> tuple[list[str], str]:
    """The ``fuzzypdc --help`` command line and how it was found."""
    script = pathlib.Path(sys.executable).parent / "fuzzypdc"
    if script.is_file() and os.access(script, os.X_OK):
        return [str(script), "--help"], "console script"
    return [sys.executable, "-m", "fuzzypdc.cli", "--help"], "python -m fuzzypdc.cli"


def run(cmd) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, stdin=subprocess.DEVNULL)


def check(help_cmd) -> str | None:
    """None when the outputs are right, else what is wrong."""
    from fuzzypdc.cli import COMMANDS

    done = run(help_cmd)
    if done.returncode != 0:
        return f"{' '.join(help_cmd)} exited {done.returncode}: {done.stderr[-500:]}"
    if not done.stdout.startswith("usage: fuzzypdc"):
        return f"--help printed no usage line: {done.stdout[:200]!r}"
    missing = [name for name in COMMANDS if name not in done.stdout]
    if missing:
        return f"--help does not list the commands {missing}"
    probe = run([sys.executable, "-c", _PROBE])
    if probe.returncode != 0:
        return f"the import probe failed: {probe.stderr[-500:]}"
    loaded = probe.stdout.strip()
    if loaded:
        return f"building the parser loaded {loaded} (expected none of {', '.join(HEAVY)})"
    for cmd in ([sys.executable, "-c", "pass"], [sys.executable, "-c", "import fuzzypdc"]):
        done = run(cmd)
        if done.returncode != 0:
            return f"{' '.join(cmd)} exited {done.returncode}: {done.stderr[-500:]}"
    return None


def machine() -> dict:
    """`_harness.machine` plus what changes start-up times (the interpreter, .pyc writing)."""
    return _machine(
        ("numpy", "cvxpy", "numba", "matplotlib"),
        executable=sys.executable,
        # set: no .pyc is written, so every process compiles the modules it imports from source
        PYTHONDONTWRITEBYTECODE=os.environ.get("PYTHONDONTWRITEBYTECODE"),
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="few repeats")
    ap.add_argument("--out", type=pathlib.Path, default=OUT, help="JSON file to write")
    args = ap.parse_args(argv)
    repeats = 7 if args.quick else 31
    help_cmd, how = help_command()
    problem = check(help_cmd)
    if problem is not None:
        print(f"wrong output: {problem}")
        return 2
    commands = {
        "python -c pass": [sys.executable, "-c", "pass"],
        'python -c "import fuzzypdc"': [sys.executable, "-c", "import fuzzypdc"],
        "fuzzypdc --help": help_cmd,
    }
    samples = {name: [] for name in commands}
    for cmd in commands.values():  # one untimed run each: the file cache is warm
        run(cmd)
    for _ in range(repeats):
        for name, cmd in commands.items():
            t0 = time.perf_counter()
            done = run(cmd)
            samples[name].append(time.perf_counter() - t0)
            if done.returncode != 0:
                print(f"{name} exited {done.returncode} while timed: {done.stderr[-500:]}")
                return 2
    base = stats(samples["python -c pass"])
    rows = []
    for name in commands:
        st = stats(samples[name])
        rows.append(
            {
                "command": name,
                "argv": commands[name],
                "wall_s": st,
                "ratio_over_python": st["median"] / base["median"],
                "over_python_s": st["median"] - base["median"],
            }
        )
    help_row = rows[-1]
    met = help_row["wall_s"]["median"] <= TARGET_HELP_S
    head = f"{'command':<30} {'wall time, s: median [q25, q75]':>34} {'/ python':>9} {'+ s':>8}"
    print(head)
    print("-" * len(head))
    for row in rows:
        st = row["wall_s"]
        cell = f"{st['median']:.3f} [{st['q25']:.3f}, {st['q75']:.3f}]"
        print(
            f"{row['command']:<30} {cell:>34} {row['ratio_over_python']:>9.2f} "
            f"{row['over_python_s']:>8.3f}"
        )
    print(f"fuzzypdc --help run as: {how}; {repeats} repeats, interleaved")
    print(
        f"target: fuzzypdc --help <= {TARGET_HELP_S} s: {'met' if met else 'NOT met'} "
        f"(median {help_row['wall_s']['median']:.3f} s)"
    )
    info = machine()
    print(
        f"load average {info['load_average']} on {info['cores']} cores; "
        f"PYTHONDONTWRITEBYTECODE={info['PYTHONDONTWRITEBYTECODE']}"
    )
    doc = {
        "what": __doc__.splitlines()[0],
        "quick": args.quick,
        "help_command": how,
        "heavy_modules_checked": list(HEAVY),
        "rows": rows,
        "target": {"fuzzypdc --help median_s at most": TARGET_HELP_S, "met": met},
        "machine": info,
    }
    write_json(args.out, doc)  # atomic; non-finite numbers as null
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
