"""The μDrive catalogue: every event, condition and action the language knows.

The data lives in one file shipped with the package, ``mudrive/catalogue.json``; this module
loads it into frozen pydantic models, validates it (names unique per kind, aliases never
clash, every action names the ``PlannerParameters`` field it sets or the ``Manoeuvre`` it
requests, every condition reads a declared sensed variable) and answers look-ups by name or
alias. Extending the language is one record in that file (style notes: "one table row").

What a record holds:

* ``EventSpec``: ``cls`` is ``state`` (a level predicate, e.g. ``in_lane``), ``edge`` (the
  tick its ``predicate`` becomes true, e.g. ``entering_junction``) or ``command`` (a one-tick
  pulse the user injects, e.g. ``stopping``). Only ``state`` events can be negated (``until
  !is_raining``).
* ``ConditionSpec``: ``sensed`` is the predicate it evaluates: a sensed variable (see
  ``SensedSpec``; units in the name, speeds km/h), a comparison (``<=``, ``>=``, ``==``) and an
  operand that is a parameter or a constant.
* ``ActionSpec``: ``sets`` lists the planner parameters written (``allow_lane_change_{direction}``
  is a template over an enum parameter); ``requests`` the manoeuvre; ``apollo`` the Apollo 9.0
  parameter and its default; ``backend`` the ``once.txt`` lines of the Apollo μDrive fork.
* ``ParamSpec``: type (``number``, ``integer``, ``bool``, ``enum``), unit (``km/h``, ``m``,
  ``s``, ``ratio`` (a fraction), ``count``, ``bool``, ``enum``), inclusive range, enum values and
  enum aliases (``r`` = ``right``).

Units: the language's speeds are km/h, distances metres and ratios fractions; the one
conversion to m/s is ``mudrive.parameters.kmh_to_mps``.
"""

from __future__ import annotations

import dataclasses
import functools
import json
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .errors import MudriveCatalogueError
from .parameters import Manoeuvre, PlannerParameters

__all__ = [
    "Catalogue",
    "ParamSpec",
    "Operand",
    "Predicate",
    "BackendAtom",
    "SensedSpec",
    "EventSpec",
    "ConditionSpec",
    "ActionSpec",
    "SetsSpec",
    "RequestSpec",
    "ApolloTarget",
    "BackendLine",
    "ActionBackend",
    "EventBackend",
    "Kind",
    "default_catalogue",
    "load_catalogue",
]

Kind = Literal["event", "condition", "action"]
KINDS: tuple[Kind, ...] = ("event", "condition", "action")
# Keys of a call object in the JSON form; no parameter may be called like them.
RESERVED_PARAM_NAMES = frozenset({"name", "negated", "kind", "args"})
_KEYWORDS = frozenset({"rule", "trigger", "always", "condition", "then", "until", "end"})


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", populate_by_name=True)


class ParamSpec(_Model):
    name: str
    type: Literal["number", "integer", "bool", "enum"]
    unit: Literal["km/h", "m", "s", "ratio", "count", "bool", "enum"]
    description: str
    min: float | None = None
    max: float | None = None
    enum: tuple[str, ...] | None = None
    enum_aliases: dict[str, str] = Field(default_factory=dict)

    def resolve_enum(self, word: str) -> str | None:
        """The canonical enum value for ``word`` (a value or an alias), else ``None``."""
        if self.enum is None:
            return None
        if word in self.enum:
            return word
        return self.enum_aliases.get(word)

    def range_text(self) -> str:
        unit = {"km/h": " km/h", "m": " m", "s": " s", "ratio": "", "count": ""}.get(self.unit, "")
        if self.min is not None and self.max is not None:
            return f"{_num(self.min)}..{_num(self.max)}{unit}"
        if self.min is not None:
            return f">= {_num(self.min)}{unit}"
        if self.max is not None:
            return f"<= {_num(self.max)}{unit}"
        return ""

    def describe(self) -> str:
        """One line for documentation and schema descriptions: meaning, unit, range or values."""
        parts = [self.description]
        if self.type in ("number", "integer"):
            unit = {"km/h": "km/h", "m": "metres", "s": "seconds", "ratio": "fraction", "count": "count"}[self.unit]
            parts.append(f"Unit: {unit}. Range: {self.range_text()} (inclusive).")
        elif self.type == "enum" and self.enum is not None:
            parts.append("One of: " + ", ".join(self.enum) + ".")
        return " ".join(parts)


def _num(value: float) -> str:
    return str(int(value)) if float(value).is_integer() else repr(float(value))


class Operand(_Model):
    """The right-hand side of a comparison or a value to write: a parameter or a constant."""

    param: str | None = None
    const: Any = None

    @model_validator(mode="after")
    def _one(self) -> "Operand":
        if (self.param is None) == (self.const is None):
            raise ValueError("an operand is exactly one of {param} or {const}")
        return self


class Predicate(_Model):
    sensed: str | None
    comparison: Literal["<=", ">=", "==", "always"]
    operand: Operand | None = None


class BackendAtom(_Model):
    """One ``once.txt`` header atom: ``key`` plus ``L`` (<=), ``H`` (>=) or nothing (==)."""

    key: str
    comparison: Literal["<=", ">=", "=="]
    operand: Operand
    format: Literal["as_written", "float", "kmh_to_mps", "bool01", "code"]


class SensedSpec(_Model):
    name: str
    type: Literal["number", "bool", "enum"]
    unit: Literal["km/h", "m", "s", "bool", "enum"]
    description: str
    backend_key: str | None = None
    enum: tuple[str, ...] | None = None
    backend_codes: dict[str, int] = Field(default_factory=dict)


class EventBackend(_Model):
    header: Literal["always"] | None = None
    atom: BackendAtom | None = None


class EventSpec(_Model):
    name: str
    aliases: tuple[str, ...] = ()
    cls: Literal["state", "edge", "command"] = Field(alias="class")
    description: str
    params: tuple[ParamSpec, ...] = ()
    predicate: Predicate | None = None
    edge: Literal["rising"] | None = None
    backend: EventBackend | None = None
    evidence: str = ""
    # set on the level event a condition reads as (``Catalogue.event``), never in the file
    condition: "ConditionSpec | None" = Field(default=None, exclude=True)

    @property
    def negatable(self) -> bool:
        # Only a level predicate has a meaningful complement; an edge or a one-tick command does not.
        level = self.cls == "state" and self.predicate is not None and self.predicate.comparison != "always"
        return level and (self.condition is None or self.condition.negatable)


class ConditionSpec(_Model):
    name: str
    aliases: tuple[str, ...] = ()
    description: str
    params: tuple[ParamSpec, ...] = ()
    sensed: Predicate
    backend: BackendAtom | None = None
    negatable: bool = True
    evidence: str = ""


class SetsSpec(_Model):
    parameter: str  # a PlannerParameters field, or a template such as allow_lane_change_{direction}
    value: Operand

    def field_for(self, values: dict[str, Any]) -> str:
        return self.parameter.format(**values)


class RequestSpec(_Model):
    manoeuvre: Manoeuvre
    direction: Operand | None = None
    times: Operand | None = None
    target: Operand | None = None


class ApolloTarget(_Model):
    parameter: str
    default: float | bool | None
    default_unit: Literal["m/s", "m", "ratio", "bool"]
    source: str


class BackendLine(_Model):
    key: str  # may contain {param} placeholders
    value: Operand
    format: Literal["as_written", "float", "kmh_to_mps_2dp", "bool_float", "code", "const"]


class ActionBackend(_Model):
    lines: tuple[BackendLine, ...]
    codes: dict[str, int] = Field(default_factory=dict)


class ActionSpec(_Model):
    name: str
    aliases: tuple[str, ...] = ()
    description: str
    params: tuple[ParamSpec, ...] = ()
    sets: tuple[SetsSpec, ...] = ()
    requests: RequestSpec | None = None
    apollo: ApolloTarget | None = None
    backend: ActionBackend | None = None
    evidence: str = ""

    def fields_set(self) -> tuple[str, ...]:
        """Every PlannerParameters field this action may write (templates expanded)."""
        out: list[str] = []
        for s in self.sets:
            out.extend(_expand(s.parameter, self.params))
        return tuple(out)


Spec = EventSpec | ConditionSpec | ActionSpec


def _expand(template: str, params: tuple[ParamSpec, ...]) -> list[str]:
    if "{" not in template:
        return [template]
    out = [template]
    for p in params:
        token = "{" + p.name + "}"
        if token in template and p.enum:
            out = [t.replace(token, v) for t in out for v in p.enum]
    return out


class _CatalogueFile(_Model):
    format: Literal["mudrive-catalogue/1"]
    description: str
    comparisons: dict[str, str]
    backend_formats: dict[str, str]
    sensed: tuple[SensedSpec, ...]
    events: tuple[EventSpec, ...]
    conditions: tuple[ConditionSpec, ...]
    actions: tuple[ActionSpec, ...]


@dataclasses.dataclass(frozen=True)
class Catalogue:
    """The loaded, validated catalogue with look-ups by name or alias."""

    description: str
    sensed: tuple[SensedSpec, ...]
    events: tuple[EventSpec, ...]
    conditions: tuple[ConditionSpec, ...]
    actions: tuple[ActionSpec, ...]
    _index: dict[str, dict[str, Spec]] = dataclasses.field(repr=False, compare=False, default_factory=dict)
    _sensed_index: dict[str, SensedSpec] = dataclasses.field(repr=False, compare=False, default_factory=dict)
    # every condition also reads as a level (state) event, in a trigger or an until clause:
    # ``until !is_traffic_light(red)``; an event of the same name comes first
    _level_events: dict[str, EventSpec] = dataclasses.field(repr=False, compare=False, default_factory=dict)

    def specs(self, kind: Kind) -> tuple[Spec, ...]:
        return {"event": self.events, "condition": self.conditions, "action": self.actions}[kind]

    def lookup(self, kind: Kind, name: str) -> Spec | None:
        """The record for ``name`` (canonical or alias) among ``kind``, or ``None``; an
        ``event`` may also be a condition read as a level event."""
        if kind == "event":
            return self.event(name)
        return self._index[kind].get(name)

    def event(self, name: str, *, conditions: bool = True) -> EventSpec | None:
        """The event ``name``: a catalogue event, or (unless ``conditions=False``) a condition
        read as a level (state) event that holds while the condition does (negatable when
        the condition is). The JSON form and its schema name events bare, without
        arguments: they take the catalogue's events only."""
        spec = self._index["event"].get(name)
        if spec is None and conditions:
            spec = self._level_events.get(name)
        return spec  # type: ignore[return-value]

    def condition(self, name: str) -> ConditionSpec | None:
        return self._index["condition"].get(name)  # type: ignore[return-value]

    def action(self, name: str) -> ActionSpec | None:
        return self._index["action"].get(name)  # type: ignore[return-value]

    def sensed_variable(self, name: str) -> SensedSpec | None:
        return self._sensed_index.get(name)

    def names(self, kind: Kind, *, aliases: bool = False) -> tuple[str, ...]:
        """Canonical names of ``kind`` in catalogue order (plus aliases if asked)."""
        out = [s.name for s in self.specs(kind)]
        if aliases:
            out += [a for s in self.specs(kind) for a in s.aliases]
        return tuple(out)

    def markdown(self) -> str:
        """The catalogue as Markdown tables (``docs/mudrive.md`` embeds this; a test keeps them equal)."""
        return _markdown(self)

    def other_kinds_with(self, name: str, kind: Kind) -> tuple[Kind, ...]:
        """The kinds other than ``kind`` that know ``name`` (for "did you mean" hints)."""
        return tuple(k for k in KINDS if k != kind and name in self._index[k])


def _build(data: Any, origin: str) -> Catalogue:
    try:
        parsed = _CatalogueFile.model_validate(data)
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(p) for p in first["loc"])
        raise MudriveCatalogueError(f"{origin}: {where}: {first['msg']}") from None
    sensed_index = {s.name: s for s in parsed.sensed}
    if len(sensed_index) != len(parsed.sensed):
        raise MudriveCatalogueError(f"{origin}: duplicate sensed variable names")
    fields = {f.name: f for f in dataclasses.fields(PlannerParameters)}
    index: dict[str, dict[str, Spec]] = {}
    for kind, specs in (("event", parsed.events), ("condition", parsed.conditions), ("action", parsed.actions)):
        table: dict[str, Spec] = {}
        for spec in specs:
            for name in (spec.name, *spec.aliases):
                if name in table:
                    raise MudriveCatalogueError(f"{origin}: {kind} name {name!r} is defined twice")
                # `always` is a keyword with a record of its own (the Always trigger's meaning)
                if name in _KEYWORDS and not (kind == "event" and name == "always"):
                    raise MudriveCatalogueError(f"{origin}: {kind} name {name!r} is a keyword")
                table[name] = spec
            _validate_params(spec, origin)
            if isinstance(spec, ConditionSpec):
                _validate_predicate(spec.sensed, spec, sensed_index, origin)
            if isinstance(spec, EventSpec) and spec.params:
                # the JSON form carries a trigger or exit event as a bare name
                raise MudriveCatalogueError(f"{origin}: event {spec.name!r} has parameters; events take none")
            if isinstance(spec, EventSpec) and spec.cls != "command":
                if spec.predicate is None:
                    raise MudriveCatalogueError(f"{origin}: {kind} {spec.name!r} is a {spec.cls} event without a predicate")
                _validate_predicate(spec.predicate, spec, sensed_index, origin)
            if isinstance(spec, ActionSpec):
                if not spec.sets and spec.requests is None:
                    raise MudriveCatalogueError(
                        f"{origin}: action {spec.name!r} names neither a PlannerParameters field nor a Manoeuvre"
                    )
                for name in spec.fields_set():
                    if name not in fields:
                        raise MudriveCatalogueError(
                            f"{origin}: action {spec.name!r} sets {name!r}, which PlannerParameters does not have"
                        )
        index[kind] = table
    return Catalogue(
        parsed.description,
        parsed.sensed,
        parsed.events,
        parsed.conditions,
        parsed.actions,
        index,
        sensed_index,
        _level_events(parsed.conditions),
    )


def _level_events(conditions: tuple[ConditionSpec, ...]) -> dict[str, EventSpec]:
    out: dict[str, EventSpec] = {}
    for c in conditions:
        event = EventSpec(
            name=c.name,
            aliases=c.aliases,
            cls="state",
            description=c.description,
            params=c.params,
            predicate=c.sensed,
            backend=None if c.backend is None else EventBackend(atom=c.backend),
            evidence=c.evidence,
            condition=c,
        )
        for name in (c.name, *c.aliases):
            out[name] = event
    return out


def _validate_params(spec: Spec, origin: str) -> None:
    seen: set[str] = set()
    for p in spec.params:
        if p.name in RESERVED_PARAM_NAMES or p.name in seen:
            raise MudriveCatalogueError(f"{origin}: {spec.name!r} has a reserved or repeated parameter name {p.name!r}")
        seen.add(p.name)
        if p.type == "enum" and not p.enum:
            raise MudriveCatalogueError(f"{origin}: {spec.name}.{p.name} is an enum without values")
        if p.type in ("number", "integer") and (p.min is None or p.max is None):
            raise MudriveCatalogueError(f"{origin}: {spec.name}.{p.name} needs a min and a max")
        for alias, target in p.enum_aliases.items():
            if p.enum is None or target not in p.enum:
                raise MudriveCatalogueError(f"{origin}: {spec.name}.{p.name}: alias {alias!r} names no value")


def _validate_predicate(pred: Predicate, spec: Spec, sensed: dict[str, SensedSpec], origin: str) -> None:
    if pred.comparison == "always":
        return
    if pred.sensed not in sensed:
        raise MudriveCatalogueError(f"{origin}: {spec.name!r} reads the undeclared sensed variable {pred.sensed!r}")
    if pred.operand is not None and pred.operand.param is not None:
        if pred.operand.param not in {p.name for p in spec.params}:
            raise MudriveCatalogueError(f"{origin}: {spec.name!r} compares with the unknown parameter {pred.operand.param!r}")


def _default_text() -> tuple[str, str]:
    res = resources.files("mudrive").joinpath("catalogue.json")
    return res.read_text(encoding="utf-8"), "mudrive/catalogue.json"


@functools.cache
def default_catalogue() -> Catalogue:
    """The catalogue shipped with the package (loaded once, on first use)."""
    text, origin = _default_text()
    return _build(json.loads(text), origin)


def load_catalogue(path: str | Path) -> Catalogue:
    """Load a catalogue from a JSON file of the same format (``mudrive-catalogue/1``)."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise MudriveCatalogueError(f"{path}: cannot read the catalogue: {exc}") from None
    return _build(data, str(path))


def _md_params(params: tuple[ParamSpec, ...]) -> str:
    if not params:
        return "—"
    out = []
    for p in params:
        if p.type in ("number", "integer"):
            out.append(f"`{p.name}` {p.type} {p.range_text()}")
        elif p.type == "enum":
            aliases = f" (aliases {', '.join(f'{a}={t}' for a, t in p.enum_aliases.items())})" if p.enum_aliases else ""
            out.append(f"`{p.name}` ∈ {{{', '.join(p.enum or ())}}}{aliases}")
        else:
            out.append(f"`{p.name}` bool")
    return "; ".join(out)


def _md_pred(pred: Predicate | None) -> str:
    if pred is None:
        return "— (command)"
    if pred.comparison == "always":
        return "true"
    operand = pred.operand
    rhs = "" if operand is None else (f"`{operand.param}`" if operand.param is not None else json.dumps(operand.const))
    return f"`{pred.sensed}` {pred.comparison} {rhs}"


def _md_atom(atom: BackendAtom | None) -> str:
    if atom is None:
        return "**none**"
    suffix = {"<=": "L", ">=": "H", "==": ""}[atom.comparison]
    return f"`{atom.key}{suffix}(…)` ({atom.format})"


def _md_names(spec: Spec) -> str:
    aliases = f" = {', '.join(f'`{a}`' for a in spec.aliases)}" if spec.aliases else ""
    return f"`{spec.name}`{aliases}"


def _markdown(cat: Catalogue) -> str:
    lines = ["#### Events", "", "| Event | Class | Predicate (level form) | Backend | Meaning |", "|---|---|---|---|---|"]
    for e in cat.events:
        if e.backend is None:
            backend = "**none**"
        elif e.backend.header == "always":
            backend = "`[always:]`"
        else:
            backend = _md_atom(e.backend.atom)
        lines.append(f"| {_md_names(e)} | {e.cls} | {_md_pred(e.predicate)} | {backend} | {e.description} |")
    lines += ["", "#### Conditions", "", "| Condition | Parameters | Reads | Backend atom | Meaning |", "|---|---|---|---|---|"]
    for c in cat.conditions:
        lines.append(f"| {_md_names(c)} | {_md_params(c.params)} | {_md_pred(c.sensed)} | {_md_atom(c.backend)} | {c.description} |")
    lines += [
        "",
        "#### Actions",
        "",
        "| Action | Parameters | Sets / requests | Apollo parameter (9.0 default) | once.txt | Meaning |",
        "|---|---|---|---|---|---|",
    ]
    for a in cat.actions:
        effect = ", ".join(f"`{f}`" for f in (s.parameter for s in a.sets))
        if a.requests is not None:
            effect = f"manoeuvre `{a.requests.manoeuvre.value}`"
        if a.apollo is None:
            apollo = "—"
        else:
            default = "none" if a.apollo.default is None else f"{a.apollo.default} {a.apollo.default_unit}".replace(" ratio", "").replace(" bool", "")
            apollo = f"{a.apollo.parameter} ({default})"
        backend = "**none**" if a.backend is None else "<br>".join(f"`{ln.key}`" for ln in a.backend.lines)
        lines.append(f"| {_md_names(a)} | {_md_params(a.params)} | {effect} | {apollo} | {backend} | {a.description} |")
    lines += ["", "#### Sensed variables", "", "| Variable | Type | Backend key | Meaning |", "|---|---|---|---|"]
    for v in cat.sensed:
        kind = v.unit if v.type == "number" else (f"enum {{{', '.join(v.enum or ())}}}" if v.type == "enum" else "bool")
        lines.append(f"| `{v.name}` | {kind} | {'`' + v.backend_key + '`' if v.backend_key else '**none**'} | {v.description} |")
    return "\n".join(lines) + "\n"
