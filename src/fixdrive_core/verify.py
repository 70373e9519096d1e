"""Verification: replay a scenario with a μDrive program on seeded repetitions and judge each run.

FixDrive only counts verified repairs (the FixDrive paper, arXiv 2502.08260: a repair is
applied and verified in the simulator before it counts; docs/repair.md, "Judging a repair").
One *task* is (scenario, seed, program text or none); its *verdict* is what the repair loop
needs and nothing heavier: the spec's robustness on the run's record (per law), the first
violation's time, the outcome, the paper's trajectory metrics and whether the run passes.

A run **passes** when every law of the spec holds (ρ > 0) and, unless the configuration
switches it off, the run neither collides nor ends stuck (``PipelineConfig``). A run of the
built-in simulator that drives in an opposite-direction lane outside a lane borrow
(``Metrics.wrong_way_s`` > 0) never passes; ``violated`` then lists ``wrong_way``.

Tasks go through an executor (anything with ``map(fn, items)``, such as the simulator's
local process pool), so candidates × seeds run in parallel; a task that raises is a
verdict with ``error`` set, never a dead batch. ``Verifier`` memoises verdicts by
(program text, seed), so the search proposer's confirmation runs and the pipeline's
verification of the same candidate are simulated once.
"""

from __future__ import annotations

import functools
import math
import time
import traceback
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

# the name a run's wrong-way driving is listed under in ``RunVerdict.violated``, beside the spec's laws
WRONG_WAY = "wrong_way"

__all__ = [
    "WRONG_WAY",    "Task", "RunVerdict", "Summary", "Verifier", "judge_record", "judge_against_defaults", "run_task", "run_tasks", "summarise",
    "JUNCTION_STOP_TOLERANCE_S", "BRAKE_TOLERANCE_MPS2", "MAX_STOP_DECEL_MPS2",
]

# The judge's comfort and safety thresholds (docs/repair.md, "Judging a repair"). A run with a
# program is compared with the run at the defaults on the same scenario and seed:
# * it stands still inside a junction for more than this longer than the defaults do
#   (blocking the junction: a car that stops for a red light after it entered the junction);
JUNCTION_STOP_TOLERANCE_S = 3.0
# * it brakes harder than the defaults by more than this, and harder than Apollo's
#   ``max_stop_deceleration`` (4.0 m/s², TrafficLight / Crosswalk deciders: a stop that needs
#   more is dropped by Apollo itself for comfort), so braking as hard as the defaults do is fine.
BRAKE_TOLERANCE_MPS2 = 0.5
MAX_STOP_DECEL_MPS2 = 4.0


@dataclass(frozen=True)
class Task:
    """One replay: picklable, so a process pool can run it."""

    scenario: Any  # fixdrive_core.scenarios.Scenario
    seed: int
    program: str | None  # canonical μDrive text, None = the ADS at its defaults
    spec: str  # the spec text the run is judged by
    law: str | None = None  # the law being repaired (its robustness is the search's score)
    require_no_collision: bool = True
    require_not_stuck: bool = True
    keep_record: bool = False
    simulator: Any = None  # a picklable fixdrive_core.protocols.Simulator; None = the built-in one
    time_budget_s: float | None = 120.0  # wall-clock budget of one run (a run over it is an error verdict)


@dataclass(frozen=True)
class RunVerdict:
    """The judgement of one run. ``robustness`` is the repaired law's ρ on the whole record;
    ``laws`` holds every law's ρ; ``violation_fraction`` is the first violation's index over
    the record length (1.0 = never violated), a tie-breaker for laws whose ρ is flat (flags);
    ``progress`` the share of the route to the destination driven."""

    seed: int
    program: str | None
    passed: bool
    outcome: str
    robustness: float
    laws: tuple[tuple[str, float], ...] = ()
    violated: tuple[str, ...] = ()
    violation_time_s: float | None = None
    violation_fraction: float = 1.0
    progress: float = 0.0
    metrics: Mapping[str, Any] = field(default_factory=dict)
    wall_s: float = 0.0
    error: str | None = None
    record: Any = None  # the Record, when the task asked to keep it
    unsafe: tuple[str, ...] = ()  # the judge's comfort and safety failures against the defaults' run

    @property
    def score(self) -> tuple[float, float, float, float]:
        """Higher is better: passed, robustness, how late the violation comes, progress."""
        rho = self.robustness if math.isfinite(self.robustness) else (1e9 if self.robustness > 0 else -1e9)
        return (1.0 if self.passed else 0.0, rho, self.violation_fraction, self.progress)

    def to_dict(self) -> dict[str, Any]:
        return {
            "seed": self.seed,
            "passed": self.passed,
            "outcome": self.outcome,
            "robustness": _jf(self.robustness),
            "laws": {k: _jf(v) for k, v in self.laws},
            "violated": list(self.violated),
            "violation_time_s": self.violation_time_s,
            "progress": round(self.progress, 4),
            "metrics": {k: _jf(v) if isinstance(v, float) else v for k, v in self.metrics.items()},
            "wall_s": round(self.wall_s, 4),
            "error": self.error,
            "unsafe": list(self.unsafe),
        }


def _jf(v: float | None) -> float | str | None:
    if v is None:
        return None
    v = float(v)
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return v


# ------------------------------------------------------------------ judging


@functools.lru_cache(maxsize=64)
def _compiled_spec(text: str) -> Any:
    import stlrobust

    return stlrobust.compile(text)


def _law_specs(spec: Any) -> list[tuple[str, Any]]:
    return list(spec.laws.items()) if spec.laws else [(spec.name or "property", spec)]


def judge_record(
    record: Any,
    spec_text: str,
    *,
    law: str | None = None,
    outcome: str | None = None,
    require_no_collision: bool = True,
    require_not_stuck: bool = True,
) -> RunVerdict:
    """Judge one record against a spec (see the module docstring for "passes")."""
    import numpy as np

    from .records import signals

    spec = _compiled_spec(spec_text)
    trace = signals.to_trace(record)
    laws = _law_specs(spec)
    values = tuple((name, float(s.robustness(trace))) for name, s in laws)
    target = law if law is not None else laws[0][0]
    by_name = dict(values)
    if target not in by_name:
        target = laws[0][0]
    target_spec = dict(laws)[target]
    rho = by_name[target]
    violated = tuple(name for name, v in values if v <= 0.0)
    n = len(trace)
    v_time, v_frac = None, 1.0
    if rho <= 0.0:
        prefix = np.asarray(target_spec.prefix_robustness(trace), dtype=float)
        upper = prefix[:, 1] if prefix.ndim == 2 else prefix
        hits = np.flatnonzero(upper <= 0.0)
        if hits.size:
            k = int(hits[0])
            v_time = float(trace.time[k] - trace.time[0])
            v_frac = k / max(n - 1, 1)
    outcome = outcome or record.meta.outcome or "unknown"
    passed = not violated
    if require_no_collision and outcome == "collision":
        passed = False
    if require_not_stuck and outcome == "stuck":
        passed = False
    return RunVerdict(
        seed=-1,
        program=None,
        passed=passed,
        outcome=outcome,
        robustness=rho,
        laws=values,
        violated=violated,
        violation_time_s=v_time,
        violation_fraction=v_frac,
        progress=_progress(record),
    )


def judge_against_defaults(run: Mapping[str, Any], defaults: Mapping[str, Any]) -> tuple[str, ...]:
    """The comfort and safety failures of one run (its metrics) against the run at the
    defaults on the same scenario and seed (thresholds at the top of this module)."""
    out: list[str] = []
    if not run or not defaults:
        return ()
    stand = float(run.get("junction_stop_time_s", 0.0))
    stand0 = float(defaults.get("junction_stop_time_s", 0.0))
    if stand > stand0 + JUNCTION_STOP_TOLERANCE_S:
        out.append(f"stands {stand:.1f} s inside a junction (defaults {stand0:.1f} s)")
    brake = float(run.get("max_decel_mps2", 0.0))
    brake0 = float(defaults.get("max_decel_mps2", 0.0))
    if brake > brake0 + BRAKE_TOLERANCE_MPS2 and brake > MAX_STOP_DECEL_MPS2:
        out.append(f"brakes at {brake:.1f} m/s² (defaults {brake0:.1f} m/s²)")
    return tuple(out)


def _progress(record: Any) -> float:
    scenes = record.scenes
    if not scenes:
        return 0.0
    d0, d1 = scenes[0].destination_distance_m, scenes[-1].destination_distance_m
    if d0 is None or d1 is None or d0 <= 0:
        return 0.0
    return float(min(1.0, max(0.0, 1.0 - d1 / d0)))


def run_task(task: Task) -> RunVerdict:
    """Simulate and judge one task (top-level, so process pools can pickle it).

    The run goes through the task's ``Simulator`` (the built-in one by default), which
    reports a failing run in its result instead of raising; judging errors are caught here.
    """
    from dataclasses import replace

    from .protocols import SimulationRequest

    t0 = time.perf_counter()
    simulator = task.simulator
    if simulator is None:
        from .sim import BuiltinSimulator

        simulator = BuiltinSimulator()
    try:
        result = simulator.run(SimulationRequest(task.scenario, task.seed, task.program, keep_record=True, time_budget_s=task.time_budget_s))
        if result.error is not None or result.record is None:
            return _error_verdict(task, result.error or "the simulator returned no record", time.perf_counter() - t0)
        verdict = judge_record(
            result.record,
            task.spec,
            law=task.law,
            outcome=result.outcome,
            require_no_collision=task.require_no_collision,
            require_not_stuck=task.require_not_stuck,
        )
        if float(result.metrics.get("wrong_way_s", 0.0) or 0.0) > 0.0:
            # driving in an opposite-direction lane outside a lane borrow fails the run whatever the spec says
            # (docs/simulator.md §5): it is listed beside the laws, so a normal run that gains it is a regression
            verdict = replace(verdict, passed=False, violated=verdict.violated + (WRONG_WAY,))
        return replace(
            verdict,
            seed=task.seed,
            program=task.program,
            metrics=dict(result.metrics),
            wall_s=time.perf_counter() - t0,
            record=result.record if task.keep_record else None,
        )
    except Exception as exc:  # a crashing run is a verdict, never a dead batch (one bad seed must not lose the others)
        return _error_verdict(task, _describe(exc), time.perf_counter() - t0)


def _describe(exc: BaseException) -> str:
    from mudrive.errors import MudriveError
    from stlrobust.errors import StlError

    from .errors import FixdriveError

    if isinstance(exc, (StlError, MudriveError, FixdriveError)):
        return str(exc)  # a message for the user, which names its own place (file:line:col)
    # anything else is a defect: where it happened helps the report of it
    last = traceback.extract_tb(exc.__traceback__)[-1] if exc.__traceback__ else None
    where = f" at {last.filename.rsplit('/', 1)[-1]}:{last.lineno}" if last else ""
    return f"{type(exc).__name__}: {exc}{where}"


def _error_verdict(task: Task, error: str, wall_s: float = 0.0) -> RunVerdict:
    return RunVerdict(
        seed=task.seed,
        program=task.program,
        passed=False,
        outcome="error",
        robustness=-math.inf,
        violation_fraction=0.0,
        wall_s=wall_s,
        error=error,
    )


_WARM = False


def warm_up() -> None:
    """Compile the μDrive interpreter's kernels in this process (once)."""
    global _WARM
    if _WARM:
        return
    _WARM = True
    import mudrive
    from mudrive.state import SensedState

    interp = mudrive.Interpreter('rule "warm-up" trigger always condition traffic_light_distance_leq(10) then cruise_speed(30) end')
    interp.step(SensedState(), 0.0)
    interp.step(SensedState(), 0.1)


def run_tasks(
    executor: Any, tasks: Sequence[Task], *, fn: Callable[[Task], RunVerdict] = run_task, on_done: Callable[[], None] | None = None
) -> list[RunVerdict]:
    """Run tasks through ``executor`` (a ``fixdrive_core.protocols.Executor``; ``None`` = in this
    process), results in task order; ``on_done`` after each finished run. An executor that
    reports an exception for an item gets an error verdict for it."""
    tasks = list(tasks)
    if not tasks:
        return []
    progress = None if on_done is None else (lambda done, total: on_done())
    if executor is None:
        from .sim.executor import SerialExecutor

        executor = SerialExecutor()
    results = executor.map(fn, tasks, on_error=_on_error, progress=progress)
    return [r if isinstance(r, RunVerdict) else _error_verdict(t, _describe(r) if isinstance(r, BaseException) else repr(r)) for t, r in zip(tasks, results)]


def _on_error(task: Task, exc: BaseException) -> RunVerdict:
    return _error_verdict(task, _describe(exc))


# ------------------------------------------------------------------ the verifier


@dataclass(frozen=True)
class Summary:
    """A candidate over its seeds: pass rate, mean robustness, the verdicts."""

    program: str | None
    verdicts: tuple[RunVerdict, ...]

    @property
    def runs(self) -> int:
        return len(self.verdicts)

    @property
    def passes(self) -> int:
        return sum(v.passed for v in self.verdicts)

    @property
    def pass_rate(self) -> float:
        return self.passes / self.runs if self.runs else 0.0

    @property
    def mean_robustness(self) -> float:
        vals = [v.score[1] for v in self.verdicts]
        return float(sum(vals) / len(vals)) if vals else -math.inf

    @property
    def min_robustness(self) -> float:
        return min((v.robustness for v in self.verdicts), default=-math.inf)

    @property
    def score(self) -> tuple[float, ...]:
        if not self.verdicts:
            return (-1.0, -math.inf, 0.0, 0.0)
        n = len(self.verdicts)
        return tuple(sum(v.score[i] for v in self.verdicts) / n for i in range(4))

    def to_dict(self) -> dict[str, Any]:
        return {
            "runs": self.runs,
            "passes": self.passes,
            "pass_rate": self.pass_rate,
            "mean_robustness": _jf(self.mean_robustness),
            "min_robustness": _jf(self.min_robustness),
            "outcomes": _counts(v.outcome for v in self.verdicts),
            "errors": [v.error for v in self.verdicts if v.error],
        }


def _counts(items: Iterable[str]) -> dict[str, int]:
    out: dict[str, int] = {}
    for x in items:
        out[x] = out.get(x, 0) + 1
    return out


def summarise(program: str | None, verdicts: Sequence[RunVerdict]) -> Summary:
    return Summary(program, tuple(verdicts))


class Verifier:
    """Replays one scenario with programs on seeds, through an executor, with a memo.

    ``seeds`` are the repetitions of the verification (the pipeline's); ``runs`` counts the
    simulator runs actually made (memo hits are free); ``on_progress(done, total)`` is
    called after each run (``done`` runs more of ``total`` in this batch) for progress bars.
    """

    def __init__(
        self,
        scenario: Any,
        spec: str,
        *,
        law: str | None = None,
        seeds: Sequence[int] = tuple(range(20)),
        executor: Any = None,
        require_no_collision: bool = True,
        require_not_stuck: bool = True,
        run: Callable[[Task], RunVerdict] = run_task,
        simulator: Any = None,
        judge_comfort: bool = True,
    ) -> None:
        self.judge_comfort = judge_comfort
        self.scenario = scenario
        self.simulator = simulator
        self.spec = spec
        self.law = law
        self.seeds = tuple(int(s) for s in seeds)
        self.executor = executor
        self.require_no_collision = require_no_collision
        self.require_not_stuck = require_not_stuck
        self._run = run
        self._memo: dict[tuple[str | None, int], RunVerdict] = {}
        self.runs = 0
        self.wall_s = 0.0
        self._warm = False
        self.on_progress: Callable[[int, int], None] | None = None

    def task(self, program: str | None, seed: int, *, keep_record: bool = False) -> Task:
        return Task(
            self.scenario, seed, program, self.spec, self.law, self.require_no_collision, self.require_not_stuck, keep_record,
            self.simulator,
        )

    def evaluate(self, programs: Sequence[str | None], seeds: Sequence[int] | None = None, *, keep_records: bool = False) -> list[Summary]:
        """One ``Summary`` per program over ``seeds`` (default: all the verifier's seeds)."""
        seeds = self.seeds if seeds is None else tuple(seeds)
        todo: list[Task] = []
        seen: set[tuple[str | None, int]] = set()
        # a program's run is judged against the defaults' run on the same seed, so those run too
        wanted = list(programs)
        if self.judge_comfort and any(p is not None for p in programs) and None not in wanted:
            wanted.insert(0, None)
        for p in wanted:
            for s in seeds:
                key = (p, s)
                hit = self._memo.get(key)
                if (hit is None or (keep_records and hit.record is None)) and key not in seen:
                    seen.add(key)
                    todo.append(self.task(p, s, keep_record=keep_records))
        if todo and not self._warm:
            # compile the JIT kernels here first: forked workers then start warm instead of
            # each compiling them again (numba compiles lazily, per process)
            self._warm = True
            warm_up()
            first = todo.pop(0)
            verdict = self._run(first)
            self._memo[(verdict.program, verdict.seed)] = verdict
            self.runs += 1
            if self.on_progress is not None:
                self.on_progress(1, len(todo) + 1)
        if todo:
            t0 = time.perf_counter()
            tick = None if self.on_progress is None else (lambda: self.on_progress(1, len(todo)))  # type: ignore[misc]
            for verdict in run_tasks(self.executor, todo, fn=self._run, on_done=tick):
                self._memo[(verdict.program, verdict.seed)] = verdict
            self.runs += len(todo)
            self.wall_s += time.perf_counter() - t0
        return [Summary(p, tuple(self._judged(p, s) for s in seeds)) for p in programs]

    def _judged(self, program: str | None, seed: int) -> RunVerdict:
        """The memo's verdict, failed when the judge finds the run unsafe against the defaults' run."""
        verdict = self._memo[(program, seed)]
        if program is None or not self.judge_comfort:
            return verdict
        base = self._memo.get((None, seed))
        unsafe = judge_against_defaults(verdict.metrics, base.metrics) if base is not None else ()
        if not unsafe:
            return verdict
        from dataclasses import replace

        return replace(verdict, passed=False, unsafe=unsafe)

    def cached(self, program: str | None, seed: int) -> RunVerdict | None:
        return self._judged(program, seed) if (program, seed) in self._memo else None
