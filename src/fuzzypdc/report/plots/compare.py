"""Figures of a controller comparison: per-metric bars with spread, trajectories overlaid.

Every function takes data (a `fuzzypdc.study.compare.ComparisonResult`, its ``to_dict()``, or
simulation results), returns a `matplotlib.figure.Figure`, and writes a file only when given
``path``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from fuzzypdc.report.plots.labels import metric_label, metric_name

__all__ = ["metric_bars", "metric_panel", "trajectories_overlay"]


def _rows(result):
    return result["rows"] if isinstance(result, Mapping) else result.rows


def _grid(result, metric, scenarios, controllers):
    rows = _rows(result)
    scen = list(scenarios) if scenarios else list(dict.fromkeys(r["scenario"] for r in rows))
    ctrl = list(controllers) if controllers else list(dict.fromkeys(r["controller"] for r in rows))
    mean = np.full((len(ctrl), len(scen)), np.nan)
    lo = np.full_like(mean, np.nan)
    hi = np.full_like(mean, np.nan)
    for r in rows:
        if r["scenario"] in scen and r["controller"] in ctrl:
            i, j = ctrl.index(r["controller"]), scen.index(r["scenario"])
            s = r["metrics"][metric]
            if s["mean"] is not None:
                mean[i, j] = s["mean"]
                lo[i, j] = s["min"]
                hi[i, j] = s["max"]
    return scen, ctrl, mean, lo, hi


def _bars(ax, result, metric, scenarios, controllers, log):
    scen, ctrl, mean, lo, hi = _grid(result, metric, scenarios, controllers)
    width = 0.8 / max(1, len(ctrl))
    x = np.arange(len(scen))
    for i, name in enumerate(ctrl):
        err = np.vstack([mean[i] - lo[i], hi[i] - mean[i]])
        ax.bar(
            x + (i - (len(ctrl) - 1) / 2) * width,
            mean[i],
            width,
            yerr=np.where(np.isfinite(err), err, 0.0),
            capsize=2,
            label=name,
        )
    ax.set_xticks(x, scen, rotation=30, ha="right")
    ax.set_ylabel(metric_label(metric))
    if log and np.nanmax(np.where(mean > 0, mean, np.nan), initial=0) > 0:
        ax.set_yscale("log")
    ax.grid(axis="y", alpha=0.3)


def metric_bars(
    result,
    metric: str = "ise",
    *,
    scenarios: Sequence[str] | None = None,
    controllers: Sequence[str] | None = None,
    log: bool = True,
    path=None,
):
    """Grouped bars of one metric: scenarios on the axis, one bar per controller.

    Bars are the mean over a scenario's initial errors; the whiskers span min to max.

    Parameters
    ----------
    result : ComparisonResult or dict
    metric : str
        A name of `fuzzypdc.study.compare.TABLE_METRICS`.
    scenarios, controllers : sequence of str, optional
        Subsets and order.
    log : bool
        Logarithmic value axis.
    path : str or path-like, optional
        Where to save the figure.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=(9, 4), layout="constrained")
    ax = fig.subplots()
    _bars(ax, result, metric, scenarios, controllers, log)
    ax.set_title(f"{metric_name(metric)} per scenario (mean, whiskers min-max over initial errors)")
    ax.legend(ncol=4, fontsize="small")
    if path is not None:
        fig.savefig(path)
    return fig


def metric_panel(
    result,
    metrics: Sequence[str] = ("ise", "effort", "smoothness", "saturation_time"),
    *,
    scenarios: Sequence[str] | None = None,
    controllers: Sequence[str] | None = None,
    path=None,
):
    """One `metric_bars` panel per metric, stacked, with a shared legend."""
    fig = Figure(figsize=(10, 3.0 * len(metrics)), layout="constrained")
    axes = fig.subplots(len(metrics), 1, squeeze=False)
    for ax, m in zip(axes[:, 0], metrics):
        _bars(ax, result, m, scenarios, controllers, log=m != "saturation_time")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside upper center", ncol=max(1, len(labels)))
    if path is not None:
        fig.savefig(path)
    return fig


def trajectories_overlay(results: Mapping, *, run: int = 0, title: str | None = None, path=None):
    """The reference and every controller's path in the plane, for one scenario and run.

    Parameters
    ----------
    results : mapping
        ``{controller label: SimulationResult}`` of the same scenario.
    run : int
        Which initial error (robot index) to draw.
    title : str, optional
    path : str or path-like, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=(11, 4.5), layout="constrained")
    ax, ax_e = fig.subplots(1, 2)
    first = next(iter(results.values()))
    ax.plot(first.q_R[:, run, 0], first.q_R[:, run, 1], "k--", lw=2, label="reference")
    for label, res in results.items():
        ax.plot(res.q[:, run, 0], res.q[:, run, 1], lw=1.2, label=label)
        ax_e.semilogy(res.t, np.linalg.norm(res.e[:, run], axis=-1) + 1e-12, lw=1.2, label=label)
    ax.plot(first.q[0, run, 0], first.q[0, run, 1], "ko", ms=4)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    ax_e.set_xlabel("t [s]")
    ax_e.set_ylabel("|e| (m and rad mixed)")
    ax_e.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    if path is not None:
        fig.savefig(path)
    return fig
