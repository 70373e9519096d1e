"""A literal reference interpreter, written from docs/interpreter.md (the test oracle).

Plain Python, one tick at a time, no stlrobust: predicates are compared directly on the
sensed state, edges by remembering each predicate's value at the previous tick, latches by
a flag per rule. It reads the catalogue's data (predicates, ``sets``, ``requests``) itself
rather than going through the interpreter's helpers, so the two implementations share
only the catalogue and the AST.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from mudrive import ast
from mudrive.catalogue import default_catalogue
from mudrive.parameters import PARAMETER_UNITS, Manoeuvre, ManoeuvreRequest, PlannerParameters

CAT = default_catalogue()


def _values(spec: Any, call: ast.Call) -> dict[str, Any]:
    """Bind positional arguments to parameter names (§1: enum aliases resolved)."""
    out = {}
    for p, a in zip(spec.params, call.args):
        v = a.value
        if p.type == "enum":
            v = p.resolve_enum(v)
        elif p.type == "integer":
            v = int(v)
        out[p.name] = v
    return out


def _operand(op: Any, values: dict[str, Any]) -> Any:
    if op is None:
        return None
    return values[op.param] if op.param is not None else op.const


def _holds(pred: Any, values: dict[str, Any], state: Any) -> bool:
    """§2: ``sensed comparison operand`` on the state, exactly (inclusive <= and >=)."""
    if pred.comparison == "always":
        return True
    x = getattr(state, pred.sensed)
    y = _operand(pred.operand, values)
    if pred.comparison == "<=":
        return x <= y
    if pred.comparison == ">=":
        return x >= y
    return x == y


@dataclass
class Tick:
    parameters: PlannerParameters
    manoeuvres: tuple[ManoeuvreRequest, ...]
    active: tuple[int, ...]
    switched_on: tuple[int, ...]
    switched_off: tuple[int, ...]
    conflicts: frozenset[tuple[str, int, int, Any, Any]]  # (parameter, winner, loser, winner value, loser value)


@dataclass
class ReferenceInterpreter:
    program: ast.Program
    defaults: PlannerParameters
    policy: str = "last_writer"
    recheck_conditions_while_latched: bool = False
    _prev_pred: dict[Any, bool] = field(default_factory=dict)
    _latched: dict[int, bool] = field(default_factory=dict)
    _prev_active: tuple[int, ...] = ()

    # §3 events
    def _pred_now(self, key: Any, pred: Any, values: dict[str, Any], state: Any) -> tuple[bool, bool | None]:
        now = _holds(pred, values, state)
        return now, self._prev_pred.get(key)

    def _event(self, ev: Any, state: Any, commands: set[str], *, level: bool, seen: dict) -> bool:
        if isinstance(ev, ast.Always):
            return True
        spec = CAT.event(ev.name)
        if spec.cls == "command":
            return spec.name in commands
        values = _values(spec, ev)
        key = (spec.name, tuple(sorted(values.items())))
        now = _holds(spec.predicate, values, state)
        seen[key] = now
        if spec.cls == "edge" and not level:
            before = self._prev_pred.get(key)
            return now and before is False  # no edge on the first tick (nothing before it)
        if isinstance(ev, ast.Until) and ev.negated:
            return not now
        return now

    def step(self, state: Any, time_s: float, commands: set[str] = frozenset()) -> Tick:
        seen: dict[Any, bool] = {}
        commands = {CAT.event(c).name for c in commands}
        # every edge predicate is remembered each tick, whether or not a rule looked at it
        for r in self.program.rules:
            for ev in (r.trigger, r.until):
                if isinstance(ev, (ast.Event, ast.Until)):
                    spec = CAT.event(ev.name)
                    if spec.cls != "command":
                        values = _values(spec, ev)
                        seen[(spec.name, tuple(sorted(values.items())))] = _holds(spec.predicate, values, state)
        active = []
        for i, r in enumerate(self.program.rules):
            conds = all(
                _holds(CAT.condition(c.name).sensed, _values(CAT.condition(c.name), c), state) != c.negated
                for c in r.conditions
            )
            if r.until is None:
                on = self._event(r.trigger, state, commands, level=True, seen=seen) and conds
            else:
                fires = self._event(r.trigger, state, commands, level=False, seen=seen)
                exits = self._event(r.until, state, commands, level=False, seen=seen)
                was = self._latched.get(i, False)
                if was:
                    on = not exits and (conds or not self.recheck_conditions_while_latched)
                else:
                    on = fires and conds and not exits
                self._latched[i] = on
            if on:
                active.append(i)
        self._prev_pred = seen
        active_t = tuple(active)
        on_t = tuple(i for i in active_t if i not in self._prev_active)
        off_t = tuple(i for i in self._prev_active if i not in active_t)
        self._prev_active = active_t
        params, conflicts = self._parameters(active_t)
        manoeuvres = tuple(m for i in active_t for m in self._requests(i))
        return Tick(params, manoeuvres, active_t, on_t, off_t, conflicts)

    # §4 parameters
    def _writes(self, i: int) -> list[tuple[str, Any]]:
        out = []
        for a in self.program.rules[i].actions:
            spec = CAT.action(a.name)
            values = _values(spec, a)
            for s in spec.sets:
                name = s.parameter.format(**values)
                v = _operand(s.value, values)
                out.append((name, v if PARAMETER_UNITS[name] == "bool" else float(v)))
        return out

    def _requests(self, i: int) -> list[ManoeuvreRequest]:
        rule = self.program.rules[i]
        out = []
        for a in rule.actions:
            spec = CAT.action(a.name)
            if spec.requests is None:
                continue
            values = _values(spec, a)
            times = _operand(spec.requests.times, values)
            target = _operand(spec.requests.target, values)
            out.append(
                ManoeuvreRequest(
                    spec.requests.manoeuvre,
                    _operand(spec.requests.direction, values),
                    1 if times is None else int(times),
                    rule.name,
                    None if target is None else Manoeuvre(target),
                )
            )
        return out

    def _parameters(self, active: tuple[int, ...]) -> tuple[PlannerParameters, frozenset]:
        values = self.defaults.to_dict()
        owner: dict[str, int] = {}
        conflicts = set()
        written: dict[str, dict[int, Any]] = {}
        for i in active:
            for name, v in self._writes(i):
                written.setdefault(name, {})[i] = v  # within a rule the later action wins
        for name, by_rule in written.items():
            smaller_is_safer = name.endswith("_kmh") or name.endswith("_speed_ratio") or name.startswith("allow_")

            def new_wins(old: Any, v: Any) -> bool:
                if self.policy == "last_writer":
                    return True
                return (v < old) if smaller_is_safer else (v > old)

            for i, v in by_rule.items():
                if name not in owner:
                    values[name], owner[name] = v, i
                elif values[name] == v:
                    owner[name] = i
                elif new_wins(values[name], v):
                    values[name], owner[name] = v, i
            # every pair of rules active together that wrote different values
            rules = list(by_rule.items())
            for a, (i, vi) in enumerate(rules):
                for j, vj in rules[a + 1 :]:
                    if vi != vj:
                        conflicts.add((name, j, i, vj, vi) if new_wins(vi, vj) else (name, i, j, vi, vj))
        return PlannerParameters(**values), frozenset(conflicts)


def conflicts_of(decision: Any) -> frozenset:
    """The interpreter's conflicts in the reference's form."""
    return frozenset((c.parameter, c.winner, c.loser, c.winner_value, c.loser_value) for c in decision.conflicts)


__all__ = ["ReferenceInterpreter", "Tick", "conflicts_of"]
