"""The error hierarchy of mudrive.

Every error the package raises on bad input is a ``MudriveError``; the leaves also inherit
``ValueError``. Errors carry fields, not pre-formatted strings: a list of ``Diagnostic``
objects, each with a location (a ``SourceSpan`` into DSL text, or a ``JsonPath`` into an
LLM's JSON answer), what was expected and a hint. ``str()`` renders them
(``file:line:col``, the source line with a caret, the expectation, the hint) and
``to_dict()`` gives the same data as JSON, because the FixDrive repair loop sends the
diagnostics back to the LLM.

Classes:

* ``MudriveSyntaxError``: the text is not a μDrive program (raised by ``parse``);
* ``MudriveCheckError``: well formed but wrong against the catalogue (raised by ``check``);
* ``MudriveSchemaError``: a JSON answer that does not fit the schema (raised by ``from_json``);
* ``MudriveCompileError``: a valid program a backend cannot express (raised by ``compile``);
* ``MudriveCatalogueError``: a broken catalogue data file.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

from stlrobust.errors import DiagnosedError, HintedError
from stlrobust.span import SourceSpan, render_excerpt

__all__ = [
    "JsonPath",
    "Diagnostic",
    "Severity",
    "MudriveError",
    "MudriveSyntaxError",
    "MudriveCheckError",
    "MudriveSchemaError",
    "MudriveCompileError",
    "MudriveCatalogueError",
]

Severity = Literal["error", "warning"]


@dataclass(frozen=True, slots=True)
class JsonPath:
    """A location inside a JSON document: the keys and indices from the root.

    ``str(JsonPath(("rules", 0, "actions", 1, "distance_m")))`` is
    ``$.rules[0].actions[1].distance_m``.
    """

    parts: tuple[str | int, ...] = ()

    def __truediv__(self, part: str | int) -> "JsonPath":
        return JsonPath((*self.parts, part))

    def __str__(self) -> str:
        out = "$"
        for part in self.parts:
            out += f"[{part}]" if isinstance(part, int) else f".{part}"
        return out

    def to_list(self) -> list[str | int]:
        return list(self.parts)


Location = SourceSpan | JsonPath | None


@dataclass(frozen=True)
class Diagnostic:
    """One finding about a program: where, what is wrong, what was expected, how to fix it.

    ``code`` is a stable machine-readable kind (``unknown-name``, ``arity``, ``type``,
    ``range``, ``enum``, ``negation``, ``unit``, ``never-fires``, ``conflict``,
    ``duplicate-name``, ``syntax``, ``json``, ``backend``, ...): see ``docs/mudrive.md``.
    """

    message: str
    location: Location = None
    code: str = ""
    severity: Severity = "error"
    expected: tuple[str, ...] = ()
    hint: str | None = None
    source_name: str = "<string>"
    source_text: str | None = field(default=None, repr=False, compare=False)

    def where(self) -> str:
        if isinstance(self.location, SourceSpan):
            return f"{self.source_name}:{self.location.line}:{self.location.column}"
        if isinstance(self.location, JsonPath):
            return f"{self.source_name}:{self.location}"
        return self.source_name

    def render(self) -> str:
        parts = [f"{self.where()}: {self.severity}: {self.message}"]
        if isinstance(self.location, SourceSpan) and self.source_text is not None:
            parts.append(render_excerpt(self.source_text, self.location))
        if self.expected:
            parts.append("expected: " + ", ".join(self.expected))
        if self.hint:
            parts.append(f"hint: {self.hint}")
        return "\n".join(parts)

    def to_dict(self) -> dict[str, Any]:
        span = self.location.to_dict() if isinstance(self.location, SourceSpan) else None
        path = str(self.location) if isinstance(self.location, JsonPath) else None
        return {
            "severity": self.severity,
            "code": self.code,
            "message": self.message,
            "source_name": self.source_name,
            "span": span,
            "json_path": path,
            "expected": list(self.expected),
            "hint": self.hint,
        }

    def with_source(self, source_name: str, source_text: str | None) -> "Diagnostic":
        return Diagnostic(
            self.message,
            self.location,
            self.code,
            self.severity,
            self.expected,
            self.hint,
            source_name,
            source_text,
        )


class MudriveError(HintedError):
    """Root of every error mudrive raises on bad input."""

    def to_dict(self) -> dict[str, Any]:
        return {**super().to_dict(), "diagnostics": []}


class _DiagnosticError(DiagnosedError, MudriveError):
    """An error made of one or more diagnostics (errors first, then any warnings)."""

    @staticmethod
    def _ordered(diagnostics: tuple[Diagnostic, ...]) -> tuple[Diagnostic, ...]:
        return tuple(d for d in diagnostics if d.severity == "error") + tuple(d for d in diagnostics if d.severity != "error")

    @property
    def errors(self) -> tuple[Diagnostic, ...]:
        return tuple(d for d in self.diagnostics if d.severity == "error")

    @property
    def location(self) -> Location:
        return self.diagnostics[0].location

    def to_dict(self) -> dict[str, Any]:
        return {**HintedError.to_dict(self), "diagnostics": [d.to_dict() for d in self.diagnostics]}


class MudriveSyntaxError(_DiagnosticError, ValueError):
    """The text is not a μDrive program (raised by ``mudrive.parse``)."""

    @property
    def span(self) -> SourceSpan | None:
        loc = self.location
        return loc if isinstance(loc, SourceSpan) else None


class MudriveCheckError(_DiagnosticError, ValueError):
    """The program is well formed but wrong against the catalogue (raised by ``mudrive.check``)."""


class MudriveSchemaError(_DiagnosticError, ValueError):
    """A JSON answer that is not a valid program (raised by ``mudrive.from_json``).

    Every diagnostic's location is the ``JsonPath`` of the offending value.
    """

    @property
    def path(self) -> JsonPath | None:
        loc = self.location
        return loc if isinstance(loc, JsonPath) else None


class MudriveCompileError(_DiagnosticError, ValueError):
    """A valid program that a backend cannot express (raised by ``mudrive.compile``)."""


class MudriveCatalogueError(MudriveError, ValueError):
    """The catalogue data file is malformed (names clash, a parameter has no unit, ...)."""
