"""The numbered scripts in examples/ run headless and print what they promise.

Each example runs in a process of its own, as ``python examples/NN_name.py OUT`` in an empty
working folder.  `REAL_PROCESS` start a new interpreter each; the others are forked, one at a
time, from one interpreter that has imported numpy, scipy, matplotlib, cvxpy and fuzzypdc once
for the module (`_RUNNER`): the child runs the script as ``__main__`` with its own argv, working
folder, standard streams and interpreter exit (atexit, threads), and its exit status is the
script's; only the imports are not paid again (about 1.7 s of CPU per script).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
#: Seconds one example may take (the slowest does one 16-rule LMI solve and two simulations).
TIMEOUT = 120

CASES = {
    "01_reference_signals.py": ["v_R_max = 3.000000", "figure:"],
    "02_type1_design.py": ["T-S model: 16 rules", "certified: True", "local poles:"],
    "03_simulate_and_compare.py": ["type-1 design certified: True", "classical", "figure:"],
    "04_custom_ts_model.py": ["certified: True", "all settled: True"],
    "05_sweep.py": ["ok: 9, failed: 0", "resumed: 9 points already done, 0 run"],
    "06_cart_pendulum.py": [
        "outer bounds are rigorous",
        "<Design certified (tanaka-wang",
        "decay rate 0.5",
        "all stayed inside the certified level set",
        "time outside the premise box 0 s",
    ],
    "07_compare_with_lqr.py": ["rule 3 (", "LQR", "certifies nothing", "(<= 1: inside the set)"],
    "08_ball_and_beam.py": [
        "<Design certified",
        "solve_ivp: 3 trajectories",
        "rk4: 3 trajectories",
        "all stayed inside the certified level set",
    ],
    "09_it2_uncertain_mass.py": [
        "<IT2Design certified (membership-dependent",
        "naive IT2 model refused",
        "m = 1.5 kg",
        "m = 2.5 kg",
        "all stayed inside the certified level set",
    ],
}
#: The issue's promise: a user script of at most this many lines, design to simulation.
SHORT_SCRIPT_LINES = 30
TUTORIAL = EXAMPLES.parent / "docs" / "tutorial.md"


def test_every_example_is_tested():
    assert sorted(p.name for p in EXAMPLES.glob("[0-9][0-9]_*.py")) == sorted(CASES)


#: Examples started as a new interpreter (the cheapest, and the sweep whose pool starts its own
#: processes); the others are forked from `_RUNNER`.
REAL_PROCESS = ("01_reference_signals.py", "05_sweep.py")

#: The interpreter the other examples are forked from.  It reads one request per line from
#: stdin (JSON: script, argv, cwd, files for stdout and stderr), forks, and answers one line
#: with the child's exit status.  The child leaves the loop: it runs the script with
#: `runpy.run_path` as ``__main__`` and then exits as the interpreter would after the script
#: (an uncaught exception: traceback and status 1; `SystemExit`: its status).
_RUNNER = """
import json, os, runpy, signal, sys, time
import numpy, scipy.integrate, scipy.linalg, matplotlib.pyplot, cvxpy, fuzzypdc
import fuzzypdc.synthesis, fuzzypdc.robot.simulation, fuzzypdc.pdc
try:
    import control
except ImportError:
    pass

def serve():
    for line in sys.stdin:
        job = json.loads(line)
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:
            return job
        deadline = time.monotonic() + job["timeout"]
        while True:
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                code = os.waitstatus_to_exitcode(status)
                break
            if time.monotonic() > deadline:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                code = "timeout"
                break
            time.sleep(0.01)
        print(json.dumps(code), flush=True)
    sys.exit(0)

job = serve()
null = os.open(os.devnull, os.O_RDONLY)
os.dup2(null, 0)
sys.stdin = open(0, closefd=False)
for fd, name in ((1, "stdout"), (2, "stderr")):
    os.dup2(os.open(job[name], os.O_WRONLY | os.O_CREAT | os.O_TRUNC), fd)
os.chdir(job["cwd"])
sys.argv = job["argv"]
sys.path[0] = os.path.dirname(job["argv"][0])
del job, null
runpy.run_path(sys.argv[0], run_name="__main__")
"""


@pytest.fixture(scope="module")
def forked(tmp_path_factory):
    """``run(argv, cwd)``: the script ``argv[0]`` forked from `_RUNNER`, as a
    `subprocess.CompletedProcess`."""
    logs = tmp_path_factory.mktemp("example-streams")
    runner = subprocess.Popen(
        [sys.executable, "-c", _RUNNER],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        cwd=logs,
        env=dict(os.environ, MPLBACKEND="Agg"),
    )

    def run(argv, cwd) -> subprocess.CompletedProcess:
        out, err = logs / "stdout", logs / "stderr"
        job = {"argv": argv, "cwd": str(cwd), "stdout": str(out), "stderr": str(err)}
        runner.stdin.write(json.dumps({**job, "timeout": TIMEOUT}) + "\n")
        runner.stdin.flush()
        answer = runner.stdout.readline()
        assert answer, f"the example runner ended (exit {runner.poll()})"
        code = json.loads(answer)
        assert code != "timeout", f"{argv[0]} took more than {TIMEOUT} s"
        return subprocess.CompletedProcess(argv, code, out.read_text(), err.read_text())

    yield run
    runner.stdin.close()
    try:
        runner.wait(timeout=TIMEOUT)
    finally:
        if runner.poll() is None:
            runner.kill()
            runner.wait()


def _real(argv, cwd) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, *argv],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
        cwd=cwd,
        env=dict(os.environ, MPLBACKEND="Agg"),
    )


@pytest.mark.slow
@pytest.mark.parametrize("script", sorted(CASES))
def test_example_runs(script, tmp_path, request):
    start = _real if script in REAL_PROCESS else request.getfixturevalue("forked")
    # an example that wrote into its working folder would not touch the repo
    proc = start([str(EXAMPLES / script), str(tmp_path / "out")], cwd=tmp_path)
    assert proc.returncode == 0, f"{script} failed:\n{proc.stdout}\n{proc.stderr}"
    for expected in CASES[script]:
        assert expected in proc.stdout, f"{script}: {expected!r} not printed:\n{proc.stdout}"
    assert not any(p.is_file() for p in tmp_path.iterdir()), f"{script} wrote into its cwd"


def test_the_cart_pendulum_script_is_short():
    lines = (EXAMPLES / "06_cart_pendulum.py").read_text(encoding="utf-8").splitlines()
    assert len(lines) <= SHORT_SCRIPT_LINES


@pytest.mark.parametrize("script", ["06_cart_pendulum.py"])
def test_the_tutorial_shows_the_script_as_it_is(script):
    """docs/tutorial.md embeds the example between markers; the two cannot drift apart."""
    text = TUTORIAL.read_text(encoding="utf-8")
    begin, end = f"<!-- example: {script} -->\n```python\n", "```\n<!-- end example -->"
    assert begin in text, f"docs/tutorial.md does not embed {script}"
    shown = text.split(begin, 1)[1].split(end, 1)[0]
    assert shown == (EXAMPLES / script).read_text(encoding="utf-8")
