"""The typed, immutable abstract syntax of μDrive programs.

A ``Program`` is a tuple of ``Rule`` objects, in source order. Rules are identified by their
position: names are labels and may repeat (three rules of wkyml/UDriver ``Rule.md`` are all
called "Wait for vehicles within the intersection."). Each rule has

* a ``trigger``: ``Always`` or an ``Event`` (a call, e.g. ``in_lane``);
* ``conditions``: ``Condition`` calls, ANDed, each possibly ``negated`` (``!``);
* ``actions``: at least one ``Action`` call;
* an optional ``until``: the exit event, possibly negated (``until !is_raining``).

A call is a ``name`` and positional ``args``; an argument is a ``Number`` (``int`` or finite
``float``; ``50%`` is parsed as ``0.5``), a ``Bool``, an enum ``Word`` or a ``String``. Names
and arguments are kept as written (aliases such as ``stop_dist`` or the enum word ``r``
included); ``mudrive.catalogue`` resolves them and ``mudrive.check`` validates them.

Every node is a frozen pydantic v2 model with ``extra="forbid"`` and a ``kind`` tag, so the
generic pydantic dump (``node.model_dump()``) round-trips through ``Program.model_validate``.
``span`` (where the node came from in the source; ``None`` for nodes built in code) takes no
part in equality, hashing, dumps or the JSON Schema: two programs are equal when they are the
same tree. ``Program`` also keeps ``source_text``/``source_name`` (likewise out of equality)
so diagnostics can show the offending line.
"""

from __future__ import annotations

import math
import re
from typing import Annotated, Any, ClassVar, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, StrictBool, StrictFloat, StrictInt, StrictStr, field_validator
from pydantic.json_schema import SkipJsonSchema

from stlrobust.span import SourceSpan

__all__ = [
    "Node",
    "Number",
    "Bool",
    "Word",
    "String",
    "Arg",
    "Call",
    "Always",
    "Event",
    "Trigger",
    "Condition",
    "Action",
    "Until",
    "Rule",
    "Program",
    "KEYWORDS",
    "MAX_INT",
]

# Integers are 64-bit: every parameter range is far inside, and Python cannot print ints of
# more than 4300 digits (sys.int_info.default_max_str_digits), so messages stay printable.
MAX_INT = 2**63 - 1

# The language's keywords: never usable as a call name or an enum word.
KEYWORDS: frozenset[str] = frozenset({"rule", "trigger", "always", "condition", "then", "until", "end"})


class Node(BaseModel):
    """Base of every AST node: frozen, no extra fields, span outside equality."""

    model_config = ConfigDict(frozen=True, extra="forbid", arbitrary_types_allowed=True)

    # Fields that are metadata, not meaning: left out of ==, hash, dumps and the schema.
    _META: ClassVar[frozenset[str]] = frozenset({"span", "source_text", "source_name"})

    span: SkipJsonSchema[SourceSpan | None] = Field(default=None, exclude=True, repr=False)

    def _key(self) -> tuple[Any, ...]:
        return tuple(getattr(self, name) for name in type(self).model_fields if name not in self._META)

    def __eq__(self, other: object) -> bool:
        if type(self) is not type(other):
            return NotImplemented
        return self._key() == other._key()  # type: ignore[attr-defined]

    def __hash__(self) -> int:
        return hash((type(self).__name__, self._key()))


# ----------------------------------------------------------------------------- arguments


class Number(Node):
    """A numeric argument, in the unit the catalogue gives the parameter (km/h, m, fraction)."""

    kind: Literal["number"] = "number"
    value: StrictInt | StrictFloat

    @field_validator("value")
    @classmethod
    def _finite(cls, value: int | float) -> int | float:
        if isinstance(value, float) and not math.isfinite(value):
            raise ValueError("a number must be finite")
        if isinstance(value, int) and abs(value) > MAX_INT:
            raise ValueError("an integer must lie within ±2**63 - 1")
        return value


class Bool(Node):
    kind: Literal["bool"] = "bool"
    value: StrictBool


class Word(Node):
    """An enum word as written (``left``, ``r``, ``red``); the catalogue resolves aliases."""

    kind: Literal["word"] = "word"
    value: StrictStr

    @field_validator("value")
    @classmethod
    def _identifier(cls, value: str) -> str:
        _check_identifier(value, "an enum word")
        if value in ("true", "false", "True", "False"):
            raise ValueError(f"{value!r} is a boolean: use Bool")
        return value


class String(Node):
    kind: Literal["string"] = "string"
    value: StrictStr


Arg = Annotated[Union[Number, Bool, Word, String], Field(discriminator="kind")]


_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]*")  # the grammar's NAME terminal


def _check_identifier(value: str, what: str) -> None:
    if not _IDENTIFIER.fullmatch(value):
        raise ValueError(f"{what} must match [A-Za-z_][A-Za-z0-9_-]*, got {value!r}")
    if value in KEYWORDS:
        raise ValueError(f"{what} cannot be the keyword {value!r}")


# ----------------------------------------------------------------------------- calls


class Call(Node):
    """A name with positional arguments: ``follow_dist(10)``, ``change_lane(right, 1)``, ``stop``."""

    name: StrictStr
    args: tuple[Arg, ...] = ()

    @field_validator("name")
    @classmethod
    def _name(cls, value: str) -> str:
        _check_identifier(value, "a call name")
        return value


class Always(Node):
    """The trigger ``always``: the rule is considered on every planning tick."""

    kind: Literal["always"] = "always"


class Event(Call):
    """A trigger event (``in_lane``, ``entering_junction``, ``stopping``, ...)."""

    kind: Literal["event"] = "event"


Trigger = Annotated[Union[Always, Event], Field(discriminator="kind")]


class Condition(Call):
    """One conjunct of a rule's condition block; ``negated`` is a leading ``!``."""

    kind: Literal["condition"] = "condition"
    negated: StrictBool = False


class Action(Call):
    """One action of a rule's ``then`` block."""

    kind: Literal["action"] = "action"


class Until(Call):
    """The exit event of a latched rule; ``negated`` fires when the state stops holding."""

    kind: Literal["until"] = "until"
    negated: StrictBool = False


# ----------------------------------------------------------------------------- rules


class Rule(Node):
    kind: Literal["rule"] = "rule"
    name: StrictStr
    trigger: Trigger
    conditions: tuple[Condition, ...] = ()
    actions: tuple[Action, ...] = Field(min_length=1)
    until: Until | None = None


class Program(Node):
    """A whole μDrive program: one or more rules in source order."""

    kind: Literal["program"] = "program"
    rules: tuple[Rule, ...] = Field(min_length=1)
    source_text: SkipJsonSchema[str | None] = Field(default=None, exclude=True, repr=False)
    source_name: SkipJsonSchema[str] = Field(default="<string>", exclude=True, repr=False)

    def __str__(self) -> str:
        from .printer import format_program

        return format_program(self)
