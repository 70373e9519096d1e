"""What the pictures and the prompt both say about a scene, computed in one place.

``render.py`` draws these facts and ``prompt.py`` writes them in words (its text-only
variant and the scene descriptions), so both read them from here: the distance between two
road users' outlines, the traffic light that governs the ego, the weather in one phrase,
the ego's signed longitudinal acceleration, and numbers printed so that their sign shows.
"""

from __future__ import annotations

import math

import numpy as np

from .scene import Box, Record, Scene, TrafficLightState

__all__ = ["box_corners", "box_distance_m", "light_ahead", "describe_weather", "signed_text", "longitudinal_accel_mps2"]


# ------------------------------------------------------------------- geometry


def box_corners(box: Box) -> np.ndarray:
    """The four corners (front-left, front-right, rear-right, rear-left), map frame."""
    c, s = math.cos(box.heading_rad), math.sin(box.heading_rad)
    hl, hw = box.length_m / 2.0, box.width_m / 2.0
    local = np.array([[hl, hw], [hl, -hw], [-hl, -hw], [-hl, hw]])
    rot = np.array([[c, -s], [s, c]])
    return local @ rot.T + np.array([box.x_m, box.y_m])


def _points_to_segments_m(points: np.ndarray, poly: np.ndarray) -> float:
    """The smallest distance from any of ``points`` to any edge of the closed ``poly``."""
    a = poly
    ab = np.roll(poly, -1, axis=0) - a  # (edges, 2)
    ap = points[:, None, :] - a[None, :, :]  # (points, edges, 2)
    denom = np.einsum("ij,ij->i", ab, ab)
    denom[denom == 0.0] = 1.0
    t = np.clip(np.einsum("pej,ej->pe", ap, ab) / denom, 0.0, 1.0)
    closest = a[None, :, :] + t[..., None] * ab[None, :, :]
    return float(np.sqrt(((points[:, None, :] - closest) ** 2).sum(axis=-1)).min())


def _separated(pa: np.ndarray, pb: np.ndarray) -> bool:
    # separating-axis test for two convex quadrilaterals
    for poly in (pa, pb):
        for i in range(4):
            edge = poly[(i + 1) % 4] - poly[i]
            axis = np.array([-edge[1], edge[0]])
            a, b = pa @ axis, pb @ axis
            if a.max() < b.min() or b.max() < a.min():
                return True
    return False


def box_distance_m(a: Box, b: Box) -> float:
    """Distance between two oriented boxes' outlines in metres; 0 when they overlap.

    The same measure LawBreaker's ``distToEgo`` uses (polygon to polygon,
    LawBreaker's ``bridge/lgsvl_method.py``).
    """
    pa, pb = box_corners(a), box_corners(b)
    if not _separated(pa, pb):
        return 0.0
    # for two disjoint convex polygons the closest pair involves a vertex of one of them
    return min(_points_to_segments_m(pa, pb), _points_to_segments_m(pb, pa))


# ------------------------------------------------------------------- the scene


def light_ahead(scene: Scene) -> TrafficLightState | None:
    """The traffic light that governs the ego: the one with the nearest stop line, else the first."""
    lights = scene.traffic_lights
    if not lights:
        return None
    with_dist = [tl for tl in lights if tl.stop_line_distance_m is not None]
    if with_dist:
        return min(with_dist, key=lambda tl: tl.stop_line_distance_m)
    return lights[0]


def describe_weather(scene: Scene) -> str:
    """One phrase: "clear, visibility 100 m" or "rain 0.6, fog 0.3, visibility 40 m"."""
    w = scene.weather
    parts = [f"{name} {value:.1f}" for name, value in (("rain", w.rain), ("fog", w.fog), ("snow", w.snow)) if value > 0.05]
    head = ", ".join(parts) if parts else "clear"
    return f"{head}, visibility {w.visibility_m:.0f} m"


# ------------------------------------------------------------------- numbers


def signed_text(value: float, digits: int = 2, *, plus: bool = False) -> str:
    """``value`` with ``digits`` decimals, never "-0.00": a value that rounds to zero prints
    as 0 unless it is not zero, then with enough significant digits to show its sign (a
    robustness of -0.004 is a violation and must not read as 0.00)."""
    text = f"{value:.{digits}f}"
    if float(text) == 0.0:
        if value == 0.0 or not math.isfinite(value):
            return ("+" if plus else "") + f"{0.0:.{digits}f}"
        text = f"{value:.2g}"
    return ("+" if plus and value > 0 else "") + text


def longitudinal_accel_mps2(record: Record, index: int) -> float:
    """The ego's signed longitudinal acceleration at scene ``index``: dv/dt of the record's
    speeds (central difference; one-sided at the ends), negative while the car slows down.

    Records hold the acceleration's magnitude (LawBreaker's ``acc``, ``Ego.accel_mps2``),
    which reads "+2.02 m/s²" while the car brakes; the speeds carry the sign.
    """
    scenes = record.scenes
    n = len(scenes)
    if n < 2:
        return 0.0
    index = index % n
    a, b = max(0, index - 1), min(n - 1, index + 1)
    dt = scenes[b].time_s - scenes[a].time_s
    if dt <= 0:
        return 0.0
    return (scenes[b].ego.speed_mps - scenes[a].ego.speed_mps) / dt
