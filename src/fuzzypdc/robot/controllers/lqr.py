"""Time-varying LQR on the linearised tracking-error model (frozen-time Riccati solutions).

References
----------
.. [1] B. D. O. Anderson, J. B. Moore, *Optimal Control: Linear Quadratic Methods*,
   Prentice Hall, 1990 (the continuous algebraic Riccati equation).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_continuous_are

from fuzzypdc._validation import check_count, check_positive
from fuzzypdc.robot.controllers.base import FeedbackController

__all__ = ["LQRController", "lqr_gain", "linearised_matrices"]

_CARE_RTOL = 1e-9  # relative Riccati residual above which scipy solves the point again


def linearised_matrices(v_R, omega_R):
    """``A, B`` of the error model linearised at ``e = 0`` (SPEC section 4).

    ``A = [[0, omega_R, 0], [-omega_R, 0, v_R], [0, 0, 0]]``, ``B = [[-1, 0], [0, 0], [0, -1]]``,
    for ``e' = A e + B u_B`` with ``u = u_F + u_B``.

    Returns
    -------
    A : numpy.ndarray, shape (3, 3)
    B : numpy.ndarray, shape (3, 2)
    """
    A = np.array([[0.0, float(omega_R), 0.0], [-float(omega_R), 0.0, float(v_R)], [0.0, 0.0, 0.0]])
    B = np.array([[-1.0, 0.0], [0.0, 0.0], [0.0, -1.0]])
    return A, B


def lqr_gain(v_R, omega_R, Q, R, *, v_floor=0.0):
    """Infinite-horizon LQR gains ``K`` (``u_B = -K e``) at operating points, batched.

    ``K = R^{-1} B^T P`` with ``P`` the stabilising solution of
    ``A^T P + P A - P B R^{-1} B^T P + Q = 0`` [1]_ for the matrices of `linearised_matrices`.
    ``P`` comes from the stable invariant subspace of the Hamiltonian matrix, for all points in
    one batched eigen-decomposition; a point whose Riccati residual is not small is solved again
    with `scipy.linalg.solve_continuous_are`.

    Parameters
    ----------
    v_R : array_like  [m/s]
    omega_R : array_like  [rad/s]
        Broadcast together to the batch shape ``S``.
    Q : array_like, shape (3, 3)
        Symmetric positive semidefinite, with ``(A, Q^{1/2})`` detectable.
    R : array_like, shape (2, 2)
        Symmetric positive definite.
    v_floor : float, optional  [m/s]
        At ``v_R = omega_R = 0`` the lateral error is not stabilisable and the Riccati equation has
        no stabilising solution; ``|v_R|`` is raised to ``v_floor`` (sign kept) when it is smaller.

    Returns
    -------
    numpy.ndarray, shape S + (2, 3)
    """
    v, w = np.broadcast_arrays(np.asarray(v_R, dtype=float), np.asarray(omega_R, dtype=float))
    shape = v.shape
    v = v.ravel().copy()
    w = w.ravel()
    small = np.abs(v) < v_floor
    v[small] = np.where(v[small] < 0, -v_floor, v_floor)
    Q = np.asarray(Q, dtype=float)
    R = np.asarray(R, dtype=float)
    n = v.size
    A = np.zeros((n, 3, 3))
    A[:, 0, 1] = w
    A[:, 1, 0] = -w
    A[:, 1, 2] = v
    _, B = linearised_matrices(0.0, 0.0)
    G = B @ np.linalg.solve(R, B.T)
    H = np.zeros((n, 6, 6))
    H[:, :3, :3] = A
    H[:, :3, 3:] = -G
    H[:, 3:, :3] = -Q
    H[:, 3:, 3:] = -np.swapaxes(A, 1, 2)
    lam, V = np.linalg.eig(H)
    order = np.argsort(lam.real, axis=1)[:, :3]
    Vs = np.take_along_axis(V, order[:, None, :], axis=2)
    with np.errstate(all="ignore"):
        P = np.real(Vs[:, 3:, :] @ np.linalg.pinv(Vs[:, :3, :]))
    P = 0.5 * (P + np.swapaxes(P, 1, 2))
    At = np.swapaxes(A, 1, 2)
    residual = At @ P + P @ A - P @ G @ P + Q
    scale = 1.0 + np.abs(Q).max() + np.abs(P).max(axis=(1, 2)) ** 2 * np.abs(G).max()
    bad = ~(np.abs(residual).max(axis=(1, 2)) <= _CARE_RTOL * scale)
    bad |= ~np.isfinite(P).all(axis=(1, 2))
    for i in np.flatnonzero(bad):
        P[i] = solve_continuous_are(A[i], B, Q, R)
    K = np.linalg.solve(R, B.T @ P)
    return K.reshape(shape + (2, 3))


@dataclass(frozen=True)
class LQRController(FeedbackController):
    """Frozen-time LQR scheduled along the reference: ``u = u_F - K(t) e``.

    At every instant the gain is the infinite-horizon LQR gain of `lqr_gain` for the linearised
    model at the reference's ``(v_R(t), omega_R(t))`` (SPEC section 4), with the cost
    ``int e^T Q e + u_B^T R u_B dt``, ``Q = diag(q_x, q_y, q_theta)``, ``R = diag(r_v, r_omega)``.
    `reset` solves the Riccati equation on ``n_grid`` equally spaced times over the reference's
    duration (for every path of a batched reference) and `command` interpolates linearly in
    time; outside ``[0, duration]``, where the reference stands still, the gain at rest (with
    ``v_floor``) is used.  Called without `reset`, the gains are solved at the given point.

    Frozen-time design is the usual choice for a slowly varying reference; it is not the
    finite-horizon optimum when ``v_R, omega_R`` change fast (the paper's path (a)).

    Parameters
    ----------
    q_x, q_y, q_theta : float  [1/m^2, 1/m^2, 1/rad^2]
        State weights (defaults by Bryson's rule, acceptable errors 0.05 m, 0.05 m, 0.1 rad).
    r_v, r_omega : float  [s^2/m^2, s^2/rad^2]
        Input weights (Bryson's rule, acceptable feedback 1 m/s and 2 rad/s).
    n_grid : int
        Riccati solutions per reference.
    v_floor : float  [m/s]
        See `lqr_gain`.
    """

    q_x: float = 400.0
    q_y: float = 400.0
    q_theta: float = 100.0
    r_v: float = 1.0
    r_omega: float = 0.25
    n_grid: int = 501
    v_floor: float = 0.05
    name: str = "lqr"

    def __post_init__(self):
        for key in ("q_x", "q_y", "q_theta", "r_v", "r_omega", "v_floor"):
            check_positive(key, getattr(self, key))
        check_count("n_grid", self.n_grid, low=2)
        object.__setattr__(self, "_table", None)

    @property
    def Q(self):
        return np.diag([self.q_x, self.q_y, self.q_theta])

    @property
    def R(self):
        return np.diag([self.r_v, self.r_omega])

    def gain(self, v_R, omega_R):
        """LQR gains at operating points, shape ``S + (2, 3)`` (see `lqr_gain`)."""
        return lqr_gain(v_R, omega_R, self.Q, self.R, v_floor=self.v_floor)

    def reset(self, reference, n_robots):
        T = float(reference.duration)
        times = np.linspace(0.0, T, int(self.n_grid))
        ref = reference.sample(times)
        vR = np.asarray(ref.v_R, dtype=float).reshape(len(times), -1)
        wR = np.asarray(ref.omega_R, dtype=float).reshape(len(times), -1)
        K = self.gain(vR, wR)
        rest = self.gain(0.0, 0.0)
        object.__setattr__(self, "_table", (times, K, rest))
        return super().reset(reference, n_robots)

    def _gains_now(self, t, ref, n):
        table = self._table
        if table is None:
            return self.gain(np.broadcast_to(ref.v_R, (n,)), np.broadcast_to(ref.omega_R, (n,)))
        times, K, rest = table
        if t < times[0] or t > times[-1]:
            return np.broadcast_to(rest, (n, 2, 3))
        j = min(int(np.searchsorted(times, t, side="right")) - 1, len(times) - 2)
        a = (t - times[j]) / (times[j + 1] - times[j])
        Kt = (1.0 - a) * K[j] + a * K[j + 1]
        return np.broadcast_to(Kt, (n, 2, 3))

    def feedback(self, t, e, ref, xc):
        K = self._gains_now(float(t), ref, e.shape[0])
        return -np.einsum("nij,nj->ni", K, e)

    def params(self):
        return {
            "q_x": self.q_x,
            "q_y": self.q_y,
            "q_theta": self.q_theta,
            "r_v": self.r_v,
            "r_omega": self.r_omega,
        }
