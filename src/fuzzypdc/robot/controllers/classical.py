"""The classical linear tracking controller of the paper (SPEC section 4)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fuzzypdc._validation import check_positive
from fuzzypdc.robot.controllers.base import FeedbackController

__all__ = ["ClassicalController", "classical_gains"]


def classical_gains(v_R, omega_R, *, zeta=0.6, g=0.1):
    """Gains of the classical controller (SPEC section 4, correction 5 of section 10).

    ``omega_n = sqrt(omega_R^2 + g v_R^2)``, ``k_1 = k_3 = 2 zeta omega_n``, ``k_2 = g |v_R|``.

    Parameters
    ----------
    v_R : array_like  [m/s]
    omega_R : array_like  [rad/s]
    zeta : float
        Damping of the linearised closed loop.
    g : float  [1/m^2 ... as in the paper: k_2 = g |v_R|]
        Weight of the lateral error.

    Returns
    -------
    k1, k2, k3 : numpy.ndarray
    """
    v_R = np.asarray(v_R, dtype=float)
    omega_R = np.asarray(omega_R, dtype=float)
    omega_n = np.sqrt(omega_R**2 + g * v_R**2)
    k1 = 2 * zeta * omega_n
    return k1, g * np.abs(v_R), k1.copy()


@dataclass(frozen=True)
class ClassicalController(FeedbackController):
    """Linear feedback on the linearised error model, gain-scheduled on the reference.

    ``u_1 = k_1 e_x``, ``u_2 = k_2 sign(v_R) e_y + k_3 e_theta`` with the gains of
    `classical_gains`; the linearised closed loop has the poles
    ``(s + 2 zeta omega_n)(s^2 + 2 zeta omega_n s + omega_n^2)``.

    Parameters
    ----------
    zeta : float
        Damping (the paper: 0.6).
    g : float
        Lateral weight (the paper: 0.1).
    """

    zeta: float = 0.6
    g: float = 0.1
    name: str = "classical"

    def __post_init__(self):
        check_positive("zeta", self.zeta)
        check_positive("g", self.g)

    def feedback(self, t, e, ref, xc):
        k1, k2, k3 = classical_gains(ref.v_R, ref.omega_R, zeta=self.zeta, g=self.g)
        u1 = k1 * e[..., 0]
        u2 = k2 * np.sign(ref.v_R) * e[..., 1] + k3 * e[..., 2]
        return np.stack([u1, u2], axis=-1)

    def linearised_gain(self, v_R, omega_R):
        """The feedback matrix ``K`` (``u_B = K e``) at one operating point, shape (2, 3)."""
        k1, k2, k3 = classical_gains(v_R, omega_R, zeta=self.zeta, g=self.g)
        return np.array([[k1, 0.0, 0.0], [0.0, k2 * np.sign(v_R), k3]], dtype=float)

    def params(self):
        return {"zeta": self.zeta, "g": self.g}
