"""Figures of the tracking study: paths, reference profiles, trajectories, errors, commands.

Every function takes plain data (arrays, results) and returns a `matplotlib.figure.Figure`; the
caller saves it.  Angles are shown in degrees where a person reads them, and the axis says so.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

__all__ = [
    "COLORS",
    "controller_color",
    "plot_paths",
    "plot_reference_profiles",
    "plot_trajectories",
    "plot_errors",
    "plot_commands",
    "plot_memberships",
    "plot_poles",
    "animate_robots",
    "save_figure",
]

COLORS = {
    "classical": "#1f77b4",
    "type1": "#d62728",
    "type1-certified": "#ff9896",
    "type1-family": "#e377c2",
    "type2": "#2ca02c",
    "pid": "#9467bd",
    "kanayama": "#8c564b",
    "ramsete": "#17becf",
    "lqr": "#bcbd22",
    "mpc": "#7f7f7f",
}
_FALLBACK = ["#393b79", "#637939", "#8c6d31", "#843c39", "#7b4173"]


def controller_color(name: str, index: int = 0) -> str:
    """A stable colour per controller name."""
    return COLORS.get(name, _FALLBACK[index % len(_FALLBACK)])


def save_figure(fig: Figure, stem, *, formats=("png", "svg"), dpi: int = 110) -> list:
    """Save ``fig`` as ``stem.png`` and ``stem.svg``; return the paths written.

    Each file is ``savefig(..., dpi=dpi, bbox_inches="tight")``, but the layout and the tight
    box are computed once, on the first format's renderer, instead of once per format: the
    formats then show the same crop of the same layout, and each is drawn once (no layout
    draw of its own before printing).
    """
    from pathlib import Path

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.backends.backend_svg import FigureCanvasSVG

    stem = Path(stem)
    canvases = {"png": FigureCanvasAgg, "svg": FigureCanvasSVG}
    first = canvases.get(formats[0]) if formats else None
    bbox, engine = "tight", fig.get_layout_engine()
    if first is not None:
        # what `savefig` does before it prints: the layout (a draw without rendering) at the
        # saved dpi, then the tight box padded by ``savefig.pad_inches``
        import matplotlib as mpl

        original, canvas0, dpi0 = fig.canvas, None, fig.dpi
        try:
            canvas0 = first(fig)
            fig.set_dpi(dpi)
            renderer = canvas0.get_renderer() if first is FigureCanvasAgg else None
            if renderer is not None:
                with renderer._draw_disabled():
                    fig.draw(renderer)
                pad = mpl.rcParams["savefig.pad_inches"]
                bbox = fig.get_tightbbox(renderer).padded(pad)
        finally:
            fig.set_dpi(dpi0)
            fig.set_canvas(original)
        if bbox != "tight" and engine is not None:
            fig.set_layout_engine("none")  # laid out above: every format keeps that layout
    # With the layout done and the box given, `savefig` would still draw the figure once more
    # before printing (it does so whenever the figure has a layout engine, even the inert
    # "none" placeholder): without an engine while printing, each format is drawn once.
    laid_out = bbox != "tight"
    kept = fig._layout_engine
    out = []
    try:
        if laid_out:
            fig._layout_engine = None
        for fmt in formats:
            path = stem.with_suffix("." + fmt)
            fig.savefig(path, dpi=dpi, bbox_inches=bbox)
            out.append(path)
    finally:
        fig._layout_engine = kept
    return out


def plot_paths(curves: dict, *, n: int = 400) -> Figure:
    """Bezier paths with their control polygons, one panel per path.

    Parameters
    ----------
    curves : dict of str to fuzzypdc.robot.paths.BezierCurve
    """
    k = len(curves)
    fig = Figure(figsize=(3.4 * k, 3.4), layout="constrained")
    axes = fig.subplots(1, k, squeeze=False)[0]
    s = np.linspace(0, 1, n)
    for ax, (label, curve) in zip(axes, curves.items()):
        xy = curve.evaluate(s)
        cp = np.asarray(curve.control_points)
        ax.plot(xy[:, 0], xy[:, 1], color="k", lw=2, label="path")
        ax.plot(cp[:, 0], cp[:, 1], "--o", color="#d62728", lw=1, ms=5, label="control polygon")
        for i, (x, y) in enumerate(cp):
            ax.annotate(f"P{i}", (x, y), textcoords="offset points", xytext=(4, 4), fontsize=8)
        ax.set_title(f"path ({label})")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [m]")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("y [m]")
    axes[0].legend(fontsize=7, loc="best")
    return fig


def plot_reference_profiles(sample, *, title: str = "reference profiles") -> Figure:
    """``v_R(t)`` and ``omega_R(t)`` of one reference (the paper's velocity-profile figure).

    Parameters
    ----------
    sample : fuzzypdc.robot.paths.ReferenceSample
        Fields of shape (K,) (one path) or (K, N) (a family: drawn as an envelope).
    """
    fig = Figure(figsize=(9, 3.3), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    t = np.asarray(sample.t)
    for ax, y, label in ((ax1, sample.v_R, "v_R [m/s]"), (ax2, sample.omega_R, "omega_R [rad/s]")):
        y = np.asarray(y)
        if y.ndim == 2:
            ax.fill_between(
                t, y.min(axis=1), y.max(axis=1), color="#9ecae1", alpha=0.6, label="envelope"
            )
            ax.plot(t, y[:, :: max(1, y.shape[1] // 12)], color="#3182bd", lw=0.6, alpha=0.6)
        else:
            ax.plot(t, y, color="#3182bd", lw=2)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    return fig


def plot_trajectories(results: dict, sample, *, heading_every: int = 0) -> Figure:
    """Reference path and the robots' trajectories, with headings drawn as arrows.

    Parameters
    ----------
    results : dict of str to fuzzypdc.robot.simulation.SimulationResult
        One result per controller (robot 0 of each is drawn).
    sample : fuzzypdc.robot.paths.ReferenceSample
        A dense sample of the reference path.
    heading_every : int
        Draw the heading every this many steps (0: about 12 arrows).
    """
    fig = Figure(figsize=(6.5, 5.5), layout="constrained")
    ax = fig.subplots()
    ax.plot(sample.x_R, sample.y_R, color="k", lw=2.5, alpha=0.35, label="reference")
    for i, (name, res) in enumerate(results.items()):
        q = res.q[:, 0]
        color = controller_color(name, i)
        ax.plot(q[:, 0], q[:, 1], color=color, lw=1.6, label=name)
        step = heading_every or max(1, len(q) // 12)
        qs = q[::step]
        ax.quiver(
            qs[:, 0],
            qs[:, 1],
            np.cos(qs[:, 2]),
            np.sin(qs[:, 2]),
            color=color,
            angles="xy",
            scale=25,
            width=0.004,
            alpha=0.8,
        )
    q0 = next(iter(results.values())).q[0, 0]
    ax.plot(q0[0], q0[1], "ko", ms=5, label="robot start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("trajectories (arrows: heading)")
    return fig


def plot_errors(results: dict, *, title: str = "tracking errors", box=None) -> Figure:
    """``e_x, e_y`` [m] and ``e_theta`` [deg] over time, one line per controller.

    Parameters
    ----------
    results : dict of str to SimulationResult
    box : array_like, shape (3,), optional
        The T-S region ``(b_x, b_y, b_theta)``, drawn as dashed bounds.
    """
    fig = Figure(figsize=(11, 3.4), layout="constrained")
    axes = fig.subplots(1, 3)
    labels = ("e_x [m]", "e_y [m]", "e_theta [deg]")
    for i, (name, res) in enumerate(results.items()):
        color = controller_color(name, i)
        e = res.e[:, 0]
        for k, ax in enumerate(axes):
            y = np.rad2deg(e[:, k]) if k == 2 else e[:, k]
            ax.plot(res.t, y, color=color, lw=1.5, label=name)
    for k, ax in enumerate(axes):
        if box is not None:
            b = np.rad2deg(box[k]) if k == 2 else box[k]
            ymin, ymax = ax.get_ylim()
            if b < 3 * max(abs(ymin), abs(ymax)):
                for sgn in (-1, 1):
                    ax.axhline(sgn * b, color="k", ls="--", lw=0.8, alpha=0.5)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(labels[k])
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    return fig


def plot_commands(results: dict, robot=None) -> Figure:
    """Executed commands ``v``, ``omega`` and wheel speeds over time."""
    fig = Figure(figsize=(11, 3.4), layout="constrained")
    ax1, ax2, ax3 = fig.subplots(1, 3)
    first = next(iter(results.values()))
    ax1.plot(first.t, first.v_R[:, 0], color="k", lw=2.5, alpha=0.3, label="v_R")
    ax2.plot(first.t, first.omega_R[:, 0], color="k", lw=2.5, alpha=0.3, label="omega_R")
    for i, (name, res) in enumerate(results.items()):
        color = controller_color(name, i)
        ax1.plot(res.t, res.u[:, 0, 0], color=color, lw=1.3, label=name)
        ax2.plot(res.t, res.u[:, 0, 1], color=color, lw=1.3, label=name)
        ax3.plot(res.t, res.wheels[:, 0, 0], color=color, lw=1.3, label=f"{name} right")
        ax3.plot(res.t, res.wheels[:, 0, 1], color=color, lw=1.0, ls="--", label=f"{name} left")
    if robot is not None and np.isfinite(robot.wheel_speed_max):
        for sgn in (-1, 1):
            ax3.axhline(sgn * robot.wheel_speed_max, color="k", ls=":", lw=1)
    for ax, lab in ((ax1, "v [m/s]"), (ax2, "omega [rad/s]"), (ax3, "wheel speed [rad/s]")):
        ax.set_xlabel("t [s]")
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    ax1.legend(fontsize=7)
    ax3.legend(fontsize=6, ncol=2)
    fig.suptitle("commands and wheel speeds")
    return fig


def plot_memberships(model, *, title: str = "type-1 membership functions") -> Figure:
    """The two sector membership functions of every premise (the paper's type-1 figure).

    Parameters
    ----------
    model : fuzzypdc.ts.model.TSModel
    """
    p = model.n_premises
    fig = Figure(figsize=(3.2 * p, 3.0), layout="constrained")
    axes = fig.subplots(1, p, squeeze=False)[0]
    for ax, pv in zip(axes, model.premises):
        pad = 0.08 * (pv.high - pv.low)
        z = np.linspace(pv.low - pad, pv.high + pad, 300)
        lo, hi = pv.grades(z)
        ax.plot(z, lo, color="#1f77b4", lw=2, label="low")
        ax.plot(z, hi, color="#d62728", lw=2, ls="--", label="high")
        for b in (pv.low, pv.high):
            ax.axvline(b, color="k", lw=0.6, alpha=0.4)
        ax.set_title(pv.name, fontsize=10)
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("grade")
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    return fig


def plot_poles(analyses: dict, *, title: str = "closed-loop poles") -> Figure:
    """Poles of the local loops ``A_i - B_i F_i`` (filled) and pairs ``A_i - B_i F_j`` (faint).

    Parameters
    ----------
    analyses : dict of str to fuzzypdc.ts.analysis.PoleAnalysis
    """
    k = len(analyses)
    fig = Figure(figsize=(5.2 * k, 4.2), layout="constrained")
    axes = fig.subplots(1, k, squeeze=False)[0]
    for ax, (name, pa) in zip(axes, analyses.items()):
        pairs = pa.pairs.ravel()
        local = pa.local.ravel()
        ax.scatter(pairs.real, pairs.imag, s=6, color="#999999", alpha=0.35, label="A_i - B_i F_j")
        ax.scatter(local.real, local.imag, s=22, color="#d62728", label="A_i - B_i F_i")
        ax.axvline(0, color="k", lw=0.8)
        lo, hi = pa.local_real_range
        zl, zh = pa.local_damping_range
        ax.set_title(
            f"{name}: local Re in [{lo:.3g}, {hi:.3g}], zeta in [{zl:.2f}, {zh:.2f}]", fontsize=9
        )
        ax.set_xlabel("Re [1/s]")
        ax.set_ylabel("Im [rad/s]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(title)
    return fig


def animate_robots(results: dict, sample, path, *, n_frames: int = 40, fps: int = 12) -> None:
    """A GIF of the robots following the reference (one marker and heading per controller).

    Parameters
    ----------
    results : dict of str to SimulationResult
    sample : fuzzypdc.robot.paths.ReferenceSample
        Dense sample of the reference path.
    path : path-like
        Where to write the GIF.
    """
    # no constrained layout: it would be re-solved on every frame
    fig = Figure(figsize=(5.5, 4.6))
    fig.subplots_adjust(left=0.12, right=0.97, bottom=0.1, top=0.92)
    ax = fig.subplots()
    ax.plot(sample.x_R, sample.y_R, color="k", lw=2.5, alpha=0.3, label="reference")
    first = next(iter(results.values()))
    K = len(first.t)
    frames = np.unique(np.linspace(0, K - 1, n_frames).astype(int))
    trails, heads, arrows = [], [], []
    for i, name in enumerate(results):
        color = controller_color(name, i)
        (trail,) = ax.plot([], [], color=color, lw=1.4, label=name)
        (head,) = ax.plot([], [], "o", color=color, ms=6)
        trails.append(trail)
        heads.append(head)
        (arrow,) = ax.plot([], [], color=color, lw=2.2)
        arrows.append(arrow)
    (ref_dot,) = ax.plot([], [], "k*", ms=9, label="reference point")
    allq = np.concatenate(
        [r.q[:, 0, :2] for r in results.values()] + [np.stack([sample.x_R, sample.y_R], -1)]
    )
    lo, hi = allq.min(axis=0), allq.max(axis=0)
    pad = 0.08 * (hi - lo).max()
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal", adjustable="box")
    heading_len = 0.06 * (hi - lo).max()
    ax.grid(alpha=0.3)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(fontsize=7, loc="best")
    title = ax.set_title("")

    def update(k):
        for res, trail, head, arrow in zip(results.values(), trails, heads, arrows):
            q = res.q[: k + 1, 0]
            trail.set_data(q[:, 0], q[:, 1])
            head.set_data([q[-1, 0]], [q[-1, 1]])
            tip = q[-1, :2] + heading_len * np.array([np.cos(q[-1, 2]), np.sin(q[-1, 2])])
            arrow.set_data([q[-1, 0], tip[0]], [q[-1, 1], tip[1]])
        qR = first.q_R[k, 0]
        ref_dot.set_data([qR[0]], [qR[1]])
        title.set_text(f"t = {first.t[k]:.2f} s")

    # What changes from frame to frame, in the order a full draw paints it (z-order, then
    # insertion): the moving lines (z 2), the title (z 3), then the legend above them (z 5).
    # The rest (axes, grid, reference, spines, labels) is painted once and restored per frame:
    # the same pixels as a full draw of each frame (spines, z 2.5, never meet the moving
    # lines: the limits are padded), at a fraction of its cost.
    moving = []
    for trail, head, arrow in zip(trails, heads, arrows):
        moving += [trail, head, arrow]
    moving += [ref_dot, title, ax.get_legend()]
    _write_gif(fig, moving, update, frames, path, fps=fps, dpi=72)


def _write_gif(fig, moving, update, frames, path, *, fps: int, dpi: int) -> None:
    """Frames ``update(k)`` of ``fig`` as a GIF, drawing only the ``moving`` artists per frame.

    The frames are those `matplotlib.animation.PillowWriter` would grab from a
    `~matplotlib.animation.FuncAnimation` (``dpi``, RGB unless transparent, ``1000 / fps`` ms
    each, looping), written by Pillow the same way.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image

    canvas = FigureCanvasAgg(fig)
    fig.set_dpi(dpi)
    for artist in moving:
        artist.set_animated(True)
    update(frames[0])
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    images = []
    for k in frames:
        update(k)
        canvas.restore_region(background)
        for artist in moving:
            fig.draw_artist(artist)
        im = Image.frombuffer(
            "RGBA", canvas.get_width_height(), canvas.buffer_rgba(), "raw", "RGBA", 0, 1
        ).copy()
        images.append(im if im.getextrema()[3][0] < 255 else im.convert("RGB"))
    images[0].save(
        str(path), save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0
    )
