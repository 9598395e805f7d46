"""python-control interop (`fuzzypdc.interop.control`), checked against closed forms.

- `jacobians` / `linearize` on a damped pendulum and a plant with nonlinear inputs equal the
  analytic Jacobians; python-control's own (forward-difference) `control.linearize` of
  `plant_nlsys` agrees to its step.
- The closed loop as an nlsys (one system, or plant and controller interconnected by signal
  name), simulated by `control.input_output_response` with tight tolerances, matches
  `fuzzypdc.pdc.simulate_closed_loop` (RK4); the disturbance input and command output too.
- `local_models` returns the model's vertex matrices with ``C = I``, ``D = 0``.
- `compare_with_lqr`: the gain solves the Riccati equation (scipy's CARE, independently); on a
  linear plant a law equal to the LQR gives identical rows, and the measured cost tends to
  ``x0' S x0``; a diverging LQR is reported, not raised; bad input is refused clearly.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import solve_continuous_are

from fuzzypdc.errors import InvalidInputError
from fuzzypdc.interop.control import (
    LQR_NOTE,
    closed_loop_nlsys,
    compare_with_lqr,
    controller_nlsys,
    jacobians,
    linearize,
    local_models,
    plant_nlsys,
)
from fuzzypdc.pdc import PDCLaw, simulate_closed_loop
from fuzzypdc.ts.it2 import IT2Premise, IT2TSModel
from fuzzypdc.ts.model import PremiseVariable, TSModel


class _Control:
    """``control`` (python-control), imported when a test first uses it, not when the file is
    collected: every xdist worker collects this file (the import is a second of CPU), one
    runs it."""

    def __getattr__(self, name):
        if name.startswith("_"):  # pytest's collection probes objects for such names
            raise AttributeError(name)
        return getattr(pytest.importorskip("control"), name)


ct = _Control()


@pytest.fixture(autouse=True)
def _python_control():
    """Every test of this file is skipped without python-control, as the module-level
    ``importorskip`` did (the tests that do not touch ``ct`` call the interop, which needs it)."""
    pytest.importorskip("control")


#: Central differences with the default step against an analytic Jacobian.
JAC_TOL = 1e-6
#: python-control's forward differences (step 1e-6) against the analytic Jacobian.
FORWARD_TOL = 1e-5
#: solve_ivp at rtol 1e-10 against RK4 at dt = 0.01 (RK4's error is about 3e-7 here).
SIM_TOL = 1e-5
#: Trapezoidal cost on dt = 0.01 over 20 s against the infinite-horizon x0' S x0.
COST_RTOL = 1e-3

G, L, DAMP = 9.81, 1.0, 0.1
IVP = {"rtol": 1e-10, "atol": 1e-12}


def pendulum(x, u):
    """``x1' = x2``, ``x2' = -(g/l) sin x1 - b x2 + u`` (batched)."""
    return np.stack([x[:, 1], -G / L * np.sin(x[:, 0]) - DAMP * x[:, 1] + u[:, 0]], axis=-1)


def pendulum_jacobian(x):
    A = np.array([[0.0, 1.0], [-G / L * np.cos(x[0]), -DAMP]])
    return A, np.array([[0.0], [1.0]])


def pendulum_model() -> TSModel:
    """Sector model over |x1| <= pi/2: z = sin(x1)/x1 in [2/pi, 1]."""
    return TSModel.from_sector_nonlinearity(
        np.array([[0.0, 1.0], [0.0, -DAMP]]),
        np.array([[[0.0, 0.0], [-G / L, 0.0]]]),
        np.array([[0.0], [1.0]]),
        np.zeros((1, 2, 1)),
        [PremiseVariable("sinc(x1)", 2 / np.pi, 1.0)],
    )


def pendulum_pdc() -> PDCLaw:
    F = np.array([[[4.0, 3.0]], [[6.0, 3.5]]])  # two stabilising rule gains (not synthesised)
    return PDCLaw(pendulum_model(), F, premises=lambda x: np.sinc(x[..., :1] / np.pi))


# ---------------------------------------------------------------------------- linearisation


@pytest.mark.parametrize("x1", [0.0, 0.3, -1.2, 2.9, 25.0])
def test_linearize_pendulum_equals_the_analytic_jacobian(x1):
    x = np.array([x1, 0.7])
    u = np.array([0.4])
    A_ex, B_ex = pendulum_jacobian(x)
    A, B = jacobians(pendulum, x, u)
    assert np.abs(A - A_ex).max() <= JAC_TOL
    assert np.abs(B - B_ex).max() <= JAC_TOL
    sys_lin = linearize(pendulum, x, u, state_names=["theta", "omega"], input_names=["tau"])
    assert isinstance(sys_lin, ct.StateSpace)
    np.testing.assert_allclose(sys_lin.A, A, rtol=0, atol=0)
    np.testing.assert_array_equal(sys_lin.C, np.eye(2))
    np.testing.assert_array_equal(sys_lin.D, np.zeros((2, 1)))
    assert sys_lin.state_labels == ["theta", "omega"] and sys_lin.input_labels == ["tau"]
    # python-control's own linearisation of the plant nlsys (forward differences)
    ref = ct.linearize(plant_nlsys(pendulum, 2, 1), x, u)
    assert np.abs(ref.A - A_ex).max() <= FORWARD_TOL
    assert np.abs(ref.B - B_ex).max() <= FORWARD_TOL


def test_jacobian_of_inputs_entering_nonlinearly():
    # x1' = x1 x2 + u1 u2, x2' = cos(x1) u1 + u2^3: B depends on x and u
    def f(x, u):
        return np.stack(
            [x[:, 0] * x[:, 1] + u[:, 0] * u[:, 1], np.cos(x[:, 0]) * u[:, 0] + u[:, 1] ** 3],
            axis=-1,
        )

    x, u = np.array([0.5, -2.0]), np.array([1.5, -0.8])
    A, B = jacobians(f, x, u)
    np.testing.assert_allclose(A, [[x[1], x[0]], [-np.sin(x[0]) * u[0], 0.0]], atol=JAC_TOL)
    np.testing.assert_allclose(B, [[u[1], u[0]], [np.cos(x[0]), 3 * u[1] ** 2]], atol=JAC_TOL)


def test_jacobian_of_a_linear_plant_is_exact_to_rounding():
    rng = np.random.default_rng(3)
    A0, B0 = rng.normal(size=(3, 3)), rng.normal(size=(3, 2))
    A, B = jacobians(lambda x, u: x @ A0.T + u @ B0.T, rng.normal(size=3), rng.normal(size=2))
    np.testing.assert_allclose(A, A0, atol=1e-9)
    np.testing.assert_allclose(B, B0, atol=1e-9)


@pytest.mark.parametrize(
    ("x_eq", "match"),
    [
        (np.zeros((1, 2)), r"x_eq: expected shape \(k,\)"),
        (np.zeros(3), r"x_eq: expected shape \(2,\) \(f returns 2 derivatives\)"),
        (np.array([0.0, np.nan]), "x_eq"),
    ],
)
def test_a_bad_x_eq_is_refused_by_name(x_eq, match):
    with pytest.raises(InvalidInputError, match=match):
        jacobians(pendulum, x_eq, np.zeros(1))
    with pytest.raises(InvalidInputError, match="x_eq"):
        compare_with_lqr(
            pendulum,
            lambda x: -x[:, :1],
            x_eq,
            np.zeros(1),
            Q=np.eye(2),
            R=np.eye(1),
            x0=[0.1, 0.0],
            t_final=1.0,
            dt=0.1,
        )


def test_a_plant_object_gives_its_sizes_and_names():
    class Plant:  # the duck type of fuzzypdc.ts.plant.NonlinearPlant
        n_states, n_inputs = 2, 1
        state_names, input_names = ("theta", "omega"), ("tau",)

        def rhs(self, x, u, p=None):
            return pendulum(x, u)

    sys_lin = linearize(Plant(), np.zeros(2))
    A_ex, B_ex = pendulum_jacobian(np.zeros(2))
    assert np.abs(sys_lin.A - A_ex).max() <= JAC_TOL
    assert sys_lin.state_labels == ["theta", "omega"] and sys_lin.input_labels == ["tau"]
    plant = plant_nlsys(Plant(), name="pendulum")
    assert (plant.nstates, plant.ninputs, plant.noutputs) == (2, 1, 2)
    assert plant.name == "pendulum" and plant.input_labels == ["tau"]
    with pytest.raises(InvalidInputError, match=r"n_states: expected 2 \(the plant's\)"):
        plant_nlsys(Plant(), 3)


# ------------------------------------------------------------------------------ closed loops


def test_closed_loop_nlsys_matches_simulate_closed_loop():
    law = pendulum_pdc()
    x0 = np.array([1.0, 0.0])  # 57 degrees, inside |x1| <= pi/2
    res = simulate_closed_loop(pendulum, law, x0, t_final=4.0, dt=0.01)
    cl = closed_loop_nlsys(pendulum, law, 2)
    assert (cl.nstates, cl.ninputs, cl.noutputs) == (2, 0, 2)
    out = ct.input_output_response(cl, res.t, 0.0, x0, solve_ivp_kwargs=IVP)
    assert np.abs(out.outputs.T - res.x).max() <= SIM_TOL
    assert np.abs(res.x[-1]).max() < 1e-2 * np.abs(x0).max()  # and it did converge

    # the same loop interconnected from the plant and the controller, by signal name
    names = ["theta", "omega"]
    plant = plant_nlsys(pendulum, 2, 1, name="plant", state_names=names, input_names=["tau"])
    ctrl = controller_nlsys(law, 2, name="pdc", state_names=names, input_names=["tau"])
    assert (ctrl.nstates, ctrl.ninputs, ctrl.noutputs) == (0, 2, 1)
    loop = ct.interconnect([plant, ctrl], inplist=[], outlist=names)
    head = res.t <= 2.0  # the interconnected system is slower to evaluate: the first 2 s
    out2 = ct.input_output_response(loop, res.t[head], 0.0, x0, solve_ivp_kwargs=IVP)
    assert np.abs(out2.outputs.T - res.x[head]).max() <= SIM_TOL


def test_disturbance_input_and_command_output():
    law = pendulum_pdc()
    d = 0.3  # a constant torque disturbance
    x0 = np.array([0.5, -0.2])
    res = simulate_closed_loop(pendulum, lambda x: law(x) + d, x0, t_final=3.0, dt=0.01)
    cl = closed_loop_nlsys(pendulum, law, 2, disturbance=True, include_command=True)
    assert cl.ninputs == 1 and cl.input_labels == ["d_u[0]"]
    assert cl.output_labels == ["x[0]", "x[1]", "u[0]"]
    out = ct.input_output_response(cl, res.t, d, x0, solve_ivp_kwargs=IVP)
    assert np.abs(out.outputs[:2].T - res.x).max() <= SIM_TOL
    # the command output is law(x) + d at the simulated states
    np.testing.assert_allclose(out.outputs[2], law(out.outputs[:2].T)[:, 0] + d, atol=1e-12)


def test_a_law_returning_a_wrong_shape_is_refused_at_evaluation():
    good = closed_loop_nlsys(pendulum, lambda x: np.full((1, 1), 0.5), 2, n_inputs=1)
    x = np.array([0.1, 0.0])
    want = pendulum(x[None], np.array([[0.5]]))[0]
    np.testing.assert_allclose(good.dynamics(0.0, x, []), want, rtol=1e-15)
    bad = closed_loop_nlsys(pendulum, lambda x: np.zeros(1), 2, n_inputs=1)
    with pytest.raises(InvalidInputError, match=r"law\(x\): expected shape \(1, 1\)"):
        bad.dynamics(0.0, x, [])


# ------------------------------------------------------------------------------ vertex models


def test_local_models_are_the_vertex_matrices():
    model = pendulum_model()
    systems = local_models(model, state_names=["theta", "omega"])
    assert len(systems) == model.n_rules == 2
    for i, s in enumerate(systems):
        np.testing.assert_array_equal(s.A, model.A[i])
        np.testing.assert_array_equal(s.B, model.B[i])
        np.testing.assert_array_equal(s.C, np.eye(2))
        np.testing.assert_array_equal(s.D, np.zeros((2, 1)))
        assert s.state_labels == ["theta", "omega"]
    # rule 0 is the low vertex z = 2/pi, rule 1 the high one z = 1 (A21 = -g/l z)
    assert systems[0].name == "rule 0 (sinc(x1) low)"
    assert systems[0].A[1, 0] == pytest.approx(-G / L * 2 / np.pi)
    assert systems[1].A[1, 0] == pytest.approx(-G / L)
    # an IT2 model gives its vertex matrices on the outer bounds
    it2 = IT2TSModel(outer=model, premises=(IT2Premise("sinc(x1)", 2 / np.pi, 0.7, 0.9, 1.0),))
    for s, t in zip(local_models(it2), systems):
        np.testing.assert_array_equal(s.A, t.A)
    with pytest.raises(InvalidInputError, match="model: expected a fuzzypdc TSModel"):
        local_models(model.A)


def test_models_and_plants_without_inputs():
    model = TSModel(
        np.stack([-np.eye(2), -2.0 * np.eye(2)]), np.zeros((2, 2, 0)), [("z", 0.0, 1.0)]
    )
    systems = local_models(model)
    assert [s.ninputs for s in systems] == [0, 0]
    np.testing.assert_array_equal(systems[1].A, -2.0 * np.eye(2))

    def f(x, u):
        return -(x**3) - x

    plant = plant_nlsys(f, 2, 0)
    assert plant.ninputs == 0
    A, B = jacobians(f, np.array([1.0, 0.0]), n_inputs=0)
    np.testing.assert_allclose(A, np.diag([-4.0, -1.0]), atol=JAC_TOL)
    assert B.shape == (2, 0)


# ---------------------------------------------------------------------------- LQR comparison

A_LIN = np.array([[0.0, 1.0], [2.0, -0.5]])  # unstable open loop
B_LIN = np.array([[0.0], [1.0]])
Q_LIN, R_LIN = np.diag([1.0, 0.1]), np.array([[0.5]])


def linear_plant(x, u):
    return x @ A_LIN.T + u @ B_LIN.T


def test_lqr_gain_solves_the_riccati_equation_and_a_matching_law_ties():
    S_ref = solve_continuous_are(A_LIN, B_LIN, Q_LIN, R_LIN)
    K_ref = np.linalg.solve(R_LIN, B_LIN.T @ S_ref)
    x0 = np.array([[1.0, 0.0], [-0.5, 2.0]])
    cmp = compare_with_lqr(
        linear_plant,
        lambda x: -(x @ K_ref.T),
        np.zeros(2),
        np.zeros(1),
        Q=Q_LIN,
        R=R_LIN,
        x0=x0,
        t_final=20.0,
        dt=0.01,
        law_name="copy",
        P=S_ref,
        level=float(x0[0] @ S_ref @ x0[0]),
    )
    np.testing.assert_allclose(cmp.K_lqr, K_ref, rtol=1e-8)
    np.testing.assert_allclose(cmp.S, S_ref, rtol=1e-8)
    np.testing.assert_allclose(cmp.law_gain, K_ref, rtol=1e-8)
    np.testing.assert_allclose(np.sort_complex(cmp.law_poles), np.sort_complex(cmp.lqr_poles))
    assert cmp.names == ("copy", "LQR") and len(cmp.runs) == 4
    for i in range(2):
        a, b = cmp.run("copy", i).to_dict(), cmp.run("LQR", i).to_dict()
        assert a.pop("controller") == "copy" and b.pop("controller") == "LQR"
        assert a == b  # the same controller: the same numbers, field by field
        run = cmp.run("LQR", i)
        # on a linear plant the measured cost tends to the Riccati value x0' S x0
        assert run.cost == pytest.approx(x0[i] @ S_ref @ x0[i], rel=COST_RTOL)
        assert run.settled and not run.diverged and run.within_bound is None
        # x' S x is a Lyapunov function of A - B K: it only decreases, from its start
        assert run.level_set_exits == 0
        assert run.max_V == pytest.approx(x0[i] @ S_ref @ x0[i], rel=1e-12)
    assert cmp.note == LQR_NOTE and "certifies nothing" in cmp.table()
    assert "exits" in cmp.table() and cmp.level == pytest.approx(x0[0] @ S_ref @ x0[0])
    # the trajectory kept for row 1 is the one-state run from x0[1]
    one = simulate_closed_loop(linear_plant, lambda x: -(x @ K_ref.T), x0[1], t_final=20.0, dt=0.01)
    kept = cmp.trajectories["LQR"][1]
    np.testing.assert_allclose(kept.x, one.x, rtol=1e-12, atol=1e-14)
    assert kept.x.shape == one.x.shape and kept.V.shape == one.t.shape
    data = json.loads(json.dumps(cmp.to_dict()))
    assert data["runs"][0]["controller"] == "copy" and len(data["lqr_poles"]) == 2
    with pytest.raises(InvalidInputError, match="controller, initial_state"):
        cmp.run("PDC")


def test_pdc_against_lqr_on_the_pendulum():
    law = pendulum_pdc()
    cmp = compare_with_lqr(
        pendulum,
        law,
        np.zeros(2),
        np.zeros(1),
        Q=np.eye(2),
        R=np.eye(1),
        x0=[1.0, 0.0],
        t_final=10.0,
        dt=0.01,
        input_bound=5.0,
        law_name="PDC",
    )
    A_ex, B_ex = pendulum_jacobian(np.zeros(2))
    np.testing.assert_allclose(cmp.A, A_ex, atol=JAC_TOL)
    # the PDC's local gain at x = 0 is the high-vertex gain (z = sinc(0) = 1, rule 1)
    np.testing.assert_allclose(cmp.law_gain, [[6.0, 3.5]], atol=1e-6)
    pdc, lqr = cmp.run("PDC"), cmp.run("LQR")
    assert pdc.time_outside_region == 0.0 and lqr.time_outside_region is None
    # each run's numbers recomputed from its trajectory
    for run in (pdc, lqr):
        res = cmp.trajectories[run.controller][0]
        assert run.peak_u == pytest.approx(np.abs(res.u).max())
        assert run.within_bound == bool(np.abs(res.u).max() <= 5.0)
        assert run.ise == pytest.approx(np.trapezoid((res.x**2).sum(axis=1), res.t))


def test_a_diverging_lqr_is_reported_and_saturation_clips():
    # x' = x^2 + u: the LQR of the linearisation at 0 (A = 0, B = 1, Q = R = 1) is u = -x,
    # so x' = x^2 - x escapes to infinity from x0 = 2 at t = ln 2; u = -3x brings it back.
    def f(x, u):
        return x**2 + u

    cmp = compare_with_lqr(
        f,
        lambda x: -3.0 * x,
        [0.0],
        [0.0],
        Q=[[1.0]],
        R=[[1.0]],
        x0=[[2.0], [0.5]],
        t_final=6.0,
        dt=0.01,
    )
    np.testing.assert_allclose(cmp.K_lqr, [[1.0]], rtol=1e-9)
    assert cmp.run("LQR", 0).diverged and not cmp.run("LQR", 0).settled
    assert np.isnan(cmp.run("LQR", 0).cost) and cmp.trajectories["LQR"][0] is None
    assert not cmp.run("LQR", 1).diverged and cmp.run("LQR", 1).settled
    assert cmp.run("law", 0).settled and not cmp.run("law", 0).diverged
    assert "diverged" in cmp.table()
    json.dumps(cmp.to_dict())  # nan written as null

    clipped = compare_with_lqr(
        f,
        lambda x: -3.0 * x,
        [0.0],
        [0.0],
        Q=[[1.0]],
        R=[[1.0]],
        x0=[0.5],
        t_final=3.0,
        dt=0.01,
        input_bound=0.4,
        saturate=True,
    )
    for name in clipped.names:
        assert clipped.run(name).peak_u <= 0.4 and clipped.run(name).within_bound


def test_bad_comparison_input_is_refused_clearly():
    kw = dict(Q=np.eye(2), R=np.eye(1), x0=[0.1, 0.0], t_final=1.0, dt=0.1)
    law = pendulum_pdc()
    with pytest.raises(InvalidInputError, match="x_eq, u_eq: expected an equilibrium"):
        compare_with_lqr(pendulum, law, [0.3, 0.0], [0.0], **kw)
    with pytest.raises(InvalidInputError, match="R: expected a positive definite"):
        compare_with_lqr(pendulum, law, [0.0, 0.0], [0.0], **{**kw, "R": np.zeros((1, 1))})
    with pytest.raises(InvalidInputError, match=r"Q: expected shape \(2, 2\)"):
        compare_with_lqr(pendulum, law, [0.0, 0.0], [0.0], **{**kw, "Q": np.eye(3)})
    with pytest.raises(InvalidInputError, match="saturate: expected input_bound"):
        compare_with_lqr(pendulum, law, [0.0, 0.0], [0.0], saturate=True, **kw)
    # (A, B) not stabilisable: x2 is unstable and unreachable
    with pytest.raises(InvalidInputError, match="could not compute the LQR gain"):
        compare_with_lqr(
            lambda x, u: np.stack([u[:, 0], x[:, 1]], axis=-1),
            lambda x: -x[:, :1],
            [0.0, 0.0],
            [0.0],
            **kw,
        )


# ----------------------------------------------------------------------- python-control absent


def test_missing_python_control_names_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "control", None)  # makes `import control` fail
    with pytest.raises(ImportError, match=r"pip install 'control>=0\.10,<0\.11'"):
        linearize(pendulum, np.zeros(2), np.zeros(1))


def test_importing_the_module_loads_neither_python_control_nor_matplotlib():
    src = Path(__file__).resolve().parents[1] / "src"
    code = (
        "import sys, fuzzypdc.interop\n"
        "assert 'control' in dir(fuzzypdc.interop)\n"
        "assert fuzzypdc.interop.control.plant_nlsys is not None\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('control', 'matplotlib')))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env={"PYTHONPATH": str(src), "PATH": ""},
        check=True,
    )
    assert done.stdout.strip() == "[]"


def test_a_nonlinear_plant_with_an_uncertain_parameter():
    plant_mod = pytest.importorskip("fuzzypdc.ts.plant", reason="NonlinearPlant (issue 13 item 1)")
    from fuzzypdc.ts.bounds import sinc

    # x1' = x2, x2' = -p sin(x1) + u with p in [5, 15] (nominal 10): z = p sin(x1)/x1
    plant = plant_mod.NonlinearPlant(
        lambda x, u, p: np.stack([x[:, 1], -p[0] * np.sin(x[:, 0]) + u[:, 0]], axis=-1),
        lambda x, p: p[..., :1] * sinc(x[..., :1]),
        lambda z: np.array([[0.0, 1.0], [-z[0], 0.0]]),
        lambda z: np.array([[0.0], [1.0]]),
        state_box=[(-1.0, 1.0), (-3.0, 3.0)],
        param_box=[(5.0, 15.0)],
        state_names=("theta", "omega"),
        input_names=("tau",),
    )
    sys_lin = linearize(plant, np.zeros(2))  # sizes, point and names from the plant
    np.testing.assert_allclose(sys_lin.A, [[0.0, 1.0], [-10.0, 0.0]], atol=JAC_TOL)
    assert sys_lin.state_labels == ["theta", "omega"] and sys_lin.input_labels == ["tau"]

    def law(x):
        return -(x @ np.array([[20.0, 6.0]]).T)

    cl = closed_loop_nlsys(plant, law)
    assert (cl.nstates, cl.ninputs) == (2, 0) and cl.state_labels == ["theta", "omega"]
    x0 = np.array([0.8, 0.0])
    for p in (5.0, 15.0):  # control's params select the plant's parameter
        res = simulate_closed_loop(
            lambda x, u, p=p: plant.rhs(x, u, [p]), law, x0, t_final=2.0, dt=0.005
        )
        out = ct.input_output_response(cl, res.t, 0.0, x0, params={"p": [p]}, solve_ivp_kwargs=IVP)
        assert np.abs(out.outputs.T - res.x).max() <= SIM_TOL
    with pytest.raises(InvalidInputError, match="params: found a parameter 'p'"):
        closed_loop_nlsys(pendulum, law, 2).dynamics(0.0, x0, [], params={"p": [1.0]})
