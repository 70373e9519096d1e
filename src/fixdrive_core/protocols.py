"""Plug-in protocols of fixdrive_core and the frozen value types they exchange.

Structural typing (``typing.Protocol``): an adapter in another package works without
importing our base classes. ``@runtime_checkable`` only lets a registry check that the
methods exist; the docstrings are the contract.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

if TYPE_CHECKING:  # pragma: no cover
    from mudrive.parameters import PlannerParameters

    from .localise import LawMoments
    from .prompt import Prompt
    from .scene import Record

__all__ = [
    "LlmRequest",
    "ToolCall",
    "LlmUsage",
    "LlmReply",
    "LlmClient",
    "RepairRequest",
    "Provenance",
    "RepairCandidate",
    "RejectedAnswer",
    "LlmCallRecord",
    "Proposals",
    "RepairProposer",
    "SimulationRequest",
    "SimulationResult",
    "Simulator",
    "Executor",
]


# ------------------------------------------------------------------ LLM client


@dataclass(frozen=True)
class LlmRequest:
    """One chat-completion request, in the OpenAI wire shape.

    ``messages`` and ``tools`` are JSON-ready dicts (treat them as read-only); ``tool_choice``
    forces a function (``{"type": "function", "function": {"name": ...}}``) or is ``None``;
    ``response_format`` is the structured-output alternative to tools.
    """

    model: str
    messages: tuple[Mapping[str, Any], ...]
    tools: tuple[Mapping[str, Any], ...] = ()
    tool_choice: Mapping[str, Any] | str | None = None
    response_format: Mapping[str, Any] | None = None
    temperature: float | None = None
    max_tokens: int | None = None
    seed: int | None = None


@dataclass(frozen=True, slots=True)
class ToolCall:
    id: str
    name: str
    arguments: str  # the raw JSON text the model wrote


@dataclass(frozen=True, slots=True)
class LlmUsage:
    prompt_tokens: int = 0
    completion_tokens: int = 0

    @property
    def total_tokens(self) -> int:
        return self.prompt_tokens + self.completion_tokens


@dataclass(frozen=True, slots=True)
class LlmReply:
    """What the server answered: text, tool calls, token usage."""

    content: str | None = None
    tool_calls: tuple[ToolCall, ...] = ()
    usage: LlmUsage = field(default_factory=LlmUsage)
    model: str | None = None
    finish_reason: str | None = None
    id: str | None = None
    latency_s: float = 0.0
    http_attempts: int = 1  # 1 + the retries spent on 429 / 5xx / timeouts


@runtime_checkable
class LlmClient(Protocol):
    """Sends one chat request, returns one reply.

    Raises ``fixdrive_core.errors.PluginError`` (naming the client) when the server cannot
    answer after its retries; never returns a partial reply.
    """

    def complete(self, request: LlmRequest) -> LlmReply: ...


# ------------------------------------------------------------------ repair proposer


@dataclass(frozen=True)
class RepairRequest:
    """What a proposer gets: the broken record, the law and its localised moments.

    ``prompt`` may be given ready-made (an LLM proposer builds one when it is ``None``);
    ``feedback`` carries verification results of an earlier round, as plain sentences.
    """

    record: "Record"
    moments: "LawMoments"
    defaults: "PlannerParameters | None" = None
    prompt: "Prompt | None" = None
    feedback: tuple[str, ...] = ()
    formula: str | None = None  # the law's STL text, for proposers that read it

    @property
    def law(self) -> str:
        return self.moments.law


@dataclass(frozen=True, slots=True)
class Provenance:
    """Where a candidate came from. Never holds a credential."""

    proposer: str  # "llm", "search", ...
    model: str | None = None
    server: str | None = None  # scheme://host[:port] of the LLM server, no path, no query
    candidate: int = 0  # index of this candidate in its batch
    attempts: int = 1  # answers it took (1 + corrections)
    call_ids: tuple[str, ...] = ()
    prompt_sha256: str | None = None
    text_only: bool = False
    created_utc: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "proposer": self.proposer,
            "model": self.model,
            "server": self.server,
            "candidate": self.candidate,
            "attempts": self.attempts,
            "call_ids": list(self.call_ids),
            "prompt_sha256": self.prompt_sha256,
            "text_only": self.text_only,
            "created_utc": self.created_utc,
        }


@dataclass(frozen=True)
class RepairCandidate:
    """An accepted (schema-valid, checked) μDrive program and its provenance."""

    program: Any  # mudrive.ast.Program
    text: str  # canonical μDrive text (mudrive.format)
    program_json: Mapping[str, Any]  # the JSON the proposer produced, as validated
    provenance: Provenance
    warnings: tuple[str, ...] = ()
    rationale: str | None = None  # why the proposer thinks it works (the model's words, the search's evidence)

    def to_dict(self) -> dict[str, Any]:
        return {
            "text": self.text,
            "program": dict(self.program_json),
            "warnings": list(self.warnings),
            "provenance": self.provenance.to_dict(),
            "rationale": self.rationale,
        }


@dataclass(frozen=True)
class RejectedAnswer:
    """An answer that did not become a program, and why (JSON-ready diagnostics)."""

    candidate: int
    attempt: int
    stage: str  # "no_tool_call", "size", "json", "schema", "program", "check", "policy"
    diagnostics: tuple[Mapping[str, Any], ...]
    excerpt: str  # the first characters of the answer, for the report

    def to_dict(self) -> dict[str, Any]:
        return {
            "candidate": self.candidate,
            "attempt": self.attempt,
            "stage": self.stage,
            "diagnostics": [dict(d) for d in self.diagnostics],
            "excerpt": self.excerpt,
        }


@dataclass(frozen=True, slots=True)
class LlmCallRecord:
    """One call to the server: tokens, cost, time, outcome."""

    call_id: str
    candidate: int
    attempt: int
    model: str | None
    prompt_tokens: int
    completion_tokens: int
    cost_usd: float | None
    latency_s: float
    http_attempts: int
    outcome: str  # "accepted" or the rejection stage

    def to_dict(self) -> dict[str, Any]:
        return {
            "call_id": self.call_id,
            "candidate": self.candidate,
            "attempt": self.attempt,
            "model": self.model,
            "prompt_tokens": self.prompt_tokens,
            "completion_tokens": self.completion_tokens,
            "cost_usd": self.cost_usd,
            "latency_s": self.latency_s,
            "http_attempts": self.http_attempts,
            "outcome": self.outcome,
        }


@dataclass(frozen=True)
class Proposals:
    """What a proposer returns: accepted candidates, rejected answers and the calls made."""

    candidates: tuple[RepairCandidate, ...]
    rejected: tuple[RejectedAnswer, ...] = ()
    calls: tuple[LlmCallRecord, ...] = ()
    requested: int = 0
    # a proposer that evaluates candidates itself (the search) lists them here, JSON-ready,
    # with the simulator runs it spent
    tried: tuple[Mapping[str, Any], ...] = ()
    runs: int = 0

    @property
    def prompt_tokens(self) -> int:
        return sum(c.prompt_tokens for c in self.calls)

    @property
    def completion_tokens(self) -> int:
        return sum(c.completion_tokens for c in self.calls)

    @property
    def cost_usd(self) -> float | None:
        costs = [c.cost_usd for c in self.calls]
        if not costs or any(c is None for c in costs):
            return None
        return float(sum(costs))  # type: ignore[arg-type]

    def to_dict(self) -> dict[str, Any]:
        return {
            "requested": self.requested,
            "accepted": len(self.candidates),
            "candidates": [c.to_dict() for c in self.candidates],
            "rejected": [r.to_dict() for r in self.rejected],
            "calls": [c.to_dict() for c in self.calls],
            "prompt_tokens": self.prompt_tokens,
            "completion_tokens": self.completion_tokens,
            "cost_usd": self.cost_usd,
            "tried": len(self.tried),
            "runs": self.runs,
        }


@runtime_checkable
class RepairProposer(Protocol):
    """Proposes up to ``n`` μDrive repairs for one broken law of one record.

    Every returned candidate has passed the μDrive checker; answers that did not are
    reported in ``Proposals.rejected``, never dropped silently.
    """

    name: str

    def propose(self, request: RepairRequest, n: int) -> Proposals: ...


# ------------------------------------------------------------------ simulation


@dataclass(frozen=True)
class SimulationRequest:
    """One run to make: a scenario (shipped name or ``Scenario``), a seed, and the ego's control input.

    ``program`` is μDrive source text run by the interpreter every tick; ``parameters``
    fixes the planner parameters instead (neither: Apollo 9.0's defaults). ``keep_record``
    asks for the scenes back (the outcome and metrics always come back).
    ``time_budget_s`` bounds the run's wall-clock time (``None``: unbounded).
    """

    scenario: Any
    seed: int = 0
    program: str | None = None
    parameters: "PlannerParameters | None" = None
    keep_record: bool = True
    time_budget_s: float | None = 60.0


@dataclass(frozen=True)
class SimulationResult:
    """What one run produced. ``error`` is set (and ``outcome`` is ``"error"``) when the run failed.

    ``notes`` says what of the scenario the simulator could not do as written and what it
    did instead (SUMO has no weather, for example); empty when it did everything.
    """

    scenario: str
    seed: int
    outcome: str  # "collision" | "arrived" | "stuck" | "timeout" | "error"
    metrics: Mapping[str, Any] = field(default_factory=dict)
    record: "Record | None" = None
    error: str | None = None
    wall_time_s: float = 0.0
    notes: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        return self.error is None


@runtime_checkable
class Simulator(Protocol):
    """Runs one scenario to its outcome. Must never raise for a failing run: report it in the result."""

    name: str

    def run(self, request: SimulationRequest) -> SimulationResult: ...


@runtime_checkable
class Executor(Protocol):
    """Applies a picklable top-level function to many items (simulation runs) and returns the
    results in item order, whatever the executor and however many workers. A call that raises
    or a worker that dies is reported for that item (``on_error(item, exc)``, default: the
    exception object) and never takes the batch down. ``progress(done, total)`` is called as
    results arrive."""

    def map(self, fn: Any, items: Any, *, on_error: Any = None, progress: Any = None) -> list[Any]: ...
