"""A tiny parameter sweep on the local process pool, resumable from its JSON-lines file.

Run:  python examples/05_sweep.py [OUTPUT_DIR]

The built-in "toy" point has a closed form (feasible inside the unit disc), so the sweep takes a
second; replace it by point = "design" (a 16-rule LMI design per point, see
fuzzypdc.study.points) to map where the robot's LMIs stay feasible.
"""

import sys
import tempfile
from pathlib import Path

from fuzzypdc.study.sweep import SweepSpec, read_records, run_sweep


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    records_path = out / "toy.jsonl"
    spec = SweepSpec(
        name="toy-grid", point="toy", grid={"x": [0.0, 0.5, 1.0], "y": [-1.0, 0.0, 1.0]}
    )
    print(f"{len(spec.points())} points over {spec.parameters}")

    result = run_sweep(spec, records_path, n_workers=2, force=True, progress=False)
    summary = result.summary()
    print(f"ok: {summary['n_ok']}, failed: {summary['n_failed']}")

    # Running again with resume=True skips every finished point.
    again = run_sweep(spec, records_path, n_workers=2, resume=True, progress=False)
    print(f"resumed: {again.summary()['n_skipped']} points already done, {again.n_run} run")

    for rec in read_records(records_path)[:3]:
        print(rec["params"], rec["status"], rec.get("result"))
    print(f"records: {records_path}")


if __name__ == "__main__":  # the pool's worker processes import this file too: guard the work
    default = Path(tempfile.mkdtemp(prefix="fuzzypdc-05-"))
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else default)
