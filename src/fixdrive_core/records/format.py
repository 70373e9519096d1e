"""The project's record format: JSON lines with a header line (version 1).

Layout (docs/records.md gives the full description)::

    {"format": "fixdrive-record", "version": 1, "scenes": 3, "meta": {...RecordMeta...}}
    {...Scene...}
    {...Scene...}
    {...Scene...}

* one JSON object per line, UTF-8; a ``.gz`` suffix means gzip-compressed;
* every object is the dataclass of ``fixdrive_core.scene`` with the same field names;
  fields equal to their default may be left out; unknown fields are an error (a typo in a
  hand-written record must not be silently ignored);
* enums are written by value (``"vehicle"``, ``3``), tuples as arrays, ``None`` as ``null``;
* non-finite floats are the strings ``"inf"`` and ``"-inf"`` (JSON has no infinity; NaN is
  rejected).

``.parquet`` files hold the same header in the schema metadata (key ``fixdrive-record``)
and one row per scene: ``time_s`` (float64) and ``scene`` (the JSON text of the line).
"""

from __future__ import annotations

import dataclasses
import enum
import gzip
import io
import json
import math
import types
import typing
from functools import cache
from pathlib import Path
from typing import Any

from stlrobust.jsonnum import json_number

from .. import scene as sc
from .errors import RecordError

__all__ = ["FORMAT_NAME", "FORMAT_VERSION", "save_record", "load_record", "dumps_record", "loads_record", "to_jsonable", "from_jsonable"]

FORMAT_NAME = "fixdrive-record"
FORMAT_VERSION = 1

_MISSING = dataclasses.MISSING


# ----------------------------------------------------------------------- encoding
def _encode_float(x: float) -> float | str:
    if math.isnan(x):
        raise ValueError("NaN cannot be stored in a record")
    return json_number(x)


def _default_of(f: dataclasses.Field) -> Any:
    if f.default is not _MISSING:
        return f.default
    if f.default_factory is not _MISSING:  # type: ignore[misc]
        return f.default_factory()  # type: ignore[misc]
    return _MISSING


@cache
def _fields(cls: type) -> tuple[tuple[str, Any, Any], ...]:
    hints = typing.get_type_hints(cls, vars(sc))
    return tuple((f.name, hints[f.name], _default_of(f)) for f in dataclasses.fields(cls))


def to_jsonable(obj: Any) -> Any:
    """A scene-model value as plain JSON data (dataclasses -> objects without default fields)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        out: dict[str, Any] = {}
        for name, _hint, default in _fields(type(obj)):
            value = getattr(obj, name)
            if default is not _MISSING and _same(value, default):
                continue
            out[name] = to_jsonable(value)
        return out
    if isinstance(obj, enum.Enum):
        return obj.value
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, int):
        return int(obj)
    if isinstance(obj, float):
        return _encode_float(obj)
    if isinstance(obj, (tuple, list)):
        return [to_jsonable(v) for v in obj]
    # numpy scalars from producers that compute with numpy
    item = getattr(obj, "item", None)
    if callable(item):
        return to_jsonable(item())
    raise TypeError(f"cannot store a {type(obj).__name__} in a record")


def _same(a: Any, b: Any) -> bool:
    try:
        return type(a) is type(b) and bool(a == b)
    except Exception:  # noqa: BLE001 - exotic values simply get written
        return False


# ----------------------------------------------------------------------- decoding
class _DecodeError(Exception):
    def __init__(self, path: str, message: str) -> None:
        super().__init__(message)
        self.path = path
        self.message = message


def _type_name(hint: Any) -> str:
    if hint is type(None):
        return "null"
    if isinstance(hint, type):
        if issubclass(hint, enum.Enum):
            return f"one of {[m.value for m in hint]}"
        return {float: "a number", int: "an integer", bool: "true/false", str: "a string"}.get(
            hint, f"an object ({hint.__name__})"
        )
    return str(hint)


def from_jsonable(hint: Any, value: Any, path: str = "$") -> Any:
    """Rebuild a scene-model value of type ``hint`` from JSON data; errors name ``path``."""
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(hint)
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return from_jsonable(arg, value, path)
            except _DecodeError as exc:
                errors.append(exc)
        if len(errors) == 1:
            raise errors[0]
        raise _DecodeError(path, f"expected {' or '.join(_type_name(a) for a in args)}, got {value!r}")
    if origin is tuple:
        args = typing.get_args(hint)
        if not isinstance(value, list):
            raise _DecodeError(path, f"expected an array, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(from_jsonable(args[0], v, f"{path}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise _DecodeError(path, f"expected an array of {len(args)} items, got {len(value)}")
        return tuple(from_jsonable(a, v, f"{path}[{i}]") for i, (a, v) in enumerate(zip(args, value)))
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            raise _DecodeError(path, f"expected a number, got {value!r}")
        if isinstance(value, str):
            if value in ("inf", "Infinity", "+inf"):
                return math.inf
            if value in ("-inf", "-Infinity"):
                return -math.inf
            raise _DecodeError(path, f"expected a number, got the string {value!r}")
        x = float(value)
        if math.isnan(x):
            raise _DecodeError(path, "NaN is not allowed")
        return x
    if hint is bool:
        if not isinstance(value, bool):
            raise _DecodeError(path, f"expected true or false, got {value!r}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise _DecodeError(path, f"expected an integer, got {value!r}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise _DecodeError(path, f"expected a string, got {value!r}")
        return value
    if isinstance(hint, type) and issubclass(hint, enum.Enum):
        try:
            return hint(value)
        except ValueError:
            raise _DecodeError(path, f"expected one of {[m.value for m in hint]}, got {value!r}") from None
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        if not isinstance(value, dict):
            raise _DecodeError(path, f"expected an object ({hint.__name__}), got {value!r}")
        known = _fields(hint)
        names = {n for n, _, _ in known}
        unknown = sorted(set(value) - names)
        if unknown:
            raise _DecodeError(f"{path}.{unknown[0]}", f"unknown field of {hint.__name__} (fields: {sorted(names)})")
        kwargs = {}
        for name, fhint, default in known:
            if name in value:
                kwargs[name] = from_jsonable(fhint, value[name], f"{path}.{name}")
            elif default is _MISSING:
                raise _DecodeError(f"{path}.{name}", f"missing required field of {hint.__name__}")
        return hint(**kwargs)
    raise _DecodeError(path, f"unsupported type {hint!r}")  # pragma: no cover - model types only


# ------------------------------------------------------------------- whole records
def _header(record: sc.Record) -> dict[str, Any]:
    return {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "scenes": len(record.scenes),
        "meta": to_jsonable(record.meta),
    }


def _dump_line(obj: Any) -> str:
    return json.dumps(obj, ensure_ascii=False, allow_nan=False, separators=(",", ":"))


def dumps_record(record: sc.Record) -> str:
    """The record as JSON-lines text."""
    lines = [_dump_line(_header(record))]
    lines.extend(_dump_line(to_jsonable(s)) for s in record.scenes)
    return "\n".join(lines) + "\n"


def _parse_header(obj: Any, source: str) -> tuple[sc.RecordMeta, int | None]:
    if not isinstance(obj, dict) or obj.get("format") != FORMAT_NAME:
        raise RecordError(
            f"not a {FORMAT_NAME} file: the first line must be its header",
            source=source,
            line=1,
            hint='the header looks like {"format": "fixdrive-record", "version": 1, ...}',
        )
    version = obj.get("version")
    if version != FORMAT_VERSION:
        raise RecordError(
            f"unsupported record format version {version!r} (this library reads version {FORMAT_VERSION})",
            source=source,
            line=1,
            path="version",
        )
    unknown = sorted(set(obj) - {"format", "version", "scenes", "meta"})
    if unknown:
        raise RecordError("unknown header field", source=source, line=1, path=unknown[0])
    try:
        meta = from_jsonable(sc.RecordMeta, obj.get("meta", {}), "meta")
    except _DecodeError as exc:
        raise RecordError(exc.message, source=source, line=1, path=exc.path) from None
    count = obj.get("scenes")
    if count is not None and (isinstance(count, bool) or not isinstance(count, int) or count < 0):
        raise RecordError(f"expected a scene count, got {count!r}", source=source, line=1, path="scenes")
    return meta, count


def _decode_scene(obj: Any, source: str, line: int, index: int) -> sc.Scene:
    try:
        return from_jsonable(sc.Scene, obj, f"scenes[{index}]")
    except _DecodeError as exc:
        raise RecordError(exc.message, source=source, line=line, path=exc.path) from None


def _loads_json(text: str, source: str, line: int) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise RecordError(f"malformed JSON: {exc.msg}", source=source, line=line, column=exc.colno) from None
    except RecursionError:
        raise RecordError("malformed JSON: nested too deeply", source=source, line=line) from None


def _finish(scenes: list[sc.Scene], meta: sc.RecordMeta, count: int | None, source: str) -> sc.Record:
    if count is not None and count != len(scenes):
        raise RecordError(
            f"the header announces {count} scenes but the file holds {len(scenes)} (truncated?)",
            source=source,
            path="scenes",
        )
    for i in range(1, len(scenes)):
        if not scenes[i].time_s > scenes[i - 1].time_s:
            raise RecordError(
                f"scene {i} has time_s {scenes[i].time_s!r}, not after scene {i - 1} ({scenes[i - 1].time_s!r})",
                source=source,
                path=f"scenes[{i}].time_s",
                hint="scenes must be in strictly increasing time order",
            )
    return sc.Record(scenes=tuple(scenes), meta=meta)


def loads_record(text: str, *, source: str = "<string>") -> sc.Record:
    """Parse JSON-lines text written by ``dumps_record``."""
    meta: sc.RecordMeta | None = None
    count: int | None = None
    scenes: list[sc.Scene] = []
    for lineno, raw in enumerate(io.StringIO(text), start=1):
        if not raw.strip():
            continue
        obj = _loads_json(raw, source, lineno)
        if meta is None:
            meta, count = _parse_header(obj, source)
            continue
        scenes.append(_decode_scene(obj, source, lineno, len(scenes)))
    if meta is None:
        raise RecordError("the file is empty: no header line", source=source, line=1)
    return _finish(scenes, meta, count, source)


def save_record(record: sc.Record, path: str | Path) -> None:
    """Write ``record`` to ``path``: ``.jsonl`` (or any name), ``.gz`` compressed, ``.parquet``."""
    path = Path(path)
    if path.suffix.lower() in (".parquet", ".pq"):
        _save_parquet(record, path)
        return
    text = dumps_record(record)
    if path.suffix.lower() == ".gz":
        with gzip.open(path, "wt", encoding="utf-8") as fh:
            fh.write(text)
    else:
        path.write_text(text, encoding="utf-8")


def load_record(path: str | Path) -> sc.Record:
    """Read a record file written by ``save_record``."""
    path = Path(path)
    source = str(path)
    if path.suffix.lower() in (".parquet", ".pq"):
        return _load_parquet(path)
    try:
        if path.suffix.lower() == ".gz":
            with gzip.open(path, "rt", encoding="utf-8") as fh:
                text = fh.read()
        else:
            text = path.read_text(encoding="utf-8")
    except (OSError, EOFError, UnicodeDecodeError) as exc:
        raise RecordError(f"cannot read the file: {exc}", source=source) from None
    return loads_record(text, source=source)


def _pyarrow():
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError as exc:  # pragma: no cover - depends on the environment
        # the reason matters: an installed pyarrow can fail to import (e.g. built for another numpy)
        raise RecordError(f"Parquet records need pyarrow ({exc})", hint="pip install 'fixdrive[parquet]'") from None
    return pa, pq


def _save_parquet(record: sc.Record, path: Path) -> None:
    pa, pq = _pyarrow()
    table = pa.table(
        {
            "time_s": pa.array([s.time_s for s in record.scenes], type=pa.float64()),
            "scene": pa.array([_dump_line(to_jsonable(s)) for s in record.scenes], type=pa.string()),
        }
    )
    table = table.replace_schema_metadata({FORMAT_NAME: _dump_line(_header(record))})
    pq.write_table(table, str(path))


def _load_parquet(path: Path) -> sc.Record:
    pa, pq = _pyarrow()
    source = str(path)
    try:
        table = pq.read_table(str(path))
    except (OSError, ValueError, pa.ArrowException) as exc:
        raise RecordError(f"cannot read the Parquet file: {exc}", source=source) from None
    raw = (table.schema.metadata or {}).get(FORMAT_NAME.encode())
    if raw is None or "scene" not in table.column_names:
        raise RecordError(f"not a {FORMAT_NAME} Parquet file (no header metadata or no 'scene' column)", source=source)
    meta, count = _parse_header(_loads_json(raw.decode("utf-8"), source, 1), source)
    scenes = [
        _decode_scene(_loads_json(text, source, i + 2), source, i + 2, i)
        for i, text in enumerate(table.column("scene").to_pylist())
    ]
    return _finish(scenes, meta, count, source)
