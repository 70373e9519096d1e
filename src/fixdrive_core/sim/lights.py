"""Traffic-light phase plans: the colour of a light at a time (Dreamland ``stateGroup`` semantics, cyclic)."""

from __future__ import annotations

import numpy as np

from ..scene import LightColor
from ..scenarios.schema import LightPlan

__all__ = ["PhasePlan", "COLOR_CODES"]

COLOR_CODES = {
    "red": int(LightColor.RED),
    "yellow": int(LightColor.YELLOW),
    "green": int(LightColor.GREEN),
    "black": int(LightColor.BLACK),
    "unknown": int(LightColor.UNKNOWN),
}


class PhasePlan:
    """The phases of one light, repeating; ``color(t)`` is an Apollo ``TrafficLight.Color`` code."""

    __slots__ = ("_ends", "_codes", "_cycle_s", "_offset_s")

    def __init__(self, plan: LightPlan, shift_s: float = 0.0) -> None:
        durations = np.array([d for _, d in plan.phases], dtype=float)
        self._ends = np.cumsum(durations)
        self._codes = [COLOR_CODES[c] for c, _ in plan.phases]
        self._cycle_s = float(self._ends[-1])
        self._offset_s = plan.offset_s + shift_s

    def _phase_t(self, time_s: float) -> float:
        # before the plan's start the first phase holds (a shifted plan never starts mid-cycle)
        return max(time_s - self._offset_s, 0.0) % self._cycle_s

    def color(self, time_s: float) -> int:
        phase_t = self._phase_t(time_s)
        idx = int(np.searchsorted(self._ends, phase_t, side="right"))
        return self._codes[min(idx, len(self._codes) - 1)]

    def time_to_change_s(self, time_s: float) -> float:
        phase_t = self._phase_t(time_s)
        idx = int(np.searchsorted(self._ends, phase_t, side="right"))
        return float(self._ends[min(idx, len(self._ends) - 1)] - phase_t)
