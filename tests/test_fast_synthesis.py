"""Tests of FastSynthesis: the conic problem assembled once and solved by Clarabel directly."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from test_synthesis import random_model, robot_model

from fuzzypdc.errors import InvalidInputError
from fuzzypdc.synthesis import FastSynthesis, SynthesisProblem, certify, synthesize

DECAY_TOL = 1e-3  # [1/s] bisection tolerance
VALUE_TOL = 1e-12  # the certificate stored in a design against one recomputed from its numbers


def robot_with_bounds(lo, hi) -> SimpleNamespace:
    """16-rule robot model (as in test_synthesis.robot_model) for other premise bounds."""
    A, B = [], []
    for i in range(16):
        bits = [(i >> (3 - k)) & 1 for k in range(4)]
        z1, z2, z3, z4 = np.where(bits, hi, lo)
        A.append([[0.0, z1, 0.0], [-z1, 0.0, z2], [0.0, 0.0, 0.0]])
        B.append([[-1.0, z3], [0.0, -z4], [0.0, -1.0]])
    return SimpleNamespace(A=np.array(A), B=np.array(B))


def unstabilisable(r: int = 2) -> SimpleNamespace:
    """An unstable mode that no input reaches: infeasible for every condition family."""
    A = np.array([[[1.0, 0.0], [0.0, -1.0]]] * r) + 0.01 * np.arange(r)[:, None, None]
    B = np.array([[[0.0], [1.0]]] * r)
    return SimpleNamespace(A=A, B=B)


MODELS = {
    "robot": (robot_model, {}),
    "robot-decay": (robot_model, {"decay_rate": 0.3}),
    "random-3": (lambda: random_model(r=3, n=3, m=1, seed=0), {}),
    "random-4-tuan": (lambda: random_model(r=4, n=3, m=2, seed=3), {"conditions": "tuan"}),
    "random-4-all-pairs": (
        lambda: random_model(r=4, n=2, m=1, seed=5),
        {"conditions": "all-pairs", "decay_rate": 0.1},
    ),
    "unstabilisable": (unstabilisable, {}),
    "unstabilisable-tuan": (lambda: unstabilisable(3), {"conditions": "tuan"}),
    "robot-too-fast": (robot_model, {"decay_rate": 1e3}),
}


@pytest.mark.parametrize("name", list(MODELS))
def test_same_verdict_as_synthesize(name):
    make, opts = MODELS[name]
    model = make()
    r, n, m = model.B.shape
    fast = FastSynthesis(r, n, m, **opts).solve(model.A, model.B)
    ref = synthesize(model, diagnose=False, **opts)
    assert fast.certified == ref.certified
    assert fast.success == fast.certified
    if ref.status == "infeasible":
        assert fast.status == "infeasible"
        assert fast.F is None
    if fast.certified:
        # the gains pass the public certificate, recomputed from F and P alone
        cert = certify((fast.F, fast.P), model, **opts)
        assert cert.passed
        assert fast.certificate.passed


def test_redesign_certifies_the_new_model_not_the_old():
    lo = np.array([-12.1, 0.66, -0.2, -0.2])
    hi = np.array([12.1, 3.0, 0.2, 0.2])
    old, new = robot_with_bounds(lo, hi), robot_with_bounds(1.5 * lo, 1.5 * hi)
    fast = FastSynthesis(16, 3, 2, decay_rate=0.5)
    d_old = fast.solve(old.A, old.B).require()
    d_new = fast.solve(new.A, new.B).require()
    assert not np.allclose(d_old.F, d_new.F)
    on_new = certify((d_new.F, d_new.P), new, decay_rate=0.5)
    assert on_new.passed
    # the stored certificate is the one of the new model
    assert d_new.certificate.worst_lambda_max == pytest.approx(
        on_new.worst_lambda_max, rel=VALUE_TOL, abs=VALUE_TOL
    )
    # and the old gains are not a certificate for the new model
    assert not certify((d_old.F, d_old.P), new, decay_rate=0.5).passed


def test_redesign_with_changed_decay_rate():
    model = robot_model()
    fast = FastSynthesis(16, 3, 2)
    d0 = fast.solve(model.A, model.B).require()
    d1 = fast.solve(model.A, model.B, decay_rate=1.0).require()
    assert d0.decay_rate == 0.0 and d1.decay_rate == 1.0
    assert certify((d1.F, d1.P), model, decay_rate=1.0).passed


def test_max_decay_matches_parameterised_problem():
    model = random_model(r=3, n=3, m=1, seed=0)
    fast = FastSynthesis(3, 3, 1, objective="max-decay").solve(model.A, model.B)
    ref = SynthesisProblem(3, 3, 1, objective="max-decay").max_decay(model.A, model.B)
    assert fast.certified and ref.certified
    assert abs(fast.decay_rate - ref.decay_rate) <= 2 * DECAY_TOL
    assert certify((fast.F, fast.P), model, decay_rate=fast.decay_rate).passed


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"input_bound": 1.0, "e0": [0.1, 0.1, 0.1]}, "input_bound"),
        ({"pole_region": None, "region_box": [1.0, 1.0, 1.0]}, "region_box"),
        ({"objective": "guaranteed-cost"}, "guaranteed-cost"),
        ({"colour": "red"}, "colour"),
    ],
)
def test_unsupported_options_refused(kwargs, match):
    with pytest.raises(InvalidInputError, match=match):
        FastSynthesis(16, 3, 2, **kwargs)


def test_wrong_shapes_refused():
    model = robot_model()
    with pytest.raises(InvalidInputError, match="B: expected shape"):
        FastSynthesis(16, 3, 2).solve(model.A, model.B[:, :, :1])


def _unsvec(v: np.ndarray, n: int) -> np.ndarray:
    """Inverse of Clarabel's svec (upper triangle by columns, off-diagonals times sqrt 2)."""
    S = np.zeros((n, n))
    k = 0
    for q in range(n):
        for p in range(q + 1):
            S[p, q] = S[q, p] = v[k] / (1.0 if p == q else np.sqrt(2.0))
            k += 1
    return S


@pytest.mark.parametrize("conditions", ["tanaka-wang", "tuan", "all-pairs"])
def test_conic_matrix_is_the_lmis(conditions):
    """``b - A x`` unpacks, block by block, to the LMIs written out directly in numpy."""
    model = random_model(r=3, n=3, m=2, seed=11)
    r, n, m = model.B.shape
    fast = FastSynthesis(r, n, m, conditions=conditions)
    alpha = 0.37
    Acon = fast._matrix(model.A, model.B, alpha).toarray()
    rng = np.random.default_rng(0)
    X = rng.normal(size=(n, n))
    X = X + X.T
    M = rng.normal(size=(r, m, n))
    # the variable order of FastSynthesis: X's upper triangle by columns, then M row-major
    x = np.concatenate([[X[p, q] for q in range(n) for p in range(q + 1)], M.ravel()])
    s = -(Acon @ x)  # the cone slack of A x + s = b, without b
    nt = n * (n + 1) // 2
    blocks = [_unsvec(s[k * nt : (k + 1) * nt], n) for k in range(len(s) // nt)]

    def He(i, j):
        G = model.A[i] @ X - model.B[i] @ M[j]
        return G + G.T

    want = [X]
    want += [He(i, i) + 2 * alpha * X for i in range(r)]
    if conditions == "tanaka-wang":
        want += [He(i, j) + He(j, i) + 4 * alpha * X for i in range(r) for j in range(i + 1, r)]
    elif conditions == "tuan":
        t = 2.0 / (r - 1)
        want += [
            t * He(i, i) + He(i, j) + He(j, i) + 2 * alpha * (t + 2) * X
            for i in range(r)
            for j in range(r)
            if i != j
        ]
    else:
        want += [He(i, j) + 2 * alpha * X for i in range(r) for j in range(r) if i != j]
    assert len(blocks) == len(want)
    for got, exp in zip(blocks, want):
        np.testing.assert_allclose(-got if exp is not X else got, exp, atol=1e-12)


def test_redesign_is_independent_of_what_was_solved_before():
    """The solver is updated in place; its answer equals a new solver's, bit for bit."""
    lo = np.array([-12.1, 0.66, -0.2, -0.2])
    hi = np.array([12.1, 3.0, 0.2, 0.2])
    a, b = robot_with_bounds(lo, hi), robot_with_bounds(1.3 * lo, 1.3 * hi)
    used = FastSynthesis(16, 3, 2)
    used.solve(a.A, a.B)
    used.solve(a.A, a.B, decay_rate=0.8)
    again = used.solve(b.A, b.B)
    fresh = FastSynthesis(16, 3, 2).solve(b.A, b.B)
    assert again.certified and fresh.certified
    np.testing.assert_array_equal(again.F, fresh.F)
    np.testing.assert_array_equal(again.P, fresh.P)


def test_new_nonzero_entries_get_a_new_pattern():
    """A model with nonzeros where the first had structural zeros is still solved exactly."""
    sparse = robot_model()
    dense = random_model(r=16, n=3, m=2, seed=2)
    fast = FastSynthesis(16, 3, 2)
    first = fast.solve(sparse.A, sparse.B)
    second = fast.solve(dense.A, dense.B)
    assert first.certified
    ref = synthesize(dense, diagnose=False)
    assert second.certified == ref.certified
    if second.certified:
        assert certify((second.F, second.P), dense).passed


def test_early_stop_keeps_verdicts_and_margins():
    """Stopping once primal feasible: same verdicts, certified margins as large."""
    for make, opts in MODELS.values():
        model = make()
        r, n, m = model.B.shape
        early = FastSynthesis(r, n, m, **opts).solve(model.A, model.B)
        full = FastSynthesis(r, n, m, stop_when_feasible=False, **opts).solve(model.A, model.B)
        assert early.certified == full.certified
        assert early.status == full.status
        if full.certified:
            assert early.certificate.margin >= 0.5 * full.certificate.margin
            assert certify((early.F, early.P), model, **opts).passed


def test_pickled_problem_solves_the_same():
    import pickle

    model = robot_model()
    fast = FastSynthesis(16, 3, 2, decay_rate=0.3)
    d0 = fast.solve(model.A, model.B)
    copy = pickle.loads(pickle.dumps(fast))
    np.testing.assert_array_equal(copy.solve(model.A, model.B).F, d0.F)


def test_an_early_answer_that_fails_the_certificate_is_solved_to_the_end(monkeypatch):
    """With the early stop made absurdly loose Clarabel stops at once; the certificate refuses
    that iterate and the problem is solved again to Clarabel's tolerances."""
    import fuzzypdc.synthesis as synthesis

    monkeypatch.setattr(synthesis, "_EARLY_RES_PRIMAL", 1e3)
    monkeypatch.setattr(synthesis, "_EARLY_KTRATIO", 1e12)
    model = robot_model()
    design = FastSynthesis(16, 3, 2, decay_rate=0.3).solve(model.A, model.B)
    assert design.certified
    assert [a[1] for a in design.attempts] == ["PrimalFeasible (stopped early)", "Solved"]
    assert certify((design.F, design.P), model, decay_rate=0.3).passed
