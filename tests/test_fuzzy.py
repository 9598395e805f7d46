"""Tests of the generic T-S machinery: memberships, rule order, sector-nonlinearity exactness."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzypdc.errors import InvalidInputError
from fuzzypdc.ts.model import PremiseVariable, TSModel, rule_bits, sector_grades

EXACT_TOL = 1e-12
RNG = np.random.default_rng(12345)


def _random_affine(p=3, n=3, m=2, seed=0):
    rng = np.random.default_rng(seed)
    prem = tuple(
        PremiseVariable(f"z{j + 1}", lo, lo + w)
        for j, (lo, w) in enumerate(zip(rng.uniform(-3, 1, p), rng.uniform(0.5, 4, p)))
    )
    A0, Ac = rng.normal(size=(n, n)), rng.normal(size=(p, n, n))
    B0, Bc = rng.normal(size=(n, m)), rng.normal(size=(p, n, m))
    return prem, A0, Ac, B0, Bc


def _inside(prem, N, rng=RNG):
    lo = np.array([pv.low for pv in prem])
    hi = np.array([pv.high for pv in prem])
    return lo + (hi - lo) * rng.uniform(size=(N, len(prem)))


def test_rule_bits_order():
    bits = rule_bits(3)
    assert not bits[0].any() and bits[-1].all()
    # z_1 is the most significant bit: rule 4 = 0b100 has only z_1 high
    np.testing.assert_array_equal(bits[4], [True, False, False])
    np.testing.assert_array_equal(bits[1], [False, False, True])


def test_vertices_follow_rule_order():
    prem, A0, Ac, B0, Bc = _random_affine(p=3)
    model = TSModel.from_sector_nonlinearity(A0, Ac, B0, Bc, prem)
    V = model.vertices
    np.testing.assert_array_equal(V[0], [pv.low for pv in prem])
    np.testing.assert_array_equal(V[-1], [pv.high for pv in prem])
    assert V[4, 0] == prem[0].high and V[4, 1] == prem[1].low
    for i in range(model.n_rules):
        np.testing.assert_allclose(model.A[i], A0 + np.einsum("j,jab->ab", V[i], Ac))
        # firing strength of rule i at its own vertex is 1
        np.testing.assert_allclose(model.firing_strengths(V[i])[i], 1.0, atol=EXACT_TOL)


@pytest.mark.parametrize("p", [1, 2, 4])
def test_exactness_inside_bounds(p):
    prem, A0, Ac, B0, Bc = _random_affine(p=p, seed=p)
    model = TSModel.from_sector_nonlinearity(A0, Ac, B0, Bc, prem)
    z = _inside(prem, 200)
    np.testing.assert_allclose(
        model.A_of(z), A0 + np.einsum("Nj,jab->Nab", z, Ac), atol=EXACT_TOL * 10, rtol=0
    )
    np.testing.assert_allclose(
        model.B_of(z), B0 + np.einsum("Nj,jab->Nab", z, Bc), atol=EXACT_TOL * 10, rtol=0
    )


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0, 1), min_size=3, max_size=3), st.integers(0, 5))
def test_exactness_property(frac, seed):
    prem, A0, Ac, B0, Bc = _random_affine(p=3, seed=seed)
    model = TSModel.from_sector_nonlinearity(A0, Ac, B0, Bc, prem)
    z = np.array([pv.low + f * pv.width for pv, f in zip(prem, frac)])
    h = model.firing_strengths(z)
    assert (h >= 0).all() and abs(h.sum() - 1) < EXACT_TOL
    assert np.abs(model.A_of(z) - (A0 + np.einsum("j,jab->ab", z, Ac))).max() < 1e-11
    assert np.abs(model.B_of(z) - (B0 + np.einsum("j,jab->ab", z, Bc))).max() < 1e-11


def test_firing_strengths_batched_equals_scalar_and_convex():
    prem, *coefs = _random_affine(p=4)
    model = TSModel.from_sector_nonlinearity(*coefs, prem)
    z = _inside(prem, 50) * 1.3  # some outside the bounds as well
    H = model.firing_strengths(z)
    assert H.shape == (50, 16)
    assert (H >= 0).all()
    np.testing.assert_allclose(H.sum(axis=1), 1.0, atol=EXACT_TOL)
    for k in range(50):
        np.testing.assert_allclose(H[k], model.firing_strengths(z[k]), atol=EXACT_TOL)
    # product form by hand for one point
    zk = z[7]
    hi = np.clip([(zk[j] - pv.low) / pv.width for j, pv in enumerate(prem)], 0, 1)
    bits = rule_bits(4)
    want = np.prod(np.where(bits, hi, 1 - hi), axis=1)
    np.testing.assert_allclose(H[7], want, atol=EXACT_TOL)


def test_grades_closed_form_and_clipping():
    pv = PremiseVariable("w", -2.0, 6.0)
    lo, hi = pv.grades([-3.0, -2.0, 0.0, 6.0, 9.0])
    np.testing.assert_allclose(hi, [0.0, 0.0, 0.25, 1.0, 1.0])
    np.testing.assert_allclose(lo + hi, 1.0)
    np.testing.assert_allclose(sector_grades(2.0, -2.0, 6.0), 0.5)
    # z = M_hi b + M_lo a exactly inside
    z = np.linspace(-2, 6, 11)
    lo, hi = pv.grades(z)
    np.testing.assert_allclose(hi * 6.0 + lo * -2.0, z, atol=EXACT_TOL)


@pytest.mark.parametrize("low, high", [(1.0, 1.0), (2.0, -1.0), (0.0, np.inf)])
def test_bad_bounds_refused_with_name(low, high):
    with pytest.raises(InvalidInputError, match="speed_premise"):
        PremiseVariable("speed_premise", low, high)


def test_from_functions_matches_coefficients():
    prem, A0, Ac, B0, Bc = _random_affine(p=3, seed=3)
    m1 = TSModel.from_sector_nonlinearity(A0, Ac, B0, Bc, prem)
    m2 = TSModel.from_functions(
        lambda z: A0 + np.einsum("j,jab->ab", z, Ac),
        lambda z: B0 + np.einsum("j,jab->ab", z, Bc),
        prem,
    )
    np.testing.assert_allclose(m1.A, m2.A, atol=EXACT_TOL)
    np.testing.assert_allclose(m1.B, m2.B, atol=EXACT_TOL)


@pytest.mark.parametrize(
    "fun",
    [
        lambda z: np.diag([z[0] ** 2, 1.0]),
        lambda z: np.diag([np.sin(z[1]), 1.0]),
        lambda z: np.diag([(z[0] - 0.5) ** 3, 0.0]),  # odd about the centre
    ],
)
def test_non_affine_function_refused(fun):
    prem = (PremiseVariable("a", -1.0, 2.0), PremiseVariable("b", 0.0, 3.0))
    with pytest.raises(InvalidInputError, match="A_fun: .*affine"):
        TSModel.from_functions(fun, lambda z: np.ones((2, 1)), prem)


def test_wrong_shapes_refused():
    prem, A0, Ac, B0, Bc = _random_affine(p=2, n=3, m=2)
    with pytest.raises(InvalidInputError, match=r"B_coef: expected shape \(2, 3, 2\) but found"):
        TSModel.from_sector_nonlinearity(A0, Ac, B0, np.swapaxes(Bc, 1, 2), prem)
    model = TSModel.from_sector_nonlinearity(A0, Ac, B0, Bc, prem)
    with pytest.raises(
        InvalidInputError, match=r"B: expected shape \(4, 3, N\) but found \(4, 2, 3\)"
    ):
        TSModel(A=model.A, B=np.zeros((4, 2, 3)), premises=prem)
    with pytest.raises(InvalidInputError, match="z: expected shape"):
        model.firing_strengths(np.zeros(3))


def test_region_check_reports_excursions():
    prem = (PremiseVariable("a", -1.0, 1.0), PremiseVariable("b", 0.0, 2.0))
    model = TSModel.from_sector_nonlinearity(
        np.zeros((1, 1)), np.zeros((2, 1, 1)), np.zeros((1, 1)), np.zeros((2, 1, 1)), prem
    )
    z = np.array([[0.0, 1.0], [1.5, 1.0], [0.0, -0.25], [-1.0, 2.0], [2.0, 3.0]])
    rep = model.region_check(z)
    np.testing.assert_array_equal(rep.outside, [False, True, True, False, True])
    np.testing.assert_array_equal(rep.above, [2, 1])
    np.testing.assert_array_equal(rep.below, [0, 1])
    np.testing.assert_allclose(rep.excursion, [1.0, 1.0])
    assert rep.fraction_outside == pytest.approx(0.6) and not rep.ok
    assert "left the T-S region" in rep.message()
    assert model.region_check(z[[0, 3]]).ok
    # trajectories (K, N, p)
    assert model.region_check(z.reshape(5, 1, 2)).outside.shape == (5, 1)


def test_fix_premises_is_the_model_at_the_frozen_value():
    prem, A0, Ac, B0, Bc = _random_affine(p=3, seed=9)
    model = TSModel.from_sector_nonlinearity(A0, Ac, B0, Bc, prem)
    z3 = prem[2].low + 0.3 * prem[2].width
    red = model.fix_premises({"z3": z3})
    assert red.n_rules == 4 and red.names == ("z1", "z2")
    z = _inside(prem[:2], 20)
    full = np.column_stack([z, np.full(20, z3)])
    np.testing.assert_allclose(red.A_of(z), model.A_of(full), atol=1e-12)
    np.testing.assert_allclose(red.B_of(z), model.B_of(full), atol=1e-12)
    with pytest.raises(InvalidInputError, match="unknown premise"):
        model.fix_premises({"nope": 0.0})
