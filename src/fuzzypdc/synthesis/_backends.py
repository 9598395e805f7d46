"""The two back ends: a statement's families solved through cvxpy or as conic data.

A *statement* is what the back ends solve, whatever its unknowns: `Conditions` (``X``, ``M``,
the slack and cost variables) or the fuzzy-Lyapunov problems
(`fuzzypdc.synthesis.fuzzy_lyapunov`).  It offers

``declare(add)``
    declares every decision variable through ``add(name, shape, symmetric=False)``, which
    returns the variable in the back end's algebra, and returns them in the statement's own
    container;
``blocks(variables, A, B, alpha, bmat)``
    every family imposed (a list of objects with ``blocks`` ``[(indices, block <= 0), ...]``
    and ``tightened``), in the algebra of ``variables``;
``objective``
    the name of the variable whose entries are summed and minimised, or None (feasibility);
``model_shapes()``
    ``(r_plant, n, m)`` of the vertex matrices ``A``, ``B`` the blocks take (cvxpy
    parameters), or None when the statement holds its model as constants;
``point(values)``
    the statement's point from ``{name: numpy value}``.

Both back ends impose every family the same way (``<= -margin I`` for the tightened blocks,
``<= 0`` for the rest) and call Clarabel with the same settings.  Each solve starts from a
fresh solver (no warm start, no solver kept between solves), so an answer depends only on the
problem, never on what was solved before.  They return the raw point; the verdict is decided
in `fuzzypdc.synthesis._protocol` with the certificate.
"""

from __future__ import annotations

import functools
import time
import warnings
from dataclasses import dataclass

import numpy as np

from fuzzypdc.synthesis._affine import VariableLayout, bmat
from fuzzypdc.synthesis.status import FAILED, POINT_RETURNED, from_clarabel, from_cvxpy

__all__ = ["Answer", "CvxpyBackend", "ConicBackend", "CLARABEL_SETTINGS", "SCS_SETTINGS"]

#: Clarabel settings of both back ends.  More iterative refinement than Clarabel's default: on
#: the robot models the default stops at "almost solved" on answers whose certificate margin is
#: 1e4 times the solver's tolerance; refined KKT solves reach "solved" in the same iterations.
CLARABEL_SETTINGS = {
    "static_regularization_constant": 1e-7,
    "iterative_refinement_reltol": 1e-14,
    "iterative_refinement_abstol": 1e-14,
    "iterative_refinement_max_iter": 20,
}
#: SCS (the fallback) is capped so that a hopeless fallback costs seconds, not minutes.
SCS_SETTINGS = {"eps_abs": 1e-8, "eps_rel": 1e-8, "max_iters": 5_000, "time_limit_secs": 8.0}


@dataclass(frozen=True)
class Answer:
    """What one solve returned, before any certificate.

    ``outcome`` is normalised (`fuzzypdc.synthesis.status`), ``native`` the solver's own word;
    ``point`` is the statement's point (``statement.point`` of the values), None without one.
    """

    solver: str
    outcome: str
    native: str
    point: object = None
    solve_time: float = 0.0


class CvxpyBackend:
    """The statement as a parameterised (DPP) cvxpy problem, built once per statement.

    The vertex matrices (when the statement takes them), the decay rate and the margin are
    parameters, so a new model of the same size, a bisection step or a margin retry re-solves
    without re-compiling.

    For Clarabel each block is handed to cvxpy in the solver's own triangular (``svec``) form,
    written as cvxpy's ``ExactCone2Cone`` writes a PSD constraint for Clarabel (`_svec_form`):
    the same conic data, without that reduction's walk over every block's expression tree (a
    third of the compile time).  Other solvers (SCS, which takes the other triangle) get the
    plain PSD constraints, and so does a cvxpy without the svec form.
    """

    def __init__(self, statement) -> None:
        import cvxpy as cp

        t0 = time.perf_counter()
        self.statement = statement
        shapes = statement.model_shapes()
        if shapes is None:
            self.A = self.B = None
        else:
            rp, n, m = shapes
            self.A = [cp.Parameter((n, n), name=f"A_{i}") for i in range(rp)]
            self.B = [cp.Parameter((n, m), name=f"B_{i}") for i in range(rp)]
        self.alpha = cp.Parameter(nonneg=True, name="alpha", value=0.0)
        self.eps = cp.Parameter(nonneg=True, name="margin", value=0.0)
        self._vars: dict = {}

        def add(name, shape, symmetric=False):
            self._vars[name] = cp.Variable(shape, symmetric=symmetric, name=name)
            return self._vars[name]

        self.variables = statement.declare(add)
        cons = []
        for fam in statement.blocks(self.variables, self.A, self.B, self.alpha, cp.bmat):
            for _, blk in fam.blocks:
                k = blk.shape[0]
                cons.append(blk << (-self.eps * np.eye(k) if fam.tightened else np.zeros((k, k))))
        goal = None if statement.objective is None else self._vars[statement.objective]
        if goal is None:
            objective = cp.Minimize(0)
        elif goal.shape == (1, 1):
            objective = cp.Minimize(goal[0, 0])
        else:
            objective = cp.Minimize(cp.sum(goal))
        self.problem = cp.Problem(objective, cons)
        svec = _svec_form(cons, "CLARABEL")
        self._problems = {"CLARABEL": cp.Problem(objective, svec)} if svec is not None else {}
        self.build_time = time.perf_counter() - t0

    def solve(self, A, B, alpha: float, margin: float, solver: str = "CLARABEL") -> Answer:
        """Solve for the vertex matrices ``A (r_plant, n, n)``, ``B (r_plant, n, m)``."""
        import cvxpy as cp

        for i in range(len(self.A or ())):
            self.A[i].value = A[i]
            self.B[i].value = B[i]
        self.alpha.value = float(alpha)
        self.eps.value = float(margin)
        settings = dict(CLARABEL_SETTINGS if solver == "CLARABEL" else {})
        if solver == "SCS":
            settings = dict(SCS_SETTINGS)
        label = f"{solver} (cvxpy)"
        problem = self._problems.get(solver, self.problem)
        t0 = time.perf_counter()
        try:
            # cvxpy warns on an inaccurate solve; the status is recorded and acted on instead
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                problem.solve(solver=solver, warm_start=False, **settings)
            native = str(problem.status)
        except cp.error.SolverError as exc:
            return Answer(
                label, FAILED, f"solver error: {exc}", solve_time=time.perf_counter() - t0
            )
        dt = time.perf_counter() - t0
        outcome = from_cvxpy(native, solver)
        if outcome not in POINT_RETURNED or any(v.value is None for v in self._vars.values()):
            return Answer(label, outcome, native, solve_time=dt)
        values = {name: np.asarray(v.value, dtype=float) for name, v in self._vars.items()}
        return Answer(label, outcome, native, self.statement.point(values), dt)


def _svec_form(constraints, solver: str):
    """The PSD ``constraints`` in ``solver``'s ``svec`` form, or None where cvxpy has none.

    Each ``PSD(Z)`` becomes ``SvecPSD(F vec(Z))`` with ``F`` the matrix that cvxpy's
    ``ExactCone2Cone`` reduction builds for that solver (`cvxpy.utilities.psd_utils`: its
    triangle, its sqrt 2 scaling), so the compiled problem is the one cvxpy would compile from
    ``constraints``; only the reduction's copy of every expression tree is saved.  None on a
    cvxpy without that form (before 1.9) or a solver that does not declare its triangle.
    """
    import cvxpy as cp

    try:
        from cvxpy.constraints import SvecPSD
        from cvxpy.reductions.solvers.defines import SOLVER_MAP_CONIC
        from cvxpy.utilities.psd_utils import psd_format_mat
    except ImportError:
        return None
    solver_cls = SOLVER_MAP_CONIC.get(solver)
    kind = getattr(solver_cls, "PSD_TRIANGLE_KIND", None)
    scaled = getattr(solver_cls, "PSD_SQRT2_SCALING", None)
    if kind is None or scaled is None:
        return None
    out = []
    try:
        for con in constraints:
            Z = con.args[0]
            F = psd_format_mat(con, kind, scaled)
            out.append(SvecPSD(F @ cp.vec(Z, order="F"), n=Z.shape[0]))
    except Exception:  # noqa: BLE001 -- cvxpy internals of another 1.x: the plain PSD problem
        return None
    return out


class ConicBackend:
    """The statement assembled as Clarabel's conic data ``A x + s = b, s in K`` and solved.

    Every block ``C0 + sum_k x_k C_k <= -margin I`` of the statement, evaluated in the affine
    algebra of `fuzzypdc.synthesis._affine`, becomes the rows ``svec(C_k)`` of the constraint
    matrix and ``svec(-margin I - C0)`` of ``b`` for a PSD cone (Clarabel's ``svec``: upper
    triangle by columns, off-diagonals times sqrt 2).
    """

    def __init__(self, statement) -> None:
        t0 = time.perf_counter()
        self.statement = statement
        lay = VariableLayout()
        index: dict = {}

        def add(name, shape, symmetric=False):
            index[name] = len(index)
            return lay.add(name, shape, symmetric=symmetric)

        self.variables = statement.declare(add)
        self._index = index
        self._gamma_index = None if statement.objective is None else index[statement.objective]
        self._gamma_size = 0 if self._gamma_index is None else lay.size_of(self._gamma_index)
        self.layout = lay
        self.build_time = time.perf_counter() - t0

    def data(self, A, B, alpha: float, margin: float):
        """``(P, q, A, b, cones)`` of Clarabel for this model, decay rate and margin.

        The blocks are taken in the statement's order (rows and cones in that order), but the
        ``svec`` of their constants and coefficients is computed for all the blocks of one
        shape at once: blocks of one size that involve the same variables are stacked into one
        ``(count, k, k, size)`` tensor per variable, so the work per block is a few slices, not
        a Python loop per entry.
        """
        import clarabel
        import scipy.sparse as sp

        lay = self.layout
        fams = self.statement.blocks(self.variables, A, B, float(alpha), bmat)
        # one pass in statement order: row offset, size and margin of each block, grouped by
        # shape (block size and the variables it involves, in order)
        groups: dict = {}
        cones = []
        row0 = 0
        for fam in fams:
            eps = margin if fam.tightened else 0.0
            for _, blk in fam.blocks:
                k = blk.shape[0]
                key = (k, tuple(c.shape[2] for c in blk.terms.values()))
                groups.setdefault(key, []).append((row0, eps, blk))
                cones.append(
                    clarabel.PSDTriangleConeT(k) if k > 1 else clarabel.NonnegativeConeT(1)
                )
                row0 += k * (k + 1) // 2
        b = np.empty(row0)
        rows, cols, vals = [], [], []
        for (k, sizes), members in groups.items():
            p, q, w = _svec_index(k)
            nt = p.size
            starts = np.fromiter((m[0] for m in members), dtype=np.int64, count=len(members))
            eps = np.fromiter((m[1] for m in members), dtype=float, count=len(members))
            const = np.stack([m[2].const for m in members])  # (N, k, k)
            const = 0.5 * (const + const.transpose(0, 2, 1))
            rhs = -eps[:, None, None] * np.eye(k)[None] - const
            at = (starts[:, None] + np.arange(nt)[None, :]).ravel()  # (N nt,) rows
            b[at] = (rhs[:, p, q] * w).ravel()
            keys = [tuple(m[2].terms) for m in members]
            for t, size in enumerate(sizes):
                # the t-th variable of each block (same size, maybe not the same variable)
                coef = np.stack([m[2].terms[kk[t]] for m, kk in zip(members, keys)])
                first = np.fromiter((lay.offset(kk[t]) for kk in keys), np.int64, len(keys))
                # svec of the symmetric part: (c[p, q] + c[q, p]) / 2, off-diagonals x sqrt 2
                S = (0.5 * w)[None, :, None] * (coef[:, p, q, :] + coef[:, q, p, :])
                rows.append(np.repeat(at, size))
                c_ = first[:, None, None] + np.arange(size)[None, None, :]
                cols.append(np.broadcast_to(c_, (len(keys), nt, size)).ravel())
                vals.append(S.ravel())
        nx = lay.size
        if vals:
            vals_, rows_, cols_ = np.concatenate(vals), np.concatenate(rows), np.concatenate(cols)
        else:
            vals_ = rows_ = cols_ = np.zeros(0)
        keep = vals_ != 0.0  # the structural zeros of the dense pieces
        Acon = sp.csc_matrix((vals_[keep], (rows_[keep], cols_[keep])), shape=(row0, nx))
        q = np.zeros(nx)
        if self._gamma_index is not None:
            start = lay.offset(self._gamma_index)
            q[start : start + self._gamma_size] = 1.0
        return sp.csc_matrix((nx, nx)), q, Acon, b, cones

    def solve(self, A, B, alpha: float, margin: float, solver: str = "CLARABEL") -> Answer:
        """Assemble and solve with a new Clarabel solver."""
        import clarabel

        t0 = time.perf_counter()
        label = "CLARABEL (conic)"
        try:
            P, q, Acon, b, cones = self.data(A, B, alpha, margin)
            settings = clarabel.DefaultSettings()
            settings.verbose = False
            for key, value in CLARABEL_SETTINGS.items():
                setattr(settings, key, value)
            sol = clarabel.DefaultSolver(P, q, Acon, b, cones, settings).solve()
        except Exception as exc:  # noqa: BLE001 -- any Clarabel failure is a failed solve
            return Answer(
                label, FAILED, f"solver error: {exc}", solve_time=time.perf_counter() - t0
            )
        dt = time.perf_counter() - t0
        native = str(sol.status)
        outcome = from_clarabel(native)
        x = np.asarray(sol.x, dtype=float)
        if (
            outcome not in POINT_RETURNED
            or x.size != self.layout.size
            or not np.all(np.isfinite(x))
        ):
            return Answer(label, outcome, native, solve_time=dt)
        values = {name: self.layout.value(x, i) for name, i in self._index.items()}
        return Answer(label, outcome, native, self.statement.point(values), dt)


@functools.lru_cache(maxsize=64)
def _svec_index(k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Row, column and weight of each ``svec`` entry of a ``(k, k)`` block (Clarabel's order:
    upper triangle by columns, off-diagonals times sqrt 2)."""
    p, q = zip(*[(a, c) for c in range(k) for a in range(c + 1)])
    p, q = np.array(p), np.array(q)
    return p, q, np.where(p == q, 1.0, np.sqrt(2.0))
