"""Issue 14, the reference driving system: a lane borrow returns to the ego's own lane, takes a gap
in the borrowed lane as long as the pass needs, and wrong-way driving fails a run; the new sensed
variables (an oncoming vehicle, visibility) and the catalogue conditions that read them."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from fixdrive_core.scenarios import load
from fixdrive_core.scenarios.catalog import parse_scenario
from fixdrive_core.sensing import sensed_state
from fixdrive_core.sim import ProgramController, simulate
from fixdrive_core.verify import WRONG_WAY, Task, run_task

VARIANTS = Path(__file__).parent / "fixtures" / "variants"
PASS_WITH_BORROW = 'rule "pass" trigger always condition static_front_dist_leq(15) then borrow_lane end'


def _lateral_m(scene) -> float:
    return scene.ego.box.y_m  # the straight road runs along x


def test_issue_14_after_passing_a_stopped_car_the_ego_is_back_in_its_own_lane():
    out = simulate(load("pass_stopped_vehicle_120m"), 0)
    ys = [_lateral_m(s) for s in out.record.scenes]
    assert out.outcome == "arrived"
    assert max(abs(y - ys[0]) for y in ys) > 2.0  # it did borrow the opposite lane
    assert abs(ys[-1] - ys[0]) < 0.3  # and came back (the rounded offset left it 3.5 m over)
    assert out.metrics.wrong_way_s == 0.0


def _variant(name: str):
    return parse_scenario(json.loads((VARIANTS / f"{name}.json").read_text(encoding="utf-8")), name)


def test_issue_14_a_requested_borrow_passes_a_truck_in_a_gap_of_regular_oncoming_traffic():
    scen = _variant("v8_stationary_truck_regular_oncoming")
    assert simulate(scen, 0).outcome == "stuck"  # 20 m from the light: Apollo's borrow test fails
    for seed in range(3):
        out = simulate(scen, seed, ProgramController(PASS_WITH_BORROW))
        assert out.outcome == "arrived", (seed, out.outcome)
        assert out.metrics.wrong_way_s == 0.0 and out.metrics.min_obstacle_distance_m > 0.2  # beside the truck at the borrow offset, never touching


def test_issue_14_a_right_side_borrow_waits_for_a_vehicle_coming_from_behind():
    data = {
        "name": "right_borrow_from_behind", "kind": "normal", "title": "", "description": "",
        "layout": {"kind": "straight", "length_m": 300, "lanes": 2, "opposite_lanes": 0, "speed_limit_kmh": 60},
        "ego": {"route": {"lane": 1}, "start_s_m": 40, "start_speed_kmh": 30},
        "agents": [
            {"id": "parked", "behaviour": "static", "route": {"lane": 1}, "start_s_m": 110, "parked": True},
            {"id": "from_behind", "behaviour": "idm", "route": {"lane": 0}, "start_s_m": 5, "speed_kmh": 50},
        ],
        "spec": "no_collision = G(~NearestNPC(0.1));\ntrace |= no_collision;\n",
        "jitter": {"time_s": 0.3, "distance_m": 1.0, "speed_kmh": 1.0},
    }
    scen = parse_scenario(data)
    for seed in range(5):
        out = simulate(scen, seed)
        assert out.outcome == "arrived", (seed, out.outcome)


def test_issue_14_wrong_way_driving_is_listed_and_fails_the_run():
    verdict = run_task(Task(load("pass_stopped_vehicle_120m"), 0, None, load("pass_stopped_vehicle_120m").spec))
    assert verdict.passed and WRONG_WAY not in verdict.violated and verdict.metrics["wrong_way_s"] == 0.0


def test_issue_14_the_wrong_way_judge_fires_on_a_run_that_stays_in_the_opposite_lane(monkeypatch):
    # the planner as the issue found it: at the end of a borrow it rounded the offset it had reached
    # (2.5-2.8 m) to a lane, ``d_target = round(d / lane_w) * lane_w``, and so "returned" into the
    # opposite lane; the run is real (the built-in simulator end to end), only that return is the old one
    from fixdrive_core.sim.planner import Planner

    fixed = Planner._lane_borrow

    def old_return(self, s, v, d, params, kinds, agents, fences):
        was = self.borrow_active
        out = fixed(self, s, v, d, params, kinds, agents, fences)
        if was and not self.borrow_active:
            self.d_target = round(d / self._lane_w) * self._lane_w
        return out

    monkeypatch.setattr(Planner, "_lane_borrow", old_return)
    scen = load("pass_stopped_vehicle_120m")
    verdict = run_task(Task(scen, 0, None, scen.spec))
    assert verdict.metrics["wrong_way_s"] > 1.0
    assert not verdict.passed and WRONG_WAY in verdict.violated
    # the spec alone would have passed it: the record names the ego's own lane throughout
    assert all(v > 0 for _, v in verdict.laws)


def test_the_oncoming_vehicle_of_the_left_turn_is_sensed_with_its_gap_and_time():
    out = simulate(load("S1"), 0)
    states = [sensed_state(s) for s in out.record.scenes]
    seen = [st for st in states if math.isfinite(st.oncoming_vehicle_distance_m)]
    assert seen, "the oncoming vehicle is never sensed"
    for st in seen:
        assert st.oncoming_vehicle_speed_kmh >= 0.5 * 3.6
        assert st.oncoming_vehicle_time_s == pytest.approx(st.oncoming_vehicle_distance_m / (st.oncoming_vehicle_speed_kmh / 3.6))
    # a car ahead in the ego's own direction is not oncoming
    lead = simulate(load("following_30kmh_gap25"), 0)
    assert all(math.isinf(sensed_state(s).oncoming_vehicle_distance_m) for s in lead.record.scenes)


def test_a_fog_guarded_repair_acts_in_fog_and_nowhere_else():
    program = 'rule "fog" trigger always condition is_foggy then cruise_speed(28) end'
    scen = load("S6")
    verdict = run_task(Task(scen, 0, program, scen.spec))
    assert verdict.passed
    clear = simulate(load("straight_40kmh_1lane"), 0, ProgramController(program))
    assert clear.metrics.decision_ticks == 0  # in clear weather it changes nothing
    vis = simulate(scen, 0, ProgramController('rule "fog" trigger always condition visibility_leq(50) then cruise_speed(28) end'))
    assert vis.metrics.decision_ticks == vis.metrics.planned_ticks  # visibility 40 m all the way
