"""A literal, plain-Python evaluator of the equations of docs/semantics.md (the test oracle).

Nothing clever: every temporal operator scans its window sample by sample, exactly as the
equation is written, and the value of the prefix π^k is recomputed from scratch for each k.
``value(...)`` returns a pair (lo, hi): in truncated mode lo == hi (eq. 18); in interval
mode it is the robust satisfaction interval of eqs. 19-20.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from stlrobust import ast

INF = math.inf


def _term(t: ast.Node, signals: dict[str, np.ndarray], i: int) -> np.float64:
    if isinstance(t, ast.Const):
        return np.float64(t.value)
    if isinstance(t, ast.Signal):
        return np.float64(signals[t.name][i])
    if isinstance(t, ast.Neg):
        return -_term(t.arg, signals, i)
    if isinstance(t, ast.Abs):
        return abs(_term(t.arg, signals, i))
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
    formula: ast.Node, time: np.ndarray, signals: dict[str, np.ndarray], k: int, mode: str = "truncated", i0: int = 0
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
        if isinstance(node, ast.Iff):  # eq. 8
            a, b = node.left, node.right
            return rho(ast.And(ast.Or(ast.Not(a), b), ast.Or(a, ast.Not(b))), i)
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
                        left = min(rho(node.left, m)[plane] for m in range(i, j + 1))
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
                        left = min(rho(node.left, m)[plane] for m in range(j, i + 1))
                        best = max(best, min(rho(node.right, j)[plane], left))
                out.append(best)
            return out[0], out[1]
        raise TypeError(f"no semantics for {type(node).__name__}")

    return rho(formula, i0)


def signal_at(formula: ast.Node, time: np.ndarray, signals: dict[str, np.ndarray]) -> np.ndarray:
    """ρ(formula, w, t_i) for every sample i of the whole trace (offline, truncated)."""
    n = len(time)
    return np.array([value(formula, time, signals, n - 1, "truncated", i)[0] for i in range(n)])


def prefix_values(formula: ast.Node, time: np.ndarray, signals: dict[str, np.ndarray], mode: str = "truncated"):
    """ρ(formula, π^k) for every k, recomputed from scratch per prefix; (n,) or (n, 2)."""
    rows = [value(formula, time, signals, k, mode) for k in range(len(time))]
    arr = np.array(rows, dtype=float)
    return arr[:, 0] if mode == "truncated" else arr
