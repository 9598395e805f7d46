"""Report section: the studied reference path and its speed profiles."""

from __future__ import annotations

from fuzzypdc.report.folder import ReportFolder
from fuzzypdc.report.html import Section, Table
from fuzzypdc.study.sections import ReferenceResult

__all__ = ["reference_report"]


def reference_report(result: ReferenceResult, folder: ReportFolder) -> Section:
    """The reference summary table, the paper's paths and the studied path's speeds."""
    from fuzzypdc.report.plots.study import plot_paths, plot_reference_profiles

    rows = [[k, v] for k, v in result.values.items()]
    figs = [
        folder.figure(
            plot_paths(result.paper_curves),
            "paths",
            "The paper's Bezier paths (a)-(d) with their control polygons; (b)-(d) keep "
            "P0 and P3 and move P1 and P2 (our choice: the paper gives no values).",
        ),
        folder.figure(
            plot_reference_profiles(result.sample, title="reference speeds of the studied path"),
            "reference_profiles",
            "Reference speed v_R and turn rate omega_R over time.",
        ),
    ]
    return Section(
        "Reference path",
        paragraphs=[
            "Reference signals from the exact Bezier derivatives: v_R = |B'(s)| ds/dt and "
            "omega_R = kappa v_R (SPEC section 2). The extremes are refined to 1e-9, not read "
            "off a grid."
        ],
        tables=[
            folder.table(
                Table("Reference summary (SI units)", ["quantity", "value"], rows), "reference"
            )
        ],
        figures=figs,
    )
