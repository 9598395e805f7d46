"""Interval type-2 T-S model of a path family and its certification (SPEC section 7).

Footprint of uncertainty
------------------------
Over a family of reference paths (`fuzzypdc.robot.family`), a moving premise ``z`` (for the robot
``z_1 = omega_R`` and ``z_2 = v_R sinc(e_theta)``) has per-path bounds ``[a_p, b_p]`` with
``a_p in [a_min, a_max]`` and ``b_p in [b_min, b_max]``.  The vertex matrices use the outer bounds
``[a_min, b_max]``, so the model ``sum_i w_i(z) (A_i e + B_i u)`` is exact for every path whose
premises stay within them, with the plant's grades

    ``w^hi(z) = (z - a_min) / (b_max - a_min)``,  ``w^lo = 1 - w^hi``      (exact, unique)

The interval type-2 grade of the high set ``M^hi`` is the interval ``[L(z), U(z)]`` with

    ``U(z) = clip((z - a_min) / (b_min - a_min), 0, 1)``   (upper: the earliest ramp),
    ``L(z) = clip((z - a_max) / (b_max - a_max), 0, 1)``   (lower: the latest ramp),

and for ``M^lo = 1 - M^hi`` the roles swap: ``[1 - U, 1 - L]``.  Premises whose range does not
move (``e_x``, ``e_y``) stay type-1 (``L = U``).

Why this is the right footprint (checked by the tests): ``g(a, b) = (z - a)/(b - a)`` decreases
in ``a`` where ``z <= b`` and in ``b`` where ``z >= a``, and clipping preserves the order of two
ramps whose start and end points are both ordered.  Hence, for every ``z``,

- ``L <= U`` (ramp ``(a_max, b_max)`` starts and ends no earlier than ramp ``(a_min, b_min)``);
- the plant's exact grade ``w^hi`` (ramp ``(a_min, b_max)``) lies in ``[L, U]``;
- so does each path's own type-1 grade ``(z - a_p)/(b_p - a_p)`` (ramp ``(a_p, b_p)``).

So the footprint of SPEC section 7 already contains the plant's exact grade on the outer bounds,
the grade that matters for the certificate; no widening is needed.  `lower <= upper` is also
enforced numerically (``L = min(L, U)``), which only ever acts at rounding level.

Firing strengths
----------------
Lower and upper firing strengths are products of lower and upper grades, each normalised to sum
to one over the rules.  Since the rule set is the full grid of premise sets, the normalisation
factors per premise: the normalised lower grades of a premise are ``(1 - U, L) / (1 - U + L)``
and the upper ones ``(1 - L, U) / (1 - L + U)``.  When ``1 - U + L = 0`` (``U = 1`` and ``L = 0``,
possible only if ``b_min < a_max``) the lower grades carry no information and both are taken as
1/2.  The controller blends them with a weight ``m`` (the paper's ``m = 1/2``):
``k_j = (1 - m) h_j^lower + m h_j^upper``, so ``k_j >= 0`` and ``sum_j k_j = 1``.

Certification under imperfect premise matching
----------------------------------------------
The controller's grades ``k_j`` are not the plant's ``w_j``.  Two certificates are offered:

``"all-pairs"``: ``Gamma_ij < 0`` for every ``i, j`` (SPEC section 7), grade-independent, through
`fuzzypdc.synthesis` (``V' = sum_ij w_i k_j x' Gamma_ij x < 0`` for any convex ``w`` and ``k``).

``"membership-dependent"`` (implemented here with cvxpy), in the style of the imperfect premise
matching conditions of Lam and Narimani [2]_, which Lam and Seneviratne [1]_ use for interval
type-2 systems.  Theorem (as implemented, with proof so that it can be checked): let
``rho_j >= 0`` be constants with ``k_j(z) >= rho_j w_j(z)`` for every ``z`` in the region.  If
there are ``X = X^T > 0``, ``M_j`` and symmetric ``Y_i`` with (``Gamma_ij = He(A_i X - B_i M_j) +
2 alpha X``)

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

The footprint enters through ``rho_j``: with the plant's outer-bound grades ``g`` and the
normalised IT2 grades ``lambda`` (lower) and ``mu`` (upper), each premise ``p`` and set ``s``
give the one-dimensional infima ``r^lower_{p,s} = inf lambda^s_p / g^s_p`` and
``r^upper_{p,s} = inf mu^s_p / g^s_p`` over ``[a_min, b_max]``, and

    ``rho_j = (1 - m) prod_p r^lower_{p, s_j(p)} + m prod_p r^upper_{p, s_j(p)}``

satisfies ``k_j >= rho_j w_j`` (products of nonnegative factors; type-1 premises have ratio 1).
The infima are taken on a dense grid (with the breakpoints and the limits at the ends) and then
lowered by the relative factor `RHO_SAFETY`; the certificate re-checks ``k_j - rho_j w_j >= 0``
on an independent sample of the region.  The objectives of type-1 apply unchanged: the decay rate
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
import warnings
from dataclasses import dataclass, field, replace

import cvxpy as cp
import numpy as np

from fuzzypdc._validation import as_array, check_finite, check_keywords, check_shape
from fuzzypdc.errors import CertificationError, InfeasibleLMIError, InvalidInputError, SolverError
from fuzzypdc.synthesis import (
    CHECK_REL_TOL,
    BlockCheck,
    Certificate,
    Cone,
    Design,
    Disc,
    Strip,
    SynthesisOptions,
    synthesize,
)
from fuzzypdc.ts.it2 import (
    IT2TSModel,
    RatioBounds,
    RatioCheck,
    _check_weight,
    check_ratio_bounds,
)

__all__ = [
    "MATCHING_CONDITIONS",
    "IT2Design",
    "synthesize_it2",
    "certify_it2",
]

#: Certificates for imperfect premise matching that `synthesize_it2` offers.
MATCHING_CONDITIONS = ("membership-dependent", "all-pairs")

_OK, _INFEASIBLE, _INACCURATE, _UNCERTIFIED, _SOLVER_ERROR = (
    "optimal",
    "infeasible",
    "inaccurate",
    "uncertified",
    "solver_error",
)
#: A solve whose answer fails the check is retried with the strictness margin this much larger.
_RETRY_MARGIN = 100.0
_SCS_OPTIONS = {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iters": 50_000}
_MAX_BISECTIONS = 60


# --------------------------------------------------------------------------------------------
# premises and model
# --------------------------------------------------------------------------------------------


# --------------------------------------------------------------------------------------------
# ratio bounds
# --------------------------------------------------------------------------------------------


# --------------------------------------------------------------------------------------------
# design
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class IT2Design:
    """A certified (or failed) IT2 PDC design: gains, Lyapunov matrix and the matching used.

    Attributes
    ----------
    success, status, message
        As `fuzzypdc.synthesis.Design`; ``status`` is ``"optimal"`` only when the solver
        reported optimal and the independent check passed.
    matching : str
        ``"membership-dependent"`` or ``"all-pairs"``.
    relaxation : str
        Pair relaxation of (C2): ``"tanaka-wang"`` or ``"tuan"`` (membership-dependent only).
    F : numpy.ndarray, shape (r, m, n) or None
    P, X : numpy.ndarray, shape (n, n) or None
    Y : numpy.ndarray, shape (r, n, n) or None
        Slack matrices of (C1)/(C2) (membership-dependent only).
    ratio : RatioBounds or None
        ``rho_j`` used (membership-dependent only).
    ratio_check : RatioCheck or None
        Independent check of ``k_j >= rho_j w_j``.
    certificate : fuzzypdc.synthesis.Certificate or None
        Numpy eigenvalue check of every condition block.
    weight_m : float
    decay_rate, cost_bound : float or None
    options : SynthesisOptions
        Objective options (its ``conditions`` field is not used for the membership-dependent
        family; see ``matching``).
    footprint : list of dict
        The model's footprint bounds.
    """

    success: bool
    status: str
    message: str
    matching: str
    relaxation: str
    options: SynthesisOptions
    weight_m: float
    footprint: list
    F: np.ndarray | None = None
    P: np.ndarray | None = None
    X: np.ndarray | None = None
    Y: np.ndarray | None = None
    ratio: RatioBounds | None = None
    ratio_check: RatioCheck | None = None
    certificate: Certificate | None = None
    decay_rate: float | None = None
    cost_bound: float | None = None
    solver: str | None = None
    attempts: tuple = ()
    build_time: float = 0.0
    solve_time: float = 0.0
    total_time: float = 0.0
    details: dict = field(default_factory=dict)

    @property
    def conditions(self) -> str:
        """Same as ``matching`` (the name `fuzzypdc.synthesis.Design` uses)."""
        return self.matching

    @property
    def certified(self) -> bool:
        """Solver optimal, LMI blocks certified and (membership-dependent) ratio check passed."""
        ok = self.status == _OK and self.certificate is not None and self.certificate.passed
        if self.matching == "membership-dependent":
            ok = ok and self.ratio_check is not None and self.ratio_check.passed
        return ok

    def require(self) -> IT2Design:
        """Return ``self`` if certified, otherwise raise the matching error."""
        if self.certified:
            return self
        if self.status == _INFEASIBLE:
            raise InfeasibleLMIError(self.message)
        if self.status == _UNCERTIFIED:
            raise CertificationError(self.message)
        raise SolverError(self.message)

    def summary(self) -> dict:
        """JSON-friendly entry for ``results.json`` (``designs.type2``)."""
        opts = self.options.to_dict()
        opts["conditions"] = self.matching
        return {
            "type": "interval type-2 PDC",
            "certified": self.certified,
            "success": self.success,
            "status": self.status,
            "message": self.message,
            "condition": self.matching,
            "matching_condition": self.matching,
            "premise_bounds": [[f["a_min"], f["b_max"]] for f in self.footprint],
            "relaxation": self.relaxation if self.matching == "membership-dependent" else None,
            "theorem": _THEOREM[self.matching],
            "weight_m": self.weight_m,
            "footprint": self.footprint,
            "objective": self.options.objective,
            "decay_rate": self.decay_rate,
            "cost_bound": self.cost_bound,
            "F": None if self.F is None else self.F.tolist(),
            "P": None if self.P is None else self.P.tolist(),
            "ratio_bounds": None if self.ratio is None else self.ratio.to_dict(),
            "ratio_check": None if self.ratio_check is None else self.ratio_check.to_dict(),
            "certificate": None if self.certificate is None else self.certificate.to_dict(),
            "solver": self.solver,
            "attempts": [list(a) for a in self.attempts],
            "build_time": self.build_time,
            "solve_time": self.solve_time,
            "total_time": self.total_time,
            "options": opts,
            "details": self.details,
        }

    to_dict = summary


_THEOREM = {
    "membership-dependent": (
        "Gamma_ij - Y_i < 0 for all i, j and T_ii < 0, T_ij + T_ji <= 0 (or Tuan's relaxation) "
        "with T_ij = rho_j Gamma_ij + (1 - rho_j) Y_i, valid when k_j >= rho_j w_j on the region; "
        "imperfect premise matching after Lam and Narimani (IEEE TFS 17(4), 2009), as used for "
        "IT2 systems by Lam and Seneviratne (IEEE TSMC-B 38(3), 2008)"
    ),
    "all-pairs": "Gamma_ij < 0 for all i, j: valid for any controller grades (SPEC section 7)",
}

_IT2_KEYWORDS = (
    "matching",
    "relaxation",
    "weight_m",
    "objective",
    "decay_rate",
    "Q",
    "R",
    "e0",
    "input_bound",
    "pole_region",
    "region_box",
    "margin",
    "solver",
    "fallback",
    "max_decay_bounds",
    "tol",
    "scaling",
)


def synthesize_it2(model: IT2TSModel, **kwargs) -> IT2Design:
    """Design IT2 PDC gains certified for imperfect premise matching.

    Parameters
    ----------
    model : IT2TSModel
    matching : {"membership-dependent", "all-pairs"}, keyword-only
        Certificate (module docstring); default ``"membership-dependent"``.
    relaxation : {"tanaka-wang", "tuan"}, keyword-only
        Pair relaxation of (C2), membership-dependent only; default ``"tanaka-wang"``.
    weight_m : float, keyword-only
        Weight of the upper firing strengths in the controller, in ``[0, 1]`` (default 1/2).
    objective, decay_rate, Q, R, e0, input_bound, pole_region, region_box, margin
        As in `fuzzypdc.synthesis.synthesize` (keyword-only).
    solver, fallback, max_decay_bounds, tol
        As in `fuzzypdc.synthesis.synthesize`.
    scaling : array_like, shape (n,), optional, keyword-only
        Solve in the scaled state ``e = D e~``, ``D = diag(scaling)`` (for the robot the error
        box): it conditions the problem without changing its feasible set.  ``F``, ``P`` and
        ``Y`` are mapped back and every block is checked again on the original model.

    Returns
    -------
    IT2Design
        ``design.certified`` says whether ``F`` and ``P`` may be used.

    Notes
    -----
    A solve whose answer is inaccurate or fails the check (a cost optimum lies on the boundary
    of the LMIs, where the blocks are only ``margin`` from zero) is repeated once with every
    strict block imposed at ``100 margin``; the attempts are listed in ``design.attempts``.
    """
    t0 = time.perf_counter()
    check_keywords("synthesize_it2", kwargs, _IT2_KEYWORDS)
    if not isinstance(model, IT2TSModel):
        raise InvalidInputError(
            f"model: expected an IT2TSModel but found {type(model).__name__}; build one with "
            "robot_it2_model or IT2TSModel.from_sector_nonlinearity"
        )
    matching = kwargs.pop("matching", "membership-dependent")
    relaxation = kwargs.pop("relaxation", "tanaka-wang")
    m = _check_weight(kwargs.pop("weight_m", 0.5))
    if matching not in MATCHING_CONDITIONS:
        raise InvalidInputError(
            f"matching: expected one of {', '.join(MATCHING_CONDITIONS)} but found {matching!r}"
        )
    if relaxation not in ("tanaka-wang", "tuan"):
        raise InvalidInputError(
            f"relaxation: expected 'tanaka-wang' or 'tuan' but found {relaxation!r}"
        )
    if matching == "all-pairs":
        d = synthesize(model.outer, conditions="all-pairs", **kwargs)
        return _from_design(d, model, m)
    solver = str(kwargs.pop("solver", "CLARABEL")).upper()
    fallback = kwargs.pop("fallback", "SCS")
    fallback = None if fallback is None else str(fallback).upper()
    bounds = kwargs.pop("max_decay_bounds", (0.0, 100.0))
    tol = float(kwargs.pop("tol", 1e-3))
    scaling = kwargs.pop("scaling", None)
    r, n, mi = model.n_rules, model.n_states, model.n_inputs
    opts = SynthesisOptions.create(r, n, mi, conditions="all-pairs", **kwargs)
    ratio = model.ratio_bounds(m)
    rcheck = check_ratio_bounds(model, ratio.rho, m)
    D = _scaling(scaling, n)
    A, B, sopts = model.A, model.B, opts
    if D is not None:
        A, B, sopts = _scaled_problem(model.A, model.B, opts, D)
    prob = _MFProblem(A, B, ratio.rho, sopts, relaxation, solver, fallback)
    if opts.objective == "max-decay":
        design = prob.max_decay(bounds, tol)
    else:
        design = prob.solve(opts.decay_rate or 0.0)
    if D is not None:
        design = _unscale(design, D, model, ratio.rho, opts)
    design = replace(
        design,
        weight_m=m,
        footprint=model.footprint(),
        ratio=ratio,
        ratio_check=rcheck,
        total_time=time.perf_counter() - t0,
    )
    if design.status == _OK and not rcheck.passed:
        design = replace(
            design,
            success=False,
            status=_UNCERTIFIED,
            message=(
                f"k_j >= rho_j w_j fails on the check sample (min slack {rcheck.min_slack:.3g} "
                f"at rule {rcheck.worst_rule}); the LMIs hold but their premise is false"
            ),
        )
    return design


def certify_it2(design: IT2Design, model: IT2TSModel, *, rel_tol: float = CHECK_REL_TOL):
    """Recheck an IT2 design with numpy: LMI blocks from ``F, P`` (and ``Y``), ratio bounds.

    Returns
    -------
    (Certificate, RatioCheck or None)
    """
    if design.F is None or design.P is None:
        raise InvalidInputError(f"certify_it2: the design has no gains ({design.message})")
    opts = design.options
    if opts.objective == "max-decay":
        opts = replace(opts, objective="feasibility", decay_rate=design.decay_rate)
    else:
        opts = replace(opts, decay_rate=design.decay_rate)
    if design.matching == "all-pairs":
        from fuzzypdc.synthesis import certify

        return certify(
            (design.F, design.P), model.outer, rel_tol=rel_tol, **_certify_kwargs(opts)
        ), None
    cert = _mf_certify(
        model.A,
        model.B,
        design.F,
        design.P,
        design.Y,
        design.ratio.rho,
        opts,
        design.relaxation,
        rel_tol,
    )
    return cert, check_ratio_bounds(model, design.ratio.rho, design.weight_m, seed=2024)


# --------------------------------------------------------------------------------------------
# the membership-dependent LMI problem
# --------------------------------------------------------------------------------------------


class _MFProblem:
    """cvxpy problem of (C1), (C2) and the objective's blocks, built once per model and rho."""

    def __init__(self, A, B, rho, opts: SynthesisOptions, relaxation, solver, fallback):
        t0 = time.perf_counter()
        self.A, self.B, self.rho, self.opts, self.relaxation = A, B, rho, opts, relaxation
        self.solver, self.fallback = solver, fallback
        r, n, m = opts.n_rules, opts.n_states, opts.n_inputs
        self.alpha = cp.Parameter(nonneg=True, value=0.0, name="alpha")
        X = cp.Variable((n, n), symmetric=True, name="X")
        M = [cp.Variable((m, n), name=f"M_{j}") for j in range(r)]
        Y = [cp.Variable((n, n), symmetric=True, name=f"Y_{i}") for i in range(r)]
        self.X, self.M, self.Y = X, M, Y
        AX = [A[i] @ X for i in range(r)]
        aX = 2 * self.alpha * X
        cache: dict = {}

        def gamma(i, j):
            if (i, j) not in cache:
                G = AX[i] - B[i] @ M[j]
                cache[i, j] = G + G.T + aX
            return cache[i, j]

        def local(i):
            return AX[i] - B[i] @ M[i]

        # the strictness margin is a parameter so that a retry with a larger one re-solves
        # without re-compiling
        self.eps = cp.Parameter(nonneg=True, value=opts.margin, name="margin")
        blocks = [
            blk
            for fam in _mf_families(opts, X, M, Y, rho, relaxation, gamma, local, cp.bmat)
            for _, blk in fam[2]
        ]
        cons = [X >> (np.eye(n) if opts.homogeneous else opts.margin * np.eye(n))]
        cons += [blk << -self.eps * np.eye(blk.shape[0]) for blk in blocks]
        if opts.region_box is not None:
            cons.append(cp.diag(X) <= opts.region_box**2 - opts.margin)
        if opts.objective == "guaranteed-cost":
            self.gamma = cp.Variable(name="gamma")
            e0 = opts.e0.reshape(-1, 1)
            g = cp.reshape(self.gamma, (1, 1), order="C")
            lmi = cp.bmat([[g, e0.T], [e0, X]]) >> 0
            self.problem = cp.Problem(cp.Minimize(self.gamma), cons + [lmi])
        else:
            self.problem = cp.Problem(cp.Minimize(0), cons)
        self.build_time = time.perf_counter() - t0

    def solve(self, alpha: float) -> IT2Design:
        t0 = time.perf_counter()
        self.alpha.value = float(alpha)
        attempts: list = []
        solve_time = 0.0
        last = None
        # An answer on the boundary of the LMIs (a cost optimum, or a nearly infeasible
        # problem) may be inaccurate or miss the check's relative tolerance; the retry imposes
        # every strict block with a margin _RETRY_MARGIN times larger.
        for factor in (1.0, _RETRY_MARGIN):
            self.eps.value = self.opts.margin * factor
            for k, name in enumerate([self.solver] + ([self.fallback] if self.fallback else [])):
                status, dt = _run(self.problem, name)
                solve_time += dt
                label = name if factor == 1.0 else f"{name} (margin x{factor:g})"
                attempts.append((label, status))
                if status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
                    if last is None or last.status == _INFEASIBLE:
                        last = self._failed(_INFEASIBLE, alpha, attempts, solve_time, "infeasible")
                    if status == cp.INFEASIBLE or k > 0:
                        break
                    continue
                if status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or self.X.value is None:
                    if last is None:
                        last = self._failed(
                            _SOLVER_ERROR, alpha, attempts, solve_time, f"{name}: {status}"
                        )
                    continue
                last = self._result(status, name, alpha, attempts, solve_time)
                if last.status == _OK:
                    break
            if last is not None and last.status in (_OK, _INFEASIBLE):
                break
        return replace(
            last,
            attempts=tuple(attempts),
            build_time=self.build_time,
            solve_time=solve_time,
            total_time=time.perf_counter() - t0,
        )

    def max_decay(self, bounds, tol) -> IT2Design:
        lo, hi = (float(b) for b in bounds)
        if not (np.isfinite(lo) and np.isfinite(hi) and 0 <= lo < hi) or tol <= 0:
            raise InvalidInputError(
                f"max_decay_bounds: expected 0 <= lo < hi and tol > 0 but found {bounds!r}, {tol!r}"
            )
        n_solves = 0
        best = self.solve(lo)
        n_solves += 1
        if best.status != _OK:
            return replace(best, message=f"not certified even at alpha = {lo:g}: {best.message}")
        top = self.solve(hi)
        n_solves += 1
        at_upper = top.status == _OK
        if at_upper:
            best, lo = top, hi
        else:
            for _ in range(_MAX_BISECTIONS):
                if hi - lo <= tol:
                    break
                mid = 0.5 * (lo + hi)
                d = self.solve(mid)
                n_solves += 1
                if d.status == _OK:
                    best, lo = d, mid
                else:
                    hi = mid
        return replace(
            best,
            decay_rate=lo,
            message=f"largest certified decay rate alpha = {lo:.6g} 1/s (membership-dependent); "
            f"alpha = {hi:.6g} not certified (tolerance {tol:g})",
            details={
                "bracket": [lo, hi],
                "tol": tol,
                "n_solves": n_solves,
                "at_upper_bound": at_upper,
            },
        )

    def _result(self, status, name, alpha, attempts, solve_time) -> IT2Design:
        opts = replace(self.opts, decay_rate=alpha)
        X = 0.5 * (self.X.value + self.X.value.T)
        M = np.stack([np.asarray(v.value, dtype=float) for v in self.M])
        Y = np.stack([0.5 * (v.value + v.value.T) for v in self.Y])
        try:
            P = np.linalg.inv(X)
            P = 0.5 * (P + P.T)
        except np.linalg.LinAlgError:
            return self._failed(_UNCERTIFIED, alpha, attempts, solve_time, "X is singular")
        F = M @ P
        cert = _mf_certify(self.A, self.B, F, P, Y, self.rho, opts, self.relaxation, CHECK_REL_TOL)
        if status == cp.OPTIMAL and cert.passed:
            st, msg = _OK, f"certified by {name}: {cert.message}"
        elif status == cp.OPTIMAL:
            st, msg = _UNCERTIFIED, f"{name} optimal but the check failed: {cert.message}"
        else:
            st, msg = _INACCURATE, f"{name} inaccurate ({status}); check: {cert.message}"
        return IT2Design(
            success=st == _OK,
            status=st,
            message=msg,
            matching="membership-dependent",
            relaxation=self.relaxation,
            options=opts,
            weight_m=0.5,
            footprint=[],
            F=F,
            P=P,
            X=X,
            Y=Y,
            certificate=cert,
            decay_rate=alpha,
            cost_bound=cert.cost_bound,
            solver=name,
            attempts=tuple(attempts),
        )

    def _failed(self, status, alpha, attempts, solve_time, what) -> IT2Design:
        hint = (
            "try a smaller decay rate, matching='membership-dependent' with relaxation='tuan', "
            "or a narrower path family"
        )
        return IT2Design(
            success=False,
            status=status,
            message=f"the membership-dependent LMIs with decay rate {alpha:g} are {what}; {hint}",
            matching="membership-dependent",
            relaxation=self.relaxation,
            options=replace(self.opts, decay_rate=alpha),
            weight_m=0.5,
            footprint=[],
            decay_rate=alpha,
            solver=attempts[-1][0] if attempts else None,
            attempts=tuple(attempts),
            solve_time=solve_time,
        )


def _mf_families(o, X, M, Y, rho, relaxation, gamma, local, bmat) -> list:
    """Condition families ``(name, strict, [(indices, block <= 0)])`` for cvxpy or numpy.

    The same code builds the LMIs and the certificate, so both state the same conditions.
    """
    r, m = o.n_rules, o.n_inputs
    cost = o.objective == "guaranteed-cost"
    if cost:
        Qh, Rh = _sqrtm_psd(o.Q), _sqrtm_psd(o.R)

    def with_cost(sym, cx, terms):
        # sym + cx X Q X + sum c_k M_k' R M_k <= 0 as a Schur complement (zero weights dropped)
        if not cost:
            return sym
        cols = [(cx, Qh @ X)] + [(c, Rh @ M[k]) for c, k in terms]
        cols = [(c, G) for c, G in cols if c > 0]
        if not cols:
            return sym
        rows = [[sym] + [np.sqrt(c) * G.T for c, G in cols]]
        for a, (c, G) in enumerate(cols):
            row = [np.sqrt(c) * G]
            for b, (_, Gb) in enumerate(cols):
                row.append(-np.eye(G.shape[0]) if a == b else np.zeros((G.shape[0], Gb.shape[0])))
            rows.append(row)
        return bmat(rows)

    def T(i, j):
        return rho[j] * gamma(i, j) + (1.0 - rho[j]) * Y[i]

    fams = [
        (
            "mf_C1" if not cost else "mf_cost_C1",
            True,
            [
                ((i, j), with_cost(gamma(i, j) - Y[i], 1.0, [(1.0, j)]))
                for i in range(r)
                for j in range(r)
            ],
        ),
        (
            "mf_T_ii" if not cost else "mf_cost_T_ii",
            True,
            [((i,), with_cost(T(i, i), rho[i], [(rho[i], i)])) for i in range(r)],
        ),
    ]
    if r > 1 and relaxation == "tanaka-wang":
        fams.append(
            (
                "mf_T_ij+T_ji" if not cost else "mf_cost_T_ij",
                False,
                [
                    (
                        (i, j),
                        with_cost(T(i, j) + T(j, i), rho[i] + rho[j], [(rho[j], j), (rho[i], i)]),
                    )
                    for i in range(r)
                    for j in range(i + 1, r)
                ],
            )
        )
    elif r > 1:
        t = 2.0 / (r - 1)
        fams.append(
            (
                "mf_tuan_ij" if not cost else "mf_cost_tuan_ij",
                True,
                [
                    (
                        (i, j),
                        with_cost(
                            t * T(i, i) + T(i, j) + T(j, i),
                            (t + 1.0) * rho[i] + rho[j],
                            [((t + 1.0) * rho[i], i), (rho[j], j)],
                        ),
                    )
                    for i in range(r)
                    for j in range(r)
                    if i != j
                ],
            )
        )
    if o.input_bound is not None or o.region_box is not None:
        e0 = o.e0.reshape(-1, 1)
        fams.append(("e0-in-ellipsoid", False, [((), -bmat([[np.ones((1, 1)), e0.T], [e0, X]]))]))
    if o.input_bound is not None:
        mu2 = o.input_bound**2 * np.eye(m)
        fams.append(
            ("input-bound", False, [((i,), -bmat([[X, M[i].T], [M[i], mu2]])) for i in range(r)])
        )
    for reg in o.pole_region:
        fams.append(_region_family(reg, r, X, local, bmat))
    return fams


def _region_family(reg, r, X, local, bmat):
    blocks = []
    for i in range(r):
        W = local(i)
        H = W + W.T
        if isinstance(reg, Strip):
            blk, name = H + 2 * reg.a * X, f"strip(a={reg.a:g})"
        elif isinstance(reg, Disc):
            C = reg.q * X + W
            blk, name = (
                bmat([[-reg.rho * X, C], [C.T, -reg.rho * X]]),
                (f"disc(q={reg.q:g}, rho={reg.rho:g})"),
            )
        elif isinstance(reg, Cone):
            s, c = np.sin(reg.theta), np.cos(reg.theta)
            D = W - W.T
            blk, name = bmat([[s * H, c * D], [-c * D, s * H]]), f"cone(theta={reg.theta:g})"
        blocks.append(((i,), blk))
    return (name, True, blocks)


def _mf_certify(A, B, F, P, Y, rho, o, relaxation, rel_tol) -> Certificate:
    """Numpy-only check of ``(F, P, Y)`` against (C1), (C2) and the objective's blocks."""
    P = 0.5 * (np.asarray(P, dtype=float) + np.asarray(P, dtype=float).T)
    alpha = float(o.decay_rate or 0.0)
    lam_P = np.linalg.eigvalsh(P)
    P_ok = lam_P[0] > rel_tol * np.abs(lam_P).max()
    blocks: list[BlockCheck] = []
    worst = ("P", (), float(-lam_P[0]), not P_ok, np.inf if not P_ok else -np.inf)
    cost_bound = None if o.e0 is None else float(o.e0 @ P @ o.e0)
    if P_ok:
        X = np.linalg.inv(P)
        X = 0.5 * (X + X.T)
        M = F @ X
        G = (A @ X)[:, None] - B[:, None] @ M[None, :]
        Gam = G + G.swapaxes(-1, -2) + 2 * alpha * X
        fams = _mf_families(
            o,
            X,
            list(M),
            list(Y),
            rho,
            relaxation,
            lambda i, j: Gam[i, j],
            lambda i: G[i, i],
            np.block,
        )
        if o.region_box is not None:
            fams.append(
                (
                    "region-box",
                    False,
                    [
                        ((k,), np.array([[X[k, k] - o.region_box[k] ** 2]]))
                        for k in range(o.n_states)
                    ],
                )
            )
        for name, strict, blks in fams:
            stack = np.stack([0.5 * (b + b.T) for _, b in blks])
            lam = np.linalg.eigvalsh(stack)
            lam_max, scale = lam[:, -1], np.abs(lam).max(axis=1)
            ok = lam_max < -rel_tol * scale if strict else lam_max <= rel_tol * scale
            chk = BlockCheck(
                name, strict, tuple(tuple(ix) for ix, _ in blks), lam_max, scale, bool(ok.all())
            )
            blocks.append(chk)
            w = chk.worst
            rel = lam_max[w] / max(scale[w], np.finfo(float).tiny)
            cand = (name, chk.indices[w], float(lam_max[w]), not chk.passed, rel)
            if (cand[3], cand[4]) > (worst[3], worst[4]):
                worst = cand
    passed = bool(P_ok and all(b.passed for b in blocks))
    failed = [b.family for b in blocks if not b.passed]
    if not P_ok:
        message = f"P is not positive definite (lambda_min(P) = {lam_P[0]:.3g})"
    elif failed:
        message = f"blocks violated: {', '.join(failed)}; worst {worst[0]} at {worst[1]}"
    else:
        message = (
            f"lambda_min(P) = {lam_P[0]:.3g}; worst block {worst[0]} at {worst[1]} with "
            f"lambda_max = {worst[2]:.3g} (relative tolerance {rel_tol:g})"
        )
    return Certificate(
        passed=passed,
        lambda_min_P=float(lam_P[0]),
        blocks=tuple(blocks),
        worst_family=worst[0],
        worst_index=tuple(int(k) for k in worst[1]),
        worst_lambda_max=float(worst[2]),
        margin=float(-worst[2]),
        rel_tol=rel_tol,
        cost_bound=cost_bound,
        decay_rate=alpha,
        message=message,
    )


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------


def _run(problem, name) -> tuple[str, float]:
    kwargs = {"solver": name}
    if name == "SCS":
        kwargs.update(_SCS_OPTIONS)
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            problem.solve(**kwargs)
        status = str(problem.status)
    except cp.error.SolverError:
        status = _SOLVER_ERROR
    return status, time.perf_counter() - t0


def _from_design(d: Design, model: IT2TSModel, m: float) -> IT2Design:
    return IT2Design(
        success=d.success,
        status=d.status,
        message=d.message,
        matching="all-pairs",
        relaxation="none",
        options=d.options,
        weight_m=m,
        footprint=model.footprint(),
        F=d.F,
        P=d.P,
        X=d.X,
        certificate=d.certificate,
        decay_rate=d.decay_rate,
        cost_bound=d.cost_bound,
        solver=d.solver,
        attempts=d.attempts,
        build_time=d.build_time,
        solve_time=d.solve_time,
        total_time=d.total_time,
        details=dict(d.details),
    )


def _certify_kwargs(o: SynthesisOptions) -> dict:
    out = {"conditions": "all-pairs", "decay_rate": o.decay_rate}
    if o.objective == "guaranteed-cost":
        out.update(objective="guaranteed-cost", Q=o.Q, R=o.R)
    for key in ("e0", "input_bound", "region_box"):
        if getattr(o, key) is not None:
            out[key] = getattr(o, key)
    if o.pole_region:
        out["pole_region"] = o.pole_region
    return out


def _scaling(scaling, n: int):
    if scaling is None:
        return None
    D = check_finite("scaling", check_shape("scaling", as_array("scaling", scaling), (n,)))
    if (D <= 0).any():
        raise InvalidInputError(f"scaling: expected positive numbers but found {D.tolist()}")
    return None if np.allclose(D, 1.0) else D.copy()


def _scaled_problem(A, B, opts: SynthesisOptions, D):
    """Model and options in ``e = D e~``: ``A~ = D^-1 A D``, ``B~ = D^-1 B``, ``Q~ = D Q D``."""
    Di = 1.0 / D
    As = Di[:, None] * A * D[None, :]
    Bs = Di[:, None] * B
    changes = {}
    if opts.e0 is not None:
        changes["e0"] = opts.e0 * Di
    if opts.region_box is not None:
        changes["region_box"] = opts.region_box * Di
    if opts.Q is not None:
        changes["Q"] = D[:, None] * opts.Q * D[None, :]
    return As, Bs, replace(opts, **changes)


def _unscale(design: IT2Design, D, model: IT2TSModel, rho, opts) -> IT2Design:
    """Map a scaled solution back and certify it again on the original model."""
    opts = replace(opts, decay_rate=design.decay_rate)
    if design.F is None or design.P is None:
        return replace(design, options=opts)
    Di = 1.0 / D
    F = design.F * Di[None, None, :]
    P = Di[:, None] * design.P * Di[None, :]
    X = D[:, None] * design.X * D[None, :]
    Y = D[None, :, None] * design.Y * D[None, None, :]
    cert = _mf_certify(model.A, model.B, F, P, Y, rho, opts, design.relaxation, CHECK_REL_TOL)
    status, message = design.status, design.message
    if status == _OK and not cert.passed:
        status = _UNCERTIFIED
        message = f"the scaled solution fails the check on the original model: {cert.message}"
    elif status == _OK:
        message = f"{message} (solved in the state scaled by {D.tolist()}; checked unscaled)"
    return replace(
        design,
        F=F,
        P=P,
        X=X,
        Y=Y,
        certificate=cert,
        cost_bound=cert.cost_bound,
        status=status,
        success=status == _OK,
        message=message,
        options=opts,
    )


def _sqrtm_psd(W):
    lam, V = np.linalg.eigh(W)
    S = (V * np.sqrt(np.clip(lam, 0.0, None))) @ V.T
    return 0.5 * (S + S.T)
