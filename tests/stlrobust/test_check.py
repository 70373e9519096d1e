"""The checker: names resolved against the signal table, intervals, every diagnostic at once."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

import stlrobust as stl
from stlrobust import ast
from stlrobust.dialects.lawbreaker.signals import LAWBREAKER_CONSTANTS, LAWBREAKER_SIGNALS
from stlrobust.signals import SignalInfo, SignalTable

# The 49 variables LawBreaker's monitor declares on its example trace (monitor.py, the rtamt
# column of the signal table), written out here independently of stlrobust.signals.
LAWBREAKER_RTAMT_VARIABLES = {
    "speed", "acc", "brake", "gear", "engineOn", "highBeamOn", "lowBeamOn", "hornOn", "turnSignal",
    "fogLightOn", "warningflashOn", "manualIntervention", "direction", "isLaneChanging", "isOverTaking",
    "isTurningAround", "currentLanenumber", "currentLanedirection", "speedLimitlowerLimit",
    "speedLimitupperLimit", "crosswalkAhead", "junctionAhead", "stopSignAhead", "stoplineAhead",
    "signalAhead", "honkingAllowed", "streetLightOn", "specialLocationAheadlocation",
    "specialLocationAheadtype", "trafficLightAheadcolor", "trafficLightAheadblink",
    "trafficLightAheadArrowDirectioncolor", "trafficLightAheadArrowDirectionblink", "PriorityNPCAhead",
    "PriorityPedsAhead", "isTrafficJam", "NPCAheadAhead", "NPCAheadspeed", "NearestNPCAhead",
    "NearestNPCspeed", "NPCOppositeAhead", "NPCOppositespeed", "rain", "fog", "sunny", "wetness", "snow",
    "visibility", "Time",
}


def test_table_holds_lawbreakers_49_signals_plus_dest() -> None:
    assert len(LAWBREAKER_RTAMT_VARIABLES) == 49
    monitor_names = {info.monitor_name for info in LAWBREAKER_SIGNALS.values()}
    assert monitor_names == LAWBREAKER_RTAMT_VARIABLES | {"dest"}
    assert LAWBREAKER_SIGNALS["speed"].unit == "km/h"
    assert LAWBREAKER_SIGNALS["NPCAhead.speed"].unit == "m/s"  # mixed units, as LawBreaker's TracePreprocess.py
    assert LAWBREAKER_SIGNALS["stoplineAhead"].default == 200.0
    assert LAWBREAKER_SIGNALS["NearestNPC"].default == 1000.0
    assert LAWBREAKER_SIGNALS["trafficLightAhead.color"].default == LAWBREAKER_CONSTANTS["green"]
    distance_apis = {n for n, i in LAWBREAKER_SIGNALS.items() if i.distance_api}
    assert distance_apis == {
        "crosswalkAhead", "junctionAhead", "stopSignAhead", "stoplineAhead", "specialLocationAhead",
        "NPCAhead", "NearestNPC", "NPCOpposite", "dest",
    }


def test_unknown_signal_gets_a_did_you_mean() -> None:
    with pytest.raises(stl.StlCheckError) as info:
        stl.compile("trace |= G(sped < 60);")
    (d,) = info.value.diagnostics
    assert d.message == "unknown signal 'sped'" and d.hint == "did you mean 'speed'?"
    assert (d.span.line, d.span.column) == (1, 12)


def test_rtamt_spelling_suggests_the_spec_name() -> None:
    with pytest.raises(stl.StlCheckError) as info:
        stl.compile("trace |= G(trafficLightAheadcolor == 1);")
    assert info.value.diagnostics[0].hint == "did you mean 'trafficLightAhead.color'?"


def test_every_diagnostic_is_reported_at_once_in_source_order() -> None:
    text = "a = G[3,1](speed > 1);\nb = F[0, 2](spede > 1) & isLaneChangin & speed;\ntrace |= a & b & currentLane.number(2);"
    with pytest.raises(stl.StlCheckError) as info:
        stl.compile(text)
    codes = [d.code for d in info.value.diagnostics]
    assert codes == ["interval-order", "unknown-signal", "unknown-signal", "not-boolean", "not-distance"]
    lines = [d.span.line for d in info.value.diagnostics]
    assert lines == [1, 2, 2, 2, 3]
    data = info.value.to_dict()
    assert data["error"] == "StlCheckError" and len(data["diagnostics"]) == 5


@pytest.mark.parametrize(
    ("interval", "code"),
    [
        (ast.Interval(3, 1), "interval-order"),
        (ast.Interval(math.nan, 1), "interval-nan"),
        (ast.Interval(0, math.nan), "interval-nan"),
        (ast.Interval(-3, -1), "interval-negative"),
        (ast.Interval(math.inf, math.inf), "interval-lower-inf"),
    ],
)
def test_ill_formed_intervals(interval: ast.Interval, code: str) -> None:
    formula = ast.Eventually(ast.Compare(">", ast.Signal("x"), ast.Const(0.0)), interval)
    with pytest.raises(stl.StlCheckError) as info:
        stl.compile(formula)
    assert [d.code for d in info.value.diagnostics] == [code]


def test_negative_lower_bound_is_a_warning() -> None:
    spec = stl.compile("trace |= F[-1,2](hornOn);")
    (w,) = spec.options["warnings"]
    assert w.severity == "warning" and w.code == "interval-negative-lower"


def test_nan_constant_and_negative_radius() -> None:
    with pytest.raises(stl.StlCheckError, match="NaN"):
        stl.compile(ast.Compare("<", ast.Signal("x"), ast.Const(math.nan)))
    with pytest.raises(stl.StlCheckError, match="metres"):
        stl.compile("trace |= G(~NPCAhead(0 - 1));")


def test_definitions_may_not_shadow_signals() -> None:
    with pytest.raises(stl.StlCheckError, match="shadows the signal"):
        stl.compile("speed = 5; trace |= G(acc < speed);")


def test_users_extend_the_table() -> None:
    text = "trace |= G(gap_m > 2 & ~braking & ~obstacle(5));"
    with pytest.raises(stl.StlCheckError):
        stl.compile(text)
    table = LAWBREAKER_SIGNALS.extend(
        SignalInfo("gap_m", "number", "m"),
        SignalInfo("braking", "bool"),
        SignalInfo("obstacle", "number", "m", distance_api=True),
    )
    spec = stl.compile(text, signals=table)
    assert spec.signals == {"gap_m", "braking", "obstacle"}
    assert len(table) == len(LAWBREAKER_SIGNALS) + 3 and "gap_m" not in LAWBREAKER_SIGNALS


def test_plain_formulas_resolve_names_only_when_a_table_is_given() -> None:
    assert stl.compile("always (gap > 2)").signals == {"gap"}
    with pytest.raises(stl.StlCheckError, match="unknown signal 'gap'"):
        stl.compile("always (gap > 2)", signals=["dist"])
    assert stl.compile("always (gap > 2 and stopped)", signals={"gap": "number", "stopped": "bool"}).signals == {
        "gap",
        "stopped",
    }
    with pytest.raises(stl.StlCheckError, match="not a boolean"):
        stl.compile("always (gap)", signals={"gap": "number"})


def test_signal_info_validates() -> None:
    with pytest.raises(ValueError):
        SignalInfo("x", "float")  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        SignalInfo("x", default=math.nan)
    with pytest.raises(TypeError):
        SignalTable(["speed"])  # type: ignore[list-item]


def test_check_errors_are_value_errors_and_stl_errors() -> None:
    with pytest.raises(ValueError):
        stl.compile("trace |= G(nothing_like_this > 1);")
    assert issubclass(stl.StlCheckError, stl.StlError)


# ------------------------------------------------------------------------- stlrobust check

EXAMPLE = Path(stl.__file__).parent / "examples" / "traffic_laws.txt"


def _cli(*args: str) -> "object":
    from typer.testing import CliRunner

    from stlrobust.cli import app

    return CliRunner().invoke(app, ["check", *args])


def test_cli_check_prints_each_law_in_canonical_form() -> None:
    result = _cli(str(EXAMPLE))
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert lines[0] == f"{EXAMPLE}: ok (5 laws)"
    spec = stl.compile(EXAMPLE)
    assert lines[1:] == [f"  {name}: {law}" for name, law in spec.laws.items()]
    assert "  no_collision: always (not (NearestNPC <= 0.1))" in lines


def test_cli_check_reports_diagnostics_and_fails(tmp_path: Path) -> None:
    bad = tmp_path / "bad.txt"
    bad.write_text("trace |= G(sped < 1) & F[2,1](isLaneChanging);\n", encoding="utf-8")
    result = _cli(str(EXAMPLE), str(bad))
    assert result.exit_code == 1
    assert f"{bad}:1:12: error: unknown signal 'sped'" in result.output
    assert "hint: did you mean 'speed'?" in result.output
    assert "the interval [2, 1] is empty" in result.output


def test_cli_check_json(tmp_path: Path) -> None:
    bad = tmp_path / "bad.txt"
    bad.write_text("trace |= G(speed < );\n", encoding="utf-8")
    result = _cli("--json", str(EXAMPLE), str(bad))
    assert result.exit_code == 1
    data = json.loads(result.stdout)
    good, broken = data["files"]
    assert data["ok"] is False and good["ok"] is True and list(good["laws"])[-1] == "no_collision"
    assert broken["error"] == "StlSyntaxError" and broken["diagnostics"][0]["span"]["line"] == 1


def test_cli_check_plain_formula_file_and_missing_file(tmp_path: Path) -> None:
    plain = tmp_path / "phi.stl"
    plain.write_text("always (gap > 2 -> eventually[0, 5] (speed < 1))\n", encoding="utf-8")
    result = _cli(str(plain))
    assert result.exit_code == 0 and "formula: always (gap > 2 implies eventually[0, 5] (speed < 1))" in result.stdout
    result = _cli(str(tmp_path / "missing.txt"))
    assert result.exit_code == 1 and "cannot read the spec" in result.output


def test_docs_list_every_signal_of_the_table(repo_root: Path) -> None:
    doc = (repo_root / "docs" / "stlrobust.md").read_text(encoding="utf-8")
    for name, info in LAWBREAKER_SIGNALS.items():
        assert f"| `{name}`" in doc and f"`{info.monitor_name}`" in doc, name


def test_cli_check_prints_other_forms() -> None:
    result = _cli("--form", "rtamt", str(EXAMPLE))
    assert result.exit_code == 0 and "  no_collision: (always (not (NearestNPCAhead<=0.1)))" in result.stdout
    result = _cli("--form", "lawbreaker", str(EXAMPLE))
    assert result.exit_code == 0 and "  no_collision: G(~(NearestNPC <= 0.1))" in result.stdout
    assert _cli("--form", "latex", str(EXAMPLE)).exit_code == 2


def test_misspelt_law_name_suggests_the_definition() -> None:
    with pytest.raises(stl.StlCheckError) as info:
        stl.compile("law44 = G(speed < 60);\nlaw45 = G(speed > 0);\ntrace |= law44 & law4S;")
    (d,) = info.value.diagnostics
    assert d.message == "unknown signal 'law4S'" and d.hint == "did you mean the definition 'law45'?"
