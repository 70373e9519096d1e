"""The ``lawbreaker`` semantics (``semantics="lawbreaker"``): LawBreaker's numbers, exactly.

LawBreaker evaluates its laws offline with rtamt 0.2.8's dense-time monitor
(``STLDenseTimeSpecification``, STANDARD semantics) and reports the robustness at the
first time stamp (``rob[0][1]``; docs/records.md §7). This module evaluates
a formula the same way, so a LawBreaker user gets the numbers LawBreaker gives:

* signals are piecewise constant: a signal is a list of points ``(t_k, v_k)`` meaning
  ``v_k`` on ``[t_k, t_{k+1})``; the last point closes the domain and carries its own
  value (no interpolation);
* ``<``/``<=`` give ``c - x``, ``>``/``>=`` give ``x - c``, ``==`` gives ``-|x - c|``,
  ``!=`` gives ``|x - c|``; ``and``/``or`` are min/max and ``->`` is ``max(-a, b)``, all
  over the common domain of the operands;
* unbounded ``always``/``eventually`` run a min/max backwards over every point, the last
  one included;
* bounded ``eventually[a,b]`` / ``always[a,b]`` take the max/min over the window of the
  pieces ``[t_k, t_{k+1})`` for k < n: **the last point is not seen**, and the output
  domain ends at ``t_n - a`` (in rtamt 0.2.8 ``F[0,2](y > 0.5)`` with y = 0,0,0,0,0,1 is -0.5);
* ``until`` follows the same construction; ``next`` and the past-time operators are not
  implemented by rtamt 0.2.8's dense-time monitor and are refused here too.

The differential test ``tests/stlrobust/test_lawbreaker_profile.py`` checks this module
against rtamt 0.2.8 itself (golden values made by
``tests/stlrobust/fixtures/make_rtamt028_golden.py``).

Not reproduced: rtamt 0.2.8 shares one arithmetic monitor between equal sub-terms and
keeps its inputs from one evaluation to the next, so a term such as ``x + 1`` written twice
in one formula is evaluated on doubled input there; no shipped law does that.

Prefix evaluation (``prefix_robustness``, ``first_below``) gives the robustness of every
prefix ``trace[:k+1]`` as if LawBreaker had evaluated the record cut there; its violation
moment is the first prefix at or below 0. A prefix has a value exactly when rtamt 0.2.8
gives one: a one-sample prefix usually does (rtamt 0.2.8's dense-time ``evaluate`` answers
for one-point signals; the law goldens' first prefix is such a value), but where its result
is empty, e.g. ``a until[1,2] b`` on one sample, LawBreaker's ``rob[0][1]`` fails and has no
answer: that prefix's value is NaN and ``first_below`` passes over it, instead of answering
where LawBreaker cannot. For law files (a conjunction of ``G ψ`` with
bounded ψ) each prefix costs the length of ψ's windows, not of the prefix (``_Windowed``;
checked against whole-prefix evaluation on generated formulas); other formulas are
evaluated prefix by prefix (quadratic).
"""

from __future__ import annotations

import bisect
import math
from collections import deque
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ... import ast
from ...check import collect_signals
from ...errors import StlEvaluationError, TraceError
from ...prefix import _delta

if TYPE_CHECKING:  # pragma: no cover
    from ...spec import Spec
    from ...trace import Trace

__all__ = ["robustness", "robustness_signal", "prefix_robustness", "first_below", "evaluate"]

Points = list  # list[list[float]]: [[t, v], ...]


# ------------------------------------------------------------------ pointwise combination
def _combine(a: Points, b: Points, fn: Callable[[float, float], float]) -> Points:
    """``fn(a, b)`` over the common domain of two piecewise-constant signals.

    Mirrors rtamt 0.2.8 ``operation/stl/dense_time/offline/intersection.py`` followed by the
    ``out.append(last)`` of its binary operations: one output point where the combined
    value changes, and a closing point at the end of the common domain whose value combines
    the operands' values there.
    """
    na, nb = len(a), len(b)
    if na == 0 or nb == 0:
        return []
    if na == 1 and nb == 1:
        return [[a[0][0], fn(a[0][1], b[0][1])]] if a[0][0] == b[0][0] else []
    if na == 1 or nb == 1:
        single, many, single_first = (a[0], b, True) if na == 1 else (b[0], a, False)
        t = single[0]
        out = []
        for i, (ti, vi) in enumerate(many):
            inside = t == ti if i == len(many) - 1 else ti <= t < many[i + 1][0]
            if inside:
                out.append([t, fn(single[1], vi) if single_first else fn(vi, single[1])])
        return out
    out: Points = []
    last: list[float] | None = None
    prev = math.nan
    ia = ib = 0
    while ia < na - 1 and ib < nb - 1:
        a_start, a_val = a[ia]
        a_end, a_next = a[ia + 1]
        b_start, b_val = b[ib]
        b_end, b_next = b[ib + 1]
        if a_end < b_end:
            end_val = fn(a_next, b_val)
            ia += 1
        elif a_end > b_end:
            end_val = fn(a_val, b_next)
            ib += 1
        else:
            end_val = fn(a_next, b_next)
            ia += 1
            ib += 1
        lo = a_start if a_start > b_start else b_start
        hi = a_end if a_end < b_end else b_end
        if lo < hi:
            val = fn(a_val, b_val)
            if val != prev:
                out.append([lo, val])
            prev = val
            last = [hi, end_val]
    if last is not None:
        out.append(last)
    return out


def _compress_predicate(points: Points, score: Callable[[float], float]) -> Points:
    # rtamt 0.2.8 PredicateOperation: a point where the score changes, plus the last one
    out: Points = []
    prev = math.nan
    n = len(points)
    for i, (t, d) in enumerate(points):
        v = score(d)
        if v != prev or i == n - 1:
            out.append([t, v])
        prev = v
    return out


def _unbounded(points: Points, pick: Callable[[float, float], float], start: float) -> Points:
    # rtamt 0.2.8 AlwaysOperation / EventuallyOperation: a running min / max from the end
    out: deque = deque()
    acc = start
    nxt = math.nan
    n = len(points)
    for i in range(n - 1, -1, -1):
        t, v = points[i]
        acc = pick(v, acc)
        if acc == nxt and i < n - 2:
            out.popleft()
        out.appendleft([t, acc])
        nxt = acc
    return list(out)


def _bounded(points: Points, lo: float, hi: float, better: Callable[[float, float], bool]) -> Points:
    """``eventually[lo,hi]`` (``better`` is >) or ``always[lo,hi]`` (``better`` is <).

    The piece k (value v_k on [t_k, t_{k+1})) is seen from the times
    ``[t_k - hi, t_{k+1} - lo)``; the output is the upper (lower) envelope of these pieces,
    built from the last piece backwards as rtamt 0.2.8's ``EventuallyBoundedOperation`` /
    ``AlwaysBoundedOperation`` do, and clipped to t >= 0. The closing point of the input
    starts no piece: it is not seen.
    """
    env: deque = deque()  # (start, end, value), ordered by start
    for i in range(len(points) - 1, -1, -1):
        if i > 0:
            piece = (points[i - 1][0] - hi, points[i][0] - lo, points[i - 1][1])
        else:
            piece = (points[0][0] - hi, points[0][0] - lo, points[0][1])
        if not env:
            env.appendleft(piece)
            continue
        head = env[0]
        while better(piece[2], head[2]) and piece[1] > head[1]:
            env.popleft()
            head = env[0]
        if not (head[0] <= piece[1] and piece[0] <= head[1]):
            env.appendleft(piece)
        elif not better(piece[2], head[2]):
            env.appendleft((piece[0], head[0], piece[2]))
        else:
            env.popleft()
            if head[1] > piece[1]:
                env.appendleft((piece[1], head[1], head[2]))
            env.appendleft(piece)
    out: Points = []
    last = len(env) - 1
    for k, (start, end, value) in enumerate(env):
        if start <= 0 < end:
            out.append([0, value])
        elif start > 0:
            out.append([start, value])
        if k == last:
            out.append([end, value])
    return out


def _until(left: Points, right: Points) -> Points:
    # rtamt 0.2.8 UntilOperation: pair the operands, then a backward recursion
    paired = _combine(left, right, lambda x, y: (x, y))  # type: ignore[arg-type, return-value]
    out: deque = deque()
    nxt = -math.inf
    n = len(paired)
    for i in range(n - 1, -1, -1):
        t, (l, r) = paired[i]
        res = max(min(l, r), min(l, nxt))
        if res == nxt and i < n - 2:
            out.popleft()
        out.appendleft([t, res])
        nxt = res
    return list(out)


def _gt(x: float, y: float) -> bool:
    return x > y


def _lt(x: float, y: float) -> bool:
    return x < y


_ARITH: dict[str, Callable[[float, float], float]] = {
    "+": lambda x, y: x + y,
    "-": lambda x, y: x - y,
    "*": lambda x, y: x * y,
    "/": lambda x, y: float(x) / float(y),
}
_SCORE: dict[str, Callable[[float], float]] = {
    "<": lambda d: -d,
    "<=": lambda d: -d,
    ">": lambda d: d,
    ">=": lambda d: d,
    "==": lambda d: -abs(d),
    "!=": lambda d: abs(d),
}


def _implies(x: float, y: float) -> float:
    return max(-x, y)


def _iff(x: float, y: float) -> float:
    return -abs(x - y)


# ----------------------------------------------------------------------------- evaluation
class _Evaluator:
    def __init__(self, signals: dict[str, Points]) -> None:
        self.signals = signals

    def term(self, node: ast.Node) -> Points:
        if isinstance(node, ast.Signal):
            return self.signals[node.name]
        if isinstance(node, ast.Const):
            # rtamt 0.2.8 ConstantOperation: the value over [0, inf]
            return [[0, float(node.value)], [math.inf, float(node.value)]]
        if isinstance(node, ast.Arith):
            return _combine(self.term(node.left), self.term(node.right), _ARITH[node.op])
        if isinstance(node, ast.Abs):
            return [[t, abs(v)] for t, v in self.term(node.arg)]
        if isinstance(node, ast.Neg):
            return [[t, -v] for t, v in self.term(node.arg)]
        raise StlEvaluationError(
            f"the lawbreaker semantics cannot evaluate {type(node).__name__.lower()}(...): rtamt 0.2.8's dense-time "
            "monitor (LawBreaker's) is not known to have it",
            hint="evaluate this formula with semantics='textbook' or 'rtamt'",
        )

    def formula(self, node: ast.Node) -> Points:
        if isinstance(node, ast.Compare):
            diff = _combine(self.term(node.left), self.term(node.right), _ARITH["-"])
            return _compress_predicate(diff, _SCORE[node.op])
        if isinstance(node, ast.BoolConst):
            v = math.inf if node.value else -math.inf
            return [[0, v], [math.inf, v]]
        if isinstance(node, ast.Not):
            return [[t, -v] for t, v in self.formula(node.arg)]
        if isinstance(node, ast.And):
            return _combine(self.formula(node.left), self.formula(node.right), min)
        if isinstance(node, ast.Or):
            return _combine(self.formula(node.left), self.formula(node.right), max)
        if isinstance(node, ast.Implies):
            return _combine(self.formula(node.left), self.formula(node.right), _implies)
        if isinstance(node, ast.Iff):
            return _combine(self.formula(node.left), self.formula(node.right), _iff)
        if isinstance(node, (ast.Always, ast.Eventually)):
            sub = self.formula(node.arg)
            always = isinstance(node, ast.Always)
            iv = node.interval
            if iv is None or (iv.lo == 0 and math.isinf(iv.hi)):
                return _unbounded(sub, min if always else max, math.inf if always else -math.inf)
            if math.isinf(iv.hi):
                raise StlEvaluationError(
                    f"{'always' if always else 'eventually'}[{iv.lo}, inf) is not supported by rtamt 0.2.8's dense-time monitor"
                )
            return _bounded(sub, float(iv.lo), float(iv.hi), _lt if always else _gt)
        if isinstance(node, ast.Until):
            left, right = self.formula(node.left), self.formula(node.right)
            iv = node.interval
            if iv is None or (iv.lo == 0 and math.isinf(iv.hi)):
                # rtamt 0.2.8's dense-time monitor builder never visits the right operand
                # of an unbounded until, so LawBreaker's monitor fails on it (KeyError)
                raise StlEvaluationError(
                    "the lawbreaker semantics cannot evaluate an unbounded until: rtamt 0.2.8's "
                    "dense-time monitor (LawBreaker's) fails on it",
                    hint="give the until a bounded interval, or use the default semantics",
                )
            # rtamt 0.2.8 UntilBoundedOperation: F[a,b] right, and the unbounded until
            # (held for [0,a] when a > 0)
            until = _until(left, right)
            ev = _bounded(right, float(iv.lo), float(iv.hi), _gt)
            if iv.lo > 0:
                until = _bounded(until, 0.0, float(iv.lo), _lt)
            return _combine(ev, until, min)
        kind = type(node).__name__
        raise StlEvaluationError(
            f"the lawbreaker semantics cannot evaluate {kind}: rtamt 0.2.8's dense-time monitor "
            "(LawBreaker's) does not implement it",
            hint="evaluate this formula with the default semantics",
        )


def _formula_of(spec: Any) -> ast.Node:
    node = getattr(spec, "formula", spec)
    if not isinstance(node, ast.Node):
        raise StlEvaluationError(f"expected a Spec or a formula, got {type(spec).__name__}")
    return node


def _points(trace: "Trace", names: frozenset[str], k: int | None = None) -> dict[str, Points]:
    trace.require(names)
    time = trace.time if k is None else trace.time[:k]
    t = time.tolist()
    out = {}
    for name in names:
        values = trace[name] if k is None else trace[name][:k]
        out[name] = [list(p) for p in zip(t, values.tolist())]
    return out


def evaluate(spec: "Spec | ast.Node", trace: "Trace") -> list[tuple[float, float]]:
    """The robustness signal as rtamt 0.2.8 returns it: ``[(t, rho), ...]`` change points."""
    node = _formula_of(spec)
    result = _Evaluator(_points(trace, collect_signals(node))).formula(node)
    return [(float(t), float(v)) for t, v in result]


def robustness(spec: "Spec | ast.Node", trace: "Trace", **kwargs: Any) -> float:
    """ρ at the first time stamp, as LawBreaker reports it (``rob[0][1]`` of rtamt 0.2.8)."""
    _no_options(kwargs)
    node = _formula_of(spec)
    return _first(_Evaluator(_points(trace, collect_signals(node))).formula(node))


def _first(result: Points) -> float:
    if not result:
        raise TraceError(
            "the formula's robustness is empty on this trace (its time windows reach past the end)",
            hint="rtamt 0.2.8 fails here too (rob[0] of an empty list)",
        )
    return float(result[0][1])


def robustness_signal(spec: "Spec | ast.Node", trace: "Trace", **kwargs: Any) -> np.ndarray:
    """ρ at every sample time of ``trace``: the piecewise-constant result sampled there
    (NaN where the result's domain has ended, e.g. after ``eventually[a,b]`` with a > 0)."""
    _no_options(kwargs)
    pts = evaluate(spec, trace)
    out = np.full(len(trace), np.nan)
    if not pts:
        return out
    times = np.array([p[0] for p in pts])
    values = np.array([p[1] for p in pts])
    idx = np.searchsorted(times, trace.time, side="right") - 1
    ok = (idx >= 0) & (trace.time <= times[-1])
    out[ok] = values[idx[ok]]
    return out


def _prefixes(spec: "Spec | ast.Node", trace: "Trace", kwargs: dict[str, Any]):
    """Yield ρ(trace[:k]) for k = 1 .. n, one prefix at a time."""
    mode = kwargs.pop("mode", "truncated")
    if mode != "truncated":
        raise StlEvaluationError(f"the lawbreaker semantics has no {mode!r} prefix mode", hint="use mode='truncated'")
    _no_options(kwargs)
    node = _formula_of(spec)
    full = _points(trace, collect_signals(node))
    windowed = _Windowed.build(node, full, trace.time.tolist())
    for k in range(1, len(trace) + 1):
        if windowed is not None and windowed.applies(k):
            yield windowed.value(k)
        else:
            result = _Evaluator({n: p[:k] for n, p in full.items()}).formula(node)
            # an empty result: LawBreaker's rob[0][1] fails, so this prefix has no answer
            yield float(result[0][1]) if result else math.nan


def _horizon(node: ast.Node) -> tuple[float, float]:
    """(future, past) reach of a formula: how far after / before t its value at t reads.

    ``inf`` for unbounded temporal operators and until (rtamt 0.2.8's bounded until contains
    an unbounded one)."""
    if isinstance(node, (ast.Always, ast.Eventually)):
        iv = node.interval
        if iv is None or math.isinf(iv.hi):
            return math.inf, math.inf
        f, p = _horizon(node.arg)
        return f + max(iv.hi, 0.0), p + max(-iv.lo, 0.0)
    if isinstance(node, (ast.Until, ast.Next, ast.Previous, ast.Once, ast.Historically, ast.Since)):
        return math.inf, math.inf
    reach = [_horizon(c) for c in ast.children(node) if not isinstance(c, ast.TERM_NODES)]
    return (max(r[0] for r in reach), max(r[1] for r in reach)) if reach else (0.0, 0.0)


def _conjuncts(node: ast.Node) -> list[ast.Node]:
    if isinstance(node, ast.And):
        return _conjuncts(node.left) + _conjuncts(node.right)
    return [node]


class _Windowed:
    """Prefix robustness of ``G ψ1 and G ψ2 and ...`` (LawBreaker's law files) in
    O(window) per prefix instead of O(k).

    For a prefix ending at t_last, ψ's value at any t with t + H < t_last (H its future
    reach) is what it is on the whole trace: the pieces its windows read are the same. So
    ρ(G ψ, prefix) = min( min of ψ(full trace) over pieces starting before T = t_last - H,
    min of ψ(prefix) over pieces starting at or after T ), and the second part needs only
    the samples from T minus ψ's past reach on (plus one). Used once the prefix is long enough for
    every sub-result to start at time 0 (shorter prefixes are evaluated whole); the
    property test checks it against whole-prefix evaluation.
    """

    def __init__(self, laws: list[tuple[ast.Node, float, float, list[float], list[float]]], time: list[float],
                 full: dict[str, Points]) -> None:
        self.laws = laws
        self.time = time
        self.full = full
        self.start_k = len(time) + 1
        need = max(f + p for _, f, p, _, _ in laws)
        for k in range(1, len(time) + 1):
            if time[k - 1] - time[0] > need + 1e-9 and k >= 3:
                self.start_k = k
                break

    @classmethod
    def build(cls, node: ast.Node, full: dict[str, Points], time: list[float]) -> "_Windowed | None":
        if time[0] != 0.0:
            # rtamt clips bounded operators' results at t = 0, not at the first stamp, so
            # the laws' results start at different times unless the trace starts at 0
            return None
        laws = []
        for leaf in _conjuncts(node):
            if not (isinstance(leaf, ast.Always) and leaf.interval is None):
                return None
            future, past = _horizon(leaf.arg)
            if math.isinf(future) or math.isinf(past):
                return None
            try:
                result = _Evaluator(full).formula(leaf.arg)
            except StlEvaluationError:
                return None
            starts = [t for t, _ in result]
            running, acc = [], math.inf
            for _, v in result:
                acc = min(acc, v)
                running.append(acc)
            laws.append((leaf.arg, future, past, starts, running))
        return cls(laws, time, full) if laws else None

    def applies(self, k: int) -> bool:
        return k >= self.start_k

    def value(self, k: int) -> float:
        t_last = self.time[k - 1]
        rho = math.inf
        for psi, future, past, starts, running in self.laws:
            cut = t_last - future
            j = bisect.bisect_left(starts, cut)  # full-trace pieces starting before the cut
            head = running[j - 1] if j > 0 else math.inf
            # from the last sample at or before cut - past, and one more: the closing value
            # of a bounded operator's result is that of its input's last piece, which
            # starts one sample before the end
            s = max(0, bisect.bisect_right(self.time, cut - past) - 2)
            window = _Evaluator({n: p[s:k] for n, p in self.full.items()}).formula(psi)
            tail = min((v for t, v in window if t >= cut), default=math.inf)
            rho = min(rho, head, tail)
        return rho


def prefix_robustness(spec: "Spec | ast.Node", trace: "Trace", **kwargs: Any) -> np.ndarray:
    """ρ of every prefix ``trace[:k+1]`` under this profile, k = 0 .. n-1: what LawBreaker
    would report for the record cut there (linear for law files, see the module docstring);
    NaN where rtamt 0.2.8's result is empty and LawBreaker has no answer."""
    return np.fromiter(_prefixes(spec, trace, kwargs), dtype=np.float64, count=len(trace))


def first_below(spec: "Spec | ast.Node", trace: "Trace", delta: Any = 0.0, **kwargs: Any) -> Any:
    """The smallest prefix index k with ρ(trace[:k+1]) <= δ, or ``None``; a sequence of
    deltas gives a list of answers. A prefix without an answer (NaN) is never below δ. The
    scan stops once every δ is answered."""
    many = isinstance(delta, (Sequence, np.ndarray))
    deltas = [_delta(d) for d in delta] if many else [_delta(delta)]
    found: list[int | None] = [None] * len(deltas)
    for k, rho in enumerate(_prefixes(spec, trace, kwargs)):
        for j, d in enumerate(deltas):
            if found[j] is None and rho <= d:
                found[j] = k
        if all(f is not None for f in found):
            break
    return found if many else found[0]


def _no_options(kwargs: dict[str, Any]) -> None:
    if kwargs:
        raise StlEvaluationError(
            f"the lawbreaker semantics takes no option(s) {', '.join(sorted(kwargs))}",
            hint="it reproduces rtamt 0.2.8 exactly; options belong to the default engine",
        )
