"""A type-1 PDC design for the robot: 16-rule T-S model, LMI synthesis, certificate, poles.

Run:  python examples/02_type1_design.py

One LMI solve (Tanaka-Wang conditions with an imposed decay rate), then the independent numpy
check of the returned gains and the closed-loop poles of the local loops A_i - B_i F_i.
"""

import numpy as np

from fuzzypdc.robot.paths import Reference, paper_path
from fuzzypdc.robot.tracking import ERROR_BOX, robot_ts_model
from fuzzypdc.synthesis import synthesize
from fuzzypdc.ts.analysis import closed_loop_poles

reference = Reference(paper_path("a"))

# Premises z = (omega_R, v_R sinc(e_theta), e_y, e_x); their bounds come from the path and from
# the error box |e_x|, |e_y| <= 0.2 m, |e_theta| <= pi/2 where the model is exact.
model = robot_ts_model(reference, box=ERROR_BOX)
print(f"T-S model: {model.n_rules} rules, {model.n_states} states, {model.n_inputs} inputs")
for pv in model.premises:
    print(f"  {pv.name:>18s} in [{pv.low:+.4f}, {pv.high:+.4f}]")

design = synthesize(model, conditions="tanaka-wang", objective="feasibility", decay_rate=0.5)
print(f"status: {design.status} ({design.solver}, {design.solve_time:.2f} s in the solver)")
print(f"certified: {design.certified}")
cert = design.certificate
if cert is not None:
    # recomputed with numpy from F and P alone: the solver's status is not evidence
    print(f"  {cert.message}")
design.require()  # raises InfeasibleLMIError / CertificationError / SolverError otherwise

poles = closed_loop_poles(model, design.F)
lo, hi = poles.local_real_range
z_lo, z_hi = poles.local_damping_range
print(f"local poles: real parts in [{lo:.3f}, {hi:.3f}], damping in [{z_lo:.3f}, {z_hi:.3f}]")
print("F_0 (rule 0, every premise at its low bound):")
print(np.array2string(design.F[0], precision=3))
