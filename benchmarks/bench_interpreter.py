"""The μDrive interpreter: ``step()`` on a 20-rule program, and a 30,000-tick replay.

Targets (issue "mudrive, part 2"): ``step()`` <= 10 µs for a 20-rule program; a
30,000-tick replay <= 50 ms. The program is the 11 rules of wkyml/UDriver ``Rule.md``, the
two rules of the FixDrive S1 repair and seven more (three of them latched, with an edge
trigger, a negated exit and a command), so every kind of rule is in the mix. The states
are a synthetic drive of 30,000 ticks at 10 Hz (fixed seed) through junctions, lights,
traffic and rain.

Run: ``python benchmarks/bench_interpreter.py`` (rewrites its section of docs/benchmarks.md).
"""

from __future__ import annotations

import time

import numpy as np

from common import ROOT, fmt, machine, write_section  # (importing common puts src/ on sys.path)

import mudrive  # noqa: E402
from mudrive import APOLLO_9_DEFAULTS, Interpreter, SensedState  # noqa: E402
from mudrive.replay import replay  # noqa: E402

N = 30_000
DT_S = 0.1
SEED = 5

PROGRAM = """
rule "Be cautious of obstacles near intersections." trigger always condition intersection_distance_leq(10)
  then long_buffer_dist(5) lat_buffer_dist(1) follow_dist(15) yield_dist(10) stop_dist(8) end
rule "Reduce speed near intersections." trigger in_lane condition intersection_distance_leq(50) then expect_speed(20) end
rule "Wait 1" trigger in_lane condition stop_sign_distance_leq(3) ego_speed_leq(0.5) vehicle_front_dist_leq(25) then wait end
rule "Wait 2" trigger in_lane condition stop_sign_distance_leq(3) ego_speed_leq(0.5) vehicle_left_dist_leq(25) then wait end
rule "Wait 3" trigger in_lane condition stop_sign_distance_leq(3) ego_speed_leq(0.5) vehicle_right_dist_leq(25) then wait end
rule "Avoid entering congested intersections." trigger in_lane condition traffic_light_distance_leq(5) is_jam(true) is_stop(false) then stop end
rule "Start once no longer congested." trigger in_lane condition traffic_light_distance_leq(5) is_jam(false) is_stop(true) traffic_light_color(green) then launch end
rule "Avoid driving slowly in the fast lane." trigger in_lane condition is_fast_lane(true) vehicle_front_dist_leq(50) vehicle_front_speed_leq(20) then change_lane(right,1) end
rule "Avoid unsafe lane changes left." trigger in_lane condition vehicle_left_dist_leq(20) then all_change_lane(left,false) end
rule "Avoid unsafe lane changes right." trigger in_lane condition vehicle_right_dist_leq(20) then all_change_lane(right,false) end
rule "Pass around static obstacles." trigger in_lane condition static_front_dist_leq(20) then borrow_lane end
rule "S1 rule1" trigger always condition front_vehicle_closer_than(10)
  then follow_dist(10) yield_dist(15) overtake_dist(20) dynamic_obstacle_stop_dist(10) dynamic_obstacle_decrease_ratio(1) end
rule "S1 rule2" trigger always condition is_traffic_light(red) traffic_light_distance_leq(10) then traffic_light_stop_dist(5) end
rule "Approach" trigger approaching_junction condition find_intersection then prep_dist(100) expect_speed(15) until entering_junction end
rule "Rain" trigger driving_in_rainy then decrease_ratio(50%) until !is_raining end
rule "Stop" trigger stopping then stop until launch end
rule "Launch" trigger launching_vehicle then launch end
rule "Junction speed" trigger entering_junction then max_plan_speed(30) until exiting_junction end
rule "Fast lane speed" trigger in_lane condition is_fast_lane(true) ego_speed_leq(60) then max_plan_speed(72) cruise_speed(60) end
rule "Slow traffic" trigger always condition vehicle_front_speed_leq(20) front_vehicle_closer_than(30) then cruise_speed(20) end
"""


def spells(rng: np.random.Generator, n: int, share: float, mean_ticks: float) -> np.ndarray:
    """A flag that holds in spells of ``mean_ticks`` on average, ``share`` of the time
    (a two-state Markov chain: sensed things persist, they do not flicker every tick)."""
    p_off = 1.0 / mean_ticks
    p_on = p_off * share / (1.0 - share)
    flips = rng.random(n)
    out = np.empty(n, dtype=bool)
    state = False
    for i in range(n):
        state = flips[i] >= p_off if state else flips[i] < p_on
        out[i] = state
    return out


def drive(n: int = N, seed: int = SEED) -> dict[str, np.ndarray]:
    """A synthetic drive: a junction every 600 m at ~40 km/h, lights, traffic, rain spells."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * DT_S
    speed = np.clip(40.0 + 8.0 * np.sin(t / 23.0) + rng.normal(0, 1.0, n), 0.0, None)
    x = np.cumsum(speed / 3.6 * DT_S)
    period = 600.0
    to_junction = period - np.mod(x, period)
    in_junction = to_junction > period - 25.0
    light_phase = np.mod(t, 60.0)
    color = np.where(light_phase < 30, "green", np.where(light_phase < 34, "yellow", "red")).astype(object)
    front = np.where(spells(rng, n, 0.7, 300), 5.0 + 45.0 * np.abs(np.sin(t / 17.0)), np.inf)
    return {
        "ego_speed_kmh": speed,
        "in_lane": ~in_junction,
        "in_fast_lane": np.mod(t, 400.0) < 120.0,
        "in_junction": in_junction,
        "junction_distance_m": np.where(in_junction, 0.0, to_junction),
        "traffic_light_distance_m": np.where(in_junction, np.inf, to_junction - 2.0),
        "traffic_light_color": color,
        "stop_sign_distance_m": np.full(n, np.inf),
        "front_vehicle_distance_m": front,
        "front_vehicle_speed_kmh": np.clip(speed - 10.0 + 5.0 * np.sin(t / 7.0), 0.0, None),
        "left_vehicle_distance_m": np.where(spells(rng, n, 0.2, 40), 15.0, np.inf),
        "right_vehicle_distance_m": np.where(spells(rng, n, 0.2, 40), 15.0, np.inf),
        "front_static_obstacle_distance_m": np.where(np.mod(t, 900.0) < 20.0, 18.0, np.inf),
        "junction_jammed": np.mod(t, 700.0) < 30.0,
        "ego_stopped": speed < 0.5,
        "raining": np.mod(t, 1000.0) < 300.0,
    }


def states_of(columns: dict[str, np.ndarray], n: int) -> list[SensedState]:
    names = list(columns)
    lists = {k: v.tolist() for k, v in columns.items()}
    return [SensedState(**{k: lists[k][i] for k in names}) for i in range(n)]


def best(fn, repeat: int):  # type: ignore[no-untyped-def]
    """(fastest seconds, last result) of ``repeat`` runs: the machine is shared, and the
    minimum is the figure least disturbed by other processes."""
    out, times = None, []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main() -> None:
    program = mudrive.parse(PROGRAM)
    assert len(program.rules) == 20
    columns = drive()
    times = np.arange(N) * DT_S
    n_states = 3000
    states = states_of(columns, n_states)
    commands = [() for _ in range(N)]
    for k in range(0, N, 500):
        commands[k] = ("stopping",)
        commands[k + 50] = ("launch",)

    # ---- step(): warm up (numba compiles on first call), then time a run
    t0 = time.perf_counter()
    Interpreter(program).step(states[0], 0.0)
    jit_s = time.perf_counter() - t0

    def step_run() -> int:
        interp = Interpreter(program)
        step = interp.step
        t1 = time.perf_counter()
        for k in range(n_states):
            step(states[k], times[k], commands[k])
        return time.perf_counter() - t1

    step_s = min(step_run() for _ in range(21)) / n_states
    # side by side: the plain-Python reference interpreter of the tests (docs/interpreter.md
    # written out literally), the only other implementation of these semantics
    import sys

    sys.path.insert(0, str(ROOT / "tests" / "mudrive"))
    from reference_interpreter import ReferenceInterpreter

    def reference_run() -> float:
        ref = ReferenceInterpreter(program, APOLLO_9_DEFAULTS)
        t1 = time.perf_counter()
        for k in range(n_states):
            ref.step(states[k], times[k], set(commands[k]))
        return time.perf_counter() - t1

    reference_s = min(reference_run() for _ in range(3)) / n_states

    interp = Interpreter(program)
    monitor = interp._monitor  # the engine alone: one update per tick, no Decision
    nodes = monitor.nodes
    # the values step() hands the monitor at each tick (the state read in signal order)
    values = [interp._read(states[k]) for k in range(n_states)]
    stamps = times.tolist()

    def monitor_run() -> float:
        monitor.reset()
        update = monitor.past.update_holds  # the call step() makes
        t1 = time.perf_counter()
        for k in range(n_states):
            update(stamps[k], values[k])
        return time.perf_counter() - t1

    update_s = min(monitor_run() for _ in range(21)) / n_states
    matrix = np.zeros((len(monitor.signals), N))
    evaluate_s, _ = best(lambda: monitor.evaluate(times, matrix), repeat=7)

    # ---- replay: 30,000 ticks from columns, one batch
    replay(program, columns, times, commands=commands)  # warm-up (also the per-tick command form)
    # the batch form of the commands: one flag column per command event
    command_columns = {
        name: np.array([name in c for c in commands], dtype=bool) for name in ("stopping", "launch")
    }
    prebuilt = Interpreter(program)
    replay_s, tl = best(lambda: replay(prebuilt, columns, times, commands=command_columns), repeat=7)
    from_text_s, _ = best(lambda: replay(PROGRAM, columns, times, commands=command_columns), repeat=5)
    params_s, _ = best(lambda: replay(prebuilt, columns, times, commands=command_columns).parameters, repeat=5)
    switches = len(tl.switches())
    # from SensedState objects (the conversion to columns included)
    many = states_of(columns, N)
    objects_s, _ = best(lambda: replay(prebuilt, many, times, commands=command_columns), repeat=5)

    rows = [
        ("program", f"20 rules (3 latched, 1 command-pair), {nodes} formula nodes in one monitor"),
        ("`step()` per tick (3,000 ticks, commands every 500)", f"{fmt(step_s)} (target ≤ 10 µs)"),
        ("of which the monitor's update (`stlrobust.PastMonitor.update_holds`, the values already read)", fmt(update_s)),
        ("the plain-Python reference interpreter, same ticks", f"{fmt(reference_s)} ({reference_s / step_s:.1f}x `step()`)"),
        ("replay, 30,000 ticks from columns, commands as flag columns (an `Interpreter` built beforehand)", f"{fmt(replay_s)} (target ≤ 50 ms); {switches} switches"),
        ("of which the engine's batch evaluation (`ProgramMonitor.evaluate`)", fmt(evaluate_s)),
        ("replay from the program text (parse, check, compile included)", fmt(from_text_s)),
        ("replay + every parameter column", fmt(params_s)),
        ("replay, 30,000 `SensedState` objects", fmt(objects_s)),
        ("first call (numba compile of the monitor's kernel, shared by `step()` and the replay)", fmt(jit_s)),
    ]
    body = "\n".join(
        [
            "## mudrive interpreter (`benchmarks/bench_interpreter.py`)",
            "",
            f"Machine: {machine()}; the fastest of 5-7 runs (21 for the per-tick figures: a run of 3,000 ticks lasts about 10 ms, short enough to be preempted on a loaded machine). The engine is "
            "`stlrobust.PastMonitor` (docs/past.md), one output per rule; `step()` times include "
            "reading the state and building the `Decision`.",
            "",
            "| measurement | figure |",
            "|---|---|",
            *[f"| {a} | {b} |" for a, b in rows],
        ]
    )
    print(body)
    write_section("mudrive-interpreter", body)


if __name__ == "__main__":
    main()
