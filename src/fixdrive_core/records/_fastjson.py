"""A faster parse of LawBreaker JSON records with ``msgspec`` (extra ``fast``), or ``None``.

``json.loads`` builds every object of the file; most of a LawBreaker state is payload the
reader never looks at (obstacle polygons, measurements, covariances: about 80 % of the
bytes). ``msgspec`` decodes into ``TypedDict`` schemas that list only the fields
``lawbreaker_json`` reads and skips the rest, about 5x faster on a 30,000-state record
(docs/records.md §8). The result is plain dicts, lists and scalars, the same values
``json.loads`` gives for those fields, so one scene builder serves both parses.

The schema only admits what the reader accepts as it is (numbers as ``int | float``, flags
as ``bool | int | float | null``, names as strings, ...). Anything else (a string where a
number belongs, a missing object, malformed JSON, a number beyond the float range, a lone
surrogate) makes ``decode`` return ``None`` and the caller parses with the standard library,
whose result and error messages (line, column, JSON path) are the reference.

LawBreaker's bridge writes ``NaN`` (``heightAboveGround`` of every obstacle), which is not
JSON and which ``msgspec`` refuses. Every ``NaN``, ``Infinity`` and ``-Infinity`` of the
text is replaced by ``[""]`` before decoding. Outside strings that is a value wherever the
literal was one, so in a skipped field it is skipped, and in a field the reader reads the
schema refuses an array (the standard library then reads the literal as it always did).
Inside a string, valid JSON can only hold the letters raw (``\\N``/``\\I`` are not escapes),
and the replacement's first quote ends the string next to the second: two adjacent strings,
which is never valid JSON, so ``decode`` gives ``None``. Either way no replaced literal can
reach a value the reader uses.
"""

# No ``from __future__ import annotations``: the schema classes below are local to
# ``_build_decoder`` and msgspec reads their annotations as objects.
from typing import Any, Optional, TypedDict, Union

__all__ = ["decode"]

_SENTINEL = '[""]'

_decoder: Any = None  # built on first use (importing this module does no work)


def _build_decoder() -> Any:
    import msgspec

    num = Union[int, float]
    flag = Union[bool, int, float, None]
    scalar = Union[str, int, float, bool, None]  # "any value" fields; containers fall back

    class XY(TypedDict):
        x: num
        y: num

    class XYZ(TypedDict):
        x: num
        y: num
        z: num

    class Pose(TypedDict, total=False):
        position: XY
        heading: num
        linearAcceleration: XYZ

    class Size(TypedDict, total=False):
        length: num
        width: num

    class Chasis(TypedDict, total=False):
        speed: num
        gear: num
        brake: num
        lowBeamOn: flag
        highBeamOn: flag
        hornOn: flag
        engineOn: flag
        turnSignal: num
        error_code: scalar
        day: num
        hours: num
        minutes: num
        seconds: num

    class Lane(TypedDict, total=False):
        number: num
        currentLaneId: scalar
        turn: scalar

    Ego = TypedDict(  # noqa: N806 - a schema type
        "Ego",
        {
            "pose": Pose,
            "size": Size,
            "Chasis": Chasis,
            "currentLane": Lane,
            "planning_of_turn": num,
            "junctionAhead": num,
            "stoplineAhead": num,
            "crosswalkAhead": num,
            "stopSignAhead": num,
            "isTrafficJam": flag,
            "isLaneChanging": flag,
            "isOverTaking": flag,
            "isTurningAround": flag,
            "PriorityNPCAhead": flag,
            "PriorityPedsAhead": flag,
        },
        total=False,
    )

    class Obstacle(TypedDict, total=False):
        name: str
        position: XY
        type: num
        theta: num
        length: num
        width: num
        speed: num
        distToEgo: num

    class Truth(TypedDict, total=False):
        obsList: list[Obstacle]
        NPCAhead: Union[str, None]
        NearestNPC: Union[str, None]
        NPCOpposite: Union[str, None]

    class Light(TypedDict, total=False):
        id: scalar
        color: num
        blink: flag

    class Lights(TypedDict, total=False):
        containLights: flag
        trafficLightList: list[Light]
        trafficLightStopLine: scalar

    State = TypedDict(  # noqa: N806 - a schema type
        "State", {"timestamp": num, "ego": Ego, "truth": Truth, "traffic_lights": Lights}, total=False
    )

    class Clock(TypedDict, total=False):
        hour: num
        minute: num

    class Weather(TypedDict, total=False):
        rain: num
        fog: num
        snow: num
        wetness: num
        sunny: num

    Top = TypedDict(  # noqa: N806 - a schema type
        "Top",
        {
            "trace": list[State],
            "time": Clock,
            "weather": Weather,
            "minEgoObsDist": scalar,
            "destinationReached": scalar,
            "completed": scalar,
            "testResult": scalar,
            "groundTruthPerception": scalar,
            "ScenarioName": scalar,
            "map": scalar,
        },
        total=False,
    )
    return msgspec.json.Decoder(Top)


def decode(text: str) -> Optional[dict]:
    """The fields of a LawBreaker record the reader uses, or ``None`` when ``msgspec`` is
    not installed or does not vouch for the text (then parse with ``json.loads``)."""
    global _decoder
    if _decoder is None:
        try:
            _decoder = _build_decoder()
        except ImportError:
            _decoder = False
    if _decoder is False:
        return None
    import msgspec

    text = text.replace("-Infinity", _SENTINEL).replace("Infinity", _SENTINEL).replace("NaN", _SENTINEL)
    try:
        return _decoder.decode(text)
    except (msgspec.DecodeError, RecursionError):  # ValidationError is a DecodeError
        return None
