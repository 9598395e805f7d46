"""Type-1 Parallel Distributed Compensation tracking controller (SPEC sections 3 and 6).

Rule ``i``: IF ``z`` is rule ``i`` THEN ``u_B = -F_i e``; overall

    ``u = u_F + u_B``,  ``u_F = (v_R cos e_theta, omega_R)``,  ``u_B = -sum_i h_i(z) F_i e``,

with the firing strengths ``h_i`` of the T-S model (`fuzzypdc.ts.model.TSModel.firing_strengths`).
The feedback ``u_B`` is the generic `fuzzypdc.pdc.PDCLaw` with the robot's premise function
``z = premises(e, ref)`` (`fuzzypdc.robot.tracking.premises` by default); this module adds the
feedforward, the `Controller` protocol and the hand-off to compiled code.  With numba installed
and the robot's default premises, `PDCController.feedback` hands the evaluation to the compiled
kernels of `fuzzypdc.robot._kernels` (same grades, same product order; equal to rounding, checked
in ``tests/test_pdc.py`` and ``tests/test_kernels.py``), which also removes the per-call overhead
of the single-state path, and `PDCController.kernel_spec` lets the simulator run the whole closed
loop compiled.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from fuzzypdc.errors import InvalidInputError
from fuzzypdc.pdc.law import PDCLaw, RegionMonitor
from fuzzypdc.robot import _kernels
from fuzzypdc.robot.controllers.base import FeedbackController
from fuzzypdc.ts.model import BOUND_RTOL, TSModel

__all__ = ["PDCController", "BlendedGainController", "RegionCounter"]

#: The running count of evaluations outside the model's bounds: `fuzzypdc.pdc.RegionMonitor`.
RegionCounter = RegionMonitor


class BlendedGainController(FeedbackController):
    """What every PDC controller shares: ``u_B = -sum_i k_i(z) F_i e`` for rule weights ``k``.

    Subclasses set ``law`` (a `fuzzypdc.pdc.PDCLaw` or `fuzzypdc.pdc.IT2PDCLaw` sharing
    ``region_counter``), ``premises``, ``monitor`` and ``_kernel_args`` (None without a
    compiled path), and implement ``_feedback_kernel(e, ref)`` (None to fall back to numpy).
    """

    def reset(self, reference, n_robots: int) -> np.ndarray:
        self.region_counter.clear()
        return super().reset(reference, n_robots)

    def command(self, t, e, ref, xc) -> np.ndarray:
        if not (hasattr(ref, "v_R") and hasattr(ref, "omega_R")) or np.shape(e)[-1:] != (3,):
            raise InvalidInputError(
                f"ref: expected the robot's reference sample (v_R, omega_R) and tracking errors "
                f"e of shape (N, 3) but found ref of type {type(ref).__name__} and e of shape "
                f"{np.shape(e)}; {type(self).__name__} is the robot's tracking controller "
                "(feedforward plus PDC feedback of the tracking error). For your own plant use "
                "u = fuzzypdc.pdc.PDCLaw(model, F, premises)(x) (IT2PDCLaw for interval type-2) "
                "and fuzzypdc.pdc.simulate(f, law, x0, t_final=...)"
            )
        return super().command(t, e, ref, xc)

    def weights(self, z) -> np.ndarray:
        """Rule weights ``k_i(z)``, shape (r,) or (N, r)."""
        return self.law.weights(z)

    def gains(self, z) -> np.ndarray:
        """Blended gain ``K(z) = sum_i k_i(z) F_i``, shape (m, n) or (N, m, n)."""
        return self.law.gains(z)

    def feedback_from_premises(self, z, e) -> np.ndarray:
        """``u_B = -K(z) e`` for premises ``z (N, p)`` and errors ``e (N, n)``, shape (N, m)."""
        return self.law.feedback_from_premises(z, e)

    def feedback(self, t, e, ref, xc) -> np.ndarray:
        if self._kernel_args is not None and _kernels.AVAILABLE:
            u = self._feedback_kernel(e, ref)
            if u is not None:
                return u
        # premises(e, ref) broadcasts a shared reference against a batch of errors, which the
        # law's own __call__ (one premise row per state) would refuse
        z = self.premises(e, ref)
        if self.monitor:
            self.law.record(z)
        return self.law.feedback_from_premises(z, e)

    def _count(self, z) -> None:
        self.law.record(z)

    def _setup_law(self, law) -> None:
        """Share the law's checked arrays and premises with the controller."""
        object.__setattr__(self, "law", law)
        object.__setattr__(self, "F", law.F)
        object.__setattr__(self, "_F_flat", law._F_flat)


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
        ``premises(e, ref) -> z`` of shape ``(N, p)``; None (the default) stands for the robot's
        `fuzzypdc.robot.tracking.premises` ``(omega_R, v_R sinc(e_theta), e_y, e_x)``, which
        ``premises`` then holds.
    name : str, keyword-only
    monitor : bool, keyword-only
        Count evaluations whose premises leave the model's bounds (in ``region_counter``;
        outside them the certificate of the design does not apply).

    Attributes
    ----------
    law : fuzzypdc.pdc.PDCLaw
        The feedback law ``u_B = -sum_i h_i(z) F_i e``, counting into ``region_counter``.

    Notes
    -----
    As every controller (contract rule 5 of `Controller`), the command is not saturated here.
    """

    model: TSModel
    F: np.ndarray
    premises: Callable | None = field(default=None, kw_only=True)
    name: str = field(default="pdc-t1", kw_only=True)
    monitor: bool = field(default=True, kw_only=True)
    region_counter: RegionCounter = field(
        default_factory=RegionCounter, repr=False, compare=False, kw_only=True
    )

    def __post_init__(self):
        robot_premises = _resolve_premises(self)
        self._setup_law(
            PDCLaw(
                self.model,
                self.F,
                self.premises,
                monitor=self.monitor,
                region_monitor=self.region_counter,
            )
        )
        n, m = self.model.n_states, self.model.n_inputs
        # Inputs of the compiled kernel, prepared once (the kernel knows the robot's premises).
        fast = self.premises is robot_premises and (self.model.n_premises, n, m) == (4, 3, 2)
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
                    _kernels._arg(self._F_flat),  # writable: the signature of every caller
                ),
            )

    def kernel_spec(self):
        """What the simulator's fused closed loop needs (`fuzzypdc.robot._kernels.KernelSpec`).

        None, so that the numpy path runs, unless the premises are the robot's and the
        controller is exactly a `PDCController`: a subclass may change the law, and takes the
        compiled loop only by defining ``kernel_spec`` itself.
        """
        if type(self) is not PDCController or self._kernel_args is None:
            return None
        model = self.model
        return _kernels.KernelSpec(
            "pdc-t1",
            low=np.ascontiguousarray(model.low, dtype=float),
            high=np.ascontiguousarray(model.high, dtype=float),
            bits=np.ascontiguousarray(model.bits, dtype=float),
            F=np.ascontiguousarray(self.F, dtype=float),
            counter=self.region_counter if self.monitor else None,
        )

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
            self.region_counter.add(n_rows, int(counts[0, 4]), counts[0, :4].copy())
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


def _resolve_premises(controller) -> Callable:
    """Put the robot's premises in place of None; refuse a non-callable. Returns the robot's.

    `fuzzypdc.robot.tracking` builds controllers of this module (``ReducedDesign.controller``),
    so it is imported here, when a controller is made, not when this module is.
    """
    from fuzzypdc.robot.tracking import premises as robot_premises

    if controller.premises is None:
        object.__setattr__(controller, "premises", robot_premises)
    elif not callable(controller.premises):
        raise InvalidInputError(
            f"premises: expected a callable premises(e, ref) -> z but found "
            f"{type(controller.premises).__name__}"
        )
    return robot_premises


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
