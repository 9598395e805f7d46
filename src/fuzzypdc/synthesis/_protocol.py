"""How a verdict is reached: scaling, attempts, certificate, bisection and diagnosis.

The same protocol runs for every front end (`synthesize`, `SynthesisProblem`,
`synthesize_it2`, `robust_reduced_design`) and either back end:

1. The problem is put in a scaled state ``e = D e~`` (`scaling_vector`): it conditions the
   solve without changing the feasible set.
2. The chosen back end solves it at the options' margin.  A returned point (whatever the
   solver said of its accuracy) is mapped back and certified on the *original* model; if it
   passes, the design is certified.  A proof of infeasibility from Clarabel ends the protocol
   with ``"infeasible"``.
3. A point that failed the certificate is retried once with every tightened block at
   `RETRY_MARGIN` times the margin (a cost optimum sits on the boundary, only ``margin`` from
   it).
4. Then the fallback solver (SCS through cvxpy), whose points are certified the same way and
   whose infeasibility proves nothing.
5. Otherwise the verdict is ``"undetermined"``: no gains, and a message with every attempt and
   what to try.

Every solve is fresh (`fuzzypdc.synthesis._backends`), so the verdict of a problem does not
depend on what was solved before.

Given gains met independently with many blocks (a gain table along a path: every plant rule
with every gain, `by_cuts`) go through constraint generation first (`Solver._solve_by_cuts`):
steps 2 to 5 on a subset of the gains, the answer's ``P`` checked on every block, the worst
violated gains added; a proof for a subset is a proof for the whole, a ``P`` that passes the
whole check is certified, and a round that ends undetermined hands the whole problem to the
steps above.

Fixed gains (`Conditions.gains`, `fuzzypdc.synthesis.certify_gains`) run the same protocol; the
design's ``F`` is the given gains exactly (never ``M X^{-1}`` rounded back), and a gain bound
``max_gain`` that the given gains break is decided before any solve: ``"infeasible"``, proven by
the computed norms (no LMI can change a fixed gain).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
import scipy.linalg

from fuzzypdc.synthesis._backends import ConicBackend, CvxpyBackend
from fuzzypdc.synthesis.certificate import at_decay_rate, check
from fuzzypdc.synthesis.conditions import Conditions
from fuzzypdc.synthesis.result import Attempt, Design
from fuzzypdc.synthesis.status import (
    CERTIFIED,
    INFEASIBILITY_PROVEN,
    INFEASIBLE,
    POINT_RETURNED,
    UNDETERMINED,
)

__all__ = [
    "Solver",
    "RETRY_MARGIN",
    "BALANCE_SPREAD",
    "scaling_vector",
    "run_attempts",
    "bisect_decay",
    "Trial",
    "Bisection",
]

#: A point that fails the certificate is solved again with the margin this much larger.
RETRY_MARGIN = 100.0
#: ``scaling="auto"`` without a region box balances the model only when the balancing factors
#: span more than this ratio (a badly scaled model); a well-scaled one is left as it is.
BALANCE_SPREAD = 64.0
_MAX_BISECTIONS = 60


def scaling_vector(options, A: np.ndarray, B: np.ndarray) -> np.ndarray | None:
    """The diagonal ``D`` of the scaled state ``e = D e~`` (None: no scaling).

    ``"auto"``: the region box when one is given (0.2 m beside pi/2 rad leaves ``X_kk`` of very
    different sizes otherwise), else the balancing of ``sum_i |A_i| + |B_i| |B_i|'`` by powers
    of 2 (`scipy.linalg.matrix_balance`) when its factors span more than `BALANCE_SPREAD`.
    """
    s = options.scaling
    if s is None:
        return None
    if isinstance(s, str):
        if options.region_box is not None:
            D = np.asarray(options.region_box, dtype=float)
        else:
            S = np.abs(A).sum(axis=0) + np.abs(B).sum(axis=0) @ np.abs(B).sum(axis=0).T
            if not np.any(S):
                return None
            _, (D, _) = scipy.linalg.matrix_balance(S, permute=False, separate=True)
            if D.max() / D.min() <= BALANCE_SPREAD:
                return None
    else:
        D = np.asarray(s, dtype=float)
    return None if np.allclose(D, 1.0) else D.copy()


#: Constraint generation (`Solver._solve_by_cuts`) for fixed gains met independently with more
#: blocks than this; it starts from `CUT_START` controller rules and adds the `CUT_ADD` worst
#: ones per round, at most `CUT_ROUNDS` rounds.
CUT_MIN_BLOCKS = 1024
CUT_START = 8
CUT_ADD = 16
CUT_ROUNDS = 12


def by_cuts(c: Conditions) -> bool:
    """Whether `Solver.solve` takes ``c`` by constraint generation: given gains met
    independently (every plant rule with every gain, e.g. a gain table along a path) with more
    than `CUT_MIN_BLOCKS` blocks, and no family that couples the gains (the gain bound is
    decided before any solve)."""
    o = c.options
    return (
        c.fixed_gains
        and c.matching == "independent"
        and c.n_plant_rules * o.n_rules > CUT_MIN_BLOCKS
        and o.objective in ("feasibility", "guaranteed-cost")
    )


class Solver:
    """Runs the protocol for one `Conditions`, keeping a back end per scaling.

    Parameters
    ----------
    conditions : Conditions
    cuts : bool
        Solve by constraint generation where `by_cuts` allows it (default True).
    """

    def __init__(self, conditions: Conditions, *, cuts: bool = True) -> None:
        self.conditions = conditions
        self._backends: dict = {}
        self.build_time = 0.0
        self.cuts = cuts  # constraint generation where `by_cuts` allows it

    # -- back ends ---------------------------------------------------------------------------

    def _backend(self, kind: str, scaled: Conditions, key):
        if (kind, key) not in self._backends:
            t0 = time.perf_counter()
            cls = ConicBackend if kind == "conic" else CvxpyBackend
            self._backends[kind, key] = cls(scaled)
            self.build_time += time.perf_counter() - t0
        return self._backends[kind, key]

    # -- one decay rate ---------------------------------------------------------------------

    def solve(self, A, B, alpha: float, *, fallback: bool = True, diagnose: bool | None = None):
        """The verdict at decay rate ``alpha`` for the vertex matrices ``A``, ``B``.

        ``fallback=False`` skips the fallback solver (the bisection does: an undetermined step
        there only means "too close to the edge").
        """
        t0 = time.perf_counter()
        c = at_decay_rate(self.conditions, float(alpha))
        o = c.options
        rate = float(o.decay_rate or 0.0)
        if c.fixed_gains and o.max_gain is not None:
            broken = self._gain_bound_broken(c)
            if broken is not None:
                return self._done(broken, [], 0.0, t0, None)
        if self.cuts and by_cuts(c):
            design = self._solve_by_cuts(c, A, B, rate, diagnose, t0)
            if design is not None:
                return design
        D = scaling_vector(o, A, B)
        key = None if D is None else tuple(D.tolist())
        As, Bs, cs = (A, B, c) if D is None else _scale(c, A, B, D)

        def solve(kind: str, solver: str, margin: float):
            return self._backend(kind, cs, key).solve(As, Bs, rate, margin, solver)

        def certify(ans, margin: float):
            return self._certify(c, A, B, ans, D, margin)

        trial = run_attempts(
            solve,
            certify,
            backend=o.backend,
            solver=o.solver,
            margin=o.margin,
            fallback=o.fallback if fallback else None,
        )
        design = trial.result
        if trial.proof is not None:
            design = self._infeasible(c, trial.attempts)
            if o.diagnose if diagnose is None else diagnose:
                design = self._diagnose(design, A, B)
        elif design is None:
            design = self._undetermined(c, trial.attempts, trial.certificate)
        return self._done(design, trial.attempts, trial.solve_time, t0, D)

    def _solve_by_cuts(self, c: Conditions, A, B, rate: float, diagnose, t0) -> Design | None:
        """Constraint generation for fixed gains met independently (`by_cuts`).

        The problem is solved for a subset ``J`` of the controller rules (every plant rule
        with each gain of ``J``: a subset of the blocks, at the same margin), and the answer's
        ``P`` is checked by the certificate on *every* block.  A proof of infeasibility for the
        subset is one for the whole (its blocks are among the whole's); a ``P`` that passes the
        whole check is certified, and with a cost it is also optimal for the whole (the
        subset's optimum bounds the whole's from below).  Otherwise the `CUT_ADD` rules with
        the worst violated blocks join ``J`` and the subset is solved again, a fresh solve each
        round: the sequence depends on the problem alone.  None (the caller solves the whole
        problem) when a round ends undetermined or `CUT_ROUNDS` rounds did not settle it.
        """
        o = c.options
        r_c = o.n_rules
        J = sorted({int(j) for j in np.linspace(0, r_c - 1, CUT_START).round()})
        attempts: list = []
        solve_time = 0.0
        for _ in range(CUT_ROUNDS):
            sub = Conditions(
                replace(o, n_rules=len(J), diagnose=False),
                c.n_plant_rules,
                matching="independent",
                gains=c.gains[J],
            )
            d = Solver(sub, cuts=False).solve(A, B, rate, fallback=False, diagnose=False)
            attempts += list(d.attempts)
            solve_time += d.solve_time
            self.build_time += d.build_time
            if d.status == INFEASIBLE:
                design = self._infeasible(c, attempts)
                note = (
                    f" (proven for {len(J)} of the {r_c} controller rules, whose blocks are "
                    "among these conditions')"
                )
                at = design.message.find("; try")
                design = replace(design, message=design.message[:at] + note + design.message[at:])
                if o.diagnose if diagnose is None else diagnose:
                    design = self._diagnose(design, A, B)
                return self._done(design, attempts, solve_time, t0, None)
            if not d.certified:
                return None
            cert = check(c, A, B, c.gains, d.P)
            if cert.passed:
                design = replace(
                    d,
                    message=(
                        f"certified by constraint generation ({len(J)} of {r_c} controller "
                        f"rules solved, every block checked): {cert.message}"
                    ),
                    conditions=c.name(),
                    options=o,
                    F=c.gains.copy(),
                    certificate=cert,
                    cost_bound=cert.cost_bound,
                    problem=c,
                    details={**d.details, "cut_rules": len(J)},
                )
                return self._done(design, attempts, solve_time, t0, None)
            # the worst violated block of each gain outside J, over the (plant rule, gain) blocks
            worst = np.full(r_c, -np.inf)
            for chk in cert.blocks:
                idx = np.asarray(chk.indices, dtype=int)
                if idx.ndim != 2 or idx.shape[1] != 2:
                    continue
                tol = chk.scale * cert.rel_tol if chk.strict else 0.0
                bad = chk.lambda_max > -tol
                np.maximum.at(worst, idx[bad, 1], chk.lambda_max[bad])
            worst[J] = -np.inf
            new = np.flatnonzero(np.isfinite(worst))
            if new.size == 0:
                return None
            # the most violated first, ties by index
            J = sorted(J + new[np.lexsort((new, -worst[new]))][:CUT_ADD].tolist())
        return None

    def _certify(self, c: Conditions, A, B, ans, D, margin):
        """``(design or None, certificate or None)`` of a returned point, on the original model."""
        X, M = ans.point["X"], ans.point["M"]
        slack = dict(ans.point["slack"] or {})
        if D is not None:
            X = D[:, None] * X * D[None, :]
            M = M * D[None, None, :]
            # every slack matrix is a quadratic form of the state, like X
            slack = {k: D[None, :, None] * S * D[None, None, :] for k, S in slack.items()}
        Y = slack.get("Y")
        try:
            P = np.linalg.inv(X)
        except np.linalg.LinAlgError:
            return None, None
        P = 0.5 * (P + P.T)
        if not np.all(np.isfinite(P)):
            return None, None
        # fixed gains: F is the given gains exactly; M = F X came from the solver's X
        F = c.gains.copy() if c.fixed_gains else M @ P
        cert = check(c, A, B, F, P, slack=slack)
        if not cert.passed:
            return None, cert
        o = c.options
        how = f"{ans.solver}" + ("" if margin == o.margin else f" at margin {margin:g}")
        note = (
            ""
            if ans.outcome == "solved"
            else f" (the solver said {ans.native}; the certificate decides)"
        )
        return Design(
            success=True,
            status=CERTIFIED,
            message=f"certified by {how}{note}: {cert.message}",
            conditions=c.name(),
            options=o,
            F=F,
            P=P,
            X=0.5 * (X + X.T),
            Y=Y,
            certificate=cert,
            decay_rate=float(o.decay_rate or 0.0),
            cost_bound=cert.cost_bound,
            solver=ans.solver,
            problem=c,
            slack=slack or None,
        ), cert

    def _gain_bound_broken(self, c: Conditions) -> Design | None:
        """The infeasible design when fixed gains exceed ``max_gain`` (None when they do not)."""
        kappa = c.options.max_gain
        norms = np.linalg.norm(c.gains, ord=2, axis=(1, 2))
        over = [j for j in range(norms.size) if norms[j] > kappa]
        if not over:
            return None
        j = max(over, key=lambda k: norms[k])
        msg = (
            f"the given gains break max_gain = {kappa:g}: ||F_{j}||_2 = {norms[j]:.6g} "
            f"({len(over)} of {norms.size} gains above the bound; computed directly, no LMI can "
            "change a fixed gain); try a larger max_gain or other gains"
        )
        return replace(_failed(c, INFEASIBLE, msg, [], None), binding=("max_gain",))

    def _infeasible(self, c: Conditions, attempts) -> Design:
        o = c.options
        alpha = float(o.decay_rate or 0.0)
        tries = []
        if alpha:
            tries.append(f"a smaller decay rate than {alpha:g}")
        if o.input_bound is not None:
            tries.append(f"a wider input bound than {o.input_bound:g} or a smaller e0")
        if o.region_box is not None:
            tries.append("a larger region box or a smaller e0")
        if o.pole_region:
            tries.append("a larger pole region")
        if o.max_gain is not None:
            tries.append(f"a larger max_gain than {o.max_gain:g}")
        if o.x_bounds is not None:
            lo, hi = o.x_bounds
            tries.append(f"wider x_bounds than ({lo:g}, {hi:g})")
        if c.fixed_gains:
            tries.append("other gains (these are given, not designed)")
        if o.conditions == "tanaka-wang" and c.matching != "independent":
            tries.append("conditions='tuan'")
        if o.conditions in ("tanaka-wang", "tuan") and c.matching == "perfect":
            tries.append("conditions='liu-zhang' or 'polya'")
        elif o.conditions == "polya":
            tries.append(f"a higher polya_degree than {o.polya_degree}")
        tries.append("narrower premise ranges")
        msg = (
            f"the {c.name()} LMI conditions"
            + (f" with decay rate {alpha:g}" if alpha else "")
            + f" are infeasible with margin {o.margin:g} (proven by {attempts[-1].solver}: "
            + f"{attempts[-1].native}); try "
            + ", ".join(tries)
        )
        return _failed(c, INFEASIBLE, msg, attempts, None)

    def _undetermined(self, c: Conditions, attempts, cert) -> Design:
        o = c.options
        tried = "; ".join(str(a) for a in attempts)
        tail = "" if cert is None else f"; the last point failed the certificate: {cert.message}"
        msg = (
            f"undetermined: no certified point and no proof of infeasibility for the {c.name()} "
            f"conditions (tried {tried}){tail}; try a larger margin (now {o.margin:g}), "
            "an explicit scaling of the state, the other back end, or a smaller decay rate"
        )
        return _failed(c, UNDETERMINED, msg, attempts, cert)

    def _done(self, design: Design, attempts, solve_time, t0, D) -> Design:
        details = dict(design.details)
        if D is not None:
            details["scaling"] = D.tolist()
        return replace(
            design,
            attempts=tuple(attempts),
            solve_time=solve_time,
            build_time=self.build_time,
            total_time=time.perf_counter() - t0,
            details=details,
        )

    # -- diagnosis -------------------------------------------------------------------------

    def _diagnose(self, design: Design, A, B) -> Design:
        """Re-solve without each optional family to find the binding one(s)."""
        o = design.problem.options
        optional = o.optional_families()
        if not optional:
            return replace(design, binding=("stability",))
        base = o
        for name in optional:
            base = base.without(name)

        def verdict(opts) -> str:
            alpha = float(opts.decay_rate or 0.0)
            if _same_structure(opts, o):  # only the decay rate differs: a parameter
                return self.solve(A, B, alpha, fallback=False, diagnose=False).status
            sub = Solver(self.conditions.with_options(replace(opts, diagnose=False)))
            return sub.solve(A, B, alpha, fallback=False).status

        base_verdict = verdict(base)
        names = ", ".join(optional)
        details = dict(design.details)
        if base_verdict == INFEASIBLE:
            binding: tuple[str, ...] = ("stability",)
            note = (
                f"the {design.conditions} conditions are infeasible even without the optional "
                "constraints; try conditions='tuan' or narrower premise ranges"
            )
        elif base_verdict == UNDETERMINED:
            binding = ()
            note = (
                f"undetermined even without the optional constraints ({names}), so none of "
                "them is shown to bind; the problem without them is near the edge of its "
                "feasible set or badly conditioned (try an explicit scaling or a larger margin)"
            )
        else:
            binding = tuple(name for name in optional if verdict(o.without(name)) == CERTIFIED)
            if binding:
                note = f"dropping {' or '.join(binding)} gives a certified design"
            else:
                # only their joint removal certifies: name them (the message used to print an
                # empty list here)
                details["jointly_binding"] = list(optional)
                note = (
                    f"no single optional constraint is binding: {names} conflict jointly "
                    "(dropping any one of them alone is not certified, dropping all of them "
                    "is); relax several of them together"
                )
        return replace(
            design,
            binding=binding,
            message=f"{design.message}. Diagnosis: {note}",
            details=details,
        )

    # -- largest decay rate -----------------------------------------------------------------

    def max_decay(self, A, B) -> Design:
        """Largest certified decay rate by bisection (the GEVP of SPEC section 6).

        The returned design is certified at ``decay_rate`` and ``decay_rate + tol`` was not
        certified (``details["bracket"]``), unless the upper bound itself is certified
        (``details["at_upper_bound"]``).  Undetermined steps count as not certified.
        """
        t0 = time.perf_counter()
        o = self.conditions.options
        lo, hi = o.max_decay_bounds
        tol = o.tol
        attempts: list = []
        solve_time = 0.0
        n_solves = 0

        def run(alpha: float, fallback: bool) -> Design:
            nonlocal solve_time, n_solves
            d = self.solve(A, B, alpha, fallback=fallback, diagnose=False)
            attempts.extend(d.attempts)
            solve_time += d.solve_time
            n_solves += 1
            return d

        # at alpha = 0 the fallback is tried (a design at all); bisection steps skip it
        found = bisect_decay(run, lo, hi, tol, lower_fallback=lo == 0)
        best = found.best
        if not found.lower_certified:
            return replace(
                best,
                message=(
                    "max-decay: the conditions are not certified even at the lower bound "
                    f"alpha = {lo:g}: {best.message}"
                ),
                attempts=tuple(attempts),
                solve_time=solve_time,
                total_time=time.perf_counter() - t0,
            )
        lo, hi, at_upper = found.lo, found.hi, found.at_upper
        msg = f"largest certified decay rate alpha = {lo:.6g} 1/s ({best.conditions}); " + (
            f"the upper bound {hi:g} is certified, widen max_decay_bounds"
            if at_upper
            else f"alpha = {hi:.6g} is not certified (tolerance {tol:g})"
        )
        details = {
            **best.details,
            "bracket": [lo, hi],
            "tol": tol,
            "n_solves": n_solves,
            "at_upper_bound": at_upper,
        }
        return replace(
            best,
            message=msg,
            decay_rate=lo,
            attempts=tuple(attempts),
            solve_time=solve_time,
            build_time=self.build_time,
            total_time=time.perf_counter() - t0,
            details=details,
        )


@dataclass(frozen=True)
class Trial:
    """The attempts at one decay rate, whatever the statement.

    ``result``: what ``certify`` returned for the first point that passed (None: none did);
    ``proof``: the answer whose solver proved infeasibility (then ``result`` is None);
    ``certificate``: the last certificate computed; ``attempts``: every solve, in order.
    """

    result: object
    proof: object
    attempts: list
    certificate: object
    solve_time: float


def run_attempts(solve, certify, *, backend: str, solver: str, margin: float, fallback) -> Trial:
    """Steps 2 to 4 of the protocol for any statement.

    Parameters
    ----------
    solve : callable
        ``solve(kind, solver, margin) -> Answer`` with ``kind`` ``"conic"`` or ``"cvxpy"``
        (the statement already scaled).
    certify : callable
        ``certify(answer, margin) -> (result or None, certificate or None)``: the answer's point
        mapped back and checked with numpy on the original problem.
    backend, solver : str
        The chosen back end and its solver.
    margin : float
    fallback : str or None
        The fallback solver (through cvxpy), None to skip it.
    """
    attempts: list[Attempt] = []
    last = {"certificate": None, "time": 0.0}

    def attempt(kind: str, solver_: str, margin_: float):
        ans = solve(kind, solver_, margin_)
        last["time"] += ans.solve_time
        if ans.outcome in POINT_RETURNED and ans.point is not None:
            result, cert = certify(ans, margin_)
            last["certificate"] = cert if cert is not None else last["certificate"]
            attempts.append(
                Attempt(ans.solver, margin_, ans.outcome, ans.native, result is not None)
            )
            return result, ans
        attempts.append(Attempt(ans.solver, margin_, ans.outcome, ans.native))
        return None, ans

    # 1. the chosen back end at the margin
    result, ans = attempt(backend, solver, margin)
    if result is None and ans.outcome in INFEASIBILITY_PROVEN:
        return Trial(None, ans, attempts, last["certificate"], last["time"])
    # 2. a point that failed the certificate: once more with a larger margin
    if result is None and ans.point is not None:
        result, _ = attempt(backend, solver, margin * RETRY_MARGIN)
    # 3. the fallback solver, through cvxpy
    if result is None and fallback:
        result, _ = attempt("cvxpy", fallback, margin)
    return Trial(result, None, attempts, last["certificate"], last["time"])


@dataclass(frozen=True)
class Bisection:
    """Outcome of `bisect_decay`: ``best`` certified at ``lo`` (unless ``lower_certified`` is
    False: then ``best`` is the failed lower bound), ``hi`` not certified unless
    ``at_upper``."""

    best: object
    lo: float
    hi: float
    at_upper: bool
    lower_certified: bool


def bisect_decay(run, lo: float, hi: float, tol: float, *, lower_fallback: bool) -> Bisection:
    """Largest certified decay rate in ``[lo, hi]`` to ``tol`` for any statement.

    ``run(alpha, fallback) -> result`` with a ``certified`` attribute; the lower bound is
    solved with ``fallback=lower_fallback``, every other step without the fallback (an
    undetermined step there only means "too close to the edge"; it counts as not certified).
    """
    best = run(lo, lower_fallback)
    if not best.certified:
        return Bisection(best, lo, hi, False, False)
    top = run(hi, False)
    if top.certified:
        return Bisection(top, hi, hi, True, True)
    for _ in range(_MAX_BISECTIONS):
        if hi - lo <= tol:
            break
        mid = 0.5 * (lo + hi)
        d = run(mid, False)
        if d.certified:
            best, lo = d, mid
        else:
            hi = mid
    return Bisection(best, lo, hi, False, True)


def _failed(c: Conditions, status: str, message: str, attempts, cert) -> Design:
    """A design without gains: ``"infeasible"`` or ``"undetermined"``."""
    return Design(
        success=False,
        status=status,
        message=message,
        conditions=c.name(),
        options=c.options,
        certificate=cert,
        decay_rate=float(c.options.decay_rate or 0.0),
        solver=attempts[-1].solver if attempts else None,
        problem=c,
    )


def _same_structure(a, b) -> bool:
    """Options that differ at most in the decay rate (the back ends take it as a parameter)."""
    return (
        a.input_bound == b.input_bound
        and (a.region_box is None) == (b.region_box is None)
        and a.pole_region == b.pole_region
        and (a.e0 is None) == (b.e0 is None)
        and (a.e0_ellipsoid is None) == (b.e0_ellipsoid is None)
        and a.objective == b.objective
        and a.max_gain == b.max_gain
        and a.x_bounds == b.x_bounds
    )


def _scale(c: Conditions, A, B, D):
    """Model and conditions in ``e = D e~``: ``A~ = D^-1 A D``, ``B~ = D^-1 B``, ``Q~ = D Q D``,
    ``E~ = D^-1 E``, ``K~ = K D`` (the gain distance weighted by ``D``)."""
    Di = 1.0 / D
    As = Di[None, :, None] * A * D[None, None, :]
    Bs = Di[None, :, None] * B
    o = c.options
    changes = {}
    if o.e0 is not None:
        changes["e0"] = o.e0 * Di
    if o.region_box is not None:
        changes["region_box"] = o.region_box * Di
    if o.Q is not None:
        changes["Q"] = D[:, None] * o.Q * D[None, :]
    if o.e0_ellipsoid is not None:
        changes["e0_ellipsoid"] = Di[:, None] * o.e0_ellipsoid
    if o.K_ref is not None:
        # F~ = F D, and (M~ - K~ X~) D = (M - K X): the same distance in every scaling
        changes["K_ref"] = o.K_ref * D[None, None, :]
        changes["gain_weight"] = (np.ones_like(D) if o.gain_weight is None else o.gain_weight) * D
    return As, Bs, c.with_scale(D, replace(o, **changes))
