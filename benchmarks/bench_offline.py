"""Offline robustness of a whole trace: stlrobust vs rtamt 0.4.10 discrete (and sentil when
it is installed), side by side in one process on the same data.

    python benchmarks/bench_offline.py [--quick]

Prints each figure with its ratio to the peers and rewrites the ``offline`` section of
docs/benchmarks.md. Times are the best (min) and median of several runs: the machine is
shared, and the best run is the least disturbed one.
"""

from __future__ import annotations

import statistics
import sys
import time

from common import (
    PHI1,
    PHI2,
    anchor_trace,
    fmt,
    lawbreaker_spec_path,
    lawbreaker_trace,
    machine,
    optional,
    rtamt_dataset,
    rtamt_spec,
    write_section,
)

import stlrobust as stl

QUICK = "--quick" in sys.argv


def runs(fn, repeat):
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return min(ts), statistics.median(ts), out


def main() -> None:
    lines = []
    out = lines.append
    trace = anchor_trace()
    n = len(trace)
    out(f"Offline ρ of a whole trace (`bench_offline.py`), n = {n:,} samples, {machine()}.")
    out("")
    t0 = time.perf_counter()
    stl.compile(PHI1).robustness(trace)
    compile_s = time.perf_counter() - t0
    out(f"JIT compile (first call, numba, once per process): {fmt(compile_s)}")
    out("")
    out("| formula | stlrobust best / median | ρ | rtamt 0.4.10 discrete | ratio | sentil 0.3.1 | ratio |")
    out("|---|---|---|---|---|---|---|")
    sentil = optional("sentil")
    for label, text, s_text in (
        ("phi1", PHI1, "G((dist > 5) | F[0,200](speed > 0.5))"),
        ("phi2", PHI2, "G((light == 1) -> F[0,300](speed < 0.5))"),
    ):
        spec = stl.compile(text)
        best, med, rho = runs(lambda: spec.robustness(trace), 30)
        rspec = rtamt_spec(spec.kernel, sorted(spec.signals))
        data = rtamt_dataset(trace, sorted(spec.signals))
        r_best, _, r_out = runs(lambda: rspec.evaluate(data), 1 if QUICK else 3)
        r_rho = r_out[0][1]
        cells = [label, f"{fmt(best)} / {fmt(med)}", f"{rho:+.4f}", f"{fmt(r_best)} (ρ = {r_rho:+.4f})", f"{r_best / best:,.0f}×"]
        if sentil is not None:
            sf = sentil.parse(s_text)
            mon = sentil.Monitor(sf, sentil.Config(time=sentil.TimeMode.Discrete))
            st_trace = sentil.Trace(trace.time.tolist(), {k: trace[k].tolist() for k in sorted(spec.signals)})
            s_best, _, s_rho = runs(lambda: mon.robustness(st_trace), 10)
            cells += [f"{fmt(s_best)} (ρ = {s_rho:+.4f})", f"{s_best / best:.1f}×"]
        else:
            cells += ["not installed", "—"]
        out("| " + " | ".join(cells) + " |")
    # the 13-law LawBreaker file on a synthetic 30,000-state trace
    path = lawbreaker_spec_path()
    laws = stl.compile(path)
    lt = lawbreaker_trace()
    laws.robustness(lt)
    best, med, rho = runs(lambda: laws.robustness(lt), 10)
    try:
        rspec = rtamt_spec(laws.kernel, sorted(laws.signals))
        data = rtamt_dataset(lt, sorted(laws.signals))
        r_best, _, _ = runs(lambda: rspec.evaluate(data), 1)
        peer = f"rtamt discrete {fmt(r_best)} on the sample grid (a timing reference only: its bounds count samples), {r_best / best:,.0f}×"
    except Exception as exc:  # rtamt is the peer under test: report its failure
        peer = f"rtamt 0.4.10 discrete fails on this file: {type(exc).__name__}: {exc} (law47's F[-1,2])"
    out("")
    out(
        f"The {len(laws.laws)}-law LawBreaker file ({path.name}) on a synthetic {len(lt):,}-state trace: "
        f"stlrobust {fmt(best)} best / {fmt(med)} median (ρ = {rho:+.4f}); {peer}."
    )
    text = "\n".join(lines)
    print(text)
    write_section("offline", text)


if __name__ == "__main__":
    main()
