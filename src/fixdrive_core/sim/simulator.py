"""``BuiltinSimulator``: the built-in simulator behind the ``fixdrive_core.protocols.Simulator`` protocol.

``run(request)`` never raises for a failing run: an exception inside the run, or a run that
goes over its wall-clock budget, comes back as a result with ``outcome="error"`` and the
error text. ``run_many(requests, executor)`` runs a batch on any executor, in order.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

from mudrive.errors import MudriveError
from stlrobust.errors import StlError

from ..errors import FixdriveError, FixdriveInputError
from ..protocols import SimulationRequest, SimulationResult
from ..scenarios.catalog import shipped
from .executor import SerialExecutor
from .requests import SimulationTimeout, defect_text, error_result, request_controller, request_scenario

__all__ = ["BuiltinSimulator", "run_request", "SimulationTimeout", "SIMULATORS", "simulator_named"]

# the simulators a configuration or the command line names (``PipelineConfig.simulator``, ``--simulator``)
SIMULATORS = ("builtin", "sumo")


def run_request(request: SimulationRequest) -> SimulationResult:
    """Run one request (a top-level function, so process pools can pickle it)."""
    # the engine and the world load the numba kernels (about 0.6 s): imported when a run
    # starts, not when a configuration names this simulator
    from .engine import run_world
    from .world import build_world

    t0 = time.perf_counter()
    name = getattr(request.scenario, "name", str(request.scenario))
    try:
        scenario = request_scenario(request.scenario)
        name = scenario.name
        out = run_world(build_world(scenario, request.seed), request_controller(request), deadline_s=(t0 + request.time_budget_s) if request.time_budget_s else None)
        return SimulationResult(
            scenario=name,
            seed=request.seed,
            outcome=out.outcome,
            metrics=out.metrics.to_dict(),
            record=_with_scenario(out.record, scenario) if request.keep_record else None,
            wall_time_s=time.perf_counter() - t0,
        )
    except Exception as exc:  # noqa: BLE001 - reported for this run, never raised into the batch
        if isinstance(exc, (StlError, MudriveError, FixdriveError)):
            error = str(exc)  # a message for the user, which names its own place
        else:  # a defect: where it happened helps the report of it
            error = defect_text(exc)
        return SimulationResult(scenario=name, seed=request.seed, outcome="error", error=error, wall_time_s=time.perf_counter() - t0)


SCENARIO_ATTRIBUTE = "scenario_json"


def _with_scenario(record: Any, scenario: Any) -> Any:
    """A record of a scenario that is not shipped (a user's file) carries the scenario itself
    (attribute ``scenario_json``), so ``fixdrive repair RECORD`` can replay it wherever the
    file went; a shipped scenario's record names it, as before."""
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
        ex = executor or SerialExecutor()
        return ex.map(run_request, list(requests), on_error=error_result, progress=progress)


def simulator_named(name: str) -> Any:
    """The simulator called ``name`` (``SIMULATORS``): the built-in one, or SUMO (the ``sumo`` extra)."""
    if name == "builtin":
        return BuiltinSimulator()
    if name == "sumo":
        # the sumo extra; its module loads the numba kernels
        from .sumo import SumoSimulator

        return SumoSimulator()
    raise FixdriveInputError(f"unknown simulator {name!r}", hint=f"use one of: {', '.join(SIMULATORS)}")
