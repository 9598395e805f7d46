"""Verdicts do not depend on the back end or on what was solved before (issue: one core).

300 random T-S problems (2 to 4 states, 1 to 2 inputs, 2 to 8 rules), badly scaled by a random
change of state and input units (entries spanning about 1e-3 to 1e3), each at decay rates within
1 % of its certified edge, are solved in shuffled order through the conic back end and through
cvxpy, one problem object per size and condition family (so that a solve follows solves of
other models on the same object).  Both must give the same verdict, every certified answer must
pass the public certificate, and a problem solved again after the others gives the same numbers.

Each edge is bracketed to `EDGE_RTOL` on the conic back end (`edge_bracket`), starting from the
brackets found before (`_verdict_edges.EDGES`): both ends are solved again, and a bracket they
do not confirm is searched from scratch.

The fallback solver and the diagnosis of infeasible problems are switched off here
(``fallback=None``, ``diagnose=False``): both are shared by the back ends and would only add run
time (SCS on the undetermined problems, re-solves for the message), not a difference.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from _verdict_edges import EDGES

from fuzzypdc.synthesis import CERTIFIED, VERDICTS, SynthesisProblem, certify

N_PROBLEMS = 300
EDGE_RTOL = 1e-3  # relative bracket of the certified decay-rate edge
NEAR_EDGE = (0.002, 0.01)  # decay rates alpha_edge * (1 -/+ u), u in this range
ALPHA_MAX = 1e3  # [1/s] upper end of the edge search
CONDITIONS = ("tanaka-wang", "tuan", "all-pairs")


def random_problem(seed: int):
    """A random T-S model whose scale spans several decades, and its condition family."""
    rng = np.random.default_rng(seed)
    n, m, r = int(rng.integers(2, 5)), int(rng.integers(1, 3)), int(rng.integers(2, 9))
    A = rng.normal(size=(n, n)) + 0.6 * rng.normal(size=(r, n, n))
    B = rng.normal(size=(n, m)) + 0.3 * rng.normal(size=(r, n, m))
    T = 10.0 ** rng.uniform(-1.5, 1.5, n)  # states in other units
    S = 10.0 ** rng.uniform(-1.0, 1.0, m)  # inputs in other units
    model = SimpleNamespace(
        A=T[None, :, None] * A / T[None, None, :], B=T[None, :, None] * B * S[None, None, :]
    )
    return model, CONDITIONS[seed % 3], rng


def conic_problem(model, conditions: str) -> SynthesisProblem:
    """The conic `SynthesisProblem` of ``model``'s size and ``conditions`` (no fallback)."""
    r, n, m = model.B.shape
    return SynthesisProblem(
        r, n, m, conditions=conditions, backend="conic", fallback=None, diagnose=False
    )


def edge_bracket(model, conditions: str, known=None) -> tuple[float, float]:
    """The certified decay-rate edge: ``(lo, hi)``, certified at ``lo``, not at ``hi``.

    ``hi - lo <= EDGE_RTOL * hi``; ``(0, 0)`` when not certified at 0; ``hi = inf`` when the
    search reached ``ALPHA_MAX`` (then only ``lo`` was solved).  The search doubles from 1,
    then bisects.  ``known``: a bracket found before (`_verdict_edges.EDGES`), kept when its
    solves say the same (certified at ``lo`` and not at ``hi``), else the search runs.
    """
    problem = conic_problem(model, conditions)

    def ok(alpha: float) -> bool:
        return problem.solve(model.A, model.B, decay_rate=alpha).certified

    if known is not None:
        lo, hi = known
        if hi - lo <= EDGE_RTOL * hi and (lo == 0.0 or ok(lo)) and (hi == np.inf or not ok(hi)):
            return lo, hi
    if not ok(0.0):
        return 0.0, 0.0
    lo, hi = 0.0, 1.0
    while ok(hi):
        lo, hi = hi, 2 * hi
        if hi > ALPHA_MAX:
            return lo, np.inf
    while hi - lo > EDGE_RTOL * hi:
        mid = 0.5 * (lo + hi)
        if ok(mid):
            lo = mid
        else:
            hi = mid
    return lo, hi


@pytest.fixture(scope="module")
def cases():
    out = []
    for seed in range(N_PROBLEMS):
        model, conditions, rng = random_problem(seed)
        edge, _ = edge_bracket(model, conditions, known=EDGES[seed])
        u = rng.uniform(*NEAR_EDGE)
        rates = [edge * (1 - u), edge * (1 + u)] if edge > 0 else [0.0, u]
        out += [(seed, model, conditions, float(a)) for a in rates]
    return out


def _key(model, conditions):
    """Problems of one size and condition family share one `SynthesisProblem`."""
    return model.B.shape, conditions


def _solve_all(cases, backend: str, order):
    """Each case solved in ``order``; one `SynthesisProblem` per size and condition family.

    A problem object is reused for every model of its size (the vertex matrices are parameters
    of the cvxpy problem, compiled once), so each solve follows solves of other models on the
    same object as well as on others: a verdict that depended on that history would differ
    from the other back end's.
    """
    problems: dict = {}
    out = {}
    for k in order:
        seed, model, conditions, alpha = cases[k]
        key = _key(model, conditions)
        if key not in problems:
            r, n, m = model.B.shape
            problems[key] = SynthesisProblem(
                r, n, m, conditions=conditions, backend=backend, fallback=None, diagnose=False
            )
        out[k] = problems[key].solve(model.A, model.B, decay_rate=alpha)
    return out, problems


def test_both_back_ends_give_the_same_verdict_in_any_order(cases):
    rng = np.random.default_rng(2026)
    conic, conic_problems = _solve_all(cases, "conic", rng.permutation(len(cases)))
    cvx, _ = _solve_all(cases, "cvxpy", rng.permutation(len(cases)))
    verdicts = {v: 0 for v in VERDICTS}
    differ = []
    for k, (seed, model, conditions, alpha) in enumerate(cases):
        a, b = conic[k], cvx[k]
        verdicts[a.status] += 1
        if a.status != b.status:
            differ.append((seed, conditions, alpha, a.message, b.message))
        for d in (a, b):
            if d.status == CERTIFIED:
                cert = certify((d.F, d.P), model, conditions=conditions, decay_rate=alpha)
                assert cert.passed, (seed, d.solver, cert.message)
            else:
                assert d.F is None and d.P is None  # no gains without a certificate
    assert not differ, differ
    # the sample reaches both sides of the edge
    assert verdicts["certified"] > 50 and verdicts["infeasible"] > 50, verdicts
    # history: the same problem solved again, after all the others, gives the same numbers
    for k in rng.choice(len(cases), size=20, replace=False):
        seed, model, conditions, alpha = cases[k]
        again = conic_problems[_key(model, conditions)].solve(model.A, model.B, decay_rate=alpha)
        assert again.status == conic[k].status
        if again.certified:
            np.testing.assert_array_equal(again.F, conic[k].F)
            np.testing.assert_array_equal(again.P, conic[k].P)
