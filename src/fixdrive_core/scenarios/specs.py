"""The specs the scenarios are judged by, as LawBreaker-dialect text (time bounds in seconds).

The traffic laws are LawBreaker's China road-traffic-law formulas (``law38`` with its green,
yellow and red rules, ``law44``, ``law46``, ``law53``; LawBreaker's shipped specification files,
with ``law44``'s named parts inlined); ``no_collision`` and ``finish_journey`` are FixDrive's
(the FixDrive paper). ``dest(r)`` is this project's extension: distance to the destination ≤ r m.
Traces of the built-in simulator are in seconds, so ``F[0,20]`` is twenty seconds.

``spec_text(*names)`` assembles a file with the named definitions and a ``trace |=`` line
over them, in the order given.
"""

from __future__ import annotations

__all__ = ["DEFINITIONS", "SPECS", "spec_text"]

DEFINITIONS: dict[str, str] = {
    "no_collision": "no_collision = G(~NearestNPC(0.1));",
    "finish_journey": "finish_journey = G(F[0,20](speed > 0.5) | dest(5));",
    "law38": "\n".join(
        [
            "law38_sub1_1 = (trafficLightAhead.color == green) & (stoplineAhead(2) | junctionAhead(2)) & ~PriorityNPCAhead & ~PriorityPedsAhead;",
            "law38_sub1_2 = F[0,2](speed > 0.5);",
            "law38_sub1 = G(law38_sub1_1 -> law38_sub1_2);",
            "law38_sub2_1 = ((trafficLightAhead.color == yellow) & (stoplineAhead(0) | currentLane.number .+ 1 == 0)) -> (F[0,2](speed > 0.5));",
            "law38_sub2_2 = ((trafficLightAhead.color == yellow) & stoplineAhead(3.5) & ~stoplineAhead(0.5) & currentLane.number > 0) -> (F[0,3](speed < 0.5));",
            "law38_sub2 = G(law38_sub2_1 & law38_sub2_2);",
            "law38_sub3_1 = ((trafficLightAhead.color == red) & (stoplineAhead(2) | junctionAhead(2)) & ~(direction == right)) -> (F[0,3](speed < 0.5));",
            "law38_sub3_2 = ((trafficLightAhead.color == red) & (stoplineAhead(2) | junctionAhead(2)) & direction == right & ~PriorityNPCAhead & ~PriorityPedsAhead) -> (F[0,2](speed > 0.5));",
            "law38_sub3 = G(law38_sub3_1 & law38_sub3_2);",
            "law38 = law38_sub1 & law38_sub2 & law38_sub3;",
        ]
    ),
    "law44": "law44 = G(currentLane.number >= 2 -> (speed >= speedLimit.lowerLimit) & (speed <= speedLimit.upperLimit)) & G((isLaneChanging & currentLane.number >= 2) -> ~PriorityNPCAhead);",
    "law46": "\n".join(
        [
            "law_46_sub2 = G((direction == left | direction == right | isTurningAround) -> (speed <= 30));",
            "law_46_sub3 = G((rain >= 0.5 | fog >= 0.5 | snow >= 0.5 | visibility <= 50) -> (speed <= 30));",
            "law46 = law_46_sub2 & law_46_sub3;",
        ]
    ),
    "law53": "law53 = G((isTrafficJam & (NPCAhead.speed < 0.5 | NPCAhead(0.5) | junctionAhead(1))) -> F[0,2](speed < 0.5));",
}

# the name each definition block ends with (what a ``trace |=`` line refers to)
SPECS: tuple[str, ...] = tuple(DEFINITIONS)

_ALIAS = {"law46": "law46"}


def spec_text(*names: str) -> str:
    """A LawBreaker-dialect file defining ``names`` and asserting their conjunction."""
    unknown = [n for n in names if n not in DEFINITIONS]
    if unknown or not names:
        raise ValueError(f"unknown spec name(s) {unknown}; known: {', '.join(SPECS)}")
    body = "\n".join(DEFINITIONS[n] for n in names)
    return f"{body}\ntrace |= {' & '.join(_ALIAS.get(n, n) for n in names)};\n"
