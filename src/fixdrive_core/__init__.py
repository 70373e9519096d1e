"""fixdrive_core: the FixDrive method, composed from stlrobust and mudrive.

From a driving record that broke a law: find the violation and near-miss moments, draw
them, build a multimodal prompt, get μDrive repairs from an LLM (or from a search that
needs no LLM), replay the scenario with each repair and keep the ones that pass.
The LLM and the simulator sit behind small plug-in protocols (``fixdrive_core.protocols``).

Importing the package does no work.
"""

from __future__ import annotations

from stlrobust._lazy import lazy_exports


__version__ = "0.1.0"

# public name -> module that defines it (loaded on first access, PEP 562)
_EXPORTS: dict[str, str] = {
    "Scene": "fixdrive_core.scene",
    "Record": "fixdrive_core.scene",
    "RecordMeta": "fixdrive_core.scene",
    "RoadMap": "fixdrive_core.scene",
}
_SUBMODULES: set[str] = {"scene"}



__getattr__, __dir__, __all__ = lazy_exports(__name__, _EXPORTS, _SUBMODULES)
