"""``SensedState``: what the interpreter sees at one planning tick.

The μDrive sensed variables (docs/mudrive.md, "Sensed variables": the ``yueshu`` keys that
PlanGuard's ``OnLanePlanning::envrionment_monitor`` fills on every cycle) under names that
carry their unit. The names of the fields the catalogue's conditions read are the
catalogue's ``sensed`` names (``ego_speed_kmh``, ``front_vehicle_distance_m``, ...; a test
keeps the two in step); the other fields complete §2.1 for planners and for future catalogue
entries.

Conventions (the language's units, catalogue module docstring):

* speeds in km/h (the backend reads m/s: ``mudrive.parameters.kmh_to_mps``), distances in
  metres, accelerations in m/s²;
* a distance is ``inf`` when there is nothing of that kind (the backend's ``DBL_MAX``), and
  ``0`` for the junction distance while inside a junction; a speed is 0 when there is
  nothing;
* colours and turn types are words (``"red"``, ``"left"``); ``black`` means no light or no
  active signal.

A ``SensedState`` is a frozen, slotted dataclass: building one costs a constructor call and
one validation loop (NaN and enum checks, no copies). ``replace(**changes)`` derives the
next tick's state.

Adapters: ``from_lawbreaker_trace`` turns a trace of LawBreaker signals (an
``stlrobust.Trace`` such as ``fixdrive_core.records.to_trace`` produces) into one state per
sample; ``fixdrive_core.sensing.sensed_state`` turns a scene of the shared scene model into
one (it lives there because mudrive never imports fixdrive_core).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import MudriveError
from .parameters import KMH_PER_MPS

__all__ = [
    "SensedState",
    "SensedStateError",
    "TRAFFIC_LIGHT_COLORS",
    "TURN_TYPES",
    "SENSED_UNITS",
    "from_lawbreaker_trace",
    "lawbreaker_columns",
    "LAWBREAKER_SENSED",
    "LAWBREAKER_MEASURED",
    "LAWBREAKER_STAND_INS",
    "LAWBREAKER_EVERYWHERE",
    "states_from_columns",
    "states_from_rows",
    "FIELD_NAMES",
    "LAWBREAKER_STOPPED_KMH",
]

INF = math.inf

# Enum values, in the order of the backend codes (trafficlight_color 0..3, interaction_zwlx 0..2).
TRAFFIC_LIGHT_COLORS: tuple[str, ...] = ("black", "green", "yellow", "red")
TURN_TYPES: tuple[str, ...] = ("none", "left", "right")
_ENUMS: dict[str, tuple[str, ...]] = {"traffic_light_color": TRAFFIC_LIGHT_COLORS, "turn_type": TURN_TYPES}


class SensedStateError(MudriveError, ValueError):
    """A sensed state with a NaN, a wrong type or an unknown enum value (names the field)."""

    def __init__(self, message: str, *, field: str | None = None, index: int | None = None, hint: str | None = None) -> None:
        super().__init__(message, hint=hint)
        self.field = field
        self.index = index

    def to_dict(self) -> dict[str, Any]:
        out = super().to_dict()
        out.update(field=self.field, index=self.index)
        return out


@dataclass(frozen=True, slots=True)
class SensedState:
    """The sensed variables of one tick (docs/interpreter.md §6), units in the names.

    Every field has the value it takes when nothing of its kind is sensed, so
    ``SensedState()`` is "an empty road": no obstacles, no light, not in a lane.
    """

    # ego (vehicle_state linear_velocity / linear_acceleration)
    ego_speed_kmh: float = 0.0
    ego_acceleration_mps2: float = 0.0
    # map: lane (is_lane, is_fast_lane) and junction (is_intercation, intersection_dis)
    in_lane: bool = False
    in_fast_lane: bool = False
    in_junction: bool = False
    junction_distance_m: float = INF
    # traffic light ahead (traffic_light_dis, trafficlight_color, whether_trafficlight)
    traffic_light_distance_m: float = INF
    traffic_light_color: str = "black"
    junction_has_traffic_light: bool = False
    # signs and zones ahead (stop_dis, yield_dis, cross_dis, keepclear_dis)
    stop_sign_distance_m: float = INF
    yield_sign_distance_m: float = INF
    crosswalk_distance_m: float = INF
    keep_clear_distance_m: float = INF
    # the path's turn at the junction or light ahead (interaction_zwlx)
    turn_type: str = "none"
    # nearest vehicles (v_{f,b,l,r}_dis / _speed; the backend reads m/s)
    front_vehicle_distance_m: float = INF
    front_vehicle_speed_kmh: float = 0.0
    back_vehicle_distance_m: float = INF
    back_vehicle_speed_kmh: float = 0.0
    left_vehicle_distance_m: float = INF
    left_vehicle_speed_kmh: float = 0.0
    right_vehicle_distance_m: float = INF
    right_vehicle_speed_kmh: float = 0.0
    # nearest pedestrians and cyclists (r_{f,b,l,r}_dis / _speed)
    front_pedestrian_distance_m: float = INF
    front_pedestrian_speed_kmh: float = 0.0
    back_pedestrian_distance_m: float = INF
    back_pedestrian_speed_kmh: float = 0.0
    left_pedestrian_distance_m: float = INF
    left_pedestrian_speed_kmh: float = 0.0
    right_pedestrian_distance_m: float = INF
    right_pedestrian_speed_kmh: float = 0.0
    # nearest static obstacles of any type (o_{f,b,l,r}_dis)
    front_static_obstacle_distance_m: float = INF
    back_static_obstacle_distance_m: float = INF
    left_static_obstacle_distance_m: float = INF
    right_static_obstacle_distance_m: float = INF
    # the nearest oncoming vehicle: ahead (bearing within 90°), heading against the ego (within 45° of
    # the reverse heading), moving; its gap, speed and the time it takes to close the gap at that speed
    # (Grammer.txt's find_obstacle(vehicle, front, opposite, ...); the backend has no key for it)
    oncoming_vehicle_distance_m: float = INF
    oncoming_vehicle_speed_kmh: float = 0.0
    oncoming_vehicle_time_s: float = INF
    # the junction is congested (is_jam)
    junction_jammed: bool = False
    # weather (rain, snow, fog, cloud; weather.txt)
    raining: bool = False
    snowing: bool = False
    foggy: bool = False
    cloudy: bool = False
    # how far one sees (the scene's visibility, m); inf when nothing limits it or it is not reported
    visibility_m: float = INF
    # the planner's own state (FLAGS_is_e_stop, is_change_lane, is_borrow_lane, is_pull_over)
    ego_stopped: bool = False
    lane_following: bool = False
    changing_lane: bool = False
    borrowing_lane: bool = False
    pulling_over: bool = False
    # the nearest obstacle of any kind ahead (the catalogue's ``obstacle_distance_leq``; the
    # backend has no single key, §2.3): a planner that measures it passes it; None (the
    # default) derives it, min(front vehicle, pedestrian/cyclist, static obstacle)
    front_obstacle_distance_m: float | None = None

    def __post_init__(self) -> None:
        if self.front_obstacle_distance_m is None:
            object.__setattr__(
                self,
                "front_obstacle_distance_m",
                min(self.front_vehicle_distance_m, self.front_pedestrian_distance_m, self.front_static_obstacle_distance_m),
            )
        # one cheap pass: NaN and enum checks (a NaN would make every comparison false)
        for name in _NUMBER_FIELDS:
            value = getattr(self, name)
            if value != value:
                raise SensedStateError(f"sensed state: {name} is NaN", field=name, hint="use inf for 'nothing sensed'")
        if self.traffic_light_color not in TRAFFIC_LIGHT_COLORS:
            raise _bad_enum("traffic_light_color", self.traffic_light_color)
        if self.turn_type not in TURN_TYPES:
            raise _bad_enum("turn_type", self.turn_type)

    # ------------------------------------------------------------------ derived
    @property
    def ego_speed_mps(self) -> float:
        return self.ego_speed_kmh / KMH_PER_MPS

    def replace(self, **changes: Any) -> "SensedState":
        """This state with ``changes``. A derived ``front_obstacle_distance_m`` (one equal
        to the min of the three front distances) is derived again from the new values
        unless ``changes`` gives it."""
        if "front_obstacle_distance_m" not in changes and self.front_obstacle_distance_m == min(
            self.front_vehicle_distance_m, self.front_pedestrian_distance_m, self.front_static_obstacle_distance_m
        ):
            changes["front_obstacle_distance_m"] = None
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        return {name: getattr(self, name) for name in FIELD_NAMES}

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *, index: int | None = None) -> "SensedState":
        """A state from ``{field: value}`` (missing fields take their defaults).

        Unknown names and values of the wrong type are errors that name the field and
        suggest the closest name; ``"true"``/``"false"``, ``"inf"`` and numbers in text
        (a CSV cell) are accepted.
        """
        kwargs: dict[str, Any] = {}
        where = "" if index is None else f"state {index}: "
        for name, raw in values.items():
            kind = _KINDS.get(name)
            if kind is None:
                close = difflib.get_close_matches(str(name), list(FIELD_NAMES), n=1)
                raise SensedStateError(
                    f"{where}unknown sensed variable {name!r}",
                    field=str(name),
                    index=index,
                    hint=f"did you mean {close[0]!r}?" if close else "see mudrive.state.SensedState for the names",
                )
            kwargs[name] = _coerce(kind, name, raw, where, index)
        try:
            return cls(**kwargs)
        except SensedStateError as exc:
            exc.index = index
            if where:
                exc.message = where + exc.message
                exc.args = (exc.message,)
            raise


def _bad_enum(name: str, value: Any) -> SensedStateError:
    return SensedStateError(
        f"sensed state: {name} is {value!r}",
        field=name,
        hint="expected one of " + ", ".join(_ENUMS[name]),
    )


FIELD_NAMES: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(SensedState))
_KINDS: dict[str, str] = {
    f.name: ("enum" if f.name in _ENUMS else "bool" if isinstance(f.default, bool) else "number")
    for f in dataclasses.fields(SensedState)
}
_NUMBER_FIELDS: tuple[str, ...] = tuple(n for n, k in _KINDS.items() if k == "number")

SENSED_UNITS: dict[str, str] = {
    name: (
        "km/h" if name.endswith("_kmh") else
        "s" if name.endswith("_s") else
        "m/s^2" if name.endswith("_mps2") else
        "m" if name.endswith("_m") else
        "enum" if kind == "enum" else
        "bool"
    )
    for name, kind in _KINDS.items()
}


def _coerce(kind: str, name: str, raw: Any, where: str, index: int | None) -> Any:
    if kind == "enum":
        if isinstance(raw, str):
            return raw
        raise SensedStateError(f"{where}{name} must be a word, got {raw!r}", field=name, index=index, hint="one of " + ", ".join(_ENUMS[name]))
    if kind == "bool":
        if isinstance(raw, bool):
            return raw
        if isinstance(raw, str) and raw.strip().lower() in ("true", "false", "1", "0"):
            return raw.strip().lower() in ("true", "1")
        if isinstance(raw, (int, float)) and raw in (0, 1):
            return bool(raw)
        raise SensedStateError(f"{where}{name} must be true or false, got {raw!r}", field=name, index=index)
    if isinstance(raw, bool) or not isinstance(raw, (int, float, str)):
        raise SensedStateError(f"{where}{name} must be a number, got {raw!r}", field=name, index=index)
    try:
        value = float(raw)
    except ValueError:
        raise SensedStateError(f"{where}{name} must be a number, got {raw!r}", field=name, index=index) from None
    return value


# ----------------------------------------------------------------------------- LawBreaker

# LawBreaker's laws call the ego stopped below 0.5 km/h (law38 ``speed < 0.5``, law53).
LAWBREAKER_STOPPED_KMH = 0.5
# LawBreaker's light colour codes (Apollo TrafficLight.Color: UNKNOWN 0, RED 1, YELLOW 2,
# GREEN 3, BLACK 4) -> the μDrive colour words.
_LB_COLORS = {0: "black", 1: "red", 2: "yellow", 3: "green", 4: "black"}
_LB_TURNS = {0: "none", 1: "left", 2: "right"}

# The LawBreaker signals the adapter reads (stlrobust.dialects.lawbreaker.signals.LAWBREAKER_SIGNALS names).
LAWBREAKER_INPUTS: tuple[str, ...] = (
    "speed",
    "acc",
    "currentLane.number",
    "junctionAhead",
    "stoplineAhead",
    "signalAhead",
    "trafficLightAhead.color",
    "stopSignAhead",
    "crosswalkAhead",
    "direction",
    "NPCAhead",
    "NPCAhead.speed",
    "isTrafficJam",
    "isLaneChanging",
    "rain",
    "snow",
    "fog",
)


# LawBreaker signal -> the sensed variables ``lawbreaker_columns`` derives from it (a sensed
# variable only, not the flags derived from sensed variables: ``ego_stopped`` is ``ego_speed_kmh``
# below 0.5 km/h, ``lane_following`` is ``in_lane`` and not ``changing_lane``). ``currentLane.number``
# is the number of lanes of the ego's road, 0 in a junction (LAWBREAKER_SIGNALS): it says whether
# the ego is in a junction or a lane, never which lane, so it gives no ``in_fast_lane``
# (``fixdrive_core.sensing`` likewise derives ``in_lane`` from the lane count and ``in_fast_lane``
# from the road's own fast-lane flag). A test perturbs each signal and checks its variables move.
LAWBREAKER_MEASURED: dict[str, tuple[str, ...]] = {
    "speed": ("ego_speed_kmh",),
    "acc": ("ego_acceleration_mps2",),
    "trafficLightAhead.color": ("traffic_light_color",),
    "signalAhead": ("traffic_light_distance_m",),
    "stoplineAhead": ("traffic_light_distance_m",),
    "stopSignAhead": ("stop_sign_distance_m",),
    "crosswalkAhead": ("crosswalk_distance_m",),
    "junctionAhead": ("junction_distance_m",),
    "currentLane.number": ("in_junction", "in_lane"),
    "direction": ("turn_type",),
    "NPCAhead": ("front_vehicle_distance_m",),
    "NPCAhead.speed": ("front_vehicle_speed_kmh",),
    "isTrafficJam": ("junction_jammed",),
    "isLaneChanging": ("changing_lane",),
    "rain": ("raining",),
    "snow": ("snowing",),
    "fog": ("foggy",),
    "visibility": ("visibility_m",),
}

# LawBreaker signal -> sensed variables that measure the same thing where the adapter has no column
# for it: a stop line ahead is a light's or a stop sign's, the junction ahead at 0 m is the junction
# the ego is in, a road of two or more lanes (law44's ``currentLane.number >= 2``) is where there is
# a fast lane to be in, fog is what limits the visibility a law reads (and the other way round), and
# NearestNPC and the priority flags have no omnidirectional sensed variable, so the nearest-ahead
# ones stand in for them. ``dest`` (the destination reached) has none.
LAWBREAKER_STAND_INS: dict[str, tuple[str, ...]] = {
    "stoplineAhead": ("stop_sign_distance_m",),
    "junctionAhead": ("in_junction",),
    "currentLane.number": ("in_fast_lane",),
    "NearestNPC": (
        "front_obstacle_distance_m", "front_vehicle_distance_m", "left_vehicle_distance_m", "right_vehicle_distance_m",
        "oncoming_vehicle_distance_m", "oncoming_vehicle_time_s",
    ),
    "PriorityNPCAhead": ("front_vehicle_distance_m",),
    "PriorityPedsAhead": ("front_obstacle_distance_m",),
    "fog": ("visibility_m",),
    "visibility": ("foggy",),
    "dest": (),
}

# Sensed variables that hold on every tick of ordinary driving: a guard on one would act everywhere
# (as a visibility guard would in clear weather, docs/repair.md), so the repair search builds none.
LAWBREAKER_EVERYWHERE: frozenset[str] = frozenset({"in_lane"})

# LawBreaker signal -> every sensed variable that measures it, the derived ones first, less those
# that hold everywhere: the table the repair search builds a law's conditions from
# (``fixdrive_core.search.conditions_for``).
LAWBREAKER_SENSED: dict[str, tuple[str, ...]] = {
    signal: tuple(
        v for v in LAWBREAKER_MEASURED.get(signal, ()) + LAWBREAKER_STAND_INS.get(signal, ()) if v not in LAWBREAKER_EVERYWHERE
    )
    for signal in (*LAWBREAKER_MEASURED, *(s for s in LAWBREAKER_STAND_INS if s not in LAWBREAKER_MEASURED))
}


def lawbreaker_columns(trace: Any, *, none_beyond_m: float | None = None) -> dict[str, np.ndarray]:
    """The sensed variables of every sample of a trace of LawBreaker signals, as columns.

    ``trace`` is an ``stlrobust.Trace`` holding at least ``LAWBREAKER_INPUTS`` (what
    ``fixdrive_core.records.to_trace`` produces, either profile). Numbers are float arrays,
    flags bool arrays, enums arrays of words. The mapping (LawBreaker names from
    docs/records.md §4; ``LAWBREAKER_MEASURED`` is its table):

    * ``ego_speed_kmh`` = ``speed`` (km/h); ``ego_acceleration_mps2`` = ``acc``;
      ``ego_stopped`` = ``speed < 0.5`` km/h (LawBreaker's own "stopped" threshold);
    * ``in_junction`` = ``currentLane.number == 0`` (LawBreaker counts 0 lanes inside a
      junction); ``in_lane`` = ``currentLane.number > 0``; ``junction_distance_m`` =
      ``junctionAhead``, 0 inside a junction;
    * ``traffic_light_distance_m`` = ``stoplineAhead`` while ``signalAhead`` holds (the
      stop line of the light ahead), else inf; ``traffic_light_color`` from
      ``trafficLightAhead.color`` (red 1, yellow 2, green 3; unknown, black or no signal
      ahead give ``black``); ``junction_has_traffic_light`` = ``signalAhead``;
    * ``stop_sign_distance_m`` = ``stopSignAhead``; ``crosswalk_distance_m`` =
      ``crosswalkAhead``; ``turn_type`` from ``direction`` (0 none, 1 left, 2 right);
    * ``front_vehicle_distance_m`` = ``NPCAhead``; ``front_vehicle_speed_kmh`` =
      3.6 × ``NPCAhead.speed`` (m/s in LawBreaker);
    * ``junction_jammed`` = ``isTrafficJam``; ``changing_lane`` = ``isLaneChanging``;
      ``lane_following`` = in a lane and not changing lanes;
    * ``raining``/``snowing``/``foggy`` = ``rain``/``snow``/``fog`` > 0; ``visibility_m`` =
      ``visibility`` when the trace has it.

    LawBreaker has no signal for the vehicles beside or behind the ego, for static
    obstacles or pedestrians by sector, or for the fast lane: those fields keep their
    "nothing sensed" defaults. LawBreaker's own profile writes 200 m (map features) and
    1000 m (agents) for "none"; pass ``none_beyond_m=200`` to read distances at or beyond
    that as inf (the ``corrected`` profile already gives inf).
    """
    missing = [name for name in LAWBREAKER_INPUTS if name not in trace]
    if missing:
        raise SensedStateError(
            "the trace lacks the LawBreaker signal(s) " + ", ".join(repr(m) for m in missing),
            field=missing[0],
            hint="build it with fixdrive_core.records.to_trace (or name the columns as stlrobust.LAWBREAKER_SIGNALS does)",
        )
    col = {name: np.asarray(trace[name], dtype=np.float64) for name in LAWBREAKER_INPUTS}

    def dist(name: str) -> np.ndarray:
        v = col[name].copy()
        if none_beyond_m is not None:
            v[v >= none_beyond_m] = INF
        return v

    lanes = col["currentLane.number"]
    in_junction = lanes == 0.0
    signal = col["signalAhead"] > 0.5
    codes = np.rint(col["trafficLightAhead.color"]).astype(np.int64)
    colors = np.array([_LB_COLORS.get(int(c), "black") for c in codes], dtype=object)
    colors[~signal] = "black"
    turns = np.array([_LB_TURNS.get(int(c), "none") for c in np.rint(col["direction"]).astype(np.int64)], dtype=object)
    speed = col["speed"].copy()
    changing = col["isLaneChanging"] > 0.5
    out = {
        "ego_speed_kmh": speed,
        "ego_acceleration_mps2": col["acc"].copy(),
        "ego_stopped": speed < LAWBREAKER_STOPPED_KMH,
        "in_junction": in_junction,
        "in_lane": lanes > 0.0,
        "junction_distance_m": np.where(in_junction, 0.0, dist("junctionAhead")),
        "traffic_light_distance_m": np.where(signal, dist("stoplineAhead"), INF),
        "traffic_light_color": colors,
        "junction_has_traffic_light": signal,
        "stop_sign_distance_m": dist("stopSignAhead"),
        "crosswalk_distance_m": dist("crosswalkAhead"),
        "turn_type": turns,
        "front_vehicle_distance_m": dist("NPCAhead"),
        "front_vehicle_speed_kmh": col["NPCAhead.speed"] * KMH_PER_MPS,
        "junction_jammed": col["isTrafficJam"] > 0.5,
        "changing_lane": changing,
        "lane_following": (lanes > 0.0) & ~changing,
        "raining": col["rain"] > 0.0,
        "snowing": col["snow"] > 0.0,
        "foggy": col["fog"] > 0.0,
    }
    if "visibility" in trace:  # optional: LawBreaker's visibility (m), when the trace has it
        out["visibility_m"] = np.asarray(trace["visibility"], dtype=np.float64).copy()
    return out


def states_from_columns(columns: Mapping[str, Any]) -> tuple[SensedState, ...]:
    """One state per row of ``{field: column}`` (columns of one length; others default)."""
    names = list(columns)
    if not names:
        return ()
    n = len(columns[names[0]])
    for name in names:
        if _KINDS.get(name) is None:
            raise SensedStateError(f"unknown sensed variable {name!r}", field=name)
        if len(columns[name]) != n:
            raise SensedStateError(f"column {name!r} has {len(columns[name])} values, expected {n}", field=name)
    lists = {name: _python_values(name, columns[name]) for name in names}
    return tuple(SensedState(**{name: lists[name][i] for name in names}) for i in range(n))


def _python_values(name: str, column: Any) -> list[Any]:
    kind = _KINDS[name]
    if kind == "bool":
        return [bool(v) for v in column]
    if kind == "enum":
        return [str(v) for v in column]
    return [float(v) for v in column]


def from_lawbreaker_trace(trace: Any, *, none_beyond_m: float | None = None) -> tuple[SensedState, ...]:
    """One ``SensedState`` per sample of a trace of LawBreaker signals (see ``lawbreaker_columns``)."""
    return states_from_columns(lawbreaker_columns(trace, none_beyond_m=none_beyond_m))


def states_from_rows(rows: Iterable[Mapping[str, Any]]) -> tuple[SensedState, ...]:
    """States from rows of ``{field: value}`` (a CSV or JSON-lines file); errors name the row."""
    return tuple(SensedState.from_mapping(row, index=i) for i, row in enumerate(rows))
