"""Rigorous premise bounds: interval arithmetic (soundness, outward rounding) and the branch and
bound (its bounds contain a dense sampling's extremes and are within 1e-6 of them)."""

from __future__ import annotations

import doctest
import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize

import fuzzypdc
import fuzzypdc.ts.bounds as bounds_module
from fuzzypdc.errors import InvalidInputError
from fuzzypdc.ts.bounds import Interval, bound_function, premise_bounds, sinc

#: The acceptance tolerance of issue 13: bounds within this of the true extremes.
ACCEPT_TOL = 1e-6
#: Grid points per side of the dense sampling (boundaries included).
GRID_1D = 200_001
GRID_2D = 1201

# Tanaka and Wang's inverted pendulum on a cart (Fuzzy Control Systems Design and Analysis,
# Wiley 2001, ch. 2): m = 2 kg pendulum, M = 8 kg cart, 2l = 1 m, a = 1/(m + M).
G_ACC, M_PEND, M_CART, L_HALF = 9.8, 2.0, 8.0, 0.5
A_TW = 1.0 / (M_PEND + M_CART)


def _tw_premises(x):
    x1, x2 = x[..., 0], x[..., 1]
    den = 4 * L_HALF / 3 - A_TW * M_PEND * L_HALF * np.cos(x1) ** 2
    return np.stack(
        [(G_ACC - A_TW * M_PEND * L_HALF * x2**2 * np.cos(x1)) * sinc(x1) / den, np.cos(x1) / den],
        axis=-1,
    )


def _bumps(x):
    return np.sin(3 * x[..., 0]) * np.cos(x[..., 1]) + x[..., 0] * x[..., 1]


def _gauss_tanh(x):
    return np.exp(-(x[..., 0] ** 2)) * np.tanh(x[..., 1])


def _with_parameter(x, p):
    m = p[..., 0]
    return (m * np.cos(x[..., 0]) / (1 + m * np.sin(x[..., 0]) ** 2))[..., None]


DEG60 = np.pi / 3
CASES = {
    "sinc": (lambda x: sinc(x[..., 0]), [(-DEG60, DEG60)]),
    "tanaka-wang pendulum": (_tw_premises, [(-DEG60, DEG60), (-4.0, 4.0)]),
    "sin(3x)cos(y)+xy": (_bumps, [(-2.0, 2.0), (-1.5, 2.5)]),
    "exp(-x^2)tanh(y)": (_gauss_tanh, [(-1.5, 2.0), (-1.0, 3.0)]),
    "parameter m": (
        lambda y: _with_parameter(y[..., :1], y[..., 1:]),
        [(-1.0, 1.3), (0.5, 2.0)],
    ),
}


def _dense_extremes(fun, box):
    """Extremes of a boundary-including grid, polished by a bounded local search."""
    box = np.asarray(box, dtype=float)
    axes = [np.linspace(a, b, GRID_1D if len(box) == 1 else GRID_2D) for a, b in box]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(box))
    y = np.asarray(fun(pts), dtype=float).reshape(len(pts), -1)
    lo, hi = y.min(0), y.max(0)
    for j in range(y.shape[1]):
        for sign, arg in ((1.0, np.argmin(y[:, j])), (-1.0, np.argmax(y[:, j]))):

            def objective(t, sign=sign, j=j):
                return sign * float(np.asarray(fun(t[None, :])).reshape(-1)[j])

            res = minimize(
                objective,
                pts[arg],
                bounds=box,
                method="L-BFGS-B",
                options={"ftol": 1e-15, "gtol": 1e-12},
            )
            if sign > 0:
                lo[j] = min(lo[j], res.fun)
            else:
                hi[j] = max(hi[j], -res.fun)
    return lo, hi


@pytest.mark.parametrize("name", list(CASES))
def test_bounds_contain_dense_sampling_and_are_within_1e6(name):
    fun, box = CASES[name]
    res = bound_function(fun, box, tol=ACCEPT_TOL)
    lo, hi = _dense_extremes(fun, box)
    assert res.converged, res.method
    assert res.gap <= ACCEPT_TOL
    assert np.all(res.low <= lo) and np.all(res.high >= hi), (res.low, lo, res.high, hi)
    assert np.all(lo - res.low <= ACCEPT_TOL) and np.all(res.high - hi <= ACCEPT_TOL)
    # the inner bounds are attained values: inside the true range
    assert np.all(res.inner_low >= lo - 1e-12) and np.all(res.inner_high <= hi + 1e-12)
    assert "branch and bound" in res.method and "1e-06" in res.method


def test_sinc_bounds_are_the_closed_form():
    res = premise_bounds(lambda x: sinc(x), [(-DEG60, DEG60)])
    assert res.low[0] <= 3 * np.sqrt(3) / (2 * np.pi) <= res.low[0] + 1e-12
    assert res.high[0] == 1.0


def test_pendulum_premise_extremes_are_the_textbook_corners():
    res = premise_bounds(_tw_premises, CASES["tanaka-wang pendulum"][1], names=["f1", "f2"])
    den0 = 4 * L_HALF / 3 - A_TW * M_PEND * L_HALF
    # largest f1 and f2 at x1 = 0, x2 = 0 (f1 = g / den0, f2 = 1 / den0)
    assert res.high[0] == pytest.approx(G_ACC / den0, abs=ACCEPT_TOL)
    assert res.high[1] == pytest.approx(1 / den0, abs=ACCEPT_TOL)
    assert res.names == ("f1", "f2")
    pv = res.premises()
    assert [p.name for p in pv] == ["f1", "f2"] and pv[0].low == res.low[0]


def test_a_narrow_spike_missed_by_a_grid_is_found():
    def spike(x):
        return np.exp(-(((x[..., 0] - 0.123456) / 1e-4) ** 2))

    grid = np.linspace(-1, 1, 1001)[:, None]
    assert spike(grid).max() < 0.5  # a plain sampling misses it
    res = bound_function(spike, [(-1.0, 1.0)])
    assert res.converged and res.high[0] >= 1.0 and res.inner_high[0] >= 1.0 - ACCEPT_TOL


def test_parameter_box_premises():
    res = premise_bounds(_with_parameter, [(-1.0, 1.3)], param_box=[(0.5, 2.0)])
    lo, hi = _dense_extremes(*CASES["parameter m"])
    assert res.low[0] <= lo[0] <= res.low[0] + ACCEPT_TOL
    assert res.high[0] - ACCEPT_TOL <= hi[0] <= res.high[0]
    assert res.param_box.shape == (1, 2)


def test_budget_exhausted_says_so_and_stays_rigorous():
    res = bound_function(_bumps, CASES["sin(3x)cos(y)+xy"][1], max_boxes=4)
    assert not res.converged and "NOT converged" in res.method and "max_boxes" in res.method
    lo, hi = _dense_extremes(_bumps, CASES["sin(3x)cos(y)+xy"][1])
    assert res.low[0] <= lo[0] and res.high[0] >= hi[0] and res.gap > ACCEPT_TOL


def test_summary_states_the_method():
    res = premise_bounds(_tw_premises, CASES["tanaka-wang pendulum"][1])
    text = res.summary()
    assert "z1" in text and "z2" in text and "interval branch and bound" in text


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("box", "match"),
    [
        ([(0.0, float("nan"))], "finite"),
        ([(1.0, 1.0)], "low < high"),
        ([(2.0, 1.0)], "low < high"),
        (np.zeros((2, 3)), r"\(n, 2\)"),
        ("abc", "pairs"),
    ],
)
def test_bad_state_box_is_named(box, match):
    with pytest.raises(InvalidInputError, match=f"state_box.*{match}"):
        premise_bounds(lambda x: x, box)


def test_bad_param_box_is_named():
    with pytest.raises(InvalidInputError, match="param_box"):
        premise_bounds(lambda x, p: x + p, [(0.0, 1.0)], param_box=[(1.0, 0.0)])


def test_z_returning_a_1d_array_is_refused():
    with pytest.raises(InvalidInputError, match=r"z: expected z\(x\) to return shape \(N, q\)"):
        premise_bounds(lambda x: np.cos(x[..., 0]), [(0.0, 1.0)])


def test_unsupported_numpy_function_is_named():
    with pytest.raises(InvalidInputError, match=r"numpy\.floor.*fuzzypdc\.ts\.bounds\.sinc"):
        premise_bounds(lambda x: np.floor(x), [(0.0, 1.0)])
    with pytest.raises(InvalidInputError, match="could not be evaluated on an Interval"):
        premise_bounds(lambda x: np.where(x > 0, x, -x), [(-1.0, 1.0)])


def test_wrong_names_and_tolerance():
    with pytest.raises(InvalidInputError, match="names: expected 2"):
        premise_bounds(_tw_premises, [(-1.0, 1.0), (-1.0, 1.0)], names=["a"])
    with pytest.raises(InvalidInputError, match="tol"):
        premise_bounds(_tw_premises, [(-1.0, 1.0), (-1.0, 1.0)], tol=0.0)


def test_constant_premise_is_said_to_be_constant():
    res = premise_bounds(lambda x: np.stack([x[..., 0], 0 * x[..., 0] + 2.0], -1), [(0.0, 1.0)])
    assert res.constant.tolist() == [False, True]
    assert "constant" in res.summary()
    with pytest.raises(InvalidInputError, match="premise 'z2': it is constant over the box"):
        res.premises()


def test_unbounded_premise_is_refused():
    with pytest.raises(InvalidInputError, match="unbounded over the box"):
        premise_bounds(lambda x: 1.0 / x, [(-1.0, 1.1)], max_boxes=200)


def test_undefined_values_in_the_box_are_refused():
    with np.errstate(all="ignore"), pytest.raises(InvalidInputError, match="nan at x="):
        premise_bounds(lambda x: np.sqrt(x), [(-1.0, 1.0)])
    with np.errstate(all="ignore"), pytest.raises(InvalidInputError, match="inf at x="):
        premise_bounds(lambda x: 1.0 / x, [(-1.0, 1.0)])


# --------------------------------------------------------------------------- interval arithmetic

finite = st.floats(-20.0, 20.0, allow_nan=False)
fraction = st.floats(0.0, 1.0)


@st.composite
def interval_and_point(draw, low=-20.0, high=20.0):
    a = draw(st.floats(low, high))
    b = draw(st.floats(low, high))
    a, b = min(a, b), max(a, b)
    t = draw(fraction)
    x = min(max(a + t * (b - a), a), b)
    return a, b, x


UNARY = {
    "sin": np.sin,
    "cos": np.cos,
    "tan": np.tan,
    "exp": np.exp,
    "tanh": np.tanh,
    "abs": np.abs,
    "square": np.square,
    "cube": lambda v: v**3,
    "pow4": lambda v: v**4,
    "inv_sq": lambda v: 1.0 / (1.0 + v**2),
    "arctan": np.arctan,
    "sinh": np.sinh,
    "cosh": np.cosh,
    "sinc": sinc,
    "np.sinc": np.sinc,
    "negative": np.negative,
    "clip": lambda v: np.clip(v, -0.5, 0.7),
}


@settings(max_examples=150, deadline=None)
@given(case=interval_and_point(), name=st.sampled_from(sorted(UNARY)))
def test_unary_functions_enclose_their_values(case, name):
    a, b, x = case
    fun = UNARY[name]
    with np.errstate(all="ignore"):
        F = fun(Interval([a], [b]))
        y = float(np.asarray(fun(np.array([x])))[0])
    assert F.lo[0] <= y <= F.hi[0], (name, a, b, x, y, F)


@settings(max_examples=100, deadline=None)
@given(case=interval_and_point(0.0, 50.0), name=st.sampled_from(["sqrt", "log1p", "pow1.5"]))
def test_domain_functions_enclose_their_values(case, name):
    a, b, x = case
    fun = {"sqrt": np.sqrt, "log1p": np.log1p, "pow1.5": lambda v: v**1.5}[name]
    F = fun(Interval([a], [b]))
    assert F.lo[0] <= float(fun(np.array([x]))[0]) <= F.hi[0]


OPS = {
    "+": lambda u, v: u + v,
    "-": lambda u, v: u - v,
    "*": lambda u, v: u * v,
    "/": lambda u, v: u / v,
    "min": np.minimum,
    "max": np.maximum,
}


@settings(max_examples=200, deadline=None)
@given(c1=interval_and_point(), c2=interval_and_point(), op=st.sampled_from(sorted(OPS)))
def test_binary_operations_enclose_the_exact_result(c1, c2, op):
    (a, b, x), (c, d, y) = c1, c2
    F = OPS[op](Interval([a], [b]), Interval([c], [d]))
    if op == "/" and y == 0:
        return
    exact = {
        "+": Fraction(x) + Fraction(y),
        "-": Fraction(x) - Fraction(y),
        "*": Fraction(x) * Fraction(y),
        "/": Fraction(x) / Fraction(y) if y != 0 else None,
        "min": Fraction(min(x, y)),
        "max": Fraction(max(x, y)),
    }[op]
    lo, hi = F.lo[0], F.hi[0]
    assert (lo == -np.inf or Fraction(lo) <= exact) and (hi == np.inf or exact <= Fraction(hi))


@settings(max_examples=100, deadline=None)
@given(c1=interval_and_point(-3, 3), c2=interval_and_point(-3, 3))
def test_composite_expression_and_its_gradient_enclose(c1, c2):
    (a, b, x), (c, d, y) = c1, c2

    def fun(v):
        return np.sin(v[..., 0]) * np.exp(v[..., 1]) - v[..., 0] / (2.0 + np.cos(v[..., 1]) ** 2)

    def grad(v0, v1):
        w = 2.0 + np.cos(v1) ** 2
        return (
            np.cos(v0) * np.exp(v1) - 1.0 / w,
            np.sin(v0) * np.exp(v1) - v0 * 2 * np.cos(v1) * np.sin(v1) / w**2,
        )

    box = Interval._seeded(np.array([[a, c]]), np.array([[b, d]]))
    F = fun(box)
    val = fun(np.array([[x, y]]))[0]
    assert F.lo[0] <= val <= F.hi[0]
    g = grad(x, y)
    for k in range(2):
        assert F.d.lo[0, k] - 1e-12 <= g[k] <= F.d.hi[0, k] + 1e-12


def _sinc_prime(t):
    if abs(t) < 1.0:  # the series sum_k (-1)^k 2k t^(2k-1) / (2k+1)! (the closed form cancels)
        return sum(
            (-1) ** k * 2 * k * t ** (2 * k - 1) / math.factorial(2 * k + 1) for k in range(1, 12)
        )
    return (t * np.cos(t) - np.sin(t)) / t**2


@settings(max_examples=150, deadline=None)
@given(case=interval_and_point(-8.0, 8.0))
def test_sinc_derivative_enclosure(case):
    a, b, x = case
    F = sinc(Interval._seeded(np.array([[a]]), np.array([[b]])))
    assert F.lo[0, 0] <= float(sinc(x)) <= F.hi[0, 0]
    assert F.d.lo[0, 0, 0] - 1e-15 <= _sinc_prime(x) <= F.d.hi[0, 0, 0] + 1e-15


def test_outward_rounding_of_point_one_plus_point_two():
    s = Interval(0.1) + Interval(0.2)
    exact = Fraction(0.1) + Fraction(0.2)  # the real sum of the two doubles
    assert Fraction(s.lo.item()) < exact < Fraction(s.hi.item())
    assert 0.1 + 0.2 != exact  # plain floating point rounds it
    # enclosures of the reals 1/10 and 2/10 give an enclosure of the real 3/10
    tenth = Interval(np.nextafter(0.1, 0), np.nextafter(0.1, 1))
    fifth = Interval(np.nextafter(0.2, 0), np.nextafter(0.2, 1))
    total = tenth + fifth
    assert Fraction(total.lo.item()) < Fraction(3, 10) < Fraction(total.hi.item())
    assert Fraction(tenth.lo.item()) < Fraction(1, 10) < Fraction(tenth.hi.item())


def test_division_by_an_interval_containing_zero_is_unbounded():
    q = Interval([1.0], [2.0]) / Interval([-1.0], [1.0])
    assert q.lo[0] == -np.inf and q.hi[0] == np.inf
    q = Interval([1.0], [2.0]) / Interval([0.5], [4.0])
    assert q.lo[0] <= 0.25 and q.hi[0] >= 4.0


def test_domain_errors_and_refused_comparisons():
    with pytest.raises(InvalidInputError, match="sqrt.*outside its domain"):
        np.sqrt(Interval([-2.0], [-1.0]))
    assert np.sqrt(Interval([-1.0], [4.0])).lo[0] == 0.0  # the defined part
    with pytest.raises(TypeError, match="numpy.greater"):
        _ = Interval([0.0], [1.0]) > 0.5
    with pytest.raises(TypeError, match="cannot be converted"):
        np.asarray(Interval([0.0], [1.0]), dtype=float)
    with pytest.raises(InvalidInputError, match="lo <= hi"):
        Interval([1.0], [0.0])


def test_indexing_stack_concatenate_sum_keep_bounds_and_gradients():
    box = Interval._seeded(np.array([[0.0, 1.0, -1.0]]), np.array([[1.0, 2.0, 0.0]]))
    z = np.stack([box[..., 0] * box[..., 1], np.sum(box, axis=-1)], axis=-1)
    assert z.shape == (1, 2) and z.d.lo.shape == (1, 2, 3)
    assert z.lo[0, 0] <= 0.0 and z.hi[0, 0] >= 2.0
    assert -1e-15 <= z.lo[0, 1] <= 0.0 and z.hi[0, 1] >= 3.0
    assert np.all(z.d.lo[0, 1] <= 1.0) and np.all(z.d.hi[0, 1] >= 1.0)
    assert np.all(z.d.hi[0, 1] - z.d.lo[0, 1] < 1e-14)
    c = np.concatenate([box[:, :1], 2.0 * box[:, 2:]], axis=-1)
    assert c.shape == (1, 2) and c.hi[0, 1] >= 0.0 and c.lo[0, 1] <= -2.0
    assert np.all(c.d.lo[0, 1] <= [0.0, 0.0, 2.0]) and np.all(c.d.hi[0, 1] >= [0.0, 0.0, 2.0])
    assert np.all(c.d.hi[0, 1] - c.d.lo[0, 1] < 1e-14)
    assert box.T.shape == (3, 1)


def test_exports_and_doctests():
    assert fuzzypdc.premise_bounds is premise_bounds
    assert fuzzypdc.ts.Interval is Interval
    failures, _ = doctest.testmod(bounds_module)
    assert failures == 0


def test_reshape_keeps_the_gradient_so_a_later_join_is_still_an_enclosure():
    """Premises written as columns, ``np.concatenate([..., (x1 x2).reshape(-1, 1)], 1)``: the
    reshaped column's gradient must follow it, or the mean-value form of the join reads it as
    a constant's (zero) and the bounds collapse to the centre value."""

    def z(x):
        return np.concatenate([np.cos(x[:, :1]), (x[:, 0] * x[:, 1]).reshape(-1, 1)], axis=1)

    b = premise_bounds(z, [(-1.0, 1.0), (-2.0, 2.0)])
    assert b.low[1] <= -2.0 and b.high[1] >= 2.0
    assert b.high[1] - 2.0 <= 1e-6 and -2.0 - b.low[1] <= 1e-6


def test_an_unsound_rule_is_caught_not_reported_as_rigorous(monkeypatch):
    """The branch and bound refuses to return outer bounds that an attained value violates."""
    from fuzzypdc.errors import FuzzyPDCError
    from fuzzypdc.ts import bounds as mod

    def reshape_dropping_the_gradient(self, *shape):  # the bug this guard was added for
        return mod.Interval._make(self.lo.reshape(*shape), self.hi.reshape(*shape))

    monkeypatch.setattr(mod.Interval, "reshape", reshape_dropping_the_gradient)

    def z(x):
        return np.concatenate([np.cos(x[:, :1]), (x[:, 0] * x[:, 1]).reshape(-1, 1)], axis=1)

    with pytest.raises(FuzzyPDCError, match="not sound"):
        premise_bounds(z, [(-1.0, 1.0), (-2.0, 2.0)])


def test_a_clipped_domain_is_stated_in_the_method():
    """sqrt of an enclosure that reaches below 0 is clipped; the bounds say so."""
    b = premise_bounds(
        lambda x: np.stack([np.sqrt((x[..., 0] - 0.3) ** 2 - 1e-20) + x[..., 1]], -1),
        [(0.0, 1.0), (0.0, 1.0)],
    )
    assert "numpy.sqrt reached outside the function's domain" in b.method
    clean = premise_bounds(lambda x: np.stack([np.sin(x[..., 0]) + x[..., 1]], -1), [(0, 1)] * 2)
    assert "domain" not in clean.method


def test_outward_rounding_by_k_ulps_is_k_nextafter_steps():
    """`_dn` / `_up` with ``k > 1`` step on the bits in one pass: the loop's values bit for bit,
    across zero (``nextafter(+0, -inf)`` skips -0), at the largest double and at infinity."""
    tiny = 5e-324
    special = [0.0, -0.0, tiny, -tiny, 3 * tiny, -3 * tiny, 8 * tiny, -8 * tiny, 9 * tiny]
    special += [-9 * tiny, np.inf, -np.inf, np.finfo(float).max, -np.finfo(float).max, 1.0, -np.pi]
    rng = np.random.default_rng(3)
    values = np.concatenate([special, rng.normal(size=500) * 10.0 ** rng.uniform(-300, 300, 500)])
    for k in (2, 4, 8, 21):
        for step, to in ((bounds_module._dn, -np.inf), (bounds_module._up, np.inf)):
            want = values.copy()
            with np.errstate(over="ignore"):
                for _ in range(k):
                    want = np.nextafter(want, to)
            got = step(values, k)
            np.testing.assert_array_equal(got.view(np.int64), want.view(np.int64))
            one = step(float(values[1]), k)
            assert isinstance(one, np.float64) and one == want[1]
    assert np.isnan(bounds_module._dn(np.array([1.0, np.nan]), 8)[1])  # NaN: the loop
