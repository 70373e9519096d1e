"""Programs <-> the JSON form of ``mudrive.json_schema()`` (what an LLM's tool call carries).

``to_json(program)`` gives the JSON object (a ``dict``) of a program that passes
``mudrive.check``, with canonical names and enum values: ``from_json(to_json(p)) == p`` for
every canonical program (``mudrive.normalize(p)`` in general).

``from_json(answer)`` reads an LLM answer: a ``dict`` or the JSON text of the tool-call
arguments. It accepts exactly the schema's shape and checks everything the schema states
and more: required keys, no extra keys, types (a boolean is not a number), catalogue names
(aliases accepted), enum values, integer parameters, and **ranges: a value out of range is an
error, never clamped**, and negation only on state exit events. It collects every problem and
raises one ``MudriveSchemaError`` whose diagnostics carry the JSON path of the offending
value (``$.rules[0].actions[2].distance_m``), what was expected and a hint; ``to_dict()``
gives the list as JSON for the repair loop. JSON text with duplicate keys (PlanGuard's schema
has one) or ``NaN``/``Infinity`` is rejected rather than silently resolved.
"""

from __future__ import annotations

import difflib
import json
import math
from typing import Any

from . import ast, strict_json
from .catalogue import Catalogue, ParamSpec, default_catalogue
from .checker import bind, normalize, param_expectation
from .errors import Diagnostic, JsonPath, MudriveError, MudriveSchemaError

__all__ = ["to_json", "from_json"]

_RULE_KEYS = ("name", "trigger", "conditions", "actions", "until")


def to_json(program: ast.Program, *, catalogue: Catalogue | None = None) -> dict[str, Any]:
    """The schema-shaped JSON object of ``program`` (raises ``MudriveCheckError`` if it does not check)."""
    cat = catalogue or default_catalogue()
    canon = normalize(program, catalogue=cat)
    rules = []
    for rule in canon.rules:
        for event in (rule.trigger, rule.until):
            if isinstance(event, ast.Event | ast.Until) and cat.event(event.name, conditions=False) is None:
                # a condition read as a level event: the JSON form names events bare
                raise MudriveError(
                    f"rule {rule.name!r}: the condition {event.name!r} as an event has no JSON form",
                    hint="the JSON form names a trigger or exit event without arguments; "
                    "write trigger always with the condition in the condition block",
                )
        conditions = []
        for c in rule.conditions:
            spec = cat.condition(c.name)
            assert spec is not None  # normalize checked it
            conditions.append({"name": spec.name, "negated": c.negated, **bind(spec, c)})
        actions = []
        for a in rule.actions:
            spec = cat.action(a.name)
            assert spec is not None
            actions.append({"name": spec.name, **bind(spec, a)})
        rules.append(
            {
                "name": rule.name,
                "trigger": "always" if isinstance(rule.trigger, ast.Always) else rule.trigger.name,
                "conditions": conditions,
                "actions": actions,
                "until": None if rule.until is None else {"event": rule.until.name, "negated": rule.until.negated},
            }
        )
    return {"rules": rules}


# ----------------------------------------------------------------------------- reading


def _loads(text: str | bytes, source_name: str) -> Any:
    try:
        return strict_json.loads(text)
    except json.JSONDecodeError as exc:
        raise MudriveSchemaError(
            [
                Diagnostic(
                    f"not valid JSON: {strict_json.where(exc)}",
                    JsonPath(),
                    "json",
                    source_name=source_name,
                    hint="send the tool-call arguments as one JSON object",
                )
            ]
        ) from None
    except (ValueError, RecursionError, UnicodeDecodeError) as exc:
        raise MudriveSchemaError(
            [Diagnostic(f"not valid JSON: {exc}", JsonPath(), "json", source_name=source_name)]
        ) from None


def _type_name(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, (int, float)):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, dict):
        return "an object"
    return type(value).__name__


class _Reader:
    def __init__(self, cat: Catalogue, source_name: str) -> None:
        self.cat = cat
        self.source_name = source_name
        self.problems: list[Diagnostic] = []

    def fail(self, path: JsonPath, message: str, *, code: str = "schema", expected: tuple[str, ...] = (), hint: str | None = None) -> None:
        self.problems.append(Diagnostic(message, path, code, "error", expected, hint, self.source_name))

    def obj(self, value: Any, path: JsonPath, keys: tuple[str, ...], what: str) -> dict[str, Any] | None:
        if not isinstance(value, dict):
            self.fail(path, f"{what} must be an object, got {_type_name(value)}", expected=("an object",))
            return None
        for key in value:
            if key not in keys:
                close = difflib.get_close_matches(str(key), keys, n=1)
                self.fail(
                    path / str(key),
                    f"unexpected key {key!r} in {what}",
                    expected=keys,
                    hint=f"did you mean {close[0]!r}?" if close else None,
                )
        missing = [k for k in keys if k not in value]
        for key in missing:
            self.fail(path / key, f"{what} is missing {key!r}", expected=keys, hint="every key is required; use null or [] for an empty one")
        return value

    # --- values
    def param(self, p: ParamSpec, value: Any, path: JsonPath, owner: str) -> Any:
        where = f"{owner}.{p.name}"
        if p.type == "bool":
            if not isinstance(value, bool):
                self.fail(path, f"{where} must be true or false, got {_type_name(value)}", code="type", expected=("true", "false"))
                return None
            return ast.Bool(value=value)
        if p.type == "enum":
            if not isinstance(value, str):
                self.fail(path, f"{where} must be a string, got {_type_name(value)}", code="type", expected=tuple(p.enum or ()))
                return None
            if p.resolve_enum(value) is None:
                close = difflib.get_close_matches(value, list(p.enum or ()), n=2)
                self.fail(
                    path,
                    f"{where}: {value!r} is not one of the allowed values",
                    code="enum",
                    expected=tuple(p.enum or ()),
                    hint=f"did you mean {' or '.join(repr(c) for c in close)}?" if close else None,
                )
                return None
            try:
                return ast.Word(value=value)
            except ValueError:  # an alias can never be a keyword, but stay safe
                self.fail(path, f"{where}: {value!r} is not a word", code="enum", expected=tuple(p.enum or ()))
                return None
        # numbers
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(path, f"{where} must be a number, got {_type_name(value)}", code="type", expected=(param_expectation(p),))
            return None
        if isinstance(value, float) and not math.isfinite(value):
            self.fail(path, f"{where} must be finite", code="type")
            return None
        if isinstance(value, int) and abs(value) > ast.MAX_INT:
            self.fail(path, f"{where} is too large", code="range", expected=(param_expectation(p),))
            return None
        if p.type == "integer":
            if not float(value).is_integer():
                self.fail(path, f"{where} must be an integer, got {value!r}", code="type", expected=(param_expectation(p),))
                return None
            value = int(value)
        assert p.min is not None and p.max is not None
        if value < p.min or value > p.max:
            hint = "values out of range are rejected, never clamped"
            if p.unit == "ratio" and 1 < value <= 100:
                hint = f"ratios are fractions of 1: write {value / 100!r}"
            self.fail(path, f"{where} = {value!r} is out of range {p.range_text()}", code="range", expected=(param_expectation(p),), hint=hint)
            return None
        return ast.Number(value=value)

    def call(self, value: Any, path: JsonPath, kind: str) -> Any:
        if not isinstance(value, dict):
            self.fail(path, f"a {kind} must be an object, got {_type_name(value)}", expected=("an object with a 'name'",))
            return None
        name = value.get("name")
        if not isinstance(name, str):
            self.fail(path / "name", f"a {kind} needs a 'name' string", expected=(f"a {kind} name",))
            return None
        spec = self.cat.condition(name) if kind == "condition" else self.cat.action(name)
        if spec is None:
            close = difflib.get_close_matches(name, self.cat.names(kind, aliases=True), n=3, cutoff=0.6)  # type: ignore[arg-type]
            self.fail(
                path / "name",
                f"unknown {kind} {name!r}",
                code="unknown-name",
                hint=f"did you mean {' or '.join(repr(c) for c in close)}?" if close else "use a name the schema lists",
            )
            return None
        keys = ("name", *(("negated",) if kind == "condition" else ()), *(p.name for p in spec.params))
        if self.obj(value, path, keys, f"{kind} {name!r}") is None:
            return None
        ok = True
        negated = False
        if kind == "condition" and "negated" in value:
            negated = value["negated"]
            if not isinstance(negated, bool):
                self.fail(path / "negated", f"negated must be true or false, got {_type_name(negated)}", code="type")
                ok = False
        args = []
        for p in spec.params:
            if p.name not in value:
                ok = False
                continue
            arg = self.param(p, value[p.name], path / p.name, name)
            ok = ok and arg is not None
            args.append(arg)
        if not ok or len(args) != len(spec.params):
            return None
        if kind == "condition":
            return ast.Condition(name=name, args=tuple(args), negated=negated)
        return ast.Action(name=name, args=tuple(args))

    def until(self, value: Any, path: JsonPath) -> tuple[bool, ast.Until | None]:
        if value is None:
            return True, None
        if self.obj(value, path, ("event", "negated"), "until") is None:
            return False, None
        event, negated = value.get("event"), value.get("negated")
        if not isinstance(event, str) or (spec := self.cat.event(event, conditions=False)) is None or spec.name == "always":
            names = tuple(n for n in self.cat.names("event") if n != "always")
            self.fail(path / "event", f"until.event must be an event name, got {event!r}", code="unknown-name", expected=names)
            return False, None
        if not isinstance(negated, bool):
            if "negated" in value:
                self.fail(path / "negated", f"until.negated must be true or false, got {_type_name(negated)}", code="type")
            return False, None
        if negated and not spec.negatable:
            self.fail(
                path / "negated",
                f"exit event {event!r} cannot be negated",
                code="negation",
                hint="only state events (e.g. is_raining) can be negated",
            )
            return False, None
        return True, ast.Until(name=event, negated=negated)

    def rule(self, value: Any, path: JsonPath) -> ast.Rule | None:
        if self.obj(value, path, _RULE_KEYS, "a rule") is None:
            return None
        ok = set(_RULE_KEYS) <= set(value)
        name = value.get("name")
        if "name" in value and not isinstance(name, str):
            self.fail(path / "name", f"a rule name must be a string, got {_type_name(name)}", code="type")
            ok = False
        trigger: ast.Always | ast.Event | None = None
        if "trigger" in value:
            raw = value["trigger"]
            if raw == "always":
                trigger = ast.Always()
            elif isinstance(raw, str) and self.cat.event(raw, conditions=False) is not None:
                trigger = ast.Event(name=raw)
            else:
                close = difflib.get_close_matches(str(raw), self.cat.names("event", aliases=True), n=3, cutoff=0.6)
                self.fail(
                    path / "trigger",
                    f"unknown trigger {raw!r}",
                    code="unknown-name",
                    expected=self.cat.names("event"),
                    hint=f"did you mean {' or '.join(repr(c) for c in close)}?" if close else None,
                )
                ok = False
        # a missing key was reported by obj(); do not report it a second time
        conditions = self.items(value["conditions"], path / "conditions", "condition", allow_empty=True) if "conditions" in value else None
        actions = self.items(value["actions"], path / "actions", "action", allow_empty=False) if "actions" in value else None
        until_ok, until = self.until(value.get("until"), path / "until")
        if not (ok and until_ok and conditions is not None and actions is not None and trigger is not None):
            return None
        return ast.Rule(name=name, trigger=trigger, conditions=tuple(conditions), actions=tuple(actions), until=until)

    def items(self, value: Any, path: JsonPath, kind: str, *, allow_empty: bool) -> list[Any] | None:
        if not isinstance(value, list):
            self.fail(path, f"{path.parts[-1]} must be an array, got {_type_name(value)}", expected=("an array",))
            return None
        if not value and not allow_empty:
            self.fail(path, f"a rule needs at least one {kind}", code="arity", expected=(f"at least one {kind}",))
            return None
        out = [self.call(item, path / i, kind) for i, item in enumerate(value)]
        return None if any(o is None for o in out) else out


def from_json(answer: Any, *, source_name: str = "<llm>", catalogue: Catalogue | None = None) -> ast.Program:
    """Read a program from its JSON form (a ``dict``, or JSON text / bytes).

    Raises ``MudriveSchemaError`` listing every problem with its JSON path. The program it
    returns passes ``mudrive.check`` (it may still earn warnings, e.g. conflicts).
    """
    if isinstance(answer, (str, bytes, bytearray)):
        answer = _loads(answer, source_name)
    reader = _Reader(catalogue or default_catalogue(), source_name)
    root = reader.obj(answer, JsonPath(), ("rules",), "the program")
    rules: list[ast.Rule | None] = []
    if root is not None and "rules" in root:
        raw = root["rules"]
        if not isinstance(raw, list):
            reader.fail(JsonPath(("rules",)), f"rules must be an array, got {_type_name(raw)}", expected=("an array of rules",))
        elif not raw:
            reader.fail(JsonPath(("rules",)), "a program needs at least one rule", code="arity", expected=("at least one rule",))
        else:
            rules = [reader.rule(r, JsonPath(("rules", i))) for i, r in enumerate(raw)]
    if reader.problems:
        raise MudriveSchemaError(reader.problems)
    return ast.Program(rules=tuple(r for r in rules if r is not None), source_name=source_name)
