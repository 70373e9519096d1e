"""``mudrive compile --target apollo``: write the once.txt file of the μDrive Apollo fork."""

from __future__ import annotations

from enum import Enum
from pathlib import Path
from typing import Annotated

import typer

from ..errors import MudriveError
from . import app
from ._io import check_output, emit_diagnostics, fail, load_program, write_text


class Target(str, Enum):
    apollo = "apollo"


@app.command("compile")
def compile_command(
    file: Annotated[Path, typer.Argument(help="a μDrive program (.mud) or an LLM answer (.json)")],
    target: Annotated[Target, typer.Option("--target", "-t", help="the backend")] = Target.apollo,
    output: Annotated[Path | None, typer.Option("--output", "-o", help="write here instead of stdout")] = None,
) -> None:
    """Compile a program for a backend; refuses, with reasons, what the backend cannot express.

    Exit status: 0 on success, 1 on a program the backend refuses, 2 on a file that cannot be read or written.
    """
    from ..backend_apollo import compile_apollo

    if output is not None:
        check_output(output)
    try:
        result = compile_apollo(load_program(file))
    except MudriveError as exc:
        fail(exc)
    emit_diagnostics(result.warnings, False)
    if output is None:
        typer.echo(result.text)
    else:
        write_text(output, result.text)
        typer.echo(f"wrote {output}", err=True)
