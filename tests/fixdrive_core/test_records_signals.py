"""Scene -> signal conversion on generated scenes: the two profiles against each other,
and the batched agent geometry against a one-pair-at-a-time reference."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from fixdrive_core.records.geometry import ahead_rectangle, box_corners, polygon_distance, polygons_overlap
from fixdrive_core.records.signals import SIGNAL_NAMES, scene_signals, to_trace
from fixdrive_core.scene import (
    Agent,
    AgentType,
    Box,
    Ego,
    LightColor,
    PlannedTurn,
    RoadContext,
    Scene,
    TrafficLightState,
    TurnSignal,
    Weather,
)

coord = st.floats(-60, 60)
boxes = st.builds(Box, coord, coord, st.floats(-math.pi, math.pi), st.floats(1, 6), st.floats(0.5, 2.5))
distance = st.one_of(st.none(), st.floats(0, 150), st.just(math.inf))


@st.composite
def scenes(draw, with_distances=True):
    agents = draw(
        st.lists(
            st.builds(
                Agent,
                id=st.text(min_size=1, max_size=3),
                type=st.sampled_from(AgentType),
                box=boxes,
                speed_mps=st.floats(0, 30),
                distance_to_ego_m=st.one_of(st.none(), st.floats(0, 100)) if with_distances else st.none(),
            ),
            max_size=4,
        )
    )
    return Scene(
        time_s=0.0,
        ego=Ego(
            box=draw(boxes),
            speed_mps=draw(st.floats(0, 40)),
            turn_signal=draw(st.sampled_from(TurnSignal)),
            planned_turn=draw(st.sampled_from(PlannedTurn)),
            fog_light=draw(st.booleans()),
            hazard_lights=draw(st.booleans()),
        ),
        agents=tuple(agents),
        traffic_lights=tuple(
            draw(st.lists(st.builds(TrafficLightState, id=st.just("s"), color=st.sampled_from(LightColor),
                                    stop_line_distance_m=st.one_of(st.none(), st.floats(0, 100))), max_size=2))
        ),
        road=draw(st.builds(RoadContext, junction_ahead_m=distance, stop_line_ahead_m=distance,
                            crosswalk_ahead_m=distance, lane_number=st.one_of(st.none(), st.integers(0, 5)),
                            lane_turn=st.one_of(st.none(), st.integers(0, 7)))),
        weather=draw(st.builds(Weather, snow=st.floats(0, 1), visibility_m=st.floats(0, 500))),
    )


SENTINEL = {"crosswalkAhead": 200.0, "junctionAhead": 200.0, "stoplineAhead": 200.0, "stopSignAhead": 200.0,
            "NPCAhead": 1000.0, "NearestNPC": 1000.0, "NPCOpposite": 1000.0, "dest": 1000.0}


@given(scenes())
def test_profiles_agree_except_where_documented(scene):
    lb = scene_signals(scene, profile="lawbreaker")
    fixed = scene_signals(scene, profile="corrected")
    assert tuple(lb) == tuple(fixed) == SIGNAL_NAMES
    assert not any(math.isnan(v) for v in (*lb.values(), *fixed.values()))
    assert lb["turnSignal"] == float(fixed["turnSignal"] != 0)
    for name in ("crosswalkAhead", "junctionAhead", "stoplineAhead", "stopSignAhead", "NPCAhead", "dest"):
        assert lb[name] == (SENTINEL[name] if math.isinf(fixed[name]) else fixed[name]), name
    assert all(0.0 <= v < 1000.0 or v == 1000.0 for k, v in lb.items() if k in SENTINEL)
    for name in ("speed", "acc", "gear", "direction", "currentLane.number", "NPCAhead.speed", "signalAhead"):
        assert lb[name] == fixed[name], name
    assert lb["currentLane.direction"] == 0 and lb["snow"] == 0 and lb["visibility"] == 100
    assert fixed["snow"] == scene.weather.snow and fixed["currentLane.direction"] == (scene.road.lane_turn or 0)
    if not scene.traffic_lights:
        assert lb["trafficLightAhead.color"] == 3 and fixed["trafficLightAhead.color"] == 0


def reference_roles(scene: Scene, lawbreaker: bool) -> dict[str, float]:
    """NPCAhead / NearestNPC / NPCOpposite, one agent at a time with the plain polygon code."""
    ego = box_corners(scene.ego.box)
    ahead = ahead_rectangle(scene.ego.box, 200.0)
    near = ahead_rectangle(scene.ego.box, 30.0)
    best = {"NPCAhead": math.inf, "NearestNPC": math.inf, "NPCOpposite": math.inf}
    for a in scene.agents:
        poly = box_corners(a.box)
        d = polygon_distance(ego, poly) if a.distance_to_ego_m is None else a.distance_to_ego_m
        vehicle = a.type == AgentType.VEHICLE
        if vehicle or not lawbreaker:
            best["NearestNPC"] = min(best["NearestNPC"], d)
        if vehicle and polygons_overlap(ahead, poly):
            best["NPCAhead"] = min(best["NPCAhead"], d)
        turned = abs(math.remainder(a.box.heading_rad - scene.ego.box.heading_rad, 2 * math.pi)) > 3 * math.pi / 4
        if vehicle and turned and polygons_overlap(near, poly):
            best["NPCOpposite"] = min(best["NPCOpposite"], d)
    return best


@given(st.lists(scenes(with_distances=False), min_size=1, max_size=4), st.booleans())
def test_batched_agent_roles_equal_the_plain_reference(scene_list, lawbreaker):
    scene_list = [Scene(float(i), s.ego, s.agents) for i, s in enumerate(scene_list)]
    trace = to_trace(scene_list, profile="corrected" if not lawbreaker else "lawbreaker")
    for i, scene in enumerate(scene_list):
        ref = reference_roles(scene, lawbreaker)
        for role, value in ref.items():
            expected = (1000.0 if lawbreaker else math.inf) if math.isinf(value) else value
            np.testing.assert_allclose(trace[role][i], expected, rtol=0, atol=1e-9, err_msg=role)


@st.composite
def crowded_scenes(draw):
    """Agents ahead on the ego's lane or coming the other way, with tied given distances."""
    ego = Ego(box=Box(0.0, 0.0, 0.0, 4.7, 2.06), speed_mps=10.0)
    agents = tuple(
        Agent(
            id=f"a{k}",
            type=draw(st.sampled_from(AgentType)),
            box=Box(draw(st.floats(-10, 60)), draw(st.sampled_from([0.0, 3.5, 20.0])), draw(st.sampled_from([0.0, math.pi])), 4.5, 2.0),
            speed_mps=float(k),  # tells which agent a role took
            distance_to_ego_m=draw(st.sampled_from([None, 2.0, 5.0, 5.0, math.inf])),
        )
        for k in range(draw(st.integers(0, 6)))
    )
    return Scene(time_s=0.0, ego=ego, agents=agents)


@given(st.lists(crowded_scenes(), min_size=1, max_size=5), st.booleans())
def test_each_role_takes_the_first_of_the_nearest_agents_and_its_speed(scene_list, lawbreaker):
    scene_list = [Scene(float(i), s.ego, s.agents) for i, s in enumerate(scene_list)]
    profile = "lawbreaker" if lawbreaker else "corrected"
    trace = to_trace(scene_list, profile=profile)
    none_m = 1000.0 if lawbreaker else math.inf
    for i, scene in enumerate(scene_list):
        ego = box_corners(scene.ego.box)
        ahead, near = ahead_rectangle(scene.ego.box, 200.0), ahead_rectangle(scene.ego.box, 30.0)
        best = {role: (math.inf, 0.0) for role in ("NPCAhead", "NearestNPC", "NPCOpposite")}
        for a in scene.agents:  # in order: a later agent at the same distance does not replace
            poly = box_corners(a.box)
            d = polygon_distance(ego, poly) if a.distance_to_ego_m is None else a.distance_to_ego_m
            vehicle = a.type == AgentType.VEHICLE
            turned = abs(math.remainder(a.box.heading_rad - scene.ego.box.heading_rad, 2 * math.pi)) > 3 * math.pi / 4
            tests = {"NearestNPC": vehicle or not lawbreaker, "NPCAhead": vehicle and polygons_overlap(ahead, poly),
                     "NPCOpposite": vehicle and turned and polygons_overlap(near, poly)}
            for role, ok in tests.items():
                if ok and d < best[role][0]:
                    best[role] = (d, a.speed_mps)
        for role, (d, speed) in best.items():
            expected = none_m if math.isinf(d) else d
            np.testing.assert_allclose(trace[role][i], expected, rtol=0, atol=1e-9, err_msg=role)
            assert trace[f"{role}.speed"][i] == speed, role
