"""The laws in plain English: the statements in ``fixdrive_core/laws_en.json``.

Both the prompt (its "rule" part) and the pictures (the dashboard's law title) name the
broken law in words; this module is the one place that reads the table, so neither of
them imports the other.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from types import MappingProxyType

__all__ = ["LawStatement", "law_statement", "law_statements"]


@dataclass(frozen=True, slots=True)
class LawStatement:
    """A law in plain English: what the article asks, what the spec checks, its parts."""

    name: str
    title: str
    article: str
    text: str
    checks: str
    parts: Mapping[str, str]


@lru_cache(maxsize=1)
def law_statements() -> Mapping[str, LawStatement]:
    """Every law statement shipped in ``fixdrive_core/laws_en.json``, by law name."""
    raw = json.loads(resources.files("fixdrive_core").joinpath("laws_en.json").read_text(encoding="utf-8"))
    out = {}
    for name, entry in raw.items():
        if name.startswith("_"):
            continue
        out[name] = LawStatement(
            name=name,
            title=entry["title"],
            article=entry["article"],
            text=entry["text"],
            checks=entry["checks"],
            parts=MappingProxyType(dict(entry.get("parts", {}))),
        )
    return MappingProxyType(out)


def _normal_law_name(name: str) -> str:
    # "law_46" and "Law46" both mean law46
    return name.lower().replace("law_", "law")


def law_statement(name: str) -> LawStatement | None:
    """The statement of law ``name`` (``law38``, ``law_46``, ``no_collision``), or ``None``."""
    table = law_statements()
    if name in table:
        return table[name]
    key = _normal_law_name(name)
    for law, stmt in table.items():
        if _normal_law_name(law) == key:
            return stmt
    return None
