"""Hypothesis strategies for property-testing STL specs and monitors.

Random material:

* ``formulas(signals, max_depth=5)``: random formulas over every operator (future and past,
  bounded and unbounded intervals, atoms with ties, arithmetic and sqrt / exp / log / pow,
  domain errors included);
* ``traces(signals)``: random traces with irregular time stamps, repeated values and ±inf.

Traces of a given spec, built from the spec itself (docs/stlrobust.md, "Property-based
testing of specs"):

* ``satisfying_traces(spec)``: traces with ρ > 0;
* ``violating_traces(spec)``: traces with ρ ≤ 0;
* ``boundary_traces(spec, epsilon=0.0)``: traces with |ρ| ≤ ε (ties on the thresholds, the
  near misses), where monitors and laws disagree most.

They are constructed, not filtered. The spec's kernel is read as a proof obligation at the
first sample (ρ > 0, ρ ≥ 0, ρ < 0, ρ ≤ 0 or ρ = 0) and broken down by the semantics of
docs/semantics.md: a conjunction needs both operands, a disjunction one (drawn), ``always``
every sample of its window, ``eventually`` one sample of it (the window's far edge first,
then the near edge), and so on down to the atoms, each of which becomes an interval of
allowed values for one signal at one sample. A choice that leads to a contradiction is
undone and the next one tried (depth-first search with the drawn choice first). Values are
then drawn from those intervals, preferring the atoms' thresholds (exactly on them where
the interval is closed), the thresholds ± 0.5 and ± 1, and the signal's own range and
default from the signal table (``LAWBREAKER_SIGNALS`` unless another table is given).
Time stamps start at 0 and step by round amounts (1, 0.5, 2, 0.25, 0.75, 1.5), so a window
edge falls on a sample or between two, and a trace is sometimes shorter and sometimes
longer than the spec's longest window. Everything shrinks toward few samples, a step of 1,
the signals' defaults and values on the thresholds.

A spec no trace can satisfy (``G(x == 1)`` never has ρ > 0: an equality's robustness is
-|d|) makes the strategy raise ``NoTraceError`` on its first draw, saying why, instead of
searching forever. Specs with operators the construction does not know fall back to drawing
such spec-guided traces at random, filtering on the sign and steering with
``hypothesis.target``.

Example, a property of your own monitor::

    from hypothesis import given
    import stlrobust as stl
    from stlrobust import strategies as sts

    law = stl.compile("always ((speed > 50) -> eventually[0,3] (speed < 40))")

    @given(sts.violating_traces(law))
    def test_my_monitor_flags_every_violation(trace):
        assert my_monitor(trace) is False
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from hypothesis import reject, target
from hypothesis.errors import InvalidArgument
from hypothesis import strategies as st

from . import ast
from .errors import StlError
from .dialects.lawbreaker.signals import LAWBREAKER_SIGNALS
from .signals import SignalInfo, SignalTable
from .trace import Trace

__all__ = [
    "formulas",
    "atoms",
    "intervals",
    "traces",
    "satisfying_traces",
    "violating_traces",
    "boundary_traces",
    "NoTraceError",
]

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


# ----------------------------------------------------------------- traces of a given spec


class NoTraceError(StlError, ValueError):
    """``satisfying_traces`` / ``violating_traces`` / ``boundary_traces`` cannot give what
    was asked. ``proven`` is ``True`` when no trace of any length can (the reason names the
    sub-formula), ``False`` when an exhaustive search of short traces found none."""

    def __init__(self, message: str, *, hint: str | None = None, proven: bool = True) -> None:
        super().__init__(message, hint=hint)
        self.proven = proven


# What a sub-formula's robustness must be at a sample (the proof obligations).
POS, NONNEG, NEG, NONPOS, ZERO = "ρ > 0", "ρ ≥ 0", "ρ < 0", "ρ ≤ 0", "ρ = 0"
_FLIP = {POS: NEG, NEG: POS, NONNEG: NONPOS, NONPOS: NONNEG, ZERO: ZERO}
# just outside a window that holds everywhere inside: the least that changes the operator's
# value if a monitor reads that sample too (ρ ≥ 0 after ρ < 0 inside: an `==` atom, at best
# 0, can still be the witness)
_PAST = {POS: NONPOS, NEG: NONNEG, NONNEG: NEG, NONPOS: POS, ZERO: NEG}
_STRICT = {NONPOS: NEG, NONNEG: POS}
_UP = (POS, NONNEG)  # a minimum needs every operand, a maximum one
_DOWN = (NEG, NONPOS)

_INF = math.inf
Region = tuple  # of (lo, hi, lo_closed, hi_closed) intervals, sorted and disjoint
_ALL: Region = ((-_INF, _INF, False, False),)
_EMPTY: Region = ()

# Round steps (binary fractions, so window edges computed from them are exact): a window
# edge lands on a sample for some steps and between two samples for others.
_STEPS = (1.0, 0.5, 2.0, 0.25, 0.75, 1.5)
_OFFSETS = (0.5, 1.0)  # the "± small offsets" around every threshold
_EDGE_OFFSETS = (0.5, 1.0, 0.25, 0.1, 2.0, 5.0, 10.0, 50.0)
_MAX_CANDIDATES = 12

# Ranges of the signal table's units (docs/stlrobust.md, "Signals"): where a signal's
# values live when the spec does not say otherwise. Map distances run up to the table's
# default ("nothing ahead", 200 m / 1000 m).
_UNIT_RANGE = {
    "km/h": (0.0, 130.0),
    "m/s": (0.0, 40.0),
    "m/s^2": (0.0, 10.0),
    "%": (0.0, 100.0),
    "0..1": (0.0, 1.0),
    "h": (0.0, 24.0),
    "lanes": (0.0, 4.0),
}
# The codes of the table's enum signals, from their descriptions.
_ENUM_CODES = {
    "gear": 7,  # NEUTRAL 0 .. NONE 6
    "turnSignal": 3,
    "direction": 3,
    "currentLane.direction": 3,
    "trafficLightAhead.color": 5,  # UNKNOWN 0, red 1, yellow 2, green 3, BLACK 4
    "trafficLightAhead.direction.color": 5,
}


def _interval(lo: float, hi: float, lc: bool, hc: bool) -> Region:
    if lo > hi or (lo == hi and not (lc and hc)):
        return _EMPTY
    return ((lo, hi, lc and math.isfinite(lo), hc and math.isfinite(hi)),)


def _intersect(r1: Region, r2: Region) -> Region:
    if r1 is _ALL or r1 == _ALL:
        return r2
    if r2 is _ALL or r2 == _ALL:
        return r1
    out = []
    for lo1, hi1, lc1, hc1 in r1:
        for lo2, hi2, lc2, hc2 in r2:
            if lo1 > lo2 or (lo1 == lo2 and not lc1):
                lo, lc = lo1, lc1
            else:
                lo, lc = lo2, lc2
            if hi1 < hi2 or (hi1 == hi2 and not hc1):
                hi, hc = hi1, hc1
            else:
                hi, hc = hi2, hc2
            out.extend(_interval(lo, hi, lc, hc))
    return tuple(sorted(out))


def _contains(region: Region, x: float) -> bool:
    for lo, hi, lc, hc in region:
        if (lo < x or (lc and x == lo)) and (x < hi or (hc and x == hi)):
            return True
    return False


def _d_region(op: str, goal: str, eps: float) -> Region:
    """Where d = left - right must lie for the atom ``left op right`` to meet ``goal``
    (the atom's robustness, eqs. 2-4 of docs/semantics.md: d for > and >=, -d for < and <=,
    -|d| for ==, |d| for !=)."""
    if goal == ZERO:  # |ρ| <= eps for every comparison: |d| <= eps
        return _interval(-eps, eps, True, True)
    nonzero = ((-_INF, 0.0, False, False), (0.0, _INF, False, False))
    if op in (">", ">="):
        table = {POS: _interval(0, _INF, False, False), NONNEG: _interval(0, _INF, True, False),
                 NEG: _interval(-_INF, 0, False, False), NONPOS: _interval(-_INF, 0, False, True)}
    elif op in ("<", "<="):
        table = {POS: _interval(-_INF, 0, False, False), NONNEG: _interval(-_INF, 0, False, True),
                 NEG: _interval(0, _INF, False, False), NONPOS: _interval(0, _INF, True, False)}
    elif op == "==":
        table = {POS: _EMPTY, NONNEG: _interval(0, 0, True, True), NEG: nonzero, NONPOS: _ALL}
    else:  # "!="
        table = {POS: nonzero, NONNEG: _ALL, NEG: _EMPTY, NONPOS: _interval(0, 0, True, True)}
    return table[goal]


def _solve_for(region: Region, a: float, b: float) -> Region:
    """The values of x with a*x + b in ``region`` (a != 0)."""
    out = []
    for lo, hi, lc, hc in region:
        x1, x2 = (lo - b) / a, (hi - b) / a
        out.extend(_interval(x1, x2, lc, hc) if a > 0 else _interval(x2, x1, hc, lc))
    return tuple(sorted(out))


def _holds(value: float, goal: str, eps: float = 0.0) -> bool:
    if math.isnan(value):
        value = 0.0  # eq. 4: an undefined comparison scores 0
    if goal == POS:
        return value > 0
    if goal == NONNEG:
        return value >= 0
    if goal == NEG:
        return value < 0
    if goal == NONPOS:
        return value <= 0
    return abs(value) <= eps


class _NonLinear(Exception):
    pass


def _linear(term: ast.Node, x: str | None, env: Mapping[str, float] | None) -> tuple[float, float]:
    """(a, b) with term = a*x + b, the other signals read from ``env``."""
    if isinstance(term, ast.Const):
        return 0.0, float(term.value)
    if isinstance(term, ast.Signal):
        if term.name == x:
            return 1.0, 0.0
        if env is not None and term.name in env:
            return 0.0, float(env[term.name])
        raise _NonLinear
    if isinstance(term, ast.Neg):
        a, b = _linear(term.arg, x, env)
        return -a, -b
    if isinstance(term, ast.Abs):
        a, b = _linear(term.arg, x, env)
        if a != 0:
            raise _NonLinear
        return 0.0, abs(b)
    if isinstance(term, ast.Arith):
        a1, b1 = _linear(term.left, x, env)
        a2, b2 = _linear(term.right, x, env)
        with np.errstate(all="ignore"):
            if term.op == "+":
                return a1 + a2, b1 + b2
            if term.op == "-":
                return a1 - a2, b1 - b2
            if term.op == "*":
                if a1 == 0:
                    return b1 * a2, b1 * b2
                if a2 == 0:
                    return a1 * b2, b1 * b2
                raise _NonLinear
            if a2 == 0 and b2 != 0:  # "/" by a constant
                return a1 / b2, b1 / b2
            if a1 == 0 and a2 == 0:
                return 0.0, float(np.float64(b1) / np.float64(b2))
    raise _NonLinear


def _term_signals(node: ast.Node) -> set[str]:
    if isinstance(node, ast.Signal):
        return {node.name}
    out: set[str] = set()
    for child in ast.children(node):
        out |= _term_signals(child)
    return out


def _term_value(term: ast.Node, env: Mapping[str, float]) -> np.float64:
    if isinstance(term, ast.Const):
        return np.float64(term.value)
    if isinstance(term, ast.Signal):
        return np.float64(env[term.name])
    if isinstance(term, ast.Neg):
        return -_term_value(term.arg, env)
    if isinstance(term, ast.Abs):
        return abs(_term_value(term.arg, env))
    if isinstance(term, ast.Arith):
        x, y = _term_value(term.left, env), _term_value(term.right, env)
        return {"+": x + y, "-": x - y, "*": x * y, "/": x / y}[term.op]
    raise _Unsupported(type(term).__name__)


def _atom_value(node: ast.Compare, env: Mapping[str, float]) -> float:
    with np.errstate(all="ignore"):  # IEEE arithmetic, eq. 2
        d = float(_term_value(node.left, env) - _term_value(node.right, env))
    if math.isnan(d):
        return 0.0
    return {"<": -d, "<=": -d, ">": d, ">=": d, "==": -abs(d), "!=": abs(d)}[node.op]


@dataclass
class _Atom:
    signals: tuple[str, ...]
    lin: tuple[float, float] | None  # d = a*x + b for a one-signal linear atom


@dataclass(repr=False)
class _Plan:
    """What a spec tells the strategies: its signals, their candidate values, its windows."""

    spec: Any
    kernel: ast.Node
    name: str
    signals: tuple[str, ...]
    pools: dict[str, list[float]]
    codes: dict[str, tuple[float, ...] | None]
    ranges: dict[str, tuple[float, float] | None]
    longest_window: float
    steps: tuple[float, ...]
    max_size: int
    atoms: dict[int, _Atom] = field(default_factory=dict)
    thresholds: dict[str, list[float]] = field(default_factory=dict)
    min_size: dict[tuple[str, float], int] = field(default_factory=dict)
    fallback: str | None = None  # why the construction does not apply (an unknown operator)
    windowed: dict[int, bool] = field(default_factory=dict)
    _candidates: dict[tuple[str, Region, float], list[float]] = field(default_factory=dict)

    def __repr__(self) -> str:  # what Hypothesis prints for the strategy
        return f"<traces of {self.name}>"

    def has_window(self, node: ast.Node) -> bool:
        """Whether ``node`` holds a bounded window (memoised by node)."""
        hit = self.windowed.get(id(node))
        if hit is None:
            iv = getattr(node, "interval", None)
            hit = (iv is not None and math.isfinite(iv.hi)) or any(
                self.has_window(c) for c in ast.children(node) if not isinstance(c, ast.TERM_NODES))
            self.windowed[id(node)] = hit
        return hit

    def atom(self, node: ast.Compare) -> _Atom:
        hit = self.atoms.get(id(node))
        if hit is None:
            sigs = tuple(sorted(_term_signals(node)))
            lin = None
            if len(sigs) == 1:
                try:
                    a1, b1 = _linear(node.left, sigs[0], None)
                    a2, b2 = _linear(node.right, sigs[0], None)
                    lin = (a1 - a2, b1 - b2)
                except _NonLinear:
                    lin = None
            hit = self.atoms[id(node)] = _Atom(sigs, lin)
        return hit

    def candidates(self, name: str, region: Region, eps: float) -> list[float]:
        """Values of ``name`` inside ``region``, the most readable first: the middle of a
        tolerance band, values on a closed bound (a tie), then the signal's pool (thresholds
        ± offsets, range, default) by distance to a bound, then values made from the bounds."""
        key = (name, region, eps)
        hit = self._candidates.get(key)
        if hit is not None:
            return hit
        pool = self.pools[name]
        if region == _ALL:
            self._candidates[key] = pool
            return pool
        rng = self.ranges[name]
        edges = [e for lo, hi, _, _ in region for e in (lo, hi) if math.isfinite(e)]

        def dist(v: float) -> float:
            return min((abs(v - e) for e in edges), default=abs(v))

        def in_range(v: float) -> bool:
            return rng is None or rng[0] <= v <= rng[1]

        middles, closed, made = [], [], []
        for lo, hi, lc, hc in region:
            if lc and hc and hi - lo <= 2 * eps + 1e-12:
                middles.append((lo + hi) / 2)
            if lc:
                closed.append(lo)
            if hc:
                closed.append(hi)
            for o in _EDGE_OFFSETS:
                if math.isfinite(lo):
                    made.append(lo + o)
                if math.isfinite(hi):
                    made.append(hi - o)
            if math.isfinite(lo) and math.isfinite(hi):
                made.append((lo + hi) / 2)
            if not math.isfinite(lo) and not math.isfinite(hi):
                made.append(0.0)
        inside = [v for v in pool if _contains(region, v)]
        made = [v for v in made if _contains(region, v)]
        ordered = (
            middles
            + closed
            + sorted(inside, key=lambda v: (not in_range(v), dist(v)))
            + sorted(made, key=lambda v: (not in_range(v), dist(v)))
        )
        codes = self.codes[name]
        if codes is not None and any(v in codes for v in ordered):
            # a boolean or an enum takes its codes while the region allows one
            ordered = [v for v in ordered if v in codes]
        out: list[float] = []
        for v in ordered:
            if v not in out:
                out.append(float(v))
            if len(out) == _MAX_CANDIDATES:
                break
        self._candidates[key] = out
        return out


_PLANS: dict[int, tuple[Any, dict[tuple, _Plan]]] = {}


def _as_spec(spec: Any) -> Any:
    if isinstance(spec, (str, ast.Node)):
        # the compiler loads the parser (Lark and the grammars): only for a spec given as text or a tree
        from .compiler import compile as compile_spec

        return compile_spec(spec)
    if not hasattr(spec, "kernel") or not hasattr(spec, "signals"):
        raise TypeError(f"expected an stlrobust Spec, a formula text or an ast node, got {type(spec).__name__}")
    return spec


def _plan(spec: Any, table: SignalTable, values: tuple[float, ...], steps: tuple[float, ...], max_size: int) -> _Plan:
    key = (id(table), values, steps, max_size)
    held = _PLANS.get(id(spec))
    if held is not None and held[0] is spec and key in held[1]:
        return held[1][key]
    plan = _analyse(spec, table, values, steps, max_size)
    if held is None or held[0] is not spec:
        if len(_PLANS) > 512:
            _PLANS.clear()
        held = _PLANS[id(spec)] = (spec, {})
    held[1][key] = plan
    return plan


def _walk(node: ast.Node) -> Iterable[ast.Node]:
    yield node
    for child in ast.children(node):
        yield from _walk(child)


_KNOWN = (
    ast.BoolConst, ast.Compare, ast.Not, ast.And, ast.Or, ast.Always, ast.Eventually, ast.Next,
    ast.Until, ast.Historically, ast.Once, ast.Previous, ast.Since,
)  # the kernel formula nodes the construction reads; any other falls back to filtering
_KNOWN_TERMS = (ast.Const, ast.Signal, ast.Arith, ast.Neg, ast.Abs)


def _analyse(spec: Any, table: SignalTable, values: tuple[float, ...], steps: tuple[float, ...], max_size: int) -> _Plan:
    kernel = spec.kernel
    signals = tuple(sorted(spec.signals))
    thresholds: dict[str, list[float]] = {s: [] for s in signals}
    bounds = [0.0]
    fallback = None
    text = str(spec.formula)
    name = spec.name or (text if len(text) <= 60 else text[:57] + "...")
    plan = _Plan(spec, kernel, name, signals, {}, {}, {}, 0.0, steps, max_size)
    for node in _walk(kernel):
        interval = getattr(node, "interval", None)
        if isinstance(interval, ast.Interval):
            bounds += [abs(b) for b in (interval.lo, interval.hi) if math.isfinite(b)]
        if isinstance(node, ast.Compare):
            atom = plan.atom(node)
            if atom.lin is not None and atom.lin[0] != 0:
                a, b = atom.lin
                x = -b / a  # the value where the atom's robustness is 0
                if math.isfinite(x) and x not in thresholds[atom.signals[0]]:
                    thresholds[atom.signals[0]].append(x)
        if not isinstance(node, _KNOWN + _KNOWN_TERMS) and fallback is None:
            fallback = type(node).__name__
    for s in signals:
        info: SignalInfo | None = table.get(s)
        kind = info.kind if info is not None else "number"
        default = float(info.default) if info is not None else 0.0
        ts = thresholds[s]
        if kind == "bool":
            codes: tuple[float, ...] | None = (0.0, 1.0)
        elif kind == "enum":
            size = _ENUM_CODES.get(s, int(max([default, *ts, 2.0])) + 2)
            codes = tuple(float(c) for c in range(size))
        else:
            codes = None
        rng = None
        if info is not None and info.unit in _UNIT_RANGE:
            rng = _UNIT_RANGE[info.unit]
        elif info is not None and info.unit == "m":
            rng = (0.0, default if default > 0 else 200.0)
        if codes is not None:
            rng = (codes[0], codes[-1])
        pool = [default, *ts]
        pool += [t + sign * o for o in _OFFSETS for t in ts for sign in (-1, 1)]
        if codes is not None:
            pool += list(codes)
        elif rng is not None:
            pool += [rng[0], rng[1], round((rng[0] + rng[1]) / 2)]
        else:
            pool += [0.0, 1.0, -1.0]
        pool += [float(v) for v in values]
        if codes is not None and not any(v not in codes for v in values):
            pool = [v for v in pool if v in codes or v in ts]
        seen: list[float] = []
        for v in pool:
            v = float(v)
            if v not in seen:
                seen.append(v)
        plan.pools[s] = seen
        plan.codes[s] = codes
        plan.ranges[s] = rng
        plan.thresholds = thresholds
    plan.longest_window = max(bounds)
    big = plan.longest_window
    if big >= 8:  # long windows (law47's F[0,10], finish_journey's F[0,20]) also get coarse steps
        steps = steps + tuple(s for s in (round(big / 4 * 4) / 4, round(big / 2 * 4) / 4) if s not in steps)
    plan.steps = steps
    plan.fallback = fallback
    return plan


class _OutOfBudget(Exception):
    pass


class _Unsupported(Exception):
    pass


class _FirstChoice:
    """Exhaustive, deterministic choices (the search that decides satisfiability)."""

    def order(self, m: int) -> Sequence[int]:
        return range(m)

    def pick(self, m: int) -> int:
        return 0

    def order_edges(self, m: int) -> Sequence[int]:
        return range(m)


_INTS: dict[int, st.SearchStrategy] = {}


class _DrawnChoice:
    """Choices drawn by Hypothesis (so they shrink toward the first option)."""

    def __init__(self, draw: Any) -> None:
        self.draw = draw

    def _int(self, m: int) -> int:
        s = _INTS.get(m)
        if s is None:
            s = _INTS[m] = st.integers(0, m - 1)
        return self.draw(s)

    def order(self, m: int) -> Sequence[int]:
        if m <= 1:
            return range(m)
        k = self._int(m)
        return [k, *(j for j in range(m) if j != k)]

    def pick(self, m: int) -> int:
        return 0 if m <= 1 else self._int(m)

    def order_edges(self, m: int) -> Sequence[int]:
        # a window's samples, edges first: the far edge, the near edge and the samples
        # between are drawn as three equally likely cases, so a long window's edges are
        # not drowned by its middle
        if m <= 3:
            return self.order(m)
        case = self._int(3)
        k = case if case < 2 else 2 + self._int(m - 2)
        return [k, *(j for j in range(m) if j != k)]


_GOAL, _ANY = 0, 1


class _Solver:
    """Depth-first construction of one trace on a fixed time grid (see the module docstring)."""

    def __init__(self, plan: _Plan, time: list[float], chooser: Any, eps: float, budget: int) -> None:
        self.plan = plan
        self.t = time
        self.n = len(time)
        self.chooser = chooser
        self.eps = eps
        self.budget = budget
        self.steps = 0
        self.regions: dict[tuple[str, int], Region] = {}
        self.rel: list[tuple[int, ast.Compare, str]] = []
        self.done: set[tuple[int, int, str]] = set()
        self.trail: list[tuple] = []
        self.columns: dict[str, list[float]] | None = None
        self._windows: dict[tuple, range] = {}

    # -------------------------------------------------------------- windows
    def window(self, node: ast.Node, i: int) -> range:
        """The samples j of ``node``'s window at sample i, as the reference semantics reads
        them (eqs. 9-17: t_i + a <= t_j <= t_i + b ahead, t_i - b <= t_j <= t_i - a behind;
        until looks at j >= i and since at j <= i)."""
        iv = node.interval
        lo, hi = (0.0, _INF) if iv is None else (float(iv.lo), float(iv.hi))
        key = (type(node), lo, hi, i)
        hit = self._windows.get(key)
        if hit is not None:
            return hit
        t, ti = self.t, self.t[i]
        if isinstance(node, (ast.Once, ast.Historically, ast.Since)):
            j0 = bisect.bisect_left(t, ti - hi)
            j1 = min(bisect.bisect_right(t, ti - lo), i + 1)
        else:
            j0 = bisect.bisect_left(t, ti + lo)
            j1 = bisect.bisect_right(t, ti + hi)
            if isinstance(node, ast.Until):
                j0 = max(j0, i)
        out = range(j0, max(j0, j1))
        self._windows[key] = out
        return out

    # -------------------------------------------------------------- the store
    def mark(self) -> int:
        return len(self.trail)

    def undo(self, mark: int) -> None:
        trail = self.trail
        while len(trail) > mark:
            entry = trail.pop()
            if entry[0] == 0:
                if entry[2] is None:
                    del self.regions[entry[1]]
                else:
                    self.regions[entry[1]] = entry[2]
            elif entry[0] == 1:
                self.rel.pop()
            else:
                self.done.discard(entry[1])

    def post_atom(self, node: ast.Compare, i: int, goal: str) -> bool:
        d_region = _d_region(node.op, goal, self.eps)
        if not d_region:
            return False
        atom = self.plan.atom(node)
        if not atom.signals:
            return _holds(_atom_value(node, {}), goal, self.eps)
        if atom.lin is not None:
            a, b = atom.lin
            if a == 0:
                return _contains(d_region, b)
            key = (atom.signals[0], i)
            old = self.regions.get(key)
            new = _intersect(_ALL if old is None else old, _solve_for(d_region, a, b))
            if not new:
                return False
            if new != old:
                self.trail.append((0, key, old))
                self.regions[key] = new
            return True
        self.rel.append((i, node, goal))  # several signals: solved when the values are drawn
        self.trail.append((1,))
        return True

    # -------------------------------------------------------------- the search
    def expand(self, node: ast.Node, i: int, g: str) -> Any:
        """True / False, ("all", items), or ("any" | "edge", [items, ...]) for ``node``
        meeting ``g`` at i ("edge": one of a window's samples, ordered edges first)."""
        kind = type(node)
        if kind is ast.Compare:
            return self.post_atom(node, i, g)
        if kind is ast.Not:
            return ("all", [(_GOAL, node.arg, i, _FLIP[g])])
        if kind is ast.BoolConst:
            return _holds(_INF if node.value else -_INF, g, self.eps)
        if kind in (ast.And, ast.Or):
            meet = g in _UP if kind is ast.And else g in _DOWN
            l, r = node.left, node.right
            # where one operand decides (or is the tie), the one with a bounded window first:
            # the first option is what Hypothesis starts from and shrinks toward, so
            # `not premise or F[a,b] q` is first met by its consequent, not vacuously
            if not meet and self.plan.has_window(r) and not self.plan.has_window(l):
                l, r = r, l
            if g == ZERO:
                # the tie on one side, the other side strictly away from it first (the tie is
                # then the operator's value alone, so a monitor that misreads that side's
                # windows gives another number), then merely not past it
                strict, other = (POS, NONNEG) if kind is ast.And else (NEG, NONPOS)
                return ("any", [[(_GOAL, l, i, ZERO), (_GOAL, r, i, strict)], [(_GOAL, l, i, strict), (_GOAL, r, i, ZERO)],
                                [(_GOAL, l, i, ZERO), (_GOAL, r, i, other)], [(_GOAL, l, i, other), (_GOAL, r, i, ZERO)]])
            if meet:
                return ("all", [(_GOAL, l, i, g), (_GOAL, r, i, g)])
            return ("any", [[(_GOAL, l, i, g)], [(_GOAL, r, i, g)]])
        if kind in (ast.Always, ast.Eventually, ast.Historically, ast.Once):
            window = self.window(node, i)
            is_min = kind in (ast.Always, ast.Historically)
            every = g in _UP if is_min else g in _DOWN
            arg = node.arg
            bounded = node.interval is not None and math.isfinite(node.interval.hi)
            if every:
                items: list = [(_GOAL, arg, j, g) for j in window]
                if not (window and bounded):
                    return ("all", items) if items else True
                loose = items + self._near_misses(arg, window, g)
                strict = _STRICT.get(g)
                if strict is None:
                    return ("all", loose)
                # a non-strict goal (ρ ≤ 0) held by every sample: also as strictly inside,
                # so the sample just outside can be the tie (an `==` atom's best) that a
                # window one sample too long would read
                return ("any", [loose, [(_GOAL, arg, j, strict) for j in window] + self._near_misses(arg, window, strict)])
            if not window:
                return False
            order = self._edge_first(window, backward=kind in (ast.Historically, ast.Once), bounded=bounded)
            if g == ZERO:
                other = NONNEG if is_min else NONPOS
                options = [[(_GOAL, arg, j, ZERO)] + [(_GOAL, arg, m, other) for m in window if m != j] for j in order]
            else:
                options = [[(_GOAL, arg, j, g)] for j in order]
            if bounded and len(window) > 1:
                # first, the far edge as the window's only witness (every other sample strictly
                # on the other side): the trace a window cut short by one sample misjudges;
                # the same edge without the others' constraint stays last, for the search to
                # fall back on
                strict = POS if is_min else NEG
                far = order[0]
                options = [options[0][:1] + [(_GOAL, arg, m, strict) for m in window if m != far], *options[1:], options[0]]
            return ("edge", options)
        if kind in (ast.Next, ast.Previous):
            j = i + 1 if kind is ast.Next else i - 1
            if 0 <= j < self.n:
                return ("all", [(_GOAL, node.arg, j, g)])
            return _holds(-_INF if node.strong else _INF, g, self.eps)
        if kind in (ast.Until, ast.Since):
            window = self.window(node, i)
            since = kind is ast.Since
            bounded = node.interval is not None and math.isfinite(node.interval.hi)

            def lefts(j: int) -> range:
                return range(j, i + 1) if since else range(i, j + 1)

            def one(j: int, gr: str, gl: str) -> list:
                return [(_GOAL, node.right, j, gr)] + [(_GOAL, node.left, m, gl) for m in lefts(j)]

            def none(j: int, gg: str) -> tuple:  # min(right_j, lefts) meets a "down" goal
                return (_ANY, [[(_GOAL, node.right, j, gg)]] + [[(_GOAL, node.left, m, gg)] for m in lefts(j)])

            if g in _UP:
                if not window:
                    return False
                return ("edge", [one(j, g, g) for j in self._edge_first(window, backward=since, bounded=bounded)])
            if g in _DOWN:
                return ("all", [none(j, g) for j in window]) if window else True
            if not window:
                return False
            return ("edge", [one(j, ZERO, NONNEG) + [none(m, NONPOS) for m in window if m != j]
                             for j in self._edge_first(window, backward=since, bounded=bounded)])
        raise _Unsupported(kind.__name__)

    def _edge_first(self, window: range, backward: bool, bounded: bool = True) -> list[int]:
        # a bounded window: its far edge, then its near edge, then the samples between
        # (where an off-by-one window is caught); an unbounded one from the sample itself
        # on, so a violation of a top-level always is found early in the trace, with room
        # after it for the near misses of the windows inside
        js = list(window)
        if not bounded:
            return js[::-1] if backward else js
        if len(js) <= 2:
            return js[::-1] if not backward else js
        far, near = (js[0], js[-1]) if backward else (js[-1], js[0])
        return [far, near, *js[1:-1]]

    def _near_misses(self, arg: ast.Node, window: range, g: str) -> list:
        # a bounded window that holds everywhere inside may be broken just outside it
        # (the sample after its far edge, the one before its near edge): optional, drawn
        out = []
        for j in (window[-1] + 1, window[0] - 1):
            if 0 <= j < self.n:
                out.append((_ANY, [[], [(_GOAL, arg, j, _PAST[g])]]))
        return out

    def run(self, agenda: Any) -> bool:
        while agenda is not None:
            item, agenda = agenda
            self.steps += 1
            if self.steps > self.budget:
                raise _OutOfBudget
            if item[0] == _ANY:
                options = item[1]
                res: Any = ("any", options)
            else:
                _, node, i, g = item
                key = (id(node), i, g)
                if key in self.done:
                    continue
                res = self.expand(node, i, g)
                if res is False:
                    return False
                self.done.add(key)
                self.trail.append((2, key))
                if res is True:
                    continue
            how, parts = res
            if how == "all":
                for p in reversed(parts):
                    agenda = (p, agenda)
                continue
            order = self.chooser.order_edges(len(parts)) if how == "edge" else self.chooser.order(len(parts))
            for k in order:
                mark = self.mark()
                branch = agenda
                for p in reversed(parts[k]):
                    branch = (p, branch)
                if self.run(branch):
                    return True
                self.undo(mark)
            return False
        return self.fill()

    # -------------------------------------------------------------- the values
    def fill(self) -> bool:
        plan, n = self.plan, self.n
        cols: dict[str, list[float]] = {s: [0.0] * n for s in plan.signals}
        rel_at: dict[int, list[tuple[ast.Compare, str]]] = {}
        for i, node, g in self.rel:
            rel_at.setdefault(i, []).append((node, g))
        for i in range(n):
            rels = rel_at.get(i, [])
            tied = sorted({s for node, _ in rels for s in plan.atom(node).signals})
            env: dict[str, float] = {}
            for s in [s for s in plan.signals if s not in tied] + tied:
                region = self.regions.get((s, i), _ALL)
                for node, g in rels:
                    sigs = plan.atom(node).signals
                    if s not in sigs or any(o != s and o not in env for o in sigs):
                        continue
                    try:
                        a1, b1 = _linear(node.left, s, env)
                        a2, b2 = _linear(node.right, s, env)
                    except _NonLinear:
                        continue  # checked below, once every value is drawn
                    if a1 - a2 != 0:
                        region = _intersect(region, _solve_for(_d_region(node.op, g, self.eps), a1 - a2, b1 - b2))
                if not region:
                    return False
                cands = plan.candidates(s, region, self.eps)
                if not cands:
                    return False
                env[s] = cands[self.chooser.pick(len(cands))]
                cols[s][i] = env[s]
            for node, g in rels:
                if not _holds(_atom_value(node, env), g, self.eps):
                    return False
        self.columns = cols
        return True


def _static_reason(node: ast.Node, g: str) -> str | None:
    """Why no trace at all can give ``node`` the robustness ``g`` at a sample, or None when
    that may be possible. Sound, not complete: each rule holds for every trace."""
    kind = type(node)
    if kind is ast.BoolConst:
        v = _INF if node.value else -_INF
        return None if _holds(v, g) else f"`{node}` has ρ = {v}"
    if kind is ast.Compare:
        if not _d_region(node.op, g, 0.0):
            what = "an equality's robustness is -|left - right| ≤ 0" if node.op == "==" else (
                "an inequality's robustness is |left - right| ≥ 0")
            return f"`{node}` never has {g} ({what})"
        return None
    if kind is ast.Not:
        return _static_reason(node.arg, _FLIP[g])
    if kind in (ast.And, ast.Or):
        meet = g in _UP if kind is ast.And else g in _DOWN
        l, r = node.left, node.right
        if g == ZERO:
            other = NONNEG if kind is ast.And else NONPOS
            a = _static_reason(l, ZERO) or _static_reason(r, other)
            b = _static_reason(l, other) or _static_reason(r, ZERO)
            return a if a and b else None
        if meet:
            return _static_reason(l, g) or _static_reason(r, g)
        a, b = _static_reason(l, g), _static_reason(r, g)
        return f"{a}, and {b}" if a and b else None
    if kind in (ast.Always, ast.Eventually, ast.Historically, ast.Once):
        iv = node.interval
        now = iv is None or iv.lo <= 0 <= iv.hi  # the window always holds the sample itself
        every = g in _UP if kind in (ast.Always, ast.Historically) else g in _DOWN
        if every and g != ZERO and not now:
            return None  # an empty window (near the end of a trace) decides it
        return _static_reason(node.arg, g)
    if kind in (ast.Next, ast.Previous):
        edge = -_INF if node.strong else _INF
        return None if _holds(edge, g) else _static_reason(node.arg, g)
    if kind in (ast.Until, ast.Since):
        return _static_reason(node.right, g) if g in _UP else None
    return None


_GOAL_WORDS = {POS: "ρ > 0 (satisfied)", NONPOS: "ρ ≤ 0 (violated)", ZERO: "ρ = 0 (on the boundary)"}


def _min_size(plan: _Plan, goal: str, eps: float) -> int:
    """The fewest samples a trace meeting ``goal`` needs, found by an exhaustive search of
    short traces on every step; raises NoTraceError when there is none."""
    key = (goal, eps)
    if key in plan.min_size:
        return plan.min_size[key]
    what = _GOAL_WORDS.get(goal, goal)
    if goal == ZERO and eps > 0:
        what = f"|ρ| ≤ {eps:g} (near the boundary)"
    reason = _static_reason(plan.kernel, goal) if eps == 0 or goal != ZERO else None
    if reason is not None:
        raise NoTraceError(
            f"no trace gives {plan.name!r} {what}: {reason}",
            hint="boundary_traces(spec) gives the traces where it holds with ρ = 0" if goal == POS else None,
        )
    searched = min(8, plan.max_size)
    out_of_budget = False
    for n in range(1, searched + 1):
        for dt in plan.steps:
            solver = _Solver(plan, [k * dt for k in range(n)], _FirstChoice(), eps, 20_000)
            try:
                if solver.run(((_GOAL, plan.kernel, 0, goal), None)):
                    plan.min_size[key] = n
                    return n
            except _OutOfBudget:
                out_of_budget = True
    if out_of_budget:
        plan.min_size[key] = 1  # undecided: let the drawn searches try longer traces
        return 1
    raise NoTraceError(
        f"no trace of 1 to {searched} samples (steps {', '.join(f'{s:g}' for s in plan.steps)}) gives "
        f"{plan.name!r} {what}",
        hint="the search over such traces is exhaustive; a longer trace may still exist",
        proven=False,
    )


def _grid(draw: Any, plan: _Plan, min_size: int) -> list[float]:
    dt = draw(st.sampled_from(plan.steps))
    reach = math.ceil(1.5 * plan.longest_window / dt) + 2  # long enough to outlast the windows
    hi = max(min_size, min(plan.max_size, max(6, reach)))
    n = draw(st.integers(min_size, hi))
    if n > 1 and draw(st.booleans()):  # irregular stamps, as a recorder gives
        gaps = draw(st.lists(st.sampled_from((dt, dt / 2, dt * 2, dt * 1.5)), min_size=n - 1, max_size=n - 1))
    else:
        gaps = [dt] * (n - 1)
    time = [0.0]
    for gap in gaps:
        time.append(time[-1] + gap)
    return time


class _ShownTrace(Trace):
    """A ``Trace`` whose repr is the code that builds it, so the example Hypothesis prints
    when a test fails can be read as it shrinks and pasted into a regression test."""

    __slots__ = ()

    def __repr__(self) -> str:
        def nums(values: Any) -> str:
            return "[" + ", ".join(repr(float(v)) for v in values) + "]"

        cols = ", ".join(f"{name!r}: {nums(self[name])}" for name in self.names)
        return f"Trace({nums(self.time)}, {{{cols}}})"


def _trace(plan: _Plan, time: list[float], cols: Mapping[str, Sequence[float]]) -> Trace:
    signals = {s: np.asarray(cols[s], dtype=np.float64) for s in plan.signals}
    return _ShownTrace(np.asarray(time, dtype=np.float64), signals)


_BUDGET = 50_000


def _constructed(plan: _Plan, goal: str, eps: float) -> st.SearchStrategy:
    @st.composite
    def spec_traces(draw: Any) -> Trace:
        return _construct(draw, plan, goal, eps)

    return spec_traces()


def _construct(draw: Any, plan: _Plan, goal: str, eps: float) -> Trace:
    if plan.fallback is None:
        try:
            min_size = _min_size(plan, goal, eps)
        except _Unsupported as exc:  # an operator the construction does not read
            plan.fallback = str(exc)
    if plan.fallback is not None:
        return _draw_filtered(draw, plan, goal, eps)
    # a violation (ρ ≤ 0) is drawn as strict (ρ < 0) half of the time: below the root every
    # goal is then strict, so a window's sample just outside it may be a tie (ρ = 0) that a
    # monitor reading one sample too many turns into another value; ρ ≤ 0 stays the fallback
    # (and the shrink target) for specs whose violations are all ties
    goals = (NEG, goal) if goal == NONPOS and draw(st.booleans()) else (goal,)
    for _ in range(3):
        time = _grid(draw, plan, min_size)
        for root in goals:
            solver = _Solver(plan, time, _DrawnChoice(draw), eps, _BUDGET)
            try:
                if solver.run(((_GOAL, plan.kernel, 0, root), None)):
                    assert solver.columns is not None
                    return _trace(plan, time, solver.columns)
            except _OutOfBudget:
                pass
            except _Unsupported as exc:
                plan.fallback = str(exc)
                return _draw_filtered(draw, plan, goal, eps)
    reject()  # no trace on three drawn grids (rare: the search above found one)
    raise AssertionError("unreachable")  # pragma: no cover


def _draw_filtered(draw: Any, plan: _Plan, goal: str, eps: float) -> Trace:
    """Spec-guided random traces kept when their sign is right, for specs with operators the
    construction does not read; ``hypothesis.target`` steers toward the sign asked for."""
    time = _grid(draw, plan, 1)
    cols = {s: [plan.pools[s][draw(st.integers(0, len(plan.pools[s]) - 1))] for _ in time] for s in plan.signals}
    trace = _trace(plan, time, cols)
    rho = float(plan.spec.robustness(trace))
    score = max(-1e6, min(1e6, rho if not math.isnan(rho) else 0.0))
    if goal == POS:
        aim, label = score, f"ρ of {plan.name} (toward > 0)"
    elif goal == NONPOS:
        aim, label = -score, f"-ρ of {plan.name} (toward ≤ 0)"
    else:
        aim, label = -abs(score), f"-|ρ| of {plan.name} (toward 0)"
    try:
        target(aim, label=label)
    except InvalidArgument:  # a test drawing twice from one strategy: the first draw steers
        pass
    if not _holds(rho, goal, eps):
        reject()
    return trace


def _strategy(spec: Any, goal: str, eps: float, signals: Any, max_size: int, steps: Sequence[float] | None,
              values: Sequence[float]) -> st.SearchStrategy:
    spec = _as_spec(spec)
    table = LAWBREAKER_SIGNALS if signals is None else SignalTable.coerce(signals)
    if max_size < 1:
        raise ValueError(f"max_size must be at least 1, got {max_size}")
    step_tuple = tuple(float(s) for s in (steps if steps is not None else _STEPS))
    if not step_tuple or any(not (math.isfinite(s) and s > 0) for s in step_tuple):
        raise ValueError(f"steps must be positive, finite numbers, got {steps!r}")
    vals = tuple(float(v) for v in values)
    if any(not math.isfinite(v) for v in vals):
        raise ValueError(f"values must be finite numbers, got {values!r}")

    def build() -> st.SearchStrategy:
        return _constructed(_plan(spec, table, vals, step_tuple, max_size), goal, eps)

    return st.deferred(build)


def satisfying_traces(
    spec: Any,
    *,
    signals: Any = None,
    max_size: int = 24,
    steps: Sequence[float] | None = None,
    values: Sequence[float] = (),
) -> st.SearchStrategy:
    """Traces over ``spec.signals`` on which ``spec`` is satisfied: ρ > 0 at the first sample.

    ``spec``: a ``Spec`` (or a formula text / ast node, compiled). ``signals``: the table
    giving each signal's kind, unit and default (default ``LAWBREAKER_SIGNALS``; names it
    does not know are plain numbers). ``max_size``: the most samples; ``steps``: the time
    steps to draw from; ``values``: extra values to try for every signal. Raises
    ``NoTraceError`` on the first draw when no trace can satisfy the spec.
    """
    return _strategy(spec, POS, 0.0, signals, max_size, steps, values)


def violating_traces(
    spec: Any,
    *,
    signals: Any = None,
    max_size: int = 24,
    steps: Sequence[float] | None = None,
    values: Sequence[float] = (),
) -> st.SearchStrategy:
    """Traces over ``spec.signals`` on which ``spec`` is violated: ρ ≤ 0 at the first sample
    (a tie, ρ = 0, counts as a violation, as ``first_below(trace, 0.0)`` counts it).
    Arguments as ``satisfying_traces``."""
    return _strategy(spec, NONPOS, 0.0, signals, max_size, steps, values)


def boundary_traces(
    spec: Any,
    *,
    epsilon: float = 0.0,
    signals: Any = None,
    max_size: int = 24,
    steps: Sequence[float] | None = None,
    values: Sequence[float] = (),
) -> st.SearchStrategy:
    """Traces on which ``spec`` is on its boundary: |ρ| ≤ ``epsilon`` at the first sample
    (exactly 0 by default: some atom sits on its threshold and decides the value). Built as
    the conjunction rules of eq. 6 allow: a minimum is 0 when one operand is 0 and the
    others ≥ 0. Arguments as ``satisfying_traces``."""
    eps = float(epsilon)
    if not (eps >= 0 and math.isfinite(eps)):
        raise ValueError(f"epsilon must be a finite number >= 0, got {epsilon!r}")
    return _strategy(spec, ZERO, eps, signals, max_size, steps, values)
