"""``mudrive replay PROGRAM TRACE``: the timeline of rule activations and parameter values.

TRACE is one of

* a table of LawBreaker signals (``.csv`` / ``.parquet`` with a ``time`` column in
  seconds, e.g. written by ``stlrobust.Trace.to_csv`` or ``fixdrive trace``), converted to
  sensed states by ``mudrive.state.lawbreaker_columns``;
* a table of sensed states (``.csv`` with a ``time_s`` (or ``time``) column and ``SensedState`` field
  names, or ``.jsonl`` with one ``{"time_s": ..., <field>: ...}`` object per line); an
  optional ``commands`` column/key holds the command events of each tick (``;``-separated
  in a CSV, a list in JSON lines).

A driving record (a LawBreaker JSON record, an Apollo ``.record``) is read by the
package that reads records: ``fixdrive replay PROGRAM RECORD`` (mudrive never imports
fixdrive_core; ``tests/test_packaging.py`` checks it).
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from collections.abc import Callable, Sequence
from typing import Annotated, Any

import typer

from ..errors import MudriveError
from . import app
from ._io import check_output, fail, load_program

__all__ = ["replay_command", "load_run", "lawbreaker_run", "replay_and_print"]

_TIME_COLUMNS = ("time_s", "time")
_LAWBREAKER_MARKERS = ("NPCAhead", "trafficLightAhead.color", "currentLane.number")


def lawbreaker_run(trace: Any, time_s: Sequence[float] | None = None, *, source: str = "the trace") -> tuple[Any, dict[str, Any], None]:
    """``(time_s, columns, None)`` of a trace of LawBreaker signals.

    μDrive's durations are seconds, so the time stamps must be: ``time_s`` when given
    (a record's own clock), else the trace's, which must then be in seconds.
    """
    from ..state import lawbreaker_columns

    if time_s is None:
        if trace.time_unit != "s":
            raise MudriveError(
                f"{source}: its time stamps are in {trace.time_unit!r}, not seconds",
                hint="μDrive replays in seconds: write the trace with the corrected profile "
                "(fixdrive trace RECORD -o trace.csv), or replay the record itself with fixdrive replay",
            )
        time_s = trace.time
    return time_s, lawbreaker_columns(trace), None


def load_run(path: Path) -> tuple[Any, Any, Any]:
    """``(time_s, states or columns, commands per tick or None)`` from a TRACE file."""
    suffix = path.suffix.lower()
    if suffix == ".json":
        raise MudriveError(
            f"{path}: a driving record, not a trace",
            hint="replay a record with fixdrive replay PROGRAM RECORD, or convert it first: "
            "fixdrive trace RECORD -o trace.csv",
        )
    if suffix == ".parquet":
        import stlrobust

        return lawbreaker_run(stlrobust.Trace.read(path), source=str(path))
    if suffix == ".jsonl":
        return _rows(path, _jsonl_rows(path))
    if suffix == ".csv":
        with path.open(newline="", encoding="utf-8") as fh:
            header = next(csv.reader(fh), [])
        if any(m in header for m in _LAWBREAKER_MARKERS):
            import stlrobust

            return lawbreaker_run(stlrobust.Trace.from_csv(path), source=str(path))
        with path.open(newline="", encoding="utf-8") as fh:
            rows = list(csv.DictReader(fh))
        for row in rows:
            cmds = row.pop("commands", None)
            row["commands"] = [c for c in (cmds or "").split(";") if c.strip()]
            for key in [k for k, v in row.items() if v == "" and k != "commands"]:
                del row[key]
        return _rows(path, rows)
    raise MudriveError(
        f"{path}: unknown trace format {suffix or '(no suffix)'!r}",
        hint="expected .csv, .parquet or .jsonl (a record: fixdrive replay PROGRAM RECORD)",
    )


def _jsonl_rows(path: Path) -> list[dict[str, Any]]:
    rows = []
    with path.open(encoding="utf-8") as fh:
        for line_no, line in enumerate(fh, 1):
            if not line.strip():
                continue
            try:
                row = json.loads(line)
            except json.JSONDecodeError as exc:
                raise MudriveError(f"{path}:{line_no}: not JSON ({exc.msg})") from None
            if not isinstance(row, dict):
                raise MudriveError(f"{path}:{line_no}: expected an object of sensed variables")
            rows.append(row)
    return rows


def _rows(path: Path, rows: list[dict[str, Any]]) -> tuple[list[float], list[Any], list[list[str]]]:
    from ..state import SensedState

    times, states, commands = [], [], []
    for i, row in enumerate(rows):
        row = dict(row)
        # time_s is the sensed states' name; time is the column stlrobust.Trace.to_csv writes
        key = next((k for k in _TIME_COLUMNS if k in row), None)
        if key is None:
            raise MudriveError(
                f"{path}: row {i} has no time stamp",
                hint=f"every row needs its time in seconds, in a column named {' or '.join(_TIME_COLUMNS)}",
            )
        try:
            times.append(float(row.pop(key)))
        except (TypeError, ValueError):
            raise MudriveError(f"{path}: row {i}: {key} is not a number") from None
        if not math.isfinite(times[-1]):
            raise MudriveError(f"{path}: row {i}: {key} is {times[-1]!r}, not a finite time stamp")
        cmds = row.pop("commands", []) or []
        if isinstance(cmds, str) or not all(isinstance(c, str) for c in cmds):
            raise MudriveError(f"{path}: row {i}: commands must be a list of command event names")
        commands.append(list(cmds))
        try:
            states.append(SensedState.from_mapping(row, index=i))
        except MudriveError as exc:  # name the file: the state's own message knows only the row
            raise MudriveError(f"{path}: {getattr(exc, 'message', exc)}", hint=getattr(exc, "hint", None)) from None
    if not states:
        raise MudriveError(f"{path}: the trace has no rows")
    return times, states, commands


def _fmt(value: Any, unit: str) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return "off"
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    text = f"{value:g}"
    return text if unit in ("ratio", "bool") else f"{text} {unit}"


def _table(timeline: Any) -> Any:
    from rich.table import Table

    from ..parameters import PARAMETER_UNITS

    names = timeline.rule_names
    table = Table(title=f"{len(names)} rules over {len(timeline)} ticks", show_lines=False)
    for col in ("ticks", "time (s)", "on", "off", "active", "parameters (≠ default)", "manoeuvres", "conflicts"):
        table.add_column(col, overflow="fold")
    base = timeline.defaults.to_dict()
    for seg in timeline.segments():
        d = seg.decision
        params = d.parameters.to_dict()
        changed = [f"{k}={_fmt(v, PARAMETER_UNITS[k])}" for k, v in params.items() if v != base[k]]
        label = lambda idx: ", ".join(f"{i + 1}:{names[i]}" for i in idx)  # noqa: E731
        table.add_row(
            f"{seg.start}-{seg.end - 1}" if seg.end - 1 > seg.start else str(seg.start),
            f"{seg.start_s:.2f}-{seg.end_s:.2f}",
            label(d.switched_on),
            label(d.switched_off),
            ", ".join(str(i + 1) for i in d.active) or "-",
            "\n".join(changed) or "-",
            ", ".join(m.kind.value if m.direction is None else f"{m.kind.value}({m.direction},{m.times})" for m in d.manoeuvres),
            "\n".join(c.message for c in d.conflicts),
        )
    return table


def _plot(timeline: Any, path: Path) -> bool:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    from ..parameters import PARAMETER_UNITS

    t = timeline.time_s
    changed = [
        k for k, col in timeline.parameters.items()
        if PARAMETER_UNITS[k] != "bool" and not all((v == getattr(timeline.defaults, k)) or (v != v and getattr(timeline.defaults, k) is None) for v in col)
    ]
    fig, axes = plt.subplots(1 + len(changed), 1, sharex=True, figsize=(9, 1.6 * (1 + len(changed)) + 1), squeeze=False)
    ax = axes[0][0]
    for j, name in enumerate(timeline.rule_names):
        ax.fill_between(t, j, j + 0.8 * timeline.active[:, j], step="post", alpha=0.7)
    ax.set_yticks([j + 0.4 for j in range(len(timeline.rule_names))])
    ax.set_yticklabels([f"{j + 1}: {n}"[:30] for j, n in enumerate(timeline.rule_names)], fontsize=7)
    ax.set_title("rule activity")
    for row, name in enumerate(changed, 1):
        a = axes[row][0]
        a.step(t, timeline.parameters[name], where="post")
        a.set_ylabel(f"{name}\n[{PARAMETER_UNITS[name]}]", fontsize=7)
    axes[-1][0].set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return True


@app.command("replay")
def replay_command(
    program: Annotated[Path, typer.Argument(help="the μDrive program (.mud, or an LLM answer .json)")],
    trace: Annotated[Path, typer.Argument(help="a signal table (.csv/.parquet) or sensed states (.csv/.jsonl)")],
    as_json: Annotated[bool, typer.Option("--json", help="print the timeline as JSON on stdout")] = False,
    plot: Annotated[Path | None, typer.Option("--plot", help="also draw the timeline to this image (needs matplotlib)")] = None,
    policy: Annotated[str, typer.Option(help="last_writer or most_conservative")] = "last_writer",
) -> None:
    """Replay PROGRAM over TRACE: when each rule switches on and off, and the parameters.

    One row per run of ticks with the same active rules. Exit status 0, 1 on a bad
    program or trace, 2 on an unreadable file. A driving record: fixdrive replay.
    """

    def load() -> tuple[Any, Any, Any]:
        if not trace.is_file():
            typer.echo(f"mudrive: cannot read {trace}: no such file", err=True)
            raise typer.Exit(2)
        return load_run(trace)

    replay_and_print(program, load, as_json=as_json, plot=plot, policy=policy, source=str(trace))


def replay_and_print(
    program: Path,
    load: Callable[[], tuple[Any, Any, Any]],
    *,
    as_json: bool = False,
    plot: Path | None = None,
    policy: str = "last_writer",
    source: str = "the trace",
) -> None:
    """Read ``program``, ``load()`` the run ``(time_s, states, commands)``, replay and print
    the timeline (a table, or JSON); ``fixdrive replay`` shares it with ``mudrive replay``."""
    from ..replay import replay

    if plot is not None:
        check_output(plot)
    try:
        prog = load_program(program)
        try:
            times, states, commands = load()
        except MudriveError:
            raise
        except (OSError, UnicodeDecodeError, csv.Error) as exc:
            typer.echo(f"mudrive: cannot read {source}: {getattr(exc, 'strerror', None) or exc}", err=True)
            raise typer.Exit(2) from None
        except Exception as exc:  # a reader of another package (stlrobust, fixdrive_core) refused the file
            if type(exc).__module__.split(".")[0] in ("stlrobust", "fixdrive_core"):
                raise MudriveError(f"{source}: {exc}") from None
            raise
        timeline = replay(prog, states, times, commands=commands, policy=policy)  # type: ignore[arg-type]
    except MudriveError as exc:
        fail(exc, as_json)
        return
    if as_json:
        typer.echo(json.dumps(timeline.to_dict(), indent=2, default=_json_default))
    else:
        from rich.console import Console

        Console(width=160).print(_table(timeline))
    if plot is not None and not _plot(timeline, plot):
        typer.echo("mudrive: --plot needs matplotlib (pip install 'fixdrive[plot]'); no plot drawn", err=True)


def _json_default(value: Any) -> Any:
    if isinstance(value, float):
        return repr(value)
    raise TypeError(f"cannot encode {type(value).__name__}")
