"""Hypothesis strategies for property-testing STL specs and monitors.

* ``formulas(signals, max_depth=5)``: random formulas over every operator (future and past,
  bounded and unbounded intervals, atoms with ties, arithmetic and sqrt / exp / log / pow,
  domain errors included);
* ``traces(signals)``: random traces with irregular time stamps, repeated values and ±inf;
* ``satisfying_traces(spec)`` / ``violating_traces(spec)``: traces on which ``spec`` has
  ρ > 0 (resp. ρ <= 0), drawn from ``traces`` and filtered, so a spec that is rarely
  satisfied by random data makes Hypothesis give up (raise the sample size or pass your
  own ``values``).

Example, a property of your own spec::

    from hypothesis import given
    import stlrobust as stl
    from stlrobust import strategies as sts

    spec = stl.compile("always (speed < 60)")

    @given(sts.violating_traces(spec))
    def test_my_monitor_flags_every_violation(trace):
        assert spec.first_below(trace, 0.0) is not None
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from hypothesis import strategies as st

from . import ast
from .trace import Trace

__all__ = ["formulas", "atoms", "intervals", "traces", "satisfying_traces", "violating_traces"]

_VALUES = (-math.inf, -2.0, -1.0, 0.0, 0.5, 1.0, 2.0, math.inf)
_CONSTS = (-1.0, 0.0, 0.5, 1.0, 2.0)


def intervals(*, allow_negative: bool = False, allow_unbounded: bool = True) -> st.SearchStrategy:
    """Interval bounds [lo, hi] in trace time units (None = the unbounded [0, inf))."""
    los = [0.0, 0.5, 1.0, 2.0] + ([-1.0] if allow_negative else [])
    widths = [0.0, 0.5, 1.0, 3.0] + ([math.inf] if allow_unbounded else [])
    bounded = st.builds(
        lambda lo, w: ast.Interval(lo, lo + w), st.sampled_from(los), st.sampled_from(widths)
    )
    return st.one_of(st.none(), bounded) if allow_unbounded else bounded


def atoms(signals: Sequence[str], consts: Sequence[float] = _CONSTS) -> st.SearchStrategy:
    """Atoms ``term op term`` over ``signals`` (all six comparisons, a little arithmetic)."""
    sig = st.sampled_from([ast.Signal(s) for s in signals])
    const = st.sampled_from([ast.Const(c) for c in consts])
    term = st.one_of(
        sig,
        const,
        st.builds(ast.Arith, st.sampled_from(["+", "-", "*", "/"]), sig, st.one_of(sig, const)),
        st.builds(ast.Neg, sig),
        st.builds(ast.Abs, sig),
        st.builds(lambda f, a: f(a), st.sampled_from([ast.Sqrt, ast.Exp, ast.Log]), sig),
        st.builds(ast.Pow, sig, st.one_of(sig, st.sampled_from([ast.Const(c) for c in (-1.0, 0.5, 2.0, 3.0)]))),
    )
    ops = st.sampled_from(["<", "<=", ">", ">=", "==", "!="])
    return st.one_of(
        st.builds(ast.Compare, ops, sig, const),
        st.builds(ast.Compare, ops, term, term),
        st.builds(ast.BoolConst, st.booleans()),
    )


def formulas(
    signals: Sequence[str] = ("x", "y"),
    *,
    max_depth: int = 5,
    past: bool = True,
    derived: bool = True,
) -> st.SearchStrategy:
    """Random formulas of nesting depth <= ``max_depth`` over every operator."""
    leaf = atoms(signals)
    if max_depth <= 1:
        return leaf
    sub = formulas(signals, max_depth=max_depth - 1, past=past, derived=derived)
    bounded = intervals(allow_unbounded=False)
    options = [
        leaf,
        st.builds(ast.Not, sub),
        st.builds(ast.And, sub, sub),
        st.builds(ast.Or, sub, sub),
        st.builds(ast.Eventually, sub, intervals(allow_negative=True)),
        st.builds(ast.Always, sub, intervals(allow_negative=True)),
        st.builds(ast.Eventually, sub, bounded),
        st.builds(ast.Always, sub, bounded),
        st.builds(ast.Next, sub, st.booleans()),
        st.builds(ast.Until, sub, sub, intervals()),
    ]
    if derived:
        options += [
            st.builds(ast.Implies, sub, sub),
            st.builds(ast.Iff, sub, sub),
            st.builds(ast.Xor, sub, sub),
            st.builds(ast.Unless, sub, sub, intervals()),
        ]
    if past:
        options += [
            st.builds(ast.Once, sub, intervals()),
            st.builds(ast.Historically, sub, intervals()),
            st.builds(ast.Previous, sub, st.booleans()),
            st.builds(ast.Since, sub, sub, intervals()),
            st.builds(ast.Rise, sub),
            st.builds(ast.Fall, sub),
        ]
    return st.deferred(lambda: st.one_of(*options))


@st.composite
def traces(
    draw: Any,
    signals: Sequence[str] = ("x", "y"),
    *,
    min_size: int = 1,
    max_size: int = 12,
    values: st.SearchStrategy | None = None,
    steps: Sequence[float] = (0.5, 1.0, 1.5),
) -> Trace:
    """Traces with irregular stamps (steps drawn from ``steps``), ties and ±inf values."""
    n = draw(st.integers(min_size, max_size))
    start = draw(st.sampled_from([0.0, 1.0, 10.5]))
    dts = draw(st.lists(st.sampled_from(list(steps)), min_size=n, max_size=n))
    time = start + np.concatenate([[0.0], np.cumsum(dts[1:])]) if n > 1 else np.array([start])
    vals = values if values is not None else st.one_of(
        st.sampled_from(_VALUES), st.floats(-5, 5, allow_nan=False, width=32)
    )
    cols = {s: draw(st.lists(vals, min_size=n, max_size=n)) for s in signals}
    return Trace(time, cols)


def satisfying_traces(spec: Any, **kwargs: Any) -> st.SearchStrategy:
    """Traces over ``spec.signals`` on which ``spec`` is satisfied (ρ > 0)."""
    return traces(sorted(spec.signals), **kwargs).filter(lambda tr: spec.robustness(tr) > 0)


def violating_traces(spec: Any, **kwargs: Any) -> st.SearchStrategy:
    """Traces over ``spec.signals`` on which ``spec`` is violated (ρ <= 0)."""
    return traces(sorted(spec.signals), **kwargs).filter(lambda tr: spec.robustness(tr) <= 0)
