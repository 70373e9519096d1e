"""Rewrite a formula into the kernel operator set (``ast.KERNEL_NODES``) and fold constants.

* ``a -> b``   becomes ``not a or b``;
* ``a <-> b``  becomes ``(not a or b) and (not b or a)`` (the conjunction of the two
  implications);
* ``a xor b`` becomes ``(a and not b) or (not a and b)`` (eq. 8a), ``a unless[x, y] b``
  becomes ``always[0, y] a or a until[x, y] b`` (eq. 13b), ``rise a`` becomes
  ``previous (not a) and a`` and ``fall a`` becomes ``previous a and not a`` (eq. 16a);
* with ``semantics="rtamt"`` (docs/semantics.md §6), ``<->`` and ``xor`` are kept: the
  engine evaluates them as rtamt 0.4.10 does, -|a - b| and |a - b|;
* an explicit ``[0, inf)`` interval becomes ``None`` (the same unbounded window);
* constant folding, only where the result is exactly what evaluation would give:
  arithmetic, negation and ``abs`` over constants (IEEE arithmetic is the same at compile
  time as at run time; a division by zero and a NaN result are left alone), ``not not a`` -> ``a``,
  ``not true`` -> ``false``, and ``true``/``false`` absorbed by ``and``/``or``
  (robustness +inf/-inf are the neutral/absorbing elements of min and max). The functions
  sqrt, exp, log and pow are left to run time (their operands are folded).

Temporal operators over ``true``/``false`` are *not* folded: on a finite trace an empty
window gives +inf for ``always`` and -inf for ``eventually`` whatever the operand is.
Spans are kept: a rewritten node carries the span of the node it replaces.
"""

from __future__ import annotations

import math

from . import ast

__all__ = ["normalize", "fold_term", "SEMANTICS"]

#: the semantics a Spec evaluates in (docs/semantics.md): the textbook equations, rtamt
#: 0.4.10's discrete departures from them (§6), or LawBreaker's own numbers
#: (``stlrobust.dialects.lawbreaker.semantics``: rtamt 0.2.8 dense time)
SEMANTICS = ("textbook", "rtamt", "lawbreaker")


def fold_term(term: ast.Node) -> ast.Node:
    """``term`` with every constant sub-expression evaluated."""
    if isinstance(term, (ast.Const, ast.Signal)):
        return term
    if isinstance(term, ast.Neg):
        arg = fold_term(term.arg)
        if isinstance(arg, ast.Const):
            return ast.Const(-arg.value, span=term.span)
        return ast.Neg(arg, span=term.span)
    if isinstance(term, ast.Abs):
        arg = fold_term(term.arg)
        if isinstance(arg, ast.Const):
            return ast.Const(abs(arg.value), span=term.span)
        return ast.Abs(arg, span=term.span)
    if isinstance(term, (ast.Sqrt, ast.Exp, ast.Log)):
        return type(term)(fold_term(term.arg), span=term.span)
    if isinstance(term, ast.Pow):
        return ast.Pow(fold_term(term.base), fold_term(term.exponent), span=term.span)
    if isinstance(term, ast.Arith):
        left, right = fold_term(term.left), fold_term(term.right)
        if isinstance(left, ast.Const) and isinstance(right, ast.Const):
            value = _arith(term.op, left.value, right.value)
            # 0 * inf and inf - inf stay as written: a NaN constant could not be printed
            if value is not None and not math.isnan(value):
                return ast.Const(value, span=term.span)
        return ast.Arith(term.op, left, right, span=term.span)
    raise TypeError(f"not a term node: {term!r}")


def _arith(op: str, a: float, b: float) -> float | None:
    if op == "+":
        return a + b
    if op == "-":
        return a - b
    if op == "*":
        return a * b
    if b == 0:
        return None  # the engine decides what x/0 means; do not guess here
    return a / b


def _interval(iv: ast.Interval | None) -> ast.Interval | None:
    if iv is not None and iv.lo == 0 and math.isinf(iv.hi) and iv.hi > 0:
        return None
    return iv


def normalize(node: ast.Node, semantics: str = "textbook") -> ast.Node:
    """The kernel form of ``node`` (see the module docstring)."""
    if semantics == "rtamt":
        return _normalize(node, True)
    return _normalize(node, False)


def _normalize(node: ast.Node, rtamt: bool) -> ast.Node:
    def normalize(n: ast.Node) -> ast.Node:
        return _normalize(n, rtamt)

    kind = type(node)
    span = node.span  # type: ignore[attr-defined]
    if kind is ast.Compare:
        return ast.Compare(node.op, fold_term(node.left), fold_term(node.right), span=span)  # type: ignore[attr-defined]
    if kind is ast.BoolConst:
        return node
    if kind is ast.Not:
        arg = normalize(node.arg)  # type: ignore[attr-defined]
        if isinstance(arg, ast.Not):
            return arg.arg
        if isinstance(arg, ast.BoolConst):
            return ast.BoolConst(not arg.value, span=span)
        return ast.Not(arg, span=span)
    if kind is ast.Implies:
        left = normalize(ast.Not(node.left, span=node.left.span))  # type: ignore[attr-defined]
        return _or(left, normalize(node.right), span)  # type: ignore[attr-defined]
    if kind in (ast.Iff, ast.Xor) and rtamt:
        return kind(normalize(node.left), normalize(node.right), span=span)  # type: ignore[attr-defined]
    if kind is ast.Xor:  # eq. 8a
        a, b = normalize(node.left), normalize(node.right)  # type: ignore[attr-defined]
        return _or(_and(a, normalize(ast.Not(b, span=span)), span), _and(normalize(ast.Not(a, span=span)), b, span), span)
    if kind is ast.Unless:  # eq. 13b, as rtamt 0.4.10 expands it
        a, b = normalize(node.left), normalize(node.right)  # type: ignore[attr-defined]
        iv = node.interval  # type: ignore[attr-defined]
        whole = None if iv is None else _interval(ast.Interval(0.0, iv.hi, span=iv.span))
        return _or(ast.Always(a, whole, span=span), ast.Until(a, b, _interval(iv), span=span), span)
    if kind is ast.Rise:  # eq. 16a
        a = normalize(node.arg)  # type: ignore[attr-defined]
        return _and(ast.Previous(normalize(ast.Not(a, span=span)), span=span), a, span)
    if kind is ast.Fall:  # eq. 16a
        a = normalize(node.arg)  # type: ignore[attr-defined]
        return _and(ast.Previous(a, span=span), normalize(ast.Not(a, span=span)), span)
    if kind is ast.Iff:
        a, b = node.left, node.right  # type: ignore[attr-defined]
        forward = normalize(ast.Implies(a, b, span=span))
        backward = normalize(ast.Implies(b, a, span=span))
        return _and(forward, backward, span)
    if kind is ast.And:
        return _and(normalize(node.left), normalize(node.right), span)  # type: ignore[attr-defined]
    if kind is ast.Or:
        return _or(normalize(node.left), normalize(node.right), span)  # type: ignore[attr-defined]
    if kind in (ast.Always, ast.Eventually, ast.Historically, ast.Once):
        return kind(normalize(node.arg), _interval(node.interval), span=span)  # type: ignore[attr-defined]
    if kind in (ast.Next, ast.Previous):
        return kind(normalize(node.arg), node.strong, span=span)  # type: ignore[attr-defined]
    if kind in (ast.Until, ast.Since):
        return kind(normalize(node.left), normalize(node.right), _interval(node.interval), span=span)  # type: ignore[attr-defined]
    raise TypeError(f"not a formula node: {node!r}")


def _and(left: ast.Node, right: ast.Node, span: object) -> ast.Node:
    for a, b in ((left, right), (right, left)):
        if isinstance(a, ast.BoolConst):
            return b if a.value else a
    return ast.And(left, right, span=span)  # type: ignore[arg-type]


def _or(left: ast.Node, right: ast.Node, span: object) -> ast.Node:
    for a, b in ((left, right), (right, left)):
        if isinstance(a, ast.BoolConst):
            return a if a.value else b
    return ast.Or(left, right, span=span)  # type: ignore[arg-type]
