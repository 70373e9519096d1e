"""Plane geometry for records: box corners, convex-polygon distance and overlap (numpy).

LawBreaker measures agent distances with shapely's ``Polygon.distance`` (0 when the
polygons overlap, notes §2); for the convex polygons used here (boxes, map polygons split
by the caller when concave) the same number is the smallest point-to-segment distance
between the two boundaries, or 0 when one polygon meets the other.
"""

from __future__ import annotations

import math

import numpy as np

from ..scene import Box

__all__ = ["box_corners", "polygon_distance", "polygons_overlap", "point_segment_distance", "ahead_rectangle"]


def box_corners(box: Box) -> np.ndarray:
    """The 4 corners (counter-clockwise, shape (4, 2)) of ``box``."""
    c, s = math.cos(box.heading_rad), math.sin(box.heading_rad)
    hl, hw = box.length_m / 2.0, box.width_m / 2.0
    local = np.array([[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw]])
    rot = np.array([[c, -s], [s, c]])
    return local @ rot.T + np.array([box.x_m, box.y_m])


def ahead_rectangle(box: Box, length_m: float, *, from_rear: bool = False) -> np.ndarray:
    """The rectangle of the ego's width reaching ``length_m`` ahead of its front bumper
    (of its rear bumper with ``from_rear``), as LawBreaker's bridge draws it (notes §2)."""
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


def _inside_convex(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Which of ``points`` lie inside or on the convex polygon ``poly`` (either winding)."""
    a, b = _edges(poly)
    cross = (b[None, :, 0] - a[None, :, 0]) * (points[:, None, 1] - a[None, :, 1]) - (
        b[None, :, 1] - a[None, :, 1]
    ) * (points[:, None, 0] - a[None, :, 0])
    return np.all(cross >= -1e-12, axis=1) | np.all(cross <= 1e-12, axis=1)


def _segments_cross(a1: np.ndarray, b1: np.ndarray, a2: np.ndarray, b2: np.ndarray) -> bool:
    def orient(p, q, r):
        return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0])

    P, Q = a1[:, None, :], b1[:, None, :]
    R, S = a2[None, :, :], b2[None, :, :]
    d1, d2 = orient(P, Q, R), orient(P, Q, S)
    d3, d4 = orient(R, S, P), orient(R, S, Q)
    return bool(np.any((d1 * d2 < 0) & (d3 * d4 < 0)))


def polygons_overlap(p: np.ndarray, q: np.ndarray) -> bool:
    """True when the convex polygons ``p`` and ``q`` (k, 2) share at least one point."""
    if np.any(_inside_convex(p, q)) or np.any(_inside_convex(q, p)):
        return True
    return _segments_cross(*_edges(p), *_edges(q))


def polygon_distance(p: np.ndarray, q: np.ndarray) -> float:
    """Distance between convex polygons ``p`` and ``q`` (0 when they overlap), in metres."""
    p = np.asarray(p, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    if polygons_overlap(p, q):
        return 0.0
    pa, pb = _edges(p)
    qa, qb = _edges(q)
    return float(min(point_segment_distance(p, qa, qb).min(), point_segment_distance(q, pa, pb).min()))
