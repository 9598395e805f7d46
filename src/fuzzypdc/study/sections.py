"""The sections of the default study, as computations: ``(config, setup, ...) -> result``.

Each function computes one part of the paper's study and returns a frozen result object holding
every number the report (`fuzzypdc.report.sections`) and ``results.json``
(`fuzzypdc.report.results`) need; none of them writes a file or a sentence.  The type-2 design
and its robustness study are in `fuzzypdc.study.robustness`; `fuzzypdc.study.runner` calls
them all in order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fuzzypdc.errors import CertificationError
from fuzzypdc.robot.metrics import metrics_summary, tracking_metrics
from fuzzypdc.robot.paths import PAPER_PATHS, ReferenceSample, paper_path
from fuzzypdc.robot.simulation import simulate
from fuzzypdc.study.compare import ComparisonResult
from fuzzypdc.study.robustness import Type2Result, type2_robustness
from fuzzypdc.study.setup import StudySetup, baseline_controllers

__all__ = [
    "REFERENCE_KEYS",
    "PAPER_MATRICES",
    "PAPER_REFERENCE",
    "PAPER_MATRIX_KEYS",
    "ReferenceResult",
    "reference_section",
    "Type1Result",
    "type1_section",
    "type2_section",
    "TrackingResult",
    "tracking_section",
    "SuiteResult",
    "comparison_names",
    "comparison_part",
    "comparison_section",
    "ChecksResult",
    "checks_section",
    "paper_matrix_checks",
    "claim_ranking",
]

#: The ``reference`` block of ``results.json``, in this order.
REFERENCE_KEYS = ("v_R_min", "v_R_max", "omega_R_min", "omega_R_max", "duration", "length")
#: Points of the reference sampled for the figures (over the path's duration).
_N_SAMPLE = 801


# --------------------------------------------------------------------------------------------
# reference
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ReferenceResult:
    """The studied reference: exact extremes and a sample for the figures.

    Attributes
    ----------
    values : dict
        `REFERENCE_KEYS` to SI values (extremes refined to 1e-9, duration [s], length [m]).
    sample : fuzzypdc.robot.paths.ReferenceSample
        The reference at 801 times over its duration.
    paper_curves : dict
        The paper's paths (a)-(d), label to Bezier curve.
    """

    values: dict
    sample: ReferenceSample
    paper_curves: dict


def reference_section(config: dict, setup: StudySetup) -> ReferenceResult:
    """Extremes and profile of the studied reference (SPEC section 2)."""
    summary = setup.reference.summary()
    return ReferenceResult(
        values={k: summary[k] for k in REFERENCE_KEYS},
        sample=setup.reference.sample(np.linspace(0, setup.reference.duration, _N_SAMPLE)),
        paper_curves={k: paper_path(k) for k in PAPER_PATHS},
    )


# --------------------------------------------------------------------------------------------
# type-1 designs
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Type1Result:
    """The type-1 PDC designs: the study's tracker and the design certified for its start.

    Attributes
    ----------
    box : numpy.ndarray, shape (3,)  [m, m, rad]
        Error box of the T-S region.
    options : dict
        Synthesis options of the tracking design (``[type1]``).
    designs : dict
        ``{"type1": RobotDesign, "type1-certified": RobotDesign}``.
    entries : dict
        Name to its ``designs`` entry of ``results.json``.
    start_certified : dict
        For each certified design: whether its certified level set contains ``e0``.
    poles : dict
        For each certified design: its `fuzzypdc.ts.analysis.PoleAnalysis`.
    controllers : dict
        The PDC controllers of the certified designs named in ``[controllers] names``.
    controller_info : dict
        Name to the design fields added to its ``controllers`` entry of ``results.json``.
    """

    box: np.ndarray
    options: dict
    designs: dict
    entries: dict
    start_certified: dict
    poles: dict
    controllers: dict
    controller_info: dict

    @property
    def model(self):
        """The 16-rule T-S model both designs share."""
        return self.designs["type1"].model


def type1_section(config: dict, setup: StudySetup) -> Type1Result | None:
    """Design the type-1 tracker and the design certified for ``e0`` (None if neither is named).

    Both use the ``[type1]`` table on the same model; the second asks for a certified level set
    that contains ``e0`` (by default every start in the box ``|e| <= |e0|``) and lies in the
    error box, with the guaranteed cost over that set (`fuzzypdc.study.config.start_options`,
    `fuzzypdc.robot.design`).
    """
    from fuzzypdc.robot.design import design_type1
    from fuzzypdc.study.config import start_options, type1_options
    from fuzzypdc.ts.analysis import closed_loop_poles

    names = config["controllers"]["names"]
    if "type1" not in names and "type1-certified" not in names:
        return None
    box, opts = type1_options(config["type1"])
    designs = {}
    designs["type1"] = design_type1(setup.reference, e0=setup.e0, box=box, name="type1", **opts)
    designs["type1-certified"] = design_type1(
        setup.reference,
        e0=setup.e0,
        box=box,
        name="type1-certified",
        model=designs["type1"].model,
        **start_options(config["type1"]),
    )
    entries, start, poles, controllers, info = {}, {}, {}, {}, {}
    for name, rd in designs.items():
        entries[name] = rd.entry()
        if not rd.certified:
            continue
        start[name] = rd.scenario().certified
        if name in names:
            controllers[name] = rd.controller()
        info[name] = {
            "design": name,
            "certified_design": True,
            "certified_for_start": start[name],
        }
        poles[name] = closed_loop_poles(rd.model, rd.design.F)
    return Type1Result(
        box=box,
        options=opts,
        designs=designs,
        entries=entries,
        start_certified=start,
        poles=poles,
        controllers=controllers,
        controller_info=info,
    )


# --------------------------------------------------------------------------------------------
# type-2 design and robustness
# --------------------------------------------------------------------------------------------


def type2_section(config: dict, setup: StudySetup, *, feasibility=None) -> Type2Result | None:
    """The type-2 design for the path family and its robustness study (None if not named).

    ``feasibility``: the feasibility map computed elsewhere, or a future of it (see
    `fuzzypdc.study.robustness.type2_robustness`).
    """
    if "type2" not in config["controllers"]["names"]:
        return None
    return type2_robustness(config, setup, feasibility=feasibility)


# --------------------------------------------------------------------------------------------
# tracking from the paper's initial error
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TrackingResult:
    """Every configured controller on the studied reference from ``e0``.

    Attributes
    ----------
    simulations : dict
        Name to `fuzzypdc.robot.simulation.SimulationResult`.
    entries : dict
        Name to its ``controllers`` entry of ``results.json`` (``metrics``, ``params`` and, for
        designed controllers, the design fields).
    box : numpy.ndarray or None, shape (3,)  [m, m, rad]
        Error box of the type-1 T-S region (None without a type-1 design).
    sample : fuzzypdc.robot.paths.ReferenceSample
        The reference at 801 times, for the figures.
    """

    simulations: dict
    entries: dict
    box: np.ndarray | None
    sample: ReferenceSample

    def best(self, metric: str = "ise") -> str:
        """The controller with the lowest ``metric``."""
        return min(self.entries, key=lambda n: self.entries[n]["metrics"][metric])


def tracking_section(
    config: dict,
    setup: StudySetup,
    *,
    type1: Type1Result | None,
    type2: Type2Result | None,
) -> TrackingResult:
    """Simulate the designed controllers, then the baselines of ``[controllers] names``."""
    controllers, info = {}, {}
    if type1 is not None:
        controllers.update(type1.controllers)
        info.update(type1.controller_info)
    if type2 is not None and type2.controller is not None:
        controllers["type2"] = type2.controller
        info["type2"] = type2.controller_info
    controllers.update(baseline_controllers(config))
    if not controllers:
        raise CertificationError(_nothing_to_simulate(config, type1, type2))
    box = None if type1 is None else type1.box
    simulations, entries = {}, {}
    for name, ctrl in controllers.items():
        res = simulate(
            setup.reference, ctrl, setup.e0, robot=setup.robot, dt=setup.dt, t_final=setup.t_final
        )
        simulations[name] = res
        entry = {"metrics": metrics_summary(tracking_metrics(res, box=box), 0)}
        entry["params"] = ctrl.params()
        entry.update(info.get(name, {}))
        entries[name] = entry
    return TrackingResult(
        simulations=simulations,
        entries=entries,
        box=box,
        sample=setup.reference.sample(np.linspace(0, setup.reference.duration, _N_SAMPLE)),
    )


def _nothing_to_simulate(config: dict, type1, type2) -> str:
    """Why no controller of ``[controllers] names`` can be simulated, and what to try."""
    names = list(config["controllers"]["names"])
    why = []
    for result in (type1, type2):
        for name, design in (getattr(result, "designs", None) or {}).items():
            if name in names and not getattr(design, "certified", False):
                status = getattr(getattr(design, "design", design), "status", "not certified")
                why.append(f"{name}: {status}")
    detail = f" ({'; '.join(why)})" if why else ""
    return (
        f"[controllers] names = {names}: no controller to simulate, every design is "
        f'uncertified{detail}; add a baseline controller (e.g. "classical") to '
        "[controllers] names, or relax the design's options (a smaller decay_rate)"
    )


# --------------------------------------------------------------------------------------------
# comparison on the scenario suite
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SuiteResult:
    """Every tunable controller on the scenario suite of `fuzzypdc.study.scenarios`.

    Attributes
    ----------
    names : list of str
        The compared controllers, in ``[controllers] names`` order.
    scenarios : list of str
        Scenario names in the order of the comparison's rows.
    n_initial : int
        Initial errors per scenario.
    comparison : fuzzypdc.study.compare.ComparisonResult
        With the trajectories kept.
    tuned : dict or None
        The shipped tuned ``params`` and ``records`` of the compared controllers (None when the
        study uses the literature defaults).
    type1_record : dict or None
        When ``type1`` is compared: ``wins`` (scenarios where it has the lowest ISE), ``failed``
        (scenario to ``status`` of its refused design and ``v_R_reaches_zero``), ``best_other``
        (scenario to the best other controller on ISE).
    """

    names: list
    scenarios: list
    n_initial: int
    comparison: ComparisonResult
    tuned: dict | None
    type1_record: dict | None


def comparison_names(config: dict) -> list:
    """The controllers the comparison section compares, in order (empty: no comparison)."""
    from fuzzypdc.study.compare import BASELINES

    if not config["comparison"]["scenarios"]:
        return []
    return [n for n in config["controllers"]["names"] if n in BASELINES]


def comparison_part(config: dict, names) -> ComparisonResult:
    """The comparison of some of `comparison_names` (``names``, in order) on the scenarios.

    Every controller's rows are its own (only the ranks depend on the others), so parts of
    disjoint names merge into the whole comparison (`fuzzypdc.study.compare.merge_comparisons`).
    """
    from fuzzypdc.study.compare import run_comparison

    cfg = config["comparison"]
    tuned = _shipped_tuning(comparison_names(config)) if cfg["tuned"] else None
    return run_comparison(
        list(names),
        cfg["scenarios"],
        seed=cfg["seed"],
        n_initial=cfg["n_initial"],
        keep_results=True,
        params=None if tuned is None else tuned["params"],
        tuning_records=None if tuned is None else tuned["records"],
    )


def comparison_section(
    config: dict, setup: StudySetup, *, computed=(), waiting=None
) -> SuiteResult | None:
    """Run the configured baselines on ``[comparison] scenarios`` (None when there is none).

    ``computed``: pairs ``(names, part)`` of `comparison_part` results (or futures of them,
    waited for after the other names are compared here) computed elsewhere; the parts are
    merged.  ``waiting``: called (without arguments) once the names computed here are done,
    before the futures are waited for.
    """
    from fuzzypdc.study.compare import merge_comparisons

    cfg = config["comparison"]
    names = comparison_names(config)
    if not names:
        return None
    have = {n for part_names, _ in computed for n in part_names}
    rest = [n for n in names if n not in have]
    parts = [comparison_part(config, rest)] if rest else []
    if waiting is not None:
        waiting()
    parts += [p.result() if hasattr(p, "result") else p for _, p in computed]
    result = parts[0] if len(parts) == 1 else merge_comparisons(parts, names)
    tuned = _shipped_tuning(names) if cfg["tuned"] else None
    scenarios = list(dict.fromkeys(r["scenario"] for r in result.rows))
    record = _type1_record(result, names, scenarios, cfg) if "type1" in names else None
    return SuiteResult(
        names=names,
        scenarios=scenarios,
        n_initial=int(cfg["n_initial"]),
        comparison=result,
        tuned=tuned,
        type1_record=record,
    )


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


def _type1_record(result, names, scenarios, cfg) -> dict:
    """Where the type-1 PDC wins on ISE, where it loses and to whom, and why it failed."""
    wins = [
        sc
        for sc in scenarios
        if result.row("type1", sc)["finite"] and result.row("type1", sc)["rank"]["ise"] == 1
    ]
    failed_names = [sc for sc in scenarios if not result.row("type1", sc)["finite"]]
    best_other = {
        sc: min(
            (n for n in names if n != "type1" and result.row(n, sc)["finite"]),
            key=lambda n, sc=sc: result.row(n, sc)["rank"]["ise"],
            default=None,
        )
        for sc in scenarios
    }
    failed = {}
    recorded = result.designs.get("type1", {})
    for sc in [sc for sc in failed_names if sc in recorded]:
        # the comparison's own design record (fuzzypdc.study.type1_design)
        rec = recorded[sc]
        failed[sc] = {
            "status": "; ".join(f"{a['kind']}: {a['status']}" for a in rec["attempts"]),
            # its model is built on the spans with v_R >= v_min > 0
            "v_R_reaches_zero": False,
        }
    failed_names = [sc for sc in failed_names if sc not in recorded]
    if failed_names:
        from fuzzypdc.robot.controllers.auto_pdc import AutoPDCController
        from fuzzypdc.study.scenarios import scenario_suite

        suite = {
            sc.name: sc
            for sc in scenario_suite(failed_names, seed=cfg["seed"], n_initial=cfg["n_initial"])
        }
        for sc in failed_names:
            rd = AutoPDCController().design_for(suite[sc].reference)
            failed[sc] = {
                "status": rd.design.status,
                "v_R_reaches_zero": bool(rd.model.low[1] <= 0.0),
            }
    return {"wins": wins, "failed": failed, "best_other": best_other}


# --------------------------------------------------------------------------------------------
# checks against the paper
# --------------------------------------------------------------------------------------------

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
#: Fields of one row of ``checks.paper_matrices`` in ``results.json``, in this order.
PAPER_MATRIX_KEYS = (
    "matrices",
    "P_positive_definite",
    "gain",
    "our_rule",
    "convention",
    "local_stable",
    "max_real_eig",
    "lyapunov_lambda_max",
    "lyapunov_ok",
)


@dataclass(frozen=True)
class ChecksResult:
    """The paper's numbers against this run's.

    Attributes
    ----------
    reference : dict
        ``{"paper": PAPER_REFERENCE, "ours": {...}}``: speed extremes and the largest
        ``|omega_R|``.
    paper_matrices : list of dict or None
        The paper's ``P``, ``F_1``, ``F_16`` on our type-1 model, one dict of
        `PAPER_MATRIX_KEYS` per (matrices, gain, sign convention); None without a type-1 model.
    poles : list of dict
        For each certified design among ``type1``, ``type2``: ``design``, ``paper_real_parts``,
        ``paper_damping`` (None when the paper gives none), ``real_range``, ``damping_range``
        (ours, of the local loops).
    claim : dict
        `claim_ranking` of the simulated controllers.
    analyses : dict
        Pole analyses of the certified ``type1`` and ``type2`` designs, on their vertex models.
    """

    reference: dict
    paper_matrices: list | None
    poles: list
    claim: dict
    analyses: dict


def checks_section(
    config: dict,
    setup: StudySetup,
    *,
    reference: ReferenceResult,
    type1: Type1Result | None,
    type2: Type2Result | None,
    tracking: TrackingResult,
    premise_noise=None,
) -> ChecksResult:
    """Compare the reference extremes, the printed matrices, the poles and the paper's claim.

    With a `fuzzypdc.study.premise_noise.PremiseNoiseResult`, the claim also carries its
    evidence (``claim["premise_noise"]``: level by level, ISE order and paired win fractions,
    and which certificates cover the noisy premises).
    """
    ref = reference.values
    ours = {
        "v_R_min": ref["v_R_min"],
        "v_R_max": ref["v_R_max"],
        "omega_R_max_abs": max(abs(ref["omega_R_min"]), abs(ref["omega_R_max"])),
    }
    paper_matrices = None
    if type1 is not None:
        paper_matrices = []
        for kind, printed in PAPER_MATRICES.items():
            pd = bool(np.linalg.eigvalsh(np.array(printed["P"])).min() > 0)
            for row in paper_matrix_checks(type1.model, printed):
                paper_matrices.append(dict(zip(PAPER_MATRIX_KEYS, [kind, pd, *row])))
    designs = {} if type1 is None else dict(type1.entries)
    if type2 is not None:
        designs["type2"] = type2.entry
    poles = []
    for name in ("type1", "type2"):
        entry = designs.get(name)
        if not entry or not entry.get("certified") or "poles" not in entry:
            continue
        printed = PAPER_MATRICES[name]
        poles.append(
            {
                "design": name,
                "paper_real_parts": printed["real_parts"],
                "paper_damping": printed["damping"],
                "real_range": entry["poles"]["local_real_range"],
                "damping_range": entry["poles"]["local_damping_range"],
            }
        )
    claim = claim_ranking(tracking.entries)
    if premise_noise is not None:
        claim["premise_noise"] = premise_noise.claim_evidence()
    return ChecksResult(
        reference={"paper": PAPER_REFERENCE, "ours": ours},
        paper_matrices=paper_matrices,
        poles=poles,
        claim=claim,
        analyses=_design_poles(designs),
    )


def paper_matrix_checks(model, printed: dict) -> list:
    """Rows: for the paper's rule-1 / rule-16 gains, local stability and the Lyapunov test.

    Each row is ``[gain, our rule, convention, local loop stable, max Re(eig),
    lambda_max(A_cl' P + P A_cl), Lyapunov test passed]``, under both sign conventions.
    """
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


def _design_poles(designs: dict) -> dict:
    """Pole analyses of the certified type-1 and type-2 designs, on their own vertex models."""
    from fuzzypdc.robot.tracking import PREMISE_NAMES, robot_ts_model_from_premises
    from fuzzypdc.ts.analysis import closed_loop_poles
    from fuzzypdc.ts.model import PremiseVariable

    out = {}
    for name in ("type1", "type2"):
        entry = designs.get(name)
        if not entry or not entry.get("certified") or entry.get("F") is None:
            continue
        names = entry.get("premise_names") or list(PREMISE_NAMES)
        pvs = [PremiseVariable(n, lo, hi) for n, (lo, hi) in zip(names, entry["premise_bounds"])]
        model = robot_ts_model_from_premises(pvs)
        out[name] = closed_loop_poles(model, np.array(entry["F"]))
    return out


def claim_ranking(controllers: dict) -> dict:
    """The paper's claim 'type-2 beats type-1 beats classical', ranked on computed metrics.

    Parameters
    ----------
    controllers : dict
        The ``controllers`` block of ``results.json``.

    Returns
    -------
    dict
        ``metrics`` (for each of type2, type1, classical that was simulated, in that order: ISE,
        effort and total variations) and, when at least two were simulated, ``order_ise``,
        ``order_smoothness`` (best first; smoothness is TV(v) + TV(omega)), ``holds_ise`` and
        ``holds_smoothness`` (the order is the claimed one).
    """
    have = [n for n in ("type2", "type1", "classical") if n in controllers]
    metrics = {
        n: {k: controllers[n]["metrics"][k] for k in ("ise", "effort", "tv_v", "tv_omega")}
        for n in have
    }
    if len(have) < 2:
        return {"metrics": metrics}
    order_ise = sorted(have, key=lambda n: metrics[n]["ise"])
    smooth = {n: metrics[n]["tv_v"] + metrics[n]["tv_omega"] for n in have}
    order_smooth = sorted(have, key=lambda n: smooth[n])
    return {
        "order_ise": order_ise,
        "order_smoothness": order_smooth,
        "holds_ise": order_ise == have,
        "holds_smoothness": order_smooth == have,
        "metrics": metrics,
    }
