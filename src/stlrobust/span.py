"""Source locations shared by every error and AST node.

``SourceSpan`` follows Lark's ``Token``/``Meta`` convention (0-based offsets with an
exclusive end, 1-based lines and columns with an exclusive ``end_column``) so that
converting a Lark position is a field copy.
"""

from __future__ import annotations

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


def render_excerpt(text: str, span: SourceSpan) -> str:
    """The source line of ``span`` with a caret line underneath the spanned part.

    Multi-line spans are underlined to the end of their first line.
    """
    lines = text.splitlines() or [""]
    index = min(max(span.line - 1, 0), len(lines) - 1)
    source_line = lines[index].expandtabs(1)
    start_col = max(span.column - 1, 0)
    if span.end_line == span.line:
        width = max(span.end_column - span.column, 1)
    else:
        width = max(len(source_line) - start_col, 1)
    gutter = f"{span.line:>4} | "
    return f"{gutter}{source_line}\n{' ' * len(gutter)}{' ' * start_col}{'^' * width}"
