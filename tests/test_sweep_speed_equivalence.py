"""What makes the design sweep fast changes no number: `FastSynthesis` (the conic data refilled,
one solve per problem within a diagnosis) gives bit for bit the data, designs and records of the
plain conic `SynthesisProblem`, and the curve evaluation of `fuzzypdc.robot.paths` keeps its
floats."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzypdc.robot import paths
from fuzzypdc.robot.paths import CurveBatch
from fuzzypdc.robot.tracking import premises_from_ranges, robot_ts_model_from_premises
from fuzzypdc.study import points as sweep_points
from fuzzypdc.synthesis import FastSynthesis, SynthesisProblem
from fuzzypdc.synthesis._backends import ConicBackend
from fuzzypdc.synthesis._refill import RefilledConic, refillable, same_data
from fuzzypdc.synthesis.certificate import at_decay_rate

#: Keys of a design record that depend on timing or on what the process solved before.
VOLATILE = {"solve_time", "built_problem"}

#: Boxes (x_half, y_half) [m] of the example grid: certified, undetermined (176 of the grid) and
#: infeasible at decay rate 0.5 (the diagnosis then solves without the decay rate).
BOXES = [(0.0, 0.0), (0.05, 0.1), (0.2, 0.32), (0.25, 0.2), (0.475, 0.38)]


def _robot_model(x_half: float, y_half: float):
    x_range, y_range = sweep_points.start_box(x_half=x_half, y_half=y_half)
    ranges = sweep_points.family_ranges(x_range, y_range)
    box = np.array([0.2, 0.2, np.pi / 2])
    return robot_ts_model_from_premises(
        premises_from_ranges(v_R=ranges.v_R, omega_R=ranges.omega_R, box=box)
    )


def _plain(**kwargs) -> SynthesisProblem:
    return SynthesisProblem(16, 3, 2, backend="conic", fallback=None, **kwargs)


@pytest.fixture
def own_caches():
    """Leave the point caches as found: other tests count the problems built in the process."""
    yield
    sweep_points.clear_caches()


# -- the conic data ----------------------------------------------------------------------------


def test_refilled_data_equal_the_statement_assembly_bit_for_bit():
    statement = at_decay_rate(FastSynthesis(16, 3, 2, fallback=None)._solver.conditions, 0.5)
    refilled, plain = RefilledConic(statement), ConicBackend(statement)
    assert refilled.refill
    rng = np.random.default_rng(7)
    for _ in range(30):
        A = rng.standard_normal((16, 3, 3)) * 10.0 ** rng.integers(-3, 4)
        B = rng.standard_normal((16, 3, 2))
        A[:, rng.integers(3), rng.integers(3)] = 0.0  # structural zeros change the pattern
        B[rng.integers(16)] = 0.0
        alpha = float(rng.choice([0.0, rng.uniform(0.0, 5.0)]))
        margin = float(rng.choice([1e-6, 1e-4]))
        assert same_data(refilled.data(A, B, alpha, margin), plain.data(A, B, alpha, margin))
    model = _robot_model(0.2, 0.1)
    assert same_data(
        refilled.data(model.A, model.B, 0.5, 1e-6), plain.data(model.A, model.B, 0.5, 1e-6)
    )
    # the first model was assembled both ways, every further one refilled only
    assert refilled.verified and refilled.assembled == 1 and refilled.refilled == 31


def test_a_refill_that_disagrees_turns_itself_off():
    statement = FastSynthesis(16, 3, 2, fallback=None)._solver.conditions
    backend = RefilledConic(statement)
    src = backend._plan[0][7][0][2]  # the X slot of the Gamma_ii blocks
    pos, rules = src["x1"]
    src["x1"] = (pos, rules[::-1])  # every block given another rule's coefficient
    model = _robot_model(0.1, 0.1)
    got = backend.data(model.A, model.B, 0.5, 1e-6)
    assert not backend.refill
    assert same_data(got, ConicBackend(statement).data(model.A, model.B, 0.5, 1e-6))


@pytest.mark.parametrize(
    "options",
    [
        {"conditions": "tuan"},
        {"conditions": "all-pairs"},
        {"input_bound": 5.0, "e0": [0.1, 0.1, 0.1]},
        {"objective": "guaranteed-cost", "e0": [0.1, 0.1, 0.1]},
    ],
)
def test_other_statements_keep_the_statement_assembly(options):
    statement = FastSynthesis(16, 3, 2, fallback=None, **options)._solver.conditions
    assert not refillable(statement)
    backend = RefilledConic(statement)
    model = _robot_model(0.1, 0.1)
    got = backend.data(model.A, model.B, 0.3, 1e-6)
    assert same_data(got, ConicBackend(statement).data(model.A, model.B, 0.3, 1e-6))
    assert backend.refilled == 0 and backend.assembled == 1


# -- designs and records -----------------------------------------------------------------------


def _same_design(a, b) -> None:
    assert a.status == b.status and a.message == b.message
    assert a.binding == b.binding and a.decay_rate == b.decay_rate
    assert a.attempts == b.attempts
    for name in ("F", "P", "X"):
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None and y is None) or np.array_equal(x, y)
    if a.certificate is None:
        assert b.certificate is None
    else:
        assert a.certificate.margin == b.certificate.margin
        assert a.certificate.message == b.certificate.message


def test_fast_synthesis_designs_equal_the_plain_problem():
    fast, plain = FastSynthesis(16, 3, 2, fallback=None), _plain()
    statuses = set()
    for x_half, y_half in BOXES:
        model = _robot_model(x_half, y_half)
        a = fast.solve(model.A, model.B, decay_rate=0.5)
        b = plain.solve(model.A, model.B, decay_rate=0.5)
        _same_design(a, b)
        statuses.add(a.status)
        if a.certified:  # the numpy certificate passes on what was returned
            assert a.certificate.passed
    assert statuses == {"certified", "infeasible", "undetermined"}


def test_a_diagnosis_solves_each_problem_once():
    fast, plain = FastSynthesis(16, 3, 2, fallback=None), _plain()
    model = _robot_model(0.475, 0.38)
    a = fast.solve(model.A, model.B, decay_rate=0.5)
    b = plain.solve(model.A, model.B, decay_rate=0.5)
    _same_design(a, b)
    assert a.status == "infeasible" and a.binding == ("decay_rate",)
    (backend,) = fast._solver._backends.values()
    (plain_backend,) = plain._solver._backends.values()
    # the verdict at 0.5, then once without the decay rate (the plain protocol: twice); the
    # first model is also assembled by the statement, to check the refill
    assert backend.refilled == 2 and backend.assembled == 1

    calls = []
    original = plain_backend.solve

    def counted(*args, **kwargs):
        calls.append(args[2])
        return original(*args, **kwargs)

    plain_backend.solve = counted
    plain.solve(model.A, model.B, decay_rate=0.5)
    assert calls == [0.5, 0.0, 0.0]


def test_fast_max_decay_equals_the_plain_problem():
    fast, plain = FastSynthesis(16, 3, 2, fallback=None), _plain()
    model = _robot_model(0.1, 0.1)
    for _ in range(2):  # the second call reuses the kept solver of these bounds
        a = fast.max_decay(model.A, model.B, bounds=(0.0, 2.0), tol=0.05)
        b = plain.max_decay(model.A, model.B, bounds=(0.0, 2.0), tol=0.05)
        _same_design(a, b)
        assert a.details["bracket"] == b.details["bracket"]
    assert len(fast._decay_solvers) == 1


def test_design_records_equal_those_of_the_plain_problem(monkeypatch, own_caches):
    def records():
        out = []
        for x_half, y_half in BOXES:
            rec = sweep_points.design_point(
                x_half=x_half, y_half=y_half, decay_rate=0.5, backend="fast"
            )
            out.append({k: v for k, v in rec.items() if k not in VOLATILE})
        return out

    new = records()
    plain = _plain(margin=1e-6)
    monkeypatch.setattr(sweep_points, "_fast_problem", lambda **kwargs: plain)
    old = records()
    assert new == old
    assert {r["status"] for r in new} == {"certified", "infeasible", "undetermined"}


# -- the curve evaluation ----------------------------------------------------------------------


def _bits(a) -> bytes:
    return np.ascontiguousarray(np.asarray(a, dtype=float)).tobytes()


@pytest.mark.parametrize("k", [1, 2, 3, 4, 6])
def test_bernstein_factors_are_the_bernstein_terms_bit_for_bit(k):
    s = np.concatenate([[0.0, 1.0, 0.5], np.random.default_rng(k).uniform(0.0, 1.0, 997)])
    for got, want in zip(paths._bernstein_factors(k, s), paths._bernstein_terms(k, s)):
        assert _bits(got) == _bits(want)
    assert sum(1 for _ in paths._bernstein_factors(k, s)) == k + 1


def test_rates_from_coordinates_are_the_rates_bit_for_bit():
    rng = np.random.default_rng(11)
    d1, d2 = rng.standard_normal((2, 500, 7, 2))
    d1[0] = 0.0  # a cusp: 0 / 0
    s_dot = rng.uniform(0.5, 2.0, 7)
    with np.errstate(invalid="ignore"):
        want = paths._rates(d1, d2, s_dot)
        got = paths._rates_xy(d1[..., 0], d1[..., 1], d2[..., 0], d2[..., 1], s_dot)
    for g, w in zip(got, want):
        assert _bits(g) == _bits(w)


def test_one_s_per_row_gives_the_rates_of_the_broadcast_grid():
    batch = sweep_points.family_curves([(0.8, 0.6), (1.1, 0.8), (0.95, 0.7), (1.2, 0.55)])
    s = np.linspace(0.0, 1.0, 2001)
    durations = np.array([1.0, 1.0, 2.0, 0.5])
    shared = batch.rates(s[:, None], durations)
    full = batch.rates(np.broadcast_to(s[:, None], (s.size, 4)).copy(), durations)
    for g, w in zip(shared, full):
        assert g.shape == (2001, 4) and _bits(g) == _bits(w)


def test_derivatives_are_the_bernstein_sums_bit_for_bit():
    rng = np.random.default_rng(5)
    for degree in (1, 2, 3, 5):
        control = rng.standard_normal((4, degree + 1, 2))
        s = rng.uniform(0.0, 1.0, (300, 4))
        s[0], s[1] = 0.0, 1.0
        batch = CurveBatch(control)
        for order in (0, 1, 2):
            P = (batch.control_points, *batch._hodographs)[order]
            k = P.shape[1] - 1
            if k < 0:
                continue
            want = np.zeros(s.shape + (2,))
            for c in range(2):
                acc = np.zeros(s.shape)
                for i, b in enumerate(paths._bernstein_terms(k, s)):
                    acc += b * P[:, i, c]
                want[..., c] = acc
            assert _bits(batch.derivative(s, order)) == _bits(want), (degree, order)
