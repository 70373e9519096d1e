"""Semantic checks of a parsed spec: every diagnostic at once, then one ``StlCheckError``.

What is checked (docs/stlrobust.md, "Errors"):

* every signal a formula reads is in the signal table (unknown names get a did-you-mean);
* a bare name used as a formula (``b``, read as ``b == 1``) is a ``bool`` signal;
* a distance API ``name(r)`` names a signal with ``distance_api=True``, and ``r`` is a
  finite number >= 0 (metres);
* intervals are well formed: finite lower bound, ``a <= b``, no NaN, upper bound >= 0;
  a negative lower bound (LawBreaker's law47 writes ``F[-1,2]``) is a warning: the window
  then reaches before the current sample;
* constants are not NaN;
* a definition does not shadow a signal name (``speed = 5;`` would silently replace the
  signal in every later formula).

With no signal table (``signals=None``, the plain surface's default) names are not
resolved; everything else is still checked.
"""

from __future__ import annotations

import difflib
import math

from . import ast
from .errors import Diagnostic, StlCheckError
from .parser import Document
from .signals import SignalTable
from .span import SourceSpan

__all__ = ["check", "check_document", "collect_signals"]


def collect_signals(node: ast.Node) -> frozenset[str]:
    """Every signal name ``node`` reads."""
    names: set[str] = set()
    stack = [node]
    while stack:
        current = stack.pop()
        if isinstance(current, ast.Signal):
            names.add(current.name)
        stack.extend(ast.children(current))
    return frozenset(names)


class _Collector:
    def __init__(self, source_name: str, text: str | None) -> None:
        self.source_name = source_name
        self.text = text
        self.items: list[Diagnostic] = []
        self._seen: set[tuple[object, str]] = set()

    def add(
        self, message: str, span: SourceSpan | None, *, hint: str | None = None, code: str, severity: str = "error"
    ) -> None:
        key = (None if span is None else (span.start, span.end), message)
        if key in self._seen:  # an inlined macro is checked once, at its definition
            return
        self._seen.add(key)
        self.items.append(
            Diagnostic(
                message,
                span=span,
                source_name=self.source_name,
                source_text=self.text,
                hint=hint,
                severity=severity,
                code=code,
            )
        )


def _unknown_hint(name: str, signals: SignalTable, definitions: tuple[str, ...]) -> str:
    """Did-you-mean over the signal table and the file's own definitions (a misspelt law
    name in `trace |= law38 & law4;` reads as an unknown boolean signal)."""
    close = difflib.get_close_matches(name, definitions, n=1, cutoff=0.75)
    if close:
        return f"did you mean the definition {close[0]!r}?"
    suggestion = signals.suggest(name)
    if suggestion:
        return f"did you mean {suggestion!r}?"
    return "add it to the signal table: compile(..., signals=...)"


def _check_tree(
    node: ast.Node,
    signals: SignalTable | None,
    out: _Collector,
    seen: set[int] | None = None,
    definitions: tuple[str, ...] = (),
) -> None:
    """Check every node under ``node``; ``seen`` holds the ids of sub-trees already checked
    (an inlined macro is one shared object wherever it is used)."""
    seen = set() if seen is None else seen
    stack = [node]
    while stack:
        current = stack.pop()
        if id(current) in seen:
            continue
        seen.add(id(current))
        stack.extend(reversed(ast.children(current)))
        if isinstance(current, ast.Const) and math.isnan(current.value):
            out.add("a constant is NaN", current.span, code="nan-constant")
        elif isinstance(current, ast.Signal) and signals is not None and current.name not in signals:
            out.add(
                f"unknown signal {current.name!r}",
                current.span,
                hint=_unknown_hint(current.name, signals, definitions),
                code="unknown-signal",
            )
        interval = getattr(current, "interval", None)
        if interval is not None:
            _check_interval(interval, type(current), current.span, out)


def _check_interval(iv: ast.Interval, owner: type, owner_span: SourceSpan | None, out: _Collector) -> None:
    span = iv.span or owner_span
    text = f"[{iv.lo:g}, {iv.hi:g}]"
    if math.isnan(iv.lo) or math.isnan(iv.hi):
        out.add(f"the interval {text} has a NaN bound", span, code="interval-nan")
        return
    if math.isinf(iv.lo):
        out.add(f"the interval {text} has an infinite lower bound", span, code="interval-lower-inf")
        return
    if iv.lo > iv.hi:
        out.add(
            f"the interval {text} is empty: its lower bound is greater than its upper bound",
            span,
            hint=f"write [{iv.hi:g}, {iv.lo:g}]",
            code="interval-order",
        )
        return
    if iv.hi < 0:
        out.add(
            f"the interval {text} lies entirely before the current sample",
            span,
            hint="bounds count forward from now for future operators and backward for past ones; use a past operator",
            code="interval-negative",
        )
        return
    if iv.lo < 0:
        out.add(
            f"the interval {text} starts before the current sample",
            span,
            hint="a negative lower bound is legal LawBreaker (law47 writes F[-1,2]) but rarely meant",
            code="interval-negative-lower",
            severity="warning",
        )


def _check_document_uses(doc: Document, signals: SignalTable, out: _Collector) -> None:
    for name, span in doc.boolean_uses:
        info = signals.get(name)
        if info is not None and info.kind != "bool":
            unit = f" ({info.unit})" if info.unit else ""
            out.add(
                f"{name!r} is a {info.kind} signal{unit}, not a boolean",
                span,
                hint=f"compare it to make a formula, e.g. {name} > 0",
                code="not-boolean",
            )
    for name, span, _radius in doc.distance_uses:
        info = signals.get(name)
        if info is not None and not info.distance_api:
            apis = sorted(n for n, i in signals.items() if i.distance_api)
            out.add(
                f"{name!r} is not a distance API: {name}(r) is defined only for distances",
                span,
                hint=f"the distance APIs are {', '.join(apis)}; otherwise compare, e.g. {name} <= 5",
                code="not-distance",
            )
    for definition in doc.definitions:
        if definition.name in signals and definition.kind != "scenario":
            out.add(
                f"the definition {definition.name!r} shadows the signal of the same name",
                definition.span,
                hint="rename the definition",
                code="shadows-signal",
            )


def check_document(doc: Document, signals: SignalTable | None) -> tuple[Diagnostic, ...]:
    """Check a parsed document; raise ``StlCheckError`` listing every error, else return the
    warnings."""
    out = _Collector(doc.source_name, doc.text)
    seen: set[int] = set()
    names = tuple(d.name for d in doc.definitions if d.kind == "formula")
    for definition in doc.definitions:
        if definition.node is not None:
            _check_tree(definition.node, signals, out, seen, names)
    _check_tree(doc.formula, signals, out, seen, names)
    if signals is not None:
        _check_document_uses(doc, signals, out)
    for name, span, radius in doc.distance_uses:
        if not math.isfinite(radius) or radius < 0:
            out.add(
                f"the distance in {name}({radius:g}) must be a finite number of metres >= 0",
                span,
                hint=f"{name}(r) means {name} <= r",
                code="distance-radius",
            )
    return _finish(out)


def check(node: ast.Node, signals: SignalTable | None = None, *, source_name: str = "<ast>", text: str | None = None) -> tuple[Diagnostic, ...]:
    """Check a formula built in code (or parsed): raises ``StlCheckError`` listing every
    error, returns the warnings."""
    out = _Collector(source_name, text)
    _check_tree(node, signals, out)
    return _finish(out)


def _finish(out: _Collector) -> tuple[Diagnostic, ...]:
    errors = [d for d in out.items if d.severity == "error"]
    if errors:
        errors.sort(key=lambda d: (d.span.start if d.span else -1))
        raise StlCheckError(errors)
    return tuple(d for d in out.items if d.severity != "error")
