"""The strict JSON Schema, its OpenAI wrappers, and to_json / from_json."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import pytest
from hypothesis import given

import mudrive
from mudrive import ast
from mudrive.catalogue import default_catalogue
from mudrive.schema import STRICT_LIMITS, schema_stats, strict_violations
from mudrive.strategies import programs



def test_schema_matches_the_committed_golden_file(mudrive_fixtures: Path) -> None:
    # Every change the LLM will see shows in a diff. Regenerate: mudrive schema > tests/mudrive/fixtures/schema.strict.json
    assert mudrive.json_schema() == json.loads((mudrive_fixtures / "schema.strict.json").read_text(encoding="utf-8"))


@pytest.mark.parametrize("ranges", [False, True])
def test_schema_obeys_strict_mode_rules_and_limits(ranges: bool) -> None:
    schema = mudrive.json_schema(ranges=ranges)
    assert strict_violations(schema) == []
    jsonschema.Draft202012Validator.check_schema(schema)
    stats = schema_stats(schema)
    assert stats["object_properties"] <= STRICT_LIMITS["max_object_properties"]
    assert stats["enum_values"] <= STRICT_LIMITS["max_enum_values"]
    assert stats["string_length"] <= STRICT_LIMITS["max_total_string_length"]
    text = json.dumps(schema)
    assert "oneOf" not in text and "allOf" not in text


def test_ranges_stay_out_of_the_default_schema_and_in_the_descriptions() -> None:
    text = json.dumps(mudrive.json_schema())
    assert '"minimum"' not in text and '"maximum"' not in text
    variant = mudrive.json_schema()["$defs"]["action_follow_dist"]
    assert "0..100 m" in variant["properties"]["distance_m"]["description"]
    ranged = mudrive.json_schema(ranges=True)["$defs"]["action_follow_dist"]["properties"]["distance_m"]
    assert (ranged["minimum"], ranged["maximum"]) == (0, 100)


def test_each_name_is_its_own_variant_with_its_own_arguments() -> None:
    schema = mudrive.json_schema()
    cat = default_catalogue()
    rule = schema["$defs"]["rule"]
    assert rule["required"] == ["name", "trigger", "conditions", "actions", "until"]
    cond_refs = rule["properties"]["conditions"]["items"]["anyOf"]
    action_refs = rule["properties"]["actions"]["items"]["anyOf"]
    assert len(cond_refs) == len(cat.conditions) and len(action_refs) == len(cat.actions)
    change_lane = schema["$defs"]["action_change_lane"]
    assert change_lane["properties"]["name"] == {"type": "string", "enum": ["change_lane"]}
    assert change_lane["properties"]["direction"]["enum"] == ["left", "right"]
    assert change_lane["properties"]["times"]["type"] == "integer"
    assert schema["$defs"]["condition_is_jam"]["properties"]["jammed"]["type"] == "boolean"
    # until is nullable, not optional
    assert {"type": "null"} in rule["properties"]["until"]["anyOf"]


def test_tool_definition_and_response_format_wrap_the_same_schema() -> None:
    tool = mudrive.tool_definition()
    assert tool["type"] == "function"
    assert tool["function"]["strict"] is True
    assert tool["function"]["parameters"] == mudrive.json_schema()
    fmt = mudrive.response_format()
    assert fmt["type"] == "json_schema" and fmt["json_schema"]["strict"] is True
    assert fmt["json_schema"]["schema"] == mudrive.json_schema()
    assert fmt["json_schema"]["name"] == tool["function"]["name"]
    flat = mudrive.tool_definition(api="responses")
    assert flat["strict"] is True and flat["parameters"] == mudrive.json_schema() and "function" not in flat


def test_planguard_schema_is_the_peer_we_beat(shared_reference: Path) -> None:
    peer = json.loads((shared_reference / "mudrive" / "planguard_function_call_schema.json").read_text())
    params = peer["function"]["parameters"]
    assert strict_violations(params)  # no required lists, open objects
    assert "until" not in params["properties"] and "name" not in params["properties"]
    assert "Dynamic_Obstacle_Yield_distance" not in json.dumps(params)  # lost to the duplicated key
    ours = mudrive.json_schema()
    assert "action_yield_dist" in ours["$defs"]


@given(programs())
def test_to_json_is_valid_under_the_schema_and_round_trips(program: ast.Program) -> None:
    data = mudrive.to_json(program)
    jsonschema.validate(data, mudrive.json_schema(ranges=True))
    assert mudrive.from_json(data) == program
    assert mudrive.from_json(json.dumps(data)) == program


@given(programs(aliases=True))
def test_from_json_of_to_json_is_the_normal_form(program: ast.Program) -> None:
    assert mudrive.from_json(mudrive.to_json(program)) == mudrive.normalize(program)


def test_from_json_reads_the_s1_repair_and_accepts_aliases() -> None:
    answer = {
        "rules": [
            {
                "name": "S1 rule1",
                "trigger": "always",
                "conditions": [{"name": "front_vehicle_closer_than", "negated": False, "distance_m": 10}],
                "actions": [{"name": "stop_dist", "distance_m": 10}, {"name": "change_lane", "direction": "r", "times": 1.0}],
                "until": None,
            }
        ]
    }
    program = mudrive.from_json(answer)
    assert program.rules[0].actions[0] == ast.Action(name="stop_dist", args=(ast.Number(value=10),))
    assert program.rules[0].actions[1].args == (ast.Word(value="r"), ast.Number(value=1))
    assert mudrive.check(program) == ()


def test_from_json_collects_every_problem_with_its_path() -> None:
    answer = {
        "rules": [
            {
                "name": "r",
                "trigger": "always",
                "conditions": [{"name": "is_jam", "negated": False, "jammed": 1}],
                "actions": [{"name": "follow_dist", "distance_m": 500}, {"name": "cruise_speed", "speed_kmh": True}],
                "until": None,
            }
        ]
    }
    with pytest.raises(mudrive.MudriveSchemaError) as info:
        mudrive.from_json(answer)
    paths = [str(d.location) for d in info.value.diagnostics]
    assert paths == ["$.rules[0].conditions[0].jammed", "$.rules[0].actions[0].distance_m", "$.rules[0].actions[1].speed_kmh"]
    codes = [d["code"] for d in info.value.to_dict()["diagnostics"]]
    assert codes == ["type", "range", "type"]
    assert isinstance(info.value, ValueError)


def test_out_of_range_is_an_error_never_clamped() -> None:
    answer = {"rules": [{"name": "r", "trigger": "always", "conditions": [], "actions": [{"name": "obstacle_decrease_ratio", "ratio": 1.5}], "until": None}]}
    with pytest.raises(mudrive.MudriveSchemaError, match="out of range 0..1"):
        mudrive.from_json(answer)
