"""The Lyapunov-based nonlinear tracking law with ``sinc(e_theta)`` ("Ramsete" in FRC / WPILib).

References
----------
.. [1] C. Samson, "Time-varying feedback stabilization of car-like wheeled mobile robots",
   Int. J. Robotics Research 12(1), 1993 (the family of laws).
.. [2] A. De Luca, G. Oriolo, M. Vendittelli, "Control of wheeled mobile robots: an experimental
   overview", in *Ramsete: Articulated and Mobile Robotics for Services and Technologies*,
   LNCIS 270, Springer, 2001 (the law and the gain choice ``k = 2 zeta omega_n``).
.. [3] WPILib, ``RamseteController`` (defaults ``b = 2 rad^2/m^2``, ``zeta = 0.7 1/rad``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fuzzypdc._validation import check_positive
from fuzzypdc.robot.controllers.base import Controller
from fuzzypdc.robot.kinematics import sinc

__all__ = ["RamseteController", "ramsete_gain", "ramsete_lyapunov"]


def ramsete_gain(v_R, omega_R, *, b, zeta):
    """``k = 2 zeta sqrt(omega_R^2 + b v_R^2)``, the gain of `RamseteController` [1/s]."""
    return 2.0 * zeta * np.sqrt(np.asarray(omega_R) ** 2 + b * np.asarray(v_R) ** 2)


@dataclass(frozen=True)
class RamseteController(Controller):
    """The sinc(e_theta) law of [2]_ in the form WPILib uses [3]_.

    ::

        v     = v_R cos(e_theta) + k e_x
        omega = omega_R + b v_R sinc(e_theta) e_y + k e_theta
        k     = 2 zeta sqrt(omega_R^2 + b v_R^2)

    Along the exact error dynamics (SPEC section 3) the function of `ramsete_lyapunov`,
    ``V = (e_x^2 + e_y^2) / 2 + e_theta^2 / (2 b)``, has ``V' = -k (e_x^2 + e_theta^2 / b) <= 0``
    for any sign of ``v_R`` (without wheel saturation): the ``e_y`` terms cancel exactly, which is
    what the ``sinc`` is for.  Linearised at ``e = 0`` on a constant reference, the poles are
    ``-k`` and the roots of ``s^2 + k s + omega_R^2 + b v_R^2``, damping ``zeta``.

    Parameters
    ----------
    b : float  [rad^2/m^2]
        Lateral weight, ``> 0`` (WPILib: 2.0).
    zeta : float  [1/rad]
        Damping, usually in ``(0, 1)`` (WPILib: 0.7).
    """

    b: float = 2.0
    zeta: float = 0.7
    name: str = "ramsete"

    def __post_init__(self):
        check_positive("b", self.b)
        check_positive("zeta", self.zeta)

    def command(self, t, e, ref, xc):
        ex, ey, et = e[..., 0], e[..., 1], e[..., 2]
        k = ramsete_gain(ref.v_R, ref.omega_R, b=self.b, zeta=self.zeta)
        v = ref.v_R * np.cos(et) + k * ex
        w = ref.omega_R + self.b * ref.v_R * sinc(et) * ey + k * et
        return np.stack(np.broadcast_arrays(v, w), axis=-1)

    def lyapunov(self, e):
        """``V(e)`` of `ramsete_lyapunov` with this controller's ``b``."""
        return ramsete_lyapunov(e, b=self.b)

    def params(self):
        return {"b": self.b, "zeta": self.zeta}


def ramsete_lyapunov(e, *, b):
    """``V = (e_x^2 + e_y^2) / 2 + e_theta^2 / (2 b)``.

    Parameters
    ----------
    e : array_like, shape (..., 3)
    b : float  [rad^2/m^2]

    Returns
    -------
    numpy.ndarray, shape (...)
    """
    e = np.asarray(e, dtype=float)
    return 0.5 * (e[..., 0] ** 2 + e[..., 1] ** 2) + 0.5 * e[..., 2] ** 2 / b
