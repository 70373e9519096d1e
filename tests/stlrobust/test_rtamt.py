"""Differential tests against rtamt 0.4.10's discrete-time offline monitor (a peer).

rtamt's fragment here: atoms over signals, not / and / or / ->, bounded and unbounded
always / eventually, once / historically, next, on uniformly sampled traces (rtamt's
discrete bounds count samples; our stamps are the sample indices, so the units agree),
with at least two samples (rtamt crashes on one). The default (textbook) semantics is
compared on that fragment plus rise, fall, sqrt, exp, pow and abs, where the two agree;
``semantics="rtamt"`` also on until, unless, since, iff and xor, where rtamt departs from
the textbook (docs/semantics.md §6; test_until_differs_from_rtamt_as_documented).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from stlrobust import ast, offline
from stlrobust.trace import Trace

rtamt = pytest.importorskip("rtamt")

SIGNALS = ("x", "y")


def _num(v: float) -> str:
    return repr(float(v))


def _term(node: ast.Node) -> str:
    if isinstance(node, ast.Signal):
        return node.name
    if isinstance(node, ast.Const):
        return _num(node.value)
    if isinstance(node, (ast.Sqrt, ast.Exp, ast.Abs)):
        return f"{type(node).__name__.lower()}({_term(node.arg)})"
    if isinstance(node, ast.Pow):
        return f"pow({_term(node.base)}, {_term(node.exponent)})"
    raise TypeError(type(node).__name__)


def _bound(iv: ast.Interval | None) -> str:
    return "" if iv is None else f"[{int(iv.lo)},{int(iv.hi)}]"


def to_rtamt(node: ast.Node) -> str:
    """Our AST in rtamt's surface syntax (bounds in samples)."""
    if isinstance(node, ast.Compare):
        op = {"==": "==", "!=": "!=="}.get(node.op, node.op)
        return f"({_term(node.left)} {op} {_term(node.right)})"
    if isinstance(node, ast.Not):
        return f"(not {to_rtamt(node.arg)})"
    if isinstance(node, (ast.Rise, ast.Fall)):
        return f"({type(node).__name__.lower()}({to_rtamt(node.arg)}))"
    binary = {ast.And: "and", ast.Or: "or", ast.Implies: "->", ast.Iff: "<->", ast.Xor: "xor", ast.Until: "until",
              ast.Since: "since", ast.Unless: "unless"}
    if type(node) in binary:
        op = binary[type(node)] + _bound(getattr(node, "interval", None))
        return f"({to_rtamt(node.left)} {op} {to_rtamt(node.right)})"
    name = {ast.Always: "always", ast.Eventually: "eventually", ast.Once: "once", ast.Historically: "historically"}
    if type(node) in name:
        iv = node.interval
        bound = "" if iv is None else f"[{int(iv.lo)},{int(iv.hi)}]"
        return f"({name[type(node)]}{bound} {to_rtamt(node.arg)})"
    if isinstance(node, ast.Next):
        return f"(next {to_rtamt(node.arg)})"
    raise TypeError(type(node).__name__)


def rtamt_signal(formula: ast.Node, values: dict[str, list[float]]) -> np.ndarray:
    spec = rtamt.StlDiscreteTimeSpecification()
    for s in SIGNALS:
        spec.declare_var(s, "float")
    spec.spec = to_rtamt(formula)
    spec.parse()
    n = len(values["x"])
    out = spec.evaluate({"time": list(range(n)), **values})
    return np.array([v for _, v in out], dtype=float)


_atom = st.builds(
    ast.Compare,
    st.sampled_from(["<", "<=", ">", ">=", "==", "!="]),
    st.sampled_from([ast.Signal(s) for s in SIGNALS]),
    st.sampled_from([ast.Const(c) for c in (-1.0, 0.0, 0.5, 1.0, 2.0)]),
)
_iv = st.one_of(
    st.none(),
    st.builds(lambda a, w: ast.Interval(float(a), float(a + w)), st.integers(0, 3), st.integers(0, 4)),
)


_sig = st.sampled_from([ast.Signal(s) for s in SIGNALS])
_function_atom = st.builds(
    ast.Compare,
    st.sampled_from(["<", ">", "=="]),
    st.one_of(
        st.builds(lambda s: ast.Sqrt(ast.Abs(s)), _sig),
        st.builds(ast.Exp, _sig),
        st.builds(ast.Pow, _sig, st.sampled_from([ast.Const(2.0), ast.Const(3.0)])),
        st.builds(ast.Abs, _sig),
    ),
    st.sampled_from([ast.Const(c) for c in (0.0, 1.0, 2.0)]),
)


def _formula(depth: int, rtamt: bool = False) -> st.SearchStrategy:
    if depth <= 1:
        return st.one_of(_atom, _function_atom)
    sub = _formula(depth - 1, rtamt)
    departs = []
    if rtamt:
        departs = [
            st.builds(ast.Until, sub, sub, _iv),
            st.builds(ast.Unless, sub, sub, _iv.filter(lambda iv: iv is not None)),
            st.builds(ast.Since, sub, sub, _iv),
            st.builds(ast.Iff, sub, sub),
            st.builds(ast.Xor, sub, sub),
        ]
    return st.one_of(
        _atom,
        _function_atom,
        *departs,
        st.builds(ast.Rise, sub),
        st.builds(ast.Fall, sub),
        st.builds(ast.Not, sub),
        st.builds(ast.And, sub, sub),
        st.builds(ast.Or, sub, sub),
        st.builds(ast.Implies, sub, sub),
        st.builds(ast.Always, sub, _iv),
        st.builds(ast.Eventually, sub, _iv),
        st.builds(ast.Once, sub, _iv),
        st.builds(ast.Historically, sub, _iv),
        st.builds(ast.Next, sub),
    )


_values = st.lists(st.sampled_from([-2.0, -1.0, 0.0, 0.5, 1.0, 2.0, 3.5]), min_size=2, max_size=10)


@settings(max_examples=80)
@given(_formula(4), st.data())
def test_offline_signal_equals_rtamt_discrete(formula, data):
    xs = data.draw(_values)
    ys = data.draw(st.lists(st.sampled_from([-2.0, -1.0, 0.0, 0.5, 1.0, 2.0]), min_size=len(xs), max_size=len(xs)))
    trace = Trace(np.arange(len(xs), dtype=float), {"x": xs, "y": ys})
    ours = offline.robustness_signal(formula, trace)
    theirs = rtamt_signal(formula, {"x": xs, "y": ys})
    assert theirs.shape == ours.shape
    both_inf = np.isinf(ours) & (ours == theirs)
    with np.errstate(invalid="ignore"):
        close = np.abs(ours - theirs) <= 1e-9
    assert np.all(both_inf | close), f"{to_rtamt(formula)}\nours   {ours}\nrtamt  {theirs}"


def _close(ours: np.ndarray, theirs: np.ndarray, text: str) -> None:
    assert theirs.shape == ours.shape
    # rtamt's iff / xor of two equal infinities is NaN (inf - inf); stlrobust scores it 0
    # as it scores an atom (eq. 8r with eq. 4), the one documented departure
    nan = np.isnan(theirs)
    assert np.all(ours[nan] == 0.0), f"{text}\nours   {ours}\nrtamt  {theirs}"
    ours, theirs = ours[~nan], theirs[~nan]
    both_inf = np.isinf(ours) & (ours == theirs)
    with np.errstate(invalid="ignore"):
        close = np.abs(ours - theirs) <= 1e-9
    assert np.all(both_inf | close), f"{text}\nours   {ours}\nrtamt  {theirs}"


@settings(max_examples=120)
@given(_formula(4, rtamt=True), st.data())
def test_rtamt_semantics_equals_rtamt_discrete_on_until_since_iff_xor_unless(formula, data):
    import stlrobust as stl

    xs = data.draw(_values)
    ys = data.draw(st.lists(st.sampled_from([-2.0, -1.0, 0.0, 0.5, 1.0, 2.0]), min_size=len(xs), max_size=len(xs)))
    trace = Trace(np.arange(len(xs), dtype=float), {"x": xs, "y": ys})
    # rtamt's NaN for an iff / xor of two equal infinities (the documented departure) also
    # spreads through the operators above it, where stlrobust's 0 does not: such inputs
    # are left out here (the departure itself is checked by _close at the top)
    assume(not _equal_infinities_under_iff(formula, trace))
    ours = stl.compile(formula).robustness_signal(trace, semantics="rtamt")
    _close(ours, rtamt_signal(formula, {"x": xs, "y": ys}), to_rtamt(formula))


def _equal_infinities_under_iff(formula: ast.Node, trace: Trace) -> bool:
    """Does an iff / xor below the root of ``formula`` meet two equal infinite operands at a
    sample? (the root's own is what ``_close`` accepts)"""
    import stlrobust as stl

    stack = [c for c in ast.children(formula) if isinstance(c, ast.FORMULA_NODES)]
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.Iff, ast.Xor)):
            a = stl.compile(node.left).robustness_signal(trace, semantics="rtamt")
            b = stl.compile(node.right).robustness_signal(trace, semantics="rtamt")
            if np.any(np.isinf(a) & (a == b)):
                return True
        stack.extend(c for c in ast.children(node) if isinstance(c, ast.FORMULA_NODES))
    return False


def test_until_differs_from_rtamt_as_documented():
    # x U[0,1] y at t = 0: y holds only at t1 = 1, where x is false. The FixDrive paper
    # takes the inf of x over [t, t1] = {0, 1} (includes x at t1 = -1); rtamt 0.4.10 over
    # [t, t1) = {0}.
    xs, ys = [1.0, -1.0, -1.0], [-1.0, 1.0, -1.0]
    formula = ast.Until(
        ast.Compare(">", ast.Signal("x"), ast.Const(0.0)),
        ast.Compare(">", ast.Signal("y"), ast.Const(0.0)),
        ast.Interval(0.0, 1.0),
    )
    trace = Trace([0.0, 1.0, 2.0], {"x": xs, "y": ys})
    assert offline.robustness(formula, trace) == -1.0  # min(y@1 = 1, min(x@0, x@1) = -1)
    spec = rtamt.StlDiscreteTimeSpecification()
    spec.declare_var("x", "float")
    spec.declare_var("y", "float")
    spec.spec = "(x > 0.0) until[0,1] (y > 0.0)"
    spec.parse()
    theirs = spec.evaluate({"time": [0, 1, 2], "x": xs, "y": ys})[0][1]
    assert theirs == 1.0 and not math.isclose(theirs, -1.0)


# the past-time monitor under semantics="rtamt" against rtamt 0.4.10's discrete monitor
def _past_formula(depth: int) -> st.SearchStrategy:
    if depth <= 1:
        return _atom
    sub = _past_formula(depth - 1)
    return st.one_of(
        _atom,
        st.builds(ast.Not, sub),
        st.builds(ast.And, sub, sub),
        st.builds(ast.Or, sub, sub),
        st.builds(ast.Iff, sub, sub),
        st.builds(ast.Xor, sub, sub),
        st.builds(ast.Since, sub, sub, _iv),
        st.builds(ast.Once, sub, _iv),
        st.builds(ast.Historically, sub, _iv),
    )


@settings(max_examples=100)
@given(_past_formula(4), st.data())
def test_past_monitor_rtamt_semantics_equals_rtamt_discrete(formula, data):
    import stlrobust as stl

    xs = data.draw(_values)
    ys = data.draw(st.lists(st.sampled_from([-2.0, -1.0, 0.0, 0.5, 1.0, 2.0]), min_size=len(xs), max_size=len(xs)))
    # as in the offline test above: rtamt's NaN for an iff / xor of two equal infinities
    # (an empty once / historically window) spreads through the operators above it, or is
    # dropped by a min / max that meets it second; such inputs are left out below the root
    assume(not _equal_infinities_under_iff(formula, Trace(np.arange(len(xs), dtype=float), {"x": xs, "y": ys})))
    mon = stl.PastMonitor([formula], signals=SIGNALS, semantics="rtamt")
    ours = np.array([mon.update(float(k), [xs[k], ys[k]])[0] for k in range(len(xs))])
    _close(ours, rtamt_signal(formula, {"x": xs, "y": ys}), to_rtamt(formula))
