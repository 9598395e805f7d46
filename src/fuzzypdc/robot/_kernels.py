"""Compiled kernels: fused RK4 closed loop and batched PDC evaluation (numba, optional).

`fuzzypdc.robot.simulation.simulate` hands a run to `run_closed_loop` when the controller describes
itself with a `KernelSpec` (see `kernel_spec_of`): the whole RK4 loop of one robot -- tracking
error, control law, wheel limit, wheel-radius mismatch, unicycle kinematics -- runs in compiled
code, robots in parallel over the available cores.  The arithmetic is the one of the numpy path,
operation for operation where it matters, so both give the same `SimulationResult` to rounding
(``tests/test_kernels.py``).

Without numba (or with ``FUZZYPDC_NO_JIT=1`` in the environment) `AVAILABLE` is False,
`kernel_spec_of` returns None and every simulation takes the numpy path.

Kernel kinds
------------
``"classical"``
    SPEC section 4; ``params = (zeta, g)``.
``"pdc-t1"``
    SPEC section 6 with the robot's premises ``(omega_R, v_R sinc(e_theta), e_y, e_x)``;
    ``low, high (p,)``, ``bits (r, p)``, ``F (r, 2, 3)``.  Premises outside the bounds are
    counted per premise (the `fuzzypdc.pdc.RegionMonitor` semantics).

A controller outside this module can use the fused loop by defining ``kernel_spec()`` returning
a `KernelSpec` of one of these kinds (a new kind needs its law in loop B of `_block` below).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "AVAILABLE",
    "KernelSpec",
    "kernel_spec_of",
    "run_closed_loop",
    "pdc_feedback",
    "it2_pdc_feedback",
    "it2_params",
    "it2_batch",
    "it2_single",
    "warm_up",
    "threads_pay",
]

try:  # pragma: no cover - depends on the environment
    if os.environ.get("FUZZYPDC_NO_JIT", "") not in ("", "0"):
        raise ImportError("disabled by FUZZYPDC_NO_JIT")
    import numba

    AVAILABLE = True
except ImportError:  # pragma: no cover
    numba = None
    AVAILABLE = False

_KINDS = {"classical": 0, "pdc-t1": 1}


@dataclass(frozen=True, eq=False)
class KernelSpec:
    """What the fused loop needs to know about a controller.

    Attributes
    ----------
    kind : str
        One of ``"classical"``, ``"pdc-t1"``.
    params : numpy.ndarray, shape (k,)
        Scalar parameters of the law (``(zeta, g)`` for ``"classical"``).
    low, high : numpy.ndarray, shape (p,)
        Premise bounds (``"pdc-t1"``).
    bits : numpy.ndarray, shape (r, p)
        1.0 where rule ``i`` takes premise ``j`` at its high bound.
    F : numpy.ndarray, shape (r, 2, 3)
        Rule gains, ``u_B = -sum_i h_i F_i e``.
    counter : object, optional
        A `fuzzypdc.pdc.RegionMonitor` updated with the premise excursions.
    """

    kind: str
    params: np.ndarray = field(default_factory=lambda: np.zeros(0))
    low: np.ndarray = field(default_factory=lambda: np.zeros(1))
    high: np.ndarray = field(default_factory=lambda: np.ones(1))
    bits: np.ndarray = field(default_factory=lambda: np.zeros((1, 1)))
    F: np.ndarray = field(default_factory=lambda: np.zeros((1, 2, 3)))
    counter: object = None


def kernel_spec_of(controller, robot, plant) -> KernelSpec | None:
    """The `KernelSpec` of ``controller``, or None when the numpy path must run it.

    A controller describes itself with ``kernel_spec()`` (the type-1
    `~fuzzypdc.robot.controllers.pdc.PDCController` does, for its exact type and the robot's
    premises); the classical controller is recognised here by its exact type.  A subclass of
    either may change the law, so it takes the numpy path unless it defines ``kernel_spec()``
    itself.  This module imports no PDC controller: the controllers import it.
    """
    if not AVAILABLE or not _plain_drive(robot) or not _plain_drive(plant):
        return None
    if getattr(controller, "n_states", 0) != 0 or getattr(controller, "sample_time", None):
        return None
    hook = getattr(type(controller), "kernel_spec", None)
    if hook is not None:
        spec = controller.kernel_spec()
        return spec if spec is not None and spec.kind in _KINDS else None
    from fuzzypdc.robot.controllers.classical import ClassicalController

    if type(controller) is ClassicalController:
        return KernelSpec("classical", params=np.array([controller.zeta, controller.g], float))
    return None


def run_closed_loop(spec: KernelSpec, fields, q0, noise, robot, plant, dt, K, *, every=1):
    """Run the fused RK4 loop; returns the record arrays of `SimulationResult`.

    Parameters
    ----------
    spec : KernelSpec
    fields : dict of numpy.ndarray, shape (J,) or (J, N)
        Reference sampled on the stage grid ``J = 2 (K - 1) + 1``.
    q0 : numpy.ndarray, shape (N, 3)
    noise : numpy.ndarray, shape (K, N, 3), or None
        Pose noise of each step, held over the step.
    robot, plant : DifferentialDrive
    dt : float  [s]
    K : int
        Number of steps plus one (``n_steps + 1``).
    every : int, keyword-only
        Record every ``every``-th step (``K - 1`` a multiple of it): ``(K - 1) // every + 1``
        rows.

    Returns
    -------
    dict
        ``q, q_R, e, u_cmd, u, wheels, saturated`` with the shapes of `SimulationResult`.
    """
    n = q0.shape[0]
    J = fields["x_R"].shape[0]
    ref = np.empty((_REF_ROWS, J, n if fields["x_R"].ndim == 2 else 1))
    for c, name in enumerate(("x_R", "y_R", "theta_R", "v_R", "omega_R")):
        ref[c] = fields[name].reshape(J, -1)
    # Quantities of the reference alone, once per stage time instead of once per robot and
    # stage: the heading's cos / sin (cos e_theta = cos(theta_R - theta) by the angle sum) and
    # the law's reference-only terms, with the arithmetic of `_block` / `_pdc_gain`.
    ref[5] = np.cos(ref[2])
    ref[6] = np.sin(ref[2])
    vr, wr = ref[3], ref[4]
    if spec.kind == "classical":
        zeta, g = (float(x) for x in spec.params[:2])
        ref[7] = 2 * zeta * np.sqrt(wr * wr + g * (vr * vr))
        ref[8] = (g * np.abs(vr)) * np.sign(vr)
    else:
        ref[7] = np.clip((wr - spec.low[0]) / (spec.high[0] - spec.low[0]), 0.0, 1.0)
        ref[8] = 0.0
    has_noise = noise is not None
    noise_arr = noise if has_noise else np.zeros((1, 1, 3))
    geometry = np.array(
        [
            robot.wheel_radius,
            robot.half_track,
            float(robot.wheel_speed_max),
            plant.wheel_radius,
            plant.half_track,
        ]
    )
    mismatch = plant.wheel_radius != robot.wheel_radius or plant.half_track != robot.half_track
    p = spec.low.shape[0]
    slack = 1e-12 * np.maximum(1.0, np.maximum(np.abs(spec.low), np.abs(spec.high)))
    R = (K - 1) // every + 1
    out = {
        "q": np.empty((R, n, 3)),
        "q_R": np.empty((R, n, 3)),
        "e": np.empty((R, n, 3)),
        "u_cmd": np.empty((R, n, 2)),
        "u": np.empty((R, n, 2)),
        "wheels": np.empty((R, n, 2)),
        "saturated": np.empty((R, n), dtype=np.bool_),
    }
    counts = np.zeros((n, p + 1), dtype=np.int64)
    args = (
        _KINDS[spec.kind],
        _arg(spec.params),
        _arg(spec.low),
        _arg(spec.high),
        _arg(slack),
        _bits_arg(spec.bits),
        _arg(spec.F.reshape(spec.F.shape[0], 6)),
        ref,
        np.ascontiguousarray(q0, dtype=float),
        noise_arr,
        has_noise,
        geometry,
        mismatch,
        float(dt),
        K,
        int(every),
        out["q"],
        out["q_R"],
        out["e"],
        out["u_cmd"],
        out["u"],
        out["wheels"],
        out["saturated"],
        counts,
    )
    # Threads take whole blocks of `_BLOCK` robots, so that each robot is computed as on one
    # thread (the same numbers whatever the split).
    n_blocks = (n + _BLOCK - 1) // _BLOCK
    _split(_block, n_blocks if threads_pay(n, _PARALLEL_MIN) else 1, n, _BLOCK, args)
    c = spec.counter
    if c is not None:
        # every stage evaluates the controller once per robot: 4 per step, 1 at the last sample
        c.n_evaluations += (4 * (K - 1) + 1) * n
        c.n_outside += int(counts[:, p].sum())
        per = counts[:, :p].sum(axis=0)
        c.n_outside_per_premise = (
            per if c.n_outside_per_premise is None else c.n_outside_per_premise + per
        )
    return out


_REF_ROWS = 9  # x_R, y_R, theta_R, v_R, omega_R, cos theta_R, sin theta_R, two law terms


def pdc_feedback(e, v_R, omega_R, low, high, bits, F, *, parallel=None):
    """Type-1 PDC feedback ``u_B = -sum_i h_i(z) F_i e`` for a batch, with the robot's premises.

    ``z = (omega_R, v_R sinc(e_theta), e_y, e_x)`` and the sector grades of SPEC section 5, as
    `fuzzypdc.robot.controllers.pdc.PDCController.feedback` computes them, in one compiled pass.

    Parameters
    ----------
    e : numpy.ndarray, shape (N, 3)
    v_R, omega_R : numpy.ndarray, shape (N,)  [m/s, rad/s]
    low, high : numpy.ndarray, shape (4,)
    bits : numpy.ndarray, shape (r, 4)
        1.0 where rule ``i`` takes premise ``j`` at its high bound.
    F : numpy.ndarray, shape (r, 2, 3)
    parallel : bool, optional
        Spread the batch over the cores; default for ``N >= 2048``.

    Returns
    -------
    numpy.ndarray, shape (N, 2)
    """
    n = e.shape[0]
    out = np.empty((n, 2))
    bits = _bits_arg(bits)
    F6 = F.reshape(F.shape[0], 6)
    if n == 1:  # scalars cross into compiled code far more cheaply than arrays
        out[0] = _pdc_single(
            float(e[0, 0]),
            float(e[0, 1]),
            float(e[0, 2]),
            float(v_R[0]),
            float(omega_R[0]),
            low,
            high,
            bits,
            F6,
        )
        return out
    if parallel is None:
        parallel = n >= 2048
    fn = _pdc_batch_parallel if parallel else _pdc_batch_serial
    # writable C arrays, as the controllers pass them: one compiled signature (`_arg`)
    fn(*(_arg(a) for a in (e, v_R, omega_R, low, high, bits, F6)), out)
    return out


def _bits_arg(bits: np.ndarray) -> np.ndarray:
    """``bits`` for the kernels: an empty (0, 4) array stands for the standard 16-rule order."""
    global _RULE_BITS_4
    if bits is _STD_BITS or bits.shape != (16, 4):
        return bits
    if _RULE_BITS_4 is None:  # once: this runs on every call of a one-state evaluation
        from fuzzypdc.ts.model import rule_bits

        _RULE_BITS_4 = np.asarray(rule_bits(4), dtype=bool)
    return _STD_BITS if np.array_equal(bits > 0.5, _RULE_BITS_4) else bits


_STD_BITS = np.zeros((0, 4))
_RULE_BITS_4 = None


def warm_up() -> None:
    """Compile (or load from the cache) every kernel with a tiny problem."""
    if not AVAILABLE:
        return
    from fuzzypdc.robot.tracking import ERROR_BOX  # noqa: F401  (import cost out of the timing)

    e = np.zeros((1, 3))
    v = np.ones(1)
    low, high = -np.ones(4), np.ones(4)
    bits = np.zeros((16, 4))
    F = np.zeros((16, 2, 3))
    pdc_feedback(e, v, v, low, high, bits, F, parallel=False)
    pdc_feedback(e, v, v, low, high, bits, F, parallel=True)
    bounds = np.array([[-1.0] * 4, [-0.5] * 4, [0.5] * 4, [1.0] * 4])
    it2_pdc_feedback(e, v, v, bounds, F, parallel=False)
    it2_pdc_feedback(e, v, v, bounds, F, parallel=True)
    it2_single(0.0, 0.0, 0.0, 1.0, 1.0, it2_params(bounds), F.reshape(16, 6), 0.5)


def threads_pay(n: int, n_min: int) -> bool:
    """Whether to spread ``n`` independent rows over numba's threads.

    Only from ``n_min`` rows, and only while another core is idle: the kernels split the rows
    statically, so when another process holds a core the thread it deschedules holds up the
    rest, and two threads measured 1.5-4x slower than one (benchmarks/README.md).  "Idle" is
    read from the kernel's count of runnable tasks at this moment (`/proc/loadavg`, which
    counts the reading thread itself); where that is not available, from the 1-minute load
    average (which lags a minute behind).
    """
    if not AVAILABLE or n < n_min or numba.get_num_threads() < 2:
        return False
    cores = os.cpu_count() or 1
    others = _runnable_elsewhere()
    if others is not None:
        return others < cores - 1
    try:
        load = os.getloadavg()[0]
    except OSError:  # pragma: no cover - no load average on this platform
        return True
    return load < cores


def _runnable_elsewhere(path: str = "/proc/loadavg") -> int | None:
    """Runnable tasks on the machine besides the calling thread, or None if unknown."""
    try:
        with open(path, encoding="ascii") as f:
            running = int(f.read().split()[3].split("/")[0])
    except (OSError, ValueError, IndexError):
        return None
    return max(0, running - 1)


def _split(kernel, n_units, n, unit, args, counts=None):
    """Run ``kernel(i0, i1, *args[, counts, t])`` over the rows ``0 <= i < n``, on threads.

    The rows go in ``min(numba.get_num_threads(), n_units)`` contiguous pieces of whole units
    of ``unit`` rows (the static schedule a numba ``prange`` would use), one per thread: the
    calling thread takes the first piece, a pool the others.  The kernels are compiled with
    ``nogil=True``, and each is one serial function: a ``parallel=True`` version of it would
    cost several seconds of compilation more (parfors) and measured no faster per thread.
    With ``counts``, piece ``t`` adds its counts to ``counts[t]`` (``counts`` has a row per
    piece: `_n_pieces`).
    """
    pieces = _pieces(n_units, n, unit)
    extra = (lambda t: (counts, t)) if counts is not None else (lambda t: ())
    if len(pieces) == 1:
        i0, i1 = pieces[0]
        kernel(i0, i1, *args, *extra(0))
        return
    futures = [
        _pool().submit(kernel, i0, i1, *args, *extra(t))
        for t, (i0, i1) in enumerate(pieces[1:], start=1)
    ]
    i0, i1 = pieces[0]
    kernel(i0, i1, *args, *extra(0))
    for f in futures:
        f.result()


def _n_pieces(n_units: int) -> int:
    """How many pieces `_split` makes of ``n_units`` units."""
    if n_units <= 1 or not AVAILABLE:
        return 1
    return max(1, min(numba.get_num_threads(), n_units))


def _pieces(n_units, n, unit):
    k = _n_pieces(n_units)
    cuts = [min(n, (n_units * t // k) * unit) for t in range(k + 1)]
    cuts[-1] = n
    return list(zip(cuts[:-1], cuts[1:]))


_POOL = []
# a forked child inherits the pool object but not its threads: it makes its own
os.register_at_fork(after_in_child=_POOL.clear)


def _pool():
    """The threads of `_split` (created on first use; as many as numba's thread count)."""
    if not _POOL:
        from concurrent.futures import ThreadPoolExecutor

        _POOL.append(ThreadPoolExecutor(max_workers=max(1, numba.config.NUMBA_NUM_THREADS - 1)))
    return _POOL[0]


def _plain_drive(drive) -> bool:
    from fuzzypdc.robot.kinematics import DifferentialDrive

    cls = type(drive)
    return isinstance(drive, DifferentialDrive) and all(
        getattr(cls, name) is getattr(DifferentialDrive, name)
        for name in ("saturate", "to_wheels", "from_wheels")
    )


# ---------------------------------------------------------------------------------------------
# compiled code


_PARALLEL_MIN = 512  # below this many robots the thread start costs more than it saves
_BLOCK = 256  # robots advanced together: each record row is written contiguously


def _jit(inline="never", error_model="python"):
    # inline="always" for the per-stage helpers: a call between jitted functions that passes
    # arrays costs reference-count updates on every call, more than the arithmetic itself.
    # error_model="numpy" drops the zero-division checks (a branch per division that stops
    # LLVM from vectorising a loop); only for code whose divisors cannot be zero.
    def deco(fn):
        if not AVAILABLE:
            return fn
        # nogil: `_split` runs the kernels on several threads at once
        kw = dict(nogil=True, fastmath=False, inline=inline, error_model=error_model)
        try:
            return numba.njit(cache=True, **kw)(fn)
        except RuntimeError:  # no writable cache location (read-only site-packages, ...)
            return numba.njit(cache=False, **kw)(fn)

    return deco


@_jit(inline="always")
def _wrap(a):
    t = a + math.pi
    # the modulo (a libm call) only when it changes t: the same value as (a + pi) % 2 pi - pi
    w = (t if 0.0 <= t < 2 * math.pi else t % (2 * math.pi)) - math.pi
    return math.pi if w == -math.pi else w


@_jit(inline="always")
def _sinc(a):
    # numpy.sinc(a / pi), as fuzzypdc.robot.kinematics.sinc computes it
    x = math.pi * (a / math.pi)
    return 1.0 if x == 0.0 else math.sin(x) / x


@_jit(inline="always", error_model="numpy")
def _sinc_of(a, sin_a):
    """``sin(a) / a`` from ``sin a`` computed elsewhere (no libm call).

    ``sin_a`` comes from the angle-difference formula, exact to a few ulp in absolute terms; for
    ``|a| < 1e-2`` that would be a large relative error, so the series is used there instead
    (terms to ``a^8``: the first dropped one is below 1e-22).  Both agree with `_sinc` to about
    1e-14 relative.  Spelt with selects (both branches computed) so that loops vectorise.
    """
    small = abs(a) < 1e-2
    a2 = a * a
    series = 1.0 - a2 / 6.0 * (1.0 - a2 / 20.0 * (1.0 - a2 / 42.0 * (1.0 - a2 / 72.0)))
    q = sin_a / (1.0 if small else a)
    return series if small else q


@_jit(inline="always")
def _rotate(c, s, d):
    """``(cos(t + d), sin(t + d))`` from ``c = cos t``, ``s = sin t``: one libm call saved each.

    For ``|d| < 0.5`` (an RK4 stage turns the heading by ``h omega``, far less) ``cos d`` and
    ``sin d`` are their Taylor polynomials (`_rotate_sel`), otherwise libm's.  The result agrees
    with libm's ``cos(t + d)`` to a few ulp.
    """
    cr, sr, ok = _rotate_sel(c, s, d)
    if ok:
        return cr, sr
    cd = math.cos(d)
    sd = math.sin(d)
    return c * cd - s * sd, s * cd + c * sd


@_jit(inline="always")
def _error(x, y, th, c, s, xr, yr, tr):
    dx = xr - x
    dy = yr - y
    return c * dx + s * dy, -s * dx + c * dy, _wrap(tr - th)


@_jit(inline="always")
def _pdc_gain(ex, ey, et, vr, wr, low, high, slack, bits, F6, counts, i, count):
    """``u_B = -K(z) e`` of the type-1 PDC, with the premise excursions counted in ``counts[i]``."""
    g0 = min(max((wr - low[0]) / (high[0] - low[0]), 0.0), 1.0)
    return _pdc_gain_g0(
        g0, _sinc(et), ex, ey, et, vr, wr, low, high, slack, bits, F6, counts, i, count
    )


@_jit(inline="always")
def _pdc_gain_g0(g0, sc, ex, ey, et, vr, wr, low, high, slack, bits, F6, counts, i, count):
    """`_pdc_gain` with the grade of ``z_0 = omega_R`` and ``sc = sinc(e_theta)`` given."""
    z0 = wr
    z1 = vr * sc
    z2 = ey
    z3 = ex
    g1 = min(max((z1 - low[1]) / (high[1] - low[1]), 0.0), 1.0)
    g2 = min(max((z2 - low[2]) / (high[2] - low[2]), 0.0), 1.0)
    g3 = min(max((z3 - low[3]) / (high[3] - low[3]), 0.0), 1.0)
    if count:
        out = False
        zs = (z0, z1, z2, z3)
        for j in range(4):
            zj = zs[j]
            if not (zj >= low[j] - slack[j] and zj <= high[j] + slack[j]):
                counts[i, j] += 1
                out = True
        if out:
            counts[i, 4] += 1
    k0 = k1 = k2 = k3 = k4 = k5 = 0.0
    if bits.shape[0] == 0:
        # The rule order of `fuzzy.rule_bits` (z_1 most significant): the Kronecker tree shares
        # the partial products (30 multiplications, no per-rule tests) and multiplies in the
        # same order as the loop below, so the sums are the same to the last bit.
        r = 0
        for b0 in range(2):
            a0 = g0 if b0 else 1.0 - g0
            for b1 in range(2):
                p1 = a0 * (g1 if b1 else 1.0 - g1)
                for b2 in range(2):
                    p2 = p1 * (g2 if b2 else 1.0 - g2)
                    for b3 in range(2):
                        h = p2 * (g3 if b3 else 1.0 - g3)
                        k0 += h * F6[r, 0]
                        k1 += h * F6[r, 1]
                        k2 += h * F6[r, 2]
                        k3 += h * F6[r, 3]
                        k4 += h * F6[r, 4]
                        k5 += h * F6[r, 5]
                        r += 1
        return -(k0 * ex + k1 * ey + k2 * et), -(k3 * ex + k4 * ey + k5 * et)
    for r in range(F6.shape[0]):
        h = 1.0
        h *= g0 if bits[r, 0] > 0.5 else 1.0 - g0
        h *= g1 if bits[r, 1] > 0.5 else 1.0 - g1
        h *= g2 if bits[r, 2] > 0.5 else 1.0 - g2
        h *= g3 if bits[r, 3] > 0.5 else 1.0 - g3
        k0 += h * F6[r, 0]
        k1 += h * F6[r, 1]
        k2 += h * F6[r, 2]
        k3 += h * F6[r, 3]
        k4 += h * F6[r, 4]
        k5 += h * F6[r, 5]
    return -(k0 * ex + k1 * ey + k2 * et), -(k3 * ex + k4 * ey + k5 * et)


# fmt: off
@_jit(inline="always", error_model="numpy")
def _wrap_sel(a):
    """`_wrap` without the modulo: ``(value, True)`` when ``a + pi`` is in ``[0, 2 pi)``, else
    ``(anything, False)`` for a scalar fix-up with `_wrap` (a select, so loops vectorise)."""
    t = a + math.pi
    ok = (t >= 0.0) & (t < 2 * math.pi)
    w = t - math.pi
    return (math.pi if w == -math.pi else w), ok


@_jit(inline="always", error_model="numpy")
def _rotate_sel(c, s, d):
    """`_rotate` by the Taylor polynomials of ``cos d``, ``sin d`` (to ``d^14``, ``d^15``; the
    first dropped terms are below 1e-18 for ``|d| < 0.5``) and whether ``|d| < 0.5``: a select,
    so loops vectorise (else a fix-up with `_rotate`)."""
    d2 = d * d
    cd = 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0 * (1.0 - d2 / 56.0 * (
        1.0 - d2 / 90.0 * (1.0 - d2 / 132.0 * (1.0 - d2 / 182.0))))))
    sd = d * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0 * (1.0 - d2 / 72.0 * (
        1.0 - d2 / 110.0 * (1.0 - d2 / 156.0 * (1.0 - d2 / 210.0)))))))
    return c * cd - s * sd, s * cd + c * sd, abs(d) < 0.5


@_jit(inline="always")
def _flagged(FIX, m):
    """Whether any of the first ``m`` fix-up flags is set (a vectorised sum, no early exit)."""
    n = 0
    for ii in range(m):
        n += FIX[ii]
    return n > 0


@_jit(error_model="numpy")
def _block(r0, r1, kind, params, low, high, slack, bits, F6, ref, q0, noise, has_noise,
           geometry, mismatch, dt, K, every, o_q, o_qR, o_e, o_ucmd, o_u, o_w, o_sat, counts):
    """Robots ``r0 <= i < r1``, in blocks of `_BLOCK` robots, stage by stage: the record is
    written in order.  The whole closed loop is this one compiled function (no parallel
    wrapper: `run_closed_loop` splits the robots over threads itself, `_split`).

    Each RK4 stage runs over the whole block in loops over contiguous work arrays (loop
    fission), written with selects so that LLVM vectorises them: A, the measured error and
    the law's inputs; B, the feedback (for the standard 16-rule PDC the block
    `_pdc_block_std`); C, the wheel limit and the derivative; then the RK4 sums and the next
    stage's state.  The rare cases a select cannot cover (a heading error outside
    ``[-pi, pi)`` before wrapping, a stage turning by 0.5 rad or more) are flagged and redone
    by scalar fix-up loops with `_wrap` and `_rotate`, so every value equals that of a
    robot-at-a-time loop with those functions.
    """
    for s0 in range(r0, r1, _BLOCK):
        # one block of at most _BLOCK robots: its work arrays stay in the cache
        i0 = s0
        i1 = min(r1, s0 + _BLOCK)
        m = i1 - i0
        X = np.empty(m)
        Y = np.empty(m)
        TH = np.empty(m)
        for ii in range(m):
            X[ii] = q0[i0 + ii, 0]
            Y[ii] = q0[i0 + ii, 1]
            TH[ii] = q0[i0 + ii, 2]
        C1 = np.empty(m)  # cos / sin of the heading at the start of the step
        S1 = np.empty(m)
        XS = np.empty(m)  # the stage's state, its cos / sin
        YS = np.empty(m)
        TS = np.empty(m)
        CS = np.empty(m)
        SS = np.empty(m)
        AX = np.empty(m)  # RK4 sums d1 + 2 d2 + 2 d3 + d4
        AY = np.empty(m)
        AT = np.empty(m)
        W = np.empty((8, m))  # e_x, e_y, e_theta, cos e_theta, v_R, omega_R, two law terms
        RAW = np.empty((2, m))  # theta_R - theta before wrapping, sin e_theta
        REF = np.empty((_REF_ROWS, m))  # the reference at the stage time, per robot
        FIX = np.zeros(m, dtype=np.int64)
        U = np.empty((2, m))
        CMD = np.empty((4, m))  # v, omega commanded; v, omega applied
        SAT = np.zeros(m, dtype=np.bool_)
        DX = np.empty(m)
        DY = np.empty(m)
        NZ = np.zeros((5, m))  # pose noise of the step, cos / sin of its heading part
        CNT = np.zeros((5, m), dtype=np.int64)
        G = np.empty((4, 2, m))
        ACC = np.empty((6, m))
        FB = np.empty((8, 6))
        per_robot = ref.shape[2] > 1
        std = bits.shape[0] == 0
        R, L, wmax, Rp, Lp = geometry[0], geometry[1], geometry[2], geometry[3], geometry[4]
        h = dt
        hh = 0.5 * h
        h6 = h / 6
        for k in range(K):
            j = 2 * k
            for ii in range(m):
                # the two libm calls of the step; stages 2-4 rotate them by their small increment
                th = TH[ii]
                c = math.cos(th)
                s = math.sin(th)
                C1[ii] = c
                S1[ii] = s
                XS[ii] = X[ii]
                YS[ii] = Y[ii]
                TS[ii] = th
                CS[ii] = c
                SS[ii] = s
            if has_noise:
                for ii in range(m):
                    nt = noise[k, i0 + ii, 2]
                    NZ[0, ii] = noise[k, i0 + ii, 0]
                    NZ[1, ii] = noise[k, i0 + ii, 1]
                    NZ[2, ii] = nt
                    NZ[3, ii] = math.cos(nt)
                    NZ[4, ii] = math.sin(nt)
            for st in range(1 if k == K - 1 else 4):
                jj = j + (st + 1) // 2
                # A: measured error, e_theta wrapped, sin / cos e_theta by angle differences.  The
                # reference's values go through REF first (a broadcast for a shared reference), and
                # no helper taking arrays is called per robot (each call would cost reference-count
                # updates, more than the arithmetic).
                if per_robot:
                    for q in range(9):
                        for ii in range(m):
                            REF[q, ii] = ref[q, jj, i0 + ii]
                else:
                    for q in range(9):
                        rq = ref[q, jj, 0]
                        for ii in range(m):
                            REF[q, ii] = rq
                for ii in range(m):
                    x, y, th, c, s = XS[ii], YS[ii], TS[ii], CS[ii], SS[ii]
                    if has_noise:
                        cn, sn = NZ[3, ii], NZ[4, ii]
                        cm = c * cn - s * sn
                        sm = s * cn + c * sn
                        x = x + NZ[0, ii]
                        y = y + NZ[1, ii]
                        th = th + NZ[2, ii]
                        c = cm
                        s = sm
                    cr, sr = REF[5, ii], REF[6, ii]
                    dx = REF[0, ii] - x
                    dy = REF[1, ii] - y
                    a = REF[2, ii] - th
                    et, ok = _wrap_sel(a)
                    sin_et = sr * c - cr * s
                    W[0, ii] = c * dx + s * dy
                    W[1, ii] = -s * dx + c * dy
                    W[2, ii] = et
                    W[3, ii] = cr * c + sr * s
                    W[4, ii] = REF[3, ii]
                    W[5, ii] = REF[4, ii]
                    W[6, ii] = REF[7, ii]  # classical: k_1; PDC: the grade of omega_R
                    # classical: k_2 sign(v_R); PDC: sinc(e_theta)
                    W[7, ii] = REF[8, ii] if kind == 0 else _sinc_of(et, sin_et)
                    RAW[0, ii] = a
                    RAW[1, ii] = sin_et
                    FIX[ii] = 0 if ok else 1
                if _flagged(FIX, m):
                    for ii in range(m):
                        if FIX[ii]:
                            et = _wrap(RAW[0, ii])
                            W[2, ii] = et
                            if kind != 0:
                                W[7, ii] = _sinc_of(et, RAW[1, ii])
                # B: feedback u_B
                if kind == 0:
                    for ii in range(m):
                        U[0, ii] = W[6, ii] * W[0, ii]
                        U[1, ii] = W[7, ii] * W[1, ii] + W[6, ii] * W[2, ii]
                elif std:
                    if not per_robot:
                        _blend_z0(REF[7, 0], F6, FB)
                    _pdc_block_std(m, W, low, high, slack, F6, G, ACC, U, CNT, FB, not per_robot)
                else:
                    for ii in range(m):
                        U[0, ii], U[1, ii] = _pdc_gain_g0(
                            W[6, ii], W[7, ii], W[0, ii], W[1, ii], W[2, ii], W[4, ii], W[5, ii],
                            low, high, slack, bits, F6, counts, i0 + ii, True)
                # C: command, the wheel limit of DifferentialDrive.saturate, the plant's geometry
                for ii in range(m):
                    vc = W[4, ii] * W[3, ii] + U[0, ii]
                    wc = W[5, ii] + U[1, ii]
                    peak = (abs(vc) + L * abs(wc)) / R
                    sat = peak > wmax  # never for wmax = inf
                    sc = wmax / (peak if sat else 1.0)
                    v = vc * sc if sat else vc
                    w = wc * sc if sat else wc
                    if mismatch:
                        wr_ = (v + L * w) / R
                        wl_ = (v - L * w) / R
                        vr_ = wr_ * Rp
                        vl_ = wl_ * Rp
                        v = (vr_ + vl_) / 2
                        w = (vr_ - vl_) / (2 * Lp)
                    CMD[0, ii] = vc
                    CMD[1, ii] = wc
                    CMD[2, ii] = v
                    CMD[3, ii] = w
                    SAT[ii] = sat
                    DX[ii] = v * CS[ii]
                    DY[ii] = v * SS[ii]
                if st == 0:
                    for ii in range(m):
                        AX[ii] = DX[ii]
                        AY[ii] = DY[ii]
                        AT[ii] = CMD[3, ii]
                    if k % every == 0:
                        _record(k // every, i0, m, j, per_robot, has_noise, X, Y, TH, C1, S1, W,
                                CMD, SAT, ref, Rp, Lp, o_q, o_qR, o_e, o_ucmd, o_u, o_w, o_sat)
                elif st == 3:
                    for ii in range(m):
                        AX[ii] += DX[ii]
                        AY[ii] += DY[ii]
                        AT[ii] += CMD[3, ii]
                else:
                    for ii in range(m):
                        AX[ii] += 2 * DX[ii]
                        AY[ii] += 2 * DY[ii]
                        AT[ii] += 2 * CMD[3, ii]
                if st < 3:
                    f = hh if st < 2 else h
                    for ii in range(m):
                        d = f * CMD[3, ii]
                        XS[ii] = X[ii] + f * DX[ii]
                        YS[ii] = Y[ii] + f * DY[ii]
                        TS[ii] = TH[ii] + d
                        c, s, ok = _rotate_sel(C1[ii], S1[ii], d)
                        CS[ii] = c
                        SS[ii] = s
                        FIX[ii] = 0 if ok else 1
                    if _flagged(FIX, m):
                        for ii in range(m):
                            if FIX[ii]:
                                CS[ii], SS[ii] = _rotate(C1[ii], S1[ii], f * CMD[3, ii])
            if k < K - 1:
                for ii in range(m):
                    X[ii] = X[ii] + h6 * AX[ii]
                    Y[ii] = Y[ii] + h6 * AY[ii]
                    TH[ii] = TH[ii] + h6 * AT[ii]
        if kind != 0 and std:
            for ii in range(m):
                for q in range(5):
                    counts[i0 + ii, q] += CNT[q, ii]


@_jit(inline="always")
def _record(kr, i0, m, j, per_robot, has_noise, X, Y, TH, C1, S1, W, CMD, SAT, ref, Rp, Lp,
            o_q, o_qR, o_e, o_ucmd, o_u, o_w, o_sat):
    """Row ``kr`` of the record for the block's robots (the step's first stage)."""
    for ii in range(m):
        i = i0 + ii
        col = i if per_robot else 0
        x, y, th = X[ii], Y[ii], TH[ii]
        xr, yr, tr = ref[0, j, col], ref[1, j, col], ref[2, j, col]
        o_q[kr, i, 0] = x
        o_q[kr, i, 1] = y
        o_q[kr, i, 2] = th
        o_qR[kr, i, 0] = xr
        o_qR[kr, i, 1] = yr
        o_qR[kr, i, 2] = tr
        if has_noise:  # the record holds the true error, not the measured one
            ex, ey, et = _error(x, y, th, C1[ii], S1[ii], xr, yr, tr)
        else:
            ex, ey, et = W[0, ii], W[1, ii], W[2, ii]
        o_e[kr, i, 0] = ex
        o_e[kr, i, 1] = ey
        o_e[kr, i, 2] = et
        v, w = CMD[2, ii], CMD[3, ii]
        o_ucmd[kr, i, 0] = CMD[0, ii]
        o_ucmd[kr, i, 1] = CMD[1, ii]
        o_u[kr, i, 0] = v
        o_u[kr, i, 1] = w
        o_w[kr, i, 0] = (v + Lp * w) / Rp
        o_w[kr, i, 1] = (v - Lp * w) / Rp
        o_sat[kr, i] = SAT[ii]


@_jit(inline="always", error_model="numpy")
def _pdc_leaves(nb, G, q0, q1, F6, ACC):
    """``ACC[c] += h_r F6[r, c]`` for the four rules ``r = 8 q0 + 4 q1 + (0..3)``, in rule order.

    One pass over the block updates all six entries, so each grade is loaded once per pass.
    """
    r = 8 * q0 + 4 * q1
    a0, a1, a2, a3, a4, a5 = F6[r, 0], F6[r, 1], F6[r, 2], F6[r, 3], F6[r, 4], F6[r, 5]
    b0, b1, b2, b3, b4, b5 = (F6[r + 1, 0], F6[r + 1, 1], F6[r + 1, 2], F6[r + 1, 3],
                              F6[r + 1, 4], F6[r + 1, 5])
    c0, c1, c2, c3, c4, c5 = (F6[r + 2, 0], F6[r + 2, 1], F6[r + 2, 2], F6[r + 2, 3],
                              F6[r + 2, 4], F6[r + 2, 5])
    d0, d1, d2, d3, d4, d5 = (F6[r + 3, 0], F6[r + 3, 1], F6[r + 3, 2], F6[r + 3, 3],
                              F6[r + 3, 4], F6[r + 3, 5])
    for ii in range(nb):
        p1 = G[0, q0, ii] * G[1, q1, ii]
        p20 = p1 * G[2, 0, ii]
        p21 = p1 * G[2, 1, ii]
        g30, g31 = G[3, 0, ii], G[3, 1, ii]
        ha, hb, hc, hd = p20 * g30, p20 * g31, p21 * g30, p21 * g31
        ACC[0, ii] = (((ACC[0, ii] + ha * a0) + hb * b0) + hc * c0) + hd * d0
        ACC[1, ii] = (((ACC[1, ii] + ha * a1) + hb * b1) + hc * c1) + hd * d1
        ACC[2, ii] = (((ACC[2, ii] + ha * a2) + hb * b2) + hc * c2) + hd * d2
        ACC[3, ii] = (((ACC[3, ii] + ha * a3) + hb * b3) + hc * c3) + hd * d3
        ACC[4, ii] = (((ACC[4, ii] + ha * a4) + hb * b4) + hc * c4) + hd * d4
        ACC[5, ii] = (((ACC[5, ii] + ha * a5) + hb * b5) + hc * c5) + hd * d5


@_jit(inline="always")
def _blend_z0(g0, F6, FB):
    """``FB[r] = (1 - g0) F6[r] + g0 F6[r + 8]``: the rule gains blended over ``z_0``."""
    for r in range(8):
        for c in range(6):
            FB[r, c] = (1.0 - g0) * F6[r, c] + g0 * F6[r + 8, c]


@_jit(inline="always", error_model="numpy")
def _pdc_block_std(nb, W, low, high, slack, F6, G, ACC, U, CNT, FB, pre):
    """`_pdc_gain_g0` (standard rule order, excursions counted) over a block of `_block`.

    One loop per quantity over contiguous arrays, clamps spelt as selects, so that each loop
    vectorises; per robot the arithmetic is `_pdc_gain_g0`'s, in its order (a NaN premise
    gives grade 0 here instead of NaN; its command is NaN either way).

    With ``pre`` every robot has the same grade of ``z_0 = omega_R`` (one shared reference),
    and ``FB (8, 6)`` holds the eight rule gains already blended over it (`_blend_z0`): the
    tree then has half the leaves.  The sum is the same to rounding, in another order.
    """
    lo1, lo2, lo3 = low[1], low[2], low[3]
    d1, d2, d3 = high[1] - lo1, high[2] - lo2, high[3] - lo3
    a0, a1, a2, a3 = low[0] - slack[0], lo1 - slack[1], lo2 - slack[2], lo3 - slack[3]
    b0, b1, b2, b3 = high[0] + slack[0], high[1] + slack[1], high[2] + slack[2], high[3] + slack[3]
    for ii in range(nb):
        z0 = W[5, ii]
        z1 = W[4, ii] * W[7, ii]
        z2 = W[1, ii]
        z3 = W[0, ii]
        o0 = 0 if (z0 >= a0) & (z0 <= b0) else 1
        o1 = 0 if (z1 >= a1) & (z1 <= b1) else 1
        o2 = 0 if (z2 >= a2) & (z2 <= b2) else 1
        o3 = 0 if (z3 >= a3) & (z3 <= b3) else 1
        CNT[0, ii] += o0
        CNT[1, ii] += o1
        CNT[2, ii] += o2
        CNT[3, ii] += o3
        CNT[4, ii] += o0 | o1 | o2 | o3
    for ii in range(nb):
        z1 = W[4, ii] * W[7, ii]
        z2 = W[1, ii]
        z3 = W[0, ii]
        g0 = W[6, ii]
        g1 = (z1 - lo1) / d1
        g1 = g1 if g1 > 0.0 else 0.0
        g1 = g1 if g1 < 1.0 else 1.0
        g2 = (z2 - lo2) / d2
        g2 = g2 if g2 > 0.0 else 0.0
        g2 = g2 if g2 < 1.0 else 1.0
        g3 = (z3 - lo3) / d3
        g3 = g3 if g3 > 0.0 else 0.0
        g3 = g3 if g3 < 1.0 else 1.0
        G[0, 0, ii] = 1.0 if pre else 1.0 - g0  # pre: the z_0 factor is inside FB
        G[0, 1, ii] = g0
        G[1, 0, ii] = 1.0 - g1
        G[1, 1, ii] = g1
        G[2, 0, ii] = 1.0 - g2
        G[2, 1, ii] = g2
        G[3, 0, ii] = 1.0 - g3
        G[3, 1, ii] = g3
    # The Kronecker tree: one pass over the block per (q0, q1), the four rules below it
    # straight-line code, accumulated in the order of the rule index as `_pdc_gain_g0` does.
    for c in range(6):
        for ii in range(nb):
            ACC[c, ii] = 0.0
    if pre:
        for q1 in range(2):  # p1 = 1.0 * grade of z_1: exact
            _pdc_leaves(nb, G, 0, q1, FB, ACC)
    else:
        for q0 in range(2):
            for q1 in range(2):
                _pdc_leaves(nb, G, q0, q1, F6, ACC)
    for ii in range(nb):
        ex, ey, et = W[0, ii], W[1, ii], W[2, ii]
        U[0, ii] = -(ACC[0, ii] * ex + ACC[1, ii] * ey + ACC[2, ii] * et)
        U[1, ii] = -(ACC[3, ii] * ex + ACC[4, ii] * ey + ACC[5, ii] * et)




# fmt: off
@_jit(error_model="numpy")
def _pdc_range(i0, i1, e, v_R, omega_R, low, high, slack, bits, F6, out, counts, b):
    """Rows ``i0 <= i < i1`` of the batched type-1 PDC, excursions added to ``counts[b]``.

    The standard rule order goes in blocks of `_BLOCK` rows through `_pdc_block_std` (the
    closed loop's vectorised law); another order row by row through `_pdc_gain`.
    """
    if bits.shape[0] != 0:
        for i in range(i0, i1):
            out[i, 0], out[i, 1] = _pdc_gain(
                e[i, 0], e[i, 1], e[i, 2], v_R[i], omega_R[i], low, high, slack, bits, F6,
                counts, b, True)
        return
    W = np.empty((8, _BLOCK))
    U = np.empty((2, _BLOCK))
    G = np.empty((4, 2, _BLOCK))
    ACC = np.empty((6, _BLOCK))
    CNT = np.zeros((5, _BLOCK), dtype=np.int64)
    lo0, d0 = low[0], high[0] - low[0]
    for s0 in range(i0, i1, _BLOCK):
        nb = min(i1, s0 + _BLOCK) - s0
        for ii in range(nb):
            i = s0 + ii
            et = e[i, 2]
            g0 = (omega_R[i] - lo0) / d0
            g0 = g0 if g0 > 0.0 else 0.0
            W[0, ii] = e[i, 0]
            W[1, ii] = e[i, 1]
            W[2, ii] = et
            W[4, ii] = v_R[i]
            W[5, ii] = omega_R[i]
            W[6, ii] = g0 if g0 < 1.0 else 1.0
            W[7, ii] = _sinc(et)
        _pdc_block_std(nb, W, low, high, slack, F6, G, ACC, U, CNT, F6, False)
        for ii in range(nb):
            out[s0 + ii, 0] = U[0, ii]
            out[s0 + ii, 1] = U[1, ii]
    for q in range(5):
        t = 0
        for ii in range(_BLOCK):
            t += CNT[q, ii]
        counts[b, q] += t


@_jit()
def _pdc_batch_serial(e, v_R, omega_R, low, high, bits, F6, out):
    """`_pdc_range` over every row, on one thread, the counts thrown away.

    Compiled (0.3 s: `_pdc_range` is linked in, not compiled again) rather than Python: the
    counts array and a Python frame would cost 0.4 us a call, 6 % of a batch of 200 rows.
    """
    counts = np.zeros((1, 5), dtype=np.int64)
    zero = np.int64(0)  # not the literal 0, which would compile `_pdc_range` a second time
    _pdc_range(zero, e.shape[0], e, v_R, omega_R, low, high, np.zeros(4), bits, F6, out, counts,
               zero)


_ZERO_SLACK = np.zeros(4)  # never written


def _pdc_batch_parallel(e, v_R, omega_R, low, high, bits, F6, out):
    """`_pdc_range` in chunks of `_PDC_CHUNK` rows on threads (`_split`) when `threads_pay`,
    else on one thread."""
    n = e.shape[0]
    n_chunks = (n + _PDC_CHUNK - 1) // _PDC_CHUNK if threads_pay(n, 2048) else 1
    counts = np.zeros((_n_pieces(n_chunks), 5), dtype=np.int64)
    args = (e, v_R, omega_R, low, high, _ZERO_SLACK, bits, F6, out)
    _split(_pdc_range, n_chunks, n, _PDC_CHUNK, args, counts)


@_jit()
def _pdc_batch_counted(e, v_R, omega_R, low, high, slack, bits, F6, out, counts):
    """`_pdc_batch_serial` that also counts premise excursions in ``counts (1, 5)``."""
    zero = np.int64(0)
    _pdc_range(zero, e.shape[0], e, v_R, omega_R, low, high, slack, bits, F6, out, counts, zero)


_PDC_CHUNK = 2048  # rows per parallel task of the batched type-1 PDC


# fmt: on


@_jit()
def _pdc_single(ex, ey, et, vr, wr, low, high, bits, F6):
    """`_pdc_gain` of one state from scalars (no array arguments to box: the cheapest call)."""
    counts = np.zeros((1, 5), dtype=np.int64)
    return _pdc_gain(ex, ey, et, vr, wr, low, high, low, bits, F6, counts, 0, False)


def it2_pdc_feedback(e, v_R, omega_R, bounds, F, m=0.5, *, parallel=None):
    """Interval type-2 PDC feedback ``u_B = -sum_j k_j(z) F_j e`` for a batch (SPEC section 7).

    ``k_j = (1 - m) h_j^lower + m h_j^upper`` with the normalised lower and upper firing
    strengths of `~fuzzypdc.ts.it2.IT2TSModel`
    (per-premise normalised grades, Kronecker order of
    `fuzzypdc.ts.model.rule_bits`), the robot's premises ``z = (omega_R, v_R sinc(e_theta), e_y,
    e_x)``, as `fuzzypdc.robot.controllers.it2pdc.IT2PDCController.feedback` computes them, in one
    compiled pass.

    Parameters
    ----------
    e : numpy.ndarray, shape (N, 3)
    v_R, omega_R : numpy.ndarray, shape (N,)  [m/s, rad/s]
    bounds : numpy.ndarray, shape (4, 4)
        Rows ``a_min, a_max, b_min, b_max`` of the footprints, one column per premise.
    F : numpy.ndarray, shape (16, 2, 3)
    m : float
        Weight of the upper firing strengths, in ``[0, 1]``.
    parallel : bool, optional
        Spread the batch over the cores; default for ``N >= 2048``.

    Returns
    -------
    numpy.ndarray, shape (N, 2)
    """
    P = it2_params(bounds)
    F6 = np.ascontiguousarray(F, dtype=float).reshape(F.shape[0], 6)
    out, _ = it2_batch(
        np.ascontiguousarray(e, dtype=float),
        np.ascontiguousarray(v_R, dtype=float),
        np.ascontiguousarray(omega_R, dtype=float),
        P,
        F6,
        float(m),
        parallel=parallel,
    )
    return out


def it2_params(bounds) -> np.ndarray:
    """Kernel form of the footprints ``bounds (4, p)`` (rows ``a_min, a_max, b_min, b_max``).

    Rows: ``a_min``, ``1 / (b_min - a_min)``, ``a_max``, ``1 / (b_max - a_max)`` (the ramps
    multiply by reciprocals: one rounding apart from the numpy quotient), and the outer bounds
    widened by the slack of `fuzzypdc.ts.model.PremiseVariable.contains` (the region counter).
    """
    from fuzzypdc.ts.model import BOUND_RTOL

    a0, a1, b0, b1 = np.asarray(bounds, dtype=float)
    slack = BOUND_RTOL * np.maximum(1.0, np.maximum(np.abs(a0), np.abs(b1)))
    return np.ascontiguousarray(
        np.stack([a0, 1.0 / (b0 - a0), a1, 1.0 / (b1 - a1), a0 - slack, b1 + slack])
    )


def _arg(a) -> np.ndarray:
    """``a`` as a C-contiguous, writable float array (a copy only when it is not one already).

    numba compiles one version of a kernel per argument type, and the type includes the
    layout and the read-only flag: a read-only gain table (as the controllers hold them) and a
    writable one, or a strided column and a contiguous one, would each cost a compilation of
    tens of seconds.  Every array that reaches a kernel goes through here, so each kernel is
    compiled once per process (and loaded from numba's disk cache after that).
    """
    a = np.ascontiguousarray(a, dtype=float)
    return a if a.flags.writeable else a.copy()


def it2_batch(e, v_R, omega_R, P, F6, m, *, parallel=None):
    """`it2_pdc_feedback` on prepared arguments; also returns the excursion counts.

    Parameters
    ----------
    e : numpy.ndarray, shape (N, 3), C-contiguous float
    v_R, omega_R : numpy.ndarray, shape (N,), contiguous float
    P : numpy.ndarray, shape (6, 4)
        `it2_params`.
    F6 : numpy.ndarray, shape (16, 6)
    m : float
    parallel : bool, optional
        Default: `threads_pay` for ``N >= 4096``.

    Returns
    -------
    out : numpy.ndarray, shape (N, 2)
    counts : numpy.ndarray of int, shape (6,)
        Evaluations with premise ``j`` outside the outer bounds (``0..3``), with any premise
        outside (4), with a non-finite premise (5).
    """
    e, v_R, omega_R, P, F6 = (_arg(a) for a in (e, v_R, omega_R, P, F6))
    n = e.shape[0]
    out = np.empty((n, 2))
    if parallel is None:
        parallel = threads_pay(n, _IT2_PARALLEL_MIN)
    n_chunks = max(1, (n + _IT2_CHUNK - 1) // _IT2_CHUNK) if parallel else 1
    counts = np.zeros((_n_pieces(n_chunks), 6), dtype=np.int64)
    _split(_it2_range, n_chunks, n, _IT2_CHUNK, (e, v_R, omega_R, P, F6, float(m), out), counts)
    return out, counts.sum(axis=0)


_IT2_PARALLEL_MIN = 4096
_IT2_CHUNK = 2048  # rows per parallel task: small enough to balance two busy cores
_IT2_BLOCK = 256  # rows per block of work arrays (12 kB of them: in L1)


@_jit(inline="always")
def _it2_norm(z, P, j):
    """Normalised ``(lower_lo, lower_hi, upper_lo, upper_hi)`` of premise ``j`` (as type2)."""
    U = min(max((z - P[0, j]) * P[1, j], 0.0), 1.0)
    L = min(min(max((z - P[2, j]) * P[3, j], 0.0), 1.0), U)
    den_l = 1.0 - U + L
    if den_l > 0:
        r = 1.0 / den_l
        ll, lh = (1.0 - U) * r, L * r
    else:
        ll, lh = 0.5, 0.5
    r = 1.0 / (1.0 - L + U)
    return ll, lh, (1.0 - L) * r, U * r


@_jit(inline="always")
def _it2_flags(z0, z1, z2, z3, P):
    """Bit ``j`` set: premise ``j`` outside its outer bounds; bit 4: a premise is not finite."""
    f = 0
    zs = (z0, z1, z2, z3)
    for j in range(4):
        zj = zs[j]
        if not (zj >= P[4, j] and zj <= P[5, j]):
            f |= 1 << j
        if not abs(zj) < math.inf:
            f |= 16
    return f


@_jit(inline="always")
def _it2_gain(ex, ey, et, vr, wr, P, F6, m):
    z1 = vr * _sinc(et)
    l0, h0, u0, v0 = _it2_norm(wr, P, 0)
    l1, h1, u1, v1 = _it2_norm(z1, P, 1)
    l2, h2, u2, v2 = _it2_norm(ey, P, 2)
    l3, h3, u3, v3 = _it2_norm(ex, P, 3)
    # the weights (1 - m, m) enter with the first premise: k_j = pl_j + pu_j
    wl = 1.0 - m
    k0 = k1 = k2 = k3 = k4 = k5 = 0.0
    r = 0
    for b0 in range(2):
        pl0 = wl * (h0 if b0 else l0)
        pu0 = m * (v0 if b0 else u0)
        for b1 in range(2):
            pl1 = pl0 * (h1 if b1 else l1)
            pu1 = pu0 * (v1 if b1 else u1)
            for b2 in range(2):
                pl2 = pl1 * (h2 if b2 else l2)
                pu2 = pu1 * (v2 if b2 else u2)
                for b3 in range(2):
                    k = pl2 * (h3 if b3 else l3) + pu2 * (v3 if b3 else u3)
                    k0 += k * F6[r, 0]
                    k1 += k * F6[r, 1]
                    k2 += k * F6[r, 2]
                    k3 += k * F6[r, 3]
                    k4 += k * F6[r, 4]
                    k5 += k * F6[r, 5]
                    r += 1
    return -(k0 * ex + k1 * ey + k2 * et), -(k3 * ex + k4 * ey + k5 * et), z1


@_jit(error_model="numpy")
def _it2_range(i0, i1, e, v_R, omega_R, P, F6, m, out, counts, b):
    """Rows ``i0 <= i < i1``, excursions added to ``counts[b]``.

    The rows go in blocks of `_IT2_BLOCK` through contiguous work arrays, one loop per
    quantity (premises, grades, the Kronecker tree, the six gain entries), so that LLVM
    vectorises every loop but the one with the sine; the arithmetic per row is the one of
    `_it2_gain`, in the same order.
    """
    Z = np.empty((4, _IT2_BLOCK))
    ET = np.empty(_IT2_BLOCK)
    G = np.empty((4, 4, _IT2_BLOCK))
    PL = np.empty((3, _IT2_BLOCK))
    PU = np.empty((3, _IT2_BLOCK))
    ACC = np.empty((6, _IT2_BLOCK))
    wl = 1.0 - m
    for s0 in range(i0, i1, _IT2_BLOCK):
        nb = min(i1, s0 + _IT2_BLOCK) - s0
        for ii in range(nb):
            i = s0 + ii
            et = e[i, 2]
            Z[0, ii] = omega_R[i]
            Z[1, ii] = v_R[i] * _sinc(et)
            Z[2, ii] = e[i, 1]
            Z[3, ii] = e[i, 0]
            ET[ii] = et
        for ii in range(nb):
            f = _it2_flags(Z[0, ii], Z[1, ii], Z[2, ii], Z[3, ii], P)
            if f:
                for j in range(4):
                    if f & (1 << j):
                        counts[b, j] += 1
                if f & 15:
                    counts[b, 4] += 1
                if f & 16:
                    counts[b, 5] += 1
        for j in range(4):
            _it2_grades_block(Z[j], nb, P[0, j], P[1, j], P[2, j], P[3, j], G[j])
        for c in range(6):
            ACC[c, :nb] = 0.0
        r = 0
        for b0 in range(2):
            for ii in range(nb):
                PL[0, ii] = wl * G[0, b0, ii]
                PU[0, ii] = m * G[0, 2 + b0, ii]
            for b1 in range(2):
                for ii in range(nb):
                    PL[1, ii] = PL[0, ii] * G[1, b1, ii]
                    PU[1, ii] = PU[0, ii] * G[1, 2 + b1, ii]
                for b2 in range(2):
                    for ii in range(nb):
                        PL[2, ii] = PL[1, ii] * G[2, b2, ii]
                        PU[2, ii] = PU[1, ii] * G[2, 2 + b2, ii]
                    for b3 in range(2):
                        _it2_accumulate(nb, PL[2], PU[2], G[3, b3], G[3, 2 + b3], F6, r, ACC)
                        r += 1
        for ii in range(nb):
            ex, ey, et = Z[3, ii], Z[2, ii], ET[ii]
            out[s0 + ii, 0] = -(ACC[0, ii] * ex + ACC[1, ii] * ey + ACC[2, ii] * et)
            out[s0 + ii, 1] = -(ACC[3, ii] * ex + ACC[4, ii] * ey + ACC[5, ii] * et)


@_jit(inline="always", error_model="numpy")
def _it2_grades_block(Z, nb, a0, iu, a1, il, G):
    """`_it2_norm` over a block: ``G[0..3, ii]`` = lower_lo, lower_hi, upper_lo, upper_hi."""
    for ii in range(nb):
        z = Z[ii]
        # min / max spelt as selects (the same values, NaN aside) so that the loop vectorises
        U = (z - a0) * iu
        U = U if U > 0.0 else 0.0
        U = U if U < 1.0 else 1.0
        L = (z - a1) * il
        L = L if L > 0.0 else 0.0
        L = L if L < 1.0 else 1.0
        L = L if L < U else U
        den_l = 1.0 - U + L
        ok = den_l > 0
        rl = 1.0 / (den_l if ok else 1.0)
        G[0, ii] = (1.0 - U) * rl if ok else 0.5
        G[1, ii] = L * rl if ok else 0.5
        ru = 1.0 / (1.0 - L + U)
        G[2, ii] = (1.0 - L) * ru
        G[3, ii] = U * ru


@_jit(inline="always", error_model="numpy")
def _it2_accumulate(nb, PL, PU, GL, GU, F6, r, ACC):
    f0, f1, f2, f3, f4, f5 = F6[r, 0], F6[r, 1], F6[r, 2], F6[r, 3], F6[r, 4], F6[r, 5]
    for ii in range(nb):
        k = PL[ii] * GL[ii] + PU[ii] * GU[ii]
        ACC[0, ii] += k * f0
        ACC[1, ii] += k * f1
        ACC[2, ii] += k * f2
        ACC[3, ii] += k * f3
        ACC[4, ii] += k * f4
        ACC[5, ii] += k * f5


@_jit()
def it2_single(ex, ey, et, vr, wr, P, F6, m):
    """One state from scalars: ``(u_B0, u_B1, flags)`` with the flags of `_it2_flags`."""
    u0, u1, z1 = _it2_gain(ex, ey, et, vr, wr, P, F6, m)
    return u0, u1, _it2_flags(wr, z1, ey, ex, P)
