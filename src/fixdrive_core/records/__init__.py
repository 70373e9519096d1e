"""Driving records in, scenes and LawBreaker signal traces out.

* ``format``: the project's own record format (JSON lines with a header; Parquet optional).
* ``lawbreaker_json``: LawBreaker / LGSVL JSON records -> ``Record``.
* ``apollo_record``: Apollo cyber ``.record`` files -> ``Record`` (extra ``apollo``).
* ``apollo_writer``: ``Record`` -> an Apollo cyber ``.record`` file (extra ``apollo``).
* ``roadmap``: the small map format and the map-derived ``RoadContext`` of a scene.
* ``signals``: scenes -> the LawBreaker signals as an ``stlrobust.Trace`` (profiles
  ``lawbreaker`` and ``corrected``).

``read_record(path)`` picks the reader from the file. Importing this package does no work.
"""

from __future__ import annotations

from stlrobust._lazy import lazy_exports

_EXPORTS: dict[str, str] = {
    "RecordError": "fixdrive_core.records.errors",
    "save_record": "fixdrive_core.records.format",
    "load_record": "fixdrive_core.records.format",
    "read_record": "fixdrive_core.records.io",
    "read_lawbreaker_json": "fixdrive_core.records.lawbreaker_json",
    "parse_lawbreaker_json": "fixdrive_core.records.lawbreaker_json",
    "read_apollo_record": "fixdrive_core.records.apollo_record",
    "write_apollo_record": "fixdrive_core.records.apollo_writer",
    "load_road_map": "fixdrive_core.records.roadmap",
    "save_road_map": "fixdrive_core.records.roadmap",
    "road_context": "fixdrive_core.records.roadmap",
    "with_road_context": "fixdrive_core.records.roadmap",
    "to_trace": "fixdrive_core.records.signals",
    "scene_signals": "fixdrive_core.records.signals",
    "PROFILES": "fixdrive_core.records.signals",
    "DEFAULT_PROFILE": "fixdrive_core.records.signals",
}
_SUBMODULES = {"errors", "format", "io", "lawbreaker_json", "apollo_record", "apollo_writer", "roadmap", "signals", "geometry"}

__getattr__, __dir__, __all__ = lazy_exports(__name__, _EXPORTS, _SUBMODULES)
