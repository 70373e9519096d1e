"""Text -> ``mudrive.ast.Program``. The only module that imports Lark.

The grammar is ``grammars/mudrive.lark`` (the language's reference document). An installed
wheel carries it as ``mudrive/_grammars/mudrive.lark``; an editable install reads it from the
repository. The parser is built once, lazily, on the first call (LALR, contextual lexer,
``propagate_positions=True``).

Lark's exceptions never escape: ``UnexpectedInput`` becomes ``MudriveSyntaxError`` with the
span, the expected tokens in user-facing words and a hint; a ``MudriveError`` raised inside
the transformer is unwrapped from Lark's ``VisitError``.
"""

from __future__ import annotations

import functools
import re
from decimal import Decimal, InvalidOperation
from importlib import resources
from pathlib import Path
from typing import Any

from lark import Lark, Token, Transformer, v_args
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken, VisitError
from pydantic import ValidationError

from stlrobust.kernel_cache import lark_parser
from stlrobust.span import SourceSpan

from . import ast
from .errors import Diagnostic, MudriveError, MudriveSyntaxError

__all__ = ["parse", "grammar_text", "unescape_string", "comments"]

GRAMMAR_FILE = "mudrive.lark"

# Lark terminal names -> what a user should read in "expected: ...".
TERMINAL_DESC: dict[str, str] = {
    "RULE": '"rule"',
    "TRIGGER": '"trigger"',
    "CONDITION": '"condition"',
    "THEN": '"then"',
    "UNTIL": '"until"',
    "END": '"end"',
    "ALWAYS": '"always"',
    "NOT": '"!"',
    "PERCENT": '"%"',
    "NAME": "a name",
    "NUMBER": "a number",
    "STRING": "a quoted string",
    "LPAR": '"("',
    "RPAR": '")"',
    "COMMA": '","',
    "$END": "end of input",
}


# Strings first, so a '#' inside a rule name is not a comment (the grammar's STRING and COMMENT).
_COMMENT_SCAN = re.compile(r'"(?:\\.|[^"\\])*"|\'(?:\\.|[^\'\\])*\'|(#[^\n]*|//[^\n]*)')


def comments(text: str) -> list[str]:
    """The comments of ``text`` (the parser drops them; ``mudrive fmt`` uses this to warn)."""
    return [m.group(1) for m in _COMMENT_SCAN.finditer(text) if m.group(1) is not None]


def grammar_text() -> str:
    """The grammar source: the packaged copy in a wheel, else the repository's ``grammars/``."""
    packaged = resources.files("mudrive").joinpath("_grammars", GRAMMAR_FILE)
    if packaged.is_file():
        return packaged.read_text(encoding="utf-8")
    repo_copy = Path(__file__).resolve().parents[2] / "grammars" / GRAMMAR_FILE
    return repo_copy.read_text(encoding="utf-8")


def _keyword_as_name(token: Token) -> Token:
    # The contextual lexer lexes a keyword as NAME where no keyword is acceptable
    # (`then end`), which would make `end` an action. Retyping it makes the parser report
    # "unexpected keyword 'end', expected a name" at the right place instead.
    if token.value in ast.KEYWORDS:
        token.type = token.value.upper()
    return token


@functools.cache
def _parser() -> Lark:
    # the tables are kept in stlrobust's on-disk cache (building them costs 0.2-3 s per process)
    return lark_parser(
        grammar_text(),
        parser="lalr",
        propagate_positions=True,
        maybe_placeholders=True,
        lexer_callbacks={"NAME": _keyword_as_name},
    )


def _span(meta_or_token: Any) -> SourceSpan | None:
    if isinstance(meta_or_token, Token):
        return SourceSpan(
            meta_or_token.start_pos,
            meta_or_token.end_pos,
            meta_or_token.line,
            meta_or_token.column,
            meta_or_token.end_line,
            meta_or_token.end_column,
        )
    if getattr(meta_or_token, "empty", True):
        return None
    m = meta_or_token
    return SourceSpan(m.start_pos, m.end_pos, m.line, m.column, m.end_line, m.end_column)


_ESCAPES = {"n": "\n", "t": "\t", "r": "\r"}


def unescape_string(token_text: str) -> str:
    """The value of a STRING token: quotes removed; ``\\n \\t \\r`` decoded; ``\\x`` is ``x``."""
    body = token_text[1:-1]
    out: list[str] = []
    i = 0
    while i < len(body):
        ch = body[i]
        if ch == "\\" and i + 1 < len(body):
            nxt = body[i + 1]
            out.append(_ESCAPES.get(nxt, nxt))
            i += 2
        else:
            out.append(ch)
            i += 1
    return "".join(out)


def _syntax(message: str, token: Token, *, hint: str | None = None, expected: tuple[str, ...] = ()) -> MudriveSyntaxError:
    return MudriveSyntaxError([Diagnostic(message, _span(token), "syntax", "error", expected, hint)])


class _ToAst(Transformer):
    """Parse tree -> AST. Each method is named after the grammar rule (or alias) it builds."""

    # --- arguments
    @v_args(meta=True)
    def number(self, meta: Any, children: list[Token]) -> ast.Number:
        token = children[0]
        percent = len(children) > 1 and children[1] is not None
        text = str(token)
        try:
            if percent:
                # Decimal keeps 7% exactly 0.07 (7 / 100 in binary floats is not).
                value: int | float = float(Decimal(text) / 100)
            elif any(c in text for c in ".eE"):
                value = float(text)
            else:
                value = int(text)
        except (InvalidOperation, ValueError, OverflowError):
            # int() refuses more than 4300 digits; the regex guarantees the rest is a number
            raise _syntax("this number is too large", token, hint="integers are 64-bit, decimals finite doubles") from None
        too_big = isinstance(value, int) and abs(value) > ast.MAX_INT
        if too_big or isinstance(value, float) and (value != value or value in (float("inf"), float("-inf"))):
            raise _syntax("this number is too large", token, hint="integers are 64-bit, decimals finite doubles")
        return ast.Number(value=value, span=_span(meta))

    @v_args(meta=True)
    def word(self, meta: Any, children: list[Token]) -> ast.Bool | ast.Word:
        text = str(children[0])
        if text in ("true", "True"):
            return ast.Bool(value=True, span=_span(meta))
        if text in ("false", "False"):
            return ast.Bool(value=False, span=_span(meta))
        return ast.Word(value=text, span=_span(meta))

    @v_args(meta=True)
    def string(self, meta: Any, children: list[Token]) -> ast.String:
        return ast.String(value=unescape_string(str(children[0])), span=_span(meta))

    @v_args(meta=True)
    def call(self, meta: Any, children: list[Any]) -> tuple[str, tuple[Any, ...], SourceSpan | None]:
        name = str(children[0])
        args = tuple(c for c in children[1:] if c is not None)
        return name, args, _span(meta)

    # --- clauses
    @v_args(meta=True)
    def always(self, meta: Any, children: list[Any]) -> ast.Always:
        return ast.Always(span=_span(children[0]))

    @v_args(meta=True)
    def event(self, meta: Any, children: list[Any]) -> ast.Event:
        name, args, span = children[0]
        return ast.Event(name=name, args=args, span=span)

    @v_args(meta=True)
    def literal(self, meta: Any, children: list[Any]) -> ast.Condition:
        negated = children[0] is not None
        name, args, _ = children[1]
        return ast.Condition(name=name, args=args, negated=negated, span=_span(meta))

    def condition_clause(self, children: list[ast.Condition]) -> tuple[str, tuple[ast.Condition, ...]]:
        return "conditions", tuple(children)

    def then_clause(self, children: list[Any]) -> tuple[str, tuple[ast.Action, ...]]:
        return "actions", tuple(ast.Action(name=n, args=a, span=s) for n, a, s in children)

    @v_args(meta=True)
    def until_clause(self, meta: Any, children: list[Any]) -> tuple[str, ast.Until]:
        negated = children[0] is not None
        name, args, span = children[1]
        start = _span(children[0]) if negated else span
        if start is not None and span is not None and negated:
            span = SourceSpan(start.start, span.end, start.line, start.column, span.end_line, span.end_column)
        return "until", ast.Until(name=name, args=args, negated=negated, span=span)

    @v_args(meta=True)
    def rule(self, meta: Any, children: list[Any]) -> ast.Rule:
        name = unescape_string(str(children[0]))
        trigger = children[1]
        parts = dict(c for c in children[2:] if isinstance(c, tuple))
        return ast.Rule(
            name=name,
            trigger=trigger,
            conditions=parts.get("conditions", ()),
            actions=parts["actions"],
            until=parts.get("until"),
            span=_span(meta),
        )

    def start(self, children: list[ast.Rule]) -> tuple[ast.Rule, ...]:
        return tuple(children)


_TRANSFORMER = _ToAst()


def _describe(token: Token) -> str:
    if token.type == "$END":
        return "end of input"
    text = str(token)
    if token.type in ("RULE", "TRIGGER", "CONDITION", "THEN", "UNTIL", "END", "ALWAYS"):
        return f"keyword {text!r}"
    return repr(text)


def _expected(names: set[str] | frozenset[str] | None) -> tuple[str, ...]:
    if not names:
        return ()
    return tuple(sorted({TERMINAL_DESC.get(n, n.lower()) for n in names}))


def _hint_for(token: Token | None, text: str, expected: tuple[str, ...], prev: str | None) -> str | None:
    """Hints for the mistakes people (and LLMs) make most."""
    if token is None:
        return None
    value = str(token)
    if token.type == "NAME" and value in ("Rule", "Trigger", "Condition", "Then", "Until", "End", "Always"):
        return f"keywords are lowercase: write {value.lower()!r}"
    if token.type == "NAME" and prev == "NUMBER":
        return "write numbers without units: the catalogue fixes each parameter's unit (km/h, m, fraction)"
    if token.type == "NOT" and '"always"' in expected:
        return "a trigger cannot be negated: trigger always and put the negated state in the condition block"
    if token.type == "$END" and expected == ('"rule"',):
        return 'a program needs at least one rule: rule "<name>" trigger ... then ... end'
    if token.type == "$END" and '"end"' in expected:
        return 'every rule is closed by "end"'
    if value in ("&", "|", "&&", "||", "and", "or"):
        return "conditions are ANDed by listing them one after another; there is no 'or'"
    if value == ";":
        return "μDrive has no separators: list the calls one after another"
    return None


def parse(text: str, *, source_name: str = "<string>") -> ast.Program:
    """Parse μDrive source text into a ``Program``.

    Raises ``MudriveSyntaxError`` (a ``ValueError``) with the location, the expected tokens
    and a hint. Names are not checked here: call ``mudrive.check`` for that.
    """
    if not isinstance(text, str):
        raise MudriveSyntaxError(
            [Diagnostic(f"expected program text (str), got {type(text).__name__}", None, "syntax", source_name=source_name)]
        )
    try:
        tree = _parser().parse(text)
        rules = _TRANSFORMER.transform(tree)
        return ast.Program(rules=rules, source_text=text, source_name=source_name, span=_span(tree.meta))
    except VisitError as exc:
        if isinstance(exc.orig_exc, MudriveError):
            err = exc.orig_exc
        elif isinstance(exc.orig_exc, ValidationError):
            err = _validation_to_syntax(exc.orig_exc, exc.obj)
        else:  # pragma: no cover - a bug in the transformer
            raise
        raise _with_source(err, source_name, text) from None
    except UnexpectedInput as exc:
        raise _with_source(_from_lark(exc, text), source_name, text) from None


def _validation_to_syntax(exc: ValidationError, obj: Any) -> MudriveSyntaxError:
    meta = getattr(obj, "meta", None)
    span = _span(meta) if meta is not None else None
    first = exc.errors()[0]
    message = str(first.get("msg", "invalid program")).removeprefix("Value error, ")
    return MudriveSyntaxError([Diagnostic(message, span, "syntax")])


def _with_source(err: MudriveError, source_name: str, text: str) -> MudriveError:
    if isinstance(err, MudriveSyntaxError):
        return MudriveSyntaxError([d.with_source(source_name, text) for d in err.diagnostics])
    return err


def _from_lark(exc: UnexpectedInput, text: str) -> MudriveSyntaxError:
    if isinstance(exc, UnexpectedToken):
        token = exc.token
        # LALR merges look-ahead sets of states that share items, so exc.expected can list
        # tokens that are not acceptable here; the interactive parser knows exactly.
        try:
            acceptable = exc.interactive_parser.accepts()
        except Exception:  # noqa: BLE001 - fall back to Lark's own (wider) set
            acceptable = set(exc.expected)
        expected = _expected(acceptable)
        if token.type == "$END":
            # Lark's EOF token has no position: point at the end of the text.
            end = len(text.rstrip())
            span = SourceSpan.from_offsets(text, end, end)
            message = "unexpected end of input"
        else:
            span = _span(token)
            message = f"unexpected {_describe(token)}"
        prev_type = None
        prev = getattr(exc, "interactive_parser", None)
        if prev is not None:
            try:
                stack = prev.parser_state.value_stack
                if stack and isinstance(stack[-1], Token):
                    prev_type = stack[-1].type
            except AttributeError:  # pragma: no cover - lark internals moved
                prev_type = None
        hint = _hint_for(token, text, expected, prev_type)
        return MudriveSyntaxError([Diagnostic(message, span, "syntax", "error", expected, hint)])
    if isinstance(exc, UnexpectedCharacters):
        pos = exc.pos_in_stream
        char = text[pos] if 0 <= pos < len(text) else ""
        span = SourceSpan.from_offsets(text, pos)
        expected = _expected(exc.allowed)
        hint = None
        if char in "&|":
            hint = "conditions are ANDed by listing them one after another; there is no '&' or '|'"
        elif char == ";":
            hint = "μDrive has no separators: list the calls one after another"
        elif char == '"' or char == "'":
            hint = "a string is not closed on this line or is missing its closing quote"
        elif char == "/":
            hint = "comments start with '#' or '//'"
        return MudriveSyntaxError(
            [Diagnostic(f"unexpected character {char!r}", span, "syntax", "error", expected, hint)]
        )
    if isinstance(exc, UnexpectedEOF):  # pragma: no cover - LALR reports EOF as UnexpectedToken
        span = SourceSpan.from_offsets(text, len(text))
        return MudriveSyntaxError([Diagnostic("unexpected end of input", span, "syntax", expected=_expected(set(exc.expected)))])
    span = SourceSpan.from_offsets(text, getattr(exc, "pos_in_stream", 0) or 0)  # pragma: no cover
    return MudriveSyntaxError([Diagnostic(str(exc), span, "syntax")])  # pragma: no cover
