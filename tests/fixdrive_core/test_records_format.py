"""The project's record format: save/load round trips and clear errors."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fixdrive_core.records import RecordError
from fixdrive_core.records.format import dumps_record, load_record, loads_record, save_record
from fixdrive_core.records.lawbreaker_json import read_lawbreaker_json
from fixdrive_core.scene import (
    Agent,
    AgentType,
    Box,
    Ego,
    LightColor,
    PlannedTurn,
    Record,
    RecordMeta,
    RoadContext,
    Scene,
    TrafficLightState,
    TurnSignal,
    Weather,
)

finite = st.floats(-1e6, 1e6, allow_nan=False)
distance = st.one_of(st.none(), st.floats(0, 500), st.just(math.inf))
boxes = st.builds(Box, finite, finite, st.floats(-4, 4), st.floats(0.5, 20), st.floats(0.5, 5))
egos = st.builds(
    Ego,
    box=boxes,
    speed_mps=st.floats(0, 60),
    gear=st.integers(0, 6),
    turn_signal=st.sampled_from(TurnSignal),
    planned_turn=st.sampled_from(PlannedTurn),
    high_beam=st.booleans(),
    lane_id=st.one_of(st.none(), st.text(max_size=8)),
)
agents = st.builds(
    Agent,
    id=st.text(min_size=1, max_size=6),
    type=st.sampled_from(AgentType),
    box=boxes,
    speed_mps=st.floats(0, 40),
    predicted_path=st.lists(st.tuples(finite, finite), max_size=3).map(tuple),
    distance_to_ego_m=distance,
)
roads = st.builds(
    RoadContext,
    junction_ahead_m=distance,
    stop_line_ahead_m=distance,
    in_junction=st.one_of(st.none(), st.booleans()),
    lane_number=st.one_of(st.none(), st.integers(0, 6)),
)
lights = st.builds(TrafficLightState, id=st.text(max_size=5), color=st.sampled_from(LightColor), blink=st.booleans())


@st.composite
def records(draw):
    n = draw(st.integers(1, 5))
    times = sorted(draw(st.sets(st.floats(0, 1e4, allow_nan=False), min_size=n, max_size=n)))
    scenes = tuple(
        Scene(
            time_s=t,
            ego=draw(egos),
            agents=tuple(draw(st.lists(agents, max_size=3))),
            traffic_lights=tuple(draw(st.lists(lights, max_size=2))),
            road=draw(roads),
            weather=draw(st.builds(Weather, rain=st.floats(0, 1), visibility_m=st.floats(0, 1e3))),
            extras=tuple(draw(st.lists(st.tuples(st.text(min_size=1, max_size=5), finite), max_size=3))),
            sequence_num=draw(st.one_of(st.none(), st.integers(0, 10**9))),
        )
        for t in times
    )
    meta = RecordMeta(source="test", warnings=tuple(draw(st.lists(st.text(max_size=10), max_size=2))))
    return Record(scenes=scenes, meta=meta)


@given(records())
def test_text_round_trip(record):
    assert loads_record(dumps_record(record)) == record


def test_file_round_trips_of_the_example_record(shared_reference, tmp_path):
    record = read_lawbreaker_json(shared_reference / "lawbreaker" / "example_trace" / "test.json")
    for name in ("r.jsonl", "r.jsonl.gz", "r.parquet"):
        save_record(record, tmp_path / name)
        assert load_record(tmp_path / name) == record, name
    assert load_record(tmp_path / "r.jsonl") == record
    # one header line plus one line per scene; infinity is spelled as a string
    lines = (tmp_path / "r.jsonl").read_text().splitlines()
    assert len(lines) == 69 and json.loads(lines[0])["format"] == "fixdrive-record"
    assert '"inf"' in lines[1]


def _text(record: Record) -> list[str]:
    return dumps_record(record).splitlines()


SIMPLE = Record(scenes=(Scene(0.0, Ego(Box(0, 0, 0, 4.7, 2.06), 1.0)), Scene(0.1, Ego(Box(1, 0, 0, 4.7, 2.06), 2.0))))


def test_unknown_field_is_named():
    lines = _text(SIMPLE)
    obj = json.loads(lines[2])
    obj["ego"]["sped_mps"] = 3
    lines[2] = json.dumps(obj)
    with pytest.raises(RecordError, match="unknown field") as err:
        loads_record("\n".join(lines), source="r.jsonl")
    assert err.value.line == 3 and err.value.path == "scenes[1].ego.sped_mps"


def test_wrong_type_and_missing_field_are_named():
    lines = _text(SIMPLE)
    obj = json.loads(lines[1])
    obj["ego"]["box"]["x_m"] = "left"
    lines[1] = json.dumps(obj)
    with pytest.raises(RecordError, match="expected a number") as err:
        loads_record("\n".join(lines))
    assert err.value.path == "scenes[0].ego.box.x_m"
    obj = json.loads(_text(SIMPLE)[1])
    del obj["ego"]["speed_mps"]
    with pytest.raises(RecordError, match="missing required") as err:
        loads_record("\n".join([_text(SIMPLE)[0], json.dumps(obj)]))
    assert err.value.path == "scenes[0].ego.speed_mps"


def test_truncated_file_is_reported():
    lines = _text(SIMPLE)
    with pytest.raises(RecordError, match="truncated"):
        loads_record("\n".join(lines[:2]))
    with pytest.raises(RecordError, match="malformed JSON") as err:
        loads_record("\n".join(lines)[:-5])
    assert err.value.line == 3


def test_header_is_checked():
    with pytest.raises(RecordError, match="empty"):
        loads_record("")
    with pytest.raises(RecordError, match="header"):
        loads_record('{"time_s": 0}\n')
    header = json.loads(_text(SIMPLE)[0])
    header["version"] = 99
    with pytest.raises(RecordError, match="version"):
        loads_record(json.dumps(header) + "\n")


def test_time_must_increase():
    bad = dataclasses.replace(SIMPLE, scenes=SIMPLE.scenes[::-1])
    with pytest.raises(RecordError, match="increasing") as err:
        loads_record(dumps_record(bad))
    assert err.value.path == "scenes[1].time_s"


def test_nan_is_refused_on_save():
    bad = Record(scenes=(Scene(0.0, Ego(Box(0, 0, 0, 4.7, 2.06), math.nan)),))
    with pytest.raises(ValueError, match="NaN"):
        dumps_record(bad)
