"""Tests of path families: sampling, batched signals against single paths, extremes, envelopes."""

import numpy as np
import pytest

from fuzzypdc.errors import InvalidInputError, PathError
from fuzzypdc.robot.controllers.classical import ClassicalController
from fuzzypdc.robot.family import (
    NOMINAL,
    PAPER_FAMILIES,
    PARAMETERS,
    ReferenceFamily,
    UncertaintySet,
    control_points_from_parameters,
)
from fuzzypdc.robot.paths import BezierCurve, paper_path
from fuzzypdc.robot.simulation import simulate
from fuzzypdc.robot.tracking import premise_bounds

SIGNAL_TOL = 1e-11  # batched signals against one-path Reference, [m], [rad], [m/s], [rad/s]
EXTREME_TOL = 1e-9  # per-path extremes against Reference.summary (refined to ~1e-12 in s)
BOX = (0.2, 0.2, np.pi / 2)
CLOSED_FORM_RTOL = 1e-12  # batched signals against the closed forms, relative to their size


@pytest.fixture(scope="module")
def grid_family():
    return PAPER_FAMILIES["start_point"].family(n_grid=3)


def test_nominal_is_path_a():
    P = control_points_from_parameters([NOMINAL[n] for n in PARAMETERS])
    np.testing.assert_allclose(P, paper_path("a").control_points, atol=1e-15)


def test_grid_has_n_points_per_parameter_with_both_ends():
    box = UncertaintySet({"x_i": (0.8, 1.1), "d_f": (1.0, 2.0)})
    g = box.grid(4)
    assert g.shape == (16, 9)
    for name, (lo, hi) in box.intervals.items():
        col = g[:, PARAMETERS.index(name)]
        np.testing.assert_allclose(np.unique(col), np.linspace(lo, hi, 4))
    # parameters not in the set keep the nominal value
    assert np.all(g[:, PARAMETERS.index("theta_i")] == NOMINAL["theta_i"])


def test_random_is_seeded_and_inside_the_box():
    box = UncertaintySet({"theta_i": (0.1, 0.3), "duration": (0.5, 2.0)})
    a, b = box.random(50, seed=3), box.random(50, seed=3)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, box.random(50, seed=4))
    for name, (lo, hi) in box.intervals.items():
        col = a[:, PARAMETERS.index(name)]
        assert col.min() >= lo and col.max() <= hi


def test_scaled_keeps_centre():
    box = PAPER_FAMILIES["start_point"]
    s = box.scaled(2.0)
    np.testing.assert_allclose(s.centre, box.centre)
    np.testing.assert_allclose(s.high - s.low, 2.0 * (box.high - box.low))
    np.testing.assert_allclose(box.scaled(0.0).low, box.scaled(0.0).high)


@pytest.mark.parametrize(
    "intervals, match",
    [
        ({"x0": (0, 1)}, "unknown path parameter"),
        ({"x_i": (1.0, 0.5)}, "low <= high"),
        ({"d_i": (-1.0, 1.0)}, "positive interval"),
        ({}, "non-empty"),
    ],
)
def test_bad_sets_are_refused(intervals, match):
    with pytest.raises(InvalidInputError, match=match):
        UncertaintySet(intervals)


def test_cusp_in_family_is_refused():
    # d_i = d_f and P3 = P0 + d (u_i + u_f)/... : choose a straight back-and-forth with B' = 0
    params = np.array([NOMINAL[n] for n in PARAMETERS])
    bad = params.copy()
    # P0 = P3 and opposite handles give B'(1/2) = 0
    bad[PARAMETERS.index("x_f")] = bad[PARAMETERS.index("x_i")]
    bad[PARAMETERS.index("y_f")] = bad[PARAMETERS.index("y_i")]
    bad[PARAMETERS.index("theta_f")] = bad[PARAMETERS.index("theta_i")] + np.pi
    with pytest.raises(PathError, match="path 1 .*cusp"):
        ReferenceFamily(np.stack([params, bad]))


def test_batched_signals_equal_single_references(grid_family):
    fam = grid_family.take(np.array([0, 4, 8]))
    # a different duration per path, and times beyond the end (the end pose is held)
    params = fam.parameters.copy()
    params[:, PARAMETERS.index("duration")] = [0.8, 1.0, 1.3]
    fam = ReferenceFamily(params)
    t = np.linspace(-0.1, 1.5, 333)
    batch = fam.sample(t)
    assert batch.v_R.shape == (t.size, 3)
    for k in range(3):
        one = fam.reference(k).sample(t)
        for name in ("x_R", "y_R", "theta_R", "v_R", "omega_R", "kappa", "s"):
            np.testing.assert_allclose(
                getattr(batch, name)[:, k], getattr(one, name), atol=SIGNAL_TOL, rtol=0
            )
    assert fam.duration == pytest.approx(1.3)


def test_extremes_equal_reference_summary(grid_family):
    ext = grid_family.extremes()
    for k in range(grid_family.n_paths):
        s = grid_family.reference(k).summary()
        for key in ("v_R_min", "v_R_max", "omega_R_min", "omega_R_max"):
            assert getattr(ext, key)[k] == pytest.approx(s[key], abs=EXTREME_TOL)


def test_premise_ranges_equal_tracking_bounds(grid_family):
    rg = grid_family.premise_ranges(box=BOX)
    for k in (0, 5):
        pv = premise_bounds(grid_family.reference(k), box=BOX)
        for j in range(2):
            assert rg.low[k, j] == pytest.approx(pv[j].low, abs=EXTREME_TOL)
            assert rg.high[k, j] == pytest.approx(pv[j].high, abs=EXTREME_TOL)
    b = rg.bounds()
    assert np.all(b["a_min"] <= b["a_max"]) and np.all(b["b_min"] <= b["b_max"])


def test_envelope_contains_every_path(grid_family):
    t = np.linspace(0, 1, 101)
    env = grid_family.envelope(t)
    ref = grid_family.sample(t)
    assert np.all(ref.v_R <= env.v_R_max[:, None]) and np.all(ref.v_R >= env.v_R_min[:, None])
    assert np.all(ref.omega_R <= env.omega_R_max[:, None])
    assert np.all(ref.omega_R >= env.omega_R_min[:, None])


def test_outer_extremes_cover_random_paths_of_the_continuous_set():
    box = PAPER_FAMILIES["start_point"]
    outer = box.outer_extremes(n_grid=3)
    ext = box.family(n_random=60, seed=11).extremes()
    tol = 1e-9
    assert ext.v_R_min.min() >= outer["v_R_min"] - tol
    assert ext.v_R_max.max() <= outer["v_R_max"] + tol
    assert ext.omega_R_min.min() >= outer["omega_R_min"] - tol
    assert ext.omega_R_max.max() <= outer["omega_R_max"] + tol
    assert all(v >= 0 for v in outer["refined_gain"].values())


def test_from_curves_round_trip():
    fam = ReferenceFamily.from_curves([paper_path("a"), paper_path("d")])
    np.testing.assert_allclose(fam.control_points[1], paper_path("d").control_points, atol=1e-12)
    assert isinstance(fam.reference(0).curve, BezierCurve)


def test_simulate_runs_one_path_per_robot(grid_family):
    fam = grid_family.take(np.array([0, 8]))
    ctrl = ClassicalController()
    e0 = np.array([[0.05, -0.05, 0.1], [-0.05, 0.02, -0.1]])
    batch = simulate(fam, ctrl, e0, dt=2e-3, t_final=0.4)
    for k in range(2):
        one = simulate(fam.reference(k), ctrl, e0[k], dt=2e-3, t_final=0.4)
        np.testing.assert_allclose(batch.e[:, k], one.e[:, 0], atol=1e-10, rtol=0)
        np.testing.assert_allclose(batch.u[:, k], one.u[:, 0], atol=1e-9, rtol=0)


def test_repeat_keeps_order(grid_family):
    fam = grid_family.take(np.array([1, 2])).repeat(3)
    assert fam.n_paths == 6
    np.testing.assert_array_equal(fam.parameters[0], fam.parameters[2])
    np.testing.assert_array_equal(fam.parameters[3], grid_family.parameters[2])


def test_batched_signals_equal_the_closed_forms_at_random_paths():
    # v_R = |B'(s)| / T and omega_R = (x'y'' - y'x'') / (|B'|^2 T), B' written out for a cubic
    box = UncertaintySet(
        {"x_i": (0.8, 1.1), "theta_i": (-2.0, -1.2), "d_f": (0.5, 2.0), "duration": (0.5, 2.0)}
    )
    fam = ReferenceFamily(box.random(12, seed=5))
    T = fam.durations
    t = np.random.default_rng(6).uniform(0.0, T.min(), size=50)  # every path still moving
    ref = fam.sample(t)
    P0, P1, P2, P3 = (fam.control_points[:, i] for i in range(4))
    s = (t[:, None] / T)[..., None]
    d1 = 3 * ((1 - s) ** 2 * (P1 - P0) + 2 * s * (1 - s) * (P2 - P1) + s**2 * (P3 - P2))
    d2 = 6 * ((1 - s) * (P2 - 2 * P1 + P0) + s * (P3 - 2 * P2 + P1))
    speed2 = np.sum(d1 * d1, axis=-1)
    v = np.sqrt(speed2) / T
    w = (d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]) / (speed2 * T)
    np.testing.assert_allclose(ref.v_R, v, rtol=0, atol=CLOSED_FORM_RTOL * np.abs(v).max())
    np.testing.assert_allclose(ref.omega_R, w, rtol=0, atol=CLOSED_FORM_RTOL * np.abs(w).max())
