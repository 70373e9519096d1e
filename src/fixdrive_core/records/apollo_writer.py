"""``Record`` -> an Apollo cyber ``.record`` file (extra ``apollo``: cyber_record + wheelos-msgs).

The inverse of ``apollo_record.read_apollo_record`` for the topics that reader takes, so a
simulated run goes through the same pipeline as a real Apollo drive. Per scene, on the
scene's time stamp (``start_ns + time_s`` in nanoseconds, header ``timestamp_sec`` the
same; the other topics are written before the pose at the same time, so a reader that
samples and holds on the localisation clock sees them in that scene):

=================================== ====================================================
topic                               from
=================================== ====================================================
``/apollo/perception/obstacles``    the agents: id, type (vehicle 5, pedestrian 3,
                                    cyclist 4 (BICYCLE), unknown 1 / 2 when static),
                                    box, velocity (speed along the heading), the box's
                                    corners as ``polygon_point``
``/apollo/perception/traffic_light`` the lights: id, colour, blink (``contain_lights``
                                    false when the scene sees none)
``/apollo/planning``                the planned turn (``decision.vehicle_signal``); the
                                    ``isOverTaking`` extra as one overtake decision
``/apollo/canbus/chassis``          speed, gear, brake, throttle, engine, beams, horn,
                                    hazard lights, turn signal, manual intervention
``/apollo/localization/pose``       the localisation point (``gps_offset_m`` behind the
                                    box centre), heading and orientation, velocity and
                                    acceleration along the heading
=================================== ====================================================

plus one ``/apollo/routing_response`` before the first scene, from the first ego position
to ``RecordMeta.destination``, when the record knows its destination.

What Apollo's messages have no field for is not written: weather, time of day, the road
context (a reader measures it on a map), the other extras (``isLaneChanging``,
``PriorityNPCAhead``, ...), predicted paths, and ``is_static`` of a vehicle (Apollo's
``UNKNOWN_UNMOVABLE`` type would lose the class). Obstacle ids are Apollo ``int32``: an id
that is a whole number is kept, any other gets a number from 1 up (in order of first
appearance, the same in every scene); ``ApolloRecordWritten.obstacle_ids`` says which.

The message builders (``localization_message``, ``chassis_message``, ...) are public so
that records with other rates or offsets can be assembled from the same pieces.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..scene import Agent, Ego, PlannedTurn, Record, TrafficLightState
from .apollo_codes import (
    AGENT_OBSTACLE_TYPES,
    CHASSIS,
    EGO_GPS_OFFSET_M,
    LOCALIZATION,
    MANUAL_INTERVENTION,
    OBSTACLES,
    PLANNING,
    ROUTING,
    TRAFFIC_LIGHT,
    UNKNOWN_MOVABLE,
    UNKNOWN_UNMOVABLE,
    apollo_extra_missing,
    cyber_record_class,
)
from .errors import RecordError
from .geometry import box_corners

__all__ = [
    "ApolloRecordWritten",
    "write_apollo_record",
    "write_apollo_messages",
    "require_apollo_extra",
    "apollo_messages",
    "localization_message",
    "chassis_message",
    "obstacles_message",
    "traffic_light_message",
    "planning_message",
    "routing_message",
]

_COMPLETE_MANUAL, _COMPLETE_AUTO_DRIVE = 0, 1  # apollo.canbus.Chassis.DrivingMode
_INT32_MAX = 2**31 - 1
_OVERTAKE_MARK_M = 1.0  # the scene keeps only the flag, not the planner's buffer


@dataclass(frozen=True, slots=True)
class ApolloRecordWritten:
    """What ``write_apollo_record`` wrote: the file, the message count, and the Apollo id
    given to each agent id (``(scene id, int32 id)`` pairs)."""

    path: Path
    messages: int
    obstacle_ids: tuple[tuple[str, int], ...] = ()


@functools.cache
def _pb():
    """The wheelos-msgs protobuf modules (Apollo's message classes; looked up once)."""
    try:
        from wheelos_msgs.chassis_msgs import chassis_pb2
        from wheelos_msgs.localization_msgs import localization_pb2
        from wheelos_msgs.perception_msgs import perception_obstacle_pb2, traffic_light_detection_pb2
        from wheelos_msgs.planning_msgs import planning_pb2
        from wheelos_msgs.routing_msgs import routing_pb2
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise apollo_extra_missing("writing Apollo records", "the wheelos-msgs package", exc) from None
    return chassis_pb2, localization_pb2, perception_obstacle_pb2, traffic_light_detection_pb2, planning_pb2, routing_pb2


def require_apollo_extra() -> None:
    """Raise ``RecordError`` (naming the ``apollo`` extra) unless cyber_record and
    wheelos-msgs import: lets a caller fail before a long batch instead of after it."""
    cyber_record_class("writing")
    _pb()


def _header(msg: Any, time_s: float, module: str, sequence_num: int | None = None) -> None:
    msg.header.timestamp_sec = time_s
    msg.header.module_name = module
    if sequence_num is not None:
        msg.header.sequence_num = sequence_num


def localization_message(ego: Ego, time_s: float, *, sequence_num: int | None = None, gps_offset_m: float = EGO_GPS_OFFSET_M) -> Any:
    """``apollo.localization.LocalizationEstimate`` of the ego at ``time_s`` (seconds).

    Apollo localises the rear axle: the position is ``gps_offset_m`` behind the box centre
    along the heading (the reader adds it back). The orientation quaternion's yaw is the
    heading − π/2 (Apollo's vehicle frame has y forward; modules/common/math/quaternion.h
    ``QuaternionToHeading``). The scene keeps only the acceleration's magnitude, so it is
    written along the heading.
    """
    loc_pb2 = _pb()[1]
    msg = loc_pb2.LocalizationEstimate()
    _header(msg, time_s, "localization", sequence_num)
    box = ego.box
    c, s = math.cos(box.heading_rad), math.sin(box.heading_rad)
    pose = msg.pose
    pose.position.x = box.x_m - gps_offset_m * c
    pose.position.y = box.y_m - gps_offset_m * s
    pose.position.z = 0.0
    pose.heading = box.heading_rad
    yaw = box.heading_rad - math.pi / 2
    pose.orientation.qw, pose.orientation.qx = math.cos(yaw / 2), 0.0
    pose.orientation.qy, pose.orientation.qz = 0.0, math.sin(yaw / 2)
    pose.linear_velocity.x, pose.linear_velocity.y, pose.linear_velocity.z = ego.speed_mps * c, ego.speed_mps * s, 0.0
    pose.linear_acceleration.x = ego.accel_mps2 * c
    pose.linear_acceleration.y = ego.accel_mps2 * s
    pose.linear_acceleration.z = 0.0
    msg.measurement_time = time_s
    return msg


def chassis_message(ego: Ego, time_s: float) -> Any:
    """``apollo.canbus.Chassis`` of the ego at ``time_s``: speed, gear, pedals, lights, horn,
    turn signal; ``manual_intervention`` as Apollo's ``MANUAL_INTERVENTION`` error code (how
    LawBreaker reads it) in manual driving mode."""
    chassis_pb2 = _pb()[0]
    msg = chassis_pb2.Chassis()
    _header(msg, time_s, "canbus")
    msg.engine_started = ego.engine_on
    msg.speed_mps = ego.speed_mps
    msg.throttle_percentage = ego.throttle_pct
    msg.brake_percentage = ego.brake_pct
    msg.gear_location = ego.gear
    msg.high_beam_signal = ego.high_beam
    msg.low_beam_signal = ego.low_beam
    msg.horn = ego.horn
    msg.left_turn_signal = int(ego.turn_signal) == 1
    msg.right_turn_signal = int(ego.turn_signal) == 2
    msg.signal.turn_signal = int(ego.turn_signal)
    msg.signal.high_beam = ego.high_beam
    msg.signal.low_beam = ego.low_beam
    msg.signal.horn = ego.horn
    msg.signal.emergency_light = ego.hazard_lights
    if ego.manual_intervention:
        msg.driving_mode = _COMPLETE_MANUAL
        msg.error_code = MANUAL_INTERVENTION
    else:
        msg.driving_mode = _COMPLETE_AUTO_DRIVE
    return msg


def obstacles_message(agents: Iterable[Agent], time_s: float, *, ids: dict[str, int] | None = None, height_m: float = 1.5) -> Any:
    """``apollo.perception.PerceptionObstacles`` of ``agents`` at ``time_s``.

    ``ids`` maps an agent id to its Apollo ``int32`` id and is extended in place for ids
    it does not hold (see the module docstring); without it a whole-number id is kept and
    another id raises ``RecordError``.
    """
    pb = _pb()[2]
    msg = pb.PerceptionObstacles()
    _header(msg, time_s, "perception")
    for agent in agents:
        o = msg.perception_obstacle.add()
        o.id = _apollo_id(agent.id, ids)
        box = agent.box
        o.position.x, o.position.y, o.position.z = box.x_m, box.y_m, 0.0
        o.theta = box.heading_rad
        o.velocity.x = agent.speed_mps * math.cos(box.heading_rad)
        o.velocity.y = agent.speed_mps * math.sin(box.heading_rad)
        o.velocity.z = 0.0
        o.length, o.width, o.height = box.length_m, box.width_m, height_m
        if agent.type in AGENT_OBSTACLE_TYPES:
            o.type = AGENT_OBSTACLE_TYPES[agent.type]
        else:
            o.type = UNKNOWN_UNMOVABLE if agent.is_static else UNKNOWN_MOVABLE
        for px, py in box_corners(box).tolist():
            p = o.polygon_point.add()
            p.x, p.y, p.z = px, py, 0.0
        o.timestamp = time_s
    return msg


def _apollo_id(agent_id: str, ids: dict[str, int] | None) -> int:
    if ids is not None and agent_id in ids:
        return ids[agent_id]
    text = agent_id.strip()
    numeric = text.isdigit() and int(text) <= _INT32_MAX
    if ids is None:
        if not numeric:
            raise RecordError(f"agent id {agent_id!r} is not an int32, as Apollo's obstacle ids are", hint="pass ids={} to number such ids")
        return int(text)
    if numeric and int(text) not in ids.values():
        ids[agent_id] = int(text)
    else:
        taken = set(ids.values())
        # numbered after every id given so far, so a later whole-number id rarely collides
        ids[agent_id] = next(k for k in range(max(taken, default=0) + 1, _INT32_MAX) if k not in taken)
    return ids[agent_id]


def traffic_light_message(lights: Sequence[TrafficLightState], time_s: float) -> Any:
    """``apollo.perception.TrafficLightDetection`` at ``time_s`` (``contain_lights`` false
    when ``lights`` is empty)."""
    pb = _pb()[3]
    msg = pb.TrafficLightDetection()
    _header(msg, time_s, "perception")
    msg.contain_lights = bool(lights)
    for light in lights:
        tl = msg.traffic_light.add()
        tl.id = light.id
        tl.color = int(light.color)
        tl.blink = light.blink
    return msg


def planning_message(planned_turn: PlannedTurn | int, time_s: float, *, overtaking: bool = False, overtaken_id: int | None = None) -> Any:
    """``apollo.planning.ADCTrajectory`` at ``time_s``: the planned turn as
    ``decision.vehicle_signal.turn_signal``; ``overtaking`` as one overtake object decision
    on ``overtaken_id`` (LawBreaker's bridge reads an overtake with ``distance_s != 0`` as
    overtaking; the distance is a 1 m mark, the scene does not keep the planner's buffer)."""
    pb = _pb()[4]
    msg = pb.ADCTrajectory()
    _header(msg, time_s, "planning")
    msg.decision.vehicle_signal.turn_signal = int(planned_turn)
    if overtaking:
        decision = msg.decision.object_decision.decision.add()
        decision.id = str(overtaken_id if overtaken_id is not None else 0)
        if overtaken_id is not None:
            decision.perception_id = overtaken_id
        decision.object_decision.add().overtake.distance_s = _OVERTAKE_MARK_M
    return msg


def routing_message(start_xy: tuple[float, float], destination_xy: tuple[float, float], time_s: float) -> Any:
    """``apollo.routing.RoutingResponse`` at ``time_s`` whose request goes from
    ``start_xy`` to ``destination_xy`` (the reader takes the last waypoint as the
    destination)."""
    pb = _pb()[5]
    msg = pb.RoutingResponse()
    _header(msg, time_s, "routing")
    for x, y in (start_xy, destination_xy):
        wp = msg.routing_request.waypoint.add()
        wp.pose.x, wp.pose.y = float(x), float(y)
    return msg


def apollo_messages(
    record: Record,
    *,
    start_ns: int = 0,
    gps_offset_m: float = EGO_GPS_OFFSET_M,
    ids: dict[str, int] | None = None,
) -> Iterable[tuple[str, Any, int]]:
    """``(topic, message, t_ns)`` of ``record`` in time order (see the module docstring).

    ``ids`` (extended in place) receives the Apollo id of every agent id.
    """
    ids = {} if ids is None else ids
    scenes = record.scenes
    if not scenes:
        return
    first_ns = start_ns + _ns(scenes[0].time_s, 0)
    destination = record.meta.destination
    if destination is not None:
        ego0 = scenes[0].ego.box
        yield ROUTING, routing_message((ego0.x_m, ego0.y_m), destination, first_ns / 1e9), first_ns
    last_ns = -1
    for k, scene in enumerate(scenes):
        t_ns = start_ns + _ns(scene.time_s, k)
        if t_ns <= last_ns:
            raise RecordError(
                f"scene times must increase: {scene.time_s!r} s after {(last_ns - start_ns) / 1e9!r} s",
                path=f"scenes[{k}].time_s",
            )
        last_ns = t_ns
        time_s = t_ns / 1e9
        seq = scene.sequence_num if scene.sequence_num is not None else k
        overtaking = bool(scene.extra("isOverTaking", 0.0))
        overtaken = None
        if overtaking and scene.agents:
            nearest = min(scene.agents, key=lambda a: math.inf if a.distance_to_ego_m is None else a.distance_to_ego_m)
            overtaken = _apollo_id(nearest.id, ids)
        yield OBSTACLES, obstacles_message(scene.agents, time_s, ids=ids), t_ns
        yield TRAFFIC_LIGHT, traffic_light_message(scene.traffic_lights, time_s), t_ns
        yield PLANNING, planning_message(scene.ego.planned_turn, time_s, overtaking=overtaking, overtaken_id=overtaken), t_ns
        yield CHASSIS, chassis_message(scene.ego, time_s), t_ns
        yield LOCALIZATION, localization_message(scene.ego, time_s, sequence_num=seq, gps_offset_m=gps_offset_m), t_ns


def _ns(time_s: float, k: int) -> int:
    if not math.isfinite(time_s) or time_s < 0:
        raise RecordError(f"scene time {time_s!r} s is not a finite time at or after 0", path=f"scenes[{k}].time_s")
    return int(round(time_s * 1e9))


def write_apollo_record(
    record: Record,
    path: str | Path,
    *,
    start_ns: int = 0,
    gps_offset_m: float = EGO_GPS_OFFSET_M,
) -> ApolloRecordWritten:
    """Write ``record`` as an Apollo cyber record at ``path`` (see the module docstring).

    ``start_ns`` is the wall-clock time (nanoseconds) of scene time 0; with the default 0
    the record's times are the scenes' own. ``gps_offset_m`` is how far the localisation
    point lies behind the box centre; read the file back with the same value (and the
    ego's length and width) to recover the boxes: ``read_apollo_record(path,
    ego_length_m=..., ego_width_m=..., gps_offset_m=...)``. Raises ``RecordError`` when the
    ``apollo`` extra is missing or a scene time is not finite, negative or not increasing.
    """
    if start_ns < 0:
        raise RecordError(f"start_ns must be at or after 0, got {start_ns}")
    ids: dict[str, int] = {}
    path = Path(path)
    count = write_apollo_messages(path, apollo_messages(record, start_ns=start_ns, gps_offset_m=gps_offset_m, ids=ids))
    return ApolloRecordWritten(path=path, messages=count, obstacle_ids=tuple(ids.items()))


def write_apollo_messages(path: str | Path, messages: Iterable[tuple[str, Any, int]]) -> int:
    """Write ``(topic, message, t_ns)`` items to a cyber record at ``path``; the count.

    A ``RecordError`` raised while the items are produced removes the half-written file
    (a reader would take it for a record) and names it.
    """
    path = Path(path)
    CyberRecord = cyber_record_class("writing")
    _pb()
    count = 0
    try:
        with CyberRecord(str(path), mode="w") as rec:
            for topic, msg, t_ns in messages:
                rec.write(topic, msg, t_ns)
                count += 1
    except RecordError as exc:
        path.unlink(missing_ok=True)
        exc.source = str(path)
        raise
    except OSError as exc:
        raise RecordError(f"cannot write the record: {exc.strerror or exc}", source=str(path)) from None
    return count
