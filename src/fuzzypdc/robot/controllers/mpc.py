"""Nonlinear model-predictive tracking control (CasADi multiple shooting, IPOPT).

The optional dependency is imported lazily: ``pip install fuzzypdc[mpc]`` installs CasADi.

References
----------
.. [1] J. A. E. Andersson, J. Gillis, G. Horn, J. B. Rawlings, M. Diehl, "CasADi: a software
   framework for nonlinear optimization and optimal control", Math. Prog. Comp. 11, 2019.
.. [2] A. Waechter, L. T. Biegler, "On the implementation of an interior-point filter line-search
   algorithm for large-scale nonlinear programming", Math. Programming 106, 2006 (IPOPT).
.. [3] H. G. Bock, K. J. Plitt, "A multiple shooting algorithm for direct solution of optimal
   control problems", IFAC World Congress, 1984.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fuzzypdc._validation import check_count, check_positive
from fuzzypdc.errors import InvalidInputError, SolverError
from fuzzypdc.robot.controllers.base import Controller
from fuzzypdc.robot.kinematics import DifferentialDrive, pose_from_error

__all__ = ["MPCController", "require_casadi"]


def require_casadi():
    """Import CasADi, or raise an `ImportError` that says how to install it."""
    try:
        import casadi
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "MPCController needs CasADi, an optional dependency: pip install fuzzypdc[mpc] "
            "(or pip install casadi)"
        ) from exc
    return casadi


@dataclass(frozen=True)
class MPCController(Controller):
    """Nonlinear MPC with the wheel-speed limit as a hard constraint, held at ``sample_time``.

    At each sample ``t_0`` the controller rebuilds the pose ``q_0`` from the measured error and
    the reference pose, and solves, over ``N`` steps of ``h = sample_time``::

        min   sum_{k=1..N} e_k^T Q e_k + sum_{k=0..N-1} (u_k - u_R,k)^T R (u_k - u_R,k)
              + (N_f - 1) e_N^T Q e_N
        s.t.  q_{k+1} = RK4_h(q_k, u_k)       (unicycle of SPEC section 1, multiple shooting [3]_)
              |v_k| / R_W + L_W |omega_k| / R_W <= omega_wheel_max (1 - margin)
              q_0 = measured pose

    with ``e_k = (R(theta_k) (p_R,k - p_k), theta_R,k - theta_k)`` the tracking error at the
    reference sample ``t_0 + k h`` and ``u_R,k = (v_R, omega_R)`` there.  The wheel constraint is
    the exact polytope ``|v +- L_W omega| <= R_W omega_wheel_max`` of the robot's
    `~fuzzypdc.robot.kinematics.DifferentialDrive` limit,
    written as four linear inequalities.  The first
    input is applied and held (zero-order hold); the solution shifted by one step warm-starts
    the next solve.  Robots of a batch are solved one after another.

    Parameters
    ----------
    robot : DifferentialDrive
        The controller's model; its ``wheel_speed_max`` becomes the constraint (none if infinite).
    horizon : int
        ``N``, prediction steps.
    sample_time : float  [s]
        ``h``; the simulation step must divide it.
    q_x, q_y, q_theta : float
        ``Q = diag(q_x, q_y, q_theta)`` (the LQR defaults).
    r_v, r_omega : float
        ``R = diag(r_v, r_omega)``.
    terminal_weight : float
        ``N_f``: the last error is weighted ``N_f`` times.
    margin : float
        Relative tightening of the wheel limit, so that the solver's constraint tolerance never
        lets a wheel exceed the plant's limit.
    max_iter : int
        IPOPT iteration limit per solve.
    """

    robot: DifferentialDrive = DifferentialDrive()
    horizon: int = 10
    sample_time: float = 0.02
    q_x: float = 400.0
    q_y: float = 400.0
    q_theta: float = 100.0
    r_v: float = 1.0
    r_omega: float = 0.25
    terminal_weight: float = 5.0
    margin: float = 1e-6
    max_iter: int = 100
    name: str = "mpc"

    def __post_init__(self):
        check_count("horizon", self.horizon)
        check_count("max_iter", self.max_iter)
        check_positive("sample_time", self.sample_time)
        for key in ("q_x", "q_y", "q_theta", "r_v", "r_omega", "terminal_weight"):
            check_positive(key, getattr(self, key))
        check_positive("margin", self.margin, allow_zero=True)
        object.__setattr__(self, "_solver", None)
        object.__setattr__(self, "_reference", None)
        object.__setattr__(self, "_warm", None)
        object.__setattr__(self, "_stats", {"solves": 0, "failures": 0})

    # -- the NLP ---------------------------------------------------------------------------

    def _build(self):
        ca = require_casadi()
        N, h = int(self.horizon), float(self.sample_time)
        X = ca.SX.sym("X", 3, N + 1)
        U = ca.SX.sym("U", 2, N)
        # parameters: q0 (3), reference poses (3 x N+1), reference inputs (2 x N)
        P = ca.SX.sym("P", 3 + 3 * (N + 1) + 2 * N)
        q0 = P[0:3]
        qR = ca.reshape(P[3 : 3 + 3 * (N + 1)], 3, N + 1)
        uR = ca.reshape(P[3 + 3 * (N + 1) :], 2, N)
        Q = ca.diag(ca.DM([self.q_x, self.q_y, self.q_theta]))
        R = ca.diag(ca.DM([self.r_v, self.r_omega]))

        def f(q, u):
            return ca.vertcat(u[0] * ca.cos(q[2]), u[0] * ca.sin(q[2]), u[1])

        def err(q, r):
            dx, dy = r[0] - q[0], r[1] - q[1]
            c, s = ca.cos(q[2]), ca.sin(q[2])
            return ca.vertcat(c * dx + s * dy, -s * dx + c * dy, r[2] - q[2])

        J = 0
        g = [X[:, 0] - q0]
        for k in range(N):
            q, u = X[:, k], U[:, k]
            k1 = f(q, u)
            k2 = f(q + h / 2 * k1, u)
            k3 = f(q + h / 2 * k2, u)
            k4 = f(q + h * k3, u)
            g.append(X[:, k + 1] - (q + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)))
            du = u - uR[:, k]
            ek = err(X[:, k + 1], qR[:, k + 1])
            w = self.terminal_weight if k == N - 1 else 1.0
            J += w * ca.mtimes([ek.T, Q, ek]) + ca.mtimes([du.T, R, du])
        n_eq = 3 * (N + 1)
        lim = self.robot.wheel_speed_max
        if np.isfinite(lim):
            a = self.robot.wheel_radius * lim * (1.0 - self.margin)
            for k in range(N):
                v, w_ = U[0, k], U[1, k]
                L = self.robot.half_track
                g += [v + L * w_, v - L * w_]
            lbg = np.r_[np.zeros(n_eq), -a * np.ones(2 * N)]
            ubg = np.r_[np.zeros(n_eq), a * np.ones(2 * N)]
        else:
            lbg = ubg = np.zeros(n_eq)
        nlp = {"x": ca.vertcat(ca.vec(X), ca.vec(U)), "f": J, "g": ca.vertcat(*g), "p": P}
        opts = {
            "ipopt.print_level": 0,
            "ipopt.max_iter": int(self.max_iter),
            "ipopt.tol": 1e-8,
            "ipopt.warm_start_init_point": "yes",
            "print_time": False,
        }
        solver = ca.nlpsol("mpc", "ipopt", nlp, opts)
        return solver, lbg, ubg

    # -- the protocol ----------------------------------------------------------------------

    def reset(self, reference, n_robots):
        if self._solver is None:
            object.__setattr__(self, "_solver", self._build())
        object.__setattr__(self, "_reference", reference)
        object.__setattr__(self, "_warm", [None] * n_robots)
        return super().reset(reference, n_robots)

    def command(self, t, e, ref, xc):
        if self._reference is None:
            raise InvalidInputError(
                "MPCController: call reset(reference, n_robots) first (simulate does); the "
                "controller needs the reference over its prediction horizon"
            )
        solver, lbg, ubg = self._solver
        N, h = int(self.horizon), float(self.sample_time)
        e = np.atleast_2d(np.asarray(e, dtype=float))
        n = e.shape[0]
        times = float(t) + h * np.arange(N + 1)
        fut = self._reference.sample(times)
        qR = np.stack(
            [
                np.asarray(getattr(fut, k), dtype=float).reshape(N + 1, -1)
                for k in ("x_R", "y_R", "theta_R")
            ],
            axis=-1,
        )  # (N+1, M, 3)
        uR = np.stack(
            [
                np.asarray(getattr(fut, k), dtype=float).reshape(N + 1, -1)
                for k in ("v_R", "omega_R")
            ],
            axis=-1,
        )
        q0 = pose_from_error(e, np.broadcast_to(qR[0], (n, 3)))
        out = np.empty((n, 2))
        for i in range(n):
            m = i if qR.shape[1] > 1 else 0
            p = np.r_[q0[i], qR[:, m].T.ravel(order="F"), uR[:N, m].T.ravel(order="F")]
            x0 = self._initial_guess(i, q0[i], qR[:, m], uR[:N, m])
            sol = solver(x0=x0, p=p, lbg=lbg, ubg=ubg)
            self._stats["solves"] += 1
            if not solver.stats().get("success", False):
                self._stats["failures"] += 1
            z = np.asarray(sol["x"]).ravel()
            if not np.all(np.isfinite(z)):
                raise SolverError(f"MPCController: IPOPT returned non-finite values at t={t}")
            X = z[: 3 * (N + 1)].reshape(N + 1, 3)
            U = z[3 * (N + 1) :].reshape(N, 2)
            self._warm[i] = (X, U)
            out[i] = U[0]
        return out

    def _initial_guess(self, i, q0, qR, uR):
        N = int(self.horizon)
        warm = self._warm[i]
        if warm is None:
            X = np.array(qR, dtype=float)
            X[0] = q0
            U = np.array(uR, dtype=float)
        else:
            X0, U0 = warm
            X = np.vstack([X0[1:], X0[-1:]])
            X[0] = q0
            U = np.vstack([U0[1:], U0[-1:]])
        # casadi's vec() is column-major: X (3, N+1) stacked by columns = rows of X here
        return np.r_[X.reshape(N + 1, 3).ravel(), U.reshape(N, 2).ravel()]

    @property
    def stats(self):
        """Counts of IPOPT solves and of solves that did not report success."""
        return dict(self._stats)

    def params(self):
        return {
            "horizon": int(self.horizon),
            "sample_time": float(self.sample_time),
            "q_x": self.q_x,
            "q_y": self.q_y,
            "q_theta": self.q_theta,
            "r_v": self.r_v,
            "r_omega": self.r_omega,
            "terminal_weight": self.terminal_weight,
        }
