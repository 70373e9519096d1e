"""The immutable abstract syntax of STL formulas.

One frozen dataclass per operator. Every node has a ``span`` (where it came from in the
source, or ``None`` for nodes built in code); spans take no part in equality or hashing,
so two formulas are equal when they mean the same tree. ``str(node)`` prints the
canonical plain-STL syntax (see ``stlrobust.printer``), which parses back to an equal
tree.

Node families:

* numeric terms (``Term``): ``Const``, ``Signal``, ``Arith``, ``Neg``, ``Abs`` and the
  functions ``Sqrt``, ``Exp``, ``Log`` (natural), ``Pow`` (docs/semantics.md eq. 2a);
* formulas (``Formula``): ``BoolConst``, ``Compare`` (the atoms), ``Not``, ``And``,
  ``Or``, ``Implies``, ``Iff``, the future-time temporal operators ``Always``,
  ``Eventually``, ``Next``, ``Until`` and the past-time ones ``Historically``, ``Once``,
  ``Previous``, ``Since``; the derived ``Xor``, ``Unless`` (weak until), ``Rise`` and
  ``Fall`` (eqs. 8a, 13b, 16a).

Interval bounds are in the trace's time unit (the unit of ``Trace.time``); ``None`` as the
interval of a temporal operator means the unbounded ``[0, inf)``. The "kernel" subset that
the engine evaluates is given by ``KERNEL_NODES`` (``Implies``, ``Iff`` and the derived
operators are rewritten by ``stlrobust.normalize``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal, Union

from .span import SourceSpan

__all__ = [
    "Node",
    "Term",
    "Formula",
    "Interval",
    "Const",
    "Signal",
    "Arith",
    "Neg",
    "Abs",
    "Sqrt",
    "Exp",
    "Log",
    "Pow",
    "BoolConst",
    "Compare",
    "Not",
    "And",
    "Or",
    "Implies",
    "Iff",
    "Always",
    "Eventually",
    "Next",
    "Until",
    "Historically",
    "Once",
    "Previous",
    "Since",
    "Xor",
    "Unless",
    "Rise",
    "Fall",
    "TERM_NODES",
    "FORMULA_NODES",
    "KERNEL_NODES",
    "children",
]

ArithOp = Literal["+", "-", "*", "/"]
CompareOp = Literal["<", "<=", ">", ">=", "==", "!="]


def _span() -> SourceSpan | None:
    return field(default=None, compare=False, repr=False, kw_only=True)  # type: ignore[return-value]


@dataclass(frozen=True, slots=True)
class Interval:
    """A closed time window ``[lo, hi]`` relative to the current time; ``hi`` may be ``inf``."""

    lo: float
    hi: float
    span: SourceSpan | None = _span()

    @property
    def bounded(self) -> bool:
        return math.isfinite(self.hi)

    def __str__(self) -> str:
        from .printer import format_number

        hi = "inf" if math.isinf(self.hi) else format_number(self.hi)
        return f"[{format_number(self.lo)}, {hi}]"


class Node:
    """Base class of every AST node (an ABC in spirit: never instantiated)."""

    __slots__ = ()

    def __str__(self) -> str:
        from .printer import to_text

        return to_text(self)


# --------------------------------------------------------------------------- terms


@dataclass(frozen=True, slots=True, repr=True)
class Const(Node):
    value: float
    span: SourceSpan | None = _span()


@dataclass(frozen=True, slots=True)
class Signal(Node):
    """A named signal of the trace (``speed``, ``trafficLightAhead.color``, ...)."""

    name: str
    span: SourceSpan | None = _span()


@dataclass(frozen=True, slots=True)
class Arith(Node):
    op: ArithOp
    left: "Term"
    right: "Term"
    span: SourceSpan | None = _span()


@dataclass(frozen=True, slots=True)
class Neg(Node):
    arg: "Term"
    span: SourceSpan | None = _span()


@dataclass(frozen=True, slots=True)
class Abs(Node):
    arg: "Term"
    span: SourceSpan | None = _span()


@dataclass(frozen=True, slots=True)
class Sqrt(Node):
    """``sqrt(arg)``; IEEE: NaN for a negative argument (eq. 2a)."""

    arg: "Term"
    span: SourceSpan | None = _span()


@dataclass(frozen=True, slots=True)
class Exp(Node):
    """``exp(arg)``, e to the power ``arg``; +inf on overflow (eq. 2a)."""

    arg: "Term"
    span: SourceSpan | None = _span()


@dataclass(frozen=True, slots=True)
class Log(Node):
    """``log(arg)`` (also written ``ln``), the natural logarithm; -inf at 0, NaN for a
    negative argument (eq. 2a)."""

    arg: "Term"
    span: SourceSpan | None = _span()


@dataclass(frozen=True, slots=True)
class Pow(Node):
    """``pow(base, exponent)``, C's ``pow`` (eq. 2a); the exponent may be any term."""

    base: "Term"
    exponent: "Term"
    span: SourceSpan | None = _span()


Term = Union[Const, Signal, Arith, Neg, Abs, Sqrt, Exp, Log, Pow]

# ------------------------------------------------------------------------- formulas


@dataclass(frozen=True, slots=True)
class BoolConst(Node):
    """``true`` (robustness +inf) or ``false`` (robustness -inf)."""

    value: bool
    span: SourceSpan | None = _span()


@dataclass(frozen=True, slots=True)
class Compare(Node):
    """The atom ``left op right``; its robustness is given in docs/semantics.md."""

    op: CompareOp
    left: Term
    right: Term
    span: SourceSpan | None = _span()


@dataclass(frozen=True, slots=True)
class Not(Node):
    arg: "Formula"
    span: SourceSpan | None = _span()


@dataclass(frozen=True, slots=True)
class And(Node):
    left: "Formula"
    right: "Formula"
    span: SourceSpan | None = _span()


@dataclass(frozen=True, slots=True)
class Or(Node):
    left: "Formula"
    right: "Formula"
    span: SourceSpan | None = _span()


@dataclass(frozen=True, slots=True)
class Implies(Node):
    left: "Formula"
    right: "Formula"
    span: SourceSpan | None = _span()


@dataclass(frozen=True, slots=True)
class Iff(Node):
    left: "Formula"
    right: "Formula"
    span: SourceSpan | None = _span()


@dataclass(frozen=True, slots=True)
class Always(Node):
    arg: "Formula"
    interval: Interval | None = None
    span: SourceSpan | None = _span()


@dataclass(frozen=True, slots=True)
class Eventually(Node):
    arg: "Formula"
    interval: Interval | None = None
    span: SourceSpan | None = _span()


@dataclass(frozen=True, slots=True)
class Next(Node):
    """``next φ``: φ at the next sample. At the end of a finite trace the weak form is
    +inf and the strong form (``strong=True``) -inf."""

    arg: "Formula"
    strong: bool = False
    span: SourceSpan | None = _span()


@dataclass(frozen=True, slots=True)
class Until(Node):
    left: "Formula"
    right: "Formula"
    interval: Interval | None = None
    span: SourceSpan | None = _span()


@dataclass(frozen=True, slots=True)
class Historically(Node):
    arg: "Formula"
    interval: Interval | None = None
    span: SourceSpan | None = _span()


@dataclass(frozen=True, slots=True)
class Once(Node):
    arg: "Formula"
    interval: Interval | None = None
    span: SourceSpan | None = _span()


@dataclass(frozen=True, slots=True)
class Previous(Node):
    """``previous φ``: φ at the previous sample; at the first sample the weak form is +inf
    and the strong form -inf."""

    arg: "Formula"
    strong: bool = False
    span: SourceSpan | None = _span()


@dataclass(frozen=True, slots=True)
class Since(Node):
    left: "Formula"
    right: "Formula"
    interval: Interval | None = None
    span: SourceSpan | None = _span()


@dataclass(frozen=True, slots=True)
class Xor(Node):
    """``left xor right``: exactly one holds (eq. 8a)."""

    left: "Formula"
    right: "Formula"
    span: SourceSpan | None = _span()


@dataclass(frozen=True, slots=True)
class Unless(Node):
    """``left unless right`` (``W``), the weak until: ``left`` until ``right``, or ``left``
    over the whole window (eq. 13b)."""

    left: "Formula"
    right: "Formula"
    interval: Interval | None = None
    span: SourceSpan | None = _span()


@dataclass(frozen=True, slots=True)
class Rise(Node):
    """``rise φ``: φ holds now and did not at the previous sample (eq. 16a)."""

    arg: "Formula"
    span: SourceSpan | None = _span()


@dataclass(frozen=True, slots=True)
class Fall(Node):
    """``fall φ``: φ held at the previous sample and does not now (eq. 16a)."""

    arg: "Formula"
    span: SourceSpan | None = _span()


Formula = Union[
    BoolConst,
    Compare,
    Not,
    And,
    Or,
    Implies,
    Iff,
    Always,
    Eventually,
    Next,
    Until,
    Historically,
    Once,
    Previous,
    Since,
    Xor,
    Unless,
    Rise,
    Fall,
]

TERM_NODES: tuple[type, ...] = (Const, Signal, Arith, Neg, Abs, Sqrt, Exp, Log, Pow)
FORMULA_NODES: tuple[type, ...] = (
    BoolConst,
    Compare,
    Not,
    And,
    Or,
    Implies,
    Iff,
    Always,
    Eventually,
    Next,
    Until,
    Historically,
    Once,
    Previous,
    Since,
    Xor,
    Unless,
    Rise,
    Fall,
)
# What the engine evaluates after stlrobust.normalize has rewritten derived operators.
DERIVED_NODES: tuple[type, ...] = (Implies, Iff, Xor, Unless, Rise, Fall)
KERNEL_NODES: tuple[type, ...] = tuple(n for n in FORMULA_NODES if n not in DERIVED_NODES)


def children(node: Node) -> tuple[Node, ...]:
    """The direct sub-nodes (terms and formulas) of ``node``, left to right."""
    out = []
    for name in node.__dataclass_fields__:  # type: ignore[attr-defined]
        if name in ("span", "interval"):
            continue
        value = getattr(node, name)
        if isinstance(value, Node):
            out.append(value)
    return tuple(out)
