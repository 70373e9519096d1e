"""Semantic checks of a μDrive program against the catalogue.

``diagnose(program)`` collects every diagnostic at once, each with its span (or JSON path);
``check(program)`` raises ``MudriveCheckError`` listing all of them when any is an error and
otherwise returns the warnings. What is checked (diagnostic ``code`` in brackets):

* names: every event, condition and action exists (``unknown-name``; the hint suggests the
  closest names and says when the name belongs to another kind);
* arity, types, ranges and enum values of the arguments (``arity``, ``type``, ``range``,
  ``enum``); values out of range are errors, never clamped;
* units (``unit``): a ratio written as a percentage number (``decrease_ratio(50)``) is an
  error with the fix; a speed below 1 km/h (``ego_speed_leq(0.5)``, wkyml/UDriver Rule.md)
  is a warning because it reads like m/s;
* negation (``negation``): only a state event can be negated in ``until`` (an edge or a
  one-tick command has no complement); negating a condition whose single argument is a
  boolean is a warning (write ``is_jam(false)``);
* rules that can never fire (``never-fires``, warning): the trigger's predicate and the
  conditions contradict each other (``is_jam(true) !is_jam(true)``, ``x <= 10`` and
  ``!x <= 20``);
* rules that fight over one parameter (``conflict``, warning): two rules that can be active
  in the same tick set one planner parameter to different values, or request clashing
  manoeuvres (stop and launch); the later rule wins (last writer in program order,
  docs/interpreter.md §4);
* duplicate rule names (``duplicate-name``, warning: they occur in the wild).

(The module is ``mudrive.checker``, not ``mudrive.check``: a submodule of that name would
replace the exported function ``mudrive.check`` as soon as it was imported.)

``bind(spec, call)`` turns a checked call's positional arguments into ``{param: value}`` with
canonical enum values; ``normalize(program)`` rewrites aliases to canonical names and enum
values (the form ``to_json`` and the schema use).
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from . import ast
from .catalogue import (
    ActionSpec,
    Catalogue,
    ConditionSpec,
    EventSpec,
    Kind,
    Operand,
    ParamSpec,
    Predicate,
    default_catalogue,
)
from .errors import Diagnostic, MudriveCheckError
from .parameters import Manoeuvre

__all__ = ["check", "diagnose", "bind", "operand_value", "normalize", "signature", "param_expectation", "effects", "Effect"]

def signature(spec: EventSpec | ConditionSpec | ActionSpec) -> str:
    """``follow_dist(distance_m)`` or ``stop``: how a call is written."""
    if not spec.params:
        return spec.name
    return f"{spec.name}({', '.join(p.name for p in spec.params)})"


def param_expectation(p: ParamSpec) -> str:
    if p.type == "bool":
        return f"{p.name}: true or false"
    if p.type == "enum":
        return f"{p.name}: one of {', '.join(p.enum or ())}"
    kind = "an integer" if p.type == "integer" else "a number"
    return f"{p.name}: {kind} in {p.range_text()}"


# ----------------------------------------------------------------------------- binding


def _coerce(p: ParamSpec, arg: Any) -> Any:
    """The checked value of one argument (assumes ``_arg_diagnostics`` found nothing)."""
    if p.type == "enum":
        return p.resolve_enum(arg.value)
    if p.type == "integer":
        return int(arg.value)
    return arg.value


def bind(spec: EventSpec | ConditionSpec | ActionSpec, call: ast.Call) -> dict[str, Any]:
    """``{param name: value}`` for a call that passed ``check`` (enum values canonical)."""
    return {p.name: _coerce(p, a) for p, a in zip(spec.params, call.args)}


def operand_value(operand: Operand | None, values: dict[str, Any]) -> Any:
    if operand is None:
        return None
    if operand.param is not None:
        return values[operand.param]
    return operand.const


# ----------------------------------------------------------------------------- argument checks


def _arg_diagnostics(spec: EventSpec | ConditionSpec | ActionSpec, call: ast.Call, kind: Kind) -> list[Diagnostic]:
    out: list[Diagnostic] = []
    if len(call.args) != len(spec.params):
        want = len(spec.params)
        out.append(
            Diagnostic(
                f"{kind} {call.name!r} takes {want} argument{'s' if want != 1 else ''}, got {len(call.args)}",
                call.span,
                "arity",
                expected=(signature(spec),),
                hint=("write it bare: " + spec.name) if want == 0 else "; ".join(param_expectation(p) for p in spec.params),
            )
        )
        return out
    for p, arg in zip(spec.params, call.args):
        d = _one_arg(spec, p, arg, kind)
        if d is not None:
            out.append(d)
    return out


def _one_arg(spec: Any, p: ParamSpec, arg: Any, kind: Kind) -> Diagnostic | None:
    where = f"{spec.name}({p.name})"
    span = arg.span
    if p.type in ("number", "integer"):
        if not isinstance(arg, ast.Number):
            return Diagnostic(
                f"{where} must be a number, got {_describe_arg(arg)}",
                span,
                "type",
                expected=(param_expectation(p),),
                hint="write the number without quotes or units" if isinstance(arg, ast.String) else None,
            )
        value = arg.value
        if p.type == "integer" and not float(value).is_integer():
            return Diagnostic(f"{where} must be an integer, got {value!r}", span, "type", expected=(param_expectation(p),))
        assert p.min is not None and p.max is not None  # the catalogue guarantees ranges
        if value < p.min or value > p.max:
            if p.unit == "ratio" and 1 < value <= 100:
                return Diagnostic(
                    f"{where} is a ratio (a fraction of 1), got {value!r}",
                    span,
                    "unit",
                    expected=(param_expectation(p),),
                    hint=f"write {value / 100!r} (or {value!r}% in DSL text)",
                )
            return Diagnostic(
                f"{where} = {value!r} is out of range {p.range_text()}",
                span,
                "range",
                expected=(param_expectation(p),),
                hint="values out of range are rejected, never clamped",
            )
        if p.unit == "km/h" and 0 < value < 1:
            return Diagnostic(
                f"{where} = {value!r} km/h is below walking pace; μDrive speeds are km/h",
                span,
                "unit",
                severity="warning",
                hint=f"if you meant {value!r} m/s, write {value * 3.6:.3g}",
            )
        return None
    if p.type == "bool":
        if isinstance(arg, ast.Bool):
            return None
        hint = "write true or false"
        if isinstance(arg, ast.Number) and arg.value in (0, 1):
            hint = f"write {'true' if arg.value else 'false'} instead of {arg.value!r}"
        return Diagnostic(f"{where} must be true or false, got {_describe_arg(arg)}", span, "type", expected=("true", "false"), hint=hint)
    # enum
    if isinstance(arg, ast.Word):
        if p.resolve_enum(arg.value) is not None:
            return None
        close = difflib.get_close_matches(arg.value, [*(p.enum or ()), *p.enum_aliases], n=3)
        return Diagnostic(
            f"{where}: {arg.value!r} is not one of the allowed values",
            span,
            "enum",
            expected=tuple(p.enum or ()),
            hint=f"did you mean {' or '.join(repr(c) for c in close)}?" if close else None,
        )
    hint = None
    if isinstance(arg, ast.String) and p.resolve_enum(arg.value) is not None:
        hint = f"write {arg.value} without quotes"
    return Diagnostic(f"{where} must be one of {', '.join(p.enum or ())}, got {_describe_arg(arg)}", span, "type", expected=tuple(p.enum or ()), hint=hint)


def _describe_arg(arg: Any) -> str:
    if isinstance(arg, ast.Number):
        return f"the number {arg.value!r}"
    if isinstance(arg, ast.Bool):
        return "a boolean"
    if isinstance(arg, ast.Word):
        return f"the word {arg.value!r}"
    return f"the string {arg.value!r}"


def _unknown(cat: Catalogue, kind: Kind, call: ast.Call) -> Diagnostic:
    close = difflib.get_close_matches(call.name, cat.names(kind, aliases=True), n=3, cutoff=0.6)
    others = cat.other_kinds_with(call.name, kind)
    role = {"event": "an event", "condition": "a condition", "action": "an action"}
    if call.name in ("and", "or", "not", "AND", "OR", "NOT"):
        hint = "conditions are ANDed by listing them; there is no 'or'; negate with a leading '!'"
    elif others:
        hint = f"{call.name!r} is {role[others[0]]}, not {role[kind]}"
    elif close:
        hint = f"did you mean {' or '.join(repr(c) for c in close)}?"
    else:
        hint = f"the catalogue has no {kind} of that name; `mudrive schema --names` lists them"
    return Diagnostic(f"unknown {kind} {call.name!r}", call.span, "unknown-name", hint=hint)


# ----------------------------------------------------------------------------- constraint reasoning


@dataclass
class _Var:
    """What a conjunction of literals allows one sensed variable to be."""

    lo: float = -math.inf
    lo_strict: bool = False
    hi: float = math.inf
    hi_strict: bool = False
    allowed: set[Any] | None = None  # bool / enum domains

    def empty(self) -> bool:
        if self.allowed is not None and not self.allowed:
            return True
        if self.lo > self.hi:
            return True
        return self.lo == self.hi and (self.lo_strict or self.hi_strict)


def _literal(pred: Predicate, values: dict[str, Any], negated: bool) -> tuple[str, str, Any] | None:
    if pred.comparison == "always" or pred.sensed is None:
        return None
    value = operand_value(pred.operand, values)
    cmp = pred.comparison
    if negated:
        cmp = {"<=": ">", ">=": "<", "==": "!="}[cmp]
    return pred.sensed, cmp, value


def _satisfiable(cat: Catalogue, literals: Iterable[tuple[str, str, Any]]) -> bool:
    state: dict[str, _Var] = {}
    for name, cmp, value in literals:
        sensed = cat.sensed_variable(name)
        var = state.get(name)
        if var is None:
            var = _Var()
            if sensed is not None and sensed.type == "bool":
                var.allowed = {True, False}
            elif sensed is not None and sensed.type == "enum":
                var.allowed = set(sensed.enum or ())
            else:
                var.lo = 0.0  # distances and speeds are never negative
            state[name] = var
        if var.allowed is not None:
            if cmp == "==":
                var.allowed &= {value}
            elif cmp == "!=":
                var.allowed -= {value}
        else:
            v = float(value)
            if cmp in ("<=", "<"):
                strict = cmp == "<"
                if v < var.hi or (v == var.hi and strict):
                    var.hi, var.hi_strict = v, strict
            elif cmp in (">=", ">"):
                strict = cmp == ">"
                if v > var.lo or (v == var.lo and strict):
                    var.lo, var.lo_strict = v, strict
        if var.empty():
            return False
    return True


# ----------------------------------------------------------------------------- effects


@dataclass(frozen=True)
class Effect:
    """What one action does: a planner field and its value, or a manoeuvre."""

    target: str  # a PlannerParameters field name, or "manoeuvre:<name>"
    value: Any
    action: ast.Action


_CLASHING_MANOEUVRES = [
    {Manoeuvre.STOP.value, Manoeuvre.LAUNCH.value},
    {Manoeuvre.CHANGE_LANE.value, Manoeuvre.LANE_FOLLOW.value},
    {Manoeuvre.BORROW_LANE.value, Manoeuvre.LANE_FOLLOW.value},
]


def effects(spec: ActionSpec, action: ast.Action) -> list[Effect]:
    values = bind(spec, action)
    out = [Effect(s.field_for(values), operand_value(s.value, values), action) for s in spec.sets]
    if spec.requests is not None:
        out.append(Effect(f"manoeuvre:{spec.requests.manoeuvre.value}", values, action))
    return out


def _show(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value)


# ----------------------------------------------------------------------------- the pass


@dataclass
class _RuleInfo:
    index: int
    rule: ast.Rule
    ok: bool
    literals: list[tuple[str, str, Any]]
    latched: bool
    effects: list[Effect]


def _lookup(cat: Catalogue, kind: Kind, call: ast.Call, out: list[Diagnostic]) -> tuple[Any, bool]:
    """The record for ``call`` (or None) and whether its arguments check; appends the diagnostics."""
    spec = cat.lookup(kind, call.name)
    if spec is None:
        out.append(_unknown(cat, kind, call))
        return None, False
    errs = _arg_diagnostics(spec, call, kind)
    out.extend(errs)
    return spec, not errs


def diagnose(program: ast.Program, *, catalogue: Catalogue | None = None) -> tuple[Diagnostic, ...]:
    """Every diagnostic of ``program`` (errors and warnings), in source order per rule."""
    cat = catalogue or default_catalogue()
    out: list[Diagnostic] = []
    infos: list[_RuleInfo] = []
    first_by_name: dict[str, ast.Rule] = {}
    for index, rule in enumerate(program.rules):
        before = len([d for d in out if d.severity == "error"])
        literals: list[tuple[str, str, Any]] = []
        rule_effects: list[Effect] = []
        # trigger
        if isinstance(rule.trigger, ast.Event):
            espec, args_ok = _lookup(cat, "event", rule.trigger, out)
            if args_ok and espec.predicate is not None:
                lit = _literal(espec.predicate, bind(espec, rule.trigger), False)
                if lit is not None:
                    literals.append(lit)
        # conditions
        for cond in rule.conditions:
            cspec, args_ok = _lookup(cat, "condition", cond, out)
            if cspec is None:
                continue
            if cond.negated and not cspec.negatable:
                out.append(Diagnostic(f"condition {cond.name!r} cannot be negated", cond.span, "negation"))
            elif cond.negated and len(cspec.params) == 1 and cspec.params[0].type == "bool" and args_ok:
                flipped = "false" if bind(cspec, cond)[cspec.params[0].name] else "true"
                out.append(
                    Diagnostic(
                        f"negating {cond.name!r} with a boolean argument is a double negative",
                        cond.span,
                        "negation",
                        severity="warning",
                        hint=f"write {cond.name}({flipped})",
                    )
                )
            if args_ok:
                lit = _literal(cspec.sensed, bind(cspec, cond), cond.negated)
                if lit is not None:
                    literals.append(lit)
        # actions
        for action in rule.actions:
            aspec, args_ok = _lookup(cat, "action", action, out)
            if args_ok:
                rule_effects.extend(effects(aspec, action))
        # until
        if rule.until is not None:
            uspec, _ = _lookup(cat, "event", rule.until, out)
            if uspec is not None:
                if rule.until.negated and not uspec.negatable:
                    why = "an edge event has no complement" if uspec.cls == "edge" else "a command event is a one-tick pulse"
                    if uspec.predicate is not None and uspec.predicate.comparison == "always":
                        why = "it always holds"
                    out.append(
                        Diagnostic(
                            f"exit event {rule.until.name!r} cannot be negated: {why}",
                            rule.until.span,
                            "negation",
                            hint="only state events (e.g. is_raining) can be negated",
                        )
                    )
        ok = len([d for d in out if d.severity == "error"]) == before
        # within one rule: a later action overrides an earlier one silently
        seen: dict[str, Effect] = {}
        for eff in rule_effects:
            prev = seen.get(eff.target)
            if prev is not None and not eff.target.startswith("manoeuvre:") and prev.value != eff.value:
                out.append(
                    Diagnostic(
                        f"rule {rule.name!r} sets {eff.target} twice ({_show(prev.value)} then {_show(eff.value)}); the later action wins",
                        eff.action.span,
                        "conflict",
                        severity="warning",
                    )
                )
            if eff.target.startswith("manoeuvre:"):
                name = eff.target.split(":", 1)[1]
                for clash in _CLASHING_MANOEUVRES:
                    others = [m for m in clash - {name} if f"manoeuvre:{m}" in seen]
                    if name in clash and others:
                        out.append(
                            Diagnostic(
                                f"rule {rule.name!r} requests both {others[0]} and {name}",
                                eff.action.span,
                                "conflict",
                                severity="warning",
                            )
                        )
            seen[eff.target] = eff
        # literals come only from calls that checked, so a contradiction among them is real
        # even when another part of the rule has an error
        if not _satisfiable(cat, literals):
            out.append(
                Diagnostic(
                    f"rule {rule.name!r} can never fire: its trigger and conditions contradict each other",
                    rule.span,
                    "never-fires",
                    severity="warning",
                )
            )
            ok = False  # a dead rule fights nobody
        if rule.name in first_by_name:
            first = first_by_name[rule.name]
            line = f" (line {first.span.line})" if first.span is not None else ""
            out.append(
                Diagnostic(
                    f"another rule is already called {rule.name!r}{line}",
                    rule.span,
                    "duplicate-name",
                    severity="warning",
                    hint="names are labels, rules are identified by position; give each a distinct name for clearer reports",
                )
            )
        else:
            first_by_name[rule.name] = rule
        infos.append(_RuleInfo(index, rule, ok, literals, rule.until is not None, rule_effects))
    out.extend(_conflicts(cat, infos))
    return tuple(d.with_source(program.source_name, program.source_text) for d in out)


def _conflicts(cat: Catalogue, infos: list[_RuleInfo]) -> list[Diagnostic]:
    out: list[Diagnostic] = []
    live = [i for i in infos if i.ok]
    for a_pos, a in enumerate(live):
        for b in live[a_pos + 1 :]:
            together = a.latched or b.latched or _satisfiable(cat, [*a.literals, *b.literals])
            if not together:
                continue
            a_fields = {e.target: e for e in a.effects}
            b_fields = {e.target: e for e in b.effects}
            for target, eb in b_fields.items():
                ea = a_fields.get(target)
                if ea is None or target.startswith("manoeuvre:") or ea.value == eb.value:
                    continue
                out.append(
                    Diagnostic(
                        f"rules {a.index + 1} ({a.rule.name!r}) and {b.index + 1} ({b.rule.name!r}) can be active together "
                        f"and set {target} to {_show(ea.value)} and {_show(eb.value)}",
                        eb.action.span,
                        "conflict",
                        severity="warning",
                        hint="the later rule wins (last writer in program order); add a condition that separates them",
                    )
                )
            a_man = {t.split(":", 1)[1] for t in a_fields if t.startswith("manoeuvre:")}
            b_man = {t.split(":", 1)[1]: e for t, e in b_fields.items() if t.startswith("manoeuvre:")}
            for name, eb in b_man.items():
                for clash in _CLASHING_MANOEUVRES:
                    if name in clash and (clash - {name}) & a_man:
                        other = next(iter((clash - {name}) & a_man))
                        out.append(
                            Diagnostic(
                                f"rules {a.index + 1} ({a.rule.name!r}) and {b.index + 1} ({b.rule.name!r}) can be active together "
                                f"and request {other} and {name}",
                                eb.action.span,
                                "conflict",
                                severity="warning",
                            )
                        )
    return out


def check(program: ast.Program, *, catalogue: Catalogue | None = None) -> tuple[Diagnostic, ...]:
    """Check ``program``; raise ``MudriveCheckError`` with every diagnostic if any is an error.

    Returns the warnings (duplicate names, unit doubts, dead rules, conflicts) otherwise.
    """
    diagnostics = diagnose(program, catalogue=catalogue)
    if any(d.severity == "error" for d in diagnostics):
        raise MudriveCheckError(diagnostics)
    return diagnostics


# ----------------------------------------------------------------------------- normal form


def normalize(program: ast.Program, *, catalogue: Catalogue | None = None) -> ast.Program:
    """The same program with canonical names and enum values (raises if it does not check).

    ``stop_dist(8)`` becomes ``obstacle_stop_dist(8)``, ``change_lane(r, 1)`` becomes
    ``change_lane(right, 1)``; integer parameters written ``1.0`` become ``1``. Spans are kept.
    """
    cat = catalogue or default_catalogue()
    check(program, catalogue=cat)

    def canon(node: Any, spec: Any) -> Any:
        args = []
        for p, a in zip(spec.params, node.args):
            if p.type == "enum":
                args.append(ast.Word(value=p.resolve_enum(a.value), span=a.span))
            elif p.type == "integer":
                args.append(ast.Number(value=int(a.value), span=a.span))
            else:
                args.append(a)
        return node.model_copy(update={"name": spec.name, "args": tuple(args)})

    rules = []
    for rule in program.rules:
        trigger = rule.trigger if isinstance(rule.trigger, ast.Always) else canon(rule.trigger, cat.event(rule.trigger.name))
        rules.append(
            rule.model_copy(
                update={
                    "trigger": trigger,
                    "conditions": tuple(canon(c, cat.condition(c.name)) for c in rule.conditions),
                    "actions": tuple(canon(a, cat.action(a.name)) for a in rule.actions),
                    "until": None if rule.until is None else canon(rule.until, cat.event(rule.until.name)),
                }
            )
        )
    return program.model_copy(update={"rules": tuple(rules)})
