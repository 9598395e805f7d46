"""The generic PDC laws, compiled blend against the numpy path, measured in the same run.

``PDCLaw`` (type-1) and ``IT2PDCLaw`` (interval type-2, footprints 20 % of each premise range,
``m = 1/2``) of one model of 16 rules (4 premises, 4 states, 2 inputs), premises = states, at
batch sizes 1 (a state of shape (n,)) up to 100,000 (``--quick``: up to 4,096).  Before anything
is timed each compiled output is checked against the numpy path to 1e-12 on the same states
(some outside the premise bounds); a mismatch stops the run.  Every figure is the median of
repeated samples with its interquartile range; the ratio is compiled / numpy (below 1: the
compiled blend is faster).  The kernel is compiled (or loaded from numba's disk cache) before
timing.  Timings from a loaded machine (``load_average`` above the core count) are not
comparable.

    PYTHONPATH=src .venv/bin/python benchmarks/bench_pdc_law.py [--quick] [--out FILE]

writes ``benchmarks/results/pdc_law.json`` by default.
"""

from __future__ import annotations

import argparse
import functools
import pathlib
import sys

import numpy as np
from _harness import machine as _machine
from _harness import measure

from fuzzypdc.io import write_json
from fuzzypdc.pdc import IT2PDCLaw, PDCLaw, _kernels
from fuzzypdc.ts.it2 import IT2Premise, IT2TSModel
from fuzzypdc.ts.model import PremiseVariable, TSModel

EQUAL_TOL = 1e-12
N_STATES, N_INPUTS, N_PREMISES = 4, 2, 4
OUT = pathlib.Path(__file__).resolve().parent / "results" / "pdc_law.json"


def models():
    """The type-1 model and its IT2 version (footprints 20 % of each range), fixed gains."""
    rng = np.random.default_rng(0)
    r = 2**N_PREMISES
    prem = [PremiseVariable(f"x{j}", -1.0 - 0.1 * j, 1.0 + 0.2 * j) for j in range(N_PREMISES)]
    t1 = TSModel(
        A=rng.normal(size=(r, N_STATES, N_STATES)),
        B=rng.normal(size=(r, N_STATES, N_INPUTS)),
        premises=prem,
    )
    fp = []
    for p in prem:
        w = 0.2 * (p.high - p.low)
        fp.append(IT2Premise(p.name, p.low, p.low + w, p.high - w, p.high))
    it2 = IT2TSModel(outer=t1, premises=tuple(fp))
    F = rng.normal(size=(r, N_INPUTS, N_STATES))
    return t1, it2, F


def machine() -> dict:
    """`_harness.machine` with the versions this benchmark depends on."""
    return _machine(("numpy", "numba"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small batches, few repeats")
    ap.add_argument("--out", type=pathlib.Path, default=OUT, help="JSON file to write")
    args = ap.parse_args(argv)
    if not _kernels.available():
        print("numba is not available (or FUZZYPDC_NO_JIT is set): nothing to compare")
        return 1
    sizes = (1, 64, 4096) if args.quick else (1, 64, 4096, 100_000)
    repeats = 5 if args.quick else 15
    t1, it2, F = models()
    idx = tuple(range(N_PREMISES))
    laws = {
        "PDCLaw": lambda c: PDCLaw(t1, F, idx, monitor=False, compiled=c),
        "IT2PDCLaw": lambda c: IT2PDCLaw(it2, F, idx, monitor=False, compiled=c),
    }
    rng = np.random.default_rng(1)
    rows = []
    for name, make in laws.items():
        fast, slow = make(True), make(False)
        for n in sizes:
            x = rng.uniform(-1.3, 1.3, (n, N_STATES))  # some premises outside the bounds
            arg = x[0] if n == 1 else x
            got, want = fast(arg), slow(arg)  # also compiles (or loads) the kernel
            err = float(np.max(np.abs(got - want)))
            if not err <= EQUAL_TOL:
                print(f"{name}, batch {n}: compiled and numpy differ by {err:.3g}")
                return 2
            # about 0.05 s per sample whatever the size
            t_one = measure(functools.partial(slow, arg), repeats=1, number=3)["median"]
            number = max(1, int(0.05 / max(t_one, 1e-7)))
            st_c = measure(functools.partial(fast, arg), repeats=repeats, number=number)
            st_n = measure(functools.partial(slow, arg), repeats=repeats, number=number)
            rows.append(
                {
                    "law": name,
                    "batch": n,
                    "state_shape": list(arg.shape),
                    "compiled_s": st_c,
                    "numpy_s": st_n,
                    "ratio_compiled_over_numpy": st_c["median"] / st_n["median"],
                    "max_abs_difference": err,
                }
            )
    head = f"{'law':<10} {'batch':>7} {'compiled':>20} {'numpy':>20} {'compiled/numpy':>15}"
    print(head)
    print("-" * len(head))

    def cell(st, n):
        per = 1e6 / n
        return f"{st['median'] * per:8.3g} [{st['q25'] * per:.3g}, {st['q75'] * per:.3g}]"

    for row in rows:
        n = row["batch"]
        print(
            f"{row['law']:<10} {n:>7} {cell(row['compiled_s'], n):>20} "
            f"{cell(row['numpy_s'], n):>20} {row['ratio_compiled_over_numpy']:>15.3f}"
        )
    print("times: microseconds per state, median [q25, q75]")
    info = machine()
    print(f"load average {info['load_average']} on {info['cores']} cores")
    doc = {
        "what": __doc__.splitlines()[0],
        "model": {"rules": 2**N_PREMISES, "states": N_STATES, "inputs": N_INPUTS},
        "quick": args.quick,
        "rows": rows,
        "machine": info,
    }
    write_json(args.out, doc)  # atomic; non-finite numbers as null
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
