"""The search proposer: its building blocks from the spec and the catalogue, and searches verified in the simulator."""

from __future__ import annotations

import math

import pytest

import mudrive
import stlrobust
from fixdrive_core import scenarios
from fixdrive_core.config import SearchConfig
from fixdrive_core.errors import FixdriveInputError, ProposalError
from fixdrive_core.protocols import RepairProposer, RepairRequest
from fixdrive_core.scenarios.specs import spec_text
from fixdrive_core.search import SearchProposer, actions_for, conditions_for, spec_atoms
from fixdrive_core.verify import Verifier
from mudrive.parameters import APOLLO_9_DEFAULTS
from mudrive.state import FIELD_NAMES, LAWBREAKER_SENSED, SensedState


def test_atoms_of_the_yellow_light_rule_name_its_signals_and_constants():
    spec = stlrobust.compile(spec_text("law38"))
    atoms = spec_atoms(spec.definitions["law38_sub2_2"])
    signals = {s for s, _ in atoms}
    assert {"trafficLightAhead.color", "stoplineAhead", "currentLane.number", "speed"} <= signals
    assert ("stoplineAhead", 3.5) in atoms and ("speed", 0.5) in atoms


def test_every_mapped_sensed_variable_exists():
    # the table maps LawBreaker signals to sensed variables; a typo would silently drop a guard
    known = set(FIELD_NAMES)
    for signal, variables in LAWBREAKER_SENSED.items():
        assert set(variables) <= known, signal
    assert set(stlrobust.compile(spec_text(*scenarios.SPECS)).signals) <= set(LAWBREAKER_SENSED) | {
        "isTurningAround", "speedLimit.lowerLimit", "speedLimit.upperLimit", "NPCAhead.speed"
    }


def test_conditions_come_from_the_atoms_and_the_scene_at_the_moments():
    cat = mudrive.default_catalogue()
    atoms = (("trafficLightAhead.color", 2.0), ("stoplineAhead", 3.5), ("speed", 0.5))
    near = SensedState(ego_speed_kmh=40.0, traffic_light_distance_m=21.0, traffic_light_color="green")
    viol = SensedState(ego_speed_kmh=38.0, traffic_light_distance_m=3.0, traffic_light_color="yellow")
    conds = {c.name: c for c in conditions_for(atoms, near, viol, cat)}
    assert conds["is_traffic_light"].args == ("yellow",)
    # the distance threshold covers the near miss (21 m), rounded up to 5 m
    assert conds["traffic_light_distance_leq"].args == (25.0,)
    # the stop-sign reading of stoplineAhead is dropped: there is no stop sign (inf)
    assert "stop_sign_distance_leq" not in conds
    # speed conditions keep the ego in its speed band: ≤ rounds up, ≥ rounds down
    assert conds["ego_speed_leq"].args == (45.0,) and conds["ego_speed_geq"].args == (35.0,)
    for c in conds.values():
        mudrive.check(mudrive.parse(f'rule "r" trigger always condition {c.text()} then stop end'))


def test_a_flag_condition_is_built_only_when_it_held_at_the_violation():
    cat = mudrive.default_catalogue()
    atoms = (("isTrafficJam", 1.0),)
    jam = SensedState(junction_jammed=True)
    assert [c.text() for c in conditions_for(atoms, SensedState(), jam, cat)] == ["is_jam(true)"]
    assert conditions_for(atoms, SensedState(), SensedState(), cat) == ()


def test_actions_cover_the_whole_catalogue_and_move_away_from_the_defaults():
    cat = mudrive.default_catalogue()
    actions = actions_for(cat, APOLLO_9_DEFAULTS, speed_constants_kmh=(30.0,), ego_speed_kmh=40.0)
    assert {a.name for a in actions} == set(cat.names("action"))
    for a in actions:
        mudrive.check(mudrive.parse(f'rule "r" trigger always condition is_jam(true) then {a.text()} end'))
        if a.sets is not None and a.args and isinstance(a.args[0], float) and a.default is not None and not isinstance(a.default, bool):
            assert not math.isclose(a.args[0], a.default), a
    speeds = {a.args[0] for a in actions if a.name == "max_plan_speed"}
    assert 28.0 in speeds  # the law's 30 km/h less a margin


def test_the_proposer_satisfies_the_protocol_and_needs_a_simulator():
    prop = SearchProposer()
    assert isinstance(prop, RepairProposer) and prop.name == "search"
    scen = scenarios.load("S6")
    with pytest.raises(ProposalError, match="no simulator"):
        prop.propose(_request(scen, seed=0)[0], 3)


def _request(scen, seed: int):
    from fixdrive_core.localise import localise_record
    from fixdrive_core.sim import simulate

    record = simulate(scen, seed).record
    loc, _ = localise_record(record, stlrobust.compile(scen.spec))
    return RepairRequest(record=record, moments=loc.broken[0], defaults=APOLLO_9_DEFAULTS, formula=scen.spec), loc


def test_a_request_without_a_violation_is_refused():
    scen = scenarios.load("straight_40kmh_1lane")
    from fixdrive_core.localise import localise_record
    from fixdrive_core.sim import simulate

    record = simulate(scen, 0).record
    loc, _ = localise_record(record, stlrobust.compile(scen.spec))
    lm = loc.laws[0]
    assert not lm.violated
    ver = Verifier(scen, scen.spec, seeds=(0,))
    with pytest.raises(FixdriveInputError, match="not violated"):
        SearchProposer(ver).propose(RepairRequest(record=record, moments=lm, formula=scen.spec), 2)


@pytest.fixture(scope="module")
def fog_search():
    scen = scenarios.load("S6")
    request, _ = _request(scen, seed=0)
    ver = Verifier(scen, scen.spec, law=request.law, seeds=(0, 1, 2))
    prop = SearchProposer(ver, config=SearchConfig(budget_runs=50, confirm_seeds=3))
    return scen, request, ver, prop.propose(request, 4)


def test_search_finds_a_checked_program_that_passes_every_seed_within_its_budget(fog_search):
    scen, request, ver, proposals = fog_search
    assert proposals.candidates and len(proposals.candidates) <= 4
    assert proposals.runs <= 50 and proposals.tried
    best = proposals.candidates[0]
    mudrive.check(best.program)
    assert mudrive.parse(best.text) == best.program
    summary = ver.evaluate([best.text])[0]
    assert summary.passes == summary.runs == 3
    assert best.rationale and best.provenance.proposer == "search"
    # the law's robustness rises from violated to satisfied
    base = ver.evaluate([None])[0]
    assert base.passes == 0 and summary.min_robustness > 0 >= max(v.robustness for v in base.verdicts)


def test_search_ignores_the_scenario_name_description_and_hints(fog_search):
    scen, request, _, proposals = fog_search
    renamed = scen.model_copy(update={"name": "anonymous", "title": "", "description": "", "repair_hint": "cruise_speed(1)"})
    ver = Verifier(renamed, renamed.spec, law=request.law, seeds=(0, 1, 2))
    again = SearchProposer(ver, config=SearchConfig(budget_runs=50, confirm_seeds=3)).propose(request, 4)
    assert [c.text for c in again.candidates] == [c.text for c in proposals.candidates]


def test_context_takes_the_manoeuvre_at_the_violation_when_the_moment_had_none():
    # a left turn is planned only inside the junction: at the near miss the car has not turned yet
    from fixdrive_core.search import context_conditions

    cat = mudrive.default_catalogue()
    near = SensedState(junction_distance_m=3.0, turn_type="none", oncoming_vehicle_distance_m=22.0)
    viol = SensedState(junction_distance_m=0.0, in_junction=True, turn_type="left", oncoming_vehicle_distance_m=0.0)
    texts = [c.text() for c in context_conditions(near, viol, cat)]
    assert "turning(left)" in texts and "in_junction" in texts
    # the road user is valued at the moment only (at a collision the other vehicle is no longer ahead)
    assert "oncoming_vehicle_dist_leq(25)" in texts
    # the approach reads the moment alone
    late = [c.text() for c in context_conditions(near, viol, cat, at_violation=False)]
    assert "turning(left)" not in late and "in_junction" not in late


@pytest.fixture(scope="module")
def left_turn_search():
    scen = scenarios.load("S1")
    request, _ = _request(scen, seed=0)
    ver = Verifier(scen, scen.spec, law=request.law, seeds=tuple(range(5)))
    prop = SearchProposer(ver)
    return request, ver, prop, prop.propose(request, 4)


def test_the_law_s_road_user_is_paired_with_the_manoeuvre_at_the_violation(left_turn_search):
    request, _, prop, _ = left_turn_search
    sit = prop.situation(request)
    cat = prop.catalogue
    users = [c for c in sit["conditions"] if cat.condition(c.name).sensed.sensed == "oncoming_vehicle_distance_m"]
    turns = [c for c in sit["context"] if c.name == "turning"]
    assert users and turns and turns[0].args == (sit["violation"].turn_type,)
    assert (users[0], turns[0]) in prop.guards(sit["conditions"], sit["context"], sit["approach"])


def test_a_collision_at_a_left_turn_is_repaired_where_the_oncoming_vehicle_is(left_turn_search):
    # passes under `always` (a slower car everywhere) do not end the screen early: the guarded
    # manoeuvres come in its later rounds, and the search returns a situational repair first
    request, ver, _, proposals = left_turn_search
    best = proposals.candidates[0]
    (rule,) = best.program.rules
    sensed = {mudrive.default_catalogue().condition(c.name).sensed.sensed for c in rule.conditions}
    assert "oncoming_vehicle_distance_m" in sensed or "oncoming_vehicle_time_s" in sensed
    summary = ver.evaluate([best.text])[0]
    assert summary.passes == summary.runs == 5


def test_visibility_guards_only_weather_that_limits_it():
    # clear weather reports its nominal visibility (100 m): `visibility_leq(105)` would hold everywhere
    cat = mudrive.default_catalogue()
    atoms = (("visibility", 50.0),)
    clear = SensedState(visibility_m=100.0)
    assert "visibility_leq" not in {c.name for c in conditions_for(atoms, clear, clear, cat)}
    fog = SensedState(visibility_m=40.0, foggy=True)
    conds = {c.name: c for c in conditions_for(atoms, fog, fog, cat)}
    assert conds["visibility_leq"].args == (45.0,) and "is_foggy" in conds


def test_passing_guards_are_tried_again_with_narrower_thresholds(left_turn_search):
    import re

    _, _, _, proposals = left_turn_search
    tried = {t["program"]: t for t in proposals.tried}
    narrowed = [t for t in proposals.tried if t["stage"] == "narrow"]
    assert narrowed
    passing = [p for p, t in tried.items() if t["pass_rate"] == 1.0 and "condition" in p]

    def thresholds(text):
        return {m.group(1): float(m.group(2)) for m in re.finditer(r"(\w+_leq)\(([\d.]+)\)", text)}

    for t in narrowed:
        mine = thresholds(t["program"])
        # each comes from a passing guard with one threshold lowered and the rest kept
        assert any(
            set(mine) == set(thresholds(p)) and sum(mine[k] < thresholds(p)[k] for k in mine) == 1 and all(mine[k] <= thresholds(p)[k] for k in mine)
            for p in passing
        ), t["program"]
