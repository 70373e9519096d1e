"""The ego's control input: what sets the planner's parameters and manoeuvres every tick.

A :class:`Controller` sees the scene the planner sees and returns the effective
``PlannerParameters`` and the manoeuvre requests for this tick. The default returns
Apollo 9.0's defaults and no requests (the ADS as shipped); a μDrive program is run by
``fixdrive_core.sim.mudrive_controller.ProgramController``.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from mudrive.parameters import APOLLO_9_DEFAULTS, ManoeuvreRequest, PlannerParameters

from ..scene import Scene

__all__ = ["Controller", "DefaultController", "FixedController"]


@runtime_checkable
class Controller(Protocol):
    def reset(self) -> None:
        """Forget everything from a previous run (called before the first tick)."""

    def step(self, scene: Scene, time_s: float) -> tuple[PlannerParameters, tuple[ManoeuvreRequest, ...]]:
        """Parameters and manoeuvre requests for the tick at ``time_s`` (seconds)."""


class DefaultController:
    """Apollo 9.0 at its defaults: ``APOLLO_9_DEFAULTS`` and no manoeuvre requests."""

    def reset(self) -> None:
        return None

    def step(self, scene: Scene, time_s: float) -> tuple[PlannerParameters, tuple[ManoeuvreRequest, ...]]:
        return APOLLO_9_DEFAULTS, ()


class FixedController:
    """The same parameters (and requests) on every tick: a parameter change without a program."""

    def __init__(self, params: PlannerParameters, requests: tuple[ManoeuvreRequest, ...] = ()) -> None:
        self.params = params
        self.requests = tuple(requests)

    def reset(self) -> None:
        return None

    def step(self, scene: Scene, time_s: float) -> tuple[PlannerParameters, tuple[ManoeuvreRequest, ...]]:
        return self.params, self.requests
