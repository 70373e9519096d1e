"""Canonical text of a formula, in the plain STL surface (``grammars/plain_stl.lark``).

``to_text(node)`` writes the fewest parentheses the plain grammar's precedence needs, plus
parentheses around the operand of every prefix operator (``always[0, 2] (speed > 0.5)``)
for readability. ``stlrobust.parse(to_text(f), dialect="plain") == f`` for every formula
whose constants are not NaN and whose signal names are identifiers (the round-trip property
of tests/stlrobust/test_printer.py).

The LawBreaker dialect's own forms (``to_lawbreaker``, ``to_lawbreaker_rtamt``) are printed by
``stlrobust.dialects.lawbreaker``.
"""

from __future__ import annotations

import math

from . import ast

__all__ = ["to_text", "format_number"]


def format_number(x: float) -> str:
    """The shortest text that reads back as exactly ``x``: ``2``, ``0.5``, ``1e-07``, ``inf``."""
    x = float(x)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    if x.is_integer() and abs(x) < 1e16:
        text = str(int(x))
        return "-0" if text == "0" and math.copysign(1.0, x) < 0 else text
    return repr(x)


# Binding strength, loosest first; mirrors grammars/plain_stl.lark.
_IFF, _IMPLIES, _OR, _AND, _BINTEMP, _PREFIX, _ATOM = range(7)
_SUM, _PRODUCT, _SIGNED, _PRIMARY = range(4)

_WORD = {
    ast.And: "and",
    ast.Or: "or",
    ast.Implies: "implies",
    ast.Iff: "iff",
    ast.Xor: "xor",
    ast.Until: "until",
    ast.Unless: "unless",
    ast.Since: "since",
}
_LEVEL = {
    ast.Iff: _IFF,
    ast.Xor: _IFF,
    ast.Unless: _BINTEMP,
    ast.Implies: _IMPLIES,
    ast.Or: _OR,
    ast.And: _AND,
    ast.Until: _BINTEMP,
    ast.Since: _BINTEMP,
}
_LEFT_ASSOC = (ast.And, ast.Or)
_PREFIX_WORD = {
    ast.Not: "not",
    ast.Always: "always",
    ast.Eventually: "eventually",
    ast.Historically: "historically",
    ast.Once: "once",
    ast.Next: "next",
    ast.Previous: "previous",
    ast.Rise: "rise",
    ast.Fall: "fall",
}
_FUNCTION_WORD = {ast.Sqrt: "sqrt", ast.Exp: "exp", ast.Log: "log"}


def _interval(iv: ast.Interval | None) -> str:
    if iv is None:
        return ""
    if math.isinf(iv.hi) and iv.hi > 0:
        return f"[{format_number(iv.lo)}, inf)"
    return f"[{format_number(iv.lo)}, {format_number(iv.hi)}]"


def _level(node: ast.Node) -> int:
    if type(node) in _LEVEL:
        return _LEVEL[type(node)]
    if type(node) in _PREFIX_WORD:
        return _PREFIX
    return _ATOM


def _formula(node: ast.Node, min_level: int) -> str:
    text = _formula_bare(node)
    return f"({text})" if _level(node) < min_level else text


def _formula_bare(node: ast.Node) -> str:
    kind = type(node)
    if kind in _LEVEL:
        level = _LEVEL[kind]
        left_min = level if kind in _LEFT_ASSOC else level + 1
        op = _WORD[kind] + _interval(getattr(node, "interval", None))
        return f"{_formula(node.left, left_min)} {op} {_formula(node.right, level + 1)}"  # type: ignore[attr-defined]
    if kind in _PREFIX_WORD:
        word = _PREFIX_WORD[kind]
        if getattr(node, "strong", False):
            word = "strong " + word
        return f"{word}{_interval(getattr(node, 'interval', None))} ({_formula_bare(node.arg)})"  # type: ignore[attr-defined]
    if kind is ast.BoolConst:
        return "true" if node.value else "false"  # type: ignore[attr-defined]
    if kind is ast.Compare:
        return f"{_term(node.left, _SUM)} {node.op} {_term(node.right, _SUM)}"  # type: ignore[attr-defined]
    if kind in ast.TERM_NODES:
        return _term(node, _SUM)
    raise TypeError(f"not a formula node: {node!r}")


def _term_level(node: ast.Node) -> int:
    if isinstance(node, ast.Arith):
        return _SUM if node.op in "+-" else _PRODUCT
    if isinstance(node, ast.Neg):
        return _SIGNED
    if isinstance(node, ast.Const) and (node.value < 0 or math.copysign(1.0, node.value) < 0):
        return _SIGNED
    return _PRIMARY


def _term(node: ast.Node, min_level: int) -> str:
    text = _term_bare(node)
    return f"({text})" if _term_level(node) < min_level else text


def _term_bare(node: ast.Node) -> str:
    if isinstance(node, ast.Const):
        return format_number(node.value)
    if isinstance(node, ast.Signal):
        return node.name
    if isinstance(node, ast.Abs):
        return f"abs({_term(node.arg, _SUM)})"
    if type(node) in _FUNCTION_WORD:
        return f"{_FUNCTION_WORD[type(node)]}({_term(node.arg, _SUM)})"  # type: ignore[attr-defined]
    if isinstance(node, ast.Pow):
        return f"pow({_term(node.base, _SUM)}, {_term(node.exponent, _SUM)})"
    if isinstance(node, ast.Neg):
        # A sign right before a number literal belongs to the literal, so the operand of a
        # negation is parenthesised unless it is a name or a function call.
        inner = node.arg
        if isinstance(inner, (ast.Signal, ast.Abs, ast.Sqrt, ast.Exp, ast.Log, ast.Pow)):
            return f"-{_term_bare(inner)}"
        return f"-({_term_bare(inner)})"
    if isinstance(node, ast.Arith):
        level = _SUM if node.op in "+-" else _PRODUCT
        right_min = level + 1
        return f"{_term(node.left, level)} {node.op} {_term(node.right, right_min)}"
    raise TypeError(f"not a term node: {node!r}")


def to_text(node: ast.Node) -> str:
    """The canonical plain-STL text of ``node`` (a formula or a term)."""
    if isinstance(node, ast.Interval):
        return str(node)
    return _formula_bare(node)
