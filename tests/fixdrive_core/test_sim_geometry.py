"""The vectorised box distances against the records package's polygon distance (a separate implementation)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from fixdrive_core.records.geometry import box_corners as ref_corners
from fixdrive_core.records.geometry import polygon_distance
from fixdrive_core.scene import Box
from fixdrive_core.sim.geometry import box_corners, box_distances, polyline_path, project_points

import sim_reference as reference

coord = st.floats(-30, 30)
size = st.floats(0.3, 8)
angle = st.floats(-math.pi, math.pi)
boxes = st.tuples(coord, coord, angle, size, size)


@given(boxes, st.lists(boxes, min_size=1, max_size=6))
def test_box_distances_match_the_reference_polygon_distance(ego, others):
    e = box_corners(*(np.array([v]) for v in ego))[0]
    arr = [np.array(col) for col in zip(*others)]
    got = box_distances(e, box_corners(*arr))
    ref_e = ref_corners(Box(*ego))
    want = [polygon_distance(ref_e, ref_corners(Box(*o))) for o in others]
    np.testing.assert_allclose(got, want, atol=1e-7)


def test_overlapping_boxes_are_at_distance_zero():
    e = box_corners(np.array([0.0]), np.array([0.0]), np.array([0.0]), np.array([4.7]), np.array([2.06]))[0]
    o = box_corners(np.array([1.0, 10.0]), np.array([0.5, 0.0]), np.array([0.3, 0.0]), np.array([5.0, 5.0]), np.array([2.0, 2.0]))
    d = box_distances(e, o)
    assert d[0] == 0.0 and d[1] == 10.0 - 2.35 - 2.5


def test_paths_have_arc_length_and_projection_is_consistent():
    p = polyline_path([[0, 0], [10, 0], [10, 10]])
    assert p.length_m == 20.0
    s, l, _h, dist = project_points(p, np.array([5.0, 12.0]), np.array([1.0, 5.0]))
    assert abs(s[0] - 5.0) < 0.3 and abs(l[0] - 1.0) < 1e-9 and abs(dist[0] - 1.0) < 1e-9
    assert abs(s[1] - 15.0) < 0.3 and l[1] < 0


@given(boxes, st.lists(boxes, min_size=1, max_size=6))
def test_the_tick_kernel_matches_the_numpy_box_distances(ego, others):
    from fixdrive_core.sim.kernels import ego_distances

    arr = [np.array(col, dtype=float) for col in zip(*others)]
    want = box_distances(box_corners(*(np.array([v]) for v in ego))[0], box_corners(*arr))
    got = np.empty(len(others))
    ego_distances(*ego, *arr, got)
    np.testing.assert_allclose(got, want, atol=1e-9)


@given(st.lists(st.floats(0, 60), min_size=1, max_size=8), st.lists(st.floats(-3, 3), min_size=8, max_size=8))
def test_agent_poses_kernel_is_linear_interpolation(gs, lats):
    from fixdrive_core.sim.kernels import agent_poses

    tab_g = np.linspace(0, 50, 101)
    cols = [np.sin(tab_g * k / 10.0) * 5 for k in range(1, 7)]
    g = np.array(gs)
    lat = np.array(lats[: len(gs)])
    out = np.empty((len(g), 6))
    agent_poses(g, tab_g, *cols, lat, out)
    x, y, h, es, el, al = (np.interp(g, tab_g, c) for c in cols)
    np.testing.assert_allclose(out[:, 0], x - lat * np.sin(h), atol=1e-9)
    np.testing.assert_allclose(out[:, 1], y + lat * np.cos(h), atol=1e-9)
    np.testing.assert_allclose(out[:, 3], es, atol=1e-9)
    np.testing.assert_allclose(out[:, 4], el + al * lat, atol=1e-9)


def test_the_leader_kernel_matches_its_array_formulation():
    from fixdrive_core.scenarios import load
    from fixdrive_core.sim.agents import AgentState
    from fixdrive_core.sim.world import build_world

    for name in ("lane_change_left_traffic2", "S7", "through_red_then_green_traffic", "straight_50kmh_1lane_lead_oncoming"):
        state = AgentState(build_world(load(name), 2))
        rng = np.random.default_rng(1)
        for _ in range(20):
            state.s = rng.uniform(0, 200, state.n)
            state.v = rng.uniform(0, 12, state.n)
            lane = state.effective_lane()
            g1, v1 = state._leaders(lane)
            g2, v2 = reference.leaders(state, lane)
            np.testing.assert_allclose(g1, g2)
            np.testing.assert_allclose(v1, v2)


@given(
    st.floats(0, 100), st.floats(-4, 4), st.floats(-4, 4),
    st.lists(st.tuples(st.floats(-50, 150), st.floats(-8, 8), st.floats(-1, 1), st.floats(0, 15), st.floats(0.5, 6), st.floats(0.5, 3)), min_size=1, max_size=8),
)
def test_the_path_scan_kernel_matches_its_array_formulation(s, d, d_target, agents_data):
    from types import SimpleNamespace

    from fixdrive_core.scenarios import load
    from fixdrive_core.sim.kernels import path_scan
    from fixdrive_core.sim.planner import COLLISION_SAFETY_RANGE_M, STATIC_SPEED_MPS, Planner
    from fixdrive_core.sim.world import build_world

    planner = Planner(build_world(load("straight_40kmh_1lane"), 0), 4.7, 2.06)
    planner.d_target = d_target
    es, el, al, v, length, width = (np.array(c, dtype=float) for c in zip(*agents_data))
    view = SimpleNamespace(es=es, el=el, align=al, v=v, length=length, width=width)
    n = len(es)
    in_path, ahead, beside = np.zeros(n, bool), np.zeros(n, bool), np.zeros(n, np.int64)
    any_ahead = path_scan(s, d, d_target, 0.3, 4.7, 2.06, 0.4, STATIC_SPEED_MPS, COLLISION_SAFETY_RANGE_M, es, el, al, v, length, width, in_path, ahead, beside)
    want = reference.path_scan(planner, s, d, 0.3, 0.4, view)
    np.testing.assert_array_equal(in_path, want[0])
    np.testing.assert_array_equal(ahead, want[1])
    np.testing.assert_array_equal(beside, want[2])
    assert any_ahead == bool(want[1].any())


@given(
    st.floats(0, 100), st.floats(-4, 4), st.floats(-4, 4), st.sampled_from([6.0, 2.5, 4]),
    st.lists(
        st.tuples(st.floats(-50, 150), st.floats(-4, 4), st.sampled_from([1.0, -1.0, 0.9, 0.2]), st.sampled_from([0.0, 0.3, 5.0, 12.0]), st.floats(0.5, 6), st.floats(0.5, 3)),
        min_size=1, max_size=8,
    ),
)
def test_the_path_ahead_kernel_gives_the_fences_and_follow_of_the_python_loop(s, d, d_target, stop_m, agents_data):
    # values and types: the fences and the followed gap are numpy scalars (they reach the record)
    from types import SimpleNamespace

    from fixdrive_core.sim.kernels import path_ahead
    from fixdrive_core.sim.planner import COLLISION_SAFETY_RANGE_M, STATIC_SPEED_MPS

    es, el, al, v, length, width = (np.array(c, dtype=float) for c in zip(*agents_data))
    n = len(es)
    in_path, ahead, beside = np.zeros(n, bool), np.zeros(n, bool), np.zeros(n, np.int64)
    kind, value = np.zeros(n, np.int64), np.zeros(n)
    any_ahead, nudge, follow_j, follow_g, n_fences = path_ahead(
        s, d, d_target, 0.3, 4.7, 2.06, 0.4, STATIC_SPEED_MPS, COLLISION_SAFETY_RANGE_M, stop_m, es, el, al, v, length, width,
        in_path, ahead, beside, kind, value,
    )
    view = SimpleNamespace(es=es, el=el, align=al, v=v, length=length, width=width)
    want_nudge, want_fences, want_follow = reference.path_ahead(s, 4.7, stop_m, ahead, beside, view)
    assert any_ahead == bool(ahead.any()) and nudge == want_nudge
    fences = [
        (np.float64(x), "stop-obstacle") if k == 0 else (s + (0.0 if 0.0 > x else np.float64(x)), "stop-oncoming")
        for k, x in zip(kind[:n_fences].tolist(), value[:n_fences].tolist())
    ]
    assert repr(fences) == repr(want_fences)
    follow = (np.float64(follow_g), float(v[follow_j])) if follow_j >= 0 else None
    assert repr(follow) == repr(want_follow)


@given(
    st.floats(0, 100), st.sampled_from([0.1, 0.4, 1.0]),
    st.lists(
        st.tuples(st.floats(-50, 150), st.floats(-4, 4), st.sampled_from([1.0, -1.0, 0.9, 0.2]), st.sampled_from([0.0, 0.3, 5.0]), st.floats(0.5, 3)),
        min_size=1, max_size=8,
    ),
)
def test_the_lane_borrow_blocker_kernel_matches_its_array_formulation(s, lat_buffer, agents_data):
    from types import SimpleNamespace

    from fixdrive_core.scenarios import load
    from fixdrive_core.sim.kernels import static_blocker
    from fixdrive_core.sim.planner import STATIC_SPEED_MPS, Planner
    from fixdrive_core.sim.world import build_world

    planner = Planner(build_world(load("straight_40kmh_1lane"), 0), 4.7, 2.06)
    es, el, al, v, width = (np.array(c, dtype=float) for c in zip(*agents_data))
    es[len(es) // 2 :] = es[0]  # ties: the first of the nearest
    got = static_blocker(s, lat_buffer, 2.06, STATIC_SPEED_MPS, es, el, al, v, width)
    view = SimpleNamespace(es=es, el=el, align=al, v=v, width=width)
    want = reference.static_blocker(planner, s, SimpleNamespace(lat_buffer_m=lat_buffer), view)
    assert (None if got < 0 else got) == want


@given(st.data())
def test_the_ego_speed_envelope_is_numpy_interp_to_the_bit(data):
    # speed_envelope redoes numpy.interp's scalar arithmetic in Python floats; a curved
    # route (left turn through a junction) has a non-constant envelope to interpolate
    from fixdrive_core.scenarios import load
    from fixdrive_core.sim.planner import Planner
    from fixdrive_core.sim.world import build_world

    planner = Planner(build_world(load("t_junction_south_left"), 0), 4.7, 2.06)
    xp, fp = planner._s, planner._env
    assert len(np.unique(fp)) > 2
    on_grid = st.sampled_from(xp.tolist())
    anywhere = st.floats(float(xp[0]) - 20.0, float(xp[-1]) + 20.0, allow_nan=False)
    for s in data.draw(st.lists(st.one_of(on_grid, anywhere), min_size=1, max_size=30)):
        got = planner.speed_envelope(s)
        want = float(np.interp(s, xp, fp))
        assert got == want and math.copysign(1.0, got) == math.copysign(1.0, want), (s, got, want)
    assert math.isnan(planner.speed_envelope(math.nan))
