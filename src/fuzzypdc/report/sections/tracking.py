"""Report section: every controller from the paper's initial error on the studied path."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fuzzypdc.report.folder import ReportFolder
from fuzzypdc.report.html import Figure, Section, Table
from fuzzypdc.study.sections import TrackingResult
from fuzzypdc.study.setup import StudySetup

__all__ = ["tracking_report"]

#: Metric columns of the metrics table (then the largest errors per component).
_COLUMNS = (
    "ise",
    "iae",
    "itae",
    "settling_time",
    "effort",
    "tv_v",
    "tv_omega",
    "peak_wheel_acceleration",
    "saturation_time",
)


def tracking_report(
    result: TrackingResult, setup: StudySetup, folder: ReportFolder, *, animation: bool
) -> Section:
    """The metrics table, trajectories, errors and commands (and the animation when asked)."""
    from fuzzypdc.report.plots.study import plot_commands, plot_errors, plot_trajectories

    rows = []
    for name, entry in result.entries.items():
        m = entry["metrics"]
        rows.append(
            [name]
            + [m[k] for k in _COLUMNS]
            + [
                m["max_abs_error"]["e_x"],
                m["max_abs_error"]["e_y"],
                np.rad2deg(m["max_abs_error"]["e_theta"]),
            ]
        )
    header = ["controller", *_COLUMNS, "max|e_x| [m]", "max|e_y| [m]", "max|e_theta| [deg]"]
    best = result.best("ise")
    e0 = setup.e0
    start = f"e0 = ({e0[0]:g} m, {e0[1]:g} m, {np.rad2deg(e0[2]):g} deg)"
    figs = [
        folder.figure(
            plot_trajectories(result.simulations, result.sample),
            "trajectories",
            "The robots' trajectories over the reference path, heading drawn as arrows.",
        ),
        folder.figure(
            plot_errors(result.simulations, box=result.box, title=f"tracking errors from {start}"),
            "errors",
            "Tracking errors over time (dashed: the T-S region when drawn).",
        ),
        folder.figure(
            plot_commands(result.simulations, setup.robot),
            "commands",
            "Executed commands and wheel speeds.",
        ),
    ]
    if animation:
        from fuzzypdc.report.plots.study import animate_robots

        animate_robots(result.simulations, result.sample, folder.path / "animation.gif")
        figs.append(
            Figure(
                png=Path("animation.gif"),
                caption="Animation: every controller's robot following the path.",
            )
        )
    return Section(
        "Tracking from the paper's initial error",
        verdict=f"Lowest ISE on this scenario: <b>{best}</b> "
        f"({result.entries[best]['metrics']['ise']:.4g}).",
        paragraphs=[
            f"Every controller tracks the same reference from {start} with RK4 at "
            f"dt = {setup.dt:g} s over {setup.t_final:g} s. "
            "The paper prints the initial heading error as '-6' without a unit; -6 rad lies "
            "outside the region |e_theta| <= pi/2 where the fuzzy model is exact, so we read "
            "degrees. ISE = int (e_x^2 + e_y^2 + e_theta^2) dt (m and rad); effort = "
            "int |u - (v_R, omega_R)|^2 dt."
        ],
        tables=[folder.table(Table("Metrics per controller", header, rows), "metrics")],
        figures=figs,
    )
