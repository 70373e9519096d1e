"""The μDrive interpreter a planner embeds: sensed state in, planner parameters out, per tick.

::

    interp = mudrive.Interpreter(program, defaults=APOLLO_9_DEFAULTS)
    decision = interp.step(state, time_s)            # once per planning tick
    decision = interp.step(state, time_s, commands={"stopping"})   # a user command this tick
    decision.parameters.cruise_speed_mps              # every effective parameter
    decision.manoeuvres                               # stop / launch / wait / change lane ...
    interp.reset()                                    # a new run

Semantics (docs/interpreter.md):

1. Rule activity comes from one online monitor over the program's stlrobust formulas
   (``mudrive.compile_rules``: ``stlrobust.PastMonitor``, one output per rule): level
   rules (no ``until``) are active while their trigger's state and every condition hold;
   latched rules (``until``) switch on when the trigger fires with the conditions true
   and stay on until the exit event fires (the tick it fires they are off).
2. Parameters are rebuilt from ``defaults`` on every tick, then the actions of the active
   rules are overlaid in program order. Under ``policy="last_writer"`` (the default, the
   backend's sequential ``Update_real``) the later rule wins; under
   ``policy="most_conservative"`` the safer value wins (``CONSERVATIVE``). Two active rules
   writing different values to one parameter give a ``Conflict`` naming both.
3. Manoeuvre actions (``stop``, ``launch``, ``wait``, ``change_lane``, ``borrow_lane``, ...)
   are requests held while their rule is active, in program order.

Deterministic, no I/O, no clock: the caller gives every time stamp. The decision for a
given set of active rules is computed once and shared (decisions are immutable).
"""

from __future__ import annotations

import math
import operator
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Literal, NamedTuple

import numpy as np

from . import ast
from .catalogue import Catalogue, default_catalogue
from .checker import bind, check, effects, operand_value
from .compile_rules import (
    CompiledProgram,
    MudriveRuntimeError,
    ProgramMonitor,
    command_signal,
    compile_program,
    encoder_for,
)
from .errors import Diagnostic
from .parameters import APOLLO_9_DEFAULTS, PARAMETER_UNITS, Manoeuvre, ManoeuvreRequest, PlannerParameters
from .state import SensedState

__all__ = [
    "Interpreter",
    "Decision",
    "Conflict",
    "Policy",
    "POLICIES",
    "CONSERVATIVE",
    "MudriveRuntimeError",
]

Policy = Literal["last_writer", "most_conservative"]
POLICIES: tuple[str, ...] = ("last_writer", "most_conservative")

_FIELDS: tuple[str, ...] = tuple(PARAMETER_UNITS)
_new_tuple = tuple.__new__


def _enum_codes(cat: Catalogue, name: str) -> dict[str, float]:
    spec = cat.sensed_variable(name)
    return {v: float(i) for i, v in enumerate(spec.enum or ())} if spec is not None else {}


def _conservative_rule(name: str) -> str:
    """How ``most_conservative`` picks among writers of one parameter: ``min`` or ``max``.

    Speeds and speed ratios (``*_nudge_speed_ratio``: 1 = no slow-down) take the minimum;
    distances, time buffers, and the weather reduction / expansion fractions (larger =
    slower, farther) take the maximum; a permission (``allow_*``) takes the minimum, so a
    rule that forbids wins (docs/interpreter.md §4).
    """
    if name.endswith("_kmh") or name.endswith("_speed_ratio") or name.startswith("allow_"):
        return "min"
    return "max"


CONSERVATIVE: Mapping[str, str] = MappingProxyType({name: _conservative_rule(name) for name in _FIELDS})


# ----------------------------------------------------------------------------- results


@dataclass(frozen=True, slots=True)
class Conflict:
    """Two active rules wrote different values to one parameter at this tick.

    ``winner`` / ``loser`` are rule indices (0-based, program order; names may repeat).
    """

    parameter: str
    winner: int
    winner_name: str
    winner_value: Any
    loser: int
    loser_name: str
    loser_value: Any
    policy: str

    @property
    def message(self) -> str:
        unit = PARAMETER_UNITS.get(self.parameter, "")
        unit = "" if unit in ("bool", "ratio") else f" {unit}"
        how = "last writer in program order" if self.policy == "last_writer" else "most conservative value"
        return (
            f"rules {self.loser + 1} ({self.loser_name!r}) and {self.winner + 1} ({self.winner_name!r}) both set "
            f"{self.parameter} ({_show(self.loser_value)}{unit} vs {_show(self.winner_value)}{unit}); "
            f"rule {self.winner + 1} wins ({how})"
        )

    def __str__(self) -> str:
        return self.message

    def to_dict(self) -> dict[str, Any]:
        return {
            "parameter": self.parameter,
            "winner": {"rule": self.winner, "name": self.winner_name, "value": self.winner_value},
            "loser": {"rule": self.loser, "name": self.loser_name, "value": self.loser_value},
            "policy": self.policy,
            "message": self.message,
        }


def _show(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):  # numpy's float64 too, whose repr is np.float64(...) under numpy 2
        return str(int(value)) if value.is_integer() else repr(float(value))
    return repr(value)


class Decision(NamedTuple):
    """What the planner reads at one tick (immutable; a named tuple, so it is cheap to build).

    * ``parameters``: every effective planner parameter (units in the field names; ``units``
      maps each field to its unit);
    * ``manoeuvres``: the requests of the active rules, in program order;
    * ``active``: the indices (0-based, program order) of the active rules;
      ``switched_on`` / ``switched_off``: the rules that became active / inactive at this
      tick; ``conflicts``: parameters that two active rules set to different values;
    * ``set_by``: parameter -> the index of the rule whose value is in ``parameters``
      (parameters no rule set keep the default and are absent).
    """

    tick: int
    time_s: float
    parameters: PlannerParameters
    manoeuvres: tuple[ManoeuvreRequest, ...]
    active: tuple[int, ...]
    switched_on: tuple[int, ...]
    switched_off: tuple[int, ...]
    conflicts: tuple[Conflict, ...]
    set_by: Mapping[str, int]
    rule_names: tuple[str, ...]

    @property
    def units(self) -> Mapping[str, str]:
        return PARAMETER_UNITS

    @property
    def active_names(self) -> tuple[str, ...]:
        return tuple(self.rule_names[i] for i in self.active)

    def requests(self, kind: Manoeuvre | str) -> tuple[ManoeuvreRequest, ...]:
        """The manoeuvre requests of one kind (``decision.requests("stop")``)."""
        kind = Manoeuvre(kind)
        return tuple(m for m in self.manoeuvres if m.kind is kind)

    def to_dict(self) -> dict[str, Any]:
        return {
            "tick": self.tick,
            "time_s": self.time_s,
            "parameters": {
                name: {"value": value, "unit": PARAMETER_UNITS[name], "set_by": self.set_by.get(name)}
                for name, value in self.parameters.to_dict().items()
            },
            "manoeuvres": [_request_dict(m) for m in self.manoeuvres],
            "active": [{"rule": i, "name": self.rule_names[i]} for i in self.active],
            "switched_on": list(self.switched_on),
            "switched_off": list(self.switched_off),
            "conflicts": [c.to_dict() for c in self.conflicts],
        }


def _request_dict(m: ManoeuvreRequest) -> dict[str, Any]:
    return {
        "kind": m.kind.value,
        "direction": m.direction,
        "times": m.times,
        "rule": m.rule,
        "target": None if m.target is None else m.target.value,
    }


@dataclass(frozen=True, slots=True)
class _Resolved:
    """The part of a decision that depends only on the set of active rules."""

    parameters: PlannerParameters
    manoeuvres: tuple[ManoeuvreRequest, ...]
    conflicts: tuple[Conflict, ...]
    set_by: Mapping[str, int]


# ----------------------------------------------------------------------------- interpreter


@dataclass(frozen=True)
class _RuleEffects:
    writes: tuple[tuple[str, Any], ...]  # (PlannerParameters field, value), action order
    requests: tuple[ManoeuvreRequest, ...]


def _rule_effects(cat: Catalogue, rule: ast.Rule) -> _RuleEffects:
    writes: list[tuple[str, Any]] = []
    requests: list[ManoeuvreRequest] = []
    for action in rule.actions:
        spec = cat.action(action.name)
        assert spec is not None  # the program was checked
        for eff in effects(spec, action):
            if eff.target.startswith("manoeuvre:"):
                continue
            value = eff.value
            if PARAMETER_UNITS[eff.target] != "bool":
                value = float(value)
            writes.append((eff.target, value))
        req = spec.requests
        if req is not None:
            values = bind(spec, action)
            direction = operand_value(req.direction, values)
            times = operand_value(req.times, values)
            target = operand_value(req.target, values)
            requests.append(
                ManoeuvreRequest(
                    kind=req.manoeuvre,
                    direction=direction,
                    times=1 if times is None else int(times),
                    rule=rule.name,
                    target=None if target is None else Manoeuvre(target),
                )
            )
    return _RuleEffects(tuple(writes), tuple(requests))


class Interpreter:
    """Runs a μDrive program tick by tick (see the module docstring).

    Args:
        program: a ``mudrive.ast.Program`` or μDrive text; it is checked first
            (``MudriveCheckError`` on errors; warnings are kept in ``warnings``).
        defaults: the baseline every tick starts from (default: Apollo 9.0's).
        policy: ``"last_writer"`` (default) or ``"most_conservative"``.
        recheck_conditions_while_latched: a latched rule also switches off as soon as one
            of its conditions stops holding (default False: conditions guard the switch-on
            only, docs/interpreter.md §3).
        catalogue: the catalogue to resolve names against (default: the shipped one).
    """

    def __init__(
        self,
        program: ast.Program | str,
        defaults: PlannerParameters = APOLLO_9_DEFAULTS,
        *,
        policy: Policy = "last_writer",
        recheck_conditions_while_latched: bool = False,
        catalogue: Catalogue | None = None,
    ) -> None:
        if isinstance(program, str):
            # the parser loads Lark and the grammar: only for a program given as text
            from .parser import parse

            program = parse(program)
        if not isinstance(program, ast.Program):
            raise TypeError(f"Interpreter expects a mudrive Program or μDrive text, got {type(program).__name__}")
        if not isinstance(defaults, PlannerParameters):
            raise TypeError(f"defaults must be a PlannerParameters, got {type(defaults).__name__}")
        if policy not in POLICIES:
            raise MudriveRuntimeError(f"unknown policy {policy!r}", hint="expected one of " + ", ".join(POLICIES))
        cat = catalogue or default_catalogue()
        self.warnings: tuple[Diagnostic, ...] = check(program, catalogue=cat)
        self.program = program
        self.defaults = defaults
        self.policy: str = policy
        self.catalogue = cat
        self.compiled: CompiledProgram = compile_program(
            program, catalogue=cat, recheck_conditions_while_latched=recheck_conditions_while_latched
        )
        self.rule_names: tuple[str, ...] = tuple(r.name for r in program.rules)
        self._effects = tuple(_rule_effects(cat, r) for r in program.rules)
        self._defaults_tuple = tuple(getattr(defaults, f) for f in _FIELDS)
        self._field_index = {f: i for i, f in enumerate(_FIELDS)}
        # the monitor takes the values in the order the state is read: the sensed variables
        # (one C-level attrgetter for all of them; flags go in as Python bools, which numpy
        # stores as 1.0 / 0.0), then the command signals (0 unless injected this tick)
        read = self.compiled.signals
        self._commands = {command_signal(c): c for c in self.compiled.commands}
        state_names = [name for name in read if name not in self._commands]
        command_names = [name for name in read if name in self._commands]
        self._monitor = ProgramMonitor(self.compiled, signals=state_names + command_names)
        self.signals = self._monitor.signals
        self._getter = operator.attrgetter(*state_names) if state_names else None
        self._single = len(state_names) == 1
        # the enum words become their codes (the index in the catalogue's value list)
        self._enum_slots = tuple(
            (j, _enum_codes(cat, name))
            for j, name in enumerate(state_names)
            if (spec := cat.sensed_variable(name)) is not None and spec.type == "enum"
        )
        self._no_commands = [0.0] * len(command_names)
        self._command_slots = {self._commands[name]: len(state_names) + i for i, name in enumerate(command_names)}
        self._plain = len(state_names) > 1 and not self._enum_slots and not command_names
        self._holds = self._monitor.past.update_holds
        # active rules by the bytes of the monitor's "rho > 0" vector: (active tuple, resolved)
        self._by_key: dict[bytes, tuple[tuple[int, ...], _Resolved]] = {}
        self._cache: dict[tuple[int, ...], _Resolved] = {}
        self._command_names = {
            name: spec.name
            for spec in cat.events
            if spec.cls == "command"
            for name in (spec.name, *spec.aliases)
        }
        self.reset()

    # ------------------------------------------------------------------ run
    def reset(self) -> None:
        """Forget the run: the next ``step`` is tick 0 (no edge fires on it)."""
        self._monitor.reset()
        self._active: tuple[int, ...] = ()
        self._tick = 0

    @property
    def tick(self) -> int:
        """How many ticks this run has seen."""
        return self._tick

    def step(self, state: SensedState | Mapping[str, Any], time_s: float, commands: Iterable[str] = ()) -> Decision:
        """Evaluate one tick: ``state`` sensed at ``time_s`` seconds (strictly increasing).

        ``commands``: the command events injected at this tick (``"stopping"``,
        ``"launching_vehicle"`` or its alias ``"launch"``, ...); each is a one-tick pulse.
        """
        if type(state) is not SensedState:
            state = self._coerce_state(state)
        if type(time_s) is not float:
            time_s = self._time(time_s)
        # the state in the monitor's signal order: a tuple straight from the attrgetter
        # when there is nothing to encode (no enum word, no command slot)
        values = self._getter(state) if self._plain else self._read(state)
        if commands:
            values = self._set_commands(values, commands)
        try:
            key = self._holds(time_s, values)
        except ValueError as exc:  # stlrobust's TraceError: the time stamp (states hold no NaN)
            raise self._time_error(exc, time_s) from None
        hit = self._by_key.get(key)
        if hit is None:
            hit = self._resolve_key(key)
        active, parameters, manoeuvres, conflicts, set_by = hit
        prev = self._active
        if active is prev or active == prev:
            on = off = ()
        else:
            on = tuple(i for i in active if i not in prev)
            off = tuple(i for i in prev if i not in active)
        tick = self._tick
        self._active = active
        self._tick = tick + 1
        # tuple.__new__ directly: the named tuple's generated __new__ costs a Python call
        return _new_tuple(
            Decision, (tick, time_s, parameters, manoeuvres, active, on, off, conflicts, set_by, self.rule_names)
        )

    def _time(self, time_s: Any) -> float:
        try:
            return float(time_s)
        except (TypeError, ValueError):
            raise MudriveRuntimeError(f"tick {self._tick}: time_s must be a number, got {time_s!r}") from None

    def _time_error(self, exc: Exception, time_s: float) -> MudriveRuntimeError:
        if not math.isfinite(time_s):
            return MudriveRuntimeError(f"tick {self._tick}: time_s is {time_s!r}; time stamps must be finite")
        return self._monitor.error(exc, time_s)

    def _resolve_key(self, key: bytes) -> tuple[tuple[int, ...], Any, Any, Any, Any]:
        """The decision parts of a new truth vector of the rules (memoised by its bytes)."""
        active = tuple(i for i, b in enumerate(key) if b)
        res = self.resolve(active)
        hit = (active, res.parameters, res.manoeuvres, res.conflicts, res.set_by)
        if len(self._by_key) >= 4096:
            self._by_key.clear()
        self._by_key[key] = hit
        return hit

    def _read(self, state: SensedState) -> list[Any]:
        getter = self._getter
        if getter is None:
            values: list[Any] = []
        elif self._single:
            values = [getter(state)]
        else:
            values = list(getter(state))
        for j, codes in self._enum_slots:
            values[j] = codes[values[j]]
        if self._no_commands:
            values += self._no_commands
        return values

    def _set_commands(self, values: Any, commands: Iterable[str]) -> Any:
        if isinstance(commands, str):
            commands = (commands,)
        out = values
        for name in commands:
            canonical = self._command_names.get(name) if isinstance(name, str) else None
            if canonical is None:
                raise MudriveRuntimeError(
                    f"tick {self._tick}: unknown command event {name!r}",
                    hint="expected one of " + ", ".join(sorted(self._command_names)),
                )
            slot = self._command_slots.get(canonical)
            if slot is not None:
                if out is values:
                    out = list(values)  # the attrgetter's tuple, or a list read for this tick
                out[slot] = 1.0
        return out

    def _coerce_state(self, state: Any) -> SensedState:
        if isinstance(state, SensedState):
            return state
        if isinstance(state, Mapping):
            return SensedState.from_mapping(state, index=self._tick)
        raise MudriveRuntimeError(
            f"tick {self._tick}: expected a mudrive.SensedState (or a mapping of its fields), got {type(state).__name__}"
        )

    # ------------------------------------------------------------------ batch
    def activity(
        self,
        time_s: Any,
        columns: Mapping[str, Any],
        commands: Mapping[str, Any] | None = None,
    ) -> np.ndarray:
        """Rule activity over a whole run at once: an (n, n_rules) bool array.

        ``columns`` maps sensed-variable names to one value per tick (numbers, flags, enum
        words; a variable left out keeps its "nothing sensed" default); ``commands`` maps
        command events to per-tick flags. The same monitor as ``step``, fed in one batch;
        it does not touch the state of the current run.
        """
        t = np.asarray(time_s, dtype=np.float64)
        if t.ndim != 1 or t.shape[0] == 0:
            raise MudriveRuntimeError("time_s must be a non-empty one-dimensional sequence of seconds")
        bad = np.flatnonzero(~np.isfinite(t))
        if bad.size:
            raise MudriveRuntimeError(f"tick {int(bad[0])}: time {float(t[bad[0]])!r} s is not finite")
        back = np.flatnonzero(np.diff(t) <= 0)
        if back.size:
            i = int(back[0]) + 1
            raise MudriveRuntimeError(f"tick {i}: time {float(t[i])!r} s is not after the previous tick ({float(t[i - 1])!r} s)")
        n = t.shape[0]
        given: dict[str, np.ndarray] = {}
        for name, values in (commands or {}).items():
            canonical = self._command_names.get(name)
            if canonical is None:
                raise MudriveRuntimeError(
                    f"unknown command event {name!r}", hint="expected one of " + ", ".join(sorted(self._command_names))
                )
            given[canonical] = np.asarray(values, dtype=bool)
        matrix = np.zeros((len(self.signals), n))
        for j, name in enumerate(self.signals):
            if name in self._commands:
                col = given.get(self._commands[name])
                if col is not None:
                    matrix[j] = _column_of(col, n, name)
                continue
            matrix[j] = _sensed_column(self.catalogue, name, columns, n)
        rho = self._monitor.evaluate(t, matrix)
        return rho > 0.0

    # ------------------------------------------------------------------ parameters
    def resolve(self, active: tuple[int, ...]) -> _Resolved:
        """Parameters, manoeuvres and conflicts when exactly the rules ``active`` are on
        (indices in program order). Memoised: the answer depends on nothing else."""
        hit = self._cache.get(active)
        if hit is not None:
            return hit
        values = list(self._defaults_tuple)
        owner: dict[str, int] = {}
        conservative = self.policy == "most_conservative"
        # each active rule's value for each parameter it writes (within a rule the later action wins)
        writers: dict[str, dict[int, Any]] = {}
        for r in active:
            for field, value in self._effects[r].writes:
                writers.setdefault(field, {})[r] = value
        conflicts: list[Conflict] = []
        for field, by_rule in writers.items():
            pick = min if CONSERVATIVE[field] == "min" else max
            rules = list(by_rule.items())  # program order
            win_rule, win_value = rules[0]
            for j, (r, value) in enumerate(rules):
                if j and value == win_value:
                    win_rule = r  # equal values: the later rule owns it, no conflict
                elif j and (not conservative or pick(win_value, value) == value):
                    win_rule, win_value = r, value
                # every pair active together with different values, each with the winner
                # the policy picks between the two
                for earlier, old in rules[:j]:
                    if old == value:
                        continue
                    new_wins = not conservative or pick(old, value) == value
                    w, l = (r, earlier) if new_wins else (earlier, r)
                    wv, lv = (value, old) if new_wins else (old, value)
                    conflicts.append(Conflict(field, w, self.rule_names[w], wv, l, self.rule_names[l], lv, self.policy))
            values[self._field_index[field]] = win_value
            owner[field] = win_rule
        manoeuvres = tuple(m for r in active for m in self._effects[r].requests)
        res = _Resolved(PlannerParameters(*values), manoeuvres, tuple(conflicts), MappingProxyType(owner))
        if len(self._cache) >= 4096:  # bounded: a program with many rules can have many active sets
            self._cache.clear()
        self._cache[active] = res
        return res


def _column_of(values: Any, n: int, name: str) -> np.ndarray:
    arr = np.asarray(values)
    if arr.shape != (n,):
        raise MudriveRuntimeError(f"column {name!r} has shape {arr.shape}, expected ({n},)")
    return arr


_DEFAULT_STATE = SensedState()


def _sensed_column(cat: Catalogue, name: str, columns: Mapping[str, Any], n: int) -> np.ndarray:
    """The encoded column of one sensed variable (bool 0/1, enum index), NaN-checked."""
    if name == "front_obstacle_distance_m" and name not in columns:
        parts = [
            _sensed_column(cat, f, columns, n)
            for f in ("front_vehicle_distance_m", "front_pedestrian_distance_m", "front_static_obstacle_distance_m")
        ]
        return np.minimum.reduce(parts)
    if name not in columns:
        return np.full(n, encoder_for(cat, name)(getattr(_DEFAULT_STATE, name)), dtype=np.float64)
    arr = _column_of(columns[name], n, name)
    spec = cat.sensed_variable(name)
    if spec is not None and spec.type == "enum":
        index = {v: float(i) for i, v in enumerate(spec.enum or ())}
        words, inverse = np.unique(arr.astype(str), return_inverse=True)
        try:
            codes = np.array([index[str(w)] for w in words], dtype=np.float64)
        except KeyError as exc:
            raise MudriveRuntimeError(
                f"column {name!r}: {exc.args[0]!r} is not one of " + ", ".join(spec.enum or ())
            ) from None
        return codes[inverse.reshape(-1)]
    try:
        out = arr.astype(np.float64)
    except (TypeError, ValueError):
        raise MudriveRuntimeError(f"column {name!r} holds values that are not numbers") from None
    nan = np.flatnonzero(np.isnan(out))
    if nan.size:
        raise MudriveRuntimeError(f"tick {int(nan[0])}: sensed variable {name!r} is NaN", hint="use inf for 'nothing sensed'")
    return out
