"""A plain-numpy evaluator of a controller card, for small boards (no numba, no cvxpy).

``CardController(card).command(e, v_R, omega_R)`` computes the robot's command exactly as the
Python controller of the card (`fuzzypdc.deploy.card.Card.controller`) does:

    ``z = (omega_R, v_R sinc(e_theta), e_y, e_x)``,
    ``u = (v_R cos e_theta, omega_R) - sum_i k_i(z) F_i e``,

with ``k = h`` (type-1 firing strengths on ``[low, high]``) or
``k = (1 - m) h^lower + m h^upper`` (IT2, footprints ``a_min, a_max, b_min, b_max``), and a flag
that says whether every premise lies inside the model's bounds (the certified T-S region; with
the relative slack ``1e-12`` of `fuzzypdc.ts.model.PremiseVariable.contains`).  Only numpy and
the card module (which needs numpy, scipy and jsonschema) are imported.
"""

from __future__ import annotations

import numpy as np

from fuzzypdc.deploy.card import Card, load_card
from fuzzypdc.errors import InvalidInputError

__all__ = ["CardController", "BOUND_RTOL"]

#: Relative slack of the region flag (as `fuzzypdc.ts.model.BOUND_RTOL`).
BOUND_RTOL = 1e-12


class CardController:
    """Evaluate a loaded card's control law with numpy.

    Parameters
    ----------
    card : Card or path-like
        A card from `fuzzypdc.deploy.card.load_card` (certificate re-run), or a card file, which
        is then loaded (and checked) by `load_card`.
    """

    def __init__(self, card):
        if not isinstance(card, Card):
            card = load_card(card)
        self.card = card
        g = card.data["gains"]
        self.kind = card.kind
        self.F = np.asarray(g["F"], dtype=float)  # (r, 2, 3)
        self._F_flat = self.F.reshape(self.F.shape[0], -1)
        prem = card.data["premises"]
        if self.kind == "type1":
            self.low = np.array([p["low"] for p in prem])
            self.high = np.array([p["high"] for p in prem])
            self.weight_m = None
        else:
            self.a_min, self.a_max, self.b_min, self.b_max = (
                np.array([p[k] for p in prem]) for k in ("a_min", "a_max", "b_min", "b_max")
            )
            self.low, self.high = self.a_min, self.b_max
            self.weight_m = float(g["weight_m"])
        self._slack = BOUND_RTOL * np.maximum(1.0, np.maximum(np.abs(self.low), np.abs(self.high)))

    def premises(self, e, v_R, omega_R) -> np.ndarray:
        """``z = (omega_R, v_R sinc(e_theta), e_y, e_x)``, shape (N, 4)."""
        z = np.empty(e.shape[:-1] + (4,))
        z[..., 0] = omega_R
        z[..., 1] = v_R * np.sinc(e[..., 2] / np.pi)
        z[..., 2] = e[..., 1]
        z[..., 3] = e[..., 0]
        return z

    def weights(self, z) -> np.ndarray:
        """Rule weights ``k_i(z)``, shape (N, 16)."""
        if self.kind == "type1":
            hi = np.clip((z - self.low) / (self.high - self.low), 0.0, 1.0)
            return _kron(1.0 - hi, hi)
        U = np.clip((z - self.a_min) / (self.b_min - self.a_min), 0.0, 1.0)
        L = np.minimum(np.clip((z - self.a_max) / (self.b_max - self.a_max), 0.0, 1.0), U)
        den_l = 1.0 - U + L
        safe = den_l > 0
        l_hi = np.where(safe, L / np.where(safe, den_l, 1.0), 0.5)
        l_lo = np.where(safe, (1.0 - U) / np.where(safe, den_l, 1.0), 0.5)
        den_u = 1.0 - L + U
        lower = _kron(l_lo, l_hi)
        upper = _kron((1.0 - L) / den_u, U / den_u)
        m = self.weight_m
        return (1.0 - m) * lower + m * upper

    def command(self, e, v_R, omega_R):
        """The command and the region flag.

        Parameters
        ----------
        e : array_like, shape (3,) or (N, 3)  [m, m, rad]
            Tracking errors ``(e_x, e_y, e_theta)``.
        v_R, omega_R : float or array_like, shape (N,)  [m/s], [rad/s]
            The reference's speed and turn rate.

        Returns
        -------
        u : numpy.ndarray, shape (2,) or (N, 2)  [m/s, rad/s]
            ``(v, omega)``, not saturated.
        inside : bool or numpy.ndarray of bool, shape (N,)
            Every premise inside the model's bounds (where the certificate applies).
        """
        e = np.asarray(e, dtype=float)
        if e.ndim not in (1, 2) or e.shape[-1] != 3:
            raise InvalidInputError(
                f"e: expected shape (3,) or (N, 3) = (e_x, e_y, e_theta) but found {e.shape}"
            )
        single = e.ndim == 1
        e2 = e.reshape(-1, 3)
        n = e2.shape[0]
        v = np.broadcast_to(np.asarray(v_R, dtype=float), (n,))
        w = np.broadcast_to(np.asarray(omega_R, dtype=float), (n,))
        z = self.premises(e2, v, w)
        if not np.all(np.isfinite(z)):
            raise InvalidInputError("e, v_R, omega_R: expected finite values but found nan or inf")
        k = self.weights(z)
        K = (k @ self._F_flat).reshape(n, 2, 3)
        u_B = -np.einsum("nij,nj->ni", K, e2)
        u = np.stack([v * np.cos(e2[:, 2]), w + 0 * e2[:, 2]], axis=-1) + u_B
        inside = np.all((z >= self.low - self._slack) & (z <= self.high + self._slack), axis=-1)
        if single:
            return u[0], bool(inside[0])
        return u, inside


def _kron(lo, hi) -> np.ndarray:
    """Rule products with ``z_1`` the most significant bit, shape (N, 2**p)."""
    h = np.ones((lo.shape[0], 1))
    for j in range(lo.shape[1]):
        g = np.stack([lo[:, j], hi[:, j]], axis=-1)
        h = (h[:, :, None] * g[:, None, :]).reshape(h.shape[0], -1)
    return h
