"""Interval type-2 T-S models: footprints of uncertainty and firing-strength intervals.

Footprint of uncertainty
------------------------
Over a family of plants (for the robot, a family of reference paths), a moving premise ``z``
has per-plant bounds ``[a_p, b_p]`` with ``a_p in [a_min, a_max]`` and ``b_p in [b_min, b_max]``.
The vertex matrices use the outer bounds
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

The bounds ``rho_j`` of ``k_j >= rho_j w_j`` that the membership-dependent condition of
`fuzzypdc.synthesis.it2` needs are properties of these grades (`IT2TSModel.ratio_bounds`,
`check_ratio_bounds`).

What the controller is assumed to measure
-----------------------------------------
These ratio bounds compare ``k_j(z)`` with ``w_j(z)`` at the *same* premise value: the
controller evaluates its grades at the plant's true premises, and what it does not know is the
plant's grade there (the path of a family).  Premises that depend on something the controller
does not measure, such as an uncertain physical parameter, break this:
`IT2TSModel.from_parameter_box` marks such a model (``controller_measures_premises=False``)
and the membership-dependent condition refuses it (`require_measured_premises`); the ratio
bounds that hold there are those of `fuzzypdc.ts.parametric.ParametricMatching` (over state
box x parameter box), and a measurement error of the premises is
`fuzzypdc.ts.matching.PremiseErrorMatching`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fuzzypdc._validation import as_array, check_finite, check_shape
from fuzzypdc.errors import InvalidInputError
from fuzzypdc.ts.model import PremiseVariable, TSModel, rule_bits, sector_grades

__all__ = [
    "RHO_SAFETY",
    "IT2Premise",
    "IT2TSModel",
    "FiringInterval",
    "RatioBounds",
    "RatioCheck",
    "check_ratio_bounds",
    "require_measured_premises",
]

#: The grid infima of the grade ratios are multiplied by ``1 - RHO_SAFETY`` before use.
RHO_SAFETY = 1e-6


#: Points of the dense grid on which the one-dimensional ratio infima are taken.
_RATIO_GRID = 20001


#: Slack allowed when re-checking ``k_j - rho_j w_j >= 0`` (rounding only).
_RATIO_CHECK_ATOL = 1e-12
#: Grid points per slab of `check_ratio_bounds` (memory, not results).
_GRID_CHUNK = 1 << 17


@dataclass(frozen=True)
class IT2Premise:
    """A premise whose sector bounds move: ``a in [a_min, a_max]``, ``b in [b_min, b_max]``.

    Parameters
    ----------
    name : str
    a_min, a_max : float
        Range of the per-path low bound (premise unit).
    b_min, b_max : float
        Range of the per-path high bound.

    Raises
    ------
    InvalidInputError
        Unless ``a_min <= a_max``, ``b_min <= b_max``, ``a_min < b_min`` and ``a_max < b_max``
        (each path has ``a_p < b_p``, which implies both strict inequalities).

    Notes
    -----
    A type-1 premise is the case ``a_min == a_max`` and ``b_min == b_max`` (`type1`).  See the
    module docstring for the footprint and its properties.
    """

    name: str
    a_min: float
    a_max: float
    b_min: float
    b_max: float

    def __post_init__(self):
        vals = []
        for key in ("a_min", "a_max", "b_min", "b_max"):
            try:
                v = float(getattr(self, key))
            except (TypeError, ValueError) as exc:
                raise InvalidInputError(
                    f"premise {self.name!r}: {key} must be a number but is {getattr(self, key)!r}"
                ) from exc
            if not np.isfinite(v):
                raise InvalidInputError(f"premise {self.name!r}: {key} must be finite, not {v}")
            object.__setattr__(self, key, v)
            vals.append(v)
        a0, a1, b0, b1 = vals
        if not (a0 <= a1 and b0 <= b1 and a0 < b0 and a1 < b1):
            raise InvalidInputError(
                f"premise {self.name!r}: expected a_min <= a_max, b_min <= b_max, a_min < b_min "
                f"and a_max < b_max but found a in [{a0}, {a1}], b in [{b0}, {b1}]; build it "
                "from per-path ranges with a_p < b_p (IT2Premise.from_ranges)"
            )

    @classmethod
    def type1(cls, premise: PremiseVariable) -> IT2Premise:
        """The type-1 premise ``[low, high]`` as a zero-width footprint."""
        return cls(premise.name, premise.low, premise.low, premise.high, premise.high)

    @classmethod
    def from_ranges(cls, name: str, low, high) -> IT2Premise:
        """Footprint of per-path ranges ``[low_p, high_p]`` (arrays of shape (N,))."""
        low = check_finite(f"{name} low", as_array(f"{name} low", low, ndim=1))
        high = check_finite(f"{name} high", as_array(f"{name} high", high, ndim=1))
        if low.shape != high.shape or low.size == 0 or (low >= high).any():
            raise InvalidInputError(
                f"premise {name!r}: expected per-path ranges with low < high, same length, "
                f"but found shapes {low.shape}, {high.shape}"
            )
        return cls(name, low.min(), low.max(), high.min(), high.max())

    @property
    def outer(self) -> PremiseVariable:
        """``[a_min, b_max]``, the bounds of the vertex matrices and the plant's grades."""
        return PremiseVariable(self.name, self.a_min, self.b_max)

    @property
    def is_type1(self) -> bool:
        """True when the footprint has zero width."""
        return self.a_min == self.a_max and self.b_min == self.b_max

    def upper(self, z) -> np.ndarray:
        """Upper grade of the high set, ``clip((z - a_min)/(b_min - a_min), 0, 1)``."""
        return sector_grades(z, self.a_min, self.b_min)

    def lower(self, z) -> np.ndarray:
        """Lower grade of the high set, ``clip((z - a_max)/(b_max - a_max), 0, 1)`` (<= upper)."""
        return np.minimum(sector_grades(z, self.a_max, self.b_max), self.upper(z))

    def plant_grade(self, z) -> np.ndarray:
        """The plant's exact grade of the high set on the outer bounds."""
        return sector_grades(z, self.a_min, self.b_max)

    def to_dict(self) -> dict:
        """JSON-friendly footprint bounds."""
        return {
            "name": self.name,
            "a_min": self.a_min,
            "a_max": self.a_max,
            "b_min": self.b_min,
            "b_max": self.b_max,
            "type1": self.is_type1,
        }


@dataclass(frozen=True)
class FiringInterval:
    """Normalised lower and upper firing strengths, each of shape (..., r), each summing to 1."""

    lower: np.ndarray
    upper: np.ndarray

    def blend(self, m: float) -> np.ndarray:
        """``(1 - m) lower + m upper``: the controller's rule weights."""
        return (1.0 - m) * self.lower + m * self.upper


@dataclass(frozen=True, eq=False)
class IT2TSModel:
    """Interval type-2 T-S model: vertex matrices on the outer bounds, IT2 premise grades.

    Parameters
    ----------
    outer : TSModel
        The type-1 model on the outer bounds ``[a_min, b_max]`` of every premise (exact for every
        path of the family); its premises must match ``premises`` by name and bounds.
    premises : sequence of IT2Premise
        Footprints, in the order of ``outer.premises``.
    controller_measures_premises : bool
        What the controller is assumed to measure.  True (default): it evaluates its grades at
        the plant's *true* premise values ``z`` (the footprint covers the plant's grades at
        ``z``, e.g. of a family of paths), the assumption of `ratio_bounds` and
        `check_ratio_bounds`, which compare ``k_j(z)`` with ``w_j(z)`` at the same ``z``.
        False: the premises depend on something the controller does not know (an uncertain
        parameter, `from_parameter_box`); the membership-dependent condition refuses such a
        model and names the valid ones (`fuzzypdc.ts.parametric.ParametricMatching`, or the
        grade-free all-pairs / ``"independent"`` matching).

    Notes
    -----
    The measurement assumption of each IT2 condition is stated in `fuzzypdc.synthesis.it2`.
    """

    outer: TSModel
    premises: tuple[IT2Premise, ...]
    controller_measures_premises: bool = True

    def __post_init__(self):
        if not isinstance(self.outer, TSModel):
            raise InvalidInputError(
                f"outer: expected a fuzzypdc.ts.model.TSModel but found {type(self.outer).__name__}"
            )
        self.outer.require_sector_product("IT2TSModel (footprints of the sector sets)")
        prem = tuple(self.premises)
        if len(prem) != self.outer.n_premises or not all(isinstance(p, IT2Premise) for p in prem):
            raise InvalidInputError(
                f"premises: expected {self.outer.n_premises} IT2Premise objects (one per premise "
                f"{list(self.outer.names)}) but found {prem!r}"
            )
        for p, pv in zip(prem, self.outer.premises):
            if p.name != pv.name or p.a_min != pv.low or p.b_max != pv.high:
                raise InvalidInputError(
                    f"premise {p.name!r}: outer bounds [{p.a_min}, {p.b_max}] do not match the "
                    f"model's premise {pv.name!r} [{pv.low}, {pv.high}]"
                )
        object.__setattr__(self, "premises", prem)
        if not isinstance(self.controller_measures_premises, bool | np.bool_):
            raise InvalidInputError(
                "controller_measures_premises: expected True or False but found "
                f"{self.controller_measures_premises!r}"
            )
        object.__setattr__(
            self, "controller_measures_premises", bool(self.controller_measures_premises)
        )
        bounds = tuple(
            np.array([getattr(p, key) for p in prem])
            for key in ("a_min", "a_max", "b_min", "b_max")
        )
        object.__setattr__(self, "_bounds", bounds)

    @classmethod
    def from_sector_nonlinearity(cls, A0, A_coef, B0, B_coef, premises) -> IT2TSModel:
        """IT2 model of ``A(z) = A0 + sum_j z_j A_coef[j]`` (and ``B``) over footprints."""
        premises = tuple(p if isinstance(p, IT2Premise) else IT2Premise.type1(p) for p in premises)
        outer = TSModel.from_sector_nonlinearity(
            A0, A_coef, B0, B_coef, [p.outer for p in premises]
        )
        return cls(outer=outer, premises=premises)

    @classmethod
    def from_parameter_box(cls, outer: TSModel, low, high) -> IT2TSModel:
        """The footprint of premises that depend on an uncertain parameter, *not* measured.

        For each value ``p_k`` of the parameter (a grid of its box), premise ``q`` ranges over
        ``[low[k, q], high[k, q]]`` on the state box; the footprint is that of these ranges
        (`IT2Premise.from_ranges`), with the outer bounds of ``outer`` (valid over state box x
        parameter box).  The controller cannot evaluate grades at ``z(x, p)`` without knowing
        ``p``, so the model has ``controller_measures_premises=False``: its ratio bounds
        (equal premise values) do not apply and the membership-dependent condition refuses it;
        certify with `fuzzypdc.ts.parametric.ParametricMatching` (ratio bounds over state x
        parameter) or the grade-free all-pairs / ``"independent"`` matching.

        Parameters
        ----------
        outer : TSModel
            The plant's model, premise bounds over state box x parameter box.
        low, high : array_like, shape (K, q)
            Per-parameter-value premise ranges over the state box (inside ``outer``'s bounds).

        Returns
        -------
        IT2TSModel
        """
        if not isinstance(outer, TSModel):
            raise InvalidInputError(
                f"outer: expected a fuzzypdc.ts.model.TSModel but found {type(outer).__name__}"
            )
        low = check_finite("low", as_array("low", low, ndim=2))
        high = check_finite("high", as_array("high", high, ndim=2))
        q = outer.n_premises
        if low.shape != high.shape or low.shape[1] != q or (low > high).any():
            raise InvalidInputError(
                f"low, high: expected per-parameter premise ranges of shape (K, {q}) with "
                f"low <= high but found shapes {low.shape}, {high.shape}"
            )
        premises = []
        for j, pv in enumerate(outer.premises):
            a_max = float(np.clip(low[:, j].max(), pv.low, pv.high))
            b_min = float(np.clip(high[:, j].min(), pv.low, pv.high))
            if not (pv.low < b_min and a_max < pv.high):
                a_max, b_min = pv.low, pv.high  # degenerate ranges: no information, type-1
            premises.append(IT2Premise(pv.name, pv.low, a_max, b_min, pv.high))
        return cls(outer=outer, premises=tuple(premises), controller_measures_premises=False)

    # -- sizes and matrices ----------------------------------------------------------------
    @property
    def A(self) -> np.ndarray:
        """Vertex state matrices on the outer bounds, shape (r, n, n)."""
        return self.outer.A

    @property
    def B(self) -> np.ndarray:
        """Vertex input matrices on the outer bounds, shape (r, n, m)."""
        return self.outer.B

    @property
    def n_rules(self) -> int:
        """``r``."""
        return self.outer.n_rules

    @property
    def n_premises(self) -> int:
        """``p``."""
        return self.outer.n_premises

    @property
    def n_states(self) -> int:
        """``n``."""
        return self.outer.n_states

    @property
    def n_inputs(self) -> int:
        """``m``."""
        return self.outer.n_inputs

    @property
    def names(self) -> tuple[str, ...]:
        """Premise names."""
        return self.outer.names

    @property
    def is_type1(self) -> bool:
        """True when every footprint has zero width."""
        return all(p.is_type1 for p in self.premises)

    def footprint(self) -> list[dict]:
        """Footprint bounds of every premise (JSON-friendly)."""
        return [p.to_dict() for p in self.premises]

    # -- grades ----------------------------------------------------------------------------
    def grade_bounds(self, z) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper grades of the high sets, each of shape ``z.shape``.

        Parameters
        ----------
        z : array_like, shape (p,) or (N, p)

        Returns
        -------
        lower, upper : numpy.ndarray
            ``0 <= lower <= upper <= 1``; the low sets have ``[1 - upper, 1 - lower]``.
        """
        z = self._check_z(z)
        a0, a1, b0, b1 = self._bounds
        upper = sector_grades(z, a0, b0)
        lower = np.minimum(sector_grades(z, a1, b1), upper)
        return lower, upper

    def plant_grades(self, z) -> np.ndarray:
        """The plant's exact grades of the high sets on the outer bounds, shape ``z.shape``."""
        z = self._check_z(z)
        return sector_grades(z, self.outer.low, self.outer.high)

    def normalised_grades(self, z):
        """Per-premise normalised ``(lower_lo, lower_hi, upper_lo, upper_hi)``, each ``z.shape``."""
        L, U = self.grade_bounds(z)
        return _normalise(L, U)

    def firing_strengths(self, z) -> FiringInterval:
        """Normalised lower and upper firing strengths, shape (r,) or (N, r) each."""
        llo, lhi, ulo, uhi = self.normalised_grades(z)
        return FiringInterval(lower=_kron_rules(llo, lhi), upper=_kron_rules(ulo, uhi))

    def raw_firing_strengths(self, z) -> FiringInterval:
        """Unnormalised products of lower / upper grades (``lower <= upper`` rule by rule)."""
        L, U = self.grade_bounds(z)
        return FiringInterval(lower=_kron_rules(1.0 - U, L), upper=_kron_rules(1.0 - L, U))

    def plant_firing_strengths(self, z) -> np.ndarray:
        """The plant's exact firing strengths ``w_i(z)`` on the outer bounds, shape (..., r)."""
        return self.outer.firing_strengths(self._check_z(z))

    def controller_strengths(self, z, m: float = 0.5) -> np.ndarray:
        """``k_j = (1 - m) h_j^lower + m h_j^upper``, shape (..., r)."""
        return self.firing_strengths(z).blend(_check_weight(m))

    def region_check(self, z):
        """`fuzzypdc.ts.model.TSModel.region_check` on the outer bounds."""
        return self.outer.region_check(z)

    # -- matching --------------------------------------------------------------------------
    def ratio_bounds(self, m: float = 0.5, *, same_point: bool = False) -> RatioBounds:
        """Constants ``rho_j`` with ``k_j(z) >= rho_j w_j(z)`` on the region (module docstring).

        Both grades at the *same* premise value ``z``: valid for a controller that measures the
        plant's premises (``controller_measures_premises``), not for premises that depend on
        an unknown parameter (`fuzzypdc.ts.parametric.ParametricMatching`).  For a model whose
        premises the controller does not measure they are refused unless ``same_point=True``
        says that the same-point infima are wanted anyway (to study them, not to certify).
        """
        if not same_point:
            require_measured_premises(self, "IT2TSModel.ratio_bounds")
        m = _check_weight(m)
        per = [_ratio_infima(p) for p in self.premises]
        bits = rule_bits(self.n_premises)
        lower = np.ones(self.n_rules)
        upper = np.ones(self.n_rules)
        for j, r in enumerate(per):
            lower *= np.where(bits[:, j], r["lower_hi"], r["lower_lo"])
            upper *= np.where(bits[:, j], r["upper_hi"], r["upper_lo"])
        rho = (1.0 - m) * lower + m * upper
        return RatioBounds(
            rho=rho,
            weight_m=m,
            per_premise={p.name: r for p, r in zip(self.premises, per)},
        )

    def _check_z(self, z) -> np.ndarray:
        z = as_array("z", z)
        if z.ndim == 0 or z.shape[-1] != self.n_premises:
            raise InvalidInputError(
                f"z: expected shape (..., {self.n_premises}) (one value per premise "
                f"{list(self.names)}) but found {tuple(z.shape)}"
            )
        return check_finite("z", z)


@dataclass(frozen=True)
class RatioBounds:
    """``rho_j`` with ``k_j >= rho_j w_j`` (membership-dependent certificate).

    Attributes
    ----------
    rho : numpy.ndarray, shape (r,)
    weight_m : float
    per_premise : dict
        ``{name: {"lower_lo", "lower_hi", "upper_lo", "upper_hi"}}``, the one-dimensional infima
        of the normalised IT2 grade over the plant grade (1 for a type-1 premise).
    """

    rho: np.ndarray
    weight_m: float
    per_premise: dict

    def to_dict(self) -> dict:
        """JSON-friendly form."""
        return {
            "rho": self.rho.tolist(),
            "rho_min": float(self.rho.min()),
            "rho_max": float(self.rho.max()),
            "weight_m": self.weight_m,
            "per_premise": self.per_premise,
            "safety": RHO_SAFETY,
        }


@dataclass(frozen=True)
class RatioCheck:
    """Independent check of ``k_j(z) - rho_j w_j(z) >= 0`` on a sample of the region."""

    passed: bool
    min_slack: float
    n_points: int
    worst_rule: int

    def to_dict(self) -> dict:
        """JSON-friendly form."""
        return {
            "passed": self.passed,
            "min_slack": self.min_slack,
            "n_points": self.n_points,
            "worst_rule": self.worst_rule,
        }


def require_measured_premises(model, where: str) -> None:
    """Refuse an `IT2TSModel` whose premises the controller does not measure.

    The membership-dependent condition with an `IT2TSModel` compares the controller's and the
    plant's grades at the same premise value; a model built by
    `IT2TSModel.from_parameter_box` (``controller_measures_premises=False``) breaks that.

    Raises
    ------
    InvalidInputError
        Naming the conditions valid for it.
    """
    if isinstance(model, IT2TSModel) and not model.controller_measures_premises:
        raise InvalidInputError(
            f"{where}: the membership-dependent condition with an IT2TSModel assumes the "
            "controller evaluates its grades at the plant's true premise values (its ratio "
            "bounds compare k_j(z) with w_j(z) at the same z), but this model's premises depend "
            "on a parameter the controller does not measure (controller_measures_premises="
            "False, IT2TSModel.from_parameter_box); certify with "
            "fuzzypdc.ts.parametric.ParametricMatching (ratio bounds over state box x "
            "parameter box, the controller measuring the state only), or with a grade-free "
            "condition: matching='all-pairs' (synthesize_it2) or matching='independent' "
            "(certify_gains)"
        )


def check_ratio_bounds(
    model: IT2TSModel, rho, m: float = 0.5, *, n_grid: int = 161, n_random: int = 20000, seed=12345
) -> RatioCheck:
    """Check ``k_j - rho_j w_j >= 0`` on a grid of the moving premises and random points.

    The grid covers the outer box of the premises that have a footprint (``n_grid`` points per
    such premise, type-1 premises at random values); ``n_random`` further points are uniform in
    the whole box.  Nothing from the computation of ``rho`` is reused.

    Returns
    -------
    RatioCheck
    """
    m = _check_weight(m)
    rho = check_shape("rho", as_array("rho", rho), (model.n_rules,))
    rng = np.random.default_rng(seed)
    lo, hi = model.outer.low, model.outer.high
    p = model.n_premises
    moving = [j for j, pr in enumerate(model.premises) if not pr.is_type1]
    axes = [np.linspace(lo[j], hi[j], int(n_grid)) for j in moving]
    shape = tuple(a.size for a in axes)
    n = int(np.prod(shape)) if moving else 0
    u = rng.uniform(size=(n, p))  # the type-1 premises' values on the grid
    z_rand = lo + rng.uniform(size=(int(n_random), p)) * (hi - lo)
    if n and model.outer.rules is None:
        # each grade is a function of its own premise: computed once per grid value
        cols = []
        for j in range(p):
            if j in moving:
                k = moving.index(j)
                cols.append(axes[k].reshape([-1 if a == k else 1 for a in range(len(shape))]))
            else:
                cols.append((lo[j] + u[:, j] * (hi[j] - lo[j])).reshape(shape))
        worst, min_slack = _grid_min_slack(model, rho, m, cols)
        rule_r, min_r = _min_slack(model, rho, m, z_rand)
        if min_r < min_slack or (np.isnan(min_r) and not np.isnan(min_slack)):
            worst, min_slack = rule_r, min_r
    else:
        z_grid = lo + u * (hi - lo)
        if moving:
            for j, vals in zip(moving, np.meshgrid(*axes, indexing="ij")):
                z_grid[:, j] = vals.ravel()
        worst, min_slack = _min_slack(model, rho, m, np.concatenate([z_grid, z_rand]))
    return RatioCheck(
        passed=bool(min_slack >= -_RATIO_CHECK_ATOL),
        min_slack=min_slack,
        n_points=n + int(z_rand.shape[0]),
        worst_rule=worst,
    )


def _min_slack(model: IT2TSModel, rho, m: float, z) -> tuple[int, float]:
    """The rule and value of the least ``k_j - rho_j w_j`` over the points ``z (N, p)``
    (``inf`` without points)."""
    if not z.shape[0]:
        return 0, np.inf
    slack = model.controller_strengths(z, m) - rho * model.plant_firing_strengths(z)
    worst = np.unravel_index(np.argmin(slack), slack.shape)
    return int(worst[1]), float(slack[worst])


def _grid_min_slack(model: IT2TSModel, rho, m: float, cols) -> tuple[int, float]:
    """`_min_slack` over a grid whose premise ``j`` takes the values ``cols[j]`` (broadcast).

    The grades are computed as `IT2TSModel.controller_strengths` and the outer model's
    `fuzzypdc.ts.model.TSModel.firing_strengths` compute them (elementwise, then the rule
    products premise by premise in the same order), so every slack value is bit for bit the
    one of the listed grid points, and the least is the first in their order (the grid axes as
    ``numpy.meshgrid(..., indexing="ij")`` ravels them, then the rules).  The first grid axis
    is taken in slabs of about `_GRID_CHUNK` values.
    """
    a0, a1, b0, b1 = model._bounds
    lo, hi = model.outer.low, model.outer.high
    shape = np.broadcast_shapes(*(c.shape for c in cols))
    step = max(1, _GRID_CHUNK // max(1, int(np.prod(shape[1:]))))
    best = (0, np.inf)
    for start in range(0, shape[0], step):
        lower = upper = plant = np.ones((1,) * len(shape) + (1,))
        for j, c in enumerate(cols):
            z = c[start : start + step] if c.shape[0] > 1 else c
            up = sector_grades(z, a0[j], b0[j])
            llo, lhi, ulo, uhi = _normalise(np.minimum(sector_grades(z, a1[j], b1[j]), up), up)
            w = sector_grades(z, lo[j], hi[j])
            lower = _times_premise(lower, llo, lhi)
            upper = _times_premise(upper, ulo, uhi)
            plant = _times_premise(plant, 1.0 - w, w)
        lower *= 1.0 - m
        upper *= m
        lower += upper  # the controller's strengths, FiringInterval.blend
        plant *= rho
        lower -= plant
        flat = lower.reshape(-1, lower.shape[-1])
        worst = np.unravel_index(np.argmin(flat), flat.shape)
        value = float(flat[worst])
        if value < best[1] or (np.isnan(value) and not np.isnan(best[1])):
            best = (int(worst[1]), value)
    return best


def _times_premise(h, g_lo, g_hi):
    """Rule products ``h (..., k)`` times one premise's grades -> ``(..., 2 k)`` (`_kron_rules`)."""
    g = np.stack(np.broadcast_arrays(g_lo, g_hi), axis=-1)
    out = h[..., :, None] * g[..., None, :]
    return out.reshape(out.shape[:-2] + (-1,))


def _check_weight(m) -> float:
    try:
        m = float(m)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"weight_m: expected a number in [0, 1] but found {m!r}") from exc
    if not 0.0 <= m <= 1.0:
        raise InvalidInputError(f"weight_m: expected a number in [0, 1] but found {m!r}")
    return m


def _normalise(L, U):
    """Per-premise normalised grades ``(lower_lo, lower_hi, upper_lo, upper_hi)``."""
    den_l = 1.0 - U + L
    safe = den_l > 0
    lower_hi = np.where(safe, L / np.where(safe, den_l, 1.0), 0.5)
    lower_lo = np.where(safe, (1.0 - U) / np.where(safe, den_l, 1.0), 0.5)
    den_u = 1.0 - L + U  # >= 1
    return lower_lo, lower_hi, (1.0 - L) / den_u, U / den_u


def _kron_rules(lo, hi) -> np.ndarray:
    """Rule products ``prod_j g_j^{sigma_i(j)}`` with ``z_1`` the most significant bit."""
    lead = lo.shape[:-1]
    p = lo.shape[-1]
    lo = lo.reshape(-1, p)
    hi = hi.reshape(-1, p)
    h = np.ones((lo.shape[0], 1))
    for j in range(p):
        h = _times_premise(h, lo[:, j], hi[:, j])
    return h.reshape(lead + (2**p,))


def _ratio_infima(p: IT2Premise) -> dict:
    """One-dimensional infima of normalised IT2 grade / plant grade over ``[a_min, b_max]``."""
    keys = ("lower_lo", "lower_hi", "upper_lo", "upper_hi")
    if p.is_type1:
        return dict.fromkeys(keys, 1.0)
    A, B = p.a_min, p.b_max
    w = B - A
    near = np.logspace(-12, -2, 41)
    z = np.unique(
        np.concatenate(
            [
                np.linspace(A, B, _RATIO_GRID),
                [p.a_max, p.b_min],
                A + w * near,
                B - w * near,
                p.a_max + w * np.concatenate([near, -near]),
                p.b_min + w * np.concatenate([near, -near]),
            ]
        )
    )
    z = z[(z > A) & (z < B)]
    g = p.plant_grade(z)
    L, U = p.lower(z), p.upper(z)
    llo, lhi, ulo, uhi = _normalise(L, U)
    out = {}
    for key, num, den in (
        ("lower_lo", llo, 1.0 - g),
        ("lower_hi", lhi, g),
        ("upper_lo", ulo, 1.0 - g),
        ("upper_hi", uhi, g),
    ):
        ok = den > 0
        val = float(np.min(num[ok] / den[ok])) if ok.any() else 1.0
        out[key] = max(0.0, val * (1.0 - RHO_SAFETY))
    return out
