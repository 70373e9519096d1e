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
from .moments import _RENDERED, check_output_dir

_EXIT_ERROR = 1


def _fail(message: str, hint: str | None = None) -> None:
    text = message if _RENDERED.match(message) else f"error: {message}"
    typer.echo(text + (f"\nhint: {hint}" if hint else ""), err=True)
    raise typer.Exit(_EXIT_ERROR)


@app.command("scenarios")
def scenarios(
    kind: Optional[str] = typer.Option(None, "--kind", help="benchmark or normal (default: both)"),
) -> None:
    """List the shipped scenarios: the FixDrive benchmark S1–S8 and the normal regression suite."""
    from rich import box
    from rich.console import Console
    from rich.table import Table

    from ..scenarios import benchmark_names, load, normal_names

    if kind not in (None, "benchmark", "normal"):
        _fail(f"unknown kind {kind!r}", "use benchmark or normal")
    names = (benchmark_names() if kind != "normal" else ()) + (normal_names() if kind != "benchmark" else ())
    loaded = [load(name) for name in names]
    console = Console()
    # the names are typed next (fixdrive simulate NAME, --law LAW): never cut or wrapped; a spec
    # of many laws wraps between law names; the title is prose and is the one left out when the
    # terminal is too narrow for it to be read
    name_w = max((len(n) for n in names), default=4)
    law_w = max((len(w) for scen in loaded for w in _laws_of(scen).split()), default=4)
    show_title = console.width >= name_w + 2 + 9 + law_w + 16 + 8
    table = Table(title="scenarios", box=box.SIMPLE_HEAD, pad_edge=False, collapse_padding=True)
    table.add_column("name", no_wrap=True, min_width=name_w)
    table.add_column("id", no_wrap=True)
    table.add_column("kind", no_wrap=True)
    table.add_column("spec", min_width=law_w, ratio=1)
    if show_title:
        table.add_column("title", ratio=2, min_width=16)
    for name, scen in zip(names, loaded):
        row = [name, scen.paper_id or "", scen.kind, _laws_of(scen)] + ([scen.title] if show_title else [])
        table.add_row(*row)
    console.print(table)
    if not show_title:
        console.print(f"(titles left out: the terminal is {console.width} columns wide; they need about {name_w + law_w + 35})")


def _laws_of(scen: Any) -> str:
    """The laws a scenario's spec checks (its ``trace |=`` line)."""
    return scen.spec.strip().splitlines()[-1].removeprefix("trace |=").strip(" ;")


def _read_program(path: Path) -> str:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        _fail(f"{path}: cannot read the program: {exc.strerror or exc}")
    import mudrive
    from mudrive.errors import MudriveError

    try:
        mudrive.check(mudrive.parse(text, source_name=str(path)))
    except MudriveError as exc:  # the diagnostic names the file, line and column itself
        typer.echo(str(exc), err=True)
        raise typer.Exit(_EXIT_ERROR) from None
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
    from rich import box
    from rich.console import Console
    from rich.progress import Progress
    from rich.table import Table

    import stlrobust as stl

    from ..errors import FixdriveError
    from ..protocols import SimulationRequest
    from ..records.format import save_record
    from ..records.signals import to_trace
    from ..scenarios import load
    from ..sim.executor import LocalExecutor, RayExecutor
    from ..sim.metrics import Metrics, suite_metrics
    from ..sim.simulator import simulator_named

    try:
        if output is not None:
            check_output_dir(output)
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
            else:
                executor.close()
    if output is not None:
        try:
            output.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            _fail(f"-o {output}: cannot make the folder: {exc.strerror or exc}")
    table = Table(
        title=f"{scen.name}" + (f" with {program.name}" if program else " at Apollo 9.0 defaults")
        + ("" if simulator == "builtin" else f" in {simulator}"),
        box=box.SIMPLE_HEAD, pad_edge=False, collapse_padding=True,
    )
    # nothing is cut: outcome and verdict are words a reader acts on, and the units go on a
    # second header line so that the eleven columns fit 80 terminal columns
    for col, width in (("seed", 4), ("outcome", len("collision")), ("ρ", 5), ("verdict", len("VIOLATED"))):
        table.add_column(col, justify="right" if col in ("seed", "ρ") else "left", no_wrap=True, min_width=width)
    for col in ("avg\nkm/h", "max\nkm/h", "max|a|\nm/s²", "gap\nm", "stop\ns", "ΔKE\nkJ", "drive\nkJ"):
        table.add_column(col, justify="right", no_wrap=True)
    metrics, passes, errors = [], 0, 0
    failed: list[tuple[int, str]] = []
    for res in results:
        if res.error is not None:
            errors += 1
            failed.append((res.seed, res.error))
            table.add_row(str(res.seed), "error", "", "see below", *[""] * 7)
            continue
        rho = spec.robustness(to_trace(res.record))
        ok = rho > 0
        passes += ok
        m = Metrics(**res.metrics)
        metrics.append(m)
        if output is not None:
            try:
                save_record(res.record, output / f"{scen.name}_seed{res.seed}.jsonl")
            except OSError as exc:
                _fail(f"{output / f'{scen.name}_seed{res.seed}.jsonl'}: cannot write the record: {exc.strerror or exc}")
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
            f"{m.max_accel_mps2:.2f}", gap, f"{m.stop_time_s:.1f}", f"{m.energy_j / 1000:.1f}", f"{m.traction_energy_j / 1000:.1f}",
        )
    console.print(table)
    console.print(
        "gap m: the smallest distance to another road user; stop s: time below 0.1 m/s; ΔKE kJ: the paper's energy "
        "Σ ½·m·(v²ₜ₊₁ − v²ₜ), m = 1500 kg, which telescopes to the change in kinetic energy (negative: the run ends "
        "slower than it started); drive kJ: its positive terms, the energy the drive train supplied"
    )
    for seed, error in failed:
        console.print(f"seed {seed} failed: {error}")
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
