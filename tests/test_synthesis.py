"""Tests of fuzzypdc.synthesis: LMI conditions, options, certificate, failure reporting."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp

from fuzzypdc.errors import InfeasibleLMIError, InvalidInputError
from fuzzypdc.synthesis import (
    Cone,
    Disc,
    Strip,
    SynthesisProblem,
    certify,
    local_poles,
    pair_poles,
    pole_ranges,
    synthesize,
)

EIG_TOL = 1e-9  # relative tolerance of the test's own eigenvalue checks
POLE_TOL = 1e-6  # [1/s] slack on pole-region membership (eigenvalue rounding)
BOUND_TOL = 1e-6  # relative slack on ||u|| <= mu and |e_k| <= b_k on the ellipsoid
COST_REL_TOL = 1e-4  # integration error allowed in J <= e0' P e0
LQR_REL_TOL = 1e-2  # guaranteed cost of a single rule vs the Riccati optimum
DECAY_TOL = 1e-3  # [1/s] bisection tolerance used in the tests


# ------------------------------------------------------------------------------- models


def robot_model() -> SimpleNamespace:
    """16-rule model of the tracking error (SPEC sections 5 and 10), bits z1..z4, z1 first."""
    lo = np.array([-12.1, 0.66, -0.2, -0.2])
    hi = np.array([12.1, 3.0, 0.2, 0.2])
    A, B = [], []
    for i in range(16):
        bits = [(i >> (3 - k)) & 1 for k in range(4)]
        z1, z2, z3, z4 = np.where(bits, hi, lo)
        A.append([[0.0, z1, 0.0], [-z1, 0.0, z2], [0.0, 0.0, 0.0]])
        B.append([[-1.0, z3], [0.0, -z4], [0.0, -1.0]])
    return SimpleNamespace(A=np.array(A), B=np.array(B))


def random_model(r: int = 3, n: int = 3, m: int = 1, seed: int = 0, spread: float = 0.3):
    """Polytopic system around a controllable (A0, B0), mildly unstable vertices."""
    rng = np.random.default_rng(seed)
    A0 = rng.normal(size=(n, n))
    B0 = rng.normal(size=(n, m))
    A = A0 + spread * rng.normal(size=(r, n, n))
    B = B0 + 0.1 * spread * rng.normal(size=(r, n, m))
    return SimpleNamespace(A=A, B=B)


def single(A, B) -> SimpleNamespace:
    return SimpleNamespace(A=np.asarray(A, float)[None], B=np.asarray(B, float)[None])


# ------------------------------------------------------------------------------- checks


def lam_max(S: np.ndarray) -> float:
    return float(np.linalg.eigvalsh(0.5 * (S + S.T))[-1])


def check_p_domain(model, F, P, *, conditions="tanaka-wang", alpha=0.0):
    """Independent check: He(P (A_i - B_i F_j)) + 2 alpha P in balanced coordinates.

    With P = L L^T the blocks are congruent to He(L^T (A_i - B_i F_j) L^{-T}) + 2 alpha I, which
    keeps the eigenvalue check well conditioned even when P spans many orders of magnitude.
    """
    A, B = model.A, model.B
    r = A.shape[0]
    assert np.linalg.eigvalsh(P)[0] > 0
    L = np.linalg.cholesky(P)
    n = P.shape[0]

    def bal(S):
        return L.T @ np.linalg.solve(L, S.T).T  # L^T S L^{-T}

    G = [[bal(A[i] - B[i] @ F[j]) for j in range(r)] for i in range(r)]
    H = [[G[i][j] + G[i][j].T + 2 * alpha * np.eye(n) for j in range(r)] for i in range(r)]

    def neg(S, strict=True):
        lm, sc = lam_max(S), np.abs(np.linalg.eigvalsh(S)).max()
        return lm < -EIG_TOL * sc if strict else lm <= EIG_TOL * sc

    for i in range(r):
        assert neg(H[i][i]), f"H_{i}{i} not negative definite"
        for j in range(r):
            if i == j:
                continue
            if conditions == "tanaka-wang" and i < j:
                assert neg(H[i][j] + H[j][i], strict=False), f"pair {i},{j}"
            elif conditions == "tuan":
                assert neg(2 / (r - 1) * H[i][i] + H[i][j] + H[j][i]), f"tuan {i},{j}"
            elif conditions == "all-pairs":
                assert neg(H[i][j]), f"H_{i}{j}"


def ellipsoid_points(P: np.ndarray, k: int = 400, seed: int = 1) -> np.ndarray:
    """Points of the boundary {e' P e = 1}, shape (k, n)."""
    rng = np.random.default_rng(seed)
    w = rng.normal(size=(k, P.shape[0]))
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    L = np.linalg.cholesky(P)
    return np.linalg.solve(L.T, w.T).T


# ------------------------------------------------------------------------------- tests


@pytest.fixture(scope="module")
def robot():
    return robot_model()


@pytest.mark.parametrize("conditions", ["tanaka-wang", "tuan", "all-pairs"])
@pytest.mark.parametrize("alpha", [0.0, 0.3])
def test_certified_design_passes_independent_check(conditions, alpha):
    model = random_model(r=3, seed=4)
    design = synthesize(model, conditions=conditions, decay_rate=alpha)
    assert design.certified, design.message
    assert design.F.shape == (3, 1, 3)
    assert design.conditions == conditions
    check_p_domain(model, design.F, design.P, conditions=conditions, alpha=alpha)
    np.testing.assert_allclose(design.P @ design.X, np.eye(3), atol=1e-8)


def test_robot_tanaka_wang_feasible(robot):
    design = synthesize(robot)
    assert design.certified, design.message
    assert design.F.shape == (16, 2, 3)
    check_p_domain(robot, design.F, design.P)
    json.dumps(design.summary())  # JSON-friendly


def test_robot_max_decay_bracket(robot):
    design = synthesize(robot, objective="max-decay", tol=DECAY_TOL)
    assert design.certified, design.message
    alpha = design.decay_rate
    assert alpha > 0
    assert not design.details["at_upper_bound"]
    check_p_domain(robot, design.F, design.P, alpha=alpha)
    # The returned gains do not certify a faster decay, and no gains do at alpha + 2 tol.
    assert not certify(design, robot, decay_rate=alpha + 2 * DECAY_TOL).passed
    above = synthesize(robot, decay_rate=alpha + 2 * DECAY_TOL, diagnose=False, fallback=None)
    assert not above.certified


def test_single_rule_decay_rate_places_poles():
    A = [[0.0, 1.0], [2.0, -1.0]]
    B = [[0.0], [1.0]]
    alpha = 2.5
    design = synthesize(single(A, B), decay_rate=alpha)
    assert design.certified, design.message
    poles = local_poles(single(A, B), design.F)
    assert poles.shape == (1, 2)
    assert np.all(poles.real <= -alpha + POLE_TOL)


def test_single_rule_guaranteed_cost_matches_riccati():
    A = np.array([[0.0, 1.0], [2.0, -1.0]])
    B = np.array([[0.0], [1.0]])
    Q, R = np.diag([2.0, 0.5]), np.array([[0.3]])
    e0 = np.array([0.4, -0.2])
    design = synthesize(single(A, B), objective="guaranteed-cost", Q=Q, R=R, e0=e0)
    assert design.certified, design.message
    P_are = scipy.linalg.solve_continuous_are(A, B, Q, R)
    j_opt = float(e0 @ P_are @ e0)
    assert design.cost_bound >= j_opt * (1 - LQR_REL_TOL)
    assert design.cost_bound <= j_opt * (1 + LQR_REL_TOL)


def test_guaranteed_cost_bounds_simulated_cost():
    model = random_model(r=3, n=3, m=2, seed=4)
    Q, R = np.diag([1.0, 2.0, 0.5]), np.diag([0.5, 1.5])
    e0 = np.array([0.3, -0.1, 0.2])
    design = synthesize(model, objective="guaranteed-cost", Q=Q, R=R, e0=e0)
    assert design.certified, design.message
    assert design.cost_bound == pytest.approx(e0 @ design.P @ e0, rel=1e-12)
    for h in (np.array([1.0, 0.0, 0.0]), np.array([0.2, 0.5, 0.3])):
        A = np.einsum("i,ijk->jk", h, model.A)
        B = np.einsum("i,ijk->jk", h, model.B)
        K = np.einsum("i,ijk->jk", h, design.F)

        def rhs(_t, y, A=A, B=B, K=K):
            e = y[:3]
            u = -K @ e
            return np.concatenate([A @ e + B @ u, [e @ Q @ e + u @ R @ u]])

        sol = solve_ivp(rhs, (0.0, 60.0), np.concatenate([e0, [0.0]]), rtol=1e-10, atol=1e-12)
        assert np.linalg.norm(sol.y[:3, -1]) < 1e-6  # the tail of J is negligible
        assert sol.y[3, -1] <= design.cost_bound * (1 + COST_REL_TOL)


def test_tuan_at_least_as_feasible_as_tanaka_wang():
    model = random_model(r=3, seed=4)
    tw = synthesize(model, objective="max-decay", tol=DECAY_TOL, max_decay_bounds=(0.0, 20.0))
    tu = synthesize(
        model,
        objective="max-decay",
        conditions="tuan",
        tol=DECAY_TOL,
        max_decay_bounds=(0.0, 20.0),
    )
    assert tw.certified and tu.certified
    assert tu.decay_rate >= tw.decay_rate - DECAY_TOL
    check_p_domain(model, tu.F, tu.P, conditions="tuan", alpha=tu.decay_rate)


@pytest.mark.parametrize(
    "region",
    [Strip(1.5), Disc(4.0, 3.0), Cone(np.pi / 4), [Strip(0.5), Disc(6.0, 5.0), Cone(1.0)]],
)
def test_pole_region_contains_local_poles(region):
    model = random_model(r=3, seed=4)
    design = synthesize(model, pole_region=region)
    assert design.certified, design.message
    poles = local_poles(model, design.F)
    for reg in region if isinstance(region, list) else [region]:
        if isinstance(reg, Strip):
            assert np.all(poles.real <= -reg.a + POLE_TOL)
        elif isinstance(reg, Disc):
            assert np.all(np.abs(poles + reg.q) <= reg.rho + POLE_TOL)
        else:
            zeta = pole_ranges(poles)["damping_min"]
            assert zeta >= np.cos(reg.theta) - POLE_TOL


def test_input_bound_holds_on_ellipsoid():
    model = random_model(r=3, n=3, m=2, seed=7)
    e0 = np.array([0.2, -0.3, 0.1])
    mu = 0.8
    design = synthesize(model, input_bound=mu, e0=e0, decay_rate=0.1)
    assert design.certified, design.message
    assert e0 @ design.P @ e0 <= 1 + BOUND_TOL
    pts = ellipsoid_points(design.P)
    u = np.einsum("imn,kn->ikm", design.F, pts)
    assert np.linalg.norm(u, axis=-1).max() <= mu * (1 + BOUND_TOL)


def test_region_box_contains_ellipsoid(robot):
    e0 = np.array([-0.1, -0.1, np.deg2rad(-6.0)])
    b = np.array([0.2, 0.2, np.pi / 2])
    design = synthesize(robot, region_box=b, e0=e0)
    assert design.certified, design.message
    assert e0 @ design.P @ e0 <= 1 + BOUND_TOL
    pts = ellipsoid_points(design.P)
    assert np.all(np.abs(pts) <= b * (1 + BOUND_TOL))


def test_too_fast_decay_with_input_bound_is_infeasible():
    model = random_model(r=3, n=3, m=1, seed=8)
    design = synthesize(model, decay_rate=50.0, input_bound=1e3, e0=[1.0, 1.0, 1.0])
    assert not design.certified
    assert not design.success
    assert design.status == "infeasible"
    assert design.F is None and design.P is None
    assert "decay rate" in design.message and "input bound" in design.message
    assert design.binding == ("decay_rate",)  # the input bound alone is not the obstacle
    with pytest.raises(InfeasibleLMIError, match="infeasible"):
        design.require()


def test_fake_answers_are_rejected():
    model = random_model(r=3, seed=4)
    design = synthesize(model)
    assert design.certified
    bad_P = certify((design.F, -design.P), model)
    assert not bad_P.passed
    assert bad_P.worst_family == "P"
    assert "positive definite" in bad_P.message
    # Open loop of the robot model has a pole at 0: zero gains cannot be certified.
    robot = robot_model()
    bad_F = certify((np.zeros((16, 2, 3)), np.eye(3)), robot)
    assert not bad_F.passed
    assert bad_F.margin <= 0
    good = certify((design.F, design.P), model)
    assert good.passed and good.margin > 0


def test_certificate_of_user_pair_matches_lyapunov():
    A = np.array([[-1.0, 2.0], [0.0, -3.0]])
    B = np.zeros((2, 1))
    F = np.zeros((1, 1, 2))
    P = scipy.linalg.solve_continuous_lyapunov(A.T, -np.eye(2))
    cert = certify((F, P), single(A, B))
    assert cert.passed
    # He(A X) with X = P^{-1} has the same inertia as A' P + P A = -I.
    assert cert.worst_family == "Gamma_ii"
    assert cert.lambda_min_P == pytest.approx(np.linalg.eigvalsh(P)[0])


def test_problem_is_reused_for_new_matrices():
    m1, m2 = random_model(r=2, m=2, seed=10), random_model(r=2, m=2, seed=11)
    prob = SynthesisProblem(2, 3, 2, conditions="tuan")
    for model in (m1, m2):
        design = prob.solve(model.A, model.B)
        assert design.certified, design.message
        check_p_domain(model, design.F, design.P, conditions="tuan")


def test_pole_helpers_closed_form():
    A = np.array([[0.0, 1.0], [-2.0, -2.0]])  # poles -1 +- 1j
    B = np.array([[0.0], [1.0]])
    model = SimpleNamespace(A=np.stack([A, A]), B=np.stack([B, 2 * B]))
    F = np.array([[[0.0, 0.0]], [[0.0, 1.0]]])
    lp = local_poles(model, F)
    np.testing.assert_allclose(np.sort_complex(lp[0]), [-1 - 1j, -1 + 1j])
    pp = pair_poles(model, F)
    assert pp.shape == (2, 2, 2)
    np.testing.assert_allclose(np.sort_complex(pp[0, 0]), np.sort_complex(lp[0]))
    rng = pole_ranges(lp[0])
    assert rng["damping_min"] == pytest.approx(1 / np.sqrt(2))
    assert rng["real_max"] == pytest.approx(-1.0)


def test_unknown_keyword_refused(robot):
    # an explicit keyword-only signature: Python itself names the unknown keyword
    with pytest.raises(TypeError, match="'decay'"):
        synthesize(robot, decay=1.0)
    with pytest.raises(InvalidInputError, match="unknown option"):
        SynthesisProblem(2, 3, 1, solvr="SCS")


def test_wrong_shapes_refused(robot):
    bad = SimpleNamespace(A=robot.A, B=robot.B.transpose(0, 2, 1))
    with pytest.raises(
        InvalidInputError, match=r"B: expected shape \(16, 3, N\) but found \(16, 2, 3\)"
    ):
        synthesize(bad)
    with pytest.raises(InvalidInputError, match=r"e0: expected shape \(3\) but found \(2,\)"):
        synthesize(robot, input_bound=1.0, e0=[0.1, 0.2])
    with pytest.raises(InvalidInputError, match=r"F: expected shape \(16, 2, 3\)"):
        certify((np.zeros((16, 3, 2)), np.eye(3)), robot)


def test_invalid_option_values_refused():
    model = random_model(r=2, seed=1)
    with pytest.raises(InvalidInputError, match="conditions"):
        synthesize(model, conditions="tanaka")
    with pytest.raises(InvalidInputError, match="e0"):
        synthesize(model, objective="guaranteed-cost")
    with pytest.raises(InvalidInputError, match="Cone.theta"):
        Cone(2.0)
    with pytest.raises(InvalidInputError, match="max-decay"):
        synthesize(model, objective="max-decay", decay_rate=1.0)


def test_front_end_signatures_follow_the_one_options_object():
    """The explicit keyword-only signatures cannot drift from `SynthesisOptions`: every
    keyword is an option (or a front end's own), every option a keyword, and every keyword is
    documented in the numpydoc Parameters section."""
    import inspect

    from fuzzypdc.synthesis import OPTION_NAMES, synthesize
    from fuzzypdc.synthesis.it2 import synthesize_it2
    from fuzzypdc.synthesis.reduced import robust_reduced_design

    own = {
        synthesize: ({"options"}, set()),
        synthesize_it2: ({"matching", "relaxation", "weight_m"}, {"conditions", "polya_degree"}),
        robust_reduced_design: (
            {"keep"},
            {
                "conditions",
                "polya_degree",
                "objective",
                "Q",
                "R",
                "pole_region",
                "diagnose",
                "cost_lift",
            },
        ),
    }
    for fn, (extra, absent) in own.items():
        params = inspect.signature(fn).parameters
        keywords = {n for n, p in params.items() if p.kind is inspect.Parameter.KEYWORD_ONLY}
        assert keywords == (set(OPTION_NAMES) - absent) | extra, fn.__name__
        doc = fn.__doc__.split("Returns")[0]
        for name in keywords:
            assert name in doc, f"{fn.__name__}: keyword {name!r} is not documented"
