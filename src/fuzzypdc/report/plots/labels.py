"""The one table of metric labels and units of the report's tables and figures.

Every metric header of the report (tables, CSV files, figure axes) comes from `METRIC_LABELS`, so
no snake_case key reaches a reader and every header carries its unit.  Angles count as
dimensionless in products (ISE adds ``e_x^2`` [m^2] and ``e_theta^2`` [rad^2]).  No matplotlib.
"""

from __future__ import annotations

__all__ = ["METRIC_LABELS", "metric_label", "metric_name"]

#: Metric key to ``(name, unit)``; the unit is ``""`` for a pure number.
METRIC_LABELS: dict = {
    "ise": ("ISE", "m^2 s"),
    "iae": ("IAE", "m s"),
    "itae": ("ITAE", "m s^2"),
    "settling_time": ("settling time", "s"),
    "effort": ("effort", "m^2/s"),
    "effort_total": ("total effort", "m^2/s"),
    "tv_v": ("TV(v)", "m/s"),
    "tv_omega": ("TV(omega)", "rad/s"),
    "smoothness": ("TV(v) + TV(omega)", "m/s + rad/s"),
    "peak_wheel_acceleration": ("peak wheel acceleration", "rad/s^2"),
    "saturation_time": ("wheel saturation time", "s"),
    "time_outside_region": ("time outside the T-S region", "s"),
    "time_outside_certified": ("time outside the certified region", "s"),
    "final_error": ("final |e|", "m, rad"),
    "max_abs_e_x": ("max |e_x|", "m"),
    "max_abs_e_y": ("max |e_y|", "m"),
    "max_abs_e_theta": ("max |e_theta|", "rad"),
    "max_abs_e_theta_deg": ("max |e_theta|", "deg"),
}


def metric_name(key: str) -> str:
    """The metric's readable name without its unit (``"ise"`` -> ``"ISE"``)."""
    return METRIC_LABELS[key][0] if key in METRIC_LABELS else key.replace("_", " ")


def metric_label(key: str) -> str:
    """A header with its unit, e.g. ``"ISE [m^2 s]"``; an unknown key keeps its words."""
    if key not in METRIC_LABELS:
        return key.replace("_", " ")
    name, unit = METRIC_LABELS[key]
    return f"{name} [{unit}]" if unit else name
