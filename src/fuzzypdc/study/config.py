"""The study configuration: a TOML file read strictly (unknown keys are errors).

The accepted tables and keys are the defaults below; `fuzzypdc init` writes them, commented.
Angles are in degrees in the file (``*_deg`` keys) and radians inside the code.
"""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import numpy as np

from fuzzypdc.errors import ConfigError, InvalidInputError

__all__ = [
    "DEFAULT_CONFIG",
    "load_config",
    "merge_config",
    "EXAMPLE_CONFIG",
    "TYPE1_EXTRA_KEYS",
    "type1_options",
    "start_options",
]

DEFAULT_CONFIG: dict = {
    "path": {
        "label": "a",  # one of the paper's paths 'a'..'d', or give control_points
        "control_points": [],  # [[x0, y0], [x1, y1], ...] in metres, any degree >= 1
    },
    "time_law": {
        "kind": "fixed",  # "fixed" (the paper: s = t / duration) or "fastest"
        "duration": 1.0,  # [s] for kind = "fixed"
        "v_max": 1.0,  # [m/s] for kind = "fastest"
        "omega_max": 4.0,  # [rad/s]
        "a_max": 2.0,  # [m/s^2]
    },
    "robot": {
        "wheel_radius": 0.05,  # [m]
        "half_track": 0.15,  # [m]
        "wheel_speed_max": 0.0,  # [rad/s]; 0 means no limit (the paper's assumption)
    },
    "simulation": {
        "dt": 1e-3,  # [s] RK4 step
        "t_final": 0.0,  # [s]; 0 means the path's duration
        "e0": [-0.1, -0.1],  # [m] initial (e_x, e_y)
        "e0_theta_deg": -6.0,  # [deg] initial heading error (the paper's "-6" read as degrees)
    },
    "controllers": {
        # which controllers the study simulates
        "names": [
            "classical",
            "type1",
            "type1-certified",
            "type2",
            "pid",
            "kanayama",
            "ramsete",
            "lqr",
        ],
    },
    "classical": {"zeta": 0.6, "g": 0.1},
    "type1": {
        "box": [0.2, 0.2, 90.0],  # |e_x| [m], |e_y| [m], |e_theta| [deg] of the T-S region
        "conditions": "tanaka-wang",  # "tanaka-wang" or "tuan"
        "objective": "guaranteed-cost",  # "guaranteed-cost", "feasibility" or "max-decay"
        "decay_rate": 0.0,  # [1/s] required decay rate of V = e' P e (0: none)
        "input_bound": 0.0,  # bound on |u_B| on the certified ellipsoid (0: none)
        "Q": [10.0, 10.0, 30.0],  # diagonal weights of e in the cost
        "R": [0.01, 0.01],  # diagonal weights of u_B in the cost
        # the design certified for the start: its level set contains e0 and lies in the box
        "start_decay_rate": 0.3,  # [1/s]
        "start_input_bound": 8.0,  # bound on |u_B| over that level set
    },
    "type2": {
        "x_i": [0.8, 1.1],  # [m] start-point box of the path family (the paper's)
        "y_i": [0.6, 0.8],  # [m]
        "n_grid": 5,  # samples per uncertain parameter (SPEC section 7)
        "weight_m": 0.5,  # lower/upper weighting of the IT2 output (the paper: 1/2)
    },
    "robustness": {
        "n_paths": 200,  # paths of the family simulated (seeded)
        "n_errors": 4,  # initial errors per path
        "seed": 7,
    },
    "comparison": {
        # the scenario suite (fuzzypdc.study.scenarios); every controller with its defaults
        "scenarios": [
            "paper_a",
            "paper_b",
            "paper_c",
            "paper_d",
            "circle",
            "lemniscate",
            "s_curve",
            "s_curve_noise",
            "s_curve_mismatch",
        ],
        "n_initial": 3,  # initial errors per scenario (the paper's and seeded draws)
        "seed": 0,
        # run the controllers with the parameters tuned by `fuzzypdc compare --tune` and
        # shipped in the package (same objective, scenarios and budget for all), or with
        # their literature defaults
        "tuned": True,
    },
    "report": {
        "animation": True,  # GIF of the robots following the path
    },
}

EXAMPLE_CONFIG = """\
# fuzzypdc study configuration. Every key is optional; an unknown key is an error.
# Angles are in degrees here (keys ending in _deg, and the third entry of type1.box).

[path]
label = "a"                  # the paper's path: "a", "b", "c" or "d"
# control_points = [[0.4, 0.7], [0.4, -0.3], [1.5, 1.7], [1.5, 0.7]]   # or your own curve [m]

[time_law]
kind = "fixed"               # "fixed": s = t / duration (the paper, 1 s); "fastest": limits below
duration = 1.0               # [s]
# v_max = 1.0                # [m/s]   (kind = "fastest")
# omega_max = 4.0            # [rad/s]
# a_max = 2.0                # [m/s^2]

[robot]
wheel_radius = 0.05          # [m]
half_track = 0.15            # [m]
wheel_speed_max = 0.0        # [rad/s], 0 = unlimited (the paper's assumption)

[simulation]
dt = 0.001                   # [s] RK4 step
t_final = 0.0                # [s], 0 = the path's duration
e0 = [-0.1, -0.1]            # [m] initial e_x, e_y
e0_theta_deg = -6.0          # [deg] initial heading error

[controllers]
names = ["classical", "type1", "type1-certified", "type2", "pid", "kanayama", "ramsete", "lqr"]

[classical]
zeta = 0.6
g = 0.1

[type1]
box = [0.2, 0.2, 90.0]       # T-S region: |e_x| [m], |e_y| [m], |e_theta| [deg]
conditions = "tanaka-wang"   # or "tuan"
objective = "guaranteed-cost"
decay_rate = 0.0             # [1/s] imposed decay rate of V = e' P e, 0 = none
input_bound = 0.0            # bound on |u_B| over the certified ellipsoid, 0 = none
Q = [10.0, 10.0, 30.0]       # cost weights of e_x, e_y, e_theta (guaranteed-cost)
R = [0.01, 0.01]             # cost weights of the feedback commands
# the design certified for the start (type1-certified): its certified level set contains e0
# and lies inside the box; feasibility with this decay rate and input bound
start_decay_rate = 0.3       # [1/s]
start_input_bound = 8.0

[type2]
x_i = [0.8, 1.1]             # [m] start-point box of the path family
y_i = [0.6, 0.8]             # [m]
n_grid = 5
weight_m = 0.5

[robustness]
n_paths = 200
n_errors = 4
seed = 7

[comparison]
scenarios = ["paper_a", "paper_b", "paper_c", "paper_d", "circle", "lemniscate",
             "s_curve", "s_curve_noise", "s_curve_mismatch"]   # [] to skip the comparison
n_initial = 3                # initial errors per scenario
seed = 0
tuned = true                 # shipped tuned parameters (fuzzypdc compare --tune), or defaults

[report]
animation = true
"""


def merge_config(base: dict, override: dict, *, source: str) -> dict:
    """Merge ``override`` into a copy of ``base``; unknown tables or keys are `ConfigError`."""
    out = copy.deepcopy(base)
    for table, values in override.items():
        if table not in base:
            raise ConfigError(
                f"{source}: unknown table [{table}]; accepted tables: {', '.join(base)}"
            )
        if not isinstance(values, dict):
            raise ConfigError(f"{source}: [{table}] must be a table of keys, found {values!r}")
        for key, value in values.items():
            if key not in base[table]:
                raise ConfigError(
                    f"{source}: unknown key {key!r} in [{table}]; accepted keys: "
                    f"{', '.join(base[table])}"
                )
            default = base[table][key]
            if (
                isinstance(default, bool) != isinstance(value, bool)
                or (isinstance(default, (int, float)) and not isinstance(value, (int, float)))
                or (isinstance(default, str) and not isinstance(value, str))
                or (isinstance(default, list) and not isinstance(value, list))
            ):
                raise ConfigError(
                    f"{source}: [{table}] {key} = {value!r}: expected a value like "
                    f"{default!r} ({type(default).__name__})"
                )
            out[table][key] = value
    return out


def load_config(path=None) -> dict:
    """The default configuration, overridden by the TOML file at ``path`` (if given)."""
    if path is None:
        return copy.deepcopy(DEFAULT_CONFIG)
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"--config: no file {path}; `fuzzypdc init` writes an example") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None
    config = merge_config(DEFAULT_CONFIG, data, source=str(path))
    if "type1" in data:
        # read the design table now, so that a bad entry is reported with the file's name
        type1_options(config["type1"], source=str(path))
        start_options(config["type1"], source=str(path))
    return config


# --------------------------------------------------------------------------------------------
# the [type1] table: the one reader of the type-1 design options
# --------------------------------------------------------------------------------------------

#: Keys of the ``[type1]`` table that are not options of `fuzzypdc.synthesis.synthesize`: the
#: error box, and the two options of the design certified for the start.  Every other key of the
#: table is named after a synthesis option (`fuzzypdc.synthesis.OPTION_NAMES`).
TYPE1_EXTRA_KEYS = ("box", "start_decay_rate", "start_input_bound")
#: Options that the table writes as a number where 0 means "none".
_ZERO_MEANS_NONE = ("decay_rate", "input_bound")
#: Options that the table writes as the diagonal of a weight matrix, with its length.
_DIAGONAL = {"Q": 3, "R": 2}
_TABLE = "type1"


def type1_options(table: dict, *, source: str = "the configuration") -> tuple[np.ndarray, dict]:
    """Error box and `fuzzypdc.synthesis.synthesize` options from a ``[type1]`` table.

    Every key of the table that names a synthesis option (`fuzzypdc.synthesis.OPTION_NAMES`) is
    read the same way for every caller: ``conditions``, ``objective`` as given; ``decay_rate``
    and ``input_bound`` when > 0 (0 means none); ``Q`` and ``R`` as diagonals, used by the
    ``"guaranteed-cost"`` objective only.

    Parameters
    ----------
    table : dict
        The ``[type1]`` table of a study configuration (`load_config`); missing keys take the
        `DEFAULT_CONFIG` values.
    source : str
        The file the table came from, named in error messages.

    Returns
    -------
    box : numpy.ndarray, shape (3,)  [m, m, rad]
        The error box of the T-S region (the table gives its third entry in degrees).
    options : dict
        Keyword options of `fuzzypdc.synthesis.synthesize` (without ``e0``).

    Raises
    ------
    ConfigError
        A key that is neither a synthesis option nor one of `TYPE1_EXTRA_KEYS`, or a bad value
        (a negative rate, weights of the wrong length, a decay rate with ``"max-decay"``); the
        message names ``source``, the table and the key.
    """
    from fuzzypdc.synthesis import CONDITIONS, OBJECTIVES, OPTION_NAMES

    t = _type1_table(table, source, OPTION_NAMES)
    box = _box(t["box"], source)
    opts: dict = {}
    for name in OPTION_NAMES:
        if name not in t:
            continue
        value = t[name]
        if name == "conditions":
            opts[name] = _choice(source, name, value, CONDITIONS)
        elif name == "objective":
            opts[name] = _choice(source, name, value, OBJECTIVES)
        elif name in _ZERO_MEANS_NONE:
            rate = _non_negative(source, name, value)
            if rate > 0:
                opts[name] = rate
        elif name in _DIAGONAL:
            if t.get("objective") == "guaranteed-cost":
                opts[name] = np.diag(_diagonal(source, name, value, _DIAGONAL[name]))
        else:
            opts[name] = value
    if "decay_rate" in opts and opts.get("objective") == "max-decay":
        raise ConfigError(
            f"{source}: [{_TABLE}] decay_rate = {t['decay_rate']!r}: a fixed decay rate cannot "
            "be combined with objective = 'max-decay' (which finds the largest one); set "
            "decay_rate = 0.0 or choose another objective"
        )
    return box, opts


def start_options(table: dict, *, source: str = "the configuration") -> dict:
    """`synthesize` options of the design certified for the start (``type1-certified``).

    A feasibility design with ``region_box=True`` (its certified level set contains ``e0`` and
    lies in the box), the table's ``conditions``, and ``start_decay_rate``,
    ``start_input_bound`` as the ``decay_rate`` and ``input_bound`` options (0 means none).
    Parameters and errors as in `type1_options`.
    """
    from fuzzypdc.synthesis import CONDITIONS, OPTION_NAMES

    t = _type1_table(table, source, OPTION_NAMES)
    opts: dict = {
        "conditions": _choice(source, "conditions", t["conditions"], CONDITIONS),
        "objective": "feasibility",
        "region_box": True,
    }
    for name in _ZERO_MEANS_NONE:
        value = _non_negative(source, f"start_{name}", t[f"start_{name}"])
        if value > 0:
            opts[name] = value
    return opts


def _type1_table(table, source: str, option_names) -> dict:
    if not isinstance(table, dict):
        raise ConfigError(f"{source}: [{_TABLE}] must be a table of keys, found {table!r}")
    for key in table:
        if key not in option_names and key not in TYPE1_EXTRA_KEYS:
            raise ConfigError(
                f"{source}: unknown key {key!r} in [{_TABLE}]; accepted keys: "
                f"{', '.join(DEFAULT_CONFIG[_TABLE])}"
            )
    return {**DEFAULT_CONFIG[_TABLE], **table}


def _box(value, source: str) -> np.ndarray:
    from fuzzypdc.robot.tracking import check_box

    where = f"{source}: [{_TABLE}] box = {value!r}"
    try:
        if len(value) != 3:
            raise ConfigError(f"{where}: expected [e_x m, e_y m, e_theta deg] (3 numbers)")
        return check_box([float(value[0]), float(value[1]), np.deg2rad(float(value[2]))])
    except (TypeError, ValueError) as exc:
        if isinstance(exc, ConfigError):
            raise
        detail = str(exc) if isinstance(exc, InvalidInputError) else "expected 3 numbers"
        raise ConfigError(
            f"{where}: {detail}; give [e_x m, e_y m, e_theta deg] with positive entries and "
            "e_theta at most 180 deg"
        ) from None


def _choice(source: str, key: str, value, choices) -> str:
    if value not in choices:
        raise ConfigError(
            f"{source}: [{_TABLE}] {key} = {value!r}: expected one of {', '.join(choices)}"
        )
    return value


def _non_negative(source: str, key: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = float("nan")
    if isinstance(value, bool) or not np.isfinite(v) or v < 0:
        raise ConfigError(
            f"{source}: [{_TABLE}] {key} = {value!r}: expected a finite number >= 0 (0 means none)"
        )
    return v


def _diagonal(source: str, key: str, value, n: int) -> np.ndarray:
    try:
        d = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        d = None
    if d is None or d.shape != (n,) or not np.all(np.isfinite(d)) or np.any(d < 0):
        raise ConfigError(
            f"{source}: [{_TABLE}] {key} = {value!r}: expected {n} finite diagonal weights >= 0"
        )
    return d
