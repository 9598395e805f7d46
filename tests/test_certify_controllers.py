"""Certifying given controllers: gain sets hold every applied gain, verdicts, CLI, results.json."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fuzzypdc.cli import main
from fuzzypdc.robot.certify import (
    applied_gains,
    certify_controller,
    gain_set,
    hull_contains,
    hull_vertices,
    not_applicable,
    reference_ranges,
)
from fuzzypdc.robot.controllers.classical import ClassicalController
from fuzzypdc.robot.controllers.kanayama import KanayamaController
from fuzzypdc.robot.controllers.lqr import LQRController
from fuzzypdc.robot.controllers.mpc import MPCController
from fuzzypdc.robot.controllers.pdc import PDCController
from fuzzypdc.robot.controllers.pid import PIDController
from fuzzypdc.robot.controllers.ramsete import RamseteController
from fuzzypdc.robot.design import design_type1
from fuzzypdc.robot.kinematics import feedforward, sinc
from fuzzypdc.robot.paths import Reference, paper_path
from fuzzypdc.robot.simulation import simulate
from fuzzypdc.robot.tracking import ERROR_BOX, robot_ts_model
from fuzzypdc.study.config import load_config
from fuzzypdc.study.scenarios import E0_PAPER
from fuzzypdc.synthesis import certify_gains

#: Agreement of the gain formula's command with the controller's own command.
COMMAND_TOL = 1e-10
#: Simulation step of the containment runs [s].
DT = 5e-3
#: Every how many steps the applied gain is checked against the hull.
EVERY = 10

BASELINES = [
    ClassicalController(),
    ClassicalController(zeta=0.9, g=2.0),
    RamseteController(),
    RamseteController(b=8.0, zeta=0.4),
    KanayamaController(),
    KanayamaController(K_x=3.0, K_y=20.0, K_theta=5.0),
    LQRController(n_grid=101),
    LQRController(q_x=50.0, q_y=900.0, q_theta=10.0, r_omega=1.0, n_grid=61),
]


@pytest.fixture(scope="module")
def path_a():
    return Reference(paper_path("a"))


@pytest.fixture(scope="module")
def type1(path_a):
    return design_type1(path_a, e0=E0_PAPER, box=ERROR_BOX)


def _ids(c):
    return f"{c.name}-{sorted(c.params().items())}"


@pytest.mark.parametrize("ctrl", BASELINES + ["pdc"], ids=lambda c: str(c)[:40])
def test_the_gain_formula_is_the_controller_s_command(ctrl, path_a, type1):
    if ctrl == "pdc":
        ctrl = type1.controller()
    ctrl.reset(path_a, 1)
    rng = np.random.default_rng(3)
    for t in rng.uniform(0.0, 1.2, 6):  # after the duration too (the LQR's rest gain)
        e = rng.uniform(-1, 1, (5, 3)) * np.asarray(ERROR_BOX)
        ref = path_a.sample(np.float64(t))
        K = applied_gains(ctrl, t, e, ref)
        u = feedforward(e, ref.v_R, ref.omega_R) - np.einsum("nij,nj->ni", K, e)
        np.testing.assert_allclose(ctrl.command(t, e, ref, np.zeros((5, 0))), u, atol=COMMAND_TOL)


@pytest.mark.parametrize("ctrl", BASELINES, ids=_ids)
def test_every_applied_gain_lies_in_the_gain_set(ctrl, path_a):
    # beyond the duration the reference stands still (and the LQR applies its rest gain)
    t_final = (
        1.3 if isinstance(ctrl, LQRController) or ctrl.params() == {"zeta": 0.6, "g": 0.1} else 1.0
    )
    e0 = np.array([E0_PAPER, [0.05, -0.08, 0.3]])
    res = simulate(path_a, ctrl, e0, dt=DT, t_final=t_final)
    gs = gain_set(ctrl, path_a, box=ERROR_BOX, t_final=t_final)
    assert gs.matching == "independent"
    assert np.all(np.abs(res.e) <= np.asarray(ERROR_BOX))  # the sinc bound needs the box
    ks = range(0, len(res.t), EVERY)
    applied = np.concatenate(
        [applied_gains(ctrl, res.t[k], res.e[k], path_a.sample(res.t[k])) for k in ks]
    )
    assert hull_contains(applied, gs.gains).all()


def test_parameter_bounds_hold_along_the_reference(path_a):
    c = ClassicalController(zeta=0.7, g=0.5)
    gs = gain_set(c, path_a, box=ERROR_BOX)
    ref = path_a.sample(np.linspace(0, 1, 5001))
    omega_n = np.sqrt(ref.omega_R**2 + c.g * ref.v_R**2)
    lo, hi = gs.parameters["omega_n"]
    assert lo <= omega_n.min() and omega_n.max() <= hi
    v = reference_ranges(path_a)["v_R"]
    assert v[0] <= ref.v_R.min() and ref.v_R.max() <= v[1]
    k = gain_set(KanayamaController(), path_a, box=(0.2, 0.2, 1.0)).parameters["sinc(e_theta)"]
    assert k == (pytest.approx(float(sinc(1.0))), 1.0)


def test_a_point_off_the_hull_is_outside_and_hull_vertices_keep_the_hull():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    inside = np.array([[0.5, 0.5], [1.0, 0.3]])
    outside = np.array([[1.0 + 1e-4, 0.5], [-0.1, -0.1]])
    assert hull_contains(inside, square).all()
    assert not hull_contains(outside, square).any()
    pts = np.vstack([square, inside])
    keep = hull_vertices(pts)
    assert set(keep.tolist()) == {0, 1, 2, 3}
    line = np.array([[0.0, 0.0], [1.0, 2.0], [0.5, 1.0], [2.0, 4.0]])  # collinear
    assert set(hull_vertices(line).tolist()) == {0, 3}


def test_a_type1_design_is_certified_on_its_own_model(path_a, type1):
    cert = certify_controller(
        type1.controller(), path_a, box=ERROR_BOX, e0=E0_PAPER, design=True, max_decay=False
    )
    assert cert.method == "design" and cert.certified
    assert cert.n_vertices == 16
    assert cert.level > 0 and np.all(cert.semi_axes <= np.asarray(ERROR_BOX) * (1 + 1e-9))
    # the same verdict as certify_gains called on the design's gains and model
    direct = certify_gains(type1.model, type1.design.F, matching="perfect")
    assert direct.status == cert.verdict


def test_destabilising_gains_are_refused(path_a, type1):
    flipped = PDCController(type1.model, -type1.design.F, name="flipped")
    cert = certify_controller(flipped, path_a, box=ERROR_BOX, e0=E0_PAPER, max_decay=False)
    assert not cert.certified
    assert cert.verdict in ("infeasible", "undetermined")
    assert cert.level is None and cert.P is None and cert.start_certified is None
    # each local loop is unstable, which no Lyapunov function can hide
    for i in range(type1.model.n_rules):
        Acl = type1.model.A[i] + type1.model.B[i] @ type1.design.F[i]
        assert np.linalg.eigvals(Acl).real.max() > 0


def test_the_lqr_verdict_is_certify_gains_on_its_grid(path_a):
    lqr = LQRController(n_grid=101)
    cert = certify_controller(
        lqr, path_a, box=ERROR_BOX, e0=E0_PAPER, max_decay=False, time_varying=False
    )
    assert cert.method == "fixed-gain, independent"
    fresh = LQRController(n_grid=101)
    fresh.reset(path_a, 1)
    grid = fresh._table[1][:, 0]
    direct = certify_gains(robot_ts_model(path_a, box=ERROR_BOX), grid, matching="independent")
    assert cert.verdict == direct.status


def test_an_lqr_without_a_common_p_is_certified_by_a_time_varying_p(path_a):
    # no common quadratic V for the LQR's gains on path (a) (Clarabel proof, above); the
    # piecewise-linear P(t) on its own gain table certifies it, and the claim is re-checked
    from fuzzypdc.robot.time_varying import certify_lqr_time_varying

    lqr = LQRController(n_grid=101)
    cert = certify_controller(lqr, path_a, box=ERROR_BOX, e0=E0_PAPER, max_decay=False)
    assert cert.method == "fixed-gain, time-varying P(t)" and cert.certified
    assert bool(cert.start_certified[0]) and cert.V0[0] <= 1.0 + 1e-9
    res, ranges = certify_lqr_time_varying(lqr, path_a, box=ERROR_BOX, e0=E0_PAPER)
    assert ranges.rigorous and res.certified
    assert np.allclose(cert.P, res.P[0])
    # the horizon past the reference's end is not covered: no claim then
    beyond = certify_controller(
        lqr, path_a, box=ERROR_BOX, e0=E0_PAPER, max_decay=False, t_final=1.5
    )
    assert beyond.method != "fixed-gain, time-varying P(t)"


def test_a_certified_baseline_reports_its_region_and_start(path_a):
    # on path (b) the classical controller is certified; e0 = 0 is inside any level set
    ref = Reference(paper_path("b"))
    starts = np.array([[0.0, 0.0, 0.0], [0.19, 0.19, 1.5]])
    cert = certify_controller(ClassicalController(), ref, box=ERROR_BOX, e0=starts)
    assert cert.certified and cert.method == "fixed-gain, independent"
    assert cert.V0[0] == 0.0 and cert.start_certified[0]
    assert cert.start_verdicts[0] == "certified"
    assert list(cert.start_certified) == [v == "certified" for v in cert.start_verdicts]
    assert cert.decay_rate is not None and cert.decay_rate >= 0
    # the level set lies in the box: its semi-axes are the box's or smaller
    assert np.all(cert.semi_axes <= np.asarray(ERROR_BOX) * (1 + 1e-9))
    d = cert.to_dict()
    assert d["certified"] and d["start_certified"][0] is True
    json.dumps(d, allow_nan=False)


@pytest.mark.parametrize("ctrl", [PIDController(), MPCController()], ids=["pid", "mpc"])
def test_pid_and_mpc_are_not_applicable(ctrl, path_a):
    assert not_applicable(ctrl)
    cert = certify_controller(ctrl, path_a, box=ERROR_BOX, e0=E0_PAPER)
    assert cert.verdict == "not applicable" and not cert.certified
    assert cert.method.startswith("not applicable: ")


def test_cli_certify_json_and_exit_codes(tmp_path, capsys):
    cfg = tmp_path / "b.toml"
    cfg.write_text('[path]\nlabel = "b"\n[controllers]\nnames = ["classical"]\n')
    assert main(["certify", "--controller", "classical", "--config", str(cfg), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["certified"] and out["method"] == "fixed-gain, independent"
    assert len(out["e0"]) == 3 and out["level"] > 0
    assert main(["certify", "--controller", "pid", "--json"]) == 1
    assert json.loads(capsys.readouterr().out)["verdict"] == "not applicable"
    with pytest.raises(SystemExit) as exc:
        main(["certify", "--controller", "nope"])
    assert exc.value.code == 2
    assert "invalid choice" in capsys.readouterr().err
    missing = tmp_path / "missing.toml"
    assert main(["certify", "--controller", "classical", "--config", str(missing)]) == 2
    err = capsys.readouterr().err
    assert "--config" in err and "Traceback" not in err


def test_results_json_with_certification_follows_the_schema():
    from fuzzypdc.errors import InvalidInputError
    from fuzzypdc.report.results import results_json
    from fuzzypdc.report.schema import validate_results
    from fuzzypdc.study.runner import compute_study

    config = load_config(None)
    config["controllers"]["names"] = ["classical", "pid"]
    config["comparison"]["scenarios"] = []
    config["simulation"]["dt"] = 0.01
    study = compute_study(config)
    doc = json.loads(json.dumps(results_json(study, elapsed_seconds=1.0), allow_nan=False))
    validate_results(doc)
    block = doc["certification"]["controllers"]
    assert set(block) == {"classical", "pid"}
    assert block["pid"]["verdict"] == "not applicable"
    assert study.certification.certified("classical") is block["classical"]["certified"]
    doc["certification"]["controllers"]["pid"]["verdict"] = "maybe"
    with pytest.raises(InvalidInputError, match=r"\$\.certification\.controllers\.pid"):
        validate_results(doc)


def test_the_comparison_flags_each_controller_certified_per_scenario():
    from fuzzypdc.study.compare import run_comparison

    result = run_comparison(["classical", "pid"], ["paper_a", "paper_b"], n_initial=2)
    flags = {(r["controller"], r["scenario"]): r["certified"] for r in result.rows}
    # the verdicts certify_controller gives on the scenarios' references
    assert flags == {
        ("classical", "paper_a"): False,
        ("classical", "paper_b"): True,
        ("pid", "paper_a"): False,
        ("pid", "paper_b"): False,
    }
    row = result.row("classical", "paper_b")
    assert row["certificate"]["n_starts"] == 2 and 0 <= row["certificate"]["starts_certified"] <= 2
    assert result.row("pid", "paper_a")["certificate"]["verdict"] == "not applicable"
    best = result.lowest_ise()
    assert set(best) == {"paper_a", "paper_b"}
    assert all(flag is flags[(name, sc)] for sc, (name, flag) in best.items())
    assert result.to_csv().splitlines()[0].startswith("controller,scenario,finite,certified,")
    assert "| certified |" in result.to_markdown().splitlines()[0]
    plain = run_comparison(["classical"], ["paper_b"], n_initial=1, certify=False)
    assert "certified" not in plain.rows[0]


def test_the_command_accepts_exactly_the_controllers_the_study_certifies():
    # the parser keeps its own copy so that `fuzzypdc --help` imports no study code
    from fuzzypdc.cli.commands.certify import NAMES
    from fuzzypdc.study.certification import CERTIFY_NAMES

    assert NAMES == CERTIFY_NAMES


def test_a_design_is_rechecked_under_its_own_condition_family(path_a):
    # a Liu-Zhang design near the gain-bounded edge has no Tanaka-Wang certificate: the
    # controller table must re-check it under liu-zhang, not report it infeasible
    ref = path_a
    e0 = np.array([-0.1, -0.1, np.deg2rad(-6)])
    rd = design_type1(
        ref, e0=e0, conditions="liu-zhang", objective="feasibility", decay_rate=1.55, max_gain=1e3
    )
    assert rd.certified
    ctrl = rd.controller()
    # the verdict is the feasibility's alone (no start, no decay-rate bisection: not looked at)
    kw = dict(box=ERROR_BOX, design=True, max_decay=False)
    assert certify_controller(ctrl, ref, conditions="liu-zhang", **kw).certified
    assert certify_controller(ctrl, ref, conditions="tanaka-wang", **kw).verdict == "infeasible"


def test_no_certificate_is_claimed_on_scenarios_with_noise_or_a_mismatched_plant():
    from fuzzypdc.study.compare import _scenario_certificate
    from fuzzypdc.study.scenarios import scenario_suite

    suite = {sc.name: sc for sc in scenario_suite()}
    for name in ("s_curve_noise", "s_curve_mismatch"):
        cert = _scenario_certificate("classical", ClassicalController(), suite[name], ERROR_BOX)
        assert cert.verdict == "not applicable" and not cert.certified, name
        assert "nominal robot" in cert.message


def test_no_time_varying_solve_on_ranges_without_rigorous_padding():
    # the figure-eight's interval ranges rest on sampled rates: nothing is solved or claimed
    from fuzzypdc.robot.time_varying import certify_lqr_time_varying
    from fuzzypdc.study.scenarios import scenario_suite

    sc = {s.name: s for s in scenario_suite()}["lemniscate"]
    res, ranges = certify_lqr_time_varying(
        LQRController(n_grid=51), sc.reference, box=ERROR_BOX, require_rigorous=True
    )
    assert res is None and not ranges.rigorous
