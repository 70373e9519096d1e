"""Plane geometry of the built-in simulator: sampled paths and oriented boxes.

Everything that moves follows a :class:`Path`, a polyline resampled at a fixed spacing with
arc length ``s_m``, heading and curvature per sample. Positions along a path are linear
interpolation (``numpy.interp``), so moving many agents is a handful of array calls.

Distances between boxes are exact polygon distances (0 when the boxes overlap), as
LawBreaker's bridge computes ``distToEgo`` with shapely (``bridge/lgsvl_method.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "Path",
    "polyline_path",
    "straight_path",
    "turn_path",
    "box_corners",
    "box_distances",
    "project_points",
]

SAMPLE_SPACING_M = 0.5


@dataclass(frozen=True, eq=False)
class Path:
    """A sampled path. Arrays have one entry per sample, ``s_m`` strictly increasing from 0."""

    s_m: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    heading_rad: np.ndarray  # unwrapped, so it interpolates
    kappa_per_m: np.ndarray

    @property
    def length_m(self) -> float:
        return float(self.s_m[-1])

    def pose(self, s_m: float) -> tuple[float, float, float]:
        """(x, y, heading) at arc length ``s_m`` (clamped to the path)."""
        return (
            float(np.interp(s_m, self.s_m, self.x_m)),
            float(np.interp(s_m, self.s_m, self.y_m)),
            float(np.interp(s_m, self.s_m, self.heading_rad)),
        )

    def points(self, step_m: float = 2.0) -> tuple[tuple[float, float], ...]:
        n = max(2, int(self.length_m / step_m) + 1)
        s = np.linspace(0.0, self.length_m, n)
        xs = np.interp(s, self.s_m, self.x_m)
        ys = np.interp(s, self.s_m, self.y_m)
        return tuple((round(float(a), 3), round(float(b), 3)) for a, b in zip(xs, ys))


def polyline_path(points: np.ndarray | list, spacing_m: float = SAMPLE_SPACING_M) -> Path:
    """A path through ``points`` (an (n, 2) array, n ≥ 2), resampled every ``spacing_m``."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2:
        raise ValueError("a path needs at least two (x, y) points")
    seg = np.hypot(np.diff(pts[:, 0]), np.diff(pts[:, 1]))
    keep = np.concatenate([[True], seg > 1e-9])
    pts = pts[keep]
    seg = np.hypot(np.diff(pts[:, 0]), np.diff(pts[:, 1]))
    s_raw = np.concatenate([[0.0], np.cumsum(seg)])
    total = float(s_raw[-1])
    n = max(2, int(math.ceil(total / spacing_m)) + 1)
    s = np.linspace(0.0, total, n)
    x = np.interp(s, s_raw, pts[:, 0])
    y = np.interp(s, s_raw, pts[:, 1])
    dx = np.gradient(x, s)
    dy = np.gradient(y, s)
    heading = np.unwrap(np.arctan2(dy, dx))
    kappa = np.gradient(heading, s)
    return Path(s, x, y, heading, kappa)


def straight_path(x0: float, y0: float, heading_rad: float, length_m: float) -> Path:
    x1 = x0 + length_m * math.cos(heading_rad)
    y1 = y0 + length_m * math.sin(heading_rad)
    return polyline_path([[x0, y0], [x1, y1]])


def turn_path(
    x0: float,
    y0: float,
    heading_rad: float,
    lead_in_m: float,
    radius_m: float,
    angle_rad: float,
    lead_out_m: float,
) -> Path:
    """Straight ``lead_in_m``, a circular arc (``angle_rad`` > 0 turns left), straight ``lead_out_m``."""
    pts = [[x0, y0]]
    cx, cy = x0 + lead_in_m * math.cos(heading_rad), y0 + lead_in_m * math.sin(heading_rad)
    pts.append([cx, cy])
    sign = 1.0 if angle_rad > 0 else -1.0
    # centre of the arc: to the left of the heading for a left turn
    ox = cx - sign * radius_m * math.sin(heading_rad)
    oy = cy + sign * radius_m * math.cos(heading_rad)
    n_arc = max(4, int(abs(angle_rad) * radius_m / 0.5))
    start = heading_rad - sign * math.pi / 2
    for k in range(1, n_arc + 1):
        a = start + sign * abs(angle_rad) * k / n_arc
        pts.append([ox + radius_m * math.cos(a), oy + radius_m * math.sin(a)])
    h_out = heading_rad + angle_rad
    ex, ey = pts[-1]
    pts.append([ex + lead_out_m * math.cos(h_out), ey + lead_out_m * math.sin(h_out)])
    return polyline_path(pts)


def project_points(path: Path, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Nearest-sample projection of points onto ``path``: (s, signed lateral offset, heading there, distance).

    The lateral offset is positive to the left of the path. Used when scenarios are built,
    never in the tick loop.
    """
    x = np.atleast_1d(np.asarray(x, dtype=float))
    y = np.atleast_1d(np.asarray(y, dtype=float))
    out_s = np.empty(len(x))
    out_l = np.empty(len(x))
    out_h = np.empty(len(x))
    out_d = np.empty(len(x))
    step = 8  # coarse search over every 8th sample (4 m), then the exact nearest sample around it
    cx, cy = path.x_m[::step], path.y_m[::step]
    chunk = 512
    for lo in range(0, len(x), chunk):
        xs, ys = x[lo : lo + chunk], y[lo : lo + chunk]
        d2c = (xs[:, None] - cx[None, :]) ** 2 + (ys[:, None] - cy[None, :]) ** 2
        kc = np.argmin(d2c, axis=1) * step
        cand = np.clip(kc[:, None] + np.arange(-step, step + 1)[None, :], 0, len(path.s_m) - 1)
        d2 = (xs[:, None] - path.x_m[cand]) ** 2 + (ys[:, None] - path.y_m[cand]) ** 2
        j = np.argmin(d2, axis=1)
        k = cand[np.arange(len(j)), j]
        h = path.heading_rad[k]
        dx = xs - path.x_m[k]
        dy = ys - path.y_m[k]
        along = dx * np.cos(h) + dy * np.sin(h)
        out_s[lo : lo + chunk] = np.clip(path.s_m[k] + along, 0.0, path.length_m)
        out_l[lo : lo + chunk] = -dx * np.sin(h) + dy * np.cos(h)
        out_h[lo : lo + chunk] = h
        out_d[lo : lo + chunk] = np.sqrt(d2[np.arange(len(j)), j])
    return out_s, out_l, out_h, out_d


_CORNER_SIGNS = np.array([[1.0, 1.0], [1.0, -1.0], [-1.0, -1.0], [-1.0, 1.0]])


def box_corners(x: np.ndarray, y: np.ndarray, heading: np.ndarray, length: np.ndarray, width: np.ndarray) -> np.ndarray:
    """Corners of oriented boxes, shape (n, 4, 2), counter-clockwise."""
    c, s = np.cos(heading), np.sin(heading)
    hl, hw = 0.5 * np.asarray(length), 0.5 * np.asarray(width)
    ax = _CORNER_SIGNS[None, :, 0] * hl[:, None]
    ay = _CORNER_SIGNS[None, :, 1] * hw[:, None]
    # order the corners counter-clockwise: (+,+), (-,+), (-,-), (+,-)
    ax = ax[:, [0, 3, 2, 1]]
    ay = ay[:, [0, 3, 2, 1]]
    out = np.empty((len(c), 4, 2))
    out[:, :, 0] = np.asarray(x)[:, None] + ax * c[:, None] - ay * s[:, None]
    out[:, :, 1] = np.asarray(y)[:, None] + ax * s[:, None] + ay * c[:, None]
    return out


def _point_segment_distances(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances from points p (..., 2) to segments a-b (..., 2), broadcasting."""
    ab = b - a
    ap = p - a
    denom = np.maximum((ab * ab).sum(-1), 1e-12)
    t = np.clip((ap * ab).sum(-1) / denom, 0.0, 1.0)
    q = a + t[..., None] * ab
    return np.sqrt(((p - q) ** 2).sum(-1))


def box_distances(ego: np.ndarray, others: np.ndarray) -> np.ndarray:
    """Polygon distance between one box ``ego`` (4, 2) and each of ``others`` (n, 4, 2); 0 on overlap.

    Overlap is the separating-axis test on the four edge normals of both rectangles; the
    distance of separated convex polygons is the least vertex-to-edge distance.
    """
    n = len(others)
    if n == 0:
        return np.empty(0)
    # separating axis test: axes are the edge directions of each box (2 per rectangle)
    e_axes = np.stack([ego[1] - ego[0], ego[2] - ego[1]])  # (2, 2)
    o_axes = np.stack([others[:, 1] - others[:, 0], others[:, 2] - others[:, 1]], axis=1)  # (n, 2, 2)
    axes = np.concatenate([np.broadcast_to(e_axes, (n, 2, 2)), o_axes], axis=1)  # (n, 4, 2)
    pe = np.einsum("nak,ck->nac", axes, ego)  # (n, 4 axes, 4 corners)
    po = np.einsum("nak,nck->nac", axes, others)
    separated = (pe.max(-1) < po.min(-1)) | (po.max(-1) < pe.min(-1))
    overlap = ~separated.any(-1)
    # vertex-to-edge distances both ways
    e_a, e_b = ego, np.roll(ego, -1, axis=0)
    o_a, o_b = others, np.roll(others, -1, axis=1)
    d1 = _point_segment_distances(others[:, :, None, :], e_a[None, None, :, :], e_b[None, None, :, :])
    d2 = _point_segment_distances(ego[None, :, None, :], o_a[:, None, :, :], o_b[:, None, :, :])
    dist = np.minimum(d1.min(axis=(1, 2)), d2.min(axis=(1, 2)))
    dist[overlap] = 0.0
    return dist
