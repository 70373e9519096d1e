"""Scenes -> the LawBreaker signals (49 + ``dest``) as an ``stlrobust.Trace``.

Signal names are the canonical names of ``stlrobust.signals`` (LawBreaker's spec names,
with dots: ``trafficLightAhead.color``, ``NPCAhead``, ``NPCAhead.speed``, ...);
``RTAMT_NAMES`` maps them to the variable names LawBreaker hands rtamt
(``trafficLightAheadcolor``, ``NPCAheadAhead``, ...). The converter reads ``Scene`` fields
only (ego, agents, traffic lights, ``RoadContext``, weather, extras), so a simulated record
converts without a map; ``fixdrive_core.records.roadmap`` fills ``RoadContext`` from a map
beforehand when one is known.

Two profiles (docs/records.md §4):

``lawbreaker``
    What LawBreaker's ``TracePreprocess.py`` + ``monitor.py`` compute, quirks included:
    time = (sequence number - first)/10 (LawBreaker's unit, about 0.8 s on LGSVL; scenes
    without sequence numbers use seconds from the first scene); ``turnSignal`` squashed to
    0/1; ``currentLane.direction``, ``fogLightOn``, ``warningFlashOn``, ``snow``,
    ``streetLightOn`` and ``specialLocationAhead`` always 0; ``speedLimit`` 0/1000,
    ``visibility`` 100, ``honkingAllowed`` 1; 200 m when no crosswalk / junction / stop line
    / stop sign is ahead, 1000 m when no agent; green (3) when no light is seen, else the
    first light of the list.
``corrected``
    The same signals with the quirks fixed: time in seconds from the first scene; the turn
    signal code (0 none, 1 left, 2 right, 3 hazard); the lane's turn code; fog light and
    hazard lights from the ego; weather snow and visibility; speed limits, honking and
    street lights from the road when known; +inf for "nothing ahead" (no sentinel that a
    law could mistake for a distance); no light means UNKNOWN (0), and the light whose
    stop line is nearest is the one ahead; ``NearestNPC`` counts every agent (a collision
    with a pedestrian is a collision).

The default is ``corrected``: the laws as written only mean what they say on corrected
signals (``turnSignal == right`` can never hold under LawBreaker's squashing, and a
phantom green light makes the green-light rule fire at every stop sign), and the notes ask
to reproduce LawBreaker's data quirks in its compatibility mode only. Pass
``profile="lawbreaker"`` (and evaluate with ``semantics="lawbreaker"`` in stlrobust) to get
LawBreaker's own numbers.

``Scene.extras`` override derivation: a signal named there (``isLaneChanging``,
``NPCAhead``, ``NPCAhead.speed``, ...) is taken as is, with +inf meaning "none" for
distances. Map-free derivations: ``NPCAhead`` is the nearest vehicle meeting the 200 m
rectangle of the ego's width ahead of its front bumper, ``NPCOpposite`` the nearest vehicle
meeting the 30 m rectangle whose heading differs by more than 3π/4, ``NearestNPC`` the
nearest agent (vehicle only under ``lawbreaker``); distances are ``distance_to_ego_m`` when
the producer gave one, else box to box.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from operator import attrgetter
from typing import Any

import numpy as np
from stlrobust.errors import TraceError
from stlrobust.trace import Trace

from ..scene import AgentType, LightColor, Record, Scene, TurnSignal
from ._gc import gc_paused
from .errors import RecordError
from .geometry import boxes_corners, convex_distance_pairs, convex_overlap_pairs

__all__ = [
    "PROFILES",
    "DEFAULT_PROFILE",
    "SIGNAL_NAMES",
    "LAWBREAKER_SIGNAL_NAMES",
    "RTAMT_NAMES",
    "to_trace",
    "scene_signals",
]

PROFILES = ("lawbreaker", "corrected")
DEFAULT_PROFILE = "corrected"

# LawBreaker's 49 variables in monitor.py's declaration order: canonical name -> rtamt name.
RTAMT_NAMES: dict[str, str] = {
    "highBeamOn": "highBeamOn",
    "lowBeamOn": "lowBeamOn",
    "turnSignal": "turnSignal",
    "fogLightOn": "fogLightOn",
    "hornOn": "hornOn",
    "warningFlashOn": "warningflashOn",
    "gear": "gear",
    "engineOn": "engineOn",
    "direction": "direction",
    "manualIntervention": "manualIntervention",
    "speed": "speed",
    "acc": "acc",
    "brake": "brake",
    "isLaneChanging": "isLaneChanging",
    "isOverTaking": "isOverTaking",
    "isTurningAround": "isTurningAround",
    "currentLane.number": "currentLanenumber",
    "currentLane.direction": "currentLanedirection",
    "speedLimit.lowerLimit": "speedLimitlowerLimit",
    "speedLimit.upperLimit": "speedLimitupperLimit",
    "honkingAllowed": "honkingAllowed",
    "crosswalkAhead": "crosswalkAhead",
    "junctionAhead": "junctionAhead",
    "stopSignAhead": "stopSignAhead",
    "signalAhead": "signalAhead",
    "stoplineAhead": "stoplineAhead",
    "streetLightOn": "streetLightOn",
    "specialLocationAhead": "specialLocationAheadlocation",
    "specialLocationAhead.type": "specialLocationAheadtype",
    "trafficLightAhead.color": "trafficLightAheadcolor",
    "trafficLightAhead.isBlinking": "trafficLightAheadblink",
    "PriorityNPCAhead": "PriorityNPCAhead",
    "PriorityPedsAhead": "PriorityPedsAhead",
    "isTrafficJam": "isTrafficJam",
    "NPCAhead": "NPCAheadAhead",
    "NPCAhead.speed": "NPCAheadspeed",
    "NearestNPC": "NearestNPCAhead",
    "NearestNPC.speed": "NearestNPCspeed",
    "NPCOpposite": "NPCOppositeAhead",
    "NPCOpposite.speed": "NPCOppositespeed",
    "rain": "rain",
    "sunny": "sunny",
    "wetness": "wetness",
    "fog": "fog",
    "trafficLightAhead.direction.color": "trafficLightAheadArrowDirectioncolor",
    "trafficLightAhead.direction.isBlinking": "trafficLightAheadArrowDirectionblink",
    "snow": "snow",
    "visibility": "visibility",
    "Time": "Time",
}
LAWBREAKER_SIGNAL_NAMES: tuple[str, ...] = tuple(RTAMT_NAMES)
# ``dest``: distance to the destination (m), FixDrive's extension (the paper's ``finish_journey``)
SIGNAL_NAMES: tuple[str, ...] = (*LAWBREAKER_SIGNAL_NAMES, "dest")

# LawBreaker's stand-ins for "nothing there" (``TracePreprocess.py`` / ``bridge/lgsvl_method.py``)
_LB_NO_FEATURE_M = 200.0
_LB_NO_AGENT_M = 1000.0
_AHEAD_M = 200.0  # bridge: look-ahead rectangle for NPCAhead and the map distances
_OPPOSITE_M = 30.0  # bridge: look-ahead rectangle for NPCOpposite
_ROLES = ("NPCAhead", "NearestNPC", "NPCOpposite")


def _check_profile(profile: str) -> None:
    if profile not in PROFILES:
        raise RecordError(f"unknown signal profile {profile!r}", hint=f"use one of {', '.join(PROFILES)}")


def _scenes_of(record: Record | Sequence[Scene]) -> tuple[Scene, ...]:
    scenes = record.scenes if isinstance(record, Record) else tuple(record)
    if not scenes:
        raise RecordError("the record has no scenes: there is nothing to convert")
    return scenes


def _time_axis(scenes: Sequence[Scene], profile: str) -> tuple[list[float], str]:
    if profile == "lawbreaker" and all(s.sequence_num is not None for s in scenes):
        seq0 = scenes[0].sequence_num
        # TracePreprocess.extract: (timestamp - initial_time) / 10
        return [(s.sequence_num - seq0) / 10 for s in scenes], "lb"  # type: ignore[operator]
    t0 = scenes[0].time_s
    return [s.time_s - t0 for s in scenes], "s"


def to_trace(record: Record | Sequence[Scene], *, profile: str = DEFAULT_PROFILE) -> Any:
    """The signals of every scene of ``record`` as an ``stlrobust.Trace``.

    The trace's ``time_unit`` is ``"lb"`` (LawBreaker's sequence/10) under the
    ``lawbreaker`` profile when every scene has a sequence number, else ``"s"``.
    """
    _check_profile(profile)
    scenes = _scenes_of(record)
    time, unit = _time_axis(scenes, profile)
    with gc_paused():
        columns = _columns(scenes, profile)
    try:
        return Trace(time, columns, time_unit=unit)
    except TraceError as exc:
        where = f"scene {exc.index}" if exc.index is not None else "the record"
        raise RecordError(f"{where}: {exc.message}", hint=exc.hint) from exc


def scene_signals(scene: Scene, *, profile: str = DEFAULT_PROFILE) -> dict[str, float]:
    """The signal values of one scene (no time axis), by canonical name."""
    _check_profile(profile)
    return {name: float(col[0]) for name, col in _columns((scene,), profile).items()}


# ------------------------------------------------------------------------- columns
def _b(flag: bool | None) -> float:
    return 1.0 if flag else 0.0


def _no_minimum(kmh: float | None) -> float:
    return kmh if kmh is not None and kmh > 0 else -math.inf


def _or(value: float | None, default: float) -> float:
    return default if value is None else value


def _columns(scenes: Sequence[Scene], profile: str) -> dict[str, np.ndarray]:
    lb = profile == "lawbreaker"
    n = len(scenes)
    extras = [dict(s.extras) for s in scenes]
    egos = [s.ego for s in scenes]
    roads = [s.road for s in scenes]
    weathers = [s.weather for s in scenes]
    no_feature = _LB_NO_FEATURE_M if lb else math.inf
    no_agent = _LB_NO_AGENT_M if lb else math.inf
    cols: dict[str, Any] = {}

    def const(value: float) -> list[float]:
        return [value] * n

    def feature(value: float | None) -> float:
        return no_feature if value is None or math.isinf(value) else value

    cols["highBeamOn"] = [_b(e.high_beam) for e in egos]
    cols["lowBeamOn"] = [_b(e.low_beam) for e in egos]
    if lb:
        # TracePreprocess passes turnSignal through append_boolean_value: 0/1 only
        cols["turnSignal"] = [_b(e.turn_signal != TurnSignal.NONE) for e in egos]
        cols["fogLightOn"] = const(0.0)
        cols["warningFlashOn"] = const(0.0)
    else:
        cols["turnSignal"] = [float(int(e.turn_signal)) for e in egos]
        cols["fogLightOn"] = [_b(e.fog_light) for e in egos]
        cols["warningFlashOn"] = [_b(e.hazard_lights or e.turn_signal == TurnSignal.HAZARD) for e in egos]
    cols["hornOn"] = [_b(e.horn) for e in egos]
    cols["gear"] = [float(e.gear) for e in egos]
    cols["engineOn"] = [_b(e.engine_on) for e in egos]
    cols["direction"] = [float(int(e.planned_turn)) for e in egos]
    cols["manualIntervention"] = [_b(e.manual_intervention) for e in egos]
    cols["speed"] = [3.6 * e.speed_mps for e in egos]  # km/h, as LawBreaker (3.6 * chassis speed)
    cols["acc"] = [e.accel_mps2 for e in egos]
    cols["brake"] = [e.brake_pct for e in egos]
    for name in ("isLaneChanging", "isOverTaking", "isTurningAround"):
        cols[name] = [x.get(name, 0.0) for x in extras]

    cols["currentLane.number"] = [float(_or(r.lane_number, 0)) for r in roads]
    cols["currentLane.direction"] = const(0.0) if lb else [float(_or(r.lane_turn, 0)) for r in roads]
    if lb:
        cols["speedLimit.lowerLimit"] = const(0.0)
        cols["speedLimit.upperLimit"] = const(1000.0)
        cols["honkingAllowed"] = const(1.0)
    else:
        # no minimum speed is no lower bound (-inf), not a bound of 0 km/h: a violation is
        # ρ ≤ 0 (LawBreaker's ``fitness <= 0``), and law44's ``speed >= speedLimit.lowerLimit``
        # would sit at ρ = 0 whenever the car stands still on a multi-lane road, a red light included
        cols["speedLimit.lowerLimit"] = [_no_minimum(r.min_speed_limit_kmh) for r in roads]
        cols["speedLimit.upperLimit"] = [_or(r.speed_limit_kmh, math.inf) for r in roads]
        cols["honkingAllowed"] = [_b(_or(r.honking_allowed, True)) for r in roads]
    cols["crosswalkAhead"] = [feature(r.crosswalk_ahead_m) for r in roads]
    cols["junctionAhead"] = [feature(r.junction_ahead_m) for r in roads]
    cols["stopSignAhead"] = [feature(r.stop_sign_ahead_m) for r in roads]
    cols["signalAhead"] = [_b(bool(s.traffic_lights)) for s in scenes]
    cols["stoplineAhead"] = [feature(r.stop_line_ahead_m) for r in roads]
    cols["streetLightOn"] = const(0.0) if lb else [_b(r.street_lights_on) for r in roads]
    cols["specialLocationAhead"] = const(0.0) if lb else const(math.inf)
    cols["specialLocationAhead.type"] = const(0.0)

    colors, blinks = [], []
    for s in scenes:
        light = _light_ahead(s, lb)
        if light is None:
            colors.append(float(LightColor.GREEN) if lb else float(LightColor.UNKNOWN))
            blinks.append(0.0)
        else:
            colors.append(float(int(light.color)))
            blinks.append(_b(light.blink))
    cols["trafficLightAhead.color"] = colors
    cols["trafficLightAhead.isBlinking"] = blinks

    for name in ("PriorityNPCAhead", "PriorityPedsAhead"):
        cols[name] = [x.get(name, 0.0) for x in extras]
    cols["isTrafficJam"] = [x.get("isTrafficJam", _b(r.is_traffic_jam)) for x, r in zip(extras, roads)]

    roles = {role: ([], []) for role in _ROLES}
    needing = [i for i, x in enumerate(extras) if any(role not in x for role in _ROLES)]
    derived = _agent_roles(scenes, needing, lb)
    for i, x in enumerate(extras):
        for role, (dists, speeds) in roles.items():
            if role in x:
                dist, speed = x[role], x.get(f"{role}.speed", 0.0)
            else:
                dist, speed = derived.get((i, role), (math.inf, 0.0))
            dists.append(no_agent if math.isinf(dist) else dist)
            speeds.append(speed)
    for role, (dists, speeds) in roles.items():
        cols[role] = dists
        cols[f"{role}.speed"] = speeds

    cols["rain"] = [w.rain for w in weathers]
    cols["sunny"] = [w.sunny for w in weathers]
    cols["wetness"] = [w.wetness for w in weathers]
    cols["fog"] = [w.fog for w in weathers]
    if lb:
        # monitor.py: the arrow light is "not supported yet" (3 / 0); snow 0, visibility 100
        cols["trafficLightAhead.direction.color"] = const(3.0)
        cols["trafficLightAhead.direction.isBlinking"] = const(0.0)
        cols["snow"] = const(0.0)
        cols["visibility"] = const(100.0)
    else:
        cols["trafficLightAhead.direction.color"] = const(float(LightColor.UNKNOWN))
        cols["trafficLightAhead.direction.isBlinking"] = const(0.0)
        cols["snow"] = [w.snow for w in weathers]
        cols["visibility"] = [w.visibility_m for w in weathers]
    cols["Time"] = [s.time_of_day_h for s in scenes]
    cols["dest"] = [no_agent if s.destination_distance_m is None else s.destination_distance_m for s in scenes]

    assert set(cols) == set(SIGNAL_NAMES), "the columns drifted from SIGNAL_NAMES"
    out = {}
    for name in SIGNAL_NAMES:  # LawBreaker's declaration order, then dest
        values = cols[name]
        arr = np.asarray(values, dtype=np.float64)
        bad = np.flatnonzero(np.isnan(arr))
        if bad.size:
            raise RecordError(f"scene {int(bad[0])}: signal {name!r} is NaN", path=f"scenes[{int(bad[0])}]")
        out[name] = arr
    return out


def _light_ahead(scene: Scene, lb: bool):
    lights = scene.traffic_lights
    if not lights:
        return None
    if lb:
        return lights[0]  # TracePreprocess takes trafficLightList[0]
    known = [tl for tl in lights if tl.stop_line_distance_m is not None]
    if known:
        return min(known, key=lambda tl: tl.stop_line_distance_m)
    return lights[0]


def _agent_roles(scenes: Sequence[Scene], which: list[int], lb: bool) -> dict[tuple[int, str], tuple[float, float]]:
    """NPCAhead / NearestNPC / NPCOpposite (distance m, speed m/s) of the scenes ``which``,
    from agent geometry, all (scene, agent) pairs at once: {(scene index, role): value}.

    Each role is the nearest agent meeting its test, the first one on ties; geometry is
    only measured for the pairs a role can use (vehicles for the rectangles, and under
    ``lawbreaker`` for ``NearestNPC``), row by row, so a subset gives the same numbers."""
    agents = [a for i in which for a in scenes[i].agents]
    out: dict[tuple[int, str], tuple[float, float]] = {}
    if not agents:
        return out
    scene_of = np.repeat(np.asarray(which, dtype=np.intp), [len(scenes[i].agents) for i in which])
    fields = attrgetter("x_m", "y_m", "heading_rad", "length_m", "width_m")
    ego_rows = np.repeat(np.arange(len(which)), [len(scenes[i].agents) for i in which])
    eb = np.array([fields(scenes[i].ego.box) for i in which], dtype=np.float64)[ego_rows]
    ab = np.array([fields(a.box) for a in agents], dtype=np.float64)
    dist = np.array([np.nan if a.distance_to_ego_m is None else a.distance_to_ego_m for a in agents], dtype=np.float64)
    vehicle = np.array([a.type == AgentType.VEHICLE for a in agents], dtype=bool)
    nearest = np.ones(len(agents), dtype=bool) if not lb else vehicle
    agent_poly = boxes_corners(*ab.T)
    missing = np.isnan(dist) & nearest  # (vehicle rows are a subset of nearest's)
    if missing.any():
        dist[missing] = convex_distance_pairs(boxes_corners(*eb[missing].T), agent_poly[missing])
    ex, ey, eh, el, ew = eb.T
    turned = np.abs(np.remainder(ab[:, 2] - eh + np.pi, 2 * np.pi) - np.pi) > 3 * np.pi / 4

    def meets(rows: np.ndarray, reach_m: float) -> np.ndarray:
        hit = np.zeros(len(agents), dtype=bool)
        if rows.any():
            r = rows
            rect = boxes_corners(ex[r], ey[r], eh[r], np.full(int(r.sum()), reach_m), ew[r], start=el[r] / 2)
            hit[r] = convex_overlap_pairs(rect, agent_poly[r])
        return hit

    ahead = meets(vehicle, _AHEAD_M)
    opposite = meets(vehicle & turned, _OPPOSITE_M)
    finite = dist < math.inf  # a role starts at (inf, 0): inf (or NaN) never replaces it
    for role, mask in (("NearestNPC", nearest), ("NPCAhead", ahead), ("NPCOpposite", opposite)):
        rows = np.flatnonzero(mask & finite)
        if not rows.size:
            continue
        order = np.lexsort((rows, dist[rows], scene_of[rows]))  # by scene, distance, then first
        ranked = rows[order]
        firsts = ranked[np.r_[True, scene_of[ranked[1:]] != scene_of[ranked[:-1]]]]
        for k in firsts.tolist():
            out[(int(scene_of[k]), role)] = (float(dist[k]), agents[k].speed_mps)
    return out
