"""``Trace``: strictly increasing, finite time stamps plus named float64 signals.

Validation happens once, here, so the kernels can assume clean arrays. Every problem is a
``TraceError`` that names the signal and the sample index.
"""

from __future__ import annotations

import csv
import difflib

from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .errors import TraceError

__all__ = ["Trace"]


def _as_float_array(values: Any, what: str) -> np.ndarray:
    try:
        arr = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TraceError(f"{what}: values are not numbers ({exc})", signal=what) from None
    if arr.ndim != 1:
        raise TraceError(f"{what}: expected a one-dimensional sequence, got shape {arr.shape}", signal=what)
    return arr


class Trace:
    """A finite, time-stamped multi-signal trace.

    ``time`` holds strictly increasing finite stamps in the trace's time unit (the unit of
    every interval bound of a spec evaluated on it). ``signals`` maps names to sequences of
    the same length. Signal values may be ±inf (meaningful in robustness) but not NaN.

    >>> tr = Trace([0.0, 0.1, 0.2], {"speed": [0.0, 1.0, 2.0]})
    >>> len(tr), tr.names
    (3, ('speed',))
    """

    __slots__ = ("_time", "_signals", "time_unit")

    def __init__(
        self,
        time: Sequence[float] | np.ndarray,
        signals: Mapping[str, Sequence[float] | np.ndarray],
        *,
        time_unit: str = "s",
    ) -> None:
        t = _as_float_array(time, "time")
        if t.size == 0:
            raise TraceError("the trace is empty: it needs at least one sample", signal="time")
        bad = np.flatnonzero(~np.isfinite(t))
        if bad.size:
            i = int(bad[0])
            raise TraceError(f"time stamp {i} is {float(t[i])!r}; time stamps must be finite", signal="time", index=i)
        steps = np.diff(t)
        bad = np.flatnonzero(steps <= 0)
        if bad.size:
            i = int(bad[0]) + 1
            kind = "duplicate" if steps[i - 1] == 0 else "out of order"
            raise TraceError(
                f"time stamp {i} ({float(t[i])!r}) is {kind}: it must be greater than stamp {i - 1} ({float(t[i - 1])!r})",
                signal="time",
                index=i,
                hint="sort the samples by time and drop duplicates before building the trace",
            )
        if not isinstance(signals, Mapping):
            raise TraceError("signals must be a mapping from signal name to values")
        cols: dict[str, np.ndarray] = {}
        for name, values in signals.items():
            if not isinstance(name, str) or not name:
                raise TraceError(f"signal names must be non-empty strings, got {name!r}")
            arr = _as_float_array(values, name)
            if arr.shape[0] != t.shape[0]:
                raise TraceError(
                    f"signal {name!r} has {arr.shape[0]} samples but the trace has {t.shape[0]} time stamps",
                    signal=name,
                )
            nan = np.flatnonzero(np.isnan(arr))
            if nan.size:
                i = int(nan[0])
                raise TraceError(f"signal {name!r} is NaN at sample {i}", signal=name, index=i)
            arr = np.ascontiguousarray(arr)
            arr.setflags(write=False)
            cols[name] = arr
        t = np.ascontiguousarray(t)
        t.setflags(write=False)
        self._time = t
        self._signals = cols
        self.time_unit = time_unit

    # ----------------------------------------------------------------- access
    @property
    def time(self) -> np.ndarray:
        return self._time

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self._signals)

    @property
    def signals(self) -> Mapping[str, np.ndarray]:
        return dict(self._signals)

    def __len__(self) -> int:
        return int(self._time.shape[0])

    def __contains__(self, name: object) -> bool:
        return name in self._signals

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self._signals[name]
        except KeyError:
            raise TraceError(
                f"the trace has no signal {name!r}",
                signal=name,
                hint=_suggest(name, self._signals),
            ) from None

    def require(self, names: Iterable[str]) -> None:
        """Raise one ``TraceError`` naming every signal of ``names`` the trace lacks."""
        missing = sorted(set(names) - set(self._signals))
        if missing:
            raise TraceError(
                "the trace lacks signal(s) " + ", ".join(repr(m) for m in missing),
                signal=missing[0],
                hint=_suggest(missing[0], self._signals),
            )

    def prefix(self, k: int) -> "Trace":
        """The first ``k`` samples (``1 <= k <= len(self)``)."""
        if not 1 <= k <= len(self):
            raise TraceError(f"prefix length {k} is outside 1..{len(self)}")
        return Trace(self._time[:k], {n: a[:k] for n, a in self._signals.items()}, time_unit=self.time_unit)

    def __repr__(self) -> str:
        return f"Trace(n={len(self)}, signals={list(self._signals)!r}, time_unit={self.time_unit!r})"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Trace):
            return NotImplemented
        return (
            np.array_equal(self._time, other._time)
            and self._signals.keys() == other._signals.keys()
            and all(np.array_equal(a, other._signals[n]) for n, a in self._signals.items())
        )

    __hash__ = None  # type: ignore[assignment]

    # ------------------------------------------------------------ constructors
    @classmethod
    def from_records(
        cls,
        records: Iterable[Mapping[str, Any]],
        *,
        time: str = "time",
        time_unit: str = "s",
    ) -> "Trace":
        """Build a trace from row dictionaries (``{"time": 0.1, "speed": 3.0, ...}``).

        Every row must have the same keys as the first one.
        """
        rows = list(records)
        if not rows:
            raise TraceError("the trace is empty: no records given")
        keys = [k for k in rows[0] if k != time]
        if time not in rows[0]:
            raise TraceError(f"record 0 has no time field {time!r}", signal=time, index=0)
        cols: dict[str, list[float]] = {k: [] for k in keys}
        stamps: list[float] = []
        expected = set(rows[0])
        for i, row in enumerate(rows):
            if set(row) != expected:
                missing = sorted(expected - set(row))
                extra = sorted(set(row) - expected)
                raise TraceError(
                    f"record {i} has different fields from record 0 (missing {missing}, extra {extra})",
                    signal=(missing or extra)[0],
                    index=i,
                )
            stamps.append(row[time])
            for k in keys:
                cols[k].append(row[k])
        return cls(stamps, cols, time_unit=time_unit)

    @classmethod
    def from_csv(cls, path: str | Path, *, time: str = "time", time_unit: str | None = None) -> "Trace":
        """Read a CSV file with a header row; the ``time`` column holds the stamps.

        The time column's header may carry its unit in brackets, as ``to_csv`` writes a
        unit other than seconds: ``time[lb]`` is the column ``time`` in LawBreaker's time
        unit. ``time_unit`` defaults to that unit, else to ``"s"``; a ``time_unit`` that
        contradicts the header is an error.
        """
        path = Path(path)
        try:
            with path.open(newline="") as fh:
                reader = csv.reader(fh)
                header = next(reader, None)
                if header is None:
                    raise TraceError(f"{path}: the file is empty")
                header = [h.strip() for h in header]
                column, unit = _time_column(header, time, time_unit, f"{path}:1")
                data: list[list[float]] = [[] for _ in header]
                for lineno, row in enumerate(reader, start=2):
                    if not row or all(not c.strip() for c in row):
                        continue
                    if len(row) != len(header):
                        raise TraceError(
                            f"{path}:{lineno}: expected {len(header)} fields, got {len(row)}", index=lineno - 2
                        )
                    for j, cell in enumerate(row):
                        try:
                            data[j].append(float(cell))
                        except ValueError:
                            raise TraceError(
                                f"{path}:{lineno}: column {header[j]!r} holds {cell!r}, expected a number",
                                signal=header[j],
                                index=lineno - 2,
                            ) from None
        except OSError as exc:
            raise TraceError(f"cannot read {path}: {exc.strerror or exc}") from None
        cols = dict(zip(header, data))
        stamps = cols.pop(column)
        return cls(stamps, cols, time_unit=unit)

    def to_csv(self, path: str | Path, *, time: str = "time") -> None:
        """Write a CSV file: a header row, then one row per sample. A time unit other than
        seconds is written into the time column's header (``time[lb]``), so ``from_csv``
        reads it back."""
        path = Path(path)
        with path.open("w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow([_time_header(time, self.time_unit), *self._signals])
            cols = [self._time, *self._signals.values()]
            for i in range(len(self)):
                writer.writerow([repr(float(c[i])) for c in cols])

    @classmethod
    def from_parquet(cls, path: str | Path, *, time: str = "time", time_unit: str | None = None) -> "Trace":
        """Read a Parquet file (needs the ``parquet`` extra: pyarrow); the time column's name
        carries its unit as in ``from_csv``."""
        try:
            import pyarrow.parquet as pq
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise TraceError(
                f"reading Parquet needs pyarrow ({exc})", hint="pip install 'fixdrive[parquet]'"
            ) from None
        try:
            table = pq.read_table(str(path))
        except (OSError, ValueError) as exc:
            raise TraceError(f"cannot read {path}: {exc}") from None
        column, unit = _time_column(list(table.column_names), time, time_unit, str(path))
        cols = {n: table.column(n).to_numpy(zero_copy_only=False) for n in table.column_names}
        stamps = cols.pop(column)
        return cls(stamps, cols, time_unit=unit)

    def to_parquet(self, path: str | Path, *, time: str = "time") -> None:
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise TraceError(f"writing Parquet needs pyarrow ({exc})", hint="pip install 'fixdrive[parquet]'") from None
        table = pa.table({_time_header(time, self.time_unit): self._time, **self._signals})
        pq.write_table(table, str(path))

    @classmethod
    def read(cls, path: str | Path, *, time: str = "time", time_unit: str | None = None) -> "Trace":
        """Read a trace file by its extension: ``.csv`` or ``.parquet`` (the time unit as
        ``from_csv`` finds it)."""
        suffix = Path(path).suffix.lower()
        if suffix == ".csv":
            return cls.from_csv(path, time=time, time_unit=time_unit)
        if suffix in (".parquet", ".pq"):
            return cls.from_parquet(path, time=time, time_unit=time_unit)
        raise TraceError(f"{path}: unknown trace format {suffix!r}", hint="use a .csv or .parquet file")


def _time_header(time: str, unit: str) -> str:
    return time if unit == "s" else f"{time}[{unit}]"


def _time_column(header: list[str], time: str, time_unit: str | None, where: str) -> tuple[str, str]:
    """The header's time column and the trace's time unit: ``time`` (``time_unit`` or
    seconds) or ``time[UNIT]``."""
    found = [h for h in header if h == time or (h.startswith(time + "[") and h.endswith("]"))]
    if not found:
        raise TraceError(f"{where}: no {time!r} column in the header {header}", signal=time)
    if len(found) > 1:
        raise TraceError(f"{where}: more than one time column: {found}", signal=time)
    column = found[0]
    unit = column[len(time) + 1 : -1] if column != time else None
    if unit is not None and time_unit is not None and unit != time_unit:
        raise TraceError(
            f"{where}: the time column {column!r} says the unit is {unit!r}, not {time_unit!r}",
            signal=time,
            hint="leave time_unit out to take the file's unit",
        )
    return column, unit or time_unit or "s"


def _suggest(name: str, known: Mapping[str, Any]) -> str | None:
    close = difflib.get_close_matches(name, list(known), n=1)
    return f"did you mean {close[0]!r}?" if close else None


