"""The paper's study as data and code: build the reference, design, simulate, compare, report.

`run_study` is what ``fuzzypdc run`` calls.  It computes every number of ``results.json`` and every
figure of the report from the configuration
(`fuzzypdc.study.config`), section by section; a section is
a function ``(ctx) -> Section`` that may add to ``ctx.results``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fuzzypdc import __version__
from fuzzypdc.errors import ConfigError
from fuzzypdc.io import report_dir, write_json
from fuzzypdc.report.html import Figure, Section, Table, render_html, render_markdown, write_csv
from fuzzypdc.robot.kinematics import DifferentialDrive
from fuzzypdc.robot.metrics import metrics_summary, tracking_metrics
from fuzzypdc.robot.paths import (
    PAPER_PATHS,
    BezierCurve,
    FastestTimeLaw,
    FixedDuration,
    Reference,
    paper_path,
)
from fuzzypdc.robot.simulation import simulate

__all__ = [
    "StudyContext",
    "build_reference",
    "build_robot",
    "initial_error",
    "run_study",
    "SECTIONS",
]


@dataclass
class StudyContext:
    """Everything a section needs, and what sections share with each other."""

    config: dict
    out: Path
    reference: Reference
    robot: DifferentialDrive
    e0: np.ndarray
    dt: float
    t_final: float
    progress: object
    results: dict = field(default_factory=dict)
    controllers: dict = field(default_factory=dict)  # name -> Controller
    simulations: dict = field(default_factory=dict)  # name -> SimulationResult
    designs: dict = field(default_factory=dict)  # name -> synthesis Design
    extra: dict = field(default_factory=dict)

    def figure(self, fig, stem: str, caption: str) -> Figure:
        """Save a matplotlib figure as PNG and SVG in the report folder."""
        from fuzzypdc.report.plots.study import save_figure

        save_figure(fig, self.out / stem)
        return Figure(png=Path(stem + ".png"), caption=caption)

    def table(self, table: Table, stem: str) -> Table:
        """Write a table as CSV beside the report and link it."""
        write_csv(table, self.out / f"{stem}.csv")
        table.csv_name = stem
        return table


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


class _Progress:
    """A tqdm bar over the study's sections (silent with ``quiet``)."""

    def __init__(self, total: int, quiet: bool):
        self.bar = None
        if not quiet:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc="fuzzypdc run", unit="section", leave=True)

    def step(self, label: str):
        if self.bar is not None:
            self.bar.set_postfix_str(label)
            self.bar.update(1)

    def close(self):
        if self.bar is not None:
            self.bar.close()


# --------------------------------------------------------------------------------------------
# sections
# --------------------------------------------------------------------------------------------


def _section_reference(ctx: StudyContext) -> Section:
    from fuzzypdc.report.plots.study import plot_paths, plot_reference_profiles

    summary = ctx.reference.summary()
    ctx.results["reference"] = {
        k: summary[k] for k in ("v_R_min", "v_R_max", "omega_R_min", "omega_R_max", "duration")
    }
    ctx.results["reference"]["length"] = summary["length"]
    rows = [
        [k, summary[k]]
        for k in ("v_R_min", "v_R_max", "omega_R_min", "omega_R_max", "duration", "length")
    ]
    sample = ctx.reference.sample(np.linspace(0, ctx.reference.duration, 801))
    figs = [
        ctx.figure(
            plot_paths({k: paper_path(k) for k in PAPER_PATHS}),
            "paths",
            "The paper's Bezier paths (a)-(d) with their control polygons; (b)-(d) keep "
            "P0 and P3 and move P1 and P2 (our choice: the paper gives no values).",
        ),
        ctx.figure(
            plot_reference_profiles(sample, title="reference speeds of the studied path"),
            "reference_profiles",
            "Reference speed v_R and turn rate omega_R over time.",
        ),
    ]
    return Section(
        "Reference path",
        paragraphs=[
            "Reference signals from the exact Bezier derivatives: v_R = |B'(s)| ds/dt and "
            "omega_R = kappa v_R (SPEC section 2). The extremes are refined to 1e-9, not read "
            "off a grid."
        ],
        tables=[
            ctx.table(
                Table("Reference summary (SI units)", ["quantity", "value"], rows), "reference"
            )
        ],
        figures=figs,
    )


def _simulate_all(ctx: StudyContext):
    box = ctx.extra.get("box")
    out = {}
    for name, ctrl in ctx.controllers.items():
        res = simulate(ctx.reference, ctrl, ctx.e0, robot=ctx.robot, dt=ctx.dt, t_final=ctx.t_final)
        ctx.simulations[name] = res
        m = tracking_metrics(res, box=box)
        entry = {"metrics": metrics_summary(m, 0), "params": ctrl.params()}
        entry.update(ctx.extra.get("controller_info", {}).get(name, {}))
        out[name] = entry
    ctx.results["controllers"] = out


def _section_tracking(ctx: StudyContext) -> Section:
    from fuzzypdc.report.plots.study import plot_commands, plot_errors, plot_trajectories

    _simulate_all(ctx)
    metrics = ctx.results["controllers"]
    keys = (
        "ise",
        "iae",
        "itae",
        "settling_time",
        "effort",
        "tv_v",
        "tv_omega",
        "peak_wheel_acceleration",
        "saturation_time",
    )
    rows = []
    for name, entry in metrics.items():
        m = entry["metrics"]
        rows.append(
            [name]
            + [m[k] for k in keys]
            + [
                m["max_abs_error"]["e_x"],
                m["max_abs_error"]["e_y"],
                np.rad2deg(m["max_abs_error"]["e_theta"]),
            ]
        )
    header = ["controller", *keys, "max|e_x| [m]", "max|e_y| [m]", "max|e_theta| [deg]"]
    best = min(metrics, key=lambda n: metrics[n]["metrics"]["ise"])
    sample = ctx.reference.sample(np.linspace(0, ctx.reference.duration, 801))
    e0 = ctx.e0
    figs = [
        ctx.figure(
            plot_trajectories(ctx.simulations, sample),
            "trajectories",
            "The robots' trajectories over the reference path, heading drawn as arrows.",
        ),
        ctx.figure(
            plot_errors(
                ctx.simulations,
                box=ctx.extra.get("box"),
                title=f"tracking errors from e0 = ({e0[0]:g} m, {e0[1]:g} m, "
                f"{np.rad2deg(e0[2]):g} deg)",
            ),
            "errors",
            "Tracking errors over time (dashed: the T-S region when drawn).",
        ),
        ctx.figure(
            plot_commands(ctx.simulations, ctx.robot),
            "commands",
            "Executed commands and wheel speeds.",
        ),
    ]
    if ctx.config["report"]["animation"]:
        from fuzzypdc.report.plots.study import animate_robots

        animate_robots(ctx.simulations, sample, ctx.out / "animation.gif")
        figs.append(
            Figure(
                png=Path("animation.gif"),
                caption="Animation: every controller's robot following the path.",
            )
        )
    return Section(
        "Tracking from the paper's initial error",
        verdict=f"Lowest ISE on this scenario: <b>{best}</b> "
        f"({metrics[best]['metrics']['ise']:.4g}).",
        paragraphs=[
            f"Every controller tracks the same reference from e0 = ({e0[0]:g} m, {e0[1]:g} m, "
            f"{np.rad2deg(e0[2]):g} deg) with RK4 at dt = {ctx.dt:g} s over {ctx.t_final:g} s. "
            "The paper prints the initial heading error as '-6' without a unit; -6 rad lies "
            "outside the region |e_theta| <= pi/2 where the fuzzy model is exact, so we read "
            "degrees. ISE = int (e_x^2 + e_y^2 + e_theta^2) dt (m and rad); effort = "
            "int |u - (v_R, omega_R)|^2 dt."
        ],
        tables=[ctx.table(Table("Metrics per controller", header, rows), "metrics")],
        figures=figs,
    )


def _section_type1(ctx: StudyContext) -> Section | None:
    """Type-1 PDC designs: the study's tracker and the design certified for its start."""
    from fuzzypdc.report.plots.study import plot_memberships, plot_poles
    from fuzzypdc.robot.design import design_type1
    from fuzzypdc.study.config import start_options, type1_options
    from fuzzypdc.ts.analysis import closed_loop_poles

    names = ctx.config["controllers"]["names"]
    if "type1" not in names and "type1-certified" not in names:
        return None
    box, opts = type1_options(ctx.config["type1"])
    ctx.extra["box"] = box
    designs = {}
    designs["type1"] = design_type1(ctx.reference, e0=ctx.e0, box=box, name="type1", **opts)
    # the best design whose certified level set contains e0 and stays in the box
    designs["type1-certified"] = design_type1(
        ctx.reference,
        e0=ctx.e0,
        box=box,
        name="type1-certified",
        model=designs["type1"].model,
        **start_options(ctx.config["type1"]),
    )
    rows, paragraphs, analyses = [], [], {}
    info = ctx.extra.setdefault("controller_info", {})
    for name, rd in designs.items():
        ctx.designs[name] = rd
        entry = rd.entry()
        ctx.results["designs"][name] = entry
        d = rd.design
        if rd.certified:
            sc = rd.scenario()
            if name in names:
                ctx.controllers[name] = rd.controller()
            info[name] = {
                "design": name,
                "certified_design": True,
                "certified_for_start": sc.certified,
            }
            analyses[name] = closed_loop_poles(rd.model, d.F)
            pa = analyses[name]
            rows.append(
                [
                    name,
                    d.conditions,
                    d.options.objective,
                    "yes",
                    "yes" if sc.certified else "no",
                    d.cost_bound,
                    d.decay_rate,
                    f"[{pa.local_real_range[0]:.3g}, {pa.local_real_range[1]:.3g}]",
                    f"[{pa.local_damping_range[0]:.2f}, {pa.local_damping_range[1]:.2f}]",
                    d.certificate.margin,
                    d.total_time,
                ]
            )
        else:
            rows.append(
                [
                    name,
                    d.conditions,
                    d.options.objective,
                    f"no ({d.status})",
                    "-",
                    None,
                    None,
                    "-",
                    "-",
                    None,
                    d.total_time,
                ]
            )
            paragraphs.append(f"<b>{name}</b>: {d.message}")
    model = designs["type1"].model
    bounds = "; ".join(f"{pv.name} in [{pv.low:.4g}, {pv.high:.4g}]" for pv in model.premises)
    figs = [
        ctx.figure(
            plot_memberships(model),
            "memberships_type1",
            "Type-1 sector membership functions of the four premises (SPEC section 5).",
        )
    ]
    if analyses:
        figs.append(
            ctx.figure(
                plot_poles(analyses, title="closed-loop poles, type-1 designs"),
                "poles_type1",
                "Poles of the local loops A_i - B_i F_i (red) and of every pair "
                "A_i - B_i F_j (grey).",
            )
        )
    gap = ""
    t1 = designs["type1"]
    if t1.certified and not t1.scenario().certified:
        gap = (
            " The tracking design's certified level set does not contain the initial error, "
            "so its run is <b>not certified for this start</b>; the type1-certified design "
            "is, at the price of the extra region constraint."
        )
    return Section(
        "Type-1 fuzzy PDC design",
        paragraphs=[
            f"16-rule T-S model by sector nonlinearity on the premises {bounds} (the error box "
            f"|e_x| <= {box[0]:g} m, |e_y| <= {box[1]:g} m, |e_theta| <= "
            f"{np.rad2deg(box[2]):g} deg). The objective of the tracking design is "
            f"{opts['objective']} with Q = diag({ctx.config['type1']['Q']}), R = "
            f"diag({ctx.config['type1']['R']}); the type1-certified design asks instead for "
            "a level set of V that contains e0 and lies in the box (decay rate "
            f"{ctx.config['type1']['start_decay_rate']:g} 1/s, |u_B| <= "
            f"{ctx.config['type1']['start_input_bound']:g} on it). "
            "A design is called certified only when Clarabel "
            "reported an optimal solution and numpy re-checked every LMI block from the "
            "returned P and F (the margin column is -lambda_max of the worst condition block; "
            "it must be positive)." + gap,
            *paragraphs,
        ],
        tables=[
            ctx.table(
                Table(
                    "Type-1 designs",
                    [
                        "design",
                        "conditions",
                        "objective",
                        "certified",
                        "e0 in certified region",
                        "cost bound",
                        "decay rate [1/s]",
                        "local Re range",
                        "local damping",
                        "certificate margin",
                        "time [s]",
                    ],
                    rows,
                ),
                "designs_type1",
            )
        ],
        figures=figs,
    )


def _section_type2(ctx: StudyContext):
    """The interval type-2 design for the path family, its robustness study and feasibility map
    (`fuzzypdc.study.robustness`)."""
    if "type2" not in ctx.config["controllers"]["names"]:
        return None
    from fuzzypdc.study.robustness import robustness_section

    return robustness_section(ctx)


def _register_controllers(ctx: StudyContext) -> Section | None:
    """Instantiate the configured controllers that need no design step."""
    from fuzzypdc.robot.controllers.classical import ClassicalController

    names = ctx.config["controllers"]["names"]
    factories = {"classical": lambda: ClassicalController(**ctx.config["classical"])}
    factories.update(_optional_baselines())
    for name in names:
        if name in factories:
            ctx.controllers[name] = factories[name]()
    return None


def _optional_baselines() -> dict:
    """Baseline controllers with their literature defaults."""
    from fuzzypdc.robot.controllers.kanayama import KanayamaController
    from fuzzypdc.robot.controllers.lqr import LQRController
    from fuzzypdc.robot.controllers.pid import PIDController
    from fuzzypdc.robot.controllers.ramsete import RamseteController

    return {
        "pid": PIDController,
        "kanayama": KanayamaController,
        "ramsete": RamseteController,
        "lqr": LQRController,
    }


def _shipped_tuning(names) -> dict | None:
    """The tuned parameters shipped in the package, restricted to ``names`` (None if absent)."""
    from fuzzypdc.study.compare import load_tuned

    try:
        data = load_tuned()
    except FileNotFoundError:
        return None
    return {
        "params": {n: p for n, p in data["params"].items() if n in names},
        "records": {n: r for n, r in data["records"].items() if n in names},
    }


def _section_comparison(ctx: StudyContext) -> Section | None:
    """Every controller with its defaults on the scenario suite of `fuzzypdc.study.scenarios`."""
    from fuzzypdc.report.plots.compare import metric_panel, trajectories_overlay
    from fuzzypdc.study.compare import BASELINES, RANKED_METRICS, run_comparison

    cfg = ctx.config["comparison"]
    if not cfg["scenarios"]:
        return None
    names = [n for n in ctx.config["controllers"]["names"] if n in BASELINES]
    if not names:
        return None
    tuned = _shipped_tuning(names) if cfg["tuned"] else None
    result = run_comparison(
        names,
        cfg["scenarios"],
        seed=cfg["seed"],
        n_initial=cfg["n_initial"],
        keep_results=True,
        params=None if tuned is None else tuned["params"],
        tuning_records=None if tuned is None else tuned["records"],
    )
    ctx.results["comparison"] = result.to_dict()
    scen = list(dict.fromkeys(r["scenario"] for r in result.rows))
    header = ["scenario", *names]
    tables = []
    for metric in ("ise", "effort", "smoothness", "saturation_time"):
        rows = []
        for sc in scen:
            row = [sc]
            for n in names:
                r = result.row(n, sc)
                mean = r["metrics"][metric]["mean"] if r["finite"] else None
                row.append("failed" if mean is None else f"{mean:.4g} ({r['rank'][metric]})")
            rows.append(row)
        tables.append(
            ctx.table(
                Table(
                    f"{metric}: mean over {cfg['n_initial']} initial errors "
                    "(rank among controllers)",
                    header,
                    rows,
                ),
                f"comparison_{metric}",
            )
        )
    if tuned is not None:
        trows = []
        for n in names:
            rec = tuned["records"].get(n)
            if rec is None:
                trows.append([n, "not tuned", "-", None, None])
                continue
            keys = list(tuned["params"][n])
            trows.append(
                [
                    n,
                    ", ".join(f"{k}={rec['default_params'].get(k)}" for k in keys),
                    ", ".join(f"{k}={rec['params'][k]:.4g}" for k in keys),
                    rec["objective_default"],
                    rec["objective"],
                ]
            )
        tables.insert(
            0,
            ctx.table(
                Table(
                    "Parameters: literature defaults and tuned values (objective: mean over "
                    "the nominal scenarios of (ISE + 0.01 effort) / ISE of feedforward "
                    "alone, lower is better)",
                    ["controller", "default", "tuned", "objective (default)", "objective (tuned)"],
                    trows,
                ),
                "tuned_params",
            ),
        )
    ranks = result.mean_rank()
    tables.append(
        ctx.table(
            Table(
                "Mean rank over the scenarios (1 = best)",
                ["controller", *RANKED_METRICS],
                [[n, *[ranks[n][m] for m in RANKED_METRICS]] for n in names],
            ),
            "comparison_ranks",
        )
    )
    verdict_parts = []
    if "type1" in names:
        wins = [
            sc
            for sc in scen
            if result.row("type1", sc)["finite"] and result.row("type1", sc)["rank"]["ise"] == 1
        ]
        failed = [sc for sc in scen if not result.row("type1", sc)["finite"]]
        best_other = {
            sc: min(
                (n for n in names if n != "type1" and result.row(n, sc)["finite"]),
                key=lambda n, sc=sc: result.row(n, sc)["rank"]["ise"],
                default=None,
            )
            for sc in scen
        }
        loses = [
            f"{sc} (to {best_other[sc]})" for sc in scen if sc not in wins and sc not in failed
        ]
        verdict_parts.append(
            f"Type-1 PDC has the lowest ISE on {len(wins)} of {len(scen)} scenarios"
            + (f" ({', '.join(wins)})" if wins else "")
            + "; it loses on "
            + (", ".join(loses) if loses else "none")
        )
        if failed:
            from fuzzypdc.robot.controllers.auto_pdc import AutoPDCController
            from fuzzypdc.study.scenarios import scenario_suite

            suite = {
                sc.name: sc
                for sc in scenario_suite(failed, seed=cfg["seed"], n_initial=cfg["n_initial"])
            }
            reasons = []
            for sc in failed:
                rd = AutoPDCController().design_for(suite[sc].reference)
                why = rd.design.status
                if rd.model.low[1] <= 0.0:
                    why += ", v_R reaches 0 so a vertex has v_R sinc(e_theta) = 0"
                reasons.append(f"{sc} ({why})")
            verdict_parts.append(
                "it has no certified design, and is reported as failed, on " + ", ".join(reasons)
            )
    figs = [
        ctx.figure(
            metric_panel(result, controllers=names),
            "comparison_metrics",
            "Per-scenario means with min-max whiskers over the initial errors.",
        )
    ]
    for sc in ("lemniscate", "s_curve_noise"):
        runs = {
            n: result.trajectories[(n, sc)]
            for n in names
            if (n, sc) in result.trajectories and result.row(n, sc)["finite"]
        }
        if runs:
            figs.append(
                ctx.figure(
                    trajectories_overlay(runs, title=sc),
                    f"overlay_{sc}",
                    f"Trajectories and errors on the {sc} scenario (run 0).",
                )
            )
    return Section(
        "Comparison on the scenario suite",
        verdict=("; ".join(verdict_parts) + ".") if verdict_parts else None,
        paragraphs=[
            (
                "Every tunable controller, the fuzzy one included, runs with the parameters "
                "tuned by `fuzzypdc compare --tune` (the same objective, nominal scenarios and "
                "seeded budget for all; shipped in the package and shown below beside the "
                "literature defaults). "
                if tuned is not None
                else "Every controller runs with its literature defaults. "
            )
            + "All run on the same scenarios, initial errors, "
            "wheel limits and integrator. The type-1 PDC designs its own gains for each "
            "scenario's reference. Scenarios: the paper's paths (a)-(d) with the paper's "
            "robot (wheel limit 80 rad/s), and a small robot (wheel radius 0.033 m, half track "
            "0.08 m, 10 rad/s) on a circle, a figure-eight and a sharp S-curve under the "
            "speed-limited time law, with pose noise and with 5 % wheel-radius mismatch. "
            "Smoothness is the total variation of v plus that of omega."
        ],
        tables=tables,
        figures=figs,
    )


# The paper's printed matrices (its section "Key findings"), rule 1 and rule 16 only; its rule 1
# is "E1, F1, G1, P1": every premise at its upper bound (our rule 15), its rule 16 every premise
# at its lower bound (our rule 0).
PAPER_MATRICES = {
    "type1": {
        "P": [[0.5756, 0.0102, 0.0139], [0.0102, 0.9640, 0.6352], [0.0139, 0.6352, 0.6690]],
        "F_1": [[-13.4139, 2.8816, -0.2719], [-0.5201, -14.1938, -15.2651]],
        "F_16": [[-12.5896, -4.2942, -0.2809], [0.3038, -10.7937, -14.8515]],
        "real_parts": (-15.61, -10.17),
        "damping": (0.34, 0.64),
    },
    "type2": {
        "P": [[5.5241, 0.0212, 0.0127], [0.0212, 6.2709, 2.0279], [0.0127, 2.0279, 1.1183]],
        "F_1": [[-38.2344, 10.7068, -1.8843], [2.7505, -35.2521, -19.5316]],
        "F_16": [[-32.9008, -17.0932, 0.4884], [-1.9632, -32.1240, -19.8303]],
        "real_parts": (-36.6, -6.49),
        "damping": None,
    },
}
PAPER_REFERENCE = {"v_R_min": 1.0334, "v_R_max": 3.0, "omega_R_max_abs": 12.0968}


def paper_matrix_checks(model, printed: dict) -> list:
    """Rows: for the paper's rule-1 / rule-16 gains, local stability and the Lyapunov test."""
    P = np.array(printed["P"])
    rows = []
    for label, ours in (("F_1", model.n_rules - 1), ("F_16", 0)):
        F = np.array(printed[label])
        for sign, conv in ((1.0, "u = -F e"), (-1.0, "u = +F e")):
            Acl = model.A[ours] - model.B[ours] @ (sign * F)
            eig = np.linalg.eigvals(Acl)
            lyap = np.linalg.eigvalsh(Acl.T @ P + P @ Acl).max()
            rows.append(
                [
                    label,
                    f"rule {ours}",
                    conv,
                    bool((eig.real < 0).all()),
                    float(eig.real.max()),
                    float(lyap),
                    bool(lyap < 0),
                ]
            )
    return rows


def _section_checks(ctx: StudyContext) -> Section:
    """The paper's numbers against ours, computed in this run."""
    ref = ctx.results["reference"]
    ours = {
        "v_R_min": ref["v_R_min"],
        "v_R_max": ref["v_R_max"],
        "omega_R_max_abs": max(abs(ref["omega_R_min"]), abs(ref["omega_R_max"])),
    }
    checks: dict = {"reference": {"paper": PAPER_REFERENCE, "ours": ours}}
    rows = [
        ["v_R min [m/s]", PAPER_REFERENCE["v_R_min"], ours["v_R_min"]],
        ["v_R max [m/s]", PAPER_REFERENCE["v_R_max"], ours["v_R_max"]],
        ["max |omega_R| [rad/s]", PAPER_REFERENCE["omega_R_max_abs"], ours["omega_R_max_abs"]],
    ]
    tables = [
        ctx.table(
            Table(
                "Reference extremes: the paper's sampled values (path (a)) and "
                "the exact ones of the studied path",
                ["quantity", "paper", "fuzzypdc"],
                rows,
            ),
            "check_reference",
        )
    ]
    paragraphs = [
        "The paper's speed extremes are read off a sampled profile; ours come from the exact "
        "derivative of the Bezier curve, refined to 1e-9. The small gap is the sampling.",
        "Departures from the paper (SPEC section 10): the lateral error dynamics use v_R "
        "sin(e_theta); the state matrix has A[3,3] = 0, A[2,1] = -omega_R and A[2,3] = v_R "
        "sinc(e_theta); the input matrix is B = [[-1, e_y], [0, -e_x], [0, -1]]; the classical "
        "gains are k_1 = k_3 = 2 zeta omega_n, k_2 = g |v_R|; the membership formulas and the "
        "rule-sum index are corrected. The paper's initial heading error '-6' is read as "
        "-6 degrees: -6 rad lies outside |e_theta| <= pi/2, where the model is exact.",
    ]
    model = ctx.designs["type1"].model if "type1" in ctx.designs else None
    if model is not None:
        mat_rows = []
        for kind, printed in PAPER_MATRICES.items():
            pd = bool(np.linalg.eigvalsh(np.array(printed["P"])).min() > 0)
            for row in paper_matrix_checks(model, printed):
                mat_rows.append([kind, pd, *row])
        checks["paper_matrices"] = [
            dict(
                zip(
                    [
                        "matrices",
                        "P_positive_definite",
                        "gain",
                        "our_rule",
                        "convention",
                        "local_stable",
                        "max_real_eig",
                        "lyapunov_lambda_max",
                        "lyapunov_ok",
                    ],
                    r,
                )
            )
            for r in mat_rows
        ]
        tables.append(
            ctx.table(
                Table(
                    "The paper's printed P, F_1 and F_16 on our model: is the local loop of "
                    "that rule stable, and does V = e' P e decrease along it "
                    "(lambda_max of A_cl' P + P A_cl < 0)?",
                    [
                        "matrices",
                        "P > 0",
                        "gain",
                        "our rule",
                        "sign convention",
                        "local loop stable",
                        "max Re(eig)",
                        "lambda_max(A'P + PA)",
                        "Lyapunov test",
                    ],
                    mat_rows,
                ),
                "check_paper_matrices",
            )
        )
        paragraphs.append(
            "Only two of the sixteen gains are printed, so the paper's design cannot be "
            "certified as a whole; the table tests what can be tested, under both sign "
            "conventions. The paper's rule 1 takes every premise at its upper bound (our rule "
            "15), its rule 16 every premise at its lower bound (our rule 0)."
        )
    pole_rows = []
    for name in ("type1", "type2"):
        entry = ctx.results["designs"].get(name)
        if not entry or not entry.get("certified") or "poles" not in entry:
            continue
        p = PAPER_MATRICES[name]
        lo, hi = entry["poles"]["local_real_range"]
        zl, zh = entry["poles"]["local_damping_range"]
        paper_z = "-" if p["damping"] is None else f"[{p['damping'][0]}, {p['damping'][1]}]"
        pole_rows.append(
            [
                name,
                f"[{p['real_parts'][0]}, {p['real_parts'][1]}]",
                f"[{lo:.4g}, {hi:.4g}]",
                paper_z,
                f"[{zl:.3g}, {zh:.3g}]",
            ]
        )
    if pole_rows:
        checks["poles"] = pole_rows
        tables.append(
            ctx.table(
                Table(
                    "Local closed-loop poles: the paper's ranges and ours",
                    ["design", "paper Re range", "our Re range", "paper damping", "our damping"],
                    pole_rows,
                ),
                "check_poles",
            )
        )
    verdict = claim_verdict(ctx.results.get("controllers", {}))
    checks["claim"] = verdict
    ctx.results["checks"] = checks
    figures = []
    analyses = _design_poles(ctx)
    if analyses:
        from fuzzypdc.report.plots.study import plot_poles

        figures.append(
            ctx.figure(
                plot_poles(analyses, title="location of the closed-loop poles, type-1 and type-2"),
                "poles_type1_type2",
                "Local loops A_i - B_i F_i (red) and every pair A_i - B_i F_j (grey) of the type-1 "
                "tracking design and of the type-2 design (on the family's outer bounds), the "
                "paper's 'location of roots' figures.",
            )
        )
    return Section(
        "Checked against the paper",
        verdict=verdict["text"],
        paragraphs=paragraphs,
        tables=tables,
        figures=figures,
    )


def _design_poles(ctx: StudyContext) -> dict:
    """Pole analyses of the certified type-1 and type-2 designs, on their own vertex models."""
    from fuzzypdc.robot.tracking import PREMISE_NAMES, robot_ts_model_from_premises
    from fuzzypdc.ts.analysis import closed_loop_poles
    from fuzzypdc.ts.model import PremiseVariable

    out = {}
    for name in ("type1", "type2"):
        entry = ctx.results["designs"].get(name)
        if not entry or not entry.get("certified") or entry.get("F") is None:
            continue
        names = entry.get("premise_names") or list(PREMISE_NAMES)
        pvs = [PremiseVariable(n, lo, hi) for n, (lo, hi) in zip(names, entry["premise_bounds"])]
        model = robot_ts_model_from_premises(pvs)
        out[name] = closed_loop_poles(model, np.array(entry["F"]))
    return out


def claim_verdict(controllers: dict) -> dict:
    """The paper's claim 'type-2 beats type-1 beats classical', judged on computed metrics.

    Parameters
    ----------
    controllers : dict
        The ``controllers`` block of ``results.json``.
    """
    have = [n for n in ("type2", "type1", "classical") if n in controllers]
    metrics = {
        n: {k: controllers[n]["metrics"][k] for k in ("ise", "effort", "tv_v", "tv_omega")}
        for n in have
    }
    if len(have) < 2:
        return {
            "text": "Not enough controllers simulated to judge the paper's claim.",
            "metrics": metrics,
        }
    order_ise = sorted(have, key=lambda n: metrics[n]["ise"])
    smooth = {n: metrics[n]["tv_v"] + metrics[n]["tv_omega"] for n in have}
    order_smooth = sorted(have, key=lambda n: smooth[n])
    holds_ise = order_ise == have
    holds_smooth = order_smooth == have
    text = (
        f"On the studied path from the initial error, ISE ranks {' < '.join(order_ise)} "
        f"and smoothness (total variation of v plus omega) ranks "
        f"{' < '.join(order_smooth)}. The paper's claim ({' better than '.join(have)}) "
        f"{'holds' if holds_ise else 'does not hold'} on ISE and "
        f"{'holds' if holds_smooth else 'does not hold'} on smoothness."
    )
    return {
        "text": text,
        "order_ise": order_ise,
        "order_smoothness": order_smooth,
        "holds_ise": holds_ise,
        "holds_smoothness": holds_smooth,
        "metrics": metrics,
    }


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


SECTIONS = [
    ("reference", _section_reference),
    ("type-1 design", _section_type1),
    ("type-2 design and robustness", _section_type2),
    ("controllers", _register_controllers),
    ("tracking", _section_tracking),
    ("comparison", _section_comparison),
    ("checks", _section_checks),
]


def run_study(config: dict, out_dir, *, force: bool = False, quiet: bool = False) -> dict:
    """Run the study of ``config`` and write the report folder ``out_dir``.

    Parameters
    ----------
    config : dict
        From `fuzzypdc.study.config.load_config`.
    out_dir : path
        Report folder; an existing non-empty one is kept unless ``force``.
    force : bool
        Replace an existing report folder (only once the new one is complete).
    quiet : bool
        No progress bar.

    Returns
    -------
    dict
        The content of ``results.json``.
    """
    started = time.perf_counter()
    unknown = [n for n in config["controllers"]["names"] if n not in STUDY_CONTROLLERS]
    if unknown:
        raise ConfigError(
            f"[controllers] names: unknown controller(s) {', '.join(map(repr, unknown))}; "
            f"accepted: {', '.join(STUDY_CONTROLLERS)}"
        )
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
    progress = _Progress(len(SECTIONS) + 1, quiet)
    with report_dir(out_dir, force=force) as tmp:
        ctx = StudyContext(
            config=config,
            out=tmp,
            reference=reference,
            robot=robot,
            e0=e0,
            dt=float(config["simulation"]["dt"]),
            t_final=float(t_final),
            progress=progress,
        )
        ctx.results["fuzzypdc_version"] = __version__
        ctx.results["config"] = config
        ctx.results["designs"] = {}
        sections = []
        for label, fn in SECTIONS:
            section = fn(ctx)
            if isinstance(section, list):
                sections.extend(section)
            elif section is not None:
                sections.append(section)
            progress.step(label)
        ctx.results["elapsed_seconds"] = time.perf_counter() - started
        write_json(tmp / "results.json", ctx.results)
        title = "fuzzypdc study: fuzzy PDC path tracking for a differential-drive robot"
        intro = (
            f"Generated by fuzzypdc {__version__} in "
            f"{ctx.results['elapsed_seconds']:.1f} s. Every number and figure below was "
            "computed by this run; results.json holds them all."
        )
        render_html(sections, tmp, title=title, intro=intro)
        render_markdown(sections, tmp, title=title, intro=intro)
        progress.step("report")
    progress.close()
    return ctx.results
