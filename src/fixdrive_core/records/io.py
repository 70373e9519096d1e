"""``read_record``: one entry point for every record file this package reads.

The reader is chosen by the file's content, not only its name:

* the project's format (``.jsonl``, ``.jsonl.gz``, ``.parquet``; the first line is the
  ``fixdrive-record`` header);
* a LawBreaker / LGSVL JSON record (a JSON object with a ``trace`` array);
* an Apollo cyber record (``*.record``, ``*.record.00000``, or a folder of such segments;
  needs the ``apollo`` extra).

With ``road_map`` (a ``RoadMap`` or the path of a map file) every scene's ``RoadContext`` is
measured on the map where the record did not give it.
"""

from __future__ import annotations

import gzip
from pathlib import Path

from ..scene import Record, RoadMap
from .errors import RecordError

__all__ = ["read_record", "record_kind"]

_CYBER_MAGIC = b"\x08\x00\x12"  # every cyber record starts with its header section


def record_kind(path: str | Path) -> str:
    """``"fixdrive"``, ``"lawbreaker-json"`` or ``"apollo"`` for the file at ``path``."""
    path = Path(path)
    name = path.name.lower()
    if path.is_dir():  # Apollo writes long records as segments x.record.00000, x.record.00001, ...
        if any(".record" in p.name for p in path.iterdir()):
            return "apollo"
        raise RecordError("the folder holds no record files", source=str(path))
    try:
        with path.open("rb") as fh:
            head = fh.read(4096)
    except OSError as exc:
        raise RecordError(f"cannot read the file: {exc.strerror or exc}", source=str(path)) from None
    if name.endswith((".parquet", ".pq")):
        return "fixdrive"
    if head[:2] == b"\x1f\x8b":  # gzip
        try:
            with gzip.open(path, "rb") as fh:
                head = fh.read(4096)
        except (OSError, EOFError) as exc:
            raise RecordError(f"cannot read the gzip file: {exc}", source=str(path)) from None
    text = head.lstrip()
    if text.startswith(b"{") and b'"fixdrive-record"' in text.split(b"\n", 1)[0]:
        return "fixdrive"
    if text.startswith(b"{"):
        return "lawbreaker-json"
    if ".record" in name or head.startswith(_CYBER_MAGIC):
        return "apollo"
    raise RecordError(
        "unknown record format",
        source=str(path),
        hint="expected a fixdrive record (.jsonl/.parquet), a LawBreaker JSON record or an Apollo .record file",
    )


def read_record(
    path: str | Path,
    *,
    road_map: RoadMap | str | Path | None = None,
    reorder: bool = False,
) -> Record:
    """Read the record at ``path`` with the reader its content calls for."""
    kind = record_kind(path)
    # each reader is imported when its kind is read (the Apollo one needs the apollo extra)
    if isinstance(road_map, (str, Path)):
        from .roadmap import load_road_map

        road_map = load_road_map(road_map)
    if kind == "fixdrive":
        from .format import load_record

        record = load_record(path)
    elif kind == "lawbreaker-json":
        from .lawbreaker_json import read_lawbreaker_json

        record = read_lawbreaker_json(path, reorder=reorder)
    else:
        from .apollo_record import read_apollo_record

        return read_apollo_record(path, road_map=road_map)
    if road_map is not None:
        from .roadmap import with_road_context

        record = with_road_context(record, road_map)
    return record
