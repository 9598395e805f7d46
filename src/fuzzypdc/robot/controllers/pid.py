"""A PID tracking controller on the robot-frame errors, with conditional-integration anti-windup."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fuzzypdc._validation import check_positive
from fuzzypdc.robot.controllers.base import Controller
from fuzzypdc.robot.kinematics import DifferentialDrive, error_dynamics, feedforward

__all__ = ["PIDController"]

_GAINS = ("Kp_x", "Ki_x", "Kd_x", "Kp_y", "Ki_y", "Kd_y", "Kp_theta", "Ki_theta", "Kd_theta")


@dataclass(frozen=True)
class PIDController(Controller):
    """PID on the tracking errors of SPEC section 3, added to the feedforward.

    The law, with integrator states ``I = (I_x, I_y, I_theta)`` (``n_states = 3``)::

        v     = v_R cos(e_theta) + Kp_x e_x + Ki_x I_x + Kd_x de_x/dt
        omega = omega_R + sign(v_R) (Kp_y e_y + Ki_y I_y + Kd_y de_y/dt)
                        + Kp_theta e_theta + Ki_theta I_theta + Kd_theta de_theta/dt
        dI/dt = e            (frozen where anti-windup applies, see below)

    ``sign(v_R)`` keeps the lateral loop stabilising when the reference drives backwards, as in
    the classical law of SPEC section 4.

    Derivative.  ``de/dt`` is not differentiated from the measurement: it is the error rate that
    the exact error dynamics (SPEC section 3) give under the feedforward plus the proportional and
    integral terms, ``de/dt = f(e, u_F + u_PI, v_R, omega_R)``.  This needs no filter, amplifies
    no pose noise, gives no kick at ``t = 0`` and has no algebraic loop; on ``e_y`` it is the
    useful damping term ``v_R sin(e_theta) - omega e_x``.

    Anti-windup (conditional integration).  An integrator stops when its state has reached
    ``+-i_max`` and the error would push it further out; and, when ``robot`` is given, every
    integrator stops while the command asks more than the wheel limit (the plant will scale it).
    The command itself is never saturated here (controller contract, rule 5).

    Parameters
    ----------
    Kp_x, Ki_x, Kd_x : float  [1/s, 1/s^2, -]
        Longitudinal gains on ``e_x``.
    Kp_y, Ki_y, Kd_y : float  [rad/(m s), rad/(m s^2), rad/m]
        Lateral gains on ``e_y`` (into ``omega``).
    Kp_theta, Ki_theta, Kd_theta : float  [1/s, 1/s^2, -]
        Heading gains on ``e_theta``.
    i_max : float  [m s or rad s]
        Bound of each integrator state.
    robot : DifferentialDrive, optional
        Model whose wheel limit freezes the integrators while it is active.

    Notes
    -----
    Linearised at ``e = 0`` with ``Ki = Kd = 0`` on a straight reference at speed ``v_R > 0``,
    the lateral loop is ``s^2 + Kp_theta s + v_R Kp_y``: the defaults (``Kp_y = 16``,
    ``Kp_theta = 8``) are critically damped at ``omega_n = 4 rad/s`` for ``v_R = 1 m/s``.  There is
    no standard PID for this problem in the literature; these defaults are a hand-set start that
    the fair tuning of `fuzzypdc.study.tuning` then improves.
    """

    Kp_x: float = 4.0
    Ki_x: float = 0.5
    Kd_x: float = 0.0
    Kp_y: float = 16.0
    Ki_y: float = 1.0
    Kd_y: float = 0.0
    Kp_theta: float = 8.0
    Ki_theta: float = 0.0
    Kd_theta: float = 0.0
    i_max: float = 0.5
    robot: DifferentialDrive | None = None
    name: str = "pid"
    n_states: int = 3

    def __post_init__(self):
        for key in _GAINS:
            check_positive(key, getattr(self, key), allow_zero=True)
        check_positive("i_max", self.i_max)

    def _pi_terms(self, e, ref, xc):
        sgn = np.where(np.asarray(ref.v_R) < 0, -1.0, 1.0)
        u1 = self.Kp_x * e[..., 0] + self.Ki_x * xc[..., 0]
        u2 = (
            sgn * (self.Kp_y * e[..., 1] + self.Ki_y * xc[..., 1])
            + self.Kp_theta * e[..., 2]
            + self.Ki_theta * xc[..., 2]
        )
        return np.stack(np.broadcast_arrays(u1, u2), axis=-1), sgn

    def command(self, t, e, ref, xc):
        u_F = feedforward(e, ref.v_R, ref.omega_R)
        u_PI, sgn = self._pi_terms(e, ref, xc)
        de = error_dynamics(e, u_F + u_PI, ref.v_R, ref.omega_R)
        u1 = u_PI[..., 0] + self.Kd_x * de[..., 0]
        u2 = u_PI[..., 1] + sgn * self.Kd_y * de[..., 1] + self.Kd_theta * de[..., 2]
        return u_F + np.stack([u1, u2], axis=-1)

    def state_derivative(self, t, e, ref, xc):
        dI = np.array(e, dtype=float, copy=True)
        outward = (np.abs(xc) >= self.i_max) & (np.sign(dI) == np.sign(xc))
        dI[outward] = 0.0
        if self.robot is not None and np.isfinite(self.robot.wheel_speed_max):
            _, saturated = self.robot.saturate(self.command(t, e, ref, xc))
            dI[saturated] = 0.0
        return dI

    def params(self):
        out = {key: float(getattr(self, key)) for key in _GAINS}
        out["i_max"] = float(self.i_max)
        return out
