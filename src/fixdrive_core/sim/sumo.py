"""``SumoSimulator``: the same scenarios and the same ego planner, the other road users in Eclipse SUMO.

The ego is driven by the project's reference planner (and the μDrive interpreter when a
program is given) in the built-in tick loop (``fixdrive_core.sim.engine``); everything else
moves in SUMO through ``libsumo`` (in-process, headless), one SUMO step per 0.1 s tick:

1. the ego's pose of this tick is pushed into SUMO (``vehicle.moveToXY`` on its route), so
   SUMO's vehicles follow it, yield to it and queue behind it;
2. scripted agents get their speed command (the scenario's script, at its jittered times or
   ego positions: ``AgentState._scripted_accelerations``) with SUMO's safety checks off
   (``speedMode 0``: Dreamland's TRACKED agents react to nothing); static agents stand still;
3. SUMO advances: IDM agents follow SUMO's IDM (``carFollowModel IDM`` with the project's
   parameters: ``tau`` 1.5 s, ``minGap`` 2 m, ``accel`` 1.5, ``decel`` 2 m/s²), change lanes
   by SUMO's LC2013 model when the scenario enables lane changes (``mobil``), stop at red and
   yellow lights (SUMO programme from the scenario's phases), at all-way stops and give way
   at priority junctions, by SUMO's own junction model;
4. SUMO's positions are projected onto each agent's route table, so the sensing, scene,
   record, ``localise``, ``render``, the report and the metrics are those of the built-in
   simulator, unchanged. The lights' colours in the scene are read from SUMO.

What SUMO does not model is kept and said (``SimulationResult.notes`` and the record's
``sumo_unsupported`` attribute), never dropped: the weather (SUMO's vehicles
drive as in clear weather; the ego's scene still carries the scenario's weather), and
pedestrians away from a crosswalk, which move by the built-in scripts (SUMO's people walk
on sidewalks and crossings only). Pedestrians on crosswalks are SUMO people: they walk
from one sidewalk over the crossing to the other at the scripted speed, and SUMO's
vehicles give way to them.

libsumo holds one simulation per process: runs in one process are sequential (a lock), and
the process pool or Ray run one per worker. A run is deterministic: SUMO's ``--seed`` is the
scenario seed, speed deviation and driver imperfection are 0, insertion is immediate.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import math
import os
import threading
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from .. import scene as sc
from ..errors import PluginError
from ..protocols import SimulationRequest, SimulationResult
from ..scenarios import schema as S
from .agents import BEHAVIOUR_IDM, BEHAVIOUR_SCRIPTED, BEHAVIOUR_STATIC, IDM_A_MPS2, IDM_B_MPS2, IDM_S0_M, IDM_T_S, AgentState
from .engine import DT_S, run_world
from .executor import SerialExecutor
from .lights import COLOR_CODES
from .requests import defect_text, error_result, request_controller, request_scenario
from .roads import _exit_arm
from .sumo_net import SumoNetwork, build_network, netconvert_binary, traffic_light_phases, work_dir
from .world import World, build_world

__all__ = ["SumoSimulator", "SumoAgents", "run_request", "sumo_available", "unsupported_features"]

_LOCK = threading.Lock()
EGO_ID = "ego"
# SUMO's lane-change modes (TraCI ``setLaneChangeMode`` bits): the default LC2013 behaviour for
# lane-changing agents; strategic changes only (none for speed gain or keeping right) otherwise
_LC_MODE_FREE, _LC_MODE_STRATEGIC = 0b011001010101, 0b000000000001
_SUMO_CHAR_COLOUR = {"G": "green", "g": "green", "y": "yellow", "Y": "yellow", "r": "red", "R": "red", "u": "red"}
_COLOUR_NAMES = {v: k for k, v in COLOR_CODES.items()}


def _libsumo():
    """``libsumo``, imported without the version note on pyarrow it prints to stdout (it concerns
    SUMO's Parquet output, which no run here writes)."""
    with contextlib.redirect_stdout(io.StringIO()):
        import libsumo  # the sumo extra
    return libsumo


def sumo_available() -> str | None:
    """``None`` when libsumo and netconvert are installed, else why not (for skips and errors)."""
    try:
        _libsumo()
    except ImportError as exc:
        return f"libsumo is not installed ({exc}); pip install -e \".[sumo]\""
    try:
        netconvert_binary()
    except FileNotFoundError as exc:
        return str(exc)
    return None


def _has_walkers(scenario: S.Scenario) -> bool:
    return any(a.type == "pedestrian" or a.route.crossing or a.route.crossing_m is not None for a in scenario.agents)


def unsupported_features(scenario: S.Scenario, network: SumoNetwork | None = None) -> tuple[str, ...]:
    """What of ``scenario`` SUMO does not simulate (and how the run handles it instead)."""
    out = []
    w = scenario.weather
    if w.rain or w.fog or w.snow or w.wetness or w.visibility_m < 100.0:
        out.append("weather: SUMO has none; its vehicles drive as in clear weather (the ego's scene carries the scenario's weather)")
    walkers = network is not None and network.walkers
    if any((a.type == "pedestrian" or a.route.crossing or a.route.crossing_m is not None) and not (walkers and (a.route.crossing or a.route.crossing_m is not None)) for a in scenario.agents):
        out.append("pedestrians off a crosswalk: moved by the built-in scripts (SUMO people walk on sidewalks and crossings only); SUMO's vehicles do not see them")
    if any(a.behaviour == "static" and a.lateral_offset_m for a in scenario.agents):
        out.append("lateral offsets of static agents: SUMO places vehicles on lane centres; the scene keeps the scenario's offset")
    return tuple(out)


def _sumo_heading(angle_deg: float) -> float:
    """SUMO's angle (degrees, clockwise from north) as a heading (radians, anticlockwise from east)."""
    return math.radians(90.0 - angle_deg)


class SumoAgents:
    """The other road users of one run, moved by SUMO (the engine's ``agent_state``).

    Holds the built-in ``AgentState`` for what SUMO does not move (pedestrians) and for the
    scripts' speed commands; ``s``, ``v`` and ``lat`` are its arrays, overwritten from SUMO
    for every agent SUMO moves.
    """

    def __init__(self, world: World, network: SumoNetwork, dt_s: float = 0.1) -> None:
        traci = self._traci = _libsumo()
        self.world = world
        self.inner = AgentState(world)
        self.n = world.n_agents
        self.network = network
        scen = world.scenario
        self._in_sumo: list[int] = []
        self._ids: list[str] = []
        self._scripted: list[tuple[int, str]] = []
        self._static: list[tuple[int, str]] = []
        self._k = [0] * self.n  # last nearest path sample, per agent
        self._xy = [(a.route.path.x_m.tolist(), a.route.path.y_m.tolist()) for a in world.agents]
        self._gone = np.zeros(self.n, dtype=bool)
        self._seen = np.zeros(self.n, dtype=bool)
        self._keep_lane: list[str] = []
        self._walkers: list[tuple[int, str]] = []
        self._is_person = np.zeros(self.n, dtype=bool)
        types, vehicles, persons = [], [], []
        for i, (spec, ag) in enumerate(zip(scen.agents, world.agents)):
            edges = network.edges(spec.route)
            sid = f"a{i}_{spec.id}"
            if edges is None or spec.type == "pedestrian":
                if not network.walkers or edges is not None:
                    continue  # a pedestrian on a road (no crosswalk): the built-in scripts move it
                persons.append(self._person(i, sid, spec, ag))
                self._walkers.append((i, sid))
                self._is_person[i] = True
            else:
                vt, veh = self._vehicle(i, sid, spec, ag, edges)
                types.append(vt)
                vehicles.append(veh)
            self._in_sumo.append(i)
            self._ids.append(sid)
        vt, veh = self._ego(scen, network.edges(scen.ego.route) or network.edges(S.Route()))
        demand = "<routes>\n" + "\n".join([vt, *types, veh, *vehicles, *persons]) + "\n</routes>\n"
        _start_sumo(network, demand, world.seed, dt_s)
        if network.tls_id is not None:
            self._set_programme(network.tls_id)
        # the first step inserts everything (SUMO's time 0 → dt), then the modes
        traci.simulationStep()
        for sid in self._keep_lane:
            traci.vehicle.setLaneChangeMode(sid, _LC_MODE_STRATEGIC)
        for i, sid in self._scripted:
            traci.vehicle.setSpeedMode(sid, 0)
            traci.vehicle.setLaneChangeMode(sid, 0)
        for i, sid in self._static:
            traci.vehicle.setSpeedMode(sid, 0)
            traci.vehicle.setLaneChangeMode(sid, 0)
            traci.vehicle.setSpeed(sid, 0.0)
        traci.vehicle.setSpeedMode(EGO_ID, 0)
        traci.vehicle.setLaneChangeMode(EGO_ID, 0)
        for i, pid in self._walkers:
            traci.person.setSpeed(pid, float(self.inner.v[i]))
        self._read()

    # ------------------------------------------------------------------ the engine's view
    @property
    def s(self) -> np.ndarray:
        return self.inner.s

    @property
    def v(self) -> np.ndarray:
        return self.inner.v

    @property
    def lat(self) -> np.ndarray:
        return self.inner.lat

    # ------------------------------------------------------------------ building (the demand file)
    @staticmethod
    def _vtype(name: str, length_m: float, width_m: float, v_max_mps: float, limit_mps: float, vclass: str = "passenger", lane_changes: bool = True) -> str:
        v_max = max(v_max_mps, 0.1)
        # the desired speed is the scenario's (SUMO's is the lane's limit × speedFactor)
        lc = "" if lane_changes else ' lcSpeedGain="0" lcKeepRight="0" lcCooperative="0"'
        return (
            f'<vType id="{name}" vClass="{vclass}" carFollowModel="IDM" length="{length_m:.3f}" width="{width_m:.3f}" minGap="{IDM_S0_M}" '
            f'tau="{IDM_T_S}" accel="{IDM_A_MPS2}" decel="{IDM_B_MPS2}" emergencyDecel="9" sigma="0" speedDev="0" '
            f'maxSpeed="{v_max:.4f}" speedFactor="{v_max / max(limit_mps, 0.1):.6f}"{lc}/>'
        )

    def _depart(self, spec: S.AgentSpec, ag, edges: tuple[str, ...], s0_m: float, length_m: float) -> tuple[tuple[str, ...], float]:
        """The route's edges from where the agent starts and its SUMO depart position (the front bumper)."""
        lay = self.world.scenario.layout
        front = s0_m + 0.5 * length_m
        if isinstance(lay, S.StraightLayout):
            return self.network.straight_start(edges, min(front, ag.route.path.length_m - 0.1), spec.route.opposite)
        net = self.network
        approach_m = net.arm_edge_m(spec.route.arm)
        if front <= approach_m:
            return edges, front
        exit_arm = edges[1].rsplit("_", 1)[0]
        exit_m = net.arm_edge_m(exit_arm)
        # the exit edge starts where the route's last exit_m metres do
        exit_start = ag.route.path.length_m - exit_m
        return edges[1:], min(max(front - exit_start, 0.1), exit_m - 0.1)

    def _person(self, i: int, pid: str, spec: S.AgentSpec, ag) -> str:
        """A pedestrian on a crosswalk: a SUMO person walking from one sidewalk over the crossing to the other."""
        lay = self.world.scenario.layout
        a, a_pos, b, b_pos = self.network.walk(spec.route, lay.lanes)
        # the scripted walking speed is set every tick (a standing person has speed 0)
        return (
            f'<person id="{pid}" depart="0" departPos="{a_pos:.3f}" speed="{max(float(self.world.start_speed_mps[i]), 0.0):.3f}">'
            f'<walk from="{a}" to="{b}" arrivalPos="{b_pos:.3f}"/></person>'
        )

    def _vehicle(self, i: int, sid: str, spec: S.AgentSpec, ag, edges: tuple[str, ...]) -> tuple[str, str]:
        w = self.world
        limit = float(ag.route.speed_limit_mps[0])
        vclass = "bicycle" if spec.type == "cyclist" else "passenger"
        idm = ag.behaviour == BEHAVIOUR_IDM
        vtype = self._vtype(f"t_{sid}", ag.length_m, ag.width_m, ag.desired_speed_mps if idm else 60.0, limit, vclass, lane_changes=idm and ag.mobil)
        route, pos = self._depart(spec, ag, edges, float(w.start_s_m[i]), ag.length_m)
        if ag.behaviour == BEHAVIOUR_SCRIPTED:
            self._scripted.append((i, sid))
        elif ag.behaviour == BEHAVIOUR_STATIC:
            self._static.append((i, sid))
        elif not ag.mobil:
            self._keep_lane.append(sid)
        # insertionChecks none: every road user is where the scenario puts it at t = 0, even a car
        # that cannot brake for a red light any more (SUMO would hold it back otherwise)
        return vtype, (
            f'<vehicle id="{sid}" type="t_{sid}" depart="0" departLane="{spec.route.lane + self.network.lane_shift}" departPos="{pos:.3f}" '
            f'departSpeed="{float(w.start_speed_mps[i]):.3f}" arrivalPos="max" insertionChecks="none"><route edges="{" ".join(route)}"/></vehicle>'
        )

    def _ego(self, scen: S.Scenario, edges: tuple[str, ...]) -> tuple[str, str]:
        ego = scen.ego
        route = self.world.ego_route
        vtype = self._vtype("t_ego", ego.length_m, ego.width_m, 60.0, float(route.speed_limit_mps[0]))
        lane = (0 if ego.route.crossing else ego.route.lane) + self.network.lane_shift
        front = min(self.world.ego_start_s_m + 0.5 * ego.length_m, route.path.length_m - 0.1)
        if isinstance(scen.layout, S.StraightLayout):
            edges, pos = self.network.straight_start(edges, front, ego.route.opposite)
        else:
            pos = min(front, self.network.arm_edge_m(ego.route.arm) - 0.1)
        return vtype, (
            f'<vehicle id="{EGO_ID}" type="t_ego" depart="0" departLane="{lane}" departPos="{pos:.3f}" '
            f'departSpeed="{self.world.ego_start_speed_mps:.3f}" insertionChecks="none"><route edges="{" ".join(edges)}"/></vehicle>'
        )

    def _set_programme(self, tls: str) -> None:
        traci = self._traci
        links = traci.trafficlight.getControlledLinks(tls)
        arms_moves = []
        for group in links:
            in_lane, out_lane, _via = group[0]
            if "_in_" not in in_lane:  # a crossing: its people may always go (the scenario's pedestrians are scripted)
                arms_moves.append((None, "crossing"))
                continue
            arm = in_lane.split("_in_")[0]
            exit_arm = out_lane.split("_out_")[0]
            movement = next(m for m in ("straight", "left", "right") if _exit_arm(arm, m) == exit_arm)
            arms_moves.append((arm, movement))
        self._arm_link = {}
        for k, (arm, movement) in enumerate(arms_moves):
            if arm is None:
                continue
            if movement == "straight" or arm not in self._arm_link:
                self._arm_link[arm] = k
        lights = self.world.lights

        def colour_at(arm: str | None, t: float) -> str | None:
            if arm is None:
                return "green"
            plan = lights.get(f"light_{arm}")
            return None if plan is None else _COLOUR_NAMES[plan.color(t)]

        phases = traffic_light_phases(arms_moves, colour_at, self.world.scenario.duration_s + 1.0)
        logic = traci.trafficlight.Logic("fixdrive", 0, 0, [traci.trafficlight.Phase(d, st) for d, st in phases])
        traci.trafficlight.setProgramLogic(tls, logic)
        traci.trafficlight.setProgram(tls, "fixdrive")
        traci.trafficlight.setPhase(tls, 0)

    # ------------------------------------------------------------------ each tick
    def light_colors(self, t: float) -> dict[str, int]:
        """The colour of each scenario light (``light_{arm}``) as SUMO shows it now."""
        tls = self.network.tls_id
        if tls is None:
            return {}
        state = self._traci.trafficlight.getRedYellowGreenState(tls)
        return {
            f"light_{arm}": COLOR_CODES[_SUMO_CHAR_COLOUR.get(state[k], "black")]
            for arm, k in self._arm_link.items()
            if f"light_{arm}" in self.world.lights
        }

    def advance(self, t, ego_s, ex, ey, heading, v_ego, ego_gap, colors, dt_s, g) -> None:
        traci = self._traci
        inner = self.inner
        if self.n:
            # the scripts' speed commands and the built-in agents' models (pedestrians)
            inner.accelerations(t, ego_s, ego_gap, v_ego, colors, dt_s, g)
            for i, sid in self._scripted:
                if not self._gone[i]:
                    traci.vehicle.setSpeed(sid, max(0.0, float(inner.v[i] + inner.a[i] * dt_s)))
            for i, pid in self._walkers:
                if not self._gone[i]:
                    traci.person.setSpeed(pid, max(0.0, float(inner.v[i] + inner.a[i] * dt_s)))
        half = 0.5 * self.world.scenario.ego.length_m
        fx, fy = ex + half * math.cos(heading), ey + half * math.sin(heading)
        # keepRoute 1: on the ego's own route, so SUMO's vehicles see it in the lane it drives
        traci.vehicle.moveToXY(EGO_ID, "", -1, fx, fy, 90.0 - math.degrees(heading), 1)
        traci.simulationStep()
        if self.n:
            inner.integrate(dt_s)
            self._read()

    def _read(self) -> None:
        traci = self._traci
        inner = self.inner
        w = self.world
        present = set(traci.vehicle.getIDList())
        if self._walkers:
            present.update(traci.person.getIDList())
        for i, sid in zip(self._in_sumo, self._ids):
            ag = w.agents[i]
            path = ag.route.path
            if sid not in present:
                if not self._seen[i]:
                    raise RuntimeError(f"SUMO did not insert agent {ag.id!r} at its start (route {list(traci.route.getEdges(f'r_{sid}'))})")
                if not self._gone[i]:  # arrived: stands at its path's end, as in the built-in simulator
                    self._gone[i] = True
                    inner.s[i] = path.length_m
                    inner.v[i] = 0.0
                continue
            self._seen[i] = True
            if self._is_person[i]:
                x, y = traci.person.getPosition(sid)
                speed = traci.person.getSpeed(sid)
            else:
                fx, fy = traci.vehicle.getPosition(sid)
                h = _sumo_heading(traci.vehicle.getAngle(sid))
                half = 0.5 * ag.length_m
                x, y = fx - half * math.cos(h), fy - half * math.sin(h)
                speed = traci.vehicle.getSpeed(sid)
            xs, ys = self._xy[i]
            s, lat, k = _project(xs, ys, path, x, y, self._k[i])
            self._k[i] = k
            inner.s[i] = s
            inner.v[i] = speed
            inner.lat[i] = w.start_lat_m[i] if ag.behaviour == BEHAVIOUR_STATIC else lat


def _project(xs: list[float], ys: list[float], path, x: float, y: float, k: int) -> tuple[float, float, int]:
    """Arc length and signed lateral offset (left +) of (x, y) on ``path``, from the nearest sample.

    The nearest sample is found by walking from the last tick's (a road user moves a few
    0.5 m samples a tick; the paths are smooth and never cross themselves).
    """
    last = len(xs) - 1

    def d2(j: int) -> float:
        return (xs[j] - x) ** 2 + (ys[j] - y) ** 2

    best = d2(k)
    while k < last and d2(k + 1) < best:
        k += 1
        best = d2(k)
    while k > 0 and d2(k - 1) < best:
        k -= 1
        best = d2(k)
    h = float(path.heading_rad[k])
    dx, dy = x - xs[k], y - ys[k]
    c, s_ = math.cos(h), math.sin(h)
    s = float(path.s_m[k]) + dx * c + dy * s_
    return min(max(s, 0.0), float(path.length_m)), -dx * s_ + dy * c, k


def _start_sumo(network: SumoNetwork, demand_xml: str, seed: int, dt_s: float) -> None:
    traci = _libsumo()
    try:
        traci.close()
    except Exception:  # noqa: BLE001 - nothing was running
        pass
    demand = work_dir() / f"demand-{os.getpid()}.rou.xml"
    demand.write_text(demand_xml)
    traci.start(
        [
            "sumo", "-n", network.net_file, "-r", str(demand), "--step-length", f"{dt_s}", "--seed", str(int(seed)),
            "--default.speeddev", "0", "--collision.action", "none",
            "--collision.check-junctions", "false", "--time-to-teleport", "-1", "--lanechange.duration", "3",
            "--no-step-log", "true", "--no-warnings", "true", "--begin", "0", "--device.rerouting.probability", "0",
        ]
    )


def run_request(request: SimulationRequest) -> SimulationResult:
    """Run one request in SUMO (a top-level function, so process pools can pickle it)."""
    t0 = time.perf_counter()
    name = getattr(request.scenario, "name", str(request.scenario))
    try:
        why = sumo_available()
        if why is not None:
            raise RuntimeError(why)
        scenario = request_scenario(request.scenario)
        name = scenario.name
        world = build_world(scenario, request.seed)
        network = build_network(scenario.layout, walkers=_has_walkers(scenario))
        unsupported = unsupported_features(scenario, network)
        holder: list[SumoAgents] = []

        def make(w: World) -> SumoAgents:
            holder.append(SumoAgents(w, network, DT_S))
            return holder[0]

        with _LOCK:
            try:
                deadline = (t0 + request.time_budget_s) if request.time_budget_s else None
                out = run_world(world, request_controller(request), dt_s=DT_S, deadline_s=deadline, agent_state=make)
            finally:
                _libsumo().close()
        record = out.record
        meta = record.meta
        attrs = meta.attributes + (("simulator", "sumo"),) + ((("sumo_unsupported", "; ".join(unsupported)),) if unsupported else ())
        record = sc.Record(record.scenes, _replace_meta(meta, attributes=attrs, source="fixdrive-sumo"))
        return SimulationResult(
            scenario=name, seed=request.seed, outcome=out.outcome, metrics=out.metrics.to_dict(),
            record=record if request.keep_record else None, wall_time_s=time.perf_counter() - t0, notes=unsupported,
        )
    except Exception as exc:  # noqa: BLE001 - reported for this run, never raised into the batch
        return SimulationResult(scenario=name, seed=request.seed, outcome="error", error=defect_text(exc), wall_time_s=time.perf_counter() - t0)


def _replace_meta(meta: sc.RecordMeta, **changes) -> sc.RecordMeta:
    return dataclasses.replace(meta, **changes)


class SumoSimulator:
    """Eclipse SUMO behind the ``fixdrive_core.protocols.Simulator`` protocol (the ``sumo`` extra).

    Raises ``PluginError`` at construction when libsumo or netconvert is missing, so a
    pipeline fails before its first run rather than with an error verdict on every run.
    """

    name = "sumo"

    def __init__(self) -> None:
        why = sumo_available()
        if why is not None:
            raise PluginError("sumo", why, hint='pip install -e ".[sumo]" (libsumo and eclipse-sumo)')

    def run(self, request: SimulationRequest) -> SimulationResult:
        return run_request(request)

    def run_many(self, requests: Sequence[SimulationRequest], executor: Any = None, *, progress: Any = None) -> list[SimulationResult]:
        ex = executor or SerialExecutor()
        return ex.map(run_request, list(requests), on_error=error_result, progress=progress)
