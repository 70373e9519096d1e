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

        best_one = min(per_update(lambda: (mon.reset(), one_by_one()), n) for _ in range(3))
        assert np.array_equal(got, expected)
        # the sample as a tuple in the order of mon.signals (no name look-ups)
        tuples = [tuple(r[k] for k in mon.signals) for r in rows]

        def by_position():
            for i in range(n):
                got[i] = mon.update(times[i], tuples[i])

        best_tuple = min(per_update(lambda: (mon.reset(), by_position()), n) for _ in range(3))
        assert np.array_equal(got, expected)
        positional.append(f"{label} {fmt(best_tuple)}")
        best_many = min(per_update(lambda: (mon.reset(), mon.update_many(trace.time, cols)), n) for _ in range(5))
        # rtamt: the body only (it cannot pastify the unbounded always)
        rspec = rtamt_spec(spec.kernel.arg, names, online=True)
        m = 3000
        rrows = [[(rtamt_name(k), rows[i][k]) for k in names] for i in range(m)]
        r_per = per_update(lambda: [rspec.update(i, rrows[i]) for i in range(m)], m)
        cells = [label, fmt(best_one), fmt(best_many), fmt(r_per), f"{r_per / best_one:,.0f}×"]
        if sentil is not None:
            smon = sentil.OnlineMonitor(sentil.parse(s_text))
            s_per = per_update(lambda: [smon.update(times[i], rows[i]) for i in range(n)], n)
            cells += [fmt(s_per) + " (an interval, not the prefix value)", f"{s_per / best_one:.2f}×"]
        else:
            cells += ["not installed", "—"]
        out("| " + " | ".join(cells) + " |")
    out("")
    out("update(t, values) with the sample as a tuple in the order of `monitor.signals`: " + ", ".join(positional) + " per call.")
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
