"""The LawBreaker dialect's printers.

``to_lawbreaker(node)`` writes a formula in the LawBreaker dialect (``G``, ``~``, ``&``,
dotted arithmetic), for the formulas that dialect can express; it parses back to an equal
tree with ``dialect="lawbreaker"``.

``to_lawbreaker_rtamt(node, signals)`` writes the formula as rtamt text with LawBreaker's
vocabulary: ``always``/``eventually``/``and``/``or``/``not``, ``->`` kept, and LawBreaker's
rtamt variable names (``trafficLightAheadcolor``, ``NPCAheadAhead``), every operation in
parentheses. It is the formula LawBreaker's translation
(``AssertionExtraction.SingleAssertion.translate``) hands rtamt, not that text character
for character: LawBreaker keeps the parentheses the spec file wrote (its
``parser/ast/assertion/assertion.py`` has a node for them, ``KuoHaoWithGeneral``) besides
the ones each operator node prints, and prints a distance bound as a float (``stoplineAhead<=2.0``), while this printer
parenthesises every node once and writes numbers shortest (``2``). The tests compare the
two token by token with parentheses dropped and ``2.0`` read as ``2``, and check that rtamt
gives both the same robustness.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from ... import ast
from ...printer import _FUNCTION_WORD, format_number

__all__ = ["to_lawbreaker", "to_lawbreaker_rtamt"]


# the rtamt form
_RTAMT_PREFIX = {
    ast.Always: "always",
    ast.Eventually: "eventually",
    ast.Next: "next",
    ast.Historically: "historically",
    ast.Once: "once",
    ast.Previous: "prev",
}
_RTAMT_BINARY = {ast.And: "and", ast.Or: "or", ast.Implies: "->", ast.Iff: "<->", ast.Xor: "xor", ast.Until: "until",
                 ast.Unless: "unless", ast.Since: "since"}


def _rtamt_interval(iv: ast.Interval | None) -> str:
    if iv is None:
        return ""
    return f"[{format_number(iv.lo)},{format_number(iv.hi)}]"


def to_lawbreaker_rtamt(node: ast.Node, monitor_names: Mapping[str, str] | None = None) -> str:
    """``node`` as rtamt text in LawBreaker's vocabulary: the formula LawBreaker's
    translation gives rtamt, parenthesised and numbered this printer's way (see the module
    docstring), not LawBreaker's text itself.

    ``monitor_names`` maps canonical signal names to LawBreaker's rtamt variable names
    (``{name: info.monitor_name}`` of a ``SignalTable``); unlisted names lose their dots,
    as in LawBreaker. ``!=`` is written ``!==``, rtamt's spelling.
    """
    names = monitor_names or {}

    def term(n: ast.Node) -> str:
        if isinstance(n, ast.Const):
            return format_number(n.value)
        if isinstance(n, ast.Signal):
            return names.get(n.name, n.name.replace(".", ""))
        if isinstance(n, ast.Arith):
            return f"({term(n.left)}{n.op}{term(n.right)})"
        if isinstance(n, ast.Neg):
            return f"(-{term(n.arg)})"
        if isinstance(n, (ast.Abs, ast.Sqrt, ast.Exp)):
            return f"{type(n).__name__.lower()}({term(n.arg)})"
        if isinstance(n, ast.Pow):
            return f"pow({term(n.base)},{term(n.exponent)})"
        raise TypeError(f"{type(n).__name__} cannot be written for rtamt")

    def formula(n: ast.Node) -> str:
        kind = type(n)
        if kind is ast.Compare:
            op = "!==" if n.op == "!=" else n.op  # type: ignore[attr-defined]
            return f"({term(n.left)}{op}{term(n.right)})"  # type: ignore[attr-defined]
        if kind is ast.BoolConst:
            return "true" if n.value else "false"  # type: ignore[attr-defined]
        if kind is ast.Not:
            return f"(not {formula(n.arg)})"  # type: ignore[attr-defined]
        if kind in (ast.Rise, ast.Fall):
            return f"({kind.__name__.lower()}({formula(n.arg)}))"  # type: ignore[attr-defined]
        if kind in _RTAMT_PREFIX:
            word = _RTAMT_PREFIX[kind] + _rtamt_interval(getattr(n, "interval", None))
            return f"({word} {formula(n.arg)})"  # type: ignore[attr-defined]
        if kind in _RTAMT_BINARY:
            word = _RTAMT_BINARY[kind] + _rtamt_interval(getattr(n, "interval", None))
            return f"({formula(n.left)} {word} {formula(n.right)})"  # type: ignore[attr-defined]
        raise TypeError(f"not a formula node: {n!r}")

    return formula(node)


# ------------------------------------------------------------------------- LawBreaker form

# Binding strength, loosest first; mirrors grammars/lawbreaker_stl.lark (all binary
# operators left-associative).
_LB_IMPLIES, _LB_OR, _LB_AND, _LB_UNTIL, _LB_PREFIX, _LB_ATOM = range(6)
_LB_BINARY = {ast.Implies: ("->", _LB_IMPLIES), ast.Or: ("|", _LB_OR), ast.And: ("&", _LB_AND), ast.Until: ("U", _LB_UNTIL)}
_LB_PREFIX_OP = {ast.Not: "~", ast.Always: "G", ast.Eventually: "F", ast.Next: "X"}
_LB_RESERVED = frozenset(
    "G F X U Trace EXE CreateScenario related to deg rad green red yellow off forward left right".split()
)


def _lb_number(x: float) -> str:
    """A LawBreaker number literal (digits, optional fraction; no exponent, no inf)."""
    if not math.isfinite(x):
        raise ValueError(f"{x!r} cannot be written in the LawBreaker dialect")
    text = repr(abs(float(x)))
    if "e" in text or "E" in text:
        from decimal import Decimal

        text = format(Decimal(text), "f")
    if text.endswith(".0"):
        text = text[:-2]
    return ("-" if math.copysign(1.0, x) < 0 else "") + text


def to_lawbreaker(node: ast.Node) -> str:
    """``node`` in the LawBreaker dialect; ``ValueError`` for what that dialect cannot say
    (past-time operators, ``iff``, ``true``/``false``, ``abs``, strong next, infinite bounds)."""

    def term(n: ast.Node, need_atom: bool) -> str:
        if isinstance(n, ast.Const):
            text = _lb_number(n.value)
            return f"({text})" if need_atom and text.startswith("-") else text
        if isinstance(n, ast.Signal):
            if n.name in _LB_RESERVED:
                raise ValueError(f"the signal name {n.name!r} is reserved in the LawBreaker dialect")
            return n.name
        if isinstance(n, ast.Neg):
            inner = term(n.arg, True)
            text = f"-{inner}" if isinstance(n.arg, ast.Signal) else f"-({term(n.arg, False)})"
            return f"({text})" if need_atom else text
        if isinstance(n, ast.Arith):
            # the dotted operators share one left-associative level
            text = f"{term(n.left, False)} .{n.op} {term(n.right, True)}"
            return f"({text})" if need_atom else text
        if type(n) in _FUNCTION_WORD:
            return f"{_FUNCTION_WORD[type(n)]}({term(n.arg, False)})"  # type: ignore[attr-defined]
        if isinstance(n, ast.Pow):
            return f"pow({term(n.base, False)}, {term(n.exponent, False)})"
        raise ValueError(f"{type(n).__name__} cannot be written in the LawBreaker dialect")

    def interval(iv: ast.Interval | None) -> str:
        if iv is None:
            return ""
        if not math.isfinite(iv.hi):
            raise ValueError("LawBreaker intervals are bounded; leave the interval out for [0, inf)")
        return f"[{_lb_number(iv.lo)},{_lb_number(iv.hi)}]"

    def level(n: ast.Node) -> int:
        if type(n) in _LB_BINARY:
            return _LB_BINARY[type(n)][1]
        if type(n) in _LB_PREFIX_OP:
            return _LB_PREFIX
        return _LB_ATOM

    def formula(n: ast.Node, min_level: int) -> str:
        kind = type(n)
        if kind in _LB_BINARY:
            op, lvl = _LB_BINARY[kind]
            op += interval(getattr(n, "interval", None))
            text = f"{formula(n.left, lvl)} {op} {formula(n.right, lvl + 1)}"  # type: ignore[attr-defined]
        elif kind in _LB_PREFIX_OP:
            if kind is ast.Next and n.strong:  # type: ignore[attr-defined]
                raise ValueError("strong next cannot be written in the LawBreaker dialect")
            text = f"{_LB_PREFIX_OP[kind]}{interval(getattr(n, 'interval', None))}({formula(n.arg, 0)})"  # type: ignore[attr-defined]
        elif kind is ast.Compare:
            text = f"{term(n.left, False)} {n.op} {term(n.right, False)}"  # type: ignore[attr-defined]
        elif kind in (ast.Rise, ast.Fall):
            text = f"{kind.__name__.lower()}({formula(n.arg, 0)})"  # type: ignore[attr-defined]
        else:
            raise ValueError(f"{kind.__name__} cannot be written in the LawBreaker dialect")
        return f"({text})" if level(n) < min_level else text

    return formula(node, 0)
