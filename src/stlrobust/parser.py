"""Text -> AST, for the LawBreaker dialect and the plain STL surface.

The only module that imports Lark. The grammars are the files ``grammars/lawbreaker_stl.lark``
and ``grammars/plain_stl.lark`` (shipped in the wheel as ``stlrobust/_grammars``); each parser
is built once, lazily, on first use. Every Lark error becomes an ``StlSyntaxError`` carrying
the source name, line, column, an excerpt with a caret, the expected tokens and a hint. The
tree builders' callbacks raise ``StlSyntaxError`` themselves; they run outside Lark (see
``_Builder.transform``), so no Lark ``VisitError`` wraps them.

Which surface a text is (``dialect``):

* ``"lawbreaker"``: a LawBreaker file of ``;``-statements, or one bare LawBreaker formula;
* ``"plain"``: one plain STL formula;
* ``"auto"`` (default): LawBreaker when the text (outside comments and strings) contains
  ``;`` or ``|=``; otherwise plain. When the plain parse fails and the text uses something
  only LawBreaker has (a dotted operator, an API call ``name(...)``, a clock time ``HH:MM``),
  it is read as one LawBreaker formula; when that fails too, the error of the surface that
  read further is reported. A text both surfaces accept means the same in both.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib.resources
import math
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from lark import Lark, Token, Tree
from lark.exceptions import LarkError, UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from . import ast
from .errors import Diagnostic, StlSyntaxError
from .kernel_cache import lark_parser
from .signals import LAWBREAKER_CONSTANTS
from .span import SourceSpan

__all__ = ["parse", "parse_document", "Document", "Definition", "Dialect"]

Dialect = Literal["auto", "lawbreaker", "plain"]
_GRAMMAR_FILES = {"lawbreaker": "lawbreaker_stl.lark", "plain": "plain_stl.lark"}

# LawBreaker's scenario constructors and frames (AVScenarios.g4): a call to one of these is a
# scenario value, kept out of every formula.
SCENARIO_CALLS = frozenset(
    "AV Vehicle Pedestrian Obstacle Environment Waypoint Intersection SpeedLimit load ENU IMU WGS84 "
    "uniform Uniform W WP w wp waypoint range EGO".split()
)
# LawBreaker's position/perception statements between scenario agents (dis, diff, vel, spd,
# acc with two arguments); they need agent geometry, not per-sample signals.
_AGENT_STATEMENTS = frozenset({"dis", "diff", "vel", "spd"})
# function names the call syntax name(...) gives room for in the LawBreaker dialect (no
# LawBreaker API has these names); xor and unless are infix and have no room there
_LAWBREAKER_FUNCTIONS = frozenset({"sqrt", "exp", "log", "ln", "pow", "rise", "fall"})
# the plain surface's words, and what LawBreaker writes instead
_PLAIN_WORDS = {
    "always": "LawBreaker writes G",
    "eventually": "LawBreaker writes F",
    "next": "LawBreaker writes X",
    "not": "LawBreaker writes ~",
    "historically": "LawBreaker has no past-time operators",
    "once": "LawBreaker has no past-time operators",
    "previous": "LawBreaker has no past-time operators",
    "abs": "LawBreaker has no abs",
    "xor": "LawBreaker has no xor; write (a & ~b) | (~a & b)",
    "unless": "LawBreaker has no weak until; write (a U[x,y] b) | G[0,y] a",
}


# ------------------------------------------------------------------------ grammar loading


def grammar_text(dialect: str) -> str:
    """The grammar of ``dialect`` (``"lawbreaker"`` or ``"plain"``) as shipped."""
    name = _GRAMMAR_FILES[dialect]
    packaged = importlib.resources.files("stlrobust").joinpath("_grammars", name)
    if packaged.is_file():  # installed wheel
        return packaged.read_text(encoding="utf-8")
    # editable install / source tree: the reference files at the top of the repository
    return (Path(__file__).resolve().parents[2] / "grammars" / name).read_text(encoding="utf-8")


@functools.cache
def _lark(dialect: str) -> Lark:
    # the tables are kept in the on-disk cache (building them costs 0.2-3 s per process)
    return lark_parser(grammar_text(dialect), parser="lalr", propagate_positions=True, maybe_placeholders=True)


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


# -------------------------------------------------------------------------- error helpers

# User-facing names of the grammars' terminals (Preql's terminal_desc idea). Terminals that
# are one literal string are shown quoted, so only the patterns need an entry here.
_TERMINAL_DESC = {
    "NAME": "a name",
    "NUMBER": "a number",
    "CLOCK": "a time HH:MM",
    "STRING": 'a string "..."',
    "COMPARE_OP": "a comparison (== != < <= > >=)",
    "DOT_OP": "a dotted operator (.+ .- .* ./)",
    "$END": "end of input",
}


def _describe_terminal(parser: Lark, name: str) -> str:
    if name in _TERMINAL_DESC:
        return _TERMINAL_DESC[name]
    for term in parser.terminals:
        if term.name == name:
            if term.pattern.type == "str":
                return f"'{term.pattern.value}'"
            return name.lower()
    return name.lower()


def _describe_token(tok: Token) -> str:
    kinds = {"NAME": "name", "NUMBER": "number", "STRING": "string", "CLOCK": "time"}
    if tok.type in kinds:
        return f"{kinds[tok.type]} {str(tok)!r}"
    return f"'{tok}'"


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


def _convert_lark_error(exc: UnexpectedInput, dialect: str, text: str, source_name: str) -> StlSyntaxError:
    parser = _lark(dialect)
    hint: str | None = None
    expected_names: set[str] = set()
    if isinstance(exc, UnexpectedCharacters):
        offset = exc.pos_in_stream
        char = text[offset] if offset < len(text) else ""
        span = _span_at(text, offset)
        message = f"unexpected character {char!r}"
        expected_names = _accepts_at(parser, text, offset) or set(exc.allowed or ())
        rest = text[offset:]
        if char == '"':
            message = "unterminated string"
            hint = 'a string needs its closing " on the same line'
        elif char == "." and dialect == "lawbreaker" and rest[1:2].isdigit():
            hint = "LawBreaker numbers need a digit before the point: write 0.5"
        elif char == "!" and dialect == "lawbreaker":
            hint = "LawBreaker writes negation as ~ and inequality as !="
        elif char == "|" and dialect == "plain":
            hint = "the plain surface has no |= assertions; write LawBreaker statements (name = ...; trace |= ...;)"
        elif char in ";=" and dialect == "plain":
            hint = "LawBreaker statements (name = ...; trace |= ...;) need dialect='lawbreaker' or 'auto'"
        elif char == "." and dialect == "plain":
            hint = "the plain surface writes arithmetic as + - * / (LawBreaker's dotted .+ is not plain STL)"
    else:
        token: Token | None = getattr(exc, "token", None)
        if isinstance(exc, UnexpectedEOF) or token is None or token.type == "$END":
            span = _span_at(text, len(text), 0) if text else SourceSpan(0, 0, 1, 1, 1, 1)
            if text:
                # point at the last character instead of past the end
                last = len(text.rstrip()) - 1
                span = _span_at(text, max(last, 0))
            message = "unexpected end of input"
        else:
            span = _span_of_token(token)
            message = f"unexpected {_describe_token(token)}"
        if isinstance(exc, UnexpectedToken):
            expected_names = set(exc.accepts or exc.expected or ())
        else:
            expected_names = set(getattr(exc, "expected", ()) or ())
        hint = _token_hint(dialect, token, expected_names, text)
    if dialect == "lawbreaker" and _in_formula(exc, parser):
        # inside a formula, LawBreaker's scenario-only tokens are noise in "expected one of"
        scenario_only = _terminal_names(parser, ("{", "CreateScenario", "deg", "rad", "related")) | {"STRING"}
        expected_names -= scenario_only
    described = {_describe_terminal(parser, n) for n in expected_names if _is_user_terminal(parser, n)}
    if dialect == "plain":  # one name per operator: the word, not its symbol synonyms
        described = {_PLAIN_SYNONYMS.get(d, d) for d in described}
    expected = sorted(described)
    return _syntax_error(text, source_name, message, span, expected=expected, hint=hint)


_PLAIN_SYNONYMS = {
    f"'{symbol}'": f"'{word}'"
    for word, symbols in {
        "and": ("&&", "&"), "or": ("||", "|"), "implies": ("->",), "iff": ("<->",), "not": ("!", "~"),
        "always": ("G",), "eventually": ("F",), "next": ("X",), "until": ("U",), "historically": ("H",),
        "once": ("O",), "since": ("S",), "previous": ("Y",), "unless": ("W",), "log": ("ln",),
    }.items()
    for symbol in symbols
}


def _is_user_terminal(parser: Lark, name: str) -> bool:
    """Named terminals and literal strings (`'->'`, `'|='`); not Lark's internal patterns."""
    if not name.startswith("__"):
        return True
    return any(t.name == name and t.pattern.type == "str" for t in parser.terminals)


def _terminal_names(parser: Lark, literals: Iterable[str]) -> set[str]:
    wanted = set(literals)
    return {t.name for t in parser.terminals if t.pattern.type == "str" and t.pattern.value in wanted}


def _in_formula(exc: UnexpectedInput, parser: Lark) -> bool:
    """Whether the parser stood inside a formula (an assertion, or after a temporal or
    logical operator or a comparison) when it failed."""
    interactive = getattr(exc, "interactive_parser", None)
    stack = getattr(getattr(interactive, "parser_state", None), "value_stack", None) or ()
    markers = _terminal_names(parser, ("|=", "G", "F", "X", "U", "~", "&", "|")) | {"COMPARE_OP", "DOT_OP"}
    return any(isinstance(v, Token) and v.type in markers for v in stack)


def _accepts_at(parser: Lark, text: str, offset: int) -> set[str] | None:
    """The terminals the parser accepts after ``text[:offset]`` (exact, unlike the contextual
    lexer's set, which LALR state merging widens), or ``None`` if that cannot be computed."""
    try:
        interactive = parser.parse_interactive(text[:offset])
        interactive.exhaust_lexer()
        return set(interactive.accepts())
    except LarkError:
        return None


def _token_hint(dialect: str, token: Token | None, expected: set[str], text: str) -> str | None:
    value = "" if token is None else str(token)
    kind = "$END" if token is None else token.type
    before = text[: token.start_pos].rstrip() if token is not None and token.start_pos is not None else text.rstrip()
    if dialect == "lawbreaker":
        if value == "xor":
            return "LawBreaker has no xor: write (a & ~b) | (~a & b), or use dialect='plain'"
        if value in ("W", "unless"):
            return "LawBreaker has no weak until: write (a U[x,y] b) | G[0,y] a, or use dialect='plain'"
        if "SEMICOLON" in expected and kind in ("$END", "NAME", "TRACE"):
            return "every LawBreaker statement ends with ';'"
        if value in ("and", "or", "not", "always", "eventually", "implies"):
            return "LawBreaker writes & | ~ G F -> (the words are the plain surface's; use dialect='plain')"
        if kind == "NAME" and value[:1] in "eE" and token is not None and token.start_pos > 0 and text[token.start_pos - 1].isdigit():
            return "LawBreaker numbers have no exponent: write the number out"
        if kind == "EQUAL" and "__ANON_0" not in expected:
            return "a statement is `name = ...;`, `Trace name = EXE(scenario);` or `trace |= formula;`"
    else:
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


# ---------------------------------------------------------------------------- plain surface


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


# --------------------------------------------------------------------- LawBreaker dialect


class _LawBreakerBuilder(_Builder):
    """Transforms one LawBreaker expression, given the definitions made before it."""

    def __init__(self, text: str, source_name: str) -> None:
        super().__init__(text, source_name, "lawbreaker")
        self.env: dict[str, Definition] = {}

    def name(self, meta: Any, children: list[Any]) -> Any:
        tok = children[0]
        name, span = str(tok), _span_of_token(tok)
        definition = self.env.get(name)
        if definition is not None:
            if definition.kind == "scenario":
                return _Scenario(f"the scenario name {name!r}", span)
            if definition.kind == "alias":
                return _Ident(definition.node.name, span)  # type: ignore[union-attr]
            return definition.node  # macros are inlined where used
        if name in LAWBREAKER_CONSTANTS:
            return ast.Const(LAWBREAKER_CONSTANTS[name], span=span)
        return _Ident(name, span)

    def clock(self, meta: Any, children: list[Any]) -> _Clock:
        tok = children[0]
        hours, minutes = (int(part) for part in str(tok).split(":"))
        span = _span_of_token(tok)
        if hours > 24 or minutes > 59 or (hours == 24 and minutes):
            raise self.fail(f"{tok} is not a time of day", span, "write HH:MM with HH in 0..24 and MM in 0..59")
        return _Clock(hours + minutes / 60.0, span)

    def sign_op(self, meta: Any, children: list[Any]) -> Any:
        sign, operand = children
        span = _meta_span(meta)
        if isinstance(operand, _PlainArith):
            operand = operand.term
        if self.literal_after_sign(operand):
            value = operand.value
            return ast.Const(-value if str(sign) == "-" else value, span=span)
        term = self.as_term(operand, f"the operand of {sign}")
        return ast.Neg(term, span=span) if str(sign) == "-" else term

    def dotted_arith(self, meta: Any, children: list[Any]) -> ast.Node:
        left, op, right = children
        where = f"the operand of {op}"
        return ast.Arith(str(op)[1], self.as_term(left, where), self.as_term(right, where), span=_meta_span(meta))  # type: ignore[arg-type]

    def plain_arith(self, meta: Any, children: list[Any]) -> _PlainArith:
        left, op, right = children
        where = f"the operand of {op}"
        left = left.term if isinstance(left, _PlainArith) else left
        right = right.term if isinstance(right, _PlainArith) else right
        span = _meta_span(meta)
        term = ast.Arith(str(op), self.as_term(left, where), self.as_term(right, where), span=span)  # type: ignore[arg-type]
        return _PlainArith(term, span or _span_of_token(op), _span_of_token(op))

    def implies_op(self, meta: Any, children: list[Any]) -> Any:
        left, right = children
        if isinstance(left, _Scenario):  # a lane position: "lane_8"->5
            return _Scenario("a lane position", _meta_span(meta))
        return self._binary(ast.Implies, meta, left, right, "'->'")

    def next_op(self, meta: Any, children: list[Any]) -> ast.Node:
        interval, arg = children
        if interval is not None:
            raise self.fail(
                "X takes no interval",
                interval.span,
                "next (X) looks at the next sample; for a time window use F[a,b] or G[a,b]",
            )
        return ast.Next(self.as_formula(arg, "the operand of X"), span=_meta_span(meta))

    def bound(self, meta: Any, children: list[Any]) -> float:
        sign, tok = children
        value = float(tok)
        return -value if sign is not None and str(sign) == "-" else value

    def interval(self, meta: Any, children: list[Any]) -> ast.Interval:
        return self.make_interval(meta, children[0], children[1])

    def call(self, meta: Any, children: list[Any]) -> Any:
        tok, *args = children
        name, span = str(tok), _meta_span(meta)
        if name in SCENARIO_CALLS:
            return _Scenario(f"{name}(...)", span)  # type: ignore[arg-type]
        if name in _PLAIN_WORDS:
            raise self.fail(
                f"{name!r} is a word of the plain STL surface",
                _span_of_token(tok),
                f"{_PLAIN_WORDS[name]}; or compile the text with dialect='plain'",
            )
        if name in _AGENT_STATEMENTS or (name == "acc" and len(args) == 2):
            raise self.fail(
                f"{name}(...) between scenario agents is not supported",
                span,
                "stlrobust reads per-sample signals; use the distance APIs (NPCAhead(r), NearestNPC(r), ...)",
            )
        if name in self.env and self.env[name].kind != "alias":
            raise self.fail(f"{name!r} is a {self.env[name].kind}, not an API that takes an argument", _span_of_token(tok))
        present = [a for a in args if a is not None]
        if name in _LAWBREAKER_FUNCTIONS and name not in self.env:
            return self.function(name, tok, present, len(args), span)
        if len(args) != 1 or len(present) != 1:
            raise self.fail(
                f"{name}(...) takes exactly one argument (a distance in metres), got {len(present)}",
                span,
                f"write {name}(r), meaning {name} <= r",
            )
        radius = self.constant_value(present[0], f"the argument of {name}(...)")
        name_span = _span_of_token(tok)
        self.distance_uses.append((name, name_span, radius))
        self.signal_uses.append((name, name_span))
        return ast.Compare("<=", ast.Signal(name, span=name_span), ast.Const(radius, span=_span_of(present[0])), span=span)

    def function(self, name: str, tok: Token, present: list[Any], nargs: int, span: SourceSpan | None) -> ast.Node:
        """The functions the call syntax ``name(...)`` leaves room for (docs/stlrobust.md):
        sqrt, exp, log / ln, pow on numbers and rise, fall on formulas."""
        arity = 2 if name == "pow" else 1
        if nargs != arity or len(present) != arity:
            usage = "pow(base, exponent)" if name == "pow" else f"{name}(x)"
            raise self.fail(f"{name}(...) takes exactly {arity} argument{'s' if arity > 1 else ''}, got {len(present)}", span,
                            f"write {usage}")
        if name in ("rise", "fall"):
            cls = ast.Rise if name == "rise" else ast.Fall
            return cls(self.as_formula(present[0], f"the operand of {name}"), span=span)
        terms = [self.as_term(a.term if isinstance(a, _PlainArith) else a, f"the argument of {name}(...)") for a in present]
        if name == "pow":
            return ast.Pow(terms[0], terms[1], span=span)
        cls = {"sqrt": ast.Sqrt, "exp": ast.Exp, "log": ast.Log, "ln": ast.Log}[name]
        return cls(terms[0], span=span)

    def constant_value(self, value: Any, where: str) -> float:
        term = value.term if isinstance(value, _PlainArith) else value
        if isinstance(term, (ast.FORMULA_NODES)) or not isinstance(term, ast.TERM_NODES):
            raise self.fail(f"expected a number in {where}, found {_describe(value)}", _span_of(value))
        result = _evaluate_constant(term)
        if result is None:
            raise self.fail(f"{where} must be a constant number", _span_of(value), "for example NPCAhead(8)")
        return result

    # -- scenario values
    def scenario_string(self, meta: Any, children: list[Any]) -> _Scenario:
        return _Scenario("a string", _meta_span(meta))  # type: ignore[arg-type]

    def scenario_tuple(self, meta: Any, children: list[Any]) -> _Scenario:
        return _Scenario("a tuple", _meta_span(meta))  # type: ignore[arg-type]

    def scenario_braces(self, meta: Any, children: list[Any]) -> _Scenario:
        return _Scenario("a {...} group", _meta_span(meta))  # type: ignore[arg-type]

    def scenario_create(self, meta: Any, children: list[Any]) -> _Scenario:
        return _Scenario("CreateScenario{...}", _meta_span(meta))  # type: ignore[arg-type]

    def scenario_heading(self, meta: Any, children: list[Any]) -> _Scenario:
        return _Scenario("a heading", _meta_span(meta))  # type: ignore[arg-type]


def _evaluate_constant(term: ast.Node) -> float | None:
    """The value of a term made of constants only, or ``None``."""
    if isinstance(term, ast.Const):
        return term.value
    if isinstance(term, ast.Neg):
        inner = _evaluate_constant(term.arg)
        return None if inner is None else -inner
    if isinstance(term, ast.Abs):
        inner = _evaluate_constant(term.arg)
        return None if inner is None else abs(inner)
    if isinstance(term, ast.Arith):
        a, b = _evaluate_constant(term.left), _evaluate_constant(term.right)
        if a is None or b is None:
            return None
        if term.op == "+":
            return a + b
        if term.op == "-":
            return a - b
        if term.op == "*":
            return a * b
        return a / b if b != 0 else None
    return None


# -------------------------------------------------------------------------------- drivers


def _lawbreaker_document(tree: Tree, text: str, source_name: str) -> Document:
    builder = _LawBreakerBuilder(text, source_name)
    if tree.data == "bare_formula":
        formula = builder.as_formula(builder.transform(tree.children[0]), "the formula")
        return Document(
            "lawbreaker", source_name, text, formula,
            boolean_uses=tuple(builder.boolean_uses), distance_uses=tuple(builder.distance_uses),
        )
    definitions: list[Definition] = []
    traces: dict[str, SourceSpan] = {}
    assertions: list[tuple[str, SourceSpan, ast.Node, list[tuple[str | None, ast.Node]]]] = []
    first_use: dict[str, SourceSpan] = {}

    for stmt in tree.children:
        if stmt.data == "trace_binding":
            name_tok = stmt.children[0]
            traces[str(name_tok)] = _span_of_token(name_tok)
            continue
        name_tok, expr = stmt.children
        name, name_span = str(name_tok), _span_of_token(name_tok)
        before = len(builder.signal_uses)
        if stmt.data == "trace_assertion":
            if traces and name not in traces:
                known = ", ".join(sorted(traces))
                raise builder.fail(
                    f"unknown trace {name!r}",
                    name_span,
                    f"the file binds {known} with `Trace {known} = EXE(...)`; assert on that name",
                )
            conjuncts: list[tuple[str | None, ast.Node]] = []
            formula = _assertion(builder, expr, conjuncts)
            assertions.append((name, name_span, formula, conjuncts))
        else:
            if name in traces:
                raise builder.fail(
                    f"{name!r} names the trace (Trace {name} = EXE(...)) and cannot be assigned",
                    name_span,
                    f"to state what the trace must satisfy, write `{name} |= ...;`",
                )
            if name in builder.env:
                first = builder.env[name].span
                raise builder.fail(
                    f"{name!r} is defined twice (first on line {first.line})", name_span, "give each definition its own name"
                )
            if name in LAWBREAKER_CONSTANTS:
                raise builder.fail(f"{name!r} is a LawBreaker constant and cannot be redefined", name_span)
            definitions.append(_definition(builder, name, name_span, builder.transform(expr)))
            builder.env[name] = definitions[-1]
        for used, span in builder.signal_uses[before:]:
            first_use.setdefault(used, span)
    # "usable only after definition": a name read as a signal before its macro existed
    for definition in definitions:
        use = first_use.get(definition.name)
        if use is not None and use.start < definition.span.start and definition.kind != "scenario":
            raise builder.fail(
                f"{definition.name!r} is used before its definition on line {definition.span.line}",
                use,
                "LawBreaker definitions are macros: define a sub-formula before the statements that use it",
            )
    if not assertions:
        named_trace = next((d for d in definitions if d.name == "trace" and d.kind == "formula"), None)
        if named_trace is not None:
            raise builder.fail(
                "no assertion in the file: 'trace' is defined, not asserted",
                named_trace.span,
                "to state what the trace must satisfy, write `trace |= ...;`",
            )
        raise _syntax_error(
            text, source_name, "no assertion in the file", _span_at(text, max(len(text.rstrip()) - 1, 0)) if text.strip() else None,
            hint="a LawBreaker file states what the trace must satisfy with `trace |= formula;`",
        )
    formula = _fold(ast.And, [a[2] for a in assertions], [a[2].span for a in assertions[1:]])
    laws: dict[str, ast.Node] = {}
    single_anonymous = len(assertions) == 1 and len(assertions[0][3]) == 1 and assertions[0][3][0][0] is None
    if not single_anonymous:
        for trace_name, _, _, conjuncts in assertions:
            for position, (law_name, law) in enumerate(conjuncts, start=1):
                laws.setdefault(law_name or f"{trace_name}#{position}", law)
    return Document(
        "lawbreaker",
        source_name,
        text,
        formula,
        definitions=tuple(definitions),
        laws=tuple(laws.items()),
        traces=tuple(traces),
        boolean_uses=tuple(builder.boolean_uses),
        distance_uses=tuple(builder.distance_uses),
    )


def _definition(builder: _LawBreakerBuilder, name: str, span: SourceSpan, value: Any) -> Definition:
    if isinstance(value, (_Scenario, _Clock)):
        return Definition(name, "scenario", None, span)
    if isinstance(value, _Ident):
        return Definition(name, "alias", ast.Signal(value.name, span=value.span), span)
    if isinstance(value, _PlainArith):
        return Definition(name, "term", value.term, span)
    if isinstance(value, ast.TERM_NODES):
        return Definition(name, "term", value, span)
    return Definition(name, "formula", value, span)


def _assertion(builder: _LawBreakerBuilder, expr: Any, conjuncts: list[tuple[str | None, ast.Node]]) -> ast.Node:
    """Transform an asserted formula, collecting the operands of its top-level chain of ``&``
    (through parentheses) with their macro names, left to right."""
    inner = expr
    while isinstance(inner, Tree) and inner.data == "paren":
        inner = inner.children[0]
    if isinstance(inner, Tree) and inner.data == "and_op":
        return builder.chain(inner, lambda child: _assertion(builder, child, conjuncts))
    formula = builder.as_formula(builder.transform(expr), "the assertion")
    conjuncts.append((_conjunct_name(inner, builder.env), formula))
    return formula


def _conjunct_name(leaf: Any, env: dict[str, Definition]) -> str | None:
    while isinstance(leaf, Tree) and leaf.data == "paren":
        leaf = leaf.children[0]
    if isinstance(leaf, Tree) and leaf.data == "name":
        name = str(leaf.children[0])
        if name in env and env[name].kind == "formula":
            return name
    return None


_STRIP = re.compile(r'//[^\n]*|/\*.*?(\*/|\Z)|"[^"\n]*"?', re.S)


def _looks_like_lawbreaker_file(text: str) -> bool:
    stripped = _STRIP.sub(" ", text)
    return ";" in stripped or "|=" in stripped


_PLAIN_CALLABLE = frozenset({"abs", "sqrt", "exp", "log", "ln", "pow", "rise", "fall", "xor", "unless",
                             *"G F X U H O S Y W".split(), "always", "eventually", "next", "previous", "historically",
                             "once", "until", "since", "not", "and", "or", "implies", "iff", "strong"})
_CALL = re.compile(r"([A-Za-z_][A-Za-z0-9_.]*)\s*\(")
_LAWBREAKER_ONLY = re.compile(r"\.[-+*/]|\b\d{1,2}:\d{2}\b")


def _uses_lawbreaker_constructs(text: str) -> bool:
    """Whether ``text`` uses something only LawBreaker has: a dotted operator, an API call
    ``name(...)`` or a clock time ``HH:MM``."""
    stripped = _STRIP.sub(" ", text)
    if _LAWBREAKER_ONLY.search(stripped):
        return True
    return any(m.group(1) not in _PLAIN_CALLABLE for m in _CALL.finditer(stripped))


_COMMENTS = re.compile(r'//[^\n]*|/\*.*?\*/|"[^"\n]*"|(/\*)', re.S)


def _unterminated_comment(text: str, source_name: str) -> StlSyntaxError | None:
    if "/*" not in text:
        return None
    for match in _COMMENTS.finditer(text):
        if match.group(1):
            return _syntax_error(
                text, source_name, "unterminated comment", _span_at(text, match.start(1), 2),
                hint="a block comment opened with /* needs a closing */",
            )
    return None


def _parse_with(dialect: Literal["lawbreaker", "plain"], text: str, source_name: str) -> Document:
    unterminated = _unterminated_comment(text, source_name)
    if unterminated is not None:
        raise unterminated
    try:
        tree = _lark(dialect).parse(text)
    except UnexpectedInput as exc:
        raise _convert_lark_error(exc, dialect, text, source_name) from None
    try:
        if dialect == "plain":
            builder = _PlainBuilder(text, source_name, "plain")
            formula = builder.transform(tree)
            return Document(
                "plain", source_name, text, formula,
                boolean_uses=tuple(builder.boolean_uses), distance_uses=(),
            )
        return _lawbreaker_document(tree, text, source_name)
    except RecursionError:
        raise _syntax_error(
            text, source_name, "the formula is nested too deeply", SourceSpan.from_offsets(text, 0, min(len(text), 1)),
            hint="split it into named sub-formulas",
        ) from None


def parse_document(text: str, *, dialect: Dialect = "auto", source_name: str = "<string>") -> Document:
    """Parse ``text`` into a ``Document`` (formula, definitions, laws); see the module doc."""
    if not isinstance(text, str):
        raise TypeError(f"expected the spec as a str, got {type(text).__name__}")
    if dialect not in ("auto", "lawbreaker", "plain"):
        raise StlSyntaxError(
            [Diagnostic(f"unknown dialect {dialect!r}", source_name=source_name, hint="use 'auto', 'lawbreaker' or 'plain'")]
        )
    try:
        if dialect != "auto":
            return _parse_with(dialect, text, source_name)
        if _looks_like_lawbreaker_file(text):
            return _parse_with("lawbreaker", text, source_name)
        try:
            return _parse_with("plain", text, source_name)
        except StlSyntaxError as plain_error:
            if not _uses_lawbreaker_constructs(text):
                # e.g. `a -> b -> c`: LawBreaker would read it left-associatively; no guess
                raise
            try:
                return _parse_with("lawbreaker", text, source_name)
            except StlSyntaxError as lawbreaker_error:
                plain_at = plain_error.span.start if plain_error.span else -1
                lawbreaker_at = lawbreaker_error.span.start if lawbreaker_error.span else -1
                raise (lawbreaker_error if lawbreaker_at > plain_at else plain_error) from None
    except RecursionError:
        raise _syntax_error(
            text, source_name, "the formula is nested too deeply", None, hint="split it into named sub-formulas"
        ) from None


def parse(text: str, *, dialect: Dialect = "auto", source_name: str = "<string>") -> ast.Node:
    """Parse a formula or a LawBreaker file; returns the asserted formula (macros inlined).

    >>> str(parse("G[0, 2] (speed > 0.5)"))
    'always[0, 2] (speed > 0.5)'
    """
    return parse_document(text, dialect=dialect, source_name=source_name).formula
