"""Fuzzing the front end: for ANY input text, parse/compile either succeed or raise an
StlError subclass whose message renders and whose to_dict() is JSON; nothing else escapes.

CI runs a bounded sample (Hypothesis profile ``ci``). The long run, 100,000 inputs per fuzzer:
    HYPOTHESIS_PROFILE=thorough python -m pytest -m slow -k fuzz tests/stlrobust/test_fuzz_parser.py
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from formula_gen import formulas
from hypothesis import given
from hypothesis import strategies as st

import stlrobust as stl

EXAMPLE = (Path(stl.__file__).parent / "examples" / "traffic_laws.txt").read_text(encoding="utf-8")
SEEDS = [
    EXAMPLE,
    "always[0, 2] (speed > 0.5 -> eventually[1, inf) (x <= -1e-3)) iff not historically (y == 1)",
    'map = "m"; ego = AV(("lane_1"->5), , 10 deg related to ego); Trace trace = EXE(s0);\n'
    "law = G(Time >= 20:00 -> (F[-1,2](hornOn) U NPCAhead(2 + 1)));\ntrace |= law & G(a .+ 1 == 0);",
]
TOKENS = [
    "G", "F", "X", "U", "H", "O", "S", "Y", "always", "eventually", "until", "since", "next", "previous",
    "strong", "not", "and", "or", "implies", "iff", "true", "false", "abs", "inf", "~", "&", "|", "->",
    "<->", "!", "&&", "||", "==", "!=", "<", "<=", ">", ">=", "+", "-", "*", "/", ".+", ".-", ".*", "./",
    "(", ")", "[", "]", "{", "}", ",", ";", ":", "=", "|=", "0", "1", "2.5", "-1", "1e3", ".5", "20:00",
    "99:99", '"lane"', "speed", "x", "NPCAhead", "dest", "trace", "Trace", "EXE", "CreateScenario", "AV",
    "deg", "related", "to", "law1", "//c\n", "/*c*/", "/*", "\n", " ",
]


DIALECTS = st.sampled_from(["auto", "lawbreaker", "plain"])


def _only_stl_errors(text: str, dialect: str) -> None:
    try:
        spec = stl.compile(text, dialect=dialect)  # type: ignore[arg-type]
    except stl.StlError as exc:
        assert str(exc)
        json.dumps(exc.to_dict())
    else:
        # whatever compiles prints in canonical form and that form parses again
        assert stl.parse(str(spec.formula), dialect="plain") == spec.formula


@st.composite
def mutated(draw: st.DrawFn) -> str:
    text = draw(st.sampled_from(SEEDS))
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(text)))
        j = draw(st.integers(i, min(len(text), i + 12)))
        action = draw(st.sampled_from(["delete", "insert", "replace", "duplicate"]))
        if action == "delete":
            text = text[:i] + text[j:]
        elif action == "insert":
            text = text[:i] + draw(st.sampled_from(TOKENS)) + text[i:]
        elif action == "replace":
            text = text[:i] + draw(st.text(max_size=3)) + text[j:]
        else:
            text = text[:j] + text[i:j] + text[j:]
    return text


token_soup = st.lists(st.sampled_from(TOKENS), max_size=25).map(" ".join)
random_text = st.text(alphabet=st.characters(codec="utf-8"), max_size=80) | st.text(
    alphabet="GFXU()[]&|~-><=.+*/;,0123456789 abcxyz:\"{}\n", max_size=80
)
printed = formulas(max_leaves=8).map(str)


@given(random_text, DIALECTS)
def test_fuzz_random_text(text: str, dialect: str) -> None:
    _only_stl_errors(text, dialect)


@given(token_soup, DIALECTS)
def test_fuzz_token_soup(text: str, dialect: str) -> None:
    _only_stl_errors(text, dialect)


@given(mutated(), DIALECTS)
def test_fuzz_mutated_specs(text: str, dialect: str) -> None:
    _only_stl_errors(text, dialect)


@given(printed, st.integers(0, 200), st.sampled_from(TOKENS), DIALECTS)
def test_fuzz_mutated_printed_formulas(text: str, at: int, token: str, dialect: str) -> None:
    at = min(at, len(text))
    _only_stl_errors(text[:at] + token + text[at:], dialect)


# The long runs: the same fuzzers, for HYPOTHESIS_PROFILE=thorough (100,000 inputs each).
@pytest.mark.slow
@given(random_text | token_soup, DIALECTS)
def test_fuzz_long_random(text: str, dialect: str) -> None:
    _only_stl_errors(text, dialect)


@pytest.mark.slow
@given(mutated(), DIALECTS)
def test_fuzz_long_mutated(text: str, dialect: str) -> None:
    _only_stl_errors(text, dialect)
