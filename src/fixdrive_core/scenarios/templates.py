"""The normal regression suite: situations the reference ADS handles at its defaults, from templates.

Each template is a small function of its knobs; ``normal_suite()`` expands them into ≥ 40
validated scenarios (straight roads, left and right turns with and without lights and
stop signs, following, passing a parked vehicle by lane borrow, pedestrians on crosswalks,
fog on a slow street, route lane changes in traffic, night and rain). Every normal scenario
is judged by the same conjunction: no collision, finish the journey, and the laws 38, 44,
46 and 53 (``NORMAL_SPEC``).
"""

from __future__ import annotations

from .schema import Scenario
from .specs import spec_text

__all__ = ["NORMAL_SPEC", "normal_suite"]

NORMAL_SPEC = spec_text("no_collision", "finish_journey", "law38", "law44", "law46", "law53")

_GREEN = {"phases": [["green", 120.0]]}
_RED = {"phases": [["red", 120.0]]}


def _scenario(name: str, title: str, layout: dict, ego: dict, agents: list[dict] | None = None, **extra) -> Scenario:
    data = {"name": name, "title": title, "kind": "normal", "layout": layout, "ego": ego, "agents": agents or [], "spec": NORMAL_SPEC, **extra}
    return Scenario.model_validate(data)


def _straight(limit_kmh: float, lanes: int, lead: bool, oncoming: bool) -> Scenario:
    agents = []
    if lead:
        agents.append({"id": "lead", "behaviour": "idm", "route": {"lane": 0}, "start_s_m": 70, "speed_kmh": min(limit_kmh, 40) - 5})
    if oncoming:
        agents.append({"id": "oncoming", "behaviour": "idm", "route": {"lane": 0, "opposite": True}, "start_s_m": 40, "speed_kmh": 40})
    name = f"straight_{int(limit_kmh)}kmh_{lanes}lane{'_lead' if lead else ''}{'_oncoming' if oncoming else ''}"
    return _scenario(
        name, "Straight road", {"kind": "straight", "length_m": 260, "lanes": lanes, "opposite_lanes": 1, "speed_limit_kmh": limit_kmh},
        {"route": {"lane": 0}, "start_s_m": 10, "start_speed_kmh": 20}, agents,
    )


def _junction(movement: str, control: str, traffic: bool) -> Scenario:
    lights, signs = {}, []
    if control == "lights":
        lights = {"south": _GREEN, "north": _GREEN, "east": _RED, "west": _RED}
    elif control == "red_then_green":
        cyc = {"phases": [["red", 8.0], ["green", 60.0]]}
        cross = {"phases": [["green", 5.0], ["yellow", 3.0], ["red", 60.0]]}
        lights = {"south": cyc, "north": cyc, "east": cross, "west": cross}
    elif control == "stop_signs":
        signs = ["south", "north", "east", "west"]
    agents = []
    if traffic:
        if control in ("lights", "red_then_green"):
            # cross traffic held at its red light
            agents.append({"id": "cross_waiting", "behaviour": "idm", "route": {"arm": "east", "lane": 0, "movement": "straight"}, "start_s_m": 60, "speed_kmh": 30})
        else:
            # a vehicle leaving ahead on the ego's approach
            agents.append({"id": "ahead", "behaviour": "idm", "route": {"arm": "south", "lane": 0, "movement": movement}, "start_s_m": 75, "speed_kmh": 30})
    name = f"{movement if movement != 'straight' else 'through'}_{control}{'_traffic' if traffic else ''}"
    title = {"straight": "Straight through a junction", "left": "Left turn at a junction", "right": "Right turn at a junction"}[movement]
    return _scenario(
        name, title, {"kind": "four_way", "lanes": 1, "lights": lights, "stop_signs": signs},
        {"route": {"arm": "south", "lane": 0, "movement": movement}, "start_s_m": 40, "start_speed_kmh": 30}, agents,
    )


def _t_junction(movement: str, arm: str) -> Scenario:
    return _scenario(
        f"t_junction_{arm}_{movement}", "T junction", {"kind": "t_junction", "missing_arm": "north", "lanes": 1},
        {"route": {"arm": arm, "lane": 0, "movement": movement}, "start_s_m": 50, "start_speed_kmh": 30},
    )


def _following(lead_kmh: float, gap_m: float) -> Scenario:
    return _scenario(
        f"following_{int(lead_kmh)}kmh_gap{int(gap_m)}", "Following a slower vehicle",
        {"kind": "straight", "length_m": 300, "lanes": 1, "opposite_lanes": 1, "speed_limit_kmh": 60},
        {"route": {"lane": 0}, "start_s_m": 10, "start_speed_kmh": 30},
        [{"id": "lead", "behaviour": "idm", "route": {"lane": 0}, "start_s_m": 10 + gap_m, "speed_kmh": lead_kmh}],
    )


def _overtake_static(at_m: float, parked: bool) -> Scenario:
    return _scenario(
        f"pass_{'parked' if parked else 'stopped'}_vehicle_{int(at_m)}m", "Passing a stationary vehicle by lane borrow",
        {"kind": "straight", "length_m": 300, "lanes": 1, "opposite_lanes": 1, "speed_limit_kmh": 50},
        {"route": {"lane": 0}, "start_s_m": 10, "start_speed_kmh": 30},
        [{"id": "stationary", "behaviour": "static", "route": {"lane": 0}, "start_s_m": at_m, "parked": parked}],
    )


def _pedestrian(from_left: bool, walk_kmh: float) -> Scenario:
    return _scenario(
        f"pedestrian_crossing_{'left' if from_left else 'right'}_{int(walk_kmh * 10)}", "Pedestrian on a crosswalk",
        {"kind": "straight", "length_m": 260, "lanes": 1, "opposite_lanes": 1, "speed_limit_kmh": 50, "crosswalks_m": [150.0]},
        {"route": {"lane": 0}, "start_s_m": 10, "start_speed_kmh": 30},
        [
            {
                "id": "pedestrian", "type": "pedestrian", "route": {"crossing_m": 150.0, "from_left": from_left}, "speed_kmh": 0,
                "script": [{"at": {"ego_s_m": 95.0}, "speed_kmh": walk_kmh, "accel_mps2": 1.0}],
            }
        ],
    )


def _junction_pedestrian() -> Scenario:
    return _scenario(
        "through_lights_crosswalk_pedestrian", "Pedestrian on a junction crosswalk",
        {"kind": "four_way", "lanes": 1, "lights": {"south": _GREEN, "north": _GREEN, "east": _RED, "west": _RED}, "crosswalks": ["north"]},
        {"route": {"arm": "south", "lane": 0, "movement": "straight"}, "start_s_m": 40, "start_speed_kmh": 30},
        [
            {
                "id": "pedestrian", "type": "pedestrian", "route": {"arm": "north", "crossing": True}, "speed_kmh": 0,
                "script": [{"at": {"ego_s_m": 90.0}, "speed_kmh": 5.0, "accel_mps2": 1.0}],
            }
        ],
    )


def _fog(visibility_m: float, traffic: bool) -> Scenario:
    agents = [{"id": "oncoming", "behaviour": "idm", "route": {"lane": 0, "opposite": True}, "start_s_m": 40, "speed_kmh": 25}] if traffic else []
    return _scenario(
        f"fog_{int(visibility_m)}m_slow_street{'_traffic' if traffic else ''}", "Fog on a 28 km/h street",
        {"kind": "straight", "length_m": 220, "lanes": 1, "opposite_lanes": 1, "speed_limit_kmh": 28},
        {"route": {"lane": 0}, "start_s_m": 10, "start_speed_kmh": 20}, agents,
        weather={"fog": 0.8, "visibility_m": visibility_m},
    )


def _lane_change(direction: str, traffic: int) -> Scenario:
    start_lane, target = (1, 0) if direction == "right" else (0, 1)
    agents = [
        {"id": f"target_lane_{k}", "behaviour": "idm", "route": {"lane": target}, "start_s_m": 30 + 45 * k, "speed_kmh": 38, "mobil": True}
        for k in range(traffic)
    ]
    return _scenario(
        f"lane_change_{direction}_traffic{traffic}", "Route lane change in traffic",
        {"kind": "straight", "length_m": 320, "lanes": 2, "opposite_lanes": 0, "speed_limit_kmh": 60},
        {"route": {"lane": start_lane}, "start_s_m": 10, "start_speed_kmh": 30, "target_lane": target}, agents,
    )


def _variant(base: Scenario, suffix: str, **changes) -> Scenario:
    data = base.model_dump(mode="json")
    data.update(changes)
    data["name"] = f"{base.name}_{suffix}"
    return Scenario.model_validate(data)


def normal_suite() -> tuple[Scenario, ...]:
    out: list[Scenario] = []
    for limit, lanes, lead, onc in [(40, 1, False, False), (60, 1, False, True), (60, 2, True, False), (50, 1, True, True), (30, 1, False, False), (60, 3, False, False)]:
        out.append(_straight(limit, lanes, lead, onc))
    for movement in ("straight", "left", "right"):
        for control, traffic in [("lights", False), ("lights", True), ("red_then_green", True), ("stop_signs", False), ("none", False), ("none", True)]:
            out.append(_junction(movement, control, traffic))
    for movement, arm in [("left", "east"), ("right", "west"), ("straight", "east"), ("left", "south"), ("right", "south")]:
        out.append(_t_junction(movement, arm))
    for lead_kmh, gap in [(20, 40), (30, 25), (35, 60)]:
        out.append(_following(lead_kmh, gap))
    for at, parked in [(90, True), (120, False), (160, True)]:
        out.append(_overtake_static(at, parked))
    for from_left, walk in [(False, 5.0), (True, 4.5)]:
        out.append(_pedestrian(from_left, walk))
    out.append(_junction_pedestrian())
    for vis, traffic in [(40, False), (30, True)]:
        out.append(_fog(vis, traffic))
    for direction, traffic in [("right", 0), ("right", 2), ("left", 2)]:
        out.append(_lane_change(direction, traffic))
    out.append(_variant(out[1], "night", time_of_day_h=22.5))
    out.append(_variant(out[8], "rain", weather={"rain": 0.3, "wetness": 0.5}))
    return tuple(out)
