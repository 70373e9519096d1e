"""The table of signals a spec may read: name, kind, unit, default, description.

Kinds: ``bool`` (stored 0/1; a bare name used as a formula means ``name == 1``), ``enum``
(small integer codes compared with ``==``), ``number``. A signal with ``distance_api=True``
can be used as LawBreaker's distance API ``name(r)``, meaning ``name <= r`` (metres).
``rtamt_name`` is the variable name a dialect's rtamt translation gives the signal.

The LawBreaker dialect's table is ``stlrobust.dialects.lawbreaker.signals.LAWBREAKER_SIGNALS``
(also ``stlrobust.LAWBREAKER_SIGNALS``). Users extend a table with their own signals::

    table = LAWBREAKER_SIGNALS.extend(SignalInfo("gap_m", "number", unit="m"))
    stl.compile(text, signals=table)
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import Literal

__all__ = ["SignalInfo", "SignalTable"]

SignalKind = Literal["bool", "enum", "number"]
_KINDS = ("bool", "enum", "number")


@dataclass(frozen=True, slots=True)
class SignalInfo:
    """One signal: its canonical name, kind, unit, default value and meaning.

    ``default`` is the value LawBreaker's trace builder uses when the record has nothing
    (for example 200 m for a map distance with no crosswalk ahead), in ``unit``.
    """

    name: str
    kind: SignalKind = "number"
    unit: str = ""
    default: float = 0.0
    description: str = ""
    rtamt_name: str | None = None
    distance_api: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"a signal needs a non-empty name, got {self.name!r}")
        if self.kind not in _KINDS:
            raise ValueError(f"signal {self.name!r}: kind must be one of {_KINDS}, got {self.kind!r}")
        if isinstance(self.default, bool) or not isinstance(self.default, (int, float)) or math.isnan(self.default):
            raise ValueError(f"signal {self.name!r}: default must be a number, got {self.default!r}")

    @property
    def monitor_name(self) -> str:
        """The variable name in LawBreaker's rtamt strings (the dots dropped by default)."""
        return self.rtamt_name if self.rtamt_name else self.name.replace(".", "")


class SignalTable(Mapping[str, SignalInfo]):
    """An immutable mapping ``name -> SignalInfo``; ``extend`` returns a new table."""

    __slots__ = ("_by_name",)

    def __init__(self, signals: Iterable[SignalInfo] = ()) -> None:
        by_name: dict[str, SignalInfo] = {}
        for info in signals:
            if not isinstance(info, SignalInfo):
                raise TypeError(f"expected SignalInfo, got {type(info).__name__}")
            by_name[info.name] = info
        self._by_name = by_name

    def __getitem__(self, name: str) -> SignalInfo:
        return self._by_name[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._by_name)

    def __len__(self) -> int:
        return len(self._by_name)

    def __repr__(self) -> str:
        return f"SignalTable({len(self)} signals)"

    def extend(self, *signals: SignalInfo | Iterable[SignalInfo]) -> "SignalTable":
        """A new table with ``signals`` added (a signal of the same name is replaced).

        Accepts ``SignalInfo`` objects, iterables of them, or another ``SignalTable``.
        """
        added: list[SignalInfo] = []
        for item in signals:
            if isinstance(item, SignalInfo):
                added.append(item)
            elif isinstance(item, SignalTable):
                added.extend(item.values())
            else:
                added.extend(item)
        return SignalTable([*self._by_name.values(), *added])

    def suggest(self, name: str) -> str | None:
        """The closest known name to ``name`` (for "did you mean"), or ``None``."""
        lowered = {n.lower(): n for n in self._by_name}
        if name.lower() in lowered and lowered[name.lower()] != name:
            return lowered[name.lower()]
        rtamt = {info.monitor_name: info.name for info in self._by_name.values()}
        if name in rtamt:
            return rtamt[name]
        close = difflib.get_close_matches(name, list(self._by_name), n=1, cutoff=0.6)
        return close[0] if close else None

    @classmethod
    def coerce(cls, signals: "SignalTable | Iterable[SignalInfo | str] | Mapping[str, str]") -> "SignalTable":
        """A table from a table, an iterable of ``SignalInfo`` or names (kind ``number``),
        or a mapping ``name -> kind``."""
        if isinstance(signals, SignalTable):
            return signals
        if isinstance(signals, Mapping):
            return cls(SignalInfo(name, kind) for name, kind in signals.items())
        if isinstance(signals, str):
            raise TypeError("signals: expected a SignalTable or an iterable of SignalInfo / names, got a string")
        infos = []
        for item in signals:
            infos.append(item if isinstance(item, SignalInfo) else SignalInfo(str(item)))
        return cls(infos)
