"""Scripted tick sequences, one per semantic rule of docs/interpreter.md."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import mudrive
import stlrobust
from mudrive import APOLLO_9_DEFAULTS, Interpreter, Manoeuvre, SensedState
from mudrive.catalogue import default_catalogue
from mudrive.compile_rules import MudriveRuntimeError
from mudrive.replay import replay

EMPTY = SensedState()


def run(program: str, states, commands=None, **kwargs):
    interp = Interpreter(mudrive.parse(program), **kwargs)
    commands = commands or [()] * len(states)
    return [interp.step(s, 0.1 * k, commands[k]) for k, s in enumerate(states)]


def active_rules(decisions) -> list[tuple[int, ...]]:
    return [d.active for d in decisions]


# ----------------------------------------------------------------------------- level rules


def test_level_rule_is_active_exactly_while_its_conditions_hold_boundary_included():
    gaps = [20.0, 10.0, math.nextafter(10.0, math.inf), 9.0, math.inf, 3.0]
    ds = run(
        'rule "close" trigger always condition front_vehicle_closer_than(10) then follow_dist(12) end',
        [EMPTY.replace(front_vehicle_distance_m=g) for g in gaps],
    )
    # the backend's v_f_disL(10) passes at exactly 10 m (UserIntercation::Update_real)
    assert [bool(d.active) for d in ds] == [g <= 10.0 for g in gaps]
    assert [d.parameters.follow_min_distance_m for d in ds] == [12.0 if g <= 10 else 3.0 for g in gaps]


def test_level_rule_with_an_edge_trigger_reads_the_trigger_state():
    inside = [False, True, True, False, True]
    ds = run(
        'rule "slow in junction" trigger entering_junction then expect_speed(20) end',
        [EMPTY.replace(in_junction=b) for b in inside],
    )
    assert [bool(d.active) for d in ds] == inside
    assert [d.parameters.expected_speed_kmh for d in ds] == [20.0 if b else None for b in inside]


def test_negated_conditions_and_conjunction():
    states = [
        EMPTY.replace(junction_jammed=j, traffic_light_distance_m=d)
        for j, d in [(True, 4.0), (False, 4.0), (True, 6.0), (True, 5.0)]
    ]
    ds = run(
        'rule "r" trigger always condition traffic_light_distance_leq(5) !is_jam(false) then stop end', states
    )
    assert [bool(d.active) for d in ds] == [True, False, False, True]
    assert [len(d.requests("stop")) for d in ds] == [1, 0, 0, 1]


# ----------------------------------------------------------------------------- latched rules

LATCH = 'rule "junction" trigger entering_junction condition ego_speed_leq(30) then expect_speed(15) until exiting_junction end'


def test_latched_rule_switches_on_at_the_edge_and_off_on_the_exit_tick():
    # tick:        0      1     2     3     4      5      6     7
    inside = [False, True, True, True, False, False, True, True]
    speed = [50.0, 20.0, 80.0, 80.0, 80.0, 80.0, 50.0, 10.0]
    ds = run(LATCH, [EMPTY.replace(in_junction=i, ego_speed_kmh=v) for i, v in zip(inside, speed)])
    # on at the rising edge (tick 1, speed 20 <= 30); conditions not re-checked (ticks 2-3);
    # off at the falling edge (tick 4); the edge at tick 6 comes with speed 50: no switch-on,
    # and tick 7 is no edge although the speed is fine
    assert [bool(d.active) for d in ds] == [False, True, True, True, False, False, False, False]
    assert [d.switched_on for d in ds] == [(), (0,), (), (), (), (), (), ()]
    assert [d.switched_off for d in ds] == [(), (), (), (), (0,), (), (), ()]


def test_no_edge_fires_on_the_first_tick():
    ds = run(LATCH, [EMPTY.replace(in_junction=True), EMPTY.replace(in_junction=True)])
    assert active_rules(ds) == [(), ()]


def test_recheck_conditions_while_latched_switches_off_when_a_condition_fails():
    inside = [False, True, True, True]
    speed = [10.0, 10.0, 10.0, 80.0]
    ds = run(
        LATCH,
        [EMPTY.replace(in_junction=i, ego_speed_kmh=v) for i, v in zip(inside, speed)],
        recheck_conditions_while_latched=True,
    )
    assert [bool(d.active) for d in ds] == [False, True, True, False]


def test_negated_exit_event_fires_when_the_state_stops_holding():
    program = 'rule "rain" trigger driving_in_rainy then decrease_ratio(50%) until !is_raining end'
    rain = [False, True, True, False, True]
    ds = run(program, [EMPTY.replace(raining=r) for r in rain])
    assert [bool(d.active) for d in ds] == rain
    assert [d.parameters.speed_reduction_ratio for d in ds] == [0.5 if r else 0.0 for r in rain]


def test_exit_and_trigger_on_one_tick_leave_the_rule_off():
    # trigger always fires every tick; the exit (the ego is in a lane) wins on its tick
    program = 'rule "x" trigger always then wait until in_lane end'
    lane = [False, True, False]
    ds = run(program, [EMPTY.replace(in_lane=b) for b in lane])
    assert [bool(d.active) for d in ds] == [True, False, True]


# ----------------------------------------------------------------------------- commands

STOP = 'rule "Stop" trigger stopping then stop until launch end\nrule "Vehicle launch" trigger launching_vehicle then launch end'


def test_command_events_are_one_tick_pulses_injected_through_the_api():
    cmds = [(), {"stopping"}, (), (), {"launch"}, ()]
    ds = run(STOP, [EMPTY] * len(cmds), cmds)
    assert active_rules(ds) == [(), (0,), (0,), (0,), (1,), ()]
    assert [tuple(m.kind for m in d.manoeuvres) for d in ds] == [
        (),
        (Manoeuvre.STOP,),
        (Manoeuvre.STOP,),
        (Manoeuvre.STOP,),
        (Manoeuvre.LAUNCH,),
        (),
    ]
    assert ds[1].manoeuvres[0].rule == "Stop"


def test_unknown_command_is_an_error_naming_the_known_ones():
    interp = Interpreter(mudrive.parse(STOP))
    with pytest.raises(MudriveRuntimeError) as exc:
        interp.step(EMPTY, 0.0, commands={"stoping"})
    assert "stoping" in str(exc.value) and "stopping" in exc.value.hint
    assert isinstance(exc.value, mudrive.MudriveError) and isinstance(exc.value, ValueError)


# ----------------------------------------------------------------------------- parameters

TWO = """
rule "near" trigger always condition front_vehicle_closer_than(20) then follow_dist(10) cruise_speed(30) end
rule "nearer" trigger always condition front_vehicle_closer_than(10) then follow_dist(15) cruise_speed(20) end
"""


def test_parameters_are_rebuilt_from_the_defaults_every_tick():
    gaps = [5.0, 15.0, 50.0, 5.0]
    ds = run(TWO, [EMPTY.replace(front_vehicle_distance_m=g) for g in gaps])
    assert [d.parameters.follow_min_distance_m for d in ds] == [15.0, 10.0, APOLLO_9_DEFAULTS.follow_min_distance_m, 15.0]
    # when "nearer" stops, the value is "near"'s, and when both stop, the default: never a stale value
    assert ds[2].parameters == APOLLO_9_DEFAULTS
    custom = APOLLO_9_DEFAULTS.replace(follow_min_distance_m=4.0)
    ds = run(TWO, [EMPTY.replace(front_vehicle_distance_m=50.0)], defaults=custom)
    assert ds[0].parameters is not None and ds[0].parameters.follow_min_distance_m == 4.0


def test_last_writer_wins_with_a_conflict_naming_both_rules():
    (d,) = run(TWO, [EMPTY.replace(front_vehicle_distance_m=5.0)])
    assert d.parameters.follow_min_distance_m == 15.0 and d.parameters.cruise_speed_kmh == 20.0
    assert d.set_by["follow_min_distance_m"] == 1
    by_param = {c.parameter: c for c in d.conflicts}
    assert set(by_param) == {"follow_min_distance_m", "cruise_speed_kmh"}
    c = by_param["follow_min_distance_m"]
    assert (c.winner, c.loser, c.winner_value, c.loser_value) == (1, 0, 15.0, 10.0)
    assert "'near'" in c.message and "'nearer'" in c.message and "rule 2 wins" in c.message


def test_equal_values_are_no_conflict():
    program = TWO.replace("follow_dist(15)", "follow_dist(10)")
    (d,) = run(program, [EMPTY.replace(front_vehicle_distance_m=5.0)])
    assert [c.parameter for c in d.conflicts] == ["cruise_speed_kmh"]


@pytest.mark.parametrize("policy", ["last_writer", "most_conservative"])
def test_every_pair_of_active_rules_with_different_values_is_a_conflict(policy):
    # three rules on one parameter: a and b agree, c differs from both; d differs from all
    program = """
    rule "a" trigger always then follow_dist(10) end
    rule "b" trigger always then follow_dist(10) end
    rule "c" trigger always then follow_dist(15) end
    rule "d" trigger always then follow_dist(12) end
    """
    (d,) = run(program, [EMPTY], policy=policy)
    values = {0: 10.0, 1: 10.0, 2: 15.0, 3: 12.0}
    pairs = {(i, j) for i in values for j in values if i < j and values[i] != values[j]}
    assert {(min(c.winner, c.loser), max(c.winner, c.loser)) for c in d.conflicts} == pairs
    assert len(d.conflicts) == len(pairs) == 5
    for c in d.conflicts:
        assert (c.winner_value, c.loser_value) == (values[c.winner], values[c.loser])
        # the winner of each pair is the one the policy picks between the two
        expected = max(c.winner, c.loser) if policy == "last_writer" else max((c.winner, c.loser), key=values.get)
        assert c.winner == expected
    assert d.parameters.follow_min_distance_m == (12.0 if policy == "last_writer" else 15.0)


def test_most_conservative_takes_min_speeds_and_ratios_max_distances_and_forbidding_wins():
    program = """
    rule "a" trigger always then follow_dist(15) cruise_speed(20) obstacle_decrease_ratio(0.5) all_change_lane(left, false) end
    rule "b" trigger always then follow_dist(10) cruise_speed(30) obstacle_decrease_ratio(0.9) all_change_lane(left, true) end
    """
    (d,) = run(program, [EMPTY], policy="most_conservative")
    p = d.parameters
    assert (p.follow_min_distance_m, p.cruise_speed_kmh, p.dynamic_nudge_speed_ratio, p.allow_lane_change_left) == (
        15.0,
        20.0,
        0.5,
        False,
    )
    assert {c.parameter: c.winner for c in d.conflicts} == {
        "follow_min_distance_m": 0,
        "cruise_speed_kmh": 0,
        "dynamic_nudge_speed_ratio": 0,
        "allow_lane_change_left": 0,
    }
    (d,) = run(program, [EMPTY])  # last writer: rule b everywhere
    assert (d.parameters.follow_min_distance_m, d.parameters.allow_lane_change_left) == (10.0, True)


def test_unknown_policy_is_an_error():
    with pytest.raises(MudriveRuntimeError, match="unknown policy"):
        Interpreter(mudrive.parse(TWO), policy="safest")


def test_manoeuvre_requests_carry_their_arguments_and_rule():
    program = 'rule "fast lane" trigger in_lane condition is_fast_lane(true) then change_lane(r, 1) end'
    (d,) = run(program, [EMPTY.replace(in_lane=True, in_fast_lane=True)])
    (m,) = d.manoeuvres
    assert (m.kind, m.direction, m.times, m.rule) == (Manoeuvre.CHANGE_LANE, "right", 1, "fast lane")


def test_zero_speed_is_a_value_not_unset():
    # UserIntercation::Get_value: the backend reads 0 as "unset"; here a max speed of 0 means stop
    (d,) = run('rule "z" trigger always then max_plan_speed(0) end', [EMPTY])
    assert d.parameters.max_planning_speed_kmh == 0.0


# ----------------------------------------------------------------------------- API and errors


def test_time_must_increase_and_reset_starts_a_new_run():
    interp = Interpreter(mudrive.parse(LATCH))
    interp.step(EMPTY, 1.0)
    with pytest.raises(MudriveRuntimeError, match="not after the previous tick"):
        interp.step(EMPTY, 1.0)
    with pytest.raises(MudriveRuntimeError, match="finite"):
        interp.step(EMPTY, math.nan)
    interp.reset()
    d = interp.step(EMPTY.replace(in_junction=True), 0.0)
    assert d.tick == 0 and d.active == ()  # the first tick of the new run: no edge


def test_bad_states_are_errors_naming_the_field():
    with pytest.raises(mudrive.SensedStateError, match="front_vehicle_distance_m is NaN"):
        SensedState(front_vehicle_distance_m=math.nan)
    with pytest.raises(mudrive.SensedStateError, match="traffic_light_color"):
        SensedState(traffic_light_color="purple")
    interp = Interpreter(mudrive.parse(TWO))
    with pytest.raises(mudrive.SensedStateError) as exc:
        interp.step({"front_vehicle_distanse_m": 3.0}, 0.0)
    assert "front_vehicle_distance_m" in exc.value.hint
    d = interp.step({"front_vehicle_distance_m": 3.0}, 0.0)
    assert d.active == (0, 1)


def test_a_program_that_does_not_check_is_refused():
    with pytest.raises(mudrive.MudriveCheckError):
        Interpreter(mudrive.parse('rule "x" trigger always then follow_distance(3) end'))


def test_decisions_are_deterministic_immutable_and_json_ready():
    states = [EMPTY.replace(front_vehicle_distance_m=g) for g in (5.0, 15.0, 50.0)]
    a, b = run(TWO, states), run(TWO, states)
    assert a == b
    with pytest.raises(AttributeError):
        a[0].active = ()  # type: ignore[misc]
    doc = json.loads(json.dumps(a[0].to_dict()))
    assert doc["parameters"]["follow_min_distance_m"] == {"value": 15.0, "unit": "m", "set_by": 1}
    assert doc["active"] == [{"rule": 0, "name": "near"}, {"rule": 1, "name": "nearer"}]


# ----------------------------------------------------------------------------- one monitor


def test_rules_compile_to_past_time_stlrobust_formulas():
    interp = Interpreter(mudrive.parse(LATCH + "\n" + STOP))
    latch, stop, launch = interp.compiled.rules
    assert isinstance(latch.active, stlrobust.ast.Since)
    text = latch.text()
    assert "strong previous" in text and "in_junction" in text
    assert "command.stopping" in stop.text() and "command.launching_vehicle" in stop.text()
    # every compiled formula parses back as plain STL, and is in negation normal form
    # (docs/interpreter.md §2.1: a `not` over an atom that scores 0 would read false too)
    for rule in interp.compiled.rules:
        assert stlrobust.parse(rule.text()) == rule.active
        assert " not " not in f" {rule.text()} " and "not (" not in rule.text()
    assert "front_vehicle_distance_m < 10.000000000000002" in Interpreter(mudrive.parse(TWO)).compiled.text()


def _stlrobust_reference():
    """stlrobust's plain-Python evaluator of docs/semantics.md (its test oracle)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "stlrobust" / "reference.py"
    spec = importlib.util.spec_from_file_location("stlrobust_reference", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_program_monitor_agrees_with_stlrobusts_reference_rule_by_rule():
    program = mudrive.parse(LATCH + "\n" + TWO + "\n" + STOP)
    interp = Interpreter(program)
    rng = np.random.default_rng(7)
    n = 60
    cols = {
        "in_junction": rng.random(n) < 0.4,
        "ego_speed_kmh": rng.choice([10.0, 30.0, math.nextafter(30.0, math.inf), 60.0], n),
        "front_vehicle_distance_m": rng.choice([5.0, 10.0, 20.0, math.nextafter(20.0, math.inf), math.inf], n),
    }
    commands = {"stopping": rng.random(n) < 0.1, "launching_vehicle": rng.random(n) < 0.1}
    t = np.cumsum(rng.uniform(0.05, 0.2, n))
    active = interp.activity(t, cols, commands)
    signals = {k: np.asarray(v, dtype=float) for k, v in cols.items()}
    signals.update({f"command.{k}": np.asarray(v, dtype=float) for k, v in commands.items()})
    reference = _stlrobust_reference()
    for j, rule in enumerate(interp.compiled.rules):
        rho = reference.signal_at(rule.active, t, signals)
        assert np.array_equal(rho > 0, active[:, j]), rule.name
    assert active.any(axis=0).all()  # every rule switches on somewhere: not vacuous


def test_replay_equals_step_by_step():
    rng = np.random.default_rng(3)
    states = [
        EMPTY.replace(in_junction=bool(rng.random() < 0.5), ego_speed_kmh=float(rng.choice([10, 40])),
                      front_vehicle_distance_m=float(rng.choice([5, 15, 40])))
        for _ in range(80)
    ]
    program = mudrive.parse(LATCH + "\n" + TWO)
    times = np.cumsum(rng.uniform(0.05, 0.2, len(states)))
    stepped = [d for d in (lambda it: [it.step(s, t) for s, t in zip(states, times)])(Interpreter(program))]
    tl = replay(program, states, times)
    assert [tl.decision(k) for k in range(len(states))] == stepped
    on = [k for k, d in enumerate(stepped) if 0 in d.switched_on]
    assert list(tl.on_ticks(0)) == on


def test_sensed_state_covers_every_catalogue_variable():
    cat = default_catalogue()
    for var in cat.sensed:
        assert hasattr(EMPTY, var.name), var.name
        if var.type == "enum":
            from mudrive.state import TRAFFIC_LIGHT_COLORS, TURN_TYPES

            assert tuple(var.enum) in (TRAFFIC_LIGHT_COLORS, TURN_TYPES)
            assert getattr(EMPTY, var.name) in var.enum


def test_front_obstacle_distance_is_the_nearest_of_any_kind():
    s = SensedState(front_vehicle_distance_m=30.0, front_pedestrian_distance_m=12.0, front_static_obstacle_distance_m=20.0)
    assert s.front_obstacle_distance_m == 12.0
    (d,) = run('rule "o" trigger always condition obstacle_distance_leq(15) then stop end', [s])
    assert d.active == (0,)


def test_one_set_of_state_names_for_step_sensed_state_and_replay():
    # a planner that measures the nearest obstacle of any kind passes it by the same name
    # everywhere: SensedState, a mapping to Interpreter.step, a column or a row to replay
    from mudrive.state import FIELD_NAMES

    assert "front_obstacle_distance_m" in FIELD_NAMES
    program = mudrive.parse('rule "o" trigger always condition obstacle_distance_leq(15) then stop end')
    gaps = [30.0, 10.0, 20.0]
    interp = Interpreter(program)
    stepped = [interp.step({"front_obstacle_distance_m": g}, 0.1 * k).active for k, g in enumerate(gaps)]
    assert stepped == [(), (0,), ()]
    states = [SensedState(front_obstacle_distance_m=g) for g in gaps]
    assert [s.front_obstacle_distance_m for s in states] == gaps
    for source in (states, [{"front_obstacle_distance_m": g} for g in gaps], {"front_obstacle_distance_m": np.array(gaps)}):
        tl = replay(program, source, [0.0, 0.1, 0.2])
        assert [tl.decision(k).active for k in range(3)] == stepped
    # not given, it is derived; replace() derives it again from the new distances
    derived = SensedState(front_vehicle_distance_m=12.0)
    assert derived.front_obstacle_distance_m == 12.0
    assert derived.replace(front_vehicle_distance_m=40.0).front_obstacle_distance_m == 40.0
    assert SensedState(front_obstacle_distance_m=5.0).replace(ego_speed_kmh=3.0).front_obstacle_distance_m == 5.0
    assert SensedState.from_mapping(derived.to_dict()) == derived
    with pytest.raises(mudrive.SensedStateError, match="front_obstacle_distance_m is NaN"):
        SensedState(front_obstacle_distance_m=math.nan)


def test_a_condition_as_a_level_event_means_what_the_condition_means():
    colors = ["green", "red", "red", "yellow", "red", "green", "green", "red"]
    distances = [50.0, 40.0, 25.0, 20.0, 10.0, 5.0, 60.0, 20.0]
    states = [
        EMPTY.replace(traffic_light_color=c, traffic_light_distance_m=d, junction_has_traffic_light=True)
        for c, d in zip(colors, distances)
    ]
    # as a trigger without until: active exactly while the condition holds, the same as
    # `trigger always condition ...`
    as_trigger = run('rule "t" trigger traffic_light_distance_leq(30) then stop end', states)
    as_condition = run('rule "t" trigger always condition traffic_light_distance_leq(30) then stop end', states)
    assert [d.active for d in as_trigger] == [d.active for d in as_condition] == [(0,) if d <= 30 else () for d in distances]
    # as an exit event, negated: latched from a red light within 30 m until the light is not red
    held = run('rule "h" trigger is_traffic_light(red) condition traffic_light_distance_leq(30) then stop until !is_traffic_light(red) end', states)
    expected, on = [], False
    for c, d in zip(colors, distances):
        if on and c != "red":
            on = False
        elif not on and c == "red" and d <= 30:
            on = True
        expected.append((0,) if on else ())
    assert [d.active for d in held] == expected
    assert expected.count((0,)) >= 2 and expected[3] == ()  # the yellow ends it
    # and not negated: the same exit written as the condition that holds when it fires
    plain = run('rule "h" trigger is_traffic_light(red) condition traffic_light_distance_leq(30) then stop until is_traffic_light(yellow) end', states)
    assert [d.active for d in plain][:4] == expected[:4]


def test_a_condition_as_an_event_has_no_json_form():
    program = mudrive.parse('rule "h" trigger always then stop until !is_traffic_light(red) end')
    with pytest.raises(mudrive.MudriveError, match="has no JSON form"):
        mudrive.to_json(program)


def test_negated_threshold_just_above_the_bound_holds():
    # found by the differential test: the atom `x < nextafter(d)` scores 0 at
    # x = nextafter(d), so `not` of it scored 0 too and held neither way; the complement
    # atom `x > d` (negation normal form) holds there
    d = 201.0
    gaps = [d, math.nextafter(d, math.inf), math.nextafter(d, -math.inf), math.inf]
    ds = run(
        'rule "far" trigger always condition !front_vehicle_closer_than(201) then cruise_speed(0) end',
        [EMPTY.replace(front_vehicle_distance_m=g) for g in gaps],
    )
    assert [bool(d.active) for d in ds] == [g > 201.0 for g in gaps]
    ds = run(
        'rule "slow" trigger always condition !ego_speed_geq(30) then cruise_speed(0) end',
        [EMPTY.replace(ego_speed_kmh=v) for v in (30.0, math.nextafter(30.0, -math.inf), 29.0)],
    )
    assert [bool(d.active) for d in ds] == [False, True, True]


def test_replay_leaves_the_callers_arrays_alone():
    times = np.arange(5) * 0.1
    gaps = np.array([5.0, 15.0, 5.0, 50.0, 5.0])
    tl = replay(mudrive.parse(TWO), {"front_vehicle_distance_m": gaps}, times)
    assert times.flags.writeable and gaps.flags.writeable
    assert not tl.time_s.flags.writeable and not tl.active.flags.writeable


def test_identical_rules_and_shared_sub_formulas_each_report_their_own_activity():
    # the engine evaluates equal sub-formulas once (one row); every rule still reads its own value
    program = """
    rule "a" trigger always condition front_vehicle_closer_than(10) then follow_dist(12) end
    rule "a again" trigger always condition front_vehicle_closer_than(10) then follow_dist(12) end
    rule "inside a" trigger always condition front_vehicle_closer_than(10) ego_speed_leq(20) then wait end
    """
    ds = run(program, [EMPTY.replace(front_vehicle_distance_m=g, ego_speed_kmh=v) for g, v in [(5, 10), (5, 30), (20, 10)]])
    assert active_rules(ds) == [(0, 1, 2), (0, 1), ()]
    assert ds[0].conflicts == ()  # equal values


def test_replay_checks_its_inputs():
    program = mudrive.parse(STOP)
    with pytest.raises(MudriveRuntimeError, match="commands has 2 ticks for 3 states"):
        replay(program, [EMPTY] * 3, commands=[(), ()])
    with pytest.raises(MudriveRuntimeError, match="purple"):
        replay(mudrive.parse('rule "r" trigger always condition is_traffic_light(red) then stop end'),
               {"traffic_light_color": np.array(["red", "purple"], dtype=object)}, [0.0, 0.1])
    with pytest.raises(MudriveRuntimeError, match="not after the previous tick"):
        replay(program, [EMPTY] * 2, [0.0, 0.0])


def test_hostile_step_arguments_are_clear_errors():
    interp = Interpreter(STOP)  # μDrive text is accepted too
    with pytest.raises(MudriveRuntimeError, match="expected a mudrive.SensedState"):
        interp.step(42, 0.0)  # type: ignore[arg-type]
    with pytest.raises(MudriveRuntimeError, match="time_s must be a number"):
        interp.step(EMPTY, "soon")  # type: ignore[arg-type]
    with pytest.raises(MudriveRuntimeError, match="unknown command event 1"):
        interp.step(EMPTY, 0.0, commands={1})  # type: ignore[arg-type]
    with pytest.raises(mudrive.SensedStateError, match="must be true or false"):
        interp.step({"in_lane": "maybe"}, 0.0)
    assert interp.tick == 0  # nothing was consumed by the refused calls
    assert interp.step(EMPTY, 0.0, commands="stopping").active == (0,)
