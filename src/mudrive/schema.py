"""The JSON Schema of a μDrive program for LLM function calling, generated from the catalogue.

Shape (``json_schema()``)::

    {"rules": [{"name": str,
                "trigger": "always" | <event>,
                "conditions": [<condition variant>, ...],
                "actions": [<action variant>, ...],            # at least one
                "until": {"event": <event>, "negated": bool} | null}]}   # negated only for state events

Each condition and action is an ``anyOf`` of one variant per catalogue name: an object whose
``name`` is that name (a one-value ``enum``), plus ``negated`` for conditions, plus one
property per parameter with its own type, unit, range and description. So the model sees,
for every name, exactly the arguments it takes.

The schema is valid under OpenAI Structured Outputs strict mode: every object has
``additionalProperties: false`` and lists every property in ``required`` (optional values are
nullable: ``until``), there is no ``oneOf``/``allOf``/``not``, the root is an object, and
the sizes stay within the published limits (``STRICT_LIMITS``; ``strict_violations`` checks
all of this and a test runs it).

Ranges. Numeric ranges are written into each parameter's description and enforced by
``mudrive.from_json`` (an out-of-range value is an error with its JSON path, never clamped).
By default they are NOT emitted as ``minimum``/``maximum``: strict mode on older deployments
rejects those keywords, and a schema the server refuses helps nobody, while the
description-plus-validation pair works everywhere and feeds the repair loop the exact
message. ``json_schema(ranges=True)`` adds ``minimum``/``maximum`` (and ``minItems: 1`` on
``rules`` and ``actions``, equally absent from older strict deployments) for deployments
that support them (current OpenAI strict mode does); that variant accepts exactly what
``from_json`` accepts, aliases aside (a differential test checks it).

``tool_definition()`` wraps the schema as an OpenAI ``tools`` entry (``"strict": true``) and
``response_format()`` as a ``response_format`` of type ``json_schema``.
"""

from __future__ import annotations

import copy
import functools
from typing import Any, Literal

from .catalogue import ActionSpec, Catalogue, ConditionSpec, ParamSpec, default_catalogue

__all__ = [
    "json_schema",
    "tool_definition",
    "response_format",
    "strict_violations",
    "STRICT_LIMITS",
    "TOOL_NAME",
]

TOOL_NAME = "mudrive_program"

# OpenAI Structured Outputs, "Supported schemas" (limits as published for strict mode).
STRICT_LIMITS = {
    "max_object_properties": 5000,
    "max_nesting_depth": 10,
    "max_enum_values": 1000,
    "max_total_string_length": 120_000,
}

PROGRAM_DESCRIPTION = (
    "A μDrive program: rules that adjust an autonomous vehicle's planner while they are active. "
    "A rule without 'until' is active in every planning tick in which its trigger and all its "
    "conditions hold (conditions are ANDed). A rule with 'until' becomes active when its trigger "
    "fires and its conditions hold, and stays active until the exit event fires. While active, "
    "its actions set planner parameters (speeds in km/h, distances in metres, ratios as "
    "fractions of 1) or request manoeuvres; when it stops being active the parameters return to "
    "the Apollo defaults. If two active rules set the same parameter, the later rule wins."
)


def _param_schema(p: ParamSpec, ranges: bool) -> dict[str, Any]:
    if p.type == "bool":
        return {"type": "boolean", "description": p.describe()}
    if p.type == "enum":
        return {"type": "string", "enum": list(p.enum or ()), "description": p.describe()}
    out: dict[str, Any] = {"type": "integer" if p.type == "integer" else "number", "description": p.describe()}
    if ranges:
        out["minimum"] = p.min if p.type == "number" else int(p.min or 0)
        out["maximum"] = p.max if p.type == "number" else int(p.max or 0)
    return out


def _variant(spec: ConditionSpec | ActionSpec, kind: str, ranges: bool) -> dict[str, Any]:
    props: dict[str, Any] = {"name": {"type": "string", "enum": [spec.name]}}
    if kind == "condition":
        props["negated"] = {"type": "boolean", "description": "true negates the condition (it must NOT hold)."}
    for p in spec.params:
        props[p.name] = _param_schema(p, ranges)
    description = spec.description
    if kind == "action" and isinstance(spec, ActionSpec) and spec.apollo is not None and spec.apollo.default is not None:
        default = spec.apollo.default
        unit = spec.apollo.default_unit
        if unit == "m/s" and isinstance(default, float):
            description += f" Apollo default: {default * 3.6:.1f} km/h."
        elif not isinstance(default, bool):
            description += f" Apollo default: {default:g}{' m' if unit == 'm' else ''}."
    return {
        "type": "object",
        "description": description,
        "properties": props,
        "required": list(props),
        "additionalProperties": False,
    }


@functools.cache
def _default_schema(ranges: bool) -> dict[str, Any]:
    return _build(default_catalogue(), ranges)


def _build(cat: Catalogue, ranges: bool) -> dict[str, Any]:
    events = [e for e in cat.events]
    trigger_names = ["always", *[e.name for e in events if e.name != "always"]]
    exit_events = [e for e in events if e.name != "always"]
    trigger_help = "; ".join(f"{e.name}: {e.description}" for e in events)
    defs: dict[str, Any] = {}
    cond_refs = []
    for spec in cat.conditions:
        key = f"condition_{spec.name}"
        defs[key] = _variant(spec, "condition", ranges)
        cond_refs.append({"$ref": f"#/$defs/{key}"})
    action_refs = []
    for spec in cat.actions:
        key = f"action_{spec.name}"
        defs[key] = _variant(spec, "action", ranges)
        action_refs.append({"$ref": f"#/$defs/{key}"})
    # Two variants so the schema says exactly what from_json accepts: only a state event
    # (a level predicate) has a complement; an edge or a one-tick command does not.
    negatable = [e.name for e in exit_events if e.negatable]
    plain = [e.name for e in exit_events if not e.negatable]
    defs["until_state"] = {
        "type": "object",
        "description": "Exit on a state event; negated: true ends the rule when the state stops holding.",
        "properties": {
            "event": {"type": "string", "enum": negatable},
            "negated": {"type": "boolean", "description": "true: the rule ends when the event's state stops holding."},
        },
        "required": ["event", "negated"],
        "additionalProperties": False,
    }
    defs["until_event"] = {
        "type": "object",
        "description": "Exit on an edge or command event (these cannot be negated).",
        "properties": {
            "event": {"type": "string", "enum": plain},
            "negated": {"type": "boolean", "enum": [False]},
        },
        "required": ["event", "negated"],
        "additionalProperties": False,
    }
    defs["rule"] = {
        "type": "object",
        "properties": {
            "name": {"type": "string", "description": "A short label saying what the rule is for."},
            "trigger": {
                "type": "string",
                "enum": trigger_names,
                "description": "The event that makes the rule considered. " + trigger_help,
            },
            "conditions": {
                "type": "array",
                "description": "Conditions that must all hold (AND); may be empty.",
                "items": {"anyOf": cond_refs},
            },
            "actions": {
                "type": "array",
                "description": "What the rule does while active; at least one action.",
                "items": {"anyOf": action_refs},
                **({"minItems": 1} if ranges else {}),
            },
            "until": {
                "anyOf": [{"$ref": "#/$defs/until_state"}, {"$ref": "#/$defs/until_event"}, {"type": "null"}],
                "description": "null for a rule that is active exactly while its trigger and conditions hold.",
            },
        },
        "required": ["name", "trigger", "conditions", "actions", "until"],
        "additionalProperties": False,
    }
    return {
        "type": "object",
        "description": PROGRAM_DESCRIPTION,
        "properties": {
            "rules": {
                "type": "array",
                "description": "The rules, in priority order (later rules win); at least one.",
                "items": {"$ref": "#/$defs/rule"},
                **({"minItems": 1} if ranges else {}),
            }
        },
        "required": ["rules"],
        "additionalProperties": False,
        "$defs": defs,
    }


def json_schema(*, ranges: bool = False, catalogue: Catalogue | None = None) -> dict[str, Any]:
    """The strict JSON Schema of a whole program (a fresh copy; safe to modify).

    ``ranges=True`` adds ``minimum``/``maximum`` to numeric parameters (see the module doc).
    """
    if catalogue is None:
        return copy.deepcopy(_default_schema(ranges))
    return _build(catalogue, ranges)


def tool_definition(
    *, ranges: bool = False, catalogue: Catalogue | None = None, api: Literal["chat", "responses"] = "chat"
) -> dict[str, Any]:
    """The schema as one OpenAI ``tools`` entry (function calling, ``"strict": true``).

    ``api="chat"`` gives the Chat Completions shape ``{"type": "function", "function": {...}}``;
    ``api="responses"`` the flat shape of the Responses API ``{"type": "function", "name": ...}``.
    """
    function = {
        "name": TOOL_NAME,
        "description": "Propose a μDrive program (repair rules for the planner). " + PROGRAM_DESCRIPTION,
        "parameters": json_schema(ranges=ranges, catalogue=catalogue),
        "strict": True,
    }
    if api == "responses":
        return {"type": "function", **function}
    return {"type": "function", "function": function}


def response_format(*, ranges: bool = False, catalogue: Catalogue | None = None) -> dict[str, Any]:
    """The schema as an OpenAI ``response_format`` (structured output, ``"strict": true``)."""
    return {
        "type": "json_schema",
        "json_schema": {
            "name": TOOL_NAME,
            "description": PROGRAM_DESCRIPTION,
            "schema": json_schema(ranges=ranges, catalogue=catalogue),
            "strict": True,
        },
    }


# ----------------------------------------------------------------------------- strict-mode rules

_ALLOWED_KEYWORDS = {
    "type", "description", "properties", "required", "additionalProperties", "items", "enum",
    "const", "anyOf", "$ref", "$defs", "minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum",
    "multipleOf", "pattern", "format", "minItems", "maxItems", "title",
}  # fmt: skip


def strict_violations(schema: dict[str, Any], limits: dict[str, int] | None = None) -> list[str]:
    """Every way ``schema`` breaks OpenAI Structured Outputs strict mode (empty list = fine).

    Checks: the root is an object and not an ``anyOf``; every object has
    ``additionalProperties: false`` and requires all its properties; only supported keywords
    (no ``oneOf``, ``allOf``, ``not``, ``if``/``then``, ``default``, ...); and the size
    limits in ``STRICT_LIMITS`` (total object properties, nesting depth following ``$ref``,
    total enum values, total length of property names, definition names, enum and const
    values).
    """
    lim = {**STRICT_LIMITS, **(limits or {})}
    problems: list[str] = []
    defs = schema.get("$defs", {})
    counters = {"properties": 0, "enum_values": 0, "strings": 0}

    if schema.get("type") != "object" or "anyOf" in schema:
        problems.append("$: the root must be an object schema, not anyOf")
    counters["strings"] += sum(len(k) for k in defs)

    def walk(node: Any, path: str) -> None:
        if not isinstance(node, dict):
            problems.append(f"{path}: a schema must be an object")
            return
        for key in node:
            if key not in _ALLOWED_KEYWORDS:
                problems.append(f"{path}: keyword {key!r} is not supported in strict mode")
        if "enum" in node:
            counters["enum_values"] += len(node["enum"])
            counters["strings"] += sum(len(str(v)) for v in node["enum"])
        if "const" in node:
            counters["strings"] += len(str(node["const"]))
        types = node.get("type")
        is_object = types == "object" or (isinstance(types, list) and "object" in types)
        if is_object:
            props = node.get("properties", {})
            counters["properties"] += len(props)
            counters["strings"] += sum(len(k) for k in props)
            if node.get("additionalProperties") is not False:
                problems.append(f"{path}: additionalProperties must be false")
            if set(node.get("required", [])) != set(props):
                problems.append(f"{path}: every property must be required (make optional ones nullable)")
            for name, sub in props.items():
                walk(sub, f"{path}.properties.{name}")
        if "items" in node:
            walk(node["items"], f"{path}.items")
        for i, sub in enumerate(node.get("anyOf", [])):
            walk(sub, f"{path}.anyOf[{i}]")

    walk(schema, "$")
    for name, sub in defs.items():
        walk(sub, f"$.$defs.{name}")

    def depth(node: Any, seen: tuple[str, ...]) -> int:
        if not isinstance(node, dict):
            return 0
        ref = node.get("$ref")
        if isinstance(ref, str) and ref.startswith("#/$defs/"):
            key = ref.removeprefix("#/$defs/")
            if key in seen:
                problems.append(f"$defs.{key}: recursive schemas are not counted here")
                return 0
            return depth(defs.get(key, {}), (*seen, key))
        here = 1 if node.get("type") == "object" else 0
        children = [*node.get("properties", {}).values(), *node.get("anyOf", [])]
        if "items" in node:
            children.append(node["items"])
        return here + max((depth(c, seen) for c in children), default=0)

    nesting = depth(schema, ())
    if counters["properties"] > lim["max_object_properties"]:
        problems.append(f"{counters['properties']} object properties exceed {lim['max_object_properties']}")
    if nesting > lim["max_nesting_depth"]:
        problems.append(f"nesting depth {nesting} exceeds {lim['max_nesting_depth']}")
    if counters["enum_values"] > lim["max_enum_values"]:
        problems.append(f"{counters['enum_values']} enum values exceed {lim['max_enum_values']}")
    if counters["strings"] > lim["max_total_string_length"]:
        problems.append(f"total string length {counters['strings']} exceeds {lim['max_total_string_length']}")
    return problems


def schema_stats(schema: dict[str, Any]) -> dict[str, int]:
    """Sizes of ``schema`` as strict mode counts them (for docs and the limits test)."""
    defs = schema.get("$defs", {})
    stats = {"object_properties": 0, "enum_values": 0, "string_length": sum(len(k) for k in defs)}

    def walk(node: Any) -> None:
        if not isinstance(node, dict):
            return
        if "enum" in node:
            stats["enum_values"] += len(node["enum"])
            stats["string_length"] += sum(len(str(v)) for v in node["enum"])
        props = node.get("properties", {})
        stats["object_properties"] += len(props)
        stats["string_length"] += sum(len(k) for k in props)
        for sub in [*props.values(), *node.get("anyOf", [])]:
            walk(sub)
        if "items" in node:
            walk(node["items"])

    walk(schema)
    for sub in defs.values():
        walk(sub)
    return stats
