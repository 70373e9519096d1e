"""Every-prefix robustness of the shapes the traffic laws are built from, in O(n).

A spec whose kernel is a conjunction of conjuncts ``G ψ`` (unbounded always) is split
into its conjuncts (``program.decompose``; ``G(ψ1 & ψ2) = Gψ1 & Gψ2``). The A and B of
every law-shaped conjunct ``G (A | F[a,b] B)`` / ``G (A | G[a,b] B)`` come from one offline
pass of a shared program; then, in truncated mode, ``kernels.law_chunk`` runs once over the
trace per conjunct; in interval mode lo is -inf (the top-level G stays open) and hi a
running minimum over the closed windows (inner F) or the truncated value (inner G). Any
other conjunct runs the incremental evaluator. The prefix value of the spec is the
minimum over its conjuncts (eq. 6). See docs/engine.md §3.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from . import ast
from .offline import program_of, signal_matrix
from .program import Shape, decompose

__all__ = ["prefix_by_shape", "Shape", "decompose"]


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


def _pointwise_signals(parts: list, trace: Any) -> dict[int, np.ndarray]:
    """Offline values of every A and B of the law-shaped conjuncts, from one program."""
    from .offline import evaluate_all
    from .program import compile_many

    nodes: list[ast.Node] = []
    for shape, _ in parts:
        if shape is not None:
            nodes += [x for x in (shape.a_node, shape.b_node) if x is not None]
    if not nodes:
        return {}
    key = tuple(id(x) for x in nodes)
    hit = _MANY.get(key)
    if hit is None or any(a is not b for a, b in zip(hit[0], nodes)):
        hit = (nodes, *compile_many(nodes))
        _MANY.clear()
        _MANY[key] = hit
    _, prog, rows = hit
    W = evaluate_all(prog, trace).W[0]
    return {id(x): W[r, : len(trace)] for x, r in zip(nodes, rows)}


_MANY: dict[tuple[int, ...], Any] = {}


def _shape_prefix(shape: Shape, trace: Any, mode: int, vals: dict[int, np.ndarray]) -> np.ndarray:
    """Every-prefix values ((n, planes) array) of one law conjunct G (A | op[a,b] B)."""
    from .kernels import LS_SIZE, law_chunk, law_state_init, slide

    n = len(trace)
    t = trace.time
    out = np.empty((n, 2 if mode else 1))
    a_vals = vals[id(shape.a_node)] if shape.a_node is not None else np.full(n, -np.inf)
    if mode:
        out[:, 0] = -np.inf  # eq. 20: the unbounded window of the top-level G is always open
    if shape.inner is None:
        out[:, -1] = np.minimum.accumulate(a_vals)
        return out
    b_vals = vals[id(shape.b_node)]
    if mode and shape.inner == "F":
        # hi_k is the minimum over the samples whose window is closed at k (t_i + b <= t_k)
        # of max(A_i, F B_i): an open window may still be met by a later sample
        rows = np.empty((1, 2, n))
        rows[0, 0] = b_vals
        dq = np.empty(n + 1, dtype=np.int64)
        slide(rows, 0, 0, 1, t, n - 1, 0, n - 1, shape.lo, shape.hi, True, dq)
        full = rows[0, 1]
        e_min = np.minimum.accumulate(np.maximum(a_vals, full))
        if math.isfinite(shape.hi):
            closed = np.searchsorted(t + shape.hi, t, side="right")
        else:
            closed = np.zeros(n, dtype=np.int64)
        out[:, 1] = np.where(closed > 0, e_min[np.maximum(closed - 1, 0)], np.inf)
        return out
    # truncated mode; and for G (A | G B) in interval mode the upper bound of the inner G
    # is the minimum over the samples seen, so hi_k is the truncated value
    res = np.empty(n)
    LS = np.empty((1, LS_SIZE), dtype=np.int64)
    LFS = np.empty((1, 1))
    law_state_init(LS, LFS)
    LI = np.empty((4, n + 1), dtype=np.int64)
    LF = np.empty((5, n + 1))
    law_chunk(a_vals, b_vals, t, 0, n, shape.lo, shape.hi, shape.inner == "F", LI, LF, LS[0], LFS[0], res)
    out[:, -1] = res
    return out


def prefix_by_shape(spec: Any, trace: Any, mode: int) -> np.ndarray | None:
    """Every-prefix robustness ((n, planes) array) by conjuncts, or None when the spec is
    not a conjunction of unbounded ``always`` formulas with a law-shaped conjunct (the
    caller then runs the incremental evaluator on the whole formula)."""
    from .prefix import _generic

    formula = getattr(spec, "kernel", spec)
    parts = _decomposition(formula)
    if parts is None or all(shape is None for shape, _ in parts):
        return None
    signal_matrix(program_of(formula), trace)  # the usual errors for missing signals, once
    vals = _pointwise_signals(parts, trace)
    acc: np.ndarray | None = None
    for shape, conjunct in parts:
        if shape is not None:
            part = _shape_prefix(shape, trace, mode, vals)
        else:
            part = _generic(program_of(conjunct, fused=mode == 0), trace, mode)
        acc = part if acc is None else np.minimum(acc, part)
    return acc
