"""Type-1 Parallel Distributed Compensation controller (SPEC sections 3 and 6).

Rule ``i``: IF ``z`` is rule ``i`` THEN ``u_B = -F_i e``; overall

    ``u = u_F + u_B``,  ``u_F = (v_R cos e_theta, omega_R)``,  ``u_B = -sum_i h_i(z) F_i e``,

with the firing strengths ``h_i`` of the T-S model (`fuzzypdc.ts.model.TSModel.firing_strengths`).
The batch of ``N`` errors is evaluated with two matrix products (``h @ F`` then the gain times
``e``), never a Python loop over rules or states.  With numba installed and the robot's default
premises, `PDCController.feedback` hands the evaluation to the compiled kernel
`fuzzypdc.robot._kernels.pdc_feedback`
(same grades, same product order; equal to rounding, checked in
``tests/test_pdc.py``), which also removes the per-call overhead of the single-state path.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from fuzzypdc._validation import as_array, check_finite, check_shape
from fuzzypdc.errors import InvalidInputError
from fuzzypdc.robot import _kernels
from fuzzypdc.robot.controllers.base import FeedbackController
from fuzzypdc.robot.tracking import premises as robot_premises
from fuzzypdc.ts.model import BOUND_RTOL, TSModel

__all__ = ["PDCController", "BlendedGainController", "RegionCounter"]


@dataclass
class RegionCounter:
    """Running count of controller evaluations whose premises left the model's bounds.

    Attributes
    ----------
    n_evaluations : int
        Errors evaluated (one per robot per call).
    n_outside : int
        Of those, how many had at least one premise out of bounds.
    n_outside_per_premise : numpy.ndarray of int, shape (p,)
    """

    n_evaluations: int = 0
    n_outside: int = 0
    n_outside_per_premise: np.ndarray | None = None

    @property
    def fraction_outside(self) -> float:
        """``n_outside / n_evaluations`` (0 before any evaluation)."""
        return self.n_outside / self.n_evaluations if self.n_evaluations else 0.0

    def clear(self) -> None:
        """Reset the counts."""
        self.n_evaluations = 0
        self.n_outside = 0
        self.n_outside_per_premise = None


class BlendedGainController(FeedbackController):
    """What every PDC controller shares: ``u_B = -sum_i k_i(z) F_i e`` for rule weights ``k``.

    Subclasses provide ``model``, ``premises``, ``monitor``, ``region_counter``, ``_F_flat``
    (``F`` as ``(r, m * n)``) and ``_kernel_args`` (None without a compiled path), and implement
    ``weights(z)``, ``_feedback_kernel(e, ref)`` (None to fall back to numpy) and ``_count(z)``.
    """

    def reset(self, reference, n_robots: int) -> np.ndarray:
        self.region_counter.clear()
        return super().reset(reference, n_robots)

    def gains(self, z) -> np.ndarray:
        """Blended gain ``K(z) = sum_i k_i(z) F_i``, shape (m, n) or (N, m, n)."""
        k = self.weights(z)
        m, n = self.model.n_inputs, self.model.n_states
        return (k @ self._F_flat).reshape(k.shape[:-1] + (m, n))

    def feedback_from_premises(self, z, e) -> np.ndarray:
        """``u_B = -K(z) e`` for premises ``z (N, p)`` and errors ``e (N, n)``, shape (N, m)."""
        K = self.gains(z)
        e = np.asarray(e, dtype=float)
        return -np.matmul(K, e[..., None])[..., 0]

    def feedback(self, t, e, ref, xc) -> np.ndarray:
        if self._kernel_args is not None and _kernels.AVAILABLE:
            u = self._feedback_kernel(e, ref)
            if u is not None:
                return u
        z = self.premises(e, ref)
        if self.monitor:
            self._count(z)
        return self.feedback_from_premises(z, e)


@dataclass(frozen=True, eq=False)
class PDCController(BlendedGainController):
    """Type-1 PDC tracking controller ``u = u_F - sum_i h_i(z) F_i e``.

    Parameters
    ----------
    model : TSModel
        The T-S model whose rules and firing strengths the controller shares (``r`` rules,
        ``p`` premises, ``n = 3`` states, ``m = 2`` inputs for the robot).
    F : array_like, shape (r, m, n)
        Rule gains, for example ``synthesize(model).F``.
    premises : callable, keyword-only
        ``premises(e, ref) -> z`` of shape ``(N, p)``; the default is the robot's
        `fuzzypdc.robot.tracking.premises` ``(omega_R, v_R sinc(e_theta), e_y, e_x)``.
    name : str, keyword-only
    monitor : bool, keyword-only
        Count evaluations whose premises leave the model's bounds (in ``region_counter``;
        outside them the certificate of the design does not apply).

    Notes
    -----
    As every controller (contract rule 5 of `Controller`), the command is not saturated here.
    """

    model: TSModel
    F: np.ndarray
    premises: Callable = field(default=robot_premises, kw_only=True)
    name: str = field(default="pdc-t1", kw_only=True)
    monitor: bool = field(default=True, kw_only=True)
    region_counter: RegionCounter = field(
        default_factory=RegionCounter, repr=False, compare=False, kw_only=True
    )

    def __post_init__(self):
        if not isinstance(self.model, TSModel):
            raise InvalidInputError(
                f"model: expected a fuzzypdc.ts.model.TSModel but found {type(self.model).__name__}"
            )
        r, n, m = self.model.n_rules, self.model.n_states, self.model.n_inputs
        F = check_finite("F", check_shape("F", as_array("F", self.F), (r, m, n)))
        F = F.copy()
        F.setflags(write=False)
        object.__setattr__(self, "F", F)
        if not callable(self.premises):
            raise InvalidInputError(
                f"premises: expected a callable premises(e, ref) -> z but found "
                f"{type(self.premises).__name__}"
            )
        # (r, m, n) -> (r, m * n): the blended gain of a batch is one matrix product h @ F
        flat = F.reshape(r, m * n)
        object.__setattr__(self, "_F_flat", flat)
        # Inputs of the compiled kernel, prepared once (the kernel knows the robot's premises).
        fast = (
            self.premises is robot_premises
            and (self.model.n_premises, n, m) == (4, 3, 2)
            and r == 16
        )
        object.__setattr__(self, "_kernel_args", None)
        if fast:
            low, high = self.model.low, self.model.high
            object.__setattr__(
                self,
                "_kernel_args",
                (
                    np.ascontiguousarray(low, dtype=float),
                    np.ascontiguousarray(high, dtype=float),
                    # the slack of PremiseVariable.contains, for the region counter
                    BOUND_RTOL * np.maximum(1.0, np.maximum(np.abs(low), np.abs(high))),
                    _kernels._bits_arg(np.ascontiguousarray(self.model.bits, dtype=float)),
                    np.ascontiguousarray(flat),
                ),
            )

    def weights(self, z) -> np.ndarray:
        """Rule weights ``h_i(z)``, the firing strengths of the model, shape (r,) or (N, r)."""
        return self.model.firing_strengths(z)

    def _feedback_kernel(self, e, ref):
        """The compiled kernel for ``e`` of shape (3,) or (N, 3); None to use the numpy path."""
        if type(e) is not np.ndarray or e.dtype != np.float64 or e.shape[-1:] != (3,):
            return None
        single = e.ndim == 1
        if single and not self.monitor:
            v, w = ref.v_R, ref.omega_R
            if type(v) is not float or type(w) is not float:
                v, w = np.asarray(v, dtype=float), np.asarray(w, dtype=float)
                if v.ndim or w.ndim:
                    return None
            low, high, _, bits, F6 = self._kernel_args
            u = _kernels._pdc_single(e[0], e[1], e[2], float(v), float(w), low, high, bits, F6)
            return np.array(u)
        if not (single or e.ndim == 2):
            return None
        n_rows = 1 if single else e.shape[0]
        v_R, omega_R = _rows(ref.v_R, n_rows), _rows(ref.omega_R, n_rows)
        if v_R is None or omega_R is None:
            return None
        low, high, slack, bits, F6 = self._kernel_args
        out = np.empty((n_rows, 2))
        ee = np.ascontiguousarray(e.reshape(n_rows, 3))
        if self.monitor:
            counts = np.zeros((1, 5), dtype=np.int64)
            _kernels._pdc_batch_counted(ee, v_R, omega_R, low, high, slack, bits, F6, out, counts)
            c = self.region_counter
            c.n_evaluations += n_rows
            c.n_outside += int(counts[0, 4])
            per = counts[0, :4].copy()
            c.n_outside_per_premise = (
                per if c.n_outside_per_premise is None else (c.n_outside_per_premise + per)
            )
        elif n_rows >= 2048:
            _kernels._pdc_batch_parallel(ee, v_R, omega_R, low, high, bits, F6, out)
        else:
            _kernels._pdc_batch_serial(ee, v_R, omega_R, low, high, bits, F6, out)
        return out[0] if single else out

    def params(self) -> dict:
        return {
            "n_rules": self.model.n_rules,
            "premises": list(self.model.names),
            "F": self.F.tolist(),
        }

    def _count(self, z) -> None:
        z = np.asarray(z, dtype=float).reshape(-1, self.model.n_premises)
        pvs = self.model.premises
        out = np.stack([~pv.contains(z[:, j]) for j, pv in enumerate(pvs)], axis=1)
        c = self.region_counter
        c.n_evaluations += z.shape[0]
        c.n_outside += int(out.any(axis=1).sum())
        per = out.sum(axis=0)
        c.n_outside_per_premise = (
            per if c.n_outside_per_premise is None else (c.n_outside_per_premise + per)
        )


def _rows(x, n_rows: int):
    """``x`` as a contiguous float array of shape (n_rows,), or None when it does not fit."""
    if type(x) is float:
        return np.full(n_rows, x)
    a = np.asarray(x, dtype=float)
    if a.ndim == 0:
        return np.full(n_rows, float(a))
    if a.shape == (n_rows,):
        return np.ascontiguousarray(a)
    return None
