"""Text -> AST: the driver shared by the dialects (``stlrobust.dialects``: ``plain``, the
base, and ``lawbreaker``), each of which brings its grammar file, tree builder, document
assembly and error hints.

With the dialect modules, the only code that imports Lark. The grammars are the files
``grammars/lawbreaker_stl.lark`` and ``grammars/plain_stl.lark`` (shipped in the wheel as
``stlrobust/_grammars``); each parser is built once, lazily, on first use. Every Lark error
becomes an ``StlSyntaxError`` carrying the source name, line, column, an excerpt with a caret,
the expected tokens and a hint (the dialect's). The tree builders' callbacks raise
``StlSyntaxError`` themselves; they run outside Lark (see ``dialects.base._Builder.transform``),
so no Lark ``VisitError`` wraps them.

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

import functools
import importlib.resources
import re
from pathlib import Path
from typing import Literal

from lark import Lark, Token
from lark.exceptions import LarkError, UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from . import ast
from .dialects import plain
from .dialects.base import Definition, Document, _span_at, _span_of_token, _syntax_error
from .dialects.lawbreaker import syntax as lawbreaker
from .errors import Diagnostic, StlSyntaxError
from .kernel_cache import lark_parser
from .span import SourceSpan

__all__ = ["parse", "parse_document", "Document", "Definition", "Dialect"]

Dialect = Literal["auto", "lawbreaker", "plain"]
# each dialect's module: its grammar file, document builder and syntax-error hints
DIALECTS = {"lawbreaker": lawbreaker, "plain": plain}

# ------------------------------------------------------------------------ grammar loading


def grammar_text(dialect: str) -> str:
    """The grammar of ``dialect`` (``"lawbreaker"`` or ``"plain"``) as shipped."""
    name = DIALECTS[dialect].GRAMMAR_FILE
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


def _convert_lark_error(exc: UnexpectedInput, dialect: str, text: str, source_name: str) -> StlSyntaxError:
    parser = _lark(dialect)
    module = DIALECTS[dialect]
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
        else:
            hint = module.character_hint(char, rest)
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
        hint = module.token_hint(token, expected_names, text)
    expected_names = module.relevant_terminals(expected_names, exc, parser)
    described = {_describe_terminal(parser, n) for n in expected_names if _is_user_terminal(parser, n)}
    expected = sorted(module.shown_expected(described))
    return _syntax_error(text, source_name, message, span, expected=expected, hint=hint)


def _is_user_terminal(parser: Lark, name: str) -> bool:
    """Named terminals and literal strings (`'->'`, `'|='`); not Lark's internal patterns."""
    if not name.startswith("__"):
        return True
    return any(t.name == name and t.pattern.type == "str" for t in parser.terminals)


def _accepts_at(parser: Lark, text: str, offset: int) -> set[str] | None:
    """The terminals the parser accepts after ``text[:offset]`` (exact, unlike the contextual
    lexer's set, which LALR state merging widens), or ``None`` if that cannot be computed."""
    try:
        interactive = parser.parse_interactive(text[:offset])
        interactive.exhaust_lexer()
        return set(interactive.accepts())
    except LarkError:
        return None


# ---------------------------------------------------------------------- transformer values


# ---------------------------------------------------------------------------- plain surface


# --------------------------------------------------------------------- LawBreaker dialect


# -------------------------------------------------------------------------------- drivers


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
        return DIALECTS[dialect].document(tree, text, source_name)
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
        if lawbreaker.claims_file(text):
            return _parse_with("lawbreaker", text, source_name)
        try:
            return _parse_with("plain", text, source_name)
        except StlSyntaxError as plain_error:
            if not lawbreaker.has_own_constructs(text):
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
