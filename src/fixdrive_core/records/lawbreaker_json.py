"""LawBreaker / LGSVL JSON records -> ``Record`` of scenes.

The format is the one LawBreaker's bridge writes (``bridge/lgsvl_method.py``) and its
``TracePreprocess.py`` reads; docs/records.md §3 describes it. A top
level object with ``time``, ``weather``, ``ego``, ``AgentNames``, ... and ``trace``: one
state per localisation message with ``timestamp`` (the localisation
``header.sequence_num``), ``ego`` (pose, size, ``Chasis``, ``currentLane``, the map
distances and manoeuvre flags), ``truth`` (``obsList`` and the names of ``NPCAhead``,
``NearestNPC``, ``NPCOpposite``) and ``traffic_lights``.

What the bridge decided with its map (which vehicle is ``NPCAhead``, the lane-change and
priority flags) cannot be recomputed without that map, so it travels in ``Scene.extras``
under the LawBreaker signal names; ``fixdrive_core.records.signals`` uses it as is.

Every field LawBreaker reads is checked: a missing or ill-typed one is a ``RecordError``
naming its JSON path (``trace[12].ego.Chasis.speed``). Time stamps out of order are an error
unless ``reorder=True`` (then the states are sorted and a warning is recorded in
``Record.meta.warnings``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from ..scene import (
    Agent,
    Box,
    Ego,
    LightColor,
    PlannedTurn,
    Record,
    RecordMeta,
    RoadContext,
    Scene,
    TrafficLightState,
    TurnSignal,
    Weather,
)
from . import _fastjson
from ._gc import gc_paused
from .apollo_codes import EGO_GPS_OFFSET_M, OBSTACLE_AGENT_TYPES, UNKNOWN_UNMOVABLE
from .errors import RecordError

__all__ = ["read_lawbreaker_json", "parse_lawbreaker_json", "from_lawbreaker_dict", "EGO_GPS_OFFSET_M", "NO_FEATURE_M"]

# The bridge writes 200 for "no crosswalk / junction / stop line / stop sign within the
# 200 m look-ahead rectangle" (``bridge/lgsvl_method.py``); scenes store that as +inf ("none ahead").
NO_FEATURE_M = 200.0


# Bridge flags that become signals of the same name (TracePreprocess appends them as 0/1).
_FLAG_EXTRAS = ("isLaneChanging", "isOverTaking", "isTurningAround", "PriorityNPCAhead", "PriorityPedsAhead")
# truth.<role> names an obstacle of obsList; its distToEgo / speed become <role> / <role>.speed.
_ROLES = ("NPCAhead", "NearestNPC", "NPCOpposite")


class _Ctx:
    __slots__ = ("source",)

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, path: str, message: str, hint: str | None = None) -> RecordError:
        return RecordError(message, source=self.source, path=path, hint=hint)

    def get(self, obj: Any, key: str, path: str) -> Any:
        if not isinstance(obj, dict):
            raise self.fail(path, f"expected an object, got {_show(obj)}")
        try:
            return obj[key]
        except KeyError:
            raise self.fail(f"{path}.{key}", "missing field") from None

    def obj(self, obj: Any, key: str, path: str) -> dict:
        value = self.get(obj, key, path)
        if not isinstance(value, dict):
            raise self.fail(f"{path}.{key}", f"expected an object, got {_show(value)}")
        return value

    def num(self, obj: Any, key: str, path: str) -> float:
        value = self.get(obj, key, path)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(f"{path}.{key}", f"expected a number, got {_show(value)}")
        x = float(value)
        if math.isnan(x):
            raise self.fail(f"{path}.{key}", "the value is NaN")
        return x

    def code(self, obj: Any, key: str, path: str, allowed: range) -> int:
        value = self.get(obj, key, path)
        # the range test comes before int(): int() of NaN or inf raises
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not allowed.start <= value < allowed.stop
            or value != int(value)
        ):
            raise self.fail(
                f"{path}.{key}", f"expected an integer code in {allowed.start}..{allowed.stop - 1}, got {_show(value)}"
            )
        return int(value)


def _show(value: Any) -> str:
    text = json.dumps(value) if isinstance(value, (dict, list, str, int, float, bool)) or value is None else repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


# --------------------------------------------------------------------------- entry points
def read_lawbreaker_json(path: str | Path, *, reorder: bool = False) -> Record:
    """Read a LawBreaker JSON record file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise RecordError(f"cannot read the file: {exc}", source=str(path)) from None
    return parse_lawbreaker_json(text, source=str(path), reorder=reorder)


def parse_lawbreaker_json(text: str, *, source: str = "<string>", reorder: bool = False) -> Record:
    """Parse the text of a LawBreaker JSON record.

    With the ``fast`` extra (``msgspec``) only the fields the reader uses are decoded;
    whatever that parse does not vouch for, and every error, goes through ``json.loads``,
    so the record and the error messages are the same either way (``_fastjson``)."""
    # One pause of the cyclic collector over parse, build and release of the parsed
    # document: resumed in between, its first young collection would rescan the millions
    # of parsed objects still alive.
    with gc_paused():
        data = _fastjson.decode(text)
        if data is not None:
            try:
                record = from_lawbreaker_dict(data, source=source, reorder=reorder)
            except RecordError:
                record = None  # named below on the standard library's full document
            del data
            if record is not None:
                return record
        data = _loads(text, source)
        record = from_lawbreaker_dict(data, source=source, reorder=reorder)
        del data
    return record


def _loads(text: str, source: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        truncated = exc.pos >= len(text.rstrip())
        raise RecordError(
            f"malformed JSON: {exc.msg}" + (" (the file ends early: truncated?)" if truncated else ""),
            source=source,
            line=exc.lineno,
            column=exc.colno,
        ) from None
    except RecursionError:
        raise RecordError("malformed JSON: nested too deeply", source=source) from None


def from_lawbreaker_dict(data: Any, *, source: str = "<string>", reorder: bool = False) -> Record:
    """Convert an already-parsed LawBreaker record (the JSON object) into a ``Record``."""
    ctx = _Ctx(source)
    if not isinstance(data, dict):
        raise ctx.fail("$", f"expected the record object, got {_show(data)}")
    states = ctx.get(data, "trace", "$")
    if not isinstance(states, list):
        raise ctx.fail("trace", f"expected an array of states, got {_show(states)}")
    if not states:
        raise ctx.fail("trace", "the record has no states (no ego messages were recorded)")
    warnings: list[str] = []

    clock = ctx.obj(data, "time", "$")
    # monitor.py: Time = int(hour) + int(minute)/60, constant over the record
    hour, minute = ctx.num(clock, "hour", "time"), ctx.num(clock, "minute", "time")
    for key, value in (("hour", hour), ("minute", minute)):
        if math.isinf(value):  # int() below would raise
            raise ctx.fail(f"time.{key}", f"expected a finite number, got {value}")
    time_of_day_h = int(hour) + int(minute) / 60
    weather = _weather(ctx, ctx.obj(data, "weather", "$"))

    stamps: list[int] = []
    for i, state in enumerate(states):
        if not isinstance(state, dict):
            raise ctx.fail(f"trace[{i}]", f"expected a state object, got {_show(state)}")
        stamps.append(int(ctx.code(state, "timestamp", f"trace[{i}]", range(0, 2**63))))
    order = list(range(len(states)))
    bad = next((i for i in range(1, len(stamps)) if stamps[i] <= stamps[i - 1]), None)
    if bad is not None:
        if not reorder:
            kind = "repeats" if stamps[bad] == stamps[bad - 1] else "is before"
            raise ctx.fail(
                f"trace[{bad}].timestamp",
                f"time stamp {stamps[bad]} {kind} the previous state's ({stamps[bad - 1]})",
                hint="states must be in increasing timestamp order; pass reorder=True (CLI: --reorder) "
                "to sort them and drop repeated stamps",
            )
        order = sorted(order, key=lambda k: (stamps[k], k))
        kept: list[int] = []
        for k in order:
            if kept and stamps[kept[-1]] == stamps[k]:
                warnings.append(f"trace[{kept[-1]}] dropped: its timestamp {stamps[k]} repeats in trace[{k}]")
                kept[-1] = k
            else:
                kept.append(k)
        warnings.insert(0, f"states reordered by timestamp ({len(states) - len(kept)} dropped)")
        order = kept

    seconds = _seconds_per_step(ctx, states, stamps, order, warnings)
    seq0 = stamps[order[0]]
    scenes = []
    with gc_paused():
        for k in order:
            args = (stamps[k] - seq0) * seconds, stamps[k], weather, time_of_day_h
            try:
                scenes.append(_scene_fast(states[k], *args))
            except Exception as exc:  # noqa: BLE001 - _diagnose names the problem
                raise _diagnose(ctx, states[k], f"trace[{k}]", exc) from None
    scenes = tuple(scenes)

    attributes = []
    for key in ("minEgoObsDist", "destinationReached", "completed", "testResult", "groundTruthPerception"):
        value = data.get(key)
        if isinstance(value, (bool, str)) or (isinstance(value, (int, float)) and math.isfinite(value)):
            attributes.append((key, value if isinstance(value, (bool, str)) else float(value)))
    reached = data.get("destinationReached")
    meta = RecordMeta(
        source="lawbreaker-json",
        scenario=data.get("ScenarioName") if isinstance(data.get("ScenarioName"), str) else None,
        map_name=data.get("map") if isinstance(data.get("map"), str) else None,
        outcome="arrived" if reached is True else None,
        warnings=tuple(warnings),
        attributes=tuple(attributes),
    )
    return Record(scenes=scenes, meta=meta)


# ------------------------------------------------------------------------------ parts
class _Slow(Exception):
    """The fast path met something it does not vouch for: take the careful path."""


_NUMBER = (int, float)


def _n(value: Any) -> float:
    if type(value) not in _NUMBER or value != value:  # bool is not a number here; NaN fails
        raise _Slow
    return float(value)


def _flag(value: Any) -> bool:
    if value is None or type(value) in (bool, int, float):
        return bool(value)
    raise _Slow


def _code(value: Any, stop: int) -> int:
    if type(value) not in _NUMBER or not 0 <= value < stop or value != int(value):  # NaN, inf fail before int()
        raise _Slow
    return int(value)


def _d(value: Any) -> dict:
    if type(value) is not dict:
        raise _Slow
    return value


def _scene_fast(state: dict, time_s: float, seq: int, weather: Weather, time_of_day_h: float) -> Scene:
    """One state as a ``Scene``, or an exception: the fields are checked as they are read
    (what each must be is ``_STATE``); on any exception the caller runs ``_diagnose``,
    which walks ``_STATE`` to name the offending JSON path."""
    ego = _d(state["ego"])
    pose = _d(ego["pose"])
    position = _d(pose["position"])
    x, y, heading = _n(position["x"]), _n(position["y"]), _n(pose["heading"])
    acc = _d(pose["linearAcceleration"])
    ax, ay, az = _n(acc["x"]), _n(acc["y"]), _n(acc["z"])
    size = _d(ego["size"])
    length, width = _n(size["length"]), _n(size["width"])
    ch = _d(ego["Chasis"])
    lane = _d(ego["currentLane"])
    lane_id = lane.get("currentLaneId")
    error_code = ch["error_code"]
    ego_state = Ego(
        box=Box(x + EGO_GPS_OFFSET_M * math.cos(heading), y + EGO_GPS_OFFSET_M * math.sin(heading), heading, length, width),
        speed_mps=_n(ch["speed"]),
        accel_mps2=math.sqrt(ax * ax + ay * ay + az * az),
        gear=_code(ch["gear"], 7),
        brake_pct=_n(ch["brake"]),
        low_beam=_flag(ch["lowBeamOn"]),
        high_beam=_flag(ch["highBeamOn"]),
        horn=_flag(ch["hornOn"]),
        engine_on=_flag(ch["engineOn"]),
        turn_signal=TurnSignal(_code(ch["turnSignal"], 4)),
        planned_turn=PlannedTurn(_code(ego["planning_of_turn"], 4)),
        lane_id=lane_id if isinstance(lane_id, str) else None,
        manual_intervention=error_code == 3 or error_code == "3",
    )
    number = _n(lane["number"])
    if not number.is_integer():  # also refuses inf (int(inf) raises)
        raise _Slow
    lane_turn = lane.get("turn")

    def dist(key: str) -> float:
        d = _n(ego[key])
        return math.inf if d == NO_FEATURE_M else d

    road = RoadContext(
        junction_ahead_m=dist("junctionAhead"),
        stop_line_ahead_m=dist("stoplineAhead"),
        crosswalk_ahead_m=dist("crosswalkAhead"),
        stop_sign_ahead_m=dist("stopSignAhead"),
        lane_number=int(number),
        is_traffic_jam=_flag(ego["isTrafficJam"]),
        lane_turn=int(lane_turn) if isinstance(lane_turn, int) and not isinstance(lane_turn, bool) else None,
    )
    extras = [(name, 1.0 if _flag(ego[name]) else 0.0) for name in _FLAG_EXTRAS]
    truth = _d(state["truth"])
    obs_list = truth["obsList"]
    if type(obs_list) is not list:
        raise _Slow
    agents = []
    by_name: dict[str, tuple[float, float]] = {}
    for obs in obs_list:
        name = _d(obs).get("name")
        if type(name) is not str:  # TracePreprocess matches roles by name
            raise _Slow
        pos = _d(obs["position"])
        type_code = _code(obs["type"], 6)
        agent = Agent(
            id=name,
            type=OBSTACLE_AGENT_TYPES[type_code],
            box=Box(_n(pos["x"]), _n(pos["y"]), _n(obs["theta"]), _n(obs["length"]), _n(obs["width"])),
            speed_mps=_n(obs["speed"]),
            is_static=type_code == UNKNOWN_UNMOVABLE,
            distance_to_ego_m=_n(obs["distToEgo"]),
        )
        agents.append(agent)
        by_name[name] = (agent.distance_to_ego_m, agent.speed_mps)  # type: ignore[assignment]
    for role in _ROLES:
        name = truth[role]
        if name is None:
            extras.append((role, math.inf))
            extras.append((f"{role}.speed", 0.0))
        else:
            dist_m, speed = by_name[name]
            extras.append((role, dist_m))
            extras.append((f"{role}.speed", speed))
    tl = _d(state["traffic_lights"])
    lights: tuple[TrafficLightState, ...] = ()
    if tl and _flag(tl["containLights"]):
        items = tl["trafficLightList"]
        if type(items) is not list or not items:
            raise _Slow
        stop = tl.get("trafficLightStopLine")
        stop_m = float(stop) if isinstance(stop, (int, float)) and not isinstance(stop, bool) else None
        lights = tuple(
            TrafficLightState(
                id=str(_d(light)["id"]),
                color=LightColor(_code(light["color"], 5)),
                blink=_flag(light["blink"]),
                stop_line_distance_m=stop_m if j == 0 else None,
            )
            for j, light in enumerate(items)
        )
    return Scene(
        time_s=time_s,
        ego=ego_state,
        agents=tuple(agents),
        traffic_lights=lights,
        road=road,
        weather=weather,
        time_of_day_h=time_of_day_h,
        extras=tuple(extras),
        sequence_num=seq,
    )


def _weather(ctx: _Ctx, w: dict) -> Weather:
    def opt(key: str) -> float:
        return ctx.num(w, key, "weather") if key in w else 0.0

    # monitor.py passes every key of the weather dict through as a constant signal; the
    # usual keys are rain, sunny, wetness and fog (snow only in some scenario files)
    return Weather(rain=opt("rain"), fog=opt("fog"), snow=opt("snow"), wetness=opt("wetness"), sunny=opt("sunny"))


def _seconds_per_step(ctx: _Ctx, states: list, stamps: list[int], order: list[int], warnings: list[str]) -> float:
    """Seconds per sequence number, from the chassis clock (whole seconds) over the record.

    LawBreaker itself never converts: its time unit is sequence/10 (docs/records.md §3). The chassis
    clock gives the real rate (about 12.3 Hz on the example record); with less than 5 s of
    clock the rate is unknown and 10 sequence numbers are taken as one second.
    """
    first, last = order[0], order[-1]
    try:
        c0 = _clock_s(ctx, states[first], first)
        c1 = _clock_s(ctx, states[last], last)
    except RecordError:
        c0 = c1 = 0.0
    span_seq = stamps[last] - stamps[first]
    if c1 - c0 >= 5.0 and span_seq > 0:
        return (c1 - c0) / span_seq
    if span_seq > 0:
        warnings.append(
            "the chassis clock (Chasis.day/hours/minutes/seconds) is missing or spans less than 5 s: "
            "time_s assumes 10 localisation messages per second"
        )
    return 0.1


def _clock_s(ctx: _Ctx, state: dict, k: int) -> float:
    ch = ctx.obj(ctx.obj(state, "ego", f"trace[{k}]"), "Chasis", f"trace[{k}].ego")
    p = f"trace[{k}].ego.Chasis"
    return ctx.num(ch, "day", p) * 86400 + ctx.num(ch, "hours", p) * 3600 + ctx.num(ch, "minutes", p) * 60 + ctx.num(ch, "seconds", p)


# The fields of a state that LawBreaker reads, and what each must be: the reference for
# ``_diagnose``, which names the first problem of a state the fast path refused.
_NUM, _FLAG, _WHOLE, _ANY = "a number", "true/false", "a whole number", "any value"


def _code_of(stop: int) -> str:
    return f"an integer code in 0..{stop - 1}"


_XY = {"x": _NUM, "y": _NUM}
_OBSTACLE = {
    "position": _XY,
    "type": _code_of(6),
    "theta": _NUM,
    "length": _NUM,
    "width": _NUM,
    "speed": _NUM,
    "distToEgo": _NUM,
}
_LIGHT = {"id": _ANY, "color": _code_of(5), "blink": _FLAG}
_STATE = {
    "ego": {
        "pose": {"position": _XY, "heading": _NUM, "linearAcceleration": {**_XY, "z": _NUM}},
        "size": {"length": _NUM, "width": _NUM},
        "Chasis": {
            "speed": _NUM,
            "gear": _code_of(7),
            "brake": _NUM,
            "lowBeamOn": _FLAG,
            "highBeamOn": _FLAG,
            "hornOn": _FLAG,
            "engineOn": _FLAG,
            "turnSignal": _code_of(4),
            "error_code": _ANY,
        },
        "currentLane": {"number": _WHOLE},
        "planning_of_turn": _code_of(4),
        "junctionAhead": _NUM,
        "stoplineAhead": _NUM,
        "crosswalkAhead": _NUM,
        "stopSignAhead": _NUM,
        "isTrafficJam": _FLAG,
        **{name: _FLAG for name in _FLAG_EXTRAS},
    },
    "truth": {"obsList": [_OBSTACLE], **{role: _ANY for role in _ROLES}},
    "traffic_lights": {},
}


def _conforms(value: Any, kind: str) -> bool:
    try:
        if kind == _NUM:
            _n(value)
        elif kind == _FLAG:
            _flag(value)
        elif kind == _WHOLE:
            if not _n(value).is_integer():
                return False
        elif kind.startswith("an integer code"):
            _code(value, int(kind.rsplit(".", 1)[1]) + 1)
        return True
    except _Slow:
        return False


def _check(ctx: _Ctx, value: Any, schema: Any, path: str) -> None:
    if isinstance(schema, dict):
        if not isinstance(value, dict):
            raise ctx.fail(path, f"expected an object, got {_show(value)}")
        for key, sub in schema.items():
            if key not in value:
                raise ctx.fail(f"{path}.{key}", "missing field")
            _check(ctx, value[key], sub, f"{path}.{key}")
    elif isinstance(schema, list):
        if not isinstance(value, list):
            raise ctx.fail(path, f"expected an array, got {_show(value)}")
        for j, item in enumerate(value):
            _check(ctx, item, schema[0], f"{path}[{j}]")
    elif not _conforms(value, schema):
        raise ctx.fail(path, f"expected {schema}, got {_show(value)}")


def _diagnose(ctx: _Ctx, state: Any, path: str, exc: Exception) -> RecordError:
    """The ``RecordError`` for a state ``_scene_fast`` refused: the first field that is
    missing or of the wrong kind, or the cross-field rule it breaks."""
    _check(ctx, state, _STATE, path)
    truth, tp = state["truth"], f"{path}.truth"
    names = set()
    for j, obs in enumerate(truth["obsList"]):
        name = obs.get("name")
        if not isinstance(name, str):
            raise ctx.fail(f"{tp}.obsList[{j}].name", f"expected the agent's name, got {_show(name)}")
        names.add(name)
    for role in _ROLES:
        name = truth[role]
        if name is not None and not isinstance(name, str):
            raise ctx.fail(f"{tp}.{role}", f"expected an agent name or null, got {_show(name)}")
        if name is not None and name not in names:
            raise ctx.fail(f"{tp}.{role}", f"names the agent {name!r}, which is not in obsList")
    tl, lp = state["traffic_lights"], f"{path}.traffic_lights"
    if tl:
        _check(ctx, tl, {"containLights": _FLAG}, lp)
        if _flag(tl["containLights"]):
            lights = ctx.get(tl, "trafficLightList", lp)
            _check(ctx, lights, [_LIGHT], f"{lp}.trafficLightList")
            if not lights:
                # LawBreaker's TracePreprocess fails on this (it indexes trafficLightList[0])
                raise ctx.fail(f"{lp}.trafficLightList", "containLights is true but the list is empty")
    return ctx.fail(path, f"the state cannot be read ({type(exc).__name__}: {exc})")
