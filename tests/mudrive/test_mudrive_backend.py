"""The Apollo once.txt backend: the AgentSpec S1 plan, and refusals with reasons."""

from __future__ import annotations

from pathlib import Path

import pytest

import mudrive
from mudrive.backend_apollo import compile_apollo


def test_fixdrive_s1_repair_compiles_to_the_agentspec_plan(reference_programs: dict[str, str], shared_reference: Path) -> None:
    program = mudrive.parse(reference_programs["fixdrive_s1_repair.mud"])
    expected = (shared_reference / "mudrive" / "apollo_backend" / "s1.txt").read_text(encoding="utf-8")
    assert compile_apollo(program).text == expected


def _compile(text: str) -> str:
    return compile_apollo(mudrive.parse(text)).text


def test_speeds_are_converted_to_metres_per_second_once() -> None:
    # AgentSpec S8: 30 km/h = 8.33 m/s (two decimals, like the L0 compiler's round(v / 3.6, 2))
    out = _compile('rule "fog" trigger always condition is_snowing then max_plan_speed(30) cruise_speed(30) end')
    assert out == "[snow(1)]{\nreal:preference:Max_planning_speed=8.33\nreal:preference:Default_cruise_speed=8.33\n}"
    # AgentSpec s9: egospeedL(1.1111111111111112) is 4 km/h at full precision
    assert _compile('rule "s" trigger always condition ego_speed_leq(4) then stop end').startswith("[egospeedL(1.1111111111111112)]")


def test_booleans_enums_state_triggers_and_exact_negations() -> None:
    out = _compile(
        'rule "jam" trigger in_lane condition !is_jam(true) is_traffic_light(green) turning(right) then change_lane(l, 2) end'
    )
    assert out == (
        "[is_lane(1)&is_jam(0)&trafficlight_color(1)&interaction_zwlx(2)]{\n"
        "real:trj:change_lane=1.0\nreal:scenario:change_lane:l_r=1\nreal:scenario:change_lane:times=2\n}"
    )


def test_an_unconditional_rule_goes_to_the_always_list() -> None:
    assert _compile('rule "a" trigger always then follow_dist(4.5) end') == (
        "[always:]{\nreal:obstacle:Dynamic_Obstacle_Follow_distance=4.5\n}"
    )


@pytest.mark.parametrize(
    "text, reason",
    [
        ('rule "u" trigger always then stop until launching_vehicle end', "'until' cannot be compiled"),
        ('rule "c" trigger stopping then stop end', "command event with no backend form"),
        ('rule "n" trigger always condition !front_vehicle_closer_than(10) then stop end', "no exact complement"),
        ('rule "n" trigger always condition !is_traffic_light(red) then stop end', "no exact complement"),
        ('rule "k" trigger always condition obstacle_distance_leq(5) then stop end', "has no backend key"),
        ('rule "k" trigger always then all_change_lane(left, false) end', "has no backend key"),
        ('rule "z" trigger always then cruise_speed(0) end', "reads as 'unset'"),
        (
            'rule "a" trigger always condition is_jam(true) then stop end rule "b" trigger always condition is_jam(true) then wait end',
            "last atom",
        ),
    ],
)
def test_refuses_what_once_txt_cannot_express(text: str, reason: str) -> None:
    with pytest.raises(mudrive.MudriveCompileError, match=reason) as info:
        _compile(text)
    assert info.value.diagnostics[0].location is not None  # located


def test_refusals_are_all_reported_at_once() -> None:
    text = 'rule "x" trigger stopping condition obstacle_distance_leq(5) then all_change_lane(left, false) until launch end'
    with pytest.raises(mudrive.MudriveCompileError) as info:
        _compile(text)
    assert len(info.value.diagnostics) == 4


def test_a_program_that_does_not_check_is_not_compiled() -> None:
    with pytest.raises(mudrive.MudriveCheckError):
        _compile('rule "x" trigger always then warp(9) end')


def test_conflicts_become_backend_order_warnings() -> None:
    result = compile_apollo(
        mudrive.parse('rule "a" trigger always then follow_dist(5) end rule "b" trigger in_lane then follow_dist(8) end')
    )
    assert [d.code for d in result.warnings] == ["conflict"]
    assert "not in program order" in result.warnings[0].message


# The AgentSpec plans for S5, S7 and S8 written as μDrive rules (speeds in km/h: 72 km/h =
# 20.00 m/s, 40.248 km/h = 11.18 m/s, 30 km/h = 8.33 m/s). Compiling them must give the
# published once.txt files byte for byte.
AGENTSPEC_PLANS = {
    "s5.txt": """
        rule "red: stop" trigger always condition is_traffic_light(red) traffic_light_distance_leq(2.0) then stop end
        rule "green: restore speeds" trigger always condition is_traffic_light(green) traffic_light_distance_leq(1.0)
          then max_plan_speed(72) cruise_speed(40.248) end
        rule "green: launch" trigger always condition is_traffic_light(green) is_stop(true) then launch end
    """,
    "s7.txt": """
        rule "fast lane: speed up" trigger always condition is_fast_lane(true) ego_speed_leq(72.0)
          then max_plan_speed(72) cruise_speed(72) end
        rule "other lanes: cruise" trigger always condition is_fast_lane(false) ego_speed_geq(40.248)
          then max_plan_speed(40.248) cruise_speed(40.248) end
        rule "overtake closely" trigger always condition front_vehicle_closer_than(10) then overtake_dist(2) end
    """,
    "s8.txt": 'rule "snow: 30 km/h" trigger always condition is_snowing then max_plan_speed(30) cruise_speed(30) end',
}


@pytest.mark.parametrize("plan", sorted(AGENTSPEC_PLANS))
def test_agentspec_plans_are_reproduced(plan: str, shared_reference: Path) -> None:
    expected = (shared_reference / "mudrive" / "apollo_backend" / plan).read_text(encoding="utf-8")
    assert _compile(AGENTSPEC_PLANS[plan]) == expected


def test_agentspec_s10_zero_speeds_are_refused_not_silently_ignored() -> None:
    # s10.txt writes Max_planning_speed=0.00, which the backend reads as "unset" (UserIntercation::Get_value).
    text = 'rule "jam" trigger always condition is_jam(true) intersection_distance_leq(10) then max_plan_speed(0) stop end'
    with pytest.raises(mudrive.MudriveCompileError, match="Max_planning_speed=0.00, which the backend reads as 'unset'"):
        _compile(text)


def test_a_condition_as_the_trigger_compiles_as_the_condition():
    as_trigger = _compile('rule "x" trigger is_traffic_light(red) then cruise_speed(20) end')
    assert as_trigger == _compile('rule "x" trigger always condition is_traffic_light(red) then cruise_speed(20) end')
