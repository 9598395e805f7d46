"""Baselines: stabilisation, Lyapunov decrease, LQR against python-control, MPC limits."""

import numpy as np
import pytest

from fuzzypdc.errors import InvalidInputError
from fuzzypdc.robot.controllers.classical import ClassicalController
from fuzzypdc.robot.controllers.kanayama import KanayamaController, kanayama_lyapunov
from fuzzypdc.robot.controllers.lqr import LQRController, linearised_matrices, lqr_gain
from fuzzypdc.robot.controllers.pid import PIDController
from fuzzypdc.robot.controllers.ramsete import RamseteController, ramsete_gain, ramsete_lyapunov
from fuzzypdc.robot.kinematics import DifferentialDrive, error_dynamics
from fuzzypdc.robot.paths import Reference, paper_path
from fuzzypdc.robot.simulation import simulate

try:
    import casadi  # noqa: F401

    HAVE_CASADI = True
except ImportError:  # pragma: no cover
    HAVE_CASADI = False

E0_PAPER = np.array([-0.1, -0.1, np.deg2rad(-6.0)])
CONVERGENCE_RATIO = 0.1  # final |e| must be below this fraction of the initial |e|
LYAP_TOL = 1e-10  # largest allowed increase of V per step (RK4 round-off)
GAIN_TOL = 1e-8  # LQR gains against python-control, relative
WHEEL_TOL = 1e-9  # relative slack on the wheel limit
DERIV_TOL = 1e-12


@pytest.fixture(scope="module")
def path_a():
    return Reference(paper_path("a"))


def _baselines():
    out = [
        ClassicalController(),
        PIDController(),
        KanayamaController(),
        RamseteController(),
        LQRController(),
    ]
    if HAVE_CASADI:
        from fuzzypdc.robot.controllers.mpc import MPCController

        out.append(MPCController(robot=DifferentialDrive(wheel_speed_max=120.0)))
    return out


@pytest.mark.parametrize("ctrl", _baselines(), ids=lambda c: c.name)
def test_every_baseline_stabilises_paper_path(path_a, ctrl):
    # the path runs for 1 s, then holds its end pose; a 2 s horizon covers both
    robot = DifferentialDrive(wheel_speed_max=120.0)
    res = simulate(path_a, ctrl, E0_PAPER, robot=robot, dt=2e-3, t_final=2.0)
    assert res.finite.all()
    final = np.linalg.norm(res.e[-1, 0])
    assert final < CONVERGENCE_RATIO * np.linalg.norm(E0_PAPER), (ctrl.name, res.e[-1, 0])


@pytest.mark.parametrize(
    "ctrl, V",
    [
        (KanayamaController(), lambda c, e: kanayama_lyapunov(e, K_y=c.K_y)),
        (KanayamaController(K_x=3.0, K_y=20.0, K_theta=5.0), lambda c, e: c.lyapunov(e)),
        (RamseteController(), lambda c, e: ramsete_lyapunov(e, b=c.b)),
        (RamseteController(b=8.0, zeta=0.4), lambda c, e: c.lyapunov(e)),
    ],
    ids=["kanayama", "kanayama-nondefault", "ramsete", "ramsete-nondefault"],
)
def test_lyapunov_function_decreases_along_trajectories(path_a, ctrl, V):
    e0 = np.array([E0_PAPER, [0.15, -0.05, 0.5], [-0.05, 0.2, -0.8]])
    # up to the path's end only: the reference stops at t = T, a jump in v_R that no fixed-step
    # integrator resolves, so the one step across it says nothing about V
    res = simulate(path_a, ctrl, e0, dt=1e-3, t_final=1.0)
    values = V(ctrl, res.e)  # (K, N)
    assert np.all(np.diff(values, axis=0) <= LYAP_TOL), np.diff(values, axis=0).max()
    assert np.all(values[-1] < values[0])


def test_lyapunov_derivatives_match_closed_forms():
    """V' along the exact error dynamics equals the formulas in the docstrings."""
    rng = np.random.default_rng(1)
    e = rng.uniform([-0.3, -0.3, -1.2], [0.3, 0.3, 1.2], size=(50, 3))
    v_R = rng.uniform(-2, 3, size=50)
    w_R = rng.uniform(-5, 5, size=50)

    class Ref:
        pass

    ref = Ref()
    ref.v_R, ref.omega_R = v_R, w_R
    kan = KanayamaController(K_x=2.0, K_y=30.0, K_theta=7.0)
    de = error_dynamics(e, kan.command(0.0, e, ref, None), v_R, w_R)
    grad = np.stack([e[:, 0], e[:, 1], np.sin(e[:, 2]) / kan.K_y], axis=-1)
    expected = -kan.K_x * e[:, 0] ** 2 - v_R * kan.K_theta * np.sin(e[:, 2]) ** 2 / kan.K_y
    np.testing.assert_allclose(np.sum(grad * de, axis=-1), expected, atol=DERIV_TOL)

    ram = RamseteController(b=3.0, zeta=0.5)
    de = error_dynamics(e, ram.command(0.0, e, ref, None), v_R, w_R)
    grad = np.stack([e[:, 0], e[:, 1], e[:, 2] / ram.b], axis=-1)
    k = ramsete_gain(v_R, w_R, b=ram.b, zeta=ram.zeta)
    expected = -k * (e[:, 0] ** 2 + e[:, 2] ** 2 / ram.b)
    np.testing.assert_allclose(np.sum(grad * de, axis=-1), expected, atol=DERIV_TOL)


@pytest.mark.parametrize(
    "v_R, omega_R, q, r",
    [
        (1.0, 0.5, (400.0, 400.0, 100.0), (1.0, 0.25)),
        (3.0, -12.0, (400.0, 400.0, 100.0), (1.0, 0.25)),
        (0.2, 4.0, (10.0, 50.0, 1.0), (0.1, 2.0)),
        (-1.5, 1.0, (1.0, 1.0, 1.0), (1.0, 1.0)),
        (2.0, 0.0, (30.0, 5.0, 7.0), (0.5, 0.05)),
    ],
)
def test_lqr_gain_matches_python_control(v_R, omega_R, q, r):
    control = pytest.importorskip("control")
    Q, R = np.diag(q), np.diag(r)
    A, B = linearised_matrices(v_R, omega_R)
    K_ref, _, _ = control.lqr(A, B, Q, R)
    K = lqr_gain(v_R, omega_R, Q, R)
    np.testing.assert_allclose(K, K_ref, rtol=GAIN_TOL, atol=GAIN_TOL * np.abs(K_ref).max())
    ctrl = LQRController(q_x=q[0], q_y=q[1], q_theta=q[2], r_v=r[0], r_omega=r[1])
    np.testing.assert_allclose(ctrl.gain(v_R, omega_R), K_ref, rtol=GAIN_TOL, atol=1e-8)


def test_lqr_schedules_the_gain_of_the_reference(path_a):
    control = pytest.importorskip("control")
    ctrl = LQRController(n_grid=11)
    ctrl.reset(path_a, 1)
    t = 0.3  # a grid time
    ref = path_a.sample(t)
    e = np.array([[0.02, -0.03, 0.1]])
    A, B = linearised_matrices(float(ref.v_R), float(ref.omega_R))
    K_ref, _, _ = control.lqr(A, B, ctrl.Q, ctrl.R)
    np.testing.assert_allclose(ctrl.feedback(t, e, ref, None)[0], -K_ref @ e[0], rtol=1e-7)
    # closed-loop linearised poles are stable at every grid point
    times = np.linspace(0, 1, 11)
    refs = path_a.sample(times)
    for v, w in zip(refs.v_R, refs.omega_R):
        A, B = linearised_matrices(v, w)
        assert np.linalg.eigvals(A - B @ ctrl.gain(v, w)).real.max() < 0


def test_pid_integrators_are_bounded_by_anti_windup(circle):
    ctrl = PIDController(Ki_x=5.0, Ki_y=5.0, Ki_theta=5.0, i_max=0.02)
    xc = np.full((1, 3), 0.02)
    e = np.array([[0.1, 0.1, 0.1]])
    ref = circle.sample(0.0)
    np.testing.assert_array_equal(ctrl.state_derivative(0.0, e, ref, xc), 0.0)
    np.testing.assert_array_equal(ctrl.state_derivative(0.0, -e, ref, xc), -e)
    # integration also stops while the wheel limit is active
    sat = PIDController(robot=DifferentialDrive(wheel_speed_max=1.0))
    np.testing.assert_array_equal(sat.state_derivative(0.0, e, ref, np.zeros((1, 3))), 0.0)
    res = simulate(circle, ctrl, [0.3, 0.3, 0.3], dt=0.01, t_final=2.0)
    assert np.abs(res.xc).max() <= 0.02 + 0.01 * 0.5


def test_pid_derivative_comes_from_error_dynamics(circle):
    ref = circle.sample(0.4)
    e = np.array([[0.05, -0.04, 0.2]])
    base = PIDController(Ki_x=0, Ki_y=0)
    with_d = PIDController(Ki_x=0, Ki_y=0, Kd_y=0.7)
    u0 = base(0.4, e, ref)
    de = error_dynamics(e, u0, ref.v_R, ref.omega_R)
    np.testing.assert_allclose(with_d(0.4, e, ref) - u0, [[0.0, 0.7 * de[0, 1]]], atol=1e-12)


def test_invalid_parameters_are_refused():
    with pytest.raises(InvalidInputError, match="K_y"):
        KanayamaController(K_y=0.0)
    with pytest.raises(InvalidInputError, match="zeta"):
        RamseteController(zeta=-1.0)
    with pytest.raises(InvalidInputError, match="Kp_x"):
        PIDController(Kp_x=-1.0)
    with pytest.raises(InvalidInputError, match="q_y"):
        LQRController(q_y=0.0)
    with pytest.raises(TypeError):
        KanayamaController(K_z=1.0)


def test_params_are_the_tunables():
    assert set(KanayamaController().params()) == {"K_x", "K_y", "K_theta"}
    assert set(RamseteController().params()) == {"b", "zeta"}
    assert set(LQRController().params()) == {"q_x", "q_y", "q_theta", "r_v", "r_omega"}
    p = PIDController(Kp_y=3.0).params()
    assert PIDController(**p) == PIDController(Kp_y=3.0)


@pytest.mark.skipif(not HAVE_CASADI, reason="casadi not installed (pip install fuzzypdc[mpc])")
def test_mpc_respects_wheel_limit_at_every_step(path_a):
    from fuzzypdc.robot.controllers.mpc import MPCController

    limit = 45.0  # [rad/s] well below the reference's own peak wheel speed (about 67 rad/s)
    robot = DifferentialDrive(wheel_speed_max=limit)
    ctrl = MPCController(robot=robot, horizon=8, sample_time=0.02)
    e0 = np.array([E0_PAPER, [0.1, 0.1, 0.3]])
    res = simulate(path_a, ctrl, e0, robot=robot, dt=2e-3, t_final=0.4)
    wheels_cmd = robot.to_wheels(res.u_cmd)
    assert np.abs(wheels_cmd).max() <= limit * (1 + WHEEL_TOL)
    assert not res.saturated.any()
    assert np.abs(wheels_cmd).max() > 0.9 * limit  # the limit is actually binding
    assert ctrl.stats["failures"] == 0


@pytest.mark.skipif(not HAVE_CASADI, reason="casadi not installed (pip install fuzzypdc[mpc])")
def test_mpc_needs_reset_and_validates():
    from fuzzypdc.robot.controllers.mpc import MPCController

    with pytest.raises(InvalidInputError, match="horizon"):
        MPCController(horizon=0)
    ctrl = MPCController()
    with pytest.raises(InvalidInputError, match="reset"):
        ctrl.command(0.0, np.zeros((1, 3)), None, None)
