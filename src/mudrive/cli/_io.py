"""Shared plumbing of the mudrive commands: reading programs and reporting errors."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import typer

from ..ast import Program
from ..errors import Diagnostic, MudriveError

__all__ = ["read_text", "write_text", "check_output", "load_program", "markdown_program_text", "fail", "emit_diagnostics"]


def read_text(path: Path) -> str:
    """The file's text (``-`` is standard input); exit 2 with a message when unreadable."""
    if str(path) == "-":
        return sys.stdin.read()
    try:
        return path.read_text(encoding="utf-8-sig")  # tolerate a byte-order mark
    except (OSError, UnicodeDecodeError) as exc:
        typer.echo(f"mudrive: cannot read {path}: {exc}", err=True)
        raise typer.Exit(2) from None


def check_output(path: Path) -> None:
    """Exit 2 with a message unless ``path`` can be written: checked before any work is done."""
    parent = path.parent
    if path.is_dir():
        typer.echo(f"mudrive: cannot write {path}: it is a folder", err=True)
        raise typer.Exit(2)
    if not parent.is_dir():
        what = "is not a folder" if parent.exists() else "does not exist"
        typer.echo(f"mudrive: cannot write {path}: the folder {parent} {what}", err=True)
        raise typer.Exit(2)


def write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path``; exit 2 with a message (no traceback) when that fails."""
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as exc:
        typer.echo(f"mudrive: cannot write {path}: {exc.strerror or exc}", err=True)
        raise typer.Exit(2) from None


_FENCE = re.compile(r"^```[^\n]*\n(.*?)^```", re.M | re.S)


def markdown_program_text(text: str) -> str:
    """The fenced code blocks of a Markdown file, everything else blanked to spaces.

    Newlines are kept, so line and column numbers in diagnostics are those of the Markdown
    file (wkyml/UDriver ``Rule.md`` holds one rule per block).
    """
    keep = [False] * len(text)
    for match in _FENCE.finditer(text):
        for i in range(match.start(1), match.end(1)):
            keep[i] = True
    return "".join(c if k or c == "\n" else " " for c, k in zip(text, keep))


def load_program(path: Path) -> Program:
    """Parse a ``.mud`` file or the code blocks of a ``.md`` file; read a ``.json`` file as an LLM answer."""
    from ..jsonio import from_json
    from ..parser import parse

    text = read_text(path)
    if path.suffix == ".json":
        return from_json(text, source_name=str(path))
    if path.suffix == ".md":
        return parse(markdown_program_text(text), source_name=str(path))
    return parse(text, source_name=str(path))


def emit_diagnostics(diagnostics: tuple[Diagnostic, ...] | list[Diagnostic], as_json: bool) -> None:
    if as_json:
        typer.echo(json.dumps([d.to_dict() for d in diagnostics], indent=2))
        return
    for d in diagnostics:
        typer.echo(d.render() + "\n", err=True)


def fail(exc: MudriveError, as_json: bool = False) -> None:
    """Report a MudriveError (rendered, or as JSON on stdout) and exit 1."""
    if as_json:
        typer.echo(json.dumps(exc.to_dict(), indent=2))
    else:
        typer.echo(str(exc), err=True)
    raise typer.Exit(1)
