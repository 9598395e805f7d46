"""From the study configuration to objects: reference, robot, initial error, options, controllers.

Every builder that turns a table of the configuration (`fuzzypdc.study.config`) into a library
object lives here, so that the default study (`fuzzypdc.study.runner`) and the CLI commands
(``fuzzypdc design``, ``fuzzypdc reference``) read the configuration the same way.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fuzzypdc.errors import ConfigError, InvalidInputError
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
    "check_setup",
]

#: Source named in messages when the configuration did not come from a file.
_NO_FILE = "the configuration"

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


def study_setup(config: dict, *, source: str = _NO_FILE) -> StudySetup:
    """Check the controller names and build the shared objects of ``config``.

    Parameters
    ----------
    config : dict
        From `fuzzypdc.study.config.load_config`.
    source : str, keyword-only
        Where the configuration came from (its file), named in messages.

    Returns
    -------
    StudySetup

    Raises
    ------
    ConfigError
        For an unknown controller name, a path or time law that cannot be built, a step
        ``dt <= 0`` or longer than the horizon, or a horizon whose simulation record would exceed
        `fuzzypdc.robot.simulation.MEMORY_BUDGET`; the message names ``source``, the table and
        the key.
    """
    check_controller_names(config["controllers"]["names"], source=source)
    reference = build_reference(config, source=source)
    robot = build_robot(config, source=source)
    e0 = initial_error(config, source=source)
    dt, t_final = _horizon(config, reference, source)
    return StudySetup(reference=reference, robot=robot, e0=e0, dt=dt, t_final=t_final)


def check_setup(config: dict, *, source: str = _NO_FILE) -> None:
    """Refuse a configuration `study_setup` cannot build, and a bad ``[type2]`` family.

    Called by `fuzzypdc.study.config.load_config`, so that a file is refused when it is read.
    """
    setup = study_setup(config, source=source)
    uncertainty_from_config(config, setup.reference, source=source)


def _horizon(config: dict, reference: Reference, source: str) -> tuple[float, float]:
    """``(dt, t_final)``: a whole number of steps covering the horizon, within the budget."""
    from fuzzypdc.robot.simulation import MEMORY_BUDGET, record_bytes

    sim = config["simulation"]
    dt = _float(sim["dt"], source, "simulation", "dt", "a step > 0 [s]")
    if not dt > 0:
        raise ConfigError(f"{source}: [simulation] dt = {dt!r}: expected a finite step > 0 [s]")
    t_final = _float(sim["t_final"], source, "simulation", "t_final", "a horizon >= 0 [s]")
    if not t_final >= 0:
        raise ConfigError(
            f"{source}: [simulation] t_final = {t_final!r}: expected a finite horizon >= 0 [s] "
            "(0 means the path's duration)"
        )
    horizon = t_final or float(reference.duration)
    what = "[simulation] t_final" if t_final else "the path's duration ([time_law])"
    if dt > horizon:
        raise ConfigError(
            f"{source}: [simulation] dt = {dt:g}: expected a step no longer than the horizon "
            f"({what}, {horizon:g} s); a step of {dt:g} s would simulate {dt:g} s instead; "
            f"try dt = {min(1e-3, horizon / 100):g}"
        )
    steps = horizon / dt
    need = record_bytes(int(min(steps, 1e15)) + 1, 1)
    if need > MEMORY_BUDGET:
        raise ConfigError(
            f"{source}: {what} = {horizon:g} s with [simulation] dt = {dt:g} s is {steps:.3g} "
            f"steps; one robot's simulation record would need about {need / 2**30:.3g} GiB, "
            f"more than the memory budget of {MEMORY_BUDGET / 2**30:g} GiB; shorten the horizon "
            f"(at most about {MEMORY_BUDGET / need * horizon:.3g} s with this dt) or raise dt"
        )
    if "type2" in config["controllers"]["names"]:
        # the robustness section simulates n_paths x n_errors robots at once, each on its own
        # path of the family, over the path's duration
        rob = config["robustness"]
        robots = int(rob["n_paths"]) * int(rob["n_errors"])
        need = record_bytes(
            int(min(reference.duration / dt, 1e15)) + 1, robots, batched_reference=True
        )
        if need > MEMORY_BUDGET:
            raise ConfigError(
                f"{source}: [robustness] n_paths = {rob['n_paths']} x n_errors = "
                f"{rob['n_errors']} robots over the path's {reference.duration:g} s with "
                f"[simulation] dt = {dt:g} s would need about {need / 2**30:.3g} GiB, more than "
                f"the memory budget of {MEMORY_BUDGET / 2**30:g} GiB; lower n_paths or n_errors, "
                "or raise dt"
            )
    # a whole number of steps that covers the horizon (the fastest time law's duration is
    # not a multiple of dt)
    t_final = float(np.ceil(horizon / dt - 1e-9) * dt)
    return dt, t_final


def _float(value, source: str, table: str, key: str, want: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
        raise ConfigError(f"{source}: [{table}] {key} = {value!r}: expected {want}")
    v = float(value)
    if not np.isfinite(v):
        raise ConfigError(f"{source}: [{table}] {key} = {value!r}: expected {want}")
    return v


def check_controller_names(names, *, source: str = _NO_FILE) -> None:
    """Refuse a ``[controllers] names`` entry the study does not know (before any work)."""
    if isinstance(names, str) or not isinstance(names, (list, tuple)):
        raise ConfigError(
            f"{source}: [controllers] names = {names!r}: expected a list of names from "
            f"{', '.join(STUDY_CONTROLLERS)}"
        )
    unknown = [n for n in names if n not in STUDY_CONTROLLERS]
    if unknown:
        raise ConfigError(
            f"{source}: [controllers] names: unknown controller(s) "
            f"{', '.join(map(repr, unknown))}; accepted: {', '.join(STUDY_CONTROLLERS)}"
        )
    if not names:
        raise ConfigError(
            f"{source}: [controllers] names = []: expected at least one controller from "
            f"{', '.join(STUDY_CONTROLLERS)}"
        )


def build_reference(config: dict, *, source: str = _NO_FILE) -> Reference:
    """The reference of the configuration's ``[path]`` and ``[time_law]`` tables."""
    p, law = config["path"], config["time_law"]
    if p["control_points"]:
        try:
            curve = BezierCurve(_points(p["control_points"]))
            # the curve's own checks (a cusp, a degenerate hodograph) with the key named
            Reference(curve, FixedDuration(1.0))
        except InvalidInputError as exc:
            raise ConfigError(f"{source}: [path] control_points: {exc}") from None
    else:
        if p["label"] not in PAPER_PATHS:
            raise ConfigError(
                f"{source}: [path] label = {p['label']!r}: expected one of "
                f"{', '.join(map(repr, PAPER_PATHS))}, or give [path] control_points"
            )
        curve = paper_path(p["label"])
    if law["kind"] == "fixed":
        keys = ("duration",)
    elif law["kind"] == "fastest":
        keys = ("v_max", "omega_max", "a_max")
    else:
        raise ConfigError(
            f"{source}: [time_law] kind = {law['kind']!r}: expected 'fixed' or 'fastest'"
        )
    try:
        if law["kind"] == "fixed":
            time_law = FixedDuration(law["duration"])
        else:
            time_law = FastestTimeLaw(
                v_max=law["v_max"], omega_max=law["omega_max"], a_max=law["a_max"]
            )
        return Reference(curve, time_law)
    except InvalidInputError as exc:
        shown = ", ".join(f"{k} = {law[k]!r}" for k in keys)
        raise ConfigError(f"{source}: [time_law] kind = {law['kind']!r}, {shown}: {exc}") from None


def _points(value) -> np.ndarray:
    if not isinstance(value, (list, tuple)) or not all(
        isinstance(pt, (list, tuple))
        and all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in pt)
        for pt in value
    ):
        raise InvalidInputError(
            f"expected [[x0, y0], [x1, y1], ...] numbers in metres but found {value!r}"
        )
    try:
        return np.asarray(value, dtype=float)
    except ValueError:
        raise InvalidInputError(
            f"expected [[x0, y0], [x1, y1], ...], two numbers per point, but found {value!r}"
        ) from None


def build_robot(config: dict, *, source: str = _NO_FILE) -> DifferentialDrive:
    """The robot of the ``[robot]`` table (``wheel_speed_max = 0`` means no limit)."""
    r = config["robot"]
    limit = _float(
        r["wheel_speed_max"], source, "robot", "wheel_speed_max", "a number >= 0 [rad/s]"
    )
    if limit < 0:
        raise ConfigError(
            f"{source}: [robot] wheel_speed_max = {r['wheel_speed_max']!r}: expected a finite "
            "number >= 0 [rad/s] (0 means no limit)"
        )
    try:
        return DifferentialDrive(
            wheel_radius=_float(r["wheel_radius"], source, "robot", "wheel_radius", "> 0 [m]"),
            half_track=_float(r["half_track"], source, "robot", "half_track", "> 0 [m]"),
            wheel_speed_max=limit if limit > 0 else float("inf"),
        )
    except InvalidInputError as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(f"{source}: [robot] {exc}") from None


def initial_error(config: dict, *, source: str = _NO_FILE) -> np.ndarray:
    """``(e_x, e_y, e_theta)`` [m, m, rad] from the ``[simulation]`` table."""
    from fuzzypdc.robot.simulation import MAX_POSITION_ERROR

    s = config["simulation"]
    e0 = s["e0"]
    want = f"[e_x, e_y]: two finite numbers with |e| <= {MAX_POSITION_ERROR:g} [m]"
    if not isinstance(e0, (list, tuple)) or len(e0) != 2:
        raise ConfigError(f"{source}: [simulation] e0 = {e0!r}: expected {want}")
    ex = _float(e0[0], source, "simulation", "e0", want)
    ey = _float(e0[1], source, "simulation", "e0", want)
    if max(abs(ex), abs(ey)) > MAX_POSITION_ERROR:
        raise ConfigError(f"{source}: [simulation] e0 = {e0!r}: expected {want}")
    th = _float(
        s["e0_theta_deg"], source, "simulation", "e0_theta_deg", "an angle in [-180, 180] deg"
    )
    if abs(th) > 180:
        raise ConfigError(
            f"{source}: [simulation] e0_theta_deg = {th!r}: expected a heading error in "
            "[-180, 180] deg (the error is an angle; subtract whole turns)"
        )
    return np.array([ex, ey, np.deg2rad(th)], dtype=float)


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


def uncertainty_from_config(
    config: dict, reference: Reference, *, source: str = _NO_FILE
) -> UncertaintySet:
    """The path family of the ``[type2]`` table about the studied ``reference``.

    The start point ``(x_i, y_i)`` ranges over ``[type2] x_i`` x ``y_i`` [m]; the other
    parameters are the studied path's when it is a cubic under a fixed duration.
    """
    cfg = config["type2"]
    intervals = {}
    for key in ("x_i", "y_i"):
        value = cfg[key]
        ok = (
            isinstance(value, (list, tuple))
            and len(value) == 2
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
            and all(np.isfinite(v) for v in value)
            and value[0] <= value[1]
        )
        if not ok:
            raise ConfigError(
                f"{source}: [type2] {key} = {value!r}: expected [low, high] in metres, finite "
                "numbers with low <= high"
            )
        intervals[key] = (float(value[0]), float(value[1]))
    nominal = None
    if reference.curve.degree == 3 and isinstance(reference.time_law, FixedDuration):
        nominal = nominal_parameters(reference.curve, duration=reference.duration)
    label = (
        f"start point x_i in [{intervals['x_i'][0]:g}, {intervals['x_i'][1]:g}] m, "
        f"y_i in [{intervals['y_i'][0]:g}, {intervals['y_i'][1]:g}] m"
    )
    try:
        if nominal is None:
            return UncertaintySet(intervals, label=label)
        return UncertaintySet(intervals, nominal=nominal, label=label)
    except InvalidInputError as exc:
        raise ConfigError(f"{source}: [type2] {exc}") from None
