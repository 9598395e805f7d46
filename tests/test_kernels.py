"""The compiled fast path gives the numpy path's results; the batched PDC kernel is the formula."""

import numpy as np
import pytest

import fuzzypdc.robot._kernels as K
from fuzzypdc.robot.controllers.classical import ClassicalController
from fuzzypdc.robot.controllers.pdc import PDCController
from fuzzypdc.robot.kinematics import DifferentialDrive, sinc
from fuzzypdc.robot.simulation import simulate
from fuzzypdc.robot.tracking import premises_from_ranges, robot_ts_model_from_premises

SAME_TOL = 1e-10  # fast path against numpy path: same arithmetic, different rounding order
FORMULA_TOL = 1e-12  # batched kernel against the closed form

pytestmark = pytest.mark.skipif(not K.AVAILABLE, reason="numba not installed: no fast path")

FIELDS = ("q", "q_R", "e", "u_cmd", "u", "wheels")


class CircleFamily:
    """N circles of different radii, one per robot: fields of shape t.shape + (N,)."""

    duration = 1.0

    def __init__(self, radii, speed=1.0):
        self.radii = np.asarray(radii, dtype=float)
        self.speed = speed

    def sample(self, t):
        from types import SimpleNamespace

        t = np.asarray(t, dtype=float)[..., None]
        r = self.radii
        w = self.speed / r
        ones = np.ones_like(t * r)
        return SimpleNamespace(
            t=t[..., 0],
            s=t[..., 0] / self.duration,
            x_R=r * np.sin(w * t),
            y_R=r * (1 - np.cos(w * t)),
            theta_R=w * t,
            v_R=self.speed * ones,
            omega_R=w * ones,
            kappa=ones / r,
        )


def _pdc(omega=(0.4, 1.6)):
    model = robot_ts_model_from_premises(premises_from_ranges(v_R=(0.8, 1.2), omega_R=omega))
    rng = np.random.default_rng(7)
    base = np.array([[2.0, 0.0, 0.0], [0.0, 1.0, 2.0]])  # u_B = -F e: a stabilising gain
    F = base + 0.3 * rng.standard_normal((model.n_rules, 2, 3))
    return PDCController(model, F)


def _both(monkeypatch, *args, **kwargs):
    fast = simulate(*args, **kwargs)
    with monkeypatch.context() as m:
        m.setattr(K, "AVAILABLE", False)
        slow = simulate(*args, **kwargs)
    return fast, slow


def _assert_same(fast, slow):
    for name in FIELDS:
        np.testing.assert_allclose(getattr(fast, name), getattr(slow, name), atol=SAME_TOL)
    np.testing.assert_array_equal(fast.saturated, slow.saturated)
    np.testing.assert_array_equal(fast.t, slow.t)
    np.testing.assert_array_equal(fast.v_R, slow.v_R)
    assert fast.controller == slow.controller


E0 = np.array([[-0.1, -0.1, np.deg2rad(-6)], [0.15, 0.05, 0.4], [0.0, -0.12, -0.9]])
CASES = {
    "single": dict(e0=E0[0]),
    "batch": dict(e0=E0),
    "saturation": dict(
        e0=E0, robot=DifferentialDrive(wheel_radius=0.05, half_track=0.15, wheel_speed_max=24.0)
    ),
    "mismatch": dict(
        e0=E0,
        robot=DifferentialDrive(wheel_radius=0.05, half_track=0.15, wheel_speed_max=30.0),
        plant=DifferentialDrive(wheel_radius=0.053, half_track=0.16),
    ),
    "noise": dict(e0=E0, pose_noise_std=[0.01, 0.02, 0.05], seed=5),
}


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("make", [ClassicalController, _pdc], ids=["classical", "pdc"])
def test_fast_path_equals_numpy_path(monkeypatch, circle, case, make):
    kw = dict(CASES[case])
    e0 = kw.pop("e0")
    fast, slow = _both(monkeypatch, circle, make(), e0, dt=0.004, **kw)
    _assert_same(fast, slow)
    if case == "saturation":
        assert fast.saturated.any() and not fast.saturated.all()


@pytest.mark.parametrize("make", [ClassicalController, _pdc], ids=["classical", "pdc"])
def test_fast_path_with_one_path_per_robot(monkeypatch, make):
    family = CircleFamily([0.8, 1.0, 1.3])
    fast, slow = _both(monkeypatch, family, make(), E0, dt=0.005)
    _assert_same(fast, slow)
    # one initial error for every path is repeated
    fast, slow = _both(monkeypatch, family, make(), E0[1], dt=0.005)
    _assert_same(fast, slow)
    assert fast.n_robots == 3


def test_many_robots_take_the_parallel_loop(monkeypatch, circle):
    rng = np.random.default_rng(1)
    e0 = rng.uniform(-1, 1, (K._PARALLEL_MIN + 5, 3)) * [0.1, 0.1, 0.5]
    fast, slow = _both(monkeypatch, circle, _pdc(), e0, dt=0.01, pose_noise_std=[0.01] * 3)
    _assert_same(fast, slow)


def _split_runs(monkeypatch, run):
    """``run()`` on one thread and split over two (`K._split`), whatever the machine's load."""
    out = []
    for many in (False, True):
        with monkeypatch.context() as m:
            m.setattr(K, "threads_pay", lambda n, n_min, many=many: many)
            m.setattr(K, "_n_pieces", lambda n_units, many=many: min(2, n_units) if many else 1)
            out.append(run())
    return out


def test_pieces_cover_the_rows_in_whole_units(monkeypatch):
    monkeypatch.setattr(K, "_n_pieces", lambda n_units: min(3, n_units))
    for n_units, unit, n in [(1, 256, 5), (2, 256, 300), (3, 256, 517), (7, 2048, 13000)]:
        pieces = K._pieces(n_units, n, unit)
        assert len(pieces) == min(3, n_units)
        assert pieces[0][0] == 0 and pieces[-1][1] == n
        assert all(a[1] == b[0] for a, b in zip(pieces, pieces[1:]))
        assert all(i0 % unit == 0 and i0 < i1 for i0, i1 in pieces)


def test_thread_split_gives_the_one_thread_numbers(monkeypatch, circle):
    # whole blocks per thread: every robot is computed as on one thread, to the last bit
    rng = np.random.default_rng(4)
    e0 = rng.uniform(-1, 1, (3 * K._BLOCK + 7, 3)) * [0.1, 0.1, 0.5]
    ctrls = []

    def run():
        ctrls.append(_pdc(omega=(0.2, 1.2)))
        return simulate(circle, ctrls[-1], e0, dt=0.01, pose_noise_std=[0.01] * 3, seed=2)

    one, two = _split_runs(monkeypatch, run)
    for name in FIELDS + ("saturated",):
        np.testing.assert_array_equal(getattr(two, name), getattr(one, name))
    a, b = ctrls
    assert a.region_counter.n_outside == b.region_counter.n_outside > 0
    np.testing.assert_array_equal(
        a.region_counter.n_outside_per_premise, b.region_counter.n_outside_per_premise
    )
    # the type-1 batch in chunks of rows
    m = a.model
    e = rng.uniform(-0.3, 0.3, (3 * K._PDC_CHUNK + 11, 3))
    v_R, omega_R = rng.uniform(0.5, 1.5, len(e)), rng.uniform(0.0, 2.0, len(e))
    one, two = _split_runs(
        monkeypatch,
        lambda: K.pdc_feedback(
            e, v_R, omega_R, m.low, m.high, m.bits.astype(float), a.F, parallel=True
        ),
    )
    np.testing.assert_array_equal(two, one)


def test_region_counter_matches_numpy_path(monkeypatch, circle):
    # a narrow omega_R range that the circle (omega_R = 1) leaves: every evaluation is outside
    ctrl_fast, ctrl_slow = _pdc(omega=(0.2, 0.6)), _pdc(omega=(0.2, 0.6))
    simulate(circle, ctrl_fast, E0, dt=0.01)
    with monkeypatch.context() as m:
        m.setattr(K, "AVAILABLE", False)
        simulate(circle, ctrl_slow, E0, dt=0.01)
    a, b = ctrl_fast.region_counter, ctrl_slow.region_counter
    assert a.n_evaluations == b.n_evaluations > 0
    assert a.n_outside == b.n_outside == a.n_evaluations
    np.testing.assert_array_equal(a.n_outside_per_premise, b.n_outside_per_premise)


def test_subclass_and_custom_premises_take_the_numpy_path(circle):
    class Tweaked(ClassicalController):
        pass

    assert K.kernel_spec_of(Tweaked(), DifferentialDrive(), DifferentialDrive()) is None
    assert K.kernel_spec_of(ClassicalController(), DifferentialDrive(), DifferentialDrive())
    pdc = _pdc()
    custom = PDCController(pdc.model, pdc.F, premises=lambda e, ref: np.zeros((len(e), 4)))
    assert K.kernel_spec_of(custom, DifferentialDrive(), DifferentialDrive()) is None


def _plain_pdc(e, v_R, omega_R, low, high, F):
    """u_B = -sum_i h_i F_i e with h the Kronecker product of the sector grades (z_1 first)."""
    z = np.stack([omega_R, v_R * sinc(e[:, 2]), e[:, 1], e[:, 0]], axis=1)
    hi = np.clip((z - low) / (high - low), 0.0, 1.0)
    h = np.ones((len(e), 1))
    for j in range(4):
        g = np.stack([1 - hi[:, j], hi[:, j]], axis=1)
        h = (h[:, :, None] * g[:, None, :]).reshape(len(e), -1)
    return -np.einsum("nr,rmk,nk->nm", h, F, e)


@pytest.mark.parametrize("parallel", [False, True])
def test_batched_pdc_kernel_equals_the_formula(parallel):
    ctrl = _pdc()
    m = ctrl.model
    rng = np.random.default_rng(3)
    n = 5000
    e = rng.uniform(-0.3, 0.3, (n, 3)) * [1, 1, 5]  # partly outside the box: clipping too
    v_R = rng.uniform(0.5, 1.5, n)
    omega_R = rng.uniform(0.0, 2.0, n)
    got = K.pdc_feedback(
        e, v_R, omega_R, m.low, m.high, m.bits.astype(float), ctrl.F, parallel=parallel
    )
    want = _plain_pdc(e, v_R, omega_R, m.low, m.high, ctrl.F)
    np.testing.assert_allclose(got, want, atol=FORMULA_TOL, rtol=0)

    from types import SimpleNamespace

    ref = SimpleNamespace(v_R=v_R, omega_R=omega_R)
    np.testing.assert_allclose(ctrl.feedback(0.0, e, ref, None), want, atol=FORMULA_TOL)


@pytest.mark.parametrize("every", [2, 5])
@pytest.mark.parametrize("kind", ["classical", "pdc-t1"])
def test_record_every_thins_the_record_not_the_integration(monkeypatch, circle, kind, every):
    ref = circle
    ctrl = ClassicalController() if kind == "classical" else _pdc()
    e0 = np.array([[0.05, -0.04, 0.1], [-0.02, 0.03, -0.2]])
    full = simulate(ref, ctrl, e0, dt=0.01)
    thin = simulate(ref, ctrl, e0, dt=0.01, record_every=every)
    assert thin.t.shape == (200 // every + 1,) and thin.dt == full.dt
    np.testing.assert_array_equal(thin.t, full.t[::every])
    for name in FIELDS + ("saturated", "v_R", "omega_R"):
        np.testing.assert_array_equal(getattr(thin, name), getattr(full, name)[::every])
    with monkeypatch.context() as m:
        m.setattr(K, "AVAILABLE", False)
        slow = simulate(ref, ctrl, e0, dt=0.01, record_every=every)
    for name in FIELDS:
        np.testing.assert_allclose(getattr(slow, name), getattr(thin, name), atol=SAME_TOL)


@pytest.mark.parametrize("bad", [0, 3, 2.5, "2"])  # 200 steps
def test_record_every_must_divide_the_steps(circle, bad):
    from fuzzypdc.errors import InvalidInputError

    with pytest.raises(InvalidInputError, match="record_every"):
        simulate(circle, ClassicalController(), np.zeros(3), dt=0.01, record_every=bad)


def test_rotation_by_small_angles_is_libm_to_a_few_ulp():
    """`_rotate` (Taylor cos/sin of the increment) against libm's cos/sin of the sum."""
    rng = np.random.default_rng(3)
    t = rng.uniform(-4.0, 4.0, 2000)
    d = np.concatenate([rng.uniform(-0.5, 0.5, 1000), rng.uniform(-3.0, 3.0, 1000)])
    got = np.array([K._rotate(np.cos(a), np.sin(a), b) for a, b in zip(t, d)])
    np.testing.assert_allclose(got[:, 0], np.cos(t + d), rtol=0, atol=2e-15)
    np.testing.assert_allclose(got[:, 1], np.sin(t + d), rtol=0, atol=2e-15)


def test_sinc_from_a_given_sine_matches_sinc():
    """`_sinc_of` (angle-difference sine, series near 0) against `kinematics.sinc`."""
    rng = np.random.default_rng(4)
    a = np.concatenate(
        [rng.uniform(-np.pi, np.pi, 2000), 10.0 ** rng.uniform(-12, -1, 500), [0.0, 1e-2]]
    )
    tr = rng.uniform(-3, 3, a.size)
    th = tr - a
    sin_a = np.sin(tr) * np.cos(th) - np.cos(tr) * np.sin(th)  # as the kernel forms it
    got = np.array([K._sinc_of(x, s) for x, s in zip(a, sin_a)])
    np.testing.assert_allclose(got, sinc(a), rtol=1e-13, atol=0)


def test_rules_in_another_order_take_the_general_loop(monkeypatch, circle):
    """A `KernelSpec` with the rules permuted runs the general (per-rule) PDC loop: same law."""

    class Permuted(PDCController):
        def kernel_spec(self):
            perm = np.random.default_rng(2).permutation(self.model.n_rules)
            m = self.model
            return K.KernelSpec(
                "pdc-t1",
                low=np.ascontiguousarray(m.low, dtype=float),
                high=np.ascontiguousarray(m.high, dtype=float),
                bits=np.ascontiguousarray(m.bits[perm], dtype=float),
                F=np.ascontiguousarray(self.F[perm], dtype=float),
                counter=self.region_counter,
            )

    base = _pdc(omega=(0.4, 1.2))
    ctrl = Permuted(base.model, base.F)
    assert K._bits_arg(ctrl.kernel_spec().bits).shape == (16, 4)  # not the standard order
    fast, slow = _both(monkeypatch, circle, ctrl, E0, dt=0.005, pose_noise_std=[0.01] * 3)
    _assert_same(fast, slow)
    standard = simulate(circle, base, E0, dt=0.005, pose_noise_std=[0.01] * 3)
    _assert_same(fast, standard)


class WrappedCircle(CircleFamily):
    """Circles whose theta_R is wrapped into [-pi, pi): it jumps by 2 pi once per turn.

    With ``shared`` one circle of radius ``radii[0]`` for every robot (fields of shape t.shape).
    """

    duration = 2.0

    def __init__(self, radii, speed=1.0, shared=False):
        super().__init__(radii, speed)
        self.shared = shared

    def sample(self, t):
        out = super().sample(t)
        out.theta_R = (out.theta_R + np.pi) % (2 * np.pi) - np.pi
        if self.shared:
            for name in ("x_R", "y_R", "theta_R", "v_R", "omega_R", "kappa"):
                setattr(out, name, getattr(out, name)[..., 0])
        return out


@pytest.mark.parametrize("shared", [True, False], ids=["one-path", "path-per-robot"])
@pytest.mark.parametrize("make", [ClassicalController, _pdc], ids=["classical", "pdc"])
def test_heading_error_wrapped_across_the_jump(monkeypatch, make, shared):
    """theta_R - theta passes -2 pi: the kernel's scalar fix-up of the wrap gives numpy's."""
    ref = WrappedCircle([0.5] * 3, shared=shared)  # omega_R = 2: theta_R passes pi at 1.57 s
    assert np.ptp(ref.sample(np.linspace(0, 2, 201)).theta_R) > 6.0
    fast, slow = _both(monkeypatch, ref, make(), E0, dt=0.004)
    _assert_same(fast, slow)
    raw = fast.q_R[..., 2] - fast.q[..., 2]
    assert np.abs(raw).max() > np.pi  # the wrap was needed (the fix-up ran) ...
    assert np.abs(fast.e[..., 2]).max() <= np.pi  # ... and the recorded error is wrapped


@pytest.mark.parametrize("make", [ClassicalController, _pdc], ids=["classical", "pdc"])
def test_large_stage_turns_use_libm(monkeypatch, make):
    """A stage turning by 0.5 rad or more (coarse dt, tight circle) takes the libm fix-up."""
    ref = CircleFamily([0.08] * 3)  # omega_R = 12.5 rad/s: h omega_R = 0.625 at dt 0.05
    fast, slow = _both(monkeypatch, ref, make(), E0, dt=0.05)
    _assert_same(fast, slow)
    assert np.abs(0.05 * fast.u[:-1, :, 1]).max() >= 0.5  # a stage turned that far


def test_threads_only_while_another_core_is_idle(monkeypatch, tmp_path):
    """`threads_pay` reads the runnable-task count of /proc/loadavg (itself included)."""
    cores = 4
    reader = K._runnable_elsewhere
    monkeypatch.setattr(K.os, "cpu_count", lambda: cores)
    monkeypatch.setattr(K.numba, "get_num_threads", lambda: 2)

    def with_runnable(k):
        f = tmp_path / f"loadavg{k}"
        f.write_text(f"0.50 0.40 0.30 {k}/312 4242\n")
        monkeypatch.setattr(K, "_runnable_elsewhere", lambda: reader(str(f)))

    with_runnable(1)  # only this thread runs
    assert K.threads_pay(10_000, 512)
    assert not K.threads_pay(100, 512)  # too few rows
    with_runnable(cores)  # every other core busy
    assert not K.threads_pay(10_000, 512)
    with_runnable(cores - 1)  # one core idle
    assert K.threads_pay(10_000, 512)


def test_runnable_count_unreadable_falls_back(tmp_path):
    assert K._runnable_elsewhere(str(tmp_path / "missing")) is None
    bad = tmp_path / "bad"
    bad.write_text("garbage\n")
    assert K._runnable_elsewhere(str(bad)) is None
