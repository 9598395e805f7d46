"""Tracking metrics computed from a simulation record (SPEC section 9, DESIGN ``results.json``).

All integrals use the trapezoidal rule over the recorded steps.  Lengths are in metres, angles in
radians, so ``ise = int (e_x^2 + e_y^2 + e_theta^2) dt`` mixes m^2 s and rad^2 s as DESIGN.md
defines it; the per-component values are reported beside it.
"""

from __future__ import annotations

import numpy as np

from fuzzypdc.io import to_jsonable

__all__ = [
    "ERROR_COMPONENTS",
    "SETTLE_POSITION_TOL",
    "SETTLE_HEADING_TOL",
    "tracking_metrics",
    "metrics_summary",
]

ERROR_COMPONENTS = ("e_x", "e_y", "e_theta")
SETTLE_POSITION_TOL = 0.01  # [m] position error under which a run counts as settled
SETTLE_HEADING_TOL = 0.02  # [rad] heading error under which a run counts as settled


def _trapz(y, t):
    """Trapezoidal integral over axis 0 of ``y`` (K, ...) against ``t`` (K,)."""
    dt = np.diff(t).reshape((-1,) + (1,) * (y.ndim - 1))
    return np.sum(0.5 * (y[1:] + y[:-1]) * dt, axis=0)


def _settling_time(t, e, pos_tol, ang_tol):
    """First time after which the error stays within the tolerances; inf if it never does."""
    ok = (np.hypot(e[..., 0], e[..., 1]) <= pos_tol) & (np.abs(e[..., 2]) <= ang_tol)
    # index of the last violation, per robot
    bad = ~ok
    any_bad = bad.any(axis=0)
    last_bad = bad.shape[0] - 1 - np.argmax(bad[::-1], axis=0)
    settle = np.where(any_bad, t[np.minimum(last_bad + 1, len(t) - 1)], t[0])
    never = any_bad & (last_bad == len(t) - 1)
    return np.where(never, np.inf, settle)


def tracking_metrics(
    result,
    *,
    box=None,
    settle_position_tol: float = SETTLE_POSITION_TOL,
    settle_heading_tol: float = SETTLE_HEADING_TOL,
) -> dict:
    """Metrics of every robot of a simulation (SPEC section 9).

    Parameters
    ----------
    result : fuzzypdc.robot.simulation.SimulationResult
    box : array_like, shape (3,), optional
        Error box ``(b_x, b_y, b_theta)`` of the T-S region; when given, the time spent with
        ``|e_k| > b_k`` for some ``k`` is reported as ``time_outside_region``.
    settle_position_tol : float  [m]
    settle_heading_tol : float  [rad]

    Returns
    -------
    dict
        Arrays of shape ``(N,)`` (or ``(N, 3)`` for the per-component ones):

        - ``ise``, ``iae``, ``itae``: summed over components; ``ise_components`` etc. per
          component ``(e_x, e_y, e_theta)``;
        - ``max_abs_error`` ``(N, 3)``; ``final_abs_error`` ``(N, 3)``;
        - ``settling_time`` [s] (inf when never settled);
        - ``effort``: ``int (u - u_R)^T (u - u_R) dt`` with ``u_R = (v_R, omega_R)``, the command
          beyond what the reference itself needs; ``effort_total``: ``int u^T u dt``;
        - ``tv_v``, ``tv_omega``: total variation of the executed ``v`` and ``omega``;
        - ``peak_wheel_acceleration`` [rad/s^2];
        - ``saturation_time`` [s]; ``time_outside_region`` [s] (when ``box`` is given).
    """
    t = result.t
    e = result.e
    u = result.u
    abs_e = np.abs(e)
    tt = t.reshape(-1, 1, 1)
    ise_c = _trapz(e**2, t)
    iae_c = _trapz(abs_e, t)
    itae_c = _trapz(tt * abs_e, t)
    du = u - np.stack([result.v_R, result.omega_R], axis=-1)
    dt = np.diff(t)
    wheel_acc = np.abs(np.diff(result.wheels, axis=0)) / dt.reshape(-1, 1, 1)
    out = {
        "ise": ise_c.sum(axis=-1),
        "iae": iae_c.sum(axis=-1),
        "itae": itae_c.sum(axis=-1),
        "ise_components": ise_c,
        "iae_components": iae_c,
        "itae_components": itae_c,
        "max_abs_error": abs_e.max(axis=0),
        "final_abs_error": abs_e[-1],
        "settling_time": _settling_time(t, e, settle_position_tol, settle_heading_tol),
        "effort": _trapz(np.sum(du**2, axis=-1), t),
        "effort_total": _trapz(np.sum(u**2, axis=-1), t),
        "tv_v": np.abs(np.diff(u[..., 0], axis=0)).sum(axis=0),
        "tv_omega": np.abs(np.diff(u[..., 1], axis=0)).sum(axis=0),
        "peak_wheel_acceleration": wheel_acc.max(axis=(0, 2)) if len(dt) else np.zeros(e.shape[1]),
        "saturation_time": _trapz(result.saturated.astype(float), t),
        "finite": result.finite,
    }
    if box is not None:
        b = np.asarray(box, dtype=float)
        outside = (abs_e > b).any(axis=-1)
        out["time_outside_region"] = _trapz(outside.astype(float), t)
        out["max_box_ratio"] = (abs_e / b).max(axis=(0, 2))
    return out


def metrics_summary(metrics: dict, index: int | None = None) -> dict:
    """JSON-friendly view of `tracking_metrics`: one robot (``index``) or mean over robots.

    Per-component arrays become ``{"e_x": ..., "e_y": ..., "e_theta": ...}`` dicts; infinities
    become ``None`` (JSON has no infinity).
    """

    def scalar(x):
        return to_jsonable(float(x))

    out = {}
    for key, val in metrics.items():
        arr = np.asarray(val)
        sel = (
            arr[index]
            if index is not None
            else (arr.mean(axis=0) if arr.dtype != bool else arr.all(axis=0))
        )
        if np.ndim(sel) == 1 and len(sel) == 3:
            out[key] = {c: scalar(v) for c, v in zip(ERROR_COMPONENTS, sel)}
        elif arr.dtype == bool:
            out[key] = bool(np.all(sel))
        else:
            out[key] = scalar(sel)
    return out
