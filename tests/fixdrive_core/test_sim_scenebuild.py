"""The tick loop's fast paths make exactly what their plain formulations make: scene builders, priority kernel."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fixdrive_core import scene as sc
from fixdrive_core.records.format import dumps_record
from fixdrive_core.sim import scenebuild as sb

import sim_reference as reference


@pytest.mark.parametrize("cls", list(sb.FIELDS))
def test_builders_set_every_field_in_order(cls):
    # a field added to the scene model must be added to the builder too
    assert sb.FIELDS[cls] == tuple(f.name for f in dataclasses.fields(cls))


def test_built_objects_equal_constructed_ones():
    box = sb.box(1.5, -2.0, 0.25, 4.7, 2.06)
    ref_box = sc.Box(1.5, -2.0, 0.25, 4.7, 2.06)
    assert box == ref_box and hash(box) == hash(ref_box) and repr(box) == repr(ref_box)
    agent_args = ("car", sc.AgentType.VEHICLE, box, 3.0, ((1.5, -2.0), (16.5, -2.0)), False, 7.25)
    assert sb.agent(*agent_args) == sc.Agent(*agent_args)
    ego_args = (box, 5.0, 0.5, -3.0, 1, 0.0, 25.0, True, False, False, False, False, True, sc.TurnSignal.LEFT,
                sc.PlannedTurn.LEFT, "lane_1", False)
    ego = sb.ego(*ego_args)
    assert ego == sc.Ego(*ego_args)
    road_args = (12.0, 11.0, float("inf"), float("inf"), False, 2, True, 60.0, False, 0, 0.0, True, False)
    road = sb.road_context(*road_args)
    assert road == sc.RoadContext(*road_args)
    scene_args = (0.1, ego, (sb.agent(*agent_args),), (), road, sc.Weather(fog=0.5), 12.0, 100.0, (("isLaneChanging", 0.0),), None)
    built, ref = sb.scene(*scene_args), sc.Scene(*scene_args)
    assert built == ref and repr(built) == repr(ref)
    assert dumps_record(sc.Record((built,))) == dumps_record(sc.Record((ref,)))
    with pytest.raises(dataclasses.FrozenInstanceError):
        built.time_s = 1.0  # type: ignore[misc]


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.lists(st.floats(-100, 100), min_size=7, max_size=7), st.booleans(), st.sampled_from(list(sc.AgentType))), max_size=8))
def test_the_agents_builder_equals_the_per_agent_builders(data):
    rows = [r for r, _, _ in data]
    for row in rows[::2]:
        row[3] = 0.0  # a stopped agent reads static
    ids, types = [f"a{k}" for k in range(len(data))], [t for _, _, t in data]
    static, lengths, widths = [s for _, s, _ in data], [4.5 + k for k in range(len(data))], [2.0] * len(data)
    got = sb.agents(rows, ids, types, lengths, widths, static)
    want = tuple(
        sc.Agent(ids[k], types[k], sc.Box(x, y, h, lengths[k], widths[k]), v, ((x, y), (px, py)), static[k] or v == 0.0, d)
        for k, (x, y, h, v, px, py, d) in enumerate(rows)
    )
    assert got == want and repr(got) == repr(want)


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-50, 50), st.floats(-50, 50), st.floats(-7, 7), st.booleans(),
    st.lists(st.tuples(st.floats(-60, 60), st.floats(-60, 60), st.floats(-7, 7), st.floats(0, 15), st.integers(0, 3)), min_size=1, max_size=10),
)
def test_the_priority_kernel_matches_its_array_formulation(ex, ey, heading, turning, agents_data):
    from types import SimpleNamespace

    from fixdrive_core.sim.engine import _priority

    ax, ay, ah, v = (np.array(c, dtype=float) for c in list(zip(*agents_data))[:4])
    types = np.array([a[4] for a in agents_data], dtype=np.int64)
    world, agents = SimpleNamespace(type_codes=types), SimpleNamespace(v=v)
    for plan in (None, SimpleNamespace(priority_npc=False, priority_ped=True)):
        assert _priority(plan, int(turning), ex, ey, heading, agents, ax, ay, ah, world) == reference.priority(plan, int(turning), ex, ey, heading, agents, ax, ay, ah, world)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from(["straight_60kmh_3lane", "lane_change_left_traffic2", "through_lights_traffic"]))
def test_the_integrate_and_ego_gap_kernels_give_the_same_bits_as_the_arrays(seed, name):
    from fixdrive_core.scenarios import load
    from fixdrive_core.sim.agents import AgentState
    from fixdrive_core.sim.engine import _ego_gaps
    from fixdrive_core.sim.world import build_world

    rng = np.random.default_rng(seed)
    world = build_world(load(name), 0)
    fast, plain = AgentState(world), AgentState(world)
    n = fast.n
    for state in (fast, plain):
        state.s = rng.uniform(0, world.path_length_m) if state is fast else fast.s.copy()
        state.v = rng.uniform(0, 15, n) if state is fast else fast.v.copy()
        state.a = rng.uniform(-6, 2, n) if state is fast else fast.a.copy()
        state.lat_target = rng.choice([0.0, 3.5, -3.5], n) if state is fast else fast.lat_target.copy()
    fast.integrate(0.1)
    reference.integrate(plain, 0.1)
    for got, want in ((fast.s, plain.s), (fast.v, plain.v), (fast.lat, plain.lat)):
        assert got.tobytes() == want.tobytes()
    es, el, al = rng.uniform(-20, 200, n), rng.uniform(-6, 6, n), rng.uniform(-1, 1, n)
    ego_s, d = float(rng.uniform(0, 150)), float(rng.uniform(-2, 2))
    got = _ego_gaps(ego_s, d, 4.7, es, el, al, world.lengths_m, 3.5, fast)
    assert got.tobytes() == reference.ego_gaps(ego_s, d, 4.7, es, el, al, world.lengths_m, 3.5, fast).tobytes()


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 12))
def test_the_idm_kernels_give_the_same_bits_as_the_array_formulation(seed, n):
    import math

    from fixdrive_core.sim.agents import IDM_A_MPS2, IDM_B_MPS2, IDM_S0_M, IDM_T_S
    from fixdrive_core.sim.kernels import idm_accel, idm_ratio

    rng = np.random.default_rng(seed)
    v, v0 = rng.uniform(0, 20, n), rng.uniform(0, 20, n)
    env = np.where(rng.random(n) < 0.5, np.inf, rng.uniform(0, 20, n))
    gap, v_lead = rng.uniform(-1, 200, n), rng.uniform(0, 20, n)
    idx = np.flatnonzero(rng.random(n) < 0.7)
    q = np.empty(len(idx))
    idm_ratio(v, v0, env, idx, q)
    out = np.zeros(n)
    idm_accel(v, gap[idx], v_lead[idx], q**4, idx, IDM_S0_M, IDM_T_S, 2 * math.sqrt(IDM_A_MPS2 * IDM_B_MPS2), IDM_A_MPS2, out)
    want = reference.idm(v[idx], gap[idx], v_lead[idx], np.minimum(v0[idx], env[idx]))
    assert out[idx].tobytes() == want.tobytes()


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 40))
def test_the_scene_rows_kernel_gives_the_same_bits_as_the_array_formulation(seed, n):
    from fixdrive_core.sim.kernels import scene_rows

    rng = np.random.default_rng(seed)
    pose = rng.uniform(-500, 500, (n, 6))
    pose[:, 2] = rng.uniform(-20, 20, n)
    v, dist = rng.uniform(0, 30, n), rng.uniform(0, 100, n)
    rows = np.empty((n, 7))
    scene_rows(pose, v, dist, 5.0, rows)
    ax, ay, ah = pose[:, 0], pose[:, 1], pose[:, 2]
    want = np.column_stack([ax, ay, ah, v, ax + v * np.cos(ah) * 5.0, ay + v * np.sin(ah) * 5.0, dist])
    assert rows.tobytes() == want.tobytes()


@pytest.mark.parametrize("name", ["s1_left_turn_fails_to_yield", "through_lights_crosswalk_pedestrian", "s7_enters_jammed_junction"])
def test_a_program_senses_from_the_arrays_exactly_what_the_scene_says(name):
    from fixdrive_core.scenarios import load
    from fixdrive_core.sensing import sensed_state
    from fixdrive_core.sim import ProgramController, simulate

    class Recording(ProgramController):
        def step_state(self, state, time_s):
            self.states.append(state)
            return super().step_state(state, time_s)

    ctrl = Recording('rule "near" trigger always condition front_vehicle_closer_than(30) then cruise_speed(25) end')
    ctrl.states = []
    out = simulate(load(name), 1, ctrl)
    assert len(ctrl.states) == out.ticks - 1  # every tick but the last, which ends the run
    assert ctrl.states == [sensed_state(scene) for scene in out.record.scenes[: len(ctrl.states)]]
    sectors = [f"{side}_{kind}_distance_m" for side in ("front", "back", "left", "right") for kind in ("vehicle", "pedestrian")]
    assert any(math.isfinite(getattr(st, key)) for st in ctrl.states for key in sectors)  # the agents were sensed


_distance = st.one_of(st.floats(0, 500), st.just(math.inf))


@settings(max_examples=80, deadline=None)
@given(
    speed=st.floats(0, 40), accel=st.floats(0, 8), in_junction=st.booleans(), lanes=st.integers(0, 3), fast=st.booleans(),
    lane_id=st.one_of(st.none(), st.just("lane_1")), junction=_distance, stop_sign=_distance, crosswalk=_distance, jam=st.booleans(),
    turn=st.sampled_from(list(sc.PlannedTurn)), light=st.one_of(st.none(), st.tuples(st.floats(0, 200), st.sampled_from(list(sc.LightColor)))),
    weather=st.tuples(st.sampled_from([0.0, 0.5]), st.sampled_from([0.0, 1.0]), st.sampled_from([0.0, 0.2]), st.sampled_from([100.0, 40.0])),
    sectors=st.one_of(st.none(), st.lists(st.one_of(st.floats(0, 80), st.just(math.inf)), min_size=20, max_size=20)),
    oncoming=st.one_of(st.none(), st.tuples(st.floats(0, 80), st.floats(2, 60), st.floats(0, 30))),
)
def test_the_sensed_state_builder_gives_the_state_sensing_derives_from_the_scene(
    speed, accel, in_junction, lanes, fast, lane_id, junction, stop_sign, crosswalk, jam, turn, light, weather, sectors, oncoming
):
    from fixdrive_core.sensing import SECTOR_FIELDS, SensedStateBuilder, sensed_state

    box = sb.box(0.0, 0.0, 0.0, 4.7, 2.06)
    ego = sb.ego(box, speed, accel, 0.0, 1, 0.0, 0.0, False, False, False, False, False, True, sc.TurnSignal.NONE, turn, lane_id, False)
    road = sb.road_context(junction, math.inf, crosswalk, stop_sign, in_junction, lanes, fast, 50.0, jam, 0, 0.0, True, False)
    lights = () if light is None else (sc.TrafficLightState("tl", light[1], False, light[0]),)
    rain, snow, fog, visibility = weather
    scene = sb.scene(0.0, ego, (), lights, road, sc.Weather(rain=rain, snow=snow, fog=fog, visibility_m=visibility), 12.0, 100.0, (), None)
    values = None if sectors is None else dict(zip(SECTOR_FIELDS, sectors))
    if oncoming is not None:
        values = {**(values or {}), **dict(zip(("oncoming_vehicle_distance_m", "oncoming_vehicle_speed_kmh", "oncoming_vehicle_time_s"), oncoming))}
    want = sensed_state(scene, values)
    got = SensedStateBuilder(rain, snow, fog, visibility)(
        speed, accel, in_junction, lanes, lane_id, fast, junction, stop_sign, crosswalk, jam, int(turn),
        None if light is None else (light[0], int(light[1])), sectors, oncoming,
    )
    assert got == want and repr(got) == repr(want)


def test_the_sensed_state_builder_rejects_a_nan_as_the_constructor_does():
    from mudrive.state import SensedStateError

    from fixdrive_core.sensing import SensedStateBuilder

    build = SensedStateBuilder()
    args = [10.0, 0.5, False, 2, "lane_1", False, 30.0, math.inf, math.inf, False, 0, None, None]
    assert build(*args).ego_speed_kmh == 36.0
    for at in (0, 1, 6):
        bad = list(args)
        bad[at] = math.nan
        with pytest.raises(SensedStateError):
            build(*bad)
    with pytest.raises(SensedStateError, match="front_vehicle_distance_m"):
        build(*args[:-1], [math.nan] + [math.inf] * 19)


def _scenario(name):
    """A shipped scenario, or "stop_sign_idm": IDM traffic at an all-way stop (no shipped scenario has it)."""
    from fixdrive_core.scenarios import load
    from fixdrive_core.scenarios.schema import Scenario

    if name != "stop_sign_idm":
        return load(name)
    data = load("s2_stop_sign_left_turn").model_dump(exclude_defaults=True)
    data.update(name=name, paper_id=None)
    data["agents"] = [
        {"id": "w1", "behaviour": "idm", "route": {"arm": "west"}, "start_s_m": 70, "speed_kmh": 20},
        {"id": "w2", "behaviour": "idm", "route": {"arm": "west"}, "start_s_m": 50, "speed_kmh": 25},
        {"id": "s1", "behaviour": "idm", "route": {"arm": "south", "movement": "right"}, "start_s_m": 60, "speed_kmh": 20},
    ]
    return Scenario.model_validate(data)


_AGENT_SCENARIOS = ["lane_change_left_traffic2", "lane_change_right_traffic2", "s7_enters_jammed_junction", "stop_sign_idm", "s1_left_turn_fails_to_yield"]


def _assert_same_agent_step(fast, plain, t, ego_gap, ego_speed, colors):
    fast.accelerations(t, 0.0, ego_gap, ego_speed, colors, 0.1)
    reference.accelerations(plain, t, 0.0, ego_gap, ego_speed, colors, 0.1)
    for key in ("a", "lat_target", "sign_served", "stopped_s", "_env_now"):
        assert getattr(fast, key).tobytes() == getattr(plain, key).tobytes(), (t, key)
    fast.integrate(0.1)
    plain.integrate(0.1)


@pytest.mark.parametrize("name", _AGENT_SCENARIOS)
def test_the_agent_step_kernels_follow_the_array_formulation_through_a_run(name):
    # from the scenario's own start, 40 s in lockstep: stop lines, stop signs served, MOBIL's changes
    from fixdrive_core.sim.agents import AgentState
    from fixdrive_core.sim.world import build_world

    world = build_world(_scenario(name), 1)
    fast, plain = AgentState(world), AgentState(world)
    served = changed = 0
    for tick in range(400):
        t = 0.1 * tick
        before = fast.lat_target.copy()
        _assert_same_agent_step(fast, plain, t, np.full(fast.n, np.inf), 8.0, {lid: light.color(t) for lid, light in world.lights.items()})
        changed += int((fast.lat_target != before).sum())
        served = int(fast.sign_served.sum())
    if name == "stop_sign_idm":
        assert served >= 2
    if name.startswith("lane_change"):
        assert changed >= 1


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from(_AGENT_SCENARIOS))
def test_the_agent_step_kernels_give_the_same_bits_as_the_array_formulation(seed, name):
    # idm_prepare / idm_step (envelope, effective lane, leaders, stop lines, IDM, MOBIL) against
    # the numpy formulation, from random states and then 30 ticks in lockstep
    from fixdrive_core.sim.agents import AgentState
    from fixdrive_core.sim.world import build_world

    rng = np.random.default_rng(seed)
    world = build_world(_scenario(name), int(rng.integers(0, 4)))
    fast, plain = AgentState(world), AgentState(world)
    n = fast.n
    lane_w = fast.lane_width
    # bunched up (MOBIL's held vehicles), and some at their stop lines (lights, stop signs)
    fast.s = np.minimum(rng.uniform(0, 0.3) * world.path_length_m + rng.uniform(0, 60, n), world.path_length_m)
    line = np.array([np.nan if a.stop_line_s_m is None else a.stop_line_s_m - 0.5 * a.length_m for a in world.agents])
    at_line = ~np.isnan(line) & (rng.random(n) < 0.6)
    fast.s = np.where(at_line, np.nan_to_num(line) - rng.uniform(-0.6, 3.0, n), fast.s)
    fast.v = np.where(rng.random(n) < 0.3, 0.0, rng.uniform(0, 15, n))
    fast.lat = rng.choice([0.0, 1.0, -1.0], n) * lane_w + np.where(rng.random(n) < 0.3, rng.uniform(-0.6, 0.6, n), 0.0)
    fast.lat_target = fast.lat + np.where(rng.random(n) < 0.2, rng.choice([1.0, -1.0], n) * lane_w, 0.0)
    fast.a = rng.uniform(-6, 2, n)
    fast.sign_served = rng.random(n) < 0.3
    fast.stopped_s = rng.uniform(0, 2, n)
    fast._step = int(rng.integers(0, 10))
    for key in ("s", "v", "lat", "lat_target", "a", "sign_served", "stopped_s"):
        setattr(plain, key, getattr(fast, key).copy())
    plain._step = fast._step
    for tick in range(30):
        t = 0.1 * tick
        ego_gap = np.where(rng.random(n) < 0.7, np.inf, rng.uniform(0.01, 60, n))
        colors = {lid: int(rng.integers(0, 4)) for lid in world.lights if rng.random() < 0.9}
        _assert_same_agent_step(fast, plain, t, ego_gap, float(rng.uniform(0, 15)), colors)


@settings(max_examples=200, deadline=None)
@given(st.floats(0, 40), st.floats(-5, 300), st.floats(0, 40), st.floats(0, 40))
def test_the_idm_kernel_of_one_vehicle_gives_the_bits_of_python_floats(v, gap, v_lead, v0):
    # Python's float ** int is libm's pow, which numba's kernels call as libm_pow
    from fixdrive_core.sim.agents import IDM_A_MPS2, IDM_B_MPS2, IDM_S0_M, IDM_T_S
    from fixdrive_core.sim.kernels import _idm_one

    got = _idm_one(v, gap, v_lead, v0, IDM_S0_M, IDM_T_S, 2 * math.sqrt(IDM_A_MPS2 * IDM_B_MPS2), IDM_A_MPS2)
    assert np.float64(got).tobytes() == np.float64(reference.idm_one(v, gap, v_lead, v0)).tobytes()


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.floats(-100, 100), min_size=2, max_size=30),
    st.lists(st.one_of(st.floats(-50, 50), st.just(math.inf)), min_size=30, max_size=30),
    st.lists(st.floats(-120, 120), min_size=1, max_size=20),
    st.integers(0, 29),
)
def test_the_interpolation_kernel_is_numpy_interp_bit_for_bit(xp, fp, xs, node):
    from fixdrive_core.sim.kernels import interp_one

    xp_a = np.sort(np.array(xp))  # repeated nodes included
    fp_a = np.array(fp[: len(xp_a)])
    xs_a = np.array(xs + [float(xp_a[node % len(xp_a)])])  # exactly on a node, too
    want = np.interp(xs_a, xp_a, fp_a)
    got = np.array([interp_one(x, xp_a, fp_a) for x in xs_a])
    assert got.tobytes() == want.tobytes()


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from(["s7_enters_jammed_junction", "straight_50kmh_1lane_lead_oncoming", "through_lights_crosswalk_pedestrian", "lane_change_left_traffic2"]), st.booleans())
def test_the_fused_observation_kernel_gives_what_the_separate_steps_give(seed, name, turning):
    from types import SimpleNamespace

    from fixdrive_core.scenarios import load
    from fixdrive_core.sim.kernels import agent_poses, ego_distances, observe, scene_rows
    from fixdrive_core.sim.world import build_world

    rng = np.random.default_rng(seed)
    world = build_world(load(name), 0)
    n = world.n_agents
    s_a = rng.uniform(-0.05, 1.1, n) * world.path_length_m
    lat, v = rng.uniform(-2, 2, n), np.where(rng.random(n) < 0.3, 0.0, rng.uniform(0, 15, n))
    route = world.ego_route
    ego_s, d = float(rng.uniform(0, route.path.length_m)), float(rng.uniform(-2, 2))
    ex, ey, eh = (float(x) for x in route.path.pose(ego_s)[:3])
    ex, ey = ex + float(rng.uniform(-3, 3)), ey + float(rng.uniform(-3, 3))
    jh = world.road.junction_half_m
    tables = (world.table_g_m, world.table_x_m, world.table_y_m, world.table_h_rad, world.table_es_m, world.table_el_m, world.table_align)
    g, pose, dist, rows, gap = np.empty(n), np.empty((n, 6)), np.empty(n), np.empty((n, 7)), np.empty(n)
    got = observe(
        s_a, world.path_offset_m, world.path_length_m, *tables, lat, ex, ey, eh, math.cos(eh), math.sin(eh), 4.7, 2.06,
        world.lengths_m, world.widths_m, v, 5.0, ego_s, d, route.lane_width_m, turning, world.type_codes, jh, g, pose, dist, rows, gap,
    )
    want_g = world.path_offset_m + np.minimum(s_a, world.path_length_m)
    want_pose, want_dist, want_rows = np.empty((n, 6)), np.empty(n), np.empty((n, 7))
    agent_poses(want_g, *tables, lat, want_pose)
    ax, ay, ah = want_pose[:, 0], want_pose[:, 1], want_pose[:, 2]
    ego_distances(ex, ey, eh, 4.7, 2.06, ax, ay, ah, world.lengths_m, world.widths_m, want_dist)
    scene_rows(want_pose, v, want_dist, 5.0, want_rows)
    want_gap = reference.ego_gaps(ego_s, d, 4.7, want_pose[:, 3], want_pose[:, 4], want_pose[:, 5], world.lengths_m, route.lane_width_m, None)
    for a, b in ((g, want_g), (pose, want_pose), (dist, want_dist), (rows, want_rows), (gap, want_gap)):
        assert a.tobytes() == b.tobytes()
    min_dist = float(want_dist.min())
    near = reference.priority(None, int(turning), ex, ey, eh, SimpleNamespace(v=v), ax, ay, ah, SimpleNamespace(type_codes=world.type_codes))
    jam = int(((np.abs(ax) <= jh) & (np.abs(ay) <= jh) & (world.type_codes == 0) & (v < 1.0)).sum())
    assert got == (min_dist, *(near if min_dist < 30.0 else (False, False)), jam)


@settings(max_examples=300, deadline=None)
@given(st.floats(0, 1e3), st.sampled_from([2, 4]))
def test_the_kernels_pow_is_the_one_python_floats_use(x, n):
    assert np.float64(_kernel_pow(x, float(n))).tobytes() == np.float64(x**n).tobytes()


def _kernel_pow(x: float, y: float) -> float:
    # libm_pow is callable only from compiled code: call it the way the kernels do
    import numba
    from fixdrive_core.sim import kernels

    global _kernel_pow_jitted
    if "_kernel_pow_jitted" not in globals():
        pow_ = kernels.libm_pow
        _kernel_pow_jitted = numba.njit(lambda a, b: pow_(a, b))
    return _kernel_pow_jitted(x, y)
