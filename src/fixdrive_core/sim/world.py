"""A scenario plus a seed becomes a :class:`World`: the static tables the tick loop reads.

Seeds jitter the scenario exactly as ``Scenario.jitter`` says (uniform ± on trigger times,
trigger positions and agent speeds) with ``numpy.random.default_rng(seed)``, so a
(scenario, seed) pair always builds the same world on every machine and executor.

Agent paths are concatenated into one table (``agent_x_m``, ...) indexed by a global arc
length ``offset + s``, so positions of all agents are one ``numpy.interp`` per quantity.
Each agent-path sample also carries its projection on the ego's route (route arc length,
lateral offset, heading alignment); crossing conflicts between each agent path and the
ego route are found once, here (the ST-boundary mapping of Apollo's
``st_boundary_mapper.cc`` reduced to a zone in each path's arc length).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..scenarios import schema as S
from .agents import AGENT_CENTRIPETAL_MPS2, BEHAVIOUR_IDM, BEHAVIOUR_SCRIPTED, BEHAVIOUR_STATIC, IDM_B_MPS2, _envelope
from .geometry import Path, project_points
from .lights import PhasePlan
from .roads import RoadWorld, RouteFeatures, RouteTable, build_road

__all__ = ["AgentStatic", "World", "build_world", "TYPE_CODES"]

TYPE_CODES = {"vehicle": 0, "pedestrian": 1, "cyclist": 2, "unknown": 3}
_DEFAULT_SIZE = {"vehicle": (5.0, 2.0), "pedestrian": (0.6, 0.6), "cyclist": (1.8, 0.7), "unknown": (1.0, 1.0)}
# an agent-path sample farther than this from the ego route has no meaningful projection
_PROJECTION_RANGE_M = 8.0


@dataclass(frozen=True)
class AgentStatic:
    """What does not change about one agent during a run."""

    id: str
    type: str
    behaviour: int
    length_m: float
    width_m: float
    route: RouteTable
    parked: bool
    mobil: bool
    desired_speed_mps: float
    # script: (trigger time or None, trigger ego s or None, target speed m/s, accel m/s²), jittered
    script: tuple[tuple[float | None, float | None, float, float], ...]
    stop_line_s_m: float | None  # its own stop line (junction approaches with a light or stop sign)
    light_id: str | None
    stop_sign: bool
    arm: str | None


@dataclass(frozen=True, eq=False)
class World:
    scenario: S.Scenario
    seed: int
    road: RoadWorld
    ego_route: RouteTable
    features: RouteFeatures
    ego_start_s_m: float
    ego_start_speed_mps: float
    destination_s_m: float
    agents: tuple[AgentStatic, ...]
    # initial agent state
    start_s_m: np.ndarray
    start_speed_mps: np.ndarray
    start_lat_m: np.ndarray
    # concatenated agent-path tables
    path_offset_m: np.ndarray  # per agent
    path_length_m: np.ndarray  # per agent
    table_g_m: np.ndarray  # global arc length of every sample
    table_x_m: np.ndarray
    table_y_m: np.ndarray
    table_h_rad: np.ndarray
    table_es_m: np.ndarray  # projection on the ego route (route arc length)
    table_el_m: np.ndarray  # signed lateral offset from the ego route (left +)
    table_align: np.ndarray  # cos(agent heading − route heading); 0 where out of range
    # crossing conflicts: one row each
    conf_agent: np.ndarray
    conf_a0_m: np.ndarray
    conf_a1_m: np.ndarray
    conf_e0_m: np.ndarray
    conf_e1_m: np.ndarray
    lights: dict[str, PhasePlan]
    agent_envelope_mps: np.ndarray  # IDM curve-speed envelope on the concatenated table
    lengths_m: np.ndarray
    widths_m: np.ndarray
    type_codes: np.ndarray
    behaviours: np.ndarray

    @property
    def n_agents(self) -> int:
        return len(self.agents)


def _u(rng: np.random.Generator, half: float) -> float:
    return float(rng.uniform(-half, half)) if half > 0 else 0.0


def build_world(scenario: S.Scenario, seed: int = 0) -> World:
    rng = np.random.default_rng(seed)
    jit = scenario.jitter
    road, ego_route, features, route_tables = _static_geometry(scenario)
    route_len = ego_route.path.length_m
    dest = scenario.ego.destination_s_m if scenario.ego.destination_s_m is not None else route_len - 10.0
    dest = min(dest, route_len - 1.0)

    agents: list[AgentStatic] = []
    start_s, start_v, start_lat = [], [], []
    tables = []
    offset = 0.0
    offsets, lengths = [], []
    for spec, table in zip(scenario.agents, route_tables):
        length, width = _DEFAULT_SIZE[spec.type]
        length = spec.length_m or length
        width = spec.width_m or width
        speed_jit = 0.0 if spec.behaviour == "static" else _u(rng, jit.speed_kmh)
        script = []
        for step in spec.script:
            t = step.at.time_s + _u(rng, jit.time_s) if step.at.time_s is not None else None
            es = step.at.ego_s_m + _u(rng, jit.distance_m) if step.at.ego_s_m is not None else None
            v = max(0.0, (step.speed_kmh + (_u(rng, jit.speed_kmh) if step.speed_kmh > 0 else 0.0)) / 3.6)
            script.append((t, es, v, step.accel_mps2))
        stop_s = road.stop_line_s(spec.route) if spec.type == "vehicle" else None
        lay = scenario.layout
        light_id = stop_sign = None
        if isinstance(lay, S.JunctionLayout) and spec.route.arm is not None and not spec.route.crossing:
            light_id = f"light_{spec.route.arm}" if spec.route.arm in lay.lights else None
            stop_sign = spec.route.arm in lay.stop_signs
        agents.append(
            AgentStatic(
                id=spec.id,
                type=spec.type,
                behaviour={"idm": BEHAVIOUR_IDM, "scripted": BEHAVIOUR_SCRIPTED, "static": BEHAVIOUR_STATIC}[spec.behaviour],
                length_m=length,
                width_m=width,
                route=table,
                parked=spec.parked,
                mobil=spec.mobil,
                desired_speed_mps=max(0.0, spec.speed_kmh / 3.6 + speed_jit / 3.6),
                script=tuple(script),
                stop_line_s_m=stop_s,
                light_id=light_id,
                stop_sign=bool(stop_sign),
                arm=spec.route.arm,
            )
        )
        s0 = spec.start_s_m + (0.0 if spec.behaviour == "static" else _u(rng, jit.distance_m))
        start_s.append(min(max(s0, 0.0), table.path.length_m))
        start_v.append(0.0 if spec.behaviour == "static" else max(0.0, (spec.speed_kmh + speed_jit) / 3.6))
        start_lat.append(spec.lateral_offset_m)
        tables.append(table.path)
        offsets.append(offset)
        lengths.append(table.path.length_m)
        offset += table.path.length_m + 10.0

    (g, x, y, h, es, el, al), conflicts, env = _agent_tables_cached(scenario, ego_route.path, tables, offsets, agents)
    lights = {}
    if isinstance(scenario.layout, S.JunctionLayout):
        shift = _u(rng, jit.light_time_s)  # one shift for the junction: the lights stay coordinated
        for arm, plan in scenario.layout.lights.items():
            lights[f"light_{arm}"] = PhasePlan(plan, shift)
    n = len(agents)
    return World(
        scenario=scenario,
        seed=seed,
        road=road,
        ego_route=ego_route,
        features=features,
        ego_start_s_m=scenario.ego.start_s_m,
        ego_start_speed_mps=scenario.ego.start_speed_kmh / 3.6,
        destination_s_m=float(dest),
        agents=tuple(agents),
        start_s_m=np.array(start_s, dtype=float),
        start_speed_mps=np.array(start_v, dtype=float),
        start_lat_m=np.array(start_lat, dtype=float),
        path_offset_m=np.array(offsets, dtype=float),
        path_length_m=np.array(lengths, dtype=float),
        table_g_m=g,
        table_x_m=x,
        table_y_m=y,
        table_h_rad=h,
        table_es_m=es,
        table_el_m=el,
        table_align=al,
        conf_agent=np.array([c[0] for c in conflicts], dtype=np.int64),
        conf_a0_m=np.array([c[1] for c in conflicts], dtype=float),
        conf_a1_m=np.array([c[2] for c in conflicts], dtype=float),
        conf_e0_m=np.array([c[3] for c in conflicts], dtype=float),
        conf_e1_m=np.array([c[4] for c in conflicts], dtype=float),
        lights=lights,
        agent_envelope_mps=env,
        lengths_m=np.array([a.length_m for a in agents], dtype=float).reshape(n),
        widths_m=np.array([a.width_m for a in agents], dtype=float).reshape(n),
        type_codes=np.array([TYPE_CODES[a.type] for a in agents], dtype=np.int64).reshape(n),
        behaviours=np.array([a.behaviour for a in agents], dtype=np.int64).reshape(n),
    )


_TABLE_CACHE: dict[str, tuple] = {}
_GEOMETRY_CACHE: dict[str, tuple] = {}


def _static_geometry(scenario: S.Scenario):
    """Road, ego route, its features and every agent's route table: seed-independent, built once per process."""
    key = scenario.model_dump_json(include={"layout", "ego", "agents"})
    hit = _GEOMETRY_CACHE.get(key)
    if hit is None:
        road = build_road(scenario.layout)
        ego_route = road.route(scenario.ego.route)
        features = road.features(ego_route, scenario.ego.route)
        hit = (road, ego_route, features, tuple(road.route(a.route) for a in scenario.agents))
        if len(_GEOMETRY_CACHE) > 64:
            _GEOMETRY_CACHE.clear()
        _GEOMETRY_CACHE[key] = hit
    return hit


def _agent_tables_cached(scenario: S.Scenario, route: Path, paths, offsets, agents):
    """The agent tables depend on the scenario's geometry only, not on the seed: built once per process."""
    key = scenario.model_dump_json(include={"layout", "ego", "agents"})
    hit = _TABLE_CACHE.get(key)
    if hit is None:
        tables, conflicts = _agent_tables(route, paths, offsets, agents, scenario.ego)
        env = _envelopes(paths, agents, tables[0])
        hit = (tables, conflicts, env)
        if len(_TABLE_CACHE) > 64:
            _TABLE_CACHE.clear()
        _TABLE_CACHE[key] = hit
    return hit


def _envelopes(paths: list[Path], agents: list[AgentStatic], table_g: np.ndarray) -> np.ndarray:
    if not paths:
        return np.full(len(table_g), np.inf)
    out = []
    for p, a in zip(paths, agents):
        v_curve = np.sqrt(AGENT_CENTRIPETAL_MPS2 / np.maximum(np.abs(p.kappa_per_m), 1e-4))
        out.append(_envelope(p.s_m, np.minimum(v_curve, a.route.speed_limit_mps), IDM_B_MPS2))
    return np.concatenate(out)


def _agent_tables(route: Path, paths: list[Path], offsets: list[float], agents: list[AgentStatic], ego: S.EgoSpec):
    if not paths:
        empty = np.array([0.0, 1.0])
        z = np.zeros(2)
        return (empty, z, z, z, z, z + 99.0, z), []
    cols: list[list[np.ndarray]] = [[] for _ in range(7)]
    conflicts = []
    for i, (p, off) in enumerate(zip(paths, offsets)):
        es, el, hr, dist = project_points(route, p.x_m, p.y_m)
        # beyond the route's ends the nearest sample is an end point, not a projection
        dist = np.maximum(dist, np.abs(el))
        align = np.cos(p.heading_rad - hr)
        near = dist < _PROJECTION_RANGE_M
        el_store = np.where(near, el, 99.0)
        al_store = np.where(near, align, 0.0)
        cols[0].append(off + p.s_m)
        cols[1].append(p.x_m)
        cols[2].append(p.y_m)
        cols[3].append(p.heading_rad)
        cols[4].append(es)
        cols[5].append(el_store)
        cols[6].append(al_store)
        a = agents[i]
        r_agent = 0.5 * math.hypot(a.length_m, a.width_m)
        reach = ego.width_m / 2 + r_agent + 0.3
        crossing = (np.abs(el) < reach) & (dist < reach + 0.5) & (np.abs(align) < 0.9)
        if crossing.any():
            edges = np.flatnonzero(np.diff(np.concatenate([[0], crossing.astype(np.int8), [0]])))
            for lo, hi in zip(edges[::2], edges[1::2]):
                seg_es = es[lo:hi]
                pad = ego.length_m / 2 + r_agent + 0.3
                conflicts.append(
                    (i, float(p.s_m[lo]) - 0.5, float(p.s_m[hi - 1]) + 0.5, float(seg_es.min()) - pad, float(seg_es.max()) + pad)
                )
    return tuple(np.concatenate(c) for c in cols), conflicts
