"""The plain STL surface (``grammars/plain_stl.lark``): one formula, words or symbols.

The base dialect: its builder is ``base._Builder`` with the plain atoms and operators, a
document is the one formula, and its syntax errors name each operator by its word.
"""

from __future__ import annotations

import math
import re
from typing import Any

from lark import Token, Tree

from .. import ast
from .base import Document, _Builder, _Ident, _meta_span, _span_of_token

__all__ = ["GRAMMAR_FILE", "DEFAULT_SIGNALS", "document", "character_hint", "token_hint", "relevant_terminals", "shown_expected"]

GRAMMAR_FILE = "plain_stl.lark"
# plain STL resolves no names: any identifier is a signal
DEFAULT_SIGNALS = None


class _PlainBuilder(_Builder):
    def start(self, meta: Any, children: list[Any]) -> ast.Node:
        return self.as_formula(children[0], "the formula")

    def name(self, meta: Any, children: list[Any]) -> Any:
        tok = children[0]
        return _Ident(str(tok), _span_of_token(tok))

    def infinity(self, meta: Any, children: list[Any]) -> ast.Node:
        return ast.Const(math.inf, span=_meta_span(meta))

    def true(self, meta: Any, children: list[Any]) -> ast.Node:
        return ast.BoolConst(True, span=_meta_span(meta))

    def false(self, meta: Any, children: list[Any]) -> ast.Node:
        return ast.BoolConst(False, span=_meta_span(meta))

    def abs_op(self, meta: Any, children: list[Any]) -> ast.Node:
        return ast.Abs(self.as_term(children[0], "abs(...)"), span=_meta_span(meta))

    def sqrt_op(self, meta: Any, children: list[Any]) -> ast.Node:
        return ast.Sqrt(self.as_term(children[0], "sqrt(...)"), span=_meta_span(meta))

    def exp_op(self, meta: Any, children: list[Any]) -> ast.Node:
        return ast.Exp(self.as_term(children[0], "exp(...)"), span=_meta_span(meta))

    def log_op(self, meta: Any, children: list[Any]) -> ast.Node:
        return ast.Log(self.as_term(children[0], "log(...)"), span=_meta_span(meta))

    def pow_op(self, meta: Any, children: list[Any]) -> ast.Node:
        base, exponent = children
        return ast.Pow(self.as_term(base, "the base of pow(...)"), self.as_term(exponent, "the exponent of pow(...)"),
                       span=_meta_span(meta))

    def neg_op(self, meta: Any, children: list[Any]) -> ast.Node:
        operand = children[-1]
        if self.literal_after_sign(operand):
            return ast.Const(-operand.value, span=_meta_span(meta))
        return ast.Neg(self.as_term(operand, "the operand of '-'"), span=_meta_span(meta))

    def pos_op(self, meta: Any, children: list[Any]) -> ast.Node:
        operand = children[-1]
        if self.literal_after_sign(operand):
            return ast.Const(operand.value, span=_meta_span(meta))
        return self.as_term(operand, "the operand of '+'")

    def arith_op(self, meta: Any, children: list[Any]) -> ast.Node:
        left, op, right = children
        where = f"the operand of {op}"
        return ast.Arith(str(op), self.as_term(left, where), self.as_term(right, where), span=_meta_span(meta))  # type: ignore[arg-type]

    def implies_op(self, meta: Any, children: list[Any]) -> ast.Node:
        return self._binary(ast.Implies, meta, children[0], children[-1], "'implies'")

    def iff_op(self, meta: Any, children: list[Any]) -> ast.Node:
        return self._binary(ast.Iff, meta, children[0], children[-1], "'iff'")

    def xor_op(self, meta: Any, children: list[Any]) -> ast.Node:
        return self._binary(ast.Xor, meta, children[0], children[-1], "'xor'")

    def unless_op(self, meta: Any, children: list[Any]) -> ast.Node:
        left, interval, right = children[0], children[-2], children[-1]
        where = "the operand of unless"
        return ast.Unless(self.as_formula(left, where), self.as_formula(right, where), interval, span=_meta_span(meta))

    def rise_op(self, meta: Any, children: list[Any]) -> ast.Node:
        return ast.Rise(self.as_formula(children[-1], "the operand of rise"), span=_meta_span(meta))

    def fall_op(self, meta: Any, children: list[Any]) -> ast.Node:
        return ast.Fall(self.as_formula(children[-1], "the operand of fall"), span=_meta_span(meta))

    def since_op(self, meta: Any, children: list[Any]) -> ast.Node:
        left, interval, right = children[0], children[-2], children[-1]
        where = "the operand of since"
        return ast.Since(self.as_formula(left, where), self.as_formula(right, where), interval, span=_meta_span(meta))

    def historically_op(self, meta: Any, children: list[Any]) -> ast.Node:
        return self._temporal(ast.Historically, meta, children, "historically")

    def once_op(self, meta: Any, children: list[Any]) -> ast.Node:
        return self._temporal(ast.Once, meta, children, "once")

    def next_op(self, meta: Any, children: list[Any]) -> ast.Node:
        return ast.Next(self.as_formula(children[-1], "the operand of next"), span=_meta_span(meta))

    def previous_op(self, meta: Any, children: list[Any]) -> ast.Node:
        return ast.Previous(self.as_formula(children[-1], "the operand of previous"), span=_meta_span(meta))

    def strong_next_op(self, meta: Any, children: list[Any]) -> ast.Node:
        return ast.Next(self.as_formula(children[-1], "the operand of strong next"), strong=True, span=_meta_span(meta))

    def strong_previous_op(self, meta: Any, children: list[Any]) -> ast.Node:
        arg = self.as_formula(children[-1], "the operand of strong previous")
        return ast.Previous(arg, strong=True, span=_meta_span(meta))

    def bound(self, meta: Any, children: list[Any]) -> float:
        sign, tok = children
        value = float(tok)
        return -value if sign is not None and str(sign) == "-" else value

    def inf_bound(self, meta: Any, children: list[Any]) -> float:
        return math.inf

    def closed_interval(self, meta: Any, children: list[Any]) -> ast.Interval:
        return self.make_interval(meta, children[0], children[1])

    def open_interval(self, meta: Any, children: list[Any]) -> ast.Interval:
        lo, hi = children
        if not math.isinf(hi):
            raise self.fail(
                "an interval can only be open at infinity",
                _meta_span(meta),
                f"write [{lo:g}, {hi:g}] (intervals are closed) or [{lo:g}, inf)",
            )
        return self.make_interval(meta, lo, hi)


def document(tree: Tree, text: str, source_name: str) -> Document:
    """The ``Document`` of one parsed plain formula."""
    builder = _PlainBuilder(text, source_name, "plain")
    formula = builder.transform(tree)
    return Document("plain", source_name, text, formula, boolean_uses=tuple(builder.boolean_uses), distance_uses=())


# --------------------------------------------------------------------------- syntax errors


def character_hint(char: str, rest: str) -> str | None:
    """A hint for an unexpected character ``char`` (``rest``: the text from it on)."""
    if char == "|":
        return "the plain surface has no |= assertions; write LawBreaker statements (name = ...; trace |= ...;)"
    if char in ";=":
        return "LawBreaker statements (name = ...; trace |= ...;) need dialect='lawbreaker' or 'auto'"
    if char == ".":
        return "the plain surface writes arithmetic as + - * / (LawBreaker's dotted .+ is not plain STL)"
    return None


def relevant_terminals(names: set[str], exc: Any, parser: Any) -> set[str]:
    """The expected terminals worth naming (all of them)."""
    return names


_PLAIN_SYNONYMS = {
    f"'{symbol}'": f"'{word}'"
    for word, symbols in {
        "and": ("&&", "&"), "or": ("||", "|"), "implies": ("->",), "iff": ("<->",), "not": ("!", "~"),
        "always": ("G",), "eventually": ("F",), "next": ("X",), "until": ("U",), "historically": ("H",),
        "once": ("O",), "since": ("S",), "previous": ("Y",), "unless": ("W",), "log": ("ln",),
    }.items()
    for symbol in symbols
}


def shown_expected(described: set[str]) -> set[str]:
    """One name per operator in "expected one of": the word, not its symbol synonyms."""
    return {_PLAIN_SYNONYMS.get(d, d) for d in described}


def token_hint(token: Token | None, expected: set[str], text: str) -> str | None:
    """A hint for an unexpected ``token`` (``None``: the end of the input) in plain STL."""
    value = "" if token is None else str(token)
    kind = "$END" if token is None else token.type
    before = text[: token.start_pos].rstrip() if token is not None and token.start_pos is not None else text.rstrip()
    call = _open_call(before)
    if value == "[" and re.search(r"\b(rise|fall)$", before):
        return "rise and fall take no interval: they compare a sample with the previous one"
    if value == "," and call in ("sqrt", "exp", "log", "ln", "abs"):
        return f"{call}(...) takes one argument; pow(base, exponent) takes two"
    if value == ")" and call == "pow":
        return "pow takes two arguments: pow(base, exponent)"
    if kind in ("IMPLIES", "IFF") or value in ("implies", "->", "iff", "<->"):
        return "implies and iff are not associative: add parentheses, e.g. (a -> b) -> c"
    if value in ("until", "U", "since", "S", "unless", "W"):
        return "until, unless and since are not associative: add parentheses"
    if value == "xor":
        return "xor is not associative: add parentheses, e.g. (a xor b) xor c"
    if kind == "COMPARE_OP":
        return "comparisons do not chain: write (a < b) and (b < c)"
    if kind == "NAME" and token is not None and token.start_pos > 0 and text[token.start_pos - 1].isdigit():
        return (
            "interval bounds and constants are plain numbers; bounds are in the trace's time unit "
            "(the unit of Trace.time), with no unit suffix"
        )
    if kind in ("SEMICOLON", "EQUAL") or value in (";", "="):
        return "LawBreaker statements need dialect='lawbreaker' (or dialect='auto')"
    return None


def _open_call(before: str) -> str | None:
    """The function whose parenthesis is still open at the end of ``before`` (``pow`` in
    ``pow(x``), or None."""
    depth = 0
    for pos in range(len(before) - 1, -1, -1):
        ch = before[pos]
        if ch == ")":
            depth += 1
        elif ch == "(":
            if depth == 0:
                match = re.search(r"([A-Za-z_]\w*)\s*$", before[:pos])
                return match.group(1) if match else None
            depth -= 1
    return None
