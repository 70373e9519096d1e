"""Plain reference formulations of the simulator's numba kernels (``fixdrive_core.sim.kernels``).

Each function computes with numpy arrays what a kernel computes in a loop, literally from
the model's definition (IDM: Treiber, Hennecke & Helbing 2000; MOBIL: Kesting, Treiber &
Helbing 2007; ``docs/simulator.md``); the tests in ``test_sim_scenebuild.py`` and
``test_sim_geometry.py`` hold the kernels to them, bit for bit where the arithmetic is the
same. They read and write an ``AgentState`` the way its methods do; ``path_scan``, ``path_ahead`` and
``static_blocker`` are the planner's path tests, agents ahead and blocking obstacle.
"""

from __future__ import annotations

import math

import numpy as np

from fixdrive_core.sim.agents import (
    _FAR,
    IDM_A_MPS2,
    IDM_B_MPS2,
    IDM_S0_M,
    IDM_T_S,
    LATERAL_SPEED_MPS,
    MOBIL_B_SAFE_MPS2,
    MOBIL_LOOKAHEAD_M,
    MOBIL_PERIOD_STEPS,
    MOBIL_POLITENESS,
    MOBIL_THRESHOLD_MPS2,
    STOP_SIGN_WAIT_S,
    AgentState,
)
from fixdrive_core.sim.kernels import idm_accel, idm_ratio
from fixdrive_core.sim.planner import COLLISION_SAFETY_RANGE_M, STATIC_SPEED_MPS


def leaders(state: AgentState, lane: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``AgentState._leaders`` (the ``leaders`` kernel): gap and speed of the nearest agent ahead in the same lane."""
    n = state.n
    if n < 2:
        return np.full(n, _FAR), np.zeros(n)
    ds = state.s[None, :] - state.s[:, None]
    same = state._same_group & (lane[:, None] == lane[None, :])
    # different movements share only the approach
    shared = state._same_movement | ((state.s[:, None] < state._approach_end[:, None]) & (state.s[None, :] < state._approach_end[None, :] + 5.0))
    gap = ds - 0.5 * (state.length[:, None] + state.length[None, :])
    valid = same & shared & (ds > 0)
    np.fill_diagonal(valid, False)
    gap = np.where(valid, gap, _FAR)
    j = np.argmin(gap, axis=1)
    g = gap[np.arange(n), j]
    return g, np.where(g < _FAR, state.v[j], 0.0)


def accelerations(
    state: AgentState, time_s: float, ego_s: float, ego_gap: np.ndarray, ego_speed: float, colors: dict[str, int], dt_s: float, path_g_m: np.ndarray | None = None
) -> None:
    """``AgentState.accelerations`` (the ``idm_prepare`` and ``idm_step`` kernels): IDM with stop lines as stopped leaders, MOBIL every ``MOBIL_PERIOD_STEPS``."""
    w = state.world
    n = state.n
    if n == 0:
        return
    # scripted: move towards the script's current target speed (the same code as the kernels' path)
    a = state._scripted_accelerations(time_s, ego_s, dt_s)
    if len(state.idm_idx):
        g = w.path_offset_m + np.minimum(state.s, state.path_len) if path_g_m is None else path_g_m
        state._env_now = np.interp(g, w.table_g_m, state._env_table)
        lane = state.effective_lane()
        gap, v_lead = state._leaders(lane)
        use_ego = ego_gap < gap
        gap = np.where(use_ego, ego_gap, gap)
        v_lead = np.where(use_ego, ego_speed, v_lead)
        idx = state.idm_idx
        g, vl = gap[idx], v_lead[idx]
        # stop lines: red/yellow lights and unserved stop signs are virtual stopped leaders
        # Python floats here: the same IEEE arithmetic as numpy's scalars (``**`` is libm's pow
        # in both) without a numpy scalar per operation
        s_l, v_l, len_l = (state.s.tolist(), state.v.tolist(), state.length.tolist()) if state._idm_stop_lines else ((), (), ())
        for k, i, ag in state._idm_stop_lines:
            front = s_l[i] + 0.5 * len_l[i]
            d = ag.stop_line_s_m - front
            if d < -0.5:
                continue
            stop = False
            v_i = v_l[i]
            if ag.light_id is not None and colors.get(ag.light_id, 3) in (1, 2, 0):
                stop = v_i**2 / (2 * max(d, 0.05)) <= 3.0 or v_i < 0.1
            elif ag.stop_sign and not state.sign_served[i]:
                stop = True
                if d < 2.0 and v_i < 0.1:
                    state.stopped_s[i] += dt_s
                    if state.stopped_s[i] >= STOP_SIGN_WAIT_S:
                        state.sign_served[i] = True
                        stop = False
            if stop and d + 0.5 < g[k]:
                g[k] = max(d + 0.5, 0.01)
                vl[k] = 0.0
        q = np.empty(len(idx))
        idm_ratio(state.v, state.v0, state._env_now, idx, q)
        idm_accel(state.v, g, vl, q**4, idx, IDM_S0_M, IDM_T_S, 2 * math.sqrt(IDM_A_MPS2 * IDM_B_MPS2), IDM_A_MPS2, a)
        state._step += 1
        if state._step % MOBIL_PERIOD_STEPS == 0 and state._mobil.any():
            _mobil_step(state, lane, gap, v_lead, ego_gap)
    a[state._static] = 0.0
    state.a = a


def _v0_one(state: AgentState, i: int) -> float:
    return min(float(state.v0[i]), float(state._env_now[i]))


def idm_one(v: float, gap: float, v_lead: float, v0: float) -> float:
    """The IDM acceleration of one vehicle (the scalar of ``idm``; the kernels' ``_idm_one``)."""
    s_star = IDM_S0_M + max(0.0, v * IDM_T_S + v * (v - v_lead) / (2 * math.sqrt(IDM_A_MPS2 * IDM_B_MPS2)))
    acc = IDM_A_MPS2 * (1.0 - (v / max(v0, 0.1)) ** 4 - (s_star / max(gap, 0.1)) ** 2)
    return min(max(acc, -6.0), IDM_A_MPS2)


def idm(v: np.ndarray, gap: np.ndarray, v_lead: np.ndarray, v0: np.ndarray) -> np.ndarray:
    """IDM for arrays of vehicles, clipped to [-6, a_max] m/s² (the ``idm_accel`` kernel)."""
    s_star = IDM_S0_M + np.maximum(0.0, v * IDM_T_S + v * (v - v_lead) / (2 * math.sqrt(IDM_A_MPS2 * IDM_B_MPS2)))
    free = 1.0 - (v / np.maximum(v0, 0.1)) ** 4
    inter = (s_star / np.maximum(gap, 0.1)) ** 2
    acc = IDM_A_MPS2 * (free - inter)
    return np.clip(acc, -6.0, IDM_A_MPS2)


def _mobil_step(state: AgentState, lane: np.ndarray, gap: np.ndarray, v_lead: np.ndarray, ego_gap: np.ndarray) -> None:
    """MOBIL for every IDM vehicle held up by its leader: change lanes when the gain beats the threshold and the new follower brakes less than b_safe."""
    # only a vehicle held up by its leader can gain from a change (MOBIL's incentive term)
    held = state._mobil & state.idm & (gap < MOBIL_LOOKAHEAD_M) & (v_lead < state.v0 - 0.5)
    for i in np.flatnonzero(held):
        if abs(state.lat[i] - state.lat_target[i]) > 0.05:
            continue  # already changing
        a_cur = idm_one(float(state.v[i]), float(gap[i]), float(v_lead[i]), _v0_one(state, i))
        best, best_gain = None, MOBIL_THRESHOLD_MPS2
        for step in (-1, 1):
            new_lane = lane[i] + step
            if not 0 <= new_lane < state._lane_count[i]:
                continue
            same = state._same_group[i] & (lane == new_lane)
            same[i] = False
            ds = state.s - state.s[i]
            half = 0.5 * (state.length + state.length[i])
            ahead = same & (ds > 0)
            behind = same & (ds <= 0)
            if (same & (np.abs(ds) < half + 1.0)).any():
                continue
            g_new = (ds - half)[ahead].min() if ahead.any() else _FAR
            vl_new = state.v[ahead][np.argmin((ds - half)[ahead])] if ahead.any() else 0.0
            a_new = idm_one(float(state.v[i]), float(g_new), float(vl_new), _v0_one(state, i))
            gain = a_new - a_cur
            if behind.any():
                f = np.flatnonzero(behind)[np.argmax(ds[behind])]
                g_f = -ds[f] - half[f]
                a_f_new = idm_one(float(state.v[f]), float(g_f), float(state.v[i]), _v0_one(state, f))
                if a_f_new < -MOBIL_B_SAFE_MPS2:
                    continue
                gain += MOBIL_POLITENESS * (a_f_new - state.a[f])
            if gain > best_gain:
                best, best_gain = step, gain
        if best is not None:
            state.lat_target[i] = state.lat[i] + best * state.lane_width[i]


def integrate(state: AgentState, dt_s: float) -> None:
    """``AgentState.integrate`` (the ``integrate_agents`` kernel): one trapezoidal step, lateral moves at ``LATERAL_SPEED_MPS``."""
    v_new = np.maximum(state.v + state.a * dt_s, 0.0)
    state.s = np.minimum(state.s + 0.5 * (state.v + v_new) * dt_s, state.path_len)
    state.v = np.where(state.s >= state.path_len, 0.0, v_new)
    dlat = np.clip(state.lat_target - state.lat, -LATERAL_SPEED_MPS * dt_s, LATERAL_SPEED_MPS * dt_s)
    state.lat = state.lat + dlat


def ego_gaps(s, d, L, aes, ael, al, lengths, lane_w, agents) -> np.ndarray:
    """``engine._ego_gaps`` (the ``ego_gaps`` kernel): the gap to the ego for each agent it drives ahead of in its lane, else inf."""
    same = (al > 0.7) & (np.abs(ael - d) < 0.5 * lane_w + 0.5) & (aes < s)
    gap = s - aes - 0.5 * (L + lengths)
    return np.where(same, np.maximum(gap, 0.01), math.inf)


def priority(plan, turn, ex, ey, heading, agents, ax, ay, ah, world) -> tuple[bool, bool]:
    """``engine._priority`` (the ``priority_scan`` kernel): LawBreaker's PriorityNPCAhead / PriorityPedsAhead."""
    npc = plan is not None and plan.priority_npc
    ped = plan is not None and plan.priority_ped
    if ax is None:
        return npc, ped
    dx, dy = ax - ex, ay - ey
    c, s_ = math.cos(heading), math.sin(heading)
    lon = dx * c + dy * s_
    latd = -dx * s_ + dy * c
    rng = np.hypot(dx, dy)
    types = world.type_codes
    if turn:
        diff = np.abs(np.remainder(ah - heading + math.pi, 2 * math.pi) - math.pi)
        crossing = (diff > math.pi / 4) & (diff < 3 * math.pi / 4) & (lon > 0) & (rng < 30.0) & (types == 0) & (agents.v > 0.5)
        npc = npc or bool(crossing.any())
        ped = ped or bool(((types == 1) & (rng < 10.0) & (lon > -2.0)).any())
    ahead = (lon > 0) & (np.abs(latd) < 2.0)
    npc = npc or bool((ahead & (types == 0) & (rng < 3.0 + 2.5)).any())
    ped = ped or bool((ahead & (types == 1) & (rng < 3.0 + 2.5)).any())
    return npc, ped


def path_scan(planner, s, d, rate, lat_buffer, agents):
    """The array formulation of ``kernels.path_scan`` (in_path, ahead, beside codes) for ``planner``'s ego."""
    L, W = planner.length_m, planner.width_m
    ds = agents.es - s
    shift = np.clip(planner.d_target - d, -rate * np.maximum(ds, 0.0), rate * np.maximum(ds, 0.0))
    half_w = 0.5 * (W + agents.width)
    aligned = np.abs(agents.align) > 0.7
    in_path = (np.abs(agents.el - (d + shift)) - half_w < lat_buffer) & aligned
    half_l = 0.5 * (L + agents.length)
    ahead = in_path & (ds > -half_l + 0.5)
    gap = np.abs(agents.el - d) - half_w
    near = aligned & (np.abs(ds) < half_l + 2.0) & (gap > 0.0) & (gap < COLLISION_SAFETY_RANGE_M)
    beside = np.where(near, np.where(agents.v < STATIC_SPEED_MPS, 1, 2), 0)
    return in_path, ahead, beside


def path_ahead(s, L, stop_distance, ahead, beside, agents):
    """The planner's step 2 after the path tests in Python floats, the twin of
    ``kernels.path_ahead``'s second half: (nudge code, fences, follow)."""
    beside_l = beside.tolist()
    nudge = (1 if 1 in beside_l else 2) if max(beside_l, default=0) else 0
    fences, follow = [], None
    es_l, len_l, av_l, al_l = agents.es.tolist(), agents.length.tolist(), agents.v.tolist(), agents.align.tolist()
    for j, is_ahead in enumerate(ahead.tolist()):
        if not is_ahead:
            continue
        g = (es_l[j] - s) - 0.5 * (L + len_l[j])
        if av_l[j] < STATIC_SPEED_MPS:
            fences.append((np.float64(es_l[j] - 0.5 * len_l[j] - stop_distance - 0.5 * L), "stop-obstacle"))
        elif al_l[j] < 0:
            x = g - stop_distance
            fences.append((s + (0.0 if 0.0 > x else np.float64(x)), "stop-oncoming"))
        elif follow is None or g < follow[0]:
            follow = (np.float64(g), av_l[j])
    return nudge, fences, follow


def static_blocker(planner, s, params, agents) -> int | None:
    """The array formulation of ``kernels.static_blocker``: the nearest static, aligned agent ahead in the self lane."""
    ds = agents.es - s
    cand = (agents.v < STATIC_SPEED_MPS) & (np.abs(agents.el) - 0.5 * (planner.width_m + agents.width) < params.lat_buffer_m) & (np.abs(agents.align) > 0.7) & (ds > 0)
    if not cand.any():
        return None
    idx = np.flatnonzero(cand)
    return int(idx[np.argmin(ds[idx])])
