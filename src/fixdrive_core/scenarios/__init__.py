"""Scenarios: the FixDrive benchmark situations S1–S8 and the normal regression suite.

``names()`` lists every shipped scenario, ``load(name)`` returns a validated
``Scenario``, ``load_file(path)`` reads a user's JSON scenario file. The benchmark
scenarios are data files in ``fixdrive_core/scenarios/data``; the normal suite is
generated from templates (``fixdrive_core.scenarios.templates``). Importing this package
does no work.
"""

from __future__ import annotations

from stlrobust._lazy import lazy_exports

_EXPORTS: dict[str, str] = {
    "Scenario": "fixdrive_core.scenarios.schema",
    "names": "fixdrive_core.scenarios.catalog",
    "load": "fixdrive_core.scenarios.catalog",
    "load_file": "fixdrive_core.scenarios.catalog",
    "benchmark_names": "fixdrive_core.scenarios.catalog",
    "normal_names": "fixdrive_core.scenarios.catalog",
    "ScenarioError": "fixdrive_core.scenarios.catalog",
    "SPECS": "fixdrive_core.scenarios.specs",
}
_SUBMODULES = {"schema", "catalog", "templates", "specs"}

__getattr__, __dir__, __all__ = lazy_exports(__name__, _EXPORTS, _SUBMODULES)
