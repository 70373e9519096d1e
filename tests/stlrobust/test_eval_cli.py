"""``stlrobust eval`` and the per-law results on the shipped yellow-light example."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import stlrobust as stl
from stlrobust.cli import app

EXAMPLES = Path(stl.__file__).parent / "examples"
SPEC = EXAMPLES / "traffic_laws.txt"
TRACE = EXAMPLES / "yellow_light.csv"


@pytest.fixture(scope="module")
def yellow():
    return stl.compile(SPEC), stl.Trace.read(TRACE)


def _first_yellow_in_the_stop_band(trace) -> int:
    # the premise of the yellow rule: yellow, 0.5 < stop line <= 3.5 m, on a lane
    color, line, lane = trace["trafficLightAhead.color"], trace["stoplineAhead"], trace["currentLane.number"]
    hits = np.flatnonzero((color == 2) & (line > 0.5) & (line <= 3.5) & (lane > 0))
    return int(hits[0])


def test_the_example_trace_has_every_lawbreaker_signal(yellow):
    _, trace = yellow
    assert set(stl.LAWBREAKER_SIGNALS) <= set(trace.names)


def test_law38_sub2_2_is_the_broken_rule_at_the_yellow_sample(yellow):
    spec, trace = yellow
    report = spec.law_results(trace, (0.0, 15.0))
    k = _first_yellow_in_the_stop_band(trace)
    law38 = report.law("law38")
    assert law38.robustness == 0.0 and law38.violated
    assert law38.moment(0.0).k == k and law38.moment(0.0).rule == "law38_sub2_2"
    assert law38.moment(0.0).time == trace.time[k]
    assert report.overall.moment(0.0).rule == "law38 / law38_sub2_2"
    assert [law.name for law in report.laws if law.violated] == ["law38"]
    near = law38.moment(15.0).k
    assert near is not None and near <= k


def test_eval_prints_laws_and_moments():
    result = CliRunner().invoke(app, ["eval", str(SPEC), str(TRACE), "--prefix", "--delta", "0", "--delta", "15"])
    assert result.exit_code == 0, result.output
    assert "overall: ρ = 0  VIOLATED" in result.output
    assert "in law38 / law38_sub2_2" in result.output
    assert "law38_sub2_2: ρ = 0  VIOLATED" in result.output


def test_eval_json_and_fail_on_violation():
    result = CliRunner().invoke(app, ["eval", str(SPEC), str(TRACE), "--prefix", "--json", "--fail-on-violation"])
    assert result.exit_code == 1
    data = json.loads(result.output)
    assert data["overall"]["violated"] is True
    assert data["overall"]["moments"][0]["rule"] == "law38 / law38_sub2_2"


def test_eval_reports_bad_files_clearly(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("time,speed\n0,1\n1,fast\n")
    result = CliRunner().invoke(app, ["eval", str(SPEC), str(bad)])
    assert result.exit_code == 2
    assert "bad.csv:3: column 'speed' holds 'fast', expected a number" in result.output
    missing = tmp_path / "few.csv"
    missing.write_text("time,speed\n0,1\n1,2\n")
    result = CliRunner().invoke(app, ["eval", str(SPEC), str(missing)])
    assert result.exit_code == 2 and "lacks signal" in result.output
    result = CliRunner().invoke(app, ["eval", str(SPEC), str(tmp_path / "none.csv")])
    assert result.exit_code == 2 and "no such trace file" in result.output
    result = CliRunner().invoke(app, ["eval", str(SPEC), str(TRACE), "--prefix", "--mode", "dense"])
    assert result.exit_code == 2 and "unknown mode" in result.output


def test_the_example_trace_keeps_lawbreakers_time_unit(yellow):
    # the example is in LawBreaker's unit (sequence/10, about 0.8 s), not seconds
    _, trace = yellow
    assert trace.time_unit == "lb"
    result = CliRunner().invoke(app, ["eval", str(SPEC), str(TRACE), "--prefix"])
    assert f"t = 0 .. {trace.time[-1]:g} lb)" in result.output
    k = _first_yellow_in_the_stop_band(trace)
    assert f"k = {k}, t = {trace.time[k]:g} lb in law38" in result.output


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_a_trace_file_carries_its_time_unit(tmp_path, suffix):
    if suffix == ".parquet":
        pytest.importorskip("pyarrow", reason="the parquet extra is not installed")
    path = tmp_path / f"t{suffix}"
    written = stl.Trace([0.0, 0.5, 1.5], {"speed": [1.0, 2.0, 3.0]}, time_unit="lb")
    (written.to_csv if suffix == ".csv" else written.to_parquet)(path)
    back = stl.Trace.read(path)
    assert back == written and back.time_unit == "lb"
    assert stl.Trace.read(path, time_unit="lb").time_unit == "lb"
    with pytest.raises(stl.TraceError, match=r"the time column 'time\[lb\]' says the unit is 'lb', not 's'"):
        stl.Trace.read(path, time_unit="s")
    seconds = tmp_path / f"s{suffix}"
    stl.Trace([0.0, 1.0], {"speed": [1.0, 2.0]}).to_csv(seconds.with_suffix(".csv"))
    assert seconds.with_suffix(".csv").read_text().splitlines()[0] == "time,speed"  # seconds: the plain header
    assert stl.Trace.read(seconds.with_suffix(".csv")).time_unit == "s"
    assert stl.Trace.read(seconds.with_suffix(".csv"), time_unit="lb").time_unit == "lb"  # a plain header takes the caller's
