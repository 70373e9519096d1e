"""Source locations shared by every error and AST node.

``SourceSpan`` follows Lark's ``Token``/``Meta`` convention (0-based offsets with an
exclusive end, 1-based lines and columns with an exclusive ``end_column``) so that
converting a Lark position is a field copy.
"""

from __future__ import annotations

import unicodedata
from dataclasses import dataclass

__all__ = ["SourceSpan", "render_excerpt"]


@dataclass(frozen=True, slots=True)
class SourceSpan:
    start: int
    end: int
    line: int
    column: int
    end_line: int
    end_column: int

    @classmethod
    def from_offsets(cls, text: str, start: int, end: int | None = None) -> "SourceSpan":
        """Build a span from 0-based offsets into ``text`` (``end`` exclusive)."""
        if end is None:
            end = start + 1 if start < len(text) else start
        line = text.count("\n", 0, start) + 1
        column = start - (text.rfind("\n", 0, start) + 1) + 1
        end_line = text.count("\n", 0, end) + 1
        end_column = end - (text.rfind("\n", 0, end) + 1) + 1
        return cls(start, end, line, column, end_line, end_column)

    def to_dict(self) -> dict[str, int]:
        return {
            "start": self.start,
            "end": self.end,
            "line": self.line,
            "column": self.column,
            "end_line": self.end_line,
            "end_column": self.end_column,
        }


# an excerpt shows at most this many columns of its line, the span near the left edge: a
# generated spec can hold a line of megabytes, and the whole line went to stderr
_EXCERPT_COLUMNS = 120
_EXCERPT_LEAD = 40


def _visible(ch: str) -> str:
    # a control, format or separator character of the source would act on the terminal (or
    # break the line) instead of showing: one "?" keeps the caret under its column
    return "?" if unicodedata.category(ch) in ("Cc", "Cf", "Zl", "Zp") else ch


def render_excerpt(text: str, span: SourceSpan) -> str:
    """The source line of ``span`` with a caret line underneath the spanned part.

    Multi-line spans are underlined to the end of their first line. Lines are split at
    ``\\n`` only, as the parser counts them. A line longer than 120 columns is cut to a
    window around the span, with ``…`` where it was cut.
    """
    lines = text.split("\n")
    index = min(max(span.line - 1, 0), len(lines) - 1)
    source_line = "".join(_visible(c) for c in lines[index].removesuffix("\r").expandtabs(1))
    start_col = max(span.column - 1, 0)
    if span.end_line == span.line:
        width = max(span.end_column - span.column, 1)
    else:
        width = max(len(source_line) - start_col, 1)
    if len(source_line) > _EXCERPT_COLUMNS:
        lo = max(0, min(start_col - _EXCERPT_LEAD, len(source_line) - _EXCERPT_COLUMNS))
        hi = lo + _EXCERPT_COLUMNS
        head = "…" if lo > 0 else ""
        source_line = head + source_line[lo:hi] + ("…" if hi < len(source_line) else "")
        width = max(min(width, hi - start_col), 1)
        start_col = len(head) + start_col - lo
    gutter = f"{span.line:>4} | "
    return f"{gutter}{source_line}\n{' ' * len(gutter)}{' ' * start_col}{'^' * width}"
