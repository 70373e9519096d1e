"""Scene -> ``mudrive.SensedState``: what the μDrive interpreter senses in a scene.

The dependency runs this way (fixdrive_core builds on mudrive; mudrive never imports
fixdrive_core). The derivation follows PlanGuard's ``OnLanePlanning::envrionment_monitor``
(docs/interpreter.md §6) as far as a scene without a map allows:

* ego: speed (m/s -> km/h), acceleration; ``ego_stopped`` below 0.5 km/h (the threshold
  LawBreaker's laws use for "stopped");
* road: lane, fast lane, junction distance (0 inside), stop sign, crosswalk, jam and the
  turn from ``Scene.road`` (``RoadContext``) and ``Ego.planned_turn``; a scene with no
  road context reads "not in a lane, nothing ahead";
* the traffic light ahead: the light whose stop line is nearest (its distance and colour);
  Apollo's UNKNOWN and BLACK read ``black``;
* agents, sorted into sectors by the bearing of their centre in the ego frame: front within
  15° of the heading (within 90° while the ego is inside a junction: the backend takes "any
  obstacle while in a junction"), back beyond 135°, otherwise left or right by the sign of
  the cross product. Vehicles, pedestrians / cyclists and static obstacles (``is_static``
  or speed 0, any type; a stopped vehicle is both) each get the nearest per sector; the distance is polygon to polygon (or the producer's
  ``distance_to_ego_m``).
* the nearest oncoming vehicle (``oncoming_vehicle``): a vehicle ahead of the ego (its centre
  in front of the ego's lateral axis), heading against it (within 45° of the reverse heading)
  and moving (≥ 0.5 m/s, Apollo's ``static_obstacle_speed_threshold``), in any lane: its gap,
  its speed and gap / speed, the seconds it takes to close the gap (the traffic a left turn
  yields to; Grammer.txt's ``find_obstacle(vehicle, front, opposite, ...)``);
* weather: ``raining`` / ``snowing`` / ``foggy`` when the intensity is > 0; ``visibility_m``
  the scene's visibility.
"""

from __future__ import annotations

import dataclasses
import math
import operator
from collections import deque
from collections.abc import Mapping, Sequence
from itertools import repeat

from mudrive.parameters import KMH_PER_MPS
from mudrive.state import FIELD_NAMES, TRAFFIC_LIGHT_COLORS, TURN_TYPES, SensedState

from .records.geometry import box_corners, polygon_distance
from .scene import AgentType, LightColor, PlannedTurn, Scene

__all__ = [
    "sensed_state",
    "sensed_states",
    "SensedStateBuilder",
    "SECTOR_FIELDS",
    "STOPPED_KMH",
    "FRONT_HALF_ANGLE_DEG",
    "BACK_HALF_ANGLE_DEG",
]

STOPPED_KMH = 0.5
FRONT_HALF_ANGLE_DEG = 15.0  # OLP: front = within 15° of the heading
BACK_HALF_ANGLE_DEG = 45.0  # OLP: back = within 45° behind
JUNCTION_FRONT_HALF_ANGLE_DEG = 90.0

_COLORS = {LightColor.RED: "red", LightColor.YELLOW: "yellow", LightColor.GREEN: "green"}
_TURNS = {PlannedTurn.LEFT: "left", PlannedTurn.RIGHT: "right"}
_KEYS = {
    (side, kind): (f"{side}_{kind}_distance_m", f"{side}_{kind}_speed_kmh")
    for side in ("front", "back", "left", "right")
    for kind in ("vehicle", "pedestrian", "static_obstacle")
}


# The per-sector agent fields in one fixed order (vehicles, then pedestrians and cyclists, each
# front / back / left / right as distance and speed; then the static obstacles' distances): the
# order of ``SensedState``'s fields and of the simulator's ``kernels.sector_scan`` output.
SECTOR_FIELDS: tuple[str, ...] = tuple(
    name
    for kind in ("vehicle", "pedestrian")
    for side in ("front", "back", "left", "right")
    for name in (f"{side}_{kind}_distance_m", f"{side}_{kind}_speed_kmh")
) + tuple(f"{side}_static_obstacle_distance_m" for side in ("front", "back", "left", "right"))


# an oncoming vehicle heads within 45° of the reverse of the ego's heading and moves (Apollo's
# static_obstacle_speed_threshold, 0.5 m/s)
ONCOMING_HEADING_COS = -math.cos(math.radians(45.0))
ONCOMING_MIN_SPEED_MPS = 0.5
_NO_ONCOMING = (math.inf, 0.0, math.inf)


def oncoming_vehicle(ex: float, ey: float, heading: float, vehicles) -> tuple[float, float, float]:  # type: ignore[no-untyped-def]
    """(gap m, speed km/h, gap / speed s) of the nearest oncoming vehicle, or (inf, 0, inf).

    ``vehicles``: (x, y, heading, speed m/s, gap m) of every vehicle (see the module
    docstring for "oncoming"). The simulator passes its per-tick rows, the scene path its agents.
    """
    best = _NO_ONCOMING
    ch, sh = math.cos(heading), math.sin(heading)
    for x, y, h, v, gap in vehicles:
        if v < ONCOMING_MIN_SPEED_MPS or (x - ex) * ch + (y - ey) * sh <= 0.0 or math.cos(h - heading) > ONCOMING_HEADING_COS:
            continue
        if gap < best[0]:
            best = (gap, v * KMH_PER_MPS, gap / v)
    return best


def _or_inf(value: float | None) -> float:
    return math.inf if value is None else float(value)


def _sector(scene: Scene, x: float, y: float, in_junction: bool) -> str:
    ego = scene.ego.box
    dx, dy = x - ego.x_m, y - ego.y_m
    bearing = math.degrees(math.atan2(dy, dx) - ego.heading_rad)
    bearing = (bearing + 180.0) % 360.0 - 180.0
    front = JUNCTION_FRONT_HALF_ANGLE_DEG if in_junction else FRONT_HALF_ANGLE_DEG
    if abs(bearing) <= front:
        return "front"
    if abs(bearing) >= 180.0 - BACK_HALF_ANGLE_DEG:
        return "back"
    return "left" if bearing > 0 else "right"


def sensed_state(scene: Scene, agent_values: Mapping[str, float] | None = None) -> SensedState:
    """The μDrive sensed state of one scene (see the module docstring).

    ``agent_values``: the per-sector agent entries (``front_vehicle_distance_m``,
    ``front_vehicle_speed_kmh``, ...) when the producer has already derived them from its own
    arrays by the rules above (the simulator does, every tick); ``scene.agents`` is then not read.
    """
    road = scene.road
    ego = scene.ego
    in_junction = bool(road.in_junction)
    values: dict[str, object] = {
        "ego_speed_kmh": ego.speed_mps * KMH_PER_MPS,
        "ego_acceleration_mps2": ego.accel_mps2,
        "ego_stopped": ego.speed_mps * KMH_PER_MPS < STOPPED_KMH,
        "in_junction": in_junction,
        "in_lane": bool(road.lane_number) or ego.lane_id is not None,
        "in_fast_lane": bool(road.is_fast_lane),
        "junction_distance_m": 0.0 if in_junction else _or_inf(road.junction_ahead_m),
        "stop_sign_distance_m": _or_inf(road.stop_sign_ahead_m),
        "crosswalk_distance_m": _or_inf(road.crosswalk_ahead_m),
        "junction_jammed": bool(road.is_traffic_jam),
        "turn_type": _TURNS.get(ego.planned_turn, "none"),
        "raining": scene.weather.rain > 0.0,
        "snowing": scene.weather.snow > 0.0,
        "foggy": scene.weather.fog > 0.0,
        "visibility_m": float(scene.weather.visibility_m),
    }
    known = [tl for tl in scene.traffic_lights if tl.stop_line_distance_m is not None]
    if known:
        light = min(known, key=lambda tl: tl.stop_line_distance_m)  # type: ignore[arg-type, return-value]
        values["traffic_light_distance_m"] = float(light.stop_line_distance_m)  # type: ignore[arg-type]
        values["traffic_light_color"] = _COLORS.get(light.color, "black")
        values["junction_has_traffic_light"] = True
    if agent_values is not None:
        values.update(agent_values)
    if scene.agents and (agent_values is None or "oncoming_vehicle_distance_m" not in agent_values):
        ego_poly = None
        moving = []
        for agent in scene.agents:
            if agent.type is not AgentType.VEHICLE:
                continue
            box = agent.box
            if agent.distance_to_ego_m is not None:
                gap = float(agent.distance_to_ego_m)
            else:
                if ego_poly is None:
                    ego_poly = box_corners(ego.box)
                gap = float(polygon_distance(ego_poly, box_corners(box)))
            moving.append((box.x_m, box.y_m, box.heading_rad, agent.speed_mps, gap))
        found = oncoming_vehicle(ego.box.x_m, ego.box.y_m, ego.box.heading_rad, moving)
        values["oncoming_vehicle_distance_m"], values["oncoming_vehicle_speed_kmh"], values["oncoming_vehicle_time_s"] = found
    if agent_values is None and scene.agents:
        ego_box = ego.box
        ego_poly = None  # only for agents without the producer's distance
        ex, ey, eh = ego_box.x_m, ego_box.y_m, ego_box.heading_rad
        front_deg = JUNCTION_FRONT_HALF_ANGLE_DEG if in_junction else FRONT_HALF_ANGLE_DEG
        back_deg = 180.0 - BACK_HALF_ANGLE_DEG
        get = values.get
        for agent in scene.agents:
            box = agent.box
            # _sector, inlined: this runs for every agent on every tick of a program-driven run
            bearing = (math.degrees(math.atan2(box.y_m - ey, box.x_m - ex) - eh) + 180.0) % 360.0 - 180.0
            side = "front" if abs(bearing) <= front_deg else ("back" if abs(bearing) >= back_deg else ("left" if bearing > 0 else "right"))
            if agent.distance_to_ego_m is not None:
                gap = float(agent.distance_to_ego_m)
            else:
                if ego_poly is None:
                    ego_poly = box_corners(ego_box)
                gap = float(polygon_distance(ego_poly, box_corners(box)))
            # OLP: v_* are vehicles (moving or not), r_* pedestrians and bicycles, o_* every
            # obstacle whose speed is 0, of any type
            t = agent.type
            kind = "vehicle" if t is AgentType.VEHICLE else ("pedestrian" if t is AgentType.PEDESTRIAN or t is AgentType.CYCLIST else None)
            if kind is not None:
                key, speed_key = _KEYS[side, kind]
                if gap < get(key, math.inf):  # type: ignore[operator]
                    values[key] = gap
                    values[speed_key] = agent.speed_mps * KMH_PER_MPS
            if agent.is_static or agent.speed_mps == 0.0:
                key = _KEYS[side, "static_obstacle"][0]
                if gap < get(key, math.inf):  # type: ignore[operator]
                    values[key] = gap
    return SensedState(**values)  # type: ignore[arg-type]


def sensed_states(scenes) -> tuple[SensedState, ...]:  # type: ignore[no-untyped-def]
    """``sensed_state`` of every scene (a ``Record`` or a sequence of scenes)."""
    return tuple(sensed_state(s) for s in getattr(scenes, "scenes", scenes))


_new = object.__new__
_call = operator.call
_SETTERS = tuple(SensedState.__dict__[name].__set__ for name in FIELD_NAMES)


def _twin_and_fill() -> tuple[type | None, object]:
    """A plain class with SensedState's slots, and ``fill(o, values)`` storing the values in
    FIELD_NAMES order with ordinary attribute stores (one generated unpacking assignment).

    A filled twin then takes ``__class__ = SensedState`` (CPython allows it between classes
    of the same layout), which costs about a third of filling SensedState's own slots through
    their descriptors (``fixdrive_core.sim.scenebuild`` builds the scene the same way).
    None when SensedState's layout does not allow it; the builder then uses the descriptors.
    """
    slots = getattr(SensedState, "__slots__", None)
    if SensedState.__mro__ != (SensedState, object) or slots is None or tuple(slots) != FIELD_NAMES:
        return None, None
    twin = type("_SensedStateSlots", (), {"__slots__": tuple(slots), "__module__": __name__})
    targets = ", ".join(f"o.{name}" for name in FIELD_NAMES)
    namespace: dict[str, object] = {}
    exec(f"def fill(o, values):\n    {targets}, = values\n", namespace)  # noqa: S102 - field names from the dataclass
    probe = _new(twin)
    try:
        namespace["fill"](probe, [None] * len(FIELD_NAMES))  # type: ignore[operator]
        probe.__class__ = SensedState
    except TypeError:  # pragma: no cover
        return None, None
    return twin, namespace["fill"]


_TState, _fill = _twin_and_fill()
_INDEX = {name: k for k, name in enumerate(FIELD_NAMES)}
_LIGHT_NAMES = {int(c): _COLORS.get(c, "black") for c in LightColor}
_TURN_NAMES = {int(t): _TURNS.get(t, "none") for t in PlannedTurn}


class SensedStateBuilder:
    """``sensed_state`` for a producer that has the scene's numbers at hand rather than a ``Scene``.

    A program-driven simulator run senses every tick. ``SensedState(**values)`` goes through a
    frozen dataclass's ``__init__`` (one ``object.__setattr__`` per field) and a validation
    pass, which was most of the sensing cost. This builder fills a fresh instance's slots from a
    per-run template instead, and gives exactly the state ``sensed_state`` derives from the scene
    with the same numbers (the simulator's tests compare them on every tick). Numbers that could
    be NaN, and the two enums, are checked first; a state that fails goes through the
    constructor, so it raises ``SensedStateError`` as ``sensed_state`` does.
    """

    __slots__ = ("_template", "_sectors")

    def __init__(self, rain: float = 0.0, snow: float = 0.0, fog: float = 0.0, visibility_m: float = 100.0) -> None:
        # visibility_m: the scene's (``scene.Weather.visibility_m``, 100 m unless the weather limits it)
        defaults = {f.name: f.default for f in dataclasses.fields(SensedState)}
        defaults.update(raining=rain > 0.0, snowing=snow > 0.0, foggy=fog > 0.0, visibility_m=float(visibility_m))
        self._template = [defaults[name] for name in FIELD_NAMES]
        first = _INDEX[SECTOR_FIELDS[0]]
        # the sector fields are contiguous in SensedState: one slice assignment
        contiguous = [_INDEX[name] for name in SECTOR_FIELDS] == list(range(first, first + len(SECTOR_FIELDS)))
        self._sectors = slice(first, first + len(SECTOR_FIELDS)) if contiguous else None

    def __call__(
        self,
        ego_speed_mps: float,
        ego_accel_mps2: float,
        in_junction: bool,
        lane_number: int,
        lane_id: str | None,
        is_fast_lane: bool,
        junction_ahead_m: float | None,
        stop_sign_ahead_m: float | None,
        crosswalk_ahead_m: float | None,
        is_traffic_jam: bool,
        planned_turn: int,
        light: tuple[float, int] | None,
        sectors: Sequence[float] | None,
        oncoming: tuple[float, float, float] | None = None,
    ) -> SensedState:
        """The state of one tick: the ego's and the road context's fields as ``Scene`` carries them
        (``light`` is the nearest light's (stop-line distance, ``LightColor`` code) or None),
        ``sectors`` the values of ``SECTOR_FIELDS`` in that order (None: no agents), ``oncoming``
        what ``oncoming_vehicle`` found (None: none)."""
        vals = self._template.copy()
        kmh = ego_speed_mps * KMH_PER_MPS
        in_junction = bool(in_junction)
        junction_m = 0.0 if in_junction else _or_inf(junction_ahead_m)
        stop_m, cross_m = _or_inf(stop_sign_ahead_m), _or_inf(crosswalk_ahead_m)
        vals[_I_SPEED] = kmh
        vals[_I_ACCEL] = ego_accel_mps2
        vals[_I_IN_LANE] = bool(lane_number) or lane_id is not None
        vals[_I_FAST_LANE] = bool(is_fast_lane)
        vals[_I_IN_JUNCTION] = in_junction
        vals[_I_JUNCTION_M] = junction_m
        check = kmh + ego_accel_mps2 + junction_m + stop_m + cross_m
        if light is not None:
            vals[_I_LIGHT_M] = light_m = float(light[0])
            vals[_I_LIGHT_COLOR] = color = _LIGHT_NAMES.get(int(light[1]), "black")
            vals[_I_HAS_LIGHT] = True
            check += light_m
        else:
            color = vals[_I_LIGHT_COLOR]
        vals[_I_STOP_SIGN_M] = stop_m
        vals[_I_CROSSWALK_M] = cross_m
        vals[_I_TURN] = turn = _TURN_NAMES.get(planned_turn, "none")
        if sectors is not None:
            if self._sectors is not None:
                vals[self._sectors] = sectors
            else:  # pragma: no cover - the field order of SensedState keeps them together
                for name, value in zip(SECTOR_FIELDS, sectors):
                    vals[_INDEX[name]] = value
            check = sum(sectors, check)
        if oncoming is not None and oncoming[0] != math.inf:
            vals[_I_ONCOMING_M], vals[_I_ONCOMING_KMH], vals[_I_ONCOMING_S] = oncoming
            check += oncoming[0] + oncoming[2]
        vals[_JAMMED] = bool(is_traffic_jam)
        vals[_STOPPED] = kmh < STOPPED_KMH
        # SensedState derives it when it is not given (__post_init__, which this path skips)
        vals[_I_OBSTACLE] = min(vals[_I_FRONT_VEHICLE], vals[_I_FRONT_PEDESTRIAN], vals[_I_FRONT_STATIC])
        # a sum with a NaN in it is NaN (so is inf - inf, which the simulator's numbers, all >= 0,
        # never make; it would only cost the slower path): then, and for an enum the constructor
        # rejects, the constructor runs and raises SensedStateError as ``sensed_state`` does
        if check != check or color not in TRAFFIC_LIGHT_COLORS or turn not in TURN_TYPES:
            return SensedState(**dict(zip(FIELD_NAMES, vals)))
        if _TState is None:  # pragma: no cover - a SensedState layout the twin cannot take
            state = _new(SensedState)
            deque(map(_call, _SETTERS, repeat(state), vals), 0)
            return state
        state = _new(_TState)
        _fill(state, vals)
        state.__class__ = SensedState
        return state


(_I_SPEED, _I_ACCEL, _I_IN_LANE, _I_FAST_LANE, _I_IN_JUNCTION, _I_JUNCTION_M, _I_LIGHT_M, _I_LIGHT_COLOR, _I_HAS_LIGHT,
 _I_STOP_SIGN_M, _I_CROSSWALK_M, _I_TURN, _JAMMED, _STOPPED, _I_OBSTACLE, _I_FRONT_VEHICLE, _I_FRONT_PEDESTRIAN,
 _I_FRONT_STATIC, _I_ONCOMING_M, _I_ONCOMING_KMH, _I_ONCOMING_S) = (
    _INDEX[name]
    for name in (
        "ego_speed_kmh", "ego_acceleration_mps2", "in_lane", "in_fast_lane", "in_junction", "junction_distance_m",
        "traffic_light_distance_m", "traffic_light_color", "junction_has_traffic_light", "stop_sign_distance_m",
        "crosswalk_distance_m", "turn_type", "junction_jammed", "ego_stopped", "front_obstacle_distance_m",
        "front_vehicle_distance_m", "front_pedestrian_distance_m", "front_static_obstacle_distance_m",
        "oncoming_vehicle_distance_m", "oncoming_vehicle_speed_kmh", "oncoming_vehicle_time_s",
    )
)
