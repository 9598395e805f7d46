"""Figures from sweep records: heatmaps over two parameters, metric distributions.

Part of `fuzzypdc.report.plots`, the only package that imports matplotlib; the figures are
`matplotlib.figure.Figure` objects made without pyplot, so the user's backend is left alone.
The records are those of `fuzzypdc.study.sweep` (``run_sweep(...).records`` or
``read_records(path)``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure

from fuzzypdc.errors import InvalidInputError

__all__ = [
    "sweep_grid",
    "sweep_heatmap",
    "feasibility_heatmap",
    "metric_distributions",
    "sweep_figures",
    "MONTE_CARLO_FIELDS",
]

#: Most distinct values on a heatmap axis; beyond, the sweep is not a grid over that parameter.
MAX_HEATMAP_CELLS_PER_AXIS = 200

#: Error types that mean "no certified design", drawn as infeasible rather than as a failure.
INFEASIBLE_ERRORS = ("InfeasibleLMIError",)

#: Result keys drawn as distributions when the records are Monte Carlo batches.
MONTE_CARLO_FIELDS = ("ise_median", "effort_median", "max_abs_e_y", "fraction_left_region")

_REDUCERS = {"max": np.nanmax, "min": np.nanmin, "mean": np.nanmean}


def sweep_grid(
    records: Sequence[dict],
    field: str,
    *,
    x: str | None = None,
    y: str | None = None,
    reduce: str = "max",
    value=None,
) -> tuple[list, list, np.ndarray]:
    """Arrange one field of the records on the grid of two parameters.

    Parameters
    ----------
    records : sequence of dict
        Sweep records.
    field : str
        Key of ``record["result"]``.  None values and error records give NaN.
    x, y : str, optional
        The parameters on the horizontal and vertical axes; default: the first two parameters
        that take more than one value.
    reduce : {"max", "min", "mean"}
        How several records in one cell (a sweep over more parameters) are combined; ``"max"``
        gives the best decay rate, and feasible-for-some for booleans.
    value : callable, optional
        ``value(record) -> float`` replacing the lookup of ``field`` (NaN for "no value").

    Returns
    -------
    x_values, y_values : list
        Sorted distinct values of ``x`` and ``y``.
    Z : ndarray, shape (len(y_values), len(x_values))
        The reduced values, NaN where no record has a value.
    """
    if not records:
        raise InvalidInputError("records: expected sweep records but found none")
    if reduce not in _REDUCERS:
        raise InvalidInputError(
            f"reduce: expected one of {', '.join(_REDUCERS)} but found {reduce!r}"
        )
    x, y = _pick_axes(records, x, y)
    x_values = sorted({r["params"][x] for r in records})
    y_values = sorted({r["params"][y] for r in records})
    for name, values in ((x, x_values), (y, y_values)):
        if len(values) > MAX_HEATMAP_CELLS_PER_AXIS:
            raise InvalidInputError(
                f"{name}: {len(values)} distinct values is too many for a heatmap (at most "
                f"{MAX_HEATMAP_CELLS_PER_AXIS}); use a grid sweep over {name!r}"
            )
    cells: dict[tuple[int, int], list[float]] = {}
    x_pos = {v: i for i, v in enumerate(x_values)}
    y_pos = {v: i for i, v in enumerate(y_values)}
    get = value if value is not None else (lambda rec: _field_value(rec, field))
    for rec in records:
        key = (y_pos[rec["params"][y]], x_pos[rec["params"][x]])
        cells.setdefault(key, []).append(get(rec))
    Z = np.full((len(y_values), len(x_values)), np.nan)
    for (i, j), vals in cells.items():
        arr = np.asarray(vals, dtype=float)
        if np.isfinite(arr).any():
            Z[i, j] = _REDUCERS[reduce](arr)
    return x_values, y_values, Z


def sweep_heatmap(
    records: Sequence[dict],
    field: str,
    *,
    x: str | None = None,
    y: str | None = None,
    reduce: str = "max",
    ax=None,
    title: str | None = None,
    cmap: str = "viridis",
):
    """Heatmap of ``record["result"][field]`` over two swept parameters.

    Cells without a value (error records, None results) are left blank (grey).  Parameters are
    those of `sweep_grid`; ``ax`` is a matplotlib Axes to draw on (default: a new figure).

    Returns
    -------
    matplotlib.figure.Figure
    """
    x_values, y_values, Z = sweep_grid(records, field, x=x, y=y, reduce=reduce)
    x, y = _pick_axes(records, x, y)
    fig, ax = _figure(ax)
    cm = matplotlib.colormaps[cmap].copy()
    cm = cm.with_extremes(bad="0.85")
    image = ax.imshow(np.ma.masked_invalid(Z), origin="lower", aspect="auto", cmap=cm)
    fig.colorbar(image, ax=ax, label=f"{field} ({reduce})")
    _label_axes(ax, x, y, x_values, y_values)
    ax.set_title(title if title is not None else f"{field} over {x} and {y}")
    return fig


def feasibility_heatmap(
    records: Sequence[dict],
    *,
    x: str | None = None,
    y: str | None = None,
    field: str = "feasible",
    ax=None,
    title: str | None = None,
):
    """Map of where a certified design exists, over two swept parameters.

    A cell is feasible (1) when a record in it is ``"ok"`` with ``result[field]`` true (or
    missing); infeasible (0) when its records say ``result[field] = false`` or failed with an
    `INFEASIBLE_ERRORS` type; blank (grey) when its records failed for another reason.

    Returns
    -------
    matplotlib.figure.Figure
    """
    x_values, y_values, Z = sweep_grid(
        records, field, x=x, y=y, reduce="max", value=lambda r: _feasibility(r, field)
    )
    x, y = _pick_axes(records, x, y)
    fig, ax = _figure(ax)
    cm = ListedColormap(["tab:red", "tab:green"])
    cm = cm.with_extremes(bad="0.85")
    image = ax.imshow(
        np.ma.masked_invalid(Z), origin="lower", aspect="auto", cmap=cm, vmin=0.0, vmax=1.0
    )
    bar = fig.colorbar(image, ax=ax, ticks=[0.25, 0.75])
    bar.ax.set_yticklabels(["infeasible", "feasible"])
    _label_axes(ax, x, y, x_values, y_values)
    ax.set_title(title if title is not None else f"feasibility over {x} and {y}")
    return fig


def metric_distributions(
    records: Sequence[dict],
    fields: Sequence[str],
    *,
    by: str | None = None,
    kind: str = "box",
    ax=None,
    title: str | None = None,
):
    """Distributions of result metrics over Monte Carlo records, as box or violin plots.

    Parameters
    ----------
    records : sequence of dict
        Sweep records; only ``"ok"`` ones with a finite value count.
    fields : sequence of str
        Keys of ``record["result"]``, one subplot each.
    by : str, optional
        A parameter whose values split each distribution (e.g. the controller).
    kind : {"box", "violin"}
    ax : sequence of Axes, optional
        One Axes per field (default: a new figure).

    Returns
    -------
    matplotlib.figure.Figure
    """
    if kind not in ("box", "violin"):
        raise InvalidInputError(f"kind: expected 'box' or 'violin' but found {kind!r}")
    fields = list(fields)
    if not fields:
        raise InvalidInputError("fields: expected at least one result key but found none")
    ok = [r for r in records if r["status"] == "ok"]
    groups = sorted({r["params"].get(by) for r in ok}, key=str) if by is not None else [None]
    if ax is None:
        fig = Figure(figsize=(3.2 * len(fields) + 1, 3.6))
        axes = fig.subplots(1, len(fields))
        axes = np.atleast_1d(axes)
    else:
        axes = np.atleast_1d(ax)
        fig = axes[0].figure
    for axis, name in zip(axes, fields):
        data = []
        for group in groups:
            vals = np.array(
                [_field_value(r, name) for r in ok if by is None or r["params"].get(by) == group],
                dtype=float,
            )
            data.append(vals[np.isfinite(vals)])
        if not any(len(d) for d in data):
            raise InvalidInputError(
                f"{name}: no finite values in the ok records; check the field name"
            )
        labels = [str(g) for g in groups] if by is not None else [name]
        positions = np.arange(1, len(data) + 1)
        if kind == "box":
            axis.boxplot(data, positions=positions)
        else:
            kept = [(p, d) for p, d in zip(positions, data) if len(d)]
            axis.violinplot([d for _, d in kept], positions=[p for p, _ in kept], showmedians=True)
        axis.set_xticks(positions, labels)
        axis.set_ylabel(name)
        if by is not None:
            axis.set_xlabel(by)
    fig.suptitle(title if title is not None else f"distributions over {len(ok)} ok points")
    fig.tight_layout()
    return fig


def sweep_figures(records: Sequence[dict], directory, *, dpi: int = 120) -> list[Path]:
    """Write the figures that fit the records into ``directory``; return the files written.

    - Records with a ``feasible`` result (design sweeps) over at least two varying parameters:
      ``feasibility.png`` (`feasibility_heatmap`) and, when the certified ``decay_rate`` varies
      (objective ``"max-decay"``), ``decay_rate.png`` (best decay rate per cell).
    - Records with the `MONTE_CARLO_FIELDS`: ``distributions.png`` (`metric_distributions`),
      split by ``controller`` when that parameter varies.

    Parameters
    ----------
    records : sequence of dict
        Sweep records (``run_sweep(...).records`` or ``read_records(path)``).
    directory : path
        Created if missing; existing files of the same names are replaced.
    dpi : int

    Returns
    -------
    list of Path
        Empty when no figure fits (too few varying parameters, no known result keys).
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    results = [r.get("result") or {} for r in records if r.get("status") == "ok"]
    params = list(records[0]["params"]) if records else []
    varying = [p for p in params if len({repr(r["params"].get(p)) for r in records}) > 1]
    figures = {}
    if len(varying) >= 2 and any("feasible" in res for res in results):
        figures["feasibility.png"] = feasibility_heatmap(records)
        rates = {res.get("decay_rate") for res in results}
        # An imposed rate (objective "feasibility") is the same everywhere: nothing to map.
        if len({r for r in rates if isinstance(r, int | float)}) > 1:
            figures["decay_rate.png"] = sweep_heatmap(
                records, "decay_rate", reduce="max", title="best decay rate [1/s]"
            )
    fields = [f for f in MONTE_CARLO_FIELDS if any(f in res for res in results)]
    if fields:
        by = "controller" if "controller" in varying else None
        figures["distributions.png"] = metric_distributions(records, fields, by=by)
    written = []
    for name, fig in figures.items():
        path = directory / name
        fig.savefig(path, dpi=dpi, bbox_inches="tight")
        written.append(path)
    return written


def _figure(ax):
    if ax is None:
        fig = Figure(figsize=(5.5, 4.2))
        ax = fig.subplots()
        return fig, ax
    return ax.figure, ax


def _pick_axes(records: Sequence[dict], x: str | None, y: str | None) -> tuple[str, str]:
    params = list(records[0]["params"])
    varying = [p for p in params if len({repr(r["params"].get(p)) for r in records}) > 1]
    chosen = [p for p in (x, y) if p is not None]
    for name in chosen:
        if name not in params:
            raise InvalidInputError(
                f"{name!r}: not a swept parameter; the parameters are {', '.join(params)}"
            )
    rest = [p for p in varying if p not in chosen]
    if x is None:
        x = rest.pop(0) if rest else None
    if y is None:
        y = rest.pop(0) if rest else None
    if x is None or y is None or x == y:
        raise InvalidInputError(
            f"x, y: expected two different swept parameters but found x={x!r}, y={y!r} "
            f"(varying parameters: {', '.join(varying) or 'none'})"
        )
    return x, y


def _field_value(record: dict, field: str) -> float:
    if record["status"] != "ok":
        return np.nan
    value = (record.get("result") or {}).get(field)
    if value is None:
        return np.nan
    try:
        return float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(
            f"{field}: expected a number in the results but found {value!r}"
        ) from exc


def _feasibility(record: dict, field: str) -> float:
    if record["status"] == "ok":
        return float(bool((record.get("result") or {}).get(field, True)))
    if (record.get("error") or {}).get("type") in INFEASIBLE_ERRORS:
        return 0.0
    return np.nan


def _label_axes(ax, x: str, y: str, x_values: list, y_values: list) -> None:
    ax.set_xticks(range(len(x_values)), [_tick(v) for v in x_values], rotation=45)
    ax.set_yticks(range(len(y_values)), [_tick(v) for v in y_values])
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    # Many values: keep about ten labels per axis.
    for axis, n in ((ax.xaxis, len(x_values)), (ax.yaxis, len(y_values))):
        if n > 12:
            step = int(np.ceil(n / 10))
            for i, label in enumerate(axis.get_ticklabels()):
                label.set_visible(i % step == 0)


def _tick(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)
