"""What every dialect's parser shares: the results, spans and the base tree builder.

``stlrobust.parser`` is the driver (grammar loading, Lark's errors, choosing the dialect);
each dialect is one module of this package (``plain``, ``lawbreaker``) with its grammar
file, its tree builder on top of ``_Builder`` below, its document assembly, and the hints
its syntax errors give. Adding a dialect is one module and one row of ``DIALECTS``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any, Literal

from lark import Lark, Token, Tree

from .. import ast
from ..errors import Diagnostic, StlSyntaxError
from ..span import SourceSpan

__all__ = ["Definition", "Document"]


# ------------------------------------------------------------------------------ results


@dataclass(frozen=True)
class Definition:
    """A named statement of a LawBreaker file: ``name = <body>;``.

    ``kind`` is ``"formula"`` (a sub-formula macro), ``"term"`` (a named number or numeric
    expression), ``"alias"`` (a bare name: a boolean signal, or a term, depending on use) or
    ``"scenario"`` (a scenario value; ``node`` is ``None``).
    """

    name: str
    kind: Literal["formula", "term", "alias", "scenario"]
    node: ast.Node | None
    span: SourceSpan


@dataclass(frozen=True)
class Document:
    """Everything a parse of one source text found.

    ``formula`` is the asserted formula with macros inlined (the conjunction of every
    ``trace |= ...`` in file order, or the plain formula). ``laws`` lists the top-level
    conjuncts of the assertions as ``(name, formula)``: a conjunct that is a macro name keeps
    that name; any other conjunct is named ``<trace>#<position>`` (``trace#2``). ``laws`` is
    empty for a plain formula and for an assertion that is a single unnamed formula.
    """

    dialect: Literal["lawbreaker", "plain"]
    source_name: str
    text: str
    formula: ast.Node
    definitions: tuple[Definition, ...] = ()
    laws: tuple[tuple[str, ast.Node], ...] = ()
    traces: tuple[str, ...] = ()
    # places where a bare name was read as the boolean `name == 1`, and where `name(r)` was
    # read as the distance test `name <= r`: the checker verifies the signal's kind there
    boolean_uses: tuple[tuple[str, SourceSpan], ...] = ()
    distance_uses: tuple[tuple[str, SourceSpan, float], ...] = ()


# ------------------------------------------------------------------------------- spans


def _span_of_token(tok: Token) -> SourceSpan:
    return SourceSpan(tok.start_pos, tok.end_pos, tok.line, tok.column, tok.end_line, tok.end_column)


def _span_at(text: str, offset: int, length: int = 1) -> SourceSpan:
    offset = max(0, min(offset, len(text)))
    end = min(len(text), offset + length) if offset < len(text) else offset
    return SourceSpan.from_offsets(text, offset, end)


def _syntax_error(
    text: str,
    source_name: str,
    message: str,
    span: SourceSpan | None,
    *,
    expected: Iterable[str] = (),
    hint: str | None = None,
) -> StlSyntaxError:
    return StlSyntaxError(
        [
            Diagnostic(
                message,
                span=span,
                source_name=source_name,
                source_text=text,
                expected=tuple(expected),
                hint=hint,
                code="syntax",
            )
        ]
    )


def _terminal_names(parser: Lark, literals: Iterable[str]) -> set[str]:
    wanted = set(literals)
    return {t.name for t in parser.terminals if t.pattern.type == "str" and t.pattern.value in wanted}


# ---------------------------------------------------------------------- transformer values


class _Value:
    """An intermediate value of the transformer that is not (yet) an AST node."""

    __slots__ = ("span",)

    def __init__(self, span: SourceSpan) -> None:
        self.span = span


class _Ident(_Value):
    """A bare name: a signal when used as a number, ``name == 1`` when used as a formula."""

    __slots__ = ("name",)

    def __init__(self, name: str, span: SourceSpan) -> None:
        super().__init__(span)
        self.name = name


class _Scenario(_Value):
    """A LawBreaker scenario value (string, tuple, AV(...), CreateScenario{...}, ...)."""

    __slots__ = ("what",)

    def __init__(self, what: str, span: SourceSpan) -> None:
        super().__init__(span)
        self.what = what


class _Clock(_Value):
    """A time of day ``HH:MM`` (LawBreaker), as hours."""

    __slots__ = ("hours",)

    def __init__(self, hours: float, span: SourceSpan) -> None:
        super().__init__(span)
        self.hours = hours


class _PlainArith(_Value):
    """LawBreaker's plain ``+ - * /``: legal only inside API arguments (``NPCAhead(8 + 2)``)."""

    __slots__ = ("term", "op_span")

    def __init__(self, term: ast.Node, span: SourceSpan, op_span: SourceSpan) -> None:
        super().__init__(span)
        self.term = term
        self.op_span = op_span


def _meta_span(meta: Any) -> SourceSpan | None:
    if getattr(meta, "empty", True):
        return None
    return SourceSpan(meta.start_pos, meta.end_pos, meta.line, meta.column, meta.end_line, meta.end_column)


def _span_of(value: Any) -> SourceSpan | None:
    return getattr(value, "span", None)


def _with_span(node: ast.Node, span: SourceSpan | None) -> ast.Node:
    return dataclasses.replace(node, span=span)  # type: ignore[type-var]


def _join(a: SourceSpan | None, b: SourceSpan | None) -> SourceSpan | None:
    if a is None or b is None:
        return a or b
    return SourceSpan(a.start, b.end, a.line, a.column, b.end_line, b.end_column)


def _describe(value: Any) -> str:
    if isinstance(value, _Scenario):
        return f"a scenario value ({value.what})"
    if isinstance(value, _Clock):
        return "a time of day"
    if isinstance(value, _PlainArith):
        return "a plain arithmetic expression"
    if isinstance(value, _Ident):
        return f"the name {value.name!r}"
    if isinstance(value, ast.TERM_NODES):
        return "a number"
    return "a formula"


# longest chain folded to the left as written (``a & b & c`` = ``(a & b) & c``); a longer one
# is folded into a balanced tree, whose depth grows with the logarithm of its length. Both
# mean the same (& and | are associative); only the printed parentheses differ.
_FLAT_CHAIN = 64
# the grammars' chain rules (and_op, or_op): the AST class and the word used in messages
_CHAINS: dict[str, tuple[type, str]] = {"and_op": (ast.And, "'and'"), "or_op": (ast.Or, "'or'")}


def _fold(cls: type, operands: list[ast.Node], spans: list[SourceSpan | None]) -> ast.Node:
    """``operands`` joined by ``cls`` (And or Or); ``spans[i]`` is the span of the chain up to
    operand ``i + 1``, the span the left fold gives its node ``i``."""
    if len(operands) <= _FLAT_CHAIN:
        node = operands[0]
        for right, span in zip(operands[1:], spans):
            node = cls(node, right, span=span)
        return node
    mid = len(operands) // 2
    left = _fold(cls, operands[:mid], spans[: mid - 1])
    right = _fold(cls, operands[mid:], [_join(_span_of(operands[mid]), s) for s in spans[mid:]])
    return cls(left, right, span=spans[-1])


class _Builder:
    """Shared parts of the two surfaces' tree builders: coercions and spans.

    ``transform`` calls the method named after each rule with ``(meta, children)``,
    bottom-up. (Lark's ``Transformer`` with ``v_args(meta=True)`` does the same but builds a
    new method wrapper for every node, which tripled the cost of this pass.)
    """

    def __init__(self, text: str, source_name: str, dialect: str) -> None:
        self.text = text
        self.source_name = source_name
        self.dialect = dialect
        self.boolean_uses: list[tuple[str, SourceSpan]] = []
        self.distance_uses: list[tuple[str, SourceSpan, float]] = []
        self.signal_uses: list[tuple[str, SourceSpan]] = []

    def transform(self, tree: Any) -> Any:
        if not isinstance(tree, Tree):
            return tree
        if tree.data in _CHAINS:
            return self.chain(tree)
        children = [self.transform(c) if isinstance(c, Tree) else c for c in tree.children]
        return getattr(self, str(tree.data))(tree.meta, children)

    def chain(self, tree: Tree, operand: Callable[[Any], ast.Node] | None = None) -> ast.Node:
        """A chain ``a & b & c ...`` (or ``|``) without recursing along it.

        The grammar's chains are left-recursive, so Lark hands over a tree as deep as the
        chain is long: a spec of 100,000 laws joined by ``&`` would overflow the stack in
        every recursive pass. The chain's operands are collected along the left spine in a
        loop and folded by ``_fold``. ``operand`` builds each operand (default: its formula).
        """
        cls, word = _CHAINS[tree.data]
        spine = [tree]
        while isinstance(spine[-1].children[0], Tree) and spine[-1].children[0].data == tree.data:
            spine.append(spine[-1].children[0])
        spine.reverse()  # innermost (leftmost) node first
        where = f"the operand of {word}"
        build = operand or (lambda child: self.as_formula(self.transform(child), where))
        operands = [build(spine[0].children[0])] + [build(node.children[-1]) for node in spine]
        return _fold(cls, operands, [_meta_span(node.meta) for node in spine])

    # -- errors
    def fail(self, message: str, span: SourceSpan | None, hint: str | None = None) -> StlSyntaxError:
        return _syntax_error(self.text, self.source_name, message, span, hint=hint)

    # -- coercions
    def as_term(self, value: Any, where: str) -> ast.Node:
        if isinstance(value, _Ident):
            self.signal_uses.append((value.name, value.span))
            return ast.Signal(value.name, span=value.span)
        if isinstance(value, ast.TERM_NODES):
            return value
        if isinstance(value, _PlainArith):
            raise self.fail(
                f"plain arithmetic in {where}",
                value.op_span,
                "LawBreaker predicates use the dotted operators .+ .- .* ./; plain + - * / are only "
                "for API arguments such as NPCAhead(8 + 2)",
            )
        if isinstance(value, _Clock):
            raise self.fail(
                f"a time of day in {where}", value.span, "a time HH:MM can only be compared with Time, as in Time <= 20:00"
            )
        raise self.fail(
            f"expected a number in {where}, found {_describe(value)}",
            _span_of(value),
            "formulas combine with & | -> ~; only numbers can be compared or added" if not isinstance(value, _Scenario) else None,
        )

    def as_formula(self, value: Any, where: str) -> ast.Node:
        if isinstance(value, _Ident):
            # A bare name is a 0/1 boolean signal: LawBreaker reads `b` as `b == 1`.
            self.boolean_uses.append((value.name, value.span))
            self.signal_uses.append((value.name, value.span))
            return ast.Compare("==", ast.Signal(value.name, span=value.span), ast.Const(1.0, span=value.span), span=value.span)
        if isinstance(value, ast.FORMULA_NODES):
            return value
        if isinstance(value, ast.TERM_NODES) or isinstance(value, _PlainArith):
            raise self.fail(
                f"expected a formula in {where}, found a number",
                _span_of(value),
                "compare the number with == != < <= > >= to make a formula, e.g. speed > 0.5",
            )
        if isinstance(value, _Clock):
            raise self.fail(f"expected a formula in {where}, found a time of day", value.span, "write Time <= 20:00")
        if isinstance(value, _Scenario):
            raise self.fail(
                f"expected a formula in {where}, found {_describe(value)}",
                value.span,
                "scenario values (strings, tuples, AV(...), ...) describe the scenario and cannot be part of a formula",
            )
        raise self.fail(f"expected a formula in {where}", _span_of(value))

    def literal_after_sign(self, operand: Any) -> bool:
        """Whether ``operand`` is a number literal written right after a sign (``-1``)."""
        if not isinstance(operand, ast.Const) or operand.span is None:
            return False
        return self.text[operand.span.start : operand.span.start + 1] != "("

    # -- shared rules
    def number(self, meta: Any, children: list[Any]) -> ast.Node:
        tok = children[0]
        return ast.Const(float(tok), span=_span_of_token(tok))

    def paren(self, meta: Any, children: list[Any]) -> Any:
        inner = children[0]
        if isinstance(inner, ast.Const):
            # keep the parentheses in the span: `-(1)` is a negation, `-1` a literal
            return _with_span(inner, _meta_span(meta))
        return inner

    def compare_op(self, meta: Any, children: list[Any]) -> ast.Node:
        left, op, right = children
        span = _meta_span(meta)
        if isinstance(right, _Clock) and isinstance(left, _Ident) and left.name == "Time":
            right = ast.Const(right.hours, span=right.span)
        where = f"the comparison {op}"
        return ast.Compare(str(op), self.as_term(left, where), self.as_term(right, where), span=span)  # type: ignore[arg-type]

    def _binary(self, cls: type, meta: Any, left: Any, right: Any, word: str) -> ast.Node:
        where = f"the operand of {word}"
        return cls(self.as_formula(left, where), self.as_formula(right, where), span=_meta_span(meta))

    def not_op(self, meta: Any, children: list[Any]) -> ast.Node:
        return ast.Not(self.as_formula(children[-1], "the operand of 'not'"), span=_meta_span(meta))

    def _temporal(self, cls: type, meta: Any, children: list[Any], word: str) -> ast.Node:
        interval, arg = children[-2], children[-1]
        return cls(self.as_formula(arg, f"the operand of {word}"), interval, span=_meta_span(meta))

    def always_op(self, meta: Any, children: list[Any]) -> ast.Node:
        return self._temporal(ast.Always, meta, children, "always")

    def eventually_op(self, meta: Any, children: list[Any]) -> ast.Node:
        return self._temporal(ast.Eventually, meta, children, "eventually")

    def until_op(self, meta: Any, children: list[Any]) -> ast.Node:
        left, interval, right = children[0], children[-2], children[-1]
        where = "the operand of until"
        return ast.Until(self.as_formula(left, where), self.as_formula(right, where), interval, span=_meta_span(meta))

    def make_interval(self, meta: Any, lo: float, hi: float) -> ast.Interval:
        return ast.Interval(lo, hi, span=_meta_span(meta))
