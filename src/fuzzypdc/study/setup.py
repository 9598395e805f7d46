"""From the study configuration to objects: reference, robot, initial error, options, controllers.

Every builder that turns a table of the configuration (`fuzzypdc.study.config`) into a library
object lives here, so that the default study (`fuzzypdc.study.runner`) and the CLI commands
(``fuzzypdc design``, ``fuzzypdc reference``) read the configuration the same way.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fuzzypdc.errors import ConfigError
from fuzzypdc.robot.family import UncertaintySet, nominal_parameters
from fuzzypdc.robot.kinematics import DifferentialDrive
from fuzzypdc.robot.paths import (
    PAPER_PATHS,
    BezierCurve,
    FastestTimeLaw,
    FixedDuration,
    Reference,
    paper_path,
)

__all__ = [
    "STUDY_CONTROLLERS",
    "StudySetup",
    "study_setup",
    "build_reference",
    "build_robot",
    "initial_error",
    "check_controller_names",
    "baseline_controllers",
    "uncertainty_from_config",
]

#: Controller names the study knows (``[controllers] names``).
STUDY_CONTROLLERS = (
    "classical",
    "type1",
    "type1-certified",
    "type2",
    "pid",
    "kanayama",
    "ramsete",
    "lqr",
)


@dataclass(frozen=True)
class StudySetup:
    """What every section of the study shares, built once from the configuration.

    Attributes
    ----------
    reference : fuzzypdc.robot.paths.Reference
        The studied path and time law (``[path]``, ``[time_law]``).
    robot : DifferentialDrive
        The robot of ``[robot]``.
    e0 : numpy.ndarray, shape (3,)  [m, m, rad]
        The initial tracking error of ``[simulation]``.
    dt : float  [s]
        RK4 step.
    t_final : float  [s]
        Simulated horizon: a whole number of steps that covers ``[simulation] t_final`` (or the
        path's duration when that is 0).
    """

    reference: Reference
    robot: DifferentialDrive
    e0: np.ndarray
    dt: float
    t_final: float


def study_setup(config: dict) -> StudySetup:
    """Check the controller names and build the shared objects of ``config``.

    Parameters
    ----------
    config : dict
        From `fuzzypdc.study.config.load_config`.

    Returns
    -------
    StudySetup

    Raises
    ------
    ConfigError
        For an unknown controller name, a path or time law that cannot be built, or a step
        ``dt <= 0``.
    """
    check_controller_names(config["controllers"]["names"])
    reference = build_reference(config)
    robot = build_robot(config)
    e0 = initial_error(config)
    dt = float(config["simulation"]["dt"])
    if not dt > 0:
        raise ConfigError(f"[simulation] dt = {dt!r}: expected a step > 0 [s]")
    # a whole number of steps that covers the horizon (the fastest time law's duration is
    # not a multiple of dt)
    horizon = config["simulation"]["t_final"] or reference.duration
    t_final = float(np.ceil(horizon / dt - 1e-9) * dt)
    return StudySetup(reference=reference, robot=robot, e0=e0, dt=dt, t_final=t_final)


def check_controller_names(names) -> None:
    """Refuse a ``[controllers] names`` entry the study does not know (before any work)."""
    unknown = [n for n in names if n not in STUDY_CONTROLLERS]
    if unknown:
        raise ConfigError(
            f"[controllers] names: unknown controller(s) {', '.join(map(repr, unknown))}; "
            f"accepted: {', '.join(STUDY_CONTROLLERS)}"
        )


def build_reference(config: dict) -> Reference:
    """The reference of the configuration's ``[path]`` and ``[time_law]`` tables."""
    p, law = config["path"], config["time_law"]
    if p["control_points"]:
        curve = BezierCurve(np.asarray(p["control_points"], dtype=float))
    else:
        if p["label"] not in PAPER_PATHS:
            raise ConfigError(
                f"[path] label = {p['label']!r}: expected one of {', '.join(PAPER_PATHS)}"
            )
        curve = paper_path(p["label"])
    if law["kind"] == "fixed":
        time_law = FixedDuration(law["duration"])
    elif law["kind"] == "fastest":
        time_law = FastestTimeLaw(
            v_max=law["v_max"], omega_max=law["omega_max"], a_max=law["a_max"]
        )
    else:
        raise ConfigError(f"[time_law] kind = {law['kind']!r}: expected 'fixed' or 'fastest'")
    return Reference(curve, time_law)


def build_robot(config: dict) -> DifferentialDrive:
    """The robot of the ``[robot]`` table (``wheel_speed_max = 0`` means no limit)."""
    r = config["robot"]
    limit = r["wheel_speed_max"] if r["wheel_speed_max"] > 0 else float("inf")
    return DifferentialDrive(
        wheel_radius=r["wheel_radius"], half_track=r["half_track"], wheel_speed_max=limit
    )


def initial_error(config: dict) -> np.ndarray:
    """``(e_x, e_y, e_theta)`` [m, m, rad] from the ``[simulation]`` table."""
    s = config["simulation"]
    if len(s["e0"]) != 2:
        raise ConfigError(f"[simulation] e0 = {s['e0']!r}: expected [e_x, e_y] in metres")
    return np.array([s["e0"][0], s["e0"][1], np.deg2rad(s["e0_theta_deg"])], dtype=float)


def baseline_controllers(config: dict) -> dict:
    """The configured controllers that need no design step, in ``[controllers] names`` order.

    ``classical`` takes the ``[classical]`` table; ``pid``, ``kanayama``, ``ramsete`` and ``lqr``
    their literature defaults.

    Returns
    -------
    dict
        Name to controller.
    """
    from fuzzypdc.robot.controllers.classical import ClassicalController
    from fuzzypdc.robot.controllers.kanayama import KanayamaController
    from fuzzypdc.robot.controllers.lqr import LQRController
    from fuzzypdc.robot.controllers.pid import PIDController
    from fuzzypdc.robot.controllers.ramsete import RamseteController

    factories = {
        "classical": lambda: ClassicalController(**config["classical"]),
        "pid": PIDController,
        "kanayama": KanayamaController,
        "ramsete": RamseteController,
        "lqr": LQRController,
    }
    return {name: factories[name]() for name in config["controllers"]["names"] if name in factories}


def uncertainty_from_config(config: dict, reference: Reference) -> UncertaintySet:
    """The path family of the ``[type2]`` table about the studied ``reference``.

    The start point ``(x_i, y_i)`` ranges over ``[type2] x_i`` x ``y_i`` [m]; the other
    parameters are the studied path's when it is a cubic under a fixed duration.
    """
    cfg = config["type2"]
    try:
        intervals = {"x_i": tuple(cfg["x_i"]), "y_i": tuple(cfg["y_i"])}
    except (KeyError, TypeError) as exc:
        raise ConfigError(f"[type2]: x_i and y_i must be [low, high] in metres ({exc})") from exc
    nominal = None
    if reference.curve.degree == 3 and isinstance(reference.time_law, FixedDuration):
        nominal = nominal_parameters(reference.curve, duration=reference.duration)
    label = (
        f"start point x_i in [{intervals['x_i'][0]:g}, {intervals['x_i'][1]:g}] m, "
        f"y_i in [{intervals['y_i'][0]:g}, {intervals['y_i'][1]:g}] m"
    )
    if nominal is None:
        return UncertaintySet(intervals, label=label)
    return UncertaintySet(intervals, nominal=nominal, label=label)
