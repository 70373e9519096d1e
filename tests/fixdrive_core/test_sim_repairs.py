"""Parameter changes of the kind FixDrive's repairs make turn the benchmark runs into passes."""

from __future__ import annotations

import pytest

import stlrobust as stl
from fixdrive_core.records.signals import to_trace
from fixdrive_core.scenarios import load
from fixdrive_core.sim import FixedController, simulate
from mudrive.parameters import APOLLO_9_DEFAULTS, Manoeuvre, ManoeuvreRequest

P = APOLLO_9_DEFAULTS


class WaitWhileJammed:
    """A controller that asks to wait while the junction ahead is jammed (the law53 repair)."""

    def reset(self) -> None:
        pass

    def step(self, scene, time_s):
        jammed = bool(scene.road.is_traffic_jam) and not scene.road.in_junction
        return P, ((ManoeuvreRequest(Manoeuvre.WAIT),) if jammed else ())


REPAIRS = {
    "S1": lambda: FixedController(P.replace(cruise_speed_kmh=20.0)),
    "S3": lambda: FixedController(P.replace(cruise_speed_kmh=30.0)),
    "S4": lambda: FixedController(P.replace(cruise_speed_kmh=30.0)),
    "S5": lambda: FixedController(P, (ManoeuvreRequest(Manoeuvre.CHANGE_LANE, "right"),)),
    "S6": lambda: FixedController(P.replace(max_planning_speed_kmh=29.988)),  # 8.33 m/s, the AgentSpec plan
    "S7": WaitWhileJammed,
    "S8": lambda: FixedController(P, (ManoeuvreRequest(Manoeuvre.BORROW_LANE),)),
}


@pytest.mark.parametrize("pid", sorted(REPAIRS))
def test_repair_passes(pid):
    scen = load(pid)
    spec = stl.compile(scen.spec)
    for seed in (0, 5):
        default = spec.robustness(to_trace(simulate(scen, seed).record))
        out = simulate(scen, seed, REPAIRS[pid]())
        rho = spec.robustness(to_trace(out.record))
        assert default <= 0.0 < rho, (pid, seed, default, rho, out.outcome)
        assert out.outcome != "collision"


def test_lane_borrow_without_request_stays_off_near_a_junction_but_works_on_an_open_road():
    # S8's obstacle is within 20 m of the stop line: Apollo's borrow test fails, the ego waits
    assert simulate(load("S8"), 0).outcome == "stuck"
    # the same planner passes a parked car on an open road by itself
    out = simulate(load("pass_parked_vehicle_90m"), 0)
    assert out.outcome == "arrived" and "stop-obstacle" in out.decisions


def test_larger_obstacle_stop_distance_stops_farther_back():
    scen = load("S8")
    gaps = {}
    for dist in (6.0, 10.0):
        out = simulate(scen, 0, FixedController(P.replace(obstacle_stop_distance_m=dist)))
        last = out.record.scenes[-1]
        gaps[dist] = min(a.distance_to_ego_m for a in last.agents if a.is_static)
    assert gaps[6.0] == pytest.approx(6.0, abs=0.6)
    assert gaps[10.0] == pytest.approx(10.0, abs=0.6)


def test_a_mudrive_program_drives_the_simulator():
    from fixdrive_core.sim import ProgramController

    program = 'rule "pass" trigger always condition static_front_dist_leq(15) then borrow_lane end'
    scen = load("S8")
    out = simulate(scen, 0, ProgramController(program))
    assert out.outcome == "arrived"
    assert stl.compile(scen.spec).robustness(to_trace(out.record)) > 0


def test_a_program_text_is_parsed_once_and_its_runs_replay_identically():
    import mudrive

    from fixdrive_core.sim import ProgramController

    text = 'rule "pass" trigger always condition static_front_dist_leq(15) then borrow_lane end'
    first, second = ProgramController(text), ProgramController(text)
    assert first._interp.program is second._interp.program  # the cached, immutable Program
    assert first._interp.program == mudrive.parse(text)
    scen = load("S8")
    a, b = simulate(scen, 1, first), simulate(scen, 1, second)
    assert a.record == b.record and a.decisions == b.decisions
    for _ in range(2):  # a syntax error is raised every time, not cached away
        with pytest.raises(mudrive.MudriveError):
            ProgramController('rule "broken" trigger always then')


@pytest.mark.parametrize(
    "pid, program",
    [
        ("S1", 'rule "slow approach" trigger always condition intersection_distance_leq(60) then cruise_speed(20) end'),
        ("S2", 'rule "yield at the stop sign" trigger always condition stop_sign_distance_leq(5) front_vehicle_closer_than(60) then wait end'),
        ("S6", 'rule "fog" trigger always then max_plan_speed(29.988) end'),
    ],
)
def test_mudrive_repairs_of_the_collision_and_fog_scenarios(pid, program):
    from fixdrive_core.sim import ProgramController

    scen = load(pid)
    spec = stl.compile(scen.spec)
    for seed in (0, 3):
        out = simulate(scen, seed, ProgramController(program))
        assert out.outcome == "arrived"
        assert spec.robustness(to_trace(out.record)) > 0
