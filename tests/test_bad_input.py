"""The table-driven bad-input suite: config files, sweep files and the public API (issue 15).

Every case feeds one bad input and asserts the exception type (or the CLI's exit code), that no
traceback reaches the user, and that the message names the input: the file, the table and the
key for a configuration, the key for a sweep file, the argument for the API.  A few cases check
the other side of each boundary (a value on the edge is accepted, a whole float count becomes an
``int``), so that the checks cannot simply refuse everything.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fuzzypdc.errors import ConfigError, InvalidInputError
from fuzzypdc.study.config import load_config

NAN, INF = float("nan"), float("inf")

# --------------------------------------------------------------------------------------------
# config files: (id, TOML text, fragment the message must contain besides the file name)
# --------------------------------------------------------------------------------------------

CONFIG_CASES = [
    # [path]
    ("label-unknown", '[path]\nlabel = "z"', "[path] label"),
    ("label-number", "[path]\nlabel = 1", "[path] label"),
    ("points-string", '[path]\ncontrol_points = [["a", 1.0], [2.0, 3.0]]', "[path] control_points"),
    ("points-one", "[path]\ncontrol_points = [[0.0, 0.0]]", "[path] control_points"),
    ("points-3d", "[path]\ncontrol_points = [[0, 0, 1], [1, 1, 1]]", "[path] control_points"),
    ("points-flat", "[path]\ncontrol_points = [1.0, 2.0]", "[path] control_points"),
    ("points-nan", "[path]\ncontrol_points = [[0, 0], [nan, 1]]", "[path] control_points"),
    ("points-inf", "[path]\ncontrol_points = [[0, 0], [inf, 1]]", "[path] control_points"),
    ("points-huge", "[path]\ncontrol_points = [[0, 0], [1e300, 1]]", "[path] control_points"),
    ("points-bool", "[path]\ncontrol_points = [[0, 0], [true, 1]]", "[path] control_points"),
    ("points-repeated", "[path]\ncontrol_points = [[0, 0], [0, 0]]", "[path] control_points"),
    ("points-table", "[path]\ncontrol_points = 3", "[path] control_points"),
    # [time_law]
    ("kind-unknown", '[time_law]\nkind = "slow"', "[time_law] kind"),
    ("duration-nan", "[time_law]\nduration = nan", "[time_law] duration"),
    ("duration-inf", "[time_law]\nduration = inf", "[time_law] duration"),
    ("duration-zero", "[time_law]\nduration = 0.0", "[time_law] duration"),
    ("duration-negative", "[time_law]\nduration = -1.0", "[time_law] duration"),
    ("duration-string", '[time_law]\nduration = "1 s"', "[time_law] duration"),
    ("duration-bool", "[time_law]\nduration = true", "[time_law] duration"),
    ("duration-huge", "[time_law]\nduration = 1e9", "dt"),
    ("v_max-negative", '[time_law]\nkind = "fastest"\nv_max = -1.0', "[time_law] v_max"),
    ("v_max-nan", "[time_law]\nv_max = nan", "[time_law] v_max"),
    ("omega_max-zero", "[time_law]\nomega_max = 0.0", "[time_law] omega_max"),
    ("a_max-inf", "[time_law]\na_max = inf", "[time_law] a_max"),
    ("fastest-too-slow", '[time_law]\nkind = "fastest"\nv_max = 1e-9', "[simulation] dt"),
    # [robot]
    ("wheel-limit-negative", "[robot]\nwheel_speed_max = -5.0", "[robot] wheel_speed_max"),
    ("wheel-limit-nan", "[robot]\nwheel_speed_max = nan", "[robot] wheel_speed_max"),
    ("wheel-limit-inf", "[robot]\nwheel_speed_max = inf", "[robot] wheel_speed_max"),
    ("wheel-radius-zero", "[robot]\nwheel_radius = 0.0", "[robot] wheel_radius"),
    ("wheel-radius-negative", "[robot]\nwheel_radius = -0.05", "[robot] wheel_radius"),
    ("half-track-nan", "[robot]\nhalf_track = nan", "[robot] half_track"),
    ("half-track-string", '[robot]\nhalf_track = "wide"', "[robot] half_track"),
    # [simulation]
    ("dt-longer-than-path", "[simulation]\ndt = 2.0", "[simulation] dt"),
    ("dt-longer-than-t_final", "[simulation]\ndt = 0.5\nt_final = 0.1", "[simulation] dt"),
    ("dt-zero", "[simulation]\ndt = 0.0", "[simulation] dt"),
    ("dt-negative", "[simulation]\ndt = -0.001", "[simulation] dt"),
    ("dt-nan", "[simulation]\ndt = nan", "[simulation] dt"),
    ("dt-inf", "[simulation]\ndt = inf", "[simulation] dt"),
    ("dt-bool", "[simulation]\ndt = true", "[simulation] dt"),
    ("dt-tiny", "[simulation]\ndt = 1e-12", "[simulation] dt"),
    ("t_final-huge", "[simulation]\nt_final = 1e7", "[simulation] t_final"),
    ("t_final-negative", "[simulation]\nt_final = -1.0", "[simulation] t_final"),
    ("t_final-nan", "[simulation]\nt_final = nan", "[simulation] t_final"),
    ("t_final-inf", "[simulation]\nt_final = inf", "[simulation] t_final"),
    ("e0-huge", "[simulation]\ne0 = [1e300, 0.0]", "[simulation] e0"),
    ("e0-nan", "[simulation]\ne0 = [nan, 0.0]", "[simulation] e0"),
    ("e0-string", '[simulation]\ne0 = ["a", 0.0]', "[simulation] e0"),
    ("e0-short", "[simulation]\ne0 = [0.1]", "[simulation] e0"),
    ("e0-long", "[simulation]\ne0 = [0.1, 0.1, 0.1]", "[simulation] e0"),
    ("e0-number", "[simulation]\ne0 = 0.1", "[simulation] e0"),
    ("e0-bool", "[simulation]\ne0 = [true, 0.1]", "[simulation] e0"),
    ("heading-nan", "[simulation]\ne0_theta_deg = nan", "[simulation] e0_theta_deg"),
    ("heading-huge", "[simulation]\ne0_theta_deg = 1e300", "[simulation] e0_theta_deg"),
    ("heading-over-a-turn", "[simulation]\ne0_theta_deg = 270.0", "[simulation] e0_theta_deg"),
    # [controllers]
    ("names-unknown", '[controllers]\nnames = ["fuzzy"]', "[controllers] names"),
    ("names-number", "[controllers]\nnames = [1]", "[controllers] names"),
    ("names-empty", "[controllers]\nnames = []", "[controllers] names"),
    ("names-duplicate", '[controllers]\nnames = ["pid", "pid"]', "[controllers] names"),
    ("names-string", '[controllers]\nnames = "pid"', "[controllers] names"),
    # [classical]
    ("zeta-nan", "[classical]\nzeta = nan", "[classical] zeta"),
    ("zeta-negative", "[classical]\nzeta = -0.6", "[classical] zeta"),
    ("g-zero", "[classical]\ng = 0.0", "[classical] g"),
    ("g-inf", "[classical]\ng = inf", "[classical] g"),
    # [type1]
    ("decay-nan", "[type1]\ndecay_rate = nan", "[type1] decay_rate"),
    ("decay-inf", "[type1]\ndecay_rate = inf", "[type1] decay_rate"),
    ("decay-negative", "[type1]\ndecay_rate = -1.0", "[type1] decay_rate"),
    ("decay-with-max-decay", '[type1]\nobjective = "max-decay"\ndecay_rate = 1.0', "decay_rate"),
    ("input-bound-negative", "[type1]\ninput_bound = -1.0", "[type1] input_bound"),
    ("input-bound-nan", "[type1]\ninput_bound = nan", "[type1] input_bound"),
    ("start-decay-nan", "[type1]\nstart_decay_rate = nan", "[type1] start_decay_rate"),
    ("start-bound-negative", "[type1]\nstart_input_bound = -8.0", "[type1] start_input_bound"),
    ("objective-unknown", '[type1]\nobjective = "fastest"', "[type1] objective"),
    ("conditions-unknown", '[type1]\nconditions = "x"', "[type1] conditions"),
    ("box-short", "[type1]\nbox = [0.2, 0.2]", "[type1] box"),
    ("box-nan", "[type1]\nbox = [0.2, nan, 90.0]", "[type1] box"),
    ("box-negative", "[type1]\nbox = [-0.2, 0.2, 90.0]", "[type1] box"),
    ("box-string", '[type1]\nbox = ["a", 0.2, 90.0]', "[type1] box"),
    ("box-angle-over-180", "[type1]\nbox = [0.2, 0.2, 270.0]", "[type1] box"),
    ("box-bool", "[type1]\nbox = [true, 0.2, 90.0]", "[type1] box"),
    ("box-number", "[type1]\nbox = 0.2", "[type1] box"),
    ("Q-short", "[type1]\nQ = [1.0, 2.0]", "[type1] Q"),
    ("Q-string", '[type1]\nQ = ["a", 1.0, 2.0]', "[type1] Q"),
    ("Q-negative", "[type1]\nQ = [-1.0, 1.0, 1.0]", "[type1] Q"),
    ("Q-bool", "[type1]\nQ = [true, 1.0, 1.0]", "[type1] Q"),
    ("R-nan", "[type1]\nR = [nan, 0.01]", "[type1] R"),
    ("type1-unknown-key", "[type1]\ngain = 1.0", "gain"),
    # [type2]
    ("x_i-reversed", "[type2]\nx_i = [1.1, 0.8]", "[type2] x_i"),
    ("x_i-nan", "[type2]\nx_i = [nan, 1.0]", "[type2] x_i"),
    ("x_i-short", "[type2]\nx_i = [0.8]", "[type2] x_i"),
    ("x_i-strings", '[type2]\nx_i = ["a", "b"]', "[type2] x_i"),
    ("y_i-inf", "[type2]\ny_i = [0.6, inf]", "[type2] y_i"),
    ("n_grid-fraction", "[type2]\nn_grid = 2.5", "[type2] n_grid"),
    ("n_grid-zero", "[type2]\nn_grid = 0", "[type2] n_grid"),
    ("n_grid-negative", "[type2]\nn_grid = -3", "[type2] n_grid"),
    ("n_grid-bool", "[type2]\nn_grid = true", "[type2] n_grid"),
    ("weight_m-above-one", "[type2]\nweight_m = 2.0", "[type2] weight_m"),
    ("weight_m-nan", "[type2]\nweight_m = nan", "[type2] weight_m"),
    # [robustness]
    ("n_paths-fraction", "[robustness]\nn_paths = 2.5", "[robustness] n_paths"),
    ("n_paths-zero", "[robustness]\nn_paths = 0", "[robustness] n_paths"),
    ("n_paths-negative", "[robustness]\nn_paths = -1", "[robustness] n_paths"),
    ("n_paths-nan", "[robustness]\nn_paths = nan", "[robustness] n_paths"),
    ("n_paths-huge", "[robustness]\nn_paths = 1e12", "[robustness] n_paths"),
    ("n_errors-zero", "[robustness]\nn_errors = 0", "[robustness] n_errors"),
    ("robustness-over-budget", "[robustness]\nn_paths = 100000\nn_errors = 100", "n_paths"),
    ("robustness-seed-negative", "[robustness]\nseed = -1", "[robustness] seed"),
    ("robustness-seed-fraction", "[robustness]\nseed = 1.5", "[robustness] seed"),
    # [comparison]
    ("scenario-unknown", '[comparison]\nscenarios = ["nope"]', "[comparison] scenarios"),
    ("scenario-number", "[comparison]\nscenarios = [1]", "[comparison] scenarios"),
    ("scenario-duplicate", '[comparison]\nscenarios = ["circle", "circle"]', "scenarios"),
    ("n_initial-zero", "[comparison]\nn_initial = 0", "[comparison] n_initial"),
    ("n_initial-fraction", "[comparison]\nn_initial = 2.5", "[comparison] n_initial"),
    ("comparison-seed-fraction", "[comparison]\nseed = 0.5", "[comparison] seed"),
    ("tuned-number", "[comparison]\ntuned = 1", "[comparison] tuned"),
    ("tuned-string", '[comparison]\ntuned = "yes"', "[comparison] tuned"),
    # [report], structure
    ("animation-number", "[report]\nanimation = 1", "[report] animation"),
    ("unknown-table", "[plots]\nwidth = 3", "[plots]"),
    ("unknown-key", "[robot]\nmass = 3.0", "mass"),
    ("table-is-a-value", "robot = 3", "[robot]"),
]


@pytest.mark.parametrize(
    ("text", "fragment"), [c[1:] for c in CONFIG_CASES], ids=[c[0] for c in CONFIG_CASES]
)
def test_a_bad_config_value_is_refused_naming_the_file_table_and_key(tmp_path, text, fragment):
    path = tmp_path / "study.toml"
    path.write_text(text + "\n", encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    message = str(info.value)
    assert str(path) in message
    assert fragment in message
    assert any(
        word in message
        for word in ("expected", "unknown", "give", "try", "shorten", "lower", "set", "must")
    )


def test_the_config_cases_are_distinct_and_many():
    assert len({c[0] for c in CONFIG_CASES}) == len(CONFIG_CASES) >= 100
    assert len({c[1] for c in CONFIG_CASES}) == len(CONFIG_CASES)


@pytest.mark.parametrize(
    ("name", "content"),
    [
        ("binary", b"\x00\x01\x02\xff\xfe[path]\n"),
        ("latin-1", '[path]\nlabel = "\u00e9"\n'.encode("latin-1")),
        ("not-toml", b"this is = = not toml\n"),
    ],
)
def test_a_config_that_is_not_utf8_toml_is_refused_naming_the_file(tmp_path, name, content):
    path = tmp_path / f"{name}.toml"
    path.write_bytes(content)
    with pytest.raises(ConfigError, match="study|not") as info:
        load_config(path)
    assert str(path) in str(info.value)


def test_a_config_that_is_a_directory_or_missing_is_refused(tmp_path):
    with pytest.raises(ConfigError, match="directory") as info:
        load_config(tmp_path)
    assert str(tmp_path) in str(info.value)
    with pytest.raises(ConfigError, match="no file"):
        load_config(tmp_path / "missing.toml")


# the other side of the boundaries: values on the edge are accepted and mean what was typed


def test_edge_values_are_accepted_and_counts_become_integers(tmp_path):
    path = tmp_path / "edge.toml"
    path.write_text(
        "[simulation]\ndt = 1.0\ne0_theta_deg = -180.0\n"
        "[robot]\nwheel_speed_max = 0.0\n"
        "[robustness]\nn_paths = 200.0\nseed = 0\n"
        "[type2]\nweight_m = 1.0\nx_i = [0.9, 0.9]\n"
        "[comparison]\nscenarios = []\n",
        encoding="utf-8",
    )
    config = load_config(path)
    assert config["robustness"]["n_paths"] == 200
    assert isinstance(config["robustness"]["n_paths"], int)
    from fuzzypdc.study.setup import study_setup

    setup = study_setup(config)
    assert setup.dt == 1.0 and setup.t_final == 1.0  # one step: the horizon is not doubled
    assert setup.robot.wheel_speed_max == float("inf")
    assert setup.e0[2] == pytest.approx(-np.pi)


def test_the_setup_builders_refuse_an_edited_config_naming_the_key():
    from fuzzypdc.study.setup import build_robot, initial_error, study_setup

    config = load_config()
    config["robot"]["wheel_speed_max"] = -5.0
    with pytest.raises(ConfigError, match=r"\[robot\] wheel_speed_max"):
        build_robot(config)
    config = load_config()
    config["simulation"]["e0"] = [0.1, "x"]
    with pytest.raises(ConfigError, match=r"\[simulation\] e0"):
        initial_error(config, source="mine.toml")
    config = load_config()
    config["simulation"]["dt"] = 2.0
    with pytest.raises(ConfigError, match=r"mine.toml: \[simulation\] dt"):
        study_setup(config, source="mine.toml")


# --------------------------------------------------------------------------------------------
# the CLI on bad config files and options: exit 2, no traceback, the input named
# --------------------------------------------------------------------------------------------


CLI_CASES = [
    ("design-decay-nan", "design", [], ["--decay-rate", "nan"], "decay_rate"),
    ("design-decay-negative", "design", [], ["--decay-rate", "-1"], "decay_rate"),
    ("design-bound-negative", "design", [], ["--input-bound", "-1"], "input_bound"),
    ("design-config-dt", "design", ["[simulation]", "dt = 2.0"], [], "[simulation] dt"),
    ("design-config-decay", "design", ["[type1]", "decay_rate = nan"], [], "[type1] decay_rate"),
    ("run-points", "run", ["[path]", 'control_points = [["a", 1], [2, 3]]'], [], "control_points"),
    ("run-t_final", "run", ["[simulation]", "t_final = 1e7"], [], "[simulation] t_final"),
    ("run-n_paths", "run", ["[robustness]", "n_paths = 2.5"], [], "[robustness] n_paths"),
    ("run-wheel", "run", ["[robot]", "wheel_speed_max = -5"], [], "[robot] wheel_speed_max"),
]


@pytest.mark.parametrize(
    ("command", "lines", "options", "fragment"),
    [c[1:] for c in CLI_CASES],
    ids=[c[0] for c in CLI_CASES],
)
def test_the_cli_refuses_bad_input_with_exit_2_and_no_traceback(
    tmp_path, command, lines, options, fragment, in_process
):
    args = [command, *options]
    if lines:
        cfg = tmp_path / "bad.toml"
        cfg.write_text("\n".join(lines) + "\n", encoding="utf-8")
        args += ["--config", str(cfg)]
    if command == "run":
        args += ["--out", str(tmp_path / "report")]
    proc = in_process(args, cwd=tmp_path)  # main() here; the process boundary: test_cli_boundary
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout
    assert fragment in proc.stderr
    if lines:
        assert "bad.toml" in proc.stderr
    assert not (tmp_path / "report").exists()


# --------------------------------------------------------------------------------------------
# sweep spec files
# --------------------------------------------------------------------------------------------

_HEAD = 'name = "t"\npoint = "toy"\n'
SWEEP_CASES = [
    ("no-grid-no-random", _HEAD, "grid"),
    ("both", _HEAD + "[grid]\nx = [1.0]\n[random]\ny = [0.0, 1.0]\n", "grid"),
    ("grid-empty-table", _HEAD + "[grid]\n", "grid"),
    ("grid-empty-list", _HEAD + "[grid]\nx = []\n", "grid.x"),
    ("grid-scalar", _HEAD + "[grid]\nx = 1.0\n", "grid.x"),
    ("grid-nan", _HEAD + "[grid]\nx = [1.0, nan]\n", "grid.x"),
    ("grid-inf", _HEAD + "[grid]\nx = [inf]\n", "grid.x"),
    ("grid-bad-name", _HEAD + '[grid]\n"1x" = [1.0]\n', "1x"),
    ("random-reversed", _HEAD + "n_samples = 3\nseed = 0\n[random]\nx = [1.0, 0.0]\n", "random.x"),
    ("random-nan", _HEAD + "n_samples = 3\nseed = 0\n[random]\nx = [nan, 1.0]\n", "random.x"),
    ("random-short", _HEAD + "n_samples = 3\nseed = 0\n[random]\nx = [1.0]\n", "random.x"),
    ("random-no-samples", _HEAD + "seed = 0\n[random]\nx = [0.0, 1.0]\n", "n_samples"),
    (
        "random-fraction",
        _HEAD + "n_samples = 2.5\nseed = 0\n[random]\nx = [0.0, 1.0]\n",
        "n_samples",
    ),
    ("random-zero", _HEAD + "n_samples = 0\nseed = 0\n[random]\nx = [0.0, 1.0]\n", "n_samples"),
    ("random-seed-neg", _HEAD + "n_samples = 3\nseed = -1\n[random]\nx = [0.0, 1.0]\n", "seed"),
    ("random-no-seed", _HEAD + "n_samples = 3\n[random]\nx = [0.0, 1.0]\n", "seed"),
    ("grid-with-seed", _HEAD + "seed = 0\n[grid]\nx = [1.0]\n", "seed"),
    ("fixed-nan", _HEAD + "[grid]\nx = [1.0]\n[fixed]\ny = nan\n", "fixed.y"),
    ("swept-and-fixed", _HEAD + "[grid]\nx = [1.0]\n[fixed]\nx = 2.0\n", "'x'"),
    ("unknown-key", _HEAD + "colour = 3\n[grid]\nx = [1.0]\n", "colour"),
    ("missing-point", 'name = "t"\n[grid]\nx = [1.0]\n', "point"),
    ("empty-name", 'name = ""\npoint = "toy"\n[grid]\nx = [1.0]\n', "name"),
    ("unknown-point-module", 'name = "t"\npoint = "no_such_mod:f"\n[grid]\nx = [1.0]\n', "point"),
    ("not-toml", "name = = 3\n", "TOML"),
]


@pytest.mark.parametrize(
    ("text", "fragment"), [c[1:] for c in SWEEP_CASES], ids=[c[0] for c in SWEEP_CASES]
)
def test_a_bad_sweep_file_is_refused_naming_the_key(tmp_path, text, fragment):
    from fuzzypdc.study.sweep import SweepSpec, resolve_point

    path = tmp_path / "sweep.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        spec = SweepSpec.from_toml(path)
        resolve_point(spec.point)  # a point that does not resolve is bad input too
    message = str(info.value)
    assert fragment in message
    if fragment != "point":
        assert str(path) in message


def test_a_latin1_sweep_file_is_refused(tmp_path):
    from fuzzypdc.study.sweep import SweepSpec

    path = tmp_path / "sweep.toml"
    path.write_bytes('name = "\u00e9"\npoint = "toy"\n[grid]\nx = [1.0]\n'.encode("latin-1"))
    with pytest.raises(ConfigError, match="sweep.toml"):
        SweepSpec.from_toml(path)


# --------------------------------------------------------------------------------------------
# the public API: (id, call, exception type, fragment naming the argument)
# --------------------------------------------------------------------------------------------


def _ref():
    from fuzzypdc.robot.paths import FixedDuration, Reference, paper_path

    return Reference(paper_path("a"), FixedDuration(1.0))


def _simulate(**kwargs):
    from fuzzypdc.robot.controllers.classical import ClassicalController
    from fuzzypdc.robot.simulation import simulate

    args = {"dt": 1e-2, **kwargs}
    e0 = args.pop("e0", [0.0, 0.0, 0.0])
    return simulate(_ref(), ClassicalController(), e0, **args)


def _drive(**kwargs):
    from fuzzypdc.robot.kinematics import DifferentialDrive

    return DifferentialDrive(**kwargs)


def _fixed(duration):
    from fuzzypdc.robot.paths import FixedDuration

    return FixedDuration(duration)


def _fastest(**kwargs):
    from fuzzypdc.robot.paths import FastestTimeLaw

    return FastestTimeLaw(**{"v_max": 1.0, "omega_max": 4.0, "a_max": 2.0, **kwargs})


def _curve(points):
    from fuzzypdc.robot.paths import BezierCurve, FixedDuration, Reference

    return Reference(BezierCurve(points), FixedDuration(1.0))


def _uncertainty(intervals=None, **kwargs):
    from fuzzypdc.robot.family import UncertaintySet

    return UncertaintySet({"x_i": (0.8, 1.1)} if intervals is None else intervals, **kwargs)


def _suite(*args, **kwargs):
    from fuzzypdc.study.scenarios import scenario_suite

    return scenario_suite(*args, **kwargs)


def _errors(*args, **kwargs):
    from fuzzypdc.study.scenarios import initial_errors

    return initial_errors(*args, **kwargs)


def _controller(kind, **kwargs):
    from fuzzypdc.robot.controllers import classical, kanayama, lqr, pid, ramsete

    cls = {
        "classical": classical.ClassicalController,
        "pid": pid.PIDController,
        "kanayama": kanayama.KanayamaController,
        "ramsete": ramsete.RamseteController,
        "lqr": lqr.LQRController,
    }[kind]
    return cls(**kwargs)


def _design(**kwargs):
    from fuzzypdc.robot.design import design_type1

    return design_type1(_ref(), e0=[-0.1, -0.1, -0.1], **kwargs)


API_CASES = [
    # simulate
    ("sim-e0-huge", lambda: _simulate(e0=[1e300, 0.0, 0.0]), "e0"),
    ("sim-e0-heading-huge", lambda: _simulate(e0=[0.0, 0.0, 1e300]), "e0"),
    ("sim-e0-nan", lambda: _simulate(e0=[NAN, 0.0, 0.0]), "e0"),
    ("sim-e0-shape", lambda: _simulate(e0=[0.0, 0.0]), "e0"),
    ("sim-e0-empty", lambda: _simulate(e0=np.zeros((0, 3))), "e0"),
    ("sim-e0-string", lambda: _simulate(e0=["a", 0.0, 0.0]), "e0"),
    ("sim-dt-zero", lambda: _simulate(dt=0.0), "dt"),
    ("sim-dt-negative", lambda: _simulate(dt=-1e-3), "dt"),
    ("sim-dt-nan", lambda: _simulate(dt=NAN), "dt"),
    ("sim-dt-bool", lambda: _simulate(dt=True), "dt"),
    ("sim-dt-longer-than-horizon", lambda: _simulate(dt=2.0), "dt"),
    ("sim-dt-not-dividing", lambda: _simulate(dt=0.3), "dt"),
    ("sim-t_final-inf", lambda: _simulate(t_final=INF), "t_final"),
    ("sim-t_final-negative", lambda: _simulate(t_final=-1.0), "t_final"),
    ("sim-t_final-huge", lambda: _simulate(dt=1e-3, t_final=1e7), "t_final"),
    ("sim-noise-nan", lambda: _simulate(pose_noise_std=[NAN, 0, 0]), "pose_noise_std"),
    ("sim-noise-negative", lambda: _simulate(pose_noise_std=[-1, 0, 0]), "pose_noise_std"),
    ("sim-noise-short", lambda: _simulate(pose_noise_std=[0.1, 0]), "pose_noise_std"),
    ("sim-seed-negative", lambda: _simulate(pose_noise_std=[0.01, 0, 0], seed=-1), "seed"),
    ("sim-seed-fraction", lambda: _simulate(pose_noise_std=[0.01, 0, 0], seed=1.5), "seed"),
    ("sim-record-bool", lambda: _simulate(record_every=True), "record_every"),
    ("sim-record-fraction", lambda: _simulate(record_every=2.5), "record_every"),
    ("sim-record-not-dividing", lambda: _simulate(record_every=3), "record_every"),
    # DifferentialDrive
    ("drive-limit-negative", lambda: _drive(wheel_speed_max=-5.0), "wheel_speed_max"),
    ("drive-limit-nan", lambda: _drive(wheel_speed_max=NAN), "wheel_speed_max"),
    ("drive-limit-string", lambda: _drive(wheel_speed_max="fast"), "wheel_speed_max"),
    ("drive-limit-bool", lambda: _drive(wheel_speed_max=True), "wheel_speed_max"),
    ("drive-radius-zero", lambda: _drive(wheel_radius=0.0), "wheel_radius"),
    ("drive-radius-bool", lambda: _drive(wheel_radius=True), "wheel_radius"),
    ("drive-track-inf", lambda: _drive(half_track=INF), "half_track"),
    # time laws, curves, references
    ("fixed-nan", lambda: _fixed(NAN), "duration"),
    ("fixed-zero", lambda: _fixed(0.0), "duration"),
    ("fixed-inf", lambda: _fixed(INF), "duration"),
    ("fixed-bool", lambda: _fixed(True), "duration"),
    ("fastest-v-negative", lambda: _fastest(v_max=-1.0), "v_max"),
    ("fastest-a-nan", lambda: _fastest(a_max=NAN), "a_max"),
    ("fastest-grid-fraction", lambda: _fastest(n_grid=3.5), "n_grid"),
    ("curve-nan", lambda: _curve([[0, 0], [NAN, 1]]), "control_points"),
    ("curve-one-point", lambda: _curve([[0, 0]]), "control_points"),
    ("curve-cusp", lambda: _curve([[0, 0], [0, 0]]), ""),
    (
        "reference-not-a-curve",
        lambda: __import__("fuzzypdc.robot.paths").robot.paths.Reference("a", _fixed(1.0)),
        "curve",
    ),
    # controllers
    ("classical-zeta-nan", lambda: _controller("classical", zeta=NAN), "zeta"),
    ("classical-g-negative", lambda: _controller("classical", g=-0.1), "g"),
    ("pid-gain-negative", lambda: _controller("pid", Kp_x=-1.0), "Kp_x"),
    ("pid-gain-nan", lambda: _controller("pid", Ki_y=NAN), "Ki_y"),
    ("pid-i_max-zero", lambda: _controller("pid", i_max=0.0), "i_max"),
    ("kanayama-nan", lambda: _controller("kanayama", K_x=NAN), "K_x"),
    ("ramsete-b-negative", lambda: _controller("ramsete", b=-1.0), "b"),
    ("lqr-q-inf", lambda: _controller("lqr", q_x=INF), "q_x"),
    ("lqr-grid-fraction", lambda: _controller("lqr", n_grid=2.5), "n_grid"),
    ("lqr-grid-one", lambda: _controller("lqr", n_grid=1), "n_grid"),
    # UncertaintySet
    ("family-reversed", lambda: _uncertainty({"x_i": (1.1, 0.8)}), "x_i"),
    ("family-nan", lambda: _uncertainty({"x_i": (NAN, 1.0)}), "x_i"),
    ("family-unknown", lambda: _uncertainty({"speed": (0.0, 1.0)}), "speed"),
    ("family-empty", lambda: _uncertainty({}), "intervals"),
    ("family-nominal-nan", lambda: _uncertainty(nominal={"x_f": NAN}), "nominal"),
    ("family-nominal-string", lambda: _uncertainty(nominal={"x_f": "one"}), "nominal"),
    ("family-grid-fraction", lambda: _uncertainty().grid(2.5), "n"),
    ("family-random-bool", lambda: _uncertainty().random(True), "n"),
    ("family-scaled-negative", lambda: _uncertainty().scaled(-1.0), "factor"),
    ("family-seed-negative", lambda: _uncertainty().random(3, seed=-1), "seed"),
    ("family-interval-bool", lambda: _uncertainty({"x_i": (True, 1.1)}), "x_i"),
    ("family-interval-triple", lambda: _uncertainty({"x_i": (0.8, 0.9, 1.1)}), "x_i"),
    # scenario_suite, initial_errors
    ("suite-unknown", lambda: _suite(["nope"]), "names"),
    ("suite-string", lambda: _suite("paper_a"), "names"),
    ("suite-n_initial-fraction", lambda: _suite(["paper_a"], n_initial=2.5), "n_initial"),
    ("suite-n_initial-zero", lambda: _suite(["paper_a"], n_initial=0), "n_initial"),
    ("suite-seed-negative", lambda: _suite(["paper_a"], seed=-1), "seed"),
    ("suite-seed-fraction", lambda: _suite(["paper_a"], seed=1.5), "seed"),
    ("errors-fraction", lambda: _errors(2.5), "n"),
    ("errors-box-nan", lambda: _errors(3, box=[NAN, 0.1, 0.1]), "box"),
    # design_type1 (the synthesis options refuse NaN and negative rates)
    ("design-decay-nan", lambda: _design(decay_rate=NAN), "decay_rate"),
    ("design-decay-negative", lambda: _design(decay_rate=-1.0), "decay_rate"),
    ("design-bound-negative", lambda: _design(input_bound=-1.0), "input_bound"),
    ("design-box-nan", lambda: _design(box=[NAN, 0.2, 1.0]), "box"),
    ("design-unknown-option", lambda: _design(gain=1.0), "gain"),
]


@pytest.mark.parametrize("call,fragment", [c[1:] for c in API_CASES], ids=[c[0] for c in API_CASES])
def test_the_public_api_refuses_bad_input_naming_the_argument(call, fragment):
    with pytest.raises(InvalidInputError) as info:
        call()
    assert fragment in str(info.value)


def test_the_suite_has_the_cases_the_issue_asks_for():
    n = len(CONFIG_CASES) + len(CLI_CASES) + len(SWEEP_CASES) + len(API_CASES)
    assert n >= 110


def test_finite_means_the_record_and_its_squares_are_finite():
    from fuzzypdc.robot.metrics import tracking_metrics

    result = _simulate(e0=[1e6, 0.0, 0.0])  # the largest accepted error: squares are finite
    assert result.finite.all()
    assert np.isfinite(tracking_metrics(result)["ise"]).all()
    huge = dataclasses.replace(result, e=result.e * 1e200)  # squares overflow
    assert not huge.finite.any()
    nan = dataclasses.replace(result, u_cmd=np.full_like(result.u_cmd, NAN))
    assert not nan.finite.any()


def test_the_memory_budget_refuses_before_allocating_and_names_what_to_do():
    from fuzzypdc.robot.simulation import MEMORY_BUDGET, record_bytes

    assert record_bytes(1000, 1) < MEMORY_BUDGET < record_bytes(10**10, 1)
    with pytest.raises(InvalidInputError, match="memory budget") as info:
        _simulate(dt=1e-3, t_final=1e7)
    assert "t_final" in str(info.value) and "dt" in str(info.value)
