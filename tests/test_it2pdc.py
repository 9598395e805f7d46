"""Tests of the IT2 PDC controller: the law by hand, batch, reduction to type-1, certificate."""

import numpy as np
import pytest

from fuzzypdc.errors import InvalidInputError
from fuzzypdc.robot import kinematics as robot
from fuzzypdc.robot.controllers.base import Controller
from fuzzypdc.robot.controllers.it2pdc import IT2PDCController
from fuzzypdc.robot.controllers.pdc import PDCController
from fuzzypdc.robot.family import PAPER_FAMILIES
from fuzzypdc.robot.simulation import simulate
from fuzzypdc.robot.tracking import premises, robot_it2_model, robot_ts_model_from_premises
from fuzzypdc.synthesis.it2 import synthesize_it2
from fuzzypdc.ts.analysis import certified_region
from fuzzypdc.ts.it2 import IT2Premise, IT2TSModel

TOL = 1e-12
BOX = np.array([0.2, 0.2, np.pi / 2])
LYAPUNOV_RTOL = 1e-6  # V(t) <= V(0) exp(-2 alpha t) (1 + LYAPUNOV_RTOL) along RK4 trajectories


@pytest.fixture(scope="module")
def setup():
    fam = PAPER_FAMILIES["start_point"].family(n_grid=3)
    model = robot_it2_model(fam.premise_ranges(box=BOX), box=BOX)
    F = np.random.default_rng(1).normal(size=(16, 2, 3))
    rng = np.random.default_rng(2)
    N = 64
    e = rng.uniform(-1, 1, (N, 3)) * BOX
    sample = fam.sample(rng.uniform(0, 1, 1)).take(0)  # (9,) paths at one time
    idx = rng.integers(0, fam.n_paths, N)
    one = type(sample)(**{k: getattr(sample, k)[idx] for k in sample.__dataclass_fields__})
    return fam, model, F, e, one


def test_is_a_controller(setup):
    _, model, F, _, _ = setup
    c = IT2PDCController(model, F)
    assert isinstance(c, Controller) and c.n_states == 0 and c.sample_time is None


@pytest.mark.parametrize("m", [0.0, 0.5, 0.8, 1.0])
def test_command_equals_law_by_hand(setup, m):
    _, model, F, e, ref = setup
    c = IT2PDCController(model, F, weight_m=m)
    u = c.command(0.0, e, ref, np.zeros((len(e), 0)))
    for k in range(len(e)):
        z = premises(e[k], ref[k])
        h = model.firing_strengths(z)
        u_B = -sum(((1 - m) * h.lower[i] + m * h.upper[i]) * F[i] @ e[k] for i in range(16))
        u_F = robot.feedforward(e[k], ref.v_R[k], ref.omega_R[k])
        np.testing.assert_allclose(u[k], u_F + u_B, atol=TOL, rtol=0)


def test_batched_equals_scalar_loop(setup):
    _, model, F, e, ref = setup
    c = IT2PDCController(model, F)
    U = c(0.0, e, ref)
    for k in range(len(e)):
        np.testing.assert_allclose(c(0.0, e[k], ref[k])[0], U[k], atol=TOL, rtol=0)


def test_zero_width_footprint_gives_the_type1_controller(setup):
    _, model, F, e, ref = setup
    t1 = robot_ts_model_from_premises(model.outer.premises)
    it2 = IT2TSModel(outer=t1, premises=tuple(IT2Premise.type1(p) for p in t1.premises))
    for m in (0.0, 0.5, 1.0):
        u2 = IT2PDCController(it2, F, weight_m=m)(0.0, e, ref)
        u1 = PDCController(t1, F)(0.0, e, ref)
        np.testing.assert_allclose(u2, u1, atol=TOL, rtol=0)


def test_bad_inputs_are_refused(setup):
    _, model, F, _, _ = setup
    with pytest.raises(InvalidInputError, match="weight_m"):
        IT2PDCController(model, F, weight_m=2.0)
    with pytest.raises(InvalidInputError, match="F: expected shape"):
        IT2PDCController(model, F[:4])
    with pytest.raises(InvalidInputError, match="IT2TSModel"):
        IT2PDCController(model.outer, F)


def test_region_counter_counts_premises_outside(setup):
    _, model, F, e, ref = setup
    c = IT2PDCController(model, F)
    c(0.0, e, ref)
    assert c.region_counter.n_evaluations == len(e) and c.region_counter.n_outside == 0
    c(0.0, e * 3.0, ref)  # e_x, e_y beyond the box
    assert c.region_counter.n_outside > 0


def test_unmonitored_batch_equals_monitored_blocks(setup):
    """A batch of 800 family states without the monitor gives the commands of the monitored
    controller in blocks of 100.  The speed of a batch is a benchmark row:
    ``type2 / IT2 PDC batch of 100000, IT2PDCController.feedback (kernel)`` in
    benchmarks/run.py."""
    _, model, F, _, _ = setup
    c = IT2PDCController(model, F, monitor=False)
    monitored = IT2PDCController(model, F)
    rng = np.random.default_rng(4)
    N, block = 800, 100
    e = rng.uniform(-1, 1, (N, 3)) * BOX
    ref = PAPER_FAMILIES["start_point"].family(n_random=N, seed=1).sample(np.array(0.3))
    U = c(0.0, e, ref)
    assert U.shape == (N, 2) and np.all(np.isfinite(U))
    blocks = [monitored(0.0, e[k : k + block], ref[k : k + block]) for k in range(0, N, block)]
    np.testing.assert_allclose(U, np.concatenate(blocks), atol=TOL, rtol=0)
    assert monitored.region_counter.n_evaluations == N


def test_certified_design_decays_along_family_trajectories(setup):
    fam, model, _, _, _ = setup
    alpha = 0.2
    d = synthesize_it2(model, decay_rate=alpha, fallback=None, scaling=BOX)
    assert d.certified, d.message
    region = certified_region(d.P, BOX)
    # initial errors on the boundary of the certified level set: the trajectory must stay in it
    e0 = 0.99 * region.boundary_points(fam.n_paths, seed=3)
    res = simulate(fam, IT2PDCController(model, d.F), e0, dt=1e-3)
    V = np.einsum("kna,ab,knb->kn", res.e, d.P, res.e)
    bound = V[0] * np.exp(-2 * alpha * res.t)[:, None]
    assert np.all(V <= bound * (1 + LYAPUNOV_RTOL))
    assert np.all(np.abs(res.e) <= BOX)
