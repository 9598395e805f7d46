"""The study's worker process: the parts it computes are the parts computed in order."""

from __future__ import annotations

import copy
import json

import pytest

from fuzzypdc.report.results import results_json
from fuzzypdc.study.config import load_config
from fuzzypdc.study.robustness import FeasibilityMap, study_feasibility_map, type2_robustness
from fuzzypdc.study.runner import _Background, compute_study
from fuzzypdc.study.setup import study_setup

#: Keys of results.json that hold timings.
TIMING_KEYS = {
    "elapsed_seconds",
    "elapsed_s",
    "elapsed",
    "timings",
    "total_time",  # a design's solver times [s]
    "build_time",
    "solve_time",
}


def _strip(doc):
    if isinstance(doc, dict):
        return {k: _strip(v) for k, v in doc.items() if k not in TIMING_KEYS}
    if isinstance(doc, list):
        return [_strip(v) for v in doc]
    return doc


@pytest.fixture(autouse=True)
def worker_split(monkeypatch):
    """The split this file checks: type1 and lqr in the worker, the others here (the mechanism
    does not depend on which names the default split sends)."""
    import fuzzypdc.study.runner as runner

    monkeypatch.setattr(runner, "WORKER_COMPARISON", ("type1", "lqr"))


@pytest.fixture(scope="module")
def small_config():
    config = load_config(None)
    # type1 is compared in the worker (one of `WORKER_COMPARISON`), classical here: the parts
    # are merged.  (type1 rather than lqr: the LQR's time-varying certificate, computed in this
    # process in both modes, took 10 s of each study and is not what this file checks.)
    config["controllers"]["names"] = ["classical", "type1"]
    config["comparison"].update(scenarios=["paper_b", "s_curve_noise"], n_initial=1)
    config["simulation"]["dt"] = 0.01
    # The premise-noise section is computed in this process in both modes, from the type-1
    # design of the type-1 section (not the worker's): off, as it is no part of what this file
    # checks (it took 2.8 s of CPU of each study).
    config["premise_noise"]["enabled"] = False
    return config


def test_the_background_comparison_is_the_comparison_computed_in_order(small_config):
    fast = compute_study(small_config, background=True)
    slow = compute_study(small_config, background=False)
    assert fast.comparison is not None and fast.type2 is None
    a = json.loads(json.dumps(results_json(fast, elapsed_seconds=1.0)))
    b = json.loads(json.dumps(results_json(slow, elapsed_seconds=1.0)))
    assert _strip(a) == _strip(b)
    # the rows carry the scenario certificates (one applicable, one not)
    verdicts = {r["scenario"]: r["certificate"]["verdict"] for r in a["comparison"]["rows"]}
    assert verdicts["s_curve_noise"] == "not applicable"
    assert verdicts["paper_b"] != "not applicable"
    # the worker's trajectories came back too (the overlay figure uses them)
    assert set(fast.comparison.comparison.trajectories) == set(
        slow.comparison.comparison.trajectories
    )
    # rows in the configured order, ranked among both controllers
    rows = a["comparison"]["rows"]
    assert [r["controller"] for r in rows if r["scenario"] == "paper_b"] == small_config[
        "controllers"
    ]["names"]
    assert sorted(r["rank"]["ise"] for r in rows if r["scenario"] == "paper_b") == [1, 2]


def test_merging_refuses_parts_that_do_not_make_one_comparison(small_config):
    from fuzzypdc.errors import InvalidInputError
    from fuzzypdc.study.compare import merge_comparisons
    from fuzzypdc.study.sections import comparison_part

    config = copy.deepcopy(small_config)
    config["comparison"]["scenarios"] = ["paper_b"]
    a = comparison_part(config, ["classical"])
    b = comparison_part(config, ["kanayama"])
    merged = merge_comparisons([b, a], ["classical", "kanayama"])
    assert [r["controller"] for r in merged.rows] == ["classical", "kanayama"]
    assert {r["rank"]["ise"] for r in merged.rows} == {1, 2}
    whole = comparison_part(config, ["classical", "kanayama"])
    assert [r["rank"] for r in merged.rows] == [r["rank"] for r in whole.rows]
    assert [r["metrics"] for r in merged.rows] == [r["metrics"] for r in whole.rows]
    with pytest.raises(InvalidInputError, match="in two comparisons"):
        merge_comparisons([a, a], ["classical"])
    with pytest.raises(InvalidInputError, match="names"):
        merge_comparisons([a, b], ["classical"])


def test_no_worker_is_started_without_work_for_it(small_config):
    config = copy.deepcopy(small_config)
    config["comparison"]["scenarios"] = []
    with _Background(config, enabled=True) as jobs:
        assert jobs.feasibility is None and jobs.comparison is None and jobs._pool is None
    with _Background(small_config, enabled=False) as jobs:
        assert jobs.comparison is None and jobs._pool is None
    only_here = copy.deepcopy(small_config)
    only_here["controllers"]["names"] = ["classical"]
    with _Background(only_here, enabled=True) as jobs:
        assert jobs._pool is None  # neither is one of the worker's controllers
    one_scenario = copy.deepcopy(small_config)  # the worker designs type1 once per scenario
    one_scenario["comparison"]["scenarios"] = ["paper_b"]
    with _Background(one_scenario, enabled=True) as jobs:
        assert jobs.feasibility is None  # type2 is not simulated: no map
        assert jobs.compared == ["type1"]
        assert list(jobs.comparison.result().controllers) == ["type1"]


def test_type2_robustness_uses_the_feasibility_map_it_is_given():
    config = load_config(None)
    config["type1"].update(objective="feasibility", decay_rate=0.2)
    config["simulation"]["dt"] = 2e-3
    config["type2"]["n_grid"] = 3
    config["robustness"].update(n_paths=2, n_errors=1)
    setup = study_setup(config)
    given = study_feasibility_map(config, setup, factors=(1.0,))
    assert isinstance(given, FeasibilityMap) and given.rows[0]["factor"] == 1.0

    class Future:
        def result(self):
            return given

    res = type2_robustness(
        config, setup, factors=(1.0,), pole_radius=None, max_decay=True, feasibility=Future()
    )
    assert res.feasibility is given
    # the map's factor-1 row gives the type-2 design's largest decay rate
    assert res.entry["max_decay_rate"] == given.rows[0]["type2"]["best_decay"]
    here = type2_robustness(config, setup, factors=(1.0,), pole_radius=None, max_decay=True)
    assert _strip(here.feasibility.to_dict()) == _strip(given.to_dict())
    assert here.entry["max_decay_rate"] == res.entry["max_decay_rate"]


def test_an_error_in_the_study_stops_the_worker(small_config):
    with pytest.raises(RuntimeError, match="stop"):
        with _Background(small_config, enabled=True) as jobs:
            workers = list(jobs._pool._processes.values())
            assert workers
            raise RuntimeError("stop")
    for proc in workers:
        proc.join(timeout=30)
        assert not proc.is_alive()
