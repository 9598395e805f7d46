"""Certify a given tracking controller (fixed gains) on the robot's T-S model.

Every controller of the study that is an error feedback ``u = u_F + u_B``, ``u_F = (v_R cos
e_theta, omega_R)``, ``u_B = -K e`` applies, at each instant, a gain ``K`` that depends on the
reference and the error.  This module gives, for each such controller, a finite set of gains
``K_1..K_N`` (its *gain set*) whose convex hull contains every gain the controller applies while it
tracks a reference with the error in the box, and certifies those gains on the 16-rule T-S model
of the same reference (`fuzzypdc.robot.tracking.robot_ts_model`) through
`fuzzypdc.synthesis.certify_gains`:

- ``"perfect"`` matching, for a type-1 PDC controller on its own model: its gains are
  ``K = sum_i h_i(z) F_i`` with the plant's own grades, the closed loop is
  ``e' = sum_ij h_i h_j (A_i - B_i F_j) e``, and the Tanaka-Wang (or Tuan) blocks in ``P`` alone
  (``F`` fixed) are the design's own certificate, checked again.
- ``"independent"`` matching, for every other controller: if ``K(t) = sum_k g_k(t) K_k`` with
  ``g_k >= 0``, ``sum_k g_k = 1`` (any weights, unrelated to the plant's grades ``h_i``), the
  closed loop is ``e' = sum_i sum_k h_i g_k (A_i - B_i K_k) e``, so
  ``He(P (A_i - B_i K_k)) + 2 alpha P < 0`` for every plant rule ``i`` and gain ``k`` gives
  ``V' <= -2 alpha V`` for ``V = e' P e`` wherever the model is exact (the error in the box).

Either way, the largest level set of ``V`` inside the box (`fuzzypdc.ts.analysis.certified_region`)
is invariant: a trajectory that starts in it stays in the box, where the model is exact, and
converges.  What the certificate assumes, as the designs' own: no wheel saturation, no noise or
model mismatch, and the reference premises ``omega_R``, ``v_R`` within the bounds the model was
built from (the reference's values over ``[0, duration]``; after the duration the reference
stands still at ``v_R = omega_R = 0``, which these bounds cover only when they contain 0, and then
no quadratic certificate exists, since ``e_y`` is not controllable at ``v_R sinc(e_theta) = 0``,
``e_x = 0``).

Gain sets, with the proof that they contain every applied gain (``s = sinc(e_theta)`` lies in
``[sinc(b_theta), 1]`` for ``|e_theta| <= b_theta <= pi``; ``[v_lo, v_hi]`` and
``[w_lo, w_hi]`` are the ranges of ``v_R`` and ``omega_R`` over the horizon):

- Classical (`~fuzzypdc.robot.controllers.classical.ClassicalController`):
  ``u_B = (k_1 e_x, k_2 sign(v_R) e_y + k_1 e_theta)`` with ``k_1 = 2 zeta omega_n``,
  ``k_2 sign(v_R) = g v_R``, ``omega_n = sqrt(omega_R^2 + g v_R^2)``, so
  ``K = -[[2 zeta omega_n, 0, 0], [0, g v_R, 2 zeta omega_n]]`` is affine in
  ``(omega_n, v_R)``.  ``omega_n`` lies in ``[sqrt(min w^2 + g min v^2), sqrt(max w^2 +
  g max v^2)]`` (interval arithmetic over the ranges), ``v_R`` in ``[v_lo, v_hi]``; an affine map
  sends the parameter box into the convex hull of the images of its 4 corners.
- Ramsete (`~fuzzypdc.robot.controllers.ramsete.RamseteController`):
  ``u_B = (k e_x, b v_R s e_y + k e_theta)``, ``K = -[[k, 0, 0], [0, b p, k]]`` affine in
  ``(k, p)`` with ``k = 2 zeta sqrt(omega_R^2 + b v_R^2)`` in its interval-arithmetic range and
  ``p = v_R s`` in `fuzzypdc.robot.tracking.z2_range` (the model's own ``z_2`` range): 4 corners.
- Kanayama (`~fuzzypdc.robot.controllers.kanayama.KanayamaController`):
  ``sin(e_theta) = s e_theta``, so ``u_B = (K_x e_x, K_y v_R e_y + K_theta v_R s e_theta)`` and
  ``K = -[[K_x, 0, 0], [0, K_y v_R, K_theta v_R s]]``, multi-affine in ``(v_R, s)`` on
  ``[v_lo, v_hi] x [sinc(b_theta), 1]``.  A multi-affine map sends a box into the convex hull of
  the images of its corners: for fixed ``s``, ``K(v, s)`` is the convex combination
  ``lambda K(v_lo, s) + (1 - lambda) K(v_hi, s)``, and each of these is a convex combination of
  its values at ``s = sinc(b_theta)`` and ``s = 1``; the products of the weights are convex
  weights on the 4 corners.
- LQR (`~fuzzypdc.robot.controllers.lqr.LQRController`): `reset` solves the Riccati equation on
  ``n_grid`` times ``t_0 < ... < t_G = duration`` and the gain applied at ``t`` in
  ``[t_j, t_{j+1}]`` is ``(1 - a) K_j + a K_{j+1}``, ``a in [0, 1]``; outside ``[0, duration]``
  it is the rest gain.  The grid gains (and the rest gain when the horizon exceeds the duration)
  are therefore vertices whose convex hull contains every applied gain.  Only the vertices of
  their hull are kept (`hull_vertices`; every dropped gain is checked to be a convex
  combination of the kept ones).
- Type-1 and IT2 PDC (`~fuzzypdc.robot.controllers.pdc.PDCController`,
  `~fuzzypdc.robot.controllers.it2pdc.IT2PDCController`): ``K = sum_j k_j F_j`` with convex
  weights ``k_j`` (grades clipped to ``[0, 1]`` and normalised), so ``{F_j}`` is a gain set.  A
  type-1 controller whose model's bounds contain the reference model's is certified with perfect
  matching on its own model (exact there, and its grades are the model's); otherwise, and for
  IT2 controllers, with independent matching on the reference's model.

Not certified by this method (`not_applicable`): PID (integrator states with anti-windup
switching and the ``sign(v_R)`` and derivative terms: the closed loop has six states, not the
three of the model), MPC (an optimisation-based law with constraints and a zero-order hold, not
``-K e`` with a known gain polytope), and any controller this module does not know.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from fuzzypdc._validation import as_array, check_finite
from fuzzypdc.errors import InvalidInputError
from fuzzypdc.io import to_jsonable
from fuzzypdc.robot.controllers.classical import ClassicalController
from fuzzypdc.robot.controllers.kanayama import KanayamaController
from fuzzypdc.robot.controllers.lqr import LQRController
from fuzzypdc.robot.controllers.pdc import BlendedGainController, PDCController
from fuzzypdc.robot.controllers.ramsete import RamseteController, ramsete_gain
from fuzzypdc.robot.kinematics import sinc
from fuzzypdc.robot.tracking import ERROR_BOX, check_box, robot_ts_model, z2_range

__all__ = [
    "METHODS",
    "GainSet",
    "ControllerCertificate",
    "reference_ranges",
    "gain_set",
    "applied_gains",
    "not_applicable",
    "hull_vertices",
    "hull_contains",
    "certify_controller",
]

#: Methods of a `ControllerCertificate` (the last one followed by ": reason").
METHODS = (
    "design",
    "fixed-gain, perfect matching",
    "fixed-gain, independent",
    "fixed-gain, time-varying P(t)",
    "not applicable",
)
#: Verdict of a controller this method does not certify.
NOT_APPLICABLE = "not applicable"
#: Relative tolerance of the convex-hull membership test of `hull_contains` (the order of
#: HiGHS' primal feasibility tolerance, 1e-7, relative to the vertices' scale).
HULL_RTOL = 1e-7
#: Relative tolerance on the premise bounds when deciding that a PDC controller's model covers
#: the reference's (`fuzzypdc.ts.model.BOUND_RTOL` is of the same order).
_COVER_RTOL = 1e-9
#: Largest affine dimension in which `hull_vertices` asks qhull for the hull's vertices.
_HULL_MAX_DIM = 3
#: Sample times of the reference used to cross-check its extremes (as `premise_bounds`).
_N_SAMPLE = 2001


@dataclass(frozen=True, eq=False)
class GainSet:
    """Gains ``K_1..K_N`` (``u_B = -K e``) whose convex hull holds every gain a controller applies.

    Attributes
    ----------
    gains : numpy.ndarray, shape (N, 2, 3)
        The vertices.
    matching : {"perfect", "independent"}
        How the gains meet the plant's rules in the certificate (see the module docstring).
    model : fuzzypdc.ts.model.TSModel
        The T-S model the gains are certified on (the controller's own for perfect matching).
    parameters : dict
        The parameters the gains are written in and their intervals, ``{name: (low, high)}``.
    proof : str
        Why the hull contains every applied gain (one sentence).
    """

    gains: np.ndarray
    matching: str
    model: object
    parameters: dict
    proof: str

    @property
    def n_vertices(self) -> int:
        """``N``."""
        return int(self.gains.shape[0])


@dataclass(frozen=True, eq=False)
class ControllerCertificate:
    """What a controller's fixed gains certify on the T-S model of a reference.

    Attributes
    ----------
    name : str
    method : str
        One of `METHODS`; ``"not applicable: <reason>"`` for a controller this method does not
        certify.
    verdict : {"certified", "infeasible", "undetermined", "not applicable"}
        Of the feasibility problem (``"infeasible"`` only when Clarabel proved it).
    decay_rate : float or None  [1/s]
        The largest certified decay rate ``alpha`` of ``V' <= -2 alpha V`` (None when not
        computed or not certified).
    level : float or None
        Level ``c`` of the largest level set ``{e' P e <= c}`` inside the box.
    semi_axes : numpy.ndarray or None, shape (3,)  [m, m, rad]
        Largest ``|e_x|, |e_y|, |e_theta|`` on that level set.
    binding : int or None
        The state whose box face the level set touches.
    V0 : numpy.ndarray or None, shape (M,)
        ``e0' P e0`` of each initial error, with the ``P`` of ``level``.
    start_certified : numpy.ndarray of bool or None, shape (M,)
        Whether each initial error is certified: a Lyapunov matrix of these gains exists whose
        level set through ``e0`` lies in the box (the problem is solved for each start).
    start_verdicts : tuple of str or None, shape (M,)
        The verdict of each start's problem (``"infeasible"`` only when Clarabel proved that
        no level set of these gains through ``e0`` lies in the box with the conditions'
        strictness margin, ``< 0`` imposed as ``<= -margin I``).
    n_vertices : int
        Number of gains certified (``N`` of the gain set).
    P : numpy.ndarray or None, shape (3, 3)
    box : numpy.ndarray, shape (3,)  [m, m, rad]
    message : str
    parameters : dict
        The gain set's parameters and their intervals.
    """

    name: str
    method: str
    verdict: str
    decay_rate: float | None = None
    level: float | None = None
    semi_axes: np.ndarray | None = None
    binding: int | None = None
    V0: np.ndarray | None = None
    start_certified: np.ndarray | None = None
    start_verdicts: tuple | None = None
    n_vertices: int = 0
    P: np.ndarray | None = None
    box: np.ndarray | None = None
    message: str = ""
    parameters: dict | None = None

    @property
    def certified(self) -> bool:
        """The gains passed the certificate on the model (some quadratic ``V`` exists)."""
        return self.verdict == "certified"

    @property
    def all_starts_certified(self) -> bool | None:
        """Every initial error certified (None without initial errors)."""
        if self.start_certified is None:
            return None
        return bool(np.all(self.start_certified))

    def to_dict(self) -> dict:
        """JSON-friendly form (the ``certification.controllers`` entries of ``results.json``)."""
        return {
            "name": self.name,
            "method": self.method,
            "verdict": self.verdict,
            "certified": self.certified,
            "decay_rate": self.decay_rate,
            "level": self.level,
            "semi_axes": to_jsonable(self.semi_axes),
            "binding_state": self.binding,
            "V0": to_jsonable(self.V0),
            "start_certified": None
            if self.start_certified is None
            else [bool(s) for s in self.start_certified],
            "all_starts_certified": self.all_starts_certified,
            "start_verdicts": None if self.start_verdicts is None else list(self.start_verdicts),
            "n_vertices": self.n_vertices,
            "P": to_jsonable(self.P),
            "box": to_jsonable(self.box),
            "parameters": to_jsonable(self.parameters or {}),
            "message": self.message,
        }


def reference_ranges(reference, *, t_final=None, n: int = _N_SAMPLE) -> dict:
    """Ranges of ``v_R`` [m/s] and ``omega_R`` [rad/s] over ``[0, t_final]``.

    The extremes of ``reference.summary()`` joined with ``n`` samples over ``[0, duration]``, as
    `fuzzypdc.robot.tracking.premise_bounds` takes them; when ``t_final`` exceeds the duration
    the reference stands still afterwards, so both ranges are widened to contain 0.

    Returns
    -------
    dict
        ``{"v_R": (low, high), "omega_R": (low, high)}``.
    """
    s = reference.summary()
    T = float(reference.duration)
    ref = reference.sample(np.linspace(0.0, T, int(n)))
    v = np.asarray(ref.v_R, dtype=float)
    w = np.asarray(ref.omega_R, dtype=float)
    v_lo, v_hi = min(float(s["v_R_min"]), float(v.min())), max(float(s["v_R_max"]), float(v.max()))
    w_lo = min(float(s["omega_R_min"]), float(w.min()))
    w_hi = max(float(s["omega_R_max"]), float(w.max()))
    if t_final is not None and float(t_final) > T * (1 + 1e-12):
        v_lo, v_hi = min(v_lo, 0.0), max(v_hi, 0.0)
        w_lo, w_hi = min(w_lo, 0.0), max(w_hi, 0.0)
    return {"v_R": (v_lo, v_hi), "omega_R": (w_lo, w_hi)}


def not_applicable(controller) -> str | None:
    """Why this method does not certify ``controller``, or None when it does."""
    from fuzzypdc.robot.controllers.auto_pdc import AutoPDCController
    from fuzzypdc.robot.controllers.mpc import MPCController
    from fuzzypdc.robot.controllers.pid import PIDController

    if isinstance(controller, PIDController):
        return (
            "PID has integrator states with anti-windup switching (a six-state closed loop); "
            "the three-state T-S model of the error does not describe it"
        )
    if isinstance(controller, MPCController):
        return (
            "MPC is an optimisation-based law with constraints and a zero-order hold, not an "
            "error feedback -K e with a known gain polytope"
        )
    known = (
        ClassicalController,
        RamseteController,
        KanayamaController,
        LQRController,
        BlendedGainController,
        AutoPDCController,
    )
    if not isinstance(controller, known):
        return (
            f"{type(controller).__name__} is not an error feedback this module has a gain set for"
        )
    return None


def gain_set(controller, reference, *, box=ERROR_BOX, t_final=None, model=None) -> GainSet:
    """The gain set of ``controller`` tracking ``reference`` with the error in ``box``.

    Parameters
    ----------
    controller : Controller
        Classical, Ramsete, Kanayama, LQR, type-1 or IT2 PDC (see the module docstring; an
        `~fuzzypdc.robot.controllers.auto_pdc.AutoPDCController` is taken through its design).
    reference : fuzzypdc.robot.paths.Reference
        Or any reference with ``duration``, ``sample`` and ``summary``.
    box : sequence of 3 floats, keyword-only  [m, m, rad]
    t_final : float, optional, keyword-only  [s]
        The simulated horizon (default the reference's duration).
    model : TSModel, optional, keyword-only
        The reference's T-S model (default `robot_ts_model` of ``reference`` and ``box``).

    Returns
    -------
    GainSet

    Raises
    ------
    InvalidInputError
        For a controller `not_applicable` refuses, or an AutoPDC controller whose design is
        not certified (it applies no gains).
    """
    reason = not_applicable(controller)
    if reason is not None:
        raise InvalidInputError(f"controller {controller.name!r}: not certifiable: {reason}")
    box = check_box(box)
    if model is None:
        model = robot_ts_model(reference, box=box)
    rng = reference_ranges(reference, t_final=t_final)
    controller = _resolved(controller, reference)
    if isinstance(controller, ClassicalController):
        return _classical_set(controller, rng, model)
    if isinstance(controller, RamseteController):
        return _ramsete_set(controller, rng, box, model)
    if isinstance(controller, KanayamaController):
        return _kanayama_set(controller, rng, box, model)
    if isinstance(controller, LQRController):
        return _lqr_set(controller, reference, t_final, model)
    return _pdc_set(controller, model)


def applied_gains(controller, t, e, ref) -> np.ndarray:
    """The gain ``K`` with ``u = u_F - K e`` that ``controller`` applies, shape (N, 2, 3).

    The law of each controller written as ``K(params) e`` (module docstring); its command is
    ``feedforward(e, v_R, omega_R) - K e`` (checked in ``tests/test_certify_controllers.py``).

    Parameters
    ----------
    controller : Controller
        As for `gain_set` (an LQR controller after its `reset`).
    t : float  [s]
    e : array_like, shape (N, 3)
    ref : fuzzypdc.robot.paths.ReferenceSample
        Fields broadcasting to ``(N,)``.

    Returns
    -------
    numpy.ndarray, shape (N, 2, 3)
    """
    e = np.atleast_2d(check_finite("e", as_array("e", e)))
    N = e.shape[0]
    v = np.broadcast_to(np.asarray(ref.v_R, dtype=float), (N,))
    w = np.broadcast_to(np.asarray(ref.omega_R, dtype=float), (N,))
    K = np.zeros((N, 2, 3))
    if isinstance(controller, ClassicalController):
        k1 = 2.0 * controller.zeta * np.sqrt(w**2 + controller.g * v**2)
        K[:, 0, 0] = -k1
        K[:, 1, 1] = -controller.g * v
        K[:, 1, 2] = -k1
        return K
    if isinstance(controller, RamseteController):
        k = ramsete_gain(v, w, b=controller.b, zeta=controller.zeta)
        K[:, 0, 0] = -k
        K[:, 1, 1] = -controller.b * v * sinc(e[:, 2])
        K[:, 1, 2] = -k
        return K
    if isinstance(controller, KanayamaController):
        K[:, 0, 0] = -controller.K_x
        K[:, 1, 1] = -controller.K_y * v
        K[:, 1, 2] = -controller.K_theta * v * sinc(e[:, 2])
        return K
    if isinstance(controller, LQRController):
        return np.array(controller._gains_now(float(t), ref, N))
    if isinstance(controller, BlendedGainController):
        z = controller.premises(e, ref)
        return np.asarray(controller.law.gains(z)).reshape(N, 2, 3)
    raise InvalidInputError(
        f"controller: no gain formula for {type(controller).__name__}; known: classical, "
        "ramsete, kanayama, lqr, type-1 and IT2 PDC"
    )


def hull_vertices(points, *, rtol: float = HULL_RTOL) -> np.ndarray:
    """Indices of points whose convex hull is that of all ``points``.

    The points are projected on their affine hull (SVD), the hull's vertices taken with qhull
    (`scipy.spatial.ConvexHull`) when that hull has at most 3 dimensions (all points are kept
    above), and every dropped point is checked by `hull_contains` to be a
    convex combination of the kept ones (a point that fails is kept), so the hull is never
    smaller than that of ``points``.

    Parameters
    ----------
    points : array_like, shape (N, d)
    rtol : float

    Returns
    -------
    numpy.ndarray of int, shape (V,)
    """
    from scipy.spatial import ConvexHull, QhullError

    X = np.asarray(points, dtype=float).reshape(len(points), -1)
    N = X.shape[0]
    if N <= 2:
        return np.arange(N)
    c = X.mean(axis=0)
    U, S, Vt = np.linalg.svd(X - c, full_matrices=False)
    scale = max(1.0, float(np.abs(X).max()))
    rank = int(np.sum(S > 1e-9 * scale * np.sqrt(N)))
    if rank == 0:
        return np.array([0])
    Y = (X - c) @ Vt[:rank].T
    if rank == 1:
        keep = np.unique([int(np.argmin(Y[:, 0])), int(np.argmax(Y[:, 0]))])
    elif rank > _HULL_MAX_DIM:
        # qhull's cost grows fast with the dimension, and a gain curve in general position
        # (the LQR's) has every point on its hull: keep them all
        keep = np.arange(N)
    else:
        try:
            keep = np.sort(ConvexHull(Y).vertices)
        except QhullError:
            keep = np.arange(N)
    dropped = np.setdiff1d(np.arange(N), keep)
    if dropped.size:
        inside = hull_contains(X[dropped], X[keep], rtol=rtol)
        keep = np.union1d(keep, dropped[~inside])
    return keep


def hull_contains(points, vertices, *, rtol: float = HULL_RTOL) -> np.ndarray:
    """Whether each point is a convex combination of ``vertices`` (one LP per point).

    ``find g >= 0, sum g = 1, V' g = x`` with `scipy.optimize.linprog` (HiGHS); a point counts
    as inside when the LP is feasible and the combination reproduces it to ``rtol`` times the
    vertices' scale ``max(1, max |V|)``.

    Parameters
    ----------
    points : array_like, shape (M, ...)
    vertices : array_like, shape (N, ...)
        Same trailing shape as ``points``.
    rtol : float

    Returns
    -------
    numpy.ndarray of bool, shape (M,)
    """
    from scipy.optimize import linprog

    P = np.asarray(points, dtype=float).reshape(len(points), -1)
    V = np.asarray(vertices, dtype=float).reshape(len(vertices), -1)
    if P.shape[1] != V.shape[1]:
        raise InvalidInputError(
            f"points: expected the vertices' size {V.shape[1]} per point but found {P.shape[1]}"
        )
    scale = max(1.0, float(np.abs(V).max()))
    A_eq = np.vstack([V.T, np.ones((1, V.shape[0]))])
    out = np.zeros(P.shape[0], dtype=bool)
    for j, x in enumerate(P):
        res = linprog(
            np.zeros(V.shape[0]),
            A_eq=A_eq,
            b_eq=np.concatenate([x, [1.0]]),
            bounds=(0, None),
            method="highs",
        )
        if res.status == 0:
            g = res.x
            out[j] = bool(np.abs(V.T @ g - x).max() <= rtol * scale and abs(g.sum() - 1) <= rtol)
    return out


def certify_controller(
    controller,
    reference,
    *,
    box=ERROR_BOX,
    e0=None,
    name: str | None = None,
    t_final=None,
    conditions: str = "tanaka-wang",
    polya_degree: int | None = None,
    max_decay: bool = True,
    model=None,
    design: bool = False,
    it2_design=None,
    time_varying: bool = True,
) -> ControllerCertificate:
    """Certify ``controller``'s gains on the T-S model of ``reference`` and give its region.

    Three problems on the gain set (`gain_set`), each decided by
    `fuzzypdc.synthesis.certify_gains` (numpy certificate; ``"infeasible"`` only from
    Clarabel's proof): feasibility (some ``P``: the verdict), for each initial error the
    feasibility with ``e0`` and ``region_box = box`` (a level set through ``e0`` inside the box:
    "certified for this start"), and the largest decay rate.  For an LQR without a common
    quadratic ``V`` (``time_varying``), a time-varying ``V = e' P(t) e`` on its own gain table
    is tried next (`fuzzypdc.robot.time_varying`), for the whole horizon and every start.  The
    level set reported is the first start's ``P`` when that start is certified, else the
    feasibility ``P``.

    Parameters
    ----------
    controller : Controller
    reference : fuzzypdc.robot.paths.Reference
    box : sequence of 3 floats, keyword-only  [m, m, rad]
        Error box of the T-S region.
    e0 : array_like, shape (3,) or (M, 3), optional, keyword-only
        Initial errors whose start is checked.
    name : str, optional, keyword-only
        Default ``controller.name``.
    t_final : float, optional, keyword-only  [s]
        Simulated horizon (default the reference's duration).
    conditions : {"tanaka-wang", "tuan", "all-pairs", "liu-zhang", "polya"}, keyword-only
        Condition family for perfect matching (a design is re-checked under its own family:
        a Liu-Zhang design may have no Tanaka-Wang certificate).
    polya_degree : int, optional, keyword-only
        Degree of ``conditions="polya"`` (default that of `fuzzypdc.synthesis.certify_gains`).
    max_decay : bool, keyword-only
        Also bisect for the largest certified decay rate.
    model : TSModel, optional, keyword-only
        The reference's T-S model (default built from ``reference`` and ``box``).
    design : bool, keyword-only
        The gains come from an LMI design (a type-1 PDC of `fuzzypdc.robot.design`): the
        method is then called ``"design"`` (an AutoPDC controller always is).
    it2_design : (IT2Design, IT2TSModel), optional, keyword-only
        For an IT2 controller: its design and model.  When the fixed-gain independent
        matching does not certify the gains, the design's own imperfect-matching certificate
        (`fuzzypdc.synthesis.it2.certify_it2`, LMI blocks and ratio bounds) is used instead, if
        it passes and the model's outer bounds contain the reference model's (then the plant
        on this reference is one of the plants that certificate covers): method ``"design"``,
        its ``P`` and decay rate.
    time_varying : bool, keyword-only
        For an `LQRController` whose gains have no common quadratic ``V``: try the
        time-varying ``V = e' P(t) e`` (method ``"fixed-gain, time-varying P(t)"``), claimed
        only on rigorous premise ranges and a horizon that ends with the reference.

    Returns
    -------
    ControllerCertificate
    """
    from fuzzypdc.ts.analysis import certified_region

    name = str(name or getattr(controller, "name", type(controller).__name__))
    box = check_box(box)
    starts = None
    if e0 is not None:
        starts = np.atleast_2d(check_finite("e0", as_array("e0", e0, ndim=(1, 2))))
        if starts.shape[-1] != 3:
            raise InvalidInputError(
                f"e0: expected shape (3,) or (M, 3) = (e_x, e_y, e_theta) but found "
                f"{tuple(np.shape(e0))}"
            )
    reason = not_applicable(controller)
    if reason is not None:
        return ControllerCertificate(
            name=name,
            method=f"{NOT_APPLICABLE}: {reason}",
            verdict=NOT_APPLICABLE,
            box=box,
            message=reason,
        )
    failed = _failed_design(controller, reference)
    if failed is not None:
        return ControllerCertificate(
            name=name, method="design", verdict=failed.status, box=box, message=failed.message
        )
    if model is None:
        model = robot_ts_model(reference, box=box)
    gs = gain_set(controller, reference, box=box, t_final=t_final, model=model)
    method = _method(controller, gs, design)
    base = dict(
        name=name, method=method, n_vertices=gs.n_vertices, box=box, parameters=gs.parameters
    )
    feas = _certify(gs, (conditions, polya_degree), objective="feasibility")
    if not feas.certified:
        own = None if it2_design is None else _it2_own(it2_design, model, starts, base)
        if own is not None:
            return own
        if isinstance(controller, LQRController) and time_varying:
            tv = _lqr_time_varying(controller, reference, box, starts, t_final, base, feas)
            if tv is not None:
                return tv
        return ControllerCertificate(verdict=feas.status, message=feas.message, **base)
    P = np.asarray(feas.P, dtype=float)
    start_ok, start_P, start_verdicts = None, None, None
    if starts is not None:
        start_ok = np.zeros(starts.shape[0], dtype=bool)
        start_verdicts = []
        for j, x0 in enumerate(starts):
            # only the verdict and P of a start are kept: no diagnosis of an infeasible one
            d = _certify(
                gs,
                (conditions, polya_degree),
                objective="feasibility",
                e0=x0,
                region_box=box,
                diagnose=False,
            )
            start_ok[j] = bool(d.certified)
            start_verdicts.append(str(d.status))
            if d.certified and start_P is None and j == 0:
                start_P = np.asarray(d.P, dtype=float)
    if start_P is not None:
        P = start_P
    region = certified_region(P, box)
    V0 = None if starts is None else np.asarray(region.value(starts), dtype=float)
    rate = None
    if max_decay:
        d = _certify(gs, (conditions, polya_degree), objective="max-decay")
        rate = float(d.decay_rate) if d.certified and d.decay_rate is not None else None
    msg = f"{gs.n_vertices} gain(s), {gs.proof}; a quadratic Lyapunov function certifies them"
    if start_ok is not None:
        msg += f"; {int(start_ok.sum())} of {len(start_ok)} initial error(s) certified"
    return ControllerCertificate(
        verdict=feas.status,
        decay_rate=rate,
        level=float(region.level),
        semi_axes=region.semi_axes(),
        binding=int(region.binding),
        V0=V0,
        start_certified=start_ok,
        start_verdicts=None if start_verdicts is None else tuple(start_verdicts),
        P=P,
        message=msg,
        **base,
    )


# ------------------------------------------------------------------------------ helpers


def _lqr_time_varying(controller, reference, box, starts, t_final, base, feas):
    """The LQR's certificate by a time-varying ``V = e' P(t) e`` on its own gain table.

    Tried when no common quadratic ``V`` exists (``feas``, proved by Clarabel): ``P(t)`` piecewise
    linear on the LQR's grid, per-interval T-S models of the reference
    (`fuzzypdc.robot.time_varying.certify_lqr_time_varying`), every start in the level set
    ``{e' P(0) e <= 1}`` and the tube inside the box.  Claimed only on premise ranges with
    rigorous padding and when the horizon ends with the reference (the certificate holds on
    ``[0, duration]``); otherwise None, and the message of the common-P verdict says why not.
    """
    from fuzzypdc.robot.time_varying import certify_lqr_time_varying

    T = float(reference.duration)
    horizon = T if t_final is None else float(t_final)
    if horizon > T * (1.0 + 1e-9):
        return None
    e0 = None if starts is None else np.atleast_2d(starts)
    res, ranges = certify_lqr_time_varying(
        controller, reference, box=box, e0=e0, require_rigorous=True
    )
    if res is None or not res.certified:
        return None
    n = int(ranges.times.size - 1)
    V0 = None
    ok = None
    if e0 is not None:
        V0 = np.einsum("qi,ij,qj->q", e0, res.P[0], e0)
        ok = V0 <= 1.0 + 1e-9
    return ControllerCertificate(
        **{**base, "method": "fixed-gain, time-varying P(t)", "n_vertices": n + 1},
        verdict="certified",
        level=1.0,
        V0=V0,
        start_certified=ok,
        P=np.asarray(res.P[0], dtype=float),
        message=(
            f"no common quadratic V exists ({feas.status}); a time-varying V = e' P(t) e, "
            f"P piecewise linear on the LQR's {n + 1}-node gain table, certifies the schedule on "
            f"[0, {T:g}] s with per-interval T-S models (premise ranges padded by rigorous rate "
            "bounds), every start inside {e' P(0) e <= 1} and the tube inside the box"
        ),
    )


def _it2_own(it2_design, model, starts, base) -> ControllerCertificate | None:
    """The IT2 design's own certificate on ``model``'s reference, or None when it does not hold."""
    from fuzzypdc.synthesis.it2 import certify_it2
    from fuzzypdc.ts.analysis import certified_region

    d, it2_model = it2_design
    if not d.certified:
        return None
    cert, ratio = certify_it2(d, it2_model)
    outer = it2_model.outer
    slack = _COVER_RTOL * np.maximum(1.0, np.maximum(np.abs(outer.low), np.abs(outer.high)))
    inside = bool(
        np.all(outer.low <= model.low + slack) and np.all(outer.high >= model.high - slack)
    )
    if not (cert.passed and (ratio is None or ratio.passed) and inside):
        return None
    region = certified_region(d.P, base["box"])
    V0 = None if starts is None else np.asarray(region.value(starts), dtype=float)
    ok = None if starts is None else np.asarray(region.contains(starts), dtype=bool).reshape(-1)
    return ControllerCertificate(
        **{**base, "method": "design", "n_vertices": int(np.asarray(d.F).shape[0])},
        verdict="certified",
        decay_rate=float(d.decay_rate) if d.decay_rate else None,
        level=float(region.level),
        semi_axes=region.semi_axes(),
        binding=int(region.binding),
        V0=V0,
        start_certified=ok,
        P=np.asarray(d.P, dtype=float),
        message=(
            f"the IT2 design's own certificate ({d.matching} matching, ratio bounds checked) on "
            "its family model, whose outer bounds contain this reference's; the fixed-gain "
            "independent matching does not certify these gains"
        ),
    )


def _certify(gs: GainSet, conditions, **options):
    """`fuzzypdc.synthesis.certify_gains` on a gain set; ``conditions`` is ``(family, degree)``."""
    from fuzzypdc.synthesis import certify_gains

    kw = dict(options)
    if gs.matching == "perfect":
        family, degree = conditions
        kw["conditions"] = family
        if family == "polya" and degree is not None:
            kw["polya_degree"] = degree
    return certify_gains(gs.model, gs.gains, matching=gs.matching, **kw)


def _method(controller, gs: GainSet, design: bool) -> str:
    from fuzzypdc.robot.controllers.auto_pdc import AutoPDCController

    if design or isinstance(controller, AutoPDCController):
        return "design"
    return "fixed-gain, perfect matching" if gs.matching == "perfect" else "fixed-gain, independent"


def _failed_design(controller, reference):
    """The uncertified `Design` of an AutoPDC controller for ``reference`` (None otherwise)."""
    from fuzzypdc.robot.controllers.auto_pdc import AutoPDCController

    if isinstance(controller, AutoPDCController):
        rd = controller.design_for(reference)
        if not rd.certified:
            return rd.design
    return None


def _resolved(controller, reference):
    """An AutoPDC controller's certified PDC controller for ``reference``; others unchanged."""
    from fuzzypdc.robot.controllers.auto_pdc import AutoPDCController

    if isinstance(controller, AutoPDCController):
        rd = controller.design_for(reference)
        if not rd.certified:
            raise InvalidInputError(
                f"controller {controller.name!r}: its design for this reference is not "
                f"certified ({rd.design.status}); it applies no gains"
            )
        return rd.controller()
    return controller


def _sq_range(lo: float, hi: float) -> tuple[float, float]:
    """Range of ``x^2`` for ``x`` in ``[lo, hi]``."""
    low = 0.0 if lo <= 0.0 <= hi else min(lo * lo, hi * hi)
    return low, max(lo * lo, hi * hi)


def _corners(f, a: tuple, b: tuple) -> np.ndarray:
    """``f`` at the 4 corners of ``[a0, a1] x [b0, b1]``, duplicates removed, shape (V, 2, 3)."""
    K = np.array([f(x, y) for x in a for y in b], dtype=float)
    return np.unique(K.round(15), axis=0) if K.size else K


def _classical_set(c: ClassicalController, rng: dict, model) -> GainSet:
    v, w = rng["v_R"], rng["omega_R"]
    w2, v2 = _sq_range(*w), _sq_range(*v)
    wn = (float(np.sqrt(w2[0] + c.g * v2[0])), float(np.sqrt(w2[1] + c.g * v2[1])))

    def K(omega_n, v_R):
        k1 = 2.0 * c.zeta * omega_n
        return [[-k1, 0.0, 0.0], [0.0, -c.g * v_R, -k1]]

    return GainSet(
        gains=_corners(K, wn, v),
        matching="independent",
        model=model,
        parameters={"omega_n": wn, "v_R": tuple(v)},
        proof="K affine in (omega_n, v_R), corners of their box",
    )


def _ramsete_set(c: RamseteController, rng: dict, box, model) -> GainSet:
    v, w = rng["v_R"], rng["omega_R"]
    w2, v2 = _sq_range(*w), _sq_range(*v)
    k = (
        float(2.0 * c.zeta * np.sqrt(w2[0] + c.b * v2[0])),
        float(2.0 * c.zeta * np.sqrt(w2[1] + c.b * v2[1])),
    )
    p_lo, p_hi = z2_range(v[0], v[1], box=box)
    p = (float(p_lo), float(p_hi))

    def K(kk, pp):
        return [[-kk, 0.0, 0.0], [0.0, -c.b * pp, -kk]]

    return GainSet(
        gains=_corners(K, k, p),
        matching="independent",
        model=model,
        parameters={"k": k, "v_R sinc(e_theta)": p},
        proof="K affine in (k, v_R sinc(e_theta)), corners of their box",
    )


def _kanayama_set(c: KanayamaController, rng: dict, box, model) -> GainSet:
    v = rng["v_R"]
    s = (float(sinc(box[2])), 1.0)

    def K(vv, ss):
        return [[-c.K_x, 0.0, 0.0], [0.0, -c.K_y * vv, -c.K_theta * vv * ss]]

    return GainSet(
        gains=_corners(K, v, s),
        matching="independent",
        model=model,
        parameters={"v_R": tuple(v), "sinc(e_theta)": s},
        proof="K multi-affine in (v_R, sinc(e_theta)), corners of their box",
    )


def _lqr_set(c: LQRController, reference, t_final, model) -> GainSet:
    fresh = replace(c)  # a controller of its own: reset writes the gain table
    fresh.reset(reference, 1)
    times, K, rest = fresh._table
    K = np.asarray(K, dtype=float)
    if K.ndim == 4:
        if K.shape[1] != 1:
            raise InvalidInputError(
                f"reference: expected one path but the LQR table has {K.shape[1]}; certify "
                "each path of a batched reference on its own"
            )
        K = K[:, 0]
    grid = K
    T = float(reference.duration)
    if t_final is not None and float(t_final) > T * (1 + 1e-12):
        grid = np.concatenate([K, np.asarray(rest, dtype=float)[None]], axis=0)
    keep = hull_vertices(grid.reshape(len(grid), -1))
    return GainSet(
        gains=grid[keep],
        matching="independent",
        model=model,
        parameters={"n_grid": int(len(times)), "hull_vertices": int(len(keep))},
        proof="the applied gain interpolates the Riccati gains of the grid linearly in time",
    )


def _pdc_set(c: BlendedGainController, model) -> GainSet:
    F = np.asarray(c.F, dtype=float)
    if isinstance(c, PDCController) and _covers(c, model):
        return GainSet(
            gains=F,
            matching="perfect",
            model=c.model,
            parameters={"n_rules": int(F.shape[0])},
            proof="the PDC gains with the plant's grades on the controller's own model",
        )
    return GainSet(
        gains=F,
        matching="independent",
        model=model,
        parameters={"n_rules": int(F.shape[0])},
        proof="K = sum_j k_j F_j with convex weights k_j",
    )


def _covers(c: PDCController, model) -> bool:
    """A type-1 PDC on the robot's premises whose model's bounds contain ``model``'s."""
    from fuzzypdc.robot.tracking import premises as robot_premises

    own = c.model
    if c.premises is not robot_premises or own.n_premises != model.n_premises:
        return False
    if tuple(own.names) != tuple(model.names) or own.n_rules != model.n_rules:
        return False
    low, high = np.asarray(own.low, dtype=float), np.asarray(own.high, dtype=float)
    slack = _COVER_RTOL * np.maximum(1.0, np.maximum(np.abs(low), np.abs(high)))
    return bool(np.all(low <= model.low + slack) and np.all(high >= model.high - slack))
