"""``mudrive check``: parse and check programs against the catalogue."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..errors import MudriveError
from . import app
from ._io import emit_diagnostics, load_program


@app.command()
def check(
    files: Annotated[list[Path], typer.Argument(help="μDrive programs (.mud), LLM answers (.json), or - for stdin")],
    as_json: Annotated[bool, typer.Option("--json", help="print the diagnostics as JSON on stdout")] = False,
    werror: Annotated[bool, typer.Option("--werror", help="treat warnings as errors")] = False,
) -> None:
    """Check programs: names, arity, types, ranges, units, negation, dead rules, conflicts.

    Exit status: 0 when every program checks (warnings are printed), 1 otherwise.
    """
    from ..checker import diagnose

    status = 0
    collected = []
    for path in files:
        try:
            program = load_program(path)
        except MudriveError as exc:
            if as_json:
                collected.extend(getattr(exc, "diagnostics", ()))
            else:
                typer.echo(str(exc) + "\n", err=True)
            status = 1
            continue
        diagnostics = diagnose(program)
        collected.extend(diagnostics)
        if not as_json:
            emit_diagnostics(diagnostics, False)
        if any(d.severity == "error" or werror for d in diagnostics):
            status = 1
    if as_json:
        emit_diagnostics(collected, True)
    elif status == 0:
        typer.echo(f"ok: {len(files)} program{'s' if len(files) != 1 else ''} checked", err=True)
    raise typer.Exit(status)


__all__ = ["check"]
