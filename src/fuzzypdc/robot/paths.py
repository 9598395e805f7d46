"""Reference paths: Bezier curves, time laws and the reference signals of SPEC section 2.

A reference is a Bezier curve ``B(s)``, ``s in [0, 1]``, driven along by a time law ``s(t)``.
From them come the signals the tracking controllers need (SPEC section 2)::

    x_R, y_R = B(s)
    theta_R  = atan2(B'_y, B'_x)                      (unwrapped along the path)
    v_R      = |B'(s)| s_dot
    kappa    = (B'_x B''_y - B'_y B''_x) / |B'|^3
    omega_R  = kappa v_R

where ``'`` is the derivative in ``s``. Curves with ``B'(s) = 0`` somewhere (a cusp) have no
heading there and are refused with :class:`~fuzzypdc.errors.PathError`.

References
----------
.. [1] G. Farin, *Curves and Surfaces for CAGD*, 5th ed., Morgan Kaufmann, 2002 (Bernstein form,
   hodograph).
.. [2] K. G. Shin and N. D. McKay, "Minimum-time control of robotic manipulators with geometric
   path constraints", IEEE Trans. Automatic Control 30(6), 1985 (forward/backward pass).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, fields
from functools import cached_property
from types import MappingProxyType
from typing import NamedTuple

import numpy as np

from fuzzypdc._validation import as_array, check_finite, check_positive, check_shape
from fuzzypdc.errors import InvalidInputError, PathError

__all__ = [
    "BezierCurve",
    "sampled_extremes",
    "CurveBatch",
    "Slowest",
    "hodograph",
    "constant_rate",
    "reference_sample",
    "sample_times",
    "EndPoses",
    "TimeLaw",
    "TimeProfile",
    "TimeLawSample",
    "FixedDuration",
    "FastestTimeLaw",
    "Reference",
    "ReferenceSample",
    "PAPER_PATHS",
    "paper_path",
]

#: |B'| below this fraction of the hodograph's size counts as a cusp.
_CUSP_RTOL = 1e-6
#: Grid used to bracket minima of |B'|^2 and extremes of the reference signals.
_SEARCH_GRID = 4001
#: At most this many grid minima are refined per path.
_MAX_REFINE = 16
#: Golden-section steps of a refinement: the two-cell bracket of a 4001-point grid (5e-4)
#: shrinks by 0.618 each, to about 1e-16 in s.
_GOLDEN_ITERATIONS = 60
_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0
#: Grid of `CurveBatch.speed_lower_bound` (steps of 1/256 in s).
_BOUND_GRID = 257
#: Allowance for rounding in that bound, relative to the hodographs' size.
_BOUND_ROUNDING = 1e-12
#: Points of the dense unwrapped heading table.
_THETA_TABLE = 4097
#: Cells of the s grid on which the arc-length table is integrated (8-point Gauss per cell).
_ARC_CELLS = 1024
_GAUSS_NODES, _GAUSS_WEIGHTS = np.polynomial.legendre.leggauss(8)


# --------------------------------------------------------------------------------------------
# Bezier curve
# --------------------------------------------------------------------------------------------


class EndPoses(NamedTuple):
    """End poses of a cubic Bezier curve (SPEC section 2); unpacks into ``from_end_poses``.

    Attributes
    ----------
    start : ndarray, shape (2,)  [m]
    theta_i : float  [rad]
    d_i : float  [m]
    end : ndarray, shape (2,)  [m]
    theta_f : float  [rad]
    d_f : float  [m]
    """

    start: np.ndarray
    theta_i: float
    d_i: float
    end: np.ndarray
    theta_f: float
    d_f: float


def _control_points(value, *, batch: bool = False) -> np.ndarray:
    """A validated read-only copy of control points, ``(k + 1, 2)`` or ``(N, k + 1, 2)``.

    (Defined before the classes: `PAPER_PATHS` builds curves at import.)
    """
    shape = (None, None, 2) if batch else (None, 2)
    try:
        P = as_array("control_points", value, ndim=len(shape))
        check_finite("control_points", check_shape("control_points", P, shape))
    except InvalidInputError as exc:
        raise PathError(str(exc)) from None
    if P.shape[0] < 1 or P.shape[-2] < 2:
        expected = "(N, k + 1, 2) with N >= 1" if batch else "(k + 1, 2)"
        raise PathError(
            f"control_points: expected shape {expected} with degree k >= 1 but found "
            f"{P.shape}; give at least two control points per curve"
        )
    P = P.copy()
    P.flags.writeable = False
    return P


@dataclass(frozen=True, eq=False)
class BezierCurve:
    """A planar Bezier curve of any degree ``k >= 1`` in Bernstein form.

    ``B(s) = sum_i C(k, i) s^i (1 - s)^(k - i) P_i``, ``s in [0, 1]``, see [1]_.

    Parameters
    ----------
    control_points : array_like, shape (k + 1, 2)  [m]
        Control points ``P_0 .. P_k``, finite. Stored as a read-only float array.

    Raises
    ------
    PathError
        If ``control_points`` has the wrong shape or non-finite entries. Regularity (no cusp)
        is not checked here; call :meth:`check_regular` (``Reference`` does).

    Examples
    --------
    >>> curve = BezierCurve([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]])
    >>> curve.degree
    2
    >>> curve.evaluate(0.5)
    array([1. , 0.5])
    """

    control_points: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "control_points", _control_points(self.control_points))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, BezierCurve):
            return NotImplemented
        return np.array_equal(self.control_points, other.control_points)

    def __hash__(self) -> int:
        return hash(self.control_points.tobytes())

    # -- construction -------------------------------------------------------------------

    @classmethod
    def from_end_poses(
        cls,
        start: Sequence[float] | np.ndarray,
        theta_i: float,
        d_i: float,
        end: Sequence[float] | np.ndarray,
        theta_f: float,
        d_f: float,
    ) -> BezierCurve:
        """Build the cubic from its end poses (SPEC section 2).

        ``P1 = P0 + d_i (cos theta_i, sin theta_i)``, ``P2 = P3 - d_f (cos theta_f, sin theta_f)``.

        Parameters
        ----------
        start : array_like, shape (2,)  [m]
            Start point ``P0``.
        theta_i : float  [rad]
            Heading at the start.
        d_i : float  [m]
            Start handle length, ``> 0``.
        end : array_like, shape (2,)  [m]
            End point ``P3``.
        theta_f : float  [rad]
            Heading at the end.
        d_f : float  [m]
            End handle length, ``> 0``.

        Returns
        -------
        BezierCurve
            The cubic with control points ``P0, P1, P2, P3``.
        """
        try:
            P0 = check_finite("start", check_shape("start", as_array("start", start), (2,)))
            P3 = check_finite("end", check_shape("end", as_array("end", end), (2,)))
            th_i = float(check_finite("theta_i", as_array("theta_i", theta_i, ndim=0)))
            th_f = float(check_finite("theta_f", as_array("theta_f", theta_f, ndim=0)))
            di = check_positive("d_i", d_i)
            df = check_positive("d_f", d_f)
        except InvalidInputError as exc:
            raise PathError(str(exc)) from None
        P1 = P0 + di * np.array([math.cos(th_i), math.sin(th_i)])
        P2 = P3 - df * np.array([math.cos(th_f), math.sin(th_f)])
        return cls(np.stack([P0, P1, P2, P3]))

    def end_poses(self) -> EndPoses:
        """Return the end poses of a cubic, the inverse of :meth:`from_end_poses`.

        Returns
        -------
        EndPoses
            ``(start, theta_i, d_i, end, theta_f, d_f)``; angles in (-pi, pi] [rad].

        Raises
        ------
        PathError
            If the curve is not a cubic or a handle has zero length (the heading is undefined).
        """
        if self.degree != 3:
            raise PathError(
                f"end_poses: expected a cubic (4 control points) but found degree {self.degree}"
            )
        P0, P1, P2, P3 = self.control_points
        h_i, h_f = P1 - P0, P3 - P2
        d_i, d_f = float(np.hypot(*h_i)), float(np.hypot(*h_f))
        if d_i == 0.0 or d_f == 0.0:
            which = "P0 = P1" if d_i == 0.0 else "P2 = P3"
            raise PathError(f"end_poses: {which}, so the end heading is undefined; separate them")
        return EndPoses(
            P0.copy(),
            float(math.atan2(h_i[1], h_i[0])),
            d_i,
            P3.copy(),
            float(math.atan2(h_f[1], h_f[0])),
            d_f,
        )

    # -- evaluation ---------------------------------------------------------------------

    @property
    def degree(self) -> int:
        """Degree ``k`` of the curve (number of control points minus one)."""
        return self.control_points.shape[0] - 1

    def evaluate(self, s: float | np.ndarray) -> np.ndarray:
        """Point ``B(s)``.

        Parameters
        ----------
        s : float or array_like, any shape
            Curve parameter, normally in ``[0, 1]`` (outside it the polynomial is extrapolated).

        Returns
        -------
        ndarray, shape s.shape + (2,)  [m]
        """
        return self._batch.points(np.asarray(s, dtype=float)[..., None])[..., 0, :]

    def derivative(self, s: float | np.ndarray, order: int = 1) -> np.ndarray:
        """Exact ``order``-th derivative ``d^r B / ds^r`` through the hodograph.

        Parameters
        ----------
        s : float or array_like, any shape
            Curve parameter.
        order : int, optional
            Derivative order ``r >= 0``; ``r > degree`` gives zeros.

        Returns
        -------
        ndarray, shape s.shape + (2,)  [m]
        """
        if isinstance(order, bool) or not isinstance(order, int | np.integer) or order < 0:
            raise InvalidInputError(f"order: expected an integer >= 0 but found {order!r}")
        s = np.asarray(s, dtype=float)
        if order > self.degree:
            return np.zeros(s.shape + (2,))
        return self._batch.derivative(s[..., None], order)[..., 0, :]

    def hodograph_points(self, order: int = 1) -> np.ndarray:
        """Control points of the ``order``-th derivative curve.

        ``k! / (k - r)! * Delta^r P_i`` (forward differences), see [1]_.

        Returns
        -------
        ndarray, shape (k + 1 - order, 2)
        """
        return hodograph(self.control_points, order)

    def arc_length(self, *, n: int = 16, cells: int = 64) -> float:
        """Length ``int_0^1 |B'(s)| ds`` by composite Gauss-Legendre quadrature.

        Parameters
        ----------
        n : int, optional
            Gauss-Legendre points per cell.
        cells : int, optional
            Number of equal cells of ``[0, 1]``.

        Returns
        -------
        float  [m]
        """
        x, w = np.polynomial.legendre.leggauss(int(n))
        edges = np.linspace(0.0, 1.0, int(cells) + 1)
        half = 0.5 * np.diff(edges)
        s = (edges[:-1] + half)[:, None] + half[:, None] * x[None, :]
        speed = np.linalg.norm(self.derivative(s), axis=-1)
        return float(np.sum(half[:, None] * w[None, :] * speed))

    def curvature(self, s: float | np.ndarray) -> np.ndarray:
        """Signed curvature ``kappa = (B'_x B''_y - B'_y B''_x) / |B'|^3``  [1/m].

        Returns
        -------
        ndarray, shape s.shape
        """
        return _rates(self.derivative(s, 1), self.derivative(s, 2), 1.0)[2]

    def check_regular(self) -> None:
        """Refuse a curve with ``B'(s) = 0`` for some ``s in [0, 1]`` (a cusp).

        ``|B'|^2`` is minimised on a dense grid, the best local minima refined by golden-section
        search (`CurveBatch.slowest`). A minimum below ``1e-6`` times the size of the hodograph
        (its largest control point) counts as zero.

        Raises
        ------
        PathError
            Naming the parameter ``s`` of the cusp and the control points to move.
        """
        s_min, speed, scale, cusp = (x[0] for x in self._batch.slowest())
        if scale == 0.0:
            raise PathError(
                "control_points: all control points coincide, so the path is a single point; "
                "give distinct control points"
            )
        if cusp:
            raise PathError(
                f"control_points: B'(s) = 0 at s={s_min:.6g} (|B'| = {speed:.3g} m against a "
                f"hodograph size of {scale:.3g} m), so the heading theta_R is undefined there "
                f"(a cusp); {self._cusp_hint(s_min)}"
            )

    def _cusp_hint(self, s: float) -> str:
        P = self.control_points
        k = self.degree
        tol = _CUSP_RTOL * float(np.max(np.ptp(P, axis=0)) or 1.0)
        pairs = [f"P{i} = P{i + 1}" for i in range(k) if np.all(np.abs(P[i + 1] - P[i]) <= tol)]
        if pairs:
            return f"coincident control points {', '.join(pairs)}: move them apart"
        # The hodograph term k (P_{j+1} - P_j) with the largest Bernstein weight at s.
        j = int(np.argmax(list(_bernstein_terms(k - 1, float(s)))))
        return f"move P{j} or P{j + 1} (they dominate B'(s) there) or lengthen the handles"

    @cached_property
    def _batch(self) -> CurveBatch:
        """This curve as the batch of one that every evaluation goes through."""
        return CurveBatch(self.control_points[None])


# --------------------------------------------------------------------------------------------
# Time laws
# --------------------------------------------------------------------------------------------


class TimeLawSample(NamedTuple):
    """Curve parameter and its time derivatives, each of shape ``t.shape``.

    Attributes
    ----------
    s : ndarray  [-]
    s_dot : ndarray  [1/s]
    s_ddot : ndarray  [1/s^2]
    """

    s: np.ndarray
    s_dot: np.ndarray
    s_ddot: np.ndarray


class TimeProfile(ABC):
    """A time law bound to one curve.

    Contract:

    1. ``duration`` is finite and ``> 0`` [s]; ``s(0) = 0`` and ``s(duration) = 1``.
    2. ``evaluate(t)`` is vectorised over any shape of ``t`` and returns :class:`TimeLawSample`.
    3. ``t`` outside ``[0, duration]`` holds the end point: ``s = 0`` before the start and
       ``s = 1`` after the end, with ``s_dot = s_ddot = 0`` there (so ``v_R = omega_R = 0``).
    """

    @property
    @abstractmethod
    def duration(self) -> float:
        """Time to run the whole path [s]."""

    @abstractmethod
    def evaluate(self, t: np.ndarray) -> TimeLawSample:
        """``s(t), s_dot(t), s_ddot(t)`` for ``t`` of any shape [s]."""


class TimeLaw(ABC):
    """How a reference runs along a curve in time.

    A subclass implements ``bind(curve) -> TimeProfile``; the profile does the work for that
    curve (see :class:`TimeProfile` for its contract).
    """

    @abstractmethod
    def bind(self, curve: BezierCurve) -> TimeProfile:
        """Return the time profile of this law on ``curve``."""


@dataclass(frozen=True)
class FixedDuration(TimeLaw):
    """The paper's time law ``s = t / T`` (SPEC section 2, ``T = 1 s`` there).

    Parameters
    ----------
    duration : float, optional  [s]
        ``T > 0``. After ``T`` the reference holds its final pose with ``v_R = omega_R = 0``
        (and before 0 its start pose), see :class:`TimeProfile`.
    """

    duration: float = 1.0

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "duration", check_positive("duration", self.duration))
        except InvalidInputError as exc:
            raise PathError(str(exc)) from None

    def bind(self, curve: BezierCurve) -> TimeProfile:
        return _ConstantRateProfile(self.duration)


@dataclass(frozen=True, kw_only=True)
class FastestTimeLaw(TimeLaw):
    """The fastest time law within speed, turn-rate and acceleration limits.

    The curve is parameterised by arc length ``sigma in [0, L]`` on ``n_grid`` equal steps
    ``ds``. At each node the speed limit is ``v <= min(v_max, omega_max / |kappa|)``; a forward
    pass ``v_{k+1}^2 <= v_k^2 + 2 a_max ds`` and a backward pass ``v_k^2 <= v_{k+1}^2 + 2 a_max
    ds`` then give the largest admissible speed profile ``v(sigma)`` [2]_. Within each step the
    tangential acceleration is constant, so the time of a step is exactly
    ``dt = 2 ds / (v_k + v_{k+1})`` and ``v_R(t)`` is piecewise linear in time. The profile is the
    discrete form of the paper's integral ``t = int_0^1 |B'(eta)| / v(eta) d eta`` (SPEC
    section 2) with ``v`` the speed as a function of the curve parameter.

    Guarantees, with ``ds = L / (n_grid - 1)``:

    - ``v_R <= v_max`` everywhere and ``|dv_R/dt| <= a_max`` everywhere (exact up to rounding);
    - ``|omega_R| <= omega_max`` exactly at the nodes; between nodes ``kappa`` varies, so the
      excess is at most ``ds * max|d kappa / d sigma| * v`` (about ``1e-3`` relative for the
      paper's paths and ``n_grid = 4001``).

    ``a_max`` limits the tangential acceleration only, not the centripetal ``kappa v^2`` nor
    ``d omega_R / dt``. After the end the reference holds the final pose with
    ``v_R = omega_R = 0``.

    Parameters
    ----------
    v_max : float  [m/s]
        Speed limit, ``> 0``.
    omega_max : float  [rad/s]
        Turn-rate limit, ``> 0``.
    a_max : float  [m/s^2]
        Tangential acceleration limit, ``> 0``.
    v_start, v_end : float, optional  [m/s]
        Speed at the start and at the end, ``>= 0``.
    n_grid : int, optional
        Number of arc-length nodes, ``>= 3``.

    Raises
    ------
    PathError
        If a limit is not positive, or (on :meth:`bind`) ``v_start`` / ``v_end`` cannot be met.
    """

    v_max: float
    omega_max: float
    a_max: float
    v_start: float = 0.0
    v_end: float = 0.0
    n_grid: int = 4001

    def __post_init__(self) -> None:
        try:
            for name in ("v_max", "omega_max", "a_max"):
                object.__setattr__(self, name, check_positive(name, getattr(self, name)))
            for name in ("v_start", "v_end"):
                value = check_positive(name, getattr(self, name), allow_zero=True)
                object.__setattr__(self, name, value)
        except InvalidInputError as exc:
            raise PathError(str(exc)) from None
        n = self.n_grid
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 3:
            raise PathError(f"n_grid: expected an integer >= 3 but found {n!r}")
        object.__setattr__(self, "n_grid", int(n))

    def bind(self, curve: BezierCurve) -> TimeProfile:
        return _ArcLengthProfile(curve, self)


class _ConstantRateProfile(TimeProfile):
    def __init__(self, duration: float) -> None:
        self._T = duration

    @property
    def duration(self) -> float:
        return self._T

    def evaluate(self, t: np.ndarray) -> TimeLawSample:
        return constant_rate(t, self._T)


class _ArcLengthTable:
    """Cumulative arc length ``L(s)`` and its exact inverse ``s(sigma)`` by Newton steps."""

    def __init__(self, curve: BezierCurve, cells: int = _ARC_CELLS) -> None:
        self.curve = curve
        self.edges = np.linspace(0.0, 1.0, cells + 1)
        pieces = self._integral(self.edges[:-1], self.edges[1:])
        self.L = np.concatenate([[0.0], np.cumsum(pieces)])
        self.length = float(self.L[-1])

    def _speed(self, s: np.ndarray) -> np.ndarray:
        return np.linalg.norm(self.curve.derivative(s), axis=-1)

    def _integral(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        half = 0.5 * (b - a)
        nodes = (a + half)[..., None] + half[..., None] * _GAUSS_NODES
        return np.sum(half[..., None] * _GAUSS_WEIGHTS * self._speed(nodes), axis=-1)

    def length_at(self, s: np.ndarray) -> np.ndarray:
        j = np.clip(np.searchsorted(self.edges, s, side="right") - 1, 0, len(self.edges) - 2)
        return self.L[j] + self._integral(self.edges[j], s)

    def invert(self, sigma: np.ndarray) -> np.ndarray:
        sigma = np.clip(sigma, 0.0, self.length)
        s = np.interp(sigma, self.L, self.edges)
        for _ in range(4):
            s = np.clip(s - (self.length_at(s) - sigma) / self._speed(s), 0.0, 1.0)
        return s


class _ArcLengthProfile(TimeProfile):
    def __init__(self, curve: BezierCurve, law: FastestTimeLaw) -> None:
        self.curve = curve
        self.table = _ArcLengthTable(curve)
        n = law.n_grid
        self.sigma = np.linspace(0.0, self.table.length, n)
        self.ds = self.sigma[1] - self.sigma[0]
        self.s_nodes = self.table.invert(self.sigma)
        self.s_nodes[0], self.s_nodes[-1] = 0.0, 1.0
        kappa = curve.curvature(self.s_nodes)
        with np.errstate(divide="ignore"):
            v_lim = np.minimum(law.v_max, law.omega_max / np.abs(kappa))
        self.v_lim = v_lim
        self.v = _forward_backward(v_lim, law.v_start, law.v_end, law.a_max, self.ds)
        for name, want, got in (
            ("v_start", law.v_start, self.v[0]),
            ("v_end", law.v_end, self.v[-1]),
        ):
            if got < want * (1 - 1e-12):
                raise PathError(
                    f"{name}: expected a speed the path allows but {want:.6g} m/s cannot be "
                    f"met (at most {got:.6g} m/s within v_max, omega_max and a_max over a "
                    f"length of {self.table.length:.6g} m); lower it or raise a_max"
                )
        self.a = (self.v[1:] ** 2 - self.v[:-1] ** 2) / (2.0 * self.ds)
        dt = 2.0 * self.ds / (self.v[:-1] + self.v[1:])
        self.t_nodes = np.concatenate([[0.0], np.cumsum(dt)])

    @property
    def duration(self) -> float:
        return float(self.t_nodes[-1])

    def evaluate(self, t: np.ndarray) -> TimeLawSample:
        t = np.asarray(t, dtype=float)
        k = np.clip(np.searchsorted(self.t_nodes, t, side="right") - 1, 0, len(self.a) - 1)
        tau = np.clip(t, 0.0, self.duration) - self.t_nodes[k]
        v = self.v[k] + self.a[k] * tau
        sigma = self.sigma[k] + self.v[k] * tau + 0.5 * self.a[k] * tau**2
        s = self.table.invert(sigma)
        d1, d2 = self.curve.derivative(s, 1), self.curve.derivative(s, 2)
        speed = np.linalg.norm(d1, axis=-1)
        s_dot = v / speed
        # v = |B'| s_dot  =>  a = (B'.B''/|B'|) s_dot^2 + |B'| s_ddot
        s_ddot = (self.a[k] - np.sum(d1 * d2, axis=-1) / speed * s_dot**2) / speed
        moving = (t >= 0.0) & (t <= self.duration)
        s = np.where(t > self.duration, 1.0, np.where(t < 0.0, 0.0, s))
        return TimeLawSample(s, np.where(moving, s_dot, 0.0), np.where(moving, s_ddot, 0.0))


def _forward_backward(
    v_lim: np.ndarray, v_start: float, v_end: float, a_max: float, ds: float
) -> np.ndarray:
    v = np.array(v_lim, dtype=float)
    v[0] = min(v[0], v_start)
    v[-1] = min(v[-1], v_end)
    step = 2.0 * a_max * ds
    for k in range(len(v) - 1):
        v[k + 1] = min(v[k + 1], math.sqrt(v[k] ** 2 + step))
    for k in range(len(v) - 2, -1, -1):
        v[k] = min(v[k], math.sqrt(v[k + 1] ** 2 + step))
    return v


# --------------------------------------------------------------------------------------------
# Reference signals
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class ReferenceSample:
    """Reference signals at sample times (SPEC section 2).

    Every field has the shape of ``t`` for one path; :meth:`stack` puts ``N`` paths on a
    trailing axis, giving ``t.shape + (N,)``.

    Attributes
    ----------
    t : ndarray  [s]
    s : ndarray  [-]
        Curve parameter.
    x_R, y_R : ndarray  [m]
    theta_R : ndarray  [rad]
        Heading, unwrapped along the path.
    v_R : ndarray  [m/s]
    omega_R : ndarray  [rad/s]
    kappa : ndarray  [1/m]
        Signed curvature of the path at ``s`` (kept after the end, where ``v_R = 0``).
    """

    t: np.ndarray
    s: np.ndarray
    x_R: np.ndarray
    y_R: np.ndarray
    theta_R: np.ndarray
    v_R: np.ndarray
    omega_R: np.ndarray
    kappa: np.ndarray

    @property
    def shape(self) -> tuple[int, ...]:
        """Shape of every field."""
        return np.shape(self.t)

    def pose(self) -> np.ndarray:
        """Reference pose ``q_R = (x_R, y_R, theta_R)``.

        Returns
        -------
        ndarray, shape self.shape + (3,)
        """
        return np.stack([self.x_R, self.y_R, self.theta_R], axis=-1)

    def take(self, index: int | slice | np.ndarray) -> ReferenceSample:
        """Select along the leading (time) axis, e.g. one stage of a simulation."""
        return ReferenceSample(**{f.name: getattr(self, f.name)[index] for f in fields(self)})

    __getitem__ = take

    @staticmethod
    def stack(samples: Sequence[ReferenceSample]) -> ReferenceSample:
        """Put samples of ``N`` paths (same ``t`` shape) on a trailing axis."""
        return ReferenceSample(
            **{
                f.name: np.stack([getattr(r, f.name) for r in samples], axis=-1)
                for f in fields(ReferenceSample)
            }
        )


@dataclass(frozen=True, eq=False)
class Reference:
    """A reference trajectory: a regular curve and a time law (SPEC section 2).

    Parameters
    ----------
    curve : BezierCurve
        The path; checked with :meth:`BezierCurve.check_regular` here.
    time_law : TimeLaw, optional
        Defaults to the paper's ``FixedDuration(1.0)``.

    Raises
    ------
    PathError
        If the curve has a cusp or the time law cannot be met.
    """

    curve: BezierCurve
    time_law: TimeLaw = FixedDuration(1.0)
    _profile: TimeProfile = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.curve, BezierCurve):
            raise PathError(f"curve: expected a BezierCurve but found {type(self.curve).__name__}")
        if not isinstance(self.time_law, TimeLaw):
            raise PathError(
                f"time_law: expected a TimeLaw (FixedDuration or FastestTimeLaw) but found "
                f"{type(self.time_law).__name__}"
            )
        self.curve.check_regular()
        object.__setattr__(self, "_profile", self.time_law.bind(self.curve))

    @property
    def duration(self) -> float:
        """Time to run the path [s]."""
        return self._profile.duration

    @property
    def length(self) -> float:
        """Arc length of the path [m]."""
        return self.curve.arc_length()

    def heading(self, s: float | np.ndarray) -> np.ndarray:
        """Unwrapped heading ``theta_R(s)`` [rad], continuous from ``theta_R(0)`` in (-pi, pi]."""
        s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
        return self.curve._batch.heading(s[..., None])[..., 0]

    def progress(self, t: float | np.ndarray) -> TimeLawSample:
        """Curve parameter ``s(t)`` and its rates under the time law, shape ``t.shape``.

        Parameters
        ----------
        t : float or array_like, any shape  [s]

        Returns
        -------
        TimeLawSample
        """
        return self._profile.evaluate(sample_times(t))

    def sample(self, t: float | np.ndarray) -> ReferenceSample:
        """Reference signals at times ``t``.

        Parameters
        ----------
        t : float or array_like, shape (K,) or any shape  [s]
            Outside ``[0, duration]`` the reference holds its start or end pose with
            ``v_R = omega_R = 0``.

        Returns
        -------
        ReferenceSample
            Fields of shape ``t.shape``.
        """
        t = sample_times(t)
        law = self._profile.evaluate(t)
        one = self.curve._batch.sample(t[..., None], TimeLawSample(*(x[..., None] for x in law)))
        return ReferenceSample(**{f.name: getattr(one, f.name)[..., 0] for f in fields(one)})

    def premise_grid(self, n: int) -> ReferenceSample:
        """Reference sampled at ``n`` equally spaced times over ``[0, duration]``."""
        return self.sample(np.linspace(0.0, self.duration, int(n)))

    def summary(self) -> dict[str, float]:
        """Extremes of ``v_R`` and ``omega_R`` over ``[0, duration]``, as python floats.

        For ``FixedDuration`` the extremes are exact: dense grid, then golden-section refinement
        in ``s`` to about ``1e-13`` (`CurveBatch.rate_extremes`). For ``FastestTimeLaw`` they are
        read from the arc-length table (``v_R`` is piecewise linear in time, so its extremes are
        at the nodes).

        Returns
        -------
        dict
            ``v_R_min, v_R_max [m/s], omega_R_min, omega_R_max [rad/s], duration [s],
            length [m]``.
        """
        prof = self._profile
        if isinstance(prof, _ConstantRateProfile):
            ext = self.curve._batch.rate_extremes(np.array([prof.duration]))
            v_min, v_max = ext["v_R_min"][0], ext["v_R_max"][0]
            w_min, w_max = ext["omega_R_min"][0], ext["omega_R_max"][0]
        else:
            ref = self.sample(getattr(prof, "t_nodes", np.linspace(0, prof.duration, 20001)))
            # v_R is piecewise linear in time (its extremes are nodes), omega_R = kappa v_R is
            # not: it is widened so that the values between the nodes stay inside
            v_min, v_max = ref.v_R.min(), ref.v_R.max()
            w_min, w_max = sampled_extremes(ref.omega_R)
        return {
            "v_R_min": float(v_min),
            "v_R_max": float(v_max),
            "omega_R_min": float(w_min),
            "omega_R_max": float(w_max),
            "duration": float(self.duration),
            "length": float(self.length),
        }


def sampled_extremes(values) -> tuple[float, float]:
    """``(min, max)`` of a smooth signal from its samples, widened outwards.

    Between two neighbouring samples a smooth signal can pass its sampled extreme by about
    ``|f'| h / 2``; the range is widened on both sides by the largest change between
    neighbouring samples (about ``|f'| h``), twice that, so that a premise range built from it
    contains the values between the samples as well (a model built on a range that misses them
    is not exact there).

    Parameters
    ----------
    values : array_like, shape (N,)
        The signal on an increasing grid, ``N >= 2``.
    """
    x = np.asarray(values, dtype=float).ravel()
    pad = float(np.max(np.abs(np.diff(x)))) if x.size > 1 else 0.0
    return float(x.min()) - pad, float(x.max()) + pad


# --------------------------------------------------------------------------------------------
# The paper's paths
# --------------------------------------------------------------------------------------------

_P0, _P3 = (0.4, 0.7), (1.5, 0.7)

#: The paper's paths (a)-(d). All share ``P0 = (0.4, 0.7)`` and ``P3 = (1.5, 0.7)`` [m].
#:
#: - ``'a'``: the paper's path, ``theta_i = theta_f = -90 deg``, ``d_i = d_f = 1``:
#:   ``P1 = (0.4, -0.3)``, ``P2 = (1.5, 1.7)``, an S-bend (SPEC section 2).
#: - ``'b'``: a wide arc (a U-turn), ``P1 = (0.4, 1.7)``, ``P2 = (1.5, 1.7)``: heading +90 deg
#:   to -90 deg, one turn of pi without inflection.
#: - ``'c'``: a gentle curve, ``P1 = (0.8, 0.9)``, ``P2 = (1.1, 0.9)``: headings about +-27 deg,
#:   low curvature, near the straight chord.
#: - ``'d'``: the mirrored S-bend with half-length handles, ``P1 = (0.4, 1.2)``,
#:   ``P2 = (1.5, 0.2)`` (``theta_i = theta_f = +90 deg``, ``d_i = d_f = 0.5``): how the handle
#:   length moves the speed and turn-rate peaks against (a).
#:
#: The paper does not give the control points of (b)-(d); this set is this project's choice.
PAPER_PATHS: Mapping[str, BezierCurve] = MappingProxyType(
    {
        "a": BezierCurve([_P0, (0.4, -0.3), (1.5, 1.7), _P3]),
        "b": BezierCurve([_P0, (0.4, 1.7), (1.5, 1.7), _P3]),
        "c": BezierCurve([_P0, (0.8, 0.9), (1.1, 0.9), _P3]),
        "d": BezierCurve([_P0, (0.4, 1.2), (1.5, 0.2), _P3]),
    }
)


def paper_path(label: str) -> BezierCurve:
    """The paper's path ``'a'``..``'d'`` as a cubic (see :data:`PAPER_PATHS` for the choice).

    Parameters
    ----------
    label : {'a', 'b', 'c', 'd'}

    Returns
    -------
    BezierCurve
    """
    try:
        return PAPER_PATHS[str(label).lower()]
    except KeyError:
        raise PathError(
            f"label: expected one of {', '.join(map(repr, PAPER_PATHS))} but found {label!r}"
        ) from None


# --------------------------------------------------------------------------------------------
# The batched core: N curves evaluated together (one path is N = 1)
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class CurveBatch:
    """``N`` Bezier curves of one degree, evaluated together; the core of the reference signals.

    Every evaluation in this package goes through here: `BezierCurve.evaluate` and
    `BezierCurve.derivative` (``N = 1``), `Reference.sample` (``N = 1``),
    `fuzzypdc.robot.family.ReferenceFamily` and `fuzzypdc.study.points.PathBatch`. The curve
    parameter ``s`` carries the path on its last axis, shape ``(..., N)``; results have shape
    ``s.shape`` or ``s.shape + (2,)``.

    Parameters
    ----------
    control_points : array_like, shape (N, k + 1, 2)  [m]
        Control polygons, ``k >= 1``, finite. Stored read-only with the hodographs
        ``k (P_{i+1} - P_i)`` and ``k (k - 1) Delta^2 P_i`` [1]_.

    Raises
    ------
    PathError
        If ``control_points`` has the wrong shape or non-finite entries.

    Examples
    --------
    >>> arch, line = [[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]], [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]
    >>> batch = CurveBatch([arch, line])
    >>> batch.points(np.array([0.5, 0.5]))
    array([[1. , 0.5],
           [1. , 0. ]])
    """

    control_points: np.ndarray
    _hodographs: tuple[np.ndarray, np.ndarray] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        P = _control_points(self.control_points, batch=True)
        object.__setattr__(self, "control_points", P)
        object.__setattr__(self, "_hodographs", (hodograph(P, 1), hodograph(P, 2)))

    @classmethod
    def of(cls, curves: Sequence[BezierCurve]) -> CurveBatch:
        """The batch of ``curves``; lower degrees are raised to the highest (same curves) [1]_."""
        k = max(c.degree for c in curves)
        return cls(np.stack([_elevate(c.control_points, k) for c in curves]))

    @property
    def n_paths(self) -> int:
        """``N``."""
        return self.control_points.shape[0]

    @property
    def degree(self) -> int:
        """Degree ``k`` shared by the curves."""
        return self.control_points.shape[1] - 1

    def points(self, s: np.ndarray) -> np.ndarray:
        """``B(s)`` of every curve, ``s`` of shape ``(..., N)``; shape ``s.shape + (2,)`` [m]."""
        return _bezier(self.control_points, s)

    def derivative(self, s: np.ndarray, order: int = 1) -> np.ndarray:
        """``d^r B / ds^r`` of every curve through the hodograph; shape ``s.shape + (2,)``."""
        if order <= 2:
            Q = (self.control_points, *self._hodographs)[order]
        else:
            Q = hodograph(self.control_points, order)
        return _bezier(Q, s)

    @cached_property
    def theta_table(self) -> np.ndarray:
        """Unwrapped ``atan2(B'_y, B'_x)`` on 4097 equal steps of ``s``, shape (4097, N)."""
        s = np.broadcast_to(
            np.linspace(0.0, 1.0, _THETA_TABLE)[:, None], (_THETA_TABLE, self.n_paths)
        )
        d1 = self.derivative(s)
        return np.unwrap(np.arctan2(d1[..., 1], d1[..., 0]), axis=0)

    def heading(self, s: np.ndarray, d1: np.ndarray | None = None) -> np.ndarray:
        """Unwrapped heading ``theta_R(s)`` [rad] at ``s`` in ``[0, 1]`` of shape ``(..., N)``.

        ``atan2`` of ``B'(s)`` (``d1`` if already computed), moved by the multiple of ``2 pi``
        that puts it nearest the table value at the closest table point.
        """
        d1 = self.derivative(s) if d1 is None else d1
        return _unwrap_near(np.arctan2(d1[..., 1], d1[..., 0]), self._table_heading(s))

    def _table_heading(self, s: np.ndarray) -> np.ndarray:
        j = np.rint(s * (_THETA_TABLE - 1)).astype(int).reshape(-1, self.n_paths)
        return np.take_along_axis(self.theta_table, j, axis=0).reshape(s.shape)

    def sample(self, t: np.ndarray, law: TimeLawSample) -> ReferenceSample:
        """Reference signals of SPEC section 2 at times ``t`` under the time law ``law``.

        Parameters
        ----------
        t : ndarray, shape (..., N)  [s]
        law : TimeLawSample
            ``s`` [-] in ``[0, 1]`` and ``s_dot`` [1/s] of each path at ``t``, shape ``t.shape``.

        Returns
        -------
        ReferenceSample
            Fields of shape ``t.shape``.
        """
        s = law.s
        d1 = self.derivative(s, 1)
        return reference_sample(
            t,
            s,
            self.points(s),
            d1,
            self.derivative(s, 2),
            law.s_dot,
            theta_near=self._table_heading(s),
        )

    def rates(self, s: np.ndarray, durations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``v_R`` [m/s] and ``omega_R`` [rad/s] at ``s`` under ``s = t / T`` (``s_dot = 1 / T``).

        Parameters
        ----------
        s : ndarray, shape (..., N)
        durations : ndarray, shape (N,)  [s]
        """
        v_R, omega_R, _ = _rates_xy(*self._first_second(s), 1.0 / np.asarray(durations, float))
        return v_R, omega_R

    def _first_second(self, s: np.ndarray):
        """``B'_x, B'_y, B''_x, B''_y`` at ``s``: the values of `derivative` (orders 1, 2)."""
        s = np.asarray(s, dtype=float)
        u = 1.0 - s
        return (*_bezier_xy(self._hodographs[0], s, u), *_bezier_xy(self._hodographs[1], s, u))

    def rate_extremes(
        self,
        durations: np.ndarray,
        *,
        grid: int = _SEARCH_GRID,
        candidates: int = _MAX_REFINE,
        independent: bool = False,
    ) -> dict[str, np.ndarray]:
        """Extremes of ``v_R`` and ``omega_R`` over ``s in [0, 1]`` under ``s = t / T``.

        A grid of ``grid`` points in ``s``, then golden-section refinement of the best
        ``candidates`` grid minima of each path (to about 1e-13 in ``s``).

        Parameters
        ----------
        durations : ndarray, shape (N,)  [s]
        independent : bool
            Refine each path's own grid minima only, so that every path's result is exactly
            that of its batch of one (``CurveBatch(P[k:k+1])``, what `Reference.summary`
            computes). By default a path with fewer grid minima than another path of the batch
            also refines some of its other grid points (never a worse result).

        Returns
        -------
        dict
            ``v_R_min, v_R_max, omega_R_min, omega_R_max`` and ``s_v_R_min, ...`` (the ``s`` of
            each), each of shape (N,).
        """
        s_dot = 1.0 / np.asarray(durations, dtype=float)

        def v_R(s):  # needs no B'': the product of _rates, half the work
            return _speed(self.derivative(s)) * s_dot

        def omega_R(s):
            return _rates(self.derivative(s, 1), self.derivative(s, 2), s_dot)[1]

        s_grid = np.linspace(0.0, 1.0, grid)
        on_grid = self.rates(s_grid[:, None], 1 / s_dot)  # (grid, N): one s for every curve
        out = {}
        if independent:
            # every (quantity, path) lane is refined on its own, so the four extremes can share
            # the calls: B' and B'' once per step for v_R and omega_R together

            def both(s):
                v, w, _ = _rates_xy(*self._first_second(s), s_dot)
                return np.concatenate([v[:2], w[2:]])

            v_grid, w_grid = on_grid
            s, value = _batched_extreme(
                both,
                s_grid,
                np.stack([v_grid, v_grid, w_grid, w_grid]),
                (1.0, -1.0, 1.0, -1.0),
                candidates,
                independent=True,
            )
            for i, key in enumerate(("v_R_min", "v_R_max", "omega_R_min", "omega_R_max")):
                out[key], out[f"s_{key}"] = value[i], s[i]
            return out
        for key, f, values in (("v_R", v_R, on_grid[0]), ("omega_R", omega_R, on_grid[1])):
            # the minimum and the maximum are refined in the same calls of f
            s, value = _batched_extreme(
                f,
                s_grid,
                np.stack([values, values]),
                (1.0, -1.0),
                candidates,
                independent=independent,
            )
            for i, kind in enumerate(("min", "max")):
                out[f"{key}_{kind}"], out[f"s_{key}_{kind}"] = value[i], s[i]
        return out

    def speed_lower_bound(self, *, grid: int = _BOUND_GRID) -> np.ndarray:
        """A proven lower bound of ``min |B'(s)|`` over ``s in [0, 1]`` of each curve  [m].

        ``|B'|`` on ``grid`` equal steps ``h``, less ``h / 2`` times a bound of ``|B''|`` (the
        largest control point of the second hodograph: a Bezier curve lies in the convex hull
        of its control points), less a rounding allowance: every ``s`` is within ``h / 2`` of a
        grid point and ``|B'|`` changes by at most ``|B''|`` per unit of ``s``.  A curve whose
        bound exceeds ``1e-6`` times its hodograph's size is regular for `slowest` as well
        (its speed is a value of ``|B'|``), without the refinement.

        Returns
        -------
        ndarray, shape (N,)  [m]
            May be negative (nothing proven).
        """
        s_grid = np.linspace(0.0, 1.0, int(grid))
        speed = _speed(self.derivative(np.broadcast_to(s_grid[:, None], (grid, self.n_paths))))
        d2 = self._hodographs[1]
        d2_max = np.max(np.hypot(d2[..., 0], d2[..., 1]), axis=-1)
        scale = np.max(np.hypot(*np.moveaxis(self._hodographs[0], -1, 0)), axis=-1)
        slack = 0.5 / (grid - 1) * d2_max + _BOUND_ROUNDING * (scale + d2_max)
        return speed.min(axis=0) - slack

    def proven_regular(self) -> np.ndarray:
        """Curves that `speed_lower_bound` proves have no cusp, shape (N,) of bool.

        ``True`` means `slowest` (and `BezierCurve.check_regular`) finds no cusp either;
        ``False`` proves nothing (run `slowest`).
        """
        scale = np.max(np.hypot(*np.moveaxis(self._hodographs[0], -1, 0)), axis=-1)
        return self.speed_lower_bound() > _CUSP_RTOL * scale

    def slowest(self, *, independent: bool = False) -> Slowest:
        """Where each curve is slowest and whether it has a cusp there (``B'(s) = 0``).

        ``|B'|^2`` is minimised as in `rate_extremes`; a speed below ``1e-6`` times the size of
        the hodograph (its largest control point) counts as zero. ``independent=True``: each
        curve's result is exactly that of its batch of one (`BezierCurve.check_regular`), as
        in `rate_extremes`.

        Returns
        -------
        Slowest
        """

        def speed2(s):
            d1 = self.derivative(s)
            return np.sum(d1 * d1, axis=-1)

        s_grid = np.linspace(0.0, 1.0, _SEARCH_GRID)
        values = speed2(np.broadcast_to(s_grid[:, None], (_SEARCH_GRID, self.n_paths)))
        (s,), (f,) = _batched_extreme(
            speed2, s_grid, values[None], (1.0,), _MAX_REFINE, independent=independent
        )
        scale = np.max(np.hypot(*np.moveaxis(self._hodographs[0], -1, 0)), axis=-1)
        speed = np.sqrt(np.maximum(f, 0.0))
        return Slowest(s, speed, scale, speed <= _CUSP_RTOL * scale)


class Slowest(NamedTuple):
    """Slowest point of each curve of a `CurveBatch`, each field of shape (N,).

    Attributes
    ----------
    s : ndarray  [-]
        Curve parameter of the smallest ``|B'(s)|``.
    speed : ndarray  [m]
        That ``|B'(s)|``.
    scale : ndarray  [m]
        Size of the hodograph, its largest ``|k (P_{i+1} - P_i)|``.
    cusp : ndarray of bool
        ``speed <= 1e-6 scale``: the heading is undefined there.
    """

    s: np.ndarray
    speed: np.ndarray
    scale: np.ndarray
    cusp: np.ndarray


def reference_sample(t, s, xy, d1, d2, s_dot, *, theta_near) -> ReferenceSample:
    """Reference signals of SPEC section 2 from a path's point and derivatives.

    ``theta_R = atan2(d1)`` unwrapped to the ``2 pi`` branch nearest ``theta_near``,
    ``v_R = |d1| s_dot``, ``kappa = (d1 x d2) / |d1|^3``, ``omega_R = kappa v_R``. Bezier paths
    (`CurveBatch.sample`) and analytic ones (`fuzzypdc.robot.references`) both end here.

    Parameters
    ----------
    t, s : ndarray, any shape  [s], [-]
        Times and the path parameter there (stored as given).
    xy, d1, d2 : ndarray, shape t.shape + (2,)
        Point [m] and first and second derivatives in the path parameter.
    s_dot : ndarray, broadcasting with t
        Rate of the path parameter [1/s]; 0 where the reference holds still.
    theta_near : ndarray, shape t.shape  [rad]
        An unwrapped heading close to the true one (a table value nearby).

    Returns
    -------
    ReferenceSample
    """
    v_R, omega_R, kappa = _rates(d1, d2, s_dot)
    return ReferenceSample(
        t=t,
        s=s,
        x_R=xy[..., 0],
        y_R=xy[..., 1],
        theta_R=_unwrap_near(np.arctan2(d1[..., 1], d1[..., 0]), theta_near),
        v_R=v_R,
        omega_R=omega_R,
        kappa=kappa,
    )


def sample_times(t) -> np.ndarray:
    """Sample times as a finite float array, or `~fuzzypdc.errors.PathError` naming ``t``."""
    try:
        return check_finite("t", as_array("t", t))
    except InvalidInputError as exc:
        raise PathError(str(exc)) from None


def hodograph(control_points: np.ndarray, order: int = 1) -> np.ndarray:
    """Control points of the ``order``-th derivative curve, ``k! / (k - r)! Delta^r P_i`` [1]_.

    Parameters
    ----------
    control_points : ndarray, shape (..., k + 1, 2)
    order : int
        ``r >= 0``.

    Returns
    -------
    ndarray, shape (..., k + 1 - r, 2), or (..., 1, 2) zeros for ``r > k``
    """
    P = np.asarray(control_points, dtype=float)
    k = P.shape[-2] - 1
    if order > k:
        return np.zeros(P.shape[:-2] + (1, 2))
    return math.perm(k, order) * np.diff(P, n=order, axis=-2)


def constant_rate(t: np.ndarray, duration: float | np.ndarray) -> TimeLawSample:
    """The time law ``s = t / T`` (`FixedDuration`), held at the ends outside ``[0, T]``.

    Parameters
    ----------
    t : ndarray, any shape  [s]
    duration : float or ndarray broadcasting with ``t``  [s]
        ``T > 0`` (one per path on the last axis for a batch).

    Returns
    -------
    TimeLawSample
        Of the broadcast shape of ``t`` and ``duration``.
    """
    t = np.asarray(t, dtype=float)
    moving = (t >= 0.0) & (t <= duration)
    s = np.clip(t / duration, 0.0, 1.0)
    s_dot = np.where(moving, 1.0 / duration, 0.0)
    return TimeLawSample(s, s_dot, np.zeros_like(s))


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------


def _bernstein_terms(k: int, s: np.ndarray) -> Iterator[np.ndarray]:
    """The Bernstein polynomials ``C(k, i) s^i (1 - s)^(k - i)``, ``i = 0..k``, one at a time."""
    u = 1.0 - s
    for i in range(k + 1):
        yield math.comb(k, i) * s**i * u ** (k - i)


def _bezier(P: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Curves ``P (N, k + 1, 2)`` at ``s (..., N)`` in Bernstein form, shape ``s.shape + (2,)``.

    The sum runs over the control points, so every product is elementwise on the whole batch
    (several times faster than a product with a stacked basis array).
    """
    return np.stack(_bezier_xy(P, s), axis=-1)


def _bezier_xy(
    P: np.ndarray, s: np.ndarray, u: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """`_bezier` as its two coordinates, shape ``broadcast(s.shape, (N,))`` each.

    ``s`` may be of shape ``(..., 1)`` for one ``s`` shared by every curve: the Bernstein
    factors are then computed once per ``s`` (the same values as per curve).  ``u`` is
    ``1 - s`` if already computed.  Each coordinate is ``0 + b_0 P_0 + b_1 P_1 + ...`` in that
    order (the first sum as ``b_0 P_0 + 0``: addition commutes exactly).
    """
    s = np.asarray(s, dtype=float)
    x = y = None
    for i, b in enumerate(_bernstein_factors(P.shape[1] - 1, s, u)):
        if x is None:
            x = b * P[:, i, 0] + 0.0
            y = b * P[:, i, 1] + 0.0
        else:
            x += b * P[:, i, 0]
            y += b * P[:, i, 1]
    return x, y


def _bernstein_factors(k: int, s: np.ndarray, u: np.ndarray | None = None) -> Iterator[np.ndarray]:
    """The values of `_bernstein_terms` bit for bit, without its factors that are exactly 1.

    ``C(k, i) s^i (1 - s)^(k - i)`` is ``(C(k, i) s^i) (1 - s)^(k - i)``; ``C(k, 0) = C(k, k) =
    1``, ``s^0 = (1 - s)^0 = 1`` and a product by 1 is exact, so the end terms are
    ``(1 - s)^k`` and ``s^k`` and the others keep the same two products (``x^1 = x``).  ``u``
    is ``1 - s`` if already computed.
    """
    u = 1.0 - s if u is None else u
    for i in range(k + 1):
        if i == 0:
            yield u if k == 1 else u**k
        elif i == k:
            yield s if k == 1 else s**k
        else:
            yield math.comb(k, i) * _power(s, i) * _power(u, k - i)


def _power(a: np.ndarray, e: int) -> np.ndarray:
    """``a**e`` (``a`` itself for ``e = 1``: ``x**1 = x`` exactly)."""
    return a if e == 1 else a**e


def _elevate(P: np.ndarray, degree: int) -> np.ndarray:
    """Control points ``(k + 1, 2)`` of the same curve written at ``degree >= k`` [1]_."""
    while P.shape[0] - 1 < degree:
        n = P.shape[0]  # new degree k + 1 = n
        a = (np.arange(1, n) / n)[:, None]
        P = np.concatenate([P[:1], a * P[:-1] + (1.0 - a) * P[1:], P[-1:]])
    return P


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _rates(
    d1: np.ndarray, d2: np.ndarray, s_dot: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``v_R = |B'| s_dot``, ``omega_R = kappa v_R`` and ``kappa`` from ``B'``, ``B''`` (SPEC 2)."""
    speed = _speed(d1)
    kappa = _cross(d1, d2) / speed**3
    v_R = speed * s_dot
    return v_R, kappa * v_R, kappa


def _rates_xy(d1x, d1y, d2x, d2y, s_dot):
    """`_rates` from the coordinates of ``B'``, ``B''``, bit for bit: the sum over the last axis
    of two entries is their one addition, the cross product the same two products."""
    speed = np.sqrt(d1x * d1x + d1y * d1y)
    kappa = (d1x * d2y - d1y * d2x) / speed**3
    v_R = speed * s_dot
    return v_R, kappa * v_R, kappa


def _speed(d1: np.ndarray) -> np.ndarray:
    return np.sqrt(np.sum(d1 * d1, axis=-1))


def _unwrap_near(raw: np.ndarray, near: np.ndarray) -> np.ndarray:
    """``raw`` [rad] moved by the multiple of ``2 pi`` that brings it closest to ``near``."""
    return raw + 2.0 * np.pi * np.rint((near - raw) / (2.0 * np.pi))


def _batched_extreme(
    f: Callable[[np.ndarray], np.ndarray],
    s_grid: np.ndarray,
    on_grid: np.ndarray,
    signs: Sequence[float],
    candidates: int,
    *,
    independent: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Per-path global minima of ``sign * f`` over ``s in [0, 1]`` for ``Q`` quantities at once.

    Parameters
    ----------
    f : callable
        Maps ``s`` of shape ``(Q, M, N)`` to the ``Q`` quantities there, same shape (row ``q``
        of ``s`` is only used for quantity ``q``).
    s_grid : ndarray, shape (G,)
    on_grid : ndarray, shape (Q, G, N)
        ``f`` on the grid.
    signs : sequence of Q floats
        ``+1`` to minimise quantity ``q``, ``-1`` to maximise it.
    candidates : int
        At most this many grid minima (the ends included) per path and quantity are refined by
        golden-section search within their two grid cells.
    independent : bool
        Refine only each path's own grid minima (``min(candidates, its count)`` of them, the
        rest of the shared candidate axis repeats its best one), so that each path's result is
        bit for bit that of the same call on that path alone: the refinement is elementwise,
        a repeated candidate refines to the same point, and the first best entry wins.
        Otherwise a path with fewer grid minima than the batch's most also refines other grid
        points (the shared count), which is never worse.

    Returns
    -------
    s, value : ndarray, shape (Q, N)
        Never worse than the grid.
    """
    sign = np.asarray(signs, dtype=float)[:, None, None]
    n_q, grid, n_paths = on_grid.shape
    values = sign * on_grid
    edge = np.full((n_q, 1, n_paths), np.inf)
    padded = np.concatenate([edge, values, edge], axis=1)
    is_min = (values <= padded[:, :-2]) & (values <= padded[:, 2:])
    # no more candidates than the path with most grid minima has: one path is often one
    n_min = is_min.sum(axis=1)  # (Q, N)
    own = np.maximum(1, np.minimum(candidates, n_min))  # the count of a batch of one
    candidates = max(1, min(candidates, int(n_min.max())))
    cand = np.argsort(np.where(is_min, values, np.inf), axis=1)[:, :candidates]  # (Q, C, N)
    if independent:
        rank = np.arange(candidates)[None, :, None]
        cand = np.where(rank < own[:, None, :], cand, cand[:, :1])
    lo = s_grid[np.clip(cand - 1, 0, grid - 1)]
    hi = s_grid[np.clip(cand + 1, 0, grid - 1)]
    half = cand.shape[1]
    for _ in range(_GOLDEN_ITERATIONS):
        step = _GOLDEN * (hi - lo)
        c = hi - step
        d = lo + step
        f_cd = sign * f(np.concatenate([c, d], axis=1))
        f_c, f_d = f_cd[:, :half], f_cd[:, half:]
        left = f_c < f_d
        hi = np.where(left, d, hi)
        lo = np.where(left, lo, c)
    s_ref = 0.5 * (lo + hi)
    s_all = np.concatenate([s_ref, s_grid[cand]], axis=1)
    f_all = np.concatenate([sign * f(s_ref), np.take_along_axis(values, cand, axis=1)], axis=1)
    k = np.argmin(f_all, axis=1)[:, None]
    best_s = np.take_along_axis(s_all, k, axis=1)[:, 0]
    best_f = np.take_along_axis(f_all, k, axis=1)[:, 0]
    return best_s, sign[:, 0] * best_f
