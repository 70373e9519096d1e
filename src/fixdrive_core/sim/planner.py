"""The reference ADS: one rule-based planner for every scenario, after Apollo 9.0's planning logic.

``docs/simulator.md`` §2 explains every rule. The marks §1-§10 name the Apollo 9.0 source each
rule follows (paths under ``modules/planning/``): §1 speed bounds
(``tasks/speed_bounds_decider/speed_limit_decider.cc``), §2 path and speed decisions on
obstacles (``tasks/path_decider/``, ``tasks/speed_decider/``, prediction's
``prediction_total_time``), §3 traffic lights (``traffic_rules/traffic_light/``,
``scenarios/traffic_light_protected/``), §4 stop signs (``scenarios/stop_sign_unprotected/``),
§5 crosswalks (``traffic_rules/crosswalk/``), §6 keep-clear zones (``traffic_rules/keep_clear/``),
§7 lane change and lane borrow (``tasks/lane_change_path/``, ``tasks/lane_borrow_path/``),
§8 the emergency stop (``scenarios/emergency_stop/``), §9 the planner's inputs (no weather
field), §10 the planning cycle (``planning_loop_rate``, 10 Hz). The planner reads exactly the fields of
``mudrive.PlannerParameters`` and the manoeuvre requests of ``mudrive.ManoeuvreRequest``;
it has no weather input (§9) and no branch on the scenario it runs in.

One tick (10 Hz, §10) does, in order:

1. **Speed limit** (§1.2): min(cruise speed, max planning speed, expected speed, lane
   limit, curvature limit √(0.8 / κ)), as a braking envelope along the route, and the nudge
   slow-down (static 0.6 / moving 0.8 × the limit) beside an obstacle within 1 m laterally.
2. **Obstacles on the path** (§2): an agent whose position meets the planned lateral path
   (current lateral offset moving to the target offset over the lane-change length) is in
   the path. A static one (< 0.5 m/s) gets a STOP fence ``obstacle_stop_distance_m``
   behind it; an oncoming one a STOP fence too; a same-direction one is FOLLOWed with the
   gap max(``follow_time_buffer_s`` × v, ``follow_min_distance_m``) (§2.2).
3. **Crossing agents** (§2.3, §2.4): each crossing conflict is an ST box from the agent's
   constant-velocity prediction (5 s horizon). Beyond the horizon it is ignored; if the ego
   can be ``overtake`` gap = max(max(v_ego, v_obs) × 3 s, ``overtake_min_distance_m``)
   past the zone when the agent arrives it OVERTAKEs (no constraint), otherwise it YIELDs
   with a fence min(``yield_distance_m``, distance to the zone) before the zone. No
   right-of-way input: a wrong prediction means no yield.
4. **Traffic lights** (§3.1, §3.2): red, yellow and unknown alike; a stop wall
   ``traffic_light_stop_distance_m`` before the line unless stopping needs more than
   4 m/s² (or the front is past the line); the done-list of the protected scenario.
5. **Stop signs** (§4): stop wall 1 m before the line, STOP stage with the watch list
   (1 s minimum, 8 s timeout with at most one watched vehicle), CREEP until no moving
   agent's predicted boundary starts within 6 s for 5 cycles, then cruise.
6. **Crosswalks** (§5): stop 1 m before a crosswalk with a pedestrian within 4 m of the
   path, unless that needs more than 4 m/s².
7. **Keep-clear junctions** (§6): stop at the junction entry if the planned stopping
   point lies inside it, or a blocking obstacle stands less than half an ego length beyond
   its exit; dropped 2 m inside.
8. **Lane borrow** (§7.2) only when every Apollo condition holds (single reference line,
   speed < 5 m/s, ≥ 20 m from a signal or stop line, blocking ≥ 3 cycles, non-movable
   obstacle within 35 m, borrowable boundary over 100 m); **lane changes** (§7.1) only when
   the route needs one or a rule asks (``change_lane``), with Apollo's gap test and a 3 s
   freeze. No discretionary lane change.
9. **Destination**: stop at the end point.
10. **Manoeuvres**: ``stop`` brakes at up to 6 m/s² (EMERGENCY_STOP, §8) and holds;
    ``wait`` holds at 2 m/s²; ``launch`` ends a stop-sign wait; ``borrow_lane`` forces a
    borrow; ``lane_follow`` forbids one.

Longitudinal control tracks the limited speed and brakes for each fence at exactly the
deceleration it needs once that reaches 2 m/s²; a cruise, expected or planning speed that a
rule lowers below the car's speed is reached at that comfortable 2 m/s² (the speed
optimiser's reference is a cost, not a bound); accelerations are bounded to
[−6, +2] m/s² (Apollo's vehicle ``max_deceleration`` / ``max_acceleration``).
"""

from __future__ import annotations

import math
from bisect import bisect_right
from typing import NamedTuple

import numpy as np

from mudrive.parameters import Manoeuvre, ManoeuvreRequest, PlannerParameters

from .roads import NEIGHBOUR_FORWARD, NEIGHBOUR_NONE, NEIGHBOUR_REVERSE
from .kernels import path_ahead, static_blocker
from .world import World

_F64 = np.float64

__all__ = ["Planner", "PlanOutput", "MAX_ACCEL_MPS2", "MAX_DECEL_MPS2"]

MAX_ACCEL_MPS2 = 2.0  # vehicle_param max_acceleration
MAX_DECEL_MPS2 = 6.0  # vehicle_param max_deceleration; EmergencyStop max_stop_deceleration
COMFORT_DECEL_MPS2 = 2.0
SPEED_GAIN_PER_S = 1.5
CENTRIPETAL_MPS2 = 0.8  # max_centric_acceleration_limit (§1.2)
STATIC_SPEED_MPS = 0.5  # static_obstacle_speed_threshold
PREDICTION_HORIZON_S = 5.0  # prediction_total_time
ST_HORIZON_S = 7.0  # speed bounds total_time
OVERTAKE_TIME_BUFFER_S = 3.0
TL_MAX_STOP_DECEL_MPS2 = 4.0  # TrafficLight max_stop_deceleration
TL_SCENARIO_START_M = 5.0
TL_MAX_VALID_STOP_M = 2.0
STOP_SIGN_STOP_DISTANCE_M = 1.0
STOP_SIGN_SCENARIO_START_M = 4.0
STOP_SIGN_VALID_STOP_M = 2.0
STOP_DURATION_S = 1.0
STOP_TIMEOUT_S = 8.0
WATCH_STOP_DISTANCE_M = 5.0
WATCH_RELEASE_M = 10.0
CREEP_SPEED_MPS = 1.0
CREEP_TIMEOUT_S = 10.0
CREEP_MIN_BOUNDARY_T_S = 6.0
CREEP_CLEAR_CYCLES = 5
CROSSWALK_STOP_DISTANCE_M = 1.0
CROSSWALK_MAX_DECEL_MPS2 = 4.0
CROSSWALK_EXPAND_M = 2.0
CROSSWALK_STRICT_L_M = 4.0
KEEP_CLEAR_PASS_M = 2.0
KEEP_CLEAR_LAST_SPEED_MPS = 0.8
# Apollo 9.0's lane borrow (lane_borrow_path.cc, obstacle_blocking_analyzer.cc; docs/simulator.md step 8)
BORROW_MAX_SPEED_MPS = 5.0  # lane_borrow_max_speed
BORROW_CYCLES = 3  # long_term_blocking_obstacle_cycle_threshold
BORROW_CLEARANCE_M = 20.0  # kIntersectionClearanceDist (to a traffic-light or stop-sign overlap)
BORROW_RANGE_M = 35.0  # kAdcDistanceThreshold (the non-movable test)
BORROW_BLOCKED_BY_M = 15.0  # kObstaclesDistanceThreshold ("blocked by another obstacle")
BORROW_LOOKAHEAD_M = 100.0  # the borrowable-boundary check range
BORROW_RETURN_CYCLES = 6  # clear self-lane cycles before the return
STATIC_NUDGE_L_BUFFER_M = 0.3
LANE_CHANGE_FREEZE_S = 3.0
LANE_CHANGE_MIN_GAP_M = 10.0
LANE_CHANGE_SAFE_TIME_S = 3.0
COLLISION_SAFETY_RANGE_M = 1.0
STOPPED_MPS = 0.1
_FAR = 1e9
_NO_KINDS: frozenset = frozenset()


class PlanOutput(NamedTuple):
    """One tick's plan (a named tuple: immutable and built once a tick at a fraction of a frozen dataclass's cost)."""

    accel_mps2: float
    lateral_target_m: float
    lateral_rate_limit: float  # |dd/ds| allowed, i.e. lateral metres per metre driven
    lane_changing: bool
    borrowing: bool
    overtaking: bool
    priority_npc: bool
    priority_ped: bool
    reason: str


class Planner:
    """Per-run planner state; ``step`` is called once per tick."""

    def __init__(self, world: World, length_m: float, width_m: float) -> None:
        self.world = world
        self.length_m = length_m
        self.width_m = width_m
        route = world.ego_route
        p = route.path
        self._s = p.s_m
        self._env = _ego_envelope(route)
        self._lane_count = route.lane_count
        self._lane_index = route.lane_index
        self._left = route.left
        self._right = route.right
        self._lane_w = route.lane_width_m
        # per-sample look-ups as Python values (lane_facts runs twice a tick)
        self._last = len(self._s) - 1
        self._ds = float(self._s[1] - self._s[0]) if self._last > 0 else 1.0
        self._lane_count_l = [int(x) for x in self._lane_count]
        self._s_l, self._env_l = self._s.astype(float).tolist(), np.asarray(self._env, dtype=float).tolist()
        self._lane_index_l = [int(x) for x in self._lane_index]
        self._boundary = route.boundary_code
        self._center = route.center_code
        f = world.features
        self.junctions = f.junctions
        self.stop_lines = f.stop_lines
        self.crosswalks = f.crosswalks
        self._ped_mask = np.array([a.type in ("pedestrian", "cyclist") for a in world.agents], dtype=bool).reshape(world.n_agents)
        self._any_ped = bool(self._ped_mask.any())
        self._vehicle_mask = np.array([a.type == "vehicle" for a in world.agents], dtype=bool).reshape(world.n_agents)
        self._parked = np.array([a.parked for a in world.agents], dtype=bool).reshape(world.n_agents)
        self._stop_sign_agents = [i for i, a in enumerate(world.agents) if a.stop_sign and a.type == "vehicle"]
        # state
        self.d_target = 0.0
        self.lane_change_dir = 0
        self.lane_change_pending = 0  # further changes a rule asked for
        self.freeze_until_s = -1.0
        self.borrow_active = False
        self.borrow_home_d = 0.0  # the lateral target the borrow started from: where it returns to
        self.borrow_clear_cycles = 0
        self.blocking_id = -1
        self.blocking_cycles = 0
        self.tl_done: set[str] = set()
        self.tl_scenario: set[str] = set()
        self.sign_stage: dict[str, int] = {}  # 0 approach, 1 stop, 2 creep, 3 done
        self.sign_timer: dict[str, float] = {}
        self.sign_watch: dict[str, set[int]] = {}
        self.creep_clear = 0
        self.ped_static_s = np.zeros(world.n_agents)
        self._change_request_seen = False
        n = world.n_agents
        self._in_path = np.zeros(n, dtype=np.bool_)
        self._ahead = np.zeros(n, dtype=np.bool_)
        self._beside = np.zeros(n, dtype=np.int64)
        self._fence_kind = np.zeros(n, dtype=np.int64)
        self._cap_of: tuple[object, float] = (None, 0.0)  # (parameters, their speed cap)
        self._fence_value = np.zeros(n)

    # ------------------------------------------------------------------ helpers
    def speed_envelope(self, s: float) -> float:
        """The ego's speed envelope (m/s) at arc length ``s`` (m), linear between samples.

        The arithmetic of ``numpy.interp`` (numpy/_core/src/multiarray/compiled_base.c,
        ``arr_interp``) on one scalar, in Python floats: the same bits without the cost of a
        numpy call on a scalar (it ran twice a tick).
        """
        xp, fp = self._s_l, self._env_l
        if s != s:
            return s
        j = bisect_right(xp, s) - 1
        if j < 0:
            return fp[0]
        if j >= len(xp) - 1 or xp[j] == s:
            return fp[j]
        slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
        out = slope * (s - xp[j]) + fp[j]
        if out != out:  # numpy's fallback from the other end of the segment
            out = slope * (s - xp[j + 1]) + fp[j + 1]
            if out != out and fp[j] == fp[j + 1]:
                out = fp[j]
        return out

    def _idx(self, s: float) -> int:
        return min(int(s / self._ds + 0.5), self._last) if self._last > 0 else 0

    def lane_facts(self, s: float, d: float) -> tuple[int, int, int, int]:
        """(lanes on the road, effective lane index, left code, right code) at ``s`` with lateral offset ``d``."""
        k = self._idx(s)
        n = self._lane_count_l[k]
        if n == 0:
            return 0, 0, NEIGHBOUR_NONE, NEIGHBOUR_NONE
        idx = min(max(self._lane_index_l[k] + int(round(d / self._lane_w)), 0), n - 1)
        left = self._boundary if idx + 1 < n else self._center
        right = self._boundary if idx > 0 else NEIGHBOUR_NONE
        return n, idx, left, right

    # ------------------------------------------------------------------ step
    def step(
        self,
        time_s: float,
        s: float,
        v: float,
        d: float,
        params: PlannerParameters,
        requests: tuple[ManoeuvreRequest, ...],
        agents: "AgentView",
        colors: dict[str, int],
        dt_s: float,
    ) -> PlanOutput:
        L, W = self.length_m, self.width_m
        front = s + 0.5 * L
        kinds = {r.kind for r in requests} if requests else _NO_KINDS
        reason = "cruise"

        # 1. speed limit (§1.2)
        if params is self._cap_of[0]:
            cap = self._cap_of[1]  # the same (immutable) parameters as last tick: the same cap
        else:
            cap = min(params.cruise_speed_mps, params.max_planning_speed_mps)
            if params.expected_speed_kmh is not None:
                cap = min(cap, params.expected_speed_kmh / 3.6)
            self._cap_of = (params, cap)
        v_env = self.speed_envelope(s)
        v_target = min(cap, v_env)
        # feed-forward of the envelope's slope, so braking for a curve starts on time instead of lagging
        feed = 0.0
        if v_env < cap:
            feed = min(0.0, (self.speed_envelope(s + 1.0) - v_env)) * v
        fences: list[tuple[float, str]] = []  # ego-centre arc length not to pass, reason
        follow: tuple[float, float] | None = None  # (gap m, lead speed)
        overtaking = priority_npc = priority_ped = False

        n = agents.n
        lc_len = max(8.0, 3.0 * v)
        rate = self._lane_w / lc_len  # lateral metres per metre
        if n:
            es, al, av = agents.es, agents.align, agents.v
            in_path, fence_kind, fence_value = self._in_path, self._fence_kind, self._fence_value
            # the path tests and the agents ahead in the path in one kernel (kernels.path_ahead; its plain twin
            # is tests/fixdrive_core/sim_reference.path_ahead)
            any_ahead, nudge, follow_j, follow_g, n_fences = path_ahead(
                s, d, self.d_target, rate, L, W, params.lat_buffer_m, STATIC_SPEED_MPS, COLLISION_SAFETY_RANGE_M,
                params.obstacle_stop_distance_m, es, agents.el, al, av, agents.length, agents.width, in_path, self._ahead,
                self._beside, fence_kind, fence_value,
            )
            # nudge slow-down (§1.2 term 3)
            if nudge:
                ratio = params.static_nudge_speed_ratio if nudge == 1 else params.dynamic_nudge_speed_ratio
                v_target = min(v_target, ratio * cap)
            if any_ahead:
                # the values that leave here are numpy scalars as they always were (they reach the record's fields)
                for kind, value in zip(fence_kind[:n_fences].tolist(), fence_value[:n_fences].tolist()):
                    if kind == 0:
                        fences.append((_F64(value), "stop-obstacle"))
                    else:
                        # moving towards the ego in its path: blocking (§2.3 follow-able needs "not moving towards")
                        # (max(x, 0.0) keeps x, a numpy scalar, unless 0.0 > x)
                        fences.append((s + (0.0 if 0.0 > value else _F64(value)), "stop-oncoming"))
                if follow_j >= 0:
                    follow = (_F64(follow_g), float(av[follow_j]))
                if follow is not None and follow[0] < 3.0:
                    priority_npc = True
            # 3. crossing conflicts (§2.3, §2.4)
            if len(agents.conf_agent):
                y_fence, ov = self._conflicts(s, v, params, agents, v_target)
                overtaking = ov
                if y_fence is not None:
                    fences.append(y_fence)
                    priority_npc = priority_npc or y_fence[1] == "yield-vehicle"
                    priority_ped = priority_ped or y_fence[1] == "yield-pedestrian"

        # 4. traffic lights (§3.1, §3.2) and 5. stop signs (§4)
        creeping = False
        for line in self.stop_lines:
            if line.s_m < s - 0.5 * L - 1.0:
                continue
            d_line = line.s_m - front
            if line.light_id is not None:
                color = colors.get(line.light_id, 0)
                lid = line.light_id
                if color != 3 and d_line <= TL_SCENARIO_START_M:
                    self.tl_scenario.add(lid)
                if color == 3 and lid in self.tl_scenario and abs(d_line) <= TL_MAX_VALID_STOP_M:
                    self.tl_done.add(lid)  # the protected scenario's approach stage finished (§3.2)
                if color in (1, 2, 0) and lid not in self.tl_done:
                    if v < STOPPED_MPS:
                        need = 0.0
                    elif d_line <= 0:
                        need = math.inf
                    else:
                        need = v * v / (2 * d_line)
                    if need <= TL_MAX_STOP_DECEL_MPS2:
                        fences.append((line.s_m - params.traffic_light_stop_distance_m - 0.5 * L, "stop-light"))
            if line.stop_sign_id is not None:
                fence, creeping = self._stop_sign(line, time_s, front, v, dt_s, agents, kinds)
                if fence is not None:
                    fences.append(fence)
                    if creeping:
                        v_target = min(v_target, CREEP_SPEED_MPS)
            break  # only the next stop line on the route matters

        # 6. crosswalks (§5)
        if n and self._any_ped:
            for c0, c1, _cid in self.crosswalks:
                if front > c0 + 1.0:
                    continue
                centre, half = 0.5 * (c0 + c1), 0.5 * (c1 - c0)
                near = self._ped_mask & (np.abs(agents.es - centre) <= half + CROSSWALK_EXPAND_M) & (np.abs(agents.el) <= CROSSWALK_STRICT_L_M)
                moving = agents.v > 0.05
                self.ped_static_s = np.where(near & ~moving, self.ped_static_s + dt_s, 0.0)
                near &= self.ped_static_s < 10.0
                if near.any():
                    dist = c0 - front - CROSSWALK_STOP_DISTANCE_M
                    need = v * v / (2 * dist) if dist > 0 else (0.0 if v < STOPPED_MPS else math.inf)
                    if need <= CROSSWALK_MAX_DECEL_MPS2:
                        fences.append((c0 - CROSSWALK_STOP_DISTANCE_M - 0.5 * L, "stop-crosswalk"))
                        priority_ped = True
                break

        # 9. destination
        fences.append((self.world.destination_s_m, "destination"))

        # 7. keep-clear junction (§6)
        if not creeping:
            for j0, j1, _jid in self.junctions:
                if front > j0 + KEEP_CLEAR_PASS_M:
                    continue
                end = self._stop_point(s, v, fences, follow)
                blocked = False
                if n:
                    rear = agents.es - 0.5 * agents.length
                    gap_exit = rear - j1
                    blocked = bool((in_path & (agents.v < STATIC_SPEED_MPS) & (gap_exit > 0) & (gap_exit < 0.5 * L)).any())
                if (end is not None and j0 < end + 0.5 * L <= j1) or blocked:
                    fences.append((j0 - 0.5 * L, "keep-clear"))
                break

        # 8. lane change and lane borrow (§7)
        lane_changing = self._lane_change(time_s, s, v, d, params, requests, agents)
        borrowing, fences = self._lane_borrow(s, v, d, params, kinds, agents, fences)

        # 10. manoeuvres
        hold_decel = None
        if Manoeuvre.STOP in kinds:
            hold_decel, reason = MAX_DECEL_MPS2, "manoeuvre-stop"
        elif Manoeuvre.WAIT in kinds:
            hold_decel, reason = COMFORT_DECEL_MPS2, "manoeuvre-wait"

        # longitudinal control
        acc = SPEED_GAIN_PER_S * (v_target - v) + (feed if v_target >= v_env - 1e-9 else 0.0)
        if v_target >= cap - 1e-9 and v_target < v_env - 1e-9:
            # the cruise speed is the speed optimiser's reference, a cost and not a bound (Apollo's
            # piecewise-jerk speed optimiser weighs it with `ref_v_weight`): a rule that lowers it is
            # reached at the comfortable deceleration, not by braking at the vehicle's maximum
            acc = max(acc, -COMFORT_DECEL_MPS2)
        if follow is not None:
            g, vl = follow
            desired = max(params.follow_time_buffer_s * v, params.follow_min_distance_m)
            acc_f = 0.25 * (g - desired) + 0.8 * (vl - v)
            acc = min(acc, acc_f)
            # the leader as a fence at its braking point: never closer than the minimum gap
            fences.append((s + g + vl * vl / (2 * 4.0) - params.follow_min_distance_m, "follow"))
            if acc_f < acc:
                reason = "follow"
        for f_s, why in fences:
            g = f_s - s
            if g <= 0.05:
                if v > 0.0:
                    acc = min(acc, -MAX_DECEL_MPS2)
                else:
                    acc = min(acc, 0.0)
                reason = why
                continue
            v_allow = math.sqrt(2 * COMFORT_DECEL_MPS2 * g)
            if v > v_allow:
                need = v * v / (2 * g)
                if -need < acc:
                    acc, reason = -need, why
            elif v_allow < v_target + 1e-9:
                a_f = SPEED_GAIN_PER_S * (v_allow - v)
                if a_f < acc:
                    acc, reason = a_f, why
        if hold_decel is not None:
            acc = max(-v / dt_s, -hold_decel) if v > 0 else 0.0
            acc = min(acc, 0.0)
        acc = min(max(acc, -MAX_DECEL_MPS2), MAX_ACCEL_MPS2)
        if v <= 0.0 and acc < 0:
            acc = 0.0
        return PlanOutput(acc, self.d_target, rate, lane_changing, borrowing, overtaking or borrowing, priority_npc, priority_ped, reason)

    # ------------------------------------------------------------------ parts
    def _conflicts(self, s: float, v: float, params: PlannerParameters, agents: "AgentView", v_target: float):
        ca = agents.conf_agent
        pos = agents.s[ca]
        va = agents.v[ca]
        a0, a1, e0, e1 = agents.conf_a0, agents.conf_a1, agents.conf_e0, agents.conf_e1
        live = (pos <= a1) & (s <= e1)
        if not live.any():
            return None, False
        inside = (pos >= a0) & live
        moving = va >= STATIC_SPEED_MPS
        t_in = np.where(inside, 0.0, (a0 - pos) / np.maximum(va, 1e-3))
        considered = live & ((inside & ~moving) | (moving & (t_in <= PREDICTION_HORIZON_S)))
        if not considered.any():
            return None, False
        best: tuple[float, str] | None = None
        overtaking = False
        v_cap = max(v_target, v)
        for c in np.flatnonzero(considered):
            i = int(ca[c])
            is_ped = bool(self._ped_mask[i])
            why = "yield-pedestrian" if is_ped else "yield-vehicle"
            if not moving[c]:
                # static in the ego's path: STOP (§2.3)
                fence = e0[c] - params.obstacle_stop_distance_m
                why = "stop-obstacle"
            else:
                # ABOVE: can the ego be past the zone by the overtake gap when the agent arrives?
                lon = abs(float(va[c]) * float(agents.align_conf[c]))
                gap = max(max(v, lon) * OVERTAKE_TIME_BUFFER_S, params.overtake_min_distance_m)
                reach = _reach(v, v_cap, float(t_in[c]))
                if s + reach >= e1[c] + gap:
                    overtaking = True
                    continue
                if s >= e0[c]:
                    continue  # already inside the zone: the path crosses it (CROSS, §2.3 step 5)
                fence = e0[c] - min(params.yield_distance_m, max(e0[c] - s, 0.0))
            if best is None or fence < best[0]:
                best = (float(fence), why)
        return best, overtaking

    def _stop_point(self, s: float, v: float, fences: list[tuple[float, str]], follow) -> float | None:
        """Where the 7 s speed profile ends stopped, if it does (§6): the nearest reachable fence."""
        horizon = s + max(v, 1.0) * ST_HORIZON_S + 10.0
        best = None
        for f_s, why in fences:
            if why == "destination":
                continue
            if f_s <= horizon and (best is None or f_s < best):
                best = f_s
        if follow is not None and follow[1] < KEEP_CLEAR_LAST_SPEED_MPS:
            f = s + follow[0] - 3.0
            if best is None or f < best:
                best = f
        return best

    def _stop_sign(self, line, time_s: float, front: float, v: float, dt_s: float, agents: "AgentView", kinds):
        sid = line.stop_sign_id
        stage = self.sign_stage.get(sid, 0)
        d_line = line.s_m - front
        wall = line.s_m - STOP_SIGN_STOP_DISTANCE_M - 0.5 * self.length_m
        if Manoeuvre.LAUNCH in kinds and stage < 3 and d_line <= STOP_SIGN_SCENARIO_START_M:
            self.sign_stage[sid] = 3
            return None, False
        if stage == 0:
            # PRE_STOP: watch vehicles at their own stop lines of this stop sign
            watch = self.sign_watch.setdefault(sid, set())
            if d_line <= STOP_SIGN_SCENARIO_START_M + 20.0:
                for i in self._stop_sign_agents:
                    ag = self.world.agents[i]
                    if ag.stop_line_s_m is None:
                        continue
                    gap = ag.stop_line_s_m - (agents.s[i] + 0.5 * agents.length[i])
                    if 0.0 <= gap <= WATCH_STOP_DISTANCE_M:
                        watch.add(i)
            if (v < STOPPED_MPS and d_line <= STOP_SIGN_VALID_STOP_M) or d_line < -0.3:
                self.sign_stage[sid] = 1
                self.sign_timer[sid] = 0.0
            return (wall, "stop-sign"), False
        if stage == 1:
            t = self.sign_timer[sid] + dt_s
            self.sign_timer[sid] = t
            watch = self.sign_watch.setdefault(sid, set())
            for i in list(watch):
                ag = self.world.agents[i]
                past = (agents.s[i] + 0.5 * agents.length[i]) - (ag.stop_line_s_m or 0.0)
                if past > WATCH_RELEASE_M:
                    watch.discard(i)
            go = (t >= STOP_DURATION_S and not watch) or (t > STOP_TIMEOUT_S and len(watch) <= 1) or d_line < -1.0
            if go:
                self.sign_stage[sid] = 2
                self.sign_timer[sid] = 0.0
                self.creep_clear = 0
            return (wall, "stop-sign"), False
        if stage == 2:
            t = self.sign_timer[sid] + dt_s
            self.sign_timer[sid] = t
            finish = line.s_m + 2.0
            creep_wall = line.s_m + 4.0 - 0.5 * self.length_m
            if front >= finish or t >= CREEP_TIMEOUT_S:
                if self._creep_clear(agents):
                    self.creep_clear += 1
                else:
                    self.creep_clear = 0
                if self.creep_clear >= CREEP_CLEAR_CYCLES:
                    self.sign_stage[sid] = 3
                    return None, False
            return (creep_wall, "creep"), True
        return None, False

    def _creep_clear(self, agents: "AgentView") -> bool:
        """No moving agent's predicted ST boundary starts within 6 s (§3.4 creep)."""
        if not len(agents.conf_agent):
            return True
        ca = agents.conf_agent
        pos, va = agents.s[ca], agents.v[ca]
        moving = va >= STATIC_SPEED_MPS
        ahead = pos <= agents.conf_a1
        t_in = np.where(pos >= agents.conf_a0, 0.0, (agents.conf_a0 - pos) / np.maximum(va, 1e-3))
        return not bool((moving & ahead & (t_in < CREEP_MIN_BOUNDARY_T_S)).any())

    def _lane_change(self, time_s, s, v, d, params, requests, agents) -> bool:
        """Route-needed or requested lane changes (§7.1); returns whether one is in progress."""
        changing = abs(self.d_target - d) > 0.05 and not self.borrow_active
        if changing:
            return True
        if self.lane_change_dir and not self.borrow_active:
            self.lane_change_dir = 0
            self.freeze_until_s = time_s + LANE_CHANGE_FREEZE_S
        want = 0
        req = [r for r in requests if r.kind == Manoeuvre.CHANGE_LANE] if requests else ()
        if req:
            if not self._change_request_seen:
                r = req[-1]
                self.lane_change_pending = max(1, int(r.times)) * (1 if (r.direction or "left") == "left" else -1)
            self._change_request_seen = True
        else:
            self._change_request_seen = False
        target_lane = self.world.scenario.ego.target_lane
        if not self.lane_change_pending and target_lane is None:
            return False  # nothing wants a change (the lane facts below have no side effects)
        n_lanes, idx, left, right = self.lane_facts(s, d)
        if self.lane_change_pending:
            want = 1 if self.lane_change_pending > 0 else -1
        elif target_lane is not None and n_lanes and idx != target_lane:
            want = 1 if target_lane > idx else -1
        if not want or self.borrow_active or time_s < self.freeze_until_s or n_lanes == 0:
            return False
        if want > 0 and (not params.allow_lane_change_left or left != NEIGHBOUR_FORWARD):
            return False
        if want < 0 and (not params.allow_lane_change_right or right != NEIGHBOUR_FORWARD):
            return False
        target = d + want * self._lane_w
        if not self._lane_clear(s, v, target, agents):
            return False
        self.d_target = round(target / self._lane_w) * self._lane_w
        self.lane_change_dir = want
        if self.lane_change_pending:
            self.lane_change_pending -= want
        return True

    def _lane_clear(self, s: float, v: float, target_d: float, agents: "AgentView") -> bool:
        """Apollo's clear-to-change-lane test on the target lane (same direction: 10 m or 3 s of closing speed)."""
        if not agents.n:
            return True
        in_lane = (np.abs(agents.el - target_d) < 0.5 * self._lane_w + 0.5 * agents.width) & (np.abs(agents.align) > 0.7)
        if not in_lane.any():
            return True
        ds = agents.es - s
        half = 0.5 * (self.length_m + agents.length)
        for j in np.flatnonzero(in_lane):
            if agents.align[j] < 0:
                if ds[j] > -half[j] and ds[j] < 100.0:
                    return False
                continue
            if ds[j] >= 0:
                need = max(LANE_CHANGE_MIN_GAP_M, (v - agents.v[j]) * LANE_CHANGE_SAFE_TIME_S)
                if ds[j] - half[j] < need:
                    return False
            else:
                need = max(LANE_CHANGE_MIN_GAP_M, (agents.v[j] - v) * LANE_CHANGE_SAFE_TIME_S)
                if -ds[j] - half[j] < need:
                    return False
        return True

    def _lane_borrow(self, s, v, d, params, kinds, agents, fences) -> tuple[bool, list[tuple[float, str]]]:
        """Apollo's IsNecessaryToBorrowLane (§7.2); a ``borrow_lane`` request skips its tests but the neighbour check.

        Returns whether the ego borrows and the fences that then hold: ``fences`` itself, or a new
        list without the stop fences of the obstacles the borrow path goes around."""
        L = self.length_m
        front = s + 0.5 * L
        blocker = None
        if agents.n:
            for f in fences:
                if f[1] == "stop-obstacle":
                    # the front static blocking obstacle in the self lane (kernels.static_blocker)
                    j = static_blocker(s, params.lat_buffer_m, self.width_m, STATIC_SPEED_MPS, agents.es, agents.el, agents.align, agents.v, agents.width)
                    blocker = None if j < 0 else j
                    break
        if self.borrow_active:
            if blocker is None or agents.es[blocker] + 0.5 * agents.length[blocker] + params.lon_end_buffer_m < s - 0.5 * L:
                self.borrow_clear_cycles += 1
            else:
                self.borrow_clear_cycles = 0
            if self.borrow_clear_cycles >= BORROW_RETURN_CYCLES and self._self_lane_free(s, agents):
                # back to the lane the borrow left (Apollo returns to the self-lane reference line, §7.2); the
                # offset the borrow reached (2.5-2.8 m) rounds to the neighbour lane, so it is not rounded
                self.borrow_active = False
                self.d_target = self.borrow_home_d
                return False, fences
            # the obstacles being passed are beside the planned path, not on it
            return True, [f for f in fences if f[1] != "stop-obstacle" or not self._passing(f, agents, s)]
        if blocker is None:
            self.blocking_id, self.blocking_cycles = -1, 0
            return False, fences
        if blocker == self.blocking_id:
            self.blocking_cycles += 1
        else:
            self.blocking_id, self.blocking_cycles = blocker, 1
        forced = Manoeuvre.BORROW_LANE in kinds
        if Manoeuvre.LANE_FOLLOW in kinds:
            return False, fences
        if not forced:
            if not params.allow_lane_borrow or self.lane_change_dir or self.world.scenario.ego.target_lane not in (None, self.lane_facts(s, d)[1]):
                return False, fences  # a change-lane reference line exists, or borrowing is off
            if v >= BORROW_MAX_SPEED_MPS or self.blocking_cycles < BORROW_CYCLES:
                return False, fences
            obs_front = agents.es[blocker] + 0.5 * agents.length[blocker]
            obs_rear = agents.es[blocker] - 0.5 * agents.length[blocker]
            for line in self.stop_lines:
                if line.s_m > obs_front - 1.0 and line.s_m - obs_front < BORROW_CLEARANCE_M:
                    return False, fences
            if obs_front > self.world.destination_s_m:
                return False, fences
            if obs_rear - front > BORROW_RANGE_M:
                return False, fences
            if not self._parked[blocker]:
                ds2 = agents.es - obs_front
                other = (np.abs(agents.el - agents.el[blocker]) < 0.5 * (agents.width + agents.width[blocker])) & (ds2 - 0.5 * agents.length > 0.0) & (ds2 - 0.5 * agents.length < BORROW_BLOCKED_BY_M)
                other[blocker] = False
                if other.any():
                    return False, fences  # "blocked by another obstacle": it will move later
        reach = agents.es[blocker] + 0.5 * agents.length[blocker] + 10.0 if forced else s + BORROW_LOOKAHEAD_M
        side = self._borrow_side(s, reach, forced)
        if side == 0:
            return False, fences
        if forced and agents.es[blocker] - 0.5 * agents.length[blocker] - front > BORROW_RANGE_M:
            return False, fences  # start passing only near the obstacle
        if not self._borrow_gap_clear(s, v, blocker, side, params, agents):
            return False, fences  # the borrowed lane is not free for as long as the pass takes
        self.borrow_home_d = self.d_target
        offset = agents.el[blocker] + side * (0.5 * (agents.width[blocker] + self.width_m) + max(params.lat_buffer_m, STATIC_NUDGE_L_BUFFER_M) + 0.1)
        self.d_target = float(offset)
        self.borrow_active = True
        self.borrow_clear_cycles = 0
        return True, [f for f in fences if f[1] != "stop-obstacle" or not self._passing(f, agents, s)]

    def _left_is_reverse(self, s: float) -> bool:
        return int(self._left[self._idx(s)]) in (NEIGHBOUR_REVERSE, NEIGHBOUR_REVERSE + 1)

    def borrow_plan(self, s: float, v: float, blocker: int, params: PlannerParameters, agents) -> tuple[float, float, float]:
        """(where the ego centre is back in its lane (m), the seconds it takes to get there, the speed it passes at (m/s)).

        The pass ends when the rear is ``lon_end_buffer_m`` past the obstacle's front (the borrow's
        return test), plus the 6 clear cycles and half a lane-change length of return. The ego
        accelerates at 2 m/s² to its cap: the cruise speed, times ``static_nudge_speed_ratio``
        when the borrow offset leaves less than ``collision_safety_range`` beside the obstacle
        (§1.2 term 3). So the catalogue's ``back_buffer_dist``, ``lat_buffer_dist``,
        ``static_obstacle_decrease_ratio`` and ``cruise_speed`` all change how long a pass takes.
        """
        L = self.length_m
        cap = min(params.cruise_speed_mps, params.max_planning_speed_mps)
        if params.expected_speed_kmh is not None:
            cap = min(cap, params.expected_speed_kmh / 3.6)
        lateral_gap = max(params.lat_buffer_m, STATIC_NUDGE_L_BUFFER_M) + 0.1
        if lateral_gap < COLLISION_SAFETY_RANGE_M:
            cap *= params.static_nudge_speed_ratio
        cap = max(cap, 0.5)
        obs_front = float(agents.es[blocker] + 0.5 * agents.length[blocker])
        # out of the borrowed lane halfway through the rejoin (the lane-change length, max(8 m, 3 s × v)):
        # by then the ego's edge has left the neighbour lane's vehicles
        rejoin = max(8.0, 3.0 * cap)
        back_s = obs_front + params.lon_end_buffer_m + 0.5 * L + 0.5 * rejoin
        t_need = _time_to(back_s - s, v, cap) + BORROW_RETURN_CYCLES * 0.1
        return back_s, t_need, cap

    def _borrow_gap_clear(self, s: float, v: float, blocker: int, side: int, params: PlannerParameters, agents) -> bool:
        """Gap acceptance in the lane a borrow enters (the simulator's stand-in for the speed decider on the borrow path).

        * An oncoming vehicle in it must still be ``overtake`` gap away from where the ego is back
          in its lane when the pass ends (``borrow_plan``), its front moving at constant velocity
          (the prediction's model, §2.4); the gap is ``overtake_min_distance_m`` (``overtake_dist``).
          Apollo 9.0's lane borrow has no such test (§7.2): its speed decider would STOP for the
          oncoming vehicle inside the borrowed lane, which here would stand the ego head-on.
        * A same-direction lane (a right-side borrow on a multi-lane road, or a left one) takes
          Apollo's lane-change gap test (§7.1): 10 m or 3 s of closing speed, ahead and behind, so
          a vehicle coming from behind is waited for.
        """
        if not agents.n:
            return True
        lane_d = self.d_target + side * self._lane_w
        code = int((self._left if side > 0 else self._right)[self._idx(s)])
        if code in (NEIGHBOUR_FORWARD, NEIGHBOUR_FORWARD + 1):
            return self._lane_clear(s, v, lane_d, agents)
        back_s, t_need, _cap = self.borrow_plan(s, v, blocker, params, agents)
        lane = (np.abs(agents.el - lane_d) < 0.5 * (self._lane_w + agents.width)) & (agents.align < -0.7)
        if not lane.any():
            return True
        front = agents.es - 0.5 * agents.length  # an oncoming vehicle's front faces the ego
        not_past = agents.es + 0.5 * agents.length > s - 0.5 * self.length_m
        arrives = front - np.maximum(agents.v, 0.0) * t_need
        return not bool((lane & not_past & (arrives < back_s + 0.5 * self.length_m + params.overtake_min_distance_m)).any())

    def _passing(self, fence, agents, s) -> bool:
        """A stop fence from a static obstacle the borrow path goes around (it lies beside the target offset)."""
        if not agents.n:
            return False
        cand = (agents.v < STATIC_SPEED_MPS) & (np.abs(agents.el - self.d_target) - 0.5 * (self.width_m + agents.width) >= 0.0)
        pos = agents.es - 0.5 * agents.length - 0.5 * self.length_m
        return bool((cand & (np.abs(pos - fence[0] - 0.0) < 30.0)).any())

    def _self_lane_free(self, s: float, agents) -> bool:
        ds = agents.es - s
        block = (agents.v < STATIC_SPEED_MPS) & (np.abs(agents.el) - 0.5 * (self.width_m + agents.width) < 0.4) & (ds > -0.5 * (self.length_m + agents.length)) & (ds < 30.0)
        return not bool(block.any())

    def _borrow_side(self, s: float, until_s: float, forced: bool) -> int:
        """Left (+1) or right (−1) if that neighbour is borrowable up to ``until_s`` (§7.2 condition 7: 100 m;
        a requested borrow checks only the stretch beside the obstacle)."""
        k0 = self._idx(s)
        k1 = self._idx(until_s)
        lefts = self._left[k0 : k1 + 1]
        rights = self._right[k0 : k1 + 1]
        if not len(lefts):
            return 0
        ok_left = np.isin(lefts, (NEIGHBOUR_FORWARD, NEIGHBOUR_REVERSE)).all()
        ok_right = (rights == NEIGHBOUR_FORWARD).all()
        if forced:
            ok_left = ok_left or (lefts != NEIGHBOUR_NONE).all()
            ok_right = ok_right or (rights != NEIGHBOUR_NONE).all()
        if ok_left:
            return 1
        if ok_right:
            return -1
        return 0


_ENVELOPES: dict[int, tuple] = {}


def _ego_envelope(route) -> np.ndarray:
    """The curve- and lane-limit braking envelope of a route (cached per route table, which is cached per scenario)."""
    hit = _ENVELOPES.get(id(route))
    if hit is not None and hit[0] is route:
        return hit[1]
    from .agents import _envelope

    p = route.path
    v_curve = np.sqrt(CENTRIPETAL_MPS2 / np.maximum(np.abs(p.kappa_per_m), 1e-5))
    env = _envelope(p.s_m, np.minimum(v_curve, route.speed_limit_mps), COMFORT_DECEL_MPS2)
    if len(_ENVELOPES) > 128:
        _ENVELOPES.clear()
    _ENVELOPES[id(route)] = (route, env)
    return env


def _time_to(dist: float, v: float, v_cap: float) -> float:
    """Seconds to cover ``dist`` m accelerating at MAX_ACCEL from v up to v_cap, then holding it (``_reach`` inverted)."""
    if dist <= 0:
        return 0.0
    if v >= v_cap:
        return dist / max(v, 1e-3)
    t_acc = (v_cap - v) / MAX_ACCEL_MPS2
    d_acc = v * t_acc + 0.5 * MAX_ACCEL_MPS2 * t_acc * t_acc
    if dist <= d_acc:
        return (-v + math.sqrt(v * v + 2.0 * MAX_ACCEL_MPS2 * dist)) / MAX_ACCEL_MPS2
    return t_acc + (dist - d_acc) / v_cap


def _reach(v: float, v_cap: float, t: float) -> float:
    """Distance covered in ``t`` s accelerating at MAX_ACCEL from v up to v_cap, then holding it."""
    if t <= 0:
        return 0.0
    if v >= v_cap:
        return v * t
    t_acc = (v_cap - v) / MAX_ACCEL_MPS2
    if t <= t_acc:
        return v * t + 0.5 * MAX_ACCEL_MPS2 * t * t
    return v * t_acc + 0.5 * MAX_ACCEL_MPS2 * t_acc * t_acc + v_cap * (t - t_acc)


class AgentView:
    """The agents as the planner perceives them this tick (arrays; the ego's route frame)."""

    __slots__ = ("n", "s", "v", "es", "el", "align", "length", "width", "conf_agent", "conf_a0", "conf_a1", "conf_e0", "conf_e1", "align_conf")

    def __init__(self, world: World) -> None:
        self.n = world.n_agents
        self.length = world.lengths_m
        self.width = world.widths_m
        self.conf_agent = world.conf_agent
        self.conf_a0 = world.conf_a0_m
        self.conf_a1 = world.conf_a1_m
        self.conf_e0 = world.conf_e0_m
        self.conf_e1 = world.conf_e1_m
        self.align_conf = np.zeros(len(world.conf_agent))
