"""Every-prefix robustness of the shapes the traffic laws are built from, in O(n log n).

A spec whose kernel is a conjunction of conjuncts ``G ψ`` (unbounded always) is split
into its conjuncts; each ``ψ`` is split further over ``and`` (``G(ψ1 & ψ2) = Gψ1 & Gψ2``).
A conjunct whose body is ``A | F[a,b] B`` or ``A | G[a,b] B`` (``A -> ...`` is ``~A | ...``),
with A and B pointwise (Boolean combinations of atoms) and ``a >= 0``, runs the block
kernel ``kernels.law_prefix``; a pointwise body is a running minimum; any other conjunct
runs the incremental evaluator. The prefix value of the spec is the minimum over its
conjuncts (eq. 6). See docs/engine.md §3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import ast
from .offline import program_of, signal_matrix

__all__ = ["prefix_by_shape", "Shape", "decompose"]


@dataclass(frozen=True)
class Shape:
    """One conjunct ``G (A | op[a,b] B)``: ``inner`` is "F", "G" or None (``G A``)."""

    a_node: ast.Node | None  # pointwise A (None: -inf, i.e. no pointwise disjunct)
    inner: str | None
    b_node: ast.Node | None
    lo: float
    hi: float


def _pointwise(node: ast.Node) -> bool:
    if isinstance(node, (ast.Compare, ast.BoolConst)):
        return True
    if isinstance(node, ast.Not):
        return _pointwise(node.arg)
    if isinstance(node, (ast.And, ast.Or, ast.Implies, ast.Iff)):
        return _pointwise(node.left) and _pointwise(node.right)
    return False


def _flatten(node: ast.Node, cls: type) -> list[ast.Node]:
    if cls is ast.Or and isinstance(node, ast.Implies):  # eq. 7
        return [ast.Not(node.left)] + _flatten(node.right, cls)
    if isinstance(node, cls):
        return _flatten(node.left, cls) + _flatten(node.right, cls)  # type: ignore[attr-defined]
    return [node]


def _unbounded(interval: ast.Interval | None) -> bool:
    return interval is None or (interval.lo == 0 and math.isinf(interval.hi))


def _body_shape(body: ast.Node) -> Shape | None:
    pointwise: list[ast.Node] = []
    temporal: list[ast.Node] = []
    for d in _flatten(body, ast.Or):
        (pointwise if _pointwise(d) else temporal).append(d)
    a_node = None
    for d in pointwise:
        a_node = d if a_node is None else ast.Or(a_node, d)
    if not temporal:
        return Shape(a_node, None, None, 0.0, 0.0) if a_node is not None else None
    if len(temporal) != 1:
        return None
    d = temporal[0]
    if isinstance(d, ast.Not) and isinstance(d.arg, (ast.Eventually, ast.Always)):
        dual = ast.Always if isinstance(d.arg, ast.Eventually) else ast.Eventually
        d = dual(ast.Not(d.arg.arg), d.arg.interval)
    if not isinstance(d, (ast.Eventually, ast.Always)) or not _pointwise(d.arg):
        return None
    lo, hi = (0.0, math.inf) if d.interval is None else (float(d.interval.lo), float(d.interval.hi))
    if lo < 0 or lo > hi:
        return None
    return Shape(a_node, "F" if isinstance(d, ast.Eventually) else "G", d.arg, lo, hi)


def decompose(formula: ast.Node) -> list[tuple[Shape | None, ast.Node]] | None:
    """Split a kernel formula into law-shaped conjuncts; None if its root is not a
    conjunction of unbounded ``always`` formulas. A conjunct that is not a law shape comes
    back as ``(None, conjunct)``."""
    out: list[tuple[Shape | None, ast.Node]] = []
    for c in _flatten(formula, ast.And):
        if not isinstance(c, ast.Always) or not _unbounded(c.interval):
            return None
        for body in _flatten(c.arg, ast.And):
            shape = _body_shape(body)
            out.append((shape, ast.Always(body)))
    return out


_DECOMP: dict[int, tuple[ast.Node, Any]] = {}


def _decomposition(formula: ast.Node) -> Any:
    hit = _DECOMP.get(id(formula))
    if hit is not None and hit[0] is formula:
        return hit[1]
    parts = decompose(formula)
    if len(_DECOMP) > 256:
        _DECOMP.clear()
    _DECOMP[id(formula)] = (formula, parts)
    return parts


def _pointwise_values(node: ast.Node, trace: Any) -> np.ndarray:
    from .kernels import step
    from .offline import EngineState
    from .program import NEED_ALL

    prog = program_of(node)
    sig = signal_matrix(prog, trace)
    n = len(trace)
    st = EngineState.allocate(prog, n, root_need=NEED_ALL, mode=0)
    step(*st.args(), sig, trace.time, n - 1, *st.buffers())
    return st.W[0, prog.root, :n]


def _shape_prefix(shape: Shape, trace: Any, mode: int) -> np.ndarray:
    from .kernels import law_prefix, slide

    n = len(trace)
    t = trace.time
    a_vals = _pointwise_values(shape.a_node, trace) if shape.a_node is not None else np.full(n, -np.inf)
    out = np.empty((n, 2 if mode else 1))
    if shape.inner is None:
        out[:, -1] = np.minimum.accumulate(a_vals)
        if mode:
            out[:, 0] = -np.inf  # eq. 20: the unbounded window of G is always open
        return out
    b_vals = _pointwise_values(shape.b_node, trace)  # type: ignore[arg-type]
    is_max = shape.inner == "F"
    if mode and is_max:
        # interval mode, G(A | F B): hi_k is the minimum over the samples whose window is
        # closed at k (t_i + b <= t_k) of max(A_i, F B_i); an open window may still be met
        full = np.empty(n)
        dq = np.empty(n + 1, dtype=np.int64)
        slide(b_vals, t, n - 1, 0, n - 1, shape.lo, shape.hi, True, dq, full)
        e_min = np.minimum.accumulate(np.maximum(a_vals, full))
        closed = np.searchsorted(t + shape.hi, t, side="right") if math.isfinite(shape.hi) else np.zeros(n, np.int64)
        out[:, 1] = np.where(closed > 0, e_min[np.maximum(closed - 1, 0)], np.inf)
        out[:, 0] = -np.inf
        return out
    res = np.empty(n)
    law_prefix(a_vals, b_vals, t, shape.lo, shape.hi, is_max, res)
    out[:, -1] = res
    if mode:
        # G(A | G B): hi of the inner G is the minimum over the samples seen (no pad)
        out[:, 0] = -np.inf
    return out


def prefix_by_shape(spec: Any, trace: Any, mode: int) -> np.ndarray | None:
    """Every-prefix robustness ((n, planes) array) by conjuncts, or None when the spec is
    not a conjunction of unbounded ``always`` formulas (the caller then runs the generic
    incremental evaluator on the whole formula)."""
    from .prefix import _generic

    formula = getattr(spec, "kernel", spec)
    parts = _decomposition(formula)
    if parts is None or all(shape is None for shape, _ in parts):
        return None
    program_of(formula)  # validates intervals and signals once, with the usual errors
    signal_matrix(program_of(formula), trace)
    acc: np.ndarray | None = None
    for shape, conjunct in parts:
        vals = _shape_prefix(shape, trace, mode) if shape is not None else _generic(program_of(conjunct), trace, mode)
        acc = vals if acc is None else np.minimum(acc, vals)
    return acc
