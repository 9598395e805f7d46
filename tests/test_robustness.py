"""Tests of the robustness study, the feasibility map and its report sections (small sizes)."""

import copy
import json

import numpy as np
import pytest

from fuzzypdc.report.folder import ReportFolder
from fuzzypdc.report.html import Section
from fuzzypdc.report.sections.type2 import closing_note, type2_report
from fuzzypdc.robot.controllers.it2pdc import IT2PDCController
from fuzzypdc.robot.family import PAPER_FAMILIES
from fuzzypdc.robot.paths import Reference, paper_path
from fuzzypdc.study.config import DEFAULT_CONFIG
from fuzzypdc.study.robustness import (
    STUDY_METRICS,
    design_family_controllers,
    feasibility_map,
    initial_errors,
    robustness_study,
    type1_options_from_config,
    type2_robustness,
)
from fuzzypdc.study.setup import study_setup

BOX = np.array([0.2, 0.2, np.pi / 2])
E0 = np.array([-0.1, -0.1, np.deg2rad(-6.0)])
# a quick shared objective for tests: stability with a decay rate (no cost blocks)
FAST = {"conditions": "tanaka-wang", "objective": "feasibility", "decay_rate": 0.2}


@pytest.fixture(scope="module")
def designs():
    return design_family_controllers(
        Reference(paper_path("a")),
        PAPER_FAMILIES["start_point"],
        e0=E0,
        box=BOX,
        options=FAST,
        n_grid=3,
        max_decay=False,
        pole_radius=None,
    )


@pytest.fixture(scope="module")
def study(designs):
    return robustness_study(designs, n_paths=5, n_errors=2, seed=3, dt=2e-3)


def test_three_designs_certified_with_one_objective(designs):
    for name in ("type1-nominal", "type1-family", "type2"):
        assert designs.certified(name), designs.designs[name].message
        assert designs.designs[name].decay_rate == pytest.approx(0.2)
    assert designs.designs["type2"].matching == "membership-dependent"
    # type-1 family and type-2 share the outer bounds; the nominal model is narrower
    t2 = designs.models["type2"].outer
    np.testing.assert_array_equal(designs.models["type1-family"].low, t2.low)
    assert designs.models["type1-nominal"].high[0] < t2.high[0]


def test_initial_errors_start_with_e0_and_stay_in_the_box():
    E = initial_errors(E0, 6, box=BOX, seed=1, fraction=0.5)
    assert E.shape == (6, 3)
    np.testing.assert_array_equal(E[0], E0)
    assert np.all(np.abs(E[1:]) <= 0.5 * BOX)
    np.testing.assert_array_equal(E, initial_errors(E0, 6, box=BOX, seed=1, fraction=0.5))


def test_study_shapes_and_region_measures(study):
    assert study.controllers == ("classical", "type1-nominal", "type1-family", "type2")
    for c in study.controllers:
        for m in STUDY_METRICS:
            assert study.metrics[c][m].shape == (10,)
    assert np.all(np.isnan(study.metrics["classical"]["time_outside_certified"]))
    # the family's omega_R stays within the outer bounds of the family designs, not within the
    # nominal path's bounds (the other premises also depend on the errors)
    assert study.region["type1-family"]["max_premise_excursion"]["omega_R"] == 0.0
    assert study.region["type2"]["max_premise_excursion"]["omega_R"] == 0.0
    assert study.region["type1-nominal"]["max_premise_excursion"]["omega_R"] > 0.0
    assert study.region["type1-nominal"]["premise_outside"] > 0.0
    assert study.region["classical"]["certified"] is False


def test_runs_starting_inside_never_leave_the_certified_region(designs):
    # initial errors on 0.9 x the level set of the type-2 design: no exit allowed
    from fuzzypdc.ts.analysis import certified_region

    P = designs.designs["type2"].P
    e0 = 0.9 * certified_region(P, BOX).boundary_points(1, seed=2)[0]
    fd = designs.__class__(**{**designs.__dict__, "e0": e0})
    res = robustness_study(fd, n_paths=4, n_errors=1, seed=5, dt=2e-3)
    reg = res.region["type2"]
    assert reg["start_inside"] == 1.0 and reg["left"] == 0.0
    assert reg["time_outside"]["max"] == 0.0


def test_comparison_and_verdict_are_consistent(study):
    comp = study.comparison("type2")
    for entry in comp.values():
        med = entry["median"]
        for c, beats in entry["target_beats"].items():
            if beats is not None:
                assert beats == (med["type2"] < med[c])
    v = study.verdict("type2")
    assert set(v["beats_all_on"]).isdisjoint(v["does_not_beat"])
    json.dumps(study.to_dict())  # JSON-able


def test_feasibility_map_reports_a_too_wide_box_infeasible():
    # decay 0.3 is certified for the paper's box (test_type2) but not for 2.5 times it
    fmap = feasibility_map(
        PAPER_FAMILIES["start_point"],
        (2.5,),
        box=BOX,
        n_grid=3,
        required_decay=0.3,
        type1=False,
        decay_bounds=(0.0, 0.6),
        decay_tol=0.3,
    )
    (row,) = fmap.rows
    assert not row["type2"]["feasible"] and row["cusp"] is False
    assert row["type2"]["best_decay"] is None or row["type2"]["best_decay"] < 0.3
    assert row["omega_R"][1] > 29.6  # wider than the paper's box
    assert fmap.largest_feasible("type2") is None
    json.dumps(fmap.to_dict())


def test_type1_options_from_config_reads_degrees_and_weights():
    box, opts = type1_options_from_config(DEFAULT_CONFIG["type1"])
    assert box[2] == pytest.approx(np.deg2rad(DEFAULT_CONFIG["type1"]["box"][2]))
    if opts["objective"] == "guaranteed-cost":
        assert opts["Q"].shape == (3, 3) and opts["R"].shape == (2, 2)


@pytest.fixture(scope="module")
def small_study_config():
    config = copy.deepcopy(DEFAULT_CONFIG)
    config["type1"].update(objective="feasibility", decay_rate=0.2)
    config["simulation"]["dt"] = 2e-3
    config["type2"]["n_grid"] = 3
    config["robustness"].update(n_paths=4, n_errors=2)
    return config


@pytest.fixture(scope="module")
def type2_result(small_study_config):
    setup = study_setup(small_study_config)
    return type2_robustness(
        small_study_config, setup, factors=(), pole_radius=None, max_decay=False
    )


def test_type2_section_computes_the_results_blocks_and_the_controller(type2_result):
    entry = type2_result.entry
    for key in ("certified", "condition", "premise_bounds", "P", "F", "decay_rate", "footprint"):
        assert key in entry
    assert entry["certified"] and entry["independent_check"] == {"lmi": True, "ratio": True}
    assert isinstance(type2_result.controller, IT2PDCController)
    assert type2_result.controller_info["matching_condition"] == type2_result.design.matching
    rob = type2_result.results()
    assert rob["study"]["n_runs"] == 8 and rob["feasibility_map"]["rows"] == []
    assert set(rob["designs"]) == {"type1-nominal", "type1-family", "type2"}
    json.dumps(rob)


def test_type2_section_leaves_out_the_controller_when_type2_is_not_simulated(
    small_study_config,
):
    config = copy.deepcopy(small_study_config)
    config["controllers"]["names"] = ["classical"]
    config["robustness"].update(n_paths=1, n_errors=1)
    result = type2_robustness(
        config, study_setup(config), factors=(), pole_radius=None, max_decay=False
    )
    assert result.entry["certified"]
    assert result.controller is None and result.controller_info is None


def test_type2_report_writes_its_tables_and_figures(type2_result, small_study_config, tmp_path):
    setup = study_setup(small_study_config)
    sections = type2_report(type2_result, setup, ReportFolder(tmp_path))
    assert [type(s) for s in sections] == [Section, Section]
    design, robustness = sections
    assert robustness.verdict == closing_note(type2_result.study)
    assert robustness.verdict.startswith("Type-2 ")
    # one designs row per fuzzy design, one study row per simulated controller
    assert len(design.tables[0].rows) == 3
    assert [r[0] for r in robustness.tables[0].rows] == list(type2_result.study.controllers)
    for stem in ("robustness_boxplots", "type2_memberships", "type2_uncertainty_profiles"):
        assert (tmp_path / f"{stem}.png").exists() and (tmp_path / f"{stem}.svg").exists()
    for stem in ("type2_designs", "robustness", "type2_feasibility"):
        assert (tmp_path / f"{stem}.csv").exists()
