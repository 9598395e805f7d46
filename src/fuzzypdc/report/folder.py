"""The report folder being written: figures as PNG and SVG, tables as CSV beside the page."""

from __future__ import annotations

from pathlib import Path

from fuzzypdc.report.html import Figure, Table, write_csv

__all__ = ["ReportFolder"]


class ReportFolder:
    """Save figures and tables of the report into ``path`` and return what the page links.

    Every file is new in the temporary folder of `fuzzypdc.io.report_dir`, so it is written in
    place (the folder as a whole is what replaces the report) and gets ``0o666`` less the umask.

    Parameters
    ----------
    path : path-like
        The (temporary) report folder.
    """

    def __init__(self, path):
        self.path = Path(path)
        #: Report parts already rendered (`fuzzypdc.report.sections.render_ready`): part name
        #: to its list of `fuzzypdc.report.html.Section`.
        self.rendered: dict = {}

    def figure(self, fig, stem: str, caption: str) -> Figure:
        """Save a matplotlib figure as ``stem.png`` and ``stem.svg``; return its `Figure`."""
        from fuzzypdc.report.plots.study import save_figure

        save_figure(fig, self.path / stem)
        return Figure(png=Path(stem + ".png"), caption=caption)

    def table(self, table: Table, stem: str) -> Table:
        """Write ``table`` as ``stem.csv`` and link it from the page."""
        write_csv(table, self.path / f"{stem}.csv")
        table.csv_name = stem
        return table
