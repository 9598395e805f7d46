"""The numbered scripts in examples/ run headless and print what they promise."""

from __future__ import annotations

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


@pytest.mark.slow
@pytest.mark.parametrize("script", sorted(CASES))
def test_example_runs(script, tmp_path):
    env = dict(os.environ, MPLBACKEND="Agg")
    proc = subprocess.run(
        [sys.executable, str(EXAMPLES / script), str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
        cwd=tmp_path,  # an example that wrote into its working folder would not touch the repo
        env=env,
    )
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
