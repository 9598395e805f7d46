"""Interval type-2 PDC designs certified under imperfect premise matching (SPEC section 7).

The model, its footprints of uncertainty and its lower and upper firing strengths are those of
`fuzzypdc.ts.it2`; the controller blends them, ``k_j = (1 - m) h_j^lower + m h_j^upper``, so its
grades ``k_j`` differ from the plant's ``w_j``.

Certification under imperfect premise matching
----------------------------------------------
The controller's grades ``k_j`` are not the plant's ``w_j``.  Two certificates are offered:

``"all-pairs"``: ``Gamma_ij < 0`` for every ``i, j`` (SPEC section 7), grade-independent, through
`fuzzypdc.synthesis` (``V' = sum_ij w_i k_j x' Gamma_ij x < 0`` for any convex ``w`` and ``k``).

``"membership-dependent"``, in the style of the imperfect premise
matching conditions of Lam and Narimani [2]_, which Lam and Seneviratne [1]_ use for interval
type-2 systems.  Theorem (as implemented, with proof so that it can be checked): let
``rho_j >= 0`` be constants with ``k_j >= rho_j w_j`` at every time, ``k_j`` the grades the
controller applies and ``w_j`` the plant's grades at its true premises in the region (for a
controller evaluating at the true premises: ``k_j(z) >= rho_j w_j(z)`` for every ``z`` in the
region).  If there are ``X = X^T > 0``, ``M_j`` (or ``M_j = F_j X`` for given gains ``F_j``) and
symmetric ``Y_i`` with (``Gamma_ij = He(A_i X - B_i M_j) + 2 alpha X``)

    (C1)  ``Gamma_ij - Y_i < 0``                                  for all i, j,
    (C2)  ``T_ii < 0`` and ``T_ij + T_ji <= 0`` (i < j),
          with ``T_ij = rho_j Gamma_ij + (1 - rho_j) Y_i``

(or Tuan's relaxation of (C2): ``(2/(r-1)) T_ii + T_ij + T_ji < 0``, i != j), then ``P = X^{-1}``,
``F_j = M_j P`` give ``V' <= -2 alpha V`` for ``V = e^T P e`` wherever the premises are in the
region.  Proof: with ``xi = P e`` and ``sum_j k_j = sum_j w_j = 1``,
``sum_ij w_i k_j Gamma_ij = sum_ij w_i (k_j - rho_j w_j)(Gamma_ij - Y_i) + sum_ij w_i w_j T_ij``
(the ``Y_i`` terms add up to zero); the first sum is ``<= 0`` by (C1) and ``k_j - rho_j w_j >= 0``,
the second is ``< 0`` for ``xi != 0`` by (C2).  ``rho_j = 0`` gives back the all-pairs condition
and ``rho_j = 1`` (perfect matching) Tanaka and Wang's, so the condition interpolates between them,
and any all-pairs solution is feasible for it (take ``Y_i = -eps I``).
The proof never uses that ``k`` and ``w`` are evaluated at the same premise values: it needs
``k_j >= rho_j w_j`` between the grades the controller applies and the plant's, at every time.

What the controller is assumed to measure
-----------------------------------------
The ``model`` of `synthesize_it2`, `certify_it2` and of `fuzzypdc.synthesis.certify_gains` with
``matching="membership-dependent"`` says it, and ``rho`` and its check follow from it:

- an `fuzzypdc.ts.it2.IT2TSModel`: the controller evaluates its grades at the plant's *true*
  premise values; what it does not know is the plant's grade there (the footprint covers the
  grades of a family of plants, e.g. of paths unknown to the controller).  ``rho`` compares
  ``k_j(z)`` with ``w_j(z)`` at the same ``z`` (`fuzzypdc.ts.it2.check_ratio_bounds`).
- a `fuzzypdc.ts.matching.PremiseErrorMatching`: the controller evaluates its grades at a
  measurement ``z_hat`` with ``|z_hat_p - z_p| <= delta_p`` at every time, the plant's grades are
  those of the true ``z``, and the state in the feedback is exact.  ``rho`` bounds
  ``k_j(z_hat) / w_j(z)`` over every such pair (`fuzzypdc.ts.matching`), and its check samples
  pairs (`PremiseErrorMatching.check`).  The LMIs use the plant's vertex matrices.
- a `fuzzypdc.ts.parametric.ParametricMatching`: the plant's premises ``z(x, p)`` depend on a
  parameter ``p`` known only to lie in a box; the controller measures the state ``x`` exactly
  but not ``p``, and its grades ``k_j(x)`` are functions of the state only (the plant's grades
  at the nominal parameter, or the IT2 footprint over the parameter box).  ``rho`` is a
  rigorous lower bound of ``inf k_j(x) / w_j(x, p)`` over state box x parameter box (branch and
  bound with interval enclosures), and its check samples that product box
  (`ParametricMatching.check`).
- an `IT2TSModel` built by `fuzzypdc.ts.it2.IT2TSModel.from_parameter_box`
  (``controller_measures_premises=False``): its same-point ratio bounds do not apply, and the
  membership-dependent condition refuses it, naming `ParametricMatching` and the grade-free
  conditions (`fuzzypdc.ts.it2.require_measured_premises`).

``"all-pairs"`` (and ``matching="independent"`` of `fuzzypdc.synthesis.certify_gains`) assumes
nothing about the grades: it is valid whatever the controller measures.  The assumption of a
design is kept in `IT2Design.assumption` and said in its ``message``.

For an `IT2TSModel` the footprint enters through ``rho_j``: with the plant's outer-bound
grades ``g`` and the normalised IT2 grades ``lambda`` (lower) and ``mu`` (upper), each premise
``p`` and set ``s`` give the one-dimensional infima ``r^lower_{p,s} = inf lambda^s_p / g^s_p`` and
``r^upper_{p,s} = inf mu^s_p / g^s_p`` over ``[a_min, b_max]``, and

    ``rho_j = (1 - m) prod_p r^lower_{p, s_j(p)} + m prod_p r^upper_{p, s_j(p)}``

satisfies ``k_j >= rho_j w_j`` (products of nonnegative factors; type-1 premises have ratio 1).
The infima are taken on a dense grid (with the breakpoints and the limits at the ends) and then
lowered by the relative factor `RHO_SAFETY`; the certificate re-checks ``k_j - rho_j w_j >= 0``
on an independent sample of the region.  For a `PremiseErrorMatching` ``rho_j`` is the exact
closed form of `fuzzypdc.ts.matching` and the check samples pairs ``(z, z_hat)``.  The
objectives of type-1 apply unchanged: the decay rate
through ``Gamma_ij``; the guaranteed cost by replacing ``Gamma_ij`` with
``Gamma_ij + X Q X + M_j^T R M_j`` (convexity of ``u^T R u`` in the blend), written by Schur
complements; the input bound and the pole regions are per-rule and grade-independent.

References
----------
.. [1] H. K. Lam and L. D. Seneviratne, "Stability analysis of interval type-2 fuzzy-model-based
   control systems", IEEE Trans. Systems, Man, and Cybernetics, Part B, 38(3), 617-628, 2008.
.. [2] H. K. Lam and M. Narimani, "Stability analysis and performance design for
   fuzzy-model-based control system under imperfect premise matching", IEEE Trans. Fuzzy
   Systems, 17(4), 949-961, 2009.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, fields, replace

from fuzzypdc._validation import as_array, check_finite, check_shape
from fuzzypdc.errors import InvalidInputError
from fuzzypdc.synthesis._protocol import Solver
from fuzzypdc.synthesis.certificate import CHECK_REL_TOL, at_decay_rate, check
from fuzzypdc.synthesis.conditions import Conditions
from fuzzypdc.synthesis.options import SynthesisOptions, options_in
from fuzzypdc.synthesis.result import Design
from fuzzypdc.synthesis.status import CERTIFIED, UNDETERMINED
from fuzzypdc.ts.it2 import (
    IT2TSModel,
    RatioBounds,
    RatioCheck,
    _check_weight,
    check_ratio_bounds,
    require_measured_premises,
)
from fuzzypdc.ts.matching import PremiseErrorMatching
from fuzzypdc.ts.parametric import MEASUREMENT_ASSUMPTION, ParametricMatching

__all__ = [
    "MATCHING_CONDITIONS",
    "IT2Design",
    "synthesize_it2",
    "certify_it2",
    "measurement_assumption",
]

#: Certificates for imperfect premise matching that `synthesize_it2` offers.
MATCHING_CONDITIONS = ("membership-dependent", "all-pairs")


@dataclass(frozen=True, eq=False)
class IT2Design(Design):
    """A `fuzzypdc.synthesis.Design` for an IT2 model, with the matching certificate it used.

    Attributes (beyond those of `Design`)
    -------------------------------------
    matching : str
        ``"membership-dependent"`` or ``"all-pairs"`` (also in ``conditions``).
    relaxation : str
        Pair relaxation of (C2): ``"tanaka-wang"`` or ``"tuan"`` (membership-dependent only,
        else ``"none"``).
    weight_m : float
        Weight of the upper firing strengths in the controller.
    footprint : list of dict
        The model's footprint bounds.
    ratio : RatioBounds or None
        ``rho_j`` used (membership-dependent only).
    ratio_check : RatioCheck or None
        Independent check of ``k_j >= rho_j w_j`` on a sample of the region.
    assumption : str
        What the controller is assumed to measure (`measurement_assumption`), also said in
        ``message``.
    """

    matching: str = "membership-dependent"
    relaxation: str = "none"
    weight_m: float = 0.5
    footprint: list = field(default_factory=list)
    ratio: RatioBounds | None = None
    ratio_check: RatioCheck | None = None
    assumption: str = ""

    @property
    def certified(self) -> bool:
        """The LMI blocks passed the certificate and (membership-dependent) so did the ratios."""
        ok = super().certified
        if self.matching == "membership-dependent":
            ok = ok and self.ratio_check is not None and self.ratio_check.passed
        return ok

    def summary(self) -> dict:
        """JSON-friendly entry for ``results.json`` (``designs.type2``)."""
        out = super().summary()
        out["options"]["conditions"] = self.matching
        out.update(
            type="interval type-2 PDC",
            condition=self.matching,
            conditions=self.matching,
            matching_condition=self.matching,
            premise_bounds=[[f["a_min"], f["b_max"]] for f in self.footprint],
            relaxation=self.relaxation if self.matching == "membership-dependent" else None,
            theorem=_THEOREM[self.matching],
            weight_m=self.weight_m,
            footprint=self.footprint,
            ratio_bounds=None if self.ratio is None else self.ratio.to_dict(),
            ratio_check=None if self.ratio_check is None else self.ratio_check.to_dict(),
            assumption=self.assumption,
        )
        return out

    to_dict = summary


_THEOREM = {
    "membership-dependent": (
        "Gamma_ij - Y_i < 0 for all i, j and T_ii < 0, T_ij + T_ji <= 0 (or Tuan's relaxation) "
        "with T_ij = rho_j Gamma_ij + (1 - rho_j) Y_i, valid when k_j >= rho_j w_j holds between "
        "the grades the controller applies and the plant's, at every time in the region; "
        "imperfect premise matching after Lam and Narimani (IEEE TFS 17(4), 2009), as used for "
        "IT2 systems by Lam and Seneviratne (IEEE TSMC-B 38(3), 2008)"
    ),
    "all-pairs": (
        "Gamma_ij < 0 for all i, j: valid for any controller grades, whatever the controller "
        "measures (SPEC section 7)"
    ),
}


def synthesize_it2(
    model: IT2TSModel | PremiseErrorMatching | ParametricMatching,
    *,
    matching: str = "membership-dependent",
    relaxation: str = "tanaka-wang",
    weight_m: float | None = None,
    objective: str = "feasibility",
    decay_rate: float | None = None,
    Q=None,
    R=None,
    e0=None,
    input_bound: float | None = None,
    pole_region=None,
    region_box=None,
    max_gain: float | None = None,
    margin: float = 1e-6,
    e0_ellipsoid=None,
    K_ref=None,
    gain_weight=None,
    x_bounds: tuple[float, float] | None = None,
    backend: str = "conic",
    solver: str = "CLARABEL",
    fallback: str | None = "SCS",
    scaling="auto",
    max_decay_bounds: tuple[float, float] = (0.0, 100.0),
    tol: float = 1e-3,
    diagnose: bool = True,
    cost_lift: bool = False,
) -> IT2Design:
    """Design IT2 PDC gains certified for imperfect premise matching.

    The controller blends its lower and upper firing strengths (``k_j = (1 - m) h_j^lower +
    m h_j^upper``).  What it is assumed to measure depends on ``model`` (module docstring):
    with an `IT2TSModel` it evaluates its grades at the plant's true premise values (the
    footprint covers the plant's *grades*); with a `PremiseErrorMatching` it evaluates them at
    a measurement ``|z_hat - z| <= delta`` while the plant's grades are those of the true ``z``
    (the feedback state exact); with a `fuzzypdc.ts.parametric.ParametricMatching` it measures
    the state but not the plant's uncertain parameter, and its grades are functions of the
    state only.  An `IT2TSModel` whose premises the controller does not measure
    (`IT2TSModel.from_parameter_box`) is refused by ``"membership-dependent"``.
    ``"all-pairs"`` holds for any grades.  The design's ``assumption`` (and ``message``) says
    which of these it assumed.

    Parameters
    ----------
    model : IT2TSModel, PremiseErrorMatching or ParametricMatching
        The plant's vertex matrices and the controller's grades.
    matching : {"membership-dependent", "all-pairs"}, keyword-only
        Certificate (module docstring); default ``"membership-dependent"``.
    relaxation : {"tanaka-wang", "tuan"}, keyword-only
        Pair relaxation of (C2), membership-dependent only; default ``"tanaka-wang"``.
    weight_m : float, optional, keyword-only
        Weight of the upper firing strengths in the controller, in ``[0, 1]``; default the
        matching's ``weight_m`` for a `PremiseErrorMatching` or a `ParametricMatching`
        (another value is refused), 1/2 for an `IT2TSModel`.
    objective, decay_rate, Q, R, e0, input_bound, pole_region, region_box, max_gain, margin
        The conditions, as in `fuzzypdc.synthesis.synthesize` (keyword-only).
    e0_ellipsoid, K_ref, gain_weight
        The initial ellipsoid and the closest-gains reference, as in
        `fuzzypdc.synthesis.synthesize` (keyword-only).
    x_bounds : (float, float), optional, keyword-only
        ``lo I <= X <= hi I``, as in `fuzzypdc.synthesis.synthesize`.
    backend, solver, fallback, scaling, max_decay_bounds, tol, diagnose, cost_lift
        How to solve, as in `fuzzypdc.synthesis.synthesize` (keyword-only); ``scaling`` takes
        ``"auto"`` (the default, as in `synthesize`), None or ``n`` positive numbers.

    Returns
    -------
    IT2Design
        ``design.certified`` says whether ``F`` and ``P`` may be used.

    Raises
    ------
    InvalidInputError
        A bad option, or ``"membership-dependent"`` on an `IT2TSModel` whose premises the
        controller does not measure (the message names the valid conditions).
    """
    t0 = time.perf_counter()
    m = grade_weight(model, weight_m)
    if matching not in MATCHING_CONDITIONS:
        raise InvalidInputError(
            f"matching: expected one of {', '.join(MATCHING_CONDITIONS)} but found {matching!r}"
        )
    if relaxation not in ("tanaka-wang", "tuan"):
        raise InvalidInputError(
            f"relaxation: expected 'tanaka-wang' or 'tuan' but found {relaxation!r}"
        )
    given = {
        **options_in(locals()),
        "conditions": "all-pairs" if matching == "all-pairs" else relaxation,
    }
    opts = SynthesisOptions.create(model.n_rules, model.n_states, model.n_inputs, **given)
    if matching == "all-pairs":
        cond = Conditions(opts)
        ratio = rcheck = None
    else:
        require_measured_premises(model, "synthesize_it2")
        ratio = model.ratio_bounds(m)
        rcheck = ratio_check(model, ratio.rho, m)
        cond = Conditions(opts, matching="membership-dependent", rho=ratio.rho)
    solver_ = Solver(cond)
    if opts.objective == "max-decay":
        design = solver_.max_decay(model.A, model.B)
    else:
        design = solver_.solve(model.A, model.B, opts.decay_rate or 0.0)
    out = it2_design(design, model, m, matching, relaxation, ratio, rcheck)
    return replace(out, total_time=time.perf_counter() - t0)


def certify_it2(
    design: IT2Design,
    model: IT2TSModel | PremiseErrorMatching | ParametricMatching,
    *,
    rho=None,
    rel_tol: float = CHECK_REL_TOL,
):
    """Recheck an IT2 design with numpy: LMI blocks from ``F, P`` (and ``Y``), ratio bounds.

    What the controller is assumed to measure is said by ``model``, as in `synthesize_it2`:
    with an `IT2TSModel` the ratio bounds are checked at equal premise values
    (`fuzzypdc.ts.it2.check_ratio_bounds`), with a `PremiseErrorMatching` on pairs
    ``|z_hat - z| <= delta`` (`PremiseErrorMatching.check`), with a `ParametricMatching` on
    state x parameter points (`ParametricMatching.check`: controller grades from the state
    only); the LMI blocks are those of the design's own problem (fixed gains included) on
    ``model.A``, ``model.B``.  A membership-dependent design is refused on an `IT2TSModel`
    whose premises the controller does not measure.

    Parameters
    ----------
    design : IT2Design
    model : IT2TSModel, PremiseErrorMatching or ParametricMatching
        The model the design claims (its plant's vertex matrices and the controller's grades).
    rho : array_like, shape (r,), optional, keyword-only
        Ratio bounds to check instead of the design's (membership-dependent only): the LMI
        blocks are re-evaluated with them and ``k_j >= rho_j w_j`` is checked on ``model``, e.g.
        a design's gains under another ``model`` (another error bound).
    rel_tol : float, keyword-only
        Relative tolerance of the eigenvalue check (default `CHECK_REL_TOL`).

    Returns
    -------
    (Certificate, RatioCheck or None)
        The ratio check is None for ``"all-pairs"``.
    """
    if design.F is None or design.P is None:
        raise InvalidInputError(f"certify_it2: the design has no gains ({design.message})")
    cond = at_decay_rate(design.problem, design.decay_rate)
    A, B = model.A, model.B
    if design.matching == "all-pairs":
        if rho is not None:
            raise InvalidInputError("rho: an all-pairs design uses no ratio bounds")
        return check(cond, A, B, design.F, design.P, rel_tol=rel_tol), None
    require_measured_premises(model, "certify_it2")
    if rho is not None:
        rho = check_finite("rho", check_shape("rho", as_array("rho", rho), (model.n_rules,)))
        cond = replace(cond, rho=rho)
    else:
        rho = design.ratio.rho
    Y = check_finite("Y", check_shape("Y", as_array("Y", design.Y), (model.n_rules, None, None)))
    cert = check(cond, A, B, design.F, design.P, Y=Y, rel_tol=rel_tol)
    return cert, ratio_check(model, rho, design.weight_m, seed=2024)


def grade_weight(model, weight_m) -> float:
    """The controller's weight ``m`` for an IT2 ``model`` (checked), refusing other models."""
    if isinstance(model, PremiseErrorMatching | ParametricMatching):
        if weight_m is not None and _check_weight(weight_m) != model.weight_m:
            raise InvalidInputError(
                f"weight_m: the {type(model).__name__} has weight_m = {model.weight_m:g} but "
                f"{weight_m!r} was given; build the matching with the weight the controller uses"
            )
        return model.weight_m
    if isinstance(model, IT2TSModel):
        return 0.5 if weight_m is None else _check_weight(weight_m)
    raise InvalidInputError(
        f"model: expected an IT2TSModel or a PremiseErrorMatching (or a ParametricMatching) but "
        f"found {type(model).__name__}; build one with IT2TSModel.from_sector_nonlinearity (or "
        "the robot's robot_it2_model) for a controller that measures the plant's premises, "
        "PremiseErrorMatching(plant, delta) for premises measured with a bounded error, or "
        "ParametricMatching(plant, premises, state_box, param_box) for premises that depend on "
        "an uncertain parameter the controller does not measure"
    )


def measurement_assumption(model) -> str:
    """What an IT2 ``model`` assumes the controller measures, in a sentence."""
    if isinstance(model, ParametricMatching):
        return MEASUREMENT_ASSUMPTION
    if isinstance(model, PremiseErrorMatching):
        return (
            "the controller evaluates its grades at a measurement z_hat with |z_hat - z| <= "
            "delta of the plant's premises z; the feedback state is exact"
        )
    if isinstance(model, IT2TSModel) and not model.controller_measures_premises:
        return (
            "the plant's premises depend on something the controller does not measure; only "
            "grade-free conditions apply"
        )
    return (
        "the controller evaluates its grades at the plant's true premise values z (the "
        "footprint covers the plant's grades there)"
    )


def ratio_check(model, rho, m: float, *, seed=12345) -> RatioCheck:
    """The independent check of ``k_j >= rho_j w_j`` that fits what ``model`` assumes."""
    if isinstance(model, PremiseErrorMatching | ParametricMatching):
        return model.check(rho, m=m, seed=seed)
    return check_ratio_bounds(model, rho, m, seed=seed)


def it2_design(
    design: Design, model, m: float, matching: str, relaxation: str, ratio, rcheck
) -> IT2Design:
    """The `IT2Design` of a protocol's verdict; certified only if the ratio check passed too."""
    out = _from_design(design, model, m, matching, relaxation, ratio, rcheck)
    if out.status == CERTIFIED and rcheck is not None and not rcheck.passed:
        out = replace(
            out,
            success=False,
            status=UNDETERMINED,
            F=None,
            P=None,
            X=None,
            Y=None,
            slack=None,
            message=(
                f"k_j >= rho_j w_j fails on the check sample (min slack {rcheck.min_slack:.3g} "
                f"at rule {rcheck.worst_rule}); the LMIs hold but their premise is false"
            ),
        )
    return out


def _from_design(
    d: Design, model: IT2TSModel, m: float, matching, relaxation, ratio, rcheck
) -> IT2Design:
    fields_ = {f.name: getattr(d, f.name) for f in fields(Design)}
    fixed = d.problem is not None and d.problem.fixed_gains
    assumption = (
        "none: valid for any controller grades"
        if matching in ("all-pairs", "independent")
        else measurement_assumption(model)
    )
    fields_.update(
        conditions=matching + (", fixed gains" if fixed else ""),
        details=dict(d.details),
        message=f"{d.message}; assumes {assumption}",
    )
    return IT2Design(
        **fields_,
        matching=matching,
        relaxation=relaxation if matching == "membership-dependent" else "none",
        weight_m=m,
        footprint=model.footprint(),
        ratio=ratio,
        ratio_check=rcheck,
        assumption=assumption,
    )
