"""The guaranteed cost through the lift ``W_k >= M_k' R M_k``, ``V >= X Q X`` (issue 16).

The back ends solve every cost block as ``n x n`` (``sym + c V + sum_k c_k W_k``) beside the lift
blocks; the certificate checks the cost blocks at the least lift, the Schur complement of the
cost condition itself.  What must hold:

- the certificate's ``n x n`` block is negative exactly when the textbook Schur block
  ``[[sym, (Q^1/2 X)', (R^1/2 M_k)', ...], [Q^1/2 X, -I/c, ...], ...]`` is (Schur's lemma,
  checked here on random points near the edge, with an independent construction);
- the lifted solve reaches the optimum of the textbook statement, written here in cvxpy
  independently of `fuzzypdc.synthesis.conditions`;
- no cone of the solver's data is larger than the lift's: the pair blocks are ``n x n``.
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest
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
    Qh = np.linalg.cholesky(Q).T  # any square root: G'G = X Q X
    Rh = np.linalg.cholesky(R).T
    cols = [np.sqrt(2.0) * Qh @ X, Rh @ M[k], Rh @ M[j]]
    sizes = [n, m, m]
    top = [S] + [g.T for g in cols]
    rows = [top]
    for a, g in enumerate(cols):
        row = [g] + [-np.eye(sizes[a]) if a == b else np.zeros((sizes[a], sizes[b])) for b in
                     range(3)]  # fmt: skip
        rows.append(row)
    return np.block(rows)


def test_certificate_block_is_negative_exactly_when_the_textbook_block_is():
    """Schur's lemma through `families`: sign of lambda_max agrees on points near the edge."""
    rng = np.random.default_rng(0)
    r, n, m = 3, 3, 2
    model = random_model(r=r, n=n, m=m, seed=4)
    Q, R = np.diag([1.0, 2.0, 3.0]), np.array([[1.0, 0.2], [0.2, 0.5]])
    o = SynthesisOptions(r, n, m, objective="guaranteed-cost", Q=Q, R=R, e0=E0)
    c = Conditions(o)
    agree = {True: 0, False: 0}
    for _ in range(200):
        G = rng.normal(size=(n, n))
        X = G @ G.T + 0.1 * np.eye(n)
        M = [rng.normal(size=(m, n)) for _ in range(r)]
        # shift A so that the pair block (0, 1) sits near its edge
        fams = families(c, model.A, model.B, Variables(X=X, M=M), 0.0, np.block)
        pair = dict(next(f for f in fams if f.name == "cost_ij").blocks)[(0, 1)]
        shift = -0.5 * np.linalg.eigvalsh(pair)[-1] + 0.05 * rng.normal()
        A = model.A + shift * np.linalg.inv(X)[None] / 2.0  # adds shift * I to He(A X) per term
        fams = families(c, A, model.B, Variables(X=X, M=M), 0.0, np.block)
        small = dict(next(f for f in fams if f.name == "cost_ij").blocks)[(0, 1)]
        big = _textbook_pair_block(A, model.B, X, M, Q, R, 0, 1, 0.0)
        neg_small = np.linalg.eigvalsh(0.5 * (small + small.T))[-1] < 0
        neg_big = np.linalg.eigvalsh(0.5 * (big + big.T))[-1] < 0
        assert neg_small == neg_big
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
def test_lifted_solve_reaches_the_textbook_optimum(which):
    """Both back ends' lifted statement reach the textbook statement's optimum at one margin,
    and the protocol's design passes the public certificate."""
    if which == "random":
        model, Q, R = random_model(r=4, n=3, m=2, seed=3), np.diag([1.0, 2.0, 0.5]), np.eye(2)
    else:
        model, Q, R = robot_model(), np.diag([10.0, 10.0, 30.0]), np.eye(2)
    r, n, m = model.B.shape
    margin = 1e-6
    o = SynthesisOptions(r, n, m, objective="guaranteed-cost", Q=Q, R=R, e0=E0)
    ref = _textbook_optimum(model.A, model.B, Q, R, E0, margin)
    for backend in (ConicBackend, CvxpyBackend):
        ans = backend(Conditions(o)).solve(model.A, model.B, 0.0, margin)
        assert ans.point is not None, ans.native
        assert ans.point["gamma"] == pytest.approx(ref, rel=1e-5), (backend, ref)
        d = synthesize(model, backend="conic" if backend is ConicBackend else "cvxpy",
                       objective="guaranteed-cost", Q=Q, R=R, e0=E0, diagnose=False)  # fmt: skip
        assert d.status == CERTIFIED, d.message
        assert certify(d, model).passed
        assert d.cost_bound >= ref * (1 - 1e-6)  # a certified bound is never below the optimum


def test_no_cone_is_larger_than_the_lift_on_the_16_rule_cost_problem():
    model = robot_model()
    o = SynthesisOptions(16, 3, 2, objective="guaranteed-cost", Q=np.diag([10.0, 10, 30]),
                         R=np.eye(2), e0=E0)  # fmt: skip
    be = ConicBackend(Conditions(o))
    _, _, _, _, cones = be.data(model.A, model.B, 0.0, 1e-6)
    sizes = sorted({int(str(c).split("(")[1].rstrip(")")) for c in cones})
    # 3: every cost block and the pairs; 4: the e0 epigraph; 5: a W_k lift; 6: the V lift
    assert sizes == [3, 4, 5, 6], sizes
    assert len(cones) == 16 + 120 + 16 + 1 + 1 + 1  # diagonal, pairs, W_k, V, epigraph, X floor
