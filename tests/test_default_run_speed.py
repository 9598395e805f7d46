"""The default run's fast paths give what the plain paths give (issue 16, target 1).

- the time-varying analysis blocks, batched for numpy and for the conic back end's `Affine`
  variables, equal the generic loop's blocks;
- `save_figure` computes the layout once for both formats: the PNG is the one of a plain
  ``savefig(bbox_inches="tight")``, pixel for pixel;
- the GIF of `animate_robots`, drawn by restoring a static background, has the frames of a full
  draw per frame (`matplotlib.animation.FuncAnimation` with `PillowWriter`);
- `render_sections` takes the parts `render_ready` already rendered as they are.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from fuzzypdc.synthesis._affine import VariableLayout
from fuzzypdc.synthesis.time_varying import TimeGridProblem, tv_analysis_families

#: Relative agreement of the batched and the per-block numpy products (rounding only).
BLOCK_RTOL = 1e-13


def _problem(rng, *, N=7, r=4, n=3, m=2, common=False):
    times = np.cumsum(np.concatenate([[0.0], rng.uniform(0.05, 0.3, N)]))
    A = rng.normal(size=(N, r, n, n))
    B = rng.normal(size=(N, r, n, m))
    K = rng.normal(size=(N + 1, m, n))
    return TimeGridProblem(times, A, B, K, np.full(n, 0.5), rng.normal(size=(2, n)), common)


def _loop_blocks(pb, P, alpha):
    """The module's formulas, block by block (the reference)."""
    out = {"L00": [], "L11": [], "L01": []}
    for k in range(pb.n_intervals):
        Pa, Pb = P[pb.node(k)], P[pb.node(k + 1)]
        D = 0.0 if pb.common else (Pb - Pa) / pb.dt[k]
        for i in range(pb.n_rules):
            G0 = pb.A[k, i] - pb.B[k, i] @ pb.K[k]
            G1 = pb.A[k, i] - pb.B[k, i] @ pb.K[k + 1]
            he = lambda S: S + S.T  # noqa: E731
            out["L00"].append(he(Pa @ G0) + 2 * alpha * Pa + D)
            out["L11"].append(he(Pb @ G1) + 2 * alpha * Pb + D)
            out["L01"].append(he(Pa @ G1 + Pb @ G0) + 2 * alpha * (Pa + Pb) + 2 * D)
    return out


def _families(pb, P, alpha):
    return {f.name: f for f in tv_analysis_families(pb, P, alpha)}


@pytest.mark.parametrize("common", [False, True])
def test_batched_numpy_blocks_are_the_formulas(common):
    rng = np.random.default_rng(3)
    pb = _problem(rng, common=common)
    P = [(lambda M: M @ M.T + np.eye(3))(rng.normal(size=(3, 3))) for _ in range(pb.n_nodes)]
    alpha = 0.7
    fams = _families(pb, P, alpha)
    want = _loop_blocks(pb, P, alpha)
    for name in ("L00", "L11", "L01"):
        keys = [idx for idx, _ in fams[name].blocks]
        assert keys == [(k, i) for k in range(pb.n_intervals) for i in range(pb.n_rules)]
        got = np.stack([b for _, b in fams[name].blocks])
        np.testing.assert_allclose(got, np.stack(want[name]), rtol=BLOCK_RTOL, atol=0)


def test_batched_affine_blocks_evaluate_to_the_numpy_blocks():
    """Each `Affine` block, evaluated at a point, is the numpy block of that point's P_k."""
    rng = np.random.default_rng(5)
    pb = _problem(rng)
    lay = VariableLayout()
    Pv = [lay.add(f"P_{k}", (3, 3), symmetric=True) for k in range(pb.n_nodes)]
    x = rng.normal(size=lay.size)
    P = [lay.value(x, k) for k in range(pb.n_nodes)]
    alpha = 0.4
    sym = _families(pb, Pv, alpha)
    num = _families(pb, P, alpha)
    for name in ("L00", "L11", "L01"):
        assert [i for i, _ in sym[name].blocks] == [i for i, _ in num[name].blocks]
        for (_, blk), (_, want) in zip(sym[name].blocks, num[name].blocks):
            value = blk.const.copy()
            for v, coef in blk.terms.items():
                seg = x[lay.offset(v) : lay.offset(v) + lay.size_of(v)]
                value += coef @ seg
            np.testing.assert_allclose(value, want, rtol=BLOCK_RTOL, atol=1e-12)


def test_affine_blocks_are_the_generic_loop_bit_for_bit():
    """The batched `Affine` path repeats the generic loop's operations: identical entries."""
    from fuzzypdc.synthesis import time_varying as tv

    rng = np.random.default_rng(11)
    pb = _problem(rng)
    lay = VariableLayout()
    Pv = [lay.add(f"P_{k}", (3, 3), symmetric=True) for k in range(pb.n_nodes)]
    fast = tv._interval_blocks_affine(pb, Pv, 0.25)

    class Wrapped(list):
        """Defeats the batched dispatch (not every item is an Affine with one term)."""

    slow_P = Wrapped(Pv)
    slow_P.append(None)  # an extra item no node uses makes the dispatch take the loop
    slow = tv._interval_blocks(pb, slow_P, 0.25)
    for fam_fast, fam_slow in zip(fast, slow):
        for (i, a), (j, b) in zip(fam_fast, fam_slow):
            assert i == j and list(a.terms) == list(b.terms)
            np.testing.assert_array_equal(a.const, b.const)
            for v in a.terms:
                np.testing.assert_array_equal(a.terms[v], b.terms[v])


# ------------------------------------------------------------------------------ figures


def _figure():
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 3), layout="constrained")
    axes = fig.subplots(1, 2)
    t = np.linspace(0, 3, 400)
    for k, ax in enumerate(axes):
        ax.plot(t, np.sin((k + 1) * t), label="sin")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("a rather long label [m]")
        ax.set_title(f"panel {k}")
        ax.legend(fontsize=7)
    fig.suptitle("two panels")
    return fig


def test_save_figure_png_is_the_plain_tight_savefig(tmp_path):
    from PIL import Image

    from fuzzypdc.report.plots.study import save_figure

    written = save_figure(_figure(), tmp_path / "fast")
    assert [p.name for p in written] == ["fast.png", "fast.svg"]
    assert (tmp_path / "fast.svg").read_text().lstrip().startswith("<?xml")
    _figure().savefig(tmp_path / "plain.png", dpi=110, bbox_inches="tight")
    a = np.asarray(Image.open(tmp_path / "fast.png"))
    b = np.asarray(Image.open(tmp_path / "plain.png"))
    assert a.shape == b.shape
    np.testing.assert_array_equal(a, b)


def _fake_runs(K=60):
    t = np.linspace(0.0, 2.0, K)
    ref = np.stack([np.cos(t), np.sin(t), t + np.pi / 2], axis=-1)[:, None, :]
    runs = {}
    for j, name in enumerate(("classical", "type1", "lqr")):
        q = ref + 0.05 * (j + 1) * np.exp(-t)[:, None, None]
        runs[name] = SimpleNamespace(t=t, q=q, q_R=ref)
    sample = SimpleNamespace(x_R=np.cos(t), y_R=np.sin(t))
    return runs, sample


def _plain_gif(results, sample, path, *, n_frames, fps):
    """`animate_robots` as it was: a FuncAnimation saved by PillowWriter (a full draw a frame)."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    from fuzzypdc.report.plots import study as ps

    captured = {}

    def capture(fig, moving, update, frames, path_, *, fps, dpi):
        captured.update(fig=fig, update=update, frames=frames)

    original = ps._write_gif
    ps._write_gif = capture
    try:
        ps.animate_robots(results, sample, path, n_frames=n_frames, fps=fps)
    finally:
        ps._write_gif = original
    anim = FuncAnimation(captured["fig"], captured["update"], frames=captured["frames"])
    anim.save(str(path), writer=PillowWriter(fps=fps), dpi=72)


def test_gif_frames_are_those_of_a_full_draw_per_frame(tmp_path):
    from PIL import Image, ImageSequence

    from fuzzypdc.report.plots.study import animate_robots

    runs, sample = _fake_runs()
    animate_robots(runs, sample, tmp_path / "fast.gif", n_frames=12, fps=12)
    _plain_gif(runs, sample, tmp_path / "plain.gif", n_frames=12, fps=12)
    fast = [
        np.asarray(f.convert("RGB"))
        for f in ImageSequence.Iterator(Image.open(tmp_path / "fast.gif"))
    ]
    plain = [
        np.asarray(f.convert("RGB"))
        for f in ImageSequence.Iterator(Image.open(tmp_path / "plain.gif"))
    ]
    assert len(fast) == len(plain) == 12
    for a, b in zip(fast, plain):
        np.testing.assert_array_equal(a, b)
    info = [Image.open(tmp_path / f"{k}.gif").info for k in ("fast", "plain")]
    assert info[0]["duration"] == info[1]["duration"] and info[0]["loop"] == info[1]["loop"]


def test_render_sections_keeps_the_parts_already_rendered(tmp_path, monkeypatch):
    from fuzzypdc.report import sections as rs
    from fuzzypdc.report.folder import ReportFolder

    folder = ReportFolder(tmp_path)
    calls = []

    def fake(part, study, folder_):
        calls.append(part)
        folder_.rendered.setdefault(part, [part])

    monkeypatch.setattr(rs, "_render", fake)
    rs.render_ready(None, folder)
    assert "comparison" not in folder.rendered and len(folder.rendered) == len(rs.PARTS) - 1
    folder.rendered["type1"] = ["kept"]
    out = rs.render_sections(None, folder)
    assert out == [p if p != "type1" else "kept" for p in rs.PARTS]
