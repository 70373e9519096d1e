"""Run a μDrive program as the ego's controller (the interpreter of ``mudrive``).

Thin on purpose: every tick the scene becomes a ``mudrive.SensedState``
(``fixdrive_core.sensing.sensed_state``), and ``mudrive.Interpreter(program).step(state,
time_s)`` decides the effective ``PlannerParameters`` and the manoeuvre requests. ``mudrive``
is imported when a ``ProgramController`` is made, so an installation without the
interpreter gives one clear error instead of an import failure somewhere else.
"""

from __future__ import annotations

import functools
from typing import Any

from mudrive.parameters import ManoeuvreRequest, PlannerParameters

from ..errors import FixdriveInputError
from ..scene import Scene

__all__ = ["ProgramController", "InterpreterUnavailable"]


class InterpreterUnavailable(FixdriveInputError):
    """The installed ``mudrive`` has no interpreter, so a program cannot drive the simulator."""


@functools.lru_cache(maxsize=64)
def _parse(text: str) -> Any:
    """``mudrive.parse``, once per program text: a repair is replayed on many seeds, and the
    parsed ``Program`` is immutable (frozen pydantic models), so the runs can share it."""
    import mudrive

    return mudrive.parse(text)


class ProgramController:
    """The controller for a μDrive program: source text or a parsed ``mudrive.ast.Program``."""

    def __init__(self, program: Any, **interpreter_options: Any) -> None:
        try:
            import mudrive
            from mudrive.interpreter import Interpreter
        except ImportError as exc:
            raise InterpreterUnavailable(
                "this mudrive has no Interpreter, so a μDrive program cannot be run in the simulator",
                hint="run without --program (Apollo 9.0 defaults), or install a mudrive with mudrive.interpreter",
            ) from exc
        from ..sensing import sensed_state

        if isinstance(program, str):
            program = _parse(program)
        self._sense = sensed_state
        self._interp = Interpreter(program, **interpreter_options)

    def reset(self) -> None:
        self._interp.reset()

    def step(self, scene: Scene, time_s: float) -> tuple[PlannerParameters, tuple[ManoeuvreRequest, ...]]:
        return self.step_state(self._sense(scene), time_s)

    def step_state(self, state: Any, time_s: float) -> tuple[PlannerParameters, tuple[ManoeuvreRequest, ...]]:
        """``step`` for a scene's ``mudrive.SensedState`` already derived (the simulator derives it from its arrays)."""
        decision = self._interp.step(state, time_s)
        return decision.parameters, decision.manoeuvres
