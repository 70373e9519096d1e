"""The planner parameters a μDrive program can set, with their Apollo 9.0 defaults.

This is the contract between the μDrive language (whose actions write these fields), the
interpreter (which rebuilds them from the defaults every tick) and any planner that embeds
it (the built-in reference ADS of ``fixdrive_core`` reads exactly these fields).

Units are in the names. Defaults are Apollo 9.0's as μDrive's backend sees them
(``planning.conf`` overrides included): see ``docs/mudrive.md`` and the catalogue.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from enum import Enum
from typing import Any

__all__ = [
    "PlannerParameters",
    "APOLLO_9_DEFAULTS",
    "Manoeuvre",
    "ManoeuvreRequest",
    "KMH_PER_MPS",
    "kmh_to_mps",
    "mps_to_kmh",
    "PARAMETER_UNITS",
]

KMH_PER_MPS = 3.6


def kmh_to_mps(speed_kmh: float) -> float:
    """The one place speeds change unit: km/h (the language) -> m/s (planners, Apollo)."""
    return speed_kmh / KMH_PER_MPS


def mps_to_kmh(speed_mps: float) -> float:
    return speed_mps * KMH_PER_MPS


@dataclass(frozen=True, slots=True)
class PlannerParameters:
    """Every effective planner parameter, in the units its name says."""

    # planning.conf: --planning_upper_speed_limit=20.00 m/s
    max_planning_speed_kmh: float = 72.0
    # planning.conf: --default_cruise_speed=11.18 m/s
    cruise_speed_kmh: float = 11.18 * KMH_PER_MPS
    # FLAGS_follow_min_distance; the following gap is max(v * follow_time_buffer_s, this)
    follow_min_distance_m: float = 3.0
    # FLAGS_follow_time_buffer
    follow_time_buffer_s: float = 2.5
    # FLAGS_yield_distance (non-pedestrian obstacles)
    yield_distance_m: float = 5.0
    # speed_decider.proto overtake_min_distance; gap = max(max(v_adc, v_obs) * 3 s, this)
    overtake_min_distance_m: float = 10.0
    # FLAGS_min_stop_distance_obstacle
    obstacle_stop_distance_m: float = 6.0
    # speed_bounds_decider nudge_speed_ratio (moving obstacles); 1 = no slow-down
    dynamic_nudge_speed_ratio: float = 0.8
    # speed_bounds_decider static_obs_nudge_speed_ratio
    static_nudge_speed_ratio: float = 0.6
    # TrafficLightConfig.stop_distance
    traffic_light_stop_distance_m: float = 1.0
    # FLAGS_obstacle_lon_start_buffer / lat_buffer / lon_end_buffer
    lon_start_buffer_m: float = 3.0
    lat_buffer_m: float = 0.4
    lon_end_buffer_m: float = 2.0
    # scenario expected speed (ReferenceLineInfo::LimitCruiseSpeed); None = off
    expected_speed_kmh: float | None = None
    # lane changes and lane borrow (Apollo: both allowed, --prioritize_change_lane)
    allow_lane_change_left: bool = True
    allow_lane_change_right: bool = True
    allow_lane_borrow: bool = True
    # scenario Preparation_distance (μDrive prep_dist, Rule.md@7c942c9); None = each
    # scenario's own config (PlanGuard user_intercation.cc scenario:<sce>:Preparation_distance)
    scenario_preparation_distance_m: float | None = None
    # weather factors of the PlanGuard pattern language (μDrive decrease_ratio /
    # expansion_factor, Rule.md@7c942c9): the fraction by which speeds are reduced and
    # distances lengthened; 0 = Apollo unchanged (ExtractUserIntercationListener.py trans_weather)
    speed_reduction_ratio: float = 0.0
    distance_expansion_ratio: float = 0.0

    def replace(self, **changes: Any) -> "PlannerParameters":
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @property
    def max_planning_speed_mps(self) -> float:
        return kmh_to_mps(self.max_planning_speed_kmh)

    @property
    def cruise_speed_mps(self) -> float:
        return kmh_to_mps(self.cruise_speed_kmh)


APOLLO_9_DEFAULTS = PlannerParameters()

PARAMETER_UNITS: dict[str, str] = {
    f.name: (
        "km/h" if f.name.endswith("_kmh") else
        "m" if f.name.endswith("_m") else
        "s" if f.name.endswith("_s") else
        "bool" if f.name.startswith("allow_") else
        "ratio"
    )
    for f in dataclasses.fields(PlannerParameters)
}


class Manoeuvre(str, Enum):
    """One-shot or held manoeuvre requests a rule can make of the planner."""

    STOP = "stop"  # emergency stop now
    LAUNCH = "launch"  # proceed / start (stop sign, traffic light, after a stop)
    WAIT = "wait"  # hold before proceeding
    CHANGE_LANE = "change_lane"  # args: direction ("left"|"right"), times (int)
    BORROW_LANE = "borrow_lane"  # pass a static obstacle through the neighbouring lane
    LANE_FOLLOW = "lane_follow"  # keep the lane, no borrowing
    CANCEL = "cancel"  # cancel the manoeuvre named by ManoeuvreRequest.target (cancle_manoeuvre_control, Rule.md@7c942c9)


@dataclass(frozen=True, slots=True)
class ManoeuvreRequest:
    kind: Manoeuvre
    direction: str | None = None  # "left" | "right" for CHANGE_LANE
    times: int = 1
    rule: str | None = None  # the rule that asked for it
    target: Manoeuvre | None = None  # for CANCEL: the manoeuvre cancelled
