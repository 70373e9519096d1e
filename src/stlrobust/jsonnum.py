"""Numbers as JSON holds them: the one place the infinities become ``"inf"`` / ``"-inf"``.

Robustness is ±∞ for a formula no sample can move (``true``, an empty ``eventually``
window) and distances are ∞ when nothing is there, but JSON has no infinity. Every JSON
this project writes (``stlrobust eval --json``, records, localisation, reports) spells them
as the strings ``"inf"`` and ``"-inf"``, which ``float()`` reads back.
"""

from __future__ import annotations

import math

__all__ = ["json_number"]


def json_number(x: float, digits: int | None = None) -> float | str:
    """``"inf"`` / ``"-inf"`` for the infinities; otherwise ``x``, rounded to ``digits``
    decimals when given. NaN is the caller's to decide (a record refuses it, a report
    writes ``null``) and passes through unchanged."""
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return x if digits is None else round(x, digits)
