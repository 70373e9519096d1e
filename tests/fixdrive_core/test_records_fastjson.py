"""The ``fast`` extra's parse of LawBreaker records against the standard library's.

``parse_lawbreaker_json`` decodes with msgspec when it is installed and falls back to
``json.loads`` for whatever msgspec does not vouch for. Whatever the text, the record (or
the error) must be the one the standard-library path gives: checked on LawBreaker's
example record and on generated edits of its fields (numbers written with many digits,
NaN and Infinity literals, wrong types, NaN inside strings).
"""

from __future__ import annotations

import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fixdrive_core.records import RecordError
from fixdrive_core.records import _fastjson
from fixdrive_core.records.lawbreaker_json import _loads, from_lawbreaker_dict, parse_lawbreaker_json

pytest.importorskip("msgspec")


@pytest.fixture(scope="module")
def example_text(shared_reference):
    return (shared_reference / "lawbreaker" / "example_trace" / "test.json").read_text()


def stdlib_outcome(text: str):
    """What the reader gives through ``json.loads`` alone (the reference)."""
    try:
        return repr(from_lawbreaker_dict(_loads(text, "<string>")))  # repr: exact floats, NaN == NaN
    except RecordError as exc:
        return ("error", str(exc), exc.path)


def outcome(text: str):
    try:
        return repr(parse_lawbreaker_json(text))
    except RecordError as exc:
        return ("error", str(exc), exc.path)


def test_example_record_takes_the_fast_path_and_gives_the_same_record(example_text):
    # LawBreaker writes NaN (heightAboveGround) in every obstacle: skipped fields may hold it
    assert "NaN" in example_text
    assert _fastjson.decode(example_text) is not None
    assert outcome(example_text) == stdlib_outcome(example_text)


def test_nan_inside_a_string_is_never_decoded(example_text):
    data = json.loads(example_text)
    data["trace"][44]["truth"]["obsList"][0]["name"] = "NaN car -Infinity"
    data["trace"][44]["truth"]["NearestNPC"] = "NaN car -Infinity"
    text = json.dumps(data)
    assert _fastjson.decode(text) is None
    assert outcome(text) == stdlib_outcome(text)
    assert "NaN car -Infinity" in outcome(text)


# JSON number texts, many digits included (the parsers round them independently)
NUMBER = st.from_regex(r"-?(0|[1-9][0-9]{0,24})(\.[0-9]{1,24})?([eE][-+]?[0-9]{1,3})?", fullmatch=True)
VALUE = st.one_of(
    NUMBER,
    st.sampled_from(["NaN", "Infinity", "-Infinity", "true", "false", "null", '"3"', '"x"', "[]", "{}", "[1]", '{"a": 1}']),
)
# fields the reader reads (and a few it skips), as paths into state 44 of the example
# (obstacles and a light)
FIELDS = [
    ("ego", "pose", "position", "x"),
    ("ego", "pose", "heading"),
    ("ego", "pose", "linearAcceleration", "z"),
    ("ego", "size", "width"),
    ("ego", "Chasis", "speed"),
    ("ego", "Chasis", "gear"),
    ("ego", "Chasis", "lowBeamOn"),
    ("ego", "Chasis", "turnSignal"),
    ("ego", "Chasis", "error_code"),
    ("ego", "Chasis", "seconds"),
    ("ego", "currentLane", "number"),
    ("ego", "currentLane", "turn"),
    ("ego", "currentLane", "currentLaneId"),
    ("ego", "planning_of_turn"),
    ("ego", "stoplineAhead"),
    ("ego", "isOverTaking"),
    ("truth", "obsList", 0, "distToEgo"),
    ("truth", "obsList", 0, "type"),
    ("truth", "obsList", 0, "theta"),
    ("truth", "obsList", 0, "heightAboveGround"),  # skipped by the reader
    ("truth", "obsList", 0, "polygonPointList"),  # skipped by the reader
    ("truth", "NearestNPC"),
    ("traffic_lights", "containLights"),
    ("traffic_lights", "trafficLightStopLine"),
    ("timestamp",),
]
PLACEHOLDER = "__value__"


@pytest.fixture(scope="module")
def small(example_text):
    data = json.loads(example_text)
    data["trace"] = data["trace"][40:48]
    return data


@settings(max_examples=150, deadline=None)
@given(edits=st.lists(st.tuples(st.sampled_from(FIELDS), VALUE), min_size=1, max_size=3))
def test_any_edit_gives_the_standard_librarys_record_or_error(small, edits):
    data = json.loads(json.dumps(small))
    values = []
    for path, value in edits:
        node = data["trace"][4]
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = f"{PLACEHOLDER}{len(values)}"
        values.append(value)
    text = json.dumps(data)
    for k, value in enumerate(values):
        text = text.replace(f'"{PLACEHOLDER}{k}"', value)
    assert outcome(text) == stdlib_outcome(text)


@settings(max_examples=100, deadline=None)
@given(number=NUMBER)
def test_numbers_read_as_the_standard_library_reads_them(small, number):
    data = json.loads(json.dumps(small))
    data["trace"][2]["ego"]["Chasis"]["speed"] = PLACEHOLDER
    data["trace"][2]["truth"]["obsList"][0]["distToEgo"] = PLACEHOLDER
    text = json.dumps(data).replace(f'"{PLACEHOLDER}"', number)
    assert outcome(text) == stdlib_outcome(text)
