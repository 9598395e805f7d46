"""The nonlinear tracking law of Kanayama, Kimura, Miyazaki and Noguchi (1990).

References
----------
.. [1] Y. Kanayama, Y. Kimura, F. Miyazaki, T. Noguchi, "A stable tracking control method for an
   autonomous mobile robot", Proc. IEEE Int. Conf. on Robotics and Automation, 1990,
   pp. 384-389.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fuzzypdc._validation import check_positive
from fuzzypdc.robot.controllers.base import Controller

__all__ = ["KanayamaController", "kanayama_lyapunov"]


@dataclass(frozen=True)
class KanayamaController(Controller):
    """Kanayama's stable tracking law [1]_.

    With the tracking error ``e = (e_x, e_y, e_theta)`` of SPEC section 3::

        v     = v_R cos(e_theta) + K_x e_x
        omega = omega_R + v_R (K_y e_y + K_theta sin(e_theta))

    Along the exact error dynamics the function of `kanayama_lyapunov`,
    ``V = (e_x^2 + e_y^2) / 2 + (1 - cos e_theta) / K_y``, has
    ``V' = -K_x e_x^2 - v_R K_theta sin^2(e_theta) / K_y <= 0`` for ``v_R >= 0`` (without wheel
    saturation); the paper proves uniform asymptotic stability for a reference that keeps moving.

    Parameters
    ----------
    K_x : float  [1/s]
        Longitudinal gain (the paper's example: 10).
    K_y : float  [1/m^2]
        Lateral gain (the paper's example: 64).
    K_theta : float  [1/m]
        Heading gain (the paper's example: 16, the critically damped ``2 sqrt(K_y)``).
    """

    K_x: float = 10.0
    K_y: float = 64.0
    K_theta: float = 16.0
    name: str = "kanayama"

    def __post_init__(self):
        for key in ("K_x", "K_y", "K_theta"):
            check_positive(key, getattr(self, key))

    def command(self, t, e, ref, xc):
        ex, ey, et = e[..., 0], e[..., 1], e[..., 2]
        v = ref.v_R * np.cos(et) + self.K_x * ex
        w = ref.omega_R + ref.v_R * (self.K_y * ey + self.K_theta * np.sin(et))
        return np.stack(np.broadcast_arrays(v, w), axis=-1)

    def lyapunov(self, e):
        """``V(e)`` of `kanayama_lyapunov` with this controller's ``K_y``."""
        return kanayama_lyapunov(e, K_y=self.K_y)

    def params(self):
        return {"K_x": self.K_x, "K_y": self.K_y, "K_theta": self.K_theta}


def kanayama_lyapunov(e, *, K_y):
    """``V = (e_x^2 + e_y^2) / 2 + (1 - cos e_theta) / K_y`` [1]_.

    Parameters
    ----------
    e : array_like, shape (..., 3)
    K_y : float  [1/m^2]

    Returns
    -------
    numpy.ndarray, shape (...)
    """
    e = np.asarray(e, dtype=float)
    return 0.5 * (e[..., 0] ** 2 + e[..., 1] ** 2) + (1.0 - np.cos(e[..., 2])) / K_y
