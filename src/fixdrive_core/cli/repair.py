"""``fixdrive repair`` and ``fixdrive benchmark``: the whole FixDrive loop on the command line.

``fixdrive repair SCENARIO|RECORD`` replays the scenario at the defaults, localises the
violation, proposes repairs (a search in the simulator by default, or an LLM), verifies
every candidate on every seed, checks the chosen one on the regression suite and writes a
report (HTML, Markdown, JSON, the two pictures, the chosen program). ``fixdrive benchmark``
does that for the eight benchmark scenarios and prints the paper's table as measured here.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Optional

import typer

from . import app
from .moments import EXIT_NOTHING_FOUND, _guard, check_output_dir, check_output_file


def _workers(workers: int | None) -> int:
    if workers is not None:
        if workers < 1:
            raise typer.BadParameter("--workers must be at least 1")
        return workers
    return max(1, min(os.cpu_count() or 1, 4))


def _proposer(kind: str, *, model: str | None, base_url: str | None, text_only: bool, search_budget: int | None, config: Any) -> Any:
    if kind == "search":
        from ..search import SearchProposer

        return SearchProposer(config=config.search)
    if kind == "llm":
        from ..llm import LlmProposer

        return LlmProposer(model=model, base_url=base_url, text_only=text_only)
    raise typer.BadParameter(f"unknown proposer {kind!r}: use search or llm", param_hint="--proposer")


def _config(**kw: Any) -> Any:
    from pydantic import ValidationError

    from ..config import PipelineConfig, SearchConfig
    from ..errors import FixdriveInputError

    budget = kw.pop("search_budget", None)
    try:
        search = SearchConfig() if budget is None else SearchConfig(budget_runs=budget)
        return PipelineConfig(search=search, **{k: v for k, v in kw.items() if v is not None})
    except ValidationError as exc:
        err = exc.errors()[0]
        raise FixdriveInputError(f"option {'.'.join(str(p) for p in err['loc'])}: {err['msg']}") from None


class _Bars:
    """Rich progress bars, one per step, on stderr."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self._progress = None
        self._tasks: dict[str, Any] = {}

    def __enter__(self) -> "_Bars":
        if self.enabled:
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

            self._progress = Progress(
                TextColumn("{task.description:<22}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                console=Console(stderr=True), transient=False,
            )
            self._progress.start()
        return self

    def __exit__(self, *exc: Any) -> None:
        if self._progress is not None:
            self._progress.stop()

    def __call__(self, step: str, advance: int, total: int) -> None:
        if self._progress is None:
            return
        if advance == 0:
            self._tasks[step] = self._progress.add_task(step, total=max(total, 1))
            return
        task = self._tasks.get(step)
        if task is not None:
            self._progress.update(task, advance=advance, total=max(total, 1))

    def label(self, text: str) -> None:
        if self._progress is not None:
            self._progress.console.print(text)


@app.command()
@_guard
def repair(
    target: str = typer.Argument(..., metavar="SCENARIO|RECORD", help="a shipped scenario (`fixdrive scenarios`), a scenario JSON file, or a record the simulator wrote"),
    spec: Optional[Path] = typer.Option(None, "--spec", help="spec file (LawBreaker dialect) to repair against; default: the scenario's own"),
    law: Optional[str] = typer.Option(None, "--law", help="the law to repair (default: the earliest broken)"),
    proposer: str = typer.Option("search", "--proposer", help="search (no LLM needed) or llm"),
    n: int = typer.Option(20, "-n", "--candidates", help="repairs to ask the proposer for"),
    seeds: int = typer.Option(20, "--seeds", help="seeded repetitions every candidate is verified on"),
    workers: Optional[int] = typer.Option(None, "--workers", help="processes for the simulator runs (default: cores, at most 4)"),
    out: Path = typer.Option(Path("fixdrive-report"), "-o", "--out", help="folder for the report"),
    regression: bool = typer.Option(True, "--regression/--no-regression", help="check the chosen repair on the normal suite"),
    regression_seeds: int = typer.Option(3, "--regression-seeds", help="seeds per normal scenario"),
    holdout_seeds: int = typer.Option(20, "--holdout-seeds", help="held-out seeds (from 1000) Pass is measured on as well; 0: none"),
    regression_scenario: Optional[list[str]] = typer.Option(None, "--regression-scenario", help="check on these normal scenarios only (repeatable; default: the whole normal suite)"),
    search_budget: Optional[int] = typer.Option(None, "--search-budget", help="simulator runs the search may spend (default 120)"),
    delta: float = typer.Option(15.0, "--delta", help="near-miss threshold δ"),
    model: Optional[str] = typer.Option(None, "--model", help="LLM model (llm proposer; or FIXDRIVE_MODEL)"),
    base_url: Optional[str] = typer.Option(None, "--base-url", help="OpenAI-compatible server (llm proposer; or OPENAI_BASE_URL)"),
    text_only: bool = typer.Option(False, "--text-only", help="llm proposer: describe the moments in text instead of pictures"),
    quiet: bool = typer.Option(False, "--quiet", help="no progress bars"),
    simulator: str = typer.Option("builtin", "--simulator", help="builtin, or sumo (Eclipse SUMO through libsumo; extra `sumo`)"),
    as_json: bool = typer.Option(False, "--json", help="print the report's summary as JSON"),
) -> None:
    """Repair a broken driving behaviour and write a report (no LLM and no network needed).

    Exit status: 0 when the law is repaired (or the record breaks no law: nothing to repair), 3 when no repair was found or the best one is only partly repaired (the report is written either way), 1 on bad input, 2 on a bad option.
    """
    from ..pipeline import Pipeline, resolve_target

    check_output_dir(out)
    cfg = _config(
        proposer=proposer, candidates=n, seeds=seeds, workers=_workers(workers), law=law, regression=regression,
        regression_seeds=regression_seeds, holdout_seeds=holdout_seeds, delta=delta, search_budget=search_budget,
        regression_scenarios=tuple(regression_scenario) if regression_scenario else None, simulator=simulator,
    )
    prop = _proposer(proposer, model=model, base_url=base_url, text_only=text_only, search_budget=search_budget, config=cfg)
    resolve_target(target, spec)  # the target and the spec, checked before the progress bars start
    with _Bars(not quiet and not as_json) as bars, Pipeline(proposer=prop, config=cfg, progress=bars) as pipe:
        report = pipe.run(target, spec=spec)
    page = report.save(out)
    d = report.to_dict()
    if as_json:
        summary = {k: d[k] for k in ("scenario", "law", "repaired", "baseline_pass_rate", "fix_rate", "pass_rate", "robustness_before", "robustness_after", "candidates_tried", "seconds", "regressions")}
        summary["chosen"] = d["chosen"]["text"] if d["chosen"] else None
        summary["report"] = str(page)
        typer.echo(json.dumps(summary, indent=2))
        _exit_for(report)
        return
    typer.echo(report._headline())
    c = report.chosen_result
    if c is not None:
        typer.echo("")
        typer.echo(c.candidate.text.rstrip())
        typer.echo("")
    typer.echo(
        f"baseline pass {report.baseline_pass_rate:.0%}, Fix {report.fix_rate:.0%}, Pass {report.pass_rate:.0%}, "
        f"{report.tried} candidates tried, {report.runs} simulator runs, {report.seconds:.1f} s"
    )
    if report.regressions:
        typer.echo("regressions: " + "; ".join(report.regressions))
    typer.echo(f"report: {page}")
    _exit_for(report)


def _exit_for(report: Any) -> None:
    if report.law is not None and not report.repaired:
        raise typer.Exit(EXIT_NOTHING_FOUND)


@app.command()
@_guard
def benchmark(
    proposer: str = typer.Option("search", "--proposer", help="search (no LLM needed) or llm"),
    n: int = typer.Option(5, "-n", "--candidates", help="repairs asked per scenario"),
    seeds: int = typer.Option(20, "--seeds", help="seeded repetitions per candidate"),
    workers: Optional[int] = typer.Option(None, "--workers", help="processes for the simulator runs (default: cores, at most 4)"),
    scenario: Optional[list[str]] = typer.Option(None, "--scenario", help="only these benchmark scenarios (repeatable)"),
    regression: bool = typer.Option(True, "--regression/--no-regression", help="check each chosen repair, and all of them together, on the normal suite"),
    regression_seeds: int = typer.Option(3, "--regression-seeds", help="seeds per normal scenario"),
    holdout_seeds: int = typer.Option(20, "--holdout-seeds", help="held-out seeds (from 1000) Pass is measured on as well; 0: none"),
    regression_scenario: Optional[list[str]] = typer.Option(None, "--regression-scenario", help="normal scenarios to check on (repeatable; default: all)"),
    search_budget: Optional[int] = typer.Option(None, "--search-budget", help="simulator runs the search may spend per scenario"),
    model: Optional[str] = typer.Option(None, "--model", help="LLM model (llm proposer)"),
    base_url: Optional[str] = typer.Option(None, "--base-url", help="OpenAI-compatible server (llm proposer)"),
    json_out: Optional[Path] = typer.Option(None, "--json", help="write the results as JSON to this file"),
    quiet: bool = typer.Option(False, "--quiet", help="no progress bars"),
    simulator: str = typer.Option("builtin", "--simulator", help="builtin, or sumo (Eclipse SUMO through libsumo; extra `sumo`)"),
) -> None:
    """Repair all eight benchmark scenarios and print the paper's table as measured here."""
    from ..benchmark import run_benchmark

    if json_out is not None:
        check_output_file(json_out, "--json", (".json",), makes_parents=True)
    cfg = _config(
        proposer=proposer, candidates=n, seeds=seeds, workers=_workers(workers), regression=regression,
        regression_seeds=regression_seeds, holdout_seeds=holdout_seeds, render=False, search_budget=search_budget,
        regression_scenarios=tuple(regression_scenario) if regression_scenario else None, simulator=simulator,
    )
    prop = _proposer(proposer, model=model, base_url=base_url, text_only=False, search_budget=search_budget, config=cfg)
    with _Bars(not quiet) as bars:
        result = run_benchmark(
            proposer=prop, config=cfg, scenarios=scenario or None, progress=bars,
            on_row=lambda r: bars.label(f"{r.paper_id or r.scenario}: {'repaired' if r.repaired else 'not repaired'}, Pass {r.pass_rate:.0%}"),
        )
    typer.echo(result.table())
    if json_out is not None:
        json_out.parent.mkdir(parents=True, exist_ok=True)
        json_out.write_text(json.dumps(result.to_dict(), indent=2, ensure_ascii=False) + "\n", encoding="utf-8")
        typer.echo(f"results: {json_out}")
