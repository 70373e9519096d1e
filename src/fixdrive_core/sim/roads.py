"""Road layouts: straight multi-lane roads and 4-way / T junctions, as paths and route tables.

A layout (``fixdrive_core.scenarios.schema``) becomes:

* a :class:`RouteTable` for every route something drives: the sampled path plus, per sample,
  the lane facts the planner and LawBreaker's signals need (lanes on the road, lane index
  from the right, neighbour lanes and boundary types, speed limit, junction membership,
  planned turn);
* the map features along the ego's route (junction, stop lines with their light or stop
  sign, crosswalks) as arc-length intervals;
* a :class:`fixdrive_core.scene.RoadMap` for the record (renderers and readers use it).

Junction geometry (right-hand traffic): the junction is the square ``|x|, |y| ≤ h`` with
``h = lanes × width + 8 m`` (corner room, so turn radii are Sunnyvale-like 10–17 m). Each arm is the south arm rotated about the origin. Turns are
circular arcs between the approach lane and the exit lane with the same index, so a
left turn from lane k has radius ``h + x_k`` and a right turn ``h − x_k``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from .. import scene as sc
from ..scenarios import schema as S
from .geometry import Path, polyline_path

__all__ = [
    "NEIGHBOUR_NONE",
    "NEIGHBOUR_FORWARD",
    "NEIGHBOUR_FORWARD_SOLID",
    "NEIGHBOUR_REVERSE",
    "NEIGHBOUR_REVERSE_SOLID",
    "RouteTable",
    "StopLineOnRoute",
    "RouteFeatures",
    "RoadWorld",
    "build_road",
]

# neighbour-lane codes per route sample (Apollo's lane-borrow boundary test, §7.2)
NEIGHBOUR_NONE = 0
NEIGHBOUR_FORWARD = 1  # same direction, dashed boundary
NEIGHBOUR_FORWARD_SOLID = 2  # same direction, solid white
NEIGHBOUR_REVERSE = 3  # opposite direction, dashed yellow
NEIGHBOUR_REVERSE_SOLID = 4  # opposite direction, solid or double yellow

ARM_ROTATION = {"south": 0.0, "east": math.pi / 2, "north": math.pi, "west": -math.pi / 2}
_ARMS = ("south", "east", "north", "west")
CROSSWALK_WIDTH_M = 4.0
JUNCTION_MARGIN_M = 8.0


def _exit_arm(arm: str, movement: str) -> str:
    idx = _ARMS.index(arm)
    step = {"straight": 2, "left": 3, "right": 1}[movement]
    return _ARMS[(idx + step) % 4]


@dataclass(frozen=True, eq=False)
class RouteTable:
    """A route's path and its per-sample lane facts (all arrays aligned with ``path.s_m``)."""

    path: Path
    lane_count: np.ndarray  # same-direction lanes on the road here; 0 inside a junction
    lane_index: np.ndarray  # from the right, 0 = rightmost
    left: np.ndarray  # NEIGHBOUR_* codes
    right: np.ndarray
    speed_limit_mps: np.ndarray
    in_junction: np.ndarray  # bool
    turn: np.ndarray  # PlannedTurn code while turning inside the junction
    lane_width_m: float
    lane_ids: tuple[str, ...]  # per sample index into this tuple: lane_ref
    lane_ref: np.ndarray
    min_speed_mps: float = 0.0
    min_speed_zone_m: tuple[float, float] | None = None  # route arc-length interval; None = everywhere
    boundary_code: int = NEIGHBOUR_FORWARD  # between same-direction lanes
    center_code: int = NEIGHBOUR_NONE  # beyond the innermost lane (the centre line)


@dataclass(frozen=True)
class StopLineOnRoute:
    s_m: float  # route arc length of the stop line
    line_id: str
    light_id: str | None = None
    stop_sign_id: str | None = None


@dataclass(frozen=True)
class RouteFeatures:
    junctions: tuple[tuple[float, float, str], ...] = ()  # (s_in, s_out, id)
    stop_lines: tuple[StopLineOnRoute, ...] = ()
    crosswalks: tuple[tuple[float, float, str], ...] = ()


@dataclass(frozen=True, eq=False)
class RoadWorld:
    road_map: sc.RoadMap
    junction_half_m: float  # 0 on straight roads
    junction_polygon: tuple[tuple[float, float], ...] | None
    crosswalk_polygons: dict[str, tuple[tuple[float, float], ...]] = field(default_factory=dict)
    stop_sign_arms: tuple[str, ...] = ()
    # builders, kept so agents and the ego can ask for any route
    layout: object = None

    def route(self, route: S.Route) -> RouteTable:
        return _route_table(self, route)

    def features(self, table: RouteTable, route: S.Route) -> RouteFeatures:
        return _features(self, table, route)

    def stop_line_s(self, route: S.Route) -> float | None:
        """Arc length of the stop line on the approach of a junction route (None elsewhere)."""
        lay = self.layout
        if not isinstance(lay, S.JunctionLayout) or route.arm is None or route.crossing:
            return None
        return lay.arm_length_m - _stop_line_setback(lay, route.arm)


# --------------------------------------------------------------------------- helpers
def _rotate(points: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.column_stack([points[:, 0] * c - points[:, 1] * s, points[:, 0] * s + points[:, 1] * c])


def _arc(cx: float, cy: float, r: float, a0: float, a1: float) -> np.ndarray:
    n = max(6, int(abs(a1 - a0) * r / 0.4))
    a = np.linspace(a0, a1, n)
    return np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)])


def _stop_line_setback(lay: S.JunctionLayout, arm: str) -> float:
    """Distance of the stop line before the junction edge (a crosswalk sits in between)."""
    return CROSSWALK_WIDTH_M + 2.0 if arm in lay.crosswalks else 0.5


def _lane_x(lay_lanes: int, width: float, k: int) -> float:
    return width / 2 + (lay_lanes - 1 - k) * width


def _center_code(center_line: str) -> int:
    return NEIGHBOUR_REVERSE if center_line == "dashed_yellow" else NEIGHBOUR_REVERSE_SOLID


# --------------------------------------------------------------------------- building
def build_road(layout: S.StraightLayout | S.JunctionLayout) -> RoadWorld:
    if isinstance(layout, S.StraightLayout):
        return _build_straight(layout)
    return _build_junction(layout)


def _build_straight(lay: S.StraightLayout) -> RoadWorld:
    w, n, m = lay.lane_width_m, lay.lanes, lay.opposite_lanes
    lanes = []
    for k in range(n):
        y = -(w / 2 + (n - 1 - k) * w)
        lanes.append(
            sc.Lane(
                id=f"fwd_{k}",
                centerline=((0.0, y), (lay.length_m, y)),
                width_m=w,
                left_neighbour=f"fwd_{k + 1}" if k + 1 < n else None,
                right_neighbour=f"fwd_{k - 1}" if k > 0 else None,
                road_id="road",
                speed_limit_kmh=lay.speed_limit_kmh,
            )
        )
    for j in range(m):
        y = w / 2 + (m - 1 - j) * w
        lanes.append(
            sc.Lane(
                id=f"opp_{j}",
                centerline=((lay.length_m, y), (0.0, y)),
                width_m=w,
                left_neighbour=f"opp_{j + 1}" if j + 1 < m else None,
                right_neighbour=f"opp_{j - 1}" if j > 0 else None,
                road_id="road",
                speed_limit_kmh=lay.speed_limit_kmh,
            )
        )
    crosswalks = []
    polys = {}
    for i, c in enumerate(lay.crosswalks_m):
        half = lay.crosswalk_width_m / 2
        poly = ((c - half, -n * w), (c + half, -n * w), (c + half, m * w), (c - half, m * w))
        crosswalks.append(sc.Crosswalk(id=f"crosswalk_{i}", polygon=poly))
        polys[f"crosswalk_{i}"] = poly
    road_map = sc.RoadMap(lanes=tuple(lanes), crosswalks=tuple(crosswalks))
    return RoadWorld(road_map=road_map, junction_half_m=0.0, junction_polygon=None, crosswalk_polygons=polys, layout=lay)


def _build_junction(lay: S.JunctionLayout) -> RoadWorld:
    w, n = lay.lane_width_m, lay.lanes
    h = n * w + JUNCTION_MARGIN_M
    arms = [a for a in _ARMS if not (lay.kind == "t_junction" and a == lay.missing_arm)]
    lanes, stop_lines, signs, lights, crosswalks = [], [], [], [], []
    polys = {}
    for arm in arms:
        rot = ARM_ROTATION[arm]
        setback = _stop_line_setback(lay, arm)
        for k in range(n):
            x = _lane_x(n, w, k)
            pin = _rotate(np.array([[x, -h - lay.arm_length_m], [x, -h]]), rot)
            pout = _rotate(np.array([[-x, -h], [-x, -h - lay.arm_length_m]]), rot)
            lanes.append(sc.Lane(id=f"{arm}_in_{k}", centerline=tuple(map(tuple, pin.round(3))), width_m=w, road_id=arm, speed_limit_kmh=lay.speed_limit_kmh))
            lanes.append(sc.Lane(id=f"{arm}_out_{k}", centerline=tuple(map(tuple, pout.round(3))), width_m=w, road_id=arm, speed_limit_kmh=lay.speed_limit_kmh))
        line = _rotate(np.array([[0.0, -h - setback], [n * w, -h - setback]]), rot)
        line_id = f"stop_line_{arm}"
        stop_lines.append(sc.StopLine(id=line_id, line=tuple(map(tuple, line.round(3)))))
        mid = tuple(float(v) for v in line.mean(axis=0).round(3))
        if arm in lay.stop_signs:
            signs.append(sc.StopSign(id=f"stop_sign_{arm}", position=mid, stop_line=line_id))
        if arm in lay.lights:
            lights.append(sc.TrafficLightSite(id=f"light_{arm}", position=mid, stop_line=line_id))
        if arm in lay.crosswalks:
            band = np.array(
                [[-n * w, -h - 1.0 - CROSSWALK_WIDTH_M], [n * w, -h - 1.0 - CROSSWALK_WIDTH_M], [n * w, -h - 1.0], [-n * w, -h - 1.0]]
            )
            poly = tuple(map(tuple, _rotate(band, rot).round(3)))
            crosswalks.append(sc.Crosswalk(id=f"crosswalk_{arm}", polygon=poly))
            polys[f"crosswalk_{arm}"] = poly
    jpoly = ((-h, -h), (h, -h), (h, h), (-h, h))
    road_map = sc.RoadMap(
        lanes=tuple(lanes),
        junctions=(sc.Junction(id="junction", polygon=jpoly),),
        crosswalks=tuple(crosswalks),
        stop_lines=tuple(stop_lines),
        stop_signs=tuple(signs),
        traffic_lights=tuple(lights),
    )
    return RoadWorld(
        road_map=road_map,
        junction_half_m=h,
        junction_polygon=jpoly,
        crosswalk_polygons=polys,
        stop_sign_arms=tuple(lay.stop_signs),
        layout=lay,
    )


# --------------------------------------------------------------------------- routes
def _route_table(world: RoadWorld, route: S.Route) -> RouteTable:
    lay = world.layout
    if isinstance(lay, S.StraightLayout):
        return _straight_route(lay, route)
    return _junction_route(world, lay, route)


def _pack(
    path: Path,
    lane_count: np.ndarray,
    lane_index: np.ndarray,
    left: np.ndarray,
    right: np.ndarray,
    limit_mps: float,
    in_junction: np.ndarray,
    turn: np.ndarray,
    width: float,
    lane_ids: tuple[str, ...],
    lane_ref: np.ndarray,
    min_speed_mps: float,
    boundary_code: int = NEIGHBOUR_FORWARD,
    center_code: int = NEIGHBOUR_NONE,
) -> RouteTable:
    return RouteTable(
        path=path,
        lane_count=lane_count.astype(np.int64),
        lane_index=lane_index.astype(np.int64),
        left=left.astype(np.int64),
        right=right.astype(np.int64),
        speed_limit_mps=np.full(len(path.s_m), limit_mps),
        in_junction=in_junction.astype(bool),
        turn=turn.astype(np.int64),
        lane_width_m=width,
        lane_ids=lane_ids,
        lane_ref=lane_ref.astype(np.int64),
        min_speed_mps=min_speed_mps,
        boundary_code=boundary_code,
        center_code=center_code,
    )


def _neighbours(n: int, k: int, boundary_solid: bool, center: int) -> tuple[int, int]:
    left = (NEIGHBOUR_FORWARD_SOLID if boundary_solid else NEIGHBOUR_FORWARD) if k + 1 < n else center
    right = (NEIGHBOUR_FORWARD_SOLID if boundary_solid else NEIGHBOUR_FORWARD) if k > 0 else NEIGHBOUR_NONE
    return left, right


def _straight_route(lay: S.StraightLayout, route: S.Route) -> RouteTable:
    w, n, m = lay.lane_width_m, lay.lanes, lay.opposite_lanes
    limit = lay.speed_limit_kmh / 3.6
    if route.crossing_m is not None or route.crossing:
        c = route.crossing_m if route.crossing_m is not None else lay.length_m / 2
        y0, y1 = -(n * w + 3.0), m * w + 3.0
        pts = [[c, y1], [c, y0]] if route.from_left else [[c, y0], [c, y1]]
        path = polyline_path(pts)
        z = np.zeros(len(path.s_m))
        return _pack(path, z, z, z, z, limit, z, z, w, ("crossing",), z, 0.0)
    if route.opposite:
        if not 0 <= route.lane < m:
            raise ValueError(f"opposite lane {route.lane} does not exist (the road has {m})")
        y = w / 2 + (m - 1 - route.lane) * w
        path = polyline_path([[lay.length_m, y], [0.0, y]])
        count, k = m, route.lane
        lane_id = f"opp_{k}"
        center = _center_code(lay.center_line) if n else NEIGHBOUR_NONE
    else:
        if not 0 <= route.lane < n:
            raise ValueError(f"lane {route.lane} does not exist (the road has {n} lanes)")
        y = -(w / 2 + (n - 1 - route.lane) * w)
        path = polyline_path([[0.0, y], [lay.length_m, y]])
        count, k = n, route.lane
        lane_id = f"fwd_{k}"
        center = _center_code(lay.center_line) if m else NEIGHBOUR_NONE
    ns = len(path.s_m)
    left, right = _neighbours(count, k, lay.lane_boundary == "solid_white", center)
    z = np.zeros(ns)
    boundary = NEIGHBOUR_FORWARD_SOLID if lay.lane_boundary == "solid_white" else NEIGHBOUR_FORWARD
    table = _pack(
        path, np.full(ns, count), np.full(ns, k), np.full(ns, left), np.full(ns, right), limit, z, z, w, (lane_id,), z,
        lay.min_speed_kmh / 3.6, boundary, center,
    )
    if lay.min_speed_zone_m is not None:
        a, b = lay.min_speed_zone_m
        zone = (a, b) if not route.opposite else (lay.length_m - b, lay.length_m - a)
        table = dataclasses.replace(table, min_speed_zone_m=zone)
    return table


def _junction_route(world: RoadWorld, lay: S.JunctionLayout, route: S.Route) -> RouteTable:
    w, n, h, L = lay.lane_width_m, lay.lanes, world.junction_half_m, lay.arm_length_m
    limit = lay.speed_limit_kmh / 3.6
    if route.arm is None:
        raise ValueError("a junction route needs an arm")
    if lay.kind == "t_junction" and route.arm == lay.missing_arm:
        raise ValueError(f"the T junction has no {route.arm} arm")
    rot = ARM_ROTATION[route.arm]
    if route.crossing:
        yc = -h - 1.0 - CROSSWALK_WIDTH_M / 2
        x0, x1 = -(n * w + 3.0), n * w + 3.0
        pts = np.array([[x0, yc], [x1, yc]] if route.from_left else [[x1, yc], [x0, yc]])
        path = polyline_path(_rotate(pts, rot))
        z = np.zeros(len(path.s_m))
        return _pack(path, z, z, z, z, limit, z, z, w, ("crossing",), z, 0.0)
    if not 0 <= route.lane < n:
        raise ValueError(f"lane {route.lane} does not exist (each arm has {n})")
    exit_arm = _exit_arm(route.arm, route.movement)
    if lay.kind == "t_junction" and exit_arm == lay.missing_arm:
        raise ValueError(f"a {route.movement} from the {route.arm} arm leads to the missing {exit_arm} arm")
    x = _lane_x(n, w, route.lane)
    pts = [np.array([[x, -h - L], [x, -h]])]
    if route.movement == "straight":
        pts.append(np.array([[x, h], [x, h + L]]))
    elif route.movement == "left":
        r = h + x
        pts.append(_arc(-h, -h, r, 0.0, math.pi / 2)[1:])
        pts.append(np.array([[-h - L, x]]))
    else:
        r = h - x
        pts.append(_arc(h, -h, r, math.pi, math.pi / 2)[1:])
        pts.append(np.array([[h + L, -x]]))
    path = polyline_path(_rotate(np.vstack(pts), rot))
    ns = len(path.s_m)
    inside = (np.abs(path.x_m) <= h + 1e-6) & (np.abs(path.y_m) <= h + 1e-6)
    turn_code = {"straight": 0, "left": int(sc.PlannedTurn.LEFT), "right": int(sc.PlannedTurn.RIGHT)}[route.movement]
    turn = np.where(inside, turn_code, 0)
    first_in = int(np.argmax(inside)) if inside.any() else ns
    before = np.arange(ns) < first_in
    left_a, right_a = _neighbours(n, route.lane, False, _center_code(lay.center_line))
    lane_count = np.where(inside, 0, n)
    lane_index = np.where(inside, 0, route.lane)
    left = np.where(inside, NEIGHBOUR_NONE, left_a)
    right = np.where(inside, NEIGHBOUR_NONE, right_a)
    lane_ids = (f"{route.arm}_in_{route.lane}", f"junction_{route.arm}_{route.movement}_{route.lane}", f"{exit_arm}_out_{route.lane}")
    lane_ref = np.where(before, 0, np.where(inside, 1, 2))
    return _pack(
        path, lane_count, lane_index, left, right, limit, inside, turn, w, lane_ids, lane_ref,
        lay.min_speed_kmh / 3.6, NEIGHBOUR_FORWARD, _center_code(lay.center_line),
    )


def _intervals(mask: np.ndarray, s: np.ndarray) -> list[tuple[float, float]]:
    out = []
    if not mask.any():
        return out
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    for a, b in zip(edges[::2], edges[1::2]):
        out.append((float(s[a]), float(s[b - 1])))
    return out


def _point_in_polygon(x: np.ndarray, y: np.ndarray, poly: tuple[tuple[float, float], ...]) -> np.ndarray:
    px = np.array([p[0] for p in poly])
    py = np.array([p[1] for p in poly])
    inside = np.zeros(len(x), dtype=bool)
    j = len(poly) - 1
    for i in range(len(poly)):
        cond = ((py[i] > y) != (py[j] > y)) & (x < (px[j] - px[i]) * (y - py[i]) / (py[j] - py[i] + 1e-12) + px[i])
        inside ^= cond
        j = i
    return inside


def _features(world: RoadWorld, table: RouteTable, route: S.Route) -> RouteFeatures:
    path = table.path
    junctions = tuple((a, b, "junction") for a, b in _intervals(table.in_junction, path.s_m))
    crosswalks = []
    for cid, poly in world.crosswalk_polygons.items():
        for a, b in _intervals(_point_in_polygon(path.x_m, path.y_m, poly), path.s_m):
            crosswalks.append((a, b, cid))
    stop_lines = []
    lay = world.layout
    if isinstance(lay, S.JunctionLayout) and route.arm is not None and not route.crossing:
        s_line = world.stop_line_s(route)
        if s_line is not None and (route.arm in lay.lights or route.arm in lay.stop_signs):
            stop_lines.append(
                StopLineOnRoute(
                    s_m=float(s_line),
                    line_id=f"stop_line_{route.arm}",
                    light_id=f"light_{route.arm}" if route.arm in lay.lights else None,
                    stop_sign_id=f"stop_sign_{route.arm}" if route.arm in lay.stop_signs else None,
                )
            )
    return RouteFeatures(junctions=junctions, stop_lines=tuple(stop_lines), crosswalks=tuple(sorted(crosswalks)))
