"""The small map format, and the map-derived ``RoadContext`` of a scene.

A map is a JSON object (docs/records.md)::

    {"format": "fixdrive-map", "version": 1,
     "lanes": [{"id": "l1", "centerline": [[0, 0], [100, 0]], "width_m": 3.5,
                "road_id": "r1", "speed_limit_kmh": 50, "turn": 0}],
     "junctions": [{"id": "j1", "polygon": [[100, -10], [120, -10], [120, 10], [100, 10]]}],
     "crosswalks": [{"id": "c1", "polygon": [...]}],
     "stop_lines": [{"id": "s1", "line": [[98, -7], [98, 7]]}],
     "stop_signs": [{"id": "ss1", "position": [97, 8], "stop_line": "s1"}],
     "traffic_lights": [{"id": "tl1", "position": [99, 8], "stop_line": "s1"}]}

Coordinates are map metres, the frame of the scenes. The fields are those of
``fixdrive_core.scene.RoadMap`` (``Lane``, ``Junction``, ...).

``road_context(ego_box, road_map)`` measures what LawBreaker's bridge measures with its map
(``bridge/lgsvl_method.py``; docs/records.md §5): the distance from the ego's footprint to the nearest
junction / crosswalk / stop-sign stop line that meets the rectangle of the ego's width
reaching 200 m ahead of its front bumper; the stop line distance over traffic-light and
stop-sign stop lines with the rectangle starting at the rear bumper (0 once the car is over
the line); whether the ego is in a junction; the lane it drives in (the nearest centreline
within half a lane width whose direction is within 90° of the ego's heading), the number
of lanes of that lane's road (0 inside a junction, as LawBreaker), its speed limit and turn
code. +inf means "none ahead".

``read_apollo_map`` converts an Apollo HD map (``base_map.bin`` / ``.txt``) to this format.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..scene import Box, Crosswalk, Junction, Lane, Record, RoadContext, RoadMap, Scene, StopLine, StopSign, TrafficLightSite
from .apollo_codes import apollo_extra_missing
from .errors import RecordError
from .format import _DecodeError, from_jsonable, to_jsonable
from .geometry import (
    ahead_rectangle,
    box_corners,
    point_polyline_distance,
    polygon_distance,
    polygons_overlap,
    polyline_distance,
    polyline_touches,
)

__all__ = [
    "MAP_FORMAT",
    "LOOK_AHEAD_M",
    "load_road_map",
    "save_road_map",
    "parse_road_map",
    "read_apollo_map",
    "apollo_map_to_road_map",
    "road_context",
    "with_road_context",
]

MAP_FORMAT = "fixdrive-map"
LOOK_AHEAD_M = 200.0  # LawBreaker's look-ahead rectangle (``bridge/lgsvl_method.py``)


def parse_road_map(data: Any, *, source: str = "<string>") -> RoadMap:
    """A ``RoadMap`` from the parsed JSON object; errors name the JSON path."""
    if not isinstance(data, dict):
        raise RecordError("expected a map object", source=source, path="$")
    if data.get("format", MAP_FORMAT) != MAP_FORMAT:
        raise RecordError(f"not a {MAP_FORMAT} file", source=source, path="format")
    if data.get("version", 1) != 1:
        raise RecordError(f"unsupported map version {data.get('version')!r}", source=source, path="version")
    body = {k: v for k, v in data.items() if k not in ("format", "version")}
    try:
        road_map = from_jsonable(RoadMap, body, "$")
    except _DecodeError as exc:
        raise RecordError(exc.message, source=source, path=exc.path) from None
    _check_map(road_map, source)
    return road_map


def _check_map(m: RoadMap, source: str) -> None:
    def need(points: tuple, minimum: int, path: str) -> None:
        if len(points) < minimum:
            raise RecordError(f"needs at least {minimum} points, got {len(points)}", source=source, path=path)

    for i, lane in enumerate(m.lanes):
        need(lane.centerline, 2, f"$.lanes[{i}].centerline")
        if not lane.width_m > 0:
            raise RecordError("a lane width must be positive", source=source, path=f"$.lanes[{i}].width_m")
    for kind in ("junctions", "crosswalks"):
        for i, item in enumerate(getattr(m, kind)):
            need(item.polygon, 3, f"$.{kind}[{i}].polygon")
    for i, line in enumerate(m.stop_lines):
        need(line.line, 2, f"$.stop_lines[{i}].line")
    ids = {s.id for s in m.stop_lines}
    for kind in ("stop_signs", "traffic_lights"):
        for i, item in enumerate(getattr(m, kind)):
            if item.stop_line is not None and item.stop_line not in ids:
                raise RecordError(
                    f"names the stop line {item.stop_line!r}, which the map does not have",
                    source=source,
                    path=f"$.{kind}[{i}].stop_line",
                )


def load_road_map(path: str | Path) -> RoadMap:
    """Read a map file: the small map format (JSON), or an Apollo HD map (``.bin``,
    ``.txt``; see ``read_apollo_map``)."""
    path = Path(path)
    if path.suffix.lower() in (".bin", ".txt"):
        return read_apollo_map(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise RecordError(f"cannot read the map: {exc}", source=str(path)) from None
    except json.JSONDecodeError as exc:
        raise RecordError(f"malformed JSON: {exc.msg}", source=str(path), line=exc.lineno, column=exc.colno) from None
    except RecursionError:
        raise RecordError("malformed JSON: nested too deeply", source=str(path)) from None
    return parse_road_map(data, source=str(path))


def save_road_map(road_map: RoadMap, path: str | Path) -> None:
    data = {"format": MAP_FORMAT, "version": 1, **to_jsonable(road_map)}
    Path(path).write_text(json.dumps(data, indent=1, allow_nan=False) + "\n", encoding="utf-8")


# -------------------------------------------------------------------- measurements
class _Prepared:
    """Numpy arrays of a map, built once per record."""

    def __init__(self, m: RoadMap) -> None:
        self.map = m
        self.junctions = [np.asarray(j.polygon, dtype=np.float64) for j in m.junctions]
        self.crosswalks = [np.asarray(c.polygon, dtype=np.float64) for c in m.crosswalks]
        lines = {s.id: np.asarray(s.line, dtype=np.float64) for s in m.stop_lines}
        sign_ids = {s.stop_line for s in m.stop_signs if s.stop_line}
        light_ids = {t.stop_line for t in m.traffic_lights if t.stop_line}
        self.sign_lines = [lines[i] for i in sorted(sign_ids)]
        # every stop line serves a light or a sign; a map that does not say which counts all
        used = sign_ids | light_ids
        self.stop_lines = [lines[i] for i in sorted(used)] if used else list(lines.values())
        self.lanes = [(lane, np.asarray(lane.centerline, dtype=np.float64)) for lane in m.lanes]
        self.road_lanes: dict[str | None, int] = {}
        for lane in m.lanes:
            if lane.road_id is not None:
                self.road_lanes[lane.road_id] = self.road_lanes.get(lane.road_id, 0) + 1


def _nearest(ego_poly: np.ndarray, zone: np.ndarray, items: list[np.ndarray], line: bool) -> float:
    best = math.inf
    for item in items:
        touches = polyline_touches(zone, item) if line else polygons_overlap(zone, item)
        if touches:
            d = polyline_distance(ego_poly, item) if line else polygon_distance(ego_poly, item)
            best = min(best, d)
    return best


def _lane_of(p: _Prepared, box: Box):
    best, best_d = None, math.inf
    for lane, line in p.lanes:
        d, j = point_polyline_distance((box.x_m, box.y_m), line)
        if d > lane.width_m / 2 or d >= best_d:
            continue
        seg = line[j + 1] - line[j]
        heading = math.atan2(seg[1], seg[0])
        if abs(math.remainder(heading - box.heading_rad, 2 * math.pi)) < math.pi / 2:
            best, best_d = lane, d
    return best


def road_context(ego_box: Box, road_map: RoadMap | _Prepared) -> RoadContext:
    """The map-derived quantities of the ego's situation (see the module docstring)."""
    p = road_map if isinstance(road_map, _Prepared) else _Prepared(road_map)
    ego_poly = box_corners(ego_box)
    front = ahead_rectangle(ego_box, LOOK_AHEAD_M)
    from_rear = ahead_rectangle(ego_box, LOOK_AHEAD_M, from_rear=True)
    in_junction = any(polygons_overlap(ego_poly, j) for j in p.junctions)
    lane = _lane_of(p, ego_box)
    if in_junction:
        lane_number = 0  # LawBreaker's check_current_lane: 0 inside a junction
    elif lane is None:
        lane_number = None
    else:
        lane_number = p.road_lanes.get(lane.road_id, 1)
    return RoadContext(
        junction_ahead_m=_nearest(ego_poly, front, p.junctions, line=False),
        stop_line_ahead_m=_nearest(ego_poly, from_rear, p.stop_lines, line=True),
        crosswalk_ahead_m=_nearest(ego_poly, front, p.crosswalks, line=False),
        stop_sign_ahead_m=_nearest(ego_poly, front, p.sign_lines, line=True),
        in_junction=in_junction,
        lane_number=lane_number,
        speed_limit_kmh=None if lane is None else lane.speed_limit_kmh,
        lane_turn=None if lane is None else lane.turn,
    )


def with_road_context(record: Record, road_map: RoadMap, *, overwrite: bool = False) -> Record:
    """``record`` with every scene's ``RoadContext`` measured on ``road_map``.

    Fields the producer already filled are kept unless ``overwrite``; the ego's
    ``lane_id`` is filled when it was unknown. The map is kept in ``meta.road_map``.
    """
    p = _Prepared(road_map)
    scenes = []
    for scene in record.scenes:
        measured = road_context(scene.ego.box, p)
        scenes.append(_merge(scene, measured, p, overwrite))
    meta = dataclasses.replace(record.meta, road_map=road_map)
    return Record(scenes=tuple(scenes), meta=meta)


def _merge(scene: Scene, measured: RoadContext, p: _Prepared, overwrite: bool) -> Scene:
    old = scene.road
    changes = {
        f.name: getattr(measured, f.name)
        for f in dataclasses.fields(RoadContext)
        if getattr(measured, f.name) is not None and (overwrite or getattr(old, f.name) is None)
    }
    road = dataclasses.replace(old, **changes) if changes else old
    ego = scene.ego
    if ego.lane_id is None:
        lane = _lane_of(p, ego.box)
        if lane is not None:
            ego = dataclasses.replace(ego, lane_id=lane.id)
    return dataclasses.replace(scene, road=road, ego=ego)


# ------------------------------------------------------------------ Apollo HD maps
def read_apollo_map(path: str | Path) -> RoadMap:
    """Convert an Apollo HD map (``base_map.bin`` or the text form ``base_map.txt``) to the
    small map format (needs the ``apollo`` extra for the ``apollo.hdmap.Map`` message).

    Lanes: the central curve's points, width from the left + right width samples (median;
    3.5 m without samples), the road that lists the lane, the speed limit (m/s -> km/h),
    the turn (Apollo NO_TURN / LEFT / RIGHT / U_TURN -> 0 / 1 / 2 / 3) and the forward
    neighbours. Junctions and crosswalks: their polygons. Every stop line curve of a signal
    or a stop sign becomes a ``StopLine`` (``<id>/stop_line<i>``); signals become
    traffic-light sites at the centre of their boundary.
    """
    path = Path(path)
    try:
        from wheelos_msgs.map_msgs import map_pb2
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise apollo_extra_missing("reading Apollo maps", "wheelos-msgs", exc) from None
    from google.protobuf import text_format

    hdmap = map_pb2.Map()
    try:
        data = path.read_bytes()
        if path.suffix.lower() == ".txt":
            text_format.Parse(data.decode("utf-8"), hdmap)
        else:
            hdmap.ParseFromString(data)
    except OSError as exc:
        raise RecordError(f"cannot read the map: {exc.strerror or exc}", source=str(path)) from None
    except Exception as exc:  # noqa: BLE001 - protobuf's DecodeError / ParseError and friends
        raise RecordError(f"not an Apollo HD map: {type(exc).__name__}: {exc}", source=str(path)) from None
    return apollo_map_to_road_map(hdmap)


def _curve_points(curve: Any) -> tuple[tuple[float, float], ...]:
    points: list[tuple[float, float]] = []
    for segment in curve.segment:
        for p in segment.line_segment.point:
            xy = (float(p.x), float(p.y))
            if not points or points[-1] != xy:
                points.append(xy)
    return tuple(points)


def apollo_map_to_road_map(hdmap: Any) -> RoadMap:
    """An ``apollo.hdmap.Map`` message as a ``RoadMap`` (see ``read_apollo_map``)."""
    road_of = {lane_id.id: road.id.id for road in hdmap.road for section in road.section for lane_id in section.lane_id}
    lanes = []
    for lane in hdmap.lane:
        centre = _curve_points(lane.central_curve)
        if len(centre) < 2:
            continue
        widths = [a.width + b.width for a, b in zip(lane.left_sample, lane.right_sample)]
        turn = int(lane.turn)
        lanes.append(
            Lane(
                id=lane.id.id,
                centerline=centre,
                width_m=float(np.median(widths)) if widths else 3.5,
                left_neighbour=lane.left_neighbor_forward_lane_id[0].id if len(lane.left_neighbor_forward_lane_id) else None,
                right_neighbour=lane.right_neighbor_forward_lane_id[0].id if len(lane.right_neighbor_forward_lane_id) else None,
                road_id=road_of.get(lane.id.id),
                speed_limit_kmh=3.6 * lane.speed_limit if lane.HasField("speed_limit") else None,
                turn=turn - 1 if 1 <= turn <= 4 else 0,
            )
        )
    stop_lines, lights, signs = [], [], []
    for signal in hdmap.signal:
        ids = []
        for i, curve in enumerate(signal.stop_line):
            pts = _curve_points(curve)
            if len(pts) >= 2:
                ids.append(f"{signal.id.id}/stop_line{i}")
                stop_lines.append(StopLine(id=ids[-1], line=pts))
        boundary = [(p.x, p.y) for p in signal.boundary.point]
        if boundary:
            position = (float(np.mean([b[0] for b in boundary])), float(np.mean([b[1] for b in boundary])))
        elif ids:
            position = stop_lines[-1].line[0]
        else:
            continue
        lights.append(TrafficLightSite(id=signal.id.id, position=position, stop_line=ids[0] if ids else None))
    for sign in hdmap.stop_sign:
        ids = []
        for i, curve in enumerate(sign.stop_line):
            pts = _curve_points(curve)
            if len(pts) >= 2:
                ids.append(f"{sign.id.id}/stop_line{i}")
                stop_lines.append(StopLine(id=ids[-1], line=pts))
        if ids:
            signs.append(StopSign(id=sign.id.id, position=stop_lines[-1].line[0], stop_line=ids[0]))

    def polygon(msg: Any) -> tuple[tuple[float, float], ...]:
        return tuple((float(p.x), float(p.y)) for p in msg.polygon.point)

    return RoadMap(
        lanes=tuple(lanes),
        junctions=tuple(Junction(id=j.id.id, polygon=polygon(j)) for j in hdmap.junction if len(j.polygon.point) >= 3),
        crosswalks=tuple(Crosswalk(id=c.id.id, polygon=polygon(c)) for c in hdmap.crosswalk if len(c.polygon.point) >= 3),
        stop_lines=tuple(stop_lines),
        stop_signs=tuple(signs),
        traffic_lights=tuple(lights),
    )
