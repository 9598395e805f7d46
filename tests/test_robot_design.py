"""Type-1 designs for the robot: defaults, the start-certified design, state scaling."""

import numpy as np
import pytest

from fuzzypdc.robot.design import DEFAULT_OBJECTIVE, design_type1
from fuzzypdc.robot.paths import Reference, paper_path
from fuzzypdc.robot.simulation import simulate
from fuzzypdc.robot.tracking import ERROR_BOX
from fuzzypdc.study.config import DEFAULT_CONFIG, start_options
from fuzzypdc.synthesis import certify
from fuzzypdc.ts.analysis import box_excursion

E0 = np.array([-0.1, -0.1, np.deg2rad(-6.0)])
V_DECREASE_TOL = 1e-9  # relative, on V(t_k+1) - V(t_k) along an RK4 trajectory


@pytest.fixture(scope="module")
def reference():
    return Reference(paper_path("a"))


@pytest.fixture(scope="module")
def certified_for_start(reference):
    return design_type1(
        reference,
        e0=E0,
        name="type1-certified",
        **start_options(DEFAULT_CONFIG["type1"]),
    )


def test_start_design_contains_e0_and_keeps_the_run_in_the_box(reference, certified_for_start):
    rd = certified_for_start
    assert rd.certified
    sc = rd.scenario()
    assert sc.certified and sc.V0 <= sc.region.level
    res = simulate(reference, rd.controller(), E0, dt=1e-3)
    exc = box_excursion(res.e, ERROR_BOX, t=res.t)
    assert not exc.left.any()
    # V = e' P e never grows while the trajectory stays in the region (decay certified)
    V = np.einsum("ki,ij,kj->k", res.e[:, 0], rd.design.P, res.e[:, 0])
    assert np.all(np.diff(V) <= V_DECREASE_TOL * V[:-1])
    assert V[-1] <= V[0] * np.exp(-2 * 0.3 * res.t[-1]) * (1 + 1e-6)


def test_scaled_solution_passes_an_independent_certificate_in_original_coordinates(
    reference, certified_for_start
):
    d = certified_for_start.design
    assert d.details.get("scaling") is not None
    # rebuild the check from scratch: only F, P and the original options
    cert = certify(
        (d.F, d.P),
        certified_for_start.model,
        conditions="tanaka-wang",
        decay_rate=0.3,
        e0=E0,
        input_bound=8.0,
        region_box=ERROR_BOX,
    )
    assert cert.passed and cert.margin > 0
    # the input bound holds on the certified ellipsoid {e' P e <= 1}
    L = np.linalg.cholesky(np.linalg.inv(d.P))
    u = np.random.default_rng(0).normal(size=(2000, 3))
    e = (u / np.linalg.norm(u, axis=1, keepdims=True)) @ L.T
    assert np.abs(np.einsum("rmn,kn->krm", d.F, e)).max() > 0
    assert np.linalg.norm(np.einsum("rmn,kn->krm", d.F, e), axis=-1).max() <= 8.0 * (1 + 1e-6)


def test_default_design_entry_has_the_results_contract(reference):
    rd = design_type1(reference, e0=E0, **DEFAULT_OBJECTIVE)
    assert rd.certified
    entry = rd.entry()
    assert np.shape(entry["F"]) == (16, 2, 3) and np.shape(entry["P"]) == (3, 3)
    assert np.shape(entry["premise_bounds"]) == (4, 2)
    assert entry["condition"] == "tanaka-wang"
    assert all(lo < hi for lo, hi in entry["premise_bounds"])
    assert np.linalg.eigvalsh(np.array(entry["P"])).min() > 0


def test_uncertified_design_refuses_to_make_a_controller(reference):
    from fuzzypdc.errors import InfeasibleLMIError

    rd = design_type1(
        reference,
        e0=E0,
        conditions="tanaka-wang",
        objective="feasibility",
        decay_rate=50.0,
        input_bound=1.0,
        region_box=True,
        diagnose=False,
    )
    assert not rd.certified and rd.design.status == "infeasible"
    with pytest.raises(InfeasibleLMIError):
        rd.controller()
