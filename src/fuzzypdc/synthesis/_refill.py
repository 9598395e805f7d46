"""What `fuzzypdc.synthesis.FastSynthesis` adds to the protocol: data refill, no repeated solve.

Both leave every answer bit for bit the one of `fuzzypdc.synthesis._protocol.Solver` on
`fuzzypdc.synthesis._backends.ConicBackend` (the same Clarabel data, the same fresh solver):

- `RefilledConic`: `ConicBackend` whose `data` for a new model is *refilled* instead of
  re-stated.  For the perfect-matching Tanaka-Wang statement (one group of plant rules,
  designed gains, feasibility, no cost, slack or optional family but the decay rate) the
  statement's ``r (r + 1) / 2`` blocks are ``Gamma_kk`` and ``Gamma_kj + Gamma_jk`` with
  ``Gamma_ij = S + S' + 2 alpha X``, ``S = A_i X - B_i M_j``.  The coefficient of ``X`` in
  ``Gamma_ij`` depends on ``i`` only, and that of ``M_j`` on ``i`` only (every ``M_j`` has the
  same basis), so the ``r`` blocks ``Gamma_ii``, evaluated in the affine algebra exactly as
  `fuzzypdc.synthesis.conditions.families` does, give every coefficient: a pair's ``X``
  coefficient is the sum of two of them (the one addition the algebra does), its ``M``
  coefficients are copies.  Rows, columns, cones and the blocks that do not depend on the
  model (the normalisation) are taken once from the statement.  The first model a back end
  sees is assembled both ways and compared bit for bit; a difference (a change of the
  statement or of the assembly) turns the refill off for good, and `ConicBackend.data` is used.
- `FastSolver`: `Solver` that does not solve one problem twice within one verdict: the
  diagnosis of a proven infeasibility re-solves without each optional family, and with the
  decay rate as the only one, "without the optional families" and "without the decay rate" are
  the same problem (solved once, its verdict used for both).
"""

from __future__ import annotations

import threading

import numpy as np

from fuzzypdc.synthesis._affine import bmat
from fuzzypdc.synthesis._backends import ConicBackend, _svec_index
from fuzzypdc.synthesis._protocol import Solver
from fuzzypdc.synthesis.conditions import Conditions

__all__ = ["FastSolver", "RefilledConic", "refillable"]

#: Family names of the perfect-matching Tanaka-Wang statement whose blocks are refilled.
_DIAG, _PAIR = "Gamma_ii", "Gamma_ij+Gamma_ji"


class FastSolver(Solver):
    """`Solver` with `RefilledConic` back ends and one solve per problem within a verdict."""

    def __init__(self, conditions: Conditions) -> None:
        super().__init__(conditions)
        self._local = threading.local()  # the memo of the verdict under way, per thread

    def _backend(self, kind: str, scaled, key):
        if kind != "conic" or (kind, key) in self._backends:
            return super()._backend(kind, scaled, key)
        backend = RefilledConic(scaled)
        self.build_time += backend.build_time
        self._backends[kind, key] = backend
        return backend

    def solve(self, A, B, alpha: float, *, fallback: bool = True, diagnose: bool | None = None):
        """`Solver.solve`; the solves nested in it (the diagnosis) are each done once."""
        memo = getattr(self._local, "memo", None)
        if memo is None:  # a verdict starts: A, B are fixed until it returns
            self._local.memo = {}
            try:
                return super().solve(A, B, alpha, fallback=fallback, diagnose=diagnose)
            finally:
                self._local.memo = None
        key = (float(alpha), bool(fallback), diagnose)
        if key not in memo:
            memo[key] = super().solve(A, B, alpha, fallback=fallback, diagnose=diagnose)
        return memo[key]


def refillable(statement) -> bool:
    """Whether `RefilledConic` knows the blocks of ``statement`` (see the module docstring)."""
    if not isinstance(statement, Conditions):
        return False
    o = statement.options
    return (
        statement.matching == "perfect"
        and statement.n_groups == 1
        and not statement.fixed_gains
        and statement.scale is None
        and not statement.slack_variables()
        and statement.objective is None
        and o.conditions == "tanaka-wang"
        and o.objective in ("feasibility", "max-decay")
        and set(o.optional_families()) <= {"decay_rate"}
        and o.e0 is None
        and o.e0_ellipsoid is None
        and o.K_ref is None
    )


class RefilledConic(ConicBackend):
    """`ConicBackend` whose data for a new model is refilled (see the module docstring).

    ``refilled`` counts the models assembled by the refill, ``assembled`` those assembled by
    the statement (`ConicBackend.data`); ``verified`` is True once the refill matched the
    statement's assembly bit for bit, ``refill`` is False when it is off.
    """

    def __init__(self, statement) -> None:
        super().__init__(statement)
        self.refill = refillable(statement)
        self.verified = False
        self.refilled = 0
        self.assembled = 0
        self._plan = None
        if self.refill:
            try:
                self._plan = self._make_plan()
            except (AttributeError, IndexError, KeyError, TypeError, ValueError):
                # the statement or the back end changed shape: keep the statement's assembly
                self._plan = None
        if self._plan is None:
            self.refill = False

    def data(self, A, B, alpha: float, margin: float):
        """``(P, q, A, b, cones)`` of Clarabel, equal bit for bit to `ConicBackend.data`."""
        if not self.refill:
            self.assembled += 1
            return super().data(A, B, alpha, margin)
        out = self._refilled(A, B, float(alpha), float(margin))
        if not self.verified:
            ref = super().data(A, B, alpha, margin)
            self.assembled += 1
            if not same_data(out, ref):
                self.refill = False
                return ref
            self.verified = True
        self.refilled += 1
        return out

    # -- the plan: everything that does not depend on the model -----------------------------

    def _make_plan(self):
        o = self.statement.options
        r, n, m = o.n_rules, o.n_states, o.n_inputs
        rng = np.random.default_rng(20261215)
        probes = [
            self.statement.blocks(
                self.variables,
                rng.standard_normal((r, n, n)),
                rng.standard_normal((r, n, m)),
                alpha,
                bmat,
            )
            for alpha in (0.37, 1.9)
        ]
        xi = self._index.get("X")
        mi = [self._index.get(f"M_{j}") for j in range(r)]
        if xi is None or None in mi:
            return None
        groups: dict = {}
        cones = []
        row0 = 0
        for fam, fam2 in zip(*probes):
            if len(fam.blocks) != len(fam2.blocks) or fam.name != fam2.name:
                return None
            eps = 1.0 if fam.tightened else 0.0
            for (idx, blk), (_, blk2) in zip(fam.blocks, fam2.blocks):
                k = blk.shape[0]
                keys = tuple(blk.terms)
                if fam.name == _DIAG and len(idx) == 1:
                    (i,) = idx
                    if keys != (xi, mi[i]):
                        return None
                    sources = [("x", (i,)), ("m", i)]
                elif fam.name == _PAIR and len(idx) == 2:
                    i, j = idx
                    if keys != (xi, mi[j], mi[i]):
                        return None
                    # Gamma_ij + Gamma_ji: X from both, M_j from B_i, M_i from B_j
                    sources = [("x", (i, j)), ("m", i), ("m", j)]
                else:  # a block that must not depend on the model
                    if keys != tuple(blk2.terms) or not np.array_equal(blk.const, blk2.const):
                        return None
                    if any(not np.array_equal(blk.terms[t], blk2.terms[t]) for t in keys):
                        return None
                    sources = [("c", blk.terms[t]) for t in keys]
                if fam.name in (_DIAG, _PAIR) and np.any(blk.const):
                    return None
                sizes = tuple(blk.terms[t].shape[2] for t in keys)
                groups.setdefault((k, sizes), []).append((row0, eps, blk.const, keys, sources))
                cones.append((k, fam.tightened))
                row0 += k * (k + 1) // 2
        lay = self.layout
        plan = []
        for (k, sizes), members in groups.items():
            p, q, w = _svec_index(k)
            nt = p.size
            starts = np.array([mm[0] for mm in members], dtype=np.int64)
            at = (starts[:, None] + np.arange(nt)[None, :]).ravel()
            const = np.stack([mm[2] for mm in members])
            const = 0.5 * (const + const.transpose(0, 2, 1))
            tight = np.array([mm[1] for mm in members])
            per_t = []
            for t, size in enumerate(sizes):
                first = np.array([lay.offset(mm[3][t]) for mm in members], dtype=np.int64)
                c_ = first[:, None, None] + np.arange(size)[None, None, :]
                rows = np.repeat(at, size)
                cols = np.broadcast_to(c_, (len(members), nt, size)).ravel()
                kinds = [mm[4][t] for mm in members]
                per_t.append((rows, cols, _source_plan(kinds, len(members))))
            plan.append((k, p, q, w, at, const, tight, per_t))
        import clarabel

        self._cones = [
            clarabel.PSDTriangleConeT(k) if k > 1 else clarabel.NonnegativeConeT(1)
            for k, _ in cones
        ]
        self._rows = row0
        return plan

    # -- one model ---------------------------------------------------------------------------

    def _refilled(self, A, B, alpha: float, margin: float):
        import scipy.sparse as sp

        v = self.variables
        r = self.statement.options.n_rules
        xi = self._index["X"]
        X = v.X
        # Gamma_ii as `families` computes it: S = A_i X - B_i M_i, S + S' + 2 alpha X
        aX = 2 * alpha * X
        GX, GM = [], []
        for i in range(r):
            S = A[i] @ X - B[i] @ v.M[i]
            gam = S + S.T + aX
            GX.append(gam.terms[xi])
            GM.append(gam.terms[self._index[f"M_{i}"]])
        GX, GM = np.stack(GX), np.stack(GM)
        b = np.empty(self._rows)
        rows, cols, vals = [], [], []
        for k, p, q, w, at, const, tight, per_t in self._plan:
            eps = tight * margin
            rhs = -eps[:, None, None] * np.eye(k)[None] - const
            b[at] = (rhs[:, p, q] * w).ravel()
            for rows_t, cols_t, src in per_t:
                coef = _coefficients(src, GX, GM)
                S = (0.5 * w)[None, :, None] * (coef[:, p, q, :] + coef[:, q, p, :])
                rows.append(rows_t)
                cols.append(cols_t)
                vals.append(S.ravel())
        nx = self.layout.size
        vals_, rows_, cols_ = np.concatenate(vals), np.concatenate(rows), np.concatenate(cols)
        keep = vals_ != 0.0
        Acon = sp.csc_matrix((vals_[keep], (rows_[keep], cols_[keep])), shape=(self._rows, nx))
        return sp.csc_matrix((nx, nx)), np.zeros(nx), Acon, b, list(self._cones)


def _source_plan(kinds, count: int):
    """Index arrays of one variable slot of a group's blocks, by where the coefficient comes
    from: ``x1`` (``X`` of one ``Gamma_ii``), ``x2`` (the sum of two), ``m`` (``M`` of one),
    ``c`` (a constant block)."""
    out = {"x1": ([], []), "x2": ([], [], []), "m": ([], []), "c": ([], [])}
    for pos, (kind, arg) in enumerate(kinds):
        if kind == "x" and len(arg) == 1:
            out["x1"][0].append(pos)
            out["x1"][1].append(arg[0])
        elif kind == "x":
            out["x2"][0].append(pos)
            out["x2"][1].append(arg[0])
            out["x2"][2].append(arg[1])
        elif kind == "m":
            out["m"][0].append(pos)
            out["m"][1].append(arg)
        else:
            out["c"][0].append(pos)
            out["c"][1].append(arg)
    plan = {"count": count}
    for name, lists in out.items():
        if lists[0]:
            if name == "c":
                plan[name] = (np.array(lists[0]), np.stack(lists[1]))
            else:
                plan[name] = tuple(np.array(x, dtype=np.int64) for x in lists)
    return plan


def _coefficients(src: dict, GX: np.ndarray, GM: np.ndarray) -> np.ndarray:
    """The stacked coefficients ``(count, k, k, size)`` of one variable slot of a group."""
    pieces = [(name, src[name]) for name in ("x1", "x2", "m", "c") if name in src]
    if len(pieces) == 1:  # the usual case: one kind per slot, no copy into a buffer
        name, ix = pieces[0]
        if name == "x1":
            return GX[ix[1]]
        if name == "x2":
            return GX[ix[1]] + GX[ix[2]]
        if name == "m":
            return GM[ix[1]]
        return ix[1]
    shape = None
    parts = []
    for name, ix in pieces:
        if name == "x1":
            part = GX[ix[1]]
        elif name == "x2":
            part = GX[ix[1]] + GX[ix[2]]
        elif name == "m":
            part = GM[ix[1]]
        else:
            part = ix[1]
        parts.append((ix[0], part))
        shape = part.shape[1:]
    coef = np.empty((src["count"], *shape))
    for pos, part in parts:
        coef[pos] = part
    return coef


def same_data(a, b) -> bool:
    """Whether two Clarabel data tuples ``(P, q, A, b, cones)`` are equal bit for bit."""
    (P1, q1, A1, b1, c1), (P2, q2, A2, b2, c2) = a, b
    mats = all(
        x.shape == y.shape
        and np.array_equal(x.indptr, y.indptr)
        and np.array_equal(x.indices, y.indices)
        and np.array_equal(x.data, y.data)
        for x, y in ((P1, P2), (A1, A2))
    )
    return (
        mats
        and np.array_equal(q1, q2)
        and np.array_equal(b1, b2)
        and [repr(c) for c in c1] == [repr(c) for c in c2]
    )
