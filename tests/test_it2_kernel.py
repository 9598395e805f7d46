"""The IT2 PDC controller's compiled path gives its numpy path's results, counts included."""

import numpy as np
import pytest

import fuzzypdc.robot._kernels as K
from fuzzypdc.robot.controllers.it2pdc import IT2PDCController
from fuzzypdc.robot.family import PAPER_FAMILIES
from fuzzypdc.robot.tracking import robot_it2_model

SAME_TOL = 1e-12  # kernel against numpy path: same formula, products in a different order
BOX = np.array([0.2, 0.2, np.pi / 2])

pytestmark = pytest.mark.skipif(not K.AVAILABLE, reason="numba not installed: no fast path")


class _Ref:
    def __init__(self, v_R, omega_R):
        self.v_R = v_R
        self.omega_R = omega_R


@pytest.fixture(scope="module")
def model():
    fam = PAPER_FAMILIES["start_point"].family(n_grid=3)
    return robot_it2_model(fam.premise_ranges(box=BOX), box=BOX)


def _states(model, n, rng, spread):
    """States whose premises reach ``spread`` times each outer half-range beyond the centre."""
    lo = np.array([p.a_min for p in model.premises])
    hi = np.array([p.b_max for p in model.premises])
    mid, half = (lo + hi) / 2, (hi - lo) / 2
    z = mid + spread * half * rng.uniform(-1, 1, (n, 4))
    e = np.empty((n, 3))
    e[:, 0], e[:, 1] = z[:, 3], z[:, 2]
    e[:, 2] = rng.uniform(-1.4, 1.4, n)
    e[:7, 2] = 0.0  # sinc(0)
    return e, z[:, 1] / np.sinc(e[:, 2] / np.pi), z[:, 0]


def _numpy_path(monkeypatch, ctrl, e, ref):
    with monkeypatch.context() as m:
        m.setattr(K, "AVAILABLE", False)
        return ctrl.feedback(0.0, e, ref, None)


def _counts(c):
    return c.n_evaluations, c.n_outside, tuple(np.asarray(c.n_outside_per_premise).tolist())


@pytest.mark.parametrize("weight_m", [0.0, 0.3, 0.5, 1.0])
@pytest.mark.parametrize("n", [1, 300, 5000])
@pytest.mark.parametrize("spread", [0.9, 1.6])  # inside, and partly outside the bounds
def test_batch_kernel_equals_numpy_path(monkeypatch, model, weight_m, n, spread):
    rng = np.random.default_rng(n)
    F = rng.normal(size=(16, 2, 3))
    e, v_R, omega_R = _states(model, n, rng, spread)
    fast = IT2PDCController(model, F, weight_m=weight_m)
    slow = IT2PDCController(model, F, weight_m=weight_m)
    assert fast._kernel_args is not None
    ref = _Ref(v_R, omega_R)
    u_fast = fast.feedback(0.0, e, ref, None)
    u_slow = _numpy_path(monkeypatch, slow, e, ref)
    np.testing.assert_allclose(u_fast, u_slow, atol=SAME_TOL, rtol=SAME_TOL)
    assert _counts(fast.region_counter) == _counts(slow.region_counter)
    if spread > 1 and n > 1:
        assert fast.region_counter.n_outside > 0


@pytest.mark.parametrize("parallel", [False, True])
def test_threads_give_the_serial_result(model, parallel):
    rng = np.random.default_rng(5)
    F = rng.normal(size=(16, 2, 3))
    e, v_R, omega_R = _states(model, 10_000, rng, 1.5)
    bounds = np.array(
        [[getattr(p, k) for p in model.premises] for k in ("a_min", "a_max", "b_min", "b_max")]
    )
    P, F6 = K.it2_params(bounds), F.reshape(16, 6)
    ref_out, ref_counts = K.it2_batch(e, v_R, omega_R, P, F6, 0.5, parallel=False)
    out, counts = K.it2_batch(e, v_R, omega_R, P, F6, 0.5, parallel=parallel)
    np.testing.assert_array_equal(out, ref_out)
    np.testing.assert_array_equal(counts, ref_counts)


@pytest.mark.parametrize("monitor", [True, False])
@pytest.mark.parametrize("spread", [0.9, 1.6])
def test_single_state_kernel_equals_numpy_path(monkeypatch, model, monitor, spread):
    rng = np.random.default_rng(11)
    F = rng.normal(size=(16, 2, 3))
    e, v_R, omega_R = _states(model, 40, rng, spread)
    fast = IT2PDCController(model, F, weight_m=0.7, monitor=monitor)
    slow = IT2PDCController(model, F, weight_m=0.7, monitor=monitor)
    for k in range(len(e)):
        for ref in (_Ref(float(v_R[k]), float(omega_R[k])), _Ref(v_R[k], omega_R[k])):
            u_fast = fast.feedback(0.0, e[k].copy(), ref, None)
            u_slow = _numpy_path(monkeypatch, slow, e[k].copy(), ref)
            assert u_fast.shape == u_slow.shape == (2,)
            np.testing.assert_allclose(u_fast, u_slow, atol=SAME_TOL, rtol=SAME_TOL)
    if monitor:
        assert _counts(fast.region_counter) == _counts(slow.region_counter)


def test_non_finite_premise_raises_as_the_numpy_path(model):
    from fuzzypdc.errors import InvalidInputError

    ctrl = IT2PDCController(model, np.ones((16, 2, 3)))
    e = np.zeros((4, 3))
    e[2, 0] = np.nan
    with pytest.raises(InvalidInputError, match="z"):
        ctrl.feedback(0.0, e, _Ref(np.ones(4), np.ones(4)), None)
    with pytest.raises(InvalidInputError, match="z"):
        ctrl.feedback(0.0, e[2].copy(), _Ref(1.0, 1.0), None)


def test_custom_premises_take_the_numpy_path(model):
    from fuzzypdc.robot.tracking import premises

    ctrl = IT2PDCController(model, np.ones((16, 2, 3)), premises=lambda e, ref: premises(e, ref))
    assert ctrl._kernel_args is None
