"""``BuiltinSimulator``: the built-in simulator behind the ``fixdrive_core.protocols.Simulator`` protocol.

``run(request)`` never raises for a failing run: an exception inside the run, or a run that
goes over its wall-clock budget, comes back as a result with ``outcome="error"`` and the
error text. ``run_many(requests, executor)`` runs a batch on any executor, in order.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Sequence
from typing import Any

from ..protocols import SimulationRequest, SimulationResult

__all__ = ["BuiltinSimulator", "run_request", "SimulationTimeout", "SIMULATORS", "simulator_named"]

# the simulators a configuration or the command line names (``PipelineConfig.simulator``, ``--simulator``)
SIMULATORS = ("builtin", "sumo")


class SimulationTimeout(RuntimeError):
    """A run went over its wall-clock budget."""


def _scenario(obj: Any):
    from ..scenarios import load
    from ..scenarios.schema import Scenario

    return obj if isinstance(obj, Scenario) else load(str(obj))


def _controller(request: SimulationRequest):
    from .controller import FixedController
    from .mudrive_controller import ProgramController

    if request.program is not None:
        return ProgramController(request.program)
    if request.parameters is not None:
        return FixedController(request.parameters)
    return None


def run_request(request: SimulationRequest) -> SimulationResult:
    """Run one request (a top-level function, so process pools can pickle it)."""
    from .engine import run_world
    from .world import build_world

    t0 = time.perf_counter()
    name = getattr(request.scenario, "name", str(request.scenario))
    try:
        scenario = _scenario(request.scenario)
        name = scenario.name
        out = run_world(build_world(scenario, request.seed), _controller(request), deadline_s=(t0 + request.time_budget_s) if request.time_budget_s else None)
        return SimulationResult(
            scenario=name,
            seed=request.seed,
            outcome=out.outcome,
            metrics=out.metrics.to_dict(),
            record=_with_scenario(out.record, scenario) if request.keep_record else None,
            wall_time_s=time.perf_counter() - t0,
        )
    except Exception as exc:  # noqa: BLE001 - reported for this run, never raised into the batch
        from mudrive.errors import MudriveError
        from stlrobust.errors import StlError

        from ..errors import FixdriveError

        if isinstance(exc, (StlError, MudriveError, FixdriveError)):
            error = str(exc)  # a message for the user, which names its own place
        else:  # a defect: where it happened helps the report of it
            last = traceback.extract_tb(exc.__traceback__)[-1] if exc.__traceback__ else None
            where = f" ({last.filename.rsplit('/', 1)[-1]}:{last.lineno})" if last else ""
            error = f"{type(exc).__name__}: {exc}{where}"
        return SimulationResult(scenario=name, seed=request.seed, outcome="error", error=error, wall_time_s=time.perf_counter() - t0)


SCENARIO_ATTRIBUTE = "scenario_json"


def _with_scenario(record: Any, scenario: Any) -> Any:
    """A record of a scenario that is not shipped (a user's file) carries the scenario itself
    (attribute ``scenario_json``), so ``fixdrive repair RECORD`` can replay it wherever the
    file went; a shipped scenario's record names it, as before."""
    from dataclasses import replace

    from ..scenarios.catalog import shipped

    if shipped(scenario):
        return record
    meta = record.meta
    return replace(record, meta=replace(meta, attributes=(*meta.attributes, (SCENARIO_ATTRIBUTE, scenario.model_dump_json()))))


class BuiltinSimulator:
    """The built-in deterministic simulator (``fixdrive_core.sim``)."""

    name = "builtin"

    def run(self, request: SimulationRequest) -> SimulationResult:
        return run_request(request)

    def run_many(self, requests: Sequence[SimulationRequest], executor: Any = None, *, progress: Any = None) -> list[SimulationResult]:
        from .executor import SerialExecutor

        ex = executor or SerialExecutor()
        return ex.map(run_request, list(requests), on_error=_error_result, progress=progress)


def _error_result(request: SimulationRequest, exc: BaseException) -> SimulationResult:
    return SimulationResult(scenario=str(getattr(request.scenario, "name", request.scenario)), seed=request.seed, outcome="error", error=f"{type(exc).__name__}: {exc}")


def simulator_named(name: str) -> Any:
    """The simulator called ``name`` (``SIMULATORS``): the built-in one, or SUMO (the ``sumo`` extra)."""
    if name == "builtin":
        return BuiltinSimulator()
    if name == "sumo":
        from .sumo import SumoSimulator

        return SumoSimulator()
    from ..errors import FixdriveInputError

    raise FixdriveInputError(f"unknown simulator {name!r}", hint=f"use one of: {', '.join(SIMULATORS)}")
