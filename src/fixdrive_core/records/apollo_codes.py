"""Apollo's names and numbers, shared by every module that reads or writes its data.

The cyber topics of a drive and their message types, the codes of Apollo's protobuf enums
the records use, LawBreaker's ego (its size and where Apollo localises it) and the one
import of the optional ``cyber_record`` package: the reader (``apollo_record.py``), the
writer (``apollo_writer.py``) and the LawBreaker JSON reader (``lawbreaker_json.py``,
whose obstacles are Apollo's) all take them from here.
"""

from __future__ import annotations

from typing import Any

from ..scene import AgentType
from .errors import RecordError

__all__ = [
    "TOPICS",
    "LOCALIZATION",
    "CHASSIS",
    "OBSTACLES",
    "TRAFFIC_LIGHT",
    "PLANNING",
    "ROUTING",
    "OBSTACLE_AGENT_TYPES",
    "AGENT_OBSTACLE_TYPES",
    "UNKNOWN_MOVABLE",
    "UNKNOWN_UNMOVABLE",
    "MANUAL_INTERVENTION",
    "EGO_LENGTH_M",
    "EGO_WIDTH_M",
    "EGO_GPS_OFFSET_M",
    "cyber_record_class",
]

LOCALIZATION = "/apollo/localization/pose"
CHASSIS = "/apollo/canbus/chassis"
OBSTACLES = "/apollo/perception/obstacles"
TRAFFIC_LIGHT = "/apollo/perception/traffic_light"
PLANNING = "/apollo/planning"
ROUTING = "/apollo/routing_response"
TOPICS: dict[str, str] = {
    LOCALIZATION: "apollo.localization.LocalizationEstimate",
    CHASSIS: "apollo.canbus.Chassis",
    OBSTACLES: "apollo.perception.PerceptionObstacles",
    TRAFFIC_LIGHT: "apollo.perception.TrafficLightDetection",
    PLANNING: "apollo.planning.ADCTrajectory",
    ROUTING: "apollo.routing.RoutingResponse",
}

# apollo.perception.PerceptionObstacle.Type (modules/perception/proto/perception_obstacle.proto)
UNKNOWN, UNKNOWN_MOVABLE, UNKNOWN_UNMOVABLE, PEDESTRIAN, BICYCLE, VEHICLE = range(6)
OBSTACLE_AGENT_TYPES = {
    UNKNOWN: AgentType.UNKNOWN,
    UNKNOWN_MOVABLE: AgentType.UNKNOWN,
    UNKNOWN_UNMOVABLE: AgentType.UNKNOWN,
    PEDESTRIAN: AgentType.PEDESTRIAN,
    BICYCLE: AgentType.CYCLIST,
    VEHICLE: AgentType.VEHICLE,
}
# the way back; an unknown road user is UNKNOWN_MOVABLE or UNKNOWN_UNMOVABLE by is_static
AGENT_OBSTACLE_TYPES = {AgentType.VEHICLE: VEHICLE, AgentType.PEDESTRIAN: PEDESTRIAN, AgentType.CYCLIST: BICYCLE}

MANUAL_INTERVENTION = 3  # apollo.canbus.Chassis.ErrorCode

# LawBreaker's ego (TracePreprocess.get_ego_polygon): 4.7 m x 2.06 m, the localisation
# point 1.348649 m behind the centre of the box (gps_offset = -1.348649; the front edge is
# at length/2 - gps_offset)
EGO_LENGTH_M = 4.7
EGO_WIDTH_M = 2.06
EGO_GPS_OFFSET_M = 1.348649


def cyber_record_class(doing: str) -> Any:
    """``cyber_record.record.Record`` (the ``apollo`` extra), or a ``RecordError`` that says
    what needed it: ``doing`` is "reading" or "writing"."""
    try:
        from cyber_record.record import Record as CyberRecord  # the apollo extra
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise apollo_extra_missing(f"{doing} Apollo records", "the cyber_record package", exc) from None
    return CyberRecord


def apollo_extra_missing(doing: str, package: str, exc: ImportError) -> RecordError:
    """The error for an Apollo file read or written without the ``apollo`` extra."""
    return RecordError(f"{doing} needs {package} ({exc})", hint="pip install 'fixdrive[apollo]'")
