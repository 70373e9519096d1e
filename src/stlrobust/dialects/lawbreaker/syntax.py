"""The LawBreaker specification dialect (``grammars/lawbreaker_stl.lark``, after LawBreaker's
``AVScenarios.g4``): a file of ``;``-statements, macros and ``trace |= ...`` assertions.

Its tree builder (scenario values kept out of formulas, macros inlined where used, the API
calls of the signal table), the document assembly (definitions, laws, traces), how
``dialect="auto"`` recognises it, and the hints its syntax errors give.
"""

from __future__ import annotations

import re
from typing import Any

from lark import Lark, Token, Tree
from lark.exceptions import UnexpectedInput

from ... import ast
from .signals import LAWBREAKER_CONSTANTS, LAWBREAKER_SIGNALS
from ...span import SourceSpan
from ..base import (
    Definition,
    Document,
    _Builder,
    _Clock,
    _describe,
    _fold,
    _Ident,
    _meta_span,
    _PlainArith,
    _Scenario,
    _span_at,
    _span_of,
    _span_of_token,
    _syntax_error,
    _terminal_names,
)

__all__ = [
    "GRAMMAR_FILE",
    "DEFAULT_SIGNALS",
    "SCENARIO_CALLS",
    "document",
    "claims_file",
    "has_own_constructs",
    "character_hint",
    "token_hint",
    "relevant_terminals",
    "shown_expected",
]

GRAMMAR_FILE = "lawbreaker_stl.lark"
# the names a LawBreaker text reads unless the caller passes its own table
DEFAULT_SIGNALS = LAWBREAKER_SIGNALS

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


# --------------------------------------------------------------------------- documents


def document(tree: Tree, text: str, source_name: str) -> Document:
    """The ``Document`` of a parsed LawBreaker file (or one bare LawBreaker formula)."""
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


def claims_file(text: str) -> bool:
    """Whether ``dialect=\"auto\"`` reads ``text`` as a LawBreaker file: it has ``;`` or ``|=``
    outside comments and strings."""
    stripped = _STRIP.sub(" ", text)
    return ";" in stripped or "|=" in stripped


_PLAIN_CALLABLE = frozenset({"abs", "sqrt", "exp", "log", "ln", "pow", "rise", "fall", "xor", "unless",
                             *"G F X U H O S Y W".split(), "always", "eventually", "next", "previous", "historically",
                             "once", "until", "since", "not", "and", "or", "implies", "iff", "strong"})
_CALL = re.compile(r"([A-Za-z_][A-Za-z0-9_.]*)\s*\(")
_LAWBREAKER_ONLY = re.compile(r"\.[-+*/]|\b\d{1,2}:\d{2}\b")


def has_own_constructs(text: str) -> bool:
    """Whether ``text`` uses something only LawBreaker has: a dotted operator, an API call
    ``name(...)`` or a clock time ``HH:MM``."""
    stripped = _STRIP.sub(" ", text)
    if _LAWBREAKER_ONLY.search(stripped):
        return True
    return any(m.group(1) not in _PLAIN_CALLABLE for m in _CALL.finditer(stripped))


# --------------------------------------------------------------------------- syntax errors


def character_hint(char: str, rest: str) -> str | None:
    """A hint for an unexpected character ``char`` (``rest``: the text from it on)."""
    if char == "." and rest[1:2].isdigit():
        return "LawBreaker numbers need a digit before the point: write 0.5"
    if char == "!":
        return "LawBreaker writes negation as ~ and inequality as !="
    return None


def _in_formula(exc: UnexpectedInput, parser: Lark) -> bool:
    """Whether the parser stood inside a formula (an assertion, or after a temporal or
    logical operator or a comparison) when it failed."""
    interactive = getattr(exc, "interactive_parser", None)
    stack = getattr(getattr(interactive, "parser_state", None), "value_stack", None) or ()
    markers = _terminal_names(parser, ("|=", "G", "F", "X", "U", "~", "&", "|")) | {"COMPARE_OP", "DOT_OP"}
    return any(isinstance(v, Token) and v.type in markers for v in stack)


def relevant_terminals(names: set[str], exc: UnexpectedInput, parser: Any) -> set[str]:
    """The expected terminals worth naming: inside a formula, LawBreaker's scenario-only
    tokens are noise in "expected one of"."""
    if _in_formula(exc, parser):
        return names - (_terminal_names(parser, ("{", "CreateScenario", "deg", "rad", "related")) | {"STRING"})
    return names


def shown_expected(described: set[str]) -> set[str]:
    """The expected tokens as named (LawBreaker has one spelling per operator)."""
    return described


def token_hint(token: Token | None, expected: set[str], text: str) -> str | None:
    """A hint for an unexpected ``token`` (``None``: the end of the input) in LawBreaker text."""
    value = "" if token is None else str(token)
    kind = "$END" if token is None else token.type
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
    return None
