"""The scenario file schema: pydantic models, frozen, unknown fields rejected.

A scenario is data: a road layout (a straight multi-lane road, or a 4-way / T junction with
traffic lights, stop signs and crosswalks), the ego's route, the other agents and their
scripts, weather and time of day, how seeds jitter it, and the spec it must satisfy
(LawBreaker-dialect text; time bounds in seconds). ``docs/simulator.md`` documents every
field; ``Scenario.model_json_schema()`` is the machine-readable schema.

Conventions: distances in metres, speeds in km/h in files (as μDrive and LawBreaker write
them), times in seconds. Lanes are numbered from the right, 0 = rightmost; on a road with
two or more same-direction lanes the leftmost is the fast lane.
"""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, model_validator

__all__ = [
    "Arm",
    "Movement",
    "Color",
    "LightPlan",
    "StraightLayout",
    "JunctionLayout",
    "Layout",
    "Route",
    "Trigger",
    "ScriptStep",
    "EgoSpec",
    "AgentSpec",
    "WeatherSpec",
    "Jitter",
    "Scenario",
]

Arm = Literal["south", "east", "north", "west"]
Movement = Literal["straight", "left", "right"]
Color = Literal["green", "yellow", "red", "black", "unknown"]


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class LightPlan(_Model):
    """A traffic light's phase plan: ``phases`` repeat from ``offset_s`` (Dreamland ``stateGroup``)."""

    phases: tuple[tuple[Color, Annotated[float, Field(gt=0)]], ...] = Field(min_length=1)
    offset_s: float = 0.0


class StraightLayout(_Model):
    kind: Literal["straight"] = "straight"
    length_m: float = Field(300.0, gt=20)
    lanes: int = Field(1, ge=1, le=4, description="same-direction lanes, numbered from the right")
    opposite_lanes: int = Field(1, ge=0, le=4)
    lane_width_m: float = Field(3.5, gt=2)
    lane_boundary: Literal["dashed_white", "solid_white"] = "dashed_white"
    center_line: Literal["dashed_yellow", "solid_yellow", "double_yellow"] = "dashed_yellow"
    speed_limit_kmh: float = Field(60.0, gt=0)
    min_speed_kmh: float = Field(0.0, ge=0, description="LawBreaker speedLimit.lowerLimit on this road")
    min_speed_zone_m: tuple[float, float] | None = Field(None, description="where the minimum speed applies (default: the whole road)")
    crosswalks_m: tuple[float, ...] = Field((), description="crosswalk centres along the road")
    crosswalk_width_m: float = 4.0


class JunctionLayout(_Model):
    kind: Literal["four_way", "t_junction"] = "four_way"
    missing_arm: Arm = Field("north", description="the arm a T junction lacks")
    arm_length_m: float = Field(120.0, gt=20)
    lanes: int = Field(1, ge=1, le=3, description="lanes per direction on every arm")
    lane_width_m: float = Field(3.5, gt=2)
    speed_limit_kmh: float = Field(60.0, gt=0)
    min_speed_kmh: float = 0.0
    lights: dict[Arm, LightPlan] = Field(default_factory=dict, description="the light of each controlled approach")
    stop_signs: tuple[Arm, ...] = ()
    crosswalks: tuple[Arm, ...] = ()
    center_line: Literal["dashed_yellow", "solid_yellow", "double_yellow"] = "dashed_yellow"


Layout = Annotated[Union[StraightLayout, JunctionLayout], Field(discriminator="kind")]


class Route(_Model):
    """Where something drives: an approach arm, a lane and a movement (junctions) or a lane (straight roads).

    ``opposite`` puts a vehicle on the straight road's opposite lanes. ``crossing_m`` makes a
    pedestrian path across the road at that position (straight roads), or across ``arm``
    at its crosswalk (junctions) when ``crossing_m`` is omitted; ``from_left`` picks the
    side it starts on.
    """

    arm: Arm | None = None
    lane: int = 0
    movement: Movement = "straight"
    opposite: bool = False
    crossing_m: float | None = None
    crossing: bool = False
    from_left: bool = False


class Trigger(_Model):
    """When a script step fires: at a time, or once the ego has driven past a route position."""

    time_s: float | None = None
    ego_s_m: float | None = None

    @model_validator(mode="after")
    def _one(self) -> "Trigger":
        if (self.time_s is None) == (self.ego_s_m is None):
            raise ValueError("a trigger needs exactly one of time_s or ego_s_m")
        return self


class ScriptStep(_Model):
    """From ``at`` on, drive towards ``speed_kmh`` with ``accel_mps2`` (deceleration likewise)."""

    at: Trigger
    speed_kmh: float = Field(ge=0)
    accel_mps2: float = Field(2.0, gt=0)


class EgoSpec(_Model):
    route: Route
    start_s_m: float = Field(10.0, ge=0)
    start_speed_kmh: float = Field(0.0, ge=0)
    destination_s_m: float | None = Field(None, description="route position of the destination; default near the end")
    length_m: float = 4.7
    width_m: float = 2.06
    target_lane: int | None = Field(None, description="lane the route needs before the end of the road (straight roads)")


class AgentSpec(_Model):
    id: str
    type: Literal["vehicle", "pedestrian", "cyclist", "unknown"] = "vehicle"
    behaviour: Literal["idm", "scripted", "static"] = "scripted"
    route: Route
    start_s_m: float = Field(0.0, ge=0)
    speed_kmh: float = Field(0.0, ge=0, description="initial speed; also the IDM desired speed")
    length_m: float | None = None
    width_m: float | None = None
    lateral_offset_m: float = 0.0
    script: tuple[ScriptStep, ...] = ()
    mobil: bool = Field(False, description="IDM agents: change lanes by MOBIL on multi-lane straight roads")
    parked: bool = Field(False, description="a parked vehicle at the road edge (Apollo's lane-borrow test)")


class WeatherSpec(_Model):
    rain: float = Field(0.0, ge=0, le=1)
    fog: float = Field(0.0, ge=0, le=1)
    snow: float = Field(0.0, ge=0, le=1)
    wetness: float = Field(0.0, ge=0, le=1)
    visibility_m: float = Field(100.0, gt=0)


class Jitter(_Model):
    """How a seed perturbs a scenario: uniform ± on trigger times, trigger positions and agent speeds."""

    time_s: float = Field(0.3, ge=0)
    distance_m: float = Field(1.0, ge=0)
    speed_kmh: float = Field(1.0, ge=0)
    light_time_s: float = Field(0.0, ge=0, description="± shift of every traffic light's phase plan")


class Scenario(_Model):
    name: str
    title: str = ""
    kind: Literal["benchmark", "normal"] = "normal"
    paper_id: str | None = Field(None, description="FixDrive benchmark id (S1..S8)")
    description: str = ""
    layout: Layout
    ego: EgoSpec
    agents: tuple[AgentSpec, ...] = ()
    weather: WeatherSpec = WeatherSpec()
    time_of_day_h: float = Field(12.0, ge=0, lt=24)
    duration_s: float = Field(60.0, gt=0, le=600)
    stuck_after_s: float = Field(25.0, gt=0, description="standing still this long away from the destination ends the run as stuck")
    spec: str = Field(description="LawBreaker-dialect specification text; time bounds in seconds")
    jitter: Jitter = Jitter()
    repair_hint: str = Field("", description="the kind of μDrive change that repairs it (docs and tests)")

    @model_validator(mode="after")
    def _check(self) -> "Scenario":
        ids = [a.id for a in self.agents]
        if len(set(ids)) != len(ids):
            raise ValueError("agent ids must be unique")
        if isinstance(self.layout, JunctionLayout):
            if self.ego.route.arm is None:
                raise ValueError("ego.route.arm is required on a junction layout")
            if self.layout.kind == "t_junction" and self.ego.route.arm == self.layout.missing_arm:
                raise ValueError("ego.route.arm is the missing arm of the T junction")
        return self
