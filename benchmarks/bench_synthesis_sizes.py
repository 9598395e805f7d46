"""Synthesis on the direct conic path against the cvxpy path, by family and by model size.

Rows (each the conic back end beside the cvxpy back end, measured in the same run):

- the 16-rule robot model (``robot_ts_model(Reference(paper_path('a')))``, the study's error box)
  with the study's guaranteed cost (``Q = diag(10, 10, 30)``, ``R = I``, the study's ``e0``),
  then with an input bound, a region box and a pole region (``Disc(0, 50)``) added;
- the 16-rule IT2 model of the study's path family (membership-dependent Tanaka-Wang, the
  same guaranteed cost);
- the two guaranteed-cost rows again with ``cost_lift=True`` (``n x n`` cost blocks, the same
  statement's optimum, `fuzzypdc.synthesis.SynthesisOptions`);
- random models of 64 and 256 rules (6 and 8 premises; 4 states, 2 inputs; ``A_i = A_0 +
  0.05 N(0, 1)``, ``B_i = B_0 + 0.05 N(0, 1)``, seed 0), Tanaka-Wang with decay rate 0.1.

Each figure is a whole ``synthesize`` / ``synthesize_it2`` call (statement build, scaling,
assembly, Clarabel, certificate, retries), the median of ``repeats`` calls (one call for the
big models).  Beside it, from one more conic call, Clarabel's own ``solve_time`` and iteration
count summed over that call's solves: the part that only a different statement or solver can
remove.  Before anything is timed both back ends design each problem once: their verdicts
must agree, a certified design is re-checked with `fuzzypdc.synthesis.certify` on the model,
and the two certificates' margins are recorded; a disagreement or a failed re-check stops the
run.  The cvxpy rows of the big models are its build (``CvxpyBackend``: building and compiling
the parameterised problem) plus one solve; ``--quick`` skips the 256-rule model and the cvxpy
row of the 64-rule one (minutes on this machine).  Timings from a loaded machine
(``load_average`` above the core count) are not comparable.

    PYTHONPATH=src .venv/bin/python benchmarks/bench_synthesis_sizes.py [--quick] [--out FILE]

writes ``benchmarks/results/synthesis_sizes.json`` by default.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import sys
import time

import numpy as np
from _harness import machine as _machine

from fuzzypdc.io import write_json
from fuzzypdc.robot.kinematics import sinc
from fuzzypdc.robot.paths import Reference, paper_path
from fuzzypdc.robot.tracking import ERROR_BOX, robot_it2_model, robot_ts_model
from fuzzypdc.study.config import load_config
from fuzzypdc.study.setup import study_setup, uncertainty_from_config
from fuzzypdc.synthesis import Disc, certify, synthesize
from fuzzypdc.synthesis.it2 import IT2Design, certify_it2, synthesize_it2
from fuzzypdc.ts.model import PremiseVariable, TSModel

OUT = pathlib.Path(__file__).resolve().parent / "results" / "synthesis_sizes.json"
TARGETS_S = {"type1-gc": 0.020, "it2-gc": 0.100, "random-64": 2.0, "random-256": 30.0}


def random_model(n_premises: int, *, n: int = 4, m: int = 2, seed: int = 0) -> TSModel:
    """``2**n_premises`` rules about one stabilisable ``(A_0, B_0)``."""
    rng = np.random.default_rng(seed)
    r = 2**n_premises
    A0 = 0.5 * rng.normal(size=(n, n))
    A = A0[None] + 0.05 * rng.normal(size=(r, n, n))
    B0 = rng.normal(size=(n, m))
    B = B0[None] + 0.05 * rng.normal(size=(r, n, m))
    prem = [PremiseVariable(f"z{j}", -1.0, 1.0) for j in range(n_premises)]
    return TSModel(A=A, B=B, premises=prem)


def robot_models():
    """The 16-rule type-1 model, the study's IT2 model and the study's ``e0``."""
    config = load_config()
    setup = study_setup(config)
    box = ERROR_BOX
    n_grid = int(config["type2"]["n_grid"])
    unc = uncertainty_from_config(config, setup.reference)
    ranges = unc.family(n_grid=n_grid).premise_ranges(box=box)
    outer = unc.outer_extremes(n_grid=n_grid)
    s_lo = float(sinc(box[2]))
    it2 = robot_it2_model(
        ranges,
        box=box,
        outer={
            "omega_R": (outer["omega_R_min"], outer["omega_R_max"]),
            "v_R sinc(e_theta)": (outer["v_R_min"] * s_lo, outer["v_R_max"]),
        },
    )
    t1 = robot_ts_model(Reference(paper_path("a")), box=box)
    return t1, it2, np.asarray(setup.e0, dtype=float)


def problems(quick: bool):
    """``(name, target key, model, call(backend) -> design, repeats, skip cvxpy)``."""
    t1, it2, e0 = robot_models()
    gc = {"objective": "guaranteed-cost", "Q": np.diag([10.0, 10.0, 30.0]), "R": np.eye(2)}
    gc["e0"] = e0
    extra = {
        "input_bound": 20.0,
        "region_box": np.array(ERROR_BOX),
        "pole_region": Disc(q=0.0, rho=50.0),
    }
    out = [
        (
            "16 rules, guaranteed cost",
            "type1-gc",
            t1,
            lambda bk: synthesize(t1, backend=bk, diagnose=False, **gc),
            5,
            False,
        ),
        (
            "16 rules, gc + input bound, box, disc",
            "type1-gc",
            t1,
            lambda bk: synthesize(t1, backend=bk, diagnose=False, **gc, **extra),
            5,
            False,
        ),
        (
            "16 rules IT2, guaranteed cost",
            "it2-gc",
            it2,
            lambda bk: synthesize_it2(it2, backend=bk, diagnose=False, **gc),
            3,
            False,
        ),
        (
            "16 rules, guaranteed cost, cost_lift",
            "type1-gc",
            t1,
            lambda bk: synthesize(t1, backend=bk, diagnose=False, cost_lift=True, **gc),
            5,
            False,
        ),
        (
            "16 rules IT2, guaranteed cost, cost_lift",
            "it2-gc",
            it2,
            lambda bk: synthesize_it2(it2, backend=bk, diagnose=False, cost_lift=True, **gc),
            3,
            False,
        ),
    ]
    for p, key in ((6, "random-64"), (8, "random-256")):
        if quick and p == 8:
            continue
        mdl = random_model(p)
        out.append(
            (
                f"{2**p} rules, decay rate 0.1",
                key,
                mdl,
                lambda bk, mdl=mdl: synthesize(mdl, backend=bk, diagnose=False, decay_rate=0.1),
                1,
                quick or p == 8,
            )
        )
    return out


def clarabel_share(call) -> tuple[float, int, int]:
    """Clarabel's own solve time [s] (its ``solve_time``), iterations and solves of one call.

    The part of a design that no change outside the solver can remove: the floor under the
    ``conic`` figure for this statement with `fuzzypdc.synthesis._backends.CLARABEL_SETTINGS`.
    """
    import clarabel

    real = clarabel.DefaultSolver
    seen = []

    class Recording:
        def __init__(self, *args):
            self._solver = real(*args)

        def solve(self):
            sol = self._solver.solve()
            seen.append((float(sol.solve_time), int(sol.iterations)))
            return sol

    clarabel.DefaultSolver = Recording
    try:
        call("conic")
    finally:
        clarabel.DefaultSolver = real
    return sum(t for t, _ in seen), sum(k for _, k in seen), len(seen)


def timed(fn, *args):
    t0 = time.perf_counter()
    out = fn(*args)
    return out, time.perf_counter() - t0


def machine() -> dict:
    """`_harness.machine` with the versions this benchmark depends on."""
    return _machine(("numpy", "scipy", "clarabel", "cvxpy"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="no 256-rule model, no big cvxpy row")
    ap.add_argument("--out", type=pathlib.Path, default=OUT, help="JSON file to write")
    args = ap.parse_args(argv)
    load_before = list(os.getloadavg())
    rows = []
    for name, key, model, call, repeats, skip_cvxpy in problems(args.quick):
        # verdicts first: the conic design, re-checked; the cvxpy design when it is run
        conic, t_first = timed(call, "conic")
        if conic.certified:
            if isinstance(conic, IT2Design):
                cert, ratios = certify_it2(conic, model)
                ok = cert.passed and (ratios is None or ratios.passed)
            else:
                cert = certify(conic, model)
                ok = cert.passed
            if not ok:
                print(f"{name}: the conic design does not pass its re-check: {cert.message}")
                return 2
        cv = None
        if not skip_cvxpy:
            cv, t_cv = timed(call, "cvxpy")
            if cv.status != conic.status:
                print(f"{name}: conic {conic.status}, cvxpy {cv.status}: the verdicts differ")
                return 2
        samples = [t_first]
        if repeats > 1:
            samples = [timed(call, "conic")[1] for _ in range(repeats)]
        t_conic = float(np.median(samples))
        if cv is not None:
            cv_samples = [t_cv]
            if repeats > 1:
                cv_samples = [timed(call, "cvxpy")[1] for _ in range(repeats)]
            t_cvxpy = float(np.median(cv_samples))
        else:
            t_cvxpy = None
        t_clarabel, iterations, n_solves = clarabel_share(call)
        margin = conic.certificate.margin if conic.certificate is not None else None
        cv_margin = cv.certificate.margin if cv is not None and cv.certificate is not None else None
        rows.append(
            {
                "problem": name,
                "rules": int(model.A.shape[0]) if hasattr(model, "A") else 16,
                "target": key,
                "target_s": TARGETS_S[key],
                "verdict": conic.status,
                "conic_s": t_conic,
                "cvxpy_s": t_cvxpy,
                "ratio_conic_over_cvxpy": None if t_cvxpy is None else t_conic / t_cvxpy,
                "clarabel_s": t_clarabel,
                "clarabel_iterations": iterations,
                "clarabel_solves": n_solves,
                "target_met": t_conic <= TARGETS_S[key],
                "conic_margin": margin,
                "cvxpy_margin": cv_margin,
                "repeats": repeats,
            }
        )
    head = (
        f"{'problem':<42} {'verdict':>10} {'conic s':>9} {'cvxpy s':>9} {'ratio':>7} "
        f"{'target s':>9} {'met':>4} {'Clarabel s':>10} {'its':>5}"
    )
    print(head)
    print("-" * len(head))
    for r in rows:
        cvs = "-" if r["cvxpy_s"] is None else f"{r['cvxpy_s']:.3f}"
        ratio = "-" if r["ratio_conic_over_cvxpy"] is None else f"{r['ratio_conic_over_cvxpy']:.3f}"
        print(
            f"{r['problem']:<42} {r['verdict']:>10} {r['conic_s']:>9.3f} {cvs:>9} {ratio:>7} "
            f"{r['target_s']:>9.3f} {'yes' if r['target_met'] else 'no':>4} "
            f"{r['clarabel_s']:>10.3f} {r['clarabel_iterations']:>5d}"
        )
    print("times: seconds per design (median); ratio conic / cvxpy (below 1: conic faster)")
    print(
        "Clarabel s, its: Clarabel's own solve time and iterations inside one conic design "
        "(every solve of the call), the floor under the conic figure for that statement"
    )
    info = machine()
    info["load_average_before"] = load_before
    print(f"load average {load_before} before, {info['load_average']} after, {info['cores']} cores")
    doc = {"what": __doc__.splitlines()[0], "quick": args.quick, "rows": rows, "machine": info}
    write_json(args.out, doc)  # atomic; non-finite numbers as null
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
