"""Families of uncertain reference paths: uncertainty sets, sampling, batched signals (SPEC 7).

The interval type-2 design of SPEC section 7 takes its uncertainty from a family of cubic Bezier
paths described by their end poses (SPEC section 2),

    ``P1 = P0 + d_i (cos theta_i, sin theta_i)``,  ``P2 = P3 - d_f (cos theta_f, sin theta_f)``,

run with the paper's time law ``s = t / T``.  Each path is one vector of the nine parameters
`PARAMETERS` = ``(x_i, y_i, theta_i, d_i, x_f, y_f, theta_f, d_f, duration)``; a
`UncertaintySet` lets some of them range over intervals and keeps the others at the nominal path
(the paper's path (a) by default: ``P0 = (0.4, 0.7)``, ``P3 = (1.5, 0.7)``, ``theta_i = theta_f =
-90 deg``, ``d_i = d_f = 1``, ``T = 1 s``).  The set is sampled on a grid of ``N`` points per
uncertain parameter or at random (seeded), and a `ReferenceFamily` computes the reference signals
of every sampled path in one batched call, so that `fuzzypdc.robot.simulation.simulate` can run one
path per robot.

Grid reading.  SPEC section 7 writes the samples as ``x_j = x_1 + j (x_N - x_1) / N``; taken
literally with ``j = 0..N-1`` the last sample would miss the end point ``x_N``.  We read it as
``N`` equally spaced points that include both ends (``numpy.linspace(lo, hi, N)``), so the box's
corners, where the extremes of convex quantities such as ``max v_R`` sit, are always sampled.

Extremes.  Per path, ``v_R = |B'(s)| / T`` and ``omega_R = (B' x B'') / (|B'|^2 T)`` are
minimised and maximised on a dense grid in ``s`` and the best candidates refined by golden-section
search (to about 1e-12 in ``s``).  Over the continuous set (not just the sampled paths) the
family's outer extremes are refined further by bounded local optimisation over ``(s, uncertain
parameters)`` from the best sampled point (`UncertaintySet.outer_extremes`); this is a local
refinement, not a global proof, and the robustness study checks every simulated path against the
bounds it certifies.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
from scipy.optimize import minimize

from fuzzypdc._validation import (
    as_array,
    check_count,
    check_finite,
    check_positive,
    check_seed,
    check_shape,
)
from fuzzypdc.errors import InvalidInputError, PathError
from fuzzypdc.robot.paths import (
    BezierCurve,
    CurveBatch,
    FixedDuration,
    Reference,
    ReferenceSample,
    constant_rate,
    paper_path,
    sample_times,
)
from fuzzypdc.robot.tracking import ERROR_BOX, PREMISE_NAMES, check_box, pad_range, z2_range

__all__ = [
    "PARAMETERS",
    "PARAMETER_UNITS",
    "NOMINAL",
    "PAPER_FAMILIES",
    "nominal_parameters",
    "UncertaintySet",
    "ReferenceFamily",
    "PathExtremes",
    "PremiseRanges",
    "Envelope",
    "control_points_from_parameters",
]

#: The nine parameters of a cubic path with the paper's time law, in this order.
PARAMETERS = ("x_i", "y_i", "theta_i", "d_i", "x_f", "y_f", "theta_f", "d_f", "duration")
#: Unit of each parameter (angles in radians inside the code).
PARAMETER_UNITS = MappingProxyType(
    {
        "x_i": "m",
        "y_i": "m",
        "theta_i": "rad",
        "d_i": "m",
        "x_f": "m",
        "y_f": "m",
        "theta_f": "rad",
        "d_f": "m",
        "duration": "s",
    }
)
_POSITIVE = ("d_i", "d_f", "duration")
_INDEX = {name: k for k, name in enumerate(PARAMETERS)}

#: Points of the s grid on which per-path extremes are bracketed (coarser than one path's 4001:
#: a family has many paths, and the refinement recovers the digits).
_EXTREME_GRID = 2049
#: Grid candidates refined per path and per extreme.
_N_CANDIDATES = 3


def nominal_parameters(curve: BezierCurve | None = None, *, duration: float = 1.0) -> dict:
    """The nine parameters of a cubic path, by default the paper's path (a).

    Parameters
    ----------
    curve : BezierCurve, optional
        A cubic; default `fuzzypdc.robot.paths.paper_path` ``('a')``.
    duration : float  [s]
        ``T`` of the time law ``s = t / T``.

    Returns
    -------
    dict
        ``{name: value}`` for every name of `PARAMETERS`, angles in radians.
    """
    curve = paper_path("a") if curve is None else curve
    start, theta_i, d_i, end, theta_f, d_f = curve.end_poses()
    return {
        "x_i": float(start[0]),
        "y_i": float(start[1]),
        "theta_i": float(theta_i),
        "d_i": float(d_i),
        "x_f": float(end[0]),
        "y_f": float(end[1]),
        "theta_f": float(theta_f),
        "d_f": float(d_f),
        "duration": check_positive("duration", duration),
    }


#: Parameters of the paper's path (a) with ``T = 1 s``.
NOMINAL = MappingProxyType(nominal_parameters())


@dataclass(frozen=True)
class UncertaintySet:
    """Intervals for some path parameters around a nominal path (SPEC section 7).

    Parameters
    ----------
    intervals : mapping of str to (float, float)
        ``{name: (low, high)}`` for the uncertain parameters, names from `PARAMETERS`, units of
        `PARAMETER_UNITS` (radians for angles); ``low <= high``.
    nominal : mapping of str to float, optional, keyword-only
        Values of the parameters that do not vary (default `NOMINAL`, the paper's path (a));
        a partial mapping overrides those entries only.
    label : str, optional, keyword-only
        Short name used in reports and figures.

    Raises
    ------
    InvalidInputError
        Unknown parameter name, ``low > high``, a non-finite bound, or a handle length or
        duration interval that is not ``> 0``.

    Examples
    --------
    >>> box = UncertaintySet({"x_i": (0.8, 1.1), "y_i": (0.6, 0.8)}, label="start point")
    >>> box.grid(5).shape
    (25, 9)
    """

    intervals: Mapping[str, tuple[float, float]]
    nominal: Mapping[str, float] = field(default_factory=lambda: dict(NOMINAL), kw_only=True)
    label: str = field(default="family", kw_only=True)

    def __post_init__(self):
        if not isinstance(self.intervals, Mapping) or not self.intervals:
            raise InvalidInputError(
                "intervals: expected a non-empty mapping {parameter: (low, high)} but found "
                f"{self.intervals!r}"
            )
        nominal = dict(NOMINAL)
        for name, value in dict(self.nominal).items():
            _check_name("nominal", name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
                raise InvalidInputError(
                    f"nominal[{name!r}]: expected a number [{PARAMETER_UNITS[name]}] but found "
                    f"{value!r}"
                )
            if not math.isfinite(float(value)):
                raise InvalidInputError(
                    f"nominal[{name!r}]: expected a finite number [{PARAMETER_UNITS[name]}] but "
                    f"found {value!r}"
                )
            nominal[name] = float(value)
        clean = {}
        for name in PARAMETERS:
            if name not in self.intervals:
                continue
            try:
                pair = tuple(self.intervals[name])
                if any(isinstance(v, (bool, np.bool_, str)) for v in pair):
                    raise TypeError("not numbers")
                lo, hi = (float(v) for v in pair)
            except (TypeError, ValueError) as exc:
                raise InvalidInputError(
                    f"intervals[{name!r}]: expected (low, high) numbers but found "
                    f"{self.intervals[name]!r}"
                ) from exc
            if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
                raise InvalidInputError(
                    f"intervals[{name!r}]: expected finite low <= high but found ({lo}, {hi})"
                )
            if name in _POSITIVE and lo <= 0:
                raise InvalidInputError(
                    f"intervals[{name!r}]: expected a positive interval [{PARAMETER_UNITS[name]}] "
                    f"but found ({lo}, {hi})"
                )
            clean[name] = (lo, hi)
        for name in self.intervals:
            _check_name("intervals", name)
        for name in _POSITIVE:
            check_positive(f"nominal[{name!r}]", nominal[name])
        object.__setattr__(self, "intervals", MappingProxyType(clean))
        object.__setattr__(self, "nominal", MappingProxyType(nominal))
        object.__setattr__(self, "label", str(self.label))

    # -- description -----------------------------------------------------------------------
    @property
    def names(self) -> tuple[str, ...]:
        """Uncertain parameters, in the order of `PARAMETERS`."""
        return tuple(self.intervals)

    @property
    def low(self) -> np.ndarray:
        """Low bounds of the uncertain parameters, shape (k,)."""
        return np.array([self.intervals[n][0] for n in self.names])

    @property
    def high(self) -> np.ndarray:
        """High bounds of the uncertain parameters, shape (k,)."""
        return np.array([self.intervals[n][1] for n in self.names])

    @property
    def centre(self) -> np.ndarray:
        """All nine parameters with the uncertain ones at the centre of their interval."""
        p = self.nominal_vector()
        p[[_INDEX[n] for n in self.names]] = 0.5 * (self.low + self.high)
        return p

    def nominal_vector(self) -> np.ndarray:
        """The nominal path's nine parameters, shape (9,)."""
        return np.array([self.nominal[n] for n in PARAMETERS])

    def scaled(self, factor: float) -> UncertaintySet:
        """The set with every interval scaled by ``factor`` about its centre.

        Parameters
        ----------
        factor : float
            ``>= 0``; 0 collapses the set to its centre, 1 returns the same set.
        """
        f = check_positive("factor", factor, allow_zero=True)
        out = {}
        for name, (lo, hi) in self.intervals.items():
            c, h = 0.5 * (lo + hi), 0.5 * (hi - lo) * f
            out[name] = (c - h, c + h)
        return UncertaintySet(out, nominal=self.nominal, label=f"{self.label} x{f:g}")

    def to_dict(self) -> dict:
        """JSON-friendly description (units of `PARAMETER_UNITS`)."""
        return {
            "label": self.label,
            "intervals": {n: list(v) for n, v in self.intervals.items()},
            "units": {n: PARAMETER_UNITS[n] for n in self.names},
            "nominal": dict(self.nominal),
        }

    # -- sampling --------------------------------------------------------------------------
    def grid(self, n: int) -> np.ndarray:
        """Full grid with ``n`` points per uncertain parameter (both ends included).

        Parameters
        ----------
        n : int
            ``>= 1`` (1 gives the centre).

        Returns
        -------
        numpy.ndarray, shape (n**k, 9)
            One row of `PARAMETERS` per path; the last uncertain parameter varies fastest.
        """
        n = _check_count("n", n)
        axes = [
            np.linspace(lo, hi, n) if n > 1 else np.array([0.5 * (lo + hi)])
            for lo, hi in self.intervals.values()
        ]
        mesh = np.meshgrid(*axes, indexing="ij")
        out = np.tile(self.nominal_vector(), (mesh[0].size, 1))
        for name, values in zip(self.names, mesh):
            out[:, _INDEX[name]] = values.ravel()
        return out

    def random(self, n: int, *, seed: int | None = 0) -> np.ndarray:
        """``n`` paths drawn uniformly from the box of uncertain parameters (seeded).

        Returns
        -------
        numpy.ndarray, shape (n, 9)
        """
        n = _check_count("n", n)
        rng = np.random.default_rng(check_seed("seed", seed))
        out = np.tile(self.nominal_vector(), (n, 1))
        u = rng.uniform(size=(n, len(self.names)))
        out[:, [_INDEX[k] for k in self.names]] = self.low + u * (self.high - self.low)
        return out

    def family(self, *, n_grid: int | None = None, n_random: int | None = None, seed=0):
        """The `ReferenceFamily` of a grid (``n_grid``) or a random sample (``n_random``)."""
        if (n_grid is None) == (n_random is None):
            raise InvalidInputError("family: give exactly one of n_grid or n_random")
        params = self.grid(n_grid) if n_grid is not None else self.random(n_random, seed=seed)
        return ReferenceFamily(params, label=self.label)

    # -- extremes over the continuous set --------------------------------------------------
    def outer_extremes(self, *, n_grid: int = 5, refine: bool = True) -> dict:
        """Extremes of ``v_R`` and ``omega_R`` over the family, refined over the continuum.

        The grid family gives per-path extremes; the four outer ones (``min/max v_R``,
        ``min/max omega_R``) are then refined by L-BFGS-B over ``(s, uncertain parameters)``
        within ``[0, 1]`` times the box, started from the best sampled path and its ``s``.

        Returns
        -------
        dict
            ``v_R_min, v_R_max, omega_R_min, omega_R_max`` (floats) and ``refined_gain``, how
            much each moved beyond the grid value (``>= 0``).
        """
        fam = self.family(n_grid=n_grid)
        ext = fam.extremes()
        out = {
            "v_R_min": float(ext.v_R_min.min()),
            "v_R_max": float(ext.v_R_max.max()),
            "omega_R_min": float(ext.omega_R_min.min()),
            "omega_R_max": float(ext.omega_R_max.max()),
        }
        gain = dict.fromkeys(out, 0.0)
        if refine:
            idx = [_INDEX[n] for n in self.names]
            bounds = [(0.0, 1.0)] + list(zip(self.low, self.high))
            for key, values, s_at, sign in (
                ("v_R_min", ext.v_R_min, ext.s_v_R_min, 1.0),
                ("v_R_max", ext.v_R_max, ext.s_v_R_max, -1.0),
                ("omega_R_min", ext.omega_R_min, ext.s_omega_R_min, 1.0),
                ("omega_R_max", ext.omega_R_max, ext.s_omega_R_max, -1.0),
            ):
                k = int(np.argmin(sign * values))
                x0 = np.concatenate([[s_at[k]], fam.parameters[k, idx]])
                base = fam.parameters[k].copy()
                which = "v" if key.startswith("v_R") else "omega"

                def f(x, base=base, which=which, sign=sign):
                    p = base.copy()
                    p[idx] = x[1:]
                    return sign * _signal_at(p, x[0], which)

                res = minimize(f, x0, method="L-BFGS-B", bounds=bounds)
                if np.isfinite(res.fun) and res.fun < sign * out[key]:
                    new = float(sign * res.fun)
                    gain[key] = abs(new - out[key])
                    out[key] = new
        out["refined_gain"] = gain
        return out


def _check_name(where: str, name) -> None:
    if name not in _INDEX:
        raise InvalidInputError(
            f"{where}: unknown path parameter {name!r}; accepted: {', '.join(PARAMETERS)}"
        )


def _check_count(name: str, n) -> int:
    return check_count(name, n)


#: The paper's uncertainty families (SPEC section 7), angles in radians.
PAPER_FAMILIES = MappingProxyType(
    {
        "start_point": UncertaintySet(
            {"x_i": (0.8, 1.1), "y_i": (0.6, 0.8)}, label="start point [0.8, 1.1] x [0.6, 0.8] m"
        ),
        "start_point_wide": UncertaintySet(
            {"x_i": (0.7, 1.5), "y_i": (0.5, 0.9)}, label="start point [0.7, 1.5] x [0.5, 0.9] m"
        ),
        "headings": UncertaintySet(
            {"theta_i": (np.pi / 4, np.pi / 3), "theta_f": (np.pi / 4, np.pi / 3)},
            label="theta_i, theta_f in [pi/4, pi/3]",
        ),
        "handles": UncertaintySet(
            {"d_i": (1.0, 10.0), "d_f": (1.0, 10.0)}, label="d_i, d_f in [1, 10] m"
        ),
    }
)


def control_points_from_parameters(params) -> np.ndarray:
    """Cubic control points of each parameter row (SPEC section 2).

    Parameters
    ----------
    params : array_like, shape (9,) or (N, 9)
        Rows of `PARAMETERS`.

    Returns
    -------
    numpy.ndarray, shape (4, 2) or (N, 4, 2)  [m]
    """
    p = as_array("params", params, ndim=(1, 2))
    single = p.ndim == 1
    p = np.atleast_2d(p)
    check_finite("params", check_shape("params", p, (None, len(PARAMETERS))))
    P0 = p[:, [0, 1]]
    P3 = p[:, [4, 5]]
    P1 = P0 + p[:, [3]] * np.stack([np.cos(p[:, 2]), np.sin(p[:, 2])], axis=-1)
    P2 = P3 - p[:, [7]] * np.stack([np.cos(p[:, 6]), np.sin(p[:, 6])], axis=-1)
    out = np.stack([P0, P1, P2, P3], axis=1)
    return out[0] if single else out


@dataclass(frozen=True)
class PathExtremes:
    """Exact extremes of ``v_R`` [m/s] and ``omega_R`` [rad/s] of each path, shape (N,).

    ``s_*`` give the curve parameter where each extreme is attained.
    """

    v_R_min: np.ndarray
    v_R_max: np.ndarray
    omega_R_min: np.ndarray
    omega_R_max: np.ndarray
    s_v_R_min: np.ndarray
    s_v_R_max: np.ndarray
    s_omega_R_min: np.ndarray
    s_omega_R_max: np.ndarray


@dataclass(frozen=True)
class PremiseRanges:
    """Per-path ranges ``[a_p, b_p]`` of the moving premises ``z_1 = omega_R``, ``z_2``.

    Attributes
    ----------
    names : tuple of str
        ``("omega_R", "v_R sinc(e_theta)")``.
    low, high : numpy.ndarray, shape (N, 2)
        ``a_p`` and ``b_p`` for every path ``p`` and premise, as `fuzzypdc.robot.tracking` computes
        them for one path: ``z_2 in [min v_R sinc(b_theta), max v_R]`` for a forward path.
    box : numpy.ndarray, shape (3,)
        The error box ``(b_x, b_y, b_theta)`` used for ``z_2``.
    """

    names: tuple[str, ...]
    low: np.ndarray
    high: np.ndarray
    box: np.ndarray

    @property
    def n_paths(self) -> int:
        """``N``."""
        return self.low.shape[0]

    def bounds(self) -> dict:
        """``a_min, a_max, b_min, b_max`` per premise, each of shape (2,) (SPEC section 7)."""
        return {
            "a_min": self.low.min(axis=0),
            "a_max": self.low.max(axis=0),
            "b_min": self.high.min(axis=0),
            "b_max": self.high.max(axis=0),
        }


@dataclass(frozen=True)
class Envelope:
    """Pointwise envelope of the reference signals over a family, fields of shape (K,)."""

    t: np.ndarray
    v_R_min: np.ndarray
    v_R_max: np.ndarray
    omega_R_min: np.ndarray
    omega_R_max: np.ndarray
    v_R_nominal: np.ndarray | None = None
    omega_R_nominal: np.ndarray | None = None

    def to_dict(self) -> dict:
        """Extremes of the envelope (JSON-friendly)."""
        return {
            "v_R_min": float(self.v_R_min.min()),
            "v_R_max": float(self.v_R_max.max()),
            "omega_R_min": float(self.omega_R_min.min()),
            "omega_R_max": float(self.omega_R_max.max()),
            "max_width_v_R": float((self.v_R_max - self.v_R_min).max()),
            "max_width_omega_R": float((self.omega_R_max - self.omega_R_min).max()),
        }


@dataclass(frozen=True, eq=False)
class ReferenceFamily:
    """``N`` cubic reference paths with the time law ``s = t / T``, evaluated together.

    Parameters
    ----------
    parameters : array_like, shape (N, 9)
        One row of `PARAMETERS` per path (for example `UncertaintySet.grid`).
    label : str, optional, keyword-only

    Raises
    ------
    PathError
        If a path has a cusp (``B'(s) = 0``), naming the path and its parameters, or a
        non-positive handle length or duration.

    Notes
    -----
    `sample` returns a `fuzzypdc.robot.paths.ReferenceSample` whose fields have shape
    ``t.shape + (N,)``, the batched form that
    `fuzzypdc.robot.simulation.simulate` accepts (one path per
    robot).  Paths shorter than `duration` hold their end pose with ``v_R = omega_R = 0``
    afterwards, as `fuzzypdc.robot.paths.Reference` does.
    """

    parameters: np.ndarray
    label: str = field(default="family", kw_only=True)

    def __post_init__(self):
        p = as_array("parameters", self.parameters, ndim=(1, 2))
        p = np.atleast_2d(p).copy()
        check_finite("parameters", check_shape("parameters", p, (None, len(PARAMETERS))))
        if p.shape[0] < 1:
            raise InvalidInputError("parameters: expected at least one path but found none")
        for name in _POSITIVE:
            col = p[:, _INDEX[name]]
            if (col <= 0).any():
                k = int(np.argmax(col <= 0))
                raise PathError(
                    f"parameters[{k}]: {name} must be > 0 [{PARAMETER_UNITS[name]}] but is "
                    f"{col[k]!r}"
                )
        p.setflags(write=False)
        object.__setattr__(self, "parameters", p)
        P = control_points_from_parameters(p)
        P.setflags(write=False)
        object.__setattr__(self, "control_points", P)
        T = p[:, _INDEX["duration"]].copy()
        T.setflags(write=False)
        object.__setattr__(self, "durations", T)
        object.__setattr__(self, "_batch", CurveBatch(P))
        self._check_regular()

    # -- construction ----------------------------------------------------------------------
    @classmethod
    def from_curves(cls, curves: Sequence[BezierCurve], *, durations=1.0, label="family"):
        """Family of given cubic curves (each `BezierCurve.end_poses` gives its parameters)."""
        T = np.broadcast_to(np.asarray(durations, dtype=float), (len(curves),))
        rows = [
            [nominal_parameters(c, duration=float(t))[n] for n in PARAMETERS]
            for c, t in zip(curves, T)
        ]
        return cls(np.array(rows), label=label)

    def take(self, index) -> ReferenceFamily:
        """Sub-family of the paths ``index`` (an int array or a slice)."""
        return ReferenceFamily(self.parameters[index], label=self.label)

    def repeat(self, k: int) -> ReferenceFamily:
        """Each path ``k`` times in a row (path ``p`` becomes paths ``p k .. p k + k - 1``)."""
        return ReferenceFamily(
            np.repeat(self.parameters, _check_count("k", k), axis=0), label=self.label
        )

    def reference(self, k: int) -> Reference:
        """Path ``k`` as a single `fuzzypdc.robot.paths.Reference`."""
        return Reference(
            BezierCurve(self.control_points[k]), FixedDuration(float(self.durations[k]))
        )

    # -- sizes -----------------------------------------------------------------------------
    @property
    def n_paths(self) -> int:
        """``N``."""
        return self.parameters.shape[0]

    @property
    def duration(self) -> float:
        """Longest duration of the family [s] (the simulation horizon)."""
        return float(self.durations.max())

    # -- signals ---------------------------------------------------------------------------
    def sample(self, t) -> ReferenceSample:
        """Reference signals of every path at times ``t`` (SPEC section 2).

        Parameters
        ----------
        t : float or array_like, shape (K,) (any shape)  [s]

        Returns
        -------
        ReferenceSample
            Fields of shape ``t.shape + (N,)``.
        """
        tt = sample_times(t)[..., None]
        law = constant_rate(tt, self.durations)
        return self._batch.sample(np.broadcast_to(tt, law.s.shape).copy(), law)

    def envelope(self, t=None, *, n: int = 801) -> Envelope:
        """Pointwise min and max of ``v_R(t)`` and ``omega_R(t)`` over the family.

        Parameters
        ----------
        t : array_like, shape (K,), optional  [s]
            Default ``n`` points over ``[0, duration]``.
        """
        t = np.linspace(0.0, self.duration, int(n)) if t is None else as_array("t", t, ndim=1)
        ref = self.sample(t)
        return Envelope(
            t=t,
            v_R_min=ref.v_R.min(axis=-1),
            v_R_max=ref.v_R.max(axis=-1),
            omega_R_min=ref.omega_R.min(axis=-1),
            omega_R_max=ref.omega_R.max(axis=-1),
        )

    def extremes(self) -> PathExtremes:
        """Exact extremes of ``v_R`` and ``omega_R`` over ``[0, T]`` for every path.

        Dense grid in ``s`` (``2049`` points), then golden-section refinement of the best
        ``3`` grid candidates of each path (about 1e-12 in ``s``).
        """
        ext = self._batch.rate_extremes(
            self.durations, grid=_EXTREME_GRID, candidates=_N_CANDIDATES
        )
        return PathExtremes(**ext)

    def premise_ranges(self, *, box=ERROR_BOX, extremes: PathExtremes | None = None):
        """Per-path ranges of the premises ``omega_R`` and ``v_R sinc(e_theta)``.

        Parameters
        ----------
        box : sequence of 3 floats  [m, m, rad]
            Error box ``(b_x, b_y, b_theta)``; only ``b_theta`` enters ``z_2``.
        extremes : PathExtremes, optional
            Reuse extremes already computed.

        Returns
        -------
        PremiseRanges
        """
        box = check_box(box)
        ext = self.extremes() if extremes is None else extremes
        z2_low, z2_high = z2_range(ext.v_R_min, ext.v_R_max, box=box)
        low = np.stack([ext.omega_R_min, z2_low], axis=-1)
        high = np.stack([ext.omega_R_max, z2_high], axis=-1)
        low, high = pad_range(low, high)
        return PremiseRanges(names=PREMISE_NAMES[:2], low=low, high=high, box=box)

    # -- private ---------------------------------------------------------------------------
    def _check_regular(self) -> None:
        slow = self._batch.slowest()
        if slow.cusp.any():
            k = int(np.argmax(slow.cusp))
            sk = float(slow.s[k])
            vals = ", ".join(f"{n}={v:.6g}" for n, v in zip(PARAMETERS, self.parameters[k]))
            raise PathError(
                f"family {self.label!r}: path {k} ({vals}) has B'(s) = 0 near s={sk:.4g} (a "
                "cusp), so its heading is undefined there; narrow the uncertainty intervals so "
                "that no path of the family has a cusp"
            )


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------


def _signal_at(p: np.ndarray, s: float, which: str) -> float:
    """``v_R`` or ``omega_R`` of one parameter row at curve parameter ``s``."""
    batch = CurveBatch(control_points_from_parameters(p)[None])
    s = np.array([np.clip(s, 0.0, 1.0)])
    with np.errstate(divide="ignore", invalid="ignore"):  # a cusp: nan, never kept
        v_R, omega_R = batch.rates(s, np.array([p[_INDEX["duration"]]]))
    return float(v_R[0] if which == "v" else omega_R[0])
