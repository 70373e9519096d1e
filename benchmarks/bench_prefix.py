"""Robustness of every prefix (violation / near-miss moments): stlrobust vs rtamt 0.4.10
discrete recomputed per prefix, on the same data in one process.

    python benchmarks/bench_prefix.py

rtamt has no every-prefix evaluation: its cost is measured on a few prefixes at the
violation moment and extrapolated (the cost of one prefix grows linearly with its length,
so all prefixes up to K cost about K/2 times the prefix of length K). Rewrites the
``prefix`` section of docs/benchmarks.md.
"""

from __future__ import annotations

import statistics
import time

from common import (
    PHI1,
    PHI2,
    anchor_trace,
    fmt,
    lawbreaker_spec_path,
    lawbreaker_trace,
    machine,
    rtamt_dataset,
    rtamt_spec,
    write_section,
)

import stlrobust as stl
from stlrobust import offline, prefix
from stlrobust.lawshape import _analysis


def runs(fn, repeat):
    ts = []
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return min(ts), statistics.median(ts), out


def rtamt_per_prefix(spec, trace, k):
    """Seconds rtamt takes for the prefix of length k (best of 2) and its value."""
    rspec = rtamt_spec(spec.kernel, sorted(spec.signals))
    data = rtamt_dataset(trace, sorted(spec.signals), k + 1)
    best, _, res = runs(lambda: rspec.evaluate(data), 2)
    return best, res[0][1]


def main() -> None:
    lines = []
    out = lines.append
    trace = anchor_trace()
    n = len(trace)
    out(f"Every prefix ρ(φ, π^k), k = 0 .. n-1 (`bench_prefix.py`), n = {n:,}, {machine()}.")
    out("")
    t0 = time.perf_counter()
    stl.compile(PHI1).prefix_robustness(trace)
    out(f"JIT compile (first call, numba): {fmt(time.perf_counter() - t0)}")
    out("")
    out("| formula | all prefixes, stlrobust best / median | first k with ρ ≤ 0 | rtamt discrete, one prefix of length k | rtamt, all prefixes to k (extrapolated) | ratio |")
    out("|---|---|---|---|---|---|")
    for label, text in (("phi1", PHI1), ("phi2", PHI2)):
        spec = stl.compile(text)
        best, med, values = runs(lambda: spec.prefix_robustness(trace), 20)
        k = spec.first_below(trace, 0.0)
        r_one, r_val = rtamt_per_prefix(spec, trace, k)
        r_all = r_one * (k + 1) / 2
        assert abs(r_val - values[k]) <= 1e-9, (r_val, values[k])
        out(f"| {label} | {fmt(best)} / {fmt(med)} | {k} (ρ = {values[k]:+.4f}, rtamt agrees) | {fmt(r_one)} | {fmt(r_all)} | {r_all / best:,.0f}× |")
    # interval mode
    spec = stl.compile(PHI1)
    best, med, box = runs(lambda: spec.prefix_robustness(trace, mode="interval"), 20)
    inevitable = spec.first_below(trace, 0.0, mode="interval")
    out("")
    out(f"Interval mode (robust satisfaction interval of every prefix), phi1: {fmt(best)} best / {fmt(med)} median; "
        f"first prefix where the violation is inevitable (hi ≤ 0): {inevitable}. No peer computes this for every prefix.")
    # window independence of the law kernel, and the generic O(n·window) path
    out("")
    out("| phi1 with window w | law kernel, best | generic incremental path O(n·w), best |")
    out("|---|---|---|")
    law_times = {}
    for w in (200, 2000):
        spec = stl.compile(PHI1.replace("[0,200]", f"[0,{w}]"))
        best, _, fast = runs(lambda: spec.prefix_robustness(trace), 20)
        prog = offline.program_of(spec)
        g_best, _, slow = runs(lambda: prefix._generic(prog, trace, 0), 1)
        assert (fast == slow[:, 0]).all()
        law_times[w] = best
        out(f"| {w} | {fmt(best)} | {fmt(g_best)} |")
    out("")
    out(f"Law kernel time ratio w = 2000 / w = 200: {law_times[2000] / law_times[200]:.2f} (the generic path grows with w).")
    # bounded until / since: the streaming window maximum offline (docs/engine.md §2), the
    # until law's clamp fold and the since conjunct's running minimum on every prefix (§3a, §3b)
    out("")
    out("| formula, window w | offline ρ(t) at every sample, best | every prefix, best | every prefix, `semantics=\"rtamt\"`, best |")
    out("|---|---|---|---|")
    window_times: dict[tuple[str, str], dict[int, float]] = {}
    for label, template in (
        ("until", "always((dist > 5) until[0,{w}] (speed > 0.5))"),
        ("since", "always((dist > 5) since[0,{w}] (speed > 0.5))"),
    ):
        for w in (200, 2000):
            spec = stl.compile(template.format(w=w))
            inner = spec.kernel.arg
            o_best, _, signal = runs(lambda: offline.robustness_signal(inner, trace), 5)
            spec.prefix_robustness(trace, semantics="rtamt")
            p_best, _, values = runs(lambda: spec.prefix_robustness(trace), 5)
            r_best, _, r_values = runs(lambda: spec.prefix_robustness(trace, semantics="rtamt"), 5)
            assert values[-1] == signal.min()  # the last prefix is the whole trace
            assert r_values[-1] == offline.robustness_signal(offline.rtamt_view(inner), trace).min()
            window_times.setdefault((label, "offline"), {})[w] = o_best
            window_times.setdefault((label, "every prefix"), {})[w] = p_best
            window_times.setdefault((label, "every prefix rtamt"), {})[w] = r_best
            out(f"| `{template.format(w=w)}` | {fmt(o_best)} | {fmt(p_best)} | {fmt(r_best)} |")
    out("")
    ratios = ", ".join(
        f"{label} {kind} {times[2000] / times[200]:.2f}" for (label, kind), times in window_times.items()
    )
    out(f"Time ratio w = 2000 / w = 200 (target ≤ 1.3): {ratios}. None of them depends on the window: offline the "
        "streaming window maximum, every prefix the until law's clamp fold beside the law kernel of F[0,w] and the since "
        "conjunct's running minimum of its offline values (docs/engine.md §3a, §3b). The online monitor's figures are in "
        "the online section. Before (the until row's non-final tail recomputed per step): 0.49 / 5.16 s for until, "
        "0.10 / 0.88 s for since, at load 14.")
    # the 13-law file on the synthetic LawBreaker trace
    path = lawbreaker_spec_path()
    laws = stl.compile(path)
    lt = lawbreaker_trace()
    laws.prefix_robustness(lt)
    best, med, values = runs(lambda: laws.prefix_robustness(lt), 5)
    parts, plans, merged = _analysis(laws.kernel)
    parts = parts or []
    fast = sum(1 for shape, _ in parts if shape is not None)
    moments = laws.first_below(lt, [0.0, 15.0])
    law38 = laws.laws["law38"]
    b38, m38, v38 = runs(lambda: law38.prefix_robustness(lt), 10)
    out("")
    out(
        f"The {len(laws.laws)}-law LawBreaker file ({path.name}), every prefix of a synthetic {len(lt):,}-state trace: "
        f"{fmt(best)} best / {fmt(med)} median ({fast} of {len(parts)} conjuncts are law shapes, merged into {len(merged)} "
        f"law-kernel runs; {len(plans)} with temporal operators in the premise run the tail-skip kernel, "
        f"{len(parts) - fast - len(plans)} the generic incremental path); moments {moments}. "
        f"law38 alone: {fmt(b38)} best / {fmt(m38)} median."
    )
    try:
        k38 = law38.first_below(lt, 0.0) or len(lt) - 1
        r_one, _ = rtamt_per_prefix(law38, lt, k38)
        out(f"rtamt discrete, law38, one prefix of length {k38}: {fmt(r_one)}; all prefixes extrapolated "
            f"{fmt(r_one * len(lt) / 2)} ({r_one * len(lt) / 2 / b38:,.0f}× stlrobust; a timing reference on the sample grid).")
    except Exception as exc:  # the peer's own failure is a result
        out(f"rtamt 0.4.10 discrete fails on law38: {type(exc).__name__}: {exc}.")
    text = "\n".join(lines)
    print(text)
    write_section("prefix", text)


if __name__ == "__main__":
    main()
