"""The CLI's error boundary, as a user meets it.

Every case asserts the exit code, that no traceback is printed, and that the message names the
input (the option, the file) and what was wrong.  Bad output paths are refused before any work,
so these cases are quick: none of them reaches a solver.  Each case calls `main` in this process
(file descriptors 1 and 2 captured, in the case's working folder, without ``FUZZYPDC_DEBUG``);
`PROCESS_CASES`, one or more of each command, run through a subprocess as well, as a user runs
them: the process boundary itself (the exit status of ``python -m fuzzypdc.cli``, its streams).
The signal tests stop the command at a point it reports itself (a marker file written from a
gate it then waits at), never after a sleep.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from fuzzypdc.cli import main
from fuzzypdc.cli._boundary import guarded
from fuzzypdc.cli._signals import Terminated
from fuzzypdc.errors import ConfigError, InfeasibleLMIError
from fuzzypdc.io import check_input_file, check_output_path, stdout_to_stderr

SRC = Path(__file__).resolve().parents[1] / "src"
#: Seconds any subprocess may take (bounded waits only; a loaded 2-core machine stays well under).
TIMEOUT = 240
#: Seconds to wait for a subprocess to reach its marker.
MARKER_TIMEOUT = 120
IS_ROOT = hasattr(os, "geteuid") and os.geteuid() == 0

SWEEP_TOML = 'name = "t"\npoint = "toy"\n[grid]\nx = [0.0, 0.5]\n'


def _env(**extra) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(SRC), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env.pop("FUZZYPDC_DEBUG", None)
    env.update(extra)
    return env


def _fuzzypdc(argv, cwd, **env) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "fuzzypdc.cli", *argv],
        cwd=cwd,
        env=_env(**env),
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
        stdin=subprocess.DEVNULL,
    )


@pytest.fixture
def files(tmp_path) -> Path:
    """A folder of bad (and a few good) inputs; the command runs in its subfolder ``work``."""
    (tmp_path / "work").mkdir()
    (tmp_path / "binary.toml").write_bytes(b"\x7fELF\x00\x01\x02[path]\n")
    (tmp_path / "latin1.toml").write_bytes('# café\n[path]\nlabel = "a"\n'.encode("latin-1"))
    (tmp_path / "confdir.toml").mkdir()
    (tmp_path / "bad.toml").write_text("[path\nlabel = 'a'\n")
    (tmp_path / "unknown.toml").write_text("[robot]\nwheel_radios = 0.05\n")
    (tmp_path / "label.toml").write_text('[path]\nlabel = "z"\n')
    (tmp_path / "cusp.toml").write_text("[path]\ncontrol_points = [[0, 0], [0, 0], [1, 1]]\n")
    (tmp_path / "afile").write_text("not a folder\n")
    (tmp_path / "existing").mkdir()
    (tmp_path / "existing" / "mine.txt").write_text("precious\n")
    (tmp_path / "existing.toml").write_text("# mine\n")
    (tmp_path / "sweep.toml").write_text(SWEEP_TOML)
    (tmp_path / "out.jsonl").write_text("")
    (tmp_path / "cfgdir").mkdir()
    (tmp_path / "cfgdir" / "study.toml").write_text("")
    return tmp_path


# (argv with {tmp} for the folder of `files`, exit code, strings the message must contain)
CASES = {
    # the command itself
    "no-command": ([], 2, ["usage", "COMMAND"]),
    "unknown-command": (["nosuch"], 2, ["invalid choice", "nosuch"]),
    "unknown-global-option": (["--bogus"], 2, ["unrecognized arguments", "--bogus"]),
    # run: configuration files of each bad kind
    "run-config-missing": (["run", "--config", "{tmp}/missing.toml"], 2, ["--config", "missing"]),
    "run-config-binary": (["run", "--config", "{tmp}/binary.toml"], 2, ["binary.toml", "binary"]),
    "run-config-latin1": (["run", "--config", "{tmp}/latin1.toml"], 2, ["latin1.toml", "UTF-8"]),
    "run-config-folder": (["run", "--config", "{tmp}/confdir.toml"], 2, ["confdir", "folder"]),
    "run-config-not-toml": (["run", "--config", "{tmp}/bad.toml"], 2, ["bad.toml", "TOML"]),
    "run-config-unknown-key": (
        ["run", "--config", "{tmp}/unknown.toml"],
        2,
        ["unknown.toml", "wheel_radios", "wheel_radius"],
    ),
    "run-config-empty-path": (["run", "--config", ""], 2, ["--config", "empty"]),
    # run: output folders
    "run-out-is-a-file": (["run", "--out", "{tmp}/afile"], 2, ["--out", "afile", "not a folder"]),
    "run-out-under-a-file": (["run", "--out", "{tmp}/afile/r"], 2, ["--out", "afile", "a file"]),
    "run-out-parent-missing": (
        ["run", "--out", "{tmp}/missing/r"],
        2,
        ["--out", "missing", "does not exist"],
    ),
    "run-out-unwritable": (["run", "--out", "/proc/fuzzypdc-r"], 2, ["--out", "not writable"]),
    "run-out-exists": (["run", "--out", "{tmp}/existing"], 2, ["--out", "existing", "--force"]),
    "run-out-dot-force": (["run", "--out", ".", "--force"], 2, ["--out", "current folder"]),
    "run-out-parent-of-cwd": (
        ["run", "--out", "{tmp}", "--force"],
        2,
        ["--out", "current folder"],
    ),
    "run-out-holds-config": (
        ["run", "--config", "{tmp}/cfgdir/study.toml", "--out", "{tmp}/cfgdir", "--force"],
        2,
        ["--out", "study.toml"],
    ),
    "run-out-empty": (["run", "--out", ""], 2, ["--out", "empty"]),
    "run-unknown-option": (["run", "--frobnicate"], 2, ["unrecognized arguments", "--frobnicate"]),
    # reference
    "reference-bad-path": (["reference", "--path", "z"], 2, ["--path", "invalid choice"]),
    "reference-config-binary": (
        ["reference", "--config", "{tmp}/binary.toml"],
        2,
        ["binary.toml", "binary"],
    ),
    "reference-config-latin1": (
        ["reference", "--config", "{tmp}/latin1.toml"],
        2,
        ["latin1.toml", "UTF-8"],
    ),
    "reference-config-folder": (
        ["reference", "--config", "{tmp}/confdir.toml"],
        2,
        ["confdir.toml", "folder"],
    ),
    "reference-config-bad-label": (
        ["reference", "--config", "{tmp}/label.toml"],
        2,
        ["label.toml", "label"],
    ),
    "reference-config-cusp": (["reference", "--config", "{tmp}/cusp.toml"], 2, ["s="]),
    # design: numbers at the boundary
    "design-decay-nan": (["design", "--decay-rate", "nan"], 2, ["--decay-rate", "'nan'"]),
    "design-decay-inf": (["design", "--decay-rate", "inf"], 2, ["--decay-rate", "finite"]),
    "design-decay-negative": (["design", "--decay-rate", "-1"], 2, ["--decay-rate", ">= 0"]),
    "design-decay-text": (["design", "--decay-rate", "fast"], 2, ["--decay-rate", "'fast'"]),
    "design-input-bound-negative": (
        ["design", "--input-bound", "-1"],
        2,
        ["--input-bound", "> 0"],
    ),
    "design-input-bound-zero": (["design", "--input-bound", "0"], 2, ["--input-bound", "> 0"]),
    "design-decay-with-max-decay": (
        ["design", "--objective", "max-decay", "--decay-rate", "1"],
        2,
        ["--decay-rate", "max-decay"],
    ),
    "design-bad-objective": (["design", "--objective", "best"], 2, ["--objective", "best"]),
    "design-bad-conditions": (["design", "--conditions", "x"], 2, ["--conditions"]),
    "design-config-latin1": (
        ["design", "--config", "{tmp}/latin1.toml"],
        2,
        ["latin1.toml", "UTF-8"],
    ),
    # compare
    "compare-budget-fraction": (
        ["compare", "--tune", "--budget", "2.5"],
        2,
        ["--budget", "'2.5'"],
    ),
    "compare-budget-zero": (["compare", "--tune", "--budget", "0"], 2, ["--budget", ">= 1"]),
    "compare-budget-without-tune": (["compare", "--budget", "5"], 2, ["--budget", "--tune"]),
    "compare-n-initial-zero": (["compare", "--n-initial", "0"], 2, ["--n-initial", ">= 1"]),
    "compare-n-initial-text": (["compare", "--n-initial", "x"], 2, ["--n-initial", "'x'"]),
    "compare-seed-negative": (["compare", "--seed", "-1"], 2, ["--seed", ">= 0"]),
    "compare-controllers-empty": (["compare", "--controllers", ""], 2, ["--controllers"]),
    "compare-scenarios-commas": (["compare", "--scenarios", ",,"], 2, ["--scenarios"]),
    "compare-out-is-a-file": (["compare", "--out", "{tmp}/afile"], 2, ["--out", "afile"]),
    "compare-out-exists": (
        ["compare", "--out", "{tmp}/existing"],
        2,
        ["--out", "existing", "--force"],
    ),
    "compare-out-under-a-file": (["compare", "--out", "{tmp}/afile/c"], 2, ["--out", "afile"]),
    "compare-force-without-out": (["compare", "--force"], 2, ["--force", "--out"]),
    "compare-unknown-controller": (
        ["compare", "--controllers", "nope", "--scenarios", "paper_a"],
        2,
        ["nope"],
    ),
    # sweep
    "sweep-no-config": (["sweep", "--out", "o.jsonl"], 2, ["--config", "required"]),
    "sweep-config-binary": (
        ["sweep", "--config", "{tmp}/binary.toml", "--out", "o.jsonl"],
        2,
        ["binary.toml", "binary"],
    ),
    "sweep-config-folder": (
        ["sweep", "--config", "{tmp}/confdir.toml", "--out", "o.jsonl"],
        2,
        ["confdir.toml", "folder"],
    ),
    "sweep-out-is-a-folder": (
        ["sweep", "--config", "{tmp}/sweep.toml", "--out", "{tmp}/existing"],
        2,
        ["--out", "existing", "folder"],
    ),
    "sweep-out-folder-resume": (
        ["sweep", "--config", "{tmp}/sweep.toml", "--out", "{tmp}/existing", "--resume"],
        2,
        ["--out", "existing", "folder"],
    ),
    "sweep-out-exists": (
        ["sweep", "--config", "{tmp}/sweep.toml", "--out", "{tmp}/out.jsonl"],
        2,
        ["--out", "out.jsonl", "--resume", "--force"],
    ),
    "sweep-out-parent-missing": (
        ["sweep", "--config", "{tmp}/sweep.toml", "--out", "{tmp}/missing/o.jsonl"],
        2,
        ["--out", "missing", "does not exist"],
    ),
    "sweep-out-is-the-config": (
        ["sweep", "--config", "{tmp}/sweep.toml", "--out", "{tmp}/sweep.toml", "--force"],
        2,
        ["--out", "sweep.toml"],
    ),
    "sweep-out-empty": (["sweep", "--config", "{tmp}/sweep.toml", "--out", ""], 2, ["--out"]),
    "sweep-resume-and-force": (
        ["sweep", "--config", "{tmp}/sweep.toml", "--out", "o.jsonl", "--resume", "--force"],
        2,
        ["--force", "not allowed"],
    ),
    "sweep-retry-failed-without-resume": (
        ["sweep", "--config", "{tmp}/sweep.toml", "--out", "o.jsonl", "--retry-failed"],
        2,
        ["--retry-failed", "--resume"],
    ),
    "sweep-workers-zero": (
        ["sweep", "--config", "{tmp}/sweep.toml", "--out", "o.jsonl", "--workers", "0"],
        2,
        ["--workers", ">= 1"],
    ),
    "sweep-workers-fraction": (
        ["sweep", "--config", "{tmp}/sweep.toml", "--out", "o.jsonl", "--workers", "1.5"],
        2,
        ["--workers", "'1.5'"],
    ),
    "sweep-retries-negative": (
        ["sweep", "--config", "{tmp}/sweep.toml", "--out", "o.jsonl", "--retries", "-1"],
        2,
        ["--retries", ">= 0"],
    ),
    "sweep-max-points-zero": (
        ["sweep", "--config", "{tmp}/sweep.toml", "--out", "o.jsonl", "--max-points", "0"],
        2,
        ["--max-points", ">= 1"],
    ),
    "sweep-figures-is-a-file": (
        ["sweep", "--config", "{tmp}/sweep.toml", "--out", "o.jsonl", "--figures", "{tmp}/afile"],
        2,
        ["--figures", "afile"],
    ),
    "sweep-figures-exists": (
        [
            "sweep",
            "--config",
            "{tmp}/sweep.toml",
            "--out",
            "o.jsonl",
            "--figures",
            "{tmp}/existing",
        ],
        2,
        ["--figures", "existing", "--force"],
    ),
    # init
    "init-exists": (["init", "{tmp}/existing.toml"], 2, ["existing.toml", "exists", "--force"]),
    "init-is-a-folder": (["init", "{tmp}/existing", "--force"], 2, ["existing", "folder"]),
    "init-parent-missing": (["init", "{tmp}/missing/s.toml"], 2, ["missing", "does not exist"]),
    "init-under-a-file": (["init", "{tmp}/afile/s.toml"], 2, ["afile", "a file"]),
    "init-unwritable": (["init", "/proc/fuzzypdc-s.toml"], 2, ["/proc", "not writable"]),
}


#: The cases that also run through a subprocess: the bare command and argparse's own errors, and
#: of each command a configuration file or an output path refused.
PROCESS_CASES = (
    "no-command",
    "unknown-global-option",
    "run-config-binary",
    "run-out-exists",
    "reference-config-cusp",
    "design-decay-nan",
    "compare-out-exists",
    "sweep-out-exists",
    "init-unwritable",
)


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_bad_input_exits_with_a_message_naming_it(case, files, in_process):
    _check_bad_input(case, files, in_process)


@pytest.mark.parametrize("case", PROCESS_CASES)
def test_bad_input_exits_the_process_with_a_message_naming_it(case, files):
    _check_bad_input(case, files, _fuzzypdc)


def _check_bad_input(case, files, command) -> None:
    template, code, needles = CASES[case]
    argv = [a.replace("{tmp}", str(files)) for a in template]
    before = _snapshot(files)
    done = command(argv, cwd=files / "work")
    assert done.returncode == code, done.stderr
    assert "Traceback" not in done.stderr, done.stderr
    for needle in needles:
        assert needle in done.stderr, (needle, done.stderr)
    # refused before any work: nothing written, nothing removed
    assert _snapshot(files) == before
    assert done.stdout == ""


def _snapshot(root: Path) -> dict:
    return {
        str(p.relative_to(root)): (p.read_bytes() if p.is_file() else None)
        for p in sorted(root.rglob("*"))
    }


@pytest.mark.skipif(IS_ROOT, reason="root may write into a read-only folder")
@pytest.mark.parametrize("command", ["run", "compare", "init"])
def test_output_under_a_read_only_folder_is_refused_at_once(command, tmp_path, in_process):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        target = str(ro / ("s.toml" if command == "init" else "out"))
        argv = [command, target] if command == "init" else [command, "--out", target]
        done = in_process(argv, cwd=tmp_path)
    finally:
        ro.chmod(0o755)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert "not writable" in done.stderr and str(ro) in done.stderr


def test_json_output_is_one_document_though_ipopt_prints(tmp_path):
    pytest.importorskip("casadi")
    done = _fuzzypdc(
        ["compare", "--controllers", "mpc", "--scenarios", "paper_a", "--n-initial", "1", "--json"],
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    doc = json.loads(done.stdout)  # the whole of stdout: one document, no banner before it
    assert [r["controller"] for r in doc["rows"]] == ["mpc"]
    assert "Ipopt" in done.stderr  # the banner went to stderr, not away


def test_stdout_to_stderr_moves_descriptor_1_and_restores_it(tmp_path):
    script = textwrap.dedent(
        """
        import os, sys
        from fuzzypdc.io import stdout_to_stderr
        with stdout_to_stderr():
            os.write(1, b"from C\\n")
            print("from python")
        print("document")
        """
    )
    done = subprocess.run(
        [sys.executable, "-c", script], env=_env(), capture_output=True, text=True, timeout=TIMEOUT
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout == "document\n"
    assert "from C" in done.stderr and "from python" in done.stderr


def test_stdout_to_stderr_disabled_changes_nothing(capsys):
    with stdout_to_stderr(False):
        print("kept")
    assert capsys.readouterr().out == "kept\n"


# ------------------------------------------------------------------ unexpected errors (bugs)

_BROKEN = """
import sys
import fuzzypdc.cli.commands.reference as cmd
def broken(args):
    raise {exc}
cmd.run = broken
from fuzzypdc.cli import main
sys.exit(main(["reference"]))
"""


@pytest.mark.parametrize(
    ("exc", "code", "needles"),
    [
        ("ValueError('min() arg is an empty sequence')", 1, ["bug", "ValueError", "empty seq"]),
        ("ZeroDivisionError('x')", 1, ["bug", "ZeroDivisionError", "FUZZYPDC_DEBUG"]),
        ("MemoryError()", 1, ["out of memory", "t_final"]),
        ("PermissionError(13, 'Permission denied', '/some/file')", 1, ["/some/file"]),
    ],
)
def test_an_unexpected_error_is_a_paragraph_not_a_traceback(
    exc, code, needles, tmp_path, monkeypatch, in_process
):
    import fuzzypdc.cli.commands.reference as cmd

    def broken(args):
        raise eval(exc)  # one of the expressions above

    monkeypatch.setattr(cmd, "run", broken)
    done = in_process(["reference"], cwd=tmp_path)
    _check_unexpected_error(done, code, needles)


def test_an_unexpected_error_ends_the_process_with_a_paragraph(tmp_path):
    done = subprocess.run(
        [sys.executable, "-c", _BROKEN.format(exc="ZeroDivisionError('x')")],
        env=_env(),
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    _check_unexpected_error(done, 1, ["bug", "ZeroDivisionError", "FUZZYPDC_DEBUG"])


def _check_unexpected_error(done, code, needles) -> None:
    assert done.returncode == code
    assert "Traceback" not in done.stderr
    for needle in needles:
        assert needle in done.stderr, (needle, done.stderr)
    assert len(done.stderr.strip().splitlines()) == 1  # one paragraph


def test_fuzzypdc_debug_adds_the_traceback(tmp_path, monkeypatch, in_process):
    import fuzzypdc.cli.commands.reference as cmd

    def broken(args):
        raise ValueError("boom")

    monkeypatch.setattr(cmd, "run", broken)
    done = in_process(["reference"], cwd=tmp_path, FUZZYPDC_DEBUG="1")
    assert done.returncode == 1
    assert "bug" in done.stderr and "Traceback" in done.stderr and "boom" in done.stderr


# ---------------------------------------------------------------------------------- signals

#: Runs ``fuzzypdc run`` with the study computation replaced by a gate: it writes the marker
#: (inside the temporary report folder's lifetime) and waits, bounded, for the signal.
_GATED_RUN = """
import sys, time
from pathlib import Path
import fuzzypdc.report.study as study
def gated(config, progress=None, **options):
    Path({marker!r}).touch()
    deadline = time.monotonic() + {wait}
    while time.monotonic() < deadline:
        time.sleep(0.01)
    raise SystemExit("the signal never came")
study.compute_study = gated
from fuzzypdc.cli import main
sys.exit(main(["run", "--out", {out!r}, "--quiet"] + {extra!r}))
"""

#: Stops the first import of numpy inside `main` (the heavy imports of the command) at a gate.
_GATED_IMPORT = """
import sys, time
from pathlib import Path
class Gate:
    def find_spec(self, name, path=None, target=None):
        if name == "numpy":
            Path({marker!r}).touch()
            deadline = time.monotonic() + {wait}
            while time.monotonic() < deadline:
                time.sleep(0.01)
        return None
sys.meta_path.insert(0, Gate())
assert "numpy" not in sys.modules
from fuzzypdc.cli import main
sys.exit(main(["run", "--out", {out!r}, "--quiet"]))
"""

SIGNALS = [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")]


def _run_until_marker(script: str, marker: Path, cwd: Path) -> subprocess.Popen:
    proc = subprocess.Popen(
        [sys.executable, "-c", script],
        cwd=cwd,
        env=_env(),
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + MARKER_TIMEOUT
    while not marker.exists():
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            out, err = proc.communicate()
            pytest.fail(f"no marker (exit {proc.returncode}): {err}")
        time.sleep(0.01)
    return proc


def _stop(proc: subprocess.Popen, signum) -> tuple[int, str, str]:
    proc.send_signal(signum)
    try:
        out, err = proc.communicate(timeout=TIMEOUT)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    return proc.returncode, out, err


@pytest.mark.parametrize(("signum", "code", "word"), SIGNALS, ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("force", [False, True], ids=["new", "force"])
def test_signal_during_run_exits_cleanly_and_leaves_no_temporary(
    signum, code, word, force, tmp_path
):
    out = tmp_path / "report"
    if force:
        out.mkdir()
        (out / "results.json").write_text("{}\n")
    marker = tmp_path / "started"
    script = _GATED_RUN.format(
        marker=str(marker), wait=MARKER_TIMEOUT, out=str(out), extra=["--force"] if force else []
    )
    proc = _run_until_marker(script, marker, tmp_path)
    assert list(tmp_path.glob(".report.tmp-*")), "the run should be inside its temporary folder"
    rc, stdout, stderr = _stop(proc, signum)
    assert rc == code, stderr
    assert "Traceback" not in stderr and word in stderr and stdout == ""
    assert not list(tmp_path.glob(".report.*")), list(tmp_path.iterdir())
    if force:  # the old report is untouched
        assert (out / "results.json").read_text() == "{}\n"
    else:
        assert not out.exists()


@pytest.mark.parametrize(("signum", "code", "word"), SIGNALS, ids=["SIGINT", "SIGTERM"])
def test_signal_while_the_heavy_modules_load_exits_cleanly(signum, code, word, tmp_path):
    marker = tmp_path / "importing"
    script = _GATED_IMPORT.format(marker=str(marker), wait=MARKER_TIMEOUT, out=str(tmp_path / "r"))
    proc = _run_until_marker(script, marker, tmp_path)
    rc, stdout, stderr = _stop(proc, signum)
    assert rc == code, stderr
    assert "Traceback" not in stderr and word in stderr
    assert not (tmp_path / "r").exists()


def test_sigterm_during_a_real_run_leaves_no_temporary(tmp_path):
    """The real study, stopped once its temporary report folder exists (the marker)."""
    out = tmp_path / "report"
    proc = subprocess.Popen(
        [sys.executable, "-m", "fuzzypdc.cli", "run", "--out", str(out), "--quiet"],
        cwd=tmp_path,
        env=_env(),
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + MARKER_TIMEOUT
    while not list(tmp_path.glob(".report.tmp-*")):
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"no temporary folder (exit {proc.returncode}): {proc.communicate()[1]}")
        time.sleep(0.01)
    rc, _, stderr = _stop(proc, signal.SIGTERM)
    assert rc == 143, stderr
    assert "Traceback" not in stderr
    assert not list(tmp_path.glob(".report.*"))
    assert not out.exists()


# ------------------------------------------------------------------- the helpers in-process


def test_check_output_path_accepts_a_new_path_and_an_empty_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert check_output_path(tmp_path / "new", kind="folder") == tmp_path / "new"
    (tmp_path / "empty").mkdir()
    check_output_path(tmp_path / "empty", kind="folder")
    (tmp_path / "o.jsonl").write_text("")
    check_output_path(tmp_path / "o.jsonl", keep=True)  # --resume continues it
    check_output_path(tmp_path / "o.jsonl", force=True)
    assert list(tmp_path.iterdir()) == sorted(tmp_path.iterdir())  # no probe file left
    assert not list(tmp_path.glob(".fuzzypdc-probe-*"))


def test_check_input_file_names_the_option_and_the_offset(tmp_path):
    bad = tmp_path / "l.toml"
    bad.write_bytes(b"x = 1\n# \xe9\n")
    with pytest.raises(ValueError, match=r"--spec: .*l\.toml is not UTF-8 .*0xe9 at offset 8"):
        check_input_file(bad, option="--spec")
    good = tmp_path / "g.toml"
    good.write_text("x = 1\n")
    assert check_input_file(good) == good


@pytest.mark.parametrize(
    ("exc", "code"),
    [
        (ConfigError("[robot] wheel_radius = -1: expected > 0"), 2),
        (InfeasibleLMIError("no P"), 1),
        (KeyboardInterrupt(), 130),
        (Terminated(), 143),
    ],
)
def test_a_guarded_command_returns_the_exit_code_of_an_expected_error(exc, code, capsys):
    def run(args):
        raise exc

    args = argparse.Namespace(config="my.toml")
    assert guarded("demo")(run)(args) == code
    err = capsys.readouterr().err
    assert err.startswith("fuzzypdc demo: ")
    if code == 2:  # a value from the file: the file is named
        assert "my.toml: [robot] wheel_radius" in err


def test_a_guarded_command_lets_a_bug_reach_the_caller():
    def run(args):
        raise ZeroDivisionError("bug")

    with pytest.raises(ZeroDivisionError):
        guarded("demo")(run)(argparse.Namespace())


def test_main_in_process_restores_the_signal_handlers(capsys):
    before = signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)
    assert main(["design", "--decay-rate", "1", "--objective", "max-decay"]) == 2
    assert (signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)) == before
    assert "--decay-rate" in capsys.readouterr().err


@pytest.mark.skipif(IS_ROOT, reason="root reads any file")
def test_an_unreadable_config_is_bad_input(files, in_process):
    cfg = files / "secret.toml"
    cfg.write_text("")
    cfg.chmod(0)
    done = in_process(["reference", "--config", str(cfg)], cwd=files / "work")
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert "secret.toml" in done.stderr and "cannot read" in done.stderr


def test_figures_may_go_into_the_folder_of_the_sweep_output(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "figs").mkdir()
    # files are only added to a figures folder: holding the output or being "." is no danger
    check_output_path("figs", option="--figures", kind="folder", force=True, replaces=False)
    with pytest.raises(ValueError, match="current folder"):
        check_output_path(".", option="--out", kind="folder", force=True)


def test_a_guarded_interrupt_outside_main_leaves_the_callers_handlers(capsys):
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)

    def run(args):
        raise KeyboardInterrupt

    assert guarded("demo")(run)(argparse.Namespace()) == 130
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before
    assert "interrupted" in capsys.readouterr().err
