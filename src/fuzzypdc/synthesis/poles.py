"""Closed-loop poles of the local and pair loops of a PDC design (SPEC section 8)."""

from __future__ import annotations

import numpy as np

from fuzzypdc._validation import as_array, check_finite, check_shape
from fuzzypdc.errors import InvalidInputError
from fuzzypdc.synthesis.frontend import model_arrays

__all__ = ["local_poles", "pair_poles", "pole_ranges"]


def local_poles(model, F) -> np.ndarray:
    """Eigenvalues of the local loops ``A_i - B_i F_i``.

    Parameters
    ----------
    model : object
        Anything with ``A (r, n, n)`` and ``B (r, n, m)``.
    F : array_like, shape (r, m, n)

    Returns
    -------
    ndarray of complex, shape (r, n)
    """
    A, B, F = _model_and_gains(model, F)
    return np.linalg.eigvals(A - B @ F)


def pair_poles(model, F) -> np.ndarray:
    """Eigenvalues of ``A_i - B_i F_j`` for every pair of rules.

    Returns
    -------
    ndarray of complex, shape (r, r, n)
        Entry ``[i, j]`` belongs to ``A_i - B_i F_j``.
    """
    A, B, F = _model_and_gains(model, F)
    return np.linalg.eigvals(A[:, None] - B[:, None] @ F[None, :])


def pole_ranges(poles) -> dict:
    """Real-part and damping ranges of a set of poles (SPEC section 8).

    Parameters
    ----------
    poles : array_like of complex, any shape

    Returns
    -------
    dict
        ``real_min, real_max, damping_min, damping_max`` with damping
        ``zeta = -Re(lambda)/|lambda|``; a pole at the origin counts as ``zeta = 0``.
    """
    lam = np.asarray(poles, dtype=complex).ravel()
    if lam.size == 0:
        raise InvalidInputError("poles: expected at least one pole but found none")
    mag = np.abs(lam)
    zeta = np.where(mag > 0, -lam.real / np.where(mag > 0, mag, 1.0), 0.0)
    return {
        "real_min": float(lam.real.min()),
        "real_max": float(lam.real.max()),
        "damping_min": float(zeta.min()),
        "damping_max": float(zeta.max()),
    }


def _model_and_gains(model, F) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    A, B = model_arrays(model)
    r, n, m = B.shape
    F = check_finite("F", check_shape("F", as_array("F", F), (r, m, n)))
    return A, B, F
