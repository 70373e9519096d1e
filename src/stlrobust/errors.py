"""The error hierarchy of stlrobust.

Every error the package raises on bad input is an ``StlError``. Leaves also inherit the
builtin that fits (``ValueError``), so ``except ValueError`` keeps working for callers who
do not know this package. Errors carry fields, not pre-formatted strings: ``str()``
renders ``file:line:col``, the source line with a caret, what was expected and a hint;
``to_dict()`` gives the same data as JSON (the FixDrive repair loop sends diagnostics to
an LLM).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from .span import SourceSpan, render_excerpt

__all__ = [
    "Diagnostic",
    "HintedError",
    "DiagnosedError",
    "StlError",
    "StlSyntaxError",
    "StlCheckError",
    "TraceError",
    "StlEvaluationError",
]


@dataclass(frozen=True)
class Diagnostic:
    """One finding about a spec: where it is, what is wrong, what was expected."""

    message: str
    span: SourceSpan | None = None
    source_name: str = "<string>"
    source_text: str | None = field(default=None, repr=False)
    expected: tuple[str, ...] = ()
    hint: str | None = None
    severity: str = "error"  # "error" | "warning"
    code: str = ""

    def location(self) -> str:
        if self.span is None:
            return self.source_name
        return f"{self.source_name}:{self.span.line}:{self.span.column}"

    def render(self) -> str:
        head = f"{self.location()}: {self.severity}: {self.message}"
        parts = [head]
        if self.span is not None and self.source_text is not None:
            parts.append(render_excerpt(self.source_text, self.span))
        if self.expected:
            parts.append("expected one of: " + ", ".join(self.expected))
        if self.hint:
            parts.append(f"hint: {self.hint}")
        return "\n".join(parts)

    def to_dict(self) -> dict[str, Any]:
        return {
            "severity": self.severity,
            "code": self.code,
            "message": self.message,
            "source_name": self.source_name,
            "span": None if self.span is None else self.span.to_dict(),
            "expected": list(self.expected),
            "hint": self.hint,
        }


class HintedError(Exception):
    """An error for a person to read: a ``message``, an optional ``hint`` on how to fix it,
    ``str()`` showing both and ``to_dict()`` the same fields as JSON.

    The pattern of every error root of the project: ``StlError`` here, ``MudriveError`` and
    ``FixdriveError`` build on it (each package keeps its own root to catch).
    """

    def __init__(self, message: str, *, hint: str | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.hint = hint

    def __str__(self) -> str:
        return self.message if not self.hint else f"{self.message}\nhint: {self.hint}"

    def to_dict(self) -> dict[str, Any]:
        return {"error": type(self).__name__, "message": self.message, "hint": self.hint}


class DiagnosedError(HintedError):
    """A ``HintedError`` made of one or more diagnostics (any class with ``message``,
    ``hint``, ``expected``, ``render()`` and ``to_dict()``): the first gives the message and
    the hint, ``str()`` renders them all. The pattern of ``StlSyntaxError`` /
    ``StlCheckError`` here and of mudrive's diagnostic errors."""

    def __init__(self, diagnostics: Iterable[Any]) -> None:
        diagnostics = self._ordered(tuple(diagnostics))
        if not diagnostics:
            raise ValueError("an error needs at least one diagnostic")
        first = diagnostics[0]
        super().__init__(first.message, hint=first.hint)
        self.diagnostics = diagnostics

    @staticmethod
    def _ordered(diagnostics: tuple[Any, ...]) -> tuple[Any, ...]:
        return diagnostics

    def __reduce__(self) -> tuple[Any, ...]:
        # rebuilt from its diagnostics (``args`` holds only the first message), so the error
        # crosses a process boundary intact: a worker of a process pool that raises it
        return (type(self), (self.diagnostics,), {k: v for k, v in self.__dict__.items() if k != "diagnostics"})

    @property
    def expected(self) -> tuple[str, ...]:
        return self.diagnostics[0].expected

    def __str__(self) -> str:
        return "\n\n".join(d.render() for d in self.diagnostics)

    def to_dict(self) -> dict[str, Any]:
        return {
            "error": type(self).__name__,
            "message": self.message,
            "diagnostics": [d.to_dict() for d in self.diagnostics],
        }


class StlError(HintedError):
    """Root of every error stlrobust raises on bad input."""


class _DiagnosticError(DiagnosedError, StlError):
    """An error made of one or more diagnostics located in a source text."""

    # The first diagnostic's fields, for callers that handle one error at a time.
    @property
    def span(self) -> SourceSpan | None:
        return self.diagnostics[0].span

    @property
    def source_name(self) -> str:
        return self.diagnostics[0].source_name

    @property
    def line(self) -> int | None:
        span = self.diagnostics[0].span
        return None if span is None else span.line

    @property
    def column(self) -> int | None:
        span = self.diagnostics[0].span
        return None if span is None else span.column


class StlSyntaxError(_DiagnosticError, ValueError):
    """The text is not a well-formed spec (raised by the parser)."""


class StlCheckError(_DiagnosticError, ValueError):
    """The spec is well formed but meaningless: unknown signals, ill-formed intervals, ..."""


class TraceError(StlError, ValueError):
    """A trace that cannot be evaluated: NaN, unsorted or duplicate time stamps, missing signals, ..."""

    def __init__(
        self,
        message: str,
        *,
        signal: str | None = None,
        index: int | None = None,
        hint: str | None = None,
    ) -> None:
        super().__init__(message, hint=hint)
        self.signal = signal
        self.index = index

    def to_dict(self) -> dict[str, Any]:
        data = super().to_dict()
        data.update(signal=self.signal, index=self.index)
        return data


class StlEvaluationError(StlError, ValueError):
    """A request the engine cannot honour (for example an unknown evaluation mode)."""


def shown_value(value: object) -> str:
    """``repr`` of a value for a message, a numpy scalar as the Python value it holds
    (numpy 2 writes ``np.float64(1.0)`` and ``np.str_('fast')``)."""
    item = getattr(value, "item", None)
    if type(value).__module__ == "numpy" and callable(item) and getattr(value, "ndim", None) == 0:
        value = item()
    return repr(value)
