"""The guaranteed cost through the lift ``W_k >= M_k' R M_k``, ``V >= X Q X`` (option
``cost_lift``, issue 16).

With the option the back ends solve every cost block as ``n x n`` (``sym + c V + sum_k c_k
W_k``) beside the lift blocks; the certificate checks the Schur blocks of the cost either way.
What must hold:

- at the least lift a lifted block is negative exactly when the Schur block is (Schur's lemma,
  on random points near the edge, through `families` in both forms and an independent Schur
  construction);
- the lifted solve reaches the optimum of the Schur statement, written here in cvxpy
  independently of `fuzzypdc.synthesis.conditions`, and its design passes the certificate;
- no cone of the lifted solver data is larger than the lift's (the pair blocks are ``n x n``),
  where the Schur statement's pair blocks are ``2 n + 2 m``;
- without the option nothing changes: no lift variable, no lift block.
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest
import scipy.linalg
from test_synthesis import random_model, robot_model

from fuzzypdc.synthesis import CERTIFIED, SynthesisOptions, certify, synthesize
from fuzzypdc.synthesis._backends import (
    ConicBackend,
    CvxpyBackend,
)
from fuzzypdc.synthesis.conditions import Conditions, Variables, families

E0 = np.array([0.1, -0.1, 0.05])


def _textbook_pair_block(A, B, X, M, Q, R, k, j, alpha):
    """Tanaka-Wang's cost block of the pair ``k < j`` as one Schur block (``-I`` blocks)."""
    n, m = X.shape[0], M[0].shape[0]
    S = sum(
        (A[a] @ X - B[a] @ M[b]) + (A[a] @ X - B[a] @ M[b]).T + 2 * alpha * X
        for a, b in ((k, j), (j, k))
    )
    Qh = scipy.linalg.sqrtm(Q).real  # the symmetric square roots
    Rh = scipy.linalg.sqrtm(R).real
    cols = [np.sqrt(2.0) * Qh @ X, Rh @ M[k], Rh @ M[j]]
    sizes = [n, m, m]
    top = [S] + [g.T for g in cols]
    rows = [top]
    for a, g in enumerate(cols):
        row = [g] + [-np.eye(sizes[a]) if a == b else np.zeros((sizes[a], sizes[b])) for b in
                     range(3)]  # fmt: skip
        rows.append(row)
    return np.block(rows)


def test_lifted_block_is_negative_exactly_when_the_schur_block_is():
    """Schur's lemma through `families`: sign of lambda_max agrees on points near the edge."""
    rng = np.random.default_rng(0)
    r, n, m = 3, 3, 2
    model = random_model(r=r, n=n, m=m, seed=4)
    Q, R = np.diag([1.0, 2.0, 3.0]), np.array([[1.0, 0.2], [0.2, 0.5]])
    o = SynthesisOptions(r, n, m, objective="guaranteed-cost", Q=Q, R=R, e0=E0)
    c = Conditions(o)

    def pair(A, X, M, lift):
        fams = families(c, A, model.B, Variables(X=X, M=M, lift=lift), 0.0, np.block)
        return dict(next(f for f in fams if f.name == "cost_ij").blocks)[(0, 1)], fams

    agree = {True: 0, False: 0}
    for _ in range(200):
        G = rng.normal(size=(n, n))
        X = G @ G.T + 0.1 * np.eye(n)
        M = [rng.normal(size=(m, n)) for _ in range(r)]
        least = {"W": [Mk.T @ R @ Mk for Mk in M], "V": X @ Q @ X}
        # shift A so that the pair block (0, 1) sits near its edge
        small, _ = pair(model.A, X, M, least)
        shift = -0.5 * np.linalg.eigvalsh(small)[-1] + 0.05 * rng.normal()
        A = model.A + shift * np.linalg.inv(X)[None] / 2.0  # adds shift * I to He(A X) per term
        small, _ = pair(A, X, M, least)
        schur, fams = pair(A, X, M, None)
        independent = _textbook_pair_block(A, model.B, X, M, Q, R, 0, 1, 0.0)
        assert schur.shape == (2 * n + 2 * m,) * 2 and small.shape == (n, n)
        np.testing.assert_allclose(schur, independent, atol=1e-12)
        neg_small = np.linalg.eigvalsh(0.5 * (small + small.T))[-1] < 0
        neg_schur = np.linalg.eigvalsh(0.5 * (schur + schur.T))[-1] < 0
        assert neg_small == neg_schur
        agree[bool(neg_small)] += 1
    assert agree[True] > 20 and agree[False] > 20, agree  # both sides of the edge were reached
    # the lift is imposed, never certified: the certificate's families do not contain it
    assert not any(f.name.startswith("cost-lift") for f in fams)


def _textbook_optimum(A, B, Q, R, e0, margin):
    """min gamma, Tanaka-Wang guaranteed cost with (10 x 10)-style Schur blocks, in cvxpy."""
    r, n, m = B.shape
    X = cp.Variable((n, n), symmetric=True)
    M = [cp.Variable((m, n)) for _ in range(r)]
    g = cp.Variable()
    Qh, Rh = np.linalg.cholesky(Q).T, np.linalg.cholesky(R).T

    def gam(i, j):
        L = A[i] @ X - B[i] @ M[j]
        return L + L.T

    def schur(S, cx, ks):
        cols = [np.sqrt(cx) * Qh @ X] + [Rh @ M[k] for k in ks]
        sizes = [n] + [m] * len(ks)
        rows = [[S] + [c_.T for c_ in cols]]
        for a, c_ in enumerate(cols):
            rows.append([c_] + [-np.eye(sizes[a]) if a == b else np.zeros((sizes[a], sizes[b]))
                                for b in range(len(cols))])  # fmt: skip
        return cp.bmat(rows)

    cons = [X >> margin * np.eye(n), cp.bmat([[cp.reshape(g, (1, 1), order="C"), e0[None, :]],
                                              [e0[:, None], X]]) >> 0]  # fmt: skip
    for k in range(r):
        blk = schur(gam(k, k), 1.0, [k])
        cons.append(blk << -margin * np.eye(blk.shape[0]))
        for j in range(k + 1, r):
            blk = schur(gam(k, j) + gam(j, k), 2.0, [k, j])
            cons.append(blk << -margin * np.eye(blk.shape[0]))
    cp.Problem(cp.Minimize(g), cons).solve(solver="CLARABEL")
    return float(g.value)


@pytest.mark.parametrize("which", ["random", "robot"])
def test_lifted_solve_reaches_the_schur_optimum(which):
    """Both back ends' lifted statement reach the Schur statement's optimum at one margin, and
    a lifted design passes the public certificate."""
    if which == "random":
        model, Q, R = random_model(r=4, n=3, m=2, seed=3), np.diag([1.0, 2.0, 0.5]), np.eye(2)
    else:
        model, Q, R = robot_model(), np.diag([10.0, 10.0, 30.0]), np.eye(2)
    r, n, m = model.B.shape
    margin = 1e-6
    o = SynthesisOptions(r, n, m, objective="guaranteed-cost", Q=Q, R=R, e0=E0, cost_lift=True)
    ref = _textbook_optimum(model.A, model.B, Q, R, E0, margin)
    for backend in (ConicBackend, CvxpyBackend):
        ans = backend(Conditions(o)).solve(model.A, model.B, 0.0, margin)
        assert ans.point is not None, ans.native
        assert ans.point["gamma"] == pytest.approx(ref, rel=1e-5), (backend, ref)
    kw = dict(objective="guaranteed-cost", Q=Q, R=R, e0=E0, diagnose=False)
    for backend in ("conic", "cvxpy"):
        d = synthesize(model, backend=backend, cost_lift=True, **kw)
        plain = synthesize(model, backend=backend, **kw)
        assert d.status == plain.status == CERTIFIED, d.message
        assert certify(d, model, Q=Q, R=R, e0=E0, objective="guaranteed-cost").passed
        # the same statement certifies both; the bounds agree to the protocol's retry margin
        assert d.cost_bound == pytest.approx(plain.cost_bound, rel=1e-2)


def _cone_sizes(cost_lift: bool):
    model = robot_model()
    o = SynthesisOptions(16, 3, 2, objective="guaranteed-cost", Q=np.diag([10.0, 10, 30]),
                         R=np.eye(2), e0=E0, cost_lift=cost_lift)  # fmt: skip
    be = ConicBackend(Conditions(o))
    _, _, _, _, cones = be.data(model.A, model.B, 0.0, 1e-6)
    return [int(str(c).split("(")[1].rstrip(")")) for c in cones], be


def test_no_cone_is_larger_than_the_lift_on_the_16_rule_cost_problem():
    sizes, be = _cone_sizes(True)
    # 3: every cost block and the pairs, the X floor; 4: the e0 epigraph; 5: a W_k lift; 6: V
    assert sorted(set(sizes)) == [3, 4, 5, 6], sizes
    assert len(sizes) == 16 + 120 + 1 + 1 + 16 + 1  # diagonal, pairs, floor, epigraph, W_k, V
    assert {"V", "W_0", "W_15"} <= set(be._index)
    # without the option: the Schur statement, 2 n + m rows per diagonal block, 2 n + 2 m per
    # pair, and no lift variable
    sizes, be = _cone_sizes(False)
    assert sorted(set(sizes)) == [3, 4, 8, 10], sizes
    assert sizes.count(10) == 120 and sizes.count(8) == 16
    assert not {"V", "W_0"} & set(be._index)


def test_cost_lift_takes_a_bool_only():
    from fuzzypdc.errors import InvalidInputError

    with pytest.raises(InvalidInputError, match="cost_lift: expected True or False"):
        SynthesisOptions.create(2, 2, 1, cost_lift="no")


@pytest.mark.parametrize("backend", ["conic", "cvxpy"])
def test_lifted_cost_of_one_fixed_loop_is_its_exact_quadratic_cost(backend):
    """Fixed gains through the lift: for one linear loop ``G = A - B F`` the least bound
    ``e0' P e0`` is the Lyapunov equation's exact cost (closed form)."""
    from fuzzypdc.synthesis import certify_gains

    plant = random_model(r=1, n=3, m=1, seed=0)
    F = synthesize(plant, decay_rate=0.2).require().F
    Q, R = np.diag([1.0, 2.0, 3.0]), np.array([[0.5]])
    G = plant.A[0] - plant.B[0] @ F[0]
    exact = E0 @ scipy.linalg.solve_continuous_lyapunov(G.T, -(Q + F[0].T @ R @ F[0])) @ E0
    d = certify_gains(plant, F, objective="guaranteed-cost", Q=Q, R=R, e0=E0, backend=backend,
                      cost_lift=True)  # fmt: skip
    assert d.certified, d.message
    assert exact * (1 - 1e-9) <= d.cost_bound <= exact * (1 + 1e-4)


def test_lifted_it2_cost_design_is_certified_with_the_schur_bound():
    from test_type2 import _small_it2

    from fuzzypdc.synthesis.it2 import certify_it2, synthesize_it2

    model = _small_it2(0.3)
    e0 = np.array([0.3, -0.2])
    kw = dict(objective="guaranteed-cost", e0=e0, Q=np.eye(2), R=np.eye(1))
    lifted = synthesize_it2(model, cost_lift=True, **kw)
    plain = synthesize_it2(model, **kw)
    assert lifted.certified and plain.certified, lifted.message
    cert, ratio = certify_it2(lifted, model)
    assert cert.passed and (ratio is None or ratio.passed)
    assert lifted.cost_bound == pytest.approx(plain.cost_bound, rel=1e-3)
