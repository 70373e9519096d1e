"""Online monitoring, one sample per update: stlrobust vs rtamt 0.4.10's online monitor
and sentil's (when installed), on the same data in one process.

    python benchmarks/bench_online.py

rtamt refuses phi1 and phi2 as written ("Cannot pastify an unbounded always"); it is timed
on their bodies (its output is then delayed by the window), which is the closest it gets.
Rewrites the ``online`` section of docs/benchmarks.md.
"""

from __future__ import annotations

import time

from common import PHI1, PHI2, anchor_trace, fmt, lawbreaker_spec_path, lawbreaker_trace, machine, optional, rtamt_name, rtamt_spec, write_section

import numpy as np

import stlrobust as stl


def per_update(fn, count):
    t0 = time.perf_counter()
    fn()
    return (time.perf_counter() - t0) / count


def floor_entry(nsig: int):
    """The floor of a call from Python into compiled code with update()'s arguments: the
    entry point of a numba function that does nothing, compiled for the same types and
    options as the monitor's step (two C arrays, a float, a tuple of nsig floats; the GIL
    kept) and called the same way (``Dispatcher.compile`` returns the entry point: no
    dispatch by argument types)."""
    import numba
    from numba import types

    @numba.njit(_nrt=False)
    def noop(I, F, t, vals):
        return F[0]

    sig = (types.Array(types.int64, 1, "C"), types.Array(types.float64, 1, "C"), types.float64,
           types.UniTuple(types.float64, nsig))
    return noop.compile(sig)


def main() -> None:
    lines = []
    out = lines.append
    trace = anchor_trace()
    n = len(trace)
    out(f"Online prefix robustness (`bench_online.py`), n = {n:,} updates, {machine()}.")
    out("")
    t0 = time.perf_counter()
    stl.compile(PHI1).monitor().update_many(trace.time[:10], {k: trace[k][:10] for k in trace.names})
    out(f"JIT compile (first monitor, numba): {fmt(time.perf_counter() - t0)}")
    t0 = time.perf_counter()
    stl.compile(PHI1).monitor().update(0.0, {k: float(trace[k][0]) for k in trace.names})
    out(f"First update() of the process (the step and the evaluator's C callback): {fmt(time.perf_counter() - t0)}; "
        "each further sample length compiles its step in about 0.1 s.")
    out("")
    out("| formula | update() per call | update_many per sample | rtamt online per update (body only) | ratio | sentil per update | ratio |")
    out("|---|---|---|---|---|---|---|")
    sentil = optional("sentil")
    positional: list[str] = []
    floors: list[str] = []
    verdicts: list[str] = []
    for label, text, s_text in (
        ("phi1", PHI1, "G((dist > 5) | F[0,200](speed > 0.5))"),
        ("phi2", PHI2, "G((light == 1) -> F[0,300](speed < 0.5))"),
    ):
        spec = stl.compile(text)
        names = sorted(spec.signals)
        cols = {k: trace[k] for k in names}
        rows = [{k: float(cols[k][i]) for k in names} for i in range(n)]
        times = trace.time.tolist()
        expected = spec.prefix_robustness(trace)
        mon = spec.monitor()
        got = np.empty(n)

        def one_by_one():
            for i in range(n):
                got[i] = mon.update(times[i], rows[i])

        # best of 9: a run lasts ~30 ms, short enough to be preempted on a loaded machine
        best_one = min(per_update(lambda: (mon.reset(), one_by_one()), n) for _ in range(9))
        assert np.array_equal(got, expected)
        # the sample as a tuple in the order of mon.signals (no name look-ups)
        tuples = [tuple(r[k] for k in mon.signals) for r in rows]

        def by_position():
            for i in range(n):
                got[i] = mon.update(times[i], tuples[i])

        best_tuple = min(per_update(lambda: (mon.reset(), by_position()), n) for _ in range(9))
        assert np.array_equal(got, expected)
        positional.append(f"{label} {fmt(best_tuple)}")
        # the floor and the compiled step alone, side by side with update() (tuples)
        noop = floor_entry(len(mon.signals))
        I, F = mon._I, mon._F

        # every loop stores its result as by_position does (a numpy store is ~50 ns of each)
        def bare_calls():
            for i in range(n):
                got[i] = noop(I, F, times[i], tuples[i])

        def step_only():
            step, I2, F2 = mon._step, mon._I, mon._F
            for i in range(n):
                got[i] = step(I2, F2, times[i], tuples[i])

        def empty_loop():
            for i in range(n):
                got[i] = times[i]
                tuples[i]

        best = {"floor": 1.0, "step": 1.0, "update": 1.0, "loop": 1.0}
        for _ in range(9):
            best["floor"] = min(best["floor"], per_update(bare_calls, n))
            best["step"] = min(best["step"], per_update(lambda: (mon.reset(), step_only()), n))
            best["update"] = min(best["update"], per_update(lambda: (mon.reset(), by_position()), n))
            best["loop"] = min(best["loop"], per_update(empty_loop, n))
        imon = spec.monitor(mode="interval")
        irows = [tuple(r) for r in tuples]
        imon.update(times[0], irows[0])
        best_interval = min(per_update(lambda: (imon.reset(), [imon.update(times[i], irows[i]) for i in range(n)]), n)
                            for _ in range(3))
        floors.append(
            f"| {label} | {fmt(best['loop'])} | {fmt(best['floor'])} | {fmt(best['step'])} | {fmt(best['update'])} | "
            f"{fmt(best['update'] - best['floor'])} | {fmt(best_interval)} |")
        parts = best
        best_many = min(per_update(lambda: (mon.reset(), mon.update_many(trace.time, cols)), n) for _ in range(5))
        # rtamt: the body only (it cannot pastify the unbounded always)
        rspec = rtamt_spec(spec.kernel.arg, names, online=True)
        m = 3000
        rrows = [[(rtamt_name(k), rows[i][k]) for k in names] for i in range(m)]
        r_per = per_update(lambda: [rspec.update(i, rrows[i]) for i in range(m)], m)
        cells = [label, fmt(best_one), fmt(best_many), fmt(r_per), f"{r_per / best_one:,.0f}×"]
        if sentil is not None:
            def sentil_run():
                smon = sentil.OnlineMonitor(sentil.parse(s_text))
                for i in range(n):
                    smon.update(times[i], rows[i])

            s_per = min(per_update(sentil_run, n) for _ in range(9))
            cells += [fmt(s_per) + " (an interval, not the prefix value)", f"{s_per / best_one:.2f}×"]
            verdicts.append(
                f"{label}: 1.5× faster than sentil is {fmt(s_per / 1.5)} per update; the floor alone is "
                f"{fmt(parts['floor'])}, the compiled step {fmt(parts['step'])}, update() {fmt(parts['update'])} "
                f"({s_per / parts['update']:.2f}× sentil's speed)")
        else:
            cells += ["not installed", "—"]
        out("| " + " | ".join(cells) + " |")
    out("")
    out("update(t, values) with the sample as a tuple in the order of `monitor.signals`: " + ", ".join(positional) + " per call.")
    out("")
    out("Where an update's time goes (tuples, best of 9, side by side in this process; every loop stores each result "
        "into a numpy array): the Python loop alone; the "
        "floor, a call from Python into a compiled function that does nothing, with update()'s arguments (two arrays, "
        "the time, the tuple) through its entry point as update() calls its step; the compiled step alone (store, check, "
        "evaluate); update() itself; and update() of the interval mode, the robust satisfaction interval of the prefix, "
        "which is what sentil's update answers (its `Robustness(lower, upper)`, value NaN until resolved).")
    out("")
    out("| formula | loop | floor: empty compiled call | compiled step | update() | update() above the floor | update(), interval mode |")
    out("|---|---|---|---|---|---|---|")
    for row in floors:
        out(row)
    if verdicts:
        out("")
        out("Target: update() at least 1.5× faster than sentil's update: not met. " + "; ".join(verdicts) + ". "
            "update() computes the exact truncated prefix robustness of eq. 18 (the fused law rows of docs/engine.md §3); "
            "sentil answers the interval in which the final robustness lies (the interval-mode column is our equivalent). "
            "Of update()'s time above the floor, the Python layer (sample checks, the tuple, the NaN test) is the difference "
            "between the update() and compiled-step columns, the rest is the compiled step: a fixed part per call (storing "
            "and checking the sample, the evaluator's C callback, the per-row loops; docs/engine.md §4-5) and the formula's "
            "own work, which update_many shows per sample.")
    # bounded until / since / once / historically online: window-independent (docs/engine.md §3a, §4)
    out("")
    out("| formula, window w | update() per call | update_many per sample |")
    out("|---|---|---|")
    window: dict[str, dict[int, tuple[float, float]]] = {}
    for label, template in (
        ("until", "always((dist > 5) until[0,{w}] (speed > 0.5))"),
        ("since", "always((dist > 5) since[0,{w}] (speed > 0.5))"),
        ("once", "always((dist > 5) or once[0,{w}] (speed > 0.5))"),
        ("historically", "always((dist > 5) or historically[0,{w}] (speed > 0.5))"),
    ):
        for w in (200, 2000):
            spec = stl.compile(template.format(w=w))
            expected = spec.prefix_robustness(trace)
            mon = spec.monitor()
            cols = {k: trace[k] for k in mon.signals}
            tuples = list(zip(*(cols[k].tolist() for k in mon.signals)))
            times = trace.time.tolist()
            got = np.empty(n)

            def stream():
                for i in range(n):
                    got[i] = mon.update(times[i], tuples[i])

            mon.update(times[0], tuples[0])
            one = min(per_update(lambda: (mon.reset(), stream()), n) for _ in range(5))
            assert np.array_equal(got, expected)
            many = min(per_update(lambda: (mon.reset(), mon.update_many(trace.time, cols)), n) for _ in range(5))
            window.setdefault(label, {})[w] = (one, many)
            out(f"| `{template.format(w=w)}` | {fmt(one)} | {fmt(many)} |")
    out("")
    out("Online time ratio w = 2000 / w = 200 (target ≤ 1.3): " + ", ".join(
        f"{label} update() {v[2000][0] / v[200][0]:.2f}, update_many {v[2000][1] / v[200][1]:.2f}" for label, v in window.items()
    ) + ". The until law is one fused row (the law kernel of F[0,w] and the clamp fold); the since, once and "
        "historically rows resume their windows from the previous step (the once / historically row a monotone deque, "
        "docs/engine.md §2).")
    laws = stl.compile(lawbreaker_spec_path())
    lt = lawbreaker_trace()
    names = sorted(laws.signals)
    cols = {k: lt[k] for k in names}
    mon = laws.monitor()
    mon.update_many(lt.time[:10], {k: v[:10] for k, v in cols.items()})
    best_many = min(per_update(lambda: (mon.reset(), mon.update_many(lt.time, cols)), len(lt)) for _ in range(3))
    rows = [{k: float(cols[k][i]) for k in names} for i in range(2000)]
    times = lt.time[:2000].tolist()
    mon.reset()
    mon.update(times[0], rows[0])  # compiles update()'s step for this sample length
    one = min(per_update(lambda: (mon.reset(), [mon.update(times[i], rows[i]) for i in range(2000)]), 2000) for _ in range(3))
    out("")
    out(f"The {len(laws.laws)}-law LawBreaker file online: update() {fmt(one)} per call, update_many {fmt(best_many)} per sample "
        f"({len(names)} signals per sample).")
    text = "\n".join(lines)
    print(text)
    write_section("online", text)


if __name__ == "__main__":
    main()
