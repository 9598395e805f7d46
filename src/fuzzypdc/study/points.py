"""Sweep point functions of fuzzypdc: an LMI design over a path family, a Monte Carlo batch.

Both points work on the family of SPEC section 7: path (a) of the paper with its start point
``P0`` moved in a box, the start heading ``theta_i`` and handle ``d_i`` kept, so that
``P1 = P0 + d_i (cos theta_i, sin theta_i)``; ``P3``, ``theta_f`` and ``d_f`` are those of
path (a).  The box is centred on the paper's ``(0.95, 0.7)`` m (the centre of its first interval
``x_i in [0.8, 1.1]``, ``y_i in [0.6, 0.8]``) and given by half-widths ``x_half, y_half`` or by
its corners ``x_lo, x_hi, y_lo, y_hi``.

- ``"design"`` (`design_point`): outer premise bounds of the family, the 16-rule model on them
  (SPEC section 5), one synthesis (SPEC section 6), the certificate.  An infeasible problem is a
  result (``feasible=False``), not an error; a solver that fails is an error record.
- ``"montecarlo"`` (`montecarlo_point`): ``n_paths`` start points drawn in the box, random
  initial errors and pose noise, one batched `fuzzypdc.robot.simulation.simulate` call for the
  classical or the type-1 PDC controller, statistics of the metrics of SPEC section 9.

Each worker process keeps its `fuzzypdc.synthesis.SynthesisProblem` in a module-level cache keyed
on the options that shape the problem (conditions, margin, solvers): a sweep compiles the cvxpy
problem once per worker and every further point only sets the vertex matrices and re-solves.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fuzzypdc._validation import check_finite
from fuzzypdc.errors import InvalidInputError, PathError, SolverError
from fuzzypdc.robot.paths import (
    BezierCurve,
    CurveBatch,
    FixedDuration,
    Reference,
    ReferenceSample,
    TimeLawSample,
    constant_rate,
    sample_times,
)
from fuzzypdc.robot.tracking import (
    check_box,
    premises,
    premises_from_ranges,
    robot_ts_model_from_premises,
)
from fuzzypdc.study.sweep import register_point
from fuzzypdc.synthesis import UNDETERMINED, Design, SynthesisProblem
from fuzzypdc.ts.model import TSModel

__all__ = [
    "FAMILY_CENTRE",
    "PATH_A_END_POSES",
    "E0_SCALE_REFERENCE",
    "FamilyRanges",
    "start_box",
    "family_ranges",
    "family_references",
    "family_curves",
    "PathBatch",
    "design_point",
    "montecarlo_point",
    "problem_cache_info",
    "clear_caches",
]

#: Centre of the paper's start-point interval ``[0.8, 1.1] x [0.6, 0.8]``  [m].
FAMILY_CENTRE = (0.95, 0.7)

#: End poses of path (a) (SPEC section 2): ``theta_i [rad], d_i [m], P3 [m], theta_f [rad],
#: d_f [m]``; the family keeps them and moves ``P0``.
PATH_A_END_POSES = {
    "theta_i": -np.pi / 2,
    "d_i": 1.0,
    "end": (1.5, 0.7),
    "theta_f": -np.pi / 2,
    "d_f": 1.0,
}

#: Initial-error magnitudes of the paper's scenario ``(0.1 m, 0.1 m, 6 deg)``; the Monte Carlo
#: point draws each component uniformly in ``+- e0_scale`` times these.
E0_SCALE_REFERENCE = (0.1, 0.1, np.deg2rad(6.0))

#: Curve-parameter samples per path for the first pass over the family's ``v_R``, ``omega_R``.
_GRID_SAMPLES = 2001

#: Duration of every path of the family [s]: `Reference`'s default ``FixedDuration(1.0)``.
_FAMILY_DURATION = 1.0

#: The bisection of ``objective="max-decay"`` stops below this bracket width  [1/s].
DEFAULT_DECAY_TOL = 1e-2

_PROBLEMS: dict[tuple, SynthesisProblem] = {}
_DESIGNS: dict[tuple, tuple[TSModel, Design]] = {}
_CACHE_STATS = {"problem_builds": 0, "problem_hits": 0, "design_builds": 0, "design_hits": 0}


# --------------------------------------------------------------------------------------------
# The path family
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FamilyRanges:
    """Outer ranges of ``v_R`` and ``omega_R`` over a sampled family of paths (SPEC section 7).

    Attributes
    ----------
    v_R : (float, float)  [m/s]
        ``(min, max)`` of ``v_R`` over every sample path.
    omega_R : (float, float)  [rad/s]
        ``(min, max)`` of ``omega_R``.
    n_paths : int
        Sample paths used.
    x_range, y_range : (float, float)  [m]
        The start-point box.
    """

    v_R: tuple[float, float]
    omega_R: tuple[float, float]
    n_paths: int
    x_range: tuple[float, float]
    y_range: tuple[float, float]


def start_box(
    *,
    x_half: float | None = None,
    y_half: float | None = None,
    x_lo: float | None = None,
    x_hi: float | None = None,
    y_lo: float | None = None,
    y_hi: float | None = None,
    x_centre: float = FAMILY_CENTRE[0],
    y_centre: float = FAMILY_CENTRE[1],
) -> tuple[tuple[float, float], tuple[float, float]]:
    """The start-point box from half-widths around a centre or from its corners.

    Each axis takes either its half-width (``x_half >= 0`` [m] around ``x_centre``) or both
    corners (``x_lo <= x_hi`` [m]), not both; with neither the box is the centre on that axis.

    Returns
    -------
    x_range, y_range : (float, float)  [m]
    """
    return (
        _axis_range("x", x_half, x_lo, x_hi, x_centre),
        _axis_range("y", y_half, y_lo, y_hi, y_centre),
    )


def family_references(points) -> list[Reference]:
    """The references of path (a) with the start points ``points`` (shape (N, 2) [m])."""
    pose = PATH_A_END_POSES
    return [
        Reference(
            BezierCurve.from_end_poses(
                p, pose["theta_i"], pose["d_i"], pose["end"], pose["theta_f"], pose["d_f"]
            )
        )
        for p in np.atleast_2d(np.asarray(points, dtype=float))
    ]


def family_curves(points) -> CurveBatch:
    """The curves of `family_references` as one batch, built without a `Reference` each.

    The control points are those of `BezierCurve.from_end_poses` (the same floating-point
    operations, so bit for bit the same), and every curve is checked for a cusp in one batched
    `CurveBatch.slowest` whose per-curve results are exactly those of
    `BezierCurve.check_regular` (``independent=True``): a curve with a cusp raises the error
    `family_references` raises for it.

    Parameters
    ----------
    points : array_like, shape (N, 2)  [m]
        Start points.

    Returns
    -------
    CurveBatch
        ``N`` cubics; every one is a regular path of duration 1 s (``FixedDuration(1.0)``).

    Raises
    ------
    PathError
        For the first start point whose path has a cusp (or is not finite).
    """
    try:
        P0 = check_finite("points", np.atleast_2d(np.asarray(points, dtype=float)))
    except InvalidInputError as exc:
        raise PathError(str(exc)) from None
    if P0.ndim != 2 or P0.shape[1] != 2 or P0.shape[0] == 0:
        raise PathError(f"points: expected shape (N, 2) with N >= 1 but found {P0.shape}")
    control = _family_control_points(P0)
    batch = CurveBatch(control)
    # a proven lower bound of the speed settles most curves; the rest get the exact check
    unsure = np.flatnonzero(~batch.proven_regular())
    if unsure.size:
        slow = CurveBatch(control[unsure]).slowest(independent=True)
        bad = unsure[slow.cusp | (slow.scale == 0.0)]
        if bad.size:
            k = int(bad[0])
            BezierCurve(control[k]).check_regular()  # raises the error of family_references
            i = int(np.flatnonzero(unsure == k)[0])
            raise PathError(  # unreachable unless the batch and the single check disagree
                f"points: the path from start point {P0[k].tolist()} has a cusp (|B'| = "
                f"{slow.speed[i]:.3g} m at s = {slow.s[i]:.6g}); move the start point"
            )
    return batch


def family_ranges(x_range, y_range, *, n_samples: int = 5) -> FamilyRanges:
    """Outer ``v_R`` and ``omega_R`` ranges of the family with start points in a box.

    Each start coordinate is sampled on ``n_samples`` equally spaced values including both ends
    of its interval (SPEC section 7's ``x_{i,j}``; an interval of zero width gives one value),
    and every combination is a sample path.  The extremes come from a dense pass over the curve
    parameter of every path, then the exact extremes (`Reference.summary`, to about 1e-12) of
    the paths that attain them.  Everything is one batch over the sample paths
    (`family_curves`, then `CurveBatch.rate_extremes` with ``independent=True`` on the paths
    that attain an extreme), with the results of one `Reference` per path bit for bit.

    Parameters
    ----------
    x_range, y_range : (float, float)  [m]
        The start-point box.
    n_samples : int
        Samples per coordinate, ``>= 2``.

    Returns
    -------
    FamilyRanges

    Raises
    ------
    PathError
        If a sample path has a cusp (a start point on the line of ``P1``, ``P2``, ``P3``).
    """
    n_samples = int(n_samples)
    if n_samples < 2:
        raise InvalidInputError(f"n_samples: expected an integer >= 2 but found {n_samples!r}")
    xs = _samples(x_range, n_samples)
    ys = _samples(y_range, n_samples)
    points = np.array([(x, y) for x in xs for y in ys])
    batch = family_curves(points)
    n = batch.n_paths
    s = np.linspace(0.0, 1.0, _GRID_SAMPLES)[:, None]  # one s for every path
    durations = np.full(n, _FAMILY_DURATION)  # FixedDuration: s = t / T
    v, w = batch.rates(s, durations)  # (S, N)
    winners = {int(v.min(0).argmin()), int(v.max(0).argmax())}
    winners |= {int(w.min(0).argmin()), int(w.max(0).argmax())}
    winners = sorted(winners)
    v_lo, v_hi, w_lo, w_hi = float(v.min()), float(v.max()), float(w.min()), float(w.max())
    ext = CurveBatch(batch.control_points[winners]).rate_extremes(
        durations[winners], independent=True
    )
    v_lo = min(v_lo, float(ext["v_R_min"].min()))
    v_hi = max(v_hi, float(ext["v_R_max"].max()))
    w_lo = min(w_lo, float(ext["omega_R_min"].min()))
    w_hi = max(w_hi, float(ext["omega_R_max"].max()))
    return FamilyRanges(
        v_R=(v_lo, v_hi),
        omega_R=(w_lo, w_hi),
        n_paths=n,
        x_range=tuple(map(float, x_range)),
        y_range=tuple(map(float, y_range)),
    )


def _family_control_points(P0: np.ndarray) -> np.ndarray:
    """Control points (N, 4, 2) of path (a) from start points ``P0`` (N, 2), as
    `BezierCurve.from_end_poses` computes them."""
    pose = PATH_A_END_POSES
    th_i, th_f = float(pose["theta_i"]), float(pose["theta_f"])
    P3 = np.asarray(pose["end"], dtype=float)
    P1 = P0 + float(pose["d_i"]) * np.array([math.cos(th_i), math.sin(th_i)])
    P2 = P3 - float(pose["d_f"]) * np.array([math.cos(th_f), math.sin(th_f)])
    n = P0.shape[0]
    return np.stack([P0, P1, np.broadcast_to(P2, (n, 2)), np.broadcast_to(P3, (n, 2))], axis=1)


class PathBatch:
    """``N`` references simulated together: ``sample(t)`` has fields of shape ``t.shape + (N,)``.

    The signals come from one `fuzzypdc.robot.paths.CurveBatch` of the ``N`` curves (the code
    of `Reference.sample`, which is its ``N = 1`` case); curves of lower degree are raised to
    the highest.

    Parameters
    ----------
    references : sequence of Reference
        Paths of the same duration, any time laws.
    """

    def __init__(self, references: Sequence[Reference]) -> None:
        self.references = list(references)
        if not self.references:
            raise InvalidInputError("references: expected at least one reference but found none")
        durations = {float(r.duration) for r in self.references}
        if len(durations) != 1:
            raise InvalidInputError(
                f"references: expected one duration for the batch but found {sorted(durations)}"
            )
        self.duration = durations.pop()
        self._batch = CurveBatch.of([r.curve for r in self.references])

    def sample(self, t) -> ReferenceSample:
        """Reference signals of every path at times ``t``, fields ``t.shape + (N,)``."""
        t = sample_times(t)
        tt = np.broadcast_to(t[..., None], t.shape + (len(self.references),)).copy()
        if all(isinstance(r.time_law, FixedDuration) for r in self.references):
            law = constant_rate(tt, self.duration)
        else:
            laws = [r.progress(t) for r in self.references]
            law = TimeLawSample(*(np.stack(x, axis=-1) for x in zip(*laws)))
        return self._batch.sample(tt, law)


# --------------------------------------------------------------------------------------------
# Points
# --------------------------------------------------------------------------------------------


@register_point("design")
def design_point(
    *,
    x_half: float | None = None,
    y_half: float | None = None,
    x_lo: float | None = None,
    x_hi: float | None = None,
    y_lo: float | None = None,
    y_hi: float | None = None,
    x_centre: float = FAMILY_CENTRE[0],
    y_centre: float = FAMILY_CENTRE[1],
    n_samples: int = 5,
    conditions: str = "tanaka-wang",
    objective: str = "feasibility",
    decay_rate: float = 0.0,
    max_decay_hi: float = 5.0,
    decay_tol: float = DEFAULT_DECAY_TOL,
    box_x: float = 0.2,
    box_y: float = 0.2,
    box_theta_deg: float = 90.0,
    margin: float = 1e-6,
    solver: str = "CLARABEL",
    fallback: str | None = "SCS",
    include_gains: bool = False,
    backend: str = "cvxpy",
) -> dict:
    """A PDC design for the family with start points in a box (sweep point ``"design"``).

    Parameters
    ----------
    x_half, y_half, x_lo, x_hi, y_lo, y_hi, x_centre, y_centre : float  [m]
        The start-point box (see `start_box`).
    n_samples : int
        Samples per start coordinate for the premise bounds (see `family_ranges`).
    conditions : {"tanaka-wang", "tuan", "all-pairs"}
    objective : {"feasibility", "max-decay"}
        ``"feasibility"``: is there a design with decay rate ``decay_rate``?  ``"max-decay"``:
        the largest certified decay rate in ``[0, max_decay_hi]`` by bisection.
    decay_rate : float  [1/s]
        Imposed ``alpha`` of ``"feasibility"`` (ignored by ``"max-decay"``).
    max_decay_hi : float  [1/s]
        Upper end of the bisection.
    decay_tol : float  [1/s]
        Bisection tolerance.
    box_x, box_y : float  [m]
        Error box of the T-S model, ``|e_x| <= box_x``, ``|e_y| <= box_y``.
    box_theta_deg : float  [deg]
        ``|e_theta| <= box_theta_deg`` (degrees at this interface, radians inside).
    margin : float
        LMI strictness (see `fuzzypdc.synthesis.synthesize`).
    solver, fallback : str
        cvxpy solver names; ``fallback = "none"`` tries no second solver (an inaccurate first
        answer is then recorded as such, which is faster near the feasibility boundary, where
        the SCS fallback can take a minute).
    include_gains : bool
        Also return ``F`` (16, 2, 3) and ``P`` (3, 3) of a design that has them.
    backend : {"cvxpy", "fast"}
        ``"cvxpy"``: the cached parameterised cvxpy problem, with the SCS fallback;
        ``"fast"``: `fuzzypdc.synthesis.FastSynthesis`, the same LMIs solved by Clarabel
        directly, their conic data refilled for each model (no fallback: an inaccurate answer
        is recorded as such). Both certify the answer with the same numpy check.

    Returns
    -------
    dict
        ``feasible`` (a certified design exists at the imposed or at zero decay rate),
        ``certified``, ``status`` (`fuzzypdc.synthesis` status), ``decay_rate`` (the certified
        one, None when infeasible), ``margin`` (``-lambda_max`` of the worst block, positive
        when certified; None without a solver point), ``worst_lambda_max``, ``solve_time`` [s],
        ``n_solves``, ``premise_bounds`` (name -> [low, high]), ``v_R_range``,
        ``omega_R_range``, ``built_problem`` (this point compiled the cvxpy problem),
        ``message``.

    Raises
    ------
    SolverError
        When no solver returned an answer (the record is an error, unlike an infeasible one).
    """
    if objective not in ("feasibility", "max-decay"):
        raise InvalidInputError(
            f"objective: expected 'feasibility' or 'max-decay' but found {objective!r}"
        )
    x_range, y_range = start_box(
        x_half=x_half,
        y_half=y_half,
        x_lo=x_lo,
        x_hi=x_hi,
        y_lo=y_lo,
        y_hi=y_hi,
        x_centre=x_centre,
        y_centre=y_centre,
    )
    box = _error_box(box_x, box_y, box_theta_deg)
    ranges = family_ranges(x_range, y_range, n_samples=n_samples)
    model = robot_ts_model_from_premises(
        premises_from_ranges(v_R=ranges.v_R, omega_R=ranges.omega_R, box=box)
    )
    builds = _CACHE_STATS["problem_builds"]
    if backend not in ("cvxpy", "fast"):
        raise InvalidInputError(f"backend: expected 'cvxpy' or 'fast' but found {backend!r}")
    if backend == "fast":
        problem = _fast_problem(conditions=conditions, margin=margin)
    else:
        problem = _problem(conditions=conditions, margin=margin, solver=solver, fallback=fallback)
    if objective == "max-decay":
        design = problem.max_decay(
            model.A, model.B, bounds=(0.0, float(max_decay_hi)), tol=float(decay_tol)
        )
    else:
        design = problem.solve(model.A, model.B, decay_rate=float(decay_rate))
    if design.status == UNDETERMINED and all(a.outcome == "failed" for a in design.attempts):
        raise SolverError(design.message)
    cert = design.certificate
    out = {
        "feasible": design.certified,
        "certified": design.certified,
        "status": design.status,
        "decay_rate": design.decay_rate if design.certified else None,
        "margin": None if cert is None else cert.margin,
        "worst_lambda_max": None if cert is None else cert.worst_lambda_max,
        "solve_time": design.solve_time,
        "n_solves": len(design.attempts) if objective == "feasibility" else _n_solves(design),
        "premise_bounds": {pv.name: [pv.low, pv.high] for pv in model.premises},
        "v_R_range": list(ranges.v_R),
        "omega_R_range": list(ranges.omega_R),
        "built_problem": _CACHE_STATS["problem_builds"] > builds,
        "message": design.message,
    }
    if objective == "max-decay" and design.certified:
        out["at_upper_bound"] = bool(design.details.get("at_upper_bound", False))
    if include_gains and design.F is not None:
        out["F"] = design.F
        out["P"] = design.P
    return out


@register_point("montecarlo")
def montecarlo_point(
    *,
    seed: int,
    n_paths: int = 32,
    controller: str = "classical",
    x_half: float | None = 0.15,
    y_half: float | None = 0.1,
    x_lo: float | None = None,
    x_hi: float | None = None,
    y_lo: float | None = None,
    y_hi: float | None = None,
    x_centre: float = FAMILY_CENTRE[0],
    y_centre: float = FAMILY_CENTRE[1],
    e0_scale: float = 1.0,
    noise_std: float = 0.0,
    noise_std_heading_deg: float = 0.0,
    box_x: float = 0.2,
    box_y: float = 0.2,
    box_theta_deg: float = 90.0,
    n_samples: int = 5,
    conditions: str = "tanaka-wang",
    decay_rate: float = 0.0,
    zeta: float = 0.6,
    g: float = 0.1,
    dt: float | None = None,
) -> dict:
    """A seeded batch of simulations over the family (sweep point ``"montecarlo"``).

    The ``n_paths`` start points are uniform in the box, the initial errors uniform in
    ``+- e0_scale * (0.1 m, 0.1 m, 6 deg)``, the pose noise Gaussian; one robot per path, all
    simulated by one `fuzzypdc.robot.simulation.simulate` call.  The T-S region is the model on the
    family's outer premise bounds and the error box (SPEC sections 5 and 7); for
    ``controller="type1"`` the PDC gains are designed on that model (cached per worker).

    Parameters
    ----------
    seed : int
        Seed of everything random here: the same seed gives the same record.
    n_paths : int
        Simulated robots (one path each).
    controller : {"classical", "type1"}
    x_half, y_half, x_lo, x_hi, y_lo, y_hi, x_centre, y_centre : float  [m]
        The start-point box (see `start_box`).
    e0_scale : float
        Scale of the initial errors (0: start on the path).
    noise_std : float  [m]
        Standard deviation of the position noise the controller sees.
    noise_std_heading_deg : float  [deg]
        Standard deviation of the heading noise.
    box_x, box_y : float  [m]
    box_theta_deg : float  [deg]
        Error box of the T-S region.
    n_samples : int
        Samples per start coordinate for the family's premise bounds.
    conditions : str
        LMI conditions of the type-1 design.
    decay_rate : float  [1/s]
        Decay rate imposed on the type-1 design.
    zeta, g : float
        Classical controller parameters (SPEC section 4).
    dt : float, optional  [s]
        Integration step (default `fuzzypdc.robot.simulation.DEFAULT_DT`).

    Returns
    -------
    dict
        ``n_runs``, ``n_diverged``; ``ise_median, ise_mean, ise_max``, ``iae_median``,
        ``effort_median, effort_mean, effort_max`` (``int (u - u_R)^T (u - u_R) dt``),
        ``max_abs_e_x, max_abs_e_y, max_abs_e_theta`` (over runs), ``final_error_median`` [m],
        ``fraction_left_box`` (runs whose error left the error box), ``fraction_left_region``
        (runs whose premises left the T-S model's bounds, SPEC section 5),
        ``time_outside_mean`` [s], and ``design_decay_rate`` for ``"type1"``.  Statistics are
        over the finite (not diverged) runs, None when there are none.

    Raises
    ------
    InfeasibleLMIError, SolverError, CertificationError
        When the type-1 design on the family is not certified.
    """
    if controller not in ("classical", "type1"):
        raise InvalidInputError(
            f"controller: expected 'classical' or 'type1' but found {controller!r}"
        )
    # the simulation and the controllers load the compiled kernels (numba): imported here, so
    # that a design sweep's workers never load them
    from fuzzypdc.robot.controllers.classical import ClassicalController
    from fuzzypdc.robot.controllers.pdc import PDCController
    from fuzzypdc.robot.simulation import DEFAULT_DT, simulate

    if dt is None:
        dt = DEFAULT_DT
    n_paths = int(n_paths)
    if n_paths < 1:
        raise InvalidInputError(f"n_paths: expected an integer >= 1 but found {n_paths!r}")
    for name, value in (
        ("e0_scale", e0_scale),
        ("noise_std", noise_std),
        ("noise_std_heading_deg", noise_std_heading_deg),
    ):
        if not (math.isfinite(value) and value >= 0):
            raise InvalidInputError(f"{name}: expected a finite number >= 0 but found {value!r}")
    x_range, y_range = start_box(
        x_half=x_half,
        y_half=y_half,
        x_lo=x_lo,
        x_hi=x_hi,
        y_lo=y_lo,
        y_hi=y_hi,
        x_centre=x_centre,
        y_centre=y_centre,
    )
    box = _error_box(box_x, box_y, box_theta_deg)
    model, design = _family_design(
        x_range, y_range, box, n_samples, conditions, decay_rate, need_design=controller == "type1"
    )
    rng = np.random.default_rng(seed)
    starts = np.column_stack([rng.uniform(*x_range, n_paths), rng.uniform(*y_range, n_paths)])
    e0 = rng.uniform(-1.0, 1.0, (n_paths, 3)) * e0_scale * np.asarray(E0_SCALE_REFERENCE)
    noise_seed = int(rng.integers(2**63))
    if controller == "type1":
        ctrl = PDCController(model, design.F, monitor=False)
    else:
        ctrl = ClassicalController(zeta=zeta, g=g)
    noise = None
    if noise_std > 0 or noise_std_heading_deg > 0:
        noise = (noise_std, noise_std, np.deg2rad(noise_std_heading_deg))
    result = simulate(
        PathBatch(family_references(starts)),
        ctrl,
        e0,
        dt=dt,
        pose_noise_std=noise,
        seed=noise_seed,
    )
    out = _monte_carlo_stats(result, model, box)
    if controller == "type1":
        out["design_decay_rate"] = design.decay_rate
    return out


def problem_cache_info() -> dict:
    """Counts of this process's caches: ``problem_builds``, ``problem_hits``, ``design_builds``,
    ``design_hits``, and the number of cached problems and designs."""
    return {**_CACHE_STATS, "n_problems": len(_PROBLEMS), "n_designs": len(_DESIGNS)}


def clear_caches() -> None:
    """Empty this process's problem and design caches and reset their counts."""
    _PROBLEMS.clear()
    _DESIGNS.clear()
    for key in _CACHE_STATS:
        _CACHE_STATS[key] = 0


# --------------------------------------------------------------------------------------------
# Private helpers
# --------------------------------------------------------------------------------------------


def _axis_range(name, half, lo, hi, centre) -> tuple[float, float]:
    if half is not None and (lo is not None or hi is not None):
        raise InvalidInputError(
            f"{name}_half, {name}_lo, {name}_hi: give either the half-width or both corners of "
            f"the start-point box, not both (found {name}_half={half!r}, {name}_lo={lo!r}, "
            f"{name}_hi={hi!r})"
        )
    if (lo is None) != (hi is None):
        raise InvalidInputError(
            f"{name}_lo, {name}_hi: give both corners of the start-point box but found "
            f"{name}_lo={lo!r}, {name}_hi={hi!r}"
        )
    if lo is not None:
        lo, hi = float(lo), float(hi)
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
            raise InvalidInputError(
                f"{name}_lo, {name}_hi: expected finite corners with {name}_lo <= {name}_hi but "
                f"found ({lo}, {hi})"
            )
        return lo, hi
    half = 0.0 if half is None else float(half)
    if not (math.isfinite(half) and half >= 0):
        raise InvalidInputError(f"{name}_half: expected a finite number >= 0 but found {half!r}")
    centre = float(centre)
    return centre - half, centre + half


def _samples(interval, n: int) -> np.ndarray:
    lo, hi = (float(v) for v in interval)
    return np.array([lo]) if hi == lo else np.linspace(lo, hi, n)


def _error_box(box_x, box_y, box_theta_deg) -> np.ndarray:
    return check_box((box_x, box_y, np.deg2rad(box_theta_deg)))


def _fast_problem(*, conditions, margin):
    from fuzzypdc.synthesis import FastSynthesis

    key = ("fast", conditions, float(margin))
    problem = _PROBLEMS.get(key)
    if problem is None:
        problem = FastSynthesis(16, 3, 2, conditions=conditions, margin=margin, fallback=None)
        _PROBLEMS[key] = problem
        _CACHE_STATS["problem_builds"] += 1
    else:
        _CACHE_STATS["problem_hits"] += 1
    return problem


def _problem(*, conditions, margin, solver, fallback) -> SynthesisProblem:
    # The decay rate is a parameter of the compiled problem, so one problem serves every decay
    # rate and both objectives; only what changes the LMI structure is in the key.
    if fallback is not None and str(fallback).lower() == "none":
        fallback = None  # TOML has no null
    key = (conditions, float(margin), str(solver).upper(), fallback and str(fallback).upper())
    problem = _PROBLEMS.get(key)
    if problem is None:
        problem = SynthesisProblem(
            16,
            3,
            2,
            backend="cvxpy",
            solver=solver,
            fallback=fallback,
            conditions=conditions,
            margin=margin,
        )
        _PROBLEMS[key] = problem
        _CACHE_STATS["problem_builds"] += 1
    else:
        _CACHE_STATS["problem_hits"] += 1
    return problem


def _family_design(x_range, y_range, box, n_samples, conditions, decay_rate, *, need_design):
    key = (tuple(x_range), tuple(y_range), tuple(box), int(n_samples), conditions, decay_rate)
    cached = _DESIGNS.get(key)
    if cached is not None and (cached[1] is not None or not need_design):
        _CACHE_STATS["design_hits"] += 1
        return cached
    if cached is not None:
        model = cached[0]
    else:
        ranges = family_ranges(x_range, y_range, n_samples=n_samples)
        model = robot_ts_model_from_premises(
            premises_from_ranges(v_R=ranges.v_R, omega_R=ranges.omega_R, box=box)
        )
    design = None
    if need_design:
        problem = _problem(conditions=conditions, margin=1e-6, solver="CLARABEL", fallback="SCS")
        design = problem.solve(model.A, model.B, decay_rate=float(decay_rate)).require()
        _CACHE_STATS["design_builds"] += 1
    _DESIGNS[key] = (model, design)
    return model, design


def _n_solves(design: Design) -> int:
    return int(design.details.get("n_solves", len(design.attempts)))


def _monte_carlo_stats(result, model: TSModel, box: np.ndarray) -> dict:
    from fuzzypdc.robot.metrics import tracking_metrics

    finite = result.finite
    metrics = tracking_metrics(result, box=box)
    z = premises(result.e, result)  # result.v_R, result.omega_R are (K, N) like e[..., 0]
    inside = np.ones(z.shape[:-1], dtype=bool)
    for j, pv in enumerate(model.premises):
        inside &= pv.contains(z[..., j])
    left_region = ~inside.all(axis=0)

    def stat(fn, key, index=None):
        values = np.asarray(metrics[key])[finite]
        if index is not None:
            values = values[:, index]
        return float(fn(values)) if values.size else None

    final_pos = np.hypot(metrics["final_abs_error"][:, 0], metrics["final_abs_error"][:, 1])
    return {
        "n_runs": int(result.n_robots),
        "n_diverged": int((~finite).sum()),
        "ise_median": stat(np.median, "ise"),
        "ise_mean": stat(np.mean, "ise"),
        "ise_max": stat(np.max, "ise"),
        "iae_median": stat(np.median, "iae"),
        "effort_median": stat(np.median, "effort"),
        "effort_mean": stat(np.mean, "effort"),
        "effort_max": stat(np.max, "effort"),
        "max_abs_e_x": stat(np.max, "max_abs_error", 0),
        "max_abs_e_y": stat(np.max, "max_abs_error", 1),
        "max_abs_e_theta": stat(np.max, "max_abs_error", 2),
        "final_error_median": float(np.median(final_pos[finite])) if finite.any() else None,
        "fraction_left_box": float(np.mean(metrics["time_outside_region"] > 0)),
        "fraction_left_region": float(np.mean(left_region)),
        "time_outside_mean": stat(np.mean, "time_outside_region"),
    }
