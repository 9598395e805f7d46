"""Every LMI condition family, stated once (SPEC sections 6 and 7).

The conditions are written in the congruent variables ``X = P^{-1}``, ``M_j = F_j X`` (and, for
the membership-dependent family, slack matrices ``Y_i``)::

    Gamma_ij = He(A_i X - B_i M_j) + 2 alpha X,        He(S) = S + S^T

with ``i`` a rule of the plant and ``j`` a rule of the controller.  `families` builds every block
of a problem as code written against a small algebra (products with constants, sums,
transposes, scalar multiples and ``bmat``), so the *same* statement is evaluated with cvxpy
expressions by the cvxpy back end, with `fuzzypdc.synthesis._affine.Affine` by the direct conic
back end, and with numpy arrays by the certificate.  A block is always stated as ``<= 0``
(blocks required ``>= 0`` are negated); strict ones are imposed as ``<= -margin I``.

Families
--------
Perfect premise matching (controller and plant share the grades), for each group ``g`` of plant
rules ``p_0..p_{r_c-1}`` (one group, ``p_k = k``, for an ordinary design; several for a
reduced-rule controller, `fuzzypdc.synthesis.reduced`):

- Tanaka-Wang [1]_: ``Gamma_{p_k k} < 0``, ``Gamma_{p_k j} + Gamma_{p_j k} <= 0`` (k < j).
- Tuan et al. [2]_: ``Gamma_{p_k k} < 0``,
  ``(2/(r-1)) Gamma_{p_k k} + Gamma_{p_k j} + Gamma_{p_j k} < 0`` (k != j).
- all-pairs (any controller grades, SPEC section 7): ``Gamma_{p_k j} < 0`` for all k, j.
- Liu-Zhang [5]_ (slack matrices ``Z_kj``, `Conditions.slack_variables`):
  ``Gamma_{p_k k} - Z_kk < 0``, ``Gamma_{p_k j} + Gamma_{p_j k} - Z_kj - Z_kj' <= 0`` (k < j),
  ``[Z_kj] < 0`` (``r n x r n``, ``Z_jk = Z_kj'``); contains Tanaka-Wang (`_liu_zhang`).
- Polya of degree ``d`` (Sala and Arino [6]_): every coefficient of
  ``(sum h)^d sum_kj h_k h_j Gamma_{p_k j}`` negative (`_polya`); ``d = 0`` is Tanaka-Wang,
  and the feasible set grows with ``d``.

Imperfect matching with known lower bounds ``k_j >= rho_j w_j`` (membership-dependent, after Lam
and Narimani [4]_; the theorem and its proof are in `fuzzypdc.synthesis.it2`):
``Gamma_ij - Y_i < 0`` for all i, j, and the pairs of ``T_ij = rho_j Gamma_ij + (1 - rho_j) Y_i``
under Tanaka-Wang's or Tuan's relaxation.

Independent matching (the controller's grades are unrelated to the plant's, any convex
combination of the ``r_c`` controller gains may meet any convex combination of the
``r_plant`` plant vertices): ``Gamma_ij < 0`` for every plant rule i and controller rule j.
The closed loop ``sum_i sum_j h_i k_j (A_i - B_i F_j)`` is a convex combination of the
``A_i - B_i F_j``, so ``sum_ij h_i k_j Gamma_ij < 0`` follows; ``r_c`` may differ from
``r_plant`` (a gain schedule interpolated in time, the gains of another design).

Fixed gains (`Conditions.gains`, analysis of a given controller): ``M_j`` is not a decision
variable but the affine expression ``F_j X`` in every algebra, so every family above checks the
given controller unchanged.  With ``X = P^{-1}``, ``He((A_i - B_i F_j) X) + 2 alpha X < 0`` is
congruent (by ``P``) to ``(A_i - B_i F_j)' P + P (A_i - B_i F_j) + 2 alpha P < 0``: the exact
common-quadratic analysis of the given gains.

Options that combine with any of them: the guaranteed cost ``J = int e'Qe + u'Ru dt`` (each
``Gamma`` block gains ``X Q X + M' R M`` terms, written as a Schur complement, or solved
through the lift ``V >= X Q X``, ``W_k >= M_k' R M_k`` with option ``cost_lift``), the ellipsoid
``{e' P e <= 1}`` through ``e0`` (``[[1, e0'], [e0, X]] >= 0``), the input bound ``||u|| <= mu``
on it (``[[X, M_k'], [M_k, mu^2 I]] >= 0``), a box containing it (``X_kk <= b_k^2``), and pole
regions of the local loops (Chilali and Gahinet [3]_), and the gain bound
``||F_j||_2 <= kappa`` (``max_gain``).

The gain bound is *checked* directly, ``F_j' F_j - kappa^2 I <= 0`` from the ``F`` the
certificate is given (the certificate's algebra knows ``F``; family ``"gain-bound"``), so a
certified design satisfies it whatever was imposed.  It is *imposed* on free gains through a
sufficient LMI pair with a scalar ``tau`` (a decision variable)::

    [[kappa^2 tau I, M_j], [M_j', X]] >= 0   (<=>  F_j' F_j <= kappa^2 tau P)
    X >= tau I                               (<=>  P <= I / tau)

which together give ``F_j' F_j <= kappa^2 I``.  The rule for inhomogeneous problems: the
normalisation ``X >= I`` is only without loss of generality when every condition is invariant
under ``(X, M) -> c (X, M)``; with ``e0`` (ellipsoid, input bound, region box) or a cost it
is not (``X >= I`` with ``X_kk <= b_k^2`` would force ``b_k >= 1``), so the bound must not rest
on it.  ``tau`` scales with ``(X, M)`` and keeps the pair homogeneous of degree one, so it
restricts nothing the other conditions need (``tau = 1`` with ``X >= I`` is the textbook form
for a homogeneous problem, which ``tau`` contains).  In a scaled state ``e = D e~``
(`Conditions.scale`) the pair is restated: the first block is congruence-invariant, the second
becomes ``X~ >= tau D^-2``.  With fixed gains nothing is imposed (no variable enters it).

Not certified, only imposed: the normalisation of ``X`` (``X >= I`` when every condition is
homogeneous, else ``X >= margin I``; the certificate checks ``P > 0`` instead) and the cost
epigraph ``[[gamma, e0'], [e0, X]] >= 0`` (the certificate computes ``e0' P e0`` directly).

The normalisation a paper states, ``lo I <= X <= hi I`` (option ``x_bounds``, e.g.
``(1e-3, 1e3)``), is a family like any other (``"x-bounds"``: ``lo I - X <= 0`` and
``X - hi I <= 0``), checked by the certificate on ``X = P^{-1}``, and it replaces the default
normalisation.  It is imposed with the relative room `X_BOUNDS_ROOM` (``lo (1 + room) I <= X <=
hi (1 - room) I``) so that a solver's point, accurate to its tolerance, meets the exact bounds
the certificate checks.  In a scaled state ``e = D e~`` (``X = D X~ D``) it is restated as
``lo D^-2 <= X~ <= hi D^-2``.  The upper bound is what makes it matter: it caps the condition
number of ``X`` at ``hi / lo``, so a largest decay rate computed with it can be smaller than
without (where ``X`` is free to grow).

References
----------
.. [1] K. Tanaka and H. O. Wang, *Fuzzy Control Systems Design and Analysis*, Wiley, 2001.
.. [2] H. D. Tuan, P. Apkarian, T. Narikiyo and Y. Yamamoto, "Parameterized linear matrix
   inequality techniques in fuzzy control system design", IEEE TFS 9(2), 2001.
.. [3] M. Chilali and P. Gahinet, "H-infinity design with pole placement constraints: an LMI
   approach", IEEE TAC 41(3), 1996.
.. [4] H. K. Lam and M. Narimani, "Stability analysis and performance design for
   fuzzy-model-based control system under imperfect premise matching", IEEE TFS 17(4), 2009.
.. [5] X. Liu and Q. Zhang, "New approaches to H-infinity controller designs based on fuzzy
   observers for T-S fuzzy systems via LMI", Automatica 39(9), 2003 (the same slack
   structure as E. Kim and H. Lee, "New approaches to relaxed quadratic stability condition of
   fuzzy control systems", IEEE TFS 8(5), 2000, and C.-H. Fang, Y.-S. Liu, S.-W. Kau, L. Hong
   and C.-H. Lee, "A new LMI-based approach to relaxed quadratic stabilization of T-S fuzzy
   control systems", IEEE TFS 14(3), 2006).
.. [6] A. Sala and C. Arino, "Asymptotically necessary and sufficient conditions for stability
   and performance in fuzzy control: Applications of Polya's theorem", Fuzzy Sets and Systems
   158(24), 2007.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from itertools import combinations_with_replacement

import numpy as np

from fuzzypdc.errors import InvalidInputError
from fuzzypdc.synthesis.options import (
    POLYA_MAX_BLOCKS,
    Cone,
    Disc,
    Strip,
    SynthesisOptions,
    polya_block_count,
)

__all__ = [
    "Conditions",
    "Family",
    "SlackVariable",
    "Variables",
    "families",
    "initial_level",
    "MATCHINGS",
    "X_BOUNDS_ROOM",
]

#: Relative room of the imposed ``x_bounds``: ``lo (1 + room) I <= X <= hi (1 - room) I`` is
#: imposed, ``lo I <= X <= hi I`` certified.
X_BOUNDS_ROOM = 1e-6

#: Premise matching of a problem: the controller's grades are the plant's ("perfect"), or only
#: bounded below by them (``k_j >= rho_j w_j``, "membership-dependent"), or unrelated to them
#: ("independent": every plant rule meets every controller rule).
MATCHINGS = ("perfect", "membership-dependent", "independent")


@dataclass(frozen=True, eq=False)
class Conditions:
    """What must hold: the options, and how controller rules meet plant rules.

    Parameters
    ----------
    options : SynthesisOptions
        ``options.n_rules`` is the number of *controller* rules ``r_c``.
    n_plant_rules : int
        Rules of the plant model (vertex matrices ``A_i, B_i``).
    groups : array_like of int, shape (L, r_c), optional
        Plant rule ``groups[l, k]`` meets controller rule ``k`` in group ``l``; default one
        group ``[0, 1, ..., r - 1]`` (plant and controller share their rules).
    matching : {"perfect", "membership-dependent", "independent"}
        ``"independent"``: ``Gamma_ij < 0`` for every plant rule ``i < n_plant_rules`` and
        controller rule ``j < r_c`` (no groups).
    rho : array_like, shape (r,), optional
        Lower bounds ``k_j >= rho_j w_j`` (membership-dependent only).
    gains : array_like, shape (r_c, m, n), optional
        Fixed controller gains in the statement's coordinates: then ``M_j = F_j X`` is an
        expression, not a variable, and the problem is the analysis of this controller.
    scale : array_like, shape (n,), optional
        The statement is written in the scaled state ``e = D e~``, ``D = diag(scale)`` (set by
        the protocol; only the gain bound's ``X >= tau I`` needs it, every other option is
        restated through its values).
    """

    options: SynthesisOptions
    n_plant_rules: int | None = None
    groups: np.ndarray | None = None
    matching: str = "perfect"
    rho: np.ndarray | None = None
    gains: np.ndarray | None = None
    scale: np.ndarray | None = None

    def __post_init__(self) -> None:
        o = self.options
        r_c = o.n_rules
        n_plant = r_c if self.n_plant_rules is None else int(self.n_plant_rules)
        groups = (
            np.arange(r_c)[None, :]
            if self.groups is None
            else np.asarray(self.groups, dtype=int).reshape(-1, r_c)
        )
        if self.matching == "independent" and (
            groups.shape[0] != 1 or np.any(groups[0] != np.arange(r_c))
        ):
            raise InvalidInputError(
                "groups: the independent matching meets every plant rule with every controller "
                "rule; it takes no groups"
            )
        if self.matching != "independent" and self.groups is None and n_plant < r_c:
            raise InvalidInputError(
                f"n_plant_rules: {n_plant} plant rules cannot share the grades of {r_c} "
                "controller rules; use matching='independent'"
            )
        if self.matching != "independent" and (groups.min() < 0 or groups.max() >= n_plant):
            raise InvalidInputError(
                f"groups: expected plant rule indices in [0, {n_plant}) but found "
                f"[{groups.min()}, {groups.max()}]"
            )
        if self.matching not in MATCHINGS:
            raise InvalidInputError(
                f"matching: expected one of {', '.join(MATCHINGS)} but found {self.matching!r}"
            )
        gains = None
        if self.gains is not None:
            gains = np.array(self.gains, dtype=float)
            if gains.shape != (r_c, o.n_inputs, o.n_states):
                raise InvalidInputError(
                    f"gains: expected shape {(r_c, o.n_inputs, o.n_states)} (r_c, m, n) but "
                    f"found {gains.shape}"
                )
            if not np.all(np.isfinite(gains)):
                raise InvalidInputError("gains: expected finite numbers but found NaN or inf")
        scale = None if self.scale is None else np.array(self.scale, dtype=float).reshape(-1)
        rho = None
        if self.matching == "membership-dependent":
            if n_plant != r_c or groups.shape[0] != 1 or np.any(groups[0] != np.arange(r_c)):
                raise InvalidInputError(
                    "matching: the membership-dependent family needs the plant's own rules "
                    "(no reduced-rule groups)"
                )
            if o.conditions == "all-pairs":
                raise InvalidInputError(
                    "conditions: the membership-dependent family takes the pair relaxation "
                    "'tanaka-wang' or 'tuan'; all-pairs is its rho = 0 special case"
                )
            if o.conditions not in ("tanaka-wang", "tuan"):
                raise InvalidInputError(
                    "conditions: the membership-dependent family takes the pair relaxation "
                    f"'tanaka-wang' or 'tuan' but found {o.conditions!r}; liu-zhang and polya "
                    "are stated for perfect matching only"
                )
            rho = np.asarray(self.rho, dtype=float).reshape(r_c)
            if not np.all(np.isfinite(rho)) or np.any(rho < 0) or np.any(rho > 1):
                raise InvalidInputError(f"rho: expected numbers in [0, 1] but found {rho}")
        elif self.rho is not None:
            raise InvalidInputError("rho: only the membership-dependent family uses rho")
        if o.conditions == "polya":
            count = groups.shape[0] * polya_block_count(r_c, o.polya_degree)
            if count > POLYA_MAX_BLOCKS:
                raise InvalidInputError(
                    f"polya_degree: {groups.shape[0]} groups of plant rules with degree "
                    f"{o.polya_degree} give {count} coefficient blocks, more than the limit "
                    f"{POLYA_MAX_BLOCKS}; try a smaller polya_degree or conditions='liu-zhang'"
                )
        object.__setattr__(self, "n_plant_rules", n_plant)
        object.__setattr__(self, "groups", groups)
        object.__setattr__(self, "rho", rho)
        object.__setattr__(self, "gains", gains)
        object.__setattr__(self, "scale", scale)

    @property
    def n_groups(self) -> int:
        """``L``, the number of groups of plant rules."""
        return int(self.groups.shape[0])

    @property
    def uses_slack(self) -> bool:
        """True when the family has slack variables ``Y_i`` (membership-dependent)."""
        return self.matching == "membership-dependent"

    @property
    def fixed_gains(self) -> bool:
        """True when the gains are given (analysis) rather than decision variables."""
        return self.gains is not None

    @property
    def free_gain_bound(self) -> bool:
        """True when the gain bound is imposed on free gains (the back ends need ``tau``)."""
        return self.options.max_gain is not None and self.gains is None

    def slack_variables(self) -> tuple[SlackVariable, ...]:
        """Decision variables of the family beside ``X``, ``M`` (and the cost bound).

        ``Y`` ``(r, n, n)`` symmetric for the membership-dependent family; ``Z`` for
        Liu-Zhang, one ``(n, n)`` per pair ``k <= j`` of each group (`lz_pairs`), symmetric on
        the diagonal.  Every slack matrix is a quadratic form of the state: the scaled state
        ``e = D e~`` maps it as ``D Z~ D``, like ``X``.
        """
        n = self.options.n_states
        if self.matching == "membership-dependent":
            return (SlackVariable("Y", (True,) * self.n_plant_rules, n),)
        if self.options.conditions == "liu-zhang" and self.matching == "perfect":
            pairs = lz_pairs(self.options.n_rules)
            return (SlackVariable("Z", tuple(k == j for k, j in pairs) * self.n_groups, n),)
        return ()

    def with_options(self, options: SynthesisOptions) -> Conditions:
        """The same structure (and gains, scale) with other options."""
        return Conditions(
            options,
            self.n_plant_rules,
            self.groups,
            self.matching,
            self.rho,
            self.gains,
            self.scale,
        )

    def with_scale(self, D: np.ndarray, options: SynthesisOptions) -> Conditions:
        """The statement in the scaled state ``e = D e~`` (gains ``F~ = F D``)."""
        gains = None if self.gains is None else self.gains * D[None, None, :]
        return Conditions(
            options, self.n_plant_rules, self.groups, self.matching, self.rho, gains, D
        )

    # -- the statement the back ends solve (`fuzzypdc.synthesis._backends`) ------------------

    @property
    def objective(self) -> str | None:
        """The minimised variable: ``"gamma"`` (cost bound or gain distances) or None."""
        return "gamma" if _objective_size(self.options) else None

    def model_shapes(self) -> tuple[int, int, int]:
        """``(r_plant, n, m)`` of the vertex matrices the blocks take."""
        o = self.options
        return self.n_plant_rules, o.n_states, o.n_inputs

    def declare(self, add) -> Variables:
        """Declare ``X``, ``M_j`` (free gains), the slack variables, ``gamma`` and ``tau``
        through ``add(name, shape, symmetric=False)``, in this order."""
        o = self.options
        r, n, m = o.n_rules, o.n_states, o.n_inputs
        X = add("X", (n, n), symmetric=True)
        # fixed gains: M_j = F_j X is an expression of X (`families` builds it), no variable
        M = None if self.fixed_gains else [add(f"M_{j}", (m, n)) for j in range(r)]
        slack = {
            sv.name: [
                add(f"{sv.name}_{k}", (sv.n, sv.n), symmetric=sym)
                for k, sym in enumerate(sv.symmetric)
            ]
            for sv in self.slack_variables()
        }
        size = _objective_size(o)
        gamma = add("gamma", (size, 1)) if size else None
        tau = add("tau", (1, 1)) if self.free_gain_bound else None
        lift = None
        if o.objective == "guaranteed-cost" and o.cost_lift:
            # the cost's quadratic terms as variables (`families`: the cost lift)
            lift = {
                "W": [add(f"W_{k}", (n, n), symmetric=True) for k in range(r)],
                "V": add("V", (n, n), symmetric=True),
            }
        return Variables(X, M, slack.get("Y"), gamma, tau, slack=slack, lift=lift)

    def blocks(self, v: Variables, A, B, alpha, bmat) -> list[Family]:
        """Every family imposed (`families` with ``imposed=True``)."""
        return families(self, A, B, v, alpha, bmat, imposed=True)

    def point(self, values: dict) -> dict:
        """``X``, ``M (r, m, n)``, ``Y``, ``gamma`` (summed) and ``slack`` (each
        ``(count, n, n)``, or None) from the values by name."""
        X = values["X"]
        X = 0.5 * (X + X.T)
        r = self.options.n_rules
        M = self.gains @ X if self.fixed_gains else np.stack([values[f"M_{j}"] for j in range(r)])
        slack = {
            sv.name: np.stack([values[f"{sv.name}_{k}"] for k in range(sv.count)])
            for sv in self.slack_variables()
        }
        gamma = None if "gamma" not in values else float(np.sum(values["gamma"]))
        return {"X": X, "M": M, "Y": slack.get("Y"), "gamma": gamma, "slack": slack or None}

    def name(self) -> str:
        """Short name of the family, e.g. ``"tanaka-wang"``, ``"membership-dependent/tuan"``."""
        base = self.options.conditions
        if base == "polya":
            base = f"polya(d={self.options.polya_degree})"
        if self.matching == "membership-dependent":
            base = f"membership-dependent/{base}"
        if self.matching == "independent":
            base = "independent"
        if self.n_groups > 1:
            base = f"{base} over {self.n_groups} plant groups"
        if self.gains is not None:
            base = f"{base}, fixed gains"
        return base


@dataclass(frozen=True)
class SlackVariable:
    """A family's own decision variables: ``len(symmetric)`` matrices ``(n, n)`` named ``name``.

    The back ends declare them (``name_k``), the answer carries their values as an array
    ``(len(symmetric), n, n)`` under ``name``, and the certificate re-evaluates the same blocks.
    """

    name: str
    symmetric: tuple[bool, ...]
    n: int

    @property
    def count(self) -> int:
        """Number of matrices."""
        return len(self.symmetric)


def lz_pairs(r: int) -> list[tuple[int, int]]:
    """Rule pairs ``(k, j)``, ``k <= j``, of the Liu-Zhang slack ``Z``, in storage order."""
    return [(k, j) for k in range(r) for j in range(k, r)]


@dataclass(frozen=True)
class Variables:
    """The decision variables in one algebra (numpy arrays, cvxpy or `Affine` expressions).

    ``X (n, n)``, ``M`` a sequence of ``(m, n)``, one per controller rule (None for fixed gains:
    then ``M_j = F_j X`` from `Conditions.gains`), ``Y`` a sequence of ``(n, n)`` per plant rule
    or None, ``gamma`` a ``(1, 1)`` cost bound or None, ``tau`` the ``(1, 1)`` scalar of the
    imposed gain bound or None, ``F`` the numeric gains ``(r_c, m, n)`` (the certificate's
    algebra only: it checks the gain bound on them directly), ``slack`` the family's own
    variables by name (`Conditions.slack_variables`), each a sequence of ``(n, n)``; ``lift``
    the cost lift (``{"W": [W_k (n, n) per controller rule], "V": (n, n)}``, option
    ``cost_lift``; `families`), None for the Schur statement of the cost (the certificate's
    algebra always).
    """

    X: object
    M: Sequence | None
    Y: Sequence | None = None
    gamma: object = None
    tau: object = None
    F: object = None
    slack: dict | None = None
    lift: dict | None = None


@dataclass(frozen=True)
class Family:
    """One condition family: blocks ``<= 0`` with their rule indices.

    Attributes
    ----------
    name : str
    strict : bool
        ``< 0`` (True) or ``<= 0``.
    blocks : list of (tuple of int, block)
    layout : str
        Leading row segments of each block for the certificate's balancing congruence: ``"x"``
        is ``n`` state rows, ``"1"`` one row; the rest are left as they are.
    checked : bool
        False for what is imposed but not certified (normalisation, cost epigraph).
    tightened : bool
        Imposed as ``<= -margin I`` (True) or ``<= 0``.
    """

    name: str
    strict: bool
    blocks: list
    layout: str = "x"
    checked: bool = True
    tightened: bool = True


def families(
    c: Conditions, A, B, v: Variables, alpha, bmat: Callable, *, imposed: bool = False
) -> list[Family]:
    """Every condition family of ``c`` as blocks ``<= 0`` in the algebra of ``v``.

    Parameters
    ----------
    c : Conditions
    A, B : indexable by plant rule
        ``A[i]`` of shape (n, n), ``B[i]`` of shape (n, m) (arrays or cvxpy parameters).
    v : Variables
    alpha : float or cvxpy parameter  [1/s]
        Decay rate.
    bmat : callable
        Block-matrix constructor of the algebra (``np.block``, ``cvxpy.bmat``,
        `fuzzypdc.synthesis._affine.bmat`).
    imposed : bool
        Also return what is imposed but not certified (the back ends ask for it).
    """
    o = c.options
    n, m, r_c = o.n_states, o.n_inputs, o.n_rules
    X = v.X
    M = [c.gains[j] @ X for j in range(r_c)] if v.M is None else list(v.M)
    cost = o.objective == "guaranteed-cost"
    AX: dict = {}
    G: dict = {}
    Gam: dict = {}
    aX = 2 * alpha * X
    Qh, Rh = (_sqrtm_psd(o.Q), _sqrtm_psd(o.R)) if cost else (None, None)
    if cost and v.lift is not None:
        W, V = list(v.lift["W"]), v.lift["V"]

    def local(i: int, j: int):
        """``A_i X - B_i M_j``."""
        if (i, j) not in G:
            if i not in AX:
                AX[i] = A[i] @ X
            G[i, j] = AX[i] - B[i] @ M[j]
        return G[i, j]

    def gamma(i: int, j: int):
        if (i, j) not in Gam:
            S = local(i, j)
            Gam[i, j] = S + S.T + aX
        return Gam[i, j]

    def with_cost(sym, cx: float, terms):
        """``sym + cx X Q X + sum_k c_k M_k' R M_k <= 0``: as a Schur complement, or through
        the lift ``V >= X Q X``, ``W_k >= M_k' R M_k`` when the algebra carries it
        (``sym + cx V + sum_k c_k W_k``, ``n x n``; `_cost_lift`)."""
        if not cost:
            return sym
        if v.lift is not None:
            out = sym + cx * V
            for ck, k in terms:
                out = out + ck * W[k]
            return out
        # every column is kept, a zero weight included (sqrt(0) G = 0 beside -I), so that the
        # blocks of one family have one size whatever the weights (rho_j = 0 in IT2)
        cols = [(cx, Qh @ X)] + [(ck, Rh @ M[k]) for ck, k in terms]
        rows = [[sym] + [np.sqrt(ck) * Gk.T for ck, Gk in cols]]
        for a, (_, Ga) in enumerate(cols):
            row = [np.sqrt(cols[a][0]) * Ga]
            for b, (_, Gb) in enumerate(cols):
                k_a, k_b = Ga.shape[0], Gb.shape[0]
                row.append(-np.eye(k_a) if a == b else np.zeros((k_a, k_b)))
            rows.append(row)
        return bmat(rows)

    fams: list[Family] = []
    if c.matching == "membership-dependent":
        fams += _membership_dependent(c, v, gamma, with_cost)
    elif c.matching == "independent":
        blocks = [
            ((i, j), with_cost(gamma(i, j), 1.0, [(1.0, j)]))
            for i in range(c.n_plant_rules)
            for j in range(r_c)
        ]
        fams.append(Family("Gamma_ij" if not cost else "cost_ij", True, blocks))
    elif o.conditions == "liu-zhang":
        fams += _liu_zhang(c, v, gamma, with_cost, bmat)
    elif o.conditions == "polya":
        fams += _polya(c, gamma, with_cost)
    else:
        fams += _perfect_matching(c, gamma, with_cost)
    if o.input_bound is not None or o.region_box is not None:
        fams += _initial_set_families(o, X, bmat)
    if o.input_bound is not None:
        mu2 = o.input_bound**2 * np.eye(m)
        fams.append(
            Family(
                "input-bound",
                False,
                [((k,), -bmat([[X, M[k].T], [M[k], mu2]])) for k in range(r_c)],
            )
        )
    if o.region_box is not None:
        E = np.eye(n)
        fams.append(
            Family(
                "region-box",
                False,
                [
                    (
                        (k,),
                        E[k : k + 1] @ X @ E[k : k + 1].T - o.region_box[k] ** 2 * np.ones((1, 1)),
                    )
                    for k in range(n)
                ],
                layout="",
            )
        )
    if c.matching == "independent":
        loops = [(i, k) for i in range(c.n_plant_rules) for k in range(r_c)]
    else:
        loops = list(dict.fromkeys((int(g[k]), k) for g in c.groups for k in range(r_c)))
    for reg in o.pole_region:
        fams.append(_region_family(reg, loops, X, local, bmat))
    if o.max_gain is not None and v.F is not None:
        # checked directly on the numeric gains (the certificate's algebra)
        k2 = o.max_gain**2 * np.eye(n)
        Fn = np.asarray(v.F, dtype=float)
        fams.append(
            Family(
                "gain-bound",
                False,
                [((k,), Fn[k].T @ Fn[k] - k2) for k in range(r_c)],
                layout="",
            )
        )
    if o.x_bounds is not None:
        fams.append(_x_bounds_family(o.x_bounds, X, c.scale, imposed))
    if imposed and o.x_bounds is None:
        lower = np.eye(n) if o.homogeneous else o.margin * np.eye(n)
        fams.append(
            Family("normalisation", False, [((), lower - X)], checked=False, tightened=False)
        )
    if imposed:
        if c.free_gain_bound and v.tau is not None:
            Em, En = np.eye(m), np.eye(n)
            k2 = o.max_gain**2
            tau_m = sum(k2 * (Em[:, a : a + 1] @ v.tau @ Em[a : a + 1, :]) for a in range(m))
            floor = En if c.scale is None else np.diag(1.0 / np.asarray(c.scale) ** 2)
            tau_n = sum(
                floor[:, a : a + 1] @ v.tau @ En[a : a + 1, :] for a in range(n)
            )  # tau times the floor (diagonal), in the algebra
            fams.append(
                Family(
                    "gain-bound-lmi",
                    False,
                    [((k,), -bmat([[tau_m, M[k]], [M[k].T, X]])) for k in range(r_c)],
                    layout="",
                    checked=False,
                )
            )
            fams.append(Family("gain-floor", False, [((), tau_n - X)], checked=False))
        if cost and v.gamma is not None:
            fams += _cost_epigraph(o, X, v.gamma, bmat)
        if cost and v.lift is not None:
            fams += _cost_lift(X, M, W, V, Qh, Rh, bmat)
        if o.objective == "closest-gains" and v.gamma is not None:
            fams.append(_gain_distance_epigraph(o, X, M, v.gamma, bmat))
    return fams


def _x_bounds_family(bounds, X, scale, imposed: bool) -> Family:
    """``lo I - X <= 0`` (index 0) and ``X - hi I <= 0`` (index 1), the option ``x_bounds``.

    In the scaled state ``e = D e~`` (``X = D X~ D``) the identity becomes ``D^-2``; imposed
    with the relative room `X_BOUNDS_ROOM`, checked exactly.
    """
    lo, hi = bounds
    if imposed:
        lo, hi = lo * (1.0 + X_BOUNDS_ROOM), hi * (1.0 - X_BOUNDS_ROOM)
    n = X.shape[0]
    eye = np.eye(n) if scale is None else np.diag(1.0 / np.asarray(scale, dtype=float) ** 2)
    return Family("x-bounds", False, [((0,), lo * eye - X), ((1,), X - hi * eye)], tightened=False)


def _objective_size(o) -> int:
    """Entries of the minimised variable ``gamma``: 1 for the guaranteed cost (the bound), one
    per controller rule for ``"closest-gains"`` (the distances), 0 for feasibility."""
    if o.objective == "guaranteed-cost":
        return 1
    if o.objective == "closest-gains":
        return o.n_rules
    return 0


def initial_level(options: SynthesisOptions, P: np.ndarray) -> float | None:
    """``max e0' P e0`` over the initial set of ``options`` (None without one).

    The set is the convex hull of the points ``e0`` joined with the ellipsoid
    ``{E w : ||w|| <= 1}`` of ``e0_ellipsoid``; ``e' P e`` is convex, so its maximum over the
    hull is at a point, and over the ellipsoid it is ``lambda_max(E' P E)``.  For one point this
    is ``e0' P e0`` (the guaranteed-cost bound, or the level of ``e0`` in ``{e' P e <= 1}``).
    """
    o = options
    if o.e0 is None and o.e0_ellipsoid is None:
        return None
    values = []
    if o.e0 is not None:
        if o.e0.ndim == 1:
            values.append(float(o.e0 @ P @ o.e0))
        else:
            values.append(max(float(v @ P @ v) for v in o.e0))
    if o.e0_ellipsoid is not None:
        E = o.e0_ellipsoid
        values.append(float(np.linalg.eigvalsh(0.5 * (E.T @ P @ E + (E.T @ P @ E).T))[-1]))
    return max(values)


def _points(o: SynthesisOptions) -> list[np.ndarray]:
    """The initial points as columns ``(n, 1)``; one point keeps the single-point statement."""
    if o.e0 is None:
        return []
    if o.e0.ndim == 1:
        return [o.e0.reshape(-1, 1)]
    return [p.reshape(-1, 1) for p in o.e0]


def _initial_set_families(o: SynthesisOptions, X, bmat) -> list[Family]:
    """The level set ``{e' P e <= 1}`` contains the initial set: ``[[1, v'], [v, X]] >= 0`` per
    point ``v`` and ``[[I, E'], [E, X]] >= 0`` (i.e. ``E' P E <= I``) for the ellipsoid."""
    fams = []
    pts = _points(o)
    if pts:
        if o.e0.ndim == 1:
            blocks = [((), -bmat([[np.ones((1, 1)), pts[0].T], [pts[0], X]]))]
        else:
            blocks = [((k,), -bmat([[np.ones((1, 1)), p.T], [p, X]])) for k, p in enumerate(pts)]
        fams.append(Family("e0-in-ellipsoid", False, blocks, layout="1x"))
    if o.e0_ellipsoid is not None:
        E = o.e0_ellipsoid
        p = E.shape[1]
        fams.append(
            Family(
                "e0-ellipsoid-in-ellipsoid",
                False,
                [((), -bmat([[np.eye(p), E.T], [E, X]]))],
                layout="1" * p + "x",
            )
        )
    return fams


def _cost_epigraph(o: SynthesisOptions, X, gamma, bmat) -> list[Family]:
    """``gamma >= e' P e`` on the initial set: ``[[gamma, v'], [v, X]] >= 0`` per point, and
    ``[[gamma I, E'], [E, X]] >= 0`` (``E' P E <= gamma I``) for the ellipsoid; imposed only (the
    certificate computes the bound directly, `initial_level`)."""
    fams = []
    pts = _points(o)
    if pts:
        if o.e0.ndim == 1:
            blocks = [((), -bmat([[gamma, pts[0].T], [pts[0], X]]))]
        else:
            blocks = [((k,), -bmat([[gamma, p.T], [p, X]])) for k, p in enumerate(pts)]
        fams.append(
            Family("cost-epigraph", False, blocks, layout="1x", checked=False, tightened=False)
        )
    if o.e0_ellipsoid is not None:
        E = o.e0_ellipsoid
        p = E.shape[1]
        fams.append(
            Family(
                "cost-epigraph-ellipsoid",
                False,
                [((), -bmat([[_times_identity(gamma, p), E.T], [E, X]]))],
                layout="1" * p + "x",
                checked=False,
                tightened=False,
            )
        )
    return fams


def _cost_lift(X, M, W, V, Qh, Rh, bmat) -> list[Family]:
    """``W_k >= M_k' R M_k`` and ``V >= X Q X`` as ``[[W_k, M_k' R^1/2], [R^1/2 M_k, I]] >= 0``
    and ``[[V, X Q^1/2], [Q^1/2 X, I]] >= 0`` (``Qh``, ``Rh``: the symmetric square roots);
    imposed only.

    Every cost block is monotone in ``W`` and ``V`` with non-negative weights, so a point that
    meets the lifted blocks meets them at the least lift ``W_k = M_k' R M_k``, ``V = X Q X``,
    where a lifted block is the Schur complement of the Schur block the certificate checks
    (``S + G' G <= 0`` against ``[[S, G'], [G, -I]] <= 0``): the lift changes the size of the
    blocks the solver sees (``n x n`` instead of ``n + n + (number of gains) m``), not the set
    of feasible ``(X, M)`` (SPEC section 6; docs/theory.md section 4).
    """
    n, m = Qh.shape[0], Rh.shape[0]
    w_blocks = [((k,), -bmat([[W[k], M[k].T @ Rh], [Rh @ M[k], np.eye(m)]])) for k in range(len(W))]
    v_block = [((), -bmat([[V, X @ Qh], [Qh @ X, np.eye(n)]]))]
    return [
        Family("cost-lift-W", False, w_blocks, checked=False, tightened=False),
        Family("cost-lift-V", False, v_block, checked=False, tightened=False),
    ]


def _gain_distance_epigraph(o: SynthesisOptions, X, M, t, bmat) -> Family:
    """``t_j >= ||(M_j - K_j X) diag(w)||_F`` as ``[[t_j I, v_j], [v_j', t_j]] >= 0`` (a
    second-order cone), ``v_j = vec((M_j - K_j X) diag(w))``; imposed only.

    ``M_j - K_j X = (F_j - K_j) X``: the distance is a convex proxy for ``||F_j - K_j||``
    weighted by ``X``, i.e. by the size of the certified level set in each direction (the
    input difference ``(F_j - K_j) e`` over ``{e' P e <= 1}``), not the gain distance itself.
    """
    n, m, r = o.n_states, o.n_inputs, o.n_rules
    w = np.ones(n) if o.gain_weight is None else o.gain_weight
    Wd = np.diag(w)
    eye_n, eye_m, eye_r = np.eye(n), np.eye(m), np.eye(r)
    blocks = []
    for j in range(r):
        G = (M[j] - o.K_ref[j] @ X) @ Wd
        # vec by columns: v = sum_c (e_c kron I_m) G u_c, with constant selectors only
        v = None
        for c_ in range(n):
            term = np.kron(eye_n[:, c_ : c_ + 1], eye_m) @ G @ eye_n[:, c_ : c_ + 1]
            v = term if v is None else v + term
        tj = eye_r[j : j + 1] @ t
        blocks.append(((j,), -bmat([[_times_identity(tj, m * n), v], [v.T, tj]])))
    return Family("gain-distance-epigraph", False, blocks, layout="", checked=False,
                  tightened=False)  # fmt: skip


def _times_identity(s, k: int):
    """``s I_k`` for a ``(1, 1)`` expression ``s`` of any of the algebras."""
    eye = np.eye(k)
    out = None
    for a in range(k):
        term = eye[:, a : a + 1] @ s @ eye[a : a + 1, :]
        out = term if out is None else out + term
    return out


def _perfect_matching(c: Conditions, gamma, with_cost) -> list[Family]:
    o = c.options
    r = o.n_rules
    cost = o.objective == "guaranteed-cost"
    multi = c.n_groups > 1

    def idx(l, *ks):
        return (l, *ks) if multi else ks

    t = 2.0 / (r - 1) if r > 1 else 0.0
    diag = [
        (idx(l, k), with_cost(gamma(int(g[k]), k), 1.0, [(1.0, k)]))
        for l, g in enumerate(c.groups)
        for k in range(r)
    ]
    fams = [Family("Gamma_ii" if not cost else "cost_ii", True, diag)]
    if r == 1:
        return fams
    if o.conditions == "tanaka-wang":
        blocks = [
            (
                idx(l, k, j),
                with_cost(gamma(int(g[k]), j) + gamma(int(g[j]), k), 2.0, [(1.0, k), (1.0, j)]),
            )
            for l, g in enumerate(c.groups)
            for k in range(r)
            for j in range(k + 1, r)
        ]
        fams.append(Family("Gamma_ij+Gamma_ji" if not cost else "cost_ij", False, blocks))
    elif o.conditions == "tuan":
        blocks = [
            (
                idx(l, k, j),
                with_cost(
                    t * gamma(int(g[k]), k) + gamma(int(g[k]), j) + gamma(int(g[j]), k),
                    t + 2.0,
                    [(t + 1.0, k), (1.0, j)],
                ),
            )
            for l, g in enumerate(c.groups)
            for k in range(r)
            for j in range(r)
            if k != j
        ]
        fams.append(Family("tuan_ij" if not cost else "cost_tuan_ij", True, blocks))
    else:
        blocks = [
            (idx(l, k, j), with_cost(gamma(int(g[k]), j), 1.0, [(1.0, j)]))
            for l, g in enumerate(c.groups)
            for k in range(r)
            for j in range(r)
            if k != j
        ]
        fams.append(Family("Gamma_ij" if not cost else "cost_all_ij", True, blocks))
    return fams


def _membership_dependent(c: Conditions, v: Variables, gamma, with_cost) -> list[Family]:
    o = c.options
    r = o.n_rules
    rho = c.rho
    Y = list(v.Y)
    cost = o.objective == "guaranteed-cost"

    def T(i, j):
        return rho[j] * gamma(i, j) + (1.0 - rho[j]) * Y[i]

    fams = [
        Family(
            "mf_C1" if not cost else "mf_cost_C1",
            True,
            [
                ((i, j), with_cost(gamma(i, j) - Y[i], 1.0, [(1.0, j)]))
                for i in range(r)
                for j in range(r)
            ],
        ),
        Family(
            "mf_T_ii" if not cost else "mf_cost_T_ii",
            True,
            [((i,), with_cost(T(i, i), rho[i], [(rho[i], i)])) for i in range(r)],
        ),
    ]
    if r == 1:
        return fams
    if o.conditions == "tanaka-wang":
        fams.append(
            Family(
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
    else:
        t = 2.0 / (r - 1)
        fams.append(
            Family(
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
    return fams


def _liu_zhang(c: Conditions, v: Variables, gamma, with_cost, bmat) -> list[Family]:
    """Liu and Zhang's slack relaxation [5]_ of ``sum_kj h_k h_j Gamma_{p_k j} < 0``.

    For each group (plant rules ``p_k``), with ``Z_kj`` (``k <= j``) of `lz_pairs`::

        Gamma_{p_k k} - Z_kk < 0,   Gamma_{p_k j} + Gamma_{p_j k} - Z_kj - Z_kj' <= 0  (k < j),
        Z = [[Z_11, Z_12, ...], [Z_12', Z_22, ...], ...] < 0     (r n x r n).

    Why it holds: with ``v = [h_1 e; ...; h_r e]``, ``e' (sum_kj h_k h_j Gamma_kj) e =
    sum_k h_k^2 e' Gamma_kk e + sum_{k<j} h_k h_j e' (Gamma_kj + Gamma_jk) e <=
    sum_k h_k^2 e' Z_kk e + sum_{k<j} h_k h_j e' (Z_kj + Z_kj') e = v' Z v < 0`` for ``e != 0``
    (``h >= 0``, some ``h_k > 0``, so ``v != 0``).  Tanaka-Wang is the case ``Z_kk = Gamma_kk``,
    ``Z_kj = 0``, so every Tanaka-Wang point is feasible here.

    Guaranteed cost: with ``sum_k h_k = 1``, the convex cost terms ``X Q X + sum_k h_k
    M_k' R M_k`` (Jensen bounds ``u' R u`` by the latter) split as ``sum_k h_k^2 (X Q X +
    M_k' R M_k) + sum_{k<j} h_k h_j (2 X Q X + M_k' R M_k + M_j' R M_j)``: the Tanaka-Wang
    shares, added to each ``Gamma - Z`` block as a Schur complement (`with_cost`); the same
    chain then bounds ``V' + e'Qe + u'Ru`` by ``v' Z v < 0``.
    """
    o = c.options
    r = o.n_rules
    cost = o.objective == "guaranteed-cost"
    multi = c.n_groups > 1
    Z = list(v.slack["Z"])
    pairs = lz_pairs(r)
    n_pairs = len(pairs)
    where = {p: q for q, p in enumerate(pairs)}

    def idx(l, *ks):
        return (l, *ks) if multi else ks

    def z(l, k, j):
        return Z[l * n_pairs + where[k, j]]

    diag, off, big = [], [], []
    for l, g in enumerate(c.groups):
        for k in range(r):
            diag.append((idx(l, k), with_cost(gamma(int(g[k]), k) - z(l, k, k), 1.0, [(1.0, k)])))
            for j in range(k + 1, r):
                S = gamma(int(g[k]), j) + gamma(int(g[j]), k) - z(l, k, j) - z(l, k, j).T
                off.append((idx(l, k, j), with_cost(S, 2.0, [(1.0, k), (1.0, j)])))
        rows = [[z(l, k, j) if k <= j else z(l, j, k).T for j in range(r)] for k in range(r)]
        big.append((idx(l), bmat(rows)))
    fams = [Family("lz_Gamma_ii-Z_ii" if not cost else "lz_cost_ii", True, diag)]
    if off:
        fams.append(Family("lz_Gamma_ij+Gamma_ji-Z_ij-Z_ij'" if not cost else "lz_cost_ij",
                           False, off))  # fmt: skip
    fams.append(Family("lz_Z", True, big, layout="x" * r))
    return fams


def polya_multi_indices(r: int, degree: int) -> list[tuple[int, ...]]:
    """The multi-indices ``a``, ``|a| = degree + 2``, as sorted rule tuples (``h^a``)."""
    return list(combinations_with_replacement(range(r), degree + 2))


def _multinomial(counts) -> float:
    """``(sum b)! / prod b_k!``."""
    out = math.factorial(int(sum(counts)))
    for b in counts:
        out //= math.factorial(int(b))
    return float(out)


def _polya(c: Conditions, gamma, with_cost) -> list[Family]:
    """Sala and Arino's Polya relaxation [6]_ of degree ``d`` (``options.polya_degree``).

    For each group, ``(sum_k h_k)^d sum_kj h_k h_j Gamma_{p_k j} = sum_{|a| = d+2} h^a C_a``
    with ``C_a = sum_{(k, j): a - e_k - e_j >= 0} multinomial(d; a - e_k - e_j) Gamma_{p_k j}``
    (ordered pairs).  On the simplex ``(sum h)^d = 1`` and ``h^a >= 0``, so ``C_a <= 0`` for
    every ``a`` and ``C_a < 0`` for the pure ``a = (d + 2) e_k`` (whose ``C_a`` is
    ``Gamma_{p_k k}``; some ``h_k >= 1/r`` so ``h_k^{d+2} > 0``) give the closed-loop
    inequality.  ``d = 0`` is Tanaka-Wang block for block; ``C^{d+1}_a = sum_k C^d_{a - e_k}``,
    so degree ``d + 1`` holds wherever ``d`` does, and Polya's theorem makes the family exact
    as ``d`` grows (for a strict closed-loop inequality).  ``C(r + d + 1, d + 2)`` blocks.

    Guaranteed cost: ``X Q X = (sum h)^{d+2} X Q X`` and ``sum_k h_k M_k' R M_k =
    (sum h)^{d+1} sum_k h_k M_k' R M_k`` expand in the same monomials: ``C_a`` gains
    ``multinomial(d + 2; a) X Q X + sum_{k: a_k >= 1} multinomial(d + 1; a - e_k) M_k' R M_k``
    (a Schur complement, `with_cost`); at ``d = 0`` these are Tanaka-Wang's shares, and the sum
    over ``a`` with weights ``h^a`` is the whole convex cost bound, so each coefficient
    dominating its share gives ``V' + e'Qe + u'Ru < 0``.
    """
    o = c.options
    r, d = o.n_rules, int(o.polya_degree)
    cost = o.objective == "guaranteed-cost"
    multi = c.n_groups > 1
    pure, mixed = [], []
    for l, g in enumerate(c.groups):
        for a_idx in polya_multi_indices(r, d):
            a = np.bincount(np.asarray(a_idx), minlength=r)
            C = None
            for k in np.flatnonzero(a):
                for j in np.flatnonzero(a):
                    b = a.copy()
                    b[k] -= 1
                    b[j] -= 1
                    if b[j] < 0 or b[k] < 0:
                        continue
                    term = _multinomial(b) * gamma(int(g[k]), int(j))
                    C = term if C is None else C + term
            support = np.flatnonzero(a)
            terms = []
            for k in support:
                b = a.copy()
                b[k] -= 1
                terms.append((_multinomial(b), int(k)))
            blk = with_cost(C, _multinomial(a), terms)
            key = ((l,) if multi else ()) + tuple(int(k) for k in a_idx)
            (pure if support.size == 1 else mixed).append((key, blk))
    fams = [Family("polya_pure" if not cost else "polya_cost_pure", True, pure)]
    if mixed:
        fams.append(Family("polya_mixed" if not cost else "polya_cost_mixed", False, mixed))
    return fams


def _region_family(reg, loops, X, local, bmat) -> Family:
    blocks = []
    for i, k in loops:
        W = local(i, k)
        H = W + W.T
        if isinstance(reg, Strip):
            blk = H + 2 * reg.a * X
        elif isinstance(reg, Disc):
            C = reg.q * X + W
            blk = bmat([[-reg.rho * X, C], [C.T, -reg.rho * X]])
        else:
            s, co = np.sin(reg.theta), np.cos(reg.theta)
            D = W - W.T
            blk = bmat([[s * H, co * D], [-co * D, s * H]])
        blocks.append(((i, k) if i != k else (i,), blk))
    return Family(region_name(reg), True, blocks, layout="x" if isinstance(reg, Strip) else "xx")


def region_name(reg) -> str:
    """Family name of a pole region, e.g. ``"strip(a=1)"``."""
    if isinstance(reg, Strip):
        return f"strip(a={reg.a:g})"
    if isinstance(reg, Disc):
        return f"disc(q={reg.q:g}, rho={reg.rho:g})"
    if isinstance(reg, Cone):
        return f"cone(theta={reg.theta:g})"
    raise InvalidInputError(f"pole_region: expected Strip, Disc or Cone but found {reg!r}")


def _sqrtm_psd(W: np.ndarray) -> np.ndarray:
    lam, V = np.linalg.eigh(W)
    S = (V * np.sqrt(np.clip(lam, 0.0, None))) @ V.T
    return 0.5 * (S + S.T)
