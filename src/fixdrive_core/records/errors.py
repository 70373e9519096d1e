"""``RecordError``: a record (or map) file that cannot be read, and exactly where."""

from __future__ import annotations

from typing import Any

from ..errors import FixdriveInputError

__all__ = ["RecordError"]


class RecordError(FixdriveInputError):
    """A record or map that cannot be read.

    Fields: ``source`` (the file name or ``"<string>"``), ``path`` (the JSON path of the
    offending value, e.g. ``trace[12].ego.Chasis.speed``), ``line`` (1-based, for JSON
    lines and JSON syntax errors) and ``column``.
    """

    def __init__(
        self,
        message: str,
        *,
        source: str = "<string>",
        path: str | None = None,
        line: int | None = None,
        column: int | None = None,
        hint: str | None = None,
    ) -> None:
        super().__init__(message, hint=hint)
        self.source = source
        self.path = path
        self.line = line
        self.column = column

    def location(self) -> str:
        loc = self.source
        if self.line is not None:
            loc += f":{self.line}"
            if self.column is not None:
                loc += f":{self.column}"
        if self.path:
            loc += f": {self.path}"
        return loc

    def __str__(self) -> str:
        text = f"{self.location()}: {self.message}"
        return text if not self.hint else f"{text}\nhint: {self.hint}"

    def to_dict(self) -> dict[str, Any]:
        return {**super().to_dict(), "source": self.source, "path": self.path, "line": self.line, "column": self.column}
