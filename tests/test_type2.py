"""Tests of the IT2 model: footprint order, plant grades in it, firing strengths, certificates."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzypdc.errors import InvalidInputError
from fuzzypdc.robot.family import PAPER_FAMILIES
from fuzzypdc.robot.kinematics import sinc
from fuzzypdc.robot.tracking import (
    robot_it2_model,
    robot_it2_model_from_ranges,
    robot_ts_model_from_premises,
)
from fuzzypdc.synthesis import certify
from fuzzypdc.synthesis.it2 import certify_it2, synthesize_it2
from fuzzypdc.ts.it2 import IT2Premise, IT2TSModel, check_ratio_bounds
from fuzzypdc.ts.model import PremiseVariable, TSModel, sector_grades

BOX = np.array([0.2, 0.2, np.pi / 2])
ORDER_TOL = 1e-15  # lower <= upper + ORDER_TOL before the numerical min (rounding only)
SUM_TOL = 1e-12
GRADE_TOL = 1e-12


@pytest.fixture(scope="module")
def family_model():
    box = PAPER_FAMILIES["start_point"]
    fam = box.family(n_grid=4)
    outer = box.outer_extremes(n_grid=4)
    ranges = fam.premise_ranges(box=BOX)
    model = robot_it2_model(
        ranges, box=BOX, outer={"omega_R": (outer["omega_R_min"], outer["omega_R_max"])}
    )
    return box, fam, ranges, model


@st.composite
def footprints(draw):
    a0 = draw(st.floats(-50, 50))
    da = draw(st.floats(0, 10))
    gap = draw(st.floats(1e-3, 20))
    db = draw(st.floats(0, 10))
    # a_max may exceed b_min: wide families are allowed as long as each path has a_p < b_p
    b0 = a0 + gap
    return IT2Premise("z", a0, a0 + da, b0, max(b0, a0 + da + 1e-3) + db)


@settings(max_examples=200, deadline=None)
@given(footprints(), st.lists(st.floats(-100, 100), min_size=1, max_size=20))
def test_lower_below_upper_and_both_in_unit_interval(p, zs):
    z = np.array(zs + [p.a_min, p.a_max, p.b_min, p.b_max])
    L, U = p.lower(z), p.upper(z)
    raw = sector_grades(z, p.a_max, p.b_max)
    assert np.all(raw <= U + ORDER_TOL)  # the min() in lower() only acts at rounding level
    assert np.all((0 <= L) & (L <= U) & (U <= 1))
    g = p.plant_grade(z)
    assert np.all((L - GRADE_TOL <= g) & (g <= U + GRADE_TOL))


def test_plant_and_path_grades_lie_in_the_footprint_for_every_path(family_model):
    box, fam, ranges, model = family_model
    rng = np.random.default_rng(0)
    t = np.linspace(0, fam.duration, 301)
    # the grid's paths and random paths of the continuous box
    for f in (fam, box.family(n_random=40, seed=5)):
        ref = f.sample(t)
        e_theta = rng.uniform(-BOX[2], BOX[2], ref.v_R.shape)
        z = np.stack(
            [
                ref.omega_R,
                ref.v_R * sinc(e_theta),
                rng.uniform(-BOX[1], BOX[1], ref.v_R.shape),
                rng.uniform(-BOX[0], BOX[0], ref.v_R.shape),
            ],
            axis=-1,
        )
        assert model.region_check(z).ok  # the outer bounds contain every path's premises
        L, U = model.grade_bounds(z)
        g = model.plant_grades(z)
        assert np.all((L - GRADE_TOL <= g) & (g <= U + GRADE_TOL))
    # each grid path's own type-1 grade (its own bounds [a_p, b_p]) as well
    ref = fam.sample(t)
    z1 = ref.omega_R
    gp = (z1 - ranges.low[:, 0]) / (ranges.high[:, 0] - ranges.low[:, 0])
    p = model.premises[0]
    assert np.all((p.lower(z1) - GRADE_TOL <= gp) & (gp <= p.upper(z1) + GRADE_TOL))


def test_firing_strengths_are_normalised_and_raw_ones_ordered(family_model):
    *_, model = family_model
    rng = np.random.default_rng(1)
    z = model.outer.low + rng.uniform(-0.1, 1.1, (500, 4)) * (model.outer.high - model.outer.low)
    h = model.firing_strengths(z)
    for arr in (h.lower, h.upper):
        assert np.all(arr >= 0) and np.allclose(arr.sum(-1), 1, atol=SUM_TOL)
    raw = model.raw_firing_strengths(z)
    assert np.all(raw.lower <= raw.upper + ORDER_TOL)
    k = model.controller_strengths(z, 0.3)
    np.testing.assert_allclose(k, 0.7 * h.lower + 0.3 * h.upper, atol=SUM_TOL)


def test_zero_width_footprint_is_type1():
    prem = [PremiseVariable("a", -2.0, 3.0), PremiseVariable("b", 0.5, 1.5)]
    A0, B0 = np.zeros((2, 2)), np.array([[0.0], [1.0]])
    A_coef = np.array([[[0, 1], [-1, 0]], [[0, 0], [0, -1]]], dtype=float)
    B_coef = np.zeros((2, 2, 1))
    it2 = IT2TSModel.from_sector_nonlinearity(A0, A_coef, B0, B_coef, prem)
    t1 = TSModel.from_sector_nonlinearity(A0, A_coef, B0, B_coef, prem)
    assert it2.is_type1
    z = np.random.default_rng(2).uniform([-3, 0], [4, 2], (200, 2))
    h = it2.firing_strengths(z)
    np.testing.assert_allclose(h.lower, t1.firing_strengths(z), atol=SUM_TOL)
    np.testing.assert_allclose(h.upper, t1.firing_strengths(z), atol=SUM_TOL)
    np.testing.assert_allclose(it2.ratio_bounds(0.5).rho, 1.0)


def test_ratio_bounds_hold_on_an_independent_sample(family_model):
    *_, model = family_model
    for m in (0.0, 0.5, 0.9):
        rb = model.ratio_bounds(m)
        assert np.all((rb.rho >= 0) & (rb.rho <= 1))
        rng = np.random.default_rng(7)
        z = model.outer.low + rng.uniform(size=(30000, 4)) * (model.outer.high - model.outer.low)
        k = model.controller_strengths(z, m)
        w = model.plant_firing_strengths(z)
        assert np.all(k - rb.rho * w >= -GRADE_TOL)
        assert check_ratio_bounds(model, rb.rho, m).passed


def test_bad_footprint_and_options_are_refused(family_model):
    with pytest.raises(InvalidInputError, match="a_min <= a_max"):
        IT2Premise("z", 1.0, 0.0, 2.0, 3.0)
    *_, model = family_model
    with pytest.raises(TypeError, match="'decay'"):
        synthesize_it2(model, decay=1.0)
    with pytest.raises(InvalidInputError, match="weight_m"):
        synthesize_it2(model, weight_m=1.5)
    with pytest.raises(InvalidInputError, match="matching"):
        synthesize_it2(model, matching="perfect")


def _small_it2(width):
    """A 2-state, 4-rule IT2 model whose footprint width is ``width`` (0: type-1)."""
    lo = np.array([[-1.0, 0.5], [-1.0 + width, 0.5 + width]])
    hi = np.array([[2.0 - width, 1.5 - width], [2.0, 1.5]])
    A0 = np.array([[0.0, 1.0], [0.0, 0.0]])
    A_coef = np.array([[[0, 0], [-1, 0]], [[0, 0], [0, 1]]], dtype=float)
    B0 = np.array([[0.0], [1.0]])
    prem = [IT2Premise.from_ranges(n, lo[:, j], hi[:, j]) for j, n in enumerate("ab")]
    return IT2TSModel.from_sector_nonlinearity(A0, A_coef, B0, np.zeros((2, 2, 1)), prem)


@pytest.mark.parametrize("relaxation", ["tanaka-wang", "tuan"])
def test_membership_dependent_design_passes_the_independent_check(relaxation):
    model = _small_it2(0.4)
    d = synthesize_it2(model, relaxation=relaxation, decay_rate=0.5, fallback=None)
    assert d.certified, d.message
    cert, ratio = certify_it2(d, model)
    assert cert.passed and ratio.passed
    # the same gains also satisfy V' <= -2 alpha V at random plant / controller grades
    P, F = d.P, d.F
    rng = np.random.default_rng(3)
    z = model.outer.low + rng.uniform(size=(2000, 2)) * (model.outer.high - model.outer.low)
    w, k = model.plant_firing_strengths(z), model.controller_strengths(z, 0.5)
    Acl = np.einsum("ni,iab->nab", w, model.A) - np.einsum("ni,iab,nj,jbc->nac", w, model.B, k, F)
    lyap = np.swapaxes(Acl, 1, 2) @ P + P @ Acl + 2 * 0.5 * P
    assert np.linalg.eigvalsh(lyap).max() < 0


def test_membership_dependent_is_no_worse_than_all_pairs():
    model = _small_it2(0.4)
    md = synthesize_it2(model, objective="max-decay", tol=0.05, max_decay_bounds=(0, 20))
    ap = synthesize_it2(
        model, matching="all-pairs", objective="max-decay", tol=0.05, max_decay_bounds=(0, 20)
    )
    assert md.certified and ap.certified
    assert md.decay_rate >= ap.decay_rate - 0.05


def test_guaranteed_cost_design_certified_with_cost_bound():
    model = _small_it2(0.3)
    e0 = np.array([0.3, -0.2])
    d = synthesize_it2(model, objective="guaranteed-cost", e0=e0, Q=np.eye(2), R=np.eye(1))
    assert d.certified, d.message
    assert d.cost_bound == pytest.approx(float(e0 @ d.P @ e0))
    cert, _ = certify_it2(d, model)
    assert cert.passed and any("cost" in b.family for b in cert.blocks)


def test_all_pairs_design_is_checked_by_synthesis_certify():
    model = _small_it2(0.4)
    d = synthesize_it2(model, matching="all-pairs", decay_rate=0.2)
    assert d.certified
    assert certify((d.F, d.P), model.outer, conditions="all-pairs", decay_rate=0.2).passed


def test_too_wide_family_is_reported_infeasible():
    # the decay rate 0.3 is certified for the paper's start-point box but not for a box twice as
    # wide (the premise ranges grow, SPEC section 8: not every interval admits a solution)
    box = PAPER_FAMILIES["start_point"]
    out = {}
    for factor in (1.0, 2.0):
        fam = box.scaled(factor).family(n_grid=3)
        model = robot_it2_model(fam.premise_ranges(box=BOX), box=BOX)
        out[factor] = synthesize_it2(model, decay_rate=0.3, fallback=None, scaling=BOX)
        if factor == 1.0:
            model_1 = model
    ok = out[1.0]
    assert ok.certified, ok.message
    cert, ratio = certify_it2(ok, model_1)
    assert cert.passed and ratio.passed
    s = ok.summary()
    for key in ("footprint", "matching_condition", "ratio_bounds", "theorem", "condition"):
        assert s[key] is not None
    assert out[2.0].status == "infeasible" and not out[2.0].certified
    assert "infeasible" in out[2.0].message
    with pytest.raises(Exception, match="infeasible"):
        out[2.0].require()


def test_model_from_ranges_checks_shapes():
    with pytest.raises(InvalidInputError, match="expected shape"):
        robot_it2_model_from_ranges(("omega_R", "v"), np.zeros((3, 3)), np.ones((3, 3)))
    # the vertex matrices of the IT2 model are the type-1 model's on the outer bounds
    low = np.array([[-3.0, 0.5], [-2.0, 0.8]])
    high = np.array([[2.0, 2.5], [3.0, 3.0]])
    it2 = robot_it2_model_from_ranges(("omega_R", "v_R sinc(e_theta)"), low, high, box=BOX)
    t1 = robot_ts_model_from_premises([pv for pv in it2.outer.premises])
    np.testing.assert_array_equal(it2.A, t1.A)
    assert it2.outer.low[0] == -3.0 and it2.outer.high[1] == 3.0


@pytest.mark.parametrize("m", [0.5, 0.2])
def test_ratio_check_on_its_grid_is_the_check_of_the_listed_points(family_model, m):
    """`check_ratio_bounds` takes its grid premise by premise: the same least slack, rule and
    point count as ``k - rho w`` evaluated on every grid point listed (2 moving premises, 2
    type-1 premises at random values)."""
    model = family_model[3]
    rho = model.ratio_bounds(m).rho * np.linspace(0.9, 1.1, model.n_rules)
    n_grid, n_random, seed = 23, 50, 4
    got = check_ratio_bounds(model, rho, m, n_grid=n_grid, n_random=n_random, seed=seed)
    rng = np.random.default_rng(seed)
    lo, hi = model.outer.low, model.outer.high
    moving = [j for j, p in enumerate(model.premises) if not p.is_type1]
    mesh = np.meshgrid(*[np.linspace(lo[j], hi[j], n_grid) for j in moving], indexing="ij")
    z = lo + rng.uniform(size=(mesh[0].size, model.n_premises)) * (hi - lo)
    for j, vals in zip(moving, mesh):
        z[:, j] = vals.ravel()
    z = np.concatenate([z, lo + rng.uniform(size=(n_random, model.n_premises)) * (hi - lo)])
    slack = model.controller_strengths(z, m) - rho * model.plant_firing_strengths(z)
    worst = np.unravel_index(np.argmin(slack), slack.shape)
    assert got.min_slack == slack[worst] and got.worst_rule == worst[1]
    assert got.n_points == z.shape[0] and got.passed == (slack.min() >= -1e-12)
    assert not got.passed  # rho above its bound for some rules: the check can fail
