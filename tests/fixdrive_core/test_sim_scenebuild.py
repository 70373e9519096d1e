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


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-50, 50), st.floats(-50, 50), st.floats(-7, 7), st.booleans(),
    st.lists(st.tuples(st.floats(-60, 60), st.floats(-60, 60), st.floats(-7, 7), st.floats(0, 15), st.integers(0, 3)), min_size=1, max_size=10),
)
def test_the_priority_kernel_matches_its_array_formulation(ex, ey, heading, turning, agents_data):
    from types import SimpleNamespace

    from fixdrive_core.sim.engine import _priority, _priority_numpy

    ax, ay, ah, v = (np.array(c, dtype=float) for c in list(zip(*agents_data))[:4])
    types = np.array([a[4] for a in agents_data], dtype=np.int64)
    world, agents = SimpleNamespace(type_codes=types), SimpleNamespace(v=v)
    for plan in (None, SimpleNamespace(priority_npc=False, priority_ped=True)):
        assert _priority(plan, int(turning), ex, ey, heading, agents, ax, ay, ah, world) == _priority_numpy(plan, int(turning), ex, ey, heading, agents, ax, ay, ah, world)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from(["straight_60kmh_3lane", "lane_change_left_traffic2", "through_lights_traffic"]))
def test_the_integrate_and_ego_gap_kernels_give_the_same_bits_as_the_arrays(seed, name):
    from fixdrive_core.scenarios import load
    from fixdrive_core.sim.agents import AgentState
    from fixdrive_core.sim.engine import _ego_gaps, _ego_gaps_numpy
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
    plain._integrate_numpy(0.1)
    for got, want in ((fast.s, plain.s), (fast.v, plain.v), (fast.lat, plain.lat)):
        assert got.tobytes() == want.tobytes()
    es, el, al = rng.uniform(-20, 200, n), rng.uniform(-6, 6, n), rng.uniform(-1, 1, n)
    ego_s, d = float(rng.uniform(0, 150)), float(rng.uniform(-2, 2))
    got = _ego_gaps(ego_s, d, 4.7, es, el, al, world.lengths_m, 3.5, fast)
    assert got.tobytes() == _ego_gaps_numpy(ego_s, d, 4.7, es, el, al, world.lengths_m, 3.5, fast).tobytes()


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 12))
def test_the_idm_kernels_give_the_same_bits_as_the_array_formulation(seed, n):
    import math

    from fixdrive_core.sim.agents import IDM_A_MPS2, IDM_B_MPS2, IDM_S0_M, IDM_T_S, AgentState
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
    want = AgentState._idm(v[idx], gap[idx], v_lead[idx], np.minimum(v0[idx], env[idx]))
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
