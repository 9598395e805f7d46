"""Tests of the pole analysis, the certified region and the box-excursion measure."""

import numpy as np
import pytest

from fuzzypdc.errors import InvalidInputError
from fuzzypdc.robot.tracking import ERROR_BOX
from fuzzypdc.ts.analysis import box_excursion, certified_region, closed_loop_poles, damping
from fuzzypdc.ts.model import PremiseVariable, TSModel

TOL = 1e-10


def _spd(n, seed):
    rng = np.random.default_rng(seed)
    M = rng.normal(size=(n, n))
    return M @ M.T + 0.1 * np.eye(n)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
@pytest.mark.parametrize("box", [ERROR_BOX, (1.0, 0.05, 0.3)])
def test_level_set_touches_and_stays_in_box(seed, box):
    P = _spd(3, seed)
    region = certified_region(P, box)
    box = np.asarray(box)
    k = region.binding
    x = region.touch_point()
    assert region.value(x) == pytest.approx(region.level, rel=1e-10)
    assert abs(x[k]) == pytest.approx(box[k], rel=1e-10)
    # sampled boundary points: on the ellipsoid, never outside the box
    pts = region.boundary_points(20_000, seed=seed)
    np.testing.assert_allclose(region.value(pts), region.level, rtol=1e-9)
    assert (np.abs(pts) <= box * (1 + TOL)).all()
    # and the box is nearly reached on the binding axis
    assert np.abs(pts[:, k]).max() > 0.95 * box[k]
    np.testing.assert_allclose(region.semi_axes()[k], box[k], rtol=1e-12)
    # any larger level leaves the box
    assert abs(np.sqrt(1.01) * x[k]) > box[k]


def test_contains_initial_error():
    P = np.diag([25.0, 25.0, 4.0 / np.pi**2])  # level 1 touches every face at once
    region = certified_region(P, ERROR_BOX)
    assert region.level == pytest.approx(1.0)
    e0 = np.array([-0.1, -0.1, np.deg2rad(-6.0)])
    assert bool(region.contains(e0))
    assert not bool(region.contains([0.19, 0.19, 0.0]))
    np.testing.assert_array_equal(region.contains(np.stack([e0, 3 * e0])), [True, False])


def test_bad_P_refused():
    with pytest.raises(InvalidInputError, match="positive definite"):
        certified_region(-np.eye(3), ERROR_BOX)
    with pytest.raises(InvalidInputError, match="symmetric"):
        certified_region(np.array([[1.0, 0.5, 0], [0, 1, 0], [0, 0, 1]]), ERROR_BOX)
    with pytest.raises(InvalidInputError, match="box: expected shape"):
        certified_region(np.eye(3), (0.2, 0.2))


def test_box_excursion():
    K, N = 11, 3
    t = np.linspace(0, 1, K)
    e = np.zeros((K, N, 3))
    e[:, 1, 0] = np.linspace(0, 0.3, K)  # robot 1 drifts out in e_x
    e[4:6, 2, 2] = 2.0  # robot 2 briefly out in e_theta
    ex = box_excursion(e, ERROR_BOX, t=t)
    np.testing.assert_array_equal(ex.left, [False, True, True])
    first = np.argmax(np.linspace(0, 0.3, K) > 0.2)
    np.testing.assert_array_equal(ex.first_exit_index, [-1, first, 4])
    np.testing.assert_allclose(ex.first_exit_time[1:], [t[first], t[4]])
    assert np.isnan(ex.first_exit_time[0])
    np.testing.assert_allclose(ex.fraction_outside, [0, (K - first) / K, 2 / K])
    np.testing.assert_allclose(ex.max_excursion[1], [0.1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(ex.max_excursion[2], [0, 0, 2.0 - np.pi / 2])
    np.testing.assert_allclose(ex.max_ratio, [0, 1.5, 2.0 / (np.pi / 2)])
    single = box_excursion(e[:, 1], ERROR_BOX)
    assert bool(single.left) and single.first_exit_time is None


def _model_2rule():
    prem = (PremiseVariable("a", -1.0, 1.0),)
    A = np.array([[[0.0, 1.0], [-1.0, 0.0]], [[0.0, 1.0], [2.0, -1.0]]])
    B = np.array([[[0.0], [1.0]], [[0.0], [2.0]]])
    return TSModel(A=A, B=B, premises=prem)


def test_poles_by_hand():
    model = _model_2rule()
    F = np.array([[[3.0, 4.0]], [[2.0, 1.0]]])
    pa = closed_loop_poles(model, F)
    for i in range(2):
        for j in range(2):
            want = np.sort(np.linalg.eigvals(model.A[i] - model.B[i] @ F[j]))
            np.testing.assert_allclose(pa.pairs[i, j], want, atol=TOL)
    np.testing.assert_allclose(pa.local, pa.pairs[[0, 1], [0, 1]])
    # loop 0: s^2 + 4 s + 4 -> double pole at -2, damping 1
    np.testing.assert_allclose(pa.local[0], [-2, -2], atol=1e-6)
    lo, hi = pa.local_real_range
    assert lo == pytest.approx(pa.local.real.min()) and hi == pytest.approx(pa.local.real.max())
    z = damping(pa.local)
    assert pa.local_damping_range == pytest.approx((np.nanmin(z), np.nanmax(z)))
    assert pa.local_stable
    assert set(pa.summary()) >= {"local_real_range", "pair_damping_range"}


def test_damping_closed_form():
    lam = np.array([-3 + 4j, -1.0, 0.0, 2j])
    np.testing.assert_allclose(damping(lam)[[0, 1, 3]], [0.6, 1.0, 0.0])
    assert np.isnan(damping(lam)[2])


def test_poles_shape_check():
    with pytest.raises(InvalidInputError, match=r"F: expected shape \(2, 1, 2\) but found"):
        closed_loop_poles(_model_2rule(), np.zeros((2, 2, 1)))
