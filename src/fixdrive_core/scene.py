"""The scene model: what the world looks like at one time, for everything downstream.

The record readers produce it, the simulator writes it, and the renderer, the prompt
builder and the μDrive sensed state read it. Plain frozen dataclasses (``slots``) keep a
simulated run of thousands of scenes cheap to build; ``fixdrive_core.records.format``
saves and loads them.

Conventions: a right-handed map frame in metres (x east, y north), headings in radians
counter-clockwise from +x, speeds in m/s, accelerations in m/s², times in seconds. The
ego's ``x_m, y_m`` is the centre of its box.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum, IntEnum

__all__ = [
    "AgentType",
    "LightColor",
    "TurnSignal",
    "PlannedTurn",
    "Box",
    "Ego",
    "Agent",
    "TrafficLightState",
    "RoadContext",
    "Weather",
    "Scene",
    "Lane",
    "Junction",
    "Crosswalk",
    "StopLine",
    "StopSign",
    "TrafficLightSite",
    "RoadMap",
    "RecordMeta",
    "Record",
]

Point = tuple[float, float]


class AgentType(str, Enum):
    VEHICLE = "vehicle"
    PEDESTRIAN = "pedestrian"
    CYCLIST = "cyclist"
    UNKNOWN = "unknown"


class LightColor(IntEnum):
    """Apollo's ``TrafficLight.Color`` codes (also LawBreaker's)."""

    UNKNOWN = 0
    RED = 1
    YELLOW = 2
    GREEN = 3
    BLACK = 4


class TurnSignal(IntEnum):
    """Apollo chassis ``turn_signal``."""

    NONE = 0
    LEFT = 1
    RIGHT = 2
    HAZARD = 3


class PlannedTurn(IntEnum):
    """LawBreaker's ``direction``: the planned turn (Apollo planning
    ``decision.vehicle_signal.turn_signal``; 3 is the hazard code that field may carry)."""

    FORWARD = 0
    LEFT = 1
    RIGHT = 2
    HAZARD = 3


@dataclass(frozen=True, slots=True)
class Box:
    """An oriented rectangle: centre, heading, length along the heading, width across."""

    x_m: float
    y_m: float
    heading_rad: float
    length_m: float
    width_m: float


@dataclass(frozen=True, slots=True)
class Ego:
    """The ego vehicle. ``box`` is its footprint (centre of the box, not the localisation
    point: Apollo localises the rear axle); ``accel_mps2`` is the magnitude of the
    acceleration (LawBreaker's ``acc``)."""

    box: Box
    speed_mps: float
    accel_mps2: float = 0.0
    steering_deg: float = 0.0
    gear: int = 1  # Apollo gear_location: NEUTRAL 0, DRIVE 1, REVERSE 2, PARKING 3, ...
    brake_pct: float = 0.0
    throttle_pct: float = 0.0
    low_beam: bool = False
    high_beam: bool = False
    fog_light: bool = False
    horn: bool = False
    hazard_lights: bool = False
    engine_on: bool = True
    turn_signal: TurnSignal = TurnSignal.NONE
    planned_turn: PlannedTurn = PlannedTurn.FORWARD
    lane_id: str | None = None
    manual_intervention: bool = False


@dataclass(frozen=True, slots=True)
class Agent:
    id: str
    type: AgentType
    box: Box
    speed_mps: float
    # the predicted path as map points (constant-velocity or the planner's prediction)
    predicted_path: tuple[Point, ...] = ()
    is_static: bool = False
    # distance between the agent's polygon and the ego's polygon (0 when they overlap);
    # None when the producer did not compute it
    distance_to_ego_m: float | None = None


@dataclass(frozen=True, slots=True)
class TrafficLightState:
    id: str
    color: LightColor
    blink: bool = False
    # distance along the ego's path to this light's stop line, when known
    stop_line_distance_m: float | None = None


@dataclass(frozen=True, slots=True)
class RoadContext:
    """Map-derived quantities about the ego's situation, when a map is known.

    Distances are measured ahead of the ego along its path; ``None`` means unknown (no map)
    and ``inf`` means "none ahead".
    """

    junction_ahead_m: float | None = None
    stop_line_ahead_m: float | None = None
    crosswalk_ahead_m: float | None = None
    stop_sign_ahead_m: float | None = None
    in_junction: bool | None = None
    lane_number: int | None = None  # lanes on the ego's road (LawBreaker currentLane.number)
    is_fast_lane: bool | None = None
    speed_limit_kmh: float | None = None
    is_traffic_jam: bool | None = None
    # the ego lane's turn code (LawBreaker currentLane.direction): 0 forward, 1 left,
    # 2 right, 3 U-turn, 4 forward/left, 5 forward/right, 6 forward/left/right, 7 left/right
    lane_turn: int | None = None
    min_speed_limit_kmh: float | None = None
    honking_allowed: bool | None = None
    street_lights_on: bool | None = None


@dataclass(frozen=True, slots=True)
class Weather:
    rain: float = 0.0  # 0..1
    fog: float = 0.0  # 0..1
    snow: float = 0.0  # 0..1
    wetness: float = 0.0  # 0..1
    visibility_m: float = 100.0
    sunny: float = 0.0  # 0..1 (LGSVL's weather dial; LawBreaker passes it through as a signal)


@dataclass(frozen=True, slots=True)
class Scene:
    """The world at one time.

    ``time_s`` is seconds from the producer's clock (the record's first scene need not be
    0). ``sequence_num`` is the producer's message counter when it has one (the
    localisation ``header.sequence_num`` LawBreaker uses as its time base).
    ``destination_distance_m`` is the distance from the ego's footprint to the routing end
    point. ``extras`` carries producer-specific signals by their LawBreaker signal name
    (``isLaneChanging``, ``PriorityNPCAhead``, ``NPCAhead``, ...): a converter uses an extra
    in place of deriving that signal (see docs/records.md).
    """

    time_s: float
    ego: Ego
    agents: tuple[Agent, ...] = ()
    traffic_lights: tuple[TrafficLightState, ...] = ()
    road: RoadContext = field(default_factory=RoadContext)
    weather: Weather = field(default_factory=Weather)
    time_of_day_h: float = 12.0
    destination_distance_m: float | None = None
    # producer-specific extra signals (LawBreaker flags such as isLaneChanging), by name
    extras: tuple[tuple[str, float], ...] = ()
    sequence_num: int | None = None

    def extra(self, name: str, default: float | None = None) -> float | None:
        """The value of the extra signal ``name``, or ``default`` when absent."""
        for key, value in self.extras:
            if key == name:
                return value
        return default


# ------------------------------------------------------------------------- the map


@dataclass(frozen=True, slots=True)
class Lane:
    id: str
    centerline: tuple[Point, ...]
    width_m: float = 3.5
    left_neighbour: str | None = None  # same direction
    right_neighbour: str | None = None  # same direction
    road_id: str | None = None
    speed_limit_kmh: float | None = None
    turn: int = 0  # LawBreaker lane turn code: 0 forward, 1 left, 2 right, 3 U-turn, ...


@dataclass(frozen=True, slots=True)
class Junction:
    id: str
    polygon: tuple[Point, ...]


@dataclass(frozen=True, slots=True)
class Crosswalk:
    id: str
    polygon: tuple[Point, ...]


@dataclass(frozen=True, slots=True)
class StopLine:
    id: str
    line: tuple[Point, ...]


@dataclass(frozen=True, slots=True)
class StopSign:
    id: str
    position: Point
    stop_line: str | None = None


@dataclass(frozen=True, slots=True)
class TrafficLightSite:
    id: str
    position: Point
    stop_line: str | None = None


@dataclass(frozen=True, slots=True)
class RoadMap:
    """The small map format of this project (see docs/records.md)."""

    lanes: tuple[Lane, ...] = ()
    junctions: tuple[Junction, ...] = ()
    crosswalks: tuple[Crosswalk, ...] = ()
    stop_lines: tuple[StopLine, ...] = ()
    stop_signs: tuple[StopSign, ...] = ()
    traffic_lights: tuple[TrafficLightSite, ...] = ()


@dataclass(frozen=True, slots=True)
class RecordMeta:
    source: str = "unknown"  # "lawbreaker-json", "apollo-record", "fixdrive-sim", ...
    scenario: str | None = None
    map_name: str | None = None
    road_map: RoadMap | None = None
    destination: Point | None = None
    outcome: str | None = None  # "arrived" | "collision" | "stuck" | "timeout" | ...
    warnings: tuple[str, ...] = ()
    # the producer's own scalar facts that are not per-scene (LawBreaker's minEgoObsDist, ...)
    attributes: tuple[tuple[str, float | str | bool], ...] = ()


@dataclass(frozen=True, slots=True)
class Record:
    """A driving record: scenes in time order plus metadata.

    ``fixdrive_core.records.save_record`` / ``load_record`` write and read it in the
    project's record format (JSON lines, optionally Parquet; docs/records.md).
    """

    scenes: tuple[Scene, ...]
    meta: RecordMeta = field(default_factory=RecordMeta)

    def __len__(self) -> int:
        return len(self.scenes)
