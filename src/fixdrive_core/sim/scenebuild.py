"""Cheap construction of the scene model's frozen dataclasses for the tick loop.

A run writes one ``Scene`` per tick with an ``Ego``, a ``RoadContext`` and an ``Agent`` and a
``Box`` per agent: tens of thousands of frozen dataclass instances per run. A frozen
dataclass's generated ``__init__`` goes through ``object.__setattr__`` once per field, which
made building them a quarter of a run's time. These builders allocate the instance and fill
its slots through the slot descriptors directly: the same instance state (equal, same repr,
same hash, same record text) at about 40 % of the cost. They take every field positionally,
in the dataclass's field order; ``FIELDS`` lists that order and the tests check it against
``dataclasses.fields`` and each builder against the dataclass constructor.
"""

from __future__ import annotations

from .. import scene as sc

__all__ = ["FIELDS", "box", "agent", "agents", "ego", "road_context", "scene"]

FIELDS: dict[type, tuple[str, ...]] = {
    sc.Box: ("x_m", "y_m", "heading_rad", "length_m", "width_m"),
    sc.Agent: ("id", "type", "box", "speed_mps", "predicted_path", "is_static", "distance_to_ego_m"),
    sc.Ego: (
        "box", "speed_mps", "accel_mps2", "steering_deg", "gear", "brake_pct", "throttle_pct", "low_beam", "high_beam",
        "fog_light", "horn", "hazard_lights", "engine_on", "turn_signal", "planned_turn", "lane_id", "manual_intervention",
    ),
    sc.RoadContext: (
        "junction_ahead_m", "stop_line_ahead_m", "crosswalk_ahead_m", "stop_sign_ahead_m", "in_junction", "lane_number",
        "is_fast_lane", "speed_limit_kmh", "is_traffic_jam", "lane_turn", "min_speed_limit_kmh", "honking_allowed",
        "street_lights_on",
    ),
    sc.Scene: (
        "time_s", "ego", "agents", "traffic_lights", "road", "weather", "time_of_day_h", "destination_distance_m", "extras",
        "sequence_num",
    ),
}

_new = object.__new__


def _set(cls: type) -> tuple:
    return tuple(cls.__dict__[name].__set__ for name in FIELDS[cls])


_Box, _Agent, _Ego, _Road, _Scene = sc.Box, sc.Agent, sc.Ego, sc.RoadContext, sc.Scene
_b0, _b1, _b2, _b3, _b4 = _set(sc.Box)
_a0, _a1, _a2, _a3, _a4, _a5, _a6 = _set(sc.Agent)
(_e0, _e1, _e2, _e3, _e4, _e5, _e6, _e7, _e8, _e9, _e10, _e11, _e12, _e13, _e14, _e15, _e16) = _set(sc.Ego)
(_r0, _r1, _r2, _r3, _r4, _r5, _r6, _r7, _r8, _r9, _r10, _r11, _r12) = _set(sc.RoadContext)
(_s0, _s1, _s2, _s3, _s4, _s5, _s6, _s7, _s8, _s9) = _set(sc.Scene)


def box(x_m, y_m, heading_rad, length_m, width_m) -> sc.Box:  # type: ignore[no-untyped-def]
    o = _new(_Box)
    _b0(o, x_m)
    _b1(o, y_m)
    _b2(o, heading_rad)
    _b3(o, length_m)
    _b4(o, width_m)
    return o


def agent(id_, type_, box_, speed_mps, predicted_path, is_static, distance_to_ego_m) -> sc.Agent:  # type: ignore[no-untyped-def]
    o = _new(_Agent)
    _a0(o, id_)
    _a1(o, type_)
    _a2(o, box_)
    _a3(o, speed_mps)
    _a4(o, predicted_path)
    _a5(o, is_static)
    _a6(o, distance_to_ego_m)
    return o


def agents(rows, ids, types, lengths, widths, static) -> tuple[sc.Agent, ...]:  # type: ignore[no-untyped-def]
    """One tick's agents from ``kernels.scene_rows``' rows as lists (x, y, heading, speed, predicted
    x, y, distance): ``agent(id, type, box(x, y, heading, length, width), speed, ((x, y), (px, py)),
    static or speed == 0, distance)`` for each, with the two builders inlined (a run makes one
    per agent and tick, and the two calls were a third of the cost)."""
    out = []
    append = out.append
    new, Box, Agent = _new, _Box, _Agent
    b0, b1, b2, b3, b4 = _b0, _b1, _b2, _b3, _b4
    a0, a1, a2, a3, a4, a5, a6 = _a0, _a1, _a2, _a3, _a4, _a5, _a6
    for (x, y, h, v, px, py, d), id_, type_, length, width, is_static in zip(rows, ids, types, lengths, widths, static):
        b = new(Box)
        b0(b, x)
        b1(b, y)
        b2(b, h)
        b3(b, length)
        b4(b, width)
        o = new(Agent)
        a0(o, id_)
        a1(o, type_)
        a2(o, b)
        a3(o, v)
        a4(o, ((x, y), (px, py)))
        a5(o, is_static or v == 0.0)
        a6(o, d)
        append(o)
    return tuple(out)


def ego(box_, speed_mps, accel_mps2, steering_deg, gear, brake_pct, throttle_pct, low_beam, high_beam, fog_light, horn, hazard_lights, engine_on, turn_signal, planned_turn, lane_id, manual_intervention) -> sc.Ego:  # type: ignore[no-untyped-def]
    o = _new(_Ego)
    _e0(o, box_)
    _e1(o, speed_mps)
    _e2(o, accel_mps2)
    _e3(o, steering_deg)
    _e4(o, gear)
    _e5(o, brake_pct)
    _e6(o, throttle_pct)
    _e7(o, low_beam)
    _e8(o, high_beam)
    _e9(o, fog_light)
    _e10(o, horn)
    _e11(o, hazard_lights)
    _e12(o, engine_on)
    _e13(o, turn_signal)
    _e14(o, planned_turn)
    _e15(o, lane_id)
    _e16(o, manual_intervention)
    return o


def road_context(junction_ahead_m, stop_line_ahead_m, crosswalk_ahead_m, stop_sign_ahead_m, in_junction, lane_number, is_fast_lane, speed_limit_kmh, is_traffic_jam, lane_turn, min_speed_limit_kmh, honking_allowed, street_lights_on) -> sc.RoadContext:  # type: ignore[no-untyped-def]
    o = _new(_Road)
    _r0(o, junction_ahead_m)
    _r1(o, stop_line_ahead_m)
    _r2(o, crosswalk_ahead_m)
    _r3(o, stop_sign_ahead_m)
    _r4(o, in_junction)
    _r5(o, lane_number)
    _r6(o, is_fast_lane)
    _r7(o, speed_limit_kmh)
    _r8(o, is_traffic_jam)
    _r9(o, lane_turn)
    _r10(o, min_speed_limit_kmh)
    _r11(o, honking_allowed)
    _r12(o, street_lights_on)
    return o


def scene(time_s, ego_, agents, traffic_lights, road, weather, time_of_day_h, destination_distance_m, extras, sequence_num) -> sc.Scene:  # type: ignore[no-untyped-def]
    o = _new(_Scene)
    _s0(o, time_s)
    _s1(o, ego_)
    _s2(o, agents)
    _s3(o, traffic_lights)
    _s4(o, road)
    _s5(o, weather)
    _s6(o, time_of_day_h)
    _s7(o, destination_distance_m)
    _s8(o, extras)
    _s9(o, sequence_num)
    return o
