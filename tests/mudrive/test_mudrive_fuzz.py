"""Fuzzing: random and mutated input to the parser, the checker, from_json and the backend.

Only MudriveError subclasses may escape (never an internal exception), and whatever is
accepted is a valid program. The default run is a bounded sample; ``-m slow`` runs long.
"""

from __future__ import annotations

import json
from typing import Any

import jsonschema
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mudrive
from mudrive.backend_apollo import compile_apollo
from mudrive.strategies import programs, syntax_programs

_TOKENS = [
    "rule", "trigger", "always", "condition", "then", "until", "end", "!", "(", ")", ",", "%", '"', "'",
    "#", "//", "\n", " ", "10", "-3.5", "1e9", "true", "red", "follow_dist", "is_jam", "stop", "&", ";", "\\", "é",
]  # fmt: skip


@st.composite
def mutated_text(draw: st.DrawFn) -> str:
    text = mudrive.format(draw(syntax_programs(max_rules=2)))
    for _ in range(draw(st.integers(1, 4))):
        pos = draw(st.integers(0, len(text)))
        op = draw(st.sampled_from(["insert", "delete", "replace"]))
        piece = draw(st.sampled_from(_TOKENS) | st.text(max_size=3))
        if op == "insert":
            text = text[:pos] + piece + text[pos:]
        elif op == "delete":
            text = text[:pos] + text[pos + draw(st.integers(1, 8)) :]
        else:
            text = text[:pos] + piece + text[pos + len(piece) :]
    return text


def _parse_and_check(text: str) -> None:
    try:
        program = mudrive.parse(text)
    except mudrive.MudriveSyntaxError as exc:
        assert exc.diagnostics and str(exc) and exc.to_dict()["diagnostics"]
        return
    try:
        mudrive.check(program)
        compile_apollo(program)
    except mudrive.MudriveError as exc:
        assert str(exc) and json.dumps(exc.to_dict())


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=8),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=8), children, max_size=4),
    max_leaves=20,
)


def _mutate_json(draw: st.DrawFn, value: Any) -> Any:
    """Replace, drop or add one thing somewhere inside ``value``."""
    if isinstance(value, dict) and value and draw(st.booleans()):
        key = draw(st.sampled_from(sorted(value)))
        choice = draw(st.sampled_from(["recurse", "drop", "replace", "add"]))
        out = dict(value)
        if choice == "recurse":
            out[key] = _mutate_json(draw, value[key])
        elif choice == "drop":
            del out[key]
        elif choice == "replace":
            out[key] = draw(json_values)
        else:
            out[draw(st.text(max_size=6))] = draw(json_values)
        return out
    if isinstance(value, list) and value and draw(st.booleans()):
        i = draw(st.integers(0, len(value) - 1))
        out = list(value)
        out[i] = _mutate_json(draw, value[i])
        return out
    return draw(json_values)


@st.composite
def mutated_answers(draw: st.DrawFn) -> Any:
    return _mutate_json(draw, mudrive.to_json(draw(programs(max_rules=2))))


def _read_answer(answer: Any) -> None:
    try:
        program = mudrive.from_json(answer)
    except mudrive.MudriveSchemaError as exc:
        assert exc.diagnostics and json.dumps(exc.to_dict())
        return
    mudrive.check(program)  # whatever from_json accepts passes the checker


@given(st.text(max_size=200))
def test_random_text_never_crashes_the_parser(text: str) -> None:
    _parse_and_check(text)


@given(mutated_text())
def test_mutated_programs_never_crash(text: str) -> None:
    _parse_and_check(text)


@given(json_values)
def test_random_json_never_crashes_from_json(value: Any) -> None:
    _read_answer(value)


@given(mutated_answers())
def test_mutated_answers_never_crash_and_accepted_ones_check(answer: Any) -> None:
    _read_answer(answer)
    _read_answer(json.dumps(answer))


@given(st.binary(max_size=100) | st.text(max_size=100))
def test_random_bytes_as_json_text(raw: bytes | str) -> None:
    _read_answer(raw)


def test_deeply_nested_json_text_is_an_error_not_a_crash() -> None:
    with pytest.raises(mudrive.MudriveSchemaError):
        mudrive.from_json("[" * 100_000 + "]" * 100_000)


def test_python_objects_that_are_not_json() -> None:
    for value in (object(), {1: 2}, {"rules": [object()]}, {"rules": [{"name": "x", "trigger": 3, "conditions": {}, "actions": "a", "until": 5}]}):
        with pytest.raises(mudrive.MudriveSchemaError):
            mudrive.from_json(value)


@given(programs())
def test_backend_never_crashes_on_valid_programs(program: mudrive.Program) -> None:
    try:
        compile_apollo(program)
    except mudrive.MudriveCompileError as exc:
        assert all(d.code == "backend" for d in exc.diagnostics)


_LONG = settings(max_examples=5_000, deadline=None, suppress_health_check=list(HealthCheck))


@pytest.mark.slow
@_LONG
@given(mutated_text())
def test_long_mutated_programs(text: str) -> None:
    _parse_and_check(text)


@pytest.mark.slow
@_LONG
@given(mutated_answers())
def test_long_mutated_answers(answer: Any) -> None:
    _read_answer(answer)


_RANGED = jsonschema.Draft202012Validator(mudrive.json_schema(ranges=True))


def _same_verdict(answer: Any) -> None:
    valid = _RANGED.is_valid(answer)
    try:
        program = mudrive.from_json(answer)
    except mudrive.MudriveSchemaError:
        assert not valid, "the schema accepts an answer from_json rejects"
        return
    if not valid:
        # from_json also reads aliases (stop_dist, r, 1.0 for an integer); nothing else
        assert mudrive.normalize(program) != program, "from_json accepts an answer the schema rejects"
        assert _RANGED.is_valid(mudrive.to_json(program))


@given(mutated_answers())
def test_ranged_schema_and_from_json_give_the_same_verdict(answer: Any) -> None:
    _same_verdict(answer)


@pytest.mark.parametrize(
    "answer",
    [
        {"rules": []},
        {"rules": [{"name": "a", "trigger": "always", "conditions": [], "actions": [], "until": None}]},
        {"rules": [{"name": "a", "trigger": "always", "conditions": [], "actions": [{"name": "stop"}], "until": {"event": "stopping", "negated": True}}]},
        {"rules": [{"name": "a", "trigger": "always", "conditions": [], "actions": [{"name": "stop"}], "until": {"event": "is_raining", "negated": True}}]},
        {"rules": [{"name": "a", "trigger": "always", "conditions": [], "actions": [{"name": "follow_dist", "distance_m": 100.5}], "until": None}]},
        {"rules": [{"name": "a", "trigger": "always", "conditions": [], "actions": [{"name": "change_lane", "direction": "left", "times": 2.0}], "until": None}]},
    ],
)
def test_schema_and_from_json_agree_on_the_edge_cases(answer: Any) -> None:
    _same_verdict(answer)


def test_huge_integers_are_errors_with_printable_messages() -> None:
    # Python refuses to print ints of more than 4300 digits; such a value must not crash a message.
    huge = 10**5000
    answer = {"rules": [{"name": "a", "trigger": "always", "conditions": [], "actions": [{"name": "follow_dist", "distance_m": huge}], "until": None}]}
    with pytest.raises(mudrive.MudriveSchemaError, match="too large"):
        mudrive.from_json(answer)
    for literal in ("9" * 5000, str(2**63)):
        with pytest.raises(mudrive.MudriveSyntaxError, match="this number is too large"):
            mudrive.parse(f'rule "a" trigger always then follow_dist({literal}) end')
    with pytest.raises(ValueError):
        mudrive.ast.Number(value=2**63)
