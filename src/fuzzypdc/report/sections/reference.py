"""Report section: the configured reference path and its speed profiles."""

from __future__ import annotations

from fuzzypdc.report.folder import ReportFolder
from fuzzypdc.report.html import Section, Table
from fuzzypdc.report.sections.context import StudyContext
from fuzzypdc.study.sections import ReferenceResult

__all__ = ["reference_report"]


#: Labels with units of the reference summary's quantities.
_QUANTITIES = {
    "v_R_min": "v_R min [m/s]",
    "v_R_max": "v_R max [m/s]",
    "omega_R_min": "omega_R min [rad/s]",
    "omega_R_max": "omega_R max [rad/s]",
    "duration": "duration [s]",
    "length": "length [m]",
}


def reference_report(
    result: ReferenceResult, folder: ReportFolder, context: StudyContext, curve
) -> Section:
    """The reference summary table, the configured path and its speeds.

    ``curve`` (a `fuzzypdc.robot.paths.BezierCurve`) is the configured path: drawn alone when it
    is not one of the paper's, beside the paper's paths (a)-(d) otherwise.
    """
    from fuzzypdc.report.plots.study import plot_paths, plot_reference_profiles

    rows = [[_QUANTITIES.get(k, k), v] for k, v in result.values.items()]
    if context.paper_label is not None:
        paths = folder.figure(
            plot_paths(result.paper_curves),
            "paths",
            "The paper's Bezier paths (a)-(d) with their control polygons; this run studies "
            f"path ({context.paper_label}). Paths (b)-(d) keep P0 and P3 and move P1 and P2 "
            "(our choice: the paper gives no values).",
        )
    else:
        paths = folder.figure(
            plot_paths({"configured": curve}),
            "paths",
            f"The configured path, a Bezier curve of degree {context.degree}, with its control "
            "polygon ([path] control_points).",
        )
    figs = [
        paths,
        folder.figure(
            plot_reference_profiles(
                result.sample, title=f"reference speeds of {context.path_name}"
            ),
            "reference_profiles",
            "Reference speed v_R and turn rate omega_R over time.",
        ),
    ]
    return Section(
        "Reference path",
        paragraphs=[
            f"This run studies {context.path_name}. Reference signals from the exact Bezier "
            "derivatives: v_R = |B'(s)| ds/dt and omega_R = kappa v_R (SPEC section 2). The "
            "extremes are refined to 1e-9, not read off a grid."
        ],
        tables=[
            folder.table(
                Table("Reference summary (SI units)", ["quantity", "value"], rows), "reference"
            )
        ],
        figures=figs,
    )
