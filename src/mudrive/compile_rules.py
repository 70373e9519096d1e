"""μDrive events and conditions -> stlrobust formulas, and the one monitor that runs them.

This is the only module of mudrive that depends on the stlrobust engine. Each rule of a
program becomes one past-time STL formula whose value at tick k says whether the rule is
active at k (docs/interpreter.md §2); the rules of a program are evaluated by one
monitor (``ProgramMonitor``, ``stlrobust.PastMonitor`` with one output per rule), which
gives every rule's value at the current tick.

Truth values (docs/interpreter.md §2.1). A formula holds at tick k when its robustness
there is > 0. The formulas are built in negation normal form: ``not`` never appears, every
negation is pushed down to the atoms (De Morgan; the negation of a strong ``previous`` is
the weak one), and each atom and its complement are written so that "> 0" is exactly the
μDrive meaning:

* ``x <= d`` is ``x < d⁺`` with d⁺ = nextafter(d, +inf) (robustness d⁺ - x, > 0 exactly
  when x <= d: IEEE subtraction keeps the sign); its complement ``x > d`` is > 0 exactly
  when x > d. ``x >= d`` is ``x > d⁻``, complement ``x < d``. The backend's
  ``v_f_disL(10)`` passes at exactly 10 m (``UserIntercation::Update_real`` fails an ``L`` atom
  only when the sensed value is greater), and so does
  ``front_vehicle_closer_than(10)`` here;
* a flag (stored 0/1) is ``b > 0.5``, complement ``b < 0.5``;
* an enum (stored as its index in the catalogue's value list) equal to c is
  ``abs(x - c) < 0.5``, complement ``abs(x - c) > 0.5``.

An atom may score 0 only where it is false, and ``and``/``or`` (min/max), ``previous`` and
``since`` keep "> 0" exact over operands that are exact, so every formula reads exactly.
(``not`` would not: the complement of an atom that scores 0 would score 0 too.)

Events (docs/interpreter.md §2, the catalogue's event classes):

* a ``state`` event reads its predicate (``always`` is ``true``);
* an ``edge`` event fires on the tick its predicate becomes true:
  ``p and strong previous p'`` (p' the complement of p; the strong ``previous`` is false at
  the first tick), so no edge fires on the first tick of a run: an edge needs a tick
  before it;
* a ``command`` event is the signal ``command.<name>``: 1 on the ticks where the caller
  injects it (``Interpreter.step(..., commands={"stopping"})``), else 0.

Rules (docs/interpreter.md §3):

* without ``until`` (level): ``state(trigger) and c1 and ... and cn``, where the state of an
  edge event is its predicate (``entering_junction`` reads "inside the junction") and the
  state of a command is its pulse;
* with ``until`` (latched): ``(not exit) since (fires(trigger) and c1 ... cn and not exit)``
  (``not exit`` in negation normal form), i.e. active at k when the trigger fired with the
  conditions true at some j <= k and the exit event has not fired in [j, k]. It switches
  off on the tick the exit fires. With ``recheck_conditions_while_latched`` the conditions
  join the left operand too.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from stlrobust import PastMonitor, TraceError
from stlrobust import ast as stl
from stlrobust.check import collect_signals

from . import ast
from .catalogue import Catalogue, EventSpec, Predicate, default_catalogue
from .checker import bind, operand_value
from .errors import MudriveError

__all__ = [
    "CompiledRule",
    "CompiledProgram",
    "ProgramMonitor",
    "Literal",
    "compile_program",
    "command_signal",
    "predicate_literal",
    "MudriveRuntimeError",
]

COMMAND_PREFIX = "command."


class MudriveRuntimeError(MudriveError, ValueError):
    """Bad input at run time: an unknown command, a time stamp that goes back, a NaN."""


def command_signal(event_name: str) -> str:
    """The monitor signal that carries the pulses of a command event (``command.stopping``)."""
    return COMMAND_PREFIX + event_name


# ----------------------------------------------------------------------------- literals


@dataclass(frozen=True)
class Literal:
    """A formula and its negation, both in negation normal form (``no`` is ``None`` where
    nothing needs the negation: a rule's ``since``)."""

    yes: stl.Node
    no: stl.Node | None

    def negate(self) -> "Literal":
        if self.no is None:  # pragma: no cover - rule formulas are never negated
            raise MudriveError("internal: a since formula has no negation here")
        return Literal(self.no, self.yes)


TRUE = Literal(stl.BoolConst(True), stl.BoolConst(False))


def _sig(name: str) -> stl.Signal:
    return stl.Signal(name)


def _const(value: float) -> stl.Const:
    return stl.Const(float(value))


def _cmp(op: str, name: str, value: float) -> stl.Node:
    return stl.Compare(op, _sig(name), _const(value))  # type: ignore[arg-type]


def _flag(name: str, value: bool) -> Literal:
    # flags are stored 0/1: robustness +-0.5
    hi, lo = _cmp(">", name, 0.5), _cmp("<", name, 0.5)
    return Literal(hi, lo) if value else Literal(lo, hi)


def _enum_is(name: str, code: int) -> Literal:
    dist = stl.Abs(stl.Arith("-", _sig(name), _const(code)))
    return Literal(stl.Compare("<", dist, _const(0.5)), stl.Compare(">", dist, _const(0.5)))


def _at_most(name: str, d: float) -> Literal:
    """``x <= d``: ``x < d⁺`` (> 0 exactly when x <= d); complement ``x > d``."""
    return Literal(_cmp("<", name, math.nextafter(d, math.inf)), _cmp(">", name, d))


def _at_least(name: str, d: float) -> Literal:
    """``x >= d``: ``x > d⁻`` (> 0 exactly when x >= d); complement ``x < d``."""
    return Literal(_cmp(">", name, math.nextafter(d, -math.inf)), _cmp("<", name, d))


def _and(parts: Sequence[Literal]) -> Literal:
    parts = [p for p in parts if not (isinstance(p.yes, stl.BoolConst) and p.yes.value)]
    if not parts:
        return TRUE
    yes, no = parts[0].yes, parts[0].no
    for p in parts[1:]:
        yes = stl.And(yes, p.yes)
        no = None if no is None or p.no is None else stl.Or(no, p.no)
    return Literal(yes, no)


def _previous_strong(lit: Literal) -> Literal:
    # not (strong previous a) = weak previous (not a): the first tick flips false <-> true
    assert lit.no is not None
    return Literal(stl.Previous(lit.yes, strong=True), stl.Previous(lit.no, strong=False))


def predicate_literal(pred: Predicate, values: dict[str, Any], catalogue: Catalogue) -> Literal:
    """The literal of a catalogue predicate (``sensed comparison operand``) with bound ``values``."""
    if pred.comparison == "always":
        return TRUE
    assert pred.sensed is not None
    sensed = catalogue.sensed_variable(pred.sensed)
    operand = operand_value(pred.operand, values)
    if sensed is None:  # pragma: no cover - the catalogue validates its predicates
        raise MudriveError(f"the catalogue predicate reads the undeclared sensed variable {pred.sensed!r}")
    if sensed.type == "bool":
        if pred.comparison != "==":  # pragma: no cover - the catalogue uses == for booleans
            raise MudriveError(f"{pred.sensed}: a boolean compares with ==, not {pred.comparison}")
        return _flag(pred.sensed, bool(operand))
    if sensed.type == "enum":
        assert sensed.enum is not None
        return _enum_is(pred.sensed, sensed.enum.index(operand))
    d = float(operand)
    if pred.comparison == "<=":
        return _at_most(pred.sensed, d)
    if pred.comparison == ">=":
        return _at_least(pred.sensed, d)
    # numeric equality (no catalogue entry uses it on a number): both inclusive bounds
    return _and([_at_most(pred.sensed, d), _at_least(pred.sensed, d)])


# ----------------------------------------------------------------------------- events


def _event_spec(catalogue: Catalogue, call: ast.Call) -> EventSpec:
    spec = catalogue.event(call.name)
    if spec is None:  # pragma: no cover - the interpreter checks the program first
        raise MudriveError(f"unknown event {call.name!r}")
    return spec


def event_state(catalogue: Catalogue, trigger: ast.Always | ast.Event) -> Literal:
    """The level reading of a trigger: its predicate (a command: its pulse)."""
    if isinstance(trigger, ast.Always):
        return TRUE
    spec = _event_spec(catalogue, trigger)
    if spec.cls == "command":
        return _flag(command_signal(spec.name), True)
    assert spec.predicate is not None
    return predicate_literal(spec.predicate, bind(spec, trigger), catalogue)


def event_fires(catalogue: Catalogue, event: ast.Always | ast.Event | ast.Until) -> Literal:
    """When an event fires: a state event while it holds (negated: while it does not), an
    edge event on the tick its predicate becomes true, a command on its pulse."""
    if isinstance(event, ast.Always):
        return TRUE
    spec = _event_spec(catalogue, event)
    negated = isinstance(event, ast.Until) and event.negated
    if spec.cls == "command":
        return _flag(command_signal(spec.name), True)
    assert spec.predicate is not None
    p = predicate_literal(spec.predicate, bind(spec, event), catalogue)
    if spec.cls == "edge":
        # rising edge; strong previous: no edge on the first tick
        return _and([p, _previous_strong(p.negate())])
    return p.negate() if negated else p


# ----------------------------------------------------------------------------- rules


@dataclass(frozen=True)
class CompiledRule:
    """One rule as formulas: ``active`` is what the monitor evaluates."""

    index: int
    name: str
    latched: bool
    trigger: stl.Node  # level rule: the trigger's state; latched rule: when it fires
    condition: stl.Node  # the conjunction of the conditions (``true`` when there are none)
    exit: stl.Node | None  # when the until event fires (latched rules only)
    active: stl.Node

    def text(self) -> str:
        return str(self.active)


@dataclass(frozen=True)
class CompiledProgram:
    """Every rule's formula plus the one formula that joins them (``formula``)."""

    rules: tuple[CompiledRule, ...]
    formula: stl.Node
    commands: tuple[str, ...]  # the command events the program reads (canonical names)
    recheck_conditions_while_latched: bool = False

    @property
    def signals(self) -> tuple[str, ...]:
        """Every signal the program reads: sensed variables and ``command.<event>``."""
        return tuple(sorted(collect_signals(self.formula)))

    def text(self) -> str:
        """The formulas as plain STL text, one rule per line (``# <index> <name>`` first)."""
        return "\n".join(f"# rule {r.index + 1}: {r.name}\n{r.text()}" for r in self.rules)


def compile_rule(
    rule: ast.Rule, index: int, *, catalogue: Catalogue | None = None, recheck_conditions_while_latched: bool = False
) -> CompiledRule:
    cat = catalogue or default_catalogue()
    conds = []
    for c in rule.conditions:
        spec = cat.condition(c.name)
        if spec is None:  # pragma: no cover - checked before
            raise MudriveError(f"unknown condition {c.name!r}")
        lit = predicate_literal(spec.sensed, bind(spec, c), cat)
        conds.append(lit.negate() if c.negated else lit)
    condition = _and(conds)
    if rule.until is None:
        trigger = event_state(cat, rule.trigger)
        active = _and([trigger, condition])
        return CompiledRule(index, rule.name, False, trigger.yes, condition.yes, None, active.yes)
    trigger = event_fires(cat, rule.trigger)
    exit_ = event_fires(cat, rule.until)
    stay = exit_.negate()
    start = _and([trigger, condition, stay])
    hold = _and([stay, condition]) if recheck_conditions_while_latched else stay
    active_node = stl.Since(hold.yes, start.yes)
    return CompiledRule(index, rule.name, True, trigger.yes, condition.yes, exit_.yes, active_node)


def compile_program(
    program: ast.Program, *, catalogue: Catalogue | None = None, recheck_conditions_while_latched: bool = False
) -> CompiledProgram:
    """Compile a checked program (``mudrive.check`` first: names are assumed known)."""
    cat = catalogue or default_catalogue()
    rules = tuple(
        compile_rule(r, i, catalogue=cat, recheck_conditions_while_latched=recheck_conditions_while_latched)
        for i, r in enumerate(program.rules)
    )
    formula = rules[0].active
    for r in rules[1:]:
        formula = stl.And(formula, r.active)
    commands = []
    for r in program.rules:
        for ev in (r.trigger, r.until):
            if isinstance(ev, ast.Event | ast.Until):
                spec = cat.event(ev.name)
                if spec is not None and spec.cls == "command" and spec.name not in commands:
                    commands.append(spec.name)
    return CompiledProgram(rules, formula, tuple(commands), recheck_conditions_while_latched)


# ----------------------------------------------------------------------------- the monitor


def encoder_for(catalogue: Catalogue, signal: str) -> Callable[[Any], float]:
    """How a sensed value becomes the float the monitor reads (bool 0/1, enum index)."""
    spec = catalogue.sensed_variable(signal)
    if spec is not None and spec.type == "enum":
        index = {v: float(i) for i, v in enumerate(spec.enum or ())}
        return index.__getitem__
    return float


class ProgramMonitor:
    """One online monitor for a whole compiled program: every rule's value at each tick.

    It runs ``stlrobust.PastMonitor`` over the rules' formulas (one output per rule; equal
    sub-formulas of different rules are evaluated once). The formulas are past-time only,
    so a rule's value at tick k is final when k is seen, and ``update`` and ``evaluate``
    agree tick by tick. Each node keeps a bounded state (the previous value for
    ``previous``, the running value of ``since``), so a tick costs the same at the start
    of a run and an hour into it, and memory does not grow with the run.

    ``signals`` fixes the order of the values ``update`` takes (default: first
    appearance in the formulas); the interpreter passes the order in which it reads the
    state, so that no reordering happens per tick.
    """

    def __init__(self, compiled: CompiledProgram, *, signals: Sequence[str] | None = None) -> None:
        self.compiled = compiled
        self._mon = PastMonitor([r.active for r in compiled.rules], signals=signals)
        self.past = self._mon  # the stlrobust monitor itself (its update_holds is the per-tick call)
        self.signals: tuple[str, ...] = self._mon.signals
        self._update_holds = self._mon.update_holds

    def __len__(self) -> int:
        return len(self._mon)

    @property
    def nodes(self) -> int:
        """Formula nodes the monitor evaluates per tick (equal sub-formulas counted once)."""
        return self._mon.nodes

    def reset(self) -> None:
        self._mon.reset()

    def error(self, exc: Exception, time_s: float) -> MudriveRuntimeError:
        """The interpreter's error for an input ``update`` refused (``exc``, stlrobust's)."""
        k = len(self._mon)
        if isinstance(exc, TraceError) and exc.signal == "time" and "not after" in exc.message:
            return MudriveRuntimeError(
                f"tick {k}: time {time_s!r} s is not after the previous tick ({self._mon.last_time!r} s)",
                hint="call reset() to start a new run",
            )
        return MudriveRuntimeError(f"tick {k}: {getattr(exc, 'message', exc)}")

    def update_holds(self, time_s: float, values: Sequence[float]) -> bytes:
        """Add one tick (``values`` in ``self.signals`` order); one byte per rule, 1 where
        the rule's formula holds (robustness > 0) at this tick."""
        try:
            key = self._update_holds(time_s, values)
        except ValueError as exc:
            raise self.error(exc, time_s) from None
        return key

    def update(self, time_s: float, values: Sequence[float]) -> np.ndarray:
        """Add one tick (``values`` in ``self.signals`` order); the robustness of every rule."""
        self.update_holds(time_s, values)
        return self._mon.latest.copy()

    def evaluate(self, times: np.ndarray, columns: np.ndarray) -> np.ndarray:
        """A whole run at once (``columns``: (len(signals), n)); an (n, n_rules) array.

        Independent of the online state: the batch form of ``update`` for replays."""
        try:
            return self._mon.evaluate(times, columns)
        except ValueError as exc:
            raise MudriveRuntimeError(str(getattr(exc, "message", exc))) from None
