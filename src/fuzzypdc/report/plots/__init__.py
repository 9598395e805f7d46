"""Figures of fuzzypdc; the only package that imports matplotlib (always with the Agg backend).

Submodules by subject: `fuzzypdc.report.plots.study` (paths, errors, poles, memberships),
`.compare` (controller comparisons), `.sweep` (sweep heatmaps).
"""

import matplotlib

matplotlib.use("Agg")

__all__: list[str] = []
