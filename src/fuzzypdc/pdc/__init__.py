"""The PDC law over any premise function, and closed-loop simulation of any model.

This subpackage is part of the generic library: it knows T-S models (`fuzzypdc.ts`) and nothing
of the robot.  `PDCLaw` and `IT2PDCLaw` evaluate ``u = -sum_i k_i(z) F_i x`` for a premise
function ``z = premises(x, *signals)``; `simulate_closed_loop` integrates ``x' = f(x, u)`` with
such a law by fixed-step RK4 over a batch of initial states.  The robot's PDC controllers
(`fuzzypdc.robot.controllers.pdc`) are these laws with the robot's premises, the feedforward and
a compiled fast path.
"""

from fuzzypdc.pdc.closed_loop import ClosedLoopResult, simulate_closed_loop
from fuzzypdc.pdc.law import IT2PDCLaw, PDCLaw, RegionMonitor

__all__ = ["PDCLaw", "IT2PDCLaw", "RegionMonitor", "simulate_closed_loop", "ClosedLoopResult"]
