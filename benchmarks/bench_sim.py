"""Benchmark of the built-in simulator (writes its section of docs/benchmarks.md).

Run: ``python benchmarks/bench_sim.py [--quick]``

1. One 60 s run with 10 agents (a two-lane road with IDM/MOBIL traffic, an oncoming lane
   and a parked car), with and without a μDrive program driving the planner, the record
   (every scene) included, the program parsed and compiled in every run: the best and the
   median of repeated runs after a warm-up run (which pays the numba compilation), wall and
   CPU time of this process. The best is the figure to compare on a shared machine (other
   processes only ever add to it); the median shows the spread. Target: ≤ 50 ms on one core.
2. The eight benchmark scenarios × 20 seeds through a 2-worker local process pool, wall
   time from submitting to the last result, worker start-up included (the parent compiles
   the kernels before forking); and the same batch serially, wall and CPU time, because
   on a shared machine the CPU time is the repeatable figure. Target: ≤ 15 s on 2 cores.
3. The regression check of one candidate, as the repair loop runs it: the whole normal
   suite × 3 seeds at the defaults and with a guarded program (``regression_check`` with
   a fresh memo), serially, on a warm 2-worker local pool (started and used by a check of
   another candidate first, as the pipeline keeps it across candidates) and on a local Ray
   cluster of 2 CPUs when Ray is installed, side by side. Target: ≥ 1.7× serial on 2 workers.
"""

from __future__ import annotations

import os
import platform
import sys
import time

from common import write_section  # common puts src/ on sys.path

from fixdrive_core.protocols import SimulationRequest
from fixdrive_core.scenarios import benchmark_names
from fixdrive_core.scenarios.schema import Scenario
from fixdrive_core.scenarios.specs import spec_text
from fixdrive_core.sim import BuiltinSimulator, LocalExecutor, SerialExecutor, simulate

PROGRAM = """
rule "slow in fog" trigger always condition is_raining then max_plan_speed(30) end
rule "keep distance" trigger always condition front_vehicle_closer_than(15) then follow_dist(10) yield_dist(15) end
"""


def ten_agent_scenario() -> Scenario:
    agents = []
    for k in range(6):
        agents.append({"id": f"car_{k}", "behaviour": "idm", "route": {"lane": k % 2}, "start_s_m": 40 + 45 * k, "speed_kmh": 36 + 3 * (k % 3), "mobil": True})
    for k in range(3):
        agents.append({"id": f"oncoming_{k}", "behaviour": "idm", "route": {"lane": 0, "opposite": True}, "start_s_m": 30 + 120 * k, "speed_kmh": 40})
    agents.append({"id": "parked", "behaviour": "static", "route": {"lane": 0}, "start_s_m": 500, "parked": True, "lateral_offset_m": -0.8})
    return Scenario.model_validate(
        {
            "name": "bench_60s_10_agents",
            "layout": {"kind": "straight", "length_m": 900, "lanes": 2, "opposite_lanes": 1, "speed_limit_kmh": 60},
            "ego": {"route": {"lane": 1}, "start_s_m": 10, "start_speed_kmh": 30, "destination_s_m": 880},
            "agents": agents,
            "duration_s": 60,
            "spec": spec_text("no_collision"),
        }
    )


def _cpu_timed(fn, repeat: int) -> dict[str, float]:
    """Best and median wall seconds and CPU seconds of this process over ``repeat`` runs
    (the cores are shared, so both clocks are given)."""
    import statistics

    wall, cpu = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return {"wall": min(wall), "cpu": min(cpu), "wall_median": statistics.median(wall), "cpu_median": statistics.median(cpu)}


def _ms(x: dict[str, float], key: str) -> str:
    return f"{x[key] * 1000:.0f} ms (median {x[key + '_median'] * 1000:.0f})"


def main() -> None:
    quick = "--quick" in sys.argv
    scen = ten_agent_scenario()
    from fixdrive_core.sim import ProgramController

    out = simulate(scen, 0)  # warm-up: numba compilation
    ticks = out.ticks
    repeat = 5 if quick else 25
    load_before = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    plain = _cpu_timed(lambda: simulate(scen, 1), repeat)
    simulate(scen, 0, ProgramController(PROGRAM))
    with_program = _cpu_timed(lambda: simulate(scen, 1, ProgramController(PROGRAM)), repeat)

    names = benchmark_names()
    seeds = 5 if quick else 20
    # records stay in the workers (a verifier judges them there); outcomes and metrics come back
    requests = [SimulationRequest(scenario=n, seed=s, keep_record=False) for n in names for s in range(seeds)]
    sim = BuiltinSimulator()
    t0 = time.perf_counter()
    pooled = sim.run_many(requests, LocalExecutor(2))
    pool_s = time.perf_counter() - t0
    t0, c0 = time.perf_counter(), time.process_time()
    serial = sim.run_many(requests, SerialExecutor())
    serial_s, serial_cpu = time.perf_counter() - t0, time.process_time() - c0
    same = [(a.outcome, dict(a.metrics)) for a in pooled] == [(b.outcome, dict(b.metrics)) for b in serial]
    errors = sum(r.error is not None for r in pooled)

    reg = regression_side_by_side(quick)

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    lines = [
        "## Built-in simulator (`benchmarks/bench_sim.py`)",
        "",
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}; "
        f"load average {load_before:.1f} before and {load:.1f} after (the cores are shared). "
        f"Single runs: the best of {repeat} after a warm-up run, with the median in brackets.",
        "",
        "| measurement | wall | CPU | target |",
        "|---|---|---|---|",
        f"| 60 s run, 10 agents, {ticks} ticks, record included, Apollo defaults | {_ms(plain, 'wall')} | {_ms(plain, 'cpu')} | ≤ 50 ms |",
        f"| the same with a μDrive program (interpreter every tick) | {_ms(with_program, 'wall')} | {_ms(with_program, 'cpu')} | ≤ 50 ms |",
        f"| per tick, with the program (best) | {with_program['wall'] / ticks * 1e6:.0f} µs | {with_program['cpu'] / ticks * 1e6:.0f} µs | |",
        f"| {len(names)} benchmark scenarios × {seeds} seeds, 2-worker pool (start-up included) | {pool_s:.1f} s | | ≤ 15 s |",
        f"| the same batch serially, in this process | {serial_s:.1f} s | {serial_cpu:.1f} s | |",
        "",
        f"Pool and serial results identical: {same}; failed runs: {errors}.",
        "",
        f"The regression check of one candidate ({reg['runs']} runs: {reg['scenarios']} normal scenarios × 3 seeds, "
        "at the defaults and with the program), the workers warm from a check of another candidate:",
        "",
        "| executor | wall | speed-up over serial | target |",
        "|---|---|---|---|",
        *reg["rows"],
        "",
        f"Results identical on every executor: {reg['same']}.",
    ]
    text = "\n".join(lines)
    print(text)
    if not quick:
        write_section("bench_sim", text)


REGRESSION_PROGRAM = 'rule "slow near lights" trigger always condition traffic_light_distance_leq(30) then cruise_speed(25) end'
WARM_PROGRAM = 'rule "warm" trigger always condition is_jam(true) then stop end'


def regression_side_by_side(quick: bool) -> dict:
    """Wall time of one candidate's regression check, serial vs a warm 2-worker pool vs Ray."""
    from fixdrive_core.pipeline import regression_check
    from fixdrive_core.scenarios import normal_names
    from fixdrive_core.verify import warm_up

    names = list(normal_names())[: 24 if quick else None]
    seeds = (0, 1, 2)
    warm_up()
    regression_check(WARM_PROGRAM, names[:2], seeds=(0,))  # this process: kernels compiled

    def timed(executor) -> tuple[float, list]:
        if executor is not None:  # warm the workers on another candidate, as the pipeline does
            regression_check(WARM_PROGRAM, names[:8], seeds=(0,), executor=executor, memo={})
        t0 = time.perf_counter()
        out = regression_check(REGRESSION_PROGRAM, names, seeds=seeds, executor=executor, memo={})
        return time.perf_counter() - t0, [(v.outcome, dict(v.metrics)) for v in out.before + out.after]

    serial_s, serial = timed(None)
    rows = [f"| serial, this process | {serial_s:.1f} s | 1.00× | |"]
    same = True
    with LocalExecutor(2) as pool:
        pool_s, pooled = timed(pool)
    same = same and pooled == serial
    rows.append(f"| local pool, 2 warm workers, chunks | {pool_s:.1f} s | {serial_s / pool_s:.2f}× | ≥ 1.7× |")
    try:
        from fixdrive_core.sim import RayExecutor

        with RayExecutor(num_cpus=2) as ray_ex:
            ray_s, rayed = timed(ray_ex)
        same = same and rayed == serial
        rows.append(f"| Ray, local cluster of 2 CPUs, chunks | {ray_s:.1f} s | {serial_s / ray_s:.2f}× | ≥ 1.7× |")
    except Exception as exc:  # noqa: BLE001 - Ray not installed or no cluster: say so in the table
        rows.append(f"| Ray | not measured ({type(exc).__name__}: {str(exc).splitlines()[0][:80]}) | | |")
    return {"rows": rows, "same": same, "runs": 2 * len(names) * len(seeds), "scenarios": len(names)}


if __name__ == "__main__":
    main()
