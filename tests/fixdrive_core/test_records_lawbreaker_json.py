"""LawBreaker JSON records -> scenes -> LawBreaker's 49 signals (+ dest).

The reference below recomputes every signal straight from the JSON, following
LawBreaker's TracePreprocess.py / monitor.py as docs/records.md §4 describes
them, so the scene model and the converter are checked end to end against the definition.
"""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest

from fixdrive_core.records import RecordError
from fixdrive_core.records.lawbreaker_json import from_lawbreaker_dict, parse_lawbreaker_json, read_lawbreaker_json
from fixdrive_core.records.signals import LAWBREAKER_SIGNAL_NAMES, RTAMT_NAMES, SIGNAL_NAMES, to_trace


@pytest.fixture(scope="module")
def example_path(shared_reference):
    return shared_reference / "lawbreaker" / "example_trace" / "test.json"


@pytest.fixture(scope="module")
def example(example_path):
    return json.loads(example_path.read_text())


def lawbreaker_reference(data: dict) -> tuple[list[float], dict[str, list[float]]]:
    """LawBreaker's signals from the raw record, by rtamt variable name (docs/records.md §4)."""
    states = data["trace"]
    t0 = states[0]["timestamp"]
    time = [(s["timestamp"] - t0) / 10 for s in states]
    b = lambda v: 1 if v else 0  # noqa: E731 - append_boolean_value
    out: dict[str, list[float]] = {k: [] for k in RTAMT_NAMES.values()}
    for s in states:
        ego, ch, truth, tl = s["ego"], s["ego"]["Chasis"], s["truth"], s["traffic_lights"]
        row = {
            "highBeamOn": b(ch["highBeamOn"]), "lowBeamOn": b(ch["lowBeamOn"]), "turnSignal": b(ch["turnSignal"]),
            "fogLightOn": 0, "hornOn": b(ch["hornOn"]), "warningflashOn": 0, "gear": ch["gear"],
            "engineOn": b(ch["engineOn"]), "direction": ego["planning_of_turn"],
            "manualIntervention": 1 if ch["error_code"] in (3, "3") else 0,
            "speed": 3.6 * ch["speed"],
            "acc": math.sqrt(sum(v * v for v in ego["pose"]["linearAcceleration"].values())),
            "brake": ch["brake"], "isLaneChanging": b(ego["isLaneChanging"]), "isOverTaking": b(ego["isOverTaking"]),
            "isTurningAround": b(ego["isTurningAround"]), "currentLanenumber": ego["currentLane"]["number"],
            "currentLanedirection": 0, "speedLimitlowerLimit": 0, "speedLimitupperLimit": 1000,
            "honkingAllowed": 1, "crosswalkAhead": ego["crosswalkAhead"], "junctionAhead": ego["junctionAhead"],
            "stopSignAhead": ego["stopSignAhead"], "signalAhead": 0 if tl == {} else b(tl["containLights"]),
            "stoplineAhead": ego["stoplineAhead"], "streetLightOn": 0, "specialLocationAheadlocation": 0,
            "specialLocationAheadtype": 0,
            "trafficLightAheadcolor": tl["trafficLightList"][0]["color"] if tl.get("containLights") else 3,
            "trafficLightAheadblink": b(tl["trafficLightList"][0]["blink"]) if tl.get("containLights") else 0,
            "PriorityNPCAhead": b(ego["PriorityNPCAhead"]), "PriorityPedsAhead": b(ego["PriorityPedsAhead"]),
            "isTrafficJam": b(ego["isTrafficJam"]),
            "rain": data["weather"]["rain"], "sunny": data["weather"]["sunny"], "wetness": data["weather"]["wetness"],
            "fog": data["weather"]["fog"], "trafficLightAheadArrowDirectioncolor": 3,
            "trafficLightAheadArrowDirectionblink": 0, "snow": 0, "visibility": 100,
            "Time": int(data["time"]["hour"]) + int(data["time"]["minute"]) / 60,
        }
        for role in ("NPCAhead", "NearestNPC", "NPCOpposite"):
            name = truth[role]
            match = [o for o in truth["obsList"] if o["name"] == name]
            row[f"{role}Ahead"] = match[-1]["distToEgo"] if name is not None else 1000
            row[f"{role}speed"] = match[-1]["speed"] if name is not None else 0
        for k, v in row.items():
            out[k].append(float(v))
    return time, out


def test_example_record_gives_lawbreakers_49_signals(example, example_path):
    record = read_lawbreaker_json(example_path)
    assert len(record) == 68
    trace = to_trace(record, profile="lawbreaker")
    time, ref = lawbreaker_reference(example)
    assert trace.time_unit == "lb"
    np.testing.assert_array_equal(trace.time, time)
    assert len(LAWBREAKER_SIGNAL_NAMES) == 49 and SIGNAL_NAMES[-1] == "dest"
    assert trace.names == SIGNAL_NAMES
    for canonical, rtamt_name in RTAMT_NAMES.items():
        np.testing.assert_array_equal(trace[canonical], ref[rtamt_name], err_msg=canonical)


def test_example_record_facts(example_path):
    trace = to_trace(read_lawbreaker_json(example_path), profile="lawbreaker")
    # LawBreaker's example trace: time runs 0 ... 35.7; the light turns yellow a few metres before the line
    assert trace.time[-1] == pytest.approx(35.7)
    first_yellow = int(np.flatnonzero(trace["trafficLightAhead.color"] == 2)[0])
    assert 0 < trace["stoplineAhead"][first_yellow] < 3.5
    assert trace["speed"][first_yellow] > 30
    # the no-collision distance LawBreaker reports
    assert trace["NearestNPC"].min() == pytest.approx(28.82561805418092)


def test_scene_time_is_seconds_from_the_chassis_clock(example_path):
    record = read_lawbreaker_json(example_path)
    # the chassis clock runs 17:51:05 -> 17:51:34 over the record (the example trace)
    assert record.scenes[0].time_s == 0.0
    assert record.scenes[-1].time_s == pytest.approx(29.0)
    assert [s.sequence_num for s in record.scenes[:2]] == [306419, 306421]
    trace = to_trace(record, profile="corrected")
    assert trace.time_unit == "s" and trace.time[-1] == pytest.approx(29.0)


def test_corrected_profile_fixes_the_quirks(example):
    data = copy.deepcopy(example)
    s = data["trace"][5]
    s["ego"]["Chasis"]["turnSignal"] = 2
    s["ego"]["currentLane"]["turn"] = 5
    lb = to_trace(from_lawbreaker_dict(data), profile="lawbreaker")
    fixed = to_trace(from_lawbreaker_dict(data), profile="corrected")
    assert lb["turnSignal"][5] == 1 and fixed["turnSignal"][5] == 2
    assert lb["currentLane.direction"][5] == 0 and fixed["currentLane.direction"][5] == 5
    # state 0 has no light and nothing within 200 m: sentinels vs. honest values
    assert lb["trafficLightAhead.color"][0] == 3 and fixed["trafficLightAhead.color"][0] == 0
    assert lb["crosswalkAhead"][0] == 200 and fixed["crosswalkAhead"][0] == math.inf
    assert lb["NearestNPC"][0] == 1000 and fixed["NearestNPC"][0] == math.inf
    assert lb["speedLimit.upperLimit"][0] == 1000 and fixed["speedLimit.upperLimit"][0] == math.inf
    # what both agree on
    np.testing.assert_array_equal(lb["speed"], fixed["speed"])
    np.testing.assert_array_equal(lb["NPCAhead.speed"], fixed["NPCAhead.speed"])


def test_nearest_npc_from_geometry_matches_the_bridge(example_path):
    """Without the bridge's role names the converter finds NearestNPC from the agents."""
    import dataclasses

    record = read_lawbreaker_json(example_path)
    stripped = [
        dataclasses.replace(s, extras=tuple((k, v) for k, v in s.extras if not k.startswith("NearestNPC")))
        for s in record.scenes
    ]
    a = to_trace(record, profile="lawbreaker")
    b = to_trace(stripped, profile="lawbreaker")
    np.testing.assert_array_equal(a["NearestNPC"], b["NearestNPC"])
    np.testing.assert_array_equal(a["NearestNPC.speed"], b["NearestNPC.speed"])


# ------------------------------------------------------------------------ bad input
def test_truncated_json_names_line_and_column(example_path):
    text = example_path.read_text()
    with pytest.raises(RecordError) as err:
        parse_lawbreaker_json(text[: len(text) // 2], source="cut.json")
    assert err.value.line is not None and err.value.column is not None
    assert "truncated" in str(err.value) and str(err.value).startswith("cut.json:")


@pytest.mark.parametrize(
    ("path", "expected"),
    [
        (("trace", 3, "ego", "Chasis", "speed"), "trace[3].ego.Chasis.speed"),
        (("trace", 7, "truth", "obsList"), "trace[7].truth.obsList"),
        (("trace", 0, "ego", "pose", "heading"), "trace[0].ego.pose.heading"),
        (("weather",), "$.weather"),
    ],
)
def test_missing_field_is_named_by_its_json_path(example, path, expected):
    data = copy.deepcopy(example)
    node = data
    for key in path[:-1]:
        node = node[key]
    del node[path[-1]]
    with pytest.raises(RecordError) as err:
        from_lawbreaker_dict(data)
    assert err.value.path == expected
    assert "missing" in err.value.message


def test_ill_typed_field_is_named(example):
    data = copy.deepcopy(example)
    data["trace"][2]["ego"]["Chasis"]["gear"] = "drive"
    with pytest.raises(RecordError, match="integer code") as err:
        from_lawbreaker_dict(data)
    assert err.value.path == "trace[2].ego.Chasis.gear"


def test_role_naming_an_unknown_agent_is_an_error(example):
    data = copy.deepcopy(example)
    data["trace"][45]["truth"]["NPCAhead"] = "npc9"
    with pytest.raises(RecordError, match="npc9") as err:
        from_lawbreaker_dict(data)
    assert err.value.path == "trace[45].truth.NPCAhead"


def test_out_of_order_stamps_are_an_error_or_sorted_on_request(example):
    data = copy.deepcopy(example)
    data["trace"][10], data["trace"][11] = data["trace"][11], data["trace"][10]
    with pytest.raises(RecordError, match="before") as err:
        from_lawbreaker_dict(data)
    assert err.value.path == "trace[11].timestamp"
    record = from_lawbreaker_dict(data, reorder=True)
    assert "reordered" in record.meta.warnings[0]
    assert to_trace(record, profile="lawbreaker") == to_trace(from_lawbreaker_dict(example), profile="lawbreaker")


def test_repeated_stamp_keeps_the_later_state_and_warns(example):
    data = copy.deepcopy(example)
    dup = copy.deepcopy(data["trace"][20])
    dup["ego"]["Chasis"]["speed"] = 1.0
    data["trace"].insert(21, dup)
    with pytest.raises(RecordError, match="repeats"):
        from_lawbreaker_dict(data)
    record = from_lawbreaker_dict(data, reorder=True)
    assert len(record) == 68 and any("dropped" in w for w in record.meta.warnings)
    assert record.scenes[20].ego.speed_mps == 1.0


def test_record_without_ego_states(example):
    data = copy.deepcopy(example)
    data["trace"] = []
    with pytest.raises(RecordError, match="no states"):
        from_lawbreaker_dict(data)
    del data["trace"][:]
    data["trace"] = [{"timestamp": 1, "truth": {}, "traffic_lights": {}}]
    with pytest.raises(RecordError) as err:
        from_lawbreaker_dict(data)
    assert err.value.path == "trace[0].ego"


def test_not_an_object():
    with pytest.raises(RecordError, match="record object"):
        parse_lawbreaker_json("[1, 2]")
    with pytest.raises(RecordError, match="cannot read"):
        read_lawbreaker_json("/nonexistent/record.json")


@pytest.mark.parametrize(
    ("edit", "path", "message"),
    [
        (lambda s: s["truth"]["obsList"][0].update(speed="fast"), "trace[42].truth.obsList[0].speed", "number"),
        (lambda s: s["truth"]["obsList"][1].pop("name"), "trace[42].truth.obsList[1].name", "name"),
        (lambda s: s["traffic_lights"].update(trafficLightList=[]), "trace[42].traffic_lights.trafficLightList", "empty"),
        (lambda s: s["traffic_lights"]["trafficLightList"][0].update(color=9), "trace[42].traffic_lights.trafficLightList[0].color", "0..4"),
        (lambda s: s["ego"]["Chasis"].update(speed=float("nan")), "trace[42].ego.Chasis.speed", "number"),
        (lambda s: s["ego"]["currentLane"].update(number=2.5), "trace[42].ego.currentLane.number", "whole"),
        (lambda s: s["ego"].update(isLaneChanging="yes"), "trace[42].ego.isLaneChanging", "true/false"),
    ],
)
def test_bad_values_inside_a_state_are_named(example, edit, path, message):
    data = copy.deepcopy(example)
    edit(data["trace"][42])
    with pytest.raises(RecordError, match=message) as err:
        from_lawbreaker_dict(data)
    assert err.value.path == path


def test_hostile_nesting_is_a_clear_error(tmp_path):
    from fixdrive_core.records.format import loads_record
    from fixdrive_core.records.roadmap import load_road_map

    deep = "[" * 200_000 + "]" * 200_000
    with pytest.raises(RecordError, match="nested too deeply"):
        parse_lawbreaker_json(deep)
    with pytest.raises(RecordError, match="nested too deeply"):
        loads_record(deep)
    (tmp_path / "m.json").write_text(deep)
    with pytest.raises(RecordError, match="nested too deeply"):
        load_road_map(tmp_path / "m.json")
