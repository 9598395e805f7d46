"""The design sweep: batched premise bounds and the refilled synthesis against the code before.

The family of the ``design`` sweep point (``fuzzypdc.study.points``, SPEC section 7): path (a)
with its start point in a box, ``n_samples = 5`` values per coordinate, so 25 sample paths per
point.  The baseline is the code before issue 16's sweep work: the premise bounds from one
`Reference` per sample path (``per_reference_ranges``: each checked for a cusp alone, then
`Reference.summary` of the paths that attain an extreme) and the synthesis by
`fuzzypdc.synthesis.SynthesisProblem` on the conic back end (the statement re-evaluated in the
affine algebra for every model, the diagnosis's repeated solve).  The figure is the ``design``
point as it is: `family_ranges` (one `CurveBatch`) and `fuzzypdc.synthesis.FastSynthesis` (the
conic data refilled, one solve per problem).  Rows:

- premise bounds of one point, single process, over boxes of the example grid;
- one design point (bounds, 16-rule model, synthesis, certificate), single process;
- the CPU time of a design point by stage (bounds, model, conic data, Clarabel, certificate,
  the rest of the point) over a sample of the grid, both codes;
- the pool's overhead at 2 workers: a worker's imports, its first point (problem build, the
  refill's plan and check), the engine alone (the built-in ``toy`` point over as many points:
  transport, journal lines with fsync), the pool's cold start;
- the sweep of ``examples/sweeps/design_grid.toml`` (``--quick``: its first 6 x 6 values) on a
  local pool of 2 workers, points/s, both sweeps in the same run after a warm-up of the pool's
  forkserver (so that neither pays its start).

Before anything is timed the batched bounds are checked equal (``==``, bit for bit) to the
baseline's on every timed box, and the design records of both codes equal; after the two sweeps
their records are checked equal (all but ``solve_time`` and ``built_problem``); a mismatch stops
the run with exit code 2.  Each single-process figure is the median of repeated samples with its
interquartile range; the ratio is baseline / figure (above 1: faster).  Timings from a loaded
machine (``load_average`` above the core count) are not comparable: the machine's load average
is recorded before and after.

    PYTHONPATH=src .venv/bin/python benchmarks/bench_sweep_design.py [--quick] [--out FILE]

writes ``benchmarks/results/sweep_design.json`` by default.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import pathlib
import subprocess
import sys
import tempfile
import time
import tomllib

import numpy as np
from _harness import machine as _machine
from _harness import measure

from fuzzypdc.io import write_json
from fuzzypdc.robot.paths import CurveBatch
from fuzzypdc.study import points
from fuzzypdc.study.sweep import SweepSpec, run_sweep
from fuzzypdc.synthesis import SynthesisProblem, _backends, _protocol, _refill

ROOT = pathlib.Path(__file__).resolve().parent.parent
CONFIG = ROOT / "examples" / "sweeps" / "design_grid.toml"
OUT = pathlib.Path(__file__).resolve().parent / "results" / "sweep_design.json"
N_WORKERS = 2
TARGET_POINTS_PER_S = 50.0
VOLATILE = ("solve_time", "built_problem")


def per_reference_ranges(x_range, y_range, *, n_samples: int = 5) -> points.FamilyRanges:
    """The baseline: `fuzzypdc.study.points.family_ranges` before the batch (one Reference each)."""
    xs = points._samples(x_range, n_samples)
    ys = points._samples(y_range, n_samples)
    pts = np.array([(x, y) for x in xs for y in ys])
    refs = points.family_references(pts)
    grid = points._GRID_SAMPLES
    s = np.broadcast_to(np.linspace(0.0, 1.0, grid)[:, None], (grid, len(refs)))
    durations = np.array([ref.duration for ref in refs])
    v, w = CurveBatch.of([ref.curve for ref in refs]).rates(s, durations)
    winners = {int(v.min(0).argmin()), int(v.max(0).argmax())}
    winners |= {int(w.min(0).argmin()), int(w.max(0).argmax())}
    v_lo, v_hi, w_lo, w_hi = float(v.min()), float(v.max()), float(w.min()), float(w.max())
    for k in winners:
        summ = refs[k].summary()
        v_lo, v_hi = min(v_lo, summ["v_R_min"]), max(v_hi, summ["v_R_max"])
        w_lo, w_hi = min(w_lo, summ["omega_R_min"]), max(w_hi, summ["omega_R_max"])
    return points.FamilyRanges(
        v_R=(v_lo, v_hi),
        omega_R=(w_lo, w_hi),
        n_paths=len(refs),
        x_range=tuple(map(float, x_range)),
        y_range=tuple(map(float, y_range)),
    )


_BASELINE_PROBLEMS: dict = {}


def _baseline_problem(*, conditions, margin):
    """What ``points._fast_problem`` returned before: the plain conic `SynthesisProblem`."""
    key = (conditions, float(margin))
    if key not in _BASELINE_PROBLEMS:
        _BASELINE_PROBLEMS[key] = SynthesisProblem(
            16, 3, 2, backend="conic", conditions=conditions, margin=margin, fallback=None
        )
    return _BASELINE_PROBLEMS[key]


def baseline_design_point(**kwargs) -> dict:
    """The ``design`` point with the baseline's premise bounds and synthesis (a sweep point of
    this module)."""
    batched, fast = points.family_ranges, points._fast_problem
    points.family_ranges = per_reference_ranges
    points._fast_problem = _baseline_problem
    try:
        return points.design_point(**kwargs)
    finally:
        points.family_ranges, points._fast_problem = batched, fast


STAGES = ("bounds", "model", "conic data", "clarabel", "certificate", "rest of the point")


@contextlib.contextmanager
def stage_timer(acc: dict):
    """CPU time (``time.process_time``) of each stage of the design points run inside, added to
    ``acc`` by stage name; the outermost call of a stage is timed only."""
    import clarabel

    depth = dict.fromkeys(STAGES, 0)

    def timed(stage, fn):
        def wrapper(*args, **kwargs):
            depth[stage] += 1
            t0 = time.process_time()
            try:
                return fn(*args, **kwargs)
            finally:
                depth[stage] -= 1
                if depth[stage] == 0:
                    acc[stage] = acc.get(stage, 0.0) + time.process_time() - t0

        return wrapper

    solver_cls = clarabel.DefaultSolver

    class Timed:
        def __init__(self, *args):
            self._solver = timed("clarabel", solver_cls)(*args)

        def solve(self):
            return timed("clarabel", self._solver.solve)()

    here = sys.modules[__name__]
    saved = [
        (points, "family_ranges"),
        (here, "per_reference_ranges"),
        (points, "robot_ts_model_from_premises"),
        (_protocol, "check"),
        (_backends.ConicBackend, "data"),
        (_refill.RefilledConic, "data"),
        (clarabel, "DefaultSolver"),
    ]
    saved = [(obj, name, obj.__dict__.get(name, getattr(obj, name))) for obj, name in saved]
    points.family_ranges = timed("bounds", points.family_ranges)
    here.per_reference_ranges = timed("bounds", here.per_reference_ranges)
    points.robot_ts_model_from_premises = timed("model", points.robot_ts_model_from_premises)
    _protocol.check = timed("certificate", _protocol.check)
    _backends.ConicBackend.data = timed("conic data", _backends.ConicBackend.data)
    _refill.RefilledConic.data = timed("conic data", _refill.RefilledConic.data)
    clarabel.DefaultSolver = Timed
    try:
        yield acc
    finally:
        for obj, name, value in saved:
            setattr(obj, name, value)


def stage_costs(fn, boxes, kw) -> dict:
    """CPU ms per point of each stage of ``fn`` over ``boxes`` (one process)."""
    acc: dict = {}
    t0 = time.process_time()
    with stage_timer(acc):
        for x, y in boxes:
            fn(x_half=x, y_half=y, **kw)
    total = time.process_time() - t0
    out = {k: acc.get(k, 0.0) * 1e3 / len(boxes) for k in STAGES[:-1]}
    out["rest of the point"] = total * 1e3 / len(boxes) - sum(out.values())
    out["total"] = total * 1e3 / len(boxes)
    return out


_FIRST_POINT = """
import json, sys, time
t0 = time.perf_counter()
from fuzzypdc.study import points
t1 = time.perf_counter()
kw = json.loads(sys.argv[1])
points.design_point(**kw)
t2 = time.perf_counter()
points.design_point(**kw)
t3 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "first_point_s": t2 - t1, "next_point_s": t3 - t2}))
"""


def worker_costs(kw: dict, repeats: int) -> dict:
    """A fresh process's import of the point module, its first and its second design point
    (wall seconds, median of ``repeats`` processes)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    runs = []
    for _ in range(repeats):
        out = subprocess.run(
            [sys.executable, "-c", _FIRST_POINT, json.dumps(kw)],
            check=True,
            capture_output=True,
            text=True,
            env=env,
        )
        runs.append(json.loads(out.stdout.strip().splitlines()[-1]))
    return {k: float(np.median([r[k] for r in runs])) for k in runs[0]}


_FRESH = """
import json, pathlib, sys, time

t0 = time.perf_counter()
sys.path.insert(0, sys.argv[5])
from fuzzypdc.study.sweep import SweepSpec, run_sweep


def main():
    spec = SweepSpec(
        name="fresh", point=sys.argv[1], grid=json.loads(sys.argv[2]), fixed=json.loads(sys.argv[3])
    )
    res = run_sweep(spec, pathlib.Path(sys.argv[4]), n_workers=2, progress=False)
    print(json.dumps({"points": res.n_points, "failed": res.n_failed, "elapsed_s": res.elapsed,
                      "points_per_s": res.points_per_second,
                      "process_s": time.perf_counter() - t0}))


if __name__ == "__main__":
    main()
"""


def fresh_sweep(point: str, grid: dict, fixed: dict, tmp: pathlib.Path) -> dict:
    """The sweep from a fresh interpreter, as ``fuzzypdc sweep`` runs it: its imports, the
    pool's forkserver and workers started for it; ``process_s`` is from the interpreter's
    first line to the end (points/s of `run_sweep` as everywhere)."""
    script = tmp / "fresh_sweep.py"
    script.write_text(_FRESH)
    out = tmp / f"fresh-{point.replace(':', '-')}.jsonl"
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    t0 = time.perf_counter()
    run = subprocess.run(
        [sys.executable, str(script), point, json.dumps(grid), json.dumps(fixed), str(out),
         str(pathlib.Path(__file__).resolve().parent)],
        check=True, capture_output=True, text=True, env=env,
    )  # fmt: skip
    doc = json.loads(run.stdout.strip().splitlines()[-1])
    doc["wall_s"] = time.perf_counter() - t0
    doc["records"] = _records(out)
    return doc


def engine_costs(grid: dict, tmp: pathlib.Path) -> dict:
    """The sweep engine alone at 2 workers: the built-in ``toy`` point over as many points."""
    sizes = [len(v) for v in grid.values()]
    toy_grid = {"x": [i * 1e-3 for i in range(sizes[0])], "y": [i * 1e-3 for i in range(sizes[1])]}
    out = {}
    two = {"x": [0.0, 1e-3]}
    # the first sweep starts the forkserver (cold), the second finds it (warm)
    for label, g in (("cold, two points", two), ("warm, two points", two), ("grid", toy_grid)):
        spec = SweepSpec(name="toy", point="toy", grid=g, fixed={})
        res = run_sweep(spec, tmp / f"toy-{len(out)}.jsonl", n_workers=N_WORKERS, progress=False)
        out[label] = {"points": res.n_points, "elapsed_s": res.elapsed}
    grid_run, warm = out["grid"], out["warm, two points"]
    per_point = (grid_run["elapsed_s"] - warm["elapsed_s"]) / (grid_run["points"] - 2)
    return {**out, "engine_ms_per_point": per_point * 1e3}


def _ms(stats: dict, per: float) -> dict:
    """Median and quartiles of ``measure`` as milliseconds per point."""
    return {k: stats[k] * per * 1e3 for k in ("median", "q25", "q75")}


def _records(path: pathlib.Path) -> dict:
    out = {}
    for line in path.read_text().splitlines():
        rec = json.loads(line)
        if "params" not in rec:
            continue
        result = {k: v for k, v in (rec.get("result") or {}).items() if k not in VOLATILE}
        out[json.dumps(rec["params"], sort_keys=True)] = (rec["status"], result)
    return out


def machine() -> dict:
    """`_harness.machine` with the versions this benchmark depends on."""
    return _machine(("numpy", "scipy", "clarabel"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a 6 x 6 grid, few repeats")
    ap.add_argument("--out", type=pathlib.Path, default=OUT, help="JSON file to write")
    args = ap.parse_args(argv)
    cfg = tomllib.loads(CONFIG.read_text())
    grid = dict(cfg["grid"])
    if args.quick:
        grid = {k: v[:6] for k, v in grid.items()}
    fixed = dict(cfg["fixed"])
    repeats = 3 if args.quick else 7
    load_before = list(os.getloadavg())

    # boxes timed in one process: the corners and the middle of the grid
    xs, ys = grid["x_half"], grid["y_half"]
    boxes = [(x, y) for x in (xs[0], xs[len(xs) // 2], xs[-1]) for y in (ys[0], ys[-1])]
    ranges = [points.start_box(x_half=x, y_half=y) for x, y in boxes]
    n_samples = int(fixed["n_samples"])
    for (x, y), (xr, yr) in zip(boxes, ranges):
        got = points.family_ranges(xr, yr, n_samples=n_samples)
        want = per_reference_ranges(xr, yr, n_samples=n_samples)
        if got != want:
            print(f"box x_half={x}, y_half={y}: batched {got} != per-reference {want}")
            return 2

    def all_boxes(fn):
        return lambda: [fn(xr, yr, n_samples=n_samples) for xr, yr in ranges]

    rows = []
    st_new = measure(all_boxes(points.family_ranges), repeats=repeats, number=1)
    st_old = measure(all_boxes(per_reference_ranges), repeats=repeats, number=1)
    per = 1.0 / len(ranges)
    rows.append(
        {
            "row": "premise bounds of one point (25 paths)",
            "unit": "ms/point",
            "figure": {
                k: v * per * 1e3 for k, v in st_new.items() if k in ("median", "q25", "q75")
            },
            "baseline": {
                k: v * per * 1e3 for k, v in st_old.items() if k in ("median", "q25", "q75")
            },
            "ratio_baseline_over_figure": st_old["median"] / st_new["median"],
        }
    )

    kw = {**fixed}
    for fn in (points.design_point, baseline_design_point):  # build the problem first
        fn(x_half=boxes[0][0], y_half=boxes[0][1], **kw)
    recs_new = [points.design_point(x_half=x, y_half=y, **kw) for x, y in boxes]
    recs_old = [baseline_design_point(x_half=x, y_half=y, **kw) for x, y in boxes]
    strip = [{k: v for k, v in r.items() if k not in VOLATILE} for r in recs_new + recs_old]
    if strip[: len(boxes)] != strip[len(boxes) :]:
        print("design point: batched and per-reference records differ")
        return 2

    def all_points(fn):
        return lambda: [fn(x_half=x, y_half=y, **kw) for x, y in boxes]

    st_new = measure(all_points(points.design_point), repeats=repeats, number=1)
    st_old = measure(all_points(baseline_design_point), repeats=repeats, number=1)
    solve = float(np.median([r["solve_time"] for r in recs_new])) * 1e3
    cpu = {}
    for label, fn in (("figure", points.design_point), ("baseline", baseline_design_point)):
        t0 = time.process_time()
        for _ in range(repeats):
            all_points(fn)()
        cpu[label] = (time.process_time() - t0) / (repeats * len(boxes))
    rows.append(
        {
            "row": "one design point, one process",
            "unit": "ms/point",
            "figure": {
                k: v * per * 1e3 for k, v in st_new.items() if k in ("median", "q25", "q75")
            },
            "baseline": {
                k: v * per * 1e3 for k, v in st_old.items() if k in ("median", "q25", "q75")
            },
            "ratio_baseline_over_figure": st_old["median"] / st_new["median"],
            "solve_time_ms_median": solve,
            "cpu_ms_per_point": {k: v * 1e3 for k, v in cpu.items()},
            # what 2 workers would do on 2 idle cores, from the CPU time alone (an estimate)
            "cpu_bound_points_per_s": {k: N_WORKERS / v for k, v in cpu.items()},
        }
    )

    # where a point's CPU time goes, over every 4th point of the grid (both codes)
    every = [(x, y) for x in xs for y in ys][::4]
    stages = {
        label: stage_costs(fn, every, kw)
        for label, fn in (("figure", points.design_point), ("baseline", baseline_design_point))
    }
    rows.append(
        {
            "row": f"CPU per design point by stage ({len(every)} points of the grid)",
            "unit": "CPU ms/point",
            "figure": stages["figure"],
            "baseline": stages["baseline"],
            "ratio_baseline_over_figure": stages["baseline"]["total"] / stages["figure"]["total"],
        }
    )
    # what a pool worker costs before its points: imports, first point (problem build)
    workers = worker_costs({"x_half": boxes[0][0], "y_half": boxes[0][1], **kw}, repeats)

    # the sweeps, on a local pool of 2 workers each, baseline first
    sweeps = {}
    with tempfile.TemporaryDirectory() as tmp:
        # the engine alone; its first sweep starts the forkserver, so both timed sweeps find it
        engine = engine_costs(grid, pathlib.Path(tmp))
        rows.append(
            {
                "row": f"pool overhead, {N_WORKERS} workers",
                "unit": "s (engine: ms/point)",
                "worker_import_s": workers["import_s"],
                "worker_first_point_s": workers["first_point_s"],
                "worker_next_point_s": workers["next_point_s"],
                "pool_cold_start_s": engine["cold, two points"]["elapsed_s"],
                "pool_warm_start_s": engine["warm, two points"]["elapsed_s"],
                "engine_ms_per_point": engine["engine_ms_per_point"],
                "engine": engine,
            }
        )
        for label, point in (
            ("baseline", "bench_sweep_design:baseline_design_point"),
            ("figure", "design"),
        ):
            spec = SweepSpec(name=f"bench-{label}", point=point, grid=grid, fixed=fixed)
            out = pathlib.Path(tmp) / f"{label}.jsonl"
            res = run_sweep(spec, out, n_workers=N_WORKERS, progress=False)
            if res.n_failed:
                print(f"{label} sweep: {res.n_failed} failed points: {res.errors}")
                return 2
            sweeps[label] = {
                "points": res.n_points,
                "elapsed_s": res.elapsed,
                "points_per_s": res.points_per_second,
                "load_average_after": list(os.getloadavg()),
                "records": _records(out),
            }
        # and each from a fresh interpreter, as `fuzzypdc sweep` runs it (imports included)
        fresh = {
            label: fresh_sweep(point, grid, fixed, pathlib.Path(tmp))
            for label, point in (
                ("baseline", "bench_sweep_design:baseline_design_point"),
                ("figure", "design"),
            )
        }
    if sweeps["figure"]["records"] != sweeps["baseline"]["records"]:
        print("sweep: batched and per-reference records differ")
        return 2
    if any(f["records"] != sweeps["figure"]["records"] or f["failed"] for f in fresh.values()):
        print("fresh-process sweeps: records differ or points failed")
        return 2
    for f in fresh.values():
        del f["records"]
    n_points = sweeps["figure"]["points"]
    for s in sweeps.values():
        del s["records"]
    for label, pair, clock in (
        (f"design sweep, {n_points} points, {N_WORKERS} workers", sweeps, "elapsed_s"),
        (
            f"design sweep from a fresh process, {n_points} points, {N_WORKERS} workers",
            fresh,
            "process_s",
        ),
    ):
        rows.append(
            {
                "row": label,
                "unit": "points/s",
                "figure": pair["figure"],
                "baseline": pair["baseline"],
                "ratio_baseline_over_figure": pair["baseline"][clock] / pair["figure"][clock],
                "target": TARGET_POINTS_PER_S,
                "met": pair["figure"]["points_per_s"] >= TARGET_POINTS_PER_S,
            }
        )

    head = f"{'row':<42} {'figure':>22} {'baseline':>22} {'speed-up':>9}"
    print(head)
    print("-" * len(head))
    for row in rows[:2]:
        f, b = row["figure"], row["baseline"]
        print(
            f"{row['row']:<42} {f['median']:8.2f} [{f['q25']:.2f}, {f['q75']:.2f}] "
            f"{b['median']:8.2f} [{b['q25']:.2f}, {b['q75']:.2f}] "
            f"{row['ratio_baseline_over_figure']:>8.2f}x"
        )
    st = rows[2]
    print(f"CPU ms per point by stage over {len(every)} points (figure / baseline):")
    for key in (*STAGES, "total"):
        print(f"  {key:<22} {st['figure'][key]:8.2f} {st['baseline'][key]:8.2f}")
    ov = rows[3]
    print(
        f"pool: a worker imports in {ov['worker_import_s']:.2f} s, its first point "
        f"{ov['worker_first_point_s'] * 1e3:.0f} ms (next {ov['worker_next_point_s'] * 1e3:.0f} "
        f"ms); a 2-point toy sweep {ov['pool_cold_start_s']:.2f} s cold (forkserver start), "
        f"{ov['pool_warm_start_s']:.2f} s warm; the engine alone "
        f"{ov['engine_ms_per_point']:.2f} ms/point (toy point: transport, journal with fsync)"
    )
    row = rows[4]
    print(
        f"{row['row']:<42} {row['figure']['points_per_s']:13.2f} pts/s "
        f"{row['baseline']['points_per_s']:13.2f} pts/s "
        f"{row['ratio_baseline_over_figure']:>8.2f}x"
    )
    row = rows[5]
    print(
        f"{'from a fresh process (as fuzzypdc sweep)':<42} "
        f"{row['figure']['points_per_s']:13.2f} pts/s "
        f"{row['baseline']['points_per_s']:13.2f} pts/s "
        f"{row['ratio_baseline_over_figure']:>8.2f}x  (whole process "
        f"{row['figure']['process_s']:.1f} s / {row['baseline']['process_s']:.1f} s)"
    )
    est = rows[1]["cpu_bound_points_per_s"]
    print(
        f"single-process times: ms per point, median [q25, q75]; median solve_time {solve:.1f} ms;"
        f" target {TARGET_POINTS_PER_S:g} points/s: "
        f"{'met' if rows[4]['met'] else 'not met'} in the pool, "
        f"{'met' if rows[5]['met'] else 'not met'} from a fresh process"
    )
    print(
        f"CPU time per design point {cpu['figure'] * 1e3:.1f} ms (baseline "
        f"{cpu['baseline'] * 1e3:.1f} ms): {N_WORKERS} idle cores would do about "
        f"{est['figure']:.0f} points/s (baseline {est['baseline']:.0f})"
    )
    info = machine()
    info["load_average_before"] = load_before
    print(f"load average {load_before} before, {info['load_average']} after, {info['cores']} cores")
    doc = {
        "what": __doc__.splitlines()[0],
        "config": str(CONFIG.relative_to(ROOT)),
        "grid": grid,
        "fixed": fixed,
        "quick": args.quick,
        "rows": rows,
        "machine": info,
    }
    write_json(args.out, doc)  # atomic; non-finite numbers as null
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
