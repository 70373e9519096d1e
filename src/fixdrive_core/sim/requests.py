"""What every simulator does with a ``SimulationRequest`` around the run itself.

The built-in simulator (``simulator.py``) and the SUMO one (``sumo.py``) read a request
the same way: the scenario it names, the controller it asks for (a μDrive program, fixed
parameters, or Apollo's defaults), and the result a failed run reports. The engine raises
``SimulationTimeout`` when a run goes over the request's wall-clock budget.
"""

from __future__ import annotations

import traceback
from typing import Any

from ..protocols import SimulationRequest, SimulationResult
from ..scenarios import load
from ..scenarios.schema import Scenario
from .controller import FixedController
from .mudrive_controller import ProgramController

__all__ = ["SimulationTimeout", "request_scenario", "request_controller", "defect_text", "error_result"]


class SimulationTimeout(RuntimeError):
    """A run went over its wall-clock budget."""


def request_scenario(obj: Any) -> Scenario:
    """The scenario a request names: a ``Scenario``, or the name of a shipped one."""
    return obj if isinstance(obj, Scenario) else load(str(obj))


def request_controller(request: SimulationRequest) -> ProgramController | FixedController | None:
    """The controller the request asks for; ``None`` means Apollo 9.0's defaults."""
    if request.program is not None:
        return ProgramController(request.program)
    if request.parameters is not None:
        return FixedController(request.parameters)
    return None


def defect_text(exc: BaseException) -> str:
    """``Type: message (file.py:line)``: an unexpected error, with the place it was raised,
    which helps the report of it."""
    last = traceback.extract_tb(exc.__traceback__)[-1] if exc.__traceback__ else None
    where = f" ({last.filename.rsplit('/', 1)[-1]}:{last.lineno})" if last else ""
    return f"{type(exc).__name__}: {exc}{where}"


def error_result(request: SimulationRequest, exc: BaseException) -> SimulationResult:
    """The result of a request whose run an executor could not even start or finish."""
    return SimulationResult(scenario=str(getattr(request.scenario, "name", request.scenario)), seed=request.seed, outcome="error", error=f"{type(exc).__name__}: {exc}")
