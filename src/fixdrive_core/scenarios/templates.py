"""The normal regression suite: situations the reference ADS handles at its defaults, from templates.

Each template is a small function of its knobs. ``fixed_suite()`` expands them into the 45
hand-picked scenarios (the named subset ``fixed``), ``sampled_suite()`` draws their knobs
(geometry, speeds, traffic) from a seeded sampler into 64 more, and ``normal_suite()`` is
both (109). The fixed ones are (straight roads, left and right turns with and without lights and
stop signs, following, passing a parked vehicle by lane borrow, pedestrians on crosswalks,
fog on a slow street, route lane changes in traffic, night and rain). Every normal scenario
is judged by the same conjunction: no collision, finish the journey, and the laws 38, 44,
46 and 53 (``NORMAL_SPEC``).
"""

from __future__ import annotations

import random

from .schema import Scenario
from .specs import spec_text

__all__ = ["NORMAL_SPEC", "normal_suite", "fixed_suite", "sampled_suite", "SAMPLED_COUNT", "SAMPLE_SEED"]

# how many sampled scenarios join the fixed ones, and the seed of their sampler (fixed, so
# the suite is the same on every machine and in every release until someone changes it)
SAMPLED_COUNT = 64
SAMPLE_SEED = 20260414

NORMAL_SPEC = spec_text("no_collision", "finish_journey", "law38", "law44", "law46", "law53")

_GREEN = {"phases": [["green", 120.0]]}
_RED = {"phases": [["red", 120.0]]}


def _scenario(name: str, title: str, layout: dict, ego: dict, agents: list[dict] | None = None, **extra) -> Scenario:
    data = {"name": name, "title": title, "kind": "normal", "layout": layout, "ego": ego, "agents": agents or [], "spec": NORMAL_SPEC, **extra}
    return Scenario.model_validate(data)


def _straight(
    limit_kmh: float, lanes: int, lead: bool, oncoming: bool, *, length_m: float = 260, start_kmh: float = 20,
    lead_at_m: float = 70, oncoming_kmh: float = 40, prefix: str = "",
) -> Scenario:
    agents = []
    if lead:
        agents.append({"id": "lead", "behaviour": "idm", "route": {"lane": 0}, "start_s_m": lead_at_m, "speed_kmh": min(limit_kmh, 40) - 5})
    if oncoming:
        agents.append({"id": "oncoming", "behaviour": "idm", "route": {"lane": 0, "opposite": True}, "start_s_m": 40, "speed_kmh": oncoming_kmh})
    name = f"{prefix}straight_{int(limit_kmh)}kmh_{lanes}lane{'_lead' if lead else ''}{'_oncoming' if oncoming else ''}"
    return _scenario(
        name, "Straight road", {"kind": "straight", "length_m": length_m, "lanes": lanes, "opposite_lanes": 1, "speed_limit_kmh": limit_kmh},
        {"route": {"lane": 0}, "start_s_m": 10, "start_speed_kmh": start_kmh}, agents,
    )


def _junction(
    movement: str, control: str, traffic: bool, *, lanes: int = 1, start_s_m: float = 40, start_kmh: float = 30,
    arm_length_m: float = 120, limit_kmh: float = 60, prefix: str = "",
) -> Scenario:
    lights, signs = {}, []
    if control == "lights":
        lights = {"south": _GREEN, "north": _GREEN, "east": _RED, "west": _RED}
    elif control == "red_then_green":
        cyc = {"phases": [["red", 8.0], ["green", 60.0]]}
        cross = {"phases": [["green", 5.0], ["yellow", 3.0], ["red", 60.0]]}
        lights = {"south": cyc, "north": cyc, "east": cross, "west": cross}
    elif control == "stop_signs":
        signs = ["south", "north", "east", "west"]
    # a left turn leaves from the leftmost lane, a right turn from the rightmost (lane 0)
    lane = lanes - 1 if movement == "left" else 0
    agents = []
    if traffic:
        if control in ("lights", "red_then_green"):
            # cross traffic held at its red light
            agents.append({"id": "cross_waiting", "behaviour": "idm", "route": {"arm": "east", "lane": 0, "movement": "straight"}, "start_s_m": 60, "speed_kmh": 30})
        else:
            # a vehicle leaving ahead on the ego's approach
            agents.append({"id": "ahead", "behaviour": "idm", "route": {"arm": "south", "lane": lane, "movement": movement}, "start_s_m": start_s_m + 35, "speed_kmh": 30})
    name = f"{prefix}{movement if movement != 'straight' else 'through'}_{control}{'_traffic' if traffic else ''}{f'_{lanes}lane' if lanes > 1 else ''}"
    title = {"straight": "Straight through a junction", "left": "Left turn at a junction", "right": "Right turn at a junction"}[movement]
    layout = {"kind": "four_way", "lanes": lanes, "lights": lights, "stop_signs": signs, "arm_length_m": arm_length_m, "speed_limit_kmh": limit_kmh}
    return _scenario(
        name, title, layout, {"route": {"arm": "south", "lane": lane, "movement": movement}, "start_s_m": start_s_m, "start_speed_kmh": start_kmh}, agents,
    )


def _t_junction(movement: str, arm: str, *, start_s_m: float = 50, start_kmh: float = 30, prefix: str = "") -> Scenario:
    return _scenario(
        f"{prefix}t_junction_{arm}_{movement}", "T junction", {"kind": "t_junction", "missing_arm": "north", "lanes": 1},
        {"route": {"arm": arm, "lane": 0, "movement": movement}, "start_s_m": start_s_m, "start_speed_kmh": start_kmh},
    )


def _following(lead_kmh: float, gap_m: float, *, limit_kmh: float = 60, start_kmh: float = 30, prefix: str = "") -> Scenario:
    return _scenario(
        f"{prefix}following_{int(lead_kmh)}kmh_gap{int(gap_m)}", "Following a slower vehicle",
        {"kind": "straight", "length_m": 300, "lanes": 1, "opposite_lanes": 1, "speed_limit_kmh": limit_kmh},
        {"route": {"lane": 0}, "start_s_m": 10, "start_speed_kmh": start_kmh},
        [{"id": "lead", "behaviour": "idm", "route": {"lane": 0}, "start_s_m": 10 + gap_m, "speed_kmh": lead_kmh}],
    )


def _overtake_static(at_m: float, parked: bool, *, limit_kmh: float = 50, prefix: str = "") -> Scenario:
    return _scenario(
        f"{prefix}pass_{'parked' if parked else 'stopped'}_vehicle_{int(at_m)}m", "Passing a stationary vehicle by lane borrow",
        {"kind": "straight", "length_m": 300, "lanes": 1, "opposite_lanes": 1, "speed_limit_kmh": limit_kmh},
        {"route": {"lane": 0}, "start_s_m": 10, "start_speed_kmh": 30},
        [{"id": "stationary", "behaviour": "static", "route": {"lane": 0}, "start_s_m": at_m, "parked": parked}],
    )


def _pedestrian(from_left: bool, walk_kmh: float, *, limit_kmh: float = 50, prefix: str = "") -> Scenario:
    return _scenario(
        f"{prefix}pedestrian_crossing_{'left' if from_left else 'right'}_{int(walk_kmh * 10)}", "Pedestrian on a crosswalk",
        {"kind": "straight", "length_m": 260, "lanes": 1, "opposite_lanes": 1, "speed_limit_kmh": limit_kmh, "crosswalks_m": [150.0]},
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


def _fog(visibility_m: float, traffic: bool, *, length_m: float = 220, prefix: str = "") -> Scenario:
    agents = [{"id": "oncoming", "behaviour": "idm", "route": {"lane": 0, "opposite": True}, "start_s_m": 40, "speed_kmh": 25}] if traffic else []
    return _scenario(
        f"{prefix}fog_{int(visibility_m)}m_slow_street{'_traffic' if traffic else ''}", "Fog on a 28 km/h street",
        {"kind": "straight", "length_m": length_m, "lanes": 1, "opposite_lanes": 1, "speed_limit_kmh": 28},
        {"route": {"lane": 0}, "start_s_m": 10, "start_speed_kmh": 20}, agents,
        weather={"fog": 0.8, "visibility_m": visibility_m},
    )


def _lane_change(direction: str, traffic: int, *, spacing_m: float = 45, traffic_kmh: float = 38, prefix: str = "") -> Scenario:
    start_lane, target = (1, 0) if direction == "right" else (0, 1)
    agents = [
        {"id": f"target_lane_{k}", "behaviour": "idm", "route": {"lane": target}, "start_s_m": 30 + spacing_m * k, "speed_kmh": traffic_kmh, "mobil": True}
        for k in range(traffic)
    ]
    return _scenario(
        f"{prefix}lane_change_{direction}_traffic{traffic}", "Route lane change in traffic",
        {"kind": "straight", "length_m": 320, "lanes": 2, "opposite_lanes": 0, "speed_limit_kmh": 60},
        {"route": {"lane": start_lane}, "start_s_m": 10, "start_speed_kmh": 30, "target_lane": target}, agents,
    )


def _variant(base: Scenario, suffix: str, **changes) -> Scenario:
    data = base.model_dump(mode="json")
    data.update(changes)
    data["name"] = f"{base.name}_{suffix}"
    return Scenario.model_validate(data)


def fixed_suite() -> tuple[Scenario, ...]:
    """The 45 hand-picked normal scenarios (the named subset ``fixed``)."""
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


class _Sampler:
    """Uniform draws from ``random.Random(seed).random()`` only (its sequence is stable across
    Python versions, unlike ``choice`` / ``randrange``)."""

    def __init__(self, seed: int) -> None:
        self._rng = random.Random(seed)

    def uniform(self, lo: float, hi: float, step: float = 1.0) -> float:
        """A value in [lo, hi] on a grid of ``step`` (file-friendly numbers)."""
        k = int(self._rng.random() * (round((hi - lo) / step) + 1))
        return round(lo + k * step, 6)

    def pick(self, options: tuple) -> object:
        return options[min(int(self._rng.random() * len(options)), len(options) - 1)]

    def chance(self, p: float) -> bool:
        return self._rng.random() < p


def _sample(k: int, r: _Sampler) -> Scenario:
    """The ``k``-th sampled scenario: a template, then its geometry, speeds and traffic."""
    prefix = f"sampled{k:03d}_"
    kind = ("straight", "junction", "junction", "t_junction", "following", "pass", "pedestrian", "fog", "lane_change")[k % 9]
    if kind == "straight":
        lanes = int(r.pick((1, 2, 3)))
        # on two or more lanes law44 bounds the speed by the limit, and ρ = 0 is a violation:
        # a limit at or below the default cruise speed (40.2 km/h) would have the car drive on
        # the bound (as the fog streets are limited to 28 km/h, not 30)
        limit = r.uniform(30, 60, 5) if lanes == 1 else r.uniform(45, 60, 5)
        return _straight(
            limit, lanes, r.chance(0.5), r.chance(0.5), length_m=r.uniform(200, 340, 20), start_kmh=r.uniform(10, 30, 5),
            lead_at_m=r.uniform(60, 110, 10), oncoming_kmh=r.uniform(25, 50, 5), prefix=prefix,
        )
    if kind == "junction":
        control = str(r.pick(("lights", "red_then_green", "stop_signs", "none")))
        # a red phase comes with cross traffic, as in the fixed subset: alone at a red light the
        # reference ADS waits to turn right, which law38 (right on red) counts as a violation
        traffic = r.chance(0.5) or control == "red_then_green"
        movement = str(r.pick(("straight", "left", "right")))
        lanes = int(r.pick((1, 2)))
        if movement == "right" and control == "red_then_green":
            # with other start positions and speeds than the fixed scenario's, the reference ADS
            # waits at the red to turn right even with cross traffic (law38's right on red):
            # a failure to repair, not a normal situation
            control = "lights"
        return _junction(
            movement, control, traffic, lanes=lanes, start_s_m=r.uniform(30, 70, 5),
            start_kmh=r.uniform(20, 40, 5), arm_length_m=r.uniform(110, 150, 10), limit_kmh=r.uniform(50, 60, 10), prefix=prefix,
        )
    if kind == "t_junction":
        movement, arm = r.pick((("left", "east"), ("right", "west"), ("straight", "east"), ("straight", "west"), ("left", "south"), ("right", "south")))
        return _t_junction(str(movement), str(arm), start_s_m=r.uniform(35, 70, 5), start_kmh=r.uniform(20, 40, 5), prefix=prefix)
    if kind == "following":
        # a slower lead does not finish the 300 m road within the scenario's duration
        return _following(r.uniform(20, 40, 5), r.uniform(25, 70, 5), limit_kmh=r.uniform(50, 60, 10), start_kmh=r.uniform(20, 40, 5), prefix=prefix)
    if kind == "pass":
        return _overtake_static(r.uniform(80, 170, 10), r.chance(0.5), limit_kmh=r.uniform(40, 50, 10), prefix=prefix)
    if kind == "pedestrian":
        return _pedestrian(r.chance(0.5), r.uniform(3.5, 6.0, 0.5), limit_kmh=r.uniform(40, 50, 10), prefix=prefix)
    if kind == "fog":
        return _fog(r.uniform(25, 50, 5), r.chance(0.5), length_m=r.uniform(180, 260, 20), prefix=prefix)
    return _lane_change(
        str(r.pick(("right", "left"))), int(r.pick((0, 1, 2, 3))), spacing_m=r.uniform(40, 60, 5), traffic_kmh=r.uniform(32, 44, 2), prefix=prefix,
    )


def sampled_suite(count: int = SAMPLED_COUNT, seed: int = SAMPLE_SEED) -> tuple[Scenario, ...]:
    """``count`` normal scenarios generated from the templates with sampled geometry (road
    length, start position, arm length, lanes), speeds (limits, the ego's and the agents')
    and traffic (which agents, their spacing): the regression suite's statistical weight
    beyond the fixed subset. Deterministic in ``seed``."""
    r = _Sampler(seed)
    seen = {_body(x) for x in fixed_suite()}
    out: list[Scenario] = []
    for k in range(count):
        scen = _sample(k, r)
        while _body(scen) in seen:  # a draw that repeats a scenario adds no weight: draw again
            scen = _sample(k, r)
        seen.add(_body(scen))
        out.append(scen)
    return tuple(out)


def _body(scen: Scenario) -> str:
    """A scenario without its name (two draws of the same knobs are the same scenario)."""
    return scen.model_copy(update={"name": ""}).model_dump_json()


def normal_suite() -> tuple[Scenario, ...]:
    """The whole normal suite: the fixed subset, then the sampled scenarios."""
    return fixed_suite() + sampled_suite()
