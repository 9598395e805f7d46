"""Classical controller vs type-1 PDC on path (a) from the paper's initial error.

Run:  python examples/03_simulate_and_compare.py [OUTPUT_DIR]

e0 = (-0.1 m, -0.1 m, -6 deg): the paper prints "-6" without a unit; -6 rad would lie outside
the region |e_theta| <= pi/2 where the fuzzy model is exact, so it is read as degrees.
"""

import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from fuzzypdc.robot.controllers.classical import ClassicalController
from fuzzypdc.robot.controllers.pdc import PDCController
from fuzzypdc.robot.metrics import metrics_summary, tracking_metrics
from fuzzypdc.robot.paths import Reference, paper_path
from fuzzypdc.robot.simulation import simulate
from fuzzypdc.robot.tracking import ERROR_BOX, robot_ts_model
from fuzzypdc.synthesis import synthesize

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="fuzzypdc-03-"))
out.mkdir(parents=True, exist_ok=True)

reference = Reference(paper_path("a"))
e0 = np.array([-0.1, -0.1, np.deg2rad(-6.0)])  # [m, m, rad]
dt = 1e-3  # [s]

model = robot_ts_model(reference, box=ERROR_BOX)
design = synthesize(model, objective="feasibility", decay_rate=0.5).require()
print(f"type-1 design certified: {design.certified}")

controllers = {
    "classical": ClassicalController(zeta=0.6, g=0.1),  # the paper's gains
    "type1": PDCController(model, design.F, name="type1"),
}
results = {}
print(f"{'controller':>10s} {'ISE':>10s} {'IAE':>10s} {'effort':>10s} {'max|e_y| [m]':>13s}")
for name, controller in controllers.items():
    res = simulate(reference, controller, e0, dt=dt)
    m = metrics_summary(tracking_metrics(res, box=ERROR_BOX), 0)
    results[name] = res
    print(
        f"{name:>10s} {m['ise']:10.5f} {m['iae']:10.5f} {m['effort']:10.4f} "
        f"{m['max_abs_error']['e_y']:13.4f}"
    )
pdc = controllers["type1"]
print(f"type1 premises outside the model's bounds: {pdc.region_counter.fraction_outside:.1%}")

fig, axes = plt.subplots(3, 1, sharex=True, figsize=(6, 6))
for name, res in results.items():
    for k, (ax, label) in enumerate(zip(axes, ("e_x [m]", "e_y [m]", "e_theta [rad]"))):
        ax.plot(res.t, res.e[:, 0, k], label=name)
        ax.set_ylabel(label)
axes[0].legend()
axes[-1].set_xlabel("t [s]")
fig.savefig(out / "errors.png", dpi=100)
plt.close(fig)
print(f"figure: {out / 'errors.png'}")
