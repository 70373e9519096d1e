"""``mudrive fmt``: print programs in canonical form, check or rewrite them."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..errors import MudriveError
from . import app
from ._io import fail, read_text, write_text


@app.command()
def fmt(
    files: Annotated[list[Path], typer.Argument(help="μDrive programs, or - for stdin")],
    check_only: Annotated[bool, typer.Option("--check", help="exit 1 if a file is not in canonical form")] = False,
    write: Annotated[bool, typer.Option("--write", "-w", help="rewrite the files in place")] = False,
    drop_comments: Annotated[
        bool, typer.Option("--drop-comments", help="allow --write to drop comments (the canonical form has none)")
    ] = False,
) -> None:
    """Format μDrive programs canonically (comments are not kept: --write refuses to drop them unless told)."""
    from ..parser import comments, parse
    from ..printer import format_program

    status = 0
    for path in files:
        text = read_text(path)
        try:
            canonical = format_program(parse(text, source_name=str(path)))
        except MudriveError as exc:
            fail(exc)
        if check_only:
            if canonical != text:
                typer.echo(f"{path}: not canonical", err=True)
                status = 1
        elif write and str(path) != "-":
            dropped = comments(text)
            if dropped and not drop_comments:
                typer.echo(
                    f"{path}: not rewritten: formatting would drop {len(dropped)} comment(s); pass --drop-comments",
                    err=True,
                )
                status = 1
            elif canonical != text:
                write_text(path, canonical)
        else:
            typer.echo(canonical, nl=False)
    raise typer.Exit(status)
