"""The robot's tracking-error T-S model: premises, their bounds from the reference, 16 rules.

With the feedforward ``u_F = (v_R cos e_theta, omega_R)`` the error dynamics are exactly
``e' = A(z) e + B(z) u_B`` (SPEC section 3) with

    ``A(z) = [[0, z_1, 0], [-z_1, 0, z_2], [0, 0, 0]]``,
    ``B(z) = [[-1, z_3], [0, -z_4], [0, -1]]``,

and premises ``z_1 = omega_R``, ``z_2 = v_R sinc(e_theta)``, ``z_3 = e_y``, ``z_4 = e_x``.
Both matrices are affine in ``z``, so the sector-nonlinearity model of `fuzzypdc.ts.model` with
bounds taken from the reference and from an error box is exact inside them (SPEC section 5).
Rule ``i`` takes ``z_1`` at its high bound when bit 3 of ``i`` is set, ..., ``z_4`` when bit 0 is.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from fuzzypdc._validation import as_array, check_finite, check_keywords, check_positive, check_shape
from fuzzypdc.errors import InvalidInputError
from fuzzypdc.robot.kinematics import sinc
from fuzzypdc.synthesis.reduced import split_premises
from fuzzypdc.ts.analysis import CertifiedRegion, certified_region
from fuzzypdc.ts.it2 import IT2Premise, IT2TSModel
from fuzzypdc.ts.model import PremiseVariable, TSModel

__all__ = [
    "ERROR_BOX",
    "robot_it2_model",
    "robot_it2_model_from_ranges",
    "PREMISE_NAMES",
    "check_box",
    "premise_bounds",
    "premises_from_ranges",
    "z2_range",
    "pad_range",
    "premises",
    "robot_ts_model",
    "robot_ts_model_from_premises",
    "robot_coefficients",
    "ScenarioCertificate",
    "scenario_certificate",
    "SelectedPremises",
    "reduced_robot_model",
]

#: The paper's operating region ``|e_x|, |e_y| <= 0.2 m``, ``|e_theta| <= pi/2 rad``.
ERROR_BOX = (0.2, 0.2, np.pi / 2)
#: Names of the four premises, in rule-bit order (``z_1`` most significant).
PREMISE_NAMES = ("omega_R", "v_R sinc(e_theta)", "e_y", "e_x")

# A degenerate premise range (a straight path has omega_R = 0 everywhere) is widened by this
# much, relative to max(1, |value|), so that the two sector sets stay defined; the model is
# exact on the widened range as well.
_DEGENERATE_PAD = 1e-6


def check_box(box) -> np.ndarray:
    """Validate an error box ``(b_x [m], b_y [m], b_theta [rad])`` with ``0 < b_theta <= pi``."""
    box = check_finite("box", as_array("box", box, ndim=1))
    if box.shape != (3,):
        raise InvalidInputError(
            f"box: expected shape (3,) = (|e_x| max [m], |e_y| max [m], |e_theta| max [rad]) "
            f"but found {tuple(box.shape)}"
        )
    for name, b in zip(("box[0] (e_x)", "box[1] (e_y)", "box[2] (e_theta)"), box):
        check_positive(name, b)
    if box[2] > np.pi:
        raise InvalidInputError(
            f"box[2] (e_theta): expected at most pi rad (sinc must stay >= 0) but found {box[2]!r}"
        )
    return box


def premise_bounds(reference, *, box=ERROR_BOX, n: int = 2001) -> tuple[PremiseVariable, ...]:
    """Bounds of the four premises for a reference and an error box (SPEC section 5).

    ``z_1 = omega_R`` in ``[min omega_R, max omega_R]`` over the path; ``z_2 = v_R sinc(e_theta)``
    over ``v_R in [min v_R, max v_R]`` and ``sinc(e_theta) in [sinc(b_theta), 1]`` (for a forward
    path ``[min v_R * sinc(b_theta), max v_R]``); ``z_3 = e_y in [-b_y, b_y]``,
    ``z_4 = e_x in [-b_x, b_x]``.

    Parameters
    ----------
    reference : fuzzypdc.robot.paths.Reference
        Path and time law.  The extremes are those of ``reference.summary()`` joined with the
        values sampled on ``n`` equally spaced times over ``[0, duration]``.
    box : sequence of 3 floats  [m, m, rad]
        Error box ``(b_x, b_y, b_theta)``, ``0 < b_theta <= pi``.
    n : int
        Number of sample times used to cross-check the summary's extremes.

    Returns
    -------
    tuple of 4 PremiseVariable
        In the order of `PREMISE_NAMES`.
    """
    box = check_box(box)
    n = int(n)
    if n < 2:
        raise InvalidInputError(f"n: expected an integer >= 2 but found {n!r}")
    s = reference.summary()
    t = np.linspace(0.0, float(reference.duration), n)
    ref = reference.sample(t)
    v = np.asarray(ref.v_R, dtype=float)
    w = np.asarray(ref.omega_R, dtype=float)
    v_lo = min(float(s["v_R_min"]), float(v.min()))
    v_hi = max(float(s["v_R_max"]), float(v.max()))
    w_lo = min(float(s["omega_R_min"]), float(w.min()))
    w_hi = max(float(s["omega_R_max"]), float(w.max()))
    return premises_from_ranges(v_R=(v_lo, v_hi), omega_R=(w_lo, w_hi), box=box)


def premises_from_ranges(*, v_R, omega_R, box=ERROR_BOX) -> tuple[PremiseVariable, ...]:
    """The four premises from ranges of ``v_R`` [m/s] and ``omega_R`` [rad/s] and a box.

    Parameters
    ----------
    v_R, omega_R : (float, float)
        ``(min, max)`` over the reference (or a family of references).
    box : sequence of 3 floats  [m, m, rad]

    Returns
    -------
    tuple of 4 PremiseVariable
    """
    box = check_box(box)
    v_lo, v_hi = (float(x) for x in v_R)
    w_lo, w_hi = (float(x) for x in omega_R)
    for name, lo, hi in (("v_R", v_lo, v_hi), ("omega_R", w_lo, w_hi)):
        if not (np.isfinite(lo) and np.isfinite(hi)) or lo > hi:
            raise InvalidInputError(
                f"{name}: expected a finite range (min, max) with min <= max but found ({lo}, {hi})"
            )
    w = pad_range(w_lo, w_hi)
    z2 = pad_range(*z2_range(v_lo, v_hi, box=box))
    return (
        PremiseVariable(PREMISE_NAMES[0], float(w[0]), float(w[1])),
        PremiseVariable(PREMISE_NAMES[1], float(z2[0]), float(z2[1])),
        PremiseVariable(PREMISE_NAMES[2], -box[1], box[1]),
        PremiseVariable(PREMISE_NAMES[3], -box[0], box[0]),
    )


def z2_range(v_R_min, v_R_max, *, box=ERROR_BOX) -> tuple[np.ndarray, np.ndarray]:
    """Range of ``z_2 = v_R sinc(e_theta)`` over ``v_R`` in a range and ``e_theta`` in the box.

    ``sinc(e_theta)`` runs over ``[sinc(b_theta), 1]`` for ``|e_theta| <= b_theta <= pi``, and
    ``z_2`` is bilinear in ``(v_R, sinc)``, so its bounds are at the four corners
    ``v_R_min sinc(b_theta), v_R_min, v_R_max sinc(b_theta), v_R_max`` (SPEC section 5); for a
    forward path that is ``[v_R_min sinc(b_theta), v_R_max]``.

    Parameters
    ----------
    v_R_min, v_R_max : float or array_like, shape (N,)  [m/s]
        One path's range or one per path.
    box : sequence of 3 floats  [m, m, rad]
        Error box; only ``b_theta`` enters.

    Returns
    -------
    low, high : ndarray, shape of the inputs  [m/s]
    """
    s_lo = float(sinc(check_box(box)[2]))
    v_lo, v_hi = np.asarray(v_R_min, dtype=float), np.asarray(v_R_max, dtype=float)
    corners = np.stack([v_lo * s_lo, v_lo, v_hi * s_lo, v_hi], axis=-1)
    return corners.min(axis=-1), corners.max(axis=-1)


def pad_range(low, high) -> tuple[np.ndarray, np.ndarray]:
    """Widen a degenerate premise range so that its two sector sets stay defined.

    A range narrower than ``1e-6 max(1, |low|, |high|)`` (a straight path has ``omega_R = 0``
    everywhere) becomes that wide about its middle; wider ranges are returned unchanged. The
    sector model is exact on the widened range as well.

    Parameters
    ----------
    low, high : float or array_like, same shape

    Returns
    -------
    low, high : ndarray, the broadcast shape of the inputs
    """
    low, high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    scale = np.maximum(1.0, np.maximum(np.abs(low), np.abs(high)))
    thin = high - low < _DEGENERATE_PAD * scale
    mid = 0.5 * (low + high)
    return (
        np.where(thin, mid - _DEGENERATE_PAD * scale, low),
        np.where(thin, mid + _DEGENERATE_PAD * scale, high),
    )


def premises(e, ref) -> np.ndarray:
    """Premise values ``z = (omega_R, v_R sinc(e_theta), e_y, e_x)``.

    Parameters
    ----------
    e : array_like, shape (3,) or (N, 3) (any leading shape)
        Tracking errors ``(e_x, e_y, e_theta)`` [m, m, rad].
    ref : fuzzypdc.robot.paths.ReferenceSample
        Anything with ``v_R`` [m/s] and ``omega_R`` [rad/s] broadcasting to ``e[..., 0]``.

    Returns
    -------
    z : numpy.ndarray, shape (4,) or (N, 4)
    """
    e = np.asarray(e, dtype=float)
    if e.ndim == 0 or e.shape[-1] != 3:
        raise InvalidInputError(
            f"e: expected shape (..., 3) = (e_x, e_y, e_theta) but found {tuple(e.shape)}"
        )
    v_R = np.asarray(ref.v_R, dtype=float)
    omega_R = np.asarray(ref.omega_R, dtype=float)
    shape = np.broadcast_shapes(e.shape[:-1], v_R.shape, omega_R.shape)
    z = np.empty(shape + (4,))
    z[..., 0] = omega_R
    z[..., 1] = v_R * sinc(e[..., 2])
    z[..., 2] = e[..., 1]
    z[..., 3] = e[..., 0]
    return z


def robot_coefficients():
    """Coefficients of the affine ``A(z)``, ``B(z)`` of the tracking error (SPEC section 3).

    Returns
    -------
    A0 : numpy.ndarray, shape (3, 3)
    A_coef : numpy.ndarray, shape (4, 3, 3)
    B0 : numpy.ndarray, shape (3, 2)
    B_coef : numpy.ndarray, shape (4, 3, 2)
        ``A(z) = A0 + sum_j z_j A_coef[j]``, ``B(z) = B0 + sum_j z_j B_coef[j]``.
    """
    A0 = np.zeros((3, 3))
    A_coef = np.zeros((4, 3, 3))
    A_coef[0, 0, 1], A_coef[0, 1, 0] = 1.0, -1.0  # omega_R
    A_coef[1, 1, 2] = 1.0  # v_R sinc(e_theta)
    B0 = np.array([[-1.0, 0.0], [0.0, 0.0], [0.0, -1.0]])
    B_coef = np.zeros((4, 3, 2))
    B_coef[2, 0, 1] = 1.0  # e_y
    B_coef[3, 1, 1] = -1.0  # e_x
    return A0, A_coef, B0, B_coef


def robot_ts_model_from_premises(premise_vars: Sequence[PremiseVariable]) -> TSModel:
    """The 16-rule T-S model of the tracking error for given premise bounds.

    Parameters
    ----------
    premise_vars : sequence of 4 PremiseVariable
        In the order of `PREMISE_NAMES` (for example from `premise_bounds`, or outer bounds of
        a family of paths for an interval type-2 design).

    Returns
    -------
    TSModel
        ``A (16, 3, 3)``, ``B (16, 3, 2)``.
    """
    premise_vars = tuple(premise_vars)
    if len(premise_vars) != 4:
        raise InvalidInputError(
            f"premise_vars: expected 4 premises {list(PREMISE_NAMES)} but found {len(premise_vars)}"
        )
    return TSModel.from_sector_nonlinearity(*robot_coefficients(), premise_vars)


def robot_ts_model(reference, *, box=ERROR_BOX, n: int = 2001) -> TSModel:
    """The 16-rule T-S model of SPEC section 5 for a reference and an error box.

    Parameters
    ----------
    reference : fuzzypdc.robot.paths.Reference
    box : sequence of 3 floats  [m, m, rad]
        ``(b_x, b_y, b_theta)``; the model is exact for ``|e_x| <= b_x``, ``|e_y| <= b_y``,
        ``|e_theta| <= b_theta`` along this reference.
    n : int
        Sample count passed to `premise_bounds`.

    Returns
    -------
    TSModel
    """
    return robot_ts_model_from_premises(premise_bounds(reference, box=box, n=n))


@dataclass(frozen=True)
class ScenarioCertificate:
    """Whether a certified design covers a scenario's initial error.

    Attributes
    ----------
    certified : bool
        ``V(e_0) = e_0^T P e_0 <= c``: the trajectory stays in the level set, hence in the error
        box where the T-S model is exact, and the design's certificate applies to it.
    V0 : float
        ``e_0^T P e_0``.
    region : CertifiedRegion
        The largest level set of ``V`` inside the box.
    message : str
    """

    certified: bool
    V0: float
    region: CertifiedRegion
    message: str


def scenario_certificate(P, e0, *, box=ERROR_BOX) -> ScenarioCertificate:
    """Check that a scenario's initial error lies in a design's certified region.

    Parameters
    ----------
    P : array_like, shape (3, 3)
        Lyapunov matrix of a design whose LMIs were certified on the T-S model built with the same
        ``box`` (a design that failed its own check certifies nothing, whatever this returns).
    e0 : array_like, shape (3,)
        Initial error ``(e_x, e_y, e_theta)`` [m, m, rad].
    box : sequence of 3 floats  [m, m, rad]

    Returns
    -------
    ScenarioCertificate
    """
    region = certified_region(P, check_box(box))
    e0 = check_finite("e0", as_array("e0", e0, ndim=1))
    V0 = float(region.value(e0))
    ok = bool(V0 <= region.level * (1 + 1e-12))
    if ok:
        msg = (
            f"e0 = {e0.tolist()} is inside the certified region (V(e0) = {V0:.4g} <= "
            f"c = {region.level:.4g}): the certificate applies to this scenario"
        )
    else:
        msg = (
            f"e0 = {e0.tolist()} is outside the certified region (V(e0) = {V0:.4g} > "
            f"c = {region.level:.4g}, binding state {region.binding}): the trajectory may leave "
            "the error box, where the T-S model is not exact; do not call this run certified"
        )
    return ScenarioCertificate(certified=ok, V0=V0, region=region, message=msg)


# ------------------------------------------------------------------ local approximation


@dataclass(frozen=True)
class SelectedPremises:
    """Premise function of a reduced controller: `premises` restricted to some columns.

    A picklable callable ``(e, ref) -> z[..., indices]`` for
    `fuzzypdc.robot.controllers.pdc.PDCController` (``premises=`` option).

    Parameters
    ----------
    indices : tuple of int
        Positions in `PREMISE_NAMES` of the premises kept, in order.
    """

    indices: tuple[int, ...]

    def __call__(self, e, ref) -> np.ndarray:
        return premises(e, ref)[..., list(self.indices)]


def reduced_robot_model(model: TSModel, *, keep=PREMISE_NAMES[:2], at=None) -> TSModel:
    """Local approximation: keep some premises, freeze the others at the operating point.

    For the robot the operating point is ``e = 0``; dropping ``e_y`` and ``e_x`` (which enter
    only ``B``) gives the 4-rule model over ``(omega_R, v_R sinc(e_theta))`` with the constant
    input matrix ``B = [[-1, 0], [0, 0], [0, -1]]`` of the linearisation.

    Parameters
    ----------
    model : TSModel
        Full model (for example from `robot_ts_model`).
    keep : sequence of str
        Names of the premises kept.
    at : mapping of str to float, optional
        Values of the dropped premises (default 0, the operating point ``e = 0``).

    Returns
    -------
    TSModel
        The reduced model; it is *not* exact for the full error dynamics, see
        `fuzzypdc.synthesis.reduced.robust_reduced_design` for a controller that is
        nevertheless certified against the full model.
    """
    _, dropped = split_premises(model, keep)
    at = dict(at or {})
    values = {model.names[j]: float(at.pop(model.names[j], 0.0)) for j in dropped}
    if at:
        raise InvalidInputError(f"at: {sorted(at)} are not dropped premises of the model")
    return model.fix_premises(values)


# ------------------------------------------------------------------ interval type-2 model


def robot_it2_model(ranges, *, box=ERROR_BOX, outer=None) -> IT2TSModel:
    """The robot's 16-rule IT2 model for a family's per-path premise ranges.

    Parameters
    ----------
    ranges : fuzzypdc.robot.family.PremiseRanges
        Per-path ``[a_p, b_p]`` of ``omega_R`` and ``v_R sinc(e_theta)``.
    box : sequence of 3 floats  [m, m, rad]
        Error box; ``e_y``, ``e_x`` stay type-1 on ``[-b_y, b_y]``, ``[-b_x, b_x]``.
    outer : dict, optional
        ``{"omega_R": (lo, hi), "v_R sinc(e_theta)": (lo, hi)}`` outer bounds that replace the
        family's ``a_min``, ``b_max`` when they are wider (e.g. refined over the continuous
        uncertainty set by `fuzzypdc.robot.family.UncertaintySet.outer_extremes`).

    Returns
    -------
    IT2TSModel
    """
    box = check_box(box)
    return robot_it2_model_from_ranges(ranges.names, ranges.low, ranges.high, box=box, outer=outer)


def robot_it2_model_from_ranges(names, low, high, *, box=ERROR_BOX, outer=None) -> IT2TSModel:
    """As `robot_it2_model`, from arrays ``low, high`` of shape (N, 2)."""
    box = check_box(box)
    low = check_shape("low", as_array("low", low), (None, 2))
    high = check_shape("high", as_array("high", high), (None, 2))
    outer = dict(outer or {})
    check_keywords("outer", outer, tuple(names))
    prem = []
    for j, name in enumerate(names):
        p = IT2Premise.from_ranges(name, low[:, j], high[:, j])
        if name in outer:
            lo, hi = (float(v) for v in outer[name])
            p = replace(p, a_min=min(p.a_min, lo), b_max=max(p.b_max, hi))
        prem.append(p)
    prem.append(IT2Premise.type1(PremiseVariable("e_y", -box[1], box[1])))
    prem.append(IT2Premise.type1(PremiseVariable("e_x", -box[0], box[0])))
    return IT2TSModel.from_sector_nonlinearity(*robot_coefficients(), prem)
