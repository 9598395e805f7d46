"""Time-varying quadratic Lyapunov functions for tracking a known reference on ``[0, T]``.

On a time grid ``t_0 < ... < t_N`` the certificate is ``V(t, e) = e' P(t) e`` with ``P``
piecewise linear: on interval ``k`` (``dt_k = t_{k+1} - t_k``, ``s = (t - t_k) / dt_k``)
``P(s) = (1 - s) P_k + s P_{k+1}`` and ``dP/dt = (P_{k+1} - P_k) / dt_k``.  Each interval has its
own T-S model (vertices ``A^k_i, B^k_i``, exact on ``[t_k, t_{k+1}]`` inside the error box): for
a reference known in advance its premise bounds need only hold over that interval, which is far
less conservative than one model (and one ``P``) over the whole path.

Analysis of given gains (`certify_time_varying`)
------------------------------------------------
Gains at the nodes, applied as ``K(s) = (1 - s) K_k + s K_{k+1}`` (a scheduled LQR), with plant
grades ``h_i`` unrelated to ``s`` (independent matching).  With ``G^a_i = A^k_i - B^k_i K_{k+a}``
(``a = 0, 1``), ``G_i(s) = (1 - s) G^0_i + s G^1_i`` and

``L_i(s) = dP/dt + He(P(s) G_i(s)) + 2 alpha P(s)``.

Multiplying the constant and linear terms by ``((1 - s) + s)^2 = 1`` and ``((1 - s) + s) = 1``,
``L_i(s) = (1 - s)^2 L^00_i + s^2 L^11_i + s (1 - s) L^01_i`` with

``L^00_i = D + He(P_k G^0_i) + 2 alpha P_k``,
``L^11_i = D + He(P_{k+1} G^1_i) + 2 alpha P_{k+1}``,
``L^01_i = 2 D + He(P_k G^1_i + P_{k+1} G^0_i) + 2 alpha (P_k + P_{k+1})``, ``D = dP/dt``.

Proof that ``L^00_i < 0``, ``L^11_i < 0``, ``L^01_i <= 0`` give ``V' <= -2 alpha V``: for
``s`` in ``[0, 1]`` the weights ``(1 - s)^2``, ``s^2``, ``s (1 - s)`` are ``>= 0`` and the first
two never vanish together, so ``L_i(s) < 0``; the closed loop is
``e' = sum_i h_i G_i(s) e`` (the T-S model is exact in the box, the gain is common to every
vertex) and ``L`` is linear in ``G``, so ``V' + 2 alpha V = e' (sum_i h_i L_i(s)) e < 0`` for
``e != 0`` (Tanaka-Wang style sufficient conditions on the homogenised quadratic in ``s``).

Synthesis of a time-scheduled PDC (`synthesize_time_varying`)
-------------------------------------------------------------
``X(s) = (1 - s) X_k + s X_{k+1}``, ``M_j(s)`` likewise, ``F_j(t) = M_j(t) X(t)^-1`` and
``u = -sum_j h_j F_j(t) e`` with the interval's grades (perfect matching).  With ``P = X^-1``,
``dP/dt = -X^-1 (dX/dt) X^-1``, and the congruence by ``X`` turns the decay condition into

``Gamma_ij(s) = -dX/dt + He(A_i X(s) - B_i M_j(s)) + 2 alpha X(s)``,

*affine* in ``s``: the Tanaka-Wang pairs ``Gamma_ii < 0``, ``Gamma_ij + Gamma_ji < 0``
(``i < j``) at ``s = 0`` and ``s = 1`` of every interval imply them on all of ``[0, 1]``.  The
gain bound ``||F_j(t)||_2 <= kappa`` is ``[[kappa^2 tau I, M_j(s)], [M_j(s)', X(s)]] >= 0`` and
``X(s) >= tau I`` (so ``F' F <= kappa^2 tau X^-1 <= kappa^2 I``), affine in ``s`` again: the nodes
suffice, and the certificate checks these blocks and the node gains directly.

Region
------
With ``box`` (half widths ``b_l``), ``P_k >= E_l' E_l / b_l^2`` at every node (``X``-form:
``E_l X_k E_l' <= b_l^2``) is affine, so ``{e' P(t) e <= 1}`` lies in the box for every ``t``;
with ``e0``, ``e0' P_0 e0 <= 1``.  Then ``V`` is at most 1 and decreasing, so the error stays in
the box (where every interval's model is exact) and decays at rate ``alpha`` on ``[0, T]``.

Every answer goes through the one protocol (`fuzzypdc.synthesis._protocol.run_attempts`,
`bisect_decay`) and both back ends as a *statement* (`fuzzypdc.synthesis._backends`); the
verdict is the numpy certificate of every block (eigenvalues, relative tolerance
`CHECK_REL_TOL`), ``"infeasible"`` only with Clarabel's proof.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fuzzypdc._validation import as_array, check_finite, check_positive
from fuzzypdc.errors import InvalidInputError
from fuzzypdc.synthesis.certificate import CHECK_REL_TOL
from fuzzypdc.synthesis.fuzzy_lyapunov import (
    FLFCertificate,
    _check_fams,
    _Fam,
    _Run,
    _Statement,
)
from fuzzypdc.synthesis.status import CERTIFIED, INFEASIBLE, UNDETERMINED

__all__ = [
    "TimeGridProblem",
    "TVResult",
    "certify_time_varying",
    "synthesize_time_varying",
    "tv_analysis_families",
    "tv_synthesis_families",
    "tv_derivative_matrix",
    "interpolate_nodes",
]


@dataclass(frozen=True, eq=False)
class TimeGridProblem:
    """Interval models on a time grid, with given node gains (analysis) or none (synthesis).

    Parameters
    ----------
    times : numpy.ndarray, shape (N + 1,)  [s]
    A : numpy.ndarray, shape (N, r, n, n)
    B : numpy.ndarray, shape (N, r, n, m)
    K : numpy.ndarray, shape (N + 1, m, n) or None
        Node gains (``u = -K(t) e``); None for synthesis.
    box : numpy.ndarray, shape (n,) or None
    e0 : numpy.ndarray, shape (n,) or (k, n), or None
    common : bool
        One ``P`` for all nodes (the common quadratic analysis).
    gain_bound : float or None
        Synthesis: ``||F_j(t)||_2 <= gain_bound``.
    """

    times: np.ndarray
    A: np.ndarray
    B: np.ndarray
    K: np.ndarray | None = None
    box: np.ndarray | None = None
    e0: np.ndarray | None = None
    common: bool = False
    gain_bound: float | None = None

    @property
    def n_intervals(self) -> int:
        return self.A.shape[0]

    @property
    def n_rules(self) -> int:
        return self.A.shape[1]

    @property
    def n_states(self) -> int:
        return self.A.shape[2]

    @property
    def n_inputs(self) -> int:
        return self.B.shape[3]

    @property
    def dt(self) -> np.ndarray:
        return np.diff(self.times)

    @property
    def homogeneous(self) -> bool:
        return self.box is None and self.e0 is None

    def node(self, k: int) -> int:
        """Index of node ``k``'s Lyapunov variable (0 for every node when ``common``)."""
        return 0 if self.common else k

    @property
    def n_nodes(self) -> int:
        return 1 if self.common else self.n_intervals + 1


# --------------------------------------------------------------------------------- families


def _region(pb: TimeGridProblem, P, nodes, xform: bool, bmat=None) -> list:
    """``e0' P_0 e0 <= 1`` and ``{e' P_k e <= 1}`` in the box (``xform``: in ``X = P^-1``)."""
    n = pb.n_states
    fams = []
    E = np.eye(n)
    if pb.e0 is not None:
        # one block per start (a set of starts: each lies in the level set through them all)
        blocks = []
        for q, point in enumerate(np.atleast_2d(pb.e0)):
            e0 = point.reshape(-1, 1)
            if xform:
                blocks.append(((q,), -bmat([[np.ones((1, 1)), e0.T], [e0, P[0]]])))
            else:
                blocks.append(((q,), e0.T @ P[0] @ e0 - np.ones((1, 1))))
        fams.append(_Fam("e0-in-level", False, blocks))
    if pb.box is not None:
        blocks = []
        for k in nodes:
            for l in range(n):
                El = E[l : l + 1, :]
                b2 = float(pb.box[l]) ** 2
                if xform:
                    blocks.append(((k, l), El @ P[k] @ El.T - b2 * np.ones((1, 1))))
                else:
                    blocks.append(((k, l), np.outer(E[l], E[l]) / b2 - P[k]))
        fams.append(_Fam("level-in-box", False, blocks))
    return fams


def _closed_loops(pb: TimeGridProblem) -> tuple[np.ndarray, np.ndarray]:
    """``G^0_i = A^k_i - B^k_i K_k`` and ``G^1_i = A^k_i - B^k_i K_{k+1}``, each (N, r, n, n)."""
    N, r = pb.n_intervals, pb.n_rules
    G0 = np.empty(pb.A.shape)
    G1 = np.empty(pb.A.shape)
    for k in range(N):
        for i in range(r):
            G0[k, i] = pb.A[k, i] - pb.B[k, i] @ pb.K[k]
            G1[k, i] = pb.A[k, i] - pb.B[k, i] @ pb.K[k + 1]
    return G0, G1


def _interval_blocks(pb: TimeGridProblem, P, alpha) -> tuple[list, list, list]:
    """The ``L00``, ``L11``, ``L01`` blocks of every interval and rule, in that order.

    The same expressions in every algebra; numpy values and the conic back end's `Affine`
    variables (one term each, not ``common``) take a batched path that computes every block's
    entries at once, in the same operations and order as the generic loop (so the same numbers:
    the conic data of the 500-interval LQR problem is built in a fraction of the time).
    """
    from fuzzypdc.synthesis._affine import Affine

    if all(isinstance(p, np.ndarray) for p in P) and np.ndim(alpha) == 0:
        return _interval_blocks_numpy(pb, P, float(alpha))
    if (
        not pb.common
        and np.ndim(alpha) == 0
        and all(isinstance(p, Affine) and len(p.terms) == 1 and not p.const.any() for p in P)
    ):
        return _interval_blocks_affine(pb, P, float(alpha))
    b00, b11, b01 = [], [], []
    for k in range(pb.n_intervals):
        Pa, Pb = P[pb.node(k)], P[pb.node(k + 1)]
        D = None if pb.common else (1.0 / float(pb.dt[k])) * (Pb - Pa)
        for i in range(pb.n_rules):
            G0 = pb.A[k, i] - pb.B[k, i] @ pb.K[k]
            G1 = pb.A[k, i] - pb.B[k, i] @ pb.K[k + 1]
            S00, S11 = Pa @ G0, Pb @ G1
            S01 = Pa @ G1 + Pb @ G0
            L00 = S00 + S00.T + (2.0 * alpha) * Pa
            L11 = S11 + S11.T + (2.0 * alpha) * Pb
            L01 = S01 + S01.T + (2.0 * alpha) * (Pa + Pb)
            if D is not None:
                L00, L11, L01 = L00 + D, L11 + D, L01 + 2.0 * D
            b00.append(((k, i), L00))
            b11.append(((k, i), L11))
            b01.append(((k, i), L01))
    return b00, b11, b01


def _indexed(pb: TimeGridProblem, *stacks) -> list:
    """``[((k, i), stack[k, i]), ...]`` for each ``(N, r, ...)`` stack, in interval-rule order."""
    keys = [(k, i) for k in range(pb.n_intervals) for i in range(pb.n_rules)]
    return [list(zip(keys, st.reshape(len(keys), *st.shape[2:]))) for st in stacks]


def _interval_blocks_numpy(pb: TimeGridProblem, P, alpha: float):
    """`_interval_blocks` of numpy ``P_k`` (the certificate), batched."""
    G0, G1 = _closed_loops(pb)
    Pn = np.stack([np.asarray(P[pb.node(k)], dtype=float) for k in range(pb.n_intervals + 1)])
    Pa, Pb = Pn[:-1, None], Pn[1:, None]  # (N, 1, n, n)
    S00, S11 = Pa @ G0, Pb @ G1
    S01 = Pa @ G1 + Pb @ G0
    t = (0, 1, 3, 2)
    L00 = S00 + S00.transpose(t) + (2.0 * alpha) * Pa
    L11 = S11 + S11.transpose(t) + (2.0 * alpha) * Pb
    L01 = S01 + S01.transpose(t) + (2.0 * alpha) * (Pa + Pb)
    if not pb.common:
        D = (1.0 / pb.dt)[:, None, None, None] * (Pb - Pa)
        L00, L11, L01 = L00 + D, L11 + D, L01 + 2.0 * D
    return _indexed(pb, L00, L11, L01)


def _interval_blocks_affine(pb: TimeGridProblem, P, alpha: float):
    """`_interval_blocks` of `Affine` ``P_k`` (the conic back end), batched.

    Each ``P_k`` is one variable ``sum_s x_s E_s`` (``E`` its ``(n, n, size)`` basis), so every
    block is ``C_a . x_a + C_b . x_b`` over the interval's two node variables; the coefficient
    tensors are computed for all intervals and rules at once, with the generic loop's
    operations in its order (`Affine` arithmetic), and wrapped as `Affine` blocks.
    """
    from fuzzypdc.synthesis._affine import Affine

    N, r, n = pb.n_intervals, pb.n_rules, pb.n_states
    G0, G1 = _closed_loops(pb)
    var = [next(iter(P[k].terms)) for k in range(N + 1)]
    E = np.stack([P[k].terms[var[k]] for k in range(N + 1)])  # (N + 1, n, n, size)
    Ea, Eb = E[:-1, None], E[1:, None]  # (N, 1, n, n, size)

    def right(C, G):
        # Affine @ G: (p, b, s) x (b, q) -> (p, q, s) for every interval and rule
        return np.einsum("kipbs,kibq->kipqs", np.broadcast_to(C, (N, r) + C.shape[2:]), G)

    def he(C):
        return C + C.transpose(0, 1, 3, 2, 4)

    two_a = 2.0 * alpha
    # L00 = S00 + S00' + 2 alpha Pa + D, S00 = Pa G0; L11 likewise; L01 = S01 + S01' + ...
    L00_a = he(right(Ea, G0)) + two_a * Ea
    L11_b = he(right(Eb, G1)) + two_a * Eb
    L01_a = he(right(Ea, G1)) + two_a * Ea
    L01_b = he(right(Eb, G0)) + two_a * Eb
    # D = (1 / dt) (Pb - Pa): terms {b: s E_b, a: s (-E_a)}
    sc = (1.0 / pb.dt)[:, None, None, None, None]
    D_b, D_a = sc * Eb, sc * (-Ea)  # (N, 1, n, n, size)
    L00_a = L00_a + D_a
    L11_b = L11_b + D_b
    L01_a, L01_b = L01_a + 2.0 * D_a, L01_b + 2.0 * D_b
    zero = np.zeros((n, n))
    b00, b11, b01 = [], [], []
    for k in range(N):
        a, b = var[k], var[k + 1]
        db, da = D_b[k, 0], D_a[k, 0]
        for i in range(r):
            b00.append(((k, i), Affine(zero, {a: L00_a[k, i], b: db})))
            b11.append(((k, i), Affine(zero, {b: L11_b[k, i], a: da})))
            b01.append(((k, i), Affine(zero, {a: L01_a[k, i], b: L01_b[k, i]})))
    return b00, b11, b01


def tv_analysis_families(pb: TimeGridProblem, P, alpha, *, imposed: bool = False) -> list:
    """Every block ``<= 0`` of the time-varying analysis, in the algebra of ``P``.

    Parameters
    ----------
    pb : TimeGridProblem
        With node gains ``K``.
    P : sequence of (n, n)
        ``P_k`` per node (one when ``pb.common``): numpy, cvxpy or `Affine`.
    alpha : float or cvxpy parameter  [1/s]
    imposed : bool
        Also the normalisation of a homogeneous problem (imposed, not certified).
    """
    n = pb.n_states
    nodes = sorted({pb.node(k) for k in range(pb.n_intervals + 1)})
    fams = [_Fam("P_k>0", True, [((k,), -P[k]) for k in nodes])]
    b00, b11, b01 = _interval_blocks(pb, P, alpha)
    fams += [_Fam("L00", True, b00), _Fam("L11", True, b11), _Fam("L01", False, b01)]
    fams += _region(pb, P, nodes, xform=False)
    if imposed and pb.homogeneous:
        fams.append(
            _Fam("normalisation", False, [((k,), np.eye(n) - P[k]) for k in nodes], False, False)
        )
    return fams


def tv_synthesis_families(pb: TimeGridProblem, v: dict, alpha, bmat, *, imposed=False) -> list:
    """Every block ``<= 0`` of the time-scheduled PDC synthesis in ``X = P^-1`` coordinates.

    Parameters
    ----------
    pb : TimeGridProblem
        Without ``K``.
    v : dict
        ``"X"``: ``N + 1`` of ``(n, n)``; ``"M"``: ``N + 1`` lists of ``r`` of ``(m, n)``;
        ``"tau"``: ``(1, 1)`` with a gain bound; numpy, cvxpy or `Affine`.
    alpha : float or cvxpy parameter  [1/s]
    bmat : callable
        The algebra's block matrix.
    imposed : bool
        Also the normalisation of a homogeneous problem.
    """
    n, m, r = pb.n_states, pb.n_inputs, pb.n_rules
    X, M = v["X"], v["M"]
    nodes = list(range(pb.n_intervals + 1))
    fams = [_Fam("X_k>0", True, [((k,), -X[k]) for k in nodes])]
    blocks = []
    for k in range(pb.n_intervals):
        Xd = (1.0 / float(pb.dt[k])) * (X[k + 1] - X[k])
        for a, node in ((0, k), (1, k + 1)):
            Xs = X[node]
            Ak, Bk = pb.A[k], pb.B[k]

            H = {}
            for i in range(r):
                for j in range(r):
                    S = Ak[i] @ Xs - Bk[i] @ M[node][j]
                    H[i, j] = S + S.T
            for i in range(r):
                blocks.append(((k, a, i, i), H[i, i] - Xd + (2.0 * alpha) * Xs))
                for j in range(i + 1, r):
                    blk = 0.5 * (H[i, j] + H[j, i]) - Xd + (2.0 * alpha) * Xs
                    blocks.append(((k, a, i, j), blk))
    fams.append(_Fam("Gamma_ij", True, blocks))
    if pb.gain_bound is not None:
        tau = v["tau"]
        Em, En = np.eye(m), np.eye(n)
        k2 = float(pb.gain_bound) ** 2
        tau_m = sum(k2 * (Em[:, a : a + 1] @ tau @ Em[a : a + 1, :]) for a in range(m))
        tau_n = sum(En[:, a : a + 1] @ tau @ En[a : a + 1, :] for a in range(n))
        fams.append(
            _Fam(
                "gain-lmi",
                False,
                [
                    ((k, j), -bmat([[tau_m, M[k][j]], [M[k][j].T, X[k]]]))
                    for k in nodes
                    for j in range(r)
                ],
            )
        )
        fams.append(_Fam("X>=tau I", False, [((k,), tau_n - X[k]) for k in nodes]))
    fams += _region(pb, X, nodes, xform=True, bmat=bmat)
    if imposed and pb.homogeneous and pb.gain_bound is None:
        fams.append(
            _Fam("normalisation", False, [((k,), np.eye(n) - X[k]) for k in nodes], False, False)
        )
    return fams


# ------------------------------------------------------------------------------- numerics


def interpolate_nodes(times, values, t):
    """Piecewise-linear interpolation of node matrices ``values (N + 1, ...)`` at times ``t``.

    Returns ``(k, s, value)``: the interval, its local coordinate and the interpolated value.
    """
    times = np.asarray(times, dtype=float)
    k = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2))
    s = (float(t) - times[k]) / (times[k + 1] - times[k])
    return k, s, (1.0 - s) * values[k] + s * values[k + 1]


def tv_derivative_matrix(P0, P1, dt, G, alpha: float, s: float) -> np.ndarray:
    """``dP/dt + He(P(s) G) + 2 alpha P(s)`` with ``P(s) = (1 - s) P0 + s P1``.

    Parameters
    ----------
    P0, P1 : numpy.ndarray, shape (n, n)
    dt : float  [s]
    G : numpy.ndarray, shape (n, n)
        The closed-loop matrix at this instant.
    alpha : float  [1/s]
    s : float
        In ``[0, 1]``.
    """
    Ps = (1.0 - s) * P0 + s * P1
    S = Ps @ G
    return (P1 - P0) / dt + S + S.T + 2.0 * alpha * Ps


# ----------------------------------------------------------------------------------- results


@dataclass(frozen=True)
class TVResult:
    """Outcome of `certify_time_varying` or `synthesize_time_varying`.

    Attributes
    ----------
    status : {"certified", "infeasible", "undetermined"}
    message : str
    P : numpy.ndarray, shape (N + 1, n, n) or None
        ``P_k`` at the nodes (repeated when common); None unless certified.
    X : numpy.ndarray, shape (N + 1, n, n) or None
        Synthesis: ``X_k = P_k^-1``.
    M : numpy.ndarray, shape (N + 1, r, m, n) or None
        Synthesis: ``M_jk``.
    F : numpy.ndarray, shape (N + 1, r, m, n) or None
        Synthesis: node gains ``F_j(t_k) = M_jk X_k^-1`` (between nodes ``M_j(t) X(t)^-1``).
    certificate : FLFCertificate or None
    decay_rate : float  [1/s]
    max_gain : float or None
        Synthesis: ``max_{j,k} ||F_j(t_k)||_2``.
    V0 : float or None
        ``e0' P_0 e0``.
    attempts : tuple of str
    details : dict
    """

    status: str
    message: str
    P: np.ndarray | None = None
    X: np.ndarray | None = None
    M: np.ndarray | None = None
    F: np.ndarray | None = None
    certificate: FLFCertificate | None = None
    decay_rate: float = 0.0
    max_gain: float | None = None
    V0: float | None = None
    attempts: tuple = ()
    details: dict = field(default_factory=dict)

    @property
    def certified(self) -> bool:
        return self.status == CERTIFIED

    def gains_at(self, t: float) -> np.ndarray:
        """Synthesis: ``F_j(t) = M_j(t) X(t)^-1``, shape ``(r, m, n)``."""
        if self.X is None:
            raise InvalidInputError("gains_at: this result has no synthesis (not certified)")
        times = np.asarray(self.details["times"])
        _, _, Xt = interpolate_nodes(times, self.X, t)
        _, _, Mt = interpolate_nodes(times, self.M, t)
        return np.linalg.solve(Xt.T, np.swapaxes(Mt, -1, -2)).swapaxes(-1, -2)


# --------------------------------------------------------------------------------- front ends


def _start_level(e0, P0) -> float:
    """``max_q e0_q' P_0 e0_q`` over one start ``(n,)`` or ``k`` starts ``(k, n)``."""
    E = np.atleast_2d(e0)
    return float(np.max(np.einsum("qi,ij,qj->q", E, P0, E)))


def _validate(times, A, B, box, e0, backend, margin, fallback, objective):
    t = check_finite("times", as_array("times", times, ndim=1))
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise InvalidInputError(
            f"times: expected at least 2 strictly increasing node times [s] but found {t.tolist()}"
        )
    A = check_finite("A", as_array("A", A, ndim=4))
    B = check_finite("B", as_array("B", B, ndim=4))
    N = t.size - 1
    if A.shape[0] != N or A.shape[2] != A.shape[3]:
        raise InvalidInputError(
            f"A: expected shape (N, r, n, n) with N = {N} intervals but found {A.shape}; "
            "pass one vertex set per interval"
        )
    if B.shape[:3] != A.shape[:3]:
        raise InvalidInputError(
            f"B: expected shape (N, r, n, m) = {A.shape[:3]} + (m,) but found {B.shape}"
        )
    n = A.shape[2]
    box_arr = None
    if box is not None:
        box_arr = check_finite("box", as_array("box", box, ndim=1))
        if box_arr.shape != (n,) or np.any(box_arr <= 0):
            raise InvalidInputError(f"box: expected {n} half widths > 0 but found {box_arr}")
    e0_arr = None
    if e0 is not None:
        e0_arr = check_finite("e0", np.asarray(e0, dtype=float))
        if e0_arr.shape != (n,) and not (e0_arr.ndim == 2 and e0_arr.shape[1:] == (n,)):
            raise InvalidInputError(
                f"e0: expected shape ({n},) or (k, {n}) (one or k starts) but found {e0_arr.shape}"
            )
    if backend not in ("conic", "cvxpy"):
        raise InvalidInputError(f"backend: expected 'conic' or 'cvxpy' but found {backend!r}")
    if fallback not in ("SCS", None):
        raise InvalidInputError(f"fallback: expected 'SCS' or None but found {fallback!r}")
    if objective not in ("feasibility", "max-decay"):
        raise InvalidInputError(
            f"objective: expected 'feasibility' or 'max-decay' but found {objective!r}"
        )
    check_positive("margin", margin)
    return t, A, B, box_arr, e0_arr


def _alpha0(decay_rate) -> float:
    a = 0.0 if decay_rate is None else float(decay_rate)
    if not np.isfinite(a) or a < 0:
        raise InvalidInputError(f"decay_rate: expected a number >= 0 [1/s] but found {decay_rate}")
    return a


def _not_certified(trial, alpha, what, margin) -> TVResult:
    if trial.proof is not None:
        return TVResult(
            INFEASIBLE,
            f"the time-varying {what} conditions at decay rate {alpha:g} are infeasible with "
            f"margin {margin:g} (proven by {trial.proof.solver}: {trial.proof.native}); try a "
            "smaller decay rate, a finer time grid, a larger box or other gains",
            decay_rate=alpha,
        )
    last = trial.certificate
    tail = "" if last is None else f"; the last point failed the certificate: {last.message}"
    return TVResult(
        UNDETERMINED,
        f"undetermined: no certified point and no proof of infeasibility for the time-varying "
        f"{what} conditions at decay rate {alpha:g}{tail}; try a larger margin, the other back "
        "end or a smaller decay rate",
        certificate=last,
        decay_rate=alpha,
    )


def certify_time_varying(
    times,
    A,
    B,
    gains,
    *,
    decay_rate: float | None = None,
    objective: str = "feasibility",
    box=None,
    e0=None,
    common: bool = False,
    backend: str = "conic",
    margin: float = 1e-7,
    fallback: str | None = "SCS",
    max_decay_bounds: tuple[float, float] = (0.0, 20.0),
    tol: float = 1e-3,
) -> TVResult:
    """Certify node gains ``K_k`` interpolated in time by a piecewise-linear ``P(t)``.

    Parameters
    ----------
    times : array_like, shape (N + 1,)  [s]
        Strictly increasing node times.
    A : array_like, shape (N, r, n, n)
    B : array_like, shape (N, r, n, m)
        The vertices of interval ``k``'s T-S model (exact on ``[t_k, t_{k+1}]`` in the box).
    gains : array_like, shape (N + 1, m, n)
        ``K_k`` at the nodes; ``u = -K(t) e`` with ``K`` linear in ``t`` between nodes.
    decay_rate : float, optional  [1/s]
        ``alpha`` of ``V' <= -2 alpha V`` (objective ``"feasibility"``).
    objective : {"feasibility", "max-decay"}
    box : array_like, shape (n,), optional
        Error box: ``{e' P_k e <= 1}`` inside it at every node.
    e0 : array_like, shape (n,) or (k, n), optional
        Start, or ``k`` starts: ``e0' P_0 e0 <= 1`` for each.
    common : bool
        One ``P`` for every node (the common quadratic analysis of the scheduled gains).
    backend : {"conic", "cvxpy"}
    margin : float
    fallback : {"SCS", None}
    max_decay_bounds : (float, float)  [1/s]
    tol : float  [1/s]

    Returns
    -------
    TVResult
    """
    t, A, B, box_arr, e0_arr = _validate(times, A, B, box, e0, backend, margin, fallback, objective)
    N, _, n, m = B.shape
    K = check_finite("gains", as_array("gains", gains, ndim=3))
    if K.shape != (N + 1, m, n):
        raise InvalidInputError(
            f"gains: expected shape (N + 1, m, n) = ({N + 1}, {m}, {n}) (one gain per node) but "
            f"found {K.shape}"
        )
    pb = TimeGridProblem(t, A, B, K, box_arr, e0_arr, bool(common))

    def declare(pb_, add):
        return [add(f"P_{k}", (n, n), True) for k in range(pb_.n_nodes)]

    def point(pb_, values):
        return [0.5 * (values[f"P_{k}"] + values[f"P_{k}"].T) for k in range(pb_.n_nodes)]

    stmt = _Statement(
        pb,
        declare,
        lambda pb_, v, alpha, bmat: tv_analysis_families(pb_, v, alpha, imposed=True),
        point,
    )
    run = _Run(stmt, backend, margin, fallback, None)

    def solve(alpha: float, use_fallback: bool) -> TVResult:
        def certify(ans):
            P = ans.point
            cert = _check_fams(tv_analysis_families(pb, P, alpha), {}, alpha, CHECK_REL_TOL)
            if not cert.passed:
                return None, cert
            Pn = np.stack([P[pb.node(k)] for k in range(N + 1)])
            V0 = None if e0_arr is None else _start_level(e0_arr, Pn[0])
            res = TVResult(
                CERTIFIED,
                f"certified by {ans.solver}: {cert.message}",
                P=Pn,
                certificate=cert,
                decay_rate=float(alpha),
                V0=V0,
                details={"times": t.tolist()},
            )
            return res, cert

        trial = run.trial(alpha, certify, fallback=use_fallback)
        if trial.result is not None:
            return trial.result
        return _not_certified(trial, alpha, "analysis", margin)

    return run.verdict(
        solve,
        objective,
        _alpha0(decay_rate),
        max_decay_bounds,
        tol,
        "time-varying P",
        {"times": t.tolist()},
    )


def synthesize_time_varying(
    times,
    A,
    B,
    *,
    gain_bound: float | None = None,
    decay_rate: float | None = None,
    objective: str = "feasibility",
    box=None,
    e0=None,
    backend: str = "conic",
    margin: float = 1e-7,
    fallback: str | None = "SCS",
    max_decay_bounds: tuple[float, float] = (0.0, 20.0),
    tol: float = 1e-3,
) -> TVResult:
    """A time-scheduled PDC ``F_j(t) = M_j(t) X(t)^-1`` with a piecewise-linear ``X(t)``.

    Parameters
    ----------
    times, A, B
        As in `certify_time_varying`; the law is ``u = -sum_j h^k_j F_j(t) e`` on interval
        ``k`` with that interval's grades ``h^k``.
    gain_bound : float, optional
        ``||F_j(t)||_2 <= gain_bound`` for every ``t`` (nodes suffice, see the module).
    decay_rate, objective, box, e0, backend, margin, fallback, max_decay_bounds, tol
        As in `certify_time_varying`.

    Returns
    -------
    TVResult
        With ``X``, ``M``, ``F`` and ``P = X^-1`` at the nodes.
    """
    t, A, B, box_arr, e0_arr = _validate(times, A, B, box, e0, backend, margin, fallback, objective)
    N, r, n, m = B.shape
    if gain_bound is not None:
        check_positive("gain_bound", gain_bound)
    pb = TimeGridProblem(t, A, B, None, box_arr, e0_arr, False, gain_bound)

    def declare(pb_, add):
        v = {
            "X": [add(f"X_{k}", (n, n), True) for k in range(N + 1)],
            "M": [[add(f"M_{k}_{j}", (m, n)) for j in range(r)] for k in range(N + 1)],
        }
        if gain_bound is not None:
            v["tau"] = add("tau", (1, 1))
        return v

    def point(pb_, values):
        v = {
            "X": [0.5 * (values[f"X_{k}"] + values[f"X_{k}"].T) for k in range(N + 1)],
            "M": [[values[f"M_{k}_{j}"] for j in range(r)] for k in range(N + 1)],
        }
        if gain_bound is not None:
            v["tau"] = values["tau"].reshape(1, 1)
        return v

    stmt = _Statement(
        pb,
        declare,
        lambda pb_, v, alpha, bmat: tv_synthesis_families(pb_, v, alpha, bmat, imposed=True),
        point,
    )
    run = _Run(stmt, backend, margin, fallback, None)

    def solve(alpha: float, use_fallback: bool) -> TVResult:
        def certify(ans):
            v = ans.point
            cert = _check_fams(
                tv_synthesis_families(pb, v, alpha, np.block), {}, alpha, CHECK_REL_TOL
            )
            if not cert.passed:
                return None, cert
            X = np.stack(v["X"])
            M = np.stack([np.stack(row) for row in v["M"]])
            try:
                P = np.linalg.inv(X)
            except np.linalg.LinAlgError:
                return None, cert
            P = 0.5 * (P + P.swapaxes(-1, -2))
            F = np.einsum("kjab,kbc->kjac", M, P)
            norms = np.linalg.norm(F, ord=2, axis=(-2, -1))
            gmax = float(norms.max())
            if gain_bound is not None and gmax > gain_bound * (1 + 1e-9):
                return None, cert
            V0 = None if e0_arr is None else _start_level(e0_arr, P[0])
            res = TVResult(
                CERTIFIED,
                f"certified by {ans.solver}: {cert.message}; max ||F_j(t_k)||_2 = {gmax:.4g}",
                P=P,
                X=X,
                M=M,
                F=F,
                certificate=cert,
                decay_rate=float(alpha),
                max_gain=gmax,
                V0=V0,
                details={"times": t.tolist()},
            )
            return res, cert

        trial = run.trial(alpha, certify, fallback=use_fallback)
        if trial.result is not None:
            return trial.result
        return _not_certified(trial, alpha, "synthesis", margin)

    return run.verdict(
        solve,
        objective,
        _alpha0(decay_rate),
        max_decay_bounds,
        tol,
        "time-scheduled PDC",
        {"times": t.tolist()},
    )
