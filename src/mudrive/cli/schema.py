"""``mudrive schema``: print the strict JSON Schema (or the tool / response_format wrappers)."""

from __future__ import annotations

import json
from typing import Annotated

import typer

from . import app


@app.command()
def schema(
    tool: Annotated[bool, typer.Option("--tool", help="as an OpenAI tools entry")] = False,
    response_format: Annotated[bool, typer.Option("--response-format", help="as an OpenAI response_format")] = False,
    ranges: Annotated[bool, typer.Option("--ranges", help="add minimum/maximum to numeric parameters")] = False,
    names: Annotated[bool, typer.Option("--names", help="list the catalogue's names and signatures instead")] = False,
) -> None:
    """Print the JSON Schema of a μDrive program, generated from the catalogue."""
    from ..catalogue import default_catalogue
    from ..checker import signature
    from ..schema import json_schema, response_format as as_response_format, tool_definition

    if names:
        cat = default_catalogue()
        for kind in ("event", "condition", "action"):
            typer.echo(f"{kind}s:")
            for spec in cat.specs(kind):  # type: ignore[arg-type]
                aliases = f"  (= {', '.join(spec.aliases)})" if spec.aliases else ""
                typer.echo(f"  {signature(spec)}{aliases}")
        return
    if tool and response_format:
        typer.echo("mudrive: choose one of --tool and --response-format", err=True)
        raise typer.Exit(2)
    if tool:
        doc = tool_definition(ranges=ranges)
    elif response_format:
        doc = as_response_format(ranges=ranges)
    else:
        doc = json_schema(ranges=ranges)
    typer.echo(json.dumps(doc, indent=2, ensure_ascii=False))
