"""Analytic references and the scenario suite: derivatives, interface, seeding."""

import json

import numpy as np
import pytest

from fuzzypdc.errors import InvalidInputError
from fuzzypdc.robot.paths import Reference
from fuzzypdc.robot.references import CircleReference, LemniscateReference, sharp_s_curve
from fuzzypdc.study.scenarios import (
    E0_PAPER,
    NOMINAL_SCENARIOS,
    SCENARIO_NAMES,
    Scenario,
    initial_errors,
    nominal,
    scenario_suite,
)

FD_STEP = 1e-5  # [s] central-difference step
FD_TOL = 1e-6  # relative, central differences against the analytic signals


@pytest.mark.parametrize(
    "ref",
    [
        CircleReference(radius=0.7, speed=0.4, duration=5.0),
        LemniscateReference(a=0.5, period=20.0),
        LemniscateReference(a=2.0, period=7.0, start=(1.0, -1.0)),
    ],
    ids=["circle", "lemniscate", "lemniscate-big"],
)
def test_signals_match_finite_differences(ref):
    t = np.linspace(0.1, ref.duration - 0.1, 37)
    s, sp, sm = ref.sample(t), ref.sample(t + FD_STEP), ref.sample(t - FD_STEP)
    dx = (sp.x_R - sm.x_R) / (2 * FD_STEP)
    dy = (sp.y_R - sm.y_R) / (2 * FD_STEP)
    dth = (sp.theta_R - sm.theta_R) / (2 * FD_STEP)
    scale = 1 + np.abs(s.v_R).max()
    np.testing.assert_allclose(dx, s.v_R * np.cos(s.theta_R), atol=FD_TOL * scale)
    np.testing.assert_allclose(dy, s.v_R * np.sin(s.theta_R), atol=FD_TOL * scale)
    np.testing.assert_allclose(dth, s.omega_R, atol=FD_TOL * (1 + np.abs(s.omega_R).max()))
    # unwrapped: no jump between neighbours on a fine grid
    fine = ref.sample(np.linspace(0, ref.duration, 4001)).theta_R
    assert np.abs(np.diff(fine)).max() < 0.1


def test_reference_holds_outside_its_duration():
    ref = LemniscateReference(a=0.5, period=10.0)
    s = ref.sample(np.array([-1.0, 10.0, 12.0]))
    np.testing.assert_array_equal(s.v_R[[0, 2]], 0.0)
    np.testing.assert_array_equal(s.omega_R[[0, 2]], 0.0)
    np.testing.assert_allclose([s.x_R[1], s.y_R[1]], [s.x_R[2], s.y_R[2]])
    summ = ref.summary()
    assert summ["duration"] == 10.0 and summ["v_R_min"] > 0


def test_circle_closed_form_and_errors():
    ref = CircleReference(radius=2.0, speed=0.5)
    assert ref.duration == pytest.approx(2 * np.pi * 2.0 / 0.5)
    s = ref.sample(1.0)
    np.testing.assert_allclose(s.omega_R, 0.25)
    np.testing.assert_allclose(s.theta_R, 0.25)
    with pytest.raises(InvalidInputError, match="radius"):
        CircleReference(radius=-1.0)


def test_sharp_s_curve_is_regular_and_sharp():
    curve = sharp_s_curve(1.0, 0.6)
    curve.check_regular()
    ref = Reference(curve)
    kappa = ref.sample(np.linspace(0, 1, 2001)).kappa
    assert np.abs(kappa).max() > 4.0  # [1/m] tighter than a 0.25 m radius somewhere


def test_initial_errors_are_seeded_and_contain_the_paper_one():
    a = initial_errors(5, seed=3)
    np.testing.assert_array_equal(a, initial_errors(5, seed=3))
    assert not np.array_equal(a, initial_errors(5, seed=4))
    np.testing.assert_array_equal(a[0], E0_PAPER)
    assert np.all(np.abs(a[1:]) <= [0.1, 0.1, np.deg2rad(10)])


def test_suite_names_tags_and_seeding():
    suite = scenario_suite()
    assert [s.name for s in suite] == list(SCENARIO_NAMES)
    assert [s.name for s in nominal(suite)] == list(NOMINAL_SCENARIOS)
    again = scenario_suite()
    for a, b in zip(suite, again):
        np.testing.assert_array_equal(a.e0, b.e0)
    other = scenario_suite(seed=1)
    assert not np.array_equal(suite[0].e0[1:], other[0].e0[1:])
    by = {s.name: s for s in suite}
    assert by["s_curve_noise"].noise is not None
    assert by["s_curve_mismatch"].plant.wheel_radius > by["s_curve_mismatch"].robot.wheel_radius
    for s in suite:
        assert np.isfinite(s.robot.wheel_speed_max)  # wheel limits are active everywhere
        n = s.t_final / s.dt
        assert abs(n - round(n)) < 1e-9
        json.dumps(s.to_dict())


def test_small_robot_reference_leaves_wheel_headroom():
    by = {s.name: s for s in scenario_suite(["circle", "lemniscate", "s_curve"])}
    for s in by.values():
        ref = s.reference.sample(np.linspace(0, s.reference.duration, 2001))
        wheels = s.robot.to_wheels(np.stack([ref.v_R, ref.omega_R], -1))
        assert np.abs(wheels).max() < s.robot.wheel_speed_max


def test_unknown_scenario_and_option_are_refused():
    with pytest.raises(InvalidInputError, match="unknown scenario"):
        scenario_suite(["nope"])
    sc = scenario_suite(["paper_a"], n_initial=1)[0]
    with pytest.raises(InvalidInputError, match="unknown option"):
        sc.simulate(None, colour="red")
    with pytest.raises(InvalidInputError, match="e0"):
        Scenario(name="x", reference=sc.reference, robot=sc.robot, e0=[0, 0], t_final=1.0)
