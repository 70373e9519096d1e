"""Differential tests: the interpreter against the literal reference of docs/interpreter.md.

Random checked programs (``mudrive.strategies.programs``) × random state sequences whose
values sit on, just beside and far from the thresholds the program uses, with random
command pulses and irregular tick times.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mudrive import APOLLO_9_DEFAULTS, Interpreter
from mudrive.catalogue import default_catalogue
from mudrive.replay import replay
from mudrive.state import FIELD_NAMES, SensedState, TRAFFIC_LIGHT_COLORS, TURN_TYPES
from mudrive.strategies import programs

from reference_interpreter import ReferenceInterpreter, conflicts_of

CAT = default_catalogue()
COMMANDS = tuple(e.name for e in CAT.events if e.cls == "command")
NUMBER_FIELDS = tuple(
    f for f in FIELD_NAMES if not isinstance(getattr(SensedState(), f), (bool, str))
)
BOOL_FIELDS = tuple(f for f in FIELD_NAMES if isinstance(getattr(SensedState(), f), bool))


def thresholds(program) -> list[float]:
    """Every number in the program and the catalogue's constant operands."""
    out = {0.0, 100.0, 200.0}
    for rule in program.rules:
        calls = [rule.trigger, *rule.conditions, *rule.actions] + ([rule.until] if rule.until else [])
        for call in calls:
            for a in getattr(call, "args", ()):
                if a.kind == "number":
                    out.add(float(a.value))
    return sorted(out)


@st.composite
def runs(draw, max_ticks: int = 12):
    program = draw(programs(max_rules=4))
    pool = []
    for c in thresholds(program):
        pool += [c, math.nextafter(c, math.inf), math.nextafter(c, -math.inf), c + 1.0]
    pool += [math.inf]
    n = draw(st.integers(1, max_ticks))
    number = st.sampled_from(pool)
    states = []
    for _ in range(n):
        values = {f: draw(number) for f in NUMBER_FIELDS if f not in ("ego_acceleration_mps2",)}
        values.update({f: draw(st.booleans()) for f in BOOL_FIELDS})
        values["traffic_light_color"] = draw(st.sampled_from(TRAFFIC_LIGHT_COLORS))
        values["turn_type"] = draw(st.sampled_from(TURN_TYPES))
        states.append(SensedState(**values))
    commands = [frozenset(draw(st.sets(st.sampled_from(COMMANDS), max_size=2))) for _ in range(n)]
    steps = draw(st.lists(st.floats(0.01, 1.0), min_size=n, max_size=n))
    times = list(np.cumsum(steps))
    policy = draw(st.sampled_from(["last_writer", "most_conservative"]))
    recheck = draw(st.booleans())
    return program, states, commands, times, policy, recheck


def assert_same(decision, tick) -> None:
    assert decision.active == tick.active
    assert decision.switched_on == tick.switched_on
    assert decision.switched_off == tick.switched_off
    assert decision.parameters == tick.parameters
    assert decision.manoeuvres == tick.manoeuvres
    assert conflicts_of(decision) == tick.conflicts


@given(runs())
def test_interpreter_equals_reference(case):
    program, states, commands, times, policy, recheck = case
    interp = Interpreter(program, APOLLO_9_DEFAULTS, policy=policy, recheck_conditions_while_latched=recheck)
    ref = ReferenceInterpreter(program, APOLLO_9_DEFAULTS, policy, recheck)
    for k, (s, c, t) in enumerate(zip(states, commands, times)):
        assert_same(interp.step(s, t, c), ref.step(s, t, c))


@given(runs())
@settings(max_examples=30)
def test_replay_equals_reference(case):
    program, states, commands, times, policy, recheck = case
    tl = replay(program, states, times, commands=commands, policy=policy, recheck_conditions_while_latched=recheck)
    ref = ReferenceInterpreter(program, APOLLO_9_DEFAULTS, policy, recheck)
    for k, (s, c, t) in enumerate(zip(states, commands, times)):
        assert_same(tl.decision(k), ref.step(s, t, c))


@pytest.mark.slow
@given(runs(max_ticks=40))
@settings(max_examples=1000)
def test_interpreter_equals_reference_long(case):
    test_interpreter_equals_reference.hypothesis.inner_test(case)
