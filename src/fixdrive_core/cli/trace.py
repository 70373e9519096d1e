"""``fixdrive trace``: a driving record -> a trace of LawBreaker signals (CSV or Parquet).

The output is what ``stlrobust eval`` reads: a ``time`` column plus one column per signal.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from . import app
from .moments import check_output_file


@app.command("trace")
def trace_command(
    record: Path = typer.Argument(..., help="a LawBreaker JSON record, an Apollo .record or a fixdrive record"),
    output: Path = typer.Option(..., "-o", "--output", help="the trace to write: .csv or .parquet"),
    road_map: Optional[Path] = typer.Option(
        None, "--map", help="a map: the small map format (docs/records.md) or an Apollo HD map (.bin/.txt)"
    ),
    profile: str = typer.Option(
        "corrected", "--profile", help="signal profile: corrected (default) or lawbreaker (LawBreaker's numbers)"
    ),
    reorder: bool = typer.Option(False, "--reorder", help="sort states whose time stamps are out of order"),
) -> None:
    """Convert RECORD to a trace of the LawBreaker signals (49 + dest)."""
    from stlrobust.errors import StlError

    from ..errors import FixdriveError
    from ..records.io import read_record
    from ..records.signals import PROFILES, to_trace

    try:
        if profile not in PROFILES:
            raise typer.BadParameter(f"use one of {', '.join(PROFILES)}", param_hint="--profile")
        suffix = output.suffix.lower()
        if suffix not in (".csv", ".parquet", ".pq"):
            raise typer.BadParameter("the output must end in .csv or .parquet", param_hint="-o")
        check_output_file(output)
        rec = read_record(record, road_map=road_map, reorder=reorder)
        trace = to_trace(rec, profile=profile)
        if suffix == ".csv":
            trace.to_csv(output)
        else:
            trace.to_parquet(output)
    except (FixdriveError, StlError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(1) from None
    except OSError as exc:
        typer.echo(f"error: {exc.filename or output}: {exc.strerror or exc}", err=True)
        raise typer.Exit(1) from None
    for warning in rec.meta.warnings:
        typer.echo(f"warning: {warning}", err=True)
    typer.echo(
        f"{output}: {len(trace)} samples x {len(trace.names)} signals "
        f"(profile {profile}, time unit {trace.time_unit}, {len(rec.meta.warnings)} warning(s))",
        err=True,
    )
