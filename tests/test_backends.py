"""Tests of the two back ends and of the one statement they share (`synthesis.conditions`)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_synthesis import random_model, robot_model

from fuzzypdc.errors import InvalidInputError
from fuzzypdc.synthesis import (
    CERTIFIED,
    INFEASIBLE,
    Cone,
    Disc,
    Strip,
    SynthesisOptions,
    SynthesisProblem,
    _affine,
    certify,
    synthesize,
)
from fuzzypdc.synthesis._backends import ConicBackend, CvxpyBackend
from fuzzypdc.synthesis.conditions import Conditions, Variables, families

DECAY_TOL = 1e-3  # [1/s] bisection tolerance
ALGEBRA_TOL = 1e-12  # affine evaluation against numpy, relative to the entries
E0 = np.array([0.1, -0.1, 0.05])


def unstabilisable(r: int = 2) -> SimpleNamespace:
    """An unstable mode that no input reaches: infeasible for every condition family."""
    A = np.array([[[1.0, 0.0], [0.0, -1.0]]] * r) + 0.01 * np.arange(r)[:, None, None]
    B = np.array([[[0.0], [1.0]]] * r)
    return SimpleNamespace(A=A, B=B)


# Every condition family through both back ends, on models where they are certified and
# where they are proven infeasible.
MODELS = {
    "robot": (robot_model, {}),
    "robot-decay": (robot_model, {"decay_rate": 0.3}),
    "robot-cost": (
        robot_model,
        {"objective": "guaranteed-cost", "Q": np.diag([10.0, 10, 30]), "R": 0.01 * np.eye(2),
         "e0": E0},
    ),
    "robot-bound-box": (
        robot_model,
        {"decay_rate": 0.2, "e0": E0, "input_bound": 20.0, "region_box": [0.2, 0.2, 1.5]},
    ),
    "robot-regions": (robot_model, {"pole_region": [Strip(0.5), Disc(5.0, 40.0), Cone(1.2)]}),
    "random-3": (lambda: random_model(r=3, n=3, m=1, seed=0), {}),
    "random-4-tuan": (lambda: random_model(r=4, n=3, m=2, seed=3), {"conditions": "tuan"}),
    "random-4-all-pairs": (
        lambda: random_model(r=4, n=2, m=1, seed=7),
        {"conditions": "all-pairs", "decay_rate": 0.1},
    ),
    "unstabilisable": (unstabilisable, {}),
    "unstabilisable-tuan": (lambda: unstabilisable(3), {"conditions": "tuan"}),
    "robot-too-fast": (robot_model, {"decay_rate": 1e3}),
}  # fmt: skip


@pytest.mark.parametrize("name", list(MODELS))
def test_both_back_ends_reach_the_same_verdict(name):
    make, opts = MODELS[name]
    model = make()
    conic = synthesize(model, backend="conic", diagnose=False, **opts)
    cvx = synthesize(model, backend="cvxpy", diagnose=False, **opts)
    assert conic.status == cvx.status
    expected = INFEASIBLE if "unstabilisable" in name or "too-fast" in name else CERTIFIED
    assert conic.status == expected, conic.message
    for d in (conic, cvx):
        assert d.success == d.certified
        if d.certified:
            cert_opts = {k: v for k, v in opts.items()}
            assert certify((d.F, d.P), model, **cert_opts).passed
        else:
            assert d.F is None and d.P is None
    if "cost" in name:  # the optimum is unique: both back ends find the same cost bound
        assert conic.cost_bound == pytest.approx(cvx.cost_bound, rel=1e-5)


@pytest.mark.parametrize(
    "opts",
    [
        {"conditions": "tanaka-wang", "decay_rate": 0.4},
        {"conditions": "tuan", "objective": "guaranteed-cost", "e0": E0},
        {"conditions": "tuan", "objective": "guaranteed-cost", "e0": E0, "cost_lift": True},
        {"conditions": "all-pairs", "e0": E0, "input_bound": 3.0, "region_box": [1.0, 2.0, 3.0]},
        {"pole_region": [Strip(0.3), Disc(2.0, 9.0), Cone(1.0)]},
    ],
)
def test_conic_data_is_the_statement(opts):
    """``b - A x`` unpacks, block by block, to the statement evaluated with numpy at ``x``."""
    model = random_model(r=3, n=3, m=2, seed=11)
    o = SynthesisOptions.create(3, 3, 2, **opts)
    cond = Conditions(o)
    backend = ConicBackend(cond)
    margin = 1e-4
    alpha = float(o.decay_rate or 0.0)
    _, _, Acon, b, cones = backend.data(model.A, model.B, alpha, margin)
    rng = np.random.default_rng(0)
    x = rng.normal(size=Acon.shape[1])
    s = b - Acon @ x
    lay = backend.layout
    X = lay.value(x, 0)
    M = [lay.value(x, 1 + j) for j in range(3)]
    gamma = lay.value(x, backend._gamma_index) if o.objective == "guaranteed-cost" else None
    lift = None
    if o.cost_lift:  # the cost lift's variables at x too
        at = backend._index
        lift = {"W": [lay.value(x, at[f"W_{k}"]) for k in range(3)], "V": lay.value(x, at["V"])}
    fams = families(cond, model.A, model.B, Variables(X, M, None, gamma, lift=lift), alpha,
                    np.block, imposed=True)  # fmt: skip
    expected = [
        ((-margin if fam.tightened else 0.0) * np.eye(blk.shape[0]) - blk)
        for fam in fams
        for _, blk in fam.blocks
    ]
    assert len(expected) == len(cones)
    pos = 0
    for want in expected:
        k = want.shape[0]
        nt = k * (k + 1) // 2
        got = _unsvec(s[pos : pos + nt], k)
        np.testing.assert_allclose(got, 0.5 * (want + want.T), rtol=1e-12, atol=1e-12)
        pos += nt
    assert pos == s.size


def _unsvec(v: np.ndarray, n: int) -> np.ndarray:
    """Inverse of Clarabel's svec (upper triangle by columns, off-diagonals times sqrt 2)."""
    S = np.zeros((n, n))
    k = 0
    for q in range(n):
        for p in range(q + 1):
            S[p, q] = S[q, p] = v[k] / (1.0 if p == q else np.sqrt(2.0))
            k += 1
    return S


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(1, 4),
    m=st.integers(1, 3),
    seed=st.integers(0, 2**31 - 1),
)
def test_affine_algebra_evaluates_like_numpy(n, m, seed):
    """Every operation the statement uses gives, at any point, what numpy gives."""
    rng = np.random.default_rng(seed)
    lay = _affine.VariableLayout()
    X, M = lay.add("X", (n, n), symmetric=True), lay.add("M", (m, n))
    x = rng.normal(size=lay.size)
    Xv, Mv = lay.value(x, 0), lay.value(x, 1)
    assert np.allclose(Xv, Xv.T)
    C, D = rng.normal(size=(n, n)), rng.normal(size=(n, m))
    s = rng.normal()
    exprs = [
        (C @ X - D @ M, C @ Xv - D @ Mv),
        ((C @ X).T + s * X - 2.0, (C @ Xv).T + s * Xv - 2.0),
        (_affine.bmat([[X, M.T], [M, np.eye(m)]]), np.block([[Xv, Mv.T], [Mv, np.eye(m)]])),
        (-(X @ C) + np.ones((n, n)), -(Xv @ C) + np.ones((n, n))),
    ]
    for aff, want in exprs:
        got = aff.const + sum(
            np.tensordot(c, x[lay.offset(k) : lay.offset(k) + c.shape[2]], axes=([2], [0]))
            for k, c in aff.terms.items()
        )
        np.testing.assert_allclose(got, want, rtol=ALGEBRA_TOL, atol=ALGEBRA_TOL * 10)


def test_a_solve_does_not_depend_on_what_was_solved_before():
    model_a = robot_model()
    model_b = random_model(r=16, n=3, m=2, seed=4, spread=0.1)
    for backend in ("conic", "cvxpy"):
        fresh = SynthesisProblem(16, 3, 2, backend=backend, decay_rate=0.3)
        first = fresh.solve(model_a.A, model_a.B)
        used = SynthesisProblem(16, 3, 2, backend=backend, decay_rate=0.3)
        used.solve(model_b.A, model_b.B)
        used.solve(model_a.A, model_a.B, decay_rate=1.2)
        again = used.solve(model_a.A, model_a.B)
        assert first.status == again.status == CERTIFIED
        np.testing.assert_array_equal(first.F, again.F)
        np.testing.assert_array_equal(first.P, again.P)


def test_redesign_certifies_the_new_model_not_the_old():
    lo = np.array([-12.1, 0.66, -0.2, -0.2])
    hi = np.array([12.1, 3.0, 0.2, 0.2])
    old = robot_model()
    new = SimpleNamespace(A=1.5 * old.A, B=old.B.copy())
    new.B[:, :, 1] *= 1.5
    prob = SynthesisProblem(16, 3, 2, decay_rate=0.5)
    d_old = prob.solve(old.A, old.B).require()
    d_new = prob.solve(new.A, new.B).require()
    assert not np.allclose(d_old.F, d_new.F)
    on_new = certify((d_new.F, d_new.P), new, decay_rate=0.5)
    assert on_new.passed
    assert d_new.certificate.worst_lambda_max == pytest.approx(on_new.worst_lambda_max, rel=1e-12)
    assert lo.size == hi.size == 4


def test_max_decay_is_the_same_through_both_back_ends():
    model = random_model(r=3, n=3, m=1, seed=0)
    conic = SynthesisProblem(3, 3, 1, objective="max-decay").solve(model.A, model.B)
    cvx = SynthesisProblem(3, 3, 1, objective="max-decay", backend="cvxpy").solve(model.A, model.B)
    assert conic.certified and cvx.certified
    assert abs(conic.decay_rate - cvx.decay_rate) <= 2 * DECAY_TOL
    assert certify((conic.F, conic.P), model, decay_rate=conic.decay_rate).passed


def test_wrong_shapes_and_options_refused():
    model = robot_model()
    with pytest.raises(InvalidInputError, match="B: expected shape"):
        SynthesisProblem(16, 3, 2).solve(model.A, model.B[:, :, :1])
    with pytest.raises(InvalidInputError, match="backend"):
        SynthesisProblem(16, 3, 2, backend="mosek")
    with pytest.raises(InvalidInputError, match="unknown option"):
        SynthesisProblem(16, 3, 2, colour="red")


def test_cost_blocks_keep_their_size_when_a_matching_bound_is_zero():
    """Membership-dependent cost with rho_j = 0 for some j: every block of a family has the
    same size (a zero weight keeps its Schur column), so the certificate can stack them."""
    model = random_model(r=2, n=2, m=1, seed=1)
    o = SynthesisOptions.create(2, 2, 1, objective="guaranteed-cost", e0=[1.0, 0.0])
    cond = Conditions(o, matching="membership-dependent", rho=np.array([0.0, 0.9]))
    rng = np.random.default_rng(0)
    X = np.eye(2)
    v = Variables(X, list(rng.normal(size=(2, 1, 2))), list(-np.eye(2)[None].repeat(2, 0)))
    for fam in families(cond, model.A, model.B, v, 0.0, np.block):
        assert len({np.shape(blk) for _, blk in fam.blocks}) == 1, fam.name


def test_a_non_strict_block_may_not_be_positive_at_all():
    from fuzzypdc.synthesis.certificate import _check_family
    from fuzzypdc.synthesis.conditions import Family

    L = np.eye(1)
    tiny = np.array([[1e-14]])
    assert not _check_family(Family("pairs", False, [((0, 1), tiny)], layout=""), 1e-9, L).passed
    assert _check_family(Family("pairs", False, [((0, 1), -tiny)], layout=""), 1e-9, L).passed
    # a strict block needs its margin relative to its own norm: a 2x2 block with eigenvalues
    # -1 and -1e-12 is not negative definite with room
    nearly = np.diag([-1.0, -1e-12])
    assert not _check_family(Family("ii", True, [((0,), nearly)], layout=""), 1e-9, L).passed


def test_certify_takes_a_reduced_rule_design():
    from fuzzypdc.synthesis.reduced import robust_reduced_design

    model = SimpleNamespace(**vars(robot_model()))
    from fuzzypdc.robot.paths import Reference, paper_path
    from fuzzypdc.robot.tracking import PREMISE_NAMES, robot_ts_model

    full = robot_ts_model(Reference(paper_path("a")))
    rd = robust_reduced_design(full, keep=PREMISE_NAMES[:2], decay_rate=0.5)
    assert rd.certified
    assert certify(rd.design, full).passed
    assert model.A.shape == (16, 3, 3)


def _reference_data(backend: ConicBackend, A, B, alpha: float, margin: float):
    """The conic data assembled block by block (the assembly before it was vectorised)."""
    import scipy.sparse as sp

    lay = backend.layout
    rows, cols, vals, b = [], [], [], []
    row0 = 0
    sizes = []
    for fam in backend.statement.blocks(backend.variables, A, B, alpha, _affine.bmat):
        eps = margin if fam.tightened else 0.0
        for _, blk in fam.blocks:
            k = blk.shape[0]
            p, q = np.triu_indices(k)
            order = np.lexsort((p, q))  # upper triangle by columns
            p, q = p[order], q[order]
            w = np.where(p == q, 1.0, np.sqrt(2.0))
            const = 0.5 * (blk.const + blk.const.T)
            b.append((-eps * np.eye(k) - const)[p, q] * w)
            for var, coef in blk.terms.items():
                S = (0.5 * w)[:, None] * (coef[p, q, :] + coef[q, p, :])
                r_, c_ = np.divmod(np.arange(S.size), S.shape[1])
                rows.append(row0 + r_)
                cols.append(lay.offset(var) + c_)
                vals.append(S.ravel())
            sizes.append(k)
            row0 += p.size
    v, r, c = np.concatenate(vals), np.concatenate(rows), np.concatenate(cols)
    keep = v != 0.0
    Acon = sp.csc_matrix((v[keep], (r[keep], c[keep])), shape=(row0, lay.size))
    return Acon, np.concatenate(b), sizes


@pytest.mark.parametrize(
    "opts",
    [
        {"conditions": "tanaka-wang", "decay_rate": 0.4},
        {"objective": "guaranteed-cost", "e0": E0, "input_bound": 3.0, "region_box": [1, 2, 3]},
        {"conditions": "tuan", "objective": "guaranteed-cost", "e0": E0, "pole_region": Disc(0, 9)},
        {"conditions": "liu-zhang", "decay_rate": 0.2},
        {"conditions": "polya", "polya_degree": 1},
    ],
)
def test_vectorised_conic_data_is_the_block_by_block_data_exactly(opts):
    """The blocks of one shape assembled together give the same numbers, bit for bit, in the
    same rows as the block-by-block assembly: the solver sees the same problem."""
    model = random_model(r=4, n=3, m=2, seed=5)
    o = SynthesisOptions.create(4, 3, 2, **opts)
    backend = ConicBackend(Conditions(o))
    alpha = float(o.decay_rate or 0.0)
    _, _, Acon, b, cones = backend.data(model.A, model.B, alpha, 1e-5)
    want_A, want_b, sizes = _reference_data(backend, model.A, model.B, alpha, 1e-5)
    assert len(cones) == len(sizes)
    assert np.array_equal(b, want_b)
    assert Acon.shape == want_A.shape
    assert (Acon != want_A).nnz == 0


def test_a_64_rule_model_is_certified_on_the_conic_path_and_rechecked():
    """64 rules (4 states, 2 inputs; 522 unknowns, 2,081 blocks), re-checked with numpy."""
    rng = np.random.default_rng(0)
    A = 0.5 * rng.normal(size=(4, 4)) + 0.05 * rng.normal(size=(64, 4, 4))
    B = rng.normal(size=(4, 2)) + 0.05 * rng.normal(size=(64, 4, 2))
    model = SimpleNamespace(A=A, B=B)
    d = synthesize(model, decay_rate=0.1, diagnose=False, fallback=None)
    assert d.status == CERTIFIED, d.message
    cert = certify((d.F, d.P), model, decay_rate=0.1)
    assert cert.passed and cert.margin > 0
    # the closed loop of every pair of rules decays: the certificate's meaning, in numpy
    Xinv = d.P
    for i in (0, 17, 63):
        for j in (0, 40):
            G = A[i] - B[i] @ d.F[j] + A[j] - B[j] @ d.F[i]
            assert np.linalg.eigvalsh(G.T @ Xinv + Xinv @ G + 0.4 * Xinv).max() < 0


@pytest.mark.parametrize(
    "opts",
    [
        {"conditions": "tuan", "decay_rate": 0.3},
        {"objective": "guaranteed-cost", "Q": np.eye(3), "R": np.eye(2), "e0": E0},
        {"e0": E0, "input_bound": 3.0, "region_box": [1.0, 2.0, 3.0]},
        {"pole_region": [Strip(0.3), Disc(2.0, 9.0), Cone(1.0)]},
    ],
)
def test_the_svec_form_compiles_to_cvxpys_own_clarabel_data(opts):
    """The blocks handed to cvxpy in Clarabel's svec form compile to the very data cvxpy
    compiles from the PSD constraints (A, b, c bit for bit, the same cones)."""
    be = CvxpyBackend(Conditions(SynthesisOptions(3, 3, 2, **opts)))
    if "CLARABEL" not in be._problems:
        pytest.skip("this cvxpy has no svec form of a PSD constraint")
    model = random_model(r=3, n=3, m=2, seed=11)
    for i in range(3):
        be.A[i].value, be.B[i].value = model.A[i], model.B[i]
    be.alpha.value, be.eps.value = 0.25, 1e-6
    plain, _, _ = be.problem.get_problem_data("CLARABEL")
    svec, _, _ = be._problems["CLARABEL"].get_problem_data("CLARABEL")
    assert str(plain["dims"]) == str(svec["dims"])
    np.testing.assert_array_equal(plain["c"], svec["c"])
    np.testing.assert_array_equal(plain["b"], svec["b"])
    assert (plain["A"] != svec["A"]).nnz == 0 and plain["A"].shape == svec["A"].shape
