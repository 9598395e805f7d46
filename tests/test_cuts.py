"""Constraint generation for given gains met independently (`_protocol.by_cuts`, issue 16).

A gain table along a path meets every plant rule with every gain: 16 x 501 blocks for the
study's LQR.  The protocol solves a subset of the gains and checks the answer's ``P`` on every
block, adding the worst violated gains until the check passes or the subset is proven
infeasible.  What must hold: the same verdict as the whole problem solved at once, a certified
``P`` that passes the public certificate on every block, the same optimal cost bound, and a
proof of infeasibility only from a proof (a subset's blocks are among the whole's).
"""

from __future__ import annotations

import numpy as np
import pytest
from test_synthesis import random_model

from fuzzypdc.synthesis import CERTIFIED, INFEASIBLE, SynthesisOptions, synthesize
from fuzzypdc.synthesis._protocol import CUT_MIN_BLOCKS, Solver, by_cuts
from fuzzypdc.synthesis.certificate import check
from fuzzypdc.synthesis.conditions import Conditions

E0 = np.array([0.1, -0.1, 0.05])


@pytest.fixture(scope="module")
def table():
    """A 4-rule plant and 300 convex blends of its all-pairs gains (4 x 300 = 1200 blocks)."""
    plant = random_model(r=4, n=3, m=2, seed=3)
    F = synthesize(plant, conditions="all-pairs", decay_rate=0.1).require().F
    t = np.linspace(0.0, 2 * np.pi, 300)
    w = np.stack([1 + np.cos(t + k * np.pi / 2) for k in range(4)], axis=1)  # >= 0
    w /= w.sum(axis=1, keepdims=True)
    return plant, np.einsum("tk,kab->tab", w, F)


def _check(plant, gains, P, **options):
    r, m, n = gains.shape
    c = Conditions(SynthesisOptions.create(r, n, m, **options), plant.B.shape[0],
                   matching="independent", gains=gains)  # fmt: skip
    return check(c, plant.A, plant.B, gains, P)


def _both(plant, gains, **options):
    r, m, n = gains.shape
    o = SynthesisOptions.create(r, n, m, **options)
    c = Conditions(o, plant.B.shape[0], matching="independent", gains=gains)
    assert by_cuts(c) and plant.B.shape[0] * r > CUT_MIN_BLOCKS
    alpha = float(o.decay_rate or 0.0)
    return (Solver(c).solve(plant.A, plant.B, alpha), Solver(c, cuts=False).solve(plant.A, plant.B,
            alpha))  # fmt: skip


def test_a_certified_table_is_certified_from_a_subset_and_checked_on_every_block(table):
    plant, gains = table
    cut, whole = _both(plant, gains, decay_rate=0.05)
    assert cut.status == whole.status == CERTIFIED, cut.message
    assert "constraint generation" in cut.message and cut.details["cut_rules"] < len(gains)
    # the one certificate, on fresh conditions: every plant rule with every gain
    cert = _check(plant, gains, cut.P, decay_rate=0.05)
    assert cert.passed
    assert len(cert.blocks[0].indices) == 4 * 300
    np.testing.assert_array_equal(cut.F, gains)


def test_an_infeasible_table_is_proven_infeasible_as_the_whole_is(table):
    plant, gains = table
    cut, whole = _both(plant, -gains)  # positive feedback: no common P
    assert cut.status == whole.status == INFEASIBLE
    assert "controller rules, whose blocks are among these conditions" in cut.message
    assert cut.F is None and cut.P is None


def test_a_decay_rate_past_the_edge_gives_the_whole_verdict(table):
    plant, gains = table
    for alpha in (0.5, 2.0, 8.0):
        cut, whole = _both(plant, gains, decay_rate=alpha)
        assert cut.status == whole.status, (alpha, cut.message, whole.message)


def test_the_cost_bound_is_the_whole_problems(table):
    plant, gains = table
    kw = dict(objective="guaranteed-cost", Q=np.eye(3), R=np.eye(2), e0=E0)
    cut, whole = _both(plant, gains, **kw)
    assert cut.status == whole.status == CERTIFIED
    # the subset's optimum bounds the whole's from below and its P is feasible for the whole
    assert cut.cost_bound == pytest.approx(whole.cost_bound, rel=1e-4)
    assert _check(plant, gains, cut.P, **kw).passed


def test_small_tables_and_designs_are_solved_whole():
    o = SynthesisOptions(4, 3, 2)
    assert not by_cuts(Conditions(o))  # a design: the gains are variables
    gains = np.zeros((4, 2, 3))
    assert not by_cuts(Conditions(o, 4, matching="independent", gains=gains))  # 16 blocks
    assert not by_cuts(Conditions(o, 4, gains=gains))  # perfect matching couples no table
