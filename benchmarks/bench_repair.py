"""The FixDrive benchmark as a benchmark script: all eight scenarios repaired by the search proposer.

Runs exactly what ``fixdrive benchmark`` runs (the search proposer, 5 candidates per
scenario, 20 seeds each, the chosen repair checked on the whole normal suite, then all
chosen repairs together on it), times it, and writes its section of docs/benchmarks.md
and a JSON file beside it.

    python benchmarks/bench_repair.py [--workers 2] [--seeds 20] [--json out.json]

Targets (the repair loop's issue): 8 of 8 repaired, each chosen repair passing ≥ 95 % of 20
seeds, no regression on the normal suite, ≤ 10 minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import machine, write_section  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--candidates", type=int, default=5)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--no-docs", action="store_true", help="do not rewrite docs/benchmarks.md")
    args = ap.parse_args()

    from fixdrive_core.benchmark import run_benchmark
    from fixdrive_core.config import PipelineConfig

    cfg = PipelineConfig(candidates=args.candidates, seeds=args.seeds, workers=args.workers, render=False)
    t0 = time.perf_counter()
    result = run_benchmark(config=cfg, on_row=lambda r: print(f"{r.paper_id}: repaired={r.repaired} pass={r.pass_rate:.0%} {r.seconds:.0f} s", flush=True))
    wall = time.perf_counter() - t0
    table = result.table()
    print(table)
    ok = result.repaired == len(result.rows) and all(r.pass_rate >= 0.95 and not r.regressions for r in result.rows)
    ok = ok and (result.suite is None or result.suite.ok)
    verdict = "meets" if ok and wall <= 600 else "misses"
    body = (
        "## The repair loop: the FixDrive benchmark (`benchmarks/bench_repair.py`)\n\n"
        f"Machine: {machine()}, {args.workers} workers. Command: `fixdrive benchmark --workers {args.workers} --seeds {args.seeds} -n {args.candidates}` "
        f"(what this script runs). Wall time {wall:.0f} s, including the JIT compilation of the first runs.\n\n"
        + table
        + f"\nTarget: 8 of 8 repaired, each chosen repair passing ≥ 95 % of {args.seeds} seeds, no regression, ≤ 600 s on 2 cores ({verdict}).\n"
    )
    if not args.no_docs:
        write_section("bench_repair", body)
    if args.json is not None:
        args.json.write_text(json.dumps(result.to_dict(), indent=2, ensure_ascii=False) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
