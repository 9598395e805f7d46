"""Differential-drive robot: kinematics, wheel limits, tracking error and its exact dynamics.

The robot is a type (2,0) wheeled mobile robot (two fixed driven wheels and a caster) with pose
``q = (x, y, theta)`` and inputs ``u = (v, omega)``.  See SPEC sections 1 and 3.

Every function takes one item (``(3,)``, ``(2,)``) or a batch on the leading axes and broadcasts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fuzzypdc._validation import check_positive
from fuzzypdc.errors import InvalidInputError

__all__ = [
    "DifferentialDrive",
    "unicycle_rhs",
    "wrap_angle",
    "rotation_to_robot",
    "tracking_error",
    "pose_from_error",
    "error_dynamics",
    "error_matrices",
    "feedforward",
    "sinc",
]


@dataclass(frozen=True)
class DifferentialDrive:
    """Differential-drive geometry and wheel-speed limit.

    Parameters
    ----------
    wheel_radius : float  [m]
        ``R_W``; ``v_r = omega_r R_W``, ``v_l = omega_l R_W``.
    half_track : float  [m]
        ``L_W``, half the distance between the driven wheels.
    wheel_speed_max : float  [rad/s]
        Largest wheel speed ``|omega_r|, |omega_l|``; ``inf`` (the paper's assumption) for none.

    Notes
    -----
    ``v = (v_r + v_l) / 2`` and ``omega = (v_r - v_l) / (2 L_W)`` (SPEC section 1).  A command that
    asks for more than the wheel limit is scaled as a whole, both wheels by the same factor, so the
    commanded curvature ``omega / v`` is kept.
    """

    wheel_radius: float = 0.05
    half_track: float = 0.15
    wheel_speed_max: float = float("inf")

    def __post_init__(self):
        check_positive("wheel_radius", self.wheel_radius)
        check_positive("half_track", self.half_track)
        limit = self.wheel_speed_max
        if (
            isinstance(limit, (bool, np.bool_))
            or not isinstance(limit, (int, float, np.number))
            or not float(limit) > 0
        ):
            raise InvalidInputError(
                f"wheel_speed_max: expected a number > 0 (or inf for no limit) "
                f"but found {self.wheel_speed_max!r}"
            )

    def to_wheels(self, u):
        """Wheel speeds ``(omega_r, omega_l)`` [rad/s] for commands ``u = (v, omega)``.

        Parameters
        ----------
        u : array_like, shape (..., 2)

        Returns
        -------
        numpy.ndarray, shape (..., 2)
        """
        u = np.asarray(u, dtype=float)
        v, w = u[..., 0], u[..., 1]
        return np.stack(
            [
                (v + self.half_track * w) / self.wheel_radius,
                (v - self.half_track * w) / self.wheel_radius,
            ],
            axis=-1,
        )

    def from_wheels(self, wheels):
        """Commands ``(v, omega)`` for wheel speeds ``(omega_r, omega_l)``, shape (..., 2)."""
        wheels = np.asarray(wheels, dtype=float)
        v_r = wheels[..., 0] * self.wheel_radius
        v_l = wheels[..., 1] * self.wheel_radius
        return np.stack([(v_r + v_l) / 2, (v_r - v_l) / (2 * self.half_track)], axis=-1)

    def saturate(self, u):
        """Scale commands so that both wheels respect ``wheel_speed_max``.

        Parameters
        ----------
        u : array_like, shape (..., 2)
            Commands ``(v, omega)``.

        Returns
        -------
        u_sat : numpy.ndarray, shape (..., 2)
            ``u * min(1, wheel_speed_max / max(|omega_r|, |omega_l|))``.
        saturated : numpy.ndarray of bool, shape (...)
            Where the limit was active.
        """
        u = np.asarray(u, dtype=float)
        if not np.isfinite(self.wheel_speed_max):
            return u, np.zeros(u.shape[:-1], dtype=bool)
        # peak wheel speed = (|v| + L |omega|) / R, without building the wheel array
        peak = (np.abs(u[..., 0]) + self.half_track * np.abs(u[..., 1])) / self.wheel_radius
        saturated = peak > self.wheel_speed_max
        scale = np.where(saturated, self.wheel_speed_max / np.where(saturated, peak, 1.0), 1.0)
        return u * scale[..., None], saturated


def unicycle_rhs(q, u):
    """Kinematics ``q' = (v cos theta, v sin theta, omega)`` (SPEC section 1).

    Parameters
    ----------
    q : array_like, shape (..., 3)
        Pose ``(x, y, theta)`` [m, m, rad].
    u : array_like, shape (..., 2)
        Commands ``(v, omega)`` [m/s, rad/s].

    Returns
    -------
    numpy.ndarray, shape (..., 3)
    """
    q = np.asarray(q, dtype=float)
    u = np.asarray(u, dtype=float)
    theta = q[..., 2]
    v = u[..., 0]
    return np.stack(
        [v * np.cos(theta), v * np.sin(theta), np.broadcast_to(u[..., 1], v.shape)], axis=-1
    )


def wrap_angle(a):
    """Wrap angles into ``(-pi, pi]``."""
    a = np.asarray(a, dtype=float)
    w = np.mod(a + np.pi, 2 * np.pi) - np.pi
    return np.where(w == -np.pi, np.pi, w)


def rotation_to_robot(theta):
    """``R(theta) = [[cos, sin], [-sin, cos]]``, world to robot frame, shape (..., 2, 2)."""
    c, s = np.cos(theta), np.sin(theta)
    return np.stack([np.stack([c, s], -1), np.stack([-s, c], -1)], -2)


def tracking_error(q, q_R):
    """Tracking error in the robot frame (SPEC section 3).

    ``[e_x, e_y] = R(theta) [x_R - x, y_R - y]``, ``e_theta = wrap(theta_R - theta)``.

    Parameters
    ----------
    q, q_R : array_like, shape (..., 3)
        Robot pose and reference pose.

    Returns
    -------
    numpy.ndarray, shape (..., 3)
    """
    q = np.asarray(q, dtype=float)
    q_R = np.asarray(q_R, dtype=float)
    dx = q_R[..., 0] - q[..., 0]
    dy = q_R[..., 1] - q[..., 1]
    c, s = np.cos(q[..., 2]), np.sin(q[..., 2])
    return np.stack(
        [c * dx + s * dy, -s * dx + c * dy, wrap_angle(q_R[..., 2] - q[..., 2])], axis=-1
    )


def pose_from_error(e, q_R):
    """The pose whose tracking error against ``q_R`` is ``e`` (inverse of `tracking_error`).

    Parameters
    ----------
    e : array_like, shape (..., 3)
    q_R : array_like, shape (..., 3)

    Returns
    -------
    numpy.ndarray, shape (..., 3)
    """
    e = np.asarray(e, dtype=float)
    q_R = np.asarray(q_R, dtype=float)
    theta = q_R[..., 2] - e[..., 2]
    c, s = np.cos(theta), np.sin(theta)
    # [dx, dy] = R(theta)^T [e_x, e_y]
    dx = c * e[..., 0] - s * e[..., 1]
    dy = s * e[..., 0] + c * e[..., 1]
    return np.stack([q_R[..., 0] - dx, q_R[..., 1] - dy, theta], axis=-1)


def error_dynamics(e, u, v_R, omega_R):
    """Exact nonlinear error dynamics (SPEC section 3, with correction 1 of section 10).

    ``e_x' = omega e_y - v + v_R cos e_theta``, ``e_y' = -omega e_x + v_R sin e_theta``,
    ``e_theta' = omega_R - omega``.

    Parameters
    ----------
    e : array_like, shape (..., 3)
    u : array_like, shape (..., 2)
        Applied commands ``(v, omega)``.
    v_R : array_like  [m/s]
    omega_R : array_like  [rad/s]

    Returns
    -------
    numpy.ndarray, shape (..., 3)
    """
    e = np.asarray(e, dtype=float)
    u = np.asarray(u, dtype=float)
    ex, ey, et = e[..., 0], e[..., 1], e[..., 2]
    v, w = u[..., 0], u[..., 1]
    return np.stack(
        [w * ey - v + v_R * np.cos(et), -w * ex + v_R * np.sin(et), omega_R - w + 0 * ex],
        axis=-1,
    )


def sinc(a):
    """``sin(a) / a`` with ``sinc(0) = 1`` (unnormalised, unlike `numpy.sinc`)."""
    return np.sinc(np.asarray(a, dtype=float) / np.pi)


def feedforward(e, v_R, omega_R):
    """Feedforward command ``u_F = (v_R cos e_theta, omega_R)`` (SPEC section 3)."""
    e = np.asarray(e, dtype=float)
    et = e[..., 2]
    return np.stack([v_R * np.cos(et), omega_R + 0 * et], axis=-1)


def error_matrices(e, v_R, omega_R):
    """Quasi-LPV form ``e' = A(z) e + B(z) u_B`` of the error dynamics (SPEC section 3).

    With ``u = u_F + u_B`` and the feedforward of `feedforward`, this is exact:

    ``A = [[0, omega_R, 0], [-omega_R, 0, v_R sinc(e_theta)], [0, 0, 0]]``,
    ``B = [[-1, e_y], [0, -e_x], [0, -1]]``.

    Parameters
    ----------
    e : array_like, shape (..., 3)
    v_R, omega_R : array_like
        Broadcast against ``e[..., 0]``.

    Returns
    -------
    A : numpy.ndarray, shape (..., 3, 3)
    B : numpy.ndarray, shape (..., 3, 2)
    """
    e = np.asarray(e, dtype=float)
    shape = np.broadcast_shapes(e.shape[:-1], np.shape(v_R), np.shape(omega_R))
    A = np.zeros(shape + (3, 3))
    B = np.zeros(shape + (3, 2))
    A[..., 0, 1] = omega_R
    A[..., 1, 0] = -np.asarray(omega_R)
    A[..., 1, 2] = v_R * sinc(e[..., 2])
    B[..., 0, 0] = -1.0
    B[..., 0, 1] = e[..., 1]
    B[..., 1, 1] = -e[..., 0]
    B[..., 2, 1] = -1.0
    return A, B
