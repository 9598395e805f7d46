"""Closed-loop RK4 simulation: convergence order, batching, saturation, mismatch, noise."""

import numpy as np
import pytest

from fuzzypdc.errors import InvalidInputError
from fuzzypdc.robot.controllers.base import Controller
from fuzzypdc.robot.controllers.classical import ClassicalController
from fuzzypdc.robot.kinematics import DifferentialDrive
from fuzzypdc.robot.metrics import tracking_metrics
from fuzzypdc.robot.simulation import simulate

ORDER_TOL = 0.3  # the observed RK4 order must lie within 4 +- this


class ConstantCommand(Controller):
    """Open loop: a constant (v, omega); the robot moves on a circle in closed form."""

    name = "constant"

    def __init__(self, v, omega):
        self.u = np.array([v, omega])

    def command(self, t, e, ref, xc):
        return np.broadcast_to(self.u, (e.shape[0], 2)).copy()


class TimeVaryingCommand(Controller):
    """omega = c t: theta = c t^2 / 2, x, y are Fresnel integrals (scipy gives them exactly)."""

    name = "ramp"

    def command(self, t, e, ref, xc):
        return np.tile([1.0, 2.0 * t], (e.shape[0], 1))


def test_rk4_convergence_order_is_four(circle):
    """Order from the error against the exact Fresnel solution at halving steps."""
    from scipy.special import fresnel

    def final_pose_error(dt):
        res = simulate(circle, TimeVaryingCommand(), np.zeros(3), dt=dt, t_final=2.0)
        q0 = res.q[0, 0]
        # theta = theta0 + t^2, x' = cos(theta0 + t^2): substitute t = sqrt(pi/2) tau
        T, c = 2.0, np.sqrt(np.pi / 2)
        S, C = fresnel(T / c)
        th0 = q0[2]
        x = q0[0] + c * (np.cos(th0) * C - np.sin(th0) * S)
        y = q0[1] + c * (np.sin(th0) * C + np.cos(th0) * S)
        return np.hypot(res.q[-1, 0, 0] - x, res.q[-1, 0, 1] - y)

    errs = [final_pose_error(dt) for dt in (0.1, 0.05, 0.025)]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(np.abs(orders - 4) < ORDER_TOL), orders


def test_constant_command_follows_exact_circle(circle):
    res = simulate(circle, ConstantCommand(0.5, 1.0), np.zeros(3), dt=0.01, t_final=2.0)
    q0 = res.q[0, 0]
    th = q0[2] + res.t
    x = q0[0] + 0.5 * (np.sin(th) - np.sin(q0[2]))
    y = q0[1] - 0.5 * (np.cos(th) - np.cos(q0[2]))
    np.testing.assert_allclose(res.q[:, 0, 0], x, atol=1e-9)
    np.testing.assert_allclose(res.q[:, 0, 1], y, atol=1e-9)


def test_initial_error_is_reproduced(circle):
    e0 = np.array([[-0.1, -0.1, np.deg2rad(-6)], [0.05, 0.02, 0.3]])
    res = simulate(circle, ClassicalController(), e0, dt=0.01)
    np.testing.assert_allclose(res.e[0], e0, atol=1e-12)


def test_batch_equals_individual_runs(circle):
    e0 = np.array([[-0.1, -0.1, -0.1], [0.1, 0.0, 0.2], [0.0, 0.05, -0.3]])
    ctrl = ClassicalController()
    batch = simulate(circle, ctrl, e0, dt=0.005)
    for i in range(3):
        one = simulate(circle, ctrl, e0[i], dt=0.005)
        np.testing.assert_allclose(batch.q[:, i], one.q[:, 0], atol=1e-12)


def test_classical_controller_converges_on_circle(circle):
    res = simulate(
        circle, ClassicalController(), [-0.1, -0.1, np.deg2rad(-6)], dt=0.005, t_final=20.0
    )
    assert np.abs(res.e[-1]).max() < 1e-3
    assert np.abs(res.e[-1]).max() < 0.05 * np.abs(res.e[0]).max()


def test_halving_step_changes_ise_by_less_than_one_percent(circle):
    e0 = [-0.1, -0.1, np.deg2rad(-6)]
    ise = [
        tracking_metrics(simulate(circle, ClassicalController(), e0, dt=dt))["ise"][0]
        for dt in (1e-3, 5e-4)
    ]
    assert abs(ise[0] - ise[1]) < 0.01 * ise[1]


def test_wheel_limit_is_respected_and_reported(circle):
    robot = DifferentialDrive(wheel_radius=0.05, half_track=0.15, wheel_speed_max=15.0)
    res = simulate(circle, ClassicalController(), [-0.3, -0.3, 0.5], robot=robot, dt=0.005)
    assert np.abs(res.wheels).max() <= 15.0 * (1 + 1e-12)
    assert res.saturated.any()
    m = tracking_metrics(res)
    assert m["saturation_time"][0] > 0


def test_wheel_radius_mismatch_changes_executed_speed(circle):
    model = DifferentialDrive(wheel_radius=0.05, half_track=0.15)
    plant = DifferentialDrive(wheel_radius=0.055, half_track=0.15)
    res = simulate(
        circle, ConstantCommand(1.0, 0.0), np.zeros(3), robot=model, plant=plant, dt=0.01
    )
    np.testing.assert_allclose(res.u[:, 0, 0], 1.1)


def test_noise_is_seeded_and_changes_the_run(circle):
    kw = dict(dt=0.01, pose_noise_std=[0.01, 0.01, 0.01])
    a = simulate(circle, ClassicalController(), np.zeros(3), seed=3, **kw)
    b = simulate(circle, ClassicalController(), np.zeros(3), seed=3, **kw)
    c = simulate(circle, ClassicalController(), np.zeros(3), seed=4, **kw)
    np.testing.assert_array_equal(a.q, b.q)
    assert not np.allclose(a.q, c.q)


def test_bad_inputs_are_refused(circle):
    with pytest.raises(InvalidInputError, match="e0"):
        simulate(circle, ClassicalController(), [0.0, 0.0])
    with pytest.raises(InvalidInputError, match="dt"):
        simulate(circle, ClassicalController(), np.zeros(3), dt=0.3, t_final=1.0)
    with pytest.raises(InvalidInputError, match="finite"):
        simulate(circle, ClassicalController(), [np.nan, 0, 0])


def test_metrics_closed_forms(circle):
    """ISE of a constant error on a horizon T is e^2 T; settling never happens."""
    # the robot runs on the concentric circle of radius 1.1 at the reference's angular speed,
    # so the error stays (0, 0.1, 0)
    res = simulate(circle, ConstantCommand(1.1, 1.0), [0.0, 0.1, 0.0], dt=0.01)
    m = tracking_metrics(res, box=[0.2, 0.05, 1.0])
    np.testing.assert_allclose(m["ise"], 0.01 * 2.0, rtol=1e-9)
    np.testing.assert_allclose(m["iae_components"][0], [0, 0.2, 0], atol=1e-9)
    np.testing.assert_allclose(m["itae_components"][0, 1], 0.1 * 2.0**2 / 2, rtol=1e-9)
    assert np.isinf(m["settling_time"][0])
    np.testing.assert_allclose(m["time_outside_region"], 2.0)
    np.testing.assert_allclose(m["tv_v"], 0.0, atol=1e-12)
