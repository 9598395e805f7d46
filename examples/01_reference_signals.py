"""Reference signals of the paper's path (a): exact extremes and the v_R / omega_R profiles.

Run:  python examples/01_reference_signals.py [OUTPUT_DIR]

The figure goes to OUTPUT_DIR (default: a new temporary folder), never into the repository.
"""

import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: no window, works in CI
import matplotlib.pyplot as plt
import numpy as np

from fuzzypdc.robot.paths import FixedDuration, Reference, paper_path

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="fuzzypdc-01-"))
out.mkdir(parents=True, exist_ok=True)

# Path (a): P0 = (0.4, 0.7), P3 = (1.5, 0.7), both headings -90 deg, handles of 1 m.
curve = paper_path("a")
reference = Reference(curve, FixedDuration(1.0))  # the paper's time law s = t / T, T = 1 s
print("control points [m]:", curve.control_points.tolist())

# summary() refines the extremes numerically (the paper quotes values read off a grid).
summary = reference.summary()
for key, value in summary.items():
    print(f"{key:>12s} = {value:.6f}")

t = np.linspace(0.0, reference.duration, 501)  # [s]
ref = reference.sample(t)
fig, (ax_v, ax_w) = plt.subplots(2, 1, sharex=True, figsize=(6, 5))
ax_v.plot(ref.t, ref.v_R)
ax_v.set_ylabel("v_R [m/s]")
ax_w.plot(ref.t, ref.omega_R)
ax_w.set_ylabel("omega_R [rad/s]")
ax_w.set_xlabel("t [s]")
fig.suptitle("path (a): reference speeds")
fig.savefig(out / "reference_signals.png", dpi=100)
plt.close(fig)
print(f"figure: {out / 'reference_signals.png'}")
