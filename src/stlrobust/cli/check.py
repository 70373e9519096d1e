"""``stlrobust check FILE...``: parse and check spec files, print each law's canonical form.

Exit status 0 when every file checks, 1 otherwise (2 for a bad option). ``--form`` chooses
how laws print: ``plain`` (canonical), ``lawbreaker`` or ``rtamt`` (rtamt text with LawBreaker's
variable names: the formula LawBreaker's translation gives rtamt, not its text). ``--json`` prints one JSON document
(``{"files": [...]}``) with each file's laws or diagnostics, for tools and LLM repair loops.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import typer

from . import app


def _render_law(formula: Any, form: str) -> str:
    from ..dialects.lawbreaker.printer import to_lawbreaker, to_lawbreaker_rtamt
    from ..dialects.lawbreaker.signals import LAWBREAKER_SIGNALS

    if form == "lawbreaker":
        try:
            return to_lawbreaker(formula)
        except ValueError as exc:
            return f"<not expressible in the LawBreaker dialect: {exc}>"
    if form == "rtamt":
        return to_lawbreaker_rtamt(formula, {n: i.monitor_name for n, i in LAWBREAKER_SIGNALS.items()})
    return str(formula)


def _check_one(path: Path, dialect: str, form: str) -> tuple[bool, dict[str, Any]]:
    from ..compiler import compile as compile_spec
    from ..errors import StlError

    try:
        spec = compile_spec(path, dialect=dialect)  # type: ignore[arg-type]
    except StlError as exc:
        data = exc.to_dict()
        data.update(file=str(path), ok=False, rendered=str(exc))
        return False, data
    laws = {name: _render_law(law.formula, form) for name, law in spec.laws.items()} or {
        "formula": _render_law(spec.formula, form)
    }
    warnings = [d.to_dict() for d in spec.options.get("warnings", ())]
    rendered_warnings = [d.render() for d in spec.options.get("warnings", ())]
    return True, {
        "file": str(path),
        "ok": True,
        "dialect": spec.options.get("dialect"),
        "laws": laws,
        "signals": sorted(spec.signals),
        "warnings": warnings,
        "rendered_warnings": rendered_warnings,
    }


@app.command()
def check(
    files: list[Path] = typer.Argument(..., help="spec files (LawBreaker dialect or a plain STL formula)"),
    json_output: bool = typer.Option(False, "--json", help="print the results as JSON"),
    dialect: str = typer.Option("auto", "--dialect", help="auto, lawbreaker or plain"),
    form: str = typer.Option(
        "plain", "--form", help="how to print each law: plain (canonical), lawbreaker, or rtamt (rtamt text with LawBreaker's variable names)"
    ),
) -> None:
    """Parse and check spec files; print the canonical form of each law, or the diagnostics."""
    if form not in ("plain", "lawbreaker", "rtamt"):
        typer.echo(f"unknown --form {form!r}: use plain, lawbreaker or rtamt", err=True)
        raise typer.Exit(2)
    results = [_check_one(path, dialect, form) for path in files]
    ok = all(good for good, _ in results)
    if json_output:
        payload = [{k: v for k, v in data.items() if not k.startswith("rendered")} for _, data in results]
        typer.echo(json.dumps({"ok": ok, "files": payload}, indent=2))
    else:
        for good, data in results:
            if good:
                typer.echo(f"{data['file']}: ok ({len(data['laws'])} law{'s' if len(data['laws']) != 1 else ''})")
                for name, text in data["laws"].items():
                    typer.echo(f"  {name}: {text}")
                for warning in data["rendered_warnings"]:
                    typer.echo(warning, err=True)
            else:
                typer.echo(data["rendered"], err=True)
    raise typer.Exit(0 if ok else 1)
