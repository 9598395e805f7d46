"""The report of the default study, section by section, from a `StudyResult`.

One module per section of `fuzzypdc.study.sections`: each turns that section's result into
`fuzzypdc.report.html.Section` objects (prose, tables written as CSV, figures written as PNG and
SVG through `fuzzypdc.report.plots`).
"""

from __future__ import annotations

from fuzzypdc.report.folder import ReportFolder
from fuzzypdc.report.sections.certification import certification_report
from fuzzypdc.report.sections.checks import checks_report
from fuzzypdc.report.sections.comparison import comparison_report
from fuzzypdc.report.sections.context import study_context
from fuzzypdc.report.sections.premise_noise import premise_noise_report
from fuzzypdc.report.sections.reference import reference_report
from fuzzypdc.report.sections.tracking import tracking_report
from fuzzypdc.report.sections.type1 import type1_report
from fuzzypdc.report.sections.type2 import type2_report
from fuzzypdc.study.runner import StudyResult

__all__ = ["render_sections", "render_ready"]

#: The report's parts in page order (keys of `ReportFolder.rendered`).
PARTS = (
    "reference",
    "type1",
    "type2",
    "premise_noise",
    "tracking",
    "certification",
    "comparison",
    "checks",
)


def render_sections(study: StudyResult, folder: ReportFolder) -> list:
    """The report's sections in order, their figures and tables written into ``folder``.

    Parts already rendered into ``folder`` (`render_ready`, from the same study's sections)
    are taken as they are.

    Returns
    -------
    list of fuzzypdc.report.html.Section
    """
    for part in PARTS:
        _render(part, study, folder)
    return [s for part in PARTS for s in folder.rendered[part]]


def render_ready(study: StudyResult, folder: ReportFolder) -> None:
    """Render every part but the comparison into ``folder`` (kept in ``folder.rendered``).

    `fuzzypdc.study.runner.compute_study` calls it (``ready``) while the worker process still
    compares controllers; `render_sections` then renders the comparison alone.
    """
    for part in PARTS:
        if part != "comparison":
            _render(part, study, folder)


def _render(part: str, study: StudyResult, folder: ReportFolder) -> None:
    """Render one part of the report into ``folder.rendered[part]`` unless already there."""
    if part in folder.rendered:
        return
    context = study_context(study.config, study.setup)
    out: list = []
    if part == "reference":
        out = [reference_report(study.reference, folder, context, study.setup.reference.curve)]
    elif part == "type1" and study.type1 is not None:
        out = [type1_report(study.type1, study.config, folder)]
    elif part == "type2" and study.type2 is not None:
        out = list(type2_report(study.type2, study.setup, folder, context))
    elif part == "premise_noise" and study.premise_noise is not None:
        out = [premise_noise_report(study.premise_noise, folder)]
    elif part == "tracking":
        out = [
            tracking_report(
                study.tracking,
                study.setup,
                folder,
                context,
                animation=bool(study.config["report"]["animation"]),
                certification=study.certification,
            )
        ]
    elif part == "certification" and study.certification is not None:
        out = [certification_report(study.certification, folder)]
    elif part == "comparison" and study.comparison is not None:
        out = [comparison_report(study.comparison, folder)]
    elif part == "checks":
        out = [checks_report(study.checks, folder, context, box=study.config["type1"]["box"])]
    folder.rendered[part] = out
