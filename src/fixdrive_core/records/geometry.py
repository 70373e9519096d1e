"""Plane geometry for records: box corners, convex-polygon distance and overlap (numpy).

LawBreaker measures agent distances with shapely's ``Polygon.distance`` (0 when the
polygons overlap; LawBreaker's ``bridge/lgsvl_method.py``); for simple polygons the same number is the smallest
point-to-segment distance between the two boundaries, or 0 when one polygon meets the
other.
"""

from __future__ import annotations

import math

import numpy as np

from ..scene import Box

__all__ = [
    "box_corners",
    "polygon_distance",
    "polygon_distances",
    "convex_distance_pairs",
    "convex_overlap_pairs",
    "boxes_corners",
    "pad_polygons",
    "point_box_distances",
    "polygons_overlap",
    "polyline_distance",
    "polyline_touches",
    "point_segment_distance",
    "point_polyline_distance",
    "ahead_rectangle",
]


def box_corners(box: Box) -> np.ndarray:
    """The 4 corners (counter-clockwise, shape (4, 2)) of ``box``."""
    c, s = math.cos(box.heading_rad), math.sin(box.heading_rad)
    hl, hw = box.length_m / 2.0, box.width_m / 2.0
    local = np.array([[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw]])
    rot = np.array([[c, -s], [s, c]])
    return local @ rot.T + np.array([box.x_m, box.y_m])


def ahead_rectangle(box: Box, length_m: float, *, from_rear: bool = False) -> np.ndarray:
    """The rectangle of the ego's width reaching ``length_m`` ahead of its front bumper
    (of its rear bumper with ``from_rear``), as LawBreaker's bridge (``bridge/lgsvl_method.py``) draws it."""
    c, s = math.cos(box.heading_rad), math.sin(box.heading_rad)
    start = -box.length_m / 2.0 if from_rear else box.length_m / 2.0
    hw = box.width_m / 2.0
    local = np.array([[start + length_m, hw], [start, hw], [start, -hw], [start + length_m, -hw]])
    rot = np.array([[c, -s], [s, c]])
    return local @ rot.T + np.array([box.x_m, box.y_m])


def _edges(poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return poly, np.roll(poly, -1, axis=0)


def point_segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances from each of ``points`` (n, 2) to each segment a[j]-b[j]: shape (n, m)."""
    p = points[:, None, :]
    ab = (b - a)[None, :, :]
    ap = p - a[None, :, :]
    denom = np.einsum("ijk,ijk->ij", ab, ab)
    t = np.where(denom > 0, np.einsum("ijk,ijk->ij", ap, ab) / np.where(denom > 0, denom, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    closest = a[None, :, :] + t[..., None] * ab
    return np.linalg.norm(p - closest, axis=-1)


def _inside(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Which of ``points`` lie inside the simple polygon ``poly`` (even-odd rule, so
    concave map polygons work too; points on the boundary may go either way, and the
    callers measure those as distance 0 through the boundary distances)."""
    a, b = _edges(poly)
    px, py = points[:, None, 0], points[:, None, 1]
    ax, ay, bx, by = a[None, :, 0], a[None, :, 1], b[None, :, 0], b[None, :, 1]
    straddles = (ay > py) != (by > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = ax + (py - ay) * (bx - ax) / (by - ay)
    hits = straddles & (px < x_cross)
    return (np.count_nonzero(hits, axis=1) % 2) == 1


def _segments_cross(a1: np.ndarray, b1: np.ndarray, a2: np.ndarray, b2: np.ndarray) -> bool:
    def orient(p, q, r):
        return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0])

    P, Q = a1[:, None, :], b1[:, None, :]
    R, S = a2[None, :, :], b2[None, :, :]
    d1, d2 = orient(P, Q, R), orient(P, Q, S)
    d3, d4 = orient(R, S, P), orient(R, S, Q)
    return bool(np.any((d1 * d2 < 0) & (d3 * d4 < 0)))


def polygons_overlap(p: np.ndarray, q: np.ndarray) -> bool:
    """True when the polygons ``p`` and ``q`` (k, 2) share an interior point or their
    boundaries cross."""
    if np.any(_inside(p, q)) or np.any(_inside(q, p)):
        return True
    if _segments_cross(*_edges(p), *_edges(q)):
        return True
    # boundaries that only touch (shared edges, a vertex on an edge): distance 0, as shapely
    pa, pb = _edges(p)
    qa, qb = _edges(q)
    return bool(point_segment_distance(p, qa, qb).min() <= 1e-12 or point_segment_distance(q, pa, pb).min() <= 1e-12)


def polygon_distance(p: np.ndarray, q: np.ndarray) -> float:
    """Distance between polygons ``p`` and ``q`` (0 when they overlap), in metres."""
    p = np.asarray(p, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    if polygons_overlap(p, q):
        return 0.0
    pa, pb = _edges(p)
    qa, qb = _edges(q)
    return float(min(point_segment_distance(p, qa, qb).min(), point_segment_distance(q, pa, pb).min()))


def polyline_touches(poly: np.ndarray, line: np.ndarray) -> bool:
    """True when the open polyline ``line`` (k, 2) meets the polygon ``poly``."""
    line = np.asarray(line, dtype=np.float64)
    if np.any(_inside(line, poly)):
        return True
    if len(line) < 2:
        return False
    return _segments_cross(*_edges(poly), line[:-1], line[1:])


def polyline_distance(poly: np.ndarray, line: np.ndarray) -> float:
    """Distance from the polygon ``poly`` to the open polyline ``line`` (0 when they meet)."""
    poly = np.asarray(poly, dtype=np.float64)
    line = np.asarray(line, dtype=np.float64)
    if polyline_touches(poly, line):
        return 0.0
    pa, pb = _edges(poly)
    d = point_segment_distance(line, pa, pb).min()
    if len(line) >= 2:
        d = min(d, point_segment_distance(poly, line[:-1], line[1:]).min())
    return float(d)


def point_polyline_distance(point: tuple[float, float], line: np.ndarray) -> tuple[float, int]:
    """Distance from ``point`` to the polyline and the index of the nearest segment."""
    line = np.asarray(line, dtype=np.float64)
    p = np.asarray([point], dtype=np.float64)
    if len(line) == 1:
        return float(np.linalg.norm(p[0] - line[0])), 0
    d = point_segment_distance(p, line[:-1], line[1:])[0]
    j = int(np.argmin(d))
    return float(d[j]), j


def pad_polygons(polys: list[np.ndarray], k: int | None = None) -> np.ndarray:
    """Stack polygons of different vertex counts into (n, k, 2), repeating each last
    vertex: a zero-length edge changes neither distances nor the separating-axis test."""
    k = max(len(q) for q in polys) if k is None else k
    return np.stack([np.concatenate([q, np.repeat(q[-1:], k - len(q), axis=0)]) for q in polys])


def boxes_corners(x: np.ndarray, y: np.ndarray, heading: np.ndarray, length: np.ndarray, width: np.ndarray,
                  start: np.ndarray | None = None) -> np.ndarray:
    """Corners (n, 4, 2) of n boxes given by arrays (counter-clockwise). With ``start``,
    the boxes reach from ``start`` to ``start + length`` along the heading instead of
    being centred (the look-ahead rectangles)."""
    c, s = np.cos(heading), np.sin(heading)
    lo = -length / 2 if start is None else start
    hi = length / 2 if start is None else start + length
    hw = width / 2
    u = np.stack([hi, lo, lo, hi], axis=1)
    v = np.stack([hw, hw, -hw, -hw], axis=1)
    return np.stack([x[:, None] + u * c[:, None] - v * s[:, None], y[:, None] + u * s[:, None] + v * c[:, None]], axis=-1)


def _seg_dist(pts: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    # pts (n, m, 2) against segments a -> b (n, s, 2): distances (n, m, s)
    ab = (b - a)[:, None, :, :]
    ap = pts[:, :, None, :] - a[:, None, :, :]
    den = np.sum(ab * ab, axis=-1)
    t = np.clip(np.sum(ap * ab, axis=-1) / np.where(den > 0, den, 1.0), 0.0, 1.0)
    diff = ap - t[..., None] * ab
    return np.sqrt(np.sum(diff * diff, axis=-1))


def convex_overlap_pairs(P: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """For convex polygons P[i], Q[i] ((n, k, 2) and (n, m, 2)): do they share a point?
    (the separating-axis test; touching counts as overlap, as shapely's distance 0)."""
    edges = np.concatenate([np.roll(P, -1, axis=1) - P, np.roll(Q, -1, axis=1) - Q], axis=1)
    # axis (-e_y, e_x) . vertex, written out: the same products and sum as an einsum over
    # the 2 coordinates, several times faster for such short sums
    ax, ay = -edges[..., 1, None], edges[..., 0, None]
    proj_p = ax * P[:, None, :, 0] + ay * P[:, None, :, 1]
    proj_q = ax * Q[:, None, :, 0] + ay * Q[:, None, :, 1]
    separated = (_last_max(proj_p) < _last_min(proj_q)) | (_last_max(proj_q) < _last_min(proj_p))
    return ~np.any(separated, axis=1)


def _last_max(a: np.ndarray) -> np.ndarray:
    # a.max(axis=-1) column by column: the same values, far faster over 4 or 5 vertices
    out = a[..., 0]
    for j in range(1, a.shape[-1]):
        out = np.maximum(out, a[..., j])
    return out


def _last_min(a: np.ndarray) -> np.ndarray:
    out = a[..., 0]
    for j in range(1, a.shape[-1]):
        out = np.minimum(out, a[..., j])
    return out


def convex_distance_pairs(P: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Distances between convex polygons P[i] and Q[i] (0 on overlap), for n pairs at once."""
    if len(P) == 0:
        return np.zeros(0)
    d1 = _last_min(_seg_dist(P, Q, np.roll(Q, -1, axis=1)).reshape(len(P), -1))
    d2 = _last_min(_seg_dist(Q, P, np.roll(P, -1, axis=1)).reshape(len(P), -1))
    dist = np.minimum(d1, d2)
    dist[convex_overlap_pairs(P, Q)] = 0.0
    return dist


def point_box_distances(px: np.ndarray, py: np.ndarray, x: np.ndarray, y: np.ndarray, heading: np.ndarray,
                        length: np.ndarray, width: np.ndarray) -> np.ndarray:
    """Distances from points (px, py) to boxes (0 inside), elementwise, in closed form."""
    dx, dy = px - x, py - y
    c, s = np.cos(heading), np.sin(heading)
    u = np.abs(dx * c + dy * s) - length / 2
    v = np.abs(-dx * s + dy * c) - width / 2
    return np.hypot(np.maximum(u, 0.0), np.maximum(v, 0.0))


def polygon_distances(p: np.ndarray, polys: list[np.ndarray]) -> np.ndarray:
    """Distances from the convex polygon ``p`` to each convex polygon of ``polys``."""
    if not polys:
        return np.zeros(0)
    Q = pad_polygons(polys)
    P = np.broadcast_to(np.asarray(p, dtype=np.float64), (len(Q), *np.shape(p)))
    return convex_distance_pairs(np.ascontiguousarray(P), Q)
