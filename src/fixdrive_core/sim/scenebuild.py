"""Cheap construction of the scene model's frozen dataclasses for the tick loop.

A run writes one ``Scene`` per tick with an ``Ego``, a ``RoadContext`` and an ``Agent`` and a
``Box`` per agent: tens of thousands of frozen dataclass instances per run. A frozen
dataclass's generated ``__init__`` goes through ``object.__setattr__`` once per field, which
made building them a quarter of a run's time. These builders fill the slots of an instance
of a plain twin class (``_twin``: the same ``__slots__``, so the same memory layout), which
takes an ordinary attribute store per field, and then give the instance its real class
(``__class__`` assignment, which CPython allows between classes of the same layout). The
result is the same instance state (equal, same repr, same hash, same record text, frozen
again) at a fifth (``Ego``) to a third (``Box``) of the constructor's cost; filling the real
class's slots through its slot descriptors, the previous way, took two to three times as
long as this. They take every field
positionally, in the dataclass's field order; ``FIELDS`` lists that order and the tests check
it against ``dataclasses.fields`` and each builder against the dataclass constructor.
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


def _twin(cls: type) -> type:
    """A plain class with ``cls``'s slots (same names, same order, nothing else): instances of it
    can take ``__class__ = cls`` once filled. Checked here, so a layout that does not allow it
    fails at import and not in the middle of a run."""
    if cls.__mro__ != (cls, object) or tuple(cls.__slots__) != FIELDS[cls]:  # type: ignore[attr-defined]
        raise TypeError(f"scenebuild: {cls.__name__} is expected to be a slotted dataclass deriving from object only")
    twin = type(f"_{cls.__name__}Slots", (), {"__slots__": tuple(cls.__slots__), "__module__": __name__})  # type: ignore[attr-defined]
    probe = _new(twin)
    for name in FIELDS[cls]:
        setattr(probe, name, None)
    probe.__class__ = cls
    return twin


_Box, _Agent, _Ego, _Road, _Scene = sc.Box, sc.Agent, sc.Ego, sc.RoadContext, sc.Scene
_TBox, _TAgent, _TEgo, _TRoad, _TScene = (_twin(c) for c in (_Box, _Agent, _Ego, _Road, _Scene))


def box(x_m, y_m, heading_rad, length_m, width_m) -> sc.Box:  # type: ignore[no-untyped-def]
    o = _new(_TBox)
    o.x_m = x_m
    o.y_m = y_m
    o.heading_rad = heading_rad
    o.length_m = length_m
    o.width_m = width_m
    o.__class__ = _Box
    return o


def agent(id_, type_, box_, speed_mps, predicted_path, is_static, distance_to_ego_m) -> sc.Agent:  # type: ignore[no-untyped-def]
    o = _new(_TAgent)
    o.id = id_
    o.type = type_
    o.box = box_
    o.speed_mps = speed_mps
    o.predicted_path = predicted_path
    o.is_static = is_static
    o.distance_to_ego_m = distance_to_ego_m
    o.__class__ = _Agent
    return o


def agents(rows, ids, types, lengths, widths, static) -> tuple[sc.Agent, ...]:  # type: ignore[no-untyped-def]
    """One tick's agents from ``kernels.scene_rows``' rows as lists (x, y, heading, speed, predicted
    x, y, distance): ``agent(id, type, box(x, y, heading, length, width), speed, ((x, y), (px, py)),
    static or speed == 0, distance)`` for each, with the two builders inlined (a run makes one
    per agent and tick, and the two calls were a third of the cost)."""
    out = []
    append = out.append
    new, TBox, TAgent, Box, Agent = _new, _TBox, _TAgent, _Box, _Agent
    for (x, y, h, v, px, py, d), id_, type_, length, width, is_static in zip(rows, ids, types, lengths, widths, static):
        b = new(TBox)
        b.x_m = x
        b.y_m = y
        b.heading_rad = h
        b.length_m = length
        b.width_m = width
        b.__class__ = Box
        o = new(TAgent)
        o.id = id_
        o.type = type_
        o.box = b
        o.speed_mps = v
        o.predicted_path = ((x, y), (px, py))
        o.is_static = is_static or v == 0.0
        o.distance_to_ego_m = d
        o.__class__ = Agent
        append(o)
    return tuple(out)


def ego(box_, speed_mps, accel_mps2, steering_deg, gear, brake_pct, throttle_pct, low_beam, high_beam, fog_light, horn, hazard_lights, engine_on, turn_signal, planned_turn, lane_id, manual_intervention) -> sc.Ego:  # type: ignore[no-untyped-def]
    o = _new(_TEgo)
    o.box = box_
    o.speed_mps = speed_mps
    o.accel_mps2 = accel_mps2
    o.steering_deg = steering_deg
    o.gear = gear
    o.brake_pct = brake_pct
    o.throttle_pct = throttle_pct
    o.low_beam = low_beam
    o.high_beam = high_beam
    o.fog_light = fog_light
    o.horn = horn
    o.hazard_lights = hazard_lights
    o.engine_on = engine_on
    o.turn_signal = turn_signal
    o.planned_turn = planned_turn
    o.lane_id = lane_id
    o.manual_intervention = manual_intervention
    o.__class__ = _Ego
    return o


def road_context(junction_ahead_m, stop_line_ahead_m, crosswalk_ahead_m, stop_sign_ahead_m, in_junction, lane_number, is_fast_lane, speed_limit_kmh, is_traffic_jam, lane_turn, min_speed_limit_kmh, honking_allowed, street_lights_on) -> sc.RoadContext:  # type: ignore[no-untyped-def]
    o = _new(_TRoad)
    o.junction_ahead_m = junction_ahead_m
    o.stop_line_ahead_m = stop_line_ahead_m
    o.crosswalk_ahead_m = crosswalk_ahead_m
    o.stop_sign_ahead_m = stop_sign_ahead_m
    o.in_junction = in_junction
    o.lane_number = lane_number
    o.is_fast_lane = is_fast_lane
    o.speed_limit_kmh = speed_limit_kmh
    o.is_traffic_jam = is_traffic_jam
    o.lane_turn = lane_turn
    o.min_speed_limit_kmh = min_speed_limit_kmh
    o.honking_allowed = honking_allowed
    o.street_lights_on = street_lights_on
    o.__class__ = _Road
    return o


def scene(time_s, ego_, agents, traffic_lights, road, weather, time_of_day_h, destination_distance_m, extras, sequence_num) -> sc.Scene:  # type: ignore[no-untyped-def]
    o = _new(_TScene)
    o.time_s = time_s
    o.ego = ego_
    o.agents = agents
    o.traffic_lights = traffic_lights
    o.road = road
    o.weather = weather
    o.time_of_day_h = time_of_day_h
    o.destination_distance_m = destination_distance_m
    o.extras = extras
    o.sequence_num = sequence_num
    o.__class__ = _Scene
    return o
