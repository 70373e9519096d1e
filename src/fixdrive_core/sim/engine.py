"""The world step and the run loop of the built-in simulator (0.1 s ticks, Apollo's 10 Hz).

Each tick: observe (agent and ego poses, polygon distances, light colours, map context),
write the scene, check the outcome, ask the controller for parameters and manoeuvres,
plan, move the agents (IDM / MOBIL / scripts), integrate everything.

Outcomes (in ``RecordMeta.outcome``): ``collision`` (the ego's box meets another box),
``arrived`` (centre within 4 m of the destination at < 1 m/s, Apollo's
``destination_check_distance``, or past it), ``stuck`` (standing still for
``Scenario.stuck_after_s`` away from the destination), ``timeout`` (``duration_s`` reached).
"""

from __future__ import annotations

import gc
import math
import time
from dataclasses import dataclass

import numpy as np
from mudrive.parameters import APOLLO_9_DEFAULTS, KMH_PER_MPS

from .. import scene as sc
from . import scenebuild as sb
from ..scenarios import schema as S
from ..sensing import BACK_HALF_ANGLE_DEG, FRONT_HALF_ANGLE_DEG, JUNCTION_FRONT_HALF_ANGLE_DEG, SECTOR_FIELDS, SensedStateBuilder, oncoming_vehicle
from .agents import AgentState
from .controller import Controller, DefaultController
from .kernels import ego_gaps, observe, priority_scan, sector_scan
from .metrics import Metrics, compute_metrics
from .planner import STOPPED_MPS, AgentView, PlanOutput, Planner
from .requests import SimulationTimeout
from .roads import NEIGHBOUR_REVERSE, NEIGHBOUR_REVERSE_SOLID
from .world import World, build_world

__all__ = ["DT_S", "RunOutput", "run_world", "simulate"]

DT_S = 0.1
ARRIVAL_DISTANCE_M = 4.0
ARRIVAL_SPEED_MPS = 1.0
PREDICTION_S = 5.0
WHEELBASE_M = 2.8
_AGENT_TYPES = {0: sc.AgentType.VEHICLE, 1: sc.AgentType.PEDESTRIAN, 2: sc.AgentType.CYCLIST, 3: sc.AgentType.UNKNOWN}
_NO = math.inf
_PLANNED_TURNS = tuple(sc.PlannedTurn)  # indexed by the route's turn code
_TURN_LEFT, _TURN_RIGHT = int(sc.PlannedTurn.LEFT), int(sc.PlannedTurn.RIGHT)
# the scene's extras entries, (name, 0.0) and (name, 1.0), indexed by the flag
_LANE_CHANGING, _OVERTAKING, _PRIORITY_NPC, _PRIORITY_PEDS = (
    ((name, 0.0), (name, 1.0)) for name in ("isLaneChanging", "isOverTaking", "PriorityNPCAhead", "PriorityPedsAhead")
)
_SIGNAL_NONE, _SIGNAL_LEFT, _SIGNAL_RIGHT = sc.TurnSignal.NONE, sc.TurnSignal.LEFT, sc.TurnSignal.RIGHT


@dataclass(frozen=True)
class RunOutput:
    """One finished run: its record (scenes + meta with the outcome) and the paper's metrics."""

    record: sc.Record
    outcome: str
    metrics: Metrics
    ticks: int
    # the planner's governing decision per planned tick ("cruise", "follow", "yield-vehicle", "stop-light", ...)
    decisions: tuple[str, ...] = ()


def simulate(
    scenario: S.Scenario,
    seed: int = 0,
    controller: Controller | None = None,
    *,
    dt_s: float = DT_S,
) -> RunOutput:
    """Build the world of ``scenario`` for ``seed`` and run it to its outcome."""
    return run_world(build_world(scenario, seed), controller, dt_s=dt_s)


def run_world(
    world: World, controller: Controller | None = None, *, dt_s: float = DT_S, deadline_s: float | None = None, agent_state=None
) -> RunOutput:
    """Run ``world`` to its outcome. ``deadline_s`` (a ``time.perf_counter()`` value) raises
    ``SimulationTimeout`` when the run is still going then.

    ``agent_state(world)`` builds the other road users' state (default: ``AgentState``, the
    built-in models). One with ``advance(t, ego_s, x, y, heading, v, ego_gap, colors, dt_s, g)``
    is moved by an outside simulator (``fixdrive_core.sim.sumo``) once a tick instead of the
    built-in models, and one with ``light_colors(t)`` gives the lights' colours."""
    # A run allocates thousands of small acyclic objects (the scenes); the cyclic collector
    # would rescan all of them again and again (it tripled the run time), so it pauses.
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        return _run(world, controller, dt_s, deadline_s, agent_state)
    finally:
        if was_enabled:
            gc.enable()


def _run(world: World, controller: Controller | None, dt_s: float, deadline_s: float | None, agent_state=None) -> RunOutput:
    ctrl = controller or DefaultController()
    ctrl.reset()
    scen = world.scenario
    ego = scen.ego
    L, W = ego.length_m, ego.width_m
    route = world.ego_route
    path = route.path
    planner = Planner(world, L, W)
    agents = AgentState(world) if agent_state is None else agent_state(world)
    advance = getattr(agents, "advance", None)
    light_colors = getattr(agents, "light_colors", None)
    view = AgentView(world)
    n = world.n_agents
    conf_agent = world.conf_agent
    s, v, d = world.ego_start_s_m, world.ego_start_speed_mps, 0.0
    acc = 0.0
    d_dot = 0.0
    steps = int(round(scen.duration_s / dt_s))
    weather = sc.Weather(
        rain=scen.weather.rain, fog=scen.weather.fog, snow=scen.weather.snow, wetness=scen.weather.wetness,
        visibility_m=scen.weather.visibility_m, sunny=0.0 if (scen.weather.rain or scen.weather.fog or scen.weather.snow) else 1.0,
    )
    night = scen.time_of_day_h >= 20.0 or scen.time_of_day_h < 7.0
    low_beam = night or scen.weather.fog >= 0.5 or scen.weather.visibility_m <= 50.0
    lights_l = list(world.lights.items())
    ego_light = world.features.stop_lines[0] if world.features.stop_lines and world.features.stop_lines[0].light_id else None
    junction_poly = world.road.junction_polygon
    agent_types = [_AGENT_TYPES[int(c)] for c in world.type_codes]
    agent_ids = [a.id for a in world.agents]
    static_beh = world.behaviours == 2
    lengths, widths = world.lengths_m, world.widths_m
    lane_ids = route.lane_ids
    length_l, width_l = [float(x) for x in lengths], [float(x) for x in widths]
    static_l = [bool(x) for x in static_beh]
    box_, agents_, road_, ego_, scene_ = sb.box, sb.agents, sb.road_context, sb.ego, sb.scene
    # per-run constants out of the loop
    junctions, stop_lines, crosswalks = world.features.junctions, world.features.stop_lines, world.features.crosswalks
    dest_s, route_len, time_of_day_h, stuck_after_s = world.destination_s_m, path.length_m, scen.time_of_day_h, scen.stuck_after_s
    min_speed_kmh, min_zone = route.min_speed_mps * 3.6, route.min_speed_zone_m
    scenes: list[sc.Scene] = []
    speeds, accels, dists, in_junctions = [], [], [], []
    # the footprint of a program (docs/repair.md, "Footprint"): planned ticks whose decision
    # (any parameter or manoeuvre request) differs from the Apollo 9.0 defaults'
    decision_ticks = 0
    stopped_for = 0.0
    # wrong-way driving: the centre in an opposite-direction lane outside a borrow (the centre line is a reverse neighbour)
    center_reverse = route.center_code in (NEIGHBOUR_REVERSE, NEIGHBOUR_REVERSE_SOLID)
    wrong_way_ticks = 0
    outcome = "timeout"
    last_plan: PlanOutput | None = None
    decisions: list[str] = []
    g_tab, x_tab, y_tab, h_tab = world.table_g_m, world.table_x_m, world.table_y_m, world.table_h_rad
    es_tab, el_tab, al_tab = world.table_es_m, world.table_el_m, world.table_align
    # the observation's arrays, written in place every tick (the planner's view holds the pose columns)
    pose, rows = np.empty((n, 6)), np.empty((n, 7))
    g, dist, ego_gap = np.empty(n), np.empty(n), np.empty(n)
    al = pose[:, 5]
    view.es, view.el, view.align = pose[:, 3], pose[:, 4], al
    path_offset, path_len, type_codes, lane_w = world.path_offset_m, world.path_length_m, world.type_codes, route.lane_width_m
    jh = world.road.junction_half_m if junction_poly is not None else 0.0  # is_jam's square around the centre
    has_conf = len(conf_agent) > 0
    lane_names: dict[tuple[int, int], str] = {}  # the ego's lane id by (route sample, lane index): one string each
    # a controller that takes a sensed state (ProgramController) gets it without a pass over the scene's agents
    step_state = getattr(ctrl, "step_state", None)
    if step_state is not None:
        front_deg, front_deg_j, back_deg = FRONT_HALF_ANGLE_DEG, JUNCTION_FRONT_HALF_ANGLE_DEG, 180.0 - BACK_HALF_ANGLE_DEG
        sectors_out = np.empty(len(SECTOR_FIELDS))
        # the scene's numbers straight into a SensedState (sensing.sensed_state of this tick's scene, the same state)

        sense = SensedStateBuilder(weather.rain, weather.snow, weather.fog, weather.visibility_m)
        vehicle_l = [int(c) == 0 for c in world.type_codes]  # the scene's AgentType.VEHICLE
    ds_route = float(path.s_m[1] - path.s_m[0])
    # the route's per-sample facts as Python lists: one list index a tick instead of numpy scalars
    last_idx = len(path.s_m) - 1
    turn_l, limit_l = [int(x) for x in route.turn], route.speed_limit_mps.astype(float).tolist()
    lane_ref_l, lane_index_l = [int(x) for x in route.lane_ref], [int(x) for x in route.lane_index]
    last_seg = len(path.s_m) - 1 - 1e-9
    px_l, py_l, ph_l, pk_l = path.x_m.tolist(), path.y_m.tolist(), path.heading_rad.tolist(), path.kappa_per_m.tolist()
    for k in range(steps + 1):
        t = k * dt_s
        if deadline_s is not None and k % 50 == 0 and time.perf_counter() > deadline_s:
            raise SimulationTimeout(f"the run went over its time budget at t = {t:.1f} s of {scen.duration_s:.0f} s")
        # ---------------------------------------------------------------- observe
        # the route is sampled uniformly (geometry.polyline_path), so the segment is an index
        pos = min(max(s / ds_route, 0.0), last_seg)
        k0 = int(pos)
        fr = pos - k0
        ex = px_l[k0] + fr * (px_l[k0 + 1] - px_l[k0])
        ey = py_l[k0] + fr * (py_l[k0 + 1] - py_l[k0])
        eh = ph_l[k0] + fr * (ph_l[k0 + 1] - ph_l[k0])
        kappa = pk_l[k0] + fr * (pk_l[k0 + 1] - pk_l[k0])
        ex -= d * math.sin(eh)
        ey += d * math.cos(eh)
        heading = eh + math.atan2(d_dot, max(v, 0.5))
        if light_colors is not None:
            colors = light_colors(t)
        else:
            colors = {lid: light.color(t) for lid, light in lights_l} if lights_l else {}
        ridx = min(int(s / ds_route + 0.5), last_idx)
        turn = turn_l[ridx]
        if n:
            # poses, distances, scene rows, the agents' gaps to the ego, priority and jam counts in one kernel
            min_dist, near_npc, near_ped, jam_count = observe(
                agents.s, path_offset, path_len, g_tab, x_tab, y_tab, h_tab, es_tab, el_tab, al_tab, agents.lat,
                ex, ey, heading, math.cos(heading), math.sin(heading), L, W, lengths, widths, agents.v, PREDICTION_S,
                s, d, lane_w, bool(turn), type_codes, jh, g, pose, dist, rows, ego_gap,
            )
            view.s, view.v = agents.s, agents.v
            if has_conf:
                view.align_conf = al[conf_agent]
        else:
            min_dist, near_npc, near_ped, jam_count = _NO, False, False, 0
        # ---------------------------------------------------------------- map context
        front, rear = s + 0.5 * L, s - 0.5 * L
        junction_ahead = _NO
        in_junction = False
        j_exit = -_NO
        for j0, j1, _ in junctions:
            if rear > j1:
                continue
            if front >= j0:
                junction_ahead, in_junction = 0.0, True
            else:
                junction_ahead = j0 - front
            j_exit = j1
            break
        stop_line_ahead = stop_sign_ahead = _NO
        for line in stop_lines:
            if line.s_m < rear:
                continue
            dl = max(0.0, line.s_m - front)
            stop_line_ahead = min(stop_line_ahead, dl)
            if line.stop_sign_id is not None:
                stop_sign_ahead = min(stop_sign_ahead, dl)
        crosswalk_ahead = _NO
        for c0, c1, _ in crosswalks:
            if rear > c1:
                continue
            crosswalk_ahead = 0.0 if front >= c0 else c0 - front
            break
        n_lanes, lane_idx, _left, _right = planner.lane_facts(s, d)
        if center_reverse and n_lanes and not planner.borrow_active:
            home = lane_index_l[ridx]
            if home + round(d / lane_w) >= n_lanes and home + round(planner.d_target / lane_w) >= n_lanes:
                wrong_way_ticks += 1
        jam = False
        if n and junction_poly is not None and rear <= j_exit:
            jam = jam_count >= 3  # a Python bool, as the record has always carried
        lights_state: tuple[sc.TrafficLightState, ...] = ()
        light = None
        if ego_light is not None and rear <= max(j_exit, ego_light.s_m):
            light = (max(0.0, ego_light.s_m - front), colors[ego_light.light_id])
            lights_state = (sc.TrafficLightState(ego_light.light_id, sc.LightColor(light[1]), False, light[0]),)
        dest_dist = max(0.0, abs(dest_s - s) - 0.5 * L)
        fast_lane = n_lanes >= 2 and lane_idx == n_lanes - 1
        # ---------------------------------------------------------------- the scene (before the controller runs,
        # so a program sees this tick's world; planner flags are those of the last plan)
        ego_box = box_(ex, ey, heading, L, W)
        agent_objs = ()
        if n:
            rows_l = rows.tolist()
            agent_objs = agents_(rows_l, agent_ids, agent_types, length_l, width_l, static_l)
        road = road_(
            junction_ahead,
            stop_line_ahead,
            crosswalk_ahead,
            stop_sign_ahead,
            in_junction,
            n_lanes,
            fast_lane,
            limit_l[ridx] * 3.6,
            jam,
            0,
            min_speed_kmh if min_zone is None or min_zone[0] <= s <= min_zone[1] else 0.0,
            True,
            night,
        )
        # LawBreaker's priority tests (``_priority``; the kernel's part came with the observation)
        prio_npc = (last_plan is not None and last_plan.priority_npc) or near_npc
        prio_ped = (last_plan is not None and last_plan.priority_ped) or near_ped
        signal = _SIGNAL_NONE
        if turn == _TURN_LEFT or planner.lane_change_dir > 0 or (planner.borrow_active and planner.d_target > d + 0.3):
            signal = _SIGNAL_LEFT
        elif turn == _TURN_RIGHT or planner.lane_change_dir < 0 or (planner.borrow_active and planner.d_target < d - 0.3):
            signal = _SIGNAL_RIGHT
        steer = math.degrees(math.atan(kappa * WHEELBASE_M)) * 16.0  # steering-wheel angle, ratio 16
        abs_acc = abs(acc)
        if n_lanes == 0:
            lane_id = lane_ids[lane_ref_l[ridx]]
        else:
            lane_id = lane_names.get((ridx, lane_idx))
            if lane_id is None:
                lane_id = lane_names[ridx, lane_idx] = _lane_name(lane_ids, lane_ref_l, lane_index_l, ridx, lane_idx)
        ego_obj = ego_(
            ego_box, v, abs_acc, steer, 1, min(100.0, max(0.0, -acc) / 6.0 * 100.0), min(100.0, max(0.0, acc) / 2.0 * 100.0),
            low_beam, False, False, False, False, True, signal, _PLANNED_TURNS[turn], lane_id, False,
        )
        lane_changing = abs(planner.d_target - d) > 0.05 and not planner.borrow_active
        scene = scene_(
            t, ego_obj, agent_objs, lights_state, road, weather, time_of_day_h, dest_dist,
            (_LANE_CHANGING[bool(lane_changing)], _OVERTAKING[last_plan is not None and bool(last_plan.overtaking)],
             _PRIORITY_NPC[bool(prio_npc)], _PRIORITY_PEDS[bool(prio_ped)]),
            None,
        )
        scenes.append(scene)
        speeds.append(v)
        accels.append(acc)
        dists.append(min_dist)
        in_junctions.append(in_junction)
        # ---------------------------------------------------------------- outcome
        if n and min_dist <= 0.0:
            outcome = "collision"
            break
        if (abs(dest_s - s) <= ARRIVAL_DISTANCE_M and v < ARRIVAL_SPEED_MPS) or s >= dest_s:
            outcome = "arrived"
            break
        stopped_for = stopped_for + dt_s if v < STOPPED_MPS else 0.0
        if stopped_for >= stuck_after_s:
            outcome = "stuck"
            break
        if k == steps:
            break
        # ---------------------------------------------------------------- control and plan
        if step_state is not None:
            # a μDrive program: the sensed state of this scene from the tick's numbers and arrays (the same state)
            sectors = oncoming = None
            if n:
                sector_scan(ex, ey, heading, front_deg_j if in_junction else front_deg, back_deg, rows, type_codes, static_beh, KMH_PER_MPS, sectors_out)
                sectors = sectors_out.tolist()
                oncoming = oncoming_vehicle(ex, ey, heading, [(r[0], r[1], r[2], r[3], r[6]) for r, veh in zip(rows_l, vehicle_l) if veh])
            state = sense(
                v, abs_acc, in_junction, n_lanes, lane_id, fast_lane, junction_ahead, stop_sign_ahead, crosswalk_ahead, jam, turn, light, sectors,
                oncoming,
            )
            params, requests = step_state(state, t)
        else:
            params, requests = ctrl.step(scene, t)
        if requests or (params is not APOLLO_9_DEFAULTS and params != APOLLO_9_DEFAULTS):
            decision_ticks += 1
        plan = planner.step(t, s, v, d, params, tuple(requests), view, colors, dt_s)
        last_plan = plan
        decisions.append(plan.reason)
        # ---------------------------------------------------------------- agents
        if advance is not None:
            advance(t, s, ex, ey, heading, v, ego_gap, colors, dt_s, g)
        elif n:
            agents.accelerations(t, s, ego_gap, v, colors, dt_s, g)
            agents.integrate(dt_s)
        # ---------------------------------------------------------------- ego integration
        acc = plan.accel_mps2
        v_new = max(0.0, v + acc * dt_s)
        ds = 0.5 * (v + v_new) * dt_s
        if v_new == 0.0 and v > 0.0:
            acc = -v / dt_s
        s = min(s + ds, route_len)
        v = v_new
        lat_step = min(abs(plan.lateral_target_m - d), plan.lateral_rate_limit * ds)
        d_new = d + math.copysign(lat_step, plan.lateral_target_m - d)
        d_dot = (d_new - d) / dt_s
        d = d_new
    record = sc.Record(
        tuple(scenes),
        sc.RecordMeta(
            source="fixdrive-sim",
            scenario=scen.name,
            map_name=scen.layout.kind,
            road_map=world.road.road_map,
            destination=world.ego_route.path.pose(world.destination_s_m)[:2],
            outcome=outcome,
            attributes=(("seed", world.seed), ("dt_s", dt_s)),
        ),
    )
    metrics = compute_metrics(
        np.array(speeds), np.array(accels), np.array(dists), dt_s, outcome,
        in_junction=np.array(in_junctions, dtype=bool), decision_ticks=decision_ticks, planned_ticks=len(decisions),
        wrong_way_ticks=wrong_way_ticks,
    )
    return RunOutput(record, outcome, metrics, len(scenes), tuple(decisions))


def _lane_name(lane_ids, lane_ref: list[int], lane_index: list[int], ridx: int, lane_idx: int) -> str:
    base = lane_ids[lane_ref[ridx]]
    own = lane_index[ridx]
    if lane_idx == own:
        return base
    head, _, _ = base.rpartition("_")
    return f"{head}_{lane_idx}"


def _ego_gaps(s, d, L, aes, ael, al, lengths, lane_w, agents) -> np.ndarray:
    """Gap from each agent to the ego when the ego drives ahead of it in its lane (IDM leader), else inf."""
    out = np.empty(len(aes))
    ego_gaps(s, d, L, aes, ael, al, lengths, lane_w, out)
    return out


def _priority(plan, turn, ex, ey, heading, agents, ax, ay, ah, world) -> tuple[bool, bool]:
    """LawBreaker's PriorityNPCAhead / PriorityPedsAhead (bridge ``_sub_Find_Priority_NPCs_and_Peds``), approximately.

    A vehicle the planner yields to or follows within 3 m, or, while turning, a vehicle
    crossing (heading difference in (π/4, 3π/4)) within 30 m ahead; pedestrians likewise
    within 3 m ahead, or within 10 m while turning, or waited for at a crosswalk.
    """
    npc = plan is not None and plan.priority_npc
    ped = plan is not None and plan.priority_ped
    if ax is None:
        return npc, ped
    near_npc, near_ped = priority_scan(ex, ey, heading, math.cos(heading), math.sin(heading), bool(turn), ax, ay, ah, agents.v, world.type_codes)
    return npc or near_npc, ped or near_ped
