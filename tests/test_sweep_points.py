"""Tests of fuzzypdc.study.points: the design and Monte Carlo sweep points, their caches, and a
small design sweep that gives the same records on the local pool and on a Dask LocalCluster."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from fuzzypdc.errors import InvalidInputError
from fuzzypdc.robot.paths import (
    BezierCurve,
    FastestTimeLaw,
    FixedDuration,
    Reference,
    ReferenceSample,
    paper_path,
)
from fuzzypdc.robot.tracking import premises_from_ranges, robot_ts_model_from_premises
from fuzzypdc.study import points as sweep_points
from fuzzypdc.study.sweep import SweepSpec, _run_point, resolve_point, run_sweep
from fuzzypdc.synthesis import certify

#: Two workers everywhere: the test machines have two cores.
N_WORKERS = 2

#: Decay rates of the same design on two backends may differ by this much [1/s].
DECAY_RATE_TOL = 1e-6

#: Relative slack of premise bounds recomputed from ranges.
BOUND_RTOL = 1e-12

#: A decay rate no design of the robot model reaches [1/s].
ABSURD_DECAY_RATE = 100.0

#: The paper's first start-point box [0.8, 1.1] x [0.6, 0.8] m as half-widths.
SMALL_BOX = {"x_half": 0.15, "y_half": 0.1}


@pytest.fixture(scope="module")
def feasible_record():
    return sweep_points.design_point(**SMALL_BOX, decay_rate=0.2, include_gains=True)


def test_points_resolve_by_name_without_import():
    assert resolve_point("design") is sweep_points.design_point
    assert resolve_point("montecarlo") is sweep_points.montecarlo_point


def test_design_small_box_is_feasible_and_certified_independently(feasible_record):
    rec = feasible_record
    assert rec["feasible"] and rec["certified"] and rec["status"] == "certified"
    assert rec["decay_rate"] == pytest.approx(0.2)
    assert rec["margin"] > 0 and rec["worst_lambda_max"] < 0
    # Rebuild the model from the recorded bounds and check the returned gains with numpy only.
    model = robot_ts_model_from_premises(
        premises_from_ranges(
            v_R=rec["v_R_range"], omega_R=rec["omega_R_range"], box=(0.2, 0.2, np.pi / 2)
        )
    )
    for pv in model.premises:
        np.testing.assert_allclose([pv.low, pv.high], rec["premise_bounds"][pv.name], BOUND_RTOL)
    cert = certify((np.array(rec["F"]), np.array(rec["P"])), model, decay_rate=0.2)
    assert cert.passed
    assert cert.margin == pytest.approx(rec["margin"], rel=1e-6)


def test_family_bounds_contain_every_sample_path_and_path_through_centre():
    x_range, y_range = sweep_points.start_box(**SMALL_BOX)
    ranges = sweep_points.family_ranges(x_range, y_range, n_samples=3)
    assert ranges.n_paths == 9
    corners = [(x, y) for x in x_range for y in y_range] + [sweep_points.FAMILY_CENTRE]
    for ref in sweep_points.family_references(corners):
        s = ref.summary()
        assert ranges.v_R[0] <= s["v_R_min"] + BOUND_RTOL and s["v_R_max"] <= ranges.v_R[1]
        assert ranges.omega_R[0] <= s["omega_R_min"] and s["omega_R_max"] <= ranges.omega_R[1]
    # A zero-width box is the single path (a) moved to the centre; path (a) itself differs
    # only in P0, so its P1..P3 must match the family's end poses.
    a = paper_path("a").control_points
    (moved,) = sweep_points.family_references([a[0]])
    np.testing.assert_allclose(moved.curve.control_points, a)


def _stacked(refs, t):
    return ReferenceSample.stack([r.sample(t) for r in refs])


def test_path_batch_equals_one_path_references():
    # the family's cubics, plus references of other degrees and a non-constant time law
    refs = sweep_points.family_references([(0.8, 0.6), (1.1, 0.8), (0.95, 0.7)])
    t = np.linspace(-0.1, 1.2, 157)
    cases = [refs]
    quadratic = BezierCurve([[0.0, 0.0], [1.0, 1.5], [2.0, 0.0]])
    quintic = BezierCurve([[0.0, 0.0], [0.5, 1.0], [1.0, -0.5], [1.5, 1.0], [2.0, 0.2], [3, 0]])
    cases.append([refs[0], Reference(quadratic), Reference(quintic, FixedDuration(1.0))])
    fast = Reference(paper_path("a"), FastestTimeLaw(v_max=2.0, omega_max=8.0, a_max=4.0))
    slow = Reference(paper_path("d"), FixedDuration(fast.duration))
    cases.append([fast, slow])
    for case in cases:
        batch = sweep_points.PathBatch(case)
        tt = t * batch.duration
        many, one = batch.sample(tt), _stacked(case, tt)
        assert many.shape == (t.size, len(case))
        for name in ("t", "s", "x_R", "y_R", "theta_R", "v_R", "omega_R", "kappa"):
            want = getattr(one, name)
            np.testing.assert_allclose(
                getattr(many, name), want, rtol=0, atol=BOUND_RTOL * max(1.0, np.abs(want).max())
            )
    with pytest.raises(InvalidInputError, match="one duration"):
        sweep_points.PathBatch([refs[0], slow])


def test_design_absurd_decay_rate_is_infeasible_data_not_error():
    spec = SweepSpec(
        name="absurd",
        point="design",
        grid={"decay_rate": [ABSURD_DECAY_RATE]},
        fixed=SMALL_BOX,
    )
    record = _run_point(resolve_point("design"), spec.points()[0], spec.fixed)
    assert record["status"] == "ok", record["error"]
    assert record["result"]["feasible"] is False
    assert record["result"]["status"] == "infeasible"
    assert record["result"]["decay_rate"] is None


def test_max_decay_brackets_the_imposed_feasibility():
    rec = sweep_points.design_point(**SMALL_BOX, objective="max-decay", max_decay_hi=2.0)
    alpha = rec["decay_rate"]
    assert rec["certified"] and 0 < alpha < 2.0
    below = sweep_points.design_point(**SMALL_BOX, decay_rate=0.9 * alpha)
    above = sweep_points.design_point(**SMALL_BOX, decay_rate=alpha + 0.1)
    assert below["feasible"] and not above["feasible"]


def test_problem_cache_builds_once_per_options():
    before = sweep_points.problem_cache_info()
    first = sweep_points.design_point(x_half=0.05, y_half=0.05)
    second = sweep_points.design_point(x_half=0.1, y_half=0.02, decay_rate=0.3)
    after = sweep_points.problem_cache_info()
    # Other points may have built the problem already; these two build it at most once.
    assert after["problem_builds"] - before["problem_builds"] == int(first["built_problem"]) <= 1
    assert not second["built_problem"]
    assert after["problem_hits"] - before["problem_hits"] == 2 - int(first["built_problem"])
    assert after["n_problems"] == 1


def test_box_given_twice_is_refused():
    with pytest.raises(InvalidInputError, match="x_half, x_lo, x_hi"):
        sweep_points.design_point(x_half=0.1, x_lo=0.8, x_hi=1.1)
    with pytest.raises(InvalidInputError, match="objective"):
        sweep_points.design_point(objective="guaranteed-cost")


@pytest.mark.parametrize("controller", ["classical", "type1"])
def test_montecarlo_is_finite_and_seeded(controller):
    kwargs = {
        "n_paths": 6,
        "controller": controller,
        "noise_std": 0.004,
        "noise_std_heading_deg": 0.3,
        "e0_scale": 1.5,
        "decay_rate": 0.3,
        "dt": 2e-3,
    }
    a = sweep_points.montecarlo_point(seed=3, **kwargs)
    b = sweep_points.montecarlo_point(seed=3, **kwargs)
    c = sweep_points.montecarlo_point(seed=4, **kwargs)
    assert a == b
    assert a != c
    assert a["n_runs"] == 6 and a["n_diverged"] == 0
    for key, value in a.items():
        assert value is not None and np.isfinite(value), key
    assert a["ise_median"] <= a["ise_max"]
    assert 0.0 <= a["fraction_left_box"] <= 1.0 and 0.0 <= a["fraction_left_region"] <= 1.0
    if controller == "type1":
        assert a["design_decay_rate"] == pytest.approx(0.3)


def _design_grid_spec() -> SweepSpec:
    return SweepSpec(
        name="design-3x3",
        point="design",
        grid={"x_half": [0.0, 0.15, 0.3], "y_half": [0.0, 0.1, 0.2]},
        fixed={"decay_rate": 0.45, "n_samples": 3},
    )


def _essentials(records) -> dict:
    return {
        r["id"]: (r["params"], r["status"], r["result"]["feasible"], r["result"]["decay_rate"])
        for r in records
    }


def test_design_sweep_same_records_on_pool_and_dask(tmp_path):
    distributed = pytest.importorskip("distributed")
    spec = _design_grid_spec()
    pool = run_sweep(spec, tmp_path / "pool.jsonl", n_workers=N_WORKERS, progress=False)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "Port .* is already in use", UserWarning)
        cluster = distributed.LocalCluster(
            n_workers=N_WORKERS,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            silence_logs=40,
        )
    try:
        dask = run_sweep(
            spec, tmp_path / "dask.jsonl", scheduler=cluster.scheduler_address, progress=False
        )
    finally:
        cluster.close()
    assert pool.n_ok == dask.n_ok == 9
    a, b = _essentials(pool.records), _essentials(dask.records)
    assert a.keys() == b.keys()
    for pid in a:
        params_a, status_a, feasible_a, alpha_a = a[pid]
        params_b, status_b, feasible_b, alpha_b = b[pid]
        assert (params_a, status_a, feasible_a) == (params_b, status_b, feasible_b)
        if alpha_a is None:
            assert alpha_b is None
        else:
            assert abs(alpha_a - alpha_b) <= DECAY_RATE_TOL
    feasible = {tuple(r["params"].values()): r["result"]["feasible"] for r in pool.records}
    # The centre path is feasible at this rate and the widest box is not: a boundary in view.
    assert feasible[0.0, 0.0] and not feasible[0.3, 0.2]
