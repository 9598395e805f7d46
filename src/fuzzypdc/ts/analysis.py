"""Analysis of PDC designs: closed-loop poles and the certified region of a Lyapunov matrix.

Poles (SPEC section 8): the local loops ``A_i - B_i F_i`` and the cross loops ``A_i - B_i F_j``,
with real-part and damping ranges, ``zeta = -Re(lambda) / |lambda|``.  These describe the
vertices only; they are not a stability certificate for the blended closed loop, which comes
from the LMIs (SPEC section 6).

Certified region (SPEC sections 5 and 6): a design certified on the T-S region (the error box
``|e_k| <= b_k``) has ``V(e) = e^T P e`` decreasing wherever the premises are within bounds.  The
largest level set ``{e : e^T P e <= c}`` inside the box is then invariant, so a trajectory that
starts in it never leaves the box and the certificate applies to it.  A controller is only called
certified for a scenario whose initial error lies in this set; `box_excursion` measures, for a
simulated trajectory, whether and how far it left the box.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fuzzypdc._validation import as_array, check_finite, check_shape
from fuzzypdc.errors import InvalidInputError

__all__ = [
    "PoleAnalysis",
    "closed_loop_poles",
    "damping",
    "CertifiedRegion",
    "certified_region",
    "BoxExcursion",
    "box_excursion",
]

#: Relative symmetry tolerance on a Lyapunov matrix ``P``.
SYMMETRY_RTOL = 1e-8


def damping(poles) -> np.ndarray:
    """Damping ratio ``zeta = -Re(lambda) / |lambda|`` (NaN for a pole at the origin).

    Parameters
    ----------
    poles : array_like of complex, any shape

    Returns
    -------
    numpy.ndarray of float, same shape
    """
    lam = np.asarray(poles, dtype=complex)
    mag = np.abs(lam)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(mag > 0, -lam.real / np.where(mag > 0, mag, 1.0), np.nan)


@dataclass(frozen=True)
class PoleAnalysis:
    """Eigenvalues of the vertex closed loops of a PDC design.

    Attributes
    ----------
    local : numpy.ndarray of complex, shape (r, n)
        Eigenvalues of ``A_i - B_i F_i``, each row sorted by real then imaginary part.
    pairs : numpy.ndarray of complex, shape (r, r, n)
        ``pairs[i, j]`` holds the eigenvalues of ``A_i - B_i F_j`` (``pairs[i, i] == local[i]``).
    """

    local: np.ndarray
    pairs: np.ndarray

    @property
    def local_real_range(self) -> tuple[float, float]:
        """``(min, max)`` of ``Re(lambda)`` over the local loops [1/s]."""
        return _range(self.local.real)

    @property
    def local_damping_range(self) -> tuple[float, float]:
        """``(min, max)`` of the damping ratio over the local loops (NaN poles ignored)."""
        return _range(damping(self.local))

    @property
    def pair_real_range(self) -> tuple[float, float]:
        """``(min, max)`` of ``Re(lambda)`` over every ``A_i - B_i F_j`` [1/s]."""
        return _range(self.pairs.real)

    @property
    def pair_damping_range(self) -> tuple[float, float]:
        """``(min, max)`` of the damping ratio over every ``A_i - B_i F_j``."""
        return _range(damping(self.pairs))

    @property
    def local_stable(self) -> bool:
        """Every local loop is Hurwitz."""
        return bool((self.local.real < 0).all())

    @property
    def pairs_stable(self) -> bool:
        """Every cross loop ``A_i - B_i F_j`` is Hurwitz (not needed for stability)."""
        return bool((self.pairs.real < 0).all())

    def summary(self) -> dict:
        """JSON-able summary: ranges and stability flags."""
        return {
            "local_real_range": list(self.local_real_range),
            "local_damping_range": list(self.local_damping_range),
            "pair_real_range": list(self.pair_real_range),
            "pair_damping_range": list(self.pair_damping_range),
            "local_stable": self.local_stable,
            "pairs_stable": self.pairs_stable,
        }


def closed_loop_poles(model, F) -> PoleAnalysis:
    """Poles of the local and cross closed loops of a PDC design (SPEC section 8).

    Parameters
    ----------
    model : TSModel or any object with ``A (r, n, n)`` and ``B (r, n, m)``
    F : array_like, shape (r, m, n)
        Rule gains, ``u = -sum_j h_j F_j x``.

    Returns
    -------
    PoleAnalysis
    """
    A = as_array("A", model.A)
    r = A.shape[0] if A.ndim == 3 else -1
    check_shape("A", A, (r, None, None))
    n = A.shape[1]
    check_shape("A", A, (r, n, n))
    B = check_shape("B", as_array("B", model.B), (r, n, None))
    m = B.shape[2]
    F = check_finite("F", check_shape("F", as_array("F", F), (r, m, n)))
    closed = A[:, None] - np.einsum("iab,jbc->ijac", B, F)
    pairs = _sorted_eigvals(closed)
    local = pairs[np.arange(r), np.arange(r)].copy()
    return PoleAnalysis(local=local, pairs=pairs)


@dataclass(frozen=True, eq=False)
class CertifiedRegion:
    """The largest level set ``{e : e^T P e <= level}`` inside the box ``|e_k| <= box[k]``.

    Build it with `certified_region`.

    Attributes
    ----------
    P : numpy.ndarray, shape (n, n)
        Lyapunov matrix (symmetric positive definite).
    box : numpy.ndarray, shape (n,)
        Half widths ``b_k`` of the box, in the state's units.
    level : float
        ``c = min_k b_k^2 / (P^{-1})_kk``.
    binding : int
        The ``k`` attaining the minimum: the ellipsoid touches the faces ``|e_k| = b_k``.
    """

    P: np.ndarray
    box: np.ndarray
    level: float
    binding: int

    @property
    def n_states(self) -> int:
        """``n``."""
        return self.P.shape[0]

    def value(self, e) -> np.ndarray:
        """``V(e) = e^T P e`` for ``e`` of shape (n,) or (N, n)."""
        e = self._check_e(e)
        return np.einsum("...a,ab,...b->...", e, self.P, e)

    def contains(self, e) -> np.ndarray:
        """Whether ``e^T P e <= level``: shape () for one error, (N,) for a batch.

        A scenario's initial error inside this set is covered by the design's certificate.
        """
        return self.value(e) <= self.level * (1.0 + 1e-12)

    def touch_point(self) -> np.ndarray:
        """A boundary point where the ellipsoid touches the box: ``e[binding] = box[binding]``.

        Returns
        -------
        numpy.ndarray, shape (n,)
            ``sqrt(c) P^{-1} u_k / sqrt((P^{-1})_kk)`` with ``k = binding``.
        """
        Pinv = np.linalg.inv(self.P)
        k = self.binding
        return np.sqrt(self.level) * Pinv[:, k] / np.sqrt(Pinv[k, k])

    def boundary_points(self, n_points: int, *, seed=None) -> np.ndarray:
        """Random points on the ellipsoid ``e^T P e = level``, shape (n_points, n)."""
        rng = np.random.default_rng(seed)
        u = rng.standard_normal((int(n_points), self.n_states))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        L = np.linalg.cholesky(self.P)
        # e = sqrt(c) L^{-T} u gives e^T P e = c |u|^2 = c
        return np.sqrt(self.level) * np.linalg.solve(L.T, u.T).T

    def semi_axes(self) -> np.ndarray:
        """Largest ``|e_k|`` on the set, per state, shape (n,): ``sqrt(c (P^{-1})_kk)``."""
        return np.sqrt(self.level * np.diag(np.linalg.inv(self.P)))

    def _check_e(self, e) -> np.ndarray:
        e = as_array("e", e)
        if e.ndim == 0 or e.shape[-1] != self.n_states:
            raise InvalidInputError(
                f"e: expected shape (..., {self.n_states}) but found {tuple(e.shape)}"
            )
        return e


def certified_region(P, box) -> CertifiedRegion:
    """Largest level set of ``V = e^T P e`` inside the box ``|e_k| <= b_k``.

    On ``{e^T P e <= c}`` the largest ``|e_k|`` is ``sqrt(c (P^{-1})_kk)``, so the set lies in the
    box if and only if ``c <= b_k^2 / (P^{-1})_kk`` for every ``k``.

    Parameters
    ----------
    P : array_like, shape (n, n)
        Symmetric positive definite Lyapunov matrix of a certified design.
    box : array_like, shape (n,)
        Half widths ``b_k > 0`` (for the robot ``fuzzypdc.robot.tracking.ERROR_BOX`` [m, m, rad]).

    Returns
    -------
    CertifiedRegion
    """
    P = check_finite("P", as_array("P", P, ndim=2))
    n = P.shape[0]
    check_shape("P", P, (n, n))
    asym = float(np.abs(P - P.T).max())
    if asym > SYMMETRY_RTOL * max(1.0, float(np.abs(P).max())):
        raise InvalidInputError(f"P: expected a symmetric matrix but found asymmetry {asym:.3g}")
    P = 0.5 * (P + P.T)
    lam_min = float(np.linalg.eigvalsh(P).min())
    if not lam_min > 0:
        raise InvalidInputError(
            f"P: expected a positive definite matrix but found lambda_min = {lam_min:.3g}; "
            "only a certified design's P defines a region"
        )
    box = check_finite("box", check_shape("box", as_array("box", box), (n,)))
    if (box <= 0).any():
        raise InvalidInputError(f"box: expected half widths > 0 but found {box.tolist()}")
    limits = box**2 / np.diag(np.linalg.inv(P))
    k = int(np.argmin(limits))
    P.setflags(write=False)
    box = box.copy()
    box.setflags(write=False)
    return CertifiedRegion(P=P, box=box, level=float(limits[k]), binding=k)


@dataclass(frozen=True)
class BoxExcursion:
    """Whether and how far a simulated trajectory left the box ``|e_k| <= b_k``.

    Attributes (shapes for ``e`` of shape (K, N, n); drop ``N`` for (K, n))
    ----------
    left : numpy.ndarray of bool, shape (N,)
        The trajectory left the box at some sample.
    fraction_outside : numpy.ndarray, shape (N,)
        Fraction of the time samples spent outside (the fraction of time on a uniform grid).
    max_excursion : numpy.ndarray, shape (N, n)
        Largest ``|e_k| - b_k`` beyond the box per state (0 if never out), state units.
    max_ratio : numpy.ndarray, shape (N,)
        Largest ``max_k |e_k| / b_k`` over time (> 1 means it left).
    first_exit_index : numpy.ndarray of int, shape (N,)
        First sample outside the box, -1 if never.
    first_exit_time : numpy.ndarray, shape (N,) or None
        ``t[first_exit_index]`` (NaN if never); None when no time grid was given.
    """

    left: np.ndarray
    fraction_outside: np.ndarray
    max_excursion: np.ndarray
    max_ratio: np.ndarray
    first_exit_index: np.ndarray
    first_exit_time: np.ndarray | None


def box_excursion(e, box, *, t=None) -> BoxExcursion:
    """Measure how a trajectory ``e`` leaves the box ``|e_k| <= b_k``.

    Parameters
    ----------
    e : array_like, shape (K, N, n) or (K, n)
        Errors over ``K`` time samples (for the robot ``(e_x, e_y, e_theta)`` [m, m, rad]).
    box : array_like, shape (n,)
        Half widths ``b_k > 0``.
    t : array_like, shape (K,), optional
        Sample times [s], to report the first exit as a time.

    Returns
    -------
    BoxExcursion
    """
    e = check_finite("e", as_array("e", e, ndim=(2, 3)))
    n = e.shape[-1]
    box = check_finite("box", check_shape("box", as_array("box", box), (n,)))
    if (box <= 0).any():
        raise InvalidInputError(f"box: expected half widths > 0 but found {box.tolist()}")
    K = e.shape[0]
    over = np.abs(e) - box  # (K, ..., n)
    out = (over > 0).any(axis=-1)  # (K, ...)
    left = out.any(axis=0)
    first = np.where(left, np.argmax(out, axis=0), -1)
    first_time = None
    if t is not None:
        t = check_shape("t", as_array("t", t), (K,))
        first_time = np.where(left, t[np.maximum(first, 0)], np.nan)
    return BoxExcursion(
        left=left,
        fraction_outside=out.mean(axis=0),
        max_excursion=np.maximum(over, 0.0).max(axis=0),
        max_ratio=(np.abs(e) / box).max(axis=-1).max(axis=0),
        first_exit_index=first,
        first_exit_time=first_time,
    )


def _range(values) -> tuple[float, float]:
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return (float("nan"), float("nan"))
    return (float(v.min()), float(v.max()))


def _sorted_eigvals(mats) -> np.ndarray:
    # numpy orders complex numbers by real part, then imaginary part
    return np.sort(np.linalg.eigvals(mats), axis=-1)
