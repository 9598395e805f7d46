"""Shared test helpers: small analytic references that need no Bezier machinery; the test order."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

#: The test files that take longest (each up to a minute on a loaded 2-core machine: LMIs solved
#: by the hundred, whole studies, example scripts), run first.  The suite runs on two
#: pytest-xdist workers, one file per worker at a time (``--dist loadfile
#: --no-loadscope-reorder`` in pyproject.toml: without the second option xdist starts the files
#: with the most tests first, whatever this order): a long file started last would keep one
#: worker busy while the other idles.  Only the order changes; every test runs, each file in
#: its own order.
LONG_FILES = (
    "test_verdicts.py",
    "test_report.py",
    "test_examples.py",
    "test_parametric_it2.py",
    "test_certify_controllers.py",
    "test_study_background.py",
    "test_backends.py",
    "test_sweep_points.py",
    "test_cli_boundary.py",
    "test_cost_lift.py",
    "test_card.py",
    "test_auto_pdc.py",
)


def pytest_configure(config):
    """In the pytest-xdist controller: compile the numba kernels once, while the workers start.

    Without this, each worker (and each example or CLI script that a test runs) compiles the
    kernels it meets before another process has put them in numba's disk cache: on a fresh
    clone the same kernels were compiled several times over, tens of seconds each.  Two
    processes compile one half each (`_numba_warmup.PARTS`); with a warm cache they only load.
    They run while the workers start and collect; no test starts before they are done
    (`pytest_xdist_node_collection_finished`).
    """
    if hasattr(config, "workerinput") or not config.getoption("numprocesses", None):
        return
    script = Path(__file__).with_name("_numba_warmup.py")
    _WARM_UP[:] = [
        subprocess.Popen(
            [sys.executable, str(script), str(k)],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        for k in range(2)
    ]


_WARM_UP: list = []


#: Seconds the warm-up may take (a cold compile takes about 20 s on an idle 2-core machine).
WARM_UP_TIMEOUT = 600


def _wait_for_warm_up() -> None:
    while _WARM_UP:
        proc = _WARM_UP.pop()
        try:
            out, _ = proc.communicate(timeout=WARM_UP_TIMEOUT)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, _ = proc.communicate()
        if proc.returncode:  # the tests that use the kernel will show the error themselves
            print(f"numba warm-up failed (exit {proc.returncode}):\n{out}", file=sys.stderr)


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_node_collection_finished(node, ids):
    # the controller schedules tests once every worker has collected: they wait for this
    _wait_for_warm_up()


def pytest_unconfigure(config):
    _wait_for_warm_up()  # a session that ended before any worker collected


def pytest_collection_modifyitems(session, config, items):
    rank = {name: k for k, name in enumerate(LONG_FILES)}
    items.sort(key=lambda item: rank.get(item.path.name, len(LONG_FILES)))  # stable sort


@pytest.fixture(scope="session")
def default_study():
    """``(config, setup, box, options)`` of the default study (`load_config(None)`): read only."""
    from fuzzypdc.study.config import load_config, type1_options
    from fuzzypdc.study.setup import study_setup

    config = load_config(None)
    box, opts = type1_options(config["type1"])
    return config, study_setup(config), box, opts


@pytest.fixture(scope="session")
def default_type1_design(default_study):
    """The default study's type-1 design (`design_type1`, path (a), its objective): read only,
    shared by test_card and test_codegen when one worker runs both."""
    from fuzzypdc.robot.design import design_type1

    _, setup, box, opts = default_study
    return design_type1(setup.reference, e0=setup.e0, box=box, name="type1", **opts)


@pytest.fixture(scope="session")
def default_family_design(default_study):
    """The default study's type-1 / type-2 family design (`design_family_controllers` at the
    study's grid, weight and pole radius, no decay-rate search): read only, shared like
    `default_type1_design`."""
    from fuzzypdc.study.robustness import DEFAULT_POLE_RADIUS, design_family_controllers
    from fuzzypdc.study.setup import uncertainty_from_config

    config, setup, box, opts = default_study
    return design_family_controllers(
        setup.reference,
        uncertainty_from_config(config, setup.reference),
        e0=setup.e0,
        box=box,
        options=opts,
        n_grid=int(config["type2"]["n_grid"]),
        weight_m=float(config["type2"]["weight_m"]),
        max_decay=False,
        pole_radius=DEFAULT_POLE_RADIUS,
    )


@dataclass(frozen=True)
class _Sample:
    t: np.ndarray
    s: np.ndarray
    x_R: np.ndarray
    y_R: np.ndarray
    theta_R: np.ndarray
    v_R: np.ndarray
    omega_R: np.ndarray
    kappa: np.ndarray


@dataclass(frozen=True)
class CircleReference:
    """A reference moving on a circle at constant speed: x_R = r sin(w t), y_R = r (1 - cos)."""

    radius: float = 1.0
    speed: float = 1.0
    duration: float = 2.0

    def sample(self, t):
        t = np.asarray(t, dtype=float)
        w = self.speed / self.radius
        return _Sample(
            t=t,
            s=t / self.duration,
            x_R=self.radius * np.sin(w * t),
            y_R=self.radius * (1 - np.cos(w * t)),
            theta_R=w * t,
            v_R=np.full_like(t, self.speed),
            omega_R=np.full_like(t, w),
            kappa=np.full_like(t, 1 / self.radius),
        )


@pytest.fixture
def circle():
    return CircleReference()


@pytest.fixture
def in_process(monkeypatch, capfd):
    """``run(argv, cwd, **env)``: the CLI's `main` called in this process, as ``python -m
    fuzzypdc.cli ARGV`` in ``cwd`` would call it (``FUZZYPDC_DEBUG`` unset unless given in
    ``env``), the result in a `subprocess.CompletedProcess`: its exit code and what reached
    descriptors 1 and 2.  The process boundary itself is tested in tests/test_cli_boundary.py
    with real subprocesses."""
    from fuzzypdc.cli import main

    def run(argv, cwd, **env) -> subprocess.CompletedProcess:
        with monkeypatch.context() as m:
            m.chdir(cwd)
            m.delenv("FUZZYPDC_DEBUG", raising=False)
            for name, value in env.items():
                m.setenv(name, value)
            capfd.readouterr()
            try:
                code = main(list(argv))
            except SystemExit as exc:  # argparse's exit, re-raised by the boundary
                code = exc.code
            out, err = capfd.readouterr()
        return subprocess.CompletedProcess(argv, code, out, err)

    return run
