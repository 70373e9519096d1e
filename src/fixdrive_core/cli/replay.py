"""``fixdrive replay PROGRAM RECORD``: ``mudrive replay`` over a driving record.

RECORD is any record the records package reads (a LawBreaker JSON record, an Apollo
``.record``, the project's ``.jsonl``). Its scenes become the LawBreaker signals
(``records.to_trace``) and those the sensed states (``mudrive.state.lawbreaker_columns``),
on the record's own clock in seconds; the timeline prints as ``mudrive replay`` prints it.
The command lives here because mudrive does not read records (it never imports
fixdrive_core).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Optional

import typer

from . import app


@app.command("replay")
def replay_command(
    program: Annotated[Path, typer.Argument(help="the μDrive program (.mud, or an LLM answer .json)")],
    record: Annotated[Path, typer.Argument(help="a LawBreaker JSON record, an Apollo .record or a fixdrive record")],
    as_json: Annotated[bool, typer.Option("--json", help="print the timeline as JSON on stdout")] = False,
    plot: Annotated[Optional[Path], typer.Option("--plot", help="also draw the timeline to this image (needs matplotlib)")] = None,
    policy: Annotated[str, typer.Option(help="last_writer or most_conservative")] = "last_writer",
    profile: Annotated[str, typer.Option(help="signal profile: corrected or lawbreaker")] = "corrected",
    road_map: Annotated[Optional[Path], typer.Option("--map", help="a map file (docs/records.md)")] = None,
) -> None:
    """Replay PROGRAM over RECORD: when each rule switches on and off, and the parameters.

    Exit status 0, 1 on a bad program or record, 2 on a missing file.
    """
    from mudrive.cli.replay import lawbreaker_run, replay_and_print

    from ..records.signals import PROFILES

    if profile not in PROFILES:
        raise typer.BadParameter(f"use one of {', '.join(PROFILES)}", param_hint="--profile")

    def load() -> tuple[Any, Any, Any]:
        from ..records import read_record, to_trace

        if not record.exists():
            typer.echo(f"error: {record}: no such file", err=True)
            raise typer.Exit(2)
        rec = read_record(record, road_map=road_map)
        t0 = rec.scenes[0].time_s
        # the record's clock, whatever the profile's time axis (LawBreaker's is sequence/10)
        return lawbreaker_run(to_trace(rec, profile=profile), [s.time_s - t0 for s in rec.scenes])

    replay_and_print(program, load, as_json=as_json, plot=plot, policy=policy, source=str(record))
