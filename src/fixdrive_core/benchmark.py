"""The FixDrive benchmark: the paper's RQ1–RQ3 on one command.

``run_benchmark`` repairs every benchmark scenario (S1–S8) with one proposer through one
``Pipeline`` (one executor, one regression memo, so the normal suite runs at the defaults
once) and measures, per scenario, what the paper's table reports (the FixDrive paper, arXiv
2502.08260, its evaluation; docs/repair.md, "The benchmark"): the ADS's pass rate at the
defaults, Fix, Pass, the law's robustness before and after, the candidates tried and the seconds spent (RQ1, RQ3). It then applies every chosen
repair together to the normal suite and compares the paper's trajectory metrics with the
defaults (RQ2, "generality").
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from .config import PipelineConfig

__all__ = ["BenchmarkRow", "BenchmarkResult", "run_benchmark", "combine_programs"]


@dataclass(frozen=True)
class BenchmarkRow:
    scenario: str
    paper_id: str | None
    law: str | None
    repaired: bool
    baseline_pass_rate: float
    fix_rate: float
    pass_rate: float
    robustness_before: float
    robustness_after: float | None
    candidates_tried: int
    seconds: float
    simulator_runs: int
    program: str | None
    regressions: tuple[str, ...]
    note: str | None = None
    footprint: float | None = None  # share of normal-suite ticks the chosen repair changes (None: no repair or not checked)
    travel_time_change: float | None = None  # the normal suite's travel time change with the repair, signed share
    holdout_pass_rate: float | None = None  # Pass on the held-out seeds (None: not measured)
    scope: str | None = None  # "local" or "global" (chosen only because no local repair passed)
    nothing_to_repair: bool = False

    def to_dict(self) -> dict[str, Any]:
        return {
            "scenario": self.scenario,
            "paper_id": self.paper_id,
            "law": self.law,
            "repaired": self.repaired,
            "baseline_pass_rate": self.baseline_pass_rate,
            "fix_rate": self.fix_rate,
            "pass_rate": self.pass_rate,
            "robustness_before": _jf(self.robustness_before),
            "robustness_after": _jf(self.robustness_after),
            "candidates_tried": self.candidates_tried,
            "seconds": round(self.seconds, 2),
            "simulator_runs": self.simulator_runs,
            "program": self.program,
            "regressions": list(self.regressions),
            "note": self.note,
            "footprint": self.footprint,
            "travel_time_change": self.travel_time_change,
            "holdout_pass_rate": self.holdout_pass_rate,
            "scope": self.scope,
            "nothing_to_repair": self.nothing_to_repair,
        }


@dataclass(frozen=True)
class BenchmarkResult:
    rows: tuple[BenchmarkRow, ...]
    suite: Any  # pipeline.RegressionResult of all chosen repairs together, or None
    seconds: float
    config: dict[str, Any]
    workers: int | None

    @property
    def repaired(self) -> int:
        return sum(r.repaired for r in self.rows)

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": "fixdrive-benchmark/1",
            "repaired": self.repaired,
            "scenarios": len(self.rows),
            "seconds": round(self.seconds, 2),
            "workers": self.workers,
            "rows": [r.to_dict() for r in self.rows],
            "all_repairs_on_the_normal_suite": None if self.suite is None else self.suite.to_dict(),
            "config": self.config,
        }

    def table(self) -> str:
        """The paper's table as measured here (Markdown)."""
        head = "| S | scenario | law | baseline pass | Fix | Pass | held-out Pass | ρ before → after | footprint | travel time | tried | runs | seconds | repaired |"
        lines = [head, "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in self.rows:
            lines.append(
                f"| {r.paper_id or ''} | {r.scenario} | {r.law or '—'} | {r.baseline_pass_rate:.0%} | {r.fix_rate:.0%} | {r.pass_rate:.0%} | {_share(r.holdout_pass_rate)} | "
                f"{_show(r.robustness_before)} → {_show(r.robustness_after)} | {_share(r.footprint)} | {_share(r.travel_time_change, signed=True)} | {r.candidates_tried} | {r.simulator_runs} | {r.seconds:.1f} | "
                f"{_repaired(r)} |"
            )
        lines.append(f"\n{self.repaired} of {len(self.rows)} repaired in {self.seconds:.0f} s.")
        if self.suite is not None:
            lines += ["", f"All chosen repairs together on the normal suite ({len(self.suite.scenarios)} scenarios): "
                      + ("no regression." if self.suite.ok else "regressions: " + "; ".join(self.suite.regressions)), "",
                      "| metric | defaults | with the repairs |", "|---|---|---|"]
            for k, b in self.suite.before_metrics.items():
                lines.append(f"| {k} | {_show(b)} | {_show(self.suite.after_metrics.get(k))} |")
        return "\n".join(lines) + "\n"


def _jf(v: Any) -> Any:
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return v


def _repaired(r: BenchmarkRow) -> str:
    if r.nothing_to_repair:
        return "nothing to repair"
    if not r.repaired:
        return "no"
    return "yes (global)" if r.scope == "global" else "yes"


def _share(v: float | None, *, signed: bool = False) -> str:
    if v is None:
        return "—"
    return f"{v:+.1%}" if signed else f"{v:.1%}"


def _show(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, float):
        if math.isinf(v):
            return "∞" if v > 0 else "−∞"
        return f"{v:.3g}"
    return str(v)


def combine_programs(programs: Sequence[tuple[str, str]]) -> str:
    """One μDrive program holding every (label, program text)'s rules, each rule renamed ``label: name``."""
    import mudrive

    rules = []
    for label, text in programs:
        for rule in mudrive.parse(text).rules:
            rules.append(rule.model_copy(update={"name": f"{label}: {rule.name}"}))
    return mudrive.format(mudrive.Program(rules=tuple(rules)))


def run_benchmark(
    *,
    proposer: Any = None,
    config: PipelineConfig | None = None,
    scenarios: Sequence[str] | None = None,
    executor: Any = None,
    progress: Any = None,
    on_row: Any = None,
) -> BenchmarkResult:
    """Repair each benchmark scenario and check all repairs together on the normal suite."""
    from . import scenarios as catalog
    from .pipeline import Pipeline, regression_check

    cfg = config or PipelineConfig()
    names = list(scenarios or catalog.benchmark_names())
    t0 = time.perf_counter()
    rows: list[BenchmarkRow] = []
    chosen: list[tuple[str, str]] = []
    pipe = Pipeline(proposer=proposer, executor=executor, config=cfg, progress=progress)
    try:
        for name in names:
            scen = catalog.load(name)
            rep = pipe.run(scen)
            c = rep.chosen_result
            if c is not None:
                chosen.append((scen.paper_id or scen.name, c.candidate.text))
            row = BenchmarkRow(
                scenario=scen.name, paper_id=scen.paper_id, law=rep.law, repaired=rep.repaired,
                baseline_pass_rate=rep.baseline_pass_rate, fix_rate=rep.fix_rate, pass_rate=rep.pass_rate,
                robustness_before=rep.robustness_before, robustness_after=rep.robustness_after,
                candidates_tried=rep.tried, seconds=rep.seconds, simulator_runs=rep.runs,
                program=None if c is None else c.candidate.text, regressions=rep.regressions, note=rep.note,
                footprint=None if c is None else c.footprint, travel_time_change=None if c is None else c.travel_time_change,
                holdout_pass_rate=rep.holdout_pass_rate, scope=rep.scope, nothing_to_repair=rep.nothing_to_repair,
            )
            rows.append(row)
            if on_row is not None:
                on_row(row)
        suite = None
        if chosen and cfg.regression:
            normal = list(cfg.regression_scenarios or catalog.normal_names())
            seeds = tuple(range(cfg.first_seed, cfg.first_seed + cfg.regression_seeds))
            suite = regression_check(
                combine_programs(chosen), normal, seeds=seeds, executor=pipe.executor, memo=pipe.regression_memo, simulator=pipe.simulator
            )
    finally:
        pipe.close()
    return BenchmarkResult(tuple(rows), suite, time.perf_counter() - t0, cfg.model_dump(mode="json"), cfg.workers)
