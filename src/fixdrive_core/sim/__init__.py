"""The built-in simulator: roads, agents, the reference ADS (an Apollo 9.0-like planner) and the run loop.

Deterministic and seeded (numpy only). ``simulate(scenario, seed, controller)`` runs one
scenario; ``BuiltinSimulator`` is the ``fixdrive_core.protocols.Simulator`` implementation
(``SumoSimulator`` the one over Eclipse SUMO, the ``sumo`` extra);
executors run batches. Importing this package does no work.
"""

from __future__ import annotations

from stlrobust._lazy import lazy_exports

_EXPORTS: dict[str, str] = {
    "simulate": "fixdrive_core.sim.engine",
    "run_world": "fixdrive_core.sim.engine",
    "RunOutput": "fixdrive_core.sim.engine",
    "DT_S": "fixdrive_core.sim.engine",
    "build_world": "fixdrive_core.sim.world",
    "World": "fixdrive_core.sim.world",
    "Controller": "fixdrive_core.sim.controller",
    "DefaultController": "fixdrive_core.sim.controller",
    "FixedController": "fixdrive_core.sim.controller",
    "ProgramController": "fixdrive_core.sim.mudrive_controller",
    "Metrics": "fixdrive_core.sim.metrics",
    "SuiteMetrics": "fixdrive_core.sim.metrics",
    "compute_metrics": "fixdrive_core.sim.metrics",
    "suite_metrics": "fixdrive_core.sim.metrics",
    "BuiltinSimulator": "fixdrive_core.sim.simulator",
    "SumoSimulator": "fixdrive_core.sim.sumo",
    "simulator_named": "fixdrive_core.sim.simulator",
    "LocalExecutor": "fixdrive_core.sim.executor",
    "SerialExecutor": "fixdrive_core.sim.executor",
    "RayExecutor": "fixdrive_core.sim.executor",
}
_SUBMODULES = {"geometry", "roads", "lights", "world", "agents", "planner", "controller", "mudrive_controller", "engine", "metrics", "simulator", "executor", "sumo", "sumo_net"}

__getattr__, __dir__, __all__ = lazy_exports(__name__, _EXPORTS, _SUBMODULES)
