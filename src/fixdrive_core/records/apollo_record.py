"""Apollo cyber ``.record`` files -> ``Record`` of scenes (extra ``apollo``: cyber_record).

One scene per ``/apollo/localization/pose`` message (the localisation clock). The other
topics are sampled and held: each scene sees the latest message of every topic written at
or before its localisation message (record write time, nanoseconds):

=================================== ====================================================
topic                               scene fields
=================================== ====================================================
``/apollo/localization/pose``       ego box (centre = pose + ``gps_offset_m`` along the
                                    heading), heading, acceleration (3-D norm)
``/apollo/canbus/chassis``          speed, gear, brake, throttle, engine, beams, horn,
                                    hazard lights, turn signal, manual intervention
                                    (``error_code == MANUAL_INTERVENTION``, LawBreaker)
``/apollo/perception/obstacles``    agents: type, box, speed (velocity norm), polygon;
                                    distance to the ego polygon to polygon (0 on overlap)
``/apollo/perception/traffic_light`` traffic lights: colour, blink (none when
                                    ``contain_lights`` is false)
``/apollo/planning``                planned turn (``decision.vehicle_signal``), the
                                    ``isOverTaking`` extra (an overtake or nudge decision)
``/apollo/routing_response``        destination: the last routing waypoint; distance
                                    from the ego polygon to it
=================================== ====================================================

Map-dependent context (junction / stop line / crosswalk / stop sign distances, lane
number, speed limit) comes from the ``road_map`` the caller passes (see ``roadmap``);
without one it stays unknown. A light whose id names a traffic-light site of the map gets
the distance to that site's stop line.

Defaults follow LawBreaker's ego (4.7 m × 2.06 m, localisation point 1.348649 m behind the
centre; ``TracePreprocess.get_ego_polygon``); pass your vehicle's values otherwise.
"""

from __future__ import annotations

import bisect
import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..scene import (
    Agent,
    AgentType,
    Box,
    Ego,
    LightColor,
    PlannedTurn,
    Record,
    RecordMeta,
    RoadContext,
    RoadMap,
    Scene,
    TrafficLightState,
    TurnSignal,
)
from .apollo_codes import (
    CHASSIS,
    EGO_GPS_OFFSET_M,
    EGO_LENGTH_M,
    EGO_WIDTH_M,
    LOCALIZATION,
    MANUAL_INTERVENTION,
    OBSTACLE_AGENT_TYPES,
    OBSTACLES,
    PLANNING,
    ROUTING,
    TOPICS,
    TRAFFIC_LIGHT,
    UNKNOWN_UNMOVABLE,
    cyber_record_class,
)
from .errors import RecordError
from .geometry import box_corners, boxes_corners, convex_distance_pairs, pad_polygons, point_box_distances, polyline_distance
from .roadmap import _lane_of, _Prepared, road_context

__all__ = ["read_apollo_record", "TOPICS"]

def read_apollo_record(
    path: str | Path,
    *,
    road_map: RoadMap | None = None,
    ego_length_m: float = EGO_LENGTH_M,
    ego_width_m: float = EGO_WIDTH_M,
    gps_offset_m: float = EGO_GPS_OFFSET_M,
    time_of_day_h: float = 12.0,
) -> Record:
    """Read an Apollo cyber record (see the module docstring for what is taken from where).

    ``path`` is one ``.record`` file, or a folder: then every file of it whose name contains
    ``.record`` (Apollo's segments ``x.record.00000``, ``x.record.00001``, ...) is read,
    in name order, as one record.
    """
    path = Path(path)
    source = str(path)
    CyberRecord = cyber_record_class("reading")
    files = sorted(p for p in path.iterdir() if ".record" in p.name) if path.is_dir() else [path]
    if not files:
        raise RecordError("the folder holds no .record files", source=source)
    streams: dict[str, list[tuple[int, Any]]] = {topic: [] for topic in TOPICS}
    for file in files:
        _read_into(CyberRecord, file, streams)
    warnings: list[str] = []
    poses = streams[LOCALIZATION]
    if not poses:
        raise RecordError(
            f"the record has no ego messages ({LOCALIZATION})",
            source=source,
            path=LOCALIZATION,
            hint="record the localisation topic: the scenes follow its clock",
        )
    for topic in (CHASSIS, OBSTACLES, TRAFFIC_LIGHT, PLANNING, ROUTING):
        if not streams[topic]:
            warnings.append(f"no {topic} messages: the fields it gives keep their defaults")
    for topic, items in streams.items():
        if any(items[i][0] < items[i - 1][0] for i in range(1, len(items))):
            items.sort(key=lambda item: item[0])
            warnings.append(f"{topic}: messages out of time order were sorted")

    held = {topic: _Held(items) for topic, items in streams.items() if topic != LOCALIZATION}
    site_lines = _light_stop_lines(road_map)
    prepared = None
    if road_map is not None:
        prepared = _Prepared(road_map)
    destination: tuple[float, float] | None = None

    # pass 1: the ego on the localisation clock, and which message of each topic it sees
    rows: list[tuple[int, float, Any, Box, Ego, int]] = []
    last_time = -math.inf
    dropped = 0
    for k, (t_ns, loc) in enumerate(poses):
        time_s = loc.header.timestamp_sec if loc.header.timestamp_sec > 0 else t_ns / 1e9
        if not time_s > last_time:
            dropped += 1
            continue
        last_time = time_s
        pose = loc.pose
        where = f"{LOCALIZATION}[{k}].pose"
        x = _need(pose.position, "x", f"{where}.position", source)
        y = _need(pose.position, "y", f"{where}.position", source)
        heading = _need(pose, "heading", where, source)
        box = Box(x + gps_offset_m * math.cos(heading), y + gps_offset_m * math.sin(heading), heading, ego_length_m, ego_width_m)
        ax, ay, az = (_f(pose.linear_acceleration, c) for c in "xyz")
        plan = held[PLANNING].at(t_ns)
        ego = _ego(box, held[CHASSIS].at(t_ns), plan, pose, math.sqrt(ax * ax + ay * ay + az * az))
        rows.append((t_ns, time_s, loc, box, ego, held[OBSTACLES].index_at(t_ns)))

    # pass 2: every obstacle message parsed once; all (scene, obstacle) distances at once
    parsed = [_parse_obstacles(msg) for msg in held[OBSTACLES].msgs]
    pair_scene, pair_poly = [], []
    for i, row in enumerate(rows):
        if row[5] >= 0:
            for poly in parsed[row[5]][1]:
                pair_scene.append(i)
                pair_poly.append(poly)
    ego_boxes = np.array([[b.x_m, b.y_m, b.heading_rad, b.length_m, b.width_m] for b in (row[3] for row in rows)])
    ego_polys = boxes_corners(*ego_boxes.T)
    distances = np.zeros(0)
    if pair_poly:
        distances = convex_distance_pairs(np.stack([ego_polys[i] for i in pair_scene]), pad_polygons(pair_poly))

    # the routing end point each scene sees, and the distance from the ego's box to it
    dest_points = []
    for t_ns, *_ in rows:
        routing = held[ROUTING].at(t_ns)
        if routing is not None and len(routing.routing_request.waypoint):
            end = routing.routing_request.waypoint[-1].pose
            if end.HasField("x") and end.HasField("y"):
                destination = (_f(end, "x"), _f(end, "y"))
        dest_points.append(destination)
    dest_m = _destination_distances(dest_points, [row[3] for row in rows])

    # pass 3: the scenes
    scenes: list[Scene] = []
    cursor = 0
    light_cache: dict[int, tuple[TrafficLightState, ...]] = {}
    overtaking_cache: dict[int, float] = {}
    for i, (t_ns, time_s, loc, box, ego, obstacles_at) in enumerate(rows):
        ego_poly = ego_polys[i]
        agents: tuple[Agent, ...] = ()
        if obstacles_at >= 0:
            specs = parsed[obstacles_at][0]
            agents = tuple(
                Agent(id=a, type=b, box=c, speed_mps=d, is_static=e, distance_to_ego_m=float(distances[cursor + j]))
                for j, (a, b, c, d, e) in enumerate(specs)
            )
            cursor += len(specs)
        light_at = held[TRAFFIC_LIGHT].index_at(t_ns)
        if light_at < 0:
            lights: tuple[TrafficLightState, ...] = ()
        elif site_lines:  # the stop line distances depend on the ego
            lights = _lights(held[TRAFFIC_LIGHT].msgs[light_at], site_lines, ego_poly)
        else:
            if light_at not in light_cache:
                light_cache[light_at] = _lights(held[TRAFFIC_LIGHT].msgs[light_at], site_lines, ego_poly)
            lights = light_cache[light_at]
        plan_at = held[PLANNING].index_at(t_ns)
        extras: tuple[tuple[str, float], ...] = ()
        if plan_at >= 0:
            if plan_at not in overtaking_cache:
                overtaking_cache[plan_at] = 1.0 if _overtaking(held[PLANNING].msgs[plan_at]) else 0.0
            extras = (("isOverTaking", overtaking_cache[plan_at]),)
        road = RoadContext()
        if prepared is not None:
            road = road_context(box, prepared)
            if ego.lane_id is None:
                lane = _lane_of(prepared, box)
                if lane is not None:
                    ego = dataclasses.replace(ego, lane_id=lane.id)
        scenes.append(
            Scene(
                time_s=time_s,
                ego=ego,
                agents=agents,
                traffic_lights=lights,
                road=road,
                time_of_day_h=time_of_day_h,
                destination_distance_m=dest_m[i],
                extras=extras,
                sequence_num=int(loc.header.sequence_num) if loc.header.HasField("sequence_num") else None,
            )
        )
    if dropped:
        warnings.append(f"{LOCALIZATION}: {dropped} message(s) with a repeated or earlier time stamp dropped")
    meta = RecordMeta(
        source="apollo-record",
        road_map=road_map,
        destination=destination,
        warnings=tuple(warnings),
    )
    return Record(scenes=tuple(scenes), meta=meta)


def _read_into(CyberRecord: Any, file: Path, streams: dict[str, list[tuple[int, Any]]]) -> None:
    source = str(file)
    try:
        rec = CyberRecord(source)
    except Exception as exc:  # noqa: BLE001 - cyber_record raises many kinds on bad files
        raise RecordError(f"not a readable cyber record: {type(exc).__name__}: {exc}", source=source) from None
    try:
        for topic, msg, t_ns in rec.read_messages(topics=list(TOPICS)):
            expected = TOPICS.get(topic)
            if expected is None:
                continue
            got = msg.DESCRIPTOR.full_name
            if got != expected:
                raise RecordError(
                    f"unexpected message type {got} on {topic}",
                    source=source,
                    path=topic,
                    hint=f"this reader expects {expected}",
                )
            streams[topic].append((int(t_ns), msg))
    except RecordError:
        raise
    except Exception as exc:  # noqa: BLE001 - a truncated or corrupt file
        raise RecordError(f"the record is corrupt or truncated: {type(exc).__name__}: {exc}", source=source) from None
    finally:
        close = getattr(rec, "close", None)
        if callable(close):
            close()


def _f(msg: Any, name: str, default: float = 0.0) -> float:
    """A float field; Apollo's protos default unset floats to NaN, which means "not given"."""
    if not msg.HasField(name):
        return default
    value = float(getattr(msg, name))
    return default if math.isnan(value) else value


def _need(msg: Any, name: str, where: str, source: str) -> float:
    value = float(getattr(msg, name)) if msg.HasField(name) else math.nan
    if math.isnan(value):
        raise RecordError("missing field (the ego pose needs it)", source=source, path=f"{where}.{name}")
    return value


class _Held:
    """Sample-and-hold lookup: the latest message written at or before a time."""

    def __init__(self, items: list[tuple[int, Any]]) -> None:
        self.times = [t for t, _ in items]
        self.msgs = [m for _, m in items]

    def index_at(self, t_ns: int) -> int:
        return bisect.bisect_right(self.times, t_ns) - 1

    def at(self, t_ns: int) -> Any:
        i = self.index_at(t_ns)
        return self.msgs[i] if i >= 0 else None


def _ego(box: Box, chassis: Any, plan: Any, pose: Any, accel: float) -> Ego:
    if chassis is None:
        v = pose.linear_velocity
        return Ego(box=box, speed_mps=math.hypot(_f(v, "x"), _f(v, "y")), accel_mps2=accel)
    signal = chassis.signal
    turn = int(signal.turn_signal) if chassis.HasField("signal") else 0
    planned = int(plan.decision.vehicle_signal.turn_signal) if plan is not None else 0
    return Ego(
        box=box,
        speed_mps=_f(chassis, "speed_mps"),
        accel_mps2=accel,
        gear=int(chassis.gear_location),
        brake_pct=_f(chassis, "brake_percentage"),
        throttle_pct=_f(chassis, "throttle_percentage"),
        low_beam=bool(signal.low_beam or chassis.low_beam_signal),
        high_beam=bool(signal.high_beam or chassis.high_beam_signal),
        horn=bool(signal.horn or chassis.horn),
        hazard_lights=bool(signal.emergency_light),
        engine_on=bool(chassis.engine_started),
        turn_signal=TurnSignal(turn) if turn in (0, 1, 2, 3) else TurnSignal.NONE,
        planned_turn=PlannedTurn(planned) if planned in (0, 1, 2, 3) else PlannedTurn.FORWARD,
        manual_intervention=int(chassis.error_code) == MANUAL_INTERVENTION,
    )


def _parse_obstacles(msg: Any) -> tuple[list[tuple[str, AgentType, Box, float, bool]], list[np.ndarray]]:
    """The agents of one perception message (without distances) and their polygons."""
    specs, polys = [], []
    for o in msg.perception_obstacle:
        box = Box(_f(o.position, "x"), _f(o.position, "y"), _f(o, "theta"), _f(o, "length"), _f(o, "width"))
        if len(o.polygon_point) >= 3:
            polys.append(np.array([[_f(p, "x"), _f(p, "y")] for p in o.polygon_point]))
        else:
            polys.append(box_corners(box))
        v = o.velocity
        specs.append(
            (
                str(o.id),
                OBSTACLE_AGENT_TYPES.get(int(o.type), AgentType.UNKNOWN),
                box,
                math.sqrt(sum(_f(v, c) ** 2 for c in "xyz")),
                int(o.type) == UNKNOWN_UNMOVABLE,
            )
        )
    return specs, polys


def _light_stop_lines(road_map: RoadMap | None) -> dict[str, np.ndarray]:
    if road_map is None:
        return {}
    lines = {s.id: np.asarray(s.line, dtype=np.float64) for s in road_map.stop_lines}
    return {t.id: lines[t.stop_line] for t in road_map.traffic_lights if t.stop_line in lines}


def _lights(msg: Any, site_lines: dict[str, np.ndarray], ego_poly: np.ndarray) -> tuple[TrafficLightState, ...]:
    if msg is None or not msg.contain_lights:
        return ()
    out = []
    for light in msg.traffic_light:
        line = site_lines.get(light.id)
        color = int(light.color)
        out.append(
            TrafficLightState(
                id=light.id,
                color=LightColor(color) if color in (0, 1, 2, 3, 4) else LightColor.UNKNOWN,
                blink=bool(light.blink),
                stop_line_distance_m=None if line is None else polyline_distance(ego_poly, line),
            )
        )
    return tuple(out)


def _overtaking(plan: Any) -> bool:
    # LawBreaker's bridge: an object decision with overtake.distance_s != 0 or
    # nudge.distance_l != 0 means the ego is overtaking
    for obstacle in plan.decision.object_decision.decision:
        for d in obstacle.object_decision:
            if d.HasField("overtake") and d.overtake.distance_s != 0:
                return True
            if d.HasField("nudge") and d.nudge.distance_l != 0:
                return True
    return False


def _destination_distances(points: list[tuple[float, float] | None], boxes: list[Box]) -> list[float | None]:
    """Distance from each ego box to its scene's destination point (0 when inside)."""
    known = [k for k, p in enumerate(points) if p is not None]
    out: list[float | None] = [None] * len(points)
    if not known:
        return out
    pts = np.array([points[k] for k in known])
    b = np.array([[boxes[k].x_m, boxes[k].y_m, boxes[k].heading_rad, boxes[k].length_m, boxes[k].width_m] for k in known])
    d = point_box_distances(pts[:, 0], pts[:, 1], *b.T)
    for k, value in zip(known, d.tolist()):
        out[k] = value
    return out
