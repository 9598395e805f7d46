"""What the configured study is, for titles and captions: its path, its start, the paper's or not.

The report follows the configuration: a section names the configured path and initial error, and
the comparison with the paper's printed numbers appears only where they apply (the paper's path
(a) with its 1 s time law; the paper's figures are for path (a) from its initial error).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fuzzypdc.study.scenarios import E0_PAPER
from fuzzypdc.study.setup import StudySetup

__all__ = ["StudyContext", "study_context"]


@dataclass(frozen=True)
class StudyContext:
    """The configured path and start, and how they relate to the paper's.

    Attributes
    ----------
    paper_label : str or None
        ``"a"``..``"d"`` when the configured path is one of the paper's (no ``control_points``).
    degree : int
        Degree of the configured Bezier curve.
    paper_time_law : bool
        The time law is the paper's: ``kind = "fixed"``, ``duration = 1`` s.
    e0 : numpy.ndarray, shape (3,)  [m, m, rad]
        The configured initial error.
    paper_start : bool
        ``e0`` is the paper's ``(-0.1 m, -0.1 m, -6 deg)``.
    """

    paper_label: str | None
    degree: int
    paper_time_law: bool
    e0: np.ndarray
    paper_start: bool

    @property
    def paper_numbers_apply(self) -> bool:
        """The paper's quoted numbers (path (a), 1 s) are comparable with this run's."""
        return self.paper_label == "a" and self.paper_time_law

    @property
    def path_name(self) -> str:
        """``"the paper's path (a)"`` or ``"the configured path (degree 3)"``."""
        if self.paper_label is not None:
            return f"the paper's path ({self.paper_label})"
        return f"the configured path (Bezier curve of degree {self.degree})"

    @property
    def start_text(self) -> str:
        """``"e0 = (-0.1 m, -0.1 m, -6 deg)"``."""
        e = self.e0
        return f"e0 = ({e[0]:g} m, {e[1]:g} m, {np.rad2deg(e[2]):g} deg)"

    @property
    def start_name(self) -> str:
        """``"the paper's initial error"`` or ``"e0 = (...)"``."""
        return "the paper's initial error" if self.paper_start else self.start_text


def study_context(config: dict, setup: StudySetup) -> StudyContext:
    """The `StudyContext` of a configuration (`fuzzypdc.study.config`) and its setup."""
    path, law = config["path"], config["time_law"]
    e0 = np.asarray(setup.e0, dtype=float)
    return StudyContext(
        paper_label=None if len(path["control_points"]) else str(path["label"]),
        degree=int(setup.reference.curve.degree),
        paper_time_law=law["kind"] == "fixed" and float(law["duration"]) == 1.0,
        e0=e0,
        paper_start=bool(np.allclose(e0, E0_PAPER, rtol=0, atol=1e-12)),
    )
