"""Physics sanity of the built-in simulator: continuity, acceleration bounds, the distances the parameters set."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fixdrive_core.scenarios import load
from fixdrive_core.scenarios.schema import Scenario
from fixdrive_core.sim import FixedController, simulate
from fixdrive_core.sim.engine import DT_S, WHEELBASE_M
from fixdrive_core.sim.planner import CENTRIPETAL_MPS2, COMFORT_DECEL_MPS2, MAX_ACCEL_MPS2, MAX_DECEL_MPS2
from mudrive.parameters import APOLLO_9_DEFAULTS

SAMPLE = ["S1", "S3", "S5", "S7", "left_lights_traffic", "lane_change_right_traffic2", "pedestrian_crossing_right_50", "pass_stopped_vehicle_120m"]


@pytest.fixture(scope="module", params=SAMPLE)
def run(request):
    return simulate(load(request.param), 1)


def test_nothing_teleports(run):
    scenes = run.record.scenes
    ego = np.array([(s.ego.box.x_m, s.ego.box.y_m, s.ego.speed_mps) for s in scenes])
    step = np.hypot(np.diff(ego[:, 0]), np.diff(ego[:, 1]))
    vmax = np.maximum(ego[:-1, 2], ego[1:, 2])
    # lateral motion adds at most lane width / 8 m per metre driven (the lane-change rate)
    assert (step <= vmax * DT_S * 1.1 + 1e-6).all()
    ids = [a.id for a in scenes[0].agents]
    for k, aid in enumerate(ids):
        pts = np.array([(s.agents[k].box.x_m, s.agents[k].box.y_m, s.agents[k].speed_mps) for s in scenes])
        assert all(s.agents[k].id == aid for s in scenes)
        d = np.hypot(np.diff(pts[:, 0]), np.diff(pts[:, 1]))
        v = np.maximum(pts[:-1, 2], pts[1:, 2])
        assert (d <= v * DT_S * 1.1 + 0.1 * DT_S + 1e-6).all(), aid


def test_accelerations_stay_within_the_vehicle_limits(run):
    v = np.array([s.ego.speed_mps for s in run.record.scenes])
    a = np.diff(v) / DT_S
    assert a.max() <= MAX_ACCEL_MPS2 + 1e-9
    assert a.min() >= -MAX_DECEL_MPS2 - 1e-9
    assert (v >= 0).all()
    assert run.metrics.max_accel_mps2 <= MAX_DECEL_MPS2 + 1e-9


def test_speed_never_exceeds_cruise_or_the_curve_limit(run):
    scenes = run.record.scenes
    cruise = APOLLO_9_DEFAULTS.cruise_speed_mps
    assert max(s.ego.speed_mps for s in scenes) <= cruise + 1e-6
    # the curve limit √(a_c / κ) (Apollo's max_centric_acceleration_limit), κ the path
    # curvature the ego follows: the engine records it as the steering-wheel angle
    # atan(κ · wheelbase), ratio 16
    kappa = np.array([abs(math.tan(math.radians(s.ego.steering_deg / 16.0))) / WHEELBASE_M for s in scenes])
    speed = np.array([s.ego.speed_mps for s in scenes])
    curved = kappa > 1e-6
    limit = np.sqrt(CENTRIPETAL_MPS2 / kappa[curved])
    # 10 % on the lateral acceleration (√1.1 on speed): the braking envelope is sampled per tick
    assert (speed[curved] <= limit * math.sqrt(1.1)).all()
    if any(s.ego.planned_turn != 0 and s.road.in_junction for s in scenes):
        # a turn through a junction: the curve limit binds (it is below cruise), so the check is not idle
        assert curved.any() and limit.min() < cruise


def test_turning_speed_respects_the_centripetal_limit():
    out = simulate(load("left_lights"), 0)
    turning = [s for s in out.record.scenes if s.ego.planned_turn == 1 and s.road.in_junction]
    assert turning
    # lateral acceleration v²·κ, with κ from the recorded steering-wheel angle (ratio 16, wheelbase 2.8 m)
    lateral = [s.ego.speed_mps**2 * abs(math.tan(math.radians(s.ego.steering_deg / 16.0))) / 2.8 for s in turning]
    assert max(lateral) <= CENTRIPETAL_MPS2 * 1.1
    # and on the arc itself (radius 11.5 + 1.75 m) the speed is the curve limit
    assert max(s.ego.speed_mps for s in turning[len(turning) // 3 :]) == pytest.approx(math.sqrt(CENTRIPETAL_MPS2 * 13.25), abs=0.15)


@pytest.mark.parametrize("stop_m", [1.0, 5.0])
def test_red_light_stop_distance_is_the_parameter(stop_m):
    params = APOLLO_9_DEFAULTS.replace(traffic_light_stop_distance_m=stop_m)
    data = load("through_red_then_green_traffic").model_dump(mode="json")
    data["layout"]["lights"]["south"] = {"phases": [["red", 18.0], ["green", 60.0]]}
    out = simulate(Scenario.model_validate(data), 0, FixedController(params))
    stopped = [s for s in out.record.scenes if s.ego.speed_mps < 0.05 and s.traffic_lights and s.traffic_lights[0].color == 1]
    assert stopped
    assert stopped[-1].road.stop_line_ahead_m == pytest.approx(stop_m, abs=0.35)


def test_following_gap_is_apollos_time_buffer():
    out = simulate(load("following_30kmh_gap25"), 0)
    steady = [s for s in out.record.scenes if 15.0 <= s.time_s <= 25.0]
    for s in steady:
        gap = s.agents[0].distance_to_ego_m
        want = max(APOLLO_9_DEFAULTS.follow_time_buffer_s * s.ego.speed_mps, APOLLO_9_DEFAULTS.follow_min_distance_m)
        assert gap == pytest.approx(want, rel=0.15)


def test_max_planning_speed_caps_the_speed():
    params = APOLLO_9_DEFAULTS.replace(max_planning_speed_kmh=25.0)
    out = simulate(load("straight_60kmh_1lane_oncoming"), 0, FixedController(params))
    assert out.metrics.max_speed_mps * 3.6 <= 25.0 + 1e-6
    assert out.metrics.max_speed_mps * 3.6 > 24.0


@pytest.mark.parametrize("field", ["cruise_speed_kmh", "max_planning_speed_kmh", "expected_speed_kmh"])
def test_a_lowered_speed_reference_is_reached_at_the_comfortable_deceleration(field):
    # a rule that lowers the cruise speed from 40 to 20 km/h while the car drives at 40: the car slows
    # at the comfortable deceleration (Apollo's speed optimiser weighs the reference speed, it does not
    # brake at the vehicle's maximum for it), so the judge's harder-braking test does not reject it
    scen = load("straight_40kmh_1lane")
    scen = scen.model_copy(update={"ego": scen.ego.model_copy(update={"start_speed_kmh": 40.0})})
    out = simulate(scen, 0, FixedController(APOLLO_9_DEFAULTS.replace(**{field: 20.0})))
    speeds = np.array([sc.ego.speed_mps for sc in out.record.scenes])
    assert speeds[0] * 3.6 > 35.0
    times = np.array([sc.time_s for sc in out.record.scenes])
    half = len(speeds) // 2  # the first half: the slow-down, not the stop at the destination
    assert (np.diff(speeds[:half]) / np.diff(times[:half])).min() >= -COMFORT_DECEL_MPS2 - 1e-6
    assert abs(speeds[half] * 3.6 - 20.0) < 1.0


def test_a_collision_ends_the_run_with_the_boxes_touching():
    out = simulate(load("S1"), 0)
    assert out.outcome == "collision"
    assert min(a.distance_to_ego_m for a in out.record.scenes[-1].agents) == 0.0
    assert all(min(a.distance_to_ego_m for a in s.agents) > 0.0 for s in out.record.scenes[:-1])


def test_scene_context_is_filled_for_the_signal_converter():
    scene = simulate(load("S4"), 0).record.scenes[0]
    road = scene.road
    assert road.lane_number == 2 and road.junction_ahead_m is not None and math.isfinite(road.junction_ahead_m)
    assert road.stop_line_ahead_m is not None and road.in_junction is False and road.is_traffic_jam is False
    assert scene.traffic_lights and scene.traffic_lights[0].stop_line_distance_m is not None
    assert all(a.distance_to_ego_m is not None for a in scene.agents)
    assert scene.destination_distance_m is not None and scene.destination_distance_m > 0
