"""SumoSimulator against real SUMO (libsumo): what SUMO's road users did, checked against the scenario.

Skips, saying why, without the ``sumo`` extra (libsumo and eclipse-sumo's netconvert).
"""

from __future__ import annotations

import pytest

from fixdrive_core.config import PipelineConfig
from fixdrive_core.protocols import SimulationRequest, Simulator
from fixdrive_core.scenarios import load
from fixdrive_core.scenarios.schema import Scenario
from fixdrive_core.scenarios.specs import spec_text
from fixdrive_core.scene import LightColor
from fixdrive_core.sim.lights import PhasePlan
from fixdrive_core.sim.roads import JUNCTION_MARGIN_M
from fixdrive_core.sim.sumo import sumo_available

_WHY = sumo_available()
pytestmark = pytest.mark.skipif(_WHY is not None, reason=f"the sumo extra is absent: {_WHY}")

LANE_W_M = 3.5
H_M = LANE_W_M + JUNCTION_MARGIN_M  # one lane per direction: the junction square's half width


def _sim():
    from fixdrive_core.sim.sumo import SumoSimulator

    return SumoSimulator()


def _scenario(layout: dict, ego: dict, agents: list[dict], **extra) -> Scenario:
    return Scenario.model_validate(
        {"name": "sumo_test", "layout": layout, "ego": ego, "agents": agents, "spec": spec_text("no_collision"), "duration_s": 40, **extra}
    )


def _run(scen: Scenario, seed: int = 0):
    res = _sim().run(SimulationRequest(scenario=scen, seed=seed, time_budget_s=None))
    assert res.error is None, res.error
    return res


def _track(record, agent_id: str) -> list[tuple[float, float, float, float]]:
    """(t, x, y, speed) of one agent over the run, from the record's scenes."""
    out = []
    for scene in record.scenes:
        for a in scene.agents:
            if a.id == agent_id:
                out.append((scene.time_s, a.box.x_m, a.box.y_m, a.speed_mps))
    return out


def test_the_simulator_is_a_simulator_and_the_config_names_it() -> None:
    from fixdrive_core.pipeline import Pipeline
    from fixdrive_core.sim.sumo import SumoSimulator

    assert isinstance(_sim(), Simulator)
    with Pipeline(config=PipelineConfig(simulator="sumo")) as pipe:
        assert isinstance(pipe.simulator, SumoSimulator)


def test_straight_road_idm_follows_scripted_accelerates_static_stands() -> None:
    scen = _scenario(
        {"kind": "straight", "length_m": 600, "lanes": 2, "opposite_lanes": 1, "speed_limit_kmh": 60},
        {"route": {"lane": 1}, "start_s_m": 10, "start_speed_kmh": 0, "destination_s_m": 590},
        [
            # an IDM car in the right lane, free road at first, then behind a broken-down car
            {"id": "idm", "behaviour": "idm", "route": {"lane": 0}, "start_s_m": 60, "speed_kmh": 36},
            {"id": "broken", "behaviour": "static", "route": {"lane": 0}, "start_s_m": 300},
            # a scripted car: stands, then at t = 2 s accelerates at 2 m/s² to 36 km/h
            {"id": "scripted", "behaviour": "scripted", "route": {"lane": 0, "opposite": True}, "start_s_m": 20,
             "speed_kmh": 0, "script": [{"at": {"time_s": 2.0}, "speed_kmh": 36, "accel_mps2": 2.0}]},
        ],
        jitter={"time_s": 0, "distance_m": 0, "speed_kmh": 0},
    )
    res = _run(scen)
    idm, broken, scripted = (_track(res.record, k) for k in ("idm", "broken", "scripted"))
    assert len(idm) > 200
    # the IDM car keeps its lane (lane 0's centre, y = −w·1.5) and moves forward at most at its desired speed
    assert all(abs(y + 1.5 * LANE_W_M) < 0.05 for _, _, y, _ in idm)
    assert all(b[1] >= a[1] - 1e-6 for a, b in zip(idm, idm[1:]))
    assert max(v for *_, v in idm) <= 10.0 + 0.05
    # positions agree with SUMO's speeds (trapezoids over 0.1 s ticks)
    travelled = sum(0.5 * (a[3] + b[3]) * (b[0] - a[0]) for a, b in zip(idm, idm[1:]))
    assert travelled == pytest.approx(idm[-1][1] - idm[0][1], abs=1.0)
    # it stops behind the broken-down car at about SUMO's IDM minimum gap (the scenario's s0 = 2 m)
    assert broken[0][1] == pytest.approx(300.0) and all(p[1:] == broken[0][1:] for p in broken)
    t_end, x_end, _, v_end = idm[-1]
    assert v_end < 0.2
    gap_m = (broken[-1][1] - 2.5) - (x_end + 2.5)
    assert 1.5 < gap_m < 3.5
    # the script: standing until 2 s, then 2 m/s² (SUMO applies the commanded speed one tick later at most)
    at = {round(t, 1): v for t, _, _, v in scripted}
    assert at[1.5] == pytest.approx(0.0, abs=1e-6)
    assert at[4.0] == pytest.approx(2.0 * 2.0, abs=0.45)
    assert at[8.0] == pytest.approx(10.0, abs=0.05)
    # westbound on the opposite lane: x decreases
    assert scripted[-1][1] < scripted[0][1]


def test_signalised_junction_red_holds_the_cross_traffic_and_the_scene_shows_sumos_light() -> None:
    # the ego's light (south) turns yellow at 8 s and red at 11 s, before the ego reaches it; green again at 35 s
    south = {"phases": [["green", 8.0], ["yellow", 3.0], ["red", 24.0], ["green", 40.0]]}
    east = {"phases": [["red", 14.0], ["green", 18.0], ["yellow", 3.0], ["red", 40.0]]}
    scen = _scenario(
        {"kind": "four_way", "arm_length_m": 200, "lanes": 1, "lights": {"south": south, "north": south, "east": east, "west": east}},
        {"route": {"arm": "south", "lane": 0, "movement": "straight"}, "start_s_m": 10, "start_speed_kmh": 30},
        [{"id": "cross", "behaviour": "idm", "route": {"arm": "east", "lane": 0, "movement": "straight"}, "start_s_m": 130, "speed_kmh": 40}],
        jitter={"time_s": 0, "distance_m": 0, "speed_kmh": 0},
        duration_s=80,
    )
    res = _run(scen)
    # the light in every scene is SUMO's, and it follows the scenario's plan
    plan = PhasePlan(scen.layout.lights["south"])
    shown = [(s.time_s, s.traffic_lights[0].color) for s in res.record.scenes if s.traffic_lights]
    assert len(shown) > 300
    assert all(c == LightColor(plan.color(t)) for t, c in shown)
    assert {c for _, c in shown} == {LightColor.GREEN, LightColor.YELLOW, LightColor.RED}
    # the east car (westbound, front = x − 2.5) waits at its red light before the junction square
    cross = _track(res.record, "cross")
    during_red = [p for p in cross if p[0] < 14.0]
    assert all(x - 2.5 >= H_M - 0.3 for _, x, _, _ in during_red)
    assert min(v for *_, v in during_red) < 0.1
    # and crosses once its light is green
    assert any(x < -H_M for t, x, _, _ in cross if t < 32.0)
    # the ego waited at its red light too (the planner, on SUMO's colours), and arrived after the green
    assert res.outcome == "arrived"
    ego_y = [(s.time_s, s.ego.box.y_m + 0.5 * scen.ego.length_m) for s in res.record.scenes]
    assert all(front < -H_M for t, front in ego_y if 11.0 < t < 35.0)


def test_all_way_stop_each_car_stops_before_it_enters() -> None:
    arms = ["south", "east", "north", "west"]
    scen = _scenario(
        {"kind": "four_way", "arm_length_m": 200, "lanes": 1, "stop_signs": arms},
        {"route": {"arm": "south", "lane": 0, "movement": "straight"}, "start_s_m": 10, "start_speed_kmh": 30},
        [
            {"id": "east_car", "behaviour": "idm", "route": {"arm": "east", "lane": 0, "movement": "straight"}, "start_s_m": 150, "speed_kmh": 30},
            {"id": "north_car", "behaviour": "idm", "route": {"arm": "north", "lane": 0, "movement": "straight"}, "start_s_m": 140, "speed_kmh": 30},
        ],
        jitter={"time_s": 0, "distance_m": 0, "speed_kmh": 0},
    )
    res = _run(scen)
    east, north = _track(res.record, "east_car"), _track(res.record, "north_car")
    # distance of each car's front to the junction square along its approach, over time
    entries = []
    for track, front_to_edge in ((east, lambda x, y: (x - 2.5) - H_M), (north, lambda x, y: (y - 2.5) - H_M)):
        entered = next(k for k, (t, x, y, v) in enumerate(track) if front_to_edge(x, y) < 0.0)
        entries.append(track[entered][0])
        # a full stop close to the stop line, before entering (SUMO's all-way stop)
        assert any(v < 0.1 and front_to_edge(x, y) < 3.0 for _, x, y, v in track[:entered])
    # one after the other: they never enter together, and never come close in the junction
    assert abs(entries[0] - entries[1]) >= 1.0
    closest_m = min(((a[1] - b[1]) ** 2 + (a[2] - b[2]) ** 2) ** 0.5 for a, b in zip(east, north))
    assert closest_m > 3.0


def test_pedestrian_on_a_crosswalk_walks_and_cars_give_way() -> None:
    scen = _scenario(
        {"kind": "straight", "length_m": 300, "lanes": 1, "opposite_lanes": 1, "speed_limit_kmh": 50, "crosswalks_m": [150.0]},
        {"route": {"lane": 0}, "start_s_m": 10, "start_speed_kmh": 0, "destination_s_m": 290},
        [
            {"id": "car", "behaviour": "idm", "route": {"lane": 0}, "start_s_m": 100, "speed_kmh": 30},
            {"id": "walker", "type": "pedestrian", "route": {"crossing_m": 150.0}, "speed_kmh": 0,
             "script": [{"at": {"time_s": 4.0}, "speed_kmh": 5.0, "accel_mps2": 1.0}]},
        ],
        jitter={"time_s": 0, "distance_m": 0, "speed_kmh": 0},
    )
    res = _run(scen)
    assert not any("pedestrian" in n for n in res.notes)  # a SUMO person, not the built-in script
    walker, car = _track(res.record, "walker"), _track(res.record, "car")
    # the person stands on the right-hand sidewalk until the script starts, then crosses to the far side
    assert all(v < 0.05 and y < -LANE_W_M for t, _, y, v in walker if t < 3.9)
    assert walker[-1][2] > LANE_W_M
    assert all(abs(x - 150.0) < 2.5 for _, x, _, _ in walker)
    # while the person is on the car's lane, the car's front stays out of the crosswalk (148–152 m)
    on_lane = {round(t, 1) for t, _, y, _ in walker if -LANE_W_M - 0.5 < y < 0.5}
    assert on_lane
    in_crosswalk = [(t, x) for t, x, _, _ in car if round(t, 1) in on_lane and 148.0 < x + 2.5 and x - 2.5 < 152.0]
    assert not in_crosswalk
    # it had to wait for it, and went on afterwards
    assert min(v for t, x, _, v in car if x + 2.5 < 148.5) < 1.0
    assert car[-1][1] > 160.0


def test_same_scenario_and_seed_give_the_same_record_in_sumo() -> None:
    a = _sim().run(SimulationRequest("S3", 4))
    b = _sim().run(SimulationRequest("S3", 4))
    assert a.error is None and b.error is None
    assert a.record == b.record and a.outcome == b.outcome


def test_what_sumo_cannot_do_is_said_in_the_result() -> None:
    res = _sim().run(SimulationRequest("S6", 0, keep_record=True))
    assert res.error is None
    assert any(n.startswith("weather") for n in res.notes)
    assert dict(res.record.meta.attributes)["simulator"] == "sumo"
    assert "weather" in dict(res.record.meta.attributes)["sumo_unsupported"]
    assert not _sim().run(SimulationRequest("S1", 0, keep_record=False)).notes


def test_the_benchmark_situations_arise_in_sumo() -> None:
    # the left turn across the oncoming car (S1) and the stop-sign left turn (S2) still end in a crash at the defaults
    for name in ("S1", "S2"):
        res = _sim().run(SimulationRequest(load(name), 0))
        assert res.outcome == "collision", (name, res.outcome, res.error)


def test_cli_simulate_in_sumo(tmp_path) -> None:
    from typer.testing import CliRunner

    from fixdrive_core.cli import app

    out = CliRunner().invoke(app, ["simulate", "S6", "--seeds", "1", "--simulator", "sumo", "-o", str(tmp_path)])
    assert out.exit_code == 0, out.output
    assert "sumo: weather" in out.output.replace("\n", " ")
    assert len(list(tmp_path.glob("*_seed0.jsonl"))) == 1
    bad = CliRunner().invoke(app, ["simulate", "S6", "--seeds", "1", "--simulator", "carla"])
    assert bad.exit_code != 0 and "unknown simulator" in bad.output


def test_a_process_pool_runs_one_sumo_per_worker_and_agrees_with_serial_runs() -> None:
    from fixdrive_core.sim import LocalExecutor

    # a geometry no earlier test built, so the workers build its network at the same time
    scen = _scenario(
        {"kind": "straight", "length_m": 420, "lanes": 2, "opposite_lanes": 1, "speed_limit_kmh": 50},
        {"route": {"lane": 0}, "start_s_m": 10, "start_speed_kmh": 20},
        [{"id": "lead", "behaviour": "idm", "route": {"lane": 0}, "start_s_m": 60, "speed_kmh": 30, "mobil": True}],
        duration_s=20,
    )
    requests = [SimulationRequest(scenario=scen, seed=s, time_budget_s=None) for s in range(4)]
    pooled = _sim().run_many(requests, LocalExecutor(2))
    serial = _sim().run_many(requests)
    assert [r.error for r in pooled] == [None] * 4
    assert [r.record for r in pooled] == [r.record for r in serial]
