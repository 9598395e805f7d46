"""Tests of the type-1 PDC controller: the law by hand, batch against scalar, the protocol."""

import numpy as np
import pytest

from fuzzypdc.errors import InvalidInputError
from fuzzypdc.robot import kinematics as robot
from fuzzypdc.robot.controllers.base import Controller
from fuzzypdc.robot.controllers.pdc import PDCController
from fuzzypdc.robot.paths import Reference, paper_path
from fuzzypdc.robot.tracking import premises, robot_ts_model
from fuzzypdc.ts.model import PremiseVariable, TSModel

TOL = 1e-12


@pytest.fixture(scope="module")
def setup():
    ref = Reference(paper_path("a"))
    model = robot_ts_model(ref)
    F = np.random.default_rng(1).normal(size=(16, 2, 3))
    rng = np.random.default_rng(2)
    N = 64
    e = rng.uniform(-1, 1, (N, 3)) * [0.2, 0.2, np.pi / 2]
    sample = ref.sample(rng.uniform(0, ref.duration, N))
    return ref, model, F, e, sample


def test_is_a_controller(setup):
    _, model, F, _, _ = setup
    c = PDCController(model, F)
    assert isinstance(c, Controller) and c.n_states == 0 and c.sample_time is None


def test_command_equals_law_by_hand(setup):
    _, model, F, e, sample = setup
    c = PDCController(model, F)
    u = c.command(0.0, e, sample, np.zeros((len(e), 0)))
    for k in range(len(e)):
        z = premises(e[k], sample[k])
        h = model.firing_strengths(z)
        u_B = -sum(h[i] * F[i] @ e[k] for i in range(16))
        u_F = robot.feedforward(e[k], sample.v_R[k], sample.omega_R[k])
        np.testing.assert_allclose(u[k], u_F + u_B, atol=TOL, rtol=0)


def test_batched_equals_scalar_loop(setup):
    _, model, F, e, sample = setup
    c = PDCController(model, F)
    U = c(0.0, e, sample)
    for k in range(len(e)):
        one = sample[k]
        np.testing.assert_allclose(c(0.0, e[k], one)[0], U[k], atol=TOL, rtol=0)


def test_generic_premises_and_gain_blend():
    prem = (PremiseVariable("a", 0.0, 1.0),)
    model = TSModel(A=np.zeros((2, 2, 2)), B=np.ones((2, 2, 1)), premises=prem)
    F = np.array([[[1.0, 0.0]], [[3.0, 2.0]]])
    c = PDCController(model, F, premises=lambda e, ref: np.full((len(e), 1), 0.25))
    K = c.gains([0.25])
    np.testing.assert_allclose(K, [[1.5, 0.5]])
    np.testing.assert_allclose(c.feedback_from_premises([[0.25]], [[2.0, 4.0]]), [[-5.0]])


def test_region_counter(setup):
    ref, model, F, e, sample = setup
    c = PDCController(model, F)
    c.reset(ref, len(e))
    c(0.0, e, sample)
    assert c.region_counter.n_evaluations == len(e) and c.region_counter.n_outside == 0
    c(0.0, e * [2.0, 1.0, 1.0], sample)  # e_x up to 0.4: out for some
    assert 0 < c.region_counter.n_outside < 2 * len(e)
    assert c.region_counter.n_outside_per_premise[:3].sum() == 0
    c.reset(ref, 1)
    assert c.region_counter.n_evaluations == 0


def test_bad_gain_shape_refused(setup):
    _, model, F, _, _ = setup
    with pytest.raises(InvalidInputError, match=r"F: expected shape \(16, 2, 3\) but found"):
        PDCController(model, F[:, :, :2])
    with pytest.raises(TypeError):
        PDCController(model, F, None)  # options are keyword-only


def test_large_batch_equals_small_batches(setup):
    """100 000 states at once (the kernel's threaded path when a core is idle) give the commands
    of the same states in blocks of 1000.  The speed of this batch is a benchmark row:
    ``type1 / PDC batch of 100000, PDCController.feedback (kernel)`` in benchmarks/run.py."""
    ref, model, F, _, _ = setup
    N, block = 100_000, 1000
    rng = np.random.default_rng(3)
    e = rng.uniform(-1, 1, (N, 3)) * [0.2, 0.2, np.pi / 2]
    sample = ref.sample(rng.uniform(0, ref.duration, N))
    c = PDCController(model, F, monitor=False)
    U = c(0.0, e, sample)
    assert U.shape == (N, 2)
    blocks = [c(0.0, e[k : k + block], sample[k : k + block]) for k in range(0, N, block)]
    np.testing.assert_allclose(U, np.concatenate(blocks), atol=TOL, rtol=0)
