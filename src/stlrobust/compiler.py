"""``compile``: text, a file or an AST -> a checked, immutable ``Spec``.

parse (``parser``) -> check (``check``) -> normalise to the kernel (``normalize``). For a
LawBreaker file asserting ``trace |= law38 & law44 & ...``, every top-level conjunct also
becomes a ``Spec`` of its own in ``spec.laws`` (name -> spec, in file order), so a user can
ask which law broke and evaluate one law alone.
"""

from __future__ import annotations

import builtins
from collections.abc import Iterable, Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any

from . import ast
from .check import check, check_document, collect_signals
from .errors import Diagnostic, StlError
from .normalize import normalize
from .parser import DIALECTS, Dialect, Document, parse_document
from .signals import SignalInfo, SignalTable
from .spec import Spec

__all__ = ["compile"]

SignalsArg = SignalTable | Iterable[SignalInfo | str] | Mapping[str, str] | None


def _read(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8-sig")  # a leading BOM (Windows editors) is not text
    except (OSError, UnicodeDecodeError) as exc:
        raise StlError(f"{path}: cannot read the spec ({exc})") from None


def compile(  # noqa: A001 - shadows the builtin inside this module only, as re.compile does
    source: str | Path | ast.Node,
    *,
    dialect: Dialect = "auto",
    signals: SignalsArg = None,
    source_name: str | None = None,
    name: str | None = None,
    **options: Any,
) -> Spec:
    """Parse, check and normalise a spec.

    Args:
        source: spec text (a plain formula or a LawBreaker file), a ``pathlib.Path`` to such a
            file, or a formula built with ``stlrobust.ast``.
        dialect: ``"auto"`` (default), ``"lawbreaker"`` or ``"plain"``; see ``stlrobust.parser``.
        signals: the signals the spec may read. Default: ``LAWBREAKER_SIGNALS`` for a
            LawBreaker text, and no name resolution for a plain formula or an AST. Accepts a
            ``SignalTable``, ``SignalInfo`` objects or names, or a mapping ``name -> kind``.
        source_name: the name errors cite (default: the path, or ``"<string>"``).
        name: the spec's name (default: none).
        **options: kept in ``spec.options`` for the evaluation engine.

    Interval bounds are in the trace's time unit (the unit of ``Trace.time``).
    Raises ``StlSyntaxError`` / ``StlCheckError`` (every diagnostic at once).
    """
    try:
        return _compile(source, dialect, signals, source_name, name, options)
    except RecursionError:
        raise StlError(
            "the formula is nested too deeply to compile", hint="split it into named sub-formulas"
        ) from None


def _compile(
    source: str | Path | ast.Node,
    dialect: Dialect,
    signals: SignalsArg,
    source_name: str | None,
    name: str | None,
    options: Mapping[str, Any],
) -> Spec:
    table = None if signals is None else SignalTable.coerce(signals)
    if isinstance(source, ast.Node):
        warnings = check(source, table, source_name=source_name or "<ast>")
        return _spec(source, name, source_name or "<ast>", options, warnings)
    if isinstance(source, Path):
        text = _read(source)
        source_name = source_name or str(source)
    elif isinstance(source, builtins.str):
        text = source
    else:
        raise TypeError(f"compile() expects a str, a pathlib.Path or an ast node, got {type(source).__name__}")
    doc = parse_document(text, dialect=dialect, source_name=source_name or "<string>")
    if table is None:  # the dialect's own table (LawBreaker's; none for plain STL)
        table = DIALECTS[doc.dialect].DEFAULT_SIGNALS
    warnings = check_document(doc, table)
    return _document_spec(doc, name, options, warnings)


def _spec(
    formula: ast.Node,
    name: str | None,
    source_name: str,
    options: Mapping[str, Any],
    warnings: tuple[Diagnostic, ...] = (),
    laws: Mapping[str, Spec] | None = None,
    definitions: Mapping[str, ast.Node] | None = None,
) -> Spec:
    opts = dict(options)
    if warnings:
        opts["warnings"] = warnings
    return Spec(
        formula=formula,
        kernel=normalize(formula),
        laws=MappingProxyType(dict(laws or {})),
        definitions=MappingProxyType(dict(definitions or {})),
        name=name,
        source_name=source_name,
        signals=collect_signals(formula),
        options=MappingProxyType(opts),
    )


def _document_spec(doc: Document, name: str | None, options: Mapping[str, Any], warnings: tuple[Diagnostic, ...]) -> Spec:
    options = {"dialect": doc.dialect, **options}
    laws = {
        law_name: _spec(law, law_name, doc.source_name, options)
        for law_name, law in doc.laws
    }
    definitions = {d.name: d.node for d in doc.definitions if d.node is not None and d.kind != "scenario"}
    return _spec(doc.formula, name, doc.source_name, options, warnings, laws, definitions)
