"""Comparison table, ranks, JSON/CSV output, figures and the `fuzzypdc compare` command."""

import argparse
import csv
import io
import json

import numpy as np
import pytest

from fuzzypdc.errors import InvalidInputError
from fuzzypdc.robot.controllers.classical import ClassicalController
from fuzzypdc.robot.controllers.kanayama import KanayamaController
from fuzzypdc.robot.controllers.ramsete import RamseteController
from fuzzypdc.robot.metrics import tracking_metrics
from fuzzypdc.study.compare import (
    RANKED_METRICS,
    TABLE_METRICS,
    _rank,
    compare,
    make_controller,
    run_comparison,
)
from fuzzypdc.study.scenarios import scenario_suite


@pytest.fixture(scope="module")
def small():
    scenarios = scenario_suite(["paper_a", "circle"], n_initial=2)
    ctrls = [ClassicalController(), KanayamaController(), RamseteController(zeta=0.9)]
    return compare(ctrls, scenarios, keep_results=True), scenarios


def test_every_controller_scenario_pair_has_a_row(small):
    res, scenarios = small
    assert len(res.rows) == 3 * 2
    for r in res.rows:
        assert set(r["metrics"]) == set(TABLE_METRICS)
        assert set(r["rank"]) == set(RANKED_METRICS)
        assert r["n_runs"] == 2 and r["finite"]


def test_ranks_are_permutations(small):
    res, scenarios = small
    for sc in scenarios:
        sub = [r for r in res.rows if r["scenario"] == sc.name]
        for m in RANKED_METRICS:
            assert sorted(r["rank"][m] for r in sub) == [1, 2, 3]
            # rank 1 has the smallest mean
            best = min(sub, key=lambda r: r["metrics"][m]["mean"])
            assert best["rank"][m] == 1 or best["metrics"][m]["mean"] == min(
                r["metrics"][m]["mean"] for r in sub if r["rank"][m] == 1
            )


def test_rank_ties_and_non_finite_values():
    assert _rank([3.0, None, 1.0, float("inf"), 1.0]) == [3, 4, 1, 5, 2]


def test_row_statistics_match_tracking_metrics(small):
    res, scenarios = small
    sim = scenarios[0].simulate(KanayamaController())
    m = tracking_metrics(sim)
    row = res.row("kanayama", "paper_a")
    assert row["metrics"]["ise"]["mean"] == pytest.approx(m["ise"].mean(), rel=1e-12)
    assert row["metrics"]["ise"]["std"] == pytest.approx(m["ise"].std(), rel=1e-12)
    assert row["metrics"]["smoothness"]["max"] == pytest.approx(
        (m["tv_v"] + m["tv_omega"]).max(), rel=1e-12
    )


def test_to_dict_round_trips_through_json(small):
    res, _ = small
    d = res.to_dict()
    text = json.dumps(d, allow_nan=False)
    assert json.loads(text) == json.loads(json.dumps(json.loads(text)))
    back = json.loads(text)
    assert back["rows"] == d["rows"]
    assert set(back["mean_rank"]) == {"classical", "kanayama", "ramsete"}
    assert back["controllers"]["ramsete"]["zeta"] == 0.9


def test_csv_has_a_line_per_row(small):
    res, _ = small
    lines = list(csv.reader(io.StringIO(res.to_csv())))
    assert len(lines) == 1 + len(res.rows)
    assert lines[0][:3] == ["controller", "scenario", "finite"]
    assert "rank_ise" in lines[0]
    assert "| paper_a | classical |" in res.to_markdown()


def test_figures_are_built_from_data(small, tmp_path):
    from fuzzypdc.report.plots.compare import metric_bars, metric_panel, trajectories_overlay

    res, _ = small
    fig = metric_bars(res.to_dict(), "ise", path=tmp_path / "ise.png")
    assert (tmp_path / "ise.png").stat().st_size > 0
    assert len(fig.axes[0].patches) == 3 * 2
    metric_panel(res)
    runs = {c: r for (c, s), r in res.trajectories.items() if s == "circle"}
    fig = trajectories_overlay(runs)
    assert len(fig.axes[0].lines) == 1 + 3 + 1


def test_unknown_controller_is_refused():
    with pytest.raises(InvalidInputError, match="unknown name"):
        make_controller("nope")
    with pytest.raises(InvalidInputError, match="unknown name"):
        run_comparison(["nope"], ["paper_a"])


def test_command_writes_json_csv_and_figures(tmp_path, capsys):
    from fuzzypdc.cli.commands import compare as cmd

    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest="command")
    cmd.add_parser(sub)
    args = parser.parse_args(
        [
            "compare",
            "--controllers",
            "classical,ramsete",
            "--scenarios",
            "paper_a",
            "--n-initial",
            "1",
            "--json",
            "--out",
            str(tmp_path),
        ]
    )
    assert args.run(args) == 0
    printed = json.loads(capsys.readouterr().out)
    assert {r["controller"] for r in printed["rows"]} == {"classical", "ramsete"}
    on_disk = json.loads((tmp_path / "comparison.json").read_text())
    assert on_disk["rows"] == printed["rows"]
    assert (tmp_path / "comparison.csv").exists()
    assert (tmp_path / "compare_metrics.svg").exists()
    assert (tmp_path / "compare_trajectories_paper_a.png").exists()


def test_tuned_comparison_reports_defaults_and_tuned(capsys):
    res = run_comparison(["ramsete"], ["paper_a"], tune=True, budget=3, n_initial=1)
    rec = res.tuning["ramsete"]
    assert rec["objective"] <= rec["objective_default"]
    assert set(rec["default_params"]) == {"b", "zeta"}
    assert res.controllers["ramsete"] == {k: rec["params"][k] for k in ("b", "zeta")}
    assert np.isfinite(res.row("ramsete", "paper_a")["metrics"]["ise"]["mean"])
