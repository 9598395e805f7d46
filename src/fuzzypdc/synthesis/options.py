"""The options of one synthesis problem: what must hold and how to solve it (SPEC section 6).

`SynthesisOptions` is the one options object: `fuzzypdc.synthesis.synthesize`, both back ends,
the IT2 and reduced-rule entry points, the certificate and the CLI read it.  Its fields split in
two groups: the *conditions* (`CONDITION_NAMES`: which family, objective, decay rate, cost
weights, initial error, input bound, pole regions, region box, gain bound, strictness margin),
which the certificate checks, and the *solve settings* (`SETTING_NAMES`: back end, solvers, scaling,
bisection), which change how an answer is found but never what it must satisfy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from fuzzypdc._validation import as_array, check_finite, check_keywords, check_positive, check_shape
from fuzzypdc.errors import InvalidInputError

__all__ = [
    "CONDITIONS",
    "POLYA_MAX_BLOCKS",
    "polya_block_count",
    "OBJECTIVES",
    "SET_OBJECTIVES",
    "BACKENDS",
    "CONDITION_NAMES",
    "SETTING_NAMES",
    "OPTION_NAMES",
    "Strip",
    "Disc",
    "Cone",
    "SynthesisOptions",
    "options_in",
]

CONDITIONS = ("tanaka-wang", "tuan", "all-pairs", "liu-zhang", "polya")
#: The largest number of coefficient blocks ``C(r + d + 1, d + 2)`` a Polya problem may have
#: (per group of plant rules); more is refused before anything is built.
POLYA_MAX_BLOCKS = 20_000
OBJECTIVES = ("feasibility", "max-decay", "guaranteed-cost", "closest-gains")
#: Objectives that need a set of initial errors (``e0`` and/or ``e0_ellipsoid``).
SET_OBJECTIVES = ("guaranteed-cost", "closest-gains")
#: ``"conic"``: the statement assembled as conic data and handed to Clarabel directly;
#: ``"cvxpy"``: the same statement as a cvxpy problem (Clarabel behind it).
BACKENDS = ("conic", "cvxpy")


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


@dataclass(frozen=True, eq=False)
class SynthesisOptions:
    """Validated options of one synthesis problem; build it with :meth:`create`.

    Attributes
    ----------
    n_rules, n_states, n_inputs : int
        Controller rules ``r``, states ``n`` and inputs ``m``.
    conditions : {"tanaka-wang", "tuan", "all-pairs", "liu-zhang", "polya"}
        Pairing of the rules (the relaxation of the membership-dependent family in
        `fuzzypdc.synthesis.it2`); ``"liu-zhang"`` (slack matrices) and ``"polya"``
        (`polya_degree`) are the less conservative relaxations of
        `fuzzypdc.synthesis.conditions`.
    polya_degree : int or None
        ``d >= 0`` of ``conditions="polya"`` (default 1; ``d = 0`` is Tanaka-Wang); None for
        every other family.
    objective : {"feasibility", "max-decay", "guaranteed-cost", "closest-gains"}
        ``"closest-gains"`` minimises ``sum_j ||(M_j - K_j X) diag(w)||_F`` for reference gains
        ``K_ref`` (see `fuzzypdc.synthesis.conditions`).
    decay_rate : float or None  [1/s]
        Imposed ``alpha`` (``V' <= -2 alpha V``).
    Q, R : numpy.ndarray or None
        Cost weights (guaranteed cost only), positive semidefinite.
    e0 : numpy.ndarray, shape (n,) or (k, n), or None
        Initial state of the cost, the input bound and the region box; or ``k`` initial states
        (e.g. the vertices of a box): the cost bound then holds for every point of their convex
        hull and the ellipsoid ``{e' P e <= 1}`` contains them all.
    input_bound : float or None
        ``mu``: ``||u|| <= mu`` on the ellipsoid ``{e' P e <= 1}`` through ``e0``.
    pole_region : tuple of Strip, Disc, Cone
    region_box : numpy.ndarray, shape (n,), or None
        Half-widths ``b``: the ellipsoid lies in ``|e_k| <= b_k``.
    max_gain : float or None
        ``kappa``: every controller gain has ``||F_j||_2 <= kappa`` (checked directly by the
        certificate; imposed on free gains by a sufficient LMI pair, see
        `fuzzypdc.synthesis.conditions`).
    margin : float
        Strict inequalities are imposed as ``<= -margin I``.
    e0_ellipsoid : numpy.ndarray, shape (n, p), or None
        ``E``: the centred ellipsoid of initial states ``{E w : ||w|| <= 1}``, with or instead of
        the points ``e0`` (it lies in ``{e' P e <= 1}``; the cost bound covers it).
    K_ref : numpy.ndarray, shape (r, m, n), or None
        Reference gains of ``"closest-gains"`` (``u = -K_j e`` in rule ``j``).
    gain_weight : numpy.ndarray, shape (n,), or None
        Column weights ``w`` of the ``"closest-gains"`` distance (default ones); the solve's
        state scaling rescales it so that the distance is the same in every scaling.
    x_bounds : (float, float) or None
        ``(lo, hi)``, ``0 < lo < hi``: ``lo I <= X <= hi I`` for ``X = P^{-1}``, the
        normalisation many papers state (e.g. ``(1e-3, 1e3)``), so that a published number
        that depends on it can be reproduced.  Stated as a condition family (``"x-bounds"``,
        checked by the certificate on ``X = P^{-1}``); it replaces the default normalisation
        (``X >= I`` for a homogeneous problem, else ``X >= margin I``), and the upper bound
        limits the condition number of ``X`` to ``hi / lo``, so the largest decay rate may be
        smaller than without it.  None: the default normalisation only.
    backend : {"conic", "cvxpy"}
        Who solves the statement (the verdict does not depend on it; see
        `fuzzypdc.synthesis.status`).
    solver : str
        Solver of the cvxpy back end (``"CLARABEL"``); the conic back end is Clarabel.
    fallback : str or None
        Solver tried through cvxpy when the first attempts end undetermined (``"SCS"``); its
        answer must pass the same certificate, and its "infeasible" proves nothing.
    scaling : "auto", numpy.ndarray of shape (n,), or None
        Diagonal state scaling ``e = D e~`` the solvers work in (``"auto"``: the region box
        when given, else a balancing of the vertex matrices by powers of 2).
    max_decay_bounds : (float, float)  [1/s]
        Bisection interval of ``"max-decay"``.
    tol : float  [1/s]
        Bisection tolerance.
    diagnose : bool
        On a proven infeasibility, re-solve without each optional family to say which binds.
    cost_lift : bool
        Solve the guaranteed cost through the lift ``V >= X Q X``, ``W_k >= M_k' R M_k``
        (`fuzzypdc.synthesis.conditions`): every cost block is ``n x n`` instead of a Schur
        block of ``2 n`` plus the gains' ``m`` rows, the same feasible ``(X, M)`` and optimal
        bound, faster to solve (4x CPU on the 16-rule robot model).  A cost optimum is often
        flat in the gains, so the gains found can differ from the default's at the same
        bound.  The certificate is the same either way.
    """

    n_rules: int
    n_states: int
    n_inputs: int
    conditions: str = "tanaka-wang"
    polya_degree: int | None = None
    objective: str = "feasibility"
    decay_rate: float | None = None
    Q: np.ndarray | None = None
    R: np.ndarray | None = None
    e0: np.ndarray | None = None
    input_bound: float | None = None
    pole_region: tuple = ()
    region_box: np.ndarray | None = None
    max_gain: float | None = None
    margin: float = 1e-6
    e0_ellipsoid: np.ndarray | None = None
    K_ref: np.ndarray | None = None
    gain_weight: np.ndarray | None = None
    x_bounds: tuple[float, float] | None = None
    backend: str = "conic"
    solver: str = "CLARABEL"
    fallback: str | None = "SCS"
    scaling: object = "auto"
    max_decay_bounds: tuple[float, float] = (0.0, 100.0)
    tol: float = 1e-3
    diagnose: bool = True
    cost_lift: bool = False

    @classmethod
    def create(cls, n_rules: int, n_states: int, n_inputs: int, **options) -> SynthesisOptions:
        """Check every option against ``(n_rules, n_states, n_inputs)`` and freeze them.

        Parameters
        ----------
        n_rules, n_states, n_inputs : int
        **options
            Any of `OPTION_NAMES`; unknown names are refused.

        Raises
        ------
        InvalidInputError
            Unknown option, wrong shape, non-finite or out-of-range value, or an option that
            needs another one (``input_bound`` without ``e0``, ...).
        """
        check_keywords("synthesis options", options, OPTION_NAMES)
        r, n, m = (
            _count(name, value)
            for name, value in (
                ("n_rules", n_rules),
                ("n_states", n_states),
                ("n_inputs", n_inputs),
            )
        )
        o = {k: v for k, v in options.items() if v is not None or k == "fallback"}
        conditions = o.get("conditions", "tanaka-wang")
        if conditions not in CONDITIONS:
            raise InvalidInputError(
                f"conditions: expected one of {', '.join(CONDITIONS)} but found {conditions!r}"
            )
        polya_degree = _polya_degree(o.get("polya_degree"), conditions, r)
        objective = o.get("objective", "feasibility")
        if objective not in OBJECTIVES:
            raise InvalidInputError(
                f"objective: expected one of {', '.join(OBJECTIVES)} but found {objective!r}"
            )
        decay_rate = o.get("decay_rate")
        if decay_rate is not None:
            if objective == "max-decay":
                raise InvalidInputError(
                    "decay_rate: a fixed decay rate cannot be combined with "
                    "objective='max-decay'; give max_decay_bounds instead"
                )
            decay_rate = check_positive("decay_rate", decay_rate, allow_zero=True)
        e0 = o.get("e0")
        if e0 is not None:
            e0 = as_array("e0", e0, ndim=(1, 2))
            if e0.ndim == 1:
                e0 = check_finite("e0", check_shape("e0", e0, (n,))).copy()
            else:
                e0 = check_finite("e0", check_shape("e0", e0, (None, n))).copy()
                if e0.shape[0] < 1:
                    raise InvalidInputError(
                        f"e0: expected one initial state ({n},) or k >= 1 of them (k, {n}) but "
                        "found an empty set"
                    )
        E0 = o.get("e0_ellipsoid")
        if E0 is not None:
            E0 = check_finite("e0_ellipsoid", as_array("e0_ellipsoid", E0, ndim=2))
            E0 = check_shape("e0_ellipsoid", E0, (n, None)).copy()
            if E0.shape[1] < 1:
                raise InvalidInputError(
                    f"e0_ellipsoid: expected E of shape ({n}, p), p >= 1, for the ellipsoid "
                    "{E w : ||w|| <= 1}, but found no columns"
                )
        has_set = e0 is not None or E0 is not None
        Q, R = o.get("Q"), o.get("R")
        if objective in SET_OBJECTIVES and not has_set:
            bound = (
                "the bound is J <= max e0^T P e0 over the set"
                if objective == "guaranteed-cost"
                else "the level set {e' P e <= 1} must contain it, which keeps X from 0"
            )
            raise InvalidInputError(
                f"e0: objective={objective!r} needs the initial state e0, shape ({n},) or "
                f"(k, {n}), or an ellipsoid of them e0_ellipsoid, shape ({n}, p); {bound}"
            )
        if objective == "guaranteed-cost":
            Q = np.eye(n) if Q is None else _psd("Q", Q, n)
            R = np.eye(m) if R is None else _psd("R", R, m)
        elif Q is not None or R is not None:
            raise InvalidInputError(
                "Q, R: weights are only used with objective='guaranteed-cost' "
                f"but objective is {objective!r}"
            )
        input_bound = o.get("input_bound")
        if input_bound is not None:
            input_bound = check_positive("input_bound", input_bound)
            if not has_set:
                raise InvalidInputError(
                    "e0: input_bound bounds ||u|| on the ellipsoid through e0; give e0, "
                    f"shape ({n},) or (k, {n}), or e0_ellipsoid, shape ({n}, p)"
                )
        region_box = o.get("region_box")
        if region_box is not None:
            region_box = _positive_vector("region_box", region_box, n)
            if not has_set:
                raise InvalidInputError(
                    "e0: region_box keeps the ellipsoid through e0 inside the box; give e0, "
                    f"shape ({n},) or (k, {n}), or e0_ellipsoid, shape ({n}, p)"
                )
        K_ref, gain_weight = o.get("K_ref"), o.get("gain_weight")
        if objective == "closest-gains":
            if K_ref is None:
                raise InvalidInputError(
                    f"K_ref: objective='closest-gains' needs reference gains, shape ({r}, {m}, "
                    f"{n}) (e.g. the local LQR gains at the model's vertices)"
                )
            K_ref = check_finite("K_ref", check_shape("K_ref", as_array("K_ref", K_ref), (r, m, n)))
            K_ref = K_ref.copy()
            if gain_weight is not None:
                gain_weight = _positive_vector("gain_weight", gain_weight, n)
        elif K_ref is not None or gain_weight is not None:
            raise InvalidInputError(
                "K_ref, gain_weight: reference gains are only used with "
                f"objective='closest-gains' but objective is {objective!r}"
            )
        x_bounds = _x_bounds(o.get("x_bounds"))
        regions = o.get("pole_region", ())
        regions = (regions,) if isinstance(regions, Strip | Disc | Cone) else tuple(regions)
        for k, reg in enumerate(regions):
            if not isinstance(reg, Strip | Disc | Cone):
                raise InvalidInputError(
                    f"pole_region[{k}]: expected Strip, Disc or Cone but found {type(reg).__name__}"
                )
        max_gain = o.get("max_gain")
        if max_gain is not None:
            max_gain = check_positive("max_gain", max_gain)
        margin = check_positive("margin", o.get("margin", 1e-6))
        backend = o.get("backend", "conic")
        if backend not in BACKENDS:
            raise InvalidInputError(
                f"backend: expected one of {', '.join(BACKENDS)} but found {backend!r}"
            )
        solver = str(o.get("solver", "CLARABEL")).upper()
        fallback = o.get("fallback", "SCS")
        fallback = None if fallback is None else str(fallback).upper()
        scaling = o.get("scaling", "auto")
        if "scaling" in options and options["scaling"] is None:
            scaling = None
        elif isinstance(scaling, str):
            if scaling != "auto":
                raise InvalidInputError(
                    f"scaling: expected 'auto', None or {n} positive numbers but found {scaling!r}"
                )
        else:
            scaling = _positive_vector("scaling", scaling, n)
        bounds = o.get("max_decay_bounds", (0.0, 100.0))
        try:
            lo, hi = (float(b) for b in bounds)
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(
                f"max_decay_bounds: expected two numbers (lo, hi) [1/s] but found {bounds!r}"
            ) from exc
        if not (np.isfinite(lo) and np.isfinite(hi) and 0 <= lo < hi):
            raise InvalidInputError(
                f"max_decay_bounds: expected 0 <= lo < hi, finite, but found {bounds!r}"
            )
        tol = check_positive("tol", o.get("tol", 1e-3))
        return cls(
            n_rules=r,
            n_states=n,
            n_inputs=m,
            conditions=conditions,
            polya_degree=polya_degree,
            objective=objective,
            decay_rate=decay_rate,
            Q=Q,
            R=R,
            e0=e0,
            input_bound=input_bound,
            pole_region=regions,
            region_box=region_box,
            max_gain=max_gain,
            margin=margin,
            e0_ellipsoid=E0,
            K_ref=K_ref,
            gain_weight=gain_weight,
            x_bounds=x_bounds,
            backend=backend,
            solver=solver,
            fallback=fallback,
            scaling=scaling,
            max_decay_bounds=(lo, hi),
            tol=tol,
            diagnose=bool(o.get("diagnose", True)),
            cost_lift=_flag("cost_lift", o.get("cost_lift", False)),
        )

    @property
    def homogeneous(self) -> bool:
        """True when every condition is invariant under scaling ``(X, M) -> c (X, M)``."""
        return (
            self.objective not in SET_OBJECTIVES and self.e0 is None and self.e0_ellipsoid is None
        )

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
        if self.max_gain is not None:
            out.append("max_gain")
        if self.x_bounds is not None:
            out.append("x_bounds")
        return out

    def without(self, name: str) -> SynthesisOptions:
        """The same options with one optional family removed."""
        if name == "decay_rate":
            return replace(self, decay_rate=None)
        if name == "pole_region":
            return replace(self, pole_region=())
        if name == "max_gain":
            return replace(self, max_gain=None)
        if name == "x_bounds":
            return replace(self, x_bounds=None)
        if name not in ("input_bound", "region_box"):
            raise InvalidInputError(f"without: unknown option family {name!r}")
        opts = replace(self, **{name: None})
        if opts.input_bound is None and opts.region_box is None:
            if opts.objective not in SET_OBJECTIVES:
                opts = replace(opts, e0=None, e0_ellipsoid=None)
        return opts

    def conditions_dict(self) -> dict:
        """The condition options as keywords (what `certify` and `create` accept).

        ``max_gain`` and ``x_bounds`` appear only when set, so that the condition options of a
        design without them read as they did before these options existed (controller cards
        keep one format).
        """
        out = {name: getattr(self, name) for name in CONDITION_NAMES}
        if not out["pole_region"]:
            out["pole_region"] = None
        for name in ("max_gain", "x_bounds"):
            if out[name] is None:
                del out[name]
        return out

    def to_dict(self) -> dict:
        """JSON-friendly form (lists instead of arrays)."""
        return {
            "conditions": self.conditions,
            "polya_degree": self.polya_degree,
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
            "max_gain": self.max_gain,
            "margin": self.margin,
            "e0_ellipsoid": _list(self.e0_ellipsoid),
            "K_ref": _list(self.K_ref),
            "gain_weight": _list(self.gain_weight),
            "x_bounds": None if self.x_bounds is None else list(self.x_bounds),
            "backend": self.backend,
            "solver": self.solver,
            "fallback": self.fallback,
            "scaling": _list(self.scaling) if not isinstance(self.scaling, str) else self.scaling,
            "max_decay_bounds": list(self.max_decay_bounds),
            "tol": self.tol,
            "cost_lift": self.cost_lift,
        }


#: Options that define the conditions (checked by the certificate).
CONDITION_NAMES = (
    "conditions",
    "polya_degree",
    "objective",
    "decay_rate",
    "Q",
    "R",
    "e0",
    "input_bound",
    "pole_region",
    "region_box",
    "max_gain",
    "margin",
    "e0_ellipsoid",
    "K_ref",
    "gain_weight",
    "x_bounds",
)
#: Options that only change how an answer is found.
SETTING_NAMES = (
    "backend",
    "solver",
    "fallback",
    "scaling",
    "max_decay_bounds",
    "tol",
    "diagnose",
    "cost_lift",
)
#: Every option a user sets (the fields of `SynthesisOptions` past the sizes).
OPTION_NAMES = CONDITION_NAMES + SETTING_NAMES
assert OPTION_NAMES == tuple(f.name for f in fields(SynthesisOptions))[3:]


def _flag(name: str, value) -> bool:
    """``value`` as a bool, refusing anything that is not one (``"no"`` would be true)."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise InvalidInputError(f"{name}: expected True or False but found {value!r}")


def options_in(namespace) -> dict:
    """The synthesis options found in ``namespace`` (a front end's ``locals()``), by name."""
    return {name: namespace[name] for name in OPTION_NAMES if name in namespace}


def polya_block_count(n_rules: int, degree: int) -> int:
    """``C(r + d + 1, d + 2)``: the coefficient blocks of the Polya conditions of degree ``d``."""
    return math.comb(int(n_rules) + int(degree) + 1, int(degree) + 2)


def _polya_degree(value, conditions: str, r: int) -> int | None:
    """The checked ``polya_degree`` (default 1 with ``conditions="polya"``, else None)."""
    if conditions != "polya":
        if value is not None:
            raise InvalidInputError(
                f"polya_degree: only used with conditions='polya' but conditions is "
                f"{conditions!r}; drop polya_degree or set conditions='polya'"
            )
        return None
    if value is None:
        return 1
    try:
        ok = not isinstance(value, bool | np.bool_) and int(value) == value and value >= 0
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        raise InvalidInputError(
            f"polya_degree: expected an integer >= 0 (0 is Tanaka-Wang) but found {value!r}"
        )
    d = int(value)
    count = polya_block_count(r, d)
    if count > POLYA_MAX_BLOCKS:
        fits = -1  # the block count grows with the degree: the largest degree that fits
        while polya_block_count(r, fits + 1) <= POLYA_MAX_BLOCKS:
            fits += 1
        hint = f"try polya_degree <= {fits} or" if fits >= 0 else "try"
        raise InvalidInputError(
            f"polya_degree: degree {d} with {r} rules gives C({r} + {d} + 1, {d} + 2) = {count} "
            f"coefficient blocks, more than the limit {POLYA_MAX_BLOCKS}; {hint} "
            "conditions='liu-zhang'"
        )
    return d


def _x_bounds(value) -> tuple[float, float] | None:
    """The checked ``x_bounds = (lo, hi)``, ``0 < lo < hi`` finite (None: not set)."""
    if value is None:
        return None
    try:
        lo, hi = (float(b) for b in value)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(
            f"x_bounds: expected two numbers (lo, hi) for lo I <= X <= hi I, e.g. (1e-3, 1e3), "
            f"but found {value!r}"
        ) from exc
    if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 < lo < hi):
        raise InvalidInputError(
            f"x_bounds: expected finite 0 < lo < hi for lo I <= X <= hi I but found {value!r}; "
            "e.g. x_bounds=(1e-3, 1e3)"
        )
    return lo, hi


def _count(name: str, value) -> int:
    try:
        ok = int(value) == value and value >= 1
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise InvalidInputError(f"{name}: expected an integer >= 1 but found {value!r}")
    return int(value)


def _positive_vector(name: str, value, n: int) -> np.ndarray:
    v = check_finite(name, check_shape(name, as_array(name, value), (n,)))
    if np.any(v <= 0):
        raise InvalidInputError(f"{name}: expected {n} positive numbers but found {v.tolist()}")
    return v.copy()


def _psd(name: str, value, k: int) -> np.ndarray:
    W = check_finite(name, check_shape(name, as_array(name, value), (k, k)))
    if not np.allclose(W, W.T, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(W).max())):
        raise InvalidInputError(f"{name}: expected a symmetric matrix but found an asymmetric one")
    lam = np.linalg.eigvalsh(W)
    if lam[0] < -1e-12 * max(1.0, lam[-1]):
        raise InvalidInputError(
            f"{name}: expected a positive semidefinite matrix but found eigenvalue {lam[0]:.3g}"
        )
    return 0.5 * (W + W.T)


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
