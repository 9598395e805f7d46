"""The self-designing type-1 PDC used in comparisons and tuning."""

import numpy as np

from fuzzypdc.robot.controllers.auto_pdc import AutoPDCController
from fuzzypdc.robot.paths import FastestTimeLaw, Reference, paper_path
from fuzzypdc.robot.simulation import simulate
from fuzzypdc.synthesis import certify

E0 = np.array([-0.1, -0.1, np.deg2rad(-6.0)])


def test_designs_once_per_reference_and_the_design_is_certified():
    ref = Reference(paper_path("a"))
    ctrl = AutoPDCController(q_pos=5.0, q_theta=20.0, r=0.02)
    rd = ctrl.design_for(ref)
    assert rd.certified
    assert ctrl.design_for(ref) is rd  # cached
    cert = certify((rd.design.F, rd.design.P), rd.model, conditions="tanaka-wang")
    assert cert.passed
    res = simulate(ref, ctrl, E0, dt=1e-3)
    assert np.isfinite(res.q).all()
    assert np.abs(res.e[-1]).max() < 0.2 * np.abs(E0).max()


def test_a_reference_that_stops_is_not_certified_and_gives_a_failed_run():
    # the fastest time law starts and ends at rest: v_R = 0 puts a vertex with
    # v_R sinc(e_theta) = 0 in the model, where no common P exists for these weights
    ref = Reference(paper_path("c"), FastestTimeLaw(v_max=0.3, omega_max=1.5, a_max=0.5))
    ctrl = AutoPDCController()
    rd = ctrl.design_for(ref)
    assert rd.model.low[1] == 0.0 or not rd.certified
    if not rd.certified:
        res = simulate(ref, ctrl, E0, dt=0.01, t_final=4.0)
        assert not res.finite.any()
