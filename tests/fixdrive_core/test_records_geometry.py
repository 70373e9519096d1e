"""Box-to-box distances against a brute-force reference on generated boxes."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from fixdrive_core.records.geometry import box_corners, polygon_distance, polygons_overlap
from fixdrive_core.scene import Box

boxes = st.builds(
    Box,
    st.floats(-20, 20),
    st.floats(-20, 20),
    st.floats(-math.pi, math.pi),
    st.floats(0.5, 8),
    st.floats(0.5, 3),
)


def _boundary(poly: np.ndarray, per_edge: int = 200) -> np.ndarray:
    t = np.linspace(0.0, 1.0, per_edge, endpoint=False)[:, None]
    return np.concatenate([a + t * (b - a) for a, b in zip(poly, np.roll(poly, -1, axis=0))])


def _inside(points: np.ndarray, box: Box) -> np.ndarray:
    c, s = math.cos(box.heading_rad), math.sin(box.heading_rad)
    d = points - np.array([box.x_m, box.y_m])
    u, v = d[:, 0] * c + d[:, 1] * s, -d[:, 0] * s + d[:, 1] * c
    return (np.abs(u) <= box.length_m / 2) & (np.abs(v) <= box.width_m / 2)


@given(boxes, boxes)
def test_distance_matches_brute_force(a, b):
    pa, pb = box_corners(a), box_corners(b)
    d = polygon_distance(pa, pb)
    assert d == polygon_distance(pb, pa)
    sa, sb = _boundary(pa), _boundary(pb)
    sampled_overlap = bool(_inside(sa, b).any() or _inside(sb, a).any())
    if sampled_overlap:
        assert polygons_overlap(pa, pb)
    if polygons_overlap(pa, pb):
        assert d == 0.0
    else:
        assert d > 0.0
        brute = np.min(np.linalg.norm(sa[:, None, :] - sb[None, :, :], axis=-1))
        step = max(a.length_m, a.width_m, b.length_m, b.width_m) / 200
        assert d <= brute + 1e-9
        assert brute <= d + 2 * step


def test_known_gap():
    a = box_corners(Box(0, 0, 0, 4, 2))
    b = box_corners(Box(10, 0, math.pi, 4, 2))
    assert polygon_distance(a, b) == 6.0
    c = box_corners(Box(2.5, 1.5, math.pi / 2, 1, 1))  # touches a's corner region
    assert polygon_distance(a, c) == 0.0


@given(boxes, st.lists(boxes, min_size=1, max_size=5))
def test_batched_distances_equal_one_by_one(ego, others):
    from fixdrive_core.records.geometry import polygon_distances

    p = box_corners(ego)
    polys = [box_corners(b) for b in others]
    batched = polygon_distances(p, polys)
    single = [polygon_distance(p, q) for q in polys]
    np.testing.assert_allclose(batched, single, rtol=0, atol=1e-9)
