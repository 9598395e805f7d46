"""Robot kinematics, wheel limits, tracking error and its exact dynamics (SPEC sections 1, 3)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzypdc.errors import InvalidInputError
from fuzzypdc.robot.kinematics import (
    DifferentialDrive,
    error_dynamics,
    error_matrices,
    feedforward,
    pose_from_error,
    tracking_error,
    unicycle_rhs,
    wrap_angle,
)

ROUND_TRIP_TOL = 1e-12
FD_TOL = 1e-6  # central differences with h = 1e-5 on smooth signals
finite = st.floats(-3, 3, allow_nan=False)


def test_wheels_round_trip_and_closed_form():
    robot = DifferentialDrive(wheel_radius=0.033, half_track=0.08)
    u = np.array([[0.2, 1.5], [-0.1, -3.0]])
    w = robot.to_wheels(u)
    np.testing.assert_allclose(w[:, 0], (u[:, 0] + 0.08 * u[:, 1]) / 0.033)
    np.testing.assert_allclose(robot.from_wheels(w), u, atol=ROUND_TRIP_TOL)


@given(v=finite, omega=st.floats(-20, 20, allow_nan=False))
@settings(max_examples=200, deadline=None)
def test_saturation_keeps_curvature_and_respects_limit(v, omega):
    robot = DifferentialDrive(wheel_radius=0.033, half_track=0.08, wheel_speed_max=20.0)
    u = np.array([v, omega])
    u_sat, sat = robot.saturate(u)
    wheels = robot.to_wheels(u_sat)
    assert np.abs(wheels).max() <= 20.0 * (1 + 1e-12)
    # same direction in (v, omega): the curvature omega / v is kept
    assert abs(u[0] * u_sat[1] - u[1] * u_sat[0]) <= 1e-9 * (1 + np.abs(u).max() ** 2)
    assert np.dot(u, u_sat) >= 0
    if not sat:
        np.testing.assert_array_equal(u_sat, u)
    else:
        assert np.isclose(np.abs(wheels).max(), 20.0)


def test_no_limit_means_no_saturation():
    u_sat, sat = DifferentialDrive().saturate(np.array([[100.0, 100.0]]))
    assert not sat.any() and u_sat[0, 0] == 100.0


def test_bad_robot_parameters_are_refused():
    with pytest.raises(InvalidInputError, match="wheel_radius"):
        DifferentialDrive(wheel_radius=0.0)
    with pytest.raises(InvalidInputError, match="wheel_speed_max"):
        DifferentialDrive(wheel_speed_max=-1.0)


@given(a=st.floats(-50, 50, allow_nan=False))
def test_wrap_angle_range_and_equivalence(a):
    w = float(wrap_angle(a))
    assert -np.pi < w <= np.pi
    assert np.isclose(np.cos(w), np.cos(a), atol=1e-9) and np.isclose(
        np.sin(w), np.sin(a), atol=1e-9
    )


@given(ex=finite, ey=finite, et=st.floats(-3.1, 3.1), x=finite, y=finite, th=finite)
def test_pose_from_error_inverts_tracking_error(ex, ey, et, x, y, th):
    q_R = np.array([x, y, th])
    e = np.array([ex, ey, et])
    np.testing.assert_allclose(tracking_error(pose_from_error(e, q_R), q_R), e, atol=1e-9)


def _reference_state(t):
    """A smooth reference pose and its speeds (a clothoid-like curve) for finite differences."""
    theta = 0.3 + 0.8 * t + 0.5 * t**2
    omega = 0.8 + t
    v = 1.2 + 0.3 * np.sin(t)
    return theta, v, omega


def test_error_dynamics_match_finite_differences_of_a_moving_robot():
    """e' from SPEC section 3 equals d/dt of the error between a moving robot and reference."""
    rng = np.random.default_rng(1)
    from scipy.integrate import solve_ivp

    def ref_rhs(t, s):
        theta, v, omega = _reference_state(t)
        return [v * np.cos(s[2]), v * np.sin(s[2]), omega]

    t_eval = np.linspace(0, 2, 9)
    ref = solve_ivp(ref_rhs, (0, 2.1), [0, 0, 0.3], rtol=1e-12, atol=1e-12, dense_output=True)

    def robot_cmd(t):
        return np.array([1.0 + 0.2 * np.cos(3 * t), -0.4 + 0.7 * t])

    def robot_rhs(t, q):
        return unicycle_rhs(q, robot_cmd(t))

    q0 = np.array([0.05, -0.1, 0.2]) + rng.normal(0, 0.01, 3)
    rob = solve_ivp(robot_rhs, (0, 2.1), q0, rtol=1e-12, atol=1e-12, dense_output=True)

    def err(t):
        return tracking_error(rob.sol(t), ref.sol(t))

    h = 1e-5
    for t in t_eval[1:]:
        fd = (err(t + h) - err(t - h)) / (2 * h)
        _, v_R, omega_R = _reference_state(t)
        model = error_dynamics(err(t), robot_cmd(t), v_R, omega_R)
        np.testing.assert_allclose(model, fd, atol=FD_TOL)


@given(ex=finite, ey=finite, et=st.floats(-1.5, 1.5), vR=finite, wR=finite, u1=finite, u2=finite)
def test_quasi_lpv_form_is_exact(ex, ey, et, vR, wR, u1, u2):
    e = np.array([ex, ey, et])
    u_B = np.array([u1, u2])
    A, B = error_matrices(e, vR, wR)
    u = feedforward(e, vR, wR) + u_B
    np.testing.assert_allclose(A @ e + B @ u_B, error_dynamics(e, u, vR, wR), atol=1e-9)


def test_error_matrices_batched_equals_scalar():
    rng = np.random.default_rng(0)
    e = rng.normal(size=(7, 3))
    vR, wR = rng.normal(size=7), rng.normal(size=7)
    A, B = error_matrices(e, vR, wR)
    for i in range(7):
        Ai, Bi = error_matrices(e[i], vR[i], wR[i])
        np.testing.assert_array_equal(A[i], Ai)
        np.testing.assert_array_equal(B[i], Bi)
