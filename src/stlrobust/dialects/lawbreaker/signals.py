"""The LawBreaker dialect's signal table and named constants.

``LAWBREAKER_SIGNALS`` holds the 49 signals LawBreaker's monitor declares (its
``monitor.py:prepare_for_rules`` on the example trace; see docs/stlrobust.md, "Signals") plus
FixDrive's ``dest``. Names are the LawBreaker *spec* names, dots included
(``trafficLightAhead.color``, ``currentLane.number``, ``NPCAhead`` for the distance to the
vehicle ahead, ``NPCAhead.speed`` for its speed); ``rtamt_name`` is the variable name
LawBreaker's translation gives the same signal (``trafficLightAheadcolor``,
``NPCAheadAhead``, ``warningflashOn``, ...), so a spec can be compared with LawBreaker's
own rtamt strings. It is the default table of a LawBreaker text (``stlrobust.compile``).
"""

from __future__ import annotations

from collections.abc import Mapping

from ...signals import SignalInfo, SignalTable

__all__ = ["LAWBREAKER_SIGNALS", "LAWBREAKER_CONSTANTS"]


# LawBreaker's named constants (driver.py exitTraffic_rule_green/red/...): traffic-light
# colours follow Apollo's TrafficLight.Color, directions Apollo's turn codes.
LAWBREAKER_CONSTANTS: Mapping[str, float] = {
    "green": 3.0,
    "red": 1.0,
    "yellow": 2.0,
    "off": 0.0,
    "forward": 0.0,
    "left": 1.0,
    "right": 2.0,
}


def _b(name: str, description: str, default: float = 0.0, rtamt: str | None = None) -> SignalInfo:
    return SignalInfo(name, "bool", "0/1", default, description, rtamt)


def _dist(name: str, description: str, default: float, rtamt: str | None = None) -> SignalInfo:
    return SignalInfo(name, "number", "m", default, description, rtamt, distance_api=True)


# Sources: LawBreaker's TracePreprocess.py, monitor.py and bridge/lgsvl_method.py (docs/records.md §4).
LAWBREAKER_SIGNALS = SignalTable(
    [
        # ego kinematics
        SignalInfo("speed", "number", "km/h", 0.0, "ego speed, 3.6 x chassis speed_mps"),
        SignalInfo("acc", "number", "m/s^2", 0.0, "norm of the ego's linear acceleration"),
        SignalInfo("brake", "number", "%", 0.0, "brake pedal (chassis brake_percentage)"),
        SignalInfo(
            "gear", "enum", "", 0.0,
            "gear location: NEUTRAL 0, DRIVE 1, REVERSE 2, PARKING 3, LOW 4, INVALID 5, NONE 6",
        ),
        # vehicle state
        _b("engineOn", "engine running"),
        _b("highBeamOn", "high beam on"),
        _b("lowBeamOn", "low beam on"),
        _b("hornOn", "horn sounding"),
        SignalInfo("turnSignal", "enum", "", 0.0, "turn signal: 0 none, 1 left, 2 right (LawBreaker stores 0/1 only)"),
        _b("fogLightOn", "fog light on (LawBreaker: constant 0)"),
        _b("warningFlashOn", "hazard warning flash on (LawBreaker: constant 0)", rtamt="warningflashOn"),
        _b("manualIntervention", "a human took over"),
        SignalInfo("direction", "enum", "", 0.0, "planned turn: 0 forward, 1 left, 2 right"),
        # manoeuvres
        _b("isLaneChanging", "ego is changing lanes"),
        _b("isOverTaking", "ego is overtaking"),
        _b("isTurningAround", "ego is making a U-turn"),
        # lane and limits
        SignalInfo("currentLane.number", "number", "lanes", 0.0, "number of lanes of the ego's road (0 in a junction)"),
        SignalInfo("currentLane.direction", "enum", "", 0.0, "turn code of the ego's lane (LawBreaker: always 0)"),
        SignalInfo("speedLimit.lowerLimit", "number", "km/h", 0.0, "lower speed limit"),
        SignalInfo("speedLimit.upperLimit", "number", "km/h", 1000.0, "upper speed limit"),
        # map distances (distance APIs: crosswalkAhead(r) means crosswalkAhead <= r)
        _dist("crosswalkAhead", "distance to the next crosswalk ahead", 200.0),
        _dist("junctionAhead", "distance to the next junction ahead", 200.0),
        _dist("stopSignAhead", "distance to the next stop sign's stop line ahead", 200.0),
        _dist("stoplineAhead", "distance to the next stop line (0 when over it)", 200.0),
        _dist(
            "specialLocationAhead", "distance to the next special location ahead (LawBreaker: constant 0)",
            0.0, rtamt="specialLocationAheadlocation",
        ),
        SignalInfo("specialLocationAhead.type", "enum", "", 0.0, "type of the special location ahead"),
        # road
        _b("signalAhead", "a traffic signal is ahead"),
        _b("honkingAllowed", "honking is allowed here (LawBreaker: constant 1)", default=1.0),
        _b("streetLightOn", "street lights are on (LawBreaker: constant 0)"),
        # traffic light
        SignalInfo(
            "trafficLightAhead.color", "enum", "", 3.0,
            "colour of the light ahead: UNKNOWN 0, red 1, yellow 2, green 3, BLACK 4 (green when none)",
        ),
        _b("trafficLightAhead.isBlinking", "the light ahead is blinking", rtamt="trafficLightAheadblink"),
        SignalInfo(
            "trafficLightAhead.direction.color", "enum", "", 3.0, "colour of the arrow light ahead",
            "trafficLightAheadArrowDirectioncolor",
        ),
        _b(
            "trafficLightAhead.direction.isBlinking", "the arrow light ahead is blinking",
            rtamt="trafficLightAheadArrowDirectionblink",
        ),
        # traffic
        _b("PriorityNPCAhead", "a vehicle with priority is ahead"),
        _b("PriorityPedsAhead", "a pedestrian with priority is ahead"),
        _b("isTrafficJam", "at least 3 slow vehicles in the junction ahead"),
        # other agents (distances in m, speeds in m/s, as LawBreaker's record builder)
        _dist("NPCAhead", "distance to the nearest vehicle ahead in the ego's lane", 1000.0, "NPCAheadAhead"),
        SignalInfo("NPCAhead.speed", "number", "m/s", 0.0, "speed of the vehicle ahead"),
        _dist("NearestNPC", "distance to the nearest vehicle (0 when touching)", 1000.0, "NearestNPCAhead"),
        SignalInfo("NearestNPC.speed", "number", "m/s", 0.0, "speed of the nearest vehicle"),
        _dist("NPCOpposite", "distance to the nearest oncoming vehicle within 30 m", 1000.0, "NPCOppositeAhead"),
        SignalInfo("NPCOpposite.speed", "number", "m/s", 0.0, "speed of the nearest oncoming vehicle"),
        # environment
        SignalInfo("rain", "number", "0..1", 0.0, "rain intensity"),
        SignalInfo("fog", "number", "0..1", 0.0, "fog density"),
        SignalInfo("snow", "number", "0..1", 0.0, "snow intensity"),
        SignalInfo("sunny", "number", "0..1", 0.0, "sunshine"),
        SignalInfo("wetness", "number", "0..1", 0.0, "road wetness"),
        SignalInfo("visibility", "number", "m", 100.0, "visibility"),
        SignalInfo("Time", "number", "h", 12.0, "time of day, hours + minutes/60 (20:00 is 20.0)"),
        # FixDrive's extension: dest(r) means "within r metres of the destination"
        _dist("dest", "distance to the destination", 1000.0),
    ]
)
