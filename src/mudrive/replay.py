"""Replay a μDrive program over a recorded run: the timeline of activations and parameters.

``replay(program, states, time_s)`` runs the interpreter over a whole run in one batch
(the same monitor as ``Interpreter.step``, fed all ticks at once: docs/interpreter.md §5)
and returns a ``Timeline``:

* ``active``: an (n, n_rules) bool array, rule activity per tick;
* ``parameters``: every planner parameter as a column of per-tick values;
* ``segments()``: the maximal runs of ticks with one set of active rules, each with its
  parameters, manoeuvres and conflicts (what ``mudrive replay`` prints);
* ``switches()``: every tick where a rule switched on or off;
* ``decision(k)``: the ``Decision`` that ``step`` gives at tick k.

``states`` is a sequence of ``SensedState`` or a mapping of columns
(``{"front_vehicle_distance_m": array, ...}``, e.g. ``mudrive.state.lawbreaker_columns``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import ast
from .compile_rules import MudriveRuntimeError
from .interpreter import Decision, Interpreter, Policy
from .parameters import APOLLO_9_DEFAULTS, PARAMETER_UNITS, PlannerParameters
from .state import FIELD_NAMES, SensedState

__all__ = ["replay", "Timeline", "Segment", "Switch", "DEFAULT_DT_S"]

# the planning loop rate is 10 Hz (Apollo's FLAGS_planning_loop_rate)
DEFAULT_DT_S = 0.1


@dataclass(frozen=True, slots=True)
class Switch:
    tick: int
    time_s: float
    rule: int
    name: str
    on: bool


@dataclass(frozen=True, slots=True)
class Segment:
    """Ticks ``start`` .. ``end - 1`` share one set of active rules."""

    start: int
    end: int
    start_s: float
    end_s: float  # time of the last tick of the segment
    decision: Decision

    def to_dict(self, defaults: PlannerParameters) -> dict[str, Any]:
        d = self.decision
        params = d.parameters.to_dict()
        base = defaults.to_dict()
        return {
            "start_tick": self.start,
            "end_tick": self.end - 1,
            "start_s": self.start_s,
            "end_s": self.end_s,
            "active": [{"rule": i, "name": d.rule_names[i]} for i in d.active],
            "switched_on": list(d.switched_on),
            "switched_off": list(d.switched_off),
            "parameters": {
                k: {"value": v, "unit": PARAMETER_UNITS[k], "set_by": d.set_by.get(k)}
                for k, v in params.items()
                if v != base[k]
            },
            "manoeuvres": [m.kind.value if m.direction is None else f"{m.kind.value}({m.direction}, {m.times})" for m in d.manoeuvres],
            "conflicts": [c.message for c in d.conflicts],
        }


class Timeline:
    """The result of ``replay`` (immutable arrays; see the module docstring)."""

    def __init__(self, interpreter: Interpreter, time_s: np.ndarray, active: np.ndarray) -> None:
        self.interpreter = interpreter
        self.time_s = time_s
        self.active = active
        self.active.setflags(write=False)
        self.time_s.setflags(write=False)
        self.rule_names = interpreter.rule_names
        self.defaults = interpreter.defaults
        n = len(time_s)
        # ticks where the set of active rules changes (tick 0 always starts a segment)
        changed = np.ones(n, dtype=bool)
        if n > 1:
            changed[1:] = np.any(active[1:] != active[:-1], axis=1)
        self._starts = np.flatnonzero(changed)
        # each distinct set of active rules is resolved once (segments index into them)
        packed = np.packbits(active[self._starts], axis=1) if active.shape[1] else np.zeros((len(self._starts), 1), np.uint8)
        uniq, self._set_of = np.unique(packed, axis=0, return_inverse=True)
        self._set_of = self._set_of.reshape(-1)
        rows = np.unpackbits(uniq, axis=1, count=active.shape[1]).astype(bool) if active.shape[1] else uniq
        self._unique_sets = [tuple(np.flatnonzero(r).tolist()) for r in rows]
        self._unique_resolved = [interpreter.resolve(a) for a in self._unique_sets]
        self._params: dict[str, np.ndarray] | None = None

    def _set(self, s: int) -> tuple[int, ...]:
        return self._unique_sets[self._set_of[s]]

    def __len__(self) -> int:
        return len(self.time_s)

    @property
    def parameters(self) -> Mapping[str, np.ndarray]:
        """Every planner parameter as an array of per-tick values (None -> NaN)."""
        if self._params is None:
            lengths = np.diff(np.append(self._starts, len(self.time_s)))
            out = {}
            for name in PARAMETER_UNITS:
                values = [getattr(r.parameters, name) for r in self._unique_resolved]
                if PARAMETER_UNITS[name] == "bool":
                    per_set = np.array(values, dtype=bool)
                else:
                    per_set = np.array([np.nan if v is None else v for v in values], dtype=np.float64)
                arr = np.repeat(per_set[self._set_of], lengths)
                arr.setflags(write=False)
                out[name] = arr
            self._params = out
        return self._params

    def _segment_index(self, k: int) -> int:
        if not 0 <= k < len(self.time_s):
            raise IndexError(f"tick {k} is outside the run (0..{len(self.time_s) - 1})")
        return int(np.searchsorted(self._starts, k, side="right") - 1)

    def decision(self, k: int) -> Decision:
        """The decision ``Interpreter.step`` gives at tick ``k``."""
        s = self._segment_index(k)
        active = self._set(s)
        if k == self._starts[s]:
            prev = self._set(s - 1) if s > 0 else ()
            on = tuple(i for i in active if i not in prev)
            off = tuple(i for i in prev if i not in active)
        else:
            on = off = ()
        r = self._unique_resolved[self._set_of[s]]
        return Decision(
            k, float(self.time_s[k]), r.parameters, r.manoeuvres, active, on, off, r.conflicts, r.set_by, self.rule_names
        )

    def segments(self) -> tuple[Segment, ...]:
        ends = np.append(self._starts[1:], len(self.time_s))
        return tuple(
            Segment(int(a), int(b), float(self.time_s[a]), float(self.time_s[b - 1]), self.decision(int(a)))
            for a, b in zip(self._starts, ends)
        )

    def switches(self) -> tuple[Switch, ...]:
        out = []
        for s in self._starts:
            d = self.decision(int(s))
            for i in d.switched_on:
                out.append(Switch(int(s), d.time_s, i, self.rule_names[i], True))
            for i in d.switched_off:
                out.append(Switch(int(s), d.time_s, i, self.rule_names[i], False))
        return tuple(out)

    def on_ticks(self, rule: int) -> tuple[int, ...]:
        """The ticks at which ``rule`` switched on."""
        col = self.active[:, rule]
        prev = np.concatenate(([False], col[:-1]))
        return tuple(np.flatnonzero(col & ~prev).tolist())

    def off_ticks(self, rule: int) -> tuple[int, ...]:
        """The ticks at which ``rule`` switched off (the first inactive tick)."""
        col = self.active[:, rule]
        prev = np.concatenate(([False], col[:-1]))
        return tuple(np.flatnonzero(~col & prev).tolist())

    def to_dict(self) -> dict[str, Any]:
        return {
            "rules": [{"rule": i, "name": n} for i, n in enumerate(self.rule_names)],
            "ticks": len(self.time_s),
            "policy": self.interpreter.policy,
            "segments": [s.to_dict(self.defaults) for s in self.segments()],
        }


def _columns_of_states(states: Sequence[SensedState], names: Sequence[str]) -> dict[str, list[Any]]:
    out = {}
    for name in names:
        out[name] = [getattr(s, name) for s in states]
    return out


def replay(
    program: ast.Program | str | Interpreter,
    states: Sequence[SensedState] | Mapping[str, Any],
    time_s: Sequence[float] | np.ndarray | None = None,
    *,
    dt_s: float = DEFAULT_DT_S,
    commands: Mapping[str, Any] | Sequence[Any] | None = None,
    defaults: PlannerParameters = APOLLO_9_DEFAULTS,
    policy: Policy = "last_writer",
    recheck_conditions_while_latched: bool = False,
) -> Timeline:
    """Run ``program`` over a whole run; see the module docstring.

    ``time_s``: the tick times in seconds (default: ``k * dt_s``). ``commands``: either a
    mapping ``{command event: per-tick flags}`` or one iterable of command names per tick.
    """
    if isinstance(program, Interpreter):
        interp = program
    else:
        interp = Interpreter(
            program, defaults, policy=policy, recheck_conditions_while_latched=recheck_conditions_while_latched
        )
    if isinstance(states, Mapping):
        columns: Mapping[str, Any] = states
        n = len(next(iter(states.values()))) if states else (0 if time_s is None else len(time_s))
    else:
        states = list(states)
        for i, s in enumerate(states):
            if not isinstance(s, SensedState):
                states[i] = SensedState.from_mapping(s, index=i) if isinstance(s, Mapping) else _bad_state(i, s)
        n = len(states)
        wanted = [name for name in interp.signals if name in FIELD_NAMES]
        columns = _columns_of_states(states, wanted)
    t = np.arange(n, dtype=np.float64) * float(dt_s) if time_s is None else np.array(time_s, dtype=np.float64)
    if t.shape != (n,):
        raise MudriveRuntimeError(f"time_s has {t.shape[0] if t.ndim else 0} stamps for {n} states")
    cmd_columns: Mapping[str, Any] | None
    if commands is None or isinstance(commands, Mapping):
        cmd_columns = commands
    else:
        # one pass over the ticks; most ticks inject nothing
        cols: dict[str, np.ndarray] = {}
        count = 0
        for k, tick in enumerate(commands):
            count += 1
            if not tick:
                continue
            for c in (tick,) if isinstance(tick, str) else tick:
                col = cols.get(c)
                if col is None:
                    col = cols[c] = np.zeros(n, dtype=bool)
                if k < n:
                    col[k] = True
        if count != n:
            raise MudriveRuntimeError(f"commands has {count} ticks for {n} states")
        cmd_columns = cols
    active = interp.activity(t, columns, cmd_columns)
    return Timeline(interp, t, active)


def _bad_state(i: int, s: Any) -> SensedState:
    raise MudriveRuntimeError(f"state {i}: expected a mudrive.SensedState or a mapping, got {type(s).__name__}")
