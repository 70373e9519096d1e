"""The same scenarios in Eclipse SUMO (writes its table in docs/simulator.md and its figures in docs/benchmarks.md).

Run: ``python benchmarks/bench_sumo.py [--quick] [--workers N] [--repair-seeds N] [--repair-budget N]
[--builtin-json PATH]`` (the ``sumo`` extra; ``--repair-seeds`` and ``--repair-budget`` shrink
step 3, the repairs made in SUMO; ``--builtin-json`` takes step 2's chosen repairs from the
file ``fixdrive benchmark --json`` (or ``benchmarks/bench_repair.py --json``) wrote instead of
running the built-in benchmark again — the table then names the file).

1. S1–S8 at Apollo 9.0's defaults on 20 seeds in SUMO and in the built-in simulator: the
   violation rate (runs whose record breaks the scenario's spec, ρ ≤ 0) and the outcomes.
2. ``fixdrive benchmark`` in the built-in simulator (the search proposer at its defaults);
   every chosen repair replayed in SUMO on the same 20 seeds (its pass rate there, with the
   pipeline's pass rule: the spec holds, no collision, not stuck).
3. ``fixdrive benchmark --simulator sumo``: ``fixdrive repair --simulator sumo`` on each of
   S1–S8 (search, verification and the regression check all in SUMO).
4. The 45-scenario normal suite at the defaults in SUMO (one seed each, as the regression
   check runs it): finish rate and accidents, beside the built-in simulator's.
5. Speed: the 60 s, 10-agent run of ``bench_sim.py`` in SUMO beside the built-in
   simulator (best of repeated runs after a warm-up, wall and CPU). Target: ≤ 1 s per run.

``--quick`` runs 5 seeds and skips the repairs (2, 3), writing nothing.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from common import ROOT, write_section  # common puts src/ on sys.path

import stlrobust as stl
from bench_sim import _cpu_timed, ten_agent_scenario
from fixdrive_core.config import PipelineConfig
from fixdrive_core.protocols import SimulationRequest
from fixdrive_core.records.signals import to_trace
from fixdrive_core.scenarios import benchmark_names, load, normal_names
from fixdrive_core.sim import BuiltinSimulator, LocalExecutor
from fixdrive_core.sim.metrics import Metrics, suite_metrics
from fixdrive_core.sim.sumo import SumoSimulator, run_request
from fixdrive_core.verify import Verifier


def _violations(sim, names, seeds, executor):
    out = {}
    requests = [SimulationRequest(scenario=n, seed=s) for n in names for s in range(seeds)]
    results = sim.run_many(requests, executor)
    for n in names:
        spec = stl.compile(load(n).spec)
        rows = [r for r in results if r.scenario == n]
        errors = [r.error for r in rows if r.error]
        broken = sum(spec.robustness(to_trace(r.record)) <= 0 for r in rows if r.error is None)
        outcomes: dict[str, int] = {}
        for r in rows:
            outcomes[r.outcome] = outcomes.get(r.outcome, 0) + 1
        out[n] = {"rate": broken / max(1, len(rows) - len(errors)), "outcomes": outcomes, "errors": errors, "notes": rows[0].notes if rows else ()}
    return out


def _outcomes(o: dict[str, int]) -> str:
    return ", ".join(f"{k} {v}" for k, v in sorted(o.items(), key=lambda kv: -kv[1]))


def _suite(sim, executor):
    results = sim.run_many([SimulationRequest(scenario=n, seed=0, keep_record=False) for n in normal_names()], executor)
    ok = [Metrics(**r.metrics) for r in results if r.error is None]
    return suite_metrics(ok), sum(r.error is not None for r in results)


def main() -> None:
    quick = "--quick" in sys.argv
    workers = int(sys.argv[sys.argv.index("--workers") + 1]) if "--workers" in sys.argv else 2
    seeds = 5 if quick else 20
    # the repairs in SUMO may be run on fewer seeds and a smaller search budget (the table says so)
    repair_seeds = int(sys.argv[sys.argv.index("--repair-seeds") + 1]) if "--repair-seeds" in sys.argv else seeds
    budget = int(sys.argv[sys.argv.index("--repair-budget") + 1]) if "--repair-budget" in sys.argv else None
    builtin_json = Path(sys.argv[sys.argv.index("--builtin-json") + 1]) if "--builtin-json" in sys.argv else None
    # read (and checked) before anything runs, once
    builtin_rows, builtin_config = _read_benchmark_json(builtin_json) if builtin_json is not None else ([], "")
    names = benchmark_names()
    executor = LocalExecutor(workers)
    load_before = os.getloadavg()[0]
    t_start = time.perf_counter()
    sumo, builtin = SumoSimulator(), BuiltinSimulator()

    # 5. speed first, while nothing else of this script runs
    scen = ten_agent_scenario()
    request = SimulationRequest(scenario=scen, seed=1, time_budget_s=None)
    # the warm-up pays numba's compilation (unbounded: on a loaded machine it can take a minute)
    warm = run_request(SimulationRequest(scenario=scen, seed=0, time_budget_s=None))
    assert warm.error is None, warm.error
    repeat = 3 if quick else 10
    sumo_t = _cpu_timed(lambda: run_request(request), repeat)
    builtin.run(request)
    builtin_t = _cpu_timed(lambda: builtin.run(request), repeat)
    ticks = len(warm.record.scenes)

    # 1. violation rates
    v_sumo = _violations(sumo, names, seeds, executor)
    v_builtin = _violations(builtin, names, seeds, executor)

    # 2. and 3. the repairs
    rows_b, rows_s, reverify = {}, {}, {}
    if not quick:
        from fixdrive_core.benchmark import run_benchmark

        if builtin_json is None:
            rows_b = {r.scenario: r for r in run_benchmark(config=PipelineConfig(candidates=5, seeds=seeds, workers=workers, render=False)).rows}
        else:
            rows_b = {r.scenario: r for r in builtin_rows}
        for r in rows_b.values():
            if r.program is None:
                continue
            scen_r = load(r.scenario)
            ver = Verifier(scen_r, scen_r.spec, law=r.law, seeds=range(seeds), executor=executor, simulator=sumo)
            reverify[r.scenario] = ver.evaluate([r.program])[0].pass_rate
        from fixdrive_core.config import SearchConfig

        search = SearchConfig() if budget is None else SearchConfig(budget_runs=budget)
        res_s = run_benchmark(config=PipelineConfig(candidates=5, seeds=repair_seeds, workers=workers, render=False, simulator="sumo", search=search))
        rows_s = {r.scenario: r for r in res_s.rows}

    # 4. the normal suite
    suite_s, err_s = _suite(sumo, executor)
    suite_b, err_b = _suite(builtin, executor)
    load_after = os.getloadavg()[0]
    minutes = (time.perf_counter() - t_start) / 60

    lines = [
        "<!-- written by `python benchmarks/bench_sumo.py`; do not edit by hand -->",
        "",
        f"S1–S8 at Apollo 9.0's defaults, {seeds} seeds each. The built-in repairs: "
        + (f"`fixdrive benchmark --workers {workers} --seeds {seeds} -n 5` (search proposer, regression check on the normal suite)"
           if builtin_json is None else f"the chosen repairs of a `fixdrive benchmark --json` run ({builtin_json.name}, {builtin_config})")
        + f", each chosen program replayed in SUMO on the same {seeds} seeds. The SUMO repairs: `fixdrive benchmark --simulator sumo --workers {workers} --seeds {repair_seeds} -n 5"
        + (f" --search-budget {budget}" if budget is not None else "") + "` (everything in SUMO). "
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, {workers} workers; load average {load_before:.1f} before "
        f"and {load_after:.1f} after ({minutes:.0f} min; the cores are shared).",
        "",
        "| | violation rate, built-in | violation rate, SUMO | outcomes in SUMO | built-in repair: Pass in built-in → in SUMO | `repair --simulator sumo`: repaired, Pass |",
        "|---|---|---|---|---|---|",
    ]
    for n in names:
        sid = load(n).paper_id or n
        b, s = v_builtin[n], v_sumo[n]
        rb, rs = rows_b.get(n), rows_s.get(n)
        if rb is None:
            rep_b = "—"
        elif rb.program is None:
            rep_b = f"no repair chosen (Pass {rb.pass_rate:.0%})"
        else:
            rep_b = f"{rb.pass_rate:.0%} → {reverify[n]:.0%}"
        rep_s = "—" if rs is None else f"{'yes' if rs.repaired else 'no'}, {rs.pass_rate:.0%}" + (f" (regressions: {'; '.join(rs.regressions)})" if rs.regressions else "")
        err = f" ({len(s['errors'])} runs failed: {s['errors'][0][:80]})" if s["errors"] else ""
        lines.append(f"| {sid} | {b['rate']:.0%} | {s['rate']:.0%}{err} | {_outcomes(s['outcomes'])} | {rep_b} | {rep_s} |")
    notes = sorted({note for n in names for note in v_sumo[n]["notes"]})
    lines += [
        "",
        f"Normal suite at the defaults ({suite_s.runs} runs, seed 0): SUMO finish rate {suite_s.finish_rate:.0%}, accidents "
        f"{suite_s.accidents}{f', {err_s} runs failed' if err_s else ''}; built-in finish rate {suite_b.finish_rate:.0%}, accidents "
        f"{suite_b.accidents}{f', {err_b} runs failed' if err_b else ''}.",
    ]
    if notes:
        lines += ["", "What SUMO did not do as S1–S8 say (the runs' `notes`): " + "; ".join(notes) + "."]
    table = "\n".join(lines)

    speed = "\n".join(
        [
            "## SUMO simulator (`benchmarks/bench_sumo.py`)",
            "",
            f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}; load average "
            f"{load_before:.1f} when the runs were timed (the cores are shared). The best of {repeat} runs after a warm-up, "
            "the median in brackets; a SUMO run includes starting libsumo on the network (built once per process by "
            "netconvert) and the demand file.",
            "",
            "| 60 s run, 10 agents, record included, Apollo defaults | wall | CPU | target |",
            "|---|---|---|---|",
            f"| SUMO (`SumoSimulator`), {ticks} ticks | {_ms(sumo_t, 'wall')} | {_ms(sumo_t, 'cpu')} | ≤ 1 s |",
            f"| built-in (`BuiltinSimulator`), the same scenario and seed | {_ms(builtin_t, 'wall')} | {_ms(builtin_t, 'cpu')} | |",
        ]
    )
    print(table)
    print()
    print(speed)
    if not quick:
        write_section("bench_sumo", speed)
        write_section("sumo_table", table, doc=ROOT / "docs" / "simulator.md")


@dataclass(frozen=True)
class _Row:
    """What step 2 reads of a built-in benchmark row."""

    scenario: str
    law: str
    program: str | None
    pass_rate: float


def _read_benchmark_json(path: Path) -> tuple[list[_Row], str]:
    """The rows of a ``fixdrive benchmark --json`` file, and its configuration as the table shows it."""
    data = json.loads(path.read_text(encoding="utf-8"))
    if not isinstance(data, dict) or not isinstance(data.get("rows"), list):
        raise SystemExit(f"{path}: expected the JSON `fixdrive benchmark --json` writes (an object with a list `rows`)")
    out = []
    for k, row in enumerate(data["rows"]):
        try:
            out.append(_Row(str(row["scenario"]), str(row["law"]), row.get("program"), float(row["pass_rate"])))
        except (KeyError, TypeError, ValueError) as exc:
            raise SystemExit(f"{path}: $.rows[{k}]: expected scenario, law, program and pass_rate ({exc})") from None
    config = data.get("config") or {}
    shown = ", ".join(f"{k} {config[k]}" for k in ("candidates", "seeds", "workers") if k in config)
    return out, shown or "its configuration not recorded"


def _ms(x: dict[str, float], key: str) -> str:
    return f"{x[key] * 1000:.0f} ms (median {x[key + '_median'] * 1000:.0f})"


if __name__ == "__main__":
    main()
