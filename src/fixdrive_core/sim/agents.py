"""The other road users: IDM car following with MOBIL lane changes, scripted speeds, static obstacles.

* **IDM** (Treiber, Hennecke & Helbing 2000): ``a = a_max [1 − (v/v0)^4 − (s*/gap)^2]`` with
  ``s* = s0 + v T + v Δv / (2 √(a_max b))``. The leader is the nearest agent ahead on the
  same lane, the ego when it drives in that lane ahead, or a virtual stopped vehicle at the
  agent's stop line when its light is red or yellow (and stopping needs at most 3 m/s²) or
  its stop sign has not been served yet. The desired speed is capped by a precomputed
  curve-speed envelope of the agent's path (2 m/s² centripetal).
* **MOBIL** (Kesting, Treiber & Helbing 2007) on multi-lane straight roads, every 0.5 s:
  change when ``ã_c − a_c + p (ã_n − a_n) > Δa_th`` and the new follower brakes less than
  ``b_safe``.
* **Scripted** agents are Dreamland's TRACKED agents: they follow their path and their
  speed script and react to nothing (the benchmark situations rely on this).
* **Static** agents never move.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from .kernels import idm_prepare, idm_step, integrate_agents, leaders

if TYPE_CHECKING:  # pragma: no cover
    # world.py builds its agent tables in this module's terms (behaviour codes, braking
    # envelopes); this module only reads a built World
    from .world import World

__all__ = ["AgentState", "IDM_T_S", "IDM_S0_M", "IDM_A_MPS2", "IDM_B_MPS2", "BEHAVIOUR_IDM", "BEHAVIOUR_SCRIPTED", "BEHAVIOUR_STATIC"]

# how an agent moves: the codes of AgentStatic.behaviour and World.behaviours
BEHAVIOUR_IDM, BEHAVIOUR_SCRIPTED, BEHAVIOUR_STATIC = 0, 1, 2

IDM_T_S = 1.5
IDM_S0_M = 2.0
IDM_A_MPS2 = 1.5
IDM_B_MPS2 = 2.0
AGENT_CENTRIPETAL_MPS2 = 2.0
MOBIL_POLITENESS = 0.3
MOBIL_THRESHOLD_MPS2 = 0.2
MOBIL_B_SAFE_MPS2 = 4.0
MOBIL_PERIOD_STEPS = 5
MOBIL_LOOKAHEAD_M = 80.0
LATERAL_SPEED_MPS = 1.0
STOP_SIGN_WAIT_S = 1.5
_FAR = 1e9


def _envelope(s: np.ndarray, v_cap: np.ndarray, decel: float) -> np.ndarray:
    """min over s' ≥ s of sqrt(v_cap(s')² + 2·decel·(s' − s)): the highest speed that can still brake for every later cap."""
    out = np.empty_like(v_cap)
    best = math.inf
    for k in range(len(s) - 1, -1, -1):
        if k < len(s) - 1:
            best = math.sqrt(best * best + 2 * decel * (s[k + 1] - s[k])) if math.isfinite(best) else best
        best = min(best, v_cap[k])
        out[k] = best
    return out


class AgentState:
    """Mutable per-run state of all agents as arrays (one entry per agent)."""

    def __init__(self, world: World) -> None:
        self.world = world
        n = world.n_agents
        self.n = n
        self.s = world.start_s_m.copy()
        self.v = world.start_speed_mps.copy()
        self.a = np.zeros(n)
        self.lat = world.start_lat_m.copy()
        self.lat_target = self.lat.copy()
        self.target_v = world.start_speed_mps.copy()
        self.accel_rate = np.full(n, 2.0)
        self.script_pos = [0] * n
        self.sign_served = np.zeros(n, dtype=bool)
        self.stopped_s = np.zeros(n)
        self.behaviour = world.behaviours
        self.idm = self.behaviour == BEHAVIOUR_IDM
        self.scripted = np.flatnonzero(self.behaviour == BEHAVIOUR_SCRIPTED)
        self.idm_idx = np.flatnonzero(self.idm)
        self._scripted_l = self.scripted.tolist()
        self.v0 = np.array([a.desired_speed_mps for a in world.agents]).reshape(n)
        self.length = world.lengths_m
        self.path_len = world.path_length_m
        self.lane_width = np.array([a.route.lane_width_m for a in world.agents]).reshape(n)
        # lane groups: agents that share the longitudinal coordinate of one road direction
        keys = []
        for a in world.agents:
            sc = world.scenario.agents[[x.id for x in world.scenario.agents].index(a.id)].route
            keys.append((sc.arm, sc.opposite, sc.crossing, sc.crossing_m, sc.lane if sc.arm is not None else -1, sc.movement if sc.arm is not None else ""))
        self._group = np.array([hash(k[:4]) for k in keys]).reshape(n)
        self._lane = np.array([k[4] if k[4] >= 0 else world.scenario.agents[i].route.lane for i, k in enumerate(keys)], dtype=float).reshape(n)
        self._movement = [k[5] for k in keys]
        self._approach_end = np.array(
            [(a.stop_line_s_m if a.stop_line_s_m is not None else (a.route.path.length_m if a.arm is None else _approach_end(a))) for a in world.agents]
        ).reshape(n)
        self._same_movement = np.ascontiguousarray(np.array([[m1 == m2 for m2 in self._movement] for m1 in self._movement], dtype=bool).reshape(n, n))
        self._same_group = np.ascontiguousarray(self._group[:, None] == self._group[None, :])
        self._mobil = np.array([a.mobil for a in world.agents], dtype=bool).reshape(n)
        self._lane_count = np.array([int(a.route.lane_count.max()) if len(a.route.lane_count) else 1 for a in world.agents]).reshape(n)
        self._route_lane = np.array([int(a.route.lane_index[0]) for a in world.agents]).reshape(n)
        # curve-speed envelopes along each agent's path (for IDM agents)
        # curve-speed envelopes of all agent paths, on the world's concatenated table
        self._env_table = world.agent_envelope_mps
        self._env_now = np.full(n, np.inf)
        self._static = self.behaviour == BEHAVIOUR_STATIC
        self._lane_width_div = np.maximum(self.lane_width, 1e-6)
        # (position among the IDM agents, agent index, its static data) of the IDM agents with a stop line
        self._idm_stop_lines = [(k, int(i), world.agents[i]) for k, i in enumerate(self.idm_idx) if world.agents[i].stop_line_s_m is not None]
        self._step = 0
        # the kernels' view of the same (``accelerations``): stop lines as arrays, per-tick buffers
        sl = self._idm_stop_lines
        self._sl_pos = np.array([k for k, _, _ in sl], dtype=np.int64)
        self._sl_agent = np.array([i for _, i, _ in sl], dtype=np.int64)
        self._sl_line_s = np.array([ag.stop_line_s_m for _, _, ag in sl], dtype=float)
        self._sl_light = [ag.light_id for _, _, ag in sl]
        self._sl_sign = np.array([bool(ag.stop_sign) for _, _, ag in sl], dtype=np.bool_)
        self._sl_color = np.full(len(sl), -1, dtype=np.int64)
        self._mobil_any = bool(self._mobil.any())
        k = len(self.idm_idx)
        self._lane_now, self._gap, self._v_lead = np.empty(n), np.empty(n), np.empty(n)
        self._env_buf, self._g_idm, self._vl_idm, self._q = np.empty(n), np.empty(k), np.empty(k), np.empty(k)
        self._comfort = 2 * math.sqrt(IDM_A_MPS2 * IDM_B_MPS2)

    # ------------------------------------------------------------------ helpers
    def effective_lane(self) -> np.ndarray:
        # numpy.round with no decimals is numpy.rint (half to even); the divisor is fixed per run
        return self._route_lane + np.rint(self.lat / self._lane_width_div)

    def _leaders(self, lane: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gap (m) and speed of the nearest agent ahead in the same lane, for every agent (numba kernel)."""
        gap, v_lead = np.empty(self.n), np.empty(self.n)
        leaders(self.s, self.v, lane.astype(np.float64), self.length, self._same_group, self._same_movement, self._approach_end, _FAR, gap, v_lead)
        return gap, v_lead

    # ------------------------------------------------------------------ step
    def accelerations(
        self, time_s: float, ego_s: float, ego_gap: np.ndarray, ego_speed: float, colors: dict[str, int], dt_s: float, path_g_m: np.ndarray | None = None
    ) -> None:
        """Set ``self.a`` (and lateral targets) for this tick. ``ego_gap``: gap to the ego per agent, or ``inf``.

        ``path_g_m``: the agents' positions on the world's concatenated path table (m), when the
        caller has them for this tick already (the engine does, for the poses).

        Two kernels (``kernels.idm_prepare``, ``kernels.idm_step``) around numpy's 4th power;
        ``tests/fixdrive_core/sim_reference.py`` holds the array formulation they are tested
        against, bit for bit.
        """
        n = self.n
        if n == 0:
            return
        a = self._scripted_accelerations(time_s, ego_s, dt_s)
        idx = self.idm_idx
        if len(idx):
            w = self.world
            g = w.path_offset_m + np.minimum(self.s, self.path_len) if path_g_m is None else path_g_m
            sl_color = self._sl_color
            for m, light_id in enumerate(self._sl_light):
                if light_id is not None:
                    sl_color[m] = colors.get(light_id, 3)
            lane, gap, v_lead, q = self._lane_now, self._gap, self._v_lead, self._q
            idm_prepare(
                self.s, self.v, self.lat, self._route_lane, self._lane_width_div, g, w.table_g_m, self._env_table, self.length,
                self._same_group, self._same_movement, self._approach_end, _FAR, ego_gap, ego_speed, self.v0, idx,
                self._sl_pos, self._sl_agent, self._sl_line_s, sl_color, self._sl_sign, self.sign_served, self.stopped_s, dt_s,
                STOP_SIGN_WAIT_S, lane, gap, v_lead, self._env_buf, self._g_idm, self._vl_idm, q,
            )
            self._env_now = self._env_buf
            self._step += 1
            idm_step(
                self.v, self._g_idm, self._vl_idm, q**4, idx, IDM_S0_M, IDM_T_S, self._comfort, IDM_A_MPS2, self._static, a,
                self._step % MOBIL_PERIOD_STEPS == 0 and self._mobil_any, self.s, self.length, self.lat, self.lat_target, lane,
                gap, v_lead, self.v0, self._env_now, self.lane_width, self._lane_count, self._same_group, self._mobil, self.idm,
                self.a, MOBIL_LOOKAHEAD_M, MOBIL_THRESHOLD_MPS2, MOBIL_POLITENESS, MOBIL_B_SAFE_MPS2, _FAR,
            )
        else:
            a[self._static] = 0.0
        self.a = a

    def _scripted_accelerations(self, time_s: float, ego_s: float, dt_s: float) -> np.ndarray:
        """A fresh acceleration array with the scripted agents' entries set (the rest 0)."""
        a = np.zeros(self.n)
        if not self._scripted_l:
            return a
        w = self.world
        for i in self._scripted_l:
            steps = w.agents[i].script
            pos = self.script_pos[i]
            while pos < len(steps):
                t_trig, s_trig, v_t, acc = steps[pos]
                if (t_trig is not None and time_s >= t_trig) or (s_trig is not None and ego_s >= s_trig):
                    self.target_v[i] = v_t
                    self.accel_rate[i] = acc
                    pos += 1
                else:
                    break
            self.script_pos[i] = pos
        idx = self.scripted
        dv = self.target_v[idx] - self.v[idx]
        rate = self.accel_rate[idx]
        a[idx] = np.clip(dv / dt_s, -rate, rate)
        # stop at the end of the path
        rem = self.path_len[idx] - self.s[idx]
        need = self.v[idx] ** 2 / (2 * np.maximum(rem, 0.05))
        a[idx] = np.where(rem < self.v[idx] ** 2 / (2 * 3.0) + 1.0, np.minimum(a[idx], -need), a[idx])
        return a

    def integrate(self, dt_s: float) -> None:
        """Move every agent by one step, in place (numba kernel)."""
        integrate_agents(self.s, self.v, self.a, self.lat, self.lat_target, self.path_len, dt_s, LATERAL_SPEED_MPS * dt_s)



def _approach_end(a) -> float:
    inside = a.route.in_junction
    if inside.any():
        return float(a.route.path.s_m[int(np.argmax(inside))])
    return a.route.path.length_m
