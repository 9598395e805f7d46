"""The study report: one self-contained HTML page (figures embedded) and a short Markdown summary.

A report is a list of `Section` objects; each holds paragraphs, tables and figures (PNG files
already written in the report folder).  Nothing here computes results: it only lays out what the
study computed.
"""

from __future__ import annotations

import base64
import csv
import html
import io
import re
from dataclasses import dataclass, field
from pathlib import Path

from fuzzypdc.io import atomic_write_text

__all__ = ["Table", "Figure", "Section", "render_html", "render_markdown", "write_csv"]


@dataclass
class Table:
    """A table: ``header`` (list of str) and ``rows`` (lists of cells), with a caption.

    ``csv_name`` (a file stem) is set by the study when the table is also written as CSV.
    """

    caption: str
    header: list
    rows: list
    csv_name: str | None = None


@dataclass
class Figure:
    """A figure already saved as ``png`` (and usually ``.svg``) in the report folder."""

    png: Path
    caption: str


@dataclass
class Section:
    """A section of the report."""

    title: str
    paragraphs: list = field(default_factory=list)
    tables: list = field(default_factory=list)
    figures: list = field(default_factory=list)
    anchor: str | None = None
    verdict: str | None = None  # a short bold line, e.g. who won

    @property
    def slug(self) -> str:
        return self.anchor or "".join(c if c.isalnum() else "-" for c in self.title.lower())


_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;max-width:1180px;
margin:2em auto;
padding:0 1em;color:#222;line-height:1.45}
h1{font-size:1.7em}h2{border-bottom:1px solid #ddd;padding-bottom:.2em;margin-top:2em}
.table-wrap{overflow-x:auto;max-width:100%;margin:1em 0}
table{border-collapse:collapse;font-size:.86em}
th,td{border:1px solid #ccc;padding:.25em .55em;text-align:right}
th{background:#f3f3f3}td:first-child,th:first-child{text-align:left}
caption{caption-side:top;text-align:left;font-weight:600;padding:.3em 0}
figure{margin:1.2em 0}figure img{max-width:100%;border:1px solid #eee}
figcaption{font-size:.9em;color:#555}
.u{white-space:nowrap}.verdict{background:#fff8e1;border-left:4px solid #f0b400;padding:.5em .8em}
nav ul{columns:2}code{background:#f5f5f5;padding:0 .2em}
"""


#: A unit in brackets at the end of a header, e.g. ``[m^2 s]``.
_UNIT = re.compile(r"\[[^\[\]]*\]$")


def _cell(value) -> str:
    if isinstance(value, float):
        if value != value:  # NaN
            return "-"
        if value == 0 or 1e-3 <= abs(value) < 1e5:
            return f"{value:.4g}"
        return f"{value:.3e}"
    if value is None:
        return "-"
    return html.escape(str(value))


def _header_html(text) -> str:
    """A header cell's text, its ``[unit]`` kept on one line when the header wraps."""
    return _UNIT.sub(r'<span class="u">\g<0></span>', html.escape(str(text)))


def _table_html(table: Table) -> str:
    head = "".join(f"<th>{_header_html(h)}</th>" for h in table.header)
    body = "".join(
        "<tr>" + "".join(f"<td>{_cell(c)}</td>" for c in row) + "</tr>" for row in table.rows
    )
    link = f' <a href="{html.escape(table.csv_name)}.csv">(CSV)</a>' if table.csv_name else ""
    # a wide table scrolls inside its own box instead of widening the page
    return (
        f'<div class="table-wrap"><table><caption>{html.escape(table.caption)}{link}</caption>'
        f"<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table></div>"
    )


def _figure_html(fig: Figure, root: Path) -> str:
    data = base64.b64encode((root / fig.png).read_bytes()).decode("ascii")
    cap = html.escape(fig.caption)
    mime = "image/gif" if str(fig.png).endswith(".gif") else "image/png"
    return (
        f'<figure><img alt="{cap}" src="data:{mime};base64,{data}">'
        f"<figcaption>{cap}</figcaption></figure>"
    )


def render_html(sections, root, *, title: str, intro: str = "") -> Path:
    """Write ``root/report.html`` with every figure embedded; return its path."""
    root = Path(root)
    nav = "".join(f'<li><a href="#{s.slug}">{html.escape(s.title)}</a></li>' for s in sections)
    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
        f"<p>{intro}</p>" if intro else "",
        f"<nav><ul>{nav}</ul></nav>",
    ]
    for s in sections:
        parts.append(f'<section id="{s.slug}"><h2>{html.escape(s.title)}</h2>')
        if s.verdict:
            parts.append(f'<p class="verdict">{s.verdict}</p>')
        parts += [f"<p>{p}</p>" for p in s.paragraphs]
        parts += [_table_html(t) for t in s.tables]
        parts += [_figure_html(f, root) for f in s.figures]
        parts.append("</section>")
    parts.append("</body></html>")
    return atomic_write_text(root / "report.html", "\n".join(parts))


def render_markdown(sections, root, *, title: str, intro: str = "") -> Path:
    """Write ``root/summary.md``: verdicts, the first table of each section, figure links."""
    root = Path(root)
    lines = [f"# {title}", "", intro, ""]
    for s in sections:
        lines += [f"## {s.title}", ""]
        if s.verdict:
            lines += [f"**{_strip_tags(s.verdict)}**", ""]
        for t in s.tables[:1]:
            lines += [
                f"*{t.caption}*",
                "",
                "| " + " | ".join(map(str, t.header)) + " |",
                "|" + "---|" * len(t.header),
            ]
            lines += [
                "| " + " | ".join(_strip_tags(_cell(c)) for c in row) + " |" for row in t.rows
            ]
            lines.append("")
        for f in s.figures[:2]:
            lines += [f"![{f.caption}]({Path(f.png).as_posix()})", ""]
    return atomic_write_text(root / "summary.md", "\n".join(lines) + "\n")


def write_csv(table: Table, path) -> Path:
    """Write a table as CSV (atomic)."""
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(table.header)
    writer.writerows(table.rows)
    return atomic_write_text(path, buf.getvalue())


def _strip_tags(text: str) -> str:
    return html.unescape(re.sub(r"<[^>]+>", "", str(text)))
