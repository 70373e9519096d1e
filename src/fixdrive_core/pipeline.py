"""The FixDrive repair loop, the whole story in one readable function: ``Pipeline.run``.

baseline runs → the violating record → localise (violation and near-miss moments) → draw
the two moments → propose repairs (search or LLM) → verify every candidate on every seed
(in parallel, through the executor) → choose the most frequently successful → check the
regression suite (no new violation or accident, finish rate not lower) → report.

The FixDrive paper (arXiv 2502.08260) is the method; ``docs/repair.md`` this loop. With the LLM
proposer a second round sends the verification results back as feedback when no
candidate passes every seed (``PipelineConfig.feedback_rounds``).

The pipeline runs candidates through a ``fixdrive_core.verify.Verifier``: any executor with
``map(fn, items)`` (a local process pool by default, one worker per core asked for) runs
the replays, and a memo makes every (program, seed) one simulator run.
"""

from __future__ import annotations

import io
import json
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import stlrobust
from mudrive.parameters import APOLLO_9_DEFAULTS
from stlrobust.jsonnum import json_number

from . import scenarios
from .config import PipelineConfig
from .errors import FixdriveError, FixdriveInputError, PipelineError, ProposalError
from .localise import check_laws, localise_record
from .protocols import Proposals, RepairCandidate, RepairRequest
from .records.io import read_record
from .render import render_moment
from .report import CandidateResult, RepairReport, Step
from .scenarios.catalog import ScenarioError, check_buildable, parse_scenario
from .scene import Record
from .sim import LocalExecutor
from .sim.metrics import Metrics, suite_metrics
from .sim.simulator import simulator_named
from .timeline import record_seed, robustness_timelines
from .verify import RunVerdict, Summary, Task, Verifier, judge_against_defaults, run_task, run_tasks

__all__ = ["Pipeline", "Progress", "resolve_target", "regression_check", "RegressionResult"]

# Progress callback: (step, advance, total) — a step starts with advance 0, then advances.
Progress = Callable[[str, int, int], None]


def _quiet(step: str, advance: int, total: int) -> None:
    return None


@dataclass(frozen=True)
class _Target:
    scenario: Any  # Scenario to replay
    record: Any | None  # a record given by the user (else the first failing baseline run)
    spec: str
    source: str
    spec_name: str = "<spec>"  # the spec file's name (or the scenario's), for its diagnostics


# a spec given as text is a formula; one that reads as a file name (no blank, a file suffix)
# is a file, and a missing one an error, never a formula over a signal called "nope.txt"
_SPEC_FILE = re.compile(r"[^\s()&|<>=!~]+\.(txt|stl|spec|lb)")


def resolve_target(target: Any, spec: str | Path | None = None) -> _Target:
    """A scenario (object, shipped name, JSON file) or a record (object or file) to repair.

    A record is repaired by replaying the scenario it was recorded in: the one it carries
    (a record of a user's scenario file, attribute ``scenario_json``) or the shipped one it
    names (``meta.scenario``); a record of neither cannot be verified. ``spec`` is a spec file
    (a ``Path``, or a ``str`` naming an existing file or ending in a spec suffix) or the spec's
    text; it is compiled here, so a bad spec is reported before any run, under its own file name.
    """
    record = None
    scen = None
    source = str(target)
    if isinstance(target, Record):
        record = target
    elif isinstance(target, (str, Path)):
        text = str(target)
        path = Path(text)
        if path.is_file() and not _is_scenario_file(path):
            record = read_record(path)
        else:
            scen = scenarios.load(text)
    else:
        scen = target
        source = getattr(target, "name", source)
    if record is not None:
        # a record is repaired by replaying its scenario: a record of another program
        # (LawBreaker's "scenario0", an Apollo drive) names none the simulator has
        name = record.meta.scenario
        embedded = dict(record.meta.attributes).get("scenario_json")
        if isinstance(embedded, str):
            # a record of a user's scenario file carries that scenario (sim.simulator._with_scenario)
            where = f"{source}: meta.attributes.scenario_json"
            try:
                data = json.loads(embedded)
            except json.JSONDecodeError as exc:
                raise ScenarioError(f"not JSON: {exc.msg}", source=where) from None
            scen = check_buildable(parse_scenario(data, where), where)
        else:
            try:
                scen = scenarios.load(name) if name else None
            except FixdriveInputError:
                scen = None
        if scen is None:
            raise PipelineError(
                f"{source}: this {record.meta.source} record "
                + (f"names the scenario {name!r}, which the built-in simulator does not have" if name else "names no scenario")
                + ", so a repair cannot be replayed and verified",
                stage="baseline",
                hint="repair a shipped scenario (`fixdrive scenarios`), a scenario JSON file or a record of "
                "`fixdrive simulate -o`; `fixdrive localise|render|prompt|propose RECORD --spec SPEC` take any record",
            )
    if spec is None:
        spec_text, spec_name = scen.spec, f"{scen.name}.spec"
    elif isinstance(spec, Path) or Path(spec).is_file() or _SPEC_FILE.fullmatch(spec.strip()):
        spec_path = Path(spec)
        if not spec_path.is_file():
            raise FixdriveInputError(f"--spec {spec}: " + ("not a file" if spec_path.exists() else "no such file"))
        try:
            spec_text = spec_path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise FixdriveInputError(f"--spec {spec}: cannot read it: {getattr(exc, 'strerror', None) or exc}") from None
        spec_name = str(spec_path)
    else:
        spec_text, spec_name = str(spec), "<spec>"
    stlrobust.compile(spec_text, source_name=spec_name)  # its errors carry the file, line and column
    return _Target(scen, record, spec_text, source, spec_name)


def _is_scenario_file(path: Path) -> bool:
    """A JSON object with top-level ``layout`` and ``ego`` keys, wherever they come in the file
    (a LawBreaker JSON record has neither at the top level)."""
    if path.suffix != ".json":
        return False
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return False
    return isinstance(data, dict) and "layout" in data and "ego" in data


# ------------------------------------------------------------------ regression

# Stop time (docs/repair.md, "Judging a repair"): a normal run that stands still more than
# twice as long as at the defaults, plus 5 s (a red light caught instead of a green one),
# or a suite that stands still half as long again in total, regresses. A repair that stops
# far before every red light multiplies the stop time without breaking a law.
STOP_TIME_FACTOR = 2.0
STOP_TIME_SLACK_S = 5.0
SUITE_STOP_TIME_FACTOR = 1.5


@dataclass(frozen=True)
class RegressionResult:
    """The normal suite at the defaults and with one program: per-run verdicts, suite metrics, regressions."""

    program: str
    scenarios: tuple[str, ...]
    before: tuple[RunVerdict, ...]
    after: tuple[RunVerdict, ...]
    regressions: tuple[str, ...]
    before_metrics: dict[str, Any] = field(default_factory=dict)
    after_metrics: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return not self.regressions

    @property
    def footprint(self) -> float:
        """The share of the normal suite's planned ticks (with the program) at which its
        decision differs from the defaults' (any parameter or manoeuvre request)."""
        planned = sum(int(v.metrics.get("planned_ticks", 0)) for v in self.after if v.metrics)
        return sum(int(v.metrics.get("decision_ticks", 0)) for v in self.after if v.metrics) / planned if planned else 0.0

    @property
    def travel_time_change(self) -> float:
        """The normal suite's total travel time with the program over that at the defaults, less 1 (signed share)."""
        return _change(self.before, self.after, "duration_s")

    @property
    def avg_speed_change(self) -> float:
        """The normal suite's mean average speed with the program over that at the defaults, less 1 (signed share)."""
        return _change(self.before, self.after, "avg_speed_mps")

    def to_dict(self) -> dict[str, Any]:
        return {
            "program": self.program,
            "scenarios": list(self.scenarios),
            "runs": len(self.after),
            "ok": self.ok,
            "footprint": round(self.footprint, 6),
            "travel_time_change": round(self.travel_time_change, 6),
            "avg_speed_change": round(self.avg_speed_change, 6),
            "regressions": list(self.regressions),
            "before": self.before_metrics,
            "after": self.after_metrics,
            "violations_before": sum(bool(v.violated) for v in self.before),
            "violations_after": sum(bool(v.violated) for v in self.after),
        }


def _change(before: Sequence[RunVerdict], after: Sequence[RunVerdict], key: str) -> float:
    """Σ after / Σ before − 1 of one per-run metric over the pairs both runs measured (equal
    counts, so for a per-run average it is the change of the mean; runs that failed to run
    are regressions of their own and left out of the ratio)."""
    pairs = [(b.metrics[key], a.metrics[key]) for b, a in zip(before, after) if b.metrics and a.metrics and key in b.metrics and key in a.metrics]
    total_b = sum(float(b) for b, _ in pairs)
    total_a = sum(float(a) for _, a in pairs)
    return total_a / total_b - 1.0 if total_b > 0 else 0.0


def _suite_metrics(verdicts: Sequence[RunVerdict]) -> dict[str, Any]:
    items = [Metrics(**v.metrics) for v in verdicts if v.metrics]
    out = suite_metrics(items).to_dict()
    return {k: json_number(v) if isinstance(v, float) else v for k, v in out.items()}


def regression_check(
    program: str,
    names: Sequence[str],
    *,
    seeds: Sequence[int],
    executor: Any = None,
    memo: dict[tuple[str, str | None, int], RunVerdict] | None = None,
    on_done: Callable[[], None] | None = None,
    simulator: Any = None,
) -> RegressionResult:
    """Run the normal scenarios ``names`` on ``seeds`` at the defaults and with ``program``.

    A regression is a run that gains a violation of its scenario's spec or a collision, or
    a suite finish rate that drops; and, comparing each run with the defaults' run on the
    same scenario and seed (``verify.judge_against_defaults``), a run that stands in a
    junction or brakes harder, a run whose stop time more than doubles (plus
    ``STOP_TIME_SLACK_S``), or a suite whose total stop time grows by more than half.
    ``memo`` (keyed by scenario, program, seed) lets the defaults be run once for many programs.
    """
    memo = {} if memo is None else memo
    scen = {n: scenarios.load(n) for n in names}
    keys = [(n, p, s) for p in (None, program) for n in names for s in seeds]
    todo = [k for k in keys if k not in memo]
    # a normal scenario passes or fails on its own spec; "stuck" is judged by finish_journey there
    tasks = [Task(scen[n], s, p, scen[n].spec, None, True, False, simulator=simulator) for n, p, s in todo]
    for key, verdict in zip(todo, run_tasks(executor, tasks, on_done=on_done)):
        memo[key] = verdict
    before = tuple(memo[(n, None, s)] for n in names for s in seeds)
    after = tuple(memo[(n, program, s)] for n in names for s in seeds)
    regressions: list[str] = []
    for (n, s), b, a in zip([(n, s) for n in names for s in seeds], before, after):
        new = sorted(set(a.violated) - set(b.violated))
        if new:
            regressions.append(f"{n} seed {s}: now violates {', '.join(new)}")
        if a.outcome == "collision" and b.outcome != "collision":
            regressions.append(f"{n} seed {s}: now collides")
        if a.error and not b.error:
            regressions.append(f"{n} seed {s}: the run failed ({a.error})")
        for reason in judge_against_defaults(a.metrics, b.metrics):
            regressions.append(f"{n} seed {s}: {reason}")
        if a.metrics and b.metrics:
            stop_a, stop_b = float(a.metrics.get("stop_time_s", 0.0)), float(b.metrics.get("stop_time_s", 0.0))
            if stop_a > STOP_TIME_FACTOR * stop_b + STOP_TIME_SLACK_S:
                regressions.append(f"{n} seed {s}: stands still {stop_a:.1f} s (defaults {stop_b:.1f} s)")
    total_b = sum(float(v.metrics.get("stop_time_s", 0.0)) for v in before if v.metrics)
    total_a = sum(float(v.metrics.get("stop_time_s", 0.0)) for v in after if v.metrics)
    if total_a > SUITE_STOP_TIME_FACTOR * total_b + STOP_TIME_SLACK_S:
        regressions.append(f"the suite's stop time grew from {total_b:.1f} s to {total_a:.1f} s")
    fin_b = sum(v.outcome == "arrived" for v in before)
    fin_a = sum(v.outcome == "arrived" for v in after)
    if fin_a < fin_b:
        regressions.append(f"finish rate dropped from {fin_b}/{len(before)} to {fin_a}/{len(after)}")
    return RegressionResult(
        program, tuple(names), before, after, tuple(regressions), _suite_metrics(before), _suite_metrics(after)
    )


# ------------------------------------------------------------------ the pipeline


def _default_executor(workers: int | None) -> Any:
    """The simulator's local process pool of ``workers`` processes (one worker runs in-process)."""
    return LocalExecutor(workers or 1)


def _choose(candidates: Sequence[RepairCandidate], summaries: Sequence[Summary]) -> list[int]:
    """Candidate indices, most frequently successful first; ties keep the proposer's order (the
    search ranks the smallest program first; an LLM's answers stay in the order they came)."""
    return sorted(range(len(candidates)), key=lambda i: (-summaries[i].passes, i))


def _feedback(candidates: Sequence[RepairCandidate], summaries: Sequence[Summary]) -> tuple[str, ...]:
    out = []
    for c, s in zip(candidates, summaries):
        outcomes = ", ".join(f"{k} {v}" for k, v in s.to_dict()["outcomes"].items())
        program = " ".join(c.text.split())
        out.append(f"{program!r} passed {s.passes} of {s.runs} replays (outcomes: {outcomes}; mean robustness {s.mean_robustness:.3g})")
    return tuple(out)


class Pipeline:
    """The repair loop. ``proposer``: a ``RepairProposer`` (default: ``SearchProposer``, or an
    ``LlmProposer`` configured from the environment when ``config.proposer == "llm"``);
    ``simulator``: a picklable ``fixdrive_core.protocols.Simulator`` (default: the one
    ``config.simulator`` names, the built-in one unless it says ``sumo``); ``executor``: a ``fixdrive_core.protocols.Executor`` (default: the simulator's local
    process pool of ``config.workers``); ``progress(step, advance, total)`` drives progress bars.
    """

    def __init__(
        self,
        proposer: Any = None,
        simulator: Any = None,
        executor: Any = None,
        config: PipelineConfig | None = None,
        *,
        progress: Progress | None = None,
        run: Callable[[Task], RunVerdict] = run_task,
    ) -> None:
        self.config = config or PipelineConfig()
        if proposer is None and self.config.proposer == "llm":
            # the chosen proposer's module only (the LLM client's needs the llm extra to run)
            from .llm import LlmProposer

            proposer = LlmProposer()  # server, model and key from the environment
        elif proposer is None:
            from .search import SearchProposer

            proposer = SearchProposer(config=self.config.search)
        self.proposer = proposer
        if simulator is None and self.config.simulator != "builtin":
            simulator = simulator_named(self.config.simulator)
        self.simulator = simulator
        self._executor = executor
        self._owns_executor = executor is None
        self._made_executor = False
        self.progress = progress or _quiet
        self._run = run
        self.regression_memo: dict[tuple[str, str | None, int], RunVerdict] = {}

    @property
    def executor(self) -> Any:
        if self._executor is None and self._owns_executor:
            self._executor = _default_executor(self.config.workers)
            self._owns_executor = False
            self._made_executor = True
        return self._executor

    def close(self) -> None:
        """Stop the worker processes of the executor this pipeline started (one it was given stays up)."""
        ex = self._executor
        if self._made_executor and ex is not None and hasattr(ex, "close"):
            ex.close()

    def __enter__(self) -> "Pipeline":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    # ------------------------------------------------------------------ the story
    def run(self, target: Any, *, spec: str | None = None) -> Any:
        """Repair ``target`` (a scenario, its name, or a record of it) and return a ``RepairReport``."""
        cfg = self.config
        steps: list[Any] = []
        tgt = resolve_target(target, spec)
        try:
            spec_obj = stlrobust.compile(tgt.spec, source_name=tgt.spec_name)
        except stlrobust.StlError as exc:
            raise PipelineError(f"the spec does not compile: {exc}", stage="localise") from exc
        if cfg.law is not None:  # before the baseline runs: a wrong name costs nothing
            check_laws(spec_obj, [cfg.law])
        seeds = cfg.seed_list()
        verifier = Verifier(
            tgt.scenario, tgt.spec, law=cfg.law, seeds=seeds, executor=self.executor,
            require_no_collision=cfg.require_no_collision, require_not_stuck=cfg.require_not_stuck, run=self._run,
            simulator=self.simulator,
        )

        def report(**parts: Any) -> RepairReport:
            return RepairReport(
                scenario=tgt.scenario.name, title=getattr(tgt.scenario, "title", ""), source=tgt.source, spec=tgt.spec,
                config=cfg.model_dump(mode="json"), baseline=baseline, localisation=loc, record_seed=_seed_of(record),
                steps=tuple(steps), repaired_pass_rate=cfg.repaired_pass_rate, **parts,
            )

        # 1. baseline: the ADS at its defaults on every seed; the first failing run is the record
        clock = _Clock("baseline", self.progress, len(seeds))
        verifier.on_progress = clock.advance
        baseline = verifier.evaluate([None], seeds, keep_records=tgt.record is None)[0]
        steps.append(clock.done(runs=verifier.runs))
        failing = [v for v in baseline.verdicts if not v.passed and v.record is not None]

        record = tgt.record if tgt.record is not None else (failing[0].record if failing else baseline.verdicts[0].record)
        if record is None:
            errors = "; ".join(sorted({v.error for v in baseline.verdicts if v.error}))
            raise PipelineError(f"no baseline run produced a record: {errors}", stage="baseline")

        # 2. localise: violation and near-miss moments of the law to repair
        clock = _Clock("localise", self.progress, 1)
        loc, _trace = localise_record(record, spec_obj, delta=cfg.delta, mode=cfg.mode, laws=[cfg.law] if cfg.law else None)
        steps.append(clock.done())
        if tgt.record is None and baseline.verdicts and all(v.passed for v in baseline.verdicts):
            # every run satisfies the spec over the whole run (ρ > 0): there is nothing to repair
            return report(note=f"all {baseline.runs} runs at the defaults satisfy the spec (ρ > 0 over the whole run): nothing to repair")
        if not loc.broken:
            return report(note="the record violates no law of the spec: nothing to repair")
        moments = loc.broken[0]
        verifier.law = moments.law

        # 3. draw the two moments
        images: dict[str, bytes] = {}
        if cfg.render:
            clock = _Clock("render", self.progress, 2)
            images = _render(record, moments)
            steps.append(clock.done())

        # 4. propose, 5. verify every candidate on every seed; feedback rounds for proposers that take it
        proposer = self.proposer.bind(verifier) if hasattr(self.proposer, "bind") else self.proposer
        request = RepairRequest(record=record, moments=moments, defaults=APOLLO_9_DEFAULTS, formula=tgt.spec)
        candidates: list[RepairCandidate] = []
        summaries: list[Summary] = []
        proposals_seen: list[dict[str, Any]] = []
        errors: list[dict[str, Any]] = []
        rounds = 1 + (cfg.feedback_rounds if proposer.name != "search" else 0)
        for round_no in range(rounds):
            # a search advances by simulator runs (its budget), an LLM by candidates
            total = getattr(getattr(proposer, "config", None), "budget_runs", cfg.candidates)
            clock = _Clock("propose" if round_no == 0 else f"propose (round {round_no + 1})", self.progress, total)
            runs_before = verifier.runs
            verifier.on_progress = clock.advance
            try:
                proposals: Proposals = proposer.propose(request, cfg.candidates)
            except ProposalError as exc:
                steps.append(clock.done(runs=verifier.runs - runs_before))
                errors.append(exc.to_dict())
                break
            steps.append(
                clock.done(
                    runs=verifier.runs - runs_before, prompt_tokens=proposals.prompt_tokens,
                    completion_tokens=proposals.completion_tokens, cost_usd=proposals.cost_usd,
                )
            )
            # the proposer's own trail (the search's every evaluated candidate) goes into the report
            proposals_seen.append({**proposals.to_dict(), "trail": [dict(t) for t in proposals.tried]})
            known = {x.text for x in candidates}
            new = [c for c in proposals.candidates if c.text not in known]
            clock = _Clock("verify", self.progress, len(new) * len(seeds))
            runs_before = verifier.runs
            verifier.on_progress = clock.advance
            new_summaries = verifier.evaluate([c.text for c in new], seeds)
            steps.append(clock.done(runs=verifier.runs - runs_before))
            candidates += new
            summaries += new_summaries
            if any(s.passes == s.runs for s in summaries) or round_no + 1 == rounds:
                break
            request = RepairRequest(
                record=record, moments=moments, defaults=APOLLO_9_DEFAULTS, formula=tgt.spec, feedback=_feedback(new, new_summaries)
            )

        # 6. the candidates that pass; 7. measure each on the regression suite and choose the
        # smallest footprint, then the smallest travel-time change (docs/repair.md, "The choice")
        results = [CandidateResult(c, s, fixes=_fixes(s, _seed_of(record))) for c, s in zip(candidates, summaries)]
        order = _passing(candidates, summaries, cfg.repaired_pass_rate)
        chosen = order[0] if order and not cfg.regression else None
        scope = None
        if cfg.regression and order:
            names = list(cfg.regression_scenarios or scenarios.normal_names())
            reg_seeds = tuple(range(cfg.first_seed, cfg.first_seed + cfg.regression_seeds))
            for i in order[: cfg.max_regression_checks]:
                pending = sum((n, p, s) not in self.regression_memo for p in (None, candidates[i].text) for n in names for s in reg_seeds)
                # one step per candidate checked, named after it (the defaults run with the first)
                defaults_pending = any((n, None, s) not in self.regression_memo for n in names for s in reg_seeds)
                clock = _Clock("regression", self.progress, pending)
                reg = regression_check(
                    candidates[i].text, names, seeds=reg_seeds, executor=self.executor, memo=self.regression_memo,
                    on_done=lambda: clock.advance(1, pending), simulator=self.simulator,
                )
                steps.append(clock.done(runs=pending, subject=f"{'the defaults and ' if defaults_pending else ''}candidate {i}"))
                results[i].regression = reg
                results[i].scope = "local" if _is_local(reg, cfg) else "global"
            chosen, scope = _choose_measured(results, order, cfg)
        elif chosen is not None:
            scope = None  # not measured on the normal suite
        # 8. Pass again on seeds the search never saw
        holdout = None
        holdout_seeds = cfg.holdout_list()
        if chosen is not None and holdout_seeds:
            clock = _Clock("holdout", self.progress, 2 * len(holdout_seeds))
            runs_before = verifier.runs
            verifier.on_progress = clock.advance
            holdout = verifier.evaluate([candidates[chosen].text], holdout_seeds)[0]
            steps.append(clock.done(runs=verifier.runs - runs_before))

        # 9. robustness over time for the report: the chosen repair on every seed, with records
        timelines: tuple[Any, ...] = ()
        if cfg.render:
            clock = _Clock("robustness over time", self.progress, len(seeds) if chosen is not None else 1)
            runs_before = verifier.runs
            after_records: list[Any] = []
            if chosen is not None:
                verifier.on_progress = clock.advance
                after = verifier.evaluate([candidates[chosen].text], seeds, keep_records=True)[0]
                after_records = [v.record for v in after.verdicts if v.record is not None]
            timelines = robustness_timelines(
                spec_obj, record, after_records, seed=_seed_of(record), delta=cfg.delta, mode=cfg.mode, localisation=loc
            )
            steps.append(clock.done(runs=verifier.runs - runs_before))
        return report(
            law=moments.law, candidates=tuple(results), chosen=chosen, images=images,
            proposals=tuple(proposals_seen), proposal_errors=tuple(errors), holdout=holdout, scope=scope,
            timelines=timelines,
        )


def _passing(candidates: Sequence[RepairCandidate], summaries: Sequence[Summary], rate: float) -> list[int]:
    """The candidates that pass the scenario (at least ``rate`` of the seeds), in the
    proposer's order; when none does, the most frequently successful ones (at least one pass)."""
    good = [i for i in range(len(candidates)) if summaries[i].runs and summaries[i].pass_rate >= rate]
    if good:
        return good
    return [i for i in _choose(candidates, summaries) if summaries[i].passes > 0]


def _is_local(reg: RegressionResult, cfg: PipelineConfig) -> bool:
    return reg.footprint <= cfg.max_footprint and reg.travel_time_change <= cfg.max_travel_time_change


def _choose_measured(results: Sequence[Any], order: Sequence[int], cfg: PipelineConfig) -> tuple[int | None, str | None]:
    """Among the measured candidates without a regression: the local ones (footprint and
    travel-time change within the limits) by (footprint, travel-time change), else the
    global ones by the same key; None when every measured candidate regresses."""
    measured = [i for i in order if results[i].regression is not None and results[i].regression.ok]
    key = lambda i: (round(results[i].regression.footprint, 9), round(abs(results[i].regression.travel_time_change), 9), order.index(i))  # noqa: E731
    local = sorted((i for i in measured if results[i].scope == "local"), key=key)
    if local:
        return local[0], "local"
    rest = sorted(measured, key=key)
    return (rest[0], "global") if rest else (None, None)


class _Clock:
    """Times one step and drives its progress bar (filled when the step ends: cached runs count as done)."""

    def __init__(self, step: str, progress: Progress, total: int) -> None:
        self.step, self.progress, self.total = step, progress, max(total, 1)
        self.t0 = time.perf_counter()
        self.advanced = 0
        progress(step, 0, self.total)

    def advance(self, n: int, total: int) -> None:
        n = min(n, self.total - self.advanced)
        if n > 0:
            self.advanced += n
            self.progress(self.step, n, self.total)

    def done(self, **costs: Any) -> Any:
        self.advance(self.total - self.advanced, self.total)
        return Step(self.step, time.perf_counter() - self.t0, **costs)


def _seed_of(record: Any) -> int | None:
    """The seed a simulated record was made with (its ``seed`` attribute), or None."""
    return record_seed(record)


def _fixes(summary: Summary, seed: int | None) -> bool:
    """The paper's Fix: the repair makes the violating replay pass (that seed, else the first)."""
    for v in summary.verdicts:
        if seed is None or v.seed == seed:
            return v.passed
    return False


def _render(record: Any, moments: Any) -> dict[str, bytes]:
    out: dict[str, bytes] = {}
    # the near miss shown follows the documented rule (localise.NEAR_MISS_RULES)
    for kind, moment in (("near_miss", moments.shown_near_miss), ("violation", moments.violation)):
        if moment is None:
            continue
        try:
            img = render_moment(record, moment.index, moment=kind.replace("_", "-") + " moment", law=moments.law, robustness=moment.robustness)
        except FixdriveError:
            continue
        buf = io.BytesIO()
        img.save(buf, format="PNG")
        out[kind] = buf.getvalue()
    return out
