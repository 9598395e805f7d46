"""Report sections: the interval type-2 design for a path family, and its robustness study."""

from __future__ import annotations

from fuzzypdc.report.folder import ReportFolder
from fuzzypdc.report.html import Section, Table
from fuzzypdc.report.plots.labels import metric_label, metric_name
from fuzzypdc.report.sections.context import StudyContext
from fuzzypdc.study.robustness import STUDY_METRICS, RobustnessResult, Type2Result
from fuzzypdc.study.setup import StudySetup

__all__ = ["type2_report", "closing_note"]


def type2_report(
    result: Type2Result,
    setup: StudySetup,
    folder: ReportFolder,
    context: StudyContext | None = None,
) -> list:
    """Two sections: the type-2 design (with the other two fuzzy designs), and the robustness.

    ``context`` (the configured path and start) words the initial errors; without it they are
    called "e0".

    Returns
    -------
    list of Section
    """
    from fuzzypdc.report.plots.type2 import (
        plot_envelopes,
        plot_feasibility_map,
        plot_it2_memberships,
        plot_metric_boxes,
    )

    rr, fmap = result.study, result.feasibility
    if context is None:
        start = "e0"
    elif context.paper_start:
        start = "the paper's e0"
    else:
        start = f"the configured {context.start_text}"
    figs_design = [
        folder.figure(
            plot_envelopes(result.envelopes, nominal=result.nominal_sample),
            "type2_uncertainty_profiles",
            "Uncertainty profiles: pointwise min-max envelopes of v_R(t) and omega_R(t) over "
            "each family (7 points per uncertain parameter), the studied path in black.",
        ),
        folder.figure(
            plot_it2_memberships(result.model),
            "type2_memberships",
            "Interval type-2 memberships of the moving premises (the paper's 'E' and 'F'): "
            "lower and upper grades with the footprint shaded, the plant's exact outer-bound "
            "grade dashed.",
        ),
    ]
    figs_study = [
        folder.figure(
            plot_metric_boxes(rr.metrics, STUDY_METRICS, controllers=rr.controllers),
            "robustness_boxplots",
            f"Distributions over {rr.n_paths} random paths of the family x {rr.n_errors} "
            "initial errors (box: quartiles, whiskers: 5-95 %).",
        ),
        folder.figure(
            plot_feasibility_map(fmap),
            "type2_feasibility_map",
            "Best certified decay rate as the start-point box grows about its centre "
            "(hollow markers: not certified / infeasible).",
        ),
    ]
    t = result.timings
    return [
        Section(
            "Interval type-2 design for a family of paths",
            paragraphs=[_design_paragraph(result), _shared_paragraph(result)],
            tables=[folder.table(_designs_table(result), "type2_designs")],
            figures=figs_design,
        ),
        Section(
            "Robustness over the path family",
            verdict=closing_note(rr),
            paragraphs=[
                f"{rr.n_paths} paths drawn uniformly (seed {rr.seed}) from the start-point box "
                f"and {rr.n_errors} initial errors each ({start} and seeded draws in half "
                "the error box), simulated in one batched call per controller with RK4 at "
                f"dt = {setup.dt:g} s. A run is outside its certified region when V = e' P e "
                "exceeds the level of the largest level set inside the error box, or when a "
                "premise leaves the bounds of the controller's T-S model; the classical "
                "controller has no certificate, only the error-box column applies to it.",
                "Caveat: a cost bound from the single initial error e0 does not pin the gains "
                "down in directions e0 does not excite, so designs with the same certified "
                "bound can differ in gains, and the effort and smoothness columns describe the "
                "solutions the solver returned as much as the method (the pole disc bounds "
                "them). The runs cluster by initial error, so a median can fall between two "
                "clusters; the paired rates in the verdict (same path, same e0) are the more "
                "robust comparison.",
                f"Study {t['study']:.1f} s, feasibility map {t['feasibility_map']:.1f} s, "
                f"designs {t['designs']:.1f} s.",
            ],
            tables=[
                folder.table(_study_table(rr), "robustness"),
                folder.table(_map_table(fmap), "type2_feasibility"),
            ],
            figures=figs_study,
        ),
    ]


def _designs_table(result: Type2Result) -> Table:
    rows = [
        [
            name,
            s["condition"],
            s["objective"],
            "yes" if s["certified"] else f"no ({s['status']})",
            s["cost_bound"],
            s["max_decay_rate"],
            s.get("e0_in_certified_region"),
            f"[{s['premise_bounds'][0][0]:.4g}, {s['premise_bounds'][0][1]:.4g}]",
            f"[{s['premise_bounds'][1][0]:.4g}, {s['premise_bounds'][1][1]:.4g}]",
        ]
        for name, s in result.summary.items()
    ]
    return Table(
        "Designs of the robustness study (one shared objective)",
        [
            "design",
            "condition",
            "objective",
            "certified",
            "cost bound",
            "best decay rate [1/s]",
            "e0 in certified region",
            "omega_R bounds [rad/s]",
            "v_R sinc bounds [m/s]",
        ],
        rows,
    )


def _study_table(rr: RobustnessResult) -> Table:
    rows = []
    for c in rr.controllers:
        reg = rr.region[c]
        tout = reg["time_outside"]
        rows.append(
            [
                c,
                rr.median(c, "ise"),
                rr.median(c, "iae"),
                rr.median(c, "effort"),
                rr.median(c, "tv_v"),
                rr.median(c, "tv_omega"),
                rr.median(c, "peak_wheel_acceleration"),
                None if tout is None else tout["q50"],
                None if reg["left"] is None else 100 * reg["left"],
                None if reg["start_inside"] is None else 100 * reg["start_inside"],
                None if reg["premise_outside"] is None else 100 * reg["premise_outside"],
                100 * reg["box_left"],
            ]
        )
    return Table(
        f"Robustness over {rr.n_paths} x {rr.n_errors} runs: medians, and certified-region exits",
        [
            "controller",
            *(
                f"median {metric_label(k)}"
                for k in ("ise", "iae", "effort", "tv_v", "tv_omega", "peak_wheel_acceleration")
            ),
            "time outside certified [s]",
            "runs leaving certified [%]",
            "runs starting inside [%]",
            "runs with premises outside bounds [%]",
            "runs leaving error box [%]",
        ],
        rows,
    )


def _map_table(fmap) -> Table:
    rows = []
    with_t1 = any("type1-family" in r for r in fmap.rows)
    for r in fmap.rows:
        iv = r["intervals"]
        row = [
            r["factor"],
            f"[{iv['x_i'][0]:.3g}, {iv['x_i'][1]:.3g}] x [{iv['y_i'][0]:.3g}, {iv['y_i'][1]:.3g}]"
            if "x_i" in iv and "y_i" in iv
            else str(iv),
            "cusp" if r["cusp"] else f"[{r['omega_R'][0]:.4g}, {r['omega_R'][1]:.4g}]",
            "yes" if r["type2"]["feasible"] else f"no ({r['type2']['status']})",
            r["type2"]["best_decay"],
        ]
        if with_t1:
            t1 = r.get("type1-family", {})
            row += [
                "yes" if t1.get("feasible") else f"no ({t1.get('status')})",
                t1.get("best_decay"),
            ]
        rows.append(row)
    header = [
        "factor",
        "start-point box [m]",
        "omega_R range [rad/s]",
        "type-2 feasible",
        "type-2 best decay [1/s]",
    ] + (["type-1 family feasible", "type-1 family best decay [1/s]"] if with_t1 else [])
    return Table(
        "Feasibility map: the start-point box scaled about its centre (required decay rate "
        f"{fmap.required_decay:g} 1/s)",
        header,
        rows,
    )


def _design_paragraph(result: Type2Result) -> str:
    d2, fd = result.design, result.designs
    foot = "; ".join(
        f"{p['name']}: a in [{p['a_min']:.4g}, {p['a_max']:.4g}], b in [{p['b_min']:.4g}, "
        f"{p['b_max']:.4g}]"
        for p in result.model.footprint()
        if not p["type1"]
    )
    rho = d2.ratio.rho if d2.ratio is not None else None
    return (
        f"The family: {result.uncertainty.label}, the rest of the path as the studied one, "
        f"sampled on {result.n_grid} points per parameter; outer bounds refined over the "
        f"continuous box. Footprint of the moving premises: {foot}. Vertex matrices on the outer "
        "bounds (exact for every path of the family); the plant's exact grade on those bounds "
        "lies inside the footprint (proved in fuzzypdc.synthesis.it2 and tested). The "
        "controller blends normalised lower and upper firing strengths with "
        f"m = {fd.weight_m:g}. Certificate: {d2.matching} (imperfect premise matching, Lam and "
        "Narimani 2009; Lam and Seneviratne 2008): Gamma_ij - Y_i < 0 for all i, j and the "
        f"{d2.relaxation} conditions on T_ij = rho_j Gamma_ij + (1 - rho_j) Y_i, valid because "
        "the controller's weights satisfy k_j >= rho_j w_j"
        + (f" with rho_j in [{rho.min():.3f}, {rho.max():.3f}]" if rho is not None else "")
        + f". Status: {d2.status}; {d2.message}"
    )


def _shared_paragraph(result: Type2Result) -> str:
    fd, pole_radius = result.designs, result.pole_radius
    options = fd.options
    return (
        f"All three fuzzy designs use the study's type-1 objective ({options.get('objective')}, "
        f"conditions {options['conditions']}"
        + (f", decay rate {options['decay_rate']:g} 1/s" if "decay_rate" in options else "")
        + ")"
        + (
            f" and the same pole disc |s| <= {pole_radius:g} 1/s for the local loops (without "
            "it the type-2 cost optimum uses e_x gains of several thousand 1/s, which neither "
            "a robot's motors nor RK4 at this step follow); fastest local pole of each design: "
            + ", ".join(f"{n} {v:.3g} 1/s" for n, v in result.fastest_poles.items())
            if pole_radius is not None
            else ""
        )
        + ". Each is solved as stated and, if that answer is not certified, again in the state "
        "scaled by the error box (conditioning only), and checked unscaled with numpy. The nominal "
        "type-1 design is certified only for the nominal path's premise ranges: on the family "
        "its premises leave its bounds, which the region columns count."
    )


def closing_note(rr: RobustnessResult) -> str:
    """The closing statement: does type-2 beat both type-1 designs and the classical one?

    Also the ``robustness.closing_note`` of ``results.json``.
    """
    if "type2" not in rr.controllers:
        return "No certified type-2 design, so the comparison could not be made."
    comp = rr.comparison("type2")
    v = rr.verdict("type2")
    others = [c for c in rr.controllers if c != "type2"]
    parts = []
    for m in STUDY_METRICS:
        med = comp[m]["median"]
        if med["type2"] is None:
            continue
        vals = ", ".join(f"{c} {med[c]:.4g}" for c in others if med[c] is not None)
        parts.append(f"{metric_name(m)}: type2 {med['type2']:.4g} vs {vals}")
    everyone = all(
        all(comp[m].get("target_beats", {}).get(c) for c in others)
        for m in ("ise", "effort", "tv_v", "tv_omega")
        if comp[m]["median"]["type2"] is not None
    )
    head = (
        "Type-2 beats both type-1 designs and the classical controller on this family"
        if everyone
        else "Type-2 does not beat every other controller on this family"
    )
    wins = ", ".join(metric_name(m) for m in v["beats_all_on"]) or "none of the metrics"
    losses = "; ".join(
        f"{metric_name(m)} (behind {', '.join(cs)})" for m, cs in v["does_not_beat"].items() if cs
    )
    paired = []
    for m in ("ise", "effort", "tv_v", "tv_omega", "peak_wheel_acceleration"):
        rates = comp[m].get("paired_win_rate", {})
        txt = ", ".join(f"{100 * r:.0f} % vs {c}" for c, r in rates.items() if r is not None)
        if txt:
            paired.append(f"{metric_name(m)} {txt}")
    return (
        f"{head}: lower median than all of them on {wins}"
        + (f"; not on {losses}" if losses else "")
        + ". Medians: "
        + "; ".join(parts)
        + ". Runs (same path and e0) where type-2 is lower: "
        + "; ".join(paired)
        + "."
    )
