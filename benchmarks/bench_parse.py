"""Front-end speed: parse + check (+ normalise) of a LawBreaker law file, after warm-up.

Inputs: the law part of LawBreaker's 13-law spec file (from ``Trace trace = EXE(...)`` to the
end, ~70 lines) and the whole file with its scenario (when the reference data sits beside
the repository), and the shipped ``traffic_laws.txt``. Target: < 20 ms for the law file.

Peer, in the same process on the same laws: rtamt 0.4.10 parsing LawBreaker's translation
of the 13 laws (``StlDenseTimeSpecification.parse``, one spec per law, as LawBreaker's
monitor does), when rtamt is installed.

    python benchmarks/bench_parse.py
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from typing import Any

from common import ROOT, fmt, machine, write_section

import stlrobust as stl
from stlrobust.parser import parse_document
from stlrobust.dialects.lawbreaker.printer import to_lawbreaker_rtamt

WARMUP, RUNS = 20, 200


def median_time(fn: Callable[[], Any], runs: int = RUNS) -> float:
    """Median CPU time of one call (``time.process_time``): on a machine whose cores are
    shared, wall time mostly measures the neighbours."""
    for _ in range(WARMUP):
        fn()
    times = []
    for _ in range(runs):
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
    return statistics.median(times)


def inputs() -> list[tuple[str, str]]:
    out = []
    reference = ROOT.parent / "shared" / "reference" / "lawbreaker" / "input-test.txt"
    if reference.is_file():
        text = reference.read_text(encoding="utf-8")
        laws = text[text.index("Trace trace") :]
        out.append(("LawBreaker input-test.txt, law part", laws))
        out.append(("LawBreaker input-test.txt, whole file with scenario", text))
    example = ROOT / "src" / "stlrobust" / "examples" / "traffic_laws.txt"
    out.append(("traffic_laws.txt (shipped example)", example.read_text(encoding="utf-8")))
    return out


def rtamt_parse_time(spec: stl.Spec) -> float | None:
    try:
        import rtamt
    except ImportError:
        return None
    names = {n: i.monitor_name for n, i in stl.LAWBREAKER_SIGNALS.items()}
    forms = [to_lawbreaker_rtamt(law.formula, names) for law in spec.laws.values()]

    def run() -> None:
        for form in forms:
            s = rtamt.StlDenseTimeSpecification()
            for name in names.values():
                s.declare_var(name, "float")
            s.spec = form
            s.parse()

    return median_time(run, runs=20)


def main() -> None:
    rows = []
    rtamt_row = None
    stl.compile("x > 1")  # build both grammars once (the lazy, cached Lark parsers)
    stl.compile("trace |= x;", signals={"x": "bool"})
    for label, text in inputs():
        lines = text.count("\n") + 1
        t_parse = median_time(lambda: parse_document(text, dialect="lawbreaker"))
        t_compile = median_time(lambda: stl.compile(text, dialect="lawbreaker"))
        rows.append((label, lines, t_parse, t_compile))
        if rtamt_row is None and "law part" in label:
            rt = rtamt_parse_time(stl.compile(text))
            if rt is not None:
                rtamt_row = (rt, t_compile)
    body = [
        "## Front end: parse + check a LawBreaker law file (`benchmarks/bench_parse.py`)",
        "",
        f"Median CPU time (`time.process_time`) of {RUNS} runs after {WARMUP} warm-up runs; {machine()}.",
        "`compile` = parse + check + normalise + one `Spec` per law. Target: < 20 ms for the ~60-line law file.",
        "",
        "| input | lines | parse | compile (parse + check) |",
        "|---|---|---|---|",
    ]
    for label, lines, t_parse, t_compile in rows:
        body.append(f"| {label} | {lines} | {fmt(t_parse)} | {fmt(t_compile)} |")
    if rtamt_row is not None:
        rt, ours = rtamt_row
        body += [
            "",
            f"Peer: rtamt 0.4.10 parsing LawBreaker's rtamt translation of the same 13 laws takes {fmt(rt)}",
            f"(median of 20); stlrobust's compile of the law part is {rt / ours:.1f}x faster.",
        ]
    text = "\n".join(body)
    print(text)
    write_section("bench_parse", text)


if __name__ == "__main__":
    main()
