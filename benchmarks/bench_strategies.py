"""Generation rate of the spec-guided strategies (``stlrobust.strategies``), examples per second.

Inputs: the laws of the shipped scenarios (``src/fixdrive_core/scenarios/data``) and, when
the reference data sits beside the repository, LawBreaker's law47 and law51 (the laws with
a window reaching back and windows in the premise) from ``input-test.txt``. For each law
and strategy, one Hypothesis run of 200 examples (generation only: no shrinking, no
database, the default health checks) with a test body that does nothing: the rate a
user's property test pays for its inputs. CPU time (``time.process_time``), best of 2.

For comparison, the share of random traces (``strategies.traces`` over the law's signals,
the filtering the strategies replace) that have the sign asked for.

    python benchmarks/bench_strategies.py
"""

from __future__ import annotations

import json
import time

from common import ROOT, machine, write_section
from hypothesis import Phase, given, settings

import stlrobust as stl
from stlrobust import strategies as sts

EXAMPLES, REPEAT = 200, 2
STRATEGIES = {
    "satisfying": (sts.satisfying_traces, lambda rho: rho > 0),
    "violating": (sts.violating_traces, lambda rho: rho <= 0),
    "boundary": (sts.boundary_traces, lambda rho: rho == 0),
}


def laws() -> list[tuple[str, stl.Spec]]:
    out: dict[str, tuple[str, stl.Spec]] = {}
    for path in sorted((ROOT / "src" / "fixdrive_core" / "scenarios" / "data").glob("*.json")):
        spec = stl.compile(json.loads(path.read_text(encoding="utf-8"))["spec"])
        for name, law in spec.laws.items():
            out.setdefault(str(law.kernel), (name, law))
    reference = ROOT.parent / "shared" / "reference" / "lawbreaker" / "input-test.txt"
    if reference.is_file():
        spec = stl.compile(reference)
        for name in ("law47", "law51"):
            out.setdefault(str(spec.laws[name].kernel), (f"{name} (LawBreaker)", spec.laws[name]))
    return list(out.values())


def run(strategy, examples: int) -> tuple[float, int, float]:
    """(CPU seconds, examples, mean samples per trace) of one generation-only run."""
    sizes: list[int] = []

    @settings(max_examples=examples, phases=(Phase.generate,), database=None, deadline=None, suppress_health_check=())
    @given(strategy)
    def body(trace: stl.Trace) -> None:
        sizes.append(len(trace))

    t0 = time.process_time()
    body()
    return time.process_time() - t0, len(sizes), sum(sizes) / max(len(sizes), 1)


def filtered_share(spec: stl.Spec, promised, examples: int = 200) -> float:
    """The share of plain random traces (no filter) that have the sign asked for."""
    kept: list[bool] = []

    @settings(max_examples=examples, phases=(Phase.generate,), database=None, deadline=None)
    @given(sts.traces(sorted(spec.signals)))
    def body(trace: stl.Trace) -> None:
        kept.append(bool(promised(spec.robustness(trace))))

    body()
    return sum(kept) / len(kept)


def main() -> None:
    rows = []
    stl.compile("always (x > 0)").robustness(stl.Trace([0.0], {"x": [1.0]}))  # compile the kernels first
    for name, law in laws():
        for label, (make, promised) in STRATEGIES.items():
            best = None
            for _ in range(REPEAT):
                cpu, count, size = run(make(law), EXAMPLES)
                if best is None or cpu < best[0]:
                    best = (cpu, count, size)
            cpu, count, size = best
            rows.append((name, label, count / cpu, size, filtered_share(law, promised)))
    total = sum(r[2] for r in rows) / len(rows)
    body = [
        "## Property-based testing: spec-guided strategies (`benchmarks/bench_strategies.py`)",
        "",
        f"Examples per CPU second (`time.process_time`, best of {REPEAT} runs of {EXAMPLES} examples,",
        "generation only, default health checks, an empty test body); " + machine() + ".",
        "\"random kept\": the share of plain random traces (`strategies.traces`) with the sign asked for,",
        "what the filtering these strategies replace had to live on.",
        "",
        "| law | strategy | examples / s | samples per trace | random kept |",
        "|---|---|---|---|---|",
    ]
    for name, label, rate, size, share in rows:
        body.append(f"| {name} | {label} | {rate:.0f} | {size:.1f} | {share:.0%} |")
    body += ["", f"Mean over the rows: {total:.0f} examples per second."]
    text = "\n".join(body)
    print(text)
    write_section("bench_strategies", text)


if __name__ == "__main__":
    main()
