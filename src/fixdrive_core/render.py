"""Bird's-eye pictures of one scene: the images of the FixDrive prompt.

The FixDrive paper sends two Apollo Dreamview screenshots to the model (the near-miss and
the violation moment; the paper's step 2, docs/fixdrive.md §2). Dreamview cannot run here, so
this module draws the same content with Pillow:

* the ego as a solid blue box with a white outline and an arrow (labelled ``EGO``);
* other road users as boxes: vehicles green, pedestrians yellow, cyclists blue (outlined,
  lighter than the ego), unknown objects purple; each labelled with its distance to the
  ego (outline to outline, metres) and its speed (km/h);
* predicted paths as lines in the road user's colour;
* lanes, junctions, stop lines and crosswalks when the record has a map; without a map,
  the stop line, junction and crosswalk the record measured ahead of the ego are drawn
  at their recorded distances and marked "(from record)";
* a dashboard panel: the moment, time, traffic light (an icon and the colour in words;
  no icon when there is no light, a stop-sign octagon when a stop sign is ahead), ego
  speed, steering angle, the signed longitudinal acceleration (dv/dt from the record's
  speeds: negative while the car slows down), gear, turn signal, lights, weather, the law
  being checked and its robustness, and a colour legend (road users, stop signs, stop lines).

The view turns with the ego (its heading points up), so "ahead" is always up. One frame
takes a few milliseconds (``benchmarks/bench_fixdrive_front.py``).
"""

from __future__ import annotations

import base64
import io
import math
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from PIL import Image, ImageDraw

from . import fonts
from .errors import FixdriveInputError
from .laws import law_statement
from .scene import Agent, AgentType, Box, LightColor, Record, RoadMap, Scene, TurnSignal
from .scene_facts import box_corners, box_distance_m, describe_weather, light_ahead, longitudinal_accel_mps2, signed_text

__all__ = [
    "RenderOptions",
    "COLOURS",
    "render_scene",
    "render_moment",
    "png_bytes",
    "data_url",
    "box_distance_m",
    "describe_weather",
    "light_ahead",
    "scene_index_at",
    "longitudinal_accel_mps2",
    "signed_text",
]

Rgb = tuple[int, int, int]

#: The colour code of the pictures (the prompt's "background" part describes it).
COLOURS: dict[str, Rgb] = {
    "ego": (30, 110, 255),
    "vehicle": (40, 200, 70),
    "pedestrian": (255, 214, 0),
    "cyclist": (80, 170, 255),
    "unknown": (185, 80, 225),
    "background": (28, 31, 36),
    "road": (62, 66, 72),
    "junction": (78, 84, 92),
    "lane_mark": (200, 200, 200),
    "stop_line": (245, 245, 245),
    "crosswalk": (225, 225, 225),
    "panel": (14, 16, 20),
    "text": (235, 238, 242),
    "muted": (150, 156, 165),
    "red": (235, 45, 45),
    "yellow": (255, 200, 0),
    "green": (40, 210, 80),
    "violation": (240, 60, 60),
    "near_miss": (255, 150, 30),
}

_LIGHT_RGB: dict[LightColor, Rgb] = {
    LightColor.RED: COLOURS["red"],
    LightColor.YELLOW: COLOURS["yellow"],
    LightColor.GREEN: COLOURS["green"],
}

_AGENT_KEY = {
    AgentType.VEHICLE: "vehicle",
    AgentType.PEDESTRIAN: "pedestrian",
    AgentType.CYCLIST: "cyclist",
    AgentType.UNKNOWN: "unknown",
}


@dataclass(frozen=True, slots=True)
class RenderOptions:
    """Picture geometry. The bird's-eye view is square; the dashboard sits on its right.

    ``metres_ahead`` / ``metres_behind``: how much road the view shows in front of and
    behind the ego's centre (their sum spans the view's height).
    """

    view_px: int = 640
    panel_px: int = 384
    metres_ahead: float = 38.0
    metres_behind: float = 14.0
    font_px: int = 17

    def __post_init__(self) -> None:
        if self.view_px < 200 or self.panel_px < 200:
            raise ValueError("view_px and panel_px must be at least 200 pixels")
        if self.metres_ahead <= 0 or self.metres_behind < 0:
            raise ValueError("metres_ahead must be > 0 and metres_behind >= 0")

    @property
    def px_per_m(self) -> float:
        return self.view_px / (self.metres_ahead + self.metres_behind)

    @property
    def size(self) -> tuple[int, int]:
        return (self.view_px + self.panel_px, self.view_px)


class _View:
    """Map frame -> pixels: ego-centred, ego heading pointing up."""

    def __init__(self, ego: Box, opts: RenderOptions) -> None:
        self.cx, self.cy = ego.x_m, ego.y_m
        # rotate the map by (pi/2 - heading) so the ego heading becomes +y (up)
        ang = math.pi / 2.0 - ego.heading_rad
        self.c, self.s = math.cos(ang), math.sin(ang)
        self.k = opts.px_per_m
        self.ox = opts.view_px / 2.0
        self.oy = opts.metres_ahead * self.k
        self.size = opts.view_px

    def px(self, pts: np.ndarray) -> np.ndarray:
        d = np.asarray(pts, dtype=np.float64).reshape(-1, 2) - (self.cx, self.cy)
        x = d[:, 0] * self.c - d[:, 1] * self.s
        y = d[:, 0] * self.s + d[:, 1] * self.c
        return np.column_stack((self.ox + x * self.k, self.oy - y * self.k))

    def local_px(self, forward_m: float, left_m: float) -> tuple[float, float]:
        """A point given in the ego frame (metres ahead, metres to the left)."""
        return (self.ox - left_m * self.k, self.oy - forward_m * self.k)

    def visible(self, pts_px: np.ndarray, margin: float = 0.0) -> bool:
        lo, hi = -margin, self.size + margin
        return bool(
            (pts_px[:, 0].max() >= lo)
            and (pts_px[:, 0].min() <= hi)
            and (pts_px[:, 1].max() >= lo)
            and (pts_px[:, 1].min() <= hi)
        )


def _poly(pts_px: np.ndarray) -> list[tuple[float, float]]:
    return [(float(x), float(y)) for x, y in pts_px]


def _offset_polyline(line: np.ndarray, offset_m: float) -> np.ndarray:
    """The polyline shifted sideways by ``offset_m`` (left positive)."""
    if len(line) < 2:
        return line
    d = np.gradient(line, axis=0)
    n = np.hypot(d[:, 0], d[:, 1])
    n[n == 0] = 1.0
    normal = np.column_stack((-d[:, 1] / n, d[:, 0] / n))
    return line + normal * offset_m


def _clip_segment(x0: float, y0: float, x1: float, y1: float, lo: float, hi: float) -> tuple[float, float] | None:
    """The parameter range [t0, t1] of the segment inside the square [lo, hi]² (Liang–Barsky)."""
    t0, t1 = 0.0, 1.0
    dx, dy = x1 - x0, y1 - y0
    for p, q in ((-dx, x0 - lo), (dx, hi - x0), (-dy, y0 - lo), (dy, hi - y0)):
        if p == 0.0:
            if q < 0.0:
                return None
            continue
        r = q / p
        if p < 0.0:
            t0 = max(t0, r)
        else:
            t1 = min(t1, r)
        if t0 > t1:
            return None
    return t0, t1


def _dashed(draw: ImageDraw.ImageDraw, pts: np.ndarray, fill: Rgb, width: int, limit: float, dash_px: float = 14.0) -> None:
    for (x0, y0), (x1, y1) in zip(pts[:-1].tolist(), pts[1:].tolist()):
        seg = math.hypot(x1 - x0, y1 - y0)
        if seg == 0:
            continue
        # only the part inside the picture is dashed; dashes keep their phase along the segment
        inside = _clip_segment(x0, y0, x1, y1, -dash_px, limit + dash_px)
        if inside is None:
            continue
        first = int(inside[0] * seg // dash_px)
        last = int(inside[1] * seg // dash_px)
        for i in range(first - first % 2, last + 1, 2):
            t0, t1 = i * dash_px / seg, min(1.0, (i + 1) * dash_px / seg)
            draw.line(
                [(x0 + (x1 - x0) * t0, y0 + (y1 - y0) * t0), (x0 + (x1 - x0) * t1, y0 + (y1 - y0) * t1)],
                fill=fill,
                width=width,
            )


@lru_cache(maxsize=2048)
def _text_mask(text: str, size_px: int) -> tuple[Image.Image, int, int]:
    """The text rasterised once as an antialiased mask (FreeType rendering is the slowest
    part of drawing text, and captions, legend names and labels repeat across frames)."""
    font = fonts.font(size_px)
    l, t, r, b = font.getbbox(text)
    mask = Image.new("L", (max(1, r - l), max(1, b - t)), 0)
    ImageDraw.Draw(mask).text((-l, -t), text, fill=255, font=font)
    return mask, l, t


def _text(draw: ImageDraw.ImageDraw, xy: tuple[float, float], text: str, fill: Rgb, size_px: int) -> None:
    """``draw.text`` through the mask cache (same placement: ``xy`` is the text origin)."""
    if not text:
        return
    mask, l, t = _text_mask(text, size_px)
    draw.bitmap((int(round(xy[0] + l)), int(round(xy[1] + t))), mask, fill=fill)


def _label(draw: ImageDraw.ImageDraw, xy: tuple[float, float], text: str, fill: Rgb, size_px: int, limit: int) -> None:
    """Text on a dark rounded plate, kept inside the view."""
    mask, _, _ = _text_mask(text, size_px)
    w, h = mask.width + 8, mask.height + 6
    x = min(max(2.0, xy[0]), limit - w - 2.0)
    y = min(max(2.0, xy[1]), limit - h - 2.0)
    draw.rounded_rectangle([x, y, x + w, y + h], radius=4, fill=(0, 0, 0, 185))
    draw.bitmap((int(round(x + 4)), int(round(y + 3))), mask, fill=fill)


# ------------------------------------------------------------------- the scene


def _visible_part(view: _View, line: np.ndarray, margin_px: float) -> np.ndarray | None:
    """The stretch of a polyline near the picture (one point of slack at each end), or None."""
    pts = view.px(line)
    if not view.visible(pts, margin_px):
        return None
    lo, hi = -margin_px, view.size + margin_px
    inside = np.flatnonzero((pts[:, 0] >= lo) & (pts[:, 0] <= hi) & (pts[:, 1] >= lo) & (pts[:, 1] <= hi))
    if inside.size == 0:  # long segments crossing the view with no vertex in it
        return line
    return line[max(0, inside[0] - 1) : inside[-1] + 2]


@dataclass(frozen=True)
class _MapIndex:
    """Bounding boxes (x0, y0, x1, y1) of every map feature, for culling with numpy."""

    lanes: np.ndarray
    junctions: np.ndarray
    crosswalks: np.ndarray
    stop_lines: np.ndarray
    stop_signs: np.ndarray


def _bboxes(shapes: Sequence[Sequence[tuple[float, float]]]) -> np.ndarray:
    out = np.full((len(shapes), 4), np.nan)
    for i, pts in enumerate(shapes):
        if len(pts):
            a = np.asarray(pts, dtype=np.float64)
            out[i] = (a[:, 0].min(), a[:, 1].min(), a[:, 0].max(), a[:, 1].max())
    return out


# a long record's frames share one map: index it once (keyed by identity; the map is kept
# alive by the entry, so the id cannot be reused while the entry exists)
_MAP_INDEX: OrderedDict[int, tuple[RoadMap, _MapIndex]] = OrderedDict()


def _map_index(road_map: RoadMap) -> _MapIndex:
    hit = _MAP_INDEX.get(id(road_map))
    if hit is not None and hit[0] is road_map:
        _MAP_INDEX.move_to_end(id(road_map))
        return hit[1]
    index = _MapIndex(
        lanes=_bboxes([lane.centerline for lane in road_map.lanes]),
        junctions=_bboxes([j.polygon for j in road_map.junctions]),
        crosswalks=_bboxes([c.polygon for c in road_map.crosswalks]),
        stop_lines=_bboxes([sl.line for sl in road_map.stop_lines]),
        stop_signs=_bboxes([(s.position,) for s in road_map.stop_signs]),
    )
    _MAP_INDEX[id(road_map)] = (road_map, index)
    while len(_MAP_INDEX) > 4:
        _MAP_INDEX.popitem(last=False)
    return index


def _near(boxes: np.ndarray, view: _View, pad_m: float) -> np.ndarray:
    """Indices of the boxes within the view's reach (a square around the ego that holds
    the whole turned picture, plus ``pad_m``); the rest cannot appear in the picture."""
    if boxes.shape[0] == 0:
        return np.empty(0, dtype=np.int64)
    corners = ((0.0, 0.0), (view.size, 0.0), (0.0, view.size), (view.size, view.size))
    reach_px = max(math.hypot(x - view.ox, y - view.oy) for x, y in corners)  # ego to the farthest corner
    r = reach_px / view.k + pad_m
    with np.errstate(invalid="ignore"):
        hit = (boxes[:, 0] <= view.cx + r) & (boxes[:, 2] >= view.cx - r) & (boxes[:, 1] <= view.cy + r) & (boxes[:, 3] >= view.cy - r)
    return np.flatnonzero(hit)


def _draw_map(draw: ImageDraw.ImageDraw, view: _View, road_map: RoadMap) -> None:
    margin = 200.0
    index = _map_index(road_map)
    pad_m = margin / view.k
    lanes: list[tuple[np.ndarray, float]] = []
    for i in _near(index.lanes, view, pad_m):
        lane = road_map.lanes[i]
        line = np.asarray(lane.centerline, dtype=np.float64)
        if len(line) < 2:
            continue
        part = _visible_part(view, line, margin)
        if part is None or len(part) < 2:
            continue
        lanes.append((part, lane.width_m))
    for line, width in lanes:
        left, right = _offset_polyline(line, width / 2), _offset_polyline(line, -width / 2)
        draw.polygon(_poly(view.px(np.vstack((left, right[::-1])))), fill=COLOURS["road"])
    for i in _near(index.junctions, view, pad_m):
        poly = view.px(road_map.junctions[i].polygon)
        if len(poly) >= 3 and view.visible(poly, margin):
            draw.polygon(_poly(poly), fill=COLOURS["junction"], outline=(110, 116, 124))
    for line, width in lanes:
        for side in (width / 2, -width / 2):
            _dashed(draw, view.px(_offset_polyline(line, side)), COLOURS["lane_mark"], 1, view.size)
    for i in _near(index.crosswalks, view, pad_m):
        poly = view.px(road_map.crosswalks[i].polygon)
        if len(poly) >= 3 and view.visible(poly, margin):
            _zebra(draw, poly)
    for i in _near(index.stop_lines, view, pad_m):
        pts = view.px(road_map.stop_lines[i].line)
        if len(pts) >= 2 and view.visible(pts, margin):
            draw.line(_poly(pts), fill=COLOURS["stop_line"], width=max(3, int(view.k * 0.5)))
    for i in _near(index.stop_signs, view, pad_m):
        (x, y), = view.px([road_map.stop_signs[i].position])
        _draw_stop_sign(draw, x, y, max(6.0, view.k * 0.9))


def _zebra(draw: ImageDraw.ImageDraw, poly: np.ndarray) -> None:
    draw.polygon(_poly(poly), fill=(90, 94, 100), outline=COLOURS["crosswalk"])
    # stripes across the longer side of the polygon's bounding rectangle
    xs, ys = poly[:, 0], poly[:, 1]
    x0, x1, y0, y1 = xs.min(), xs.max(), ys.min(), ys.max()
    step = 10.0
    if x1 - x0 >= y1 - y0:
        for x in np.arange(x0 + 3, x1 - 2, step):
            draw.rectangle([x, y0 + 2, x + step / 2, y1 - 2], fill=COLOURS["crosswalk"])
    else:
        for y in np.arange(y0 + 3, y1 - 2, step):
            draw.rectangle([x0 + 2, y, x1 - 2, y + step / 2], fill=COLOURS["crosswalk"])


def _draw_recorded_features(draw: ImageDraw.ImageDraw, view: _View, scene: Scene, opts: RenderOptions) -> None:
    """Without a map: draw what the record measured ahead, at its distance from the front bumper."""
    road = scene.road
    front = scene.ego.box.length_m / 2.0
    half = 7.0  # metres either side of the ego's path
    size = opts.font_px - 2
    jd = road.junction_ahead_m
    if jd is not None and math.isfinite(jd) and jd < opts.metres_ahead:
        start = front + max(jd, 0.0)
        x0, y0 = view.local_px(min(start + 30.0, opts.metres_ahead + 5), half + 3)
        x1, y1 = view.local_px(start, -half - 3)
        draw.rectangle([x0, y0, x1, y1], fill=(*COLOURS["junction"], 200), outline=(120, 126, 134))
        # the distance is on the dashboard; the band only needs a caption
        _label(draw, (x0 + 4, (y0 + y1) / 2 - 10), "junction (from record)", COLOURS["muted"], size, view.size)
    cd = road.crosswalk_ahead_m
    if cd is not None and math.isfinite(cd) and cd < opts.metres_ahead:
        start = front + max(cd, 0.0)
        x0, y0 = view.local_px(start + 4.0, half)
        x1, y1 = view.local_px(start, -half)
        _zebra(draw, np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]))
        _label(draw, (x1 + 6, y0), f"crosswalk {cd:.1f} m (from record)", COLOURS["muted"], size, view.size)
    sd = road.stop_line_ahead_m
    if sd is not None and math.isfinite(sd) and sd < opts.metres_ahead:
        d = front + max(sd, 0.0)
        xa, ya = view.local_px(d, half)
        xb, yb = view.local_px(d, -half)
        draw.line([(xa, ya), (xb, yb)], fill=COLOURS["stop_line"], width=max(4, int(view.k * 0.6)))
        _label(draw, (xb + 6, yb - 12), f"STOP LINE {sd:.1f} m", COLOURS["stop_line"], opts.font_px, view.size)


#: at or below this outline distance a road user touches the ego (FixDrive's no_collision, 0.1 m)
CONTACT_M = 0.1


def _agent_distance(agent: Agent, ego_box: Box) -> float:
    return agent.distance_to_ego_m if agent.distance_to_ego_m is not None else box_distance_m(agent.box, ego_box)


def _agent_label(agent: Agent, ego_box: Box) -> str:
    dist = _agent_distance(agent, ego_box)
    head = "CONTACT " if dist <= CONTACT_M else ""
    return f"{head}{dist:.1f} m | {agent.speed_mps * 3.6:.0f} km/h"


def _draw_agents(draw: ImageDraw.ImageDraw, view: _View, scene: Scene, opts: RenderOptions) -> int:
    """Draw paths, boxes and labels; return how many agents are outside the view."""
    hidden = 0
    # the ego and its EGO label are drawn on top: labels must not hide under them
    ego = view.px(box_corners(scene.ego.box))
    ex, ey = ego.mean(axis=0)
    taken: list[tuple[float, float, float, float]] = [
        (float(ego[:, 0].min()) - 2, float(ego[:, 1].min()) - 2, float(ego[:, 0].max()) + 2, float(ego[:, 1].max()) + 2),
        (ex + 14, ey + 8, ex + 64, ey + 34),
    ]
    drawn: list[tuple[Agent, np.ndarray, Rgb]] = []
    for agent in scene.agents:
        colour = COLOURS[_AGENT_KEY.get(agent.type, "unknown")]
        corners = view.px(box_corners(agent.box))
        if len(agent.predicted_path) >= 2:
            path = view.px(agent.predicted_path)
            if view.visible(path):
                draw.line(_poly(path), fill=(*colour, 200), width=2)
                for x, y in path[:: max(1, len(path) // 8)]:
                    draw.ellipse([x - 2, y - 2, x + 2, y + 2], fill=colour)
        if not view.visible(corners):
            hidden += 1
            continue
        drawn.append((agent, corners, colour))
    for agent, corners, colour in drawn:
        # pedestrians and cyclists are small: never draw them below a legible size
        if view.k * max(agent.box.length_m, agent.box.width_m) < 14:
            x, y = corners.mean(axis=0)
            r = 7.0
            draw.ellipse([x - r, y - r, x + r, y + r], fill=(*colour, 120), outline=colour, width=3)
        else:
            draw.polygon(_poly(corners), fill=(*colour, 90), outline=colour, width=3)
            # the front edge, brighter, shows the heading
            draw.line(_poly(corners[:2]), fill=(255, 255, 255), width=2)
        if _agent_distance(agent, scene.ego.box) <= CONTACT_M:
            # a collision must be seen at a glance: a red ring around the road user
            x, y = corners.mean(axis=0)
            r = max(float(np.hypot(*(corners[0] - corners[2]))) / 2 + 6, 14.0)
            draw.ellipse([x - r, y - r, x + r, y + r], outline=COLOURS["violation"], width=3)
        text = _agent_label(agent, scene.ego.box)
        mask = _text_mask(text, opts.font_px - 1)[0]
        x, y = _place_label(corners, mask.width + 8, mask.height + 6, taken, view.size)
        taken.append((x, y, x + mask.width + 8, y + mask.height + 6))
        _label(draw, (x, y), text, colour, opts.font_px - 1, view.size)
    return hidden


def _overlaps(a: tuple[float, float, float, float], b: tuple[float, float, float, float]) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def _place_label(
    corners: np.ndarray, w: float, h: float, taken: list[tuple[float, float, float, float]], size: int
) -> tuple[float, float]:
    """The first of right, left, below, above the box where the label covers neither the
    ego nor another label and stays in the picture (else right of the box)."""
    x0, x1 = float(corners[:, 0].min()), float(corners[:, 0].max())
    y0, y1 = float(corners[:, 1].min()), float(corners[:, 1].max())
    ym = (y0 + y1) / 2 - h / 2
    for x, y in ((x1 + 6, ym), (x0 - w - 6, ym), (x0, y1 + 4), (x0, y0 - h - 4)):
        rect = (x, y, x + w, y + h)
        if x >= 2 and y >= 2 and x + w <= size - 2 and y + h <= size - 2 and not any(_overlaps(rect, t) for t in taken):
            return x, y
    return x1 + 6, ym


def _draw_ego(draw: ImageDraw.ImageDraw, view: _View, scene: Scene, opts: RenderOptions) -> None:
    corners = view.px(box_corners(scene.ego.box))
    draw.polygon(_poly(corners), fill=COLOURS["ego"], outline=(255, 255, 255), width=2)
    # an arrow in the box pointing along the heading
    fl, fr, rr, rl = corners
    front = (fl + fr) / 2
    back = (rl + rr) / 2
    tip = front + (front - back) * 0.12
    mid = back + (front - back) * 0.55
    draw.polygon(_poly(np.array([tip, mid + (fl - fr) * 0.35, mid - (fl - fr) * 0.35])), fill=(255, 255, 255))
    cx, cy = corners.mean(axis=0)
    _label(draw, (cx + 16, cy + 10), "EGO", COLOURS["ego"], opts.font_px, view.size)


def _draw_scale(draw: ImageDraw.ImageDraw, view: _View, opts: RenderOptions) -> None:
    k = view.k
    x0, y = 14, opts.view_px - 18
    draw.line([(x0, y), (x0 + 10 * k, y)], fill=COLOURS["text"], width=3)
    for x in (x0, x0 + 10 * k):
        draw.line([(x, y - 5), (x, y + 5)], fill=COLOURS["text"], width=2)
    _text(draw, (x0, y - 24), "10 m", COLOURS["text"], opts.font_px - 2)


def _draw_grid(draw: ImageDraw.ImageDraw, view: _View, opts: RenderOptions) -> None:
    # faint 10 m lines in the ego frame, so distances can be read without a map
    step = 10.0 * view.k
    colour = (44, 48, 54)
    y = view.oy % step
    while y < opts.view_px:
        draw.line([(0, y), (opts.view_px, y)], fill=colour, width=1)
        y += step
    x = view.ox % step
    while x < opts.view_px:
        draw.line([(x, 0), (x, opts.view_px)], fill=colour, width=1)
        x += step


# ------------------------------------------------------------------- dashboard


def _draw_light_icon(draw: ImageDraw.ImageDraw, x: float, y: float, colour: LightColor | None, blink: bool) -> None:
    w, h, r = 46, 124, 15
    draw.rounded_rectangle([x, y, x + w, y + h], radius=8, fill=(40, 42, 46), outline=(120, 120, 120), width=2)
    for i, c in enumerate((LightColor.RED, LightColor.YELLOW, LightColor.GREEN)):
        cx, cy = x + w / 2, y + 21 + i * 41
        rgb = _LIGHT_RGB[c]
        on = colour == c
        fill = rgb if on else tuple(v // 5 for v in rgb)
        draw.ellipse([cx - r, cy - r, cx + r, cy + r], fill=fill, outline=(255, 255, 255) if on else (70, 70, 70), width=3 if on else 1)
        if on and blink:
            draw.ellipse([cx - r - 5, cy - r - 5, cx + r + 5, cy + r + 5], outline=rgb, width=2)


def _signal_text(scene: Scene) -> str:
    ego = scene.ego
    sig = {TurnSignal.NONE: "off", TurnSignal.LEFT: "LEFT", TurnSignal.RIGHT: "RIGHT", TurnSignal.HAZARD: "HAZARD"}
    return sig.get(ego.turn_signal, str(ego.turn_signal))


def _lights_text(scene: Scene) -> str:
    ego = scene.ego
    on = [name for name, flag in (("low beam", ego.low_beam), ("high beam", ego.high_beam), ("fog", ego.fog_light), ("horn", ego.horn)) if flag]
    return ", ".join(on) if on else "none"


_GEARS = {0: "N", 1: "D", 2: "R", 3: "P", 4: "L"}


def _time_of_day(hours: float) -> str:
    h = int(hours) % 24
    m = int(round((hours - int(hours)) * 60)) % 60
    return f"{h:02d}:{m:02d}"


def _draw_stop_sign(draw: ImageDraw.ImageDraw, cx: float, cy: float, r: float) -> None:
    octagon = [(cx + r * math.cos(math.pi / 8 + j * math.pi / 4), cy + r * math.sin(math.pi / 8 + j * math.pi / 4)) for j in range(8)]
    draw.polygon(octagon, fill=COLOURS["red"], outline=(255, 255, 255))


def _draw_panel(
    img: Image.Image,
    draw: ImageDraw.ImageDraw,
    scene: Scene,
    opts: RenderOptions,
    *,
    moment: str | None,
    law: str | None,
    law_title: str | None,
    robustness: float | None,
    hidden: int,
    accel_mps2: float | None = None,
) -> None:
    x0 = opts.view_px
    W = opts.panel_px
    draw.rectangle([x0, 0, x0 + W, opts.view_px], fill=COLOURS["panel"])
    draw.line([(x0, 0), (x0, opts.view_px)], fill=(70, 74, 80), width=2)
    f, fs = fonts.font(opts.font_px), fonts.font(opts.font_px - 2)
    pad = x0 + 16
    y = 12
    if moment:
        key = "violation" if "violation" in moment.lower() else "near_miss" if "near" in moment.lower() else None
        colour = COLOURS[key] if key else COLOURS["text"]
        draw.rounded_rectangle([pad - 6, y - 4, x0 + W - 10, y + 30], radius=5, fill=(*colour, 60), outline=colour, width=2)
        _text(draw, (pad, y), moment.upper(), colour, opts.font_px + 6)
        y += 42
    _text(draw, (pad, y), f"t = {scene.time_s:.2f} s   time of day {_time_of_day(scene.time_of_day_h)}", COLOURS["text"], opts.font_px)
    y += 30

    # traffic light: an icon only where there is a light (a dark icon would read as "all lamps off")
    tl = light_ahead(scene)
    sign = scene.road.stop_sign_ahead_m
    tx = pad + 62
    if tl is not None:
        _draw_light_icon(draw, pad, y, tl.color, bool(tl.blink))
    elif sign is not None and math.isfinite(sign):
        _draw_stop_sign(draw, pad + 23, y + 40, 22)
        _text(draw, (pad + 8, y + 33), "STOP", (255, 255, 255), opts.font_px - 5)
    else:
        tx = pad
    _text(draw, (tx, y), "traffic light", COLOURS["muted"], opts.font_px - 2)
    if tl is None:
        _text(draw, (tx, y + 22), "none", COLOURS["text"], opts.font_px + 6)
    else:
        name = tl.color.name
        _text(draw, (tx, y + 22), name + (" (blinking)" if tl.blink else ""), _LIGHT_RGB.get(tl.color, COLOURS["text"]), opts.font_px + 6)
    # the record's own stop-line distance is what the laws read; the light's is a fallback
    stop = scene.road.stop_line_ahead_m
    if (stop is None or not math.isfinite(stop)) and tl is not None and tl.stop_line_distance_m is not None:
        stop = tl.stop_line_distance_m
    jd = scene.road.junction_ahead_m
    if scene.road.in_junction:
        # inside, the distances ahead are 0 and say nothing: the stop line is behind
        _text(draw, (tx, y + 58), "inside the junction", COLOURS["text"], opts.font_px)
    else:
        if stop is not None and math.isfinite(stop):
            _text(draw, (tx, y + 58), f"stop line {stop:.1f} m ahead", COLOURS["text"], opts.font_px)
        if jd is not None and math.isfinite(jd):
            _text(draw, (tx, y + 84), f"junction {jd:.1f} m ahead", COLOURS["text"], opts.font_px)
    if tl is None and sign is not None and math.isfinite(sign) and not scene.road.in_junction:
        _text(draw, (tx, y + 110), f"stop sign {sign:.1f} m ahead", COLOURS["text"], opts.font_px)
    y += 136

    # speed and controls
    ego = scene.ego
    _text(draw, (pad, y), "ego speed", COLOURS["muted"], opts.font_px - 2)
    _text(draw, (pad, y + 18), f"{ego.speed_mps * 3.6:.1f} km/h", COLOURS["text"], opts.font_px + 18)
    y += 66
    steer = ego.steering_deg
    side = "left" if steer > 0.5 else "right" if steer < -0.5 else "straight"
    rows = [
        ("steering", f"{signed_text(steer, 1, plus=True)}° ({side})"),
        # signed along the heading when the record's speeds are known, else the magnitude
        ("acceleration", f"{signed_text(accel_mps2, 2, plus=True)} m/s^2" if accel_mps2 is not None else f"|a| {ego.accel_mps2:.2f} m/s^2"),
        ("gear / brake", f"{_GEARS.get(ego.gear, str(ego.gear))} / {ego.brake_pct:.0f} %"),
        ("turn signal", _signal_text(scene)),
        ("planned turn", scene.ego.planned_turn.name.lower()),
        ("lights", _lights_text(scene)),
        ("weather", describe_weather(scene)),
    ]
    for key, value in rows:
        _text(draw, (pad, y), key, COLOURS["muted"], opts.font_px - 2)
        _text(draw, (pad + 122, y - 1), value, COLOURS["text"], opts.font_px)
        y += 25
    y += 6

    # the law
    draw.line([(pad, y), (x0 + W - 16, y)], fill=(60, 64, 70), width=1)
    y += 8
    if law:
        _text(draw, (pad, y), "law checked", COLOURS["muted"], opts.font_px - 2)
        _text(draw, (pad + 122, y - 1), law, COLOURS["text"], opts.font_px)
        y += 24
        if law_title:
            _text(draw, (pad, y), _clip(draw, law_title, f, W - 32), COLOURS["text"], opts.font_px)
            y += 24
        if robustness is not None:
            verdict = "violated" if robustness <= 0 else "satisfied so far"
            colour = COLOURS["violation"] if robustness <= 0 else COLOURS["text"]
            _text(draw, (pad, y), f"robustness rho = {signed_text(robustness)} ({verdict})", colour, opts.font_px)
            y += 24
    if hidden:
        _text(draw, (pad, y), f"{hidden} road user(s) outside the view", COLOURS["muted"], opts.font_px - 2)

    # legend, at the bottom: the road users, then the road's signs (two rows)
    rows_ = (
        (("ego", "ego"), ("vehicle", "vehicle"), ("pedestrian", "pedestrian"), ("cyclist", "cyclist"), ("unknown", "unknown")),
        (("stop_sign", "stop sign"), ("stop_line", "stop line"), ("crosswalk", "crosswalk")),
    )
    for row, ly in zip(rows_, (opts.view_px - 52, opts.view_px - 28)):
        lx = pad
        for key, name in row:
            if key == "ego":
                draw.rectangle([lx, ly + 3, lx + 12, ly + 15], fill=COLOURS[key], outline=(255, 255, 255))
            elif key == "stop_sign":
                _draw_stop_sign(draw, lx + 6, ly + 9, 7)
            elif key == "stop_line":
                draw.rectangle([lx, ly + 7, lx + 12, ly + 11], fill=COLOURS["stop_line"])
            elif key == "crosswalk":
                for i in range(3):
                    draw.rectangle([lx + i * 5, ly + 3, lx + i * 5 + 2, ly + 15], fill=COLOURS["crosswalk"])
            else:
                draw.rectangle([lx, ly + 3, lx + 12, ly + 15], fill=(*COLOURS[key], 90), outline=COLOURS[key], width=2)
            _text(draw, (lx + 16, ly), name, COLOURS["text"], opts.font_px - 2)
            lx += 16 + int(draw.textlength(name, font=fs)) + 7


def _clip(draw: ImageDraw.ImageDraw, text: str, font, width_px: int) -> str:
    if draw.textlength(text, font=font) <= width_px:
        return text
    while text and draw.textlength(text + "…", font=font) > width_px:
        text = text[:-1]
    return text + "…"


# ------------------------------------------------------------------- public API


def render_scene(
    scene: Scene,
    *,
    road_map: RoadMap | None = None,
    moment: str | None = None,
    law: str | None = None,
    law_title: str | None = None,
    robustness: float | None = None,
    options: RenderOptions | None = None,
    accel_mps2: float | None = None,
) -> Image.Image:
    """Draw one scene: the bird's-eye view and the dashboard, as an RGB image.

    ``moment`` is a caption for the dashboard ("violation moment", "near-miss moment");
    ``law`` / ``law_title`` / ``robustness`` say what is being checked and how it stands;
    ``accel_mps2`` is the signed longitudinal acceleration (``longitudinal_accel_mps2``;
    one scene alone has only the magnitude, shown as ``|a|``).
    """
    opts = options or RenderOptions()
    img = Image.new("RGB", opts.size, COLOURS["background"])
    # an "RGBA" draw on an RGB image blends translucent fills
    draw = ImageDraw.Draw(img, "RGBA")
    # opaque surfaces go through a plain draw: blending costs time in proportion to the area
    opaque = ImageDraw.Draw(img)
    view = _View(scene.ego.box, opts)
    _draw_grid(opaque, view, opts)
    if road_map is not None:
        _draw_map(opaque, view, road_map)
    else:
        _draw_recorded_features(draw, view, scene, opts)
    hidden = _draw_agents(draw, view, scene, opts)
    _draw_ego(draw, view, scene, opts)
    _draw_scale(draw, view, opts)
    _draw_panel(
        img, draw, scene, opts, moment=moment, law=law, law_title=law_title, robustness=robustness, hidden=hidden, accel_mps2=accel_mps2
    )
    return img


def render_moment(
    record: Record,
    index: int,
    *,
    moment: str | None = None,
    law: str | None = None,
    robustness: float | None = None,
    options: RenderOptions | None = None,
) -> Image.Image:
    """Draw scene ``index`` of ``record`` with the record's map (when it has one)."""
    n = len(record.scenes)
    if not -n <= index < n:
        raise FixdriveInputError(f"scene index {index} is outside the record (it has {n} scenes, 0..{n - 1})")
    title = None
    if law:
        stmt = law_statement(law)
        title = stmt.title if stmt else None
    return render_scene(
        record.scenes[index],
        road_map=record.meta.road_map,
        moment=moment,
        law=law,
        law_title=title,
        robustness=robustness,
        options=options,
        accel_mps2=longitudinal_accel_mps2(record, index),
    )


def png_bytes(image: Image.Image, *, compress_level: int = 3) -> bytes:
    """The image as PNG bytes (level 3: a good size for a fraction of level 9's time)."""
    buf = io.BytesIO()
    image.save(buf, format="PNG", compress_level=compress_level)
    return buf.getvalue()


def data_url(image: Image.Image | bytes) -> str:
    """A ``data:image/png;base64,...`` URL, the form OpenAI-compatible servers accept."""
    raw = image if isinstance(image, bytes) else png_bytes(image)
    return "data:image/png;base64," + base64.b64encode(raw).decode("ascii")


def scene_index_at(record: Record, time_s: float) -> int:
    """The index of the last scene at or before ``time_s`` (the first scene if earlier)."""
    times = [s.time_s for s in record.scenes]
    i = int(np.searchsorted(np.asarray(times), time_s, side="right")) - 1
    return max(0, i)

