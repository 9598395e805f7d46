"""Interval type-2 PDC controller for a family of reference paths (SPEC section 7).

Rule ``j`` of the controller: IF ``z`` is rule ``j`` THEN ``u_B = -F_j e``.  With the normalised
lower and upper firing strengths of `~fuzzypdc.ts.it2.IT2TSModel`
and a weight ``m`` (the paper's
average is ``m = 1/2``),

    ``u = u_F - ((1 - m) sum_j h_j^lower F_j e + m sum_j h_j^upper F_j e)``,
    ``u_F = (v_R cos e_theta, omega_R)``,

that is ``u_B = -K(z) e`` with the blended gain ``K(z) = sum_j k_j(z) F_j``,
``k_j = (1 - m) h_j^lower + m h_j^upper``.  The batch of ``N`` errors costs two matrix products
(``k @ F`` then the gain times ``e``), never a Python loop over rules or robots.  When every
footprint has zero width, ``h^lower = h^upper`` equal the type-1 firing strengths and the
controller is the type-1 `fuzzypdc.robot.controllers.pdc.PDCController`.

With numba installed, the robot's default premises and 16 rules, `IT2PDCController.feedback`
hands the evaluation to the compiled kernel `fuzzypdc.robot._kernels.it2_batch` (the same grades and
products; equal to rounding, checked in ``tests/test_it2_kernel.py``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from fuzzypdc._validation import as_array, check_finite, check_shape
from fuzzypdc.errors import InvalidInputError
from fuzzypdc.robot import _kernels
from fuzzypdc.robot.controllers.pdc import BlendedGainController, RegionCounter, _rows
from fuzzypdc.robot.tracking import premises as robot_premises
from fuzzypdc.ts.it2 import IT2TSModel

__all__ = ["IT2PDCController"]


@dataclass(frozen=True, eq=False)
class IT2PDCController(BlendedGainController):
    """Interval type-2 PDC tracking controller ``u = u_F - sum_j k_j(z) F_j e``.

    Parameters
    ----------
    model : IT2TSModel
        Footprints of the premises and vertex matrices on the outer bounds (``r`` rules).
    F : array_like, shape (r, m, n)
        Rule gains, for example ``synthesize_it2(model, ...).F``.
    weight_m : float, keyword-only
        Weight of the upper firing strengths, in ``[0, 1]`` (default 1/2, the paper's).
    premises : callable, keyword-only
        ``premises(e, ref) -> z`` of shape ``(N, p)``; default the robot's
        `fuzzypdc.robot.tracking.premises`.
    name : str, keyword-only
    monitor : bool, keyword-only
        Count evaluations whose premises leave the outer bounds (``region_counter``), where
        the model is not exact and no certificate applies.

    Notes
    -----
    As every controller (contract rule 5 of `Controller`), the command is not saturated here.
    """

    model: IT2TSModel
    F: np.ndarray
    weight_m: float = field(default=0.5, kw_only=True)
    premises: Callable = field(default=robot_premises, kw_only=True)
    name: str = field(default="pdc-it2", kw_only=True)
    monitor: bool = field(default=True, kw_only=True)
    region_counter: RegionCounter = field(
        default_factory=RegionCounter, repr=False, compare=False, kw_only=True
    )

    def __post_init__(self):
        if not isinstance(self.model, IT2TSModel):
            raise InvalidInputError(
                f"model: expected an IT2TSModel but found {type(self.model).__name__}"
            )
        r, n, m = self.model.n_rules, self.model.n_states, self.model.n_inputs
        F = check_finite("F", check_shape("F", as_array("F", self.F), (r, m, n))).copy()
        F.setflags(write=False)
        object.__setattr__(self, "F", F)
        try:
            w = float(self.weight_m)
        except (TypeError, ValueError):
            w = float("nan")
        if not 0.0 <= w <= 1.0:
            raise InvalidInputError(
                f"weight_m: expected a number in [0, 1] (the paper: 0.5) but found "
                f"{self.weight_m!r}"
            )
        object.__setattr__(self, "weight_m", w)
        if not callable(self.premises):
            raise InvalidInputError(
                f"premises: expected a callable premises(e, ref) -> z but found "
                f"{type(self.premises).__name__}"
            )
        object.__setattr__(self, "_F_flat", F.reshape(r, m * n))
        # Inputs of the compiled kernel, prepared once (the kernel knows the robot's premises).
        fast = self.premises is robot_premises and (self.model.n_premises, n, m, r) == (4, 3, 2, 16)
        kernel_args = None
        if fast:
            bounds = [
                [getattr(p, key) for p in self.model.premises]
                for key in ("a_min", "a_max", "b_min", "b_max")
            ]
            kernel_args = (_kernels.it2_params(bounds), np.ascontiguousarray(F.reshape(r, 6)))
        object.__setattr__(self, "_kernel_args", kernel_args)

    def weights(self, z) -> np.ndarray:
        """Rule weights ``k_j = (1 - m) h_j^lower + m h_j^upper``, shape (r,) or (N, r)."""
        return self.model.firing_strengths(z).blend(self.weight_m)

    def _feedback_kernel(self, e, ref):
        """The compiled kernel for ``e`` of shape (3,) or (N, 3); None to use the numpy path.

        Non-finite premises also go to the numpy path, which raises the usual error.
        """
        if type(e) is not np.ndarray or e.dtype != np.float64 or e.shape[-1:] != (3,):
            return None
        P, F6 = self._kernel_args
        if e.ndim == 1:
            v, w = ref.v_R, ref.omega_R
            if type(v) is not float or type(w) is not float:
                v, w = np.asarray(v, dtype=float), np.asarray(w, dtype=float)
                if v.ndim or w.ndim:
                    return None
            u0, u1, flags = _kernels.it2_single(
                e[0], e[1], e[2], float(v), float(w), P, F6, self.weight_m
            )
            if flags & 16:
                return None
            if self.monitor:
                per = np.array([(flags >> j) & 1 for j in range(4)])
                self._add_counts(1, int(flags != 0), per)
            return np.array((u0, u1))
        if e.ndim != 2:
            return None
        n_rows = e.shape[0]
        v_R, omega_R = _rows(ref.v_R, n_rows), _rows(ref.omega_R, n_rows)
        if v_R is None or omega_R is None:
            return None
        out, counts = _kernels.it2_batch(
            np.ascontiguousarray(e), v_R, omega_R, P, F6, self.weight_m
        )
        if counts[5]:
            return None
        if self.monitor:
            self._add_counts(n_rows, int(counts[4]), counts[:4].copy())
        return out

    def params(self) -> dict:
        return {
            "n_rules": self.model.n_rules,
            "premises": list(self.model.names),
            "weight_m": self.weight_m,
            "footprint": self.model.footprint(),
            "F": self.F.tolist(),
        }

    def _count(self, z) -> None:
        z = np.asarray(z, dtype=float).reshape(-1, self.model.n_premises)
        pvs = self.model.outer.premises
        out = np.stack([~pv.contains(z[:, j]) for j, pv in enumerate(pvs)], axis=1)
        self._add_counts(z.shape[0], int(out.any(axis=1).sum()), out.sum(axis=0))

    def _add_counts(self, n_evaluations, n_outside, per) -> None:
        c = self.region_counter
        c.n_evaluations += n_evaluations
        c.n_outside += n_outside
        c.n_outside_per_premise = (
            per if c.n_outside_per_premise is None else (c.n_outside_per_premise + per)
        )
