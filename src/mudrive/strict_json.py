"""JSON read strictly: no ``NaN`` / ``Infinity`` constants and no duplicate keys.

Python's ``json`` accepts both, but a tool call with ``"ratio": NaN`` or a key given twice
is an answer to reject, not to guess at (docs/mudrive.md, "JSON"). ``mudrive.from_json``
and fixdrive's LLM client (``fixdrive_core.llm``) read the model's JSON through here.
"""

from __future__ import annotations

import json
from typing import Any

__all__ = ["loads", "where"]


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON number")


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise ValueError(f"duplicate key {key!r}")
        out[key] = value
    return out


def loads(text: str | bytes) -> Any:
    """``json.loads`` that raises ``ValueError`` for the constants and for a duplicate key
    (``json.JSONDecodeError``, a ``ValueError`` too, for text that is not JSON)."""
    return json.loads(text, object_pairs_hook=_no_duplicates, parse_constant=_reject_constant)


def where(exc: json.JSONDecodeError) -> str:
    """json's message with its place: "Expecting value at line 1, column 9"."""
    # some of json's messages end in "at" ("Unterminated string starting at")
    joint = " " if exc.msg.endswith(" at") else " at "
    return f"{exc.msg}{joint}line {exc.lineno}, column {exc.colno}"
