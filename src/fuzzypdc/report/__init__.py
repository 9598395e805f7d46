"""The report layer: the HTML / Markdown report, its CSV tables, the results schema, figures.

- `fuzzypdc.report.html`: `Table`, `Figure`, `Section`, `render_html`, `render_markdown`,
  `write_csv` (plain Python, no plotting);
- `fuzzypdc.report.schema`: the JSON schema of ``results.json`` and `validate_results`;
- `fuzzypdc.report.plots`: every figure (the only package that imports matplotlib);
- `fuzzypdc.report.sections`: one renderer per study section; `.results`: ``results.json``;
- `fuzzypdc.report.study`: `run_study`, the default run from configuration to report folder.

The report reads what the study computed; it never runs a simulation or a synthesis itself.
The names below are imported on first use.
"""

from fuzzypdc import _lazy

_EXPORTS = {
    **{
        name: "fuzzypdc.report.html"
        for name in ("Table", "Figure", "Section", "render_html", "render_markdown", "write_csv")
    },
    **{
        name: "fuzzypdc.report.schema"
        for name in ("SCHEMA_RESOURCE", "load_schema", "validate_results")
    },
    "run_study": "fuzzypdc.report.study",
}

__all__ = list(_EXPORTS)

__getattr__, __dir__ = _lazy(__name__, _EXPORTS)
