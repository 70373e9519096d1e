"""The benchmark (RQ1–RQ3 on one command) and the two commands, on a bounded sample; the full run is slow."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

import mudrive
from fixdrive_core.benchmark import combine_programs, run_benchmark
from fixdrive_core.cli import app
from repair_helpers import REGRESSION_SAMPLE, small_config


def test_a_two_scenario_sample_is_repaired_and_reported():
    from fixdrive_core.config import SearchConfig

    cfg = small_config(candidates=2, seeds=2, render=False, regression_scenarios=REGRESSION_SAMPLE[:2], search=SearchConfig(budget_runs=40, confirm_seeds=2))
    result = run_benchmark(config=cfg, scenarios=["S5", "S8"])
    data = result.to_dict()
    assert [r["paper_id"] for r in data["rows"]] == ["S5", "S8"]
    for row in data["rows"]:
        assert row["repaired"] and row["pass_rate"] >= 0.95 and row["regressions"] == []
        assert row["baseline_pass_rate"] == 0.0 and row["candidates_tried"] > 0 and row["simulator_runs"] > 0
        assert mudrive.parse(row["program"])
    suite = data["all_repairs_on_the_normal_suite"]
    assert suite["ok"] and suite["scenarios"] == list(REGRESSION_SAMPLE[:2])
    table = result.table()
    assert "| S5 |" in table and "| S8 |" in table and "2 of 2 repaired" in table
    json.dumps(data, allow_nan=False)


def test_combined_programs_keep_every_rule_under_its_label():
    text = combine_programs([("S5", 'rule "a" trigger always then borrow_lane end'), ("S6", 'rule "a" trigger always then max_plan_speed(28) end')])
    program = mudrive.parse(text)
    assert [r.name for r in program.rules] == ["S5: a", "S6: a"]
    mudrive.check(program)


def test_fixdrive_repair_writes_the_report_and_says_where(tmp_path):
    out = tmp_path / "report"
    args = ["repair", "S5", "--seeds", "2", "-n", "2", "--search-budget", "40", "--workers", "1",
            "--regression-scenario", REGRESSION_SAMPLE[0], "-o", str(out), "--quiet"]
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    assert f"report: {out / 'report.html'}" in res.output
    assert (out / "report.json").is_file() and (out / "repair.mud").is_file()
    assert "Pass 100%" in res.output


def test_fixdrive_repair_reports_bad_input_without_a_traceback(tmp_path):
    res = CliRunner().invoke(app, ["repair", "no_such_scenario", "-o", str(tmp_path)])
    assert res.exit_code == 1 and "unknown scenario" in res.output and "Traceback" not in res.output
    res = CliRunner().invoke(app, ["repair", "S5", "--seeds", "0", "-o", str(tmp_path)])
    assert res.exit_code == 1 and "seeds" in res.output and "Traceback" not in res.output


def test_fixdrive_benchmark_prints_the_table_and_writes_json(tmp_path):
    out = tmp_path / "bench.json"
    args = ["benchmark", "--scenario", "S8", "--seeds", "2", "-n", "2", "--search-budget", "30", "--workers", "1",
            "--regression-scenario", REGRESSION_SAMPLE[0], "--json", str(out), "--quiet"]
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    assert "| S8 |" in res.output and "1 of 1 repaired" in res.output
    data = json.loads(out.read_text())
    assert data["rows"][0]["scenario"] == "s8_stuck_behind_stationary" and data["repaired"] == 1


@pytest.mark.slow
def test_the_full_benchmark_repairs_all_eight_without_regressions():
    from fixdrive_core.config import PipelineConfig

    result = run_benchmark(config=PipelineConfig(candidates=5, workers=2, render=False))
    for row in result.rows:
        assert row.repaired and row.pass_rate >= 0.95 and not row.regressions, row
    assert result.repaired == 8 and result.suite is not None and result.suite.ok, result.suite.regressions
