"""The checker: every diagnostic kind, all at once, each located."""

from __future__ import annotations

import pytest

import mudrive


def _codes(text: str) -> list[tuple[str, str]]:
    return [(d.severity, d.code) for d in mudrive.diagnose(mudrive.parse(text))]


def test_every_public_program_checks_with_only_the_documented_warnings(reference_programs: dict[str, str]) -> None:
    for name, text in reference_programs.items():
        diagnostics = mudrive.check(mudrive.parse(text, source_name=name))  # raises on any error
        assert {d.code for d in diagnostics} <= {"duplicate-name", "unit", "conflict"}, name
    rule_md = mudrive.check(mudrive.parse(reference_programs["udriver_rules.md"]))
    assert sum(d.code == "duplicate-name" for d in rule_md) == 3  # 3 x "Wait for ...", 2 x "Avoid unsafe ..."
    assert sum(d.code == "unit" for d in rule_md) == 3  # ego_speed_leq(0.5) reads like m/s


def test_errors_are_collected_and_raised_together() -> None:
    text = 'rule "a" trigger nowhere condition is_jam(maybe) then follow_dist(-1) fly end'
    with pytest.raises(mudrive.MudriveCheckError) as info:
        mudrive.check(mudrive.parse(text))
    assert [d.code for d in info.value.diagnostics] == ["unknown-name", "type", "range", "unknown-name"]
    assert all(d.location is not None for d in info.value.diagnostics)
    payload = info.value.to_dict()
    assert payload["error"] == "MudriveCheckError" and len(payload["diagnostics"]) == 4


def test_aliases_check_like_their_canonical_names() -> None:
    text = 'rule "a" trigger always condition traffic_light_color(red) then stop_dist(8) dynamic_obstacle_decrease_ratio(50%) change_lane(r, 1) end'
    assert mudrive.check(mudrive.parse(text)) == ()
    canonical = mudrive.normalize(mudrive.parse(text))
    assert mudrive.format(canonical).splitlines()[4:8] == [
        "  is_traffic_light(red)",
        "then",
        "  obstacle_stop_dist(8)",
        "  obstacle_decrease_ratio(0.5)",
    ]


@pytest.mark.parametrize(
    "conditions",
    [
        "is_jam(true) !is_jam(true)",
        "is_jam(true) is_jam(false)",
        "front_vehicle_closer_than(10) !front_vehicle_closer_than(20)",
        "ego_speed_leq(10) ego_speed_geq(20)",
        "is_traffic_light(red) is_traffic_light(green)",
        "!lane_follow lane_follow",
    ],
)
def test_rules_that_can_never_fire_are_flagged(conditions: str) -> None:
    codes = _codes(f'rule "dead" trigger always condition {conditions} then stop end')
    assert ("warning", "never-fires") in codes


def test_trigger_state_counts_towards_never_firing() -> None:
    assert ("warning", "never-fires") in _codes('rule "x" trigger in_lane condition !in_lane then stop end')


@pytest.mark.parametrize(
    "conditions",
    ["front_vehicle_closer_than(20) !front_vehicle_closer_than(10)", "ego_speed_leq(10) ego_speed_geq(10)", "is_jam(true) in_lane"],
)
def test_satisfiable_rules_are_not_flagged(conditions: str) -> None:
    assert ("warning", "never-fires") not in _codes(f'rule "ok" trigger always condition {conditions} then stop end')


def test_rules_that_fight_over_one_parameter() -> None:
    text = """
    rule "near" trigger always condition front_vehicle_closer_than(10) then follow_dist(10) end
    rule "lane" trigger in_lane then follow_dist(15) end
    """
    diagnostics = mudrive.diagnose(mudrive.parse(text))
    assert [d.code for d in diagnostics] == ["conflict"]
    assert "follow_min_distance_m" in diagnostics[0].message
    assert diagnostics[0].location.line == 3  # the later writer


def test_exclusive_conditions_do_not_fight() -> None:
    text = """
    rule "red" trigger always condition is_traffic_light(red) then traffic_light_stop_dist(5) end
    rule "green" trigger always condition is_traffic_light(green) then traffic_light_stop_dist(1) end
    rule "same" trigger always then traffic_light_stop_dist(5) end
    """
    # red vs green exclude each other; "same" writes red's value, so only green vs same fight
    diagnostics = mudrive.diagnose(mudrive.parse(text))
    assert [d.code for d in diagnostics] == ["conflict"]
    assert "rules 2 ('green') and 3 ('same')" in diagnostics[0].message


def test_templated_parameters_fight_per_side() -> None:
    text = """
    rule "l" trigger always then all_change_lane(left, false) end
    rule "r" trigger always then all_change_lane(right, true) end
    rule "l2" trigger always then all_change_lane(l, true) end
    """
    diagnostics = mudrive.diagnose(mudrive.parse(text))
    assert len(diagnostics) == 1 and "allow_lane_change_left" in diagnostics[0].message


def test_clashing_manoeuvres() -> None:
    text = 'rule "s" trigger always then stop end rule "g" trigger always then launch end'
    assert _codes(text) == [("warning", "conflict")]
    assert _codes('rule "both" trigger always then lane_follow change_lane(left, 1) end') == [("warning", "conflict")]
    assert _codes('rule "fine" trigger always then stop wait end') == []


def test_negation_rules() -> None:
    assert _codes('rule "x" trigger always then stop until !stopping end') == [("error", "negation")]
    assert _codes('rule "x" trigger always then stop until !is_raining end') == []
    assert _codes('rule "x" trigger always condition !is_jam(false) then stop end') == [("warning", "negation")]


def test_any_condition_is_a_level_event_in_trigger_and_until() -> None:
    # issue 17: `until !is_traffic_light(red)` was refused as "unknown event"
    assert _codes('rule "x" trigger always then stop until !is_traffic_light(red) end') == []
    assert _codes('rule "x" trigger always then stop until ego_speed_geq(20) end') == []
    assert _codes('rule "x" trigger is_traffic_light(red) then stop end') == []
    assert _codes('rule "x" trigger traffic_light_distance_leq(30) then stop until !is_traffic_light(red) end') == []
    # its arguments are checked as the condition's are
    assert _codes('rule "x" trigger always then stop until !is_traffic_light(purple) end') == [("error", "enum")]
    assert _codes('rule "x" trigger always then stop until is_traffic_light end') == [("error", "arity")]
    assert _codes('rule "x" trigger always then stop until !no_such_thing end') == [("error", "unknown-name")]


def test_unit_diagnostics() -> None:
    assert _codes('rule "x" trigger always then decrease_ratio(50) end') == [("error", "unit")]
    assert _codes('rule "x" trigger always then decrease_ratio(50%) end') == []
    assert _codes('rule "x" trigger always condition ego_speed_leq(0.5) then stop end') == [("warning", "unit")]


def test_boundaries_are_inclusive() -> None:
    assert _codes('rule "x" trigger always then follow_dist(0) follow_dist(100) end') == [("warning", "conflict")]
    assert _codes('rule "x" trigger always then follow_dist(100.000001) end') == [("error", "range")]


def test_check_accepts_a_catalogue(tmp_path) -> None:
    import json

    from mudrive.catalogue import load_catalogue, resources

    data = json.loads(resources.files("mudrive").joinpath("catalogue.json").read_text())
    data["actions"] = [a for a in data["actions"] if a["name"] != "stop"]
    path = tmp_path / "small.json"
    path.write_text(json.dumps(data))
    program = mudrive.parse('rule "x" trigger always then stop end')
    assert mudrive.check(program) == ()
    with pytest.raises(mudrive.MudriveCheckError, match="unknown action 'stop'"):
        mudrive.check(program, catalogue=load_catalogue(path))


def test_a_check_error_crosses_a_process_boundary() -> None:
    # a worker of a process pool that raises it sends it pickled: it must come back whole
    # (before, rebuilding it from its first message failed, and a pool waiting on it hung)
    import concurrent.futures
    import pickle

    import pytest

    program = 'rule "r" trigger always condition no_such_condition then stop end'
    with pytest.raises(mudrive.MudriveCheckError) as caught:
        mudrive.check(mudrive.parse(program))
    back = pickle.loads(pickle.dumps(caught.value))
    assert type(back) is mudrive.MudriveCheckError
    assert str(back) == str(caught.value) and back.to_dict() == caught.value.to_dict()
    with concurrent.futures.ProcessPoolExecutor(1) as pool:
        future = pool.submit(_check, program)
        with pytest.raises(mudrive.MudriveCheckError, match="no_such_condition"):
            future.result(timeout=60)


def _check(text: str) -> None:
    mudrive.check(mudrive.parse(text))
