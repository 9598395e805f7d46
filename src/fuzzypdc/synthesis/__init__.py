"""LMI synthesis of PDC gains for Takagi-Sugeno models, with an independent certificate.

The conditions are those of SPEC section 6 (and the all-pairs family of SPEC section 7), written
in the congruent variables ``X = P^{-1}``, ``M_i = F_i X``::

    Gamma_ij = He(A_i X - B_i M_j) + 2 alpha X,        He(S) = S + S^T

- Tanaka-Wang [1]_: ``Gamma_ii < 0``, ``Gamma_ij + Gamma_ji <= 0`` (i < j).
- Tuan et al. [2]_: ``Gamma_ii < 0``, ``(2/(r-1)) Gamma_ii + Gamma_ij + Gamma_ji < 0`` (i != j).
- all-pairs (imperfect premise matching, SPEC section 7): ``Gamma_ij < 0`` for all i, j.

Options that combine with any family: a decay rate ``alpha`` (or the largest one, by bisection
on the generalised eigenvalue problem), a guaranteed cost for ``J = int e'Qe + u'Ru dt`` from
``e_0``, an input bound ``||u|| <= mu`` on the ellipsoid through ``e_0``, a box that must contain
that ellipsoid, and pole regions (Chilali and Gahinet [3]_) for the local loops.  Strict
inequalities ``< 0`` are imposed as ``<= -margin I``; the non-strict ones are tightened the same
way, so that a solver answer accurate to its tolerance still passes the certificate.

A solver answer is never trusted: :func:`certify` recomputes every condition block with numpy
from the returned ``F`` and ``P`` alone, and a design is usable only when that check passes.

References
----------
.. [1] K. Tanaka and H. O. Wang, *Fuzzy Control Systems Design and Analysis*, Wiley, 2001.
.. [2] H. D. Tuan, P. Apkarian, T. Narikiyo and Y. Yamamoto, "Parameterized linear matrix
   inequality techniques in fuzzy control system design", IEEE TFS 9(2), 2001.
.. [3] M. Chilali and P. Gahinet, "H-infinity design with pole placement constraints: an LMI
   approach", IEEE TAC 41(3), 1996.
"""

from __future__ import annotations

import threading
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import cvxpy as cp
import numpy as np

from fuzzypdc._validation import as_array, check_finite, check_keywords, check_positive, check_shape
from fuzzypdc.errors import CertificationError, InfeasibleLMIError, InvalidInputError, SolverError

__all__ = [
    "CONDITIONS",
    "OBJECTIVES",
    "CHECK_REL_TOL",
    "OPTION_NAMES",
    "Strip",
    "Disc",
    "Cone",
    "SynthesisOptions",
    "BlockCheck",
    "Certificate",
    "Design",
    "SynthesisProblem",
    "FastSynthesis",
    "synthesize",
    "certify",
    "local_poles",
    "pair_poles",
    "pole_ranges",
]

CONDITIONS = ("tanaka-wang", "tuan", "all-pairs")
OBJECTIVES = ("feasibility", "max-decay", "guaranteed-cost")

#: Relative tolerance of the certificate: a block passes as ``< 0`` when its largest eigenvalue
#: is below ``-CHECK_REL_TOL * ||block||_2``, and as ``<= 0`` when below ``+CHECK_REL_TOL *
#: ||block||_2``.
CHECK_REL_TOL = 1e-9

# Status values of a Design.
OPTIMAL = "optimal"
INFEASIBLE = "infeasible"
INACCURATE = "inaccurate"
UNCERTIFIED = "uncertified"
SOLVER_ERROR = "solver_error"

# More iterative refinement of Clarabel's linear solves: on the robot models its default stops
# at "almost solved" (cvxpy: optimal_inaccurate) on answers whose certificate margin is 1e4
# times the solver's tolerance; refining the KKT solves reaches "solved" in the same number of
# interior-point iterations.
_CLARABEL_OPTIONS = {
    "static_regularization_constant": 1e-7,
    "iterative_refinement_reltol": 1e-14,
    "iterative_refinement_abstol": 1e-14,
    "iterative_refinement_max_iter": 20,
}
# FastSynthesis's defaults (profiled on the 16-rule robot problem, 137 PSD cones of size 3, 7 to 9
# interior-point iterations): iterative refinement was a fifth of Clarabel's time for the same
# iterations and status; presolve and chordal decomposition find nothing in 3x3 blocks (and
# would forbid updating a solver in place).  Equilibration is off because an updated solver keeps
# the scaling of the data it was built with: off, a re-design computes exactly what a new solver
# would, whatever was solved before (same iterations on the robot problem).  The answer is
# certified by `certify` either way; `settings` overrides them.
_FAST_CLARABEL = {
    "iterative_refinement_enable": False,
    "presolve_enable": False,
    "chordal_decomposition_enable": False,
    "equilibrate_enable": False,
}
# FastSynthesis's early stop (a zero-objective problem needs a feasible point, not a closed
# duality gap): Clarabel's scaled primal residual, and kappa / tau of its homogeneous embedding,
# which grows without bound when an infeasibility certificate forms.
_EARLY_RES_PRIMAL = 1e-5
_EARLY_KTRATIO = 1e-1


def _csc(values, rows, indptr, shape):
    import scipy.sparse as sp

    return sp.csc_matrix((values, rows, indptr), shape=shape)


def _primal_feasible(info) -> bool:
    """Clarabel termination callback: True once the iterate is primal feasible."""
    return info.res_primal <= _EARLY_RES_PRIMAL and info.ktratio <= _EARLY_KTRATIO


# SCS is the fallback: capped so that a hopeless fallback costs seconds, not minutes (its answer
# must pass the same certificate anyway)
_SCS_OPTIONS = {"eps_abs": 1e-8, "eps_rel": 1e-8, "max_iters": 5_000, "time_limit_secs": 8.0}
_MAX_BISECTIONS = 60


# --------------------------------------------------------------------------------- regions


@dataclass(frozen=True)
class Strip:
    """Half plane ``Re s <= -a`` for the local poles.

    Parameters
    ----------
    a : float  [1/s]
        Required distance of the poles to the left of the imaginary axis.
    """

    a: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "a", _finite_float("Strip.a", self.a))


@dataclass(frozen=True)
class Disc:
    """Disc of centre ``-q`` and radius ``rho`` for the local poles.

    Parameters
    ----------
    q : float  [1/s]
        The centre is at ``-q`` on the real axis.
    rho : float  [1/s]
        Radius, > 0.
    """

    q: float
    rho: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "q", _finite_float("Disc.q", self.q))
        object.__setattr__(self, "rho", check_positive("Disc.rho", self.rho))


@dataclass(frozen=True)
class Cone:
    """Damping cone ``|arg(-s)| <= theta``, i.e. damping ``zeta >= cos(theta)``.

    Parameters
    ----------
    theta : float  [rad]
        Half angle of the cone, in ``(0, pi/2)``.
    """

    theta: float

    def __post_init__(self) -> None:
        t = _finite_float("Cone.theta", self.theta)
        if not 0.0 < t < np.pi / 2:
            raise InvalidInputError(
                f"Cone.theta: expected an angle in (0, pi/2) [rad] but found {t!r}; "
                "for a damping zeta >= z use theta = arccos(z)"
            )
        object.__setattr__(self, "theta", t)


# --------------------------------------------------------------------------------- options


@dataclass(frozen=True)
class SynthesisOptions:
    """Validated options of one synthesis problem (see :func:`synthesize` for the meaning).

    Build it with :meth:`SynthesisOptions.create`, which checks every entry against the model
    dimensions.
    """

    n_rules: int
    n_states: int
    n_inputs: int
    conditions: str = "tanaka-wang"
    objective: str = "feasibility"
    decay_rate: float | None = None
    Q: np.ndarray | None = None
    R: np.ndarray | None = None
    e0: np.ndarray | None = None
    input_bound: float | None = None
    pole_region: tuple[Strip | Disc | Cone, ...] = ()
    region_box: np.ndarray | None = None
    margin: float = 1e-6

    @classmethod
    def create(
        cls,
        n_rules: int,
        n_states: int,
        n_inputs: int,
        *,
        conditions: str = "tanaka-wang",
        objective: str = "feasibility",
        decay_rate: float | None = None,
        Q=None,
        R=None,
        e0=None,
        input_bound: float | None = None,
        pole_region=None,
        region_box=None,
        margin: float = 1e-6,
    ) -> SynthesisOptions:
        """Check the options against ``(n_rules, n_states, n_inputs)`` and freeze them."""
        r, n, m = int(n_rules), int(n_states), int(n_inputs)
        if conditions not in CONDITIONS:
            raise InvalidInputError(
                f"conditions: expected one of {', '.join(CONDITIONS)} but found {conditions!r}"
            )
        if objective not in OBJECTIVES:
            raise InvalidInputError(
                f"objective: expected one of {', '.join(OBJECTIVES)} but found {objective!r}"
            )
        if decay_rate is not None:
            if objective == "max-decay":
                raise InvalidInputError(
                    "decay_rate: a fixed decay rate cannot be combined with objective='max-decay'"
                    "; give max_decay_bounds instead"
                )
            decay_rate = check_positive("decay_rate", decay_rate, allow_zero=True)
        if e0 is not None:
            e0 = check_finite("e0", check_shape("e0", as_array("e0", e0), (n,))).copy()
        if objective == "guaranteed-cost":
            if e0 is None:
                raise InvalidInputError(
                    "e0: objective='guaranteed-cost' needs the initial error e0, shape "
                    f"({n},); the bound is J <= e0^T P e0"
                )
            Q = np.eye(n) if Q is None else _psd("Q", Q, n)
            R = np.eye(m) if R is None else _psd("R", R, m)
        elif Q is not None or R is not None:
            raise InvalidInputError(
                "Q, R: weights are only used with objective='guaranteed-cost' "
                f"but objective is {objective!r}"
            )
        if input_bound is not None:
            input_bound = check_positive("input_bound", input_bound)
            if e0 is None:
                raise InvalidInputError(
                    "e0: input_bound bounds ||u|| on the ellipsoid through e0; give e0, "
                    f"shape ({n},)"
                )
        if region_box is not None:
            region_box = as_array("region_box", region_box)
            region_box = check_finite("region_box", check_shape("region_box", region_box, (n,)))
            if np.any(region_box <= 0):
                raise InvalidInputError(
                    f"region_box: expected half-widths b_k > 0 but found {region_box.tolist()}"
                )
            if e0 is None:
                raise InvalidInputError(
                    f"e0: region_box keeps the ellipsoid through e0 inside the box; give e0, "
                    f"shape ({n},)"
                )
            region_box = region_box.copy()
        regions: tuple = ()
        if pole_region is not None:
            regions = (
                (pole_region,)
                if isinstance(pole_region, Strip | Disc | Cone)
                else tuple(pole_region)
            )
            for k, reg in enumerate(regions):
                if not isinstance(reg, Strip | Disc | Cone):
                    raise InvalidInputError(
                        f"pole_region[{k}]: expected Strip, Disc or Cone but found "
                        f"{type(reg).__name__}"
                    )
        margin = check_positive("margin", margin)
        return cls(
            n_rules=r,
            n_states=n,
            n_inputs=m,
            conditions=conditions,
            objective=objective,
            decay_rate=decay_rate,
            Q=Q,
            R=R,
            e0=e0,
            input_bound=input_bound,
            pole_region=regions,
            region_box=region_box,
            margin=margin,
        )

    @property
    def homogeneous(self) -> bool:
        """True when every condition is invariant under scaling ``(X, M) -> c (X, M)``."""
        return self.objective != "guaranteed-cost" and self.e0 is None

    def optional_families(self) -> list[str]:
        """Names of the options that can be dropped to locate an infeasibility."""
        out = []
        if self.decay_rate:
            out.append("decay_rate")
        if self.input_bound is not None:
            out.append("input_bound")
        if self.region_box is not None:
            out.append("region_box")
        if self.pole_region:
            out.append("pole_region")
        return out

    def without(self, name: str) -> SynthesisOptions:
        """The same options with one optional family removed."""
        if name == "decay_rate":
            return replace(self, decay_rate=None)
        if name == "input_bound":
            opts = replace(self, input_bound=None)
        elif name == "region_box":
            opts = replace(self, region_box=None)
        elif name == "pole_region":
            return replace(self, pole_region=())
        else:
            raise InvalidInputError(f"without: unknown option family {name!r}")
        if (
            opts.input_bound is None
            and opts.region_box is None
            and opts.objective != ("guaranteed-cost")
        ):
            opts = replace(opts, e0=None)
        return opts

    def to_dict(self) -> dict:
        """JSON-friendly form (lists instead of arrays)."""
        return {
            "conditions": self.conditions,
            "objective": self.objective,
            "decay_rate": self.decay_rate,
            "Q": _list(self.Q),
            "R": _list(self.R),
            "e0": _list(self.e0),
            "input_bound": self.input_bound,
            "pole_region": [
                {"type": type(reg).__name__, **reg.__dict__} for reg in self.pole_region
            ],
            "region_box": _list(self.region_box),
            "margin": self.margin,
        }


# --------------------------------------------------------------------------------- results


@dataclass(frozen=True)
class BlockCheck:
    """Largest eigenvalues of one family of condition blocks, recomputed with numpy.

    Attributes
    ----------
    family : str
        Name of the family, e.g. ``"Gamma_ii"``, ``"Gamma_ij+Gamma_ji"``, ``"input-bound"``.
    strict : bool
        True when the condition is ``< 0``, False when ``<= 0``.
    indices : tuple of tuple of int
        Rule indices ``(i, j)`` (or ``(i,)``) of each block, 0-based.
    lambda_max : ndarray, shape (k,)
        Largest eigenvalue of each block (a block ``>= 0`` is stored negated).
    scale : ndarray, shape (k,)
        Spectral norm of each block, the scale of the check tolerance.
    passed : bool
        Every block satisfies its condition with the certificate's tolerance.
    """

    family: str
    strict: bool
    indices: tuple[tuple[int, ...], ...]
    lambda_max: np.ndarray
    scale: np.ndarray
    passed: bool

    @property
    def worst(self) -> int:
        """Position of the block with the smallest relative margin."""
        return int(np.argmax(self.lambda_max / np.maximum(self.scale, np.finfo(float).tiny)))


@dataclass(frozen=True)
class Certificate:
    """Result of the independent eigenvalue check of a ``(F, P)`` pair (SPEC section 6).

    Attributes
    ----------
    passed : bool
        ``lambda_min(P) > rel_tol * ||P||`` and every block passes.
    lambda_min_P : float
        Smallest eigenvalue of ``P``.
    blocks : tuple of BlockCheck
        One entry per condition family.
    worst_family : str
        Family of the block closest to violation (relative to its scale).
    worst_index : tuple of int
        Its rule indices (0-based).
    worst_lambda_max : float
        Its largest eigenvalue.
    margin : float
        ``-worst_lambda_max``; positive when that block is strictly negative definite.
    rel_tol : float
        Relative tolerance of the check (see :data:`CHECK_REL_TOL`).
    cost_bound : float or None
        ``e0^T P e0``, the guaranteed bound on ``J`` (with cost blocks) or the level of the
        invariant ellipsoid (input bound, region box; must be ``<= 1``).
    decay_rate : float
        The ``alpha`` used in ``Gamma_ij``.
    message : str
        What passed or failed.
    """

    passed: bool
    lambda_min_P: float
    blocks: tuple[BlockCheck, ...]
    worst_family: str
    worst_index: tuple[int, ...]
    worst_lambda_max: float
    margin: float
    rel_tol: float
    cost_bound: float | None
    decay_rate: float
    message: str

    def to_dict(self) -> dict:
        """JSON-friendly summary (no per-block arrays)."""
        return {
            "passed": self.passed,
            "lambda_min_P": self.lambda_min_P,
            "worst_family": self.worst_family,
            "worst_index": list(self.worst_index),
            "worst_lambda_max": self.worst_lambda_max,
            "margin": self.margin,
            "rel_tol": self.rel_tol,
            "cost_bound": self.cost_bound,
            "decay_rate": self.decay_rate,
            "families": {b.family: {"passed": b.passed, "strict": b.strict} for b in self.blocks},
            "message": self.message,
        }


@dataclass(frozen=True)
class Design:
    """Result of a synthesis: gains, Lyapunov matrix, status and certificate.

    Attributes
    ----------
    success : bool
        True only when the solver reported an optimal answer and the certificate passed;
        only then are ``F`` and ``P`` a usable controller.
    status : str
        ``"optimal"``, ``"infeasible"``, ``"inaccurate"``, ``"uncertified"`` or
        ``"solver_error"``.
    message : str
        What happened and, on failure, what to relax.
    F : ndarray, shape (r, m, n) or None
        PDC gains, ``u = -sum_i h_i F_i e``.
    P : ndarray, shape (n, n) or None
        Lyapunov matrix, ``V = e^T P e``.
    X : ndarray, shape (n, n) or None
        ``P^{-1}`` as returned by the solver.
    certificate : Certificate or None
        Independent check of ``(F, P)``; None when the solver returned no point.
    conditions : str
        Condition family used (``"tanaka-wang"``, ``"tuan"``, ``"all-pairs"``).
    options : SynthesisOptions
        Every option of the problem.
    decay_rate : float or None
        The decay rate imposed or (objective ``"max-decay"``) the largest one found.
    cost_bound : float or None
        ``e0^T P e0`` from the certificate when ``e0`` is given.
    solver : str or None
        Solver whose answer is reported.
    attempts : tuple of (str, str)
        ``(solver, cvxpy status)`` of every solve, in order.
    build_time, solve_time, total_time : float  [s]
        Problem construction (with compilation), time spent in ``Problem.solve`` and wall time.
    binding : tuple of str
        For an infeasible problem, the option families whose removal makes it feasible
        (``("stability",)`` when the conditions alone are infeasible); empty when unknown.
    details : dict
        Extra information (bisection bracket and number of solves for ``"max-decay"``).
    """

    success: bool
    status: str
    message: str
    conditions: str
    options: SynthesisOptions
    F: np.ndarray | None = None
    P: np.ndarray | None = None
    X: np.ndarray | None = None
    certificate: Certificate | None = None
    decay_rate: float | None = None
    cost_bound: float | None = None
    solver: str | None = None
    attempts: tuple[tuple[str, str], ...] = ()
    build_time: float = 0.0
    solve_time: float = 0.0
    total_time: float = 0.0
    binding: tuple[str, ...] = ()
    details: dict = field(default_factory=dict)

    @property
    def certified(self) -> bool:
        """Solver status optimal and the independent certificate passed."""
        return self.status == OPTIMAL and self.certificate is not None and self.certificate.passed

    def require(self) -> Design:
        """Return ``self`` if certified, otherwise raise the matching error.

        Raises
        ------
        InfeasibleLMIError
            The solver proved the conditions infeasible.
        CertificationError
            The solver's answer failed the certificate.
        SolverError
            The solver failed or was inaccurate.
        """
        if self.certified:
            return self
        if self.status == INFEASIBLE:
            raise InfeasibleLMIError(self.message)
        if self.status == UNCERTIFIED:
            raise CertificationError(self.message)
        raise SolverError(self.message)

    raise_if_failed = require

    def summary(self) -> dict:
        """JSON-friendly summary for ``results.json`` (arrays as nested lists)."""
        return {
            "certified": self.certified,
            "success": self.success,
            "status": self.status,
            "message": self.message,
            "conditions": self.conditions,
            "objective": self.options.objective,
            "decay_rate": self.decay_rate,
            "cost_bound": self.cost_bound,
            "P": _list(self.P),
            "F": _list(self.F),
            "solver": self.solver,
            "attempts": [list(a) for a in self.attempts],
            "build_time": self.build_time,
            "solve_time": self.solve_time,
            "total_time": self.total_time,
            "binding": list(self.binding),
            "certificate": None if self.certificate is None else self.certificate.to_dict(),
            "options": self.options.to_dict(),
            "details": {
                k: _list(v) if isinstance(v, np.ndarray) else v for k, v in self.details.items()
            },
        }

    to_dict = summary


# --------------------------------------------------------------------------------- problem


class SynthesisProblem:
    """A parameterised (DPP) cvxpy problem for ``(r, n, m, options)``, built once.

    The vertex matrices ``A_i, B_i`` and the decay rate are ``cp.Parameter`` s, so a new model of
    the same size (or a bisection step) re-solves without re-compiling.

    Parameters
    ----------
    n_rules, n_states, n_inputs : int
        ``r``, ``n``, ``m``.
    solver : str
        First solver (cvxpy name), default ``"CLARABEL"``.
    fallback : str or None
        Solver tried when the first is inaccurate, fails, or its answer fails the certificate.
    **options
        Keyword options of :class:`SynthesisOptions` (``conditions``, ``objective``,
        ``decay_rate``, ``Q``, ``R``, ``e0``, ``input_bound``, ``pole_region``, ``region_box``,
        ``margin``); unknown keywords are refused.

    Examples
    --------
    >>> prob = SynthesisProblem(16, 3, 2, conditions="tuan")   # doctest: +SKIP
    >>> design = prob.solve(model.A, model.B)                  # doctest: +SKIP
    """

    _OPTION_NAMES = (
        "conditions",
        "objective",
        "decay_rate",
        "Q",
        "R",
        "e0",
        "input_bound",
        "pole_region",
        "region_box",
        "margin",
    )

    def __init__(
        self,
        n_rules: int,
        n_states: int,
        n_inputs: int,
        *,
        solver: str = "CLARABEL",
        fallback: str | None = "SCS",
        options: SynthesisOptions | None = None,
        **kwargs,
    ) -> None:
        t0 = time.perf_counter()
        check_keywords("SynthesisProblem", kwargs, self._OPTION_NAMES)
        for name, value in (("n_rules", n_rules), ("n_states", n_states), ("n_inputs", n_inputs)):
            if int(value) != value or value < 1:
                raise InvalidInputError(f"{name}: expected an integer >= 1 but found {value!r}")
        if options is None:
            options = SynthesisOptions.create(n_rules, n_states, n_inputs, **kwargs)
        elif kwargs:
            raise InvalidInputError("SynthesisProblem: give either options= or keywords, not both")
        self.options = options
        self.solver = str(solver).upper()
        self.fallback = None if fallback is None else str(fallback).upper()
        self._build()
        self._compiled: set[str] = set()
        self._compile(self.solver)
        self.build_time = time.perf_counter() - t0

    # -- construction ------------------------------------------------------------------

    def _build(self) -> None:
        o = self.options
        r, n, m = o.n_rules, o.n_states, o.n_inputs
        # One small parameter / variable per rule: cvxpy compiles these several times faster
        # than slices of one stacked product.
        self.A = [cp.Parameter((n, n), name=f"A_{i}") for i in range(r)]
        self.B = [cp.Parameter((n, m), name=f"B_{i}") for i in range(r)]
        self.alpha = cp.Parameter(nonneg=True, name="alpha", value=0.0)
        X = cp.Variable((n, n), symmetric=True, name="X")
        Mi = [cp.Variable((m, n), name=f"M_{i}") for i in range(r)]
        self.X, self.M = X, Mi
        AXi = [self.A[i] @ X for i in range(r)]
        BM: dict = {}
        cache: dict = {}
        aX = 2 * self.alpha * X  # shared by every Gamma_ij

        def local(i: int):
            if (i, i) not in BM:
                BM[i, i] = self.B[i] @ Mi[i]
            return AXi[i] - BM[i, i]

        def gamma(i: int, j: int):
            if (i, j) not in cache:
                if (i, j) not in BM:
                    BM[i, j] = self.B[i] @ Mi[j]
                G = AXi[i] - BM[i, j]
                cache[i, j] = G + G.T + aX
            return cache[i, j]

        eps = o.margin
        cons = []
        # Homogeneous conditions only fix a scale; X >= I keeps the gains well conditioned.
        cons.append(X >> (np.eye(n) if o.homogeneous else eps * np.eye(n)))
        for fam in _families(o, X, Mi, gamma, local, cp.bmat):
            for _, blk in fam.blocks:
                k = blk.shape[0]
                cons.append(blk << -eps * np.eye(k))
        if o.region_box is not None:
            cons.append(cp.diag(X) <= o.region_box**2 - eps)
        objective = cp.Minimize(0)
        if o.objective == "guaranteed-cost":
            self.gamma = cp.Variable(name="gamma")
            e0 = o.e0.reshape(-1, 1)
            cons.append(cp.bmat([[cp.reshape(self.gamma, (1, 1), order="C"), e0.T], [e0, X]]) >> 0)
            objective = cp.Minimize(self.gamma)
        self.problem = cp.Problem(objective, cons)

    def _compile(self, solver: str) -> None:
        if solver in self._compiled:
            return
        o = self.options
        for i in range(o.n_rules):
            self.A[i].value = np.zeros((o.n_states, o.n_states))
            self.B[i].value = np.zeros((o.n_states, o.n_inputs))
        self.problem.get_problem_data(solver)
        self._compiled.add(solver)

    # -- solving -------------------------------------------------------------------------

    def solve(self, A, B, *, decay_rate: float | None = None) -> Design:
        """Solve for the vertex matrices ``A (r, n, n)``, ``B (r, n, m)``.

        Parameters
        ----------
        A : array_like, shape (r, n, n)
        B : array_like, shape (r, n, m)
        decay_rate : float, optional  [1/s]
            Override of the decay rate (used by the bisection); default the option's.

        Returns
        -------
        Design
            For objective ``"max-decay"`` the bisection result (see :meth:`max_decay`).
        """
        if self.options.objective == "max-decay" and decay_rate is None:
            return self.max_decay(A, B)
        t0 = time.perf_counter()
        A, B = self._set_model(A, B)
        alpha = self.options.decay_rate if decay_rate is None else decay_rate
        design = self._solve_once(A, B, alpha or 0.0)
        return replace(design, build_time=self.build_time, total_time=time.perf_counter() - t0)

    def max_decay(
        self, A, B, *, bounds: tuple[float, float] = (0.0, 100.0), tol: float = 1e-3
    ) -> Design:
        """Largest decay rate by bisection over ``alpha`` (the GEVP of SPEC section 6).

        Parameters
        ----------
        A : array_like, shape (r, n, n)
        B : array_like, shape (r, n, m)
        bounds : (float, float)  [1/s]
            Search interval ``(lo, hi)``; ``lo`` must be certified-feasible.
        tol : float  [1/s]
            Bisection stops when the bracket is narrower than ``tol``: the returned ``alpha``
            is certified and ``alpha + tol`` was found infeasible (or uncertifiable), unless the
            upper bound itself is feasible (then ``details["at_upper_bound"]`` is True).

        Returns
        -------
        Design
            Certified design at the largest certified ``alpha`` found.
        """
        A, B = self._set_model(A, B)
        # An uncertified optimum inside the bisection just means 'too close to the edge'.
        return _bisect_decay(
            lambda alpha: self._solve_once(A, B, alpha, fallback_uncertified=False),
            bounds,
            tol,
            conditions=self.options.conditions,
            build_time=self.build_time,
        )

    def _set_model(self, A, B) -> tuple[np.ndarray, np.ndarray]:
        o = self.options
        A, B = _check_model(A, B, o.n_rules, o.n_states, o.n_inputs)
        for i in range(o.n_rules):
            self.A[i].value = A[i]
            self.B[i].value = B[i]
        return A, B

    def _solve_once(
        self, A: np.ndarray, B: np.ndarray, alpha: float, *, fallback_uncertified: bool = True
    ) -> Design:
        o = self.options
        opts = replace(o, decay_rate=alpha)
        self.alpha.value = alpha
        attempts: list[tuple[str, str]] = []
        solve_time = 0.0
        solvers = [self.solver] + ([self.fallback] if self.fallback else [])
        last: Design | None = None
        for k, name in enumerate(solvers):
            status, elapsed, err = self._run_solver(name)
            solve_time += elapsed
            attempts.append((name, status))
            if (
                status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE)
                and k == 0
                and (status == cp.INFEASIBLE or not self.fallback)
            ):
                return self._infeasible(opts, attempts, solve_time)
            if status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
                last = self._infeasible(opts, attempts, solve_time)
                if status == cp.INFEASIBLE:
                    return last
                continue
            if (
                status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE)
                or self.X.value is None
                or any(Mv.value is None for Mv in self.M)
            ):
                last = Design(
                    success=False,
                    status=SOLVER_ERROR,
                    conditions=o.conditions,
                    options=opts,
                    message=(
                        f"{name} failed ({status}{': ' + err if err else ''}); try "
                        "another solver, a larger margin, or rescale the model"
                    ),
                    decay_rate=alpha,
                    solver=name,
                    attempts=tuple(attempts),
                    solve_time=solve_time,
                )
                continue
            X = _sym(np.array(self.X.value))
            M = np.stack([np.asarray(Mv.value, dtype=float) for Mv in self.M])
            try:
                P = _sym(np.linalg.inv(X))
            except np.linalg.LinAlgError:
                P = None
            if P is None or not np.all(np.isfinite(P)):
                last = Design(
                    success=False,
                    status=UNCERTIFIED,
                    conditions=o.conditions,
                    options=opts,
                    message=f"{name}: the returned X is singular",
                    decay_rate=alpha,
                    solver=name,
                    attempts=tuple(attempts),
                    solve_time=solve_time,
                )
                continue
            F = M @ P
            cert = _certify(A, B, F, P, opts)
            ok = status == cp.OPTIMAL and cert.passed
            if ok:
                msg = f"certified by {name}: {cert.message}"
                st = OPTIMAL
            elif status == cp.OPTIMAL:
                st = UNCERTIFIED
                msg = (
                    f"{name} reported optimal but the certificate failed: {cert.message}; "
                    "try a larger margin"
                )
            else:
                st = INACCURATE
                msg = (
                    f"{name} returned an inaccurate answer ({status}); certificate: "
                    f"{cert.message}; try a larger margin or rescale the model"
                )
            last = Design(
                success=ok,
                status=st,
                message=msg,
                conditions=o.conditions,
                options=opts,
                F=F,
                P=P,
                X=X,
                certificate=cert,
                decay_rate=alpha,
                cost_bound=cert.cost_bound,
                solver=name,
                attempts=tuple(attempts),
                solve_time=solve_time,
            )
            if ok or (st == UNCERTIFIED and not fallback_uncertified):
                return last
        assert last is not None
        return last

    def _run_solver(self, name: str) -> tuple[str, float, str]:
        kwargs: dict[str, Any] = {"solver": name}
        if name == "SCS":
            kwargs.update(_SCS_OPTIONS)
        elif name == "CLARABEL":
            kwargs.update(_CLARABEL_OPTIONS)
        t0 = time.perf_counter()
        try:
            # cvxpy warns on an inaccurate solve; the status is recorded and acted on instead.
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                self.problem.solve(**kwargs)
            status, err = self.problem.status, ""
        except cp.error.SolverError as exc:
            status, err = SOLVER_ERROR, str(exc)
        return str(status), time.perf_counter() - t0, err

    def _infeasible(self, opts: SynthesisOptions, attempts, solve_time) -> Design:
        alpha = opts.decay_rate or 0.0
        extra = []
        if alpha:
            extra.append(f"a smaller decay rate than {alpha:g}")
        if opts.input_bound is not None:
            extra.append(f"a wider input bound than {opts.input_bound:g} or a smaller e0")
        if opts.region_box is not None:
            extra.append("a larger region box or a smaller e0")
        if opts.pole_region:
            extra.append("a larger pole region")
        if opts.conditions == "tanaka-wang":
            extra.append("conditions='tuan'")
        extra.append("narrower premise ranges")
        msg = (
            f"the {opts.conditions} LMI conditions"
            + (f" with decay rate {alpha:g}" if alpha else "")
            + f" are infeasible ({attempts[-1][0]}: {attempts[-1][1]}); try "
            + ", ".join(extra)
        )
        return Design(
            success=False,
            status=INFEASIBLE,
            message=msg,
            conditions=opts.conditions,
            options=opts,
            decay_rate=alpha,
            solver=attempts[-1][0],
            attempts=tuple(attempts),
            solve_time=solve_time,
        )


# --------------------------------------------------------------------------------- fast path


class FastSynthesis:
    """The stability LMIs assembled once as a conic problem and solved by Clarabel directly.

    A re-design path for sweeps and bisections: the Tanaka-Wang, Tuan or all-pairs conditions
    of SPEC section 6 with a decay rate are linear in ``(X, M_i)`` with coefficients that are
    linear in ``A_i``, ``B_i`` and ``alpha``, so the conic constraint matrix is a fixed sparse
    linear map of ``(A, B, alpha)``, built once.  Its sparsity pattern keeps only the entries the
    model's nonzeros reach.  A new model (changed premise bounds) or a new decay rate costs one
    sparse product and an in-place update of the Clarabel solver kept from the last solve (no
    cvxpy canonicalisation, no new KKT symbolic factorisation); Clarabel stops once its iterate
    is primal feasible (``stop_when_feasible``).  An instance is safe to share between threads
    (a lock serialises its solves) and pickles without its solver.

    The answer goes through the same numpy :func:`certify` as :func:`synthesize`, and the result
    is the same :class:`Design`: ``success`` only when Clarabel reports ``Solved`` and the
    certificate passes.  The problem solved is the one :class:`SynthesisProblem` builds for
    the same options (``X >= I``, every block ``<= -margin I``), so the two give the same
    verdicts up to the solver's tolerance.

    Parameters
    ----------
    n_rules, n_states, n_inputs : int
        ``r``, ``n``, ``m``.
    conditions : {"tanaka-wang", "tuan", "all-pairs"}, keyword-only
    objective : {"feasibility", "max-decay"}, keyword-only
        ``"max-decay"`` makes :meth:`solve` bisect (see :meth:`max_decay`).
    decay_rate : float, optional, keyword-only  [1/s]
        Default decay rate of :meth:`solve`.
    margin : float, keyword-only
        ``< 0`` is imposed as ``<= -margin I`` (default 1e-6).
    settings : dict, optional, keyword-only
        Clarabel settings overriding the defaults (e.g. ``{"tol_gap_rel": 1e-9}``).
    stop_when_feasible : bool, keyword-only
        Stop Clarabel once its iterate is primal feasible (scaled residual <= 1e-5) with the
        homogeneous embedding's ``kappa / tau <= 0.1`` (no infeasibility certificate forming;
        `_EARLY_RES_PRIMAL`, `_EARLY_KTRATIO`), instead of also closing the duality gap,
        which this zero-objective problem does not need: one to three interior-point
        iterations fewer on the robot model, the same gains to the certificate's margin.
        The answer is certified either way; if the early answer fails the certificate, the
        problem is solved again to Clarabel's own tolerances.  Default True.

    Notes
    -----
    Options outside this set (guaranteed cost, input bound, region box, pole regions, state
    scaling, an SCS fallback) are refused with an :class:`~fuzzypdc.errors.InvalidInputError`
    that points to :func:`synthesize`.  An inaccurate Clarabel answer is reported as
    ``"inaccurate"`` and not retried with another solver.

    Examples
    --------
    >>> fast = FastSynthesis(16, 3, 2)                          # doctest: +SKIP
    >>> design = fast.solve(model.A, model.B)                   # doctest: +SKIP
    >>> redesign = fast.solve(new_model.A, new_model.B, decay_rate=0.5)   # doctest: +SKIP
    """

    _SUPPORTED = ("conditions", "objective", "decay_rate", "margin")

    def __init__(
        self,
        n_rules: int,
        n_states: int,
        n_inputs: int,
        *,
        settings: dict | None = None,
        stop_when_feasible: bool = True,
        **kwargs,
    ) -> None:
        t0 = time.perf_counter()
        unsupported = [k for k in kwargs if k in SynthesisProblem._OPTION_NAMES]
        unsupported = [k for k in unsupported if k not in self._SUPPORTED]
        if unsupported:
            raise InvalidInputError(
                f"FastSynthesis: option(s) {', '.join(unsupported)} are not supported by the "
                f"fast path (only {', '.join(self._SUPPORTED)}); use synthesize() or "
                "SynthesisProblem for them"
            )
        check_keywords("FastSynthesis", kwargs, self._SUPPORTED)
        for name, value in (("n_rules", n_rules), ("n_states", n_states), ("n_inputs", n_inputs)):
            if int(value) != value or value < 1:
                raise InvalidInputError(f"{name}: expected an integer >= 1 but found {value!r}")
        objective = kwargs.get("objective", "feasibility")
        if objective == "guaranteed-cost":
            raise InvalidInputError(
                "FastSynthesis: objective='guaranteed-cost' is not supported by the fast path; "
                "use synthesize()"
            )
        self.options = SynthesisOptions.create(n_rules, n_states, n_inputs, **kwargs)
        self.settings = dict(settings or {})
        self.stop_when_feasible = bool(stop_when_feasible)
        self._settings_obj()  # refuse unknown settings now, not at the first solve
        self._structure()
        self.build_time = time.perf_counter() - t0

    # -- construction ------------------------------------------------------------------

    def _settings_obj(self):
        import clarabel

        s = clarabel.DefaultSettings()
        s.verbose = False
        for key, value in {**_FAST_CLARABEL, **self.settings}.items():
            if not hasattr(s, key):
                raise InvalidInputError(f"settings: {key!r} is not a Clarabel setting")
            setattr(s, key, value)
        return s

    def _structure(self) -> None:
        """Index bookkeeping: the conic data as a fixed linear map of ``(A_i, B_i, alpha)``."""
        import clarabel
        import scipy.sparse as sp

        o = self.options
        r, n, m = o.n_rules, o.n_states, o.n_inputs
        nt = n * (n + 1) // 2
        mn = m * n
        # svec of Clarabel's PSDTriangleConeT: upper triangle by columns, off-diagonals * sqrt 2
        rows, cols = zip(*[(p, q) for q in range(n) for p in range(q + 1)])
        self._tri = (np.array(rows), np.array(cols))
        self._w = np.where(self._tri[0] == self._tri[1], 1.0, np.sqrt(2.0))
        E = np.zeros((nt, n, n))  # basis of symmetric X: x_k = X_pq
        E[np.arange(nt), rows, cols] = 1.0
        E[np.arange(nt), cols, rows] = 1.0
        Em = np.zeros((mn, m, n))  # basis of M_j: row-major entries
        Em[np.arange(mn), np.arange(mn) // n, np.arange(mn) % n] = 1.0
        SX = self._svec(E).T  # (nt_out, nt_in): svec(X) = SX x_X

        # Blocks as sums of terms  c * He(A_i X - B_i M_j)  plus  d * 2 alpha X.
        terms: list[tuple[int, float, int, int]] = []  # (block, c, i, j)
        decay: list[float] = []

        def block(d, parts):
            b = len(decay)
            decay.append(d)
            terms.extend((b, c, i, j) for c, i, j in parts)

        t = 2.0 / (r - 1) if r > 1 else 0.0
        for i in range(r):
            block(1.0, [(1.0, i, i)])
        if r > 1 and o.conditions == "tanaka-wang":
            for i in range(r):
                for j in range(i + 1, r):
                    block(2.0, [(1.0, i, j), (1.0, j, i)])
        elif r > 1 and o.conditions == "tuan":
            for i in range(r):
                for j in range(r):
                    if i != j:
                        block(t + 2.0, [(t, i, i), (1.0, i, j), (1.0, j, i)])
        elif r > 1:
            for i in range(r):
                for j in range(r):
                    if i != j:
                        block(1.0, [(1.0, i, j)])
        tb, tc, ti, tj = (np.array(v) for v in zip(*terms))
        tc = tc.astype(float)
        decay = np.array(decay)
        self.n_blocks = nb = len(decay)
        self.n_vars = nx = nt + r * mn
        # svec(He(U E_k)) for every unit matrix U = e_a e_e^T: T[p, k, a, e] (and for B, M)
        TX = np.zeros((nt, nt, n, n))
        TM = np.zeros((nt, mn, n, m))
        for a in range(n):
            for e in range(n):
                UE = np.zeros((n, n))
                UE[a, e] = 1.0
                G = UE @ E
                TX[:, :, a, e] = self._svec(G + G.swapaxes(-1, -2)).T
            for f in range(m):
                UB = np.zeros((n, m))
                UB[a, f] = 1.0
                G = UB @ Em
                TM[:, :, a, f] = self._svec(G + G.swapaxes(-1, -2)).T
        # The conic matrix, laid out densely as (block, svec row, variable), is L @ theta with
        # theta = [vec A (r n n), vec B (r n m), alpha, 1]; L is assembled once, as COO.
        n_a, n_b = r * n * n, r * n * m
        self._theta_size = n_a + n_b + 2
        col_alpha, col_one = n_a + n_b, n_a + n_b + 1
        coo_r, coo_c, coo_v = [], [], []
        p, k, a, e = np.nonzero(TX)
        v = TX[p, k, a, e]
        blk = (tb + 1)[:, None] * nt + p[None]  # (terms, nnz)
        coo_r.append((blk * nx + k[None]).ravel())
        coo_c.append((ti[:, None] * n * n + a * n + e).ravel())
        coo_v.append((tc[:, None] * v[None]).ravel())
        p, l_, a, f = np.nonzero(TM)
        v = TM[p, l_, a, f]
        blk = (tb + 1)[:, None] * nt + p[None]
        coo_r.append((blk * nx + nt + tj[:, None] * mn + l_[None]).ravel())
        coo_c.append((n_a + ti[:, None] * n * m + a * m + f).ravel())
        coo_v.append((-tc[:, None] * v[None]).ravel())
        p, k = np.nonzero(SX)
        blk = (np.arange(nb) + 1)[:, None] * nt + p[None]
        coo_r.append((blk * nx + k[None]).ravel())
        coo_c.append(np.full(blk.size, col_alpha))
        coo_v.append((2.0 * decay[:, None] * SX[p, k][None]).ravel())
        coo_r.append(p * nx + k)  # the X >= I block
        coo_c.append(np.full(p.size, col_one))
        coo_v.append(-SX[p, k])
        self._L = sp.coo_matrix(
            (np.concatenate(coo_v), (np.concatenate(coo_r), np.concatenate(coo_c))),
            shape=((nb + 1) * nt * nx, self._theta_size),
        ).tocsr()
        self._L.sum_duplicates()
        self._csc_shape = ((nb + 1) * nt, nx)
        eye = self._svec(np.eye(n))
        self._b = np.concatenate(
            [-(1.0 if o.homogeneous else o.margin) * eye] + [-o.margin * eye] * nb
        )
        self._cones = [clarabel.PSDTriangleConeT(n)] * (nb + 1)
        self._P = sp.csc_matrix((nx, nx))
        self._q = np.zeros(nx)
        self._support = None  # which theta entries may be nonzero (the pattern's source)
        self._solver = None  # the Clarabel solver of the current pattern, updated in place
        self._lock = threading.Lock()

    def _pattern(self, support: np.ndarray) -> None:
        """Sparsity pattern of the conic matrix for models whose nonzeros lie in ``support``.

        The structural zeros of ``A_i``, ``B_i`` (the robot's vertex matrices have many) are
        left out: with the dense block pattern Clarabel factorised 3x the nonzeros, and its KKT
        update took 4x as long.  A later model with a nonzero outside ``support`` gets a new
        pattern (and a new solver); exact zeros inside it stay explicit entries.
        """
        flat = np.flatnonzero(abs(self._L) @ support.astype(float))
        nx = self._csc_shape[1]
        row, col = np.divmod(flat, nx)
        order = np.lexsort((row, col))  # CSC order: by column, then row
        self._rows = row[order]
        self._Lsel = self._L[flat[order]]
        self._indptr = np.concatenate(([0], np.cumsum(np.bincount(col, minlength=nx))))
        self._support = support
        self._solver = None

    def _theta(self, A: np.ndarray, B: np.ndarray, alpha: float) -> np.ndarray:
        return np.concatenate((A.ravel(), B.ravel(), (alpha, 1.0)))

    def _svec(self, S: np.ndarray) -> np.ndarray:
        p, q = self._tri
        return S[..., p, q] * self._w

    def _values(self, A: np.ndarray, B: np.ndarray, alpha: float) -> np.ndarray:
        """Nonzeros of the constraint matrix, in the CSC order of the current pattern."""
        self._ensure_pattern(A, B)
        return self._Lsel @ self._theta(A, B, alpha)

    def _matrix(self, A: np.ndarray, B: np.ndarray, alpha: float):
        """Constraint matrix of ``A x + s = b`` for this model and decay rate (CSC)."""
        values = self._values(A, B, alpha)
        return _csc(values, self._rows, self._indptr, self._csc_shape)

    def _ensure_pattern(self, A: np.ndarray, B: np.ndarray) -> None:
        # the union over rules of each entry's support, so rules whose vertex happens to be
        # zero in an entry share the pattern of the others
        nzA = np.broadcast_to(np.any(A != 0, axis=0), A.shape).ravel()
        nzB = np.broadcast_to(np.any(B != 0, axis=0), B.shape).ravel()
        support = np.concatenate((nzA, nzB, (True, True)))
        if self._support is None or np.any(support & ~self._support):
            self._pattern(support if self._support is None else support | self._support)

    def __getstate__(self):
        # Clarabel's solver and cones and a lock do not pickle; a copy rebuilds them
        state = self.__dict__.copy()
        state.update(_solver=None, _lock=None, _cones=None)
        return state

    def __setstate__(self, state):
        import clarabel

        self.__dict__.update(state)
        self._lock = threading.Lock()
        self._cones = [clarabel.PSDTriangleConeT(self.options.n_states)] * (self.n_blocks + 1)

    # -- solving -------------------------------------------------------------------------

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
        if self.options.objective == "max-decay" and decay_rate is None:
            return self.max_decay(A, B)
        t0 = time.perf_counter()
        o = self.options
        A, B = _check_model(A, B, o.n_rules, o.n_states, o.n_inputs)
        alpha = o.decay_rate if decay_rate is None else decay_rate
        alpha = check_positive("decay_rate", alpha or 0.0, allow_zero=True)
        design = self._solve_once(A, B, alpha)
        return replace(design, build_time=self.build_time, total_time=time.perf_counter() - t0)

    def solve_model(self, model, *, decay_rate: float | None = None) -> Design:
        """:meth:`solve` for anything with ``A (r, n, n)`` and ``B (r, n, m)``."""
        A, B = _model_arrays(model)
        return self.solve(A, B, decay_rate=decay_rate)

    def max_decay(
        self, A, B, *, bounds: tuple[float, float] = (0.0, 100.0), tol: float = 1e-3
    ) -> Design:
        """Largest certified decay rate by bisection, as :meth:`SynthesisProblem.max_decay`."""
        o = self.options
        A, B = _check_model(A, B, o.n_rules, o.n_states, o.n_inputs)
        return _bisect_decay(
            lambda alpha: self._solve_once(A, B, alpha),
            bounds,
            tol,
            conditions=o.conditions,
            build_time=self.build_time,
        )

    def _clarabel(self, A: np.ndarray, B: np.ndarray, alpha: float, *, early: bool = False):
        """Clarabel's solution for this model and decay rate (the caller holds the lock).

        The first solve of a pattern builds the solver (KKT symbolic factorisation); later
        ones only replace the constraint values.  Equilibration is off (see `_FAST_CLARABEL`),
        so an updated solver computes exactly what a new one would.
        """
        import clarabel

        values = self._values(A, B, alpha)
        if self._solver is None:
            Acon = _csc(values, self._rows, self._indptr, self._csc_shape)
            self._solver = clarabel.DefaultSolver(
                self._P, self._q, Acon, self._b, self._cones, self._settings_obj()
            )
        elif self._solver.is_data_update_allowed():
            self._solver.update(A=values)
        else:  # settings that forbid updates (presolve, chordal decomposition): a new solver
            self._solver = None
            return self._clarabel(A, B, alpha, early=early)
        if early:
            self._solver.set_termination_callback(_primal_feasible)
        else:
            self._solver.unset_termination_callback()
        return self._solver.solve()

    def _attempt(self, A: np.ndarray, B: np.ndarray, alpha: float, early: bool):
        """``(solution, status, error text)`` of one Clarabel run, under the lock."""
        with self._lock:
            try:
                sol = self._clarabel(A, B, alpha, early=early)
                return sol, str(sol.status), ""
            except Exception as exc:  # noqa: BLE001 -- any Clarabel failure is a solver error
                self._solver = None
                return None, SOLVER_ERROR, str(exc)

    def _solve_once(self, A: np.ndarray, B: np.ndarray, alpha: float) -> Design:
        t0 = time.perf_counter()
        sol, status, err = self._attempt(A, B, alpha, self.stop_when_feasible)
        if status != "CallbackTerminated":
            return self._design(A, B, alpha, sol, status, err, t0)
        design = self._design(A, B, alpha, sol, "Solved", "", t0, early=True)
        if design.certified:
            return design
        # the early iterate failed the certificate: solve to Clarabel's own tolerances
        full = self._design(A, B, alpha, *self._attempt(A, B, alpha, False), t0)
        return replace(full, attempts=design.attempts + full.attempts)

    def _design(self, A, B, alpha, sol, status, err, t0, *, early=False) -> Design:
        o = self.options
        opts = replace(o, objective="feasibility", decay_rate=alpha)
        if o.objective == "feasibility" and o.decay_rate is None and not alpha:
            opts = replace(opts, decay_rate=None)
        r, n, m = o.n_rules, o.n_states, o.n_inputs
        nt = n * (n + 1) // 2
        name = "CLARABEL-direct"
        solve_time = time.perf_counter() - t0
        attempts = ((name, "PrimalFeasible (stopped early)" if early else status),)
        common = dict(
            conditions=o.conditions,
            options=opts,
            decay_rate=alpha,
            solver=name,
            attempts=attempts,
            solve_time=solve_time,
        )
        if status == "PrimalInfeasible":
            design = SynthesisProblem._infeasible(self, opts, list(attempts), solve_time)
            return replace(design, options=opts)
        if sol is None or status not in ("Solved", "AlmostSolved"):
            return Design(
                success=False,
                status=INACCURATE if status.startswith("Almost") else SOLVER_ERROR,
                message=(
                    f"Clarabel ended with status {status}{': ' + err if err else ''}; try "
                    "synthesize() (SCS fallback), a larger margin, or rescale the model"
                ),
                **common,
            )
        x = np.asarray(sol.x, dtype=float)
        X = np.zeros((n, n))
        p, q = self._tri
        X[p, q] = x[:nt]
        X[q, p] = x[:nt]
        M = x[nt:].reshape(r, m, n)
        try:
            P = _sym(np.linalg.inv(X))
        except np.linalg.LinAlgError:
            P = None
        if P is None or not np.all(np.isfinite(P)):
            return Design(
                success=False,
                status=UNCERTIFIED,
                message=f"{name}: the returned X is singular",
                **common,
            )
        F = M @ P
        cert = _certify(A, B, F, P, opts)
        solved = status == "Solved"
        ok = solved and cert.passed
        if ok:
            how = " (stopped once primal feasible)" if early else ""
            st, msg = OPTIMAL, f"certified by {name}{how}: {cert.message}"
        elif solved:
            st = UNCERTIFIED
            msg = (
                f"{name} reported optimal but the certificate failed: {cert.message}; "
                "try a larger margin"
            )
        else:
            st = INACCURATE
            msg = (
                f"{name} returned an inaccurate answer ({status}); certificate: "
                f"{cert.message}; try a larger margin or rescale the model"
            )
        return Design(
            success=ok,
            status=st,
            message=msg,
            F=F,
            P=P,
            X=X,
            certificate=cert,
            cost_bound=cert.cost_bound,
            **common,
        )


# --------------------------------------------------------------------------------- functions


_SYNTH_KEYWORDS = SynthesisProblem._OPTION_NAMES + (
    "solver",
    "fallback",
    "max_decay_bounds",
    "tol",
    "diagnose",
    "scaling",
)


def synthesize(model, **kwargs) -> Design:
    """Design PDC gains by LMIs (SPEC section 6), certified independently.

    Parameters
    ----------
    model : object
        Anything with ``A`` of shape ``(r, n, n)`` and ``B`` of shape ``(r, n, m)``.
    conditions : {"tanaka-wang", "tuan", "all-pairs"}, keyword-only
        Condition family; ``"all-pairs"`` (``Gamma_ij < 0`` for all i, j) is the one for
        imperfect premise matching (SPEC section 7).
    objective : {"feasibility", "max-decay", "guaranteed-cost"}, keyword-only
        ``"max-decay"`` bisects on ``alpha`` in ``max_decay_bounds``; ``"guaranteed-cost"``
        minimises ``gamma >= e0^T P e0 >= J``.
    decay_rate : float, optional, keyword-only  [1/s]
        Imposed decay rate ``alpha`` (``V' <= -2 alpha V``).
    Q : array_like, shape (n, n), optional, keyword-only
        State weight of the cost (default identity), positive semidefinite.
    R : array_like, shape (m, m), optional, keyword-only
        Input weight of the cost (default identity), positive semidefinite.
    e0 : array_like, shape (n,), optional, keyword-only
        Initial error; needed by the cost, the input bound and the region box.
    input_bound : float, optional, keyword-only
        ``mu``: ``||u|| <= mu`` on the ellipsoid ``{e^T P e <= 1}``, which contains ``e0``.
    pole_region : Strip, Disc, Cone or sequence of them, optional, keyword-only
        Region of the local poles ``eig(A_i - B_i F_i)``.
    region_box : array_like, shape (n,), optional, keyword-only
        Half-widths ``b``: ``X_kk <= b_k^2`` keeps ``{e^T P e <= 1}`` (which contains ``e0``)
        inside ``|e_k| <= b_k``.
    margin : float, keyword-only
        Strictness: ``< 0`` is imposed as ``<= -margin I`` (default 1e-6).
    solver : str, keyword-only
        First solver, default ``"CLARABEL"``.
    fallback : str or None, keyword-only
        Solver tried when the first one is inaccurate or fails (default ``"SCS"``); its answer
        must pass the same certificate.
    max_decay_bounds : (float, float), keyword-only  [1/s]
        Bisection interval for ``"max-decay"`` (default ``(0, 100)``).
    tol : float, keyword-only  [1/s]
        Bisection tolerance (default 1e-3).
    diagnose : bool, keyword-only
        On infeasibility, re-solve without each optional family to report which one is
        binding (default True).
    scaling : "auto", array_like of shape (n,) or None, keyword-only
        Solve in the scaled state ``e = D e~`` with ``D = diag(scaling)`` (``"auto"``: the
        region box when one is given, else none). Scaling changes neither the closed-loop
        poles nor the feasible set; it only conditions the problem (a box of 0.2 m beside
        pi/2 rad otherwise leaves ``X_kk`` of very different sizes). The gains and ``P`` are
        mapped back (``F = F~ D^-1``, ``P = D^-1 P~ D^-1``) and the certificate is computed
        again on the original model, from the returned numbers.

    Returns
    -------
    Design
        ``design.certified`` tells whether ``F`` and ``P`` may be used; ``design.require()``
        raises otherwise.

    Raises
    ------
    InvalidInputError
        Unknown keyword, wrong shapes or values.
    """
    t0 = time.perf_counter()
    check_keywords("synthesize", kwargs, _SYNTH_KEYWORDS)
    A, B = _model_arrays(model)
    r, n, m = B.shape
    solver = kwargs.pop("solver", "CLARABEL")
    fallback = kwargs.pop("fallback", "SCS")
    bounds = kwargs.pop("max_decay_bounds", (0.0, 100.0))
    tol = kwargs.pop("tol", 1e-3)
    diagnose = bool(kwargs.pop("diagnose", True))
    scaling = kwargs.pop("scaling", "auto")
    D = _scaling_vector(scaling, kwargs.get("region_box"), n)
    if D is not None:
        return _synthesize_scaled(
            model,
            A,
            B,
            D,
            t0,
            solver=solver,
            fallback=fallback,
            max_decay_bounds=bounds,
            tol=tol,
            diagnose=diagnose,
            **kwargs,
        )
    prob = SynthesisProblem(r, n, m, solver=solver, fallback=fallback, **kwargs)
    if prob.options.objective == "max-decay":
        design = prob.max_decay(A, B, bounds=bounds, tol=tol)
    else:
        design = prob.solve(A, B)
    if design.status == INFEASIBLE and diagnose:
        design = _diagnose(design, prob, A, B, bounds, tol)
    return replace(design, total_time=time.perf_counter() - t0)


def _bisect_decay(solve, bounds, tol, *, conditions: str, build_time: float) -> Design:
    """Largest certified decay rate by bisection over ``alpha`` (the GEVP of SPEC section 6).

    ``solve(alpha) -> Design`` solves the conditions at one decay rate; the returned design is
    the certified one at the largest certified ``alpha`` found, with the bracket, the number of
    solves and whether the upper bound itself was feasible in ``details``.
    """
    t0 = time.perf_counter()
    lo, hi = (float(b) for b in bounds)
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 <= lo < hi):
        raise InvalidInputError(
            f"max_decay_bounds: expected 0 <= lo < hi, finite, but found {bounds!r}"
        )
    tol = check_positive("tol", tol)
    attempts: list = []
    solve_time = 0.0
    n_solves = 0

    def run(alpha: float) -> Design:
        nonlocal solve_time, n_solves
        d = solve(alpha)
        attempts.extend(d.attempts)
        solve_time += d.solve_time
        n_solves += 1
        return d

    best = run(lo)
    if not best.certified:
        msg = (
            f"max-decay: the conditions are not certified even at the lower bound "
            f"alpha = {lo:g}: {best.message}"
        )
        return replace(
            best,
            message=msg,
            attempts=tuple(attempts),
            solve_time=solve_time,
            build_time=build_time,
            total_time=time.perf_counter() - t0,
        )
    top = run(hi)
    at_upper = top.certified
    if at_upper:
        best, lo = top, hi
    else:
        for _ in range(_MAX_BISECTIONS):
            if hi - lo <= tol:
                break
            mid = 0.5 * (lo + hi)
            d = run(mid)
            if d.certified:
                best, lo = d, mid
            else:
                hi = mid
    msg = f"largest certified decay rate alpha = {lo:.6g} 1/s ({conditions}); " + (
        f"the upper bound {hi:g} is feasible, widen max_decay_bounds"
        if at_upper
        else f"alpha = {hi:.6g} is not certified (tolerance {tol:g})"
    )
    details = {"bracket": [lo, hi], "tol": tol, "n_solves": n_solves, "at_upper_bound": at_upper}
    return replace(
        best,
        message=msg,
        decay_rate=lo,
        attempts=tuple(attempts),
        solve_time=solve_time,
        build_time=build_time,
        total_time=time.perf_counter() - t0,
        details=details,
    )


def _scaling_vector(scaling, region_box, n: int):
    if scaling is None:
        return None
    if isinstance(scaling, str):
        if scaling != "auto":
            raise InvalidInputError(
                f"scaling: expected 'auto', None or {n} positive numbers but found {scaling!r}"
            )
        if region_box is None:
            return None
        scaling = region_box
    D = check_finite("scaling", check_shape("scaling", as_array("scaling", scaling), (n,)))
    if np.any(D <= 0):
        raise InvalidInputError(f"scaling: expected positive numbers but found {D.tolist()}")
    return None if np.allclose(D, 1.0) else D.copy()


def _synthesize_scaled(model, A, B, D, t0, **kwargs) -> Design:
    """Solve in ``e = D e~``, map back and certify again on the original model."""
    from types import SimpleNamespace

    Di = 1.0 / D
    scaled = SimpleNamespace(A=Di[:, None] * A * D[None, :], B=Di[:, None] * B)
    skw = dict(kwargs)
    for key in ("e0", "region_box"):
        if skw.get(key) is not None:
            skw[key] = np.asarray(skw[key], dtype=float) * Di
    if skw.get("Q") is not None:
        Q = np.asarray(skw["Q"], dtype=float)
        skw["Q"] = D[:, None] * Q * D[None, :]
    design = synthesize(scaled, scaling=None, **skw)
    if design.F is None or design.P is None:
        return replace(design, total_time=time.perf_counter() - t0)
    F = design.F * Di[None, None, :]
    P = Di[:, None] * design.P * Di[None, :]
    X = D[:, None] * design.X * D[None, :] if design.X is not None else None
    check_kw = {
        k: kwargs[k]
        for k in (
            "conditions",
            "objective",
            "Q",
            "R",
            "e0",
            "input_bound",
            "pole_region",
            "region_box",
        )
        if kwargs.get(k) is not None
    }
    if design.options.objective == "max-decay" or design.options.decay_rate is not None:
        check_kw["decay_rate"] = design.decay_rate
    cert = certify((F, P), model, **check_kw)
    status, message = design.status, design.message
    if status == OPTIMAL and not cert.passed:
        status = UNCERTIFIED
        message = (
            f"the solver's answer, mapped back from the scaled state, failed the "
            f"certificate on the original model: {cert.message}"
        )
    elif status == OPTIMAL:
        message = f"{message} (solved in the state scaled by {D.tolist()})"
    r, n, m = B.shape
    options = SynthesisOptions.create(
        r, n, m, **{k: kwargs[k] for k in SynthesisProblem._OPTION_NAMES if k in kwargs}
    )
    return replace(
        design,
        F=F,
        P=P,
        X=X,
        certificate=cert,
        cost_bound=cert.cost_bound,
        status=status,
        success=status == OPTIMAL and cert.passed,
        message=message,
        options=options,
        details={**design.details, "scaling": D.tolist()},
        total_time=time.perf_counter() - t0,
    )


def certify(candidate, model, *, rel_tol: float = CHECK_REL_TOL, **kwargs) -> Certificate:
    """Check a ``(F, P)`` pair against the LMI conditions with numpy only.

    Nothing from a solver is used: ``X = P^{-1}``, ``M_i = F_i X`` and every block of the chosen
    condition families are recomputed from ``F`` and ``P`` (SPEC section 6).

    Parameters
    ----------
    candidate : Design or (F, P)
        A design (its options are used unless overridden by keywords) or a pair
        ``F (r, m, n)``, ``P (n, n)``, e.g. printed in a paper.
    model : object
        Anything with ``A (r, n, n)`` and ``B (r, n, m)``.
    rel_tol : float, keyword-only
        Relative tolerance of the eigenvalue check (default :data:`CHECK_REL_TOL`).
    **kwargs
        Options as in :func:`synthesize` that define the conditions: ``conditions``,
        ``decay_rate``, ``Q``, ``R``, ``e0``, ``input_bound``, ``pole_region``,
        ``region_box``; giving ``Q`` or ``R`` (or ``objective="guaranteed-cost"``) adds the
        cost blocks.

    Returns
    -------
    Certificate
    """
    allowed = (
        "conditions",
        "objective",
        "decay_rate",
        "Q",
        "R",
        "e0",
        "input_bound",
        "pole_region",
        "region_box",
    )
    check_keywords("certify", kwargs, allowed)
    A, B = _model_arrays(model)
    r, n, m = B.shape
    if isinstance(candidate, Design):
        if candidate.F is None or candidate.P is None:
            raise InvalidInputError(
                f"certify: the design has no gains (status {candidate.status!r}): "
                f"{candidate.message}"
            )
        F, P = candidate.F, candidate.P
        base = candidate.options
        merged = {name: getattr(base, name) for name in allowed}
        merged["pole_region"] = base.pole_region or None
        if base.objective == "max-decay":
            merged["objective"] = "feasibility"
            merged["decay_rate"] = candidate.decay_rate
        merged.update(kwargs)
        if merged.get("objective") != "guaranteed-cost":
            merged["Q"] = merged["R"] = None
    else:
        try:
            F, P = candidate
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(
                f"certify: expected a Design or a pair (F, P) but found {type(candidate).__name__}"
            ) from exc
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
    return _certify(A, B, F, P, opts, rel_tol=rel_tol)


def local_poles(model, F) -> np.ndarray:
    """Eigenvalues of the local loops ``A_i - B_i F_i``.

    Parameters
    ----------
    model : object
        Anything with ``A (r, n, n)`` and ``B (r, n, m)``.
    F : array_like, shape (r, m, n)

    Returns
    -------
    ndarray of complex, shape (r, n)
    """
    A, B, F = _model_and_gains(model, F)
    return np.linalg.eigvals(A - B @ F)


def pair_poles(model, F) -> np.ndarray:
    """Eigenvalues of ``A_i - B_i F_j`` for every pair of rules.

    Returns
    -------
    ndarray of complex, shape (r, r, n)
        Entry ``[i, j]`` belongs to ``A_i - B_i F_j``.
    """
    A, B, F = _model_and_gains(model, F)
    return np.linalg.eigvals(A[:, None] - B[:, None] @ F[None, :])


def pole_ranges(poles) -> dict:
    """Real-part and damping ranges of a set of poles (SPEC section 8).

    Parameters
    ----------
    poles : array_like of complex, any shape

    Returns
    -------
    dict
        ``real_min, real_max, damping_min, damping_max`` with damping
        ``zeta = -Re(lambda)/|lambda|``; a pole at the origin counts as ``zeta = 0``.
    """
    lam = np.asarray(poles, dtype=complex).ravel()
    if lam.size == 0:
        raise InvalidInputError("poles: expected at least one pole but found none")
    mag = np.abs(lam)
    zeta = np.where(mag > 0, -lam.real / np.where(mag > 0, mag, 1.0), 0.0)
    return {
        "real_min": float(lam.real.min()),
        "real_max": float(lam.real.max()),
        "damping_min": float(zeta.min()),
        "damping_max": float(zeta.max()),
    }


# --------------------------------------------------------------------------------- private


@dataclass(frozen=True)
class _Family:
    name: str
    strict: bool
    blocks: list  # of (indices, block)
    # Leading row segments of each block: "x" = n state rows, "1" = one row; the rest are
    # left as they are.  The certificate applies the congruence L^T on state rows (P = L L^T),
    # which turns X-domain blocks into well-scaled balanced coordinates.
    layout: str = "x"


def _families(
    o: SynthesisOptions,
    X,
    Mi: Sequence,
    gamma: Callable,
    local: Callable,
    bmat: Callable,
) -> list[_Family]:
    """Every condition family as blocks ``<= 0``, for cvxpy expressions or numpy arrays.

    ``gamma(i, j)`` returns ``Gamma_ij`` (decay included), ``local(i)`` returns ``W_i``.
    Blocks required ``>= 0`` are returned negated.  The same code builds the LMIs and the
    certificate, so both always state the same conditions.
    """
    r, m = o.n_rules, o.n_inputs
    fams: list[_Family] = []
    cost = o.objective == "guaranteed-cost"
    if cost:
        Qh, Rh = _sqrtm_psd(o.Q), _sqrtm_psd(o.R)
    t = 2.0 / (r - 1) if r > 1 else 0.0

    def schur(sym, terms):
        # sym + sum_k c_k G_k^T G_k <= 0  as  [[sym, G^T], [G, -I/c]] <= 0
        k = len(terms)
        rows = [[sym] + [G.T for _, G in terms]]
        for a, (c, G) in enumerate(terms):
            row = [G]
            for b, (_, Gb) in enumerate(terms):
                if a == b:
                    row.append(-np.eye(G.shape[0]) / c)
                else:
                    row.append(np.zeros((G.shape[0], Gb.shape[0])))
            rows.append(row)
        return bmat(rows) if k else sym

    def with_cost(sym, cx, ci_terms):
        if not cost:
            return sym
        terms = [(cx, Qh @ X)] + [(c, Rh @ Mi[k]) for c, k in ci_terms]
        return schur(sym, terms)

    fams.append(
        _Family(
            "Gamma_ii" if not cost else "cost_ii",
            True,
            [((i,), with_cost(gamma(i, i), 1.0, [(1.0, i)])) for i in range(r)],
        )
    )
    if o.conditions == "tanaka-wang" and r > 1:
        fams.append(
            _Family(
                "Gamma_ij+Gamma_ji" if not cost else "cost_ij",
                False,
                [
                    ((i, j), with_cost(gamma(i, j) + gamma(j, i), 2.0, [(1.0, i), (1.0, j)]))
                    for i in range(r)
                    for j in range(i + 1, r)
                ],
            )
        )
    elif o.conditions == "tuan" and r > 1:
        fams.append(
            _Family(
                "tuan_ij" if not cost else "cost_tuan_ij",
                True,
                [
                    (
                        (i, j),
                        with_cost(
                            t * gamma(i, i) + gamma(i, j) + gamma(j, i),
                            t + 2.0,
                            [(t + 1.0, i), (1.0, j)],
                        ),
                    )
                    for i in range(r)
                    for j in range(r)
                    if i != j
                ],
            )
        )
    elif o.conditions == "all-pairs" and r > 1:
        fams.append(
            _Family(
                "Gamma_ij" if not cost else "cost_all_ij",
                True,
                [
                    ((i, j), with_cost(gamma(i, j), 1.0, [(1.0, j)]))
                    for i in range(r)
                    for j in range(r)
                    if i != j
                ],
            )
        )
    if o.input_bound is not None or o.region_box is not None:
        e0 = o.e0.reshape(-1, 1)
        fams.append(
            _Family(
                "e0-in-ellipsoid",
                False,
                [((), -bmat([[np.ones((1, 1)), e0.T], [e0, X]]))],
                layout="1x",
            )
        )
    if o.input_bound is not None:
        mu2 = o.input_bound**2 * np.eye(m)
        fams.append(
            _Family(
                "input-bound",
                False,
                [((i,), -bmat([[X, Mi[i].T], [Mi[i], mu2]])) for i in range(r)],
            )
        )
    for reg in o.pole_region:
        fams.append(_region_family(reg, r, X, local))
    return fams


def _region_family(reg, r: int, X, local: Callable) -> _Family:
    blocks = []
    for i in range(r):
        W = local(i)
        H = W + W.T
        if isinstance(reg, Strip):
            blk = H + 2 * reg.a * X
            name = f"strip(a={reg.a:g})"
        elif isinstance(reg, Disc):
            from_centre = reg.q * X + W
            blk = _bmat_like(X, [[-reg.rho * X, from_centre], [from_centre.T, -reg.rho * X]])
            name = f"disc(q={reg.q:g}, rho={reg.rho:g})"
        else:
            s, c = np.sin(reg.theta), np.cos(reg.theta)
            D = W - W.T
            blk = _bmat_like(X, [[s * H, c * D], [-c * D, s * H]])
            name = f"cone(theta={reg.theta:g})"
        blocks.append(((i,), blk))
    return _Family(name, True, blocks, layout="x" if isinstance(reg, Strip) else "xx")


def _bmat_like(X, rows):
    return np.block(rows) if isinstance(X, np.ndarray) else cp.bmat(rows)


def _certify(
    A: np.ndarray,
    B: np.ndarray,
    F: np.ndarray,
    P: np.ndarray,
    o: SynthesisOptions,
    *,
    rel_tol: float = CHECK_REL_TOL,
) -> Certificate:
    """Numpy-only check of ``(F, P)``; see :func:`certify`."""
    n = o.n_states
    P = _sym(np.asarray(P, dtype=float))
    alpha = float(o.decay_rate or 0.0)
    lam_P = np.linalg.eigvalsh(P)
    lam_min_P = float(lam_P[0])
    P_ok = lam_min_P > rel_tol * float(np.abs(lam_P).max())
    blocks: list[BlockCheck] = []
    # worst = (family, indices, lambda_max, failed?, relative lambda_max)
    worst: tuple = ("P", (), -lam_min_P, not P_ok, np.inf if not P_ok else -np.inf)
    cost_bound = None if o.e0 is None else float(o.e0 @ P @ o.e0)
    if P_ok:
        L = np.linalg.cholesky(P)
        X = _sym(np.linalg.inv(P))
        M = F @ X  # (r, m, n)
        G = (A @ X)[:, None] - B[:, None] @ M[None, :]  # (r, r, n, n): A_i X - B_i M_j
        Gam = G + G.swapaxes(-1, -2) + 2 * alpha * X
        fams = _families(o, X, list(M), lambda i, j: Gam[i, j], lambda i: G[i, i], np.block)
        if o.region_box is not None:
            fams.append(
                _Family(
                    "region-box",
                    False,
                    [((k,), np.array([[X[k, k] - o.region_box[k] ** 2]])) for k in range(n)],
                    layout="",
                )
            )
        for fam in fams:
            check = _check_family(fam, rel_tol, L)
            blocks.append(check)
            w = check.worst
            rel = check.lambda_max[w] / max(check.scale[w], np.finfo(float).tiny)
            cand = (fam.name, check.indices[w], float(check.lambda_max[w]), not check.passed, rel)
            if (cand[3], cand[4]) > (worst[3], worst[4]):
                worst = cand
    passed = P_ok and all(b.passed for b in blocks)
    failed = [b.family for b in blocks if not b.passed]
    if not P_ok:
        message = f"P is not positive definite (lambda_min(P) = {lam_min_P:.3g})"
    elif failed:
        message = (
            f"condition block(s) violated: {', '.join(failed)}; worst {worst[0]} at "
            f"{worst[1]} with lambda_max = {worst[2]:.3g}"
        )
    else:
        message = (
            f"lambda_min(P) = {lam_min_P:.3g}; worst block {worst[0]} at {worst[1]} "
            f"with lambda_max = {worst[2]:.3g} (relative tolerance {rel_tol:g})"
        )
    return Certificate(
        passed=bool(passed),
        lambda_min_P=lam_min_P,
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


def _check_family(fam: _Family, rel_tol: float, L: np.ndarray) -> BlockCheck:
    # one symmetrisation of the stack: the same arithmetic as block by block, fewer calls
    stack = _sym(np.stack([b for _, b in fam.blocks]))
    k, n = stack.shape[-1], L.shape[0]
    T = np.eye(k)
    pos = 0
    for seg in fam.layout:
        if seg == "x":
            T[pos : pos + n, pos : pos + n] = L.T
            pos += n
        else:
            pos += 1
    # Congruence T S T^T keeps the inertia (Sylvester) and balances the scales.
    stack = _sym(T @ stack @ T.T)
    lam = np.linalg.eigvalsh(stack)
    lam_max = lam[:, -1]
    scale = np.abs(lam).max(axis=1)
    tol = rel_tol * scale
    ok = lam_max < -tol if fam.strict else lam_max <= tol
    return BlockCheck(
        family=fam.name,
        strict=fam.strict,
        indices=tuple(tuple(idx) for idx, _ in fam.blocks),
        lambda_max=lam_max,
        scale=scale,
        passed=bool(np.all(ok)),
    )


def _diagnose(design: Design, prob: SynthesisProblem, A, B, bounds, tol) -> Design:
    """Re-solve without each optional family to find the binding one(s)."""
    o = prob.options
    optional = o.optional_families()
    base = o
    for name in optional:
        base = base.without(name)
    r, n, m = B.shape

    def feasible(opts: SynthesisOptions) -> bool:
        p = SynthesisProblem(r, n, m, solver=prob.solver, fallback=prob.fallback, options=opts)
        if opts.objective == "max-decay":
            return p.max_decay(A, B, bounds=(bounds[0], bounds[0] + tol), tol=tol).certified
        return p.solve(A, B).certified

    if not feasible(base):
        binding: tuple[str, ...] = ("stability",)
        note = (
            f"the {o.conditions} conditions are infeasible even without the optional "
            "constraints; try conditions='tuan', narrower premise ranges or a smaller "
            "decay lower bound"
        )
    else:
        binding = tuple(name for name in optional if feasible(o.without(name)))
        note = (
            f"dropping {' or '.join(binding)} makes the problem feasible"
            if binding
            else "no single optional constraint is binding; they conflict jointly"
        )
    return replace(design, binding=binding, message=f"{design.message}. Diagnosis: {note}")


def _model_arrays(model) -> tuple[np.ndarray, np.ndarray]:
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
    # The input count is only known from B itself, so it is left free here.
    check_shape("B", B, (r, n, None))
    return _check_model(A, B, r, n, B.shape[2])


def _check_model(A, B, r: int, n: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    A = check_finite("A", check_shape("A", as_array("A", A), (r, n, n)))
    B = check_finite("B", check_shape("B", as_array("B", B), (r, n, m)))
    return A, B


def _model_and_gains(model, F) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    A, B = _model_arrays(model)
    r, n, m = B.shape
    F = check_finite("F", check_shape("F", as_array("F", F), (r, m, n)))
    return A, B, F


def _psd(name: str, value, k: int) -> np.ndarray:
    W = check_finite(name, check_shape(name, as_array(name, value), (k, k)))
    if not np.allclose(W, W.T, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(W).max())):
        raise InvalidInputError(f"{name}: expected a symmetric matrix but found an asymmetric one")
    lam = np.linalg.eigvalsh(W)
    if lam[0] < -1e-12 * max(1.0, lam[-1]):
        raise InvalidInputError(
            f"{name}: expected a positive semidefinite matrix but found eigenvalue {lam[0]:.3g}"
        )
    return _sym(W)


def _sqrtm_psd(W: np.ndarray) -> np.ndarray:
    lam, V = np.linalg.eigh(W)
    return _sym((V * np.sqrt(np.clip(lam, 0.0, None))) @ V.T)


def _sym(S: np.ndarray) -> np.ndarray:
    return 0.5 * (S + S.swapaxes(-1, -2))


def _finite_float(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name}: expected a number but found {value!r}") from exc
    if not np.isfinite(v):
        raise InvalidInputError(f"{name}: expected a finite number but found {v!r}")
    return v


def _list(a):
    return None if a is None else np.asarray(a).tolist()
OPTION_NAMES = SynthesisProblem._OPTION_NAMES
"""Names of the options of one synthesis problem (the fields of `SynthesisOptions` a user sets)."""
