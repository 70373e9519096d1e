"""``fixdrive scenarios`` and ``fixdrive simulate``: the built-in simulator on the command line.

``fixdrive simulate SCENARIO [--program P.mud] [--seeds 20] [--workers N] [-o DIR]`` runs the
scenario for seeds 0..N-1 (the reference ADS at Apollo 9.0's defaults, or driven by a μDrive
program), writes one record per run in the project's format (``DIR/<scenario>_seed<k>.jsonl``;
with ``--apollo-record`` also an Apollo cyber record ``DIR/<scenario>_seed<k>.record`` and the
scenario's map ``DIR/<scenario>.map.json``, which the Apollo record cannot hold),
judges each run by the scenario's spec and prints the outcomes and the paper's metrics.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Optional

import typer

from . import app

_EXIT_ERROR = 1


def _fail(message: str, hint: str | None = None) -> None:
    typer.echo(f"error: {message}" + (f"\nhint: {hint}" if hint else ""), err=True)
    raise typer.Exit(_EXIT_ERROR)


@app.command("scenarios")
def scenarios(
    kind: Optional[str] = typer.Option(None, "--kind", help="benchmark or normal (default: both)"),
) -> None:
    """List the shipped scenarios: the FixDrive benchmark S1–S8 and the normal regression suite."""
    from rich.console import Console
    from rich.table import Table

    from ..scenarios import benchmark_names, load, normal_names

    if kind not in (None, "benchmark", "normal"):
        _fail(f"unknown kind {kind!r}", "use benchmark or normal")
    table = Table(title="scenarios")
    for col in ("name", "id", "kind", "spec", "title"):
        table.add_column(col)
    names = (benchmark_names() if kind != "normal" else ()) + (normal_names() if kind != "benchmark" else ())
    for name in names:
        scen = load(name)
        laws = scen.spec.strip().splitlines()[-1].removeprefix("trace |=").strip(" ;")
        table.add_row(name, scen.paper_id or "", scen.kind, laws, scen.title)
    Console().print(table)


def _read_program(path: Path) -> str:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        _fail(f"{path}: cannot read the program: {exc.strerror or exc}")
    import mudrive
    from mudrive.errors import MudriveError

    try:
        mudrive.check(mudrive.parse(text))
    except MudriveError as exc:
        _fail(f"{path}: {exc}")
    return text


@app.command("simulate")
def simulate_cmd(
    scenario: str = typer.Argument(..., help="a shipped scenario name (`fixdrive scenarios`), S1..S8, or a scenario JSON file"),
    program: Optional[Path] = typer.Option(None, "--program", "-p", help="a μDrive program that drives the planner's parameters"),
    seeds: int = typer.Option(20, "--seeds", min=1, help="run seeds 0..N-1"),
    workers: int = typer.Option(1, "--workers", "-w", min=1, help="local worker processes"),
    output: Optional[Path] = typer.Option(None, "--output", "-o", help="write the records into this folder"),
    ray: bool = typer.Option(False, "--ray", help="run on Ray (extra `ray`) instead of a local process pool"),
    simulator: str = typer.Option("builtin", "--simulator", help="builtin, or sumo (Eclipse SUMO through libsumo; extra `sumo`)"),
    apollo_record: bool = typer.Option(
        False, "--apollo-record", help="also write each run as an Apollo cyber record DIR/<name>.record, and the map as DIR/<scenario>.map.json (extra `apollo`; needs -o)"
    ),
) -> None:
    """Run SCENARIO for several seeds; write the records; print outcomes, verdicts and metrics."""
    from rich.console import Console
    from rich.progress import Progress
    from rich.table import Table

    import stlrobust as stl

    from ..errors import FixdriveError
    from ..protocols import SimulationRequest
    from ..records.signals import to_trace
    from ..scenarios import load
    from ..sim.executor import LocalExecutor, RayExecutor
    from ..sim.metrics import Metrics, suite_metrics
    from ..sim.simulator import simulator_named

    try:
        sim = simulator_named(simulator)
        scen = load(scenario)
        executor: Any = RayExecutor() if ray else LocalExecutor(workers)
    except FixdriveError as exc:
        _fail(str(exc))
    text = _read_program(program) if program is not None else None
    if text is not None:
        try:
            from ..sim.mudrive_controller import ProgramController

            ProgramController(text)
        except FixdriveError as exc:
            _fail(str(exc))
    if apollo_record:
        if output is None:
            _fail("--apollo-record writes beside the records", "pass -o DIR")
        try:
            from ..records.apollo_writer import require_apollo_extra

            require_apollo_extra()
        except FixdriveError as exc:
            _fail(str(exc))
    spec = stl.compile(scen.spec, source_name=f"{scen.name}.spec")
    requests = [SimulationRequest(scenario=scen, seed=k, program=text) for k in range(seeds)]
    console = Console()
    with Progress(console=console, transient=True) as bar:
        task = bar.add_task(f"simulating {scen.name}", total=len(requests))
        try:
            results = sim.run_many(requests, executor, progress=lambda done, total: bar.update(task, completed=done))
        finally:
            if ray:
                executor.shutdown()
    if output is not None:
        output.mkdir(parents=True, exist_ok=True)
    table = Table(title=f"{scen.name}" + (f" with {program.name}" if program else " at Apollo 9.0 defaults") + ("" if simulator == "builtin" else f" in {simulator}"))
    for col in ("seed", "outcome", "ρ", "verdict", "avg km/h", "max km/h", "max |a|", "min gap m", "stop s", "energy kJ"):
        table.add_column(col, justify="right")
    metrics, passes, errors = [], 0, 0
    for res in results:
        if res.error is not None:
            errors += 1
            table.add_row(str(res.seed), "error", "", res.error[:60], *[""] * 6)
            continue
        rho = spec.robustness(to_trace(res.record))
        ok = rho > 0
        passes += ok
        m = Metrics(**res.metrics)
        metrics.append(m)
        if output is not None:
            res.record.save(output / f"{scen.name}_seed{res.seed}.jsonl")
            if apollo_record:
                from ..records.apollo_writer import write_apollo_record
                from ..records.roadmap import save_road_map

                try:
                    write_apollo_record(res.record, output / f"{scen.name}_seed{res.seed}.record")
                    # an Apollo record holds no map: the map laws need the scenario's map beside it
                    if res.record.meta.road_map is not None and not (output / f"{scen.name}.map.json").exists():
                        save_road_map(res.record.meta.road_map, output / f"{scen.name}.map.json")
                except FixdriveError as exc:
                    _fail(str(exc))
        gap = "-" if math.isinf(m.min_obstacle_distance_m) else f"{m.min_obstacle_distance_m:.1f}"
        table.add_row(
            str(res.seed), res.outcome, f"{rho:.3g}", "pass" if ok else "VIOLATED", f"{m.avg_speed_mps * 3.6:.1f}", f"{m.max_speed_mps * 3.6:.1f}",
            f"{m.max_accel_mps2:.2f}", gap, f"{m.stop_time_s:.1f}", f"{m.energy_j / 1000:.1f}",
        )
    console.print(table)
    # what the simulator could not do as the scenario says, once (the same for every seed)
    for note in dict.fromkeys(n for res in results for n in res.notes):
        console.print(f"{simulator}: {note}")
    suite = suite_metrics(metrics)
    console.print(
        f"passed {passes}/{len(results)}; finish rate {suite.finish_rate:.0%}; accidents {suite.accidents}; "
        f"avg speed {suite.avg_speed_mps * 3.6:.1f} km/h; stop time {suite.stop_time_s:.1f} s"
        + (f"; {errors} run(s) failed" if errors else "")
        + (f"; records in {output}" if output is not None else "")
    )
