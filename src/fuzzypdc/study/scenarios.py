"""Scenarios for a fair controller comparison: reference, robot, plant, initial errors, noise.

A `Scenario` is everything a closed-loop run needs except the controller; `scenario_suite`
builds the default suite (the paper's paths (a)-(d), a circle, a figure-eight and a sharp S-curve
on a small robot with the speed-limited time law, pose noise and wheel-radius mismatch), every
random draw seeded.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from fuzzypdc._validation import (
    as_array,
    check_count,
    check_finite,
    check_positive,
    check_seed,
    check_shape,
)
from fuzzypdc.errors import InvalidInputError
from fuzzypdc.io import to_jsonable
from fuzzypdc.robot.kinematics import DifferentialDrive
from fuzzypdc.robot.paths import FastestTimeLaw, FixedDuration, Reference, paper_path
from fuzzypdc.robot.references import CircleReference, LemniscateReference, sharp_s_curve
from fuzzypdc.robot.simulation import simulate

__all__ = [
    "Scenario",
    "scenario_suite",
    "initial_errors",
    "nominal",
    "E0_PAPER",
    "PAPER_ROBOT",
    "SMALL_ROBOT",
    "SMALL_ROBOT_TIME_LAW",
    "SCENARIO_NAMES",
    "NOMINAL_SCENARIOS",
]

#: The paper's initial error (-0.1 m, -0.1 m, -6 deg), SPEC section 8.
E0_PAPER = np.array([-0.1, -0.1, np.deg2rad(-6.0)])

#: The paper's robot scale with a wheel limit of 80 rad/s, about 1.2 times the peak wheel speed
#: that path (a) itself asks (66.8 rad/s: 3 m/s and 12.1 rad/s on R_W = 0.05 m, L_W = 0.15 m), so
#: the feedback has some room and large errors saturate.
PAPER_ROBOT = DifferentialDrive(wheel_radius=0.05, half_track=0.15, wheel_speed_max=80.0)

#: A small differential-drive robot (TurtleBot3-Burger-like geometry): R_W = 0.033 m,
#: L_W = 0.08 m, wheel limit 10 rad/s (0.33 m/s straight ahead).
SMALL_ROBOT = DifferentialDrive(wheel_radius=0.033, half_track=0.08, wheel_speed_max=10.0)

#: Time law for the small robot: v + L_W |omega| <= 0.2 + 0.08 * 1.2 = 0.296 m/s, so the reference
#: alone uses at most 90 % of the wheel limit.
SMALL_ROBOT_TIME_LAW = FastestTimeLaw(v_max=0.2, omega_max=1.2, a_max=0.5)

#: Box of the random initial errors [m, m, rad].
E0_BOX = (0.1, 0.1, np.deg2rad(10.0))

POSE_NOISE_STD = (0.005, 0.005, np.deg2rad(0.5))  # [m, m, rad] a modest localisation system
RADIUS_MISMATCH = 1.05  # plant wheels 5 % larger than the model's

SCENARIO_NAMES = (
    "paper_a",
    "paper_b",
    "paper_c",
    "paper_d",
    "circle",
    "lemniscate",
    "s_curve",
    "s_curve_noise",
    "s_curve_mismatch",
)

#: The scenarios every tunable controller is tuned on (`fuzzypdc.study.tuning`).
NOMINAL_SCENARIOS = ("paper_a", "s_curve")


@dataclass(frozen=True, eq=False)
class Scenario:
    """One closed-loop test condition.

    Parameters
    ----------
    name : str
    reference : fuzzypdc.robot.paths.Reference or fuzzypdc.robot.references.AnalyticReference
    robot : DifferentialDrive
        The controllers' model, whose wheel limit the simulation applies.
    plant : DifferentialDrive, optional
        The real robot when it differs from ``robot`` (wheel-radius mismatch).
    e0 : array_like, shape (M, 3)
        Initial errors ``(e_x [m], e_y [m], e_theta [rad])``, simulated as one batch.
    noise : tuple of float, optional  [m, m, rad]
        Standard deviations of the pose-measurement noise.
    seed : int
        Seed of the noise (and the seed the initial errors were drawn with).
    t_final : float  [s]
    dt : float  [s]
        Integration step; it divides ``t_final`` and the MPC sample time 0.02 s.
    description : str
    tags : frozenset of str
        For example ``{"nominal"}``, ``{"noise"}``, ``{"mismatch"}``.
    """

    name: str
    reference: object
    robot: DifferentialDrive
    e0: np.ndarray
    t_final: float
    dt: float = 1e-3
    plant: DifferentialDrive | None = None
    noise: tuple[float, float, float] | None = None
    seed: int = 0
    description: str = ""
    tags: frozenset = field(default_factory=frozenset)

    def __post_init__(self):
        e0 = check_finite("e0", np.atleast_2d(as_array("e0", self.e0, ndim=(1, 2))))
        if e0.shape[-1] != 3:
            raise InvalidInputError(f"e0: expected shape (M, 3) but found {e0.shape}")
        object.__setattr__(self, "e0", e0)
        object.__setattr__(self, "t_final", check_positive("t_final", self.t_final))
        object.__setattr__(self, "dt", check_positive("dt", self.dt))
        object.__setattr__(self, "tags", frozenset(self.tags))

    @property
    def n_initial(self) -> int:
        return self.e0.shape[0]

    def simulate(self, controller, **options):
        """Run ``controller`` on this scenario (`fuzzypdc.robot.simulation.simulate`).

        ``options`` override the scenario's ``dt``, ``t_final``, ``e0``, ``robot``, ``plant``,
        ``pose_noise_std`` or ``seed``.
        """
        kw = {
            "robot": self.robot,
            "plant": self.plant,
            "dt": self.dt,
            "t_final": self.t_final,
            "pose_noise_std": self.noise,
            "seed": self.seed,
        }
        e0 = options.pop("e0", self.e0)
        unknown = set(options) - set(kw)
        if unknown:
            raise InvalidInputError(
                f"Scenario.simulate: unknown option(s) {sorted(unknown)}; accepted: "
                f"{sorted(kw) + ['e0']}"
            )
        kw.update(options)
        return simulate(self.reference, controller, e0, **kw)

    def to_dict(self) -> dict:
        """JSON-friendly description (reference summary, robots, initial errors, noise)."""

        def robot(r):
            if r is None:
                return None
            lim = r.wheel_speed_max
            return {
                "wheel_radius": r.wheel_radius,
                "half_track": r.half_track,
                "wheel_speed_max": float(lim) if np.isfinite(lim) else None,
            }

        return {
            "name": self.name,
            "description": self.description,
            "reference": self.reference.summary(),
            "robot": robot(self.robot),
            "plant": robot(self.plant),
            "e0": to_jsonable(self.e0),
            "noise": None if self.noise is None else list(self.noise),
            "seed": self.seed,
            "t_final": self.t_final,
            "dt": self.dt,
            "tags": sorted(self.tags),
        }


def initial_errors(n: int, *, seed: int = 0, box=E0_BOX, include_paper: bool = True):
    """A seeded set of ``n`` initial errors: the paper's first, the rest uniform in ``+-box``.

    Parameters
    ----------
    n : int
    seed : int
    box : array_like, shape (3,)  [m, m, rad]
    include_paper : bool
        Put `E0_PAPER` first.

    Returns
    -------
    numpy.ndarray, shape (n, 3)
    """
    n = check_count("n", n)
    rng = np.random.default_rng(check_seed("seed", seed))
    b = check_finite("box", check_shape("box", as_array("box", box), (3,)))
    if (b < 0).any():
        raise InvalidInputError(f"box: expected three numbers >= 0 [m, m, rad] but found {box!r}")
    draws = rng.uniform(-b, b, size=(n, 3))
    if include_paper:
        draws[0] = E0_PAPER
    return draws


def scenario_suite(
    names: Sequence[str] | None = None, *, seed: int = 0, n_initial: int = 3
) -> tuple[Scenario, ...]:
    """The default comparison suite (`SCENARIO_NAMES`), every random draw seeded.

    ======================  =============================================================
    ``paper_a`` .. ``_d``   the paper's paths, ``T = 1 s``, `PAPER_ROBOT` (80 rad/s limit)
    ``circle``              r = 0.5 m at 0.15 m/s for 8 s, `SMALL_ROBOT`
    ``lemniscate``          figure-eight, a = 0.5 m, one 20 s period, `SMALL_ROBOT`
    ``s_curve``             `sharp_s_curve` 1 m x 0.6 m with `SMALL_ROBOT_TIME_LAW`
    ``s_curve_noise``       the same with pose noise `POSE_NOISE_STD`
    ``s_curve_mismatch``    the same with plant wheels `RADIUS_MISMATCH` times the model's
    ======================  =============================================================

    Each scenario simulates ``n_initial`` initial errors: `E0_PAPER` and ``n_initial - 1``
    uniform draws in `E0_BOX`; the draws use ``seed + index`` of the scenario.

    Parameters
    ----------
    names : sequence of str, optional
        A subset of `SCENARIO_NAMES` (default all), in the order given.
    seed : int
    n_initial : int

    Returns
    -------
    tuple of Scenario
    """
    if isinstance(names, str):
        raise InvalidInputError(
            f"names: expected a sequence of scenario names but found the string {names!r}; "
            f"write [{names!r}]"
        )
    names = list(SCENARIO_NAMES if names is None else names)
    seed = check_seed("seed", seed)
    if seed is None:
        raise InvalidInputError("seed: expected a whole number >= 0 but found None")
    n_initial = check_count("n_initial", n_initial)
    unknown = [n for n in names if n not in SCENARIO_NAMES]
    if unknown:
        raise InvalidInputError(
            f"names: unknown scenario(s) {unknown}; known: {', '.join(SCENARIO_NAMES)}"
        )
    return tuple(_build(n, seed + SCENARIO_NAMES.index(n), n_initial) for n in names)


def nominal(scenarios: Sequence[Scenario]) -> tuple[Scenario, ...]:
    """The scenarios tagged ``"nominal"`` (the tuning set)."""
    return tuple(s for s in scenarios if "nominal" in s.tags)


def _build(name: str, seed: int, n_initial: int) -> Scenario:
    e0 = initial_errors(n_initial, seed=seed)
    tags = {"nominal"} if name in NOMINAL_SCENARIOS else set()
    if name.startswith("paper_"):
        label = name[-1]
        return Scenario(
            name=name,
            reference=Reference(paper_path(label), FixedDuration(1.0)),
            robot=PAPER_ROBOT,
            e0=e0,
            t_final=1.0,
            dt=2e-3,
            seed=seed,
            description=f"paper path ({label}), T = 1 s, wheel limit 80 rad/s",
            tags=tags | {"paper"},
        )
    if name == "circle":
        return Scenario(
            name=name,
            reference=CircleReference(radius=0.5, speed=0.15, duration=8.0),
            robot=SMALL_ROBOT,
            e0=e0,
            t_final=8.0,
            dt=0.02,
            seed=seed,
            description="circle r = 0.5 m at 0.15 m/s, small robot",
            tags=tags,
        )
    if name == "lemniscate":
        return Scenario(
            name=name,
            reference=LemniscateReference(a=0.5, period=20.0),
            robot=SMALL_ROBOT,
            e0=e0,
            t_final=20.0,
            dt=0.02,
            seed=seed,
            description="figure-eight a = 0.5 m, period 20 s, small robot",
            tags=tags,
        )
    reference = Reference(sharp_s_curve(1.0, 0.6), SMALL_ROBOT_TIME_LAW)
    t_final = float(np.ceil(reference.duration / 0.02) * 0.02)
    common = dict(reference=reference, robot=SMALL_ROBOT, e0=e0, t_final=t_final, dt=0.02)
    if name == "s_curve":
        return Scenario(
            name=name,
            seed=seed,
            description="sharp S-curve 1 m x 0.6 m, fastest time law, small robot",
            tags=tags,
            **common,
        )
    if name == "s_curve_noise":
        return Scenario(
            name=name,
            noise=POSE_NOISE_STD,
            seed=seed,
            description="sharp S-curve with pose noise (5 mm, 5 mm, 0.5 deg)",
            tags=tags | {"noise"},
            **common,
        )
    return Scenario(
        name=name,
        plant=DifferentialDrive(
            wheel_radius=SMALL_ROBOT.wheel_radius * RADIUS_MISMATCH,
            half_track=SMALL_ROBOT.half_track,
            wheel_speed_max=SMALL_ROBOT.wheel_speed_max,
        ),
        seed=seed,
        description="sharp S-curve, plant wheel radius 5 % larger than the model's",
        tags=tags | {"mismatch"},
        **common,
    )
