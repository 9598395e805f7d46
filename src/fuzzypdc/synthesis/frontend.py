"""The synthesis front end: `synthesize`, the reusable `SynthesisProblem`, `certify`, and
`certify_gains` (the analysis of a given controller through the same statement)."""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from fuzzypdc._validation import as_array, check_finite, check_positive, check_shape
from fuzzypdc.errors import InvalidInputError
from fuzzypdc.synthesis._protocol import Solver
from fuzzypdc.synthesis.certificate import CHECK_REL_TOL, Certificate, at_decay_rate, check
from fuzzypdc.synthesis.conditions import Conditions
from fuzzypdc.synthesis.it2 import grade_weight, it2_design, ratio_check
from fuzzypdc.synthesis.options import (
    CONDITION_NAMES,
    OPTION_NAMES,
    SynthesisOptions,
    options_in,
)
from fuzzypdc.synthesis.result import Design
from fuzzypdc.ts.it2 import IT2TSModel, RatioBounds, require_measured_premises
from fuzzypdc.ts.matching import PremiseErrorMatching
from fuzzypdc.ts.parametric import ParametricMatching

__all__ = [
    "synthesize",
    "SynthesisProblem",
    "FastSynthesis",
    "certify",
    "certify_gains",
    "model_arrays",
]

_DEFAULTS = {name: getattr(SynthesisOptions(1, 1, 1), name) for name in OPTION_NAMES}
_DEFAULTS["pole_region"] = None


def synthesize(
    model,
    *,
    conditions: str = "tanaka-wang",
    polya_degree: int | None = None,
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
    options: SynthesisOptions | None = None,
) -> Design:
    """Design PDC gains by LMIs (SPEC section 6), certified independently.

    Parameters
    ----------
    model : object
        Anything with ``A`` of shape ``(r, n, n)`` and ``B`` of shape ``(r, n, m)`` (a
        `fuzzypdc.ts.model.TSModel`).
    conditions : {"tanaka-wang", "tuan", "all-pairs", "liu-zhang", "polya"}, keyword-only
        Condition family (`fuzzypdc.synthesis.conditions`); ``"all-pairs"`` is the one for
        controller grades that differ from the plant's (SPEC section 7); ``"liu-zhang"``
        (slack matrices, Liu and Zhang 2003) and ``"polya"`` (Sala and Arino 2007) are less
        conservative than Tanaka-Wang (each contains its feasible set).
    polya_degree : int, optional, keyword-only
        Degree ``d >= 0`` of ``conditions="polya"`` (default 1): ``C(r + d + 1, d + 2)``
        blocks, more than `POLYA_MAX_BLOCKS` are refused; ``d = 0`` is Tanaka-Wang.
    objective : {"feasibility", "max-decay", "guaranteed-cost", "closest-gains"}, keyword-only
        ``"max-decay"`` bisects on ``alpha`` in ``max_decay_bounds``; ``"guaranteed-cost"``
        minimises ``gamma >= e0' P e0 >= J`` (the maximum over the initial set);
        ``"closest-gains"`` minimises ``sum_j ||(M_j - K_j X) diag(w)||_F``, a convex proxy
        for the distance of the gains to ``K_ref`` (``M_j - K_j X = (F_j - K_j) X``).
    decay_rate : float, optional, keyword-only  [1/s]
        Imposed decay rate ``alpha`` (``V' <= -2 alpha V``).
    Q : array_like, shape (n, n), optional, keyword-only
        State weight of the cost (default identity), positive semidefinite.
    R : array_like, shape (m, m), optional, keyword-only
        Input weight of the cost (default identity), positive semidefinite.
    e0 : array_like, shape (n,) or (k, n), optional, keyword-only
        Initial state, or ``k`` of them (e.g. the vertices of a box: the cost bound and the
        level set then cover their convex hull); needed (or ``e0_ellipsoid``) by the cost, the
        closest gains, the input bound and the region box.
    input_bound : float, optional, keyword-only
        ``mu``: ``||u|| <= mu`` on the ellipsoid ``{e' P e <= 1}``, which contains ``e0``.
    pole_region : Strip, Disc, Cone or sequence of them, optional, keyword-only
        Region of the local poles ``eig(A_i - B_i F_i)``.
    region_box : array_like, shape (n,), optional, keyword-only
        Half-widths ``b``: ``X_kk <= b_k^2`` keeps ``{e' P e <= 1}`` (which contains ``e0``)
        inside ``|e_k| <= b_k``.
    max_gain : float, optional, keyword-only
        ``kappa``: ``||F_j||_2 <= kappa`` for every rule, checked on ``F`` by the certificate
        (imposed by a sufficient LMI, `fuzzypdc.synthesis.conditions`).
    margin : float, keyword-only
        Strictness: ``< 0`` is imposed as ``<= -margin I`` (default 1e-6).
    e0_ellipsoid : array_like, shape (n, p), optional, keyword-only
        ``E`` of a centred ellipsoid of initial states ``{E w : ||w|| <= 1}``, with or instead
        of ``e0``: ``{e' P e <= 1}`` contains it (``E' P E <= I``) and the cost bound covers it
        (``E' P E <= gamma I``).
    K_ref : array_like, shape (r, m, n), optional, keyword-only
        Reference gains of ``"closest-gains"`` (e.g. local LQR gains at the vertices).
    gain_weight : array_like, shape (n,), optional, keyword-only
        Column weights ``w`` of the ``"closest-gains"`` distance (default ones).
    x_bounds : (float, float), optional, keyword-only
        ``(lo, hi)``: impose ``lo I <= X <= hi I`` on ``X = P^{-1}`` (checked by the
        certificate), the normalisation many papers state, e.g. ``x_bounds=(1e-3, 1e3)``, to
        reproduce a published feasibility or largest decay rate.  It replaces the default
        normalisation (``X >= I`` when every condition is homogeneous, else
        ``X >= margin I``, with no upper bound); the upper bound caps the condition number of
        ``X`` at ``hi / lo``, so ``"max-decay"`` may find a smaller rate than without it.
        Default None: the default normalisation.
    backend : {"conic", "cvxpy"}, keyword-only
        Who solves the statement: Clarabel on the conic data directly (default, fast) or
        through cvxpy.  Both solve the same statement with the same settings and fresh solver
        state; the certificate decides either way.
    solver : str, keyword-only
        Solver of the cvxpy back end (default ``"CLARABEL"``).
    fallback : str or None, keyword-only
        Solver tried through cvxpy when the first attempts end undetermined (default
        ``"SCS"``); its answer must pass the same certificate.
    scaling : "auto", array_like of shape (n,) or None, keyword-only
        Solve in the scaled state ``e = D e~``, ``D = diag(scaling)``.  ``"auto"``: the region
        box when given, else a balancing of a badly scaled model (see
        `fuzzypdc.synthesis._protocol.scaling_vector`).  Scaling changes neither the feasible
        set nor the poles; the answer is mapped back (``F = F~ D^-1``, ``P = D^-1 P~ D^-1``)
        and certified on the original model.
    max_decay_bounds : (float, float), keyword-only  [1/s]
        Bisection interval for ``"max-decay"`` (default ``(0, 100)``).
    tol : float, keyword-only  [1/s]
        Bisection tolerance (default 1e-3).
    diagnose : bool, keyword-only
        On a proven infeasibility, re-solve without each optional family to report which
        one is binding (default True).
    cost_lift : bool, keyword-only
        Solve a guaranteed cost through its lift (``n x n`` cost blocks; the same feasible
        set, optimal bound and certificate, about 4x faster on the 16-rule robot model; the
        gains may differ on a flat optimum; see `SynthesisOptions`).  Default False.
    options : SynthesisOptions, optional, keyword-only
        All of the above at once (then give no other option).

    Returns
    -------
    Design
        ``design.status`` is ``"certified"`` (``F`` and ``P`` passed the numpy certificate),
        ``"infeasible"`` (Clarabel proved it) or ``"undetermined"`` (neither; no gains, and
        the message says what was tried and what to try); ``design.require()`` raises unless
        certified.

    Raises
    ------
    InvalidInputError
        Unknown option, wrong shapes or values.

    Examples
    --------
    >>> design = synthesize(model, decay_rate=0.5)             # doctest: +SKIP
    >>> design.certified, design.certificate.relative_margin   # doctest: +SKIP
    """
    given = options_in(locals())
    t0 = time.perf_counter()
    _refuse_unmeasured(model, "synthesize")
    A, B = model_arrays(model)
    r, n, m = B.shape
    _require_inputs("synthesize", m)
    opts = _resolve_options(options, given, r, n, m)
    solver_ = Solver(Conditions(opts))
    if opts.objective == "max-decay":
        design = solver_.max_decay(A, B)
    else:
        design = solver_.solve(A, B, opts.decay_rate or 0.0)
    return replace(design, total_time=time.perf_counter() - t0)


class SynthesisProblem:
    """A synthesis problem for ``(r, n, m, options)``, solved for many models and decay rates.

    The back end is built once (for cvxpy: a parameterised problem, compiled once); every
    solve is fresh, so the verdict for a model does not depend on what was solved before.

    Parameters
    ----------
    n_rules, n_states, n_inputs : int
        ``r``, ``n``, ``m``.
    options : SynthesisOptions, optional, keyword-only
    **kwargs
        Or the options as keywords (`OPTION_NAMES`); unknown ones are refused.

    Examples
    --------
    >>> prob = SynthesisProblem(16, 3, 2, conditions="tuan")   # doctest: +SKIP
    >>> design = prob.solve(model.A, model.B, decay_rate=0.3)  # doctest: +SKIP
    """

    _default_backend = None

    def __init__(
        self,
        n_rules: int,
        n_states: int,
        n_inputs: int,
        *,
        options: SynthesisOptions | None = None,
        **kwargs,
    ) -> None:
        t0 = time.perf_counter()
        if options is not None and kwargs:
            raise InvalidInputError("SynthesisProblem: give either options= or keywords, not both")
        if options is None:
            if self._default_backend is not None:
                kwargs.setdefault("backend", self._default_backend)
            options = SynthesisOptions.create(n_rules, n_states, n_inputs, **kwargs)
        self.options = options
        self._solver = Solver(Conditions(options))
        self.build_time = time.perf_counter() - t0

    def solve(self, A, B, *, decay_rate: float | None = None) -> Design:
        """Solve for the vertex matrices ``A (r, n, n)``, ``B (r, n, m)``.

        Parameters
        ----------
        A : array_like, shape (r, n, n)
        B : array_like, shape (r, n, m)
        decay_rate : float, optional  [1/s]
            Override of the decay rate; default the option's.

        Returns
        -------
        Design
            For objective ``"max-decay"`` (and no ``decay_rate``) the bisection result.
        """
        o = self.options
        A, B = _check_model(A, B, o.n_rules, o.n_states, o.n_inputs)
        if o.objective == "max-decay" and decay_rate is None:
            return self._solver.max_decay(A, B)
        t0 = time.perf_counter()
        alpha = o.decay_rate if decay_rate is None else decay_rate
        alpha = check_positive("decay_rate", alpha or 0.0, allow_zero=True)
        design = self._solver.solve(A, B, alpha)
        return replace(design, total_time=time.perf_counter() - t0)

    def solve_model(self, model, *, decay_rate: float | None = None) -> Design:
        """:meth:`solve` for anything with ``A (r, n, n)`` and ``B (r, n, m)``."""
        A, B = model_arrays(model)
        return self.solve(A, B, decay_rate=decay_rate)

    def max_decay(self, A, B, *, bounds=None, tol=None) -> Design:
        """Largest certified decay rate by bisection (see `synthesize`, ``"max-decay"``)."""
        o = self.options
        A, B = _check_model(A, B, o.n_rules, o.n_states, o.n_inputs)
        changes = {}
        if bounds is not None:
            changes["max_decay_bounds"] = bounds
        if tol is not None:
            changes["tol"] = tol
        solver = self._solver
        if changes:
            opts = SynthesisOptions.create(
                o.n_rules, o.n_states, o.n_inputs, **{**_as_keywords(o), **changes}
            )
            solver = Solver(Conditions(opts))
        return solver.max_decay(A, B)


class FastSynthesis(SynthesisProblem):
    """`SynthesisProblem` on the conic back end, refilled for each new model.

    The same statement, protocol and certificate as `SynthesisProblem`, and the same answers
    bit for bit, with less work per model (`fuzzypdc.synthesis._refill`): the Clarabel data of
    the perfect-matching Tanaka-Wang statement is refilled from the ``r`` blocks ``Gamma_ii``
    instead of re-stated block by block (checked bit for bit against the statement's assembly
    on the first model), and a diagnosis does not solve the same problem twice.  A sweep keeps
    one per worker (`fuzzypdc.study.points`).
    """

    _default_backend = "conic"

    def __init__(
        self,
        n_rules: int,
        n_states: int,
        n_inputs: int,
        *,
        options: SynthesisOptions | None = None,
        **kwargs,
    ) -> None:
        from fuzzypdc.synthesis._refill import FastSolver

        super().__init__(n_rules, n_states, n_inputs, options=options, **kwargs)
        self._solver = FastSolver(self._solver.conditions)
        self._decay_solvers: dict = {}

    def max_decay(self, A, B, *, bounds=None, tol=None) -> Design:
        """Largest certified decay rate by bisection (see `synthesize`, ``"max-decay"``); the
        solver of each ``(bounds, tol)`` is kept, so its back end is refilled too."""
        from fuzzypdc.synthesis._refill import FastSolver

        o = self.options
        A, B = _check_model(A, B, o.n_rules, o.n_states, o.n_inputs)
        changes = {}
        if bounds is not None:
            changes["max_decay_bounds"] = bounds
        if tol is not None:
            changes["tol"] = tol
        if not changes:
            return self._solver.max_decay(A, B)
        key = (tuple(map(float, changes.get("max_decay_bounds", o.max_decay_bounds))),
               float(changes.get("tol", o.tol)))  # fmt: skip
        solver = self._decay_solvers.get(key)
        if solver is None:
            opts = SynthesisOptions.create(
                o.n_rules, o.n_states, o.n_inputs, **{**_as_keywords(o), **changes}
            )
            solver = self._decay_solvers[key] = FastSolver(Conditions(opts))
        return solver.max_decay(A, B)


def certify(
    candidate, model, *, rel_tol: float = CHECK_REL_TOL, slack: dict | None = None, **kwargs
) -> Certificate:
    """Check a ``(F, P)`` pair against the LMI conditions with numpy only.

    Nothing from a solver is used: ``X = P^{-1}``, ``M_i = F_i X`` and every block of the
    chosen condition families are recomputed from ``F`` and ``P`` (SPEC section 6;
    `fuzzypdc.synthesis.certificate`).

    Parameters
    ----------
    candidate : Design or (F, P)
        A design (its conditions are used, overridden by keywords) or a pair
        ``F (r, m, n)``, ``P (n, n)``, e.g. printed in a paper.
    model : object
        Anything with ``A (r, n, n)`` and ``B (r, n, m)``.
    rel_tol : float, keyword-only
        Relative tolerance of the eigenvalue check (default `CHECK_REL_TOL`).
    slack : dict of str to array_like, optional, keyword-only
        The family's slack matrices by name (``{"Z": (r (r + 1) / 2, n, n)}`` for
        ``conditions="liu-zhang"``); default a design's own (`Design.slack`).  A pair
        ``(F, P)`` under Liu-Zhang needs them: numpy cannot search for them.
    **kwargs
        Condition options as in `synthesize` (``conditions``, ``polya_degree``,
        ``decay_rate``, ``Q``, ``R``, ``e0``, ``input_bound``, ``pole_region``,
        ``region_box``, ``x_bounds``); giving ``Q`` or ``R`` (or
        ``objective="guaranteed-cost"``) adds the cost blocks.

    Returns
    -------
    Certificate
    """
    A, B = model_arrays(model)
    r, n, m = B.shape
    _require_inputs("certify", m)
    if isinstance(candidate, Design) and candidate.problem is not None:
        r = candidate.problem.options.n_rules  # a reduced-rule controller has fewer rules
    unknown = sorted(set(kwargs) - set(CONDITION_NAMES))
    if unknown:
        raise InvalidInputError(
            f"certify: unknown option(s) {', '.join(map(repr, unknown))}; accepted: "
            f"{', '.join(CONDITION_NAMES)}"
        )
    if isinstance(candidate, Design):
        if candidate.F is None or candidate.P is None:
            raise InvalidInputError(
                f"certify: the design has no gains ({candidate.status}: {candidate.message})"
            )
        F, P = candidate.F, candidate.P
        base = candidate.problem
        merged = {**candidate.options.conditions_dict(), "decay_rate": candidate.decay_rate}
        if kwargs.get("conditions", "polya") != "polya" and "polya_degree" not in kwargs:
            merged["polya_degree"] = None  # the design's degree means nothing to another family
        merged.update(kwargs)
        if slack is None:
            slack = candidate.slack
        if merged.get("objective") != "guaranteed-cost" and kwargs.get("objective") is None:
            if "Q" not in kwargs and "R" not in kwargs:
                merged["Q"] = merged["R"] = None
    else:
        try:
            F, P = candidate
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(
                f"certify: expected a Design or a pair (F, P) but found {type(candidate).__name__}"
            ) from exc
        base = None
        merged = dict(kwargs)
        if merged.get("objective") is None and (
            merged.get("Q") is not None or merged.get("R") is not None
        ):
            merged["objective"] = "guaranteed-cost"
    if merged.get("objective") == "max-decay":
        merged["objective"] = "feasibility"
    merged = {k: v for k, v in merged.items() if v is not None}
    opts = SynthesisOptions.create(r, n, m, **merged)
    F = check_finite("F", check_shape("F", as_array("F", F), (r, m, n)))
    P = check_finite("P", check_shape("P", as_array("P", P), (n, n)))
    cond = Conditions(opts) if base is None else base.with_options(opts)
    if cond.uses_slack:
        raise InvalidInputError(
            "certify: a membership-dependent design needs its slack matrices; use "
            "fuzzypdc.synthesis.it2.certify_it2"
        )
    return check(at_decay_rate(cond, opts.decay_rate), A, B, F, P, slack=slack, rel_tol=rel_tol)


#: Premise matchings `certify_gains` accepts.
GAIN_MATCHINGS = ("perfect", "independent", "membership-dependent")


def certify_gains(
    model,
    gains,
    *,
    matching: str = "perfect",
    rho=None,
    weight_m: float | None = None,
    conditions: str = "tanaka-wang",
    polya_degree: int | None = None,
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
    x_bounds: tuple[float, float] | None = None,
    backend: str = "conic",
    solver: str = "CLARABEL",
    fallback: str | None = "SCS",
    scaling="auto",
    max_decay_bounds: tuple[float, float] = (0.0, 100.0),
    tol: float = 1e-3,
    diagnose: bool = True,
    cost_lift: bool = False,
) -> Design:
    """Certify a given controller: find ``P`` for fixed gains ``F`` on the T-S model.

    The same statement as `synthesize` (`fuzzypdc.synthesis.conditions.families`) with
    ``M_j = F_j X`` an expression instead of a variable, so each family and option checks the
    given controller: with ``X = P^{-1}`` the blocks are congruent to
    ``(A_i - B_i F_j)' P + P (A_i - B_i F_j) + 2 alpha P < 0``, the exact common-quadratic
    analysis of these gains.  The protocol, both back ends and the certificate are those of
    `synthesize`.

    What the controller is assumed to measure is part of ``matching``: ``"perfect"``: it
    evaluates the plant's own grades at the true premises; ``"independent"``: nothing (any
    grades); ``"membership-dependent"``: grades ``k_j`` with ``k_j >= rho_j w_j`` against the
    plant's ``w_j`` at every time, as said by ``model`` (`fuzzypdc.synthesis.it2`: an
    `fuzzypdc.ts.it2.IT2TSModel` evaluates at the true premise values, a
    `fuzzypdc.ts.matching.PremiseErrorMatching` at a measurement ``|z_hat - z| <= delta``, a
    `fuzzypdc.ts.parametric.ParametricMatching` from the state only while the plant's premises
    depend on an unknown parameter, the feedback state exact in all three) or by an explicit
    ``rho``.  A `ParametricMatching` is refused by ``"perfect"`` (its controller cannot
    compute the plant's grades), an `IT2TSModel` from a parameter box by
    ``"membership-dependent"``; ``"independent"`` takes either.

    Parameters
    ----------
    model : object
        Anything with ``A (r, n, n)`` and ``B (r, n, m)`` (a `fuzzypdc.ts.model.TSModel`); for
        ``matching="membership-dependent"`` an `IT2TSModel`, a `PremiseErrorMatching` or a
        `ParametricMatching` (its grades give ``rho`` and its check), or any model with an
        explicit ``rho``.
    gains : array_like, shape (r_c, m, n) or (m, n)
        The controller, ``u = -sum_j k_j F_j e``; a single ``(m, n)`` gain is one rule.
    matching : {"perfect", "independent", "membership-dependent"}, keyword-only
        ``"perfect"``: the controller's grades are the model's (``r_c = r``, a PDC law);
        ``"independent"``: its grades are unrelated to the model's (``Gamma_ij < 0`` for every
        plant rule ``i`` and controller rule ``j``; ``r_c`` may differ from ``r``), e.g. a gain
        schedule interpolated in time, or one gain (``r_c = 1``); ``"membership-dependent"``:
        imperfect premise matching with ``k_j >= rho_j w_j`` (the theorem of
        `fuzzypdc.synthesis.it2`, ``r_c = r``), e.g. an IT2 scheduling of these gains.
    rho : array_like, shape (r,), optional, keyword-only
        Ratio bounds of ``"membership-dependent"``; default ``model.ratio_bounds(m)``.  With a
        model that has no grades (a `TSModel`), ``rho`` is required and ``k_j >= rho_j w_j``
        is the caller's assumption, not checked (the message says so); with an IT2 model it is
        checked on the model's grades.
    weight_m : float, optional, keyword-only
        Weight of the upper firing strengths of an IT2 model's controller (as in
        `fuzzypdc.synthesis.it2.synthesize_it2`).
    conditions : {"tanaka-wang", "tuan", "all-pairs", "liu-zhang", "polya"}, keyword-only
        Pair relaxation of the perfect matching (the independent matching has its own blocks);
        ``"liu-zhang"`` and ``"polya"`` are the less conservative analyses of the same gains;
        the membership-dependent matching takes ``"tanaka-wang"`` or ``"tuan"`` for (C2).
    polya_degree : int, optional, keyword-only
        As in `synthesize` (``conditions="polya"`` only).
    objective : {"feasibility", "max-decay", "guaranteed-cost"}, keyword-only
        ``"max-decay"``: the largest decay rate certified for these gains (bisection).
    decay_rate, Q, R, e0, input_bound, pole_region, region_box, x_bounds : keyword-only
        As in `synthesize`.
    max_gain : float, optional, keyword-only
        ``kappa``: the gains must have ``||F_j||_2 <= kappa``; fixed gains that break it give
        ``"infeasible"`` from the computed norms, without a solve.
    margin, backend, solver, fallback, scaling, max_decay_bounds, tol, diagnose, cost_lift
        Keyword-only, as in `synthesize`.

    Returns
    -------
    Design
        ``F`` is ``gains`` exactly (not ``M X^{-1}``); ``status`` ``"certified"`` (``P``
        passed the numpy certificate), ``"infeasible"`` (Clarabel proved that no common
        quadratic ``P`` exists for these conditions, or the gains break ``max_gain``) or
        ``"undetermined"``.  For ``"membership-dependent"`` with an IT2 model an
        `fuzzypdc.synthesis.it2.IT2Design` (``Y`` and the ratio bounds with their check; it
        is certified only if that check passes too).

    Raises
    ------
    InvalidInputError
        Gains of the wrong shape, not finite, a rule count that does not fit the matching, an
        unknown matching, ``rho`` missing or given where it is not used, or a bad option.

    Examples
    --------
    >>> d = certify_gains(model, lqr_gain, matching="independent", objective="max-decay")
    ... # doctest: +SKIP
    """
    given = options_in(locals())
    t0 = time.perf_counter()
    A, B = model_arrays(model)
    r, n, m = B.shape
    _require_inputs("certify_gains", m)
    if matching not in GAIN_MATCHINGS:
        raise InvalidInputError(
            f"matching: expected one of {', '.join(GAIN_MATCHINGS)} but found {matching!r}"
        )
    F = as_array("gains", gains, ndim=(2, 3))
    if F.ndim == 2:
        F = F[None]
    if F.shape[1:] != (m, n) or F.shape[0] < 1:
        raise InvalidInputError(
            f"gains: expected shape (r_c, m, n) = (r_c, {m}, {n}) for a model with n = {n} "
            f"states and m = {m} inputs but found {tuple(F.shape)}"
        )
    F = check_finite("gains", F).copy()
    r_c = F.shape[0]
    if matching == "perfect":
        _refuse_unmeasured(model, "certify_gains(matching='perfect')")
    if matching == "perfect" and r_c != r:
        raise InvalidInputError(
            f"gains: matching='perfect' needs one gain per model rule (r = {r}) but found "
            f"{r_c}; use matching='independent' for a controller whose grades are not the "
            "model's"
        )
    if matching == "membership-dependent" and r_c != r:
        raise InvalidInputError(
            f"gains: matching='membership-dependent' needs one gain per model rule (r = {r}) "
            f"but found {r_c}; use matching='independent' for another rule count"
        )
    opts = SynthesisOptions.create(r_c, n, m, **given)
    grades = ratio = rcheck = None
    if matching == "membership-dependent":
        grades, rho, ratio, rcheck = _membership_ratio(model, rho, weight_m, r)
    elif rho is not None or weight_m is not None:
        raise InvalidInputError(
            f"rho, weight_m: only matching='membership-dependent' uses them (matching is "
            f"{matching!r})"
        )
    cond = Conditions(opts, n_plant_rules=r, matching=matching, rho=rho, gains=F)
    solver_ = Solver(cond)
    if opts.objective == "max-decay":
        design = solver_.max_decay(A, B)
    else:
        design = solver_.solve(A, B, opts.decay_rate or 0.0)
    if grades is not None:
        design = it2_design(design, model, grades, matching, opts.conditions, ratio, rcheck)
    elif matching == "membership-dependent" and design.certified:
        design = replace(
            design,
            message=f"{design.message}; valid where k_j >= rho_j w_j, which was given, not "
            "checked (pass an IT2TSModel or a PremiseErrorMatching to check it)",
        )
    return replace(design, total_time=time.perf_counter() - t0)


def _membership_ratio(model, rho, weight_m, r: int):
    """``(m or None, rho, RatioBounds or None, RatioCheck or None)`` of a membership matching."""
    if isinstance(model, IT2TSModel | PremiseErrorMatching | ParametricMatching):
        require_measured_premises(model, "certify_gains(matching='membership-dependent')")
        m = grade_weight(model, weight_m)
        if rho is None:
            ratio = model.ratio_bounds(m)
        else:
            given = check_finite("rho", check_shape("rho", as_array("rho", rho), (r,)))
            ratio = RatioBounds(rho=given, weight_m=m, per_premise={})
        return m, ratio.rho, ratio, ratio_check(model, ratio.rho, m)
    if rho is None:
        raise InvalidInputError(
            "rho: matching='membership-dependent' needs the ratio bounds k_j >= rho_j w_j; give "
            "rho, or a model with grades (an IT2TSModel, a PremiseErrorMatching for premises "
            "measured with a bounded error, or a ParametricMatching for premises that depend on "
            f"an uncertain parameter) instead of a {type(model).__name__}"
        )
    if weight_m is not None:
        raise InvalidInputError(
            f"weight_m: only an IT2 model's controller has a weight; the model is a "
            f"{type(model).__name__}"
        )
    return None, check_finite("rho", check_shape("rho", as_array("rho", rho), (r,))), None, None


def _refuse_unmeasured(model, where: str) -> None:
    """The perfect matching needs the plant's own grades, which a ParametricMatching lacks."""
    if isinstance(model, ParametricMatching):
        raise InvalidInputError(
            f"{where}: the perfect matching assumes the controller evaluates the plant's own "
            "grades, but a ParametricMatching's plant grades depend on a parameter the "
            "controller does not measure; use synthesize_it2(matching) or certify_gains(matching, "
            "gains, matching='membership-dependent') (ratio bounds over state box x parameter "
            "box), or matching='independent'"
        )


def model_arrays(model) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of a model, checked: ``A (r, n, n)``, ``B (r, n, m)``, finite."""
    try:
        A, B = model.A, model.B
    except AttributeError as exc:
        raise InvalidInputError(
            f"model: expected an object with attributes A (r, n, n) and B (r, n, m) but found "
            f"{type(model).__name__}"
        ) from exc
    A = as_array("A", A, ndim=3)
    B = as_array("B", B, ndim=3)
    r, n = A.shape[0], A.shape[1]
    check_shape("B", B, (r, n, None))
    return _check_model(A, B, r, n, B.shape[2])


def _require_inputs(where: str, m: int) -> None:
    if m == 0:
        raise InvalidInputError(
            f"{where}: the model has no inputs (B of shape (r, n, 0)), so there is no controller "
            "to design or certify; analyse its stability with fuzzypdc.analyze_stability "
            "(fuzzypdc.synthesis.stability)"
        )


def _check_model(A, B, r: int, n: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    A = check_finite("A", check_shape("A", as_array("A", A), (r, n, n)))
    B = check_finite("B", check_shape("B", as_array("B", B), (r, n, m)))
    return A, B


def _as_keywords(o: SynthesisOptions) -> dict:
    out = {name: getattr(o, name) for name in OPTION_NAMES}
    if not out["pole_region"]:
        out["pole_region"] = None
    if o.objective != "guaranteed-cost":
        out["Q"] = out["R"] = None
    return out


def _resolve_options(options, given: dict, r: int, n: int, m: int) -> SynthesisOptions:
    if options is None:
        return SynthesisOptions.create(r, n, m, **given)
    if not isinstance(options, SynthesisOptions):
        raise InvalidInputError(
            f"options: expected a SynthesisOptions but found {type(options).__name__}"
        )
    changed = [k for k, v in given.items() if not _same(v, _DEFAULTS[k])]
    if changed:
        raise InvalidInputError(
            f"options: give either options= or keywords, not both (also given: {changed})"
        )
    if (options.n_rules, options.n_states, options.n_inputs) != (r, n, m):
        raise InvalidInputError(
            f"options: made for (r, n, m) = {(options.n_rules, options.n_states, options.n_inputs)}"
            f" but the model has {(r, n, m)}"
        )
    return options


def _same(a, b) -> bool:
    if a is None or b is None:
        return a is b
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return False
    return a == b
