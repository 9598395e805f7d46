"""Tests of the robot's T-S model: bounds from the reference, exactness against the robot."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzypdc.errors import InvalidInputError
from fuzzypdc.robot import kinematics as robot
from fuzzypdc.robot.design import reduced_controller
from fuzzypdc.robot.paths import Reference, paper_path
from fuzzypdc.robot.tracking import (
    ERROR_BOX,
    PREMISE_NAMES,
    pad_range,
    premise_bounds,
    premises,
    premises_from_ranges,
    robot_ts_model,
    z2_range,
)

EXACT_TOL = 1e-12


@pytest.fixture(scope="module")
def ref_a():
    return Reference(paper_path("a"))


@pytest.fixture(scope="module")
def model_a(ref_a):
    return robot_ts_model(ref_a)


class _Ref:
    """Minimal stand-in with the two fields the premises use."""

    def __init__(self, v_R, omega_R):
        self.v_R, self.omega_R = v_R, omega_R


def test_bounds_of_path_a(ref_a):
    z1, z2, z3, z4 = premise_bounds(ref_a)
    s = ref_a.summary()
    assert (z1.low, z1.high) == (s["omega_R_min"], s["omega_R_max"])
    assert z2.low == pytest.approx(s["v_R_min"] * np.sin(np.pi / 2) / (np.pi / 2), rel=1e-12)
    assert z2.high == s["v_R_max"]
    assert (z3.low, z3.high, z4.low, z4.high) == (-0.2, 0.2, -0.2, 0.2)
    assert tuple(pv.name for pv in (z1, z2, z3, z4)) == PREMISE_NAMES
    # every sampled reference value lies inside the bounds
    smp = ref_a.sample(np.linspace(0, ref_a.duration, 5003))
    assert z1.contains(smp.omega_R).all() and z2.contains(smp.v_R).all()


def test_non_default_box(ref_a):
    box = (0.5, 0.1, np.pi / 4)
    z1, z2, z3, z4 = premise_bounds(ref_a, box=box)
    assert (z3.high, z4.high) == (0.1, 0.5)
    assert z2.low == pytest.approx(ref_a.summary()["v_R_min"] * robot.sinc(np.pi / 4))
    with pytest.raises(InvalidInputError, match="e_theta"):
        premise_bounds(ref_a, box=(0.2, 0.2, 4.0))
    with pytest.raises(InvalidInputError, match="box"):
        premise_bounds(ref_a, box=(0.2, 0.2))


def test_reverse_and_straight_ranges():
    # a reference driven backwards: z2 = v_R sinc(e_theta) spans the four corner products
    z = premises_from_ranges(v_R=(-2.0, -1.0), omega_R=(0.0, 0.0))
    s = robot.sinc(np.pi / 2)
    assert z[1].low == -2.0 and z[1].high == pytest.approx(-1.0 * s)
    assert z[0].low < 0 < z[0].high  # a degenerate omega_R range is widened, not refused


def test_z2_corner_rule_is_vectorised_and_spans_the_four_corners():
    rng = np.random.default_rng(2)
    v = np.sort(rng.uniform(-2.0, 2.0, size=(30, 2)), axis=1)  # forward, reverse and mixed
    box = (0.2, 0.2, 1.1)
    low, high = z2_range(v[:, 0], v[:, 1], box=box)
    # brute force over v_R in [v_lo, v_hi] and e_theta in [-b, b]
    vv = np.linspace(0.0, 1.0, 41)[:, None]
    th = np.linspace(-box[2], box[2], 81)[None, :]
    for k, (lo, hi) in enumerate(v):
        z2 = (lo + (hi - lo) * vv) * robot.sinc(th)
        assert low[k] == pytest.approx(z2.min(), abs=EXACT_TOL)
        assert high[k] == pytest.approx(z2.max(), abs=EXACT_TOL)
        one = z2_range(float(lo), float(hi), box=box)
        assert (float(one[0]), float(one[1])) == (low[k], high[k])
    # a forward path: [v_min sinc(b_theta), v_max]
    lo, hi = z2_range(0.5, 2.0, box=box)
    assert lo == pytest.approx(0.5 * robot.sinc(1.1), rel=EXACT_TOL) and hi == 2.0


def test_pad_range_widens_only_degenerate_ranges():
    low = np.array([0.0, -3.0, 1.0, 5.0])
    high = np.array([0.0, -3.0, 2.0, 5.0 + 1e-9])
    lo, hi = pad_range(low, high)
    scale = np.maximum(1.0, np.abs(low))
    np.testing.assert_allclose(hi - lo, [2e-6, 2e-6 * 3, 1.0, 2e-6 * 5], rtol=1e-9)
    np.testing.assert_allclose(0.5 * (lo + hi), 0.5 * (low + high), atol=1e-15 * scale.max())
    assert (lo[2], hi[2]) == (1.0, 2.0)  # a real range is returned unchanged
    assert tuple(map(float, pad_range(0.0, 0.0))) == (lo[0], hi[0])


def test_rule_order_robot(model_a):
    V = model_a.vertices
    np.testing.assert_array_equal(V[0], model_a.low)
    np.testing.assert_array_equal(V[15], model_a.high)
    assert V[8, 0] == model_a.high[0] and (V[8, 1:] == model_a.low[1:]).all()
    assert V[1, 3] == 0.2 and (V[1, :3] == model_a.low[:3]).all()
    # vertex matrices are the exact matrices at the vertex values
    for i, (w, zv, ey, ex) in enumerate(V):
        A = np.array([[0, w, 0], [-w, 0, zv], [0, 0, 0]])
        B = np.array([[-1, ey], [0, -ex], [0, -1]])
        np.testing.assert_array_equal(model_a.A[i], A)
        np.testing.assert_array_equal(model_a.B[i], B)


def test_premises_batch_and_broadcast():
    e = np.array([[0.1, -0.05, 0.3], [0.0, 0.2, -1.0]])
    z = premises(e, _Ref(np.array([1.5, 2.0]), np.array([-3.0, 4.0])))
    np.testing.assert_allclose(z[:, 0], [-3.0, 4.0])
    np.testing.assert_allclose(z[:, 1], [1.5 * np.sin(0.3) / 0.3, 2.0 * np.sin(1.0)])
    np.testing.assert_allclose(z[:, 2:], [[-0.05, 0.1], [0.2, 0.0]])
    assert premises(e[0], _Ref(1.0, 2.0)).shape == (4,)


@settings(max_examples=80, deadline=None)
@given(
    e=st.tuples(st.floats(-0.2, 0.2), st.floats(-0.2, 0.2), st.floats(-np.pi / 2, np.pi / 2)),
    u_B=st.tuples(st.floats(-5, 5), st.floats(-5, 5)),
    frac=st.tuples(st.floats(0, 1), st.floats(0, 1)),
)
def test_ts_error_dynamics_equal_robot(model_a, e, u_B, frac):
    e = np.array(e)
    u_B = np.array(u_B)
    lo, hi = model_a.low, model_a.high
    omega_R = lo[0] + frac[0] * (hi[0] - lo[0])
    # v_R within the path's range, so that z2 stays within its bounds for |e_theta| <= pi/2
    v_lo, v_hi = 1.0327639474752697, 3.0
    v_R = v_lo + frac[1] * (v_hi - v_lo)
    z = premises(e, _Ref(v_R, omega_R))
    assert model_a.region_check(z).ok
    h = model_a.firing_strengths(z)
    assert (h >= 0).all() and abs(h.sum() - 1) < EXACT_TOL
    ts = model_a.rhs(e, u_B, z)
    u = robot.feedforward(e, v_R, omega_R) + u_B
    exact = robot.error_dynamics(e, u, v_R, omega_R)
    np.testing.assert_allclose(ts, exact, atol=1e-11, rtol=0)
    A, B = robot.error_matrices(e, v_R, omega_R)
    np.testing.assert_allclose(model_a.A_of(z), A, atol=EXACT_TOL * 100, rtol=0)
    np.testing.assert_allclose(model_a.B_of(z), B, atol=EXACT_TOL * 100, rtol=0)


def test_region_monitor_on_robot(model_a):
    e = np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 0.0], [0.0, 0.0, 2.5]])
    z = premises(e, _Ref(1.1, 0.0))
    rep = model_a.region_check(z)
    np.testing.assert_array_equal(rep.outside, [False, True, True])
    np.testing.assert_array_equal(rep.above + rep.below, [0, 1, 0, 1])
    assert rep.excursion[3] == pytest.approx(0.1)


def test_box_default_is_the_papers():
    assert ERROR_BOX == (0.2, 0.2, np.pi / 2)


def test_scenario_certificate():
    from fuzzypdc.robot.tracking import scenario_certificate

    P = np.diag([25.0, 25.0, 4.0 / np.pi**2])
    e0 = np.array([-0.1, -0.1, np.deg2rad(-6.0)])
    cert = scenario_certificate(P, e0)
    assert cert.certified and cert.V0 <= cert.region.level
    bad = scenario_certificate(P, [0.15, 0.15, 0.0])
    assert not bad.certified and "outside" in bad.message
    # a tighter box shrinks the region
    assert not scenario_certificate(P, e0, box=(0.05, 0.2, np.pi / 2)).certified


@pytest.fixture(scope="module")
def reduced_design(model_a):
    from fuzzypdc.synthesis.reduced import robust_reduced_design

    return robust_reduced_design(model_a, keep=PREMISE_NAMES[:2], decay_rate=1.0)


def test_reduced_robot_model(model_a):
    from fuzzypdc.robot.tracking import reduced_robot_model

    red = reduced_robot_model(model_a)
    assert red.n_rules == 4 and red.names == PREMISE_NAMES[:2]
    np.testing.assert_array_equal(red.B, np.broadcast_to([[-1, 0], [0, 0], [0, -1]], (4, 3, 2)))
    np.testing.assert_array_equal(red.A, model_a.A[[0, 4, 8, 12]])
    with pytest.raises(InvalidInputError, match="keep"):
        reduced_robot_model(model_a, keep=("e_x", "omega_R"))


def test_reduced_design_certified_for_full_nonlinear_model(model_a, reduced_design):
    d = reduced_design
    assert d.success, d.message
    assert d.n_rules == 4 and d.n_plant_vertices == 16
    assert d.certificate.passed and d.n_blocks == 4 * (4 * 5 // 2)
    # Lyapunov decrease of the exact error dynamics at random points of the region, with the
    # reduced controller's grades over (z1, z2) only and the exact A(z), B(z) of the robot
    rng = np.random.default_rng(7)
    N = 4000
    e = rng.uniform(-1, 1, (N, 3)) * ERROR_BOX
    lo, hi = model_a.low, model_a.high
    omega_R = rng.uniform(lo[0], hi[0], N)
    v_R = rng.uniform(1.0327639474752697, 3.0, N)
    ctrl = reduced_controller(d)
    K = ctrl.gains(ctrl.premises(e, _Ref(v_R, omega_R)))
    A, B = robot.error_matrices(e, v_R, omega_R)
    PA = d.P @ (A - B @ K)
    Q = PA + np.swapaxes(PA, 1, 2) + 2 * d.decay_rate * d.P
    assert np.linalg.eigvalsh(Q).max() < 0


def test_reduced_certificate_rejects_bad_gains(model_a, reduced_design):
    from fuzzypdc.synthesis.reduced import reduced_certificate

    d = reduced_design
    keep = PREMISE_NAMES[:2]
    assert reduced_certificate(model_a, d.F, d.P, keep=keep, decay_rate=1.0).passed
    assert not reduced_certificate(model_a, 0 * d.F, d.P, keep=keep).passed
    # the certified decay rate is tight up to the margin: a much larger one fails
    assert not reduced_certificate(model_a, d.F, d.P, keep=keep, decay_rate=50.0).passed
    # and the certificate is the one of the grouped statement: every group's Tanaka-Wang pairs
    cert = reduced_certificate(model_a, d.F, d.P, keep=keep, decay_rate=1.0)
    assert {b.family for b in cert.blocks} == {"Gamma_ii", "Gamma_ij+Gamma_ji"}
    assert all(len(idx) in (2, 3) for b in cert.blocks for idx in b.indices)


def test_reduced_design_infeasible_reported(model_a):
    from fuzzypdc.errors import FuzzyPDCError
    from fuzzypdc.synthesis.reduced import robust_reduced_design

    d = robust_reduced_design(
        model_a,
        keep=PREMISE_NAMES[:2],
        decay_rate=40.0,
        e0=[0.1, 0.1, 0.1],
        region_box=ERROR_BOX,
        input_bound=1.0,
    )
    assert not d.success and d.status in ("infeasible", "undetermined") and d.F is None
    with pytest.raises(FuzzyPDCError):
        reduced_controller(d)
