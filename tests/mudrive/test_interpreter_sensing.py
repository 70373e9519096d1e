"""The adapters into SensedState: a scene of the shared model, and a trace of LawBreaker signals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fixdrive_core.scene import Agent, AgentType, Box, Ego, LightColor, RoadContext, Scene, TrafficLightState, Weather
from fixdrive_core.sensing import sensed_state
from mudrive.state import (
    FIELD_NAMES,
    LAWBREAKER_EVERYWHERE,
    LAWBREAKER_MEASURED,
    LAWBREAKER_SENSED,
    LAWBREAKER_STAND_INS,
    SensedStateError,
    from_lawbreaker_trace,
    lawbreaker_columns,
)
import stlrobust


def ego_at_origin(speed_mps: float = 10.0) -> Ego:
    return Ego(box=Box(0.0, 0.0, 0.0, 4.7, 2.06), speed_mps=speed_mps, lane_id="lane_1")


def agent(id_: str, x: float, y: float, type_=AgentType.VEHICLE, speed=5.0, static=False) -> Agent:
    return Agent(id_, type_, Box(x, y, 0.0, 4.0, 2.0), speed, is_static=static)


def test_scene_agents_are_sorted_into_sectors_with_polygon_gaps():
    scene = Scene(
        time_s=0.0,
        ego=ego_at_origin(),
        agents=(
            agent("ahead", 20.0, 0.5),  # bearing ~1.4°: front; gap 20 - 2.35 - 2 = 15.65
            agent("ahead far", 40.0, 0.0),
            agent("left", 0.0, 5.0),
            agent("behind", -15.0, 0.0),
            agent("walker", 10.0, -0.2, AgentType.PEDESTRIAN, speed=1.0),
            agent("parked", 8.0, -8.0, static=True, speed=0.0),
        ),
        traffic_lights=(
            TrafficLightState("far", LightColor.GREEN, stop_line_distance_m=80.0),
            TrafficLightState("near", LightColor.RED, stop_line_distance_m=12.0),
        ),
        road=RoadContext(junction_ahead_m=30.0, lane_number=2, is_fast_lane=True),
        weather=Weather(rain=0.3),
    )
    s = sensed_state(scene)
    assert s.front_vehicle_distance_m == pytest.approx(20.0 - 2.35 - 2.0, abs=1e-6)
    assert s.front_vehicle_speed_kmh == pytest.approx(18.0)
    assert s.left_vehicle_distance_m == pytest.approx(5.0 - 1.03 - 1.0, abs=1e-6)
    assert s.back_vehicle_distance_m == pytest.approx(15.0 - 2.35 - 2.0, abs=1e-6)
    assert s.front_pedestrian_distance_m == pytest.approx(10.0 - 2.35 - 2.0, abs=1e-6)
    assert math.isfinite(s.right_static_obstacle_distance_m) and s.front_static_obstacle_distance_m == math.inf
    assert s.front_obstacle_distance_m == s.front_pedestrian_distance_m
    assert (s.traffic_light_color, s.traffic_light_distance_m) == ("red", 12.0)
    assert (s.in_lane, s.in_fast_lane, s.in_junction, s.junction_distance_m) == (True, True, False, 30.0)
    assert s.raining and not s.snowing
    assert s.ego_speed_kmh == pytest.approx(36.0)


def test_an_empty_scene_senses_nothing():
    s = sensed_state(Scene(time_s=0.0, ego=Ego(box=Box(0, 0, 0, 4.7, 2.06), speed_mps=0.0)))
    assert s.front_vehicle_distance_m == math.inf and s.traffic_light_color == "black"
    assert s.ego_stopped and not s.in_lane


def test_inside_a_junction_the_junction_distance_is_zero_and_front_widens():
    scene = Scene(
        time_s=0.0,
        ego=ego_at_origin(),
        agents=(agent("crossing", 10.0, 8.0),),  # bearing ~39°: front only inside a junction
        road=RoadContext(in_junction=True, junction_ahead_m=50.0),
    )
    s = sensed_state(scene)
    assert (s.in_junction, s.junction_distance_m) == (True, 0.0)
    assert math.isfinite(s.front_vehicle_distance_m)
    outside = sensed_state(Scene(time_s=0.0, ego=ego_at_origin(), agents=scene.agents))
    assert outside.front_vehicle_distance_m == math.inf and math.isfinite(outside.left_vehicle_distance_m)


def test_lawbreaker_trace_adapter_maps_each_signal():
    n = 4
    base = {name: np.zeros(n) for name in (
        "speed", "acc", "currentLane.number", "junctionAhead", "stoplineAhead", "signalAhead",
        "trafficLightAhead.color", "stopSignAhead", "crosswalkAhead", "direction", "NPCAhead",
        "NPCAhead.speed", "isTrafficJam", "isLaneChanging", "rain", "snow", "fog",
    )}
    base["speed"] = np.array([0.2, 10.0, 20.0, 30.0])
    base["currentLane.number"] = np.array([2.0, 2.0, 0.0, 1.0])
    base["junctionAhead"] = np.array([40.0, 10.0, 3.0, 200.0])
    base["signalAhead"] = np.array([0.0, 1.0, 1.0, 1.0])
    base["stoplineAhead"] = np.array([50.0, 8.0, 0.0, 200.0])
    base["trafficLightAhead.color"] = np.array([1.0, 1.0, 2.0, 3.0])
    base["NPCAhead"] = np.array([1000.0, 12.0, 6.0, 1000.0])
    base["NPCAhead.speed"] = np.array([0.0, 5.0, 2.5, 0.0])
    base["direction"] = np.array([0.0, 1.0, 2.0, 0.0])
    tr = stlrobust.Trace(np.arange(n) * 0.1, base)
    states = from_lawbreaker_trace(tr, none_beyond_m=200.0)
    assert [s.in_junction for s in states] == [False, False, True, False]
    assert [s.junction_distance_m for s in states] == [40.0, 10.0, 0.0, math.inf]
    assert [s.traffic_light_color for s in states] == ["black", "red", "yellow", "green"]
    assert [s.traffic_light_distance_m for s in states] == [math.inf, 8.0, 0.0, math.inf]
    assert [s.front_vehicle_distance_m for s in states] == [math.inf, 12.0, 6.0, math.inf]
    assert [s.front_vehicle_speed_kmh for s in states] == [0.0, 18.0, 9.0, 0.0]
    assert [s.turn_type for s in states] == ["none", "left", "right", "none"]
    assert [s.ego_stopped for s in states] == [True, False, False, False]
    del base["NPCAhead"]
    with pytest.raises(SensedStateError, match="NPCAhead"):
        lawbreaker_columns(stlrobust.Trace(np.arange(n) * 0.1, base))


# a trace of one ordinary sample: in a two-lane road, a red light's stop line 8 m ahead
_ORDINARY = {
    "speed": 10.0, "acc": 0.0, "currentLane.number": 2.0, "junctionAhead": 40.0, "stoplineAhead": 8.0,
    "signalAhead": 1.0, "trafficLightAhead.color": 1.0, "stopSignAhead": 30.0, "crosswalkAhead": 30.0,
    "direction": 0.0, "NPCAhead": 12.0, "NPCAhead.speed": 5.0, "isTrafficJam": 0.0, "isLaneChanging": 0.0,
    "rain": 0.0, "snow": 0.0, "fog": 0.0, "visibility": 100.0,
}
# another value of each signal, one a driver would see change
_CHANGED = {
    "speed": 20.0, "acc": 1.0, "currentLane.number": 0.0, "junctionAhead": 10.0, "stoplineAhead": 20.0,
    "signalAhead": 0.0, "trafficLightAhead.color": 3.0, "stopSignAhead": 10.0, "crosswalkAhead": 10.0,
    "direction": 1.0, "NPCAhead": 20.0, "NPCAhead.speed": 3.0, "isTrafficJam": 1.0, "isLaneChanging": 1.0,
    "rain": 1.0, "snow": 1.0, "fog": 1.0, "visibility": 40.0,
}


def _columns(**changes: float) -> dict:
    values = {**_ORDINARY, **changes}
    return lawbreaker_columns(stlrobust.Trace(np.array([0.0]), {k: np.array([v]) for k, v in values.items()}))


@pytest.mark.parametrize("signal", sorted(LAWBREAKER_MEASURED))
def test_each_measured_variable_follows_its_lawbreaker_signal(signal):
    # the table the repair search reads says what the adapter derives from each signal: every
    # variable listed moves when the signal does
    before, after = _columns(), _columns(**{signal: _CHANGED[signal]})
    moved = {name for name in before if before[name][0] != after[name][0]}
    assert set(LAWBREAKER_MEASURED[signal]) <= moved, signal


def test_a_lane_count_says_in_a_junction_or_a_lane_never_which_lane():
    # currentLane.number is the number of lanes of the ego's road, 0 in a junction
    # (stlrobust's LAWBREAKER_SIGNALS): no lane count makes the ego's lane the fast one
    for lanes in (0.0, 1.0, 2.0, 3.0):
        cols = _columns(**{"currentLane.number": lanes})
        assert bool(cols["in_junction"][0]) == (lanes == 0.0)
        assert bool(cols["in_lane"][0]) == (lanes > 0.0)
        assert "in_fast_lane" not in cols
    # so the fast lane is at most a stand-in for a law on the lane count, never what the adapter derives
    assert "in_fast_lane" not in LAWBREAKER_MEASURED["currentLane.number"]
    # the scene adapter agrees: the lane count gives in_lane, the road's fast-lane flag in_fast_lane
    for fast in (False, True):
        state = sensed_state(Scene(time_s=0.0, ego=Ego(box=Box(0.0, 0.0, 0.0, 4.7, 2.06), speed_mps=5.0), road=RoadContext(lane_number=2, is_fast_lane=fast)))
        assert state.in_lane and state.in_fast_lane == fast


def test_the_sensed_table_is_the_measured_part_then_the_stand_ins():
    known = set(FIELD_NAMES)
    for signal, variables in LAWBREAKER_SENSED.items():
        assert set(variables) <= known, signal
        measured = tuple(v for v in LAWBREAKER_MEASURED.get(signal, ()) if v not in LAWBREAKER_EVERYWHERE)
        assert variables[: len(measured)] == measured
        assert set(variables[len(measured):]) == set(LAWBREAKER_STAND_INS.get(signal, ())) - LAWBREAKER_EVERYWHERE
        assert len(set(variables)) == len(variables), signal
        assert not set(variables) & LAWBREAKER_EVERYWHERE, signal
    assert set(LAWBREAKER_SENSED) == set(LAWBREAKER_MEASURED) | set(LAWBREAKER_STAND_INS)


def test_the_everywhere_variables_hold_on_an_ordinary_road():
    # a guard on them would act on every tick of ordinary driving: in a lane of a two-lane road, and of a one-lane road
    for lanes in (1.0, 2.0):
        cols = _columns(**{"currentLane.number": lanes})
        assert all(bool(cols[v][0]) for v in LAWBREAKER_EVERYWHERE)
