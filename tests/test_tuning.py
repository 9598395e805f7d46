"""The fair tuning harness: seeded, within budget, never worse than the defaults."""

import numpy as np
import pytest

from fuzzypdc.errors import InvalidInputError
from fuzzypdc.robot.controllers.classical import ClassicalController
from fuzzypdc.robot.controllers.ramsete import RamseteController
from fuzzypdc.study.scenarios import scenario_suite
from fuzzypdc.study.tuning import Objective, parse_space, tune

BUDGET = 6


@pytest.fixture(scope="module")
def tuning_set():
    return scenario_suite(["paper_a"], n_initial=2)


@pytest.fixture(scope="module")
def ramsete_run(tuning_set):
    space = {"b": (0.1, 100.0, "log"), "zeta": (0.1, 2.0)}
    return tune(RamseteController, space, tuning_set, budget=BUDGET, seed=7)


def test_same_seed_same_result(ramsete_run, tuning_set):
    again = tune(
        RamseteController,
        {"b": (0.1, 100.0, "log"), "zeta": (0.1, 2.0)},
        tuning_set,
        budget=BUDGET,
        seed=7,
    )
    assert again.params == ramsete_run.params
    assert again.objective == ramsete_run.objective
    assert [h for h in again.history] == [h for h in ramsete_run.history]


def test_budget_is_respected_and_defaults_are_never_beaten_by_worse(ramsete_run):
    r = ramsete_run
    assert r.n_evaluations <= BUDGET
    assert r.history[0][0] == {"b": 2.0, "zeta": 0.7}  # evaluation 1: the defaults
    assert r.objective <= r.objective_default
    assert r.default_params == RamseteController().params()
    assert r.success
    d = r.to_dict()
    assert d["budget"] == BUDGET and d["seed"] == 7


def test_objective_matches_its_formula(tuning_set):
    """The default's objective equals the formula computed by hand."""
    from fuzzypdc.robot.metrics import tracking_metrics
    from fuzzypdc.study.tuning import _FeedforwardOnly

    obj = Objective(effort_weight=0.05)
    r = tune(ClassicalController, {"zeta": (0.2, 2.0)}, tuning_set, objective=obj, budget=2)
    sc = tuning_set[0]
    m = tracking_metrics(sc.simulate(ClassicalController()))
    ff = tracking_metrics(sc.simulate(_FeedforwardOnly()))
    expected = np.mean(m["ise"] + 0.05 * m["effort"]) / np.mean(ff["ise"])
    assert r.objective_default == pytest.approx(expected, rel=1e-12)


def test_diverging_runs_are_penalised(tuning_set):
    class Diverging(ClassicalController):
        def feedback(self, t, e, ref, xc):
            return np.full((e.shape[0], 2), np.nan)

    obj = Objective(penalty=123.0)
    r = tune(Diverging, {"zeta": (0.2, 2.0)}, tuning_set, objective=obj, budget=3)
    assert r.objective_default == 123.0 and r.objective == 123.0
    assert not r.success and "diverged" in r.message


def test_bad_spaces_are_refused(tuning_set):
    with pytest.raises(InvalidInputError, match="low < high"):
        parse_space({"b": (2.0, 1.0)})
    with pytest.raises(InvalidInputError, match="log"):
        parse_space({"b": (0.0, 1.0, "log")})
    with pytest.raises(InvalidInputError, match="scale"):
        parse_space({"b": (0.1, 1.0, "cubic")})
    with pytest.raises(InvalidInputError, match="not among"):
        tune(RamseteController, {"k": (0.1, 1.0)}, tuning_set, budget=2)
    with pytest.raises(InvalidInputError, match="budget"):
        tune(RamseteController, {"b": (0.1, 1.0)}, tuning_set, budget=1)
