"""``stlrobust eval SPEC TRACE``: robustness of a spec on a trace, overall and per law.

With ``--prefix`` it also prints, for each ``--delta`` (default 0), the first prefix k
with ρ(π^k) <= δ and its time stamp, per law, and the sub-rule reaching it first (δ = 0
is the violation moment, FixDrive's near-miss threshold is 15). TRACE is a ``.csv`` (a
header row with a ``time`` column, ``time[lb]`` for LawBreaker's time unit) or
``.parquet`` file; times print in the trace's unit. Exit status: 0 when the
evaluation ran (whatever the verdict; ``--fail-on-violation`` makes a violation exit 1),
2 on bad input.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import typer

from . import app


def _fmt(x: float) -> str:
    if math.isinf(x):
        return "+inf" if x > 0 else "-inf"
    return f"{x:+.4f}".rstrip("0").rstrip(".") if x != 0 else "0"


def _moment(m, unit: str) -> str:
    label = "violation" if m.delta == 0 else "near miss"
    if m.k is None:
        return f"{label} (ρ ≤ {m.delta:g}): none"
    where = f" in {m.rule}" if m.rule else ""
    return f"{label} (ρ ≤ {m.delta:g}): k = {m.k}, t = {m.time:g}{unit}{where}"


@app.command(name="eval")
def evaluate(
    spec_path: Path = typer.Argument(..., metavar="SPEC", help="spec file (LawBreaker dialect or a plain formula)"),
    trace_path: Path = typer.Argument(..., metavar="TRACE", help="trace file: .csv or .parquet"),
    prefix: bool = typer.Option(False, "--prefix", help="also find the first prefix at each --delta"),
    delta: list[float] = typer.Option([], "--delta", help="threshold δ (repeatable); default 0"),
    mode: str = typer.Option("truncated", "--mode", help="prefix semantics: truncated or interval"),
    semantics: str = typer.Option(
        "textbook", "--semantics",
        help="textbook (default), rtamt (rtamt 0.4.10's discrete numbers) or lawbreaker (LawBreaker's own numbers)",
    ),
    json_output: bool = typer.Option(False, "--json", help="print the results as JSON"),
    time_column: str = typer.Option("time", "--time-column", help="the trace's time-stamp column"),
    fail_on_violation: bool = typer.Option(False, "--fail-on-violation", help="exit 1 when ρ <= 0"),
) -> None:
    """Robustness of SPEC on TRACE, overall and per law (and the moments with --prefix)."""
    from ..compiler import compile as compile_spec
    from ..errors import StlError
    from ..prefix import _delta
    from ..results import evaluate_laws
    from ..trace import Trace

    try:
        # checked before any work (docs/semantics.md lists the three)
        from ..evaluation import check_semantics, truncated_only

        check_semantics(semantics, {})
        if mode not in ("truncated", "interval"):
            raise StlError(f"unknown mode {mode!r} (--mode): expected truncated or interval")
        if semantics != "textbook" and prefix:
            truncated_only(mode, semantics)
        deltas = tuple(_delta(d) for d in delta) or (0.0,)
        if not spec_path.is_file():
            raise StlError(f"{spec_path}: no such spec file")
        spec = compile_spec(spec_path)
        if not trace_path.is_file():
            raise StlError(f"{trace_path}: no such trace file")
        trace = Trace.read(trace_path, time=time_column)
        report = evaluate_laws(spec, trace, deltas, mode=mode, prefix=prefix, semantics=semantics)
    except StlError as exc:
        if json_output:
            typer.echo(json.dumps({"ok": False, **exc.to_dict(), "rendered": str(exc)}, indent=2))
        else:
            typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    violated = report.overall.violated
    status = 1 if violated and fail_on_violation else 0
    if json_output:
        data = report.to_dict()
        data.update(spec=str(spec_path), trace=str(trace_path), samples=len(trace), time_unit=trace.time_unit, prefix=prefix,
                    semantics=semantics)
        if not prefix:
            for item in [data["overall"], *data["laws"]]:
                item.pop("moments", None)
                for sub in item.get("subrules", []):
                    sub.pop("moments", None)
        typer.echo(json.dumps(data, indent=2))
        raise typer.Exit(status)
    unit = f" {trace.time_unit}"  # the file's own unit (time[lb] is LawBreaker's, about 0.8 s)
    t = trace.time
    typer.echo(f"spec:  {spec_path} ({len(report.laws)} law{'s' if len(report.laws) != 1 else ''}, {semantics} semantics)")
    typer.echo(f"trace: {trace_path} ({len(trace)} samples, t = {t[0]:g} .. {t[-1]:g}{unit})")
    verdict = "VIOLATED" if violated else "satisfied"
    typer.echo(f"overall: ρ = {_fmt(report.overall.robustness)}  {verdict}")
    if prefix:
        for m in report.overall.moments:
            typer.echo(f"  {_moment(m, unit)}")
    width = max(len(law.name) for law in report.laws)
    for law in report.laws:
        state = "VIOLATED" if law.violated else "ok"
        typer.echo(f"{law.name:<{width}}  ρ = {_fmt(law.robustness):>9}  {state}")
        if prefix:
            for m in law.moments:
                typer.echo(f"{'':<{width}}    {_moment(m, unit)}")
        for sub in law.subrules:
            if sub.violated:
                typer.echo(f"{'':<{width}}    sub-rule {sub.name}: ρ = {_fmt(sub.robustness)}  VIOLATED")
    raise typer.Exit(status)
