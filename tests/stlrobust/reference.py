"""A literal, plain-Python evaluator of the equations of docs/semantics.md (the test oracle).

Nothing clever: every temporal operator scans its window sample by sample, exactly as the
equation is written, and the value of the prefix π^k is recomputed from scratch for each k.
``value(...)`` returns a pair (lo, hi): in truncated mode lo == hi (eq. 18); in interval
mode it is the robust satisfaction interval of eqs. 19-20. ``rtamt=True`` applies rtamt
0.4.10's departures (§6: eqs. 8r, 13r, 17r) instead of eqs. 8, 8a, 13, 17.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from stlrobust import ast

INF = math.inf


def _c_call(fn, *args: float) -> float:
    """C's sqrt / exp / log / pow with their IEEE results where Python's math raises
    (eq. 2a): a domain error is NaN, a pole -inf (log 0) or ±inf (pow(±0, y < 0)), an
    overflow ±inf."""
    try:
        return fn(*args)
    except OverflowError:
        if fn is math.pow:
            x, y = args
            odd = float(y).is_integer() and int(y) % 2 == 1
            return -INF if x < 0 and odd else INF
        return INF
    except ValueError:
        if fn is math.log and args[0] == 0:
            return -INF
        if fn is math.pow and args[0] == 0:
            x, y = args
            odd = float(y).is_integer() and int(y) % 2 == 1
            return math.copysign(INF, x) if odd else INF
        return math.nan


def _term(t: ast.Node, signals: dict[str, np.ndarray], i: int) -> np.float64:
    if isinstance(t, ast.Const):
        return np.float64(t.value)
    if isinstance(t, ast.Signal):
        return np.float64(signals[t.name][i])
    if isinstance(t, ast.Neg):
        return -_term(t.arg, signals, i)
    if isinstance(t, ast.Abs):
        return abs(_term(t.arg, signals, i))
    if isinstance(t, (ast.Sqrt, ast.Exp, ast.Log)):  # eq. 2a
        fn = {ast.Sqrt: math.sqrt, ast.Exp: math.exp, ast.Log: math.log}[type(t)]
        return np.float64(_c_call(fn, float(_term(t.arg, signals, i))))
    if isinstance(t, ast.Pow):  # eq. 2a
        return np.float64(_c_call(math.pow, float(_term(t.base, signals, i)), float(_term(t.exponent, signals, i))))
    assert isinstance(t, ast.Arith)
    x, y = _term(t.left, signals, i), _term(t.right, signals, i)
    with np.errstate(all="ignore"):  # IEEE arithmetic, eq. 2
        return {"+": x + y, "-": x - y, "*": x * y, "/": x / y}[t.op]


def _atom(node: ast.Compare, signals: dict[str, np.ndarray], i: int) -> float:
    with np.errstate(all="ignore"):
        d = float(_term(node.left, signals, i) - _term(node.right, signals, i))
    if math.isnan(d):  # eq. 4
        return 0.0
    return {"<": -d, "<=": -d, ">": d, ">=": d, "==": -abs(d), "!=": abs(d)}[node.op]


def _bounds(interval: ast.Interval | None) -> tuple[float, float]:
    return (0.0, INF) if interval is None else (float(interval.lo), float(interval.hi))


def value(
    formula: ast.Node,
    time: np.ndarray,
    signals: dict[str, np.ndarray],
    k: int,
    mode: str = "truncated",
    i0: int = 0,
    rtamt: bool = False,
):
    """(lo, hi) of ρ(formula, π^k, t_i0), π^k = samples 0..k."""
    t = [float(x) for x in time[: k + 1]]
    interval = mode == "interval"

    @lru_cache(maxsize=None)
    def rho(node: ast.Node, i: int) -> tuple[float, float]:
        if isinstance(node, ast.BoolConst):  # eq. 1
            v = INF if node.value else -INF
            return v, v
        if isinstance(node, ast.Compare):  # eqs. 2-4
            v = _atom(node, signals, i)
            return v, v
        if isinstance(node, ast.Not):  # eq. 5
            lo, hi = rho(node.arg, i)
            return -hi, -lo
        if isinstance(node, (ast.And, ast.Or)):  # eq. 6
            l1, h1 = rho(node.left, i)
            l2, h2 = rho(node.right, i)
            f = min if isinstance(node, ast.And) else max
            return f(l1, l2), f(h1, h2)
        if isinstance(node, ast.Implies):  # eq. 7
            return rho(ast.Or(ast.Not(node.left), node.right), i)
        if rtamt and isinstance(node, (ast.Iff, ast.Xor)):  # eq. 8r (truncated mode)
            d = rho(node.left, i)[0] - rho(node.right, i)[0]
            v = 0.0 if math.isnan(d) else (-abs(d) if isinstance(node, ast.Iff) else abs(d))
            return v, v
        if isinstance(node, ast.Iff):  # eq. 8
            a, b = node.left, node.right
            return rho(ast.And(ast.Or(ast.Not(a), b), ast.Or(a, ast.Not(b))), i)
        if isinstance(node, ast.Xor):  # eq. 8a
            a, b = node.left, node.right
            return rho(ast.Or(ast.And(a, ast.Not(b)), ast.And(ast.Not(a), b)), i)
        if isinstance(node, ast.Unless):  # eq. 13b
            a, b = _bounds(node.interval)
            l1, h1 = rho(ast.Always(node.left, ast.Interval(0.0, b)), i)
            l2, h2 = rho(ast.Until(node.left, node.right, node.interval), i)
            return max(l1, l2), max(h1, h2)
        if isinstance(node, (ast.Rise, ast.Fall)):  # eq. 16a
            now = rho(node.arg, i)
            before = rho(node.arg, i - 1) if i >= 1 else (-INF, -INF)
            if isinstance(node, ast.Rise):  # min(-ρ(φ, i-1), ρ(φ, i)), ρ(φ, -1) = -inf
                return min(-before[1], now[0]), min(-before[0], now[1])
            before = rho(node.arg, i - 1) if i >= 1 else (INF, INF)  # ρ(φ, -1) = +inf
            return min(before[0], -now[1]), min(before[1], -now[0])
        if isinstance(node, (ast.Eventually, ast.Always)):  # eqs. 9-11, 20
            a, b = _bounds(node.interval)
            window = [j for j in range(k + 1) if t[i] + a <= t[j] <= t[i] + b]
            vals = [rho(node.arg, j) for j in window]
            is_open = interval and t[i] + b > t[k]
            if isinstance(node, ast.Eventually):
                lo = max([v[0] for v in vals], default=-INF)
                hi = INF if is_open else max([v[1] for v in vals], default=-INF)
            else:
                lo = -INF if is_open else min([v[0] for v in vals], default=INF)
                hi = min([v[1] for v in vals], default=INF)
            return lo, hi
        if isinstance(node, ast.Next):  # eq. 12
            if i + 1 <= k:
                return rho(node.arg, i + 1)
            if interval:
                return -INF, INF
            v = -INF if node.strong else INF
            return v, v
        if isinstance(node, ast.Until):  # eq. 13
            a, b = _bounds(node.interval)
            out = []
            for plane in (0, 1):
                best = -INF
                for j in range(i, k + 1):
                    if t[i] + a <= t[j] <= t[i] + b:
                        # eq. 13 over [t, t1]; rtamt's eq. 13r over [t, t1)
                        left = min((rho(node.left, m)[plane] for m in range(i, j + (0 if rtamt else 1))), default=INF)
                        best = max(best, min(rho(node.right, j)[plane], left))
                if plane == 1 and interval and t[i] + b > t[k]:
                    # a later sample in the window may satisfy the right operand
                    best = max(best, min(rho(node.left, m)[1] for m in range(i, k + 1)))
                out.append(best)
            return out[0], out[1]
        if isinstance(node, (ast.Once, ast.Historically)):  # eqs. 14-15
            a, b = _bounds(node.interval)
            vals = [rho(node.arg, j) for j in range(i + 1) if t[i] - b <= t[j] <= t[i] - a]
            if isinstance(node, ast.Once):
                return max([v[0] for v in vals], default=-INF), max([v[1] for v in vals], default=-INF)
            return min([v[0] for v in vals], default=INF), min([v[1] for v in vals], default=INF)
        if isinstance(node, ast.Previous):  # eq. 16
            if i >= 1:
                return rho(node.arg, i - 1)
            v = -INF if node.strong else INF
            return v, v
        if isinstance(node, ast.Since):  # eq. 17
            a, b = _bounds(node.interval)
            out = []
            for plane in (0, 1):
                best = -INF
                for j in range(i + 1):
                    if t[i] - b <= t[j] <= t[i] - a:
                        # eq. 17 over [t1, t]; rtamt's eq. 17r over (t1, t]
                        left = min((rho(node.left, m)[plane] for m in range(j + (1 if rtamt else 0), i + 1)), default=INF)
                        best = max(best, min(rho(node.right, j)[plane], left))
                out.append(best)
            return out[0], out[1]
        raise TypeError(f"no semantics for {type(node).__name__}")

    return rho(formula, i0)


def signal_at(formula: ast.Node, time: np.ndarray, signals: dict[str, np.ndarray], rtamt: bool = False) -> np.ndarray:
    """ρ(formula, w, t_i) for every sample i of the whole trace (offline, truncated)."""
    n = len(time)
    return np.array([value(formula, time, signals, n - 1, "truncated", i, rtamt)[0] for i in range(n)])


def prefix_values(
    formula: ast.Node, time: np.ndarray, signals: dict[str, np.ndarray], mode: str = "truncated", rtamt: bool = False
):
    """ρ(formula, π^k) for every k, recomputed from scratch per prefix; (n,) or (n, 2)."""
    rows = [value(formula, time, signals, k, mode, 0, rtamt) for k in range(len(time))]
    arr = np.array(rows, dtype=float)
    return arr[:, 0] if mode == "truncated" else arr
