"""Every-prefix robustness of the shapes the traffic laws are built from, in O(n).

A spec whose kernel is a conjunction of conjuncts ``G ψ`` (unbounded always) is split
into its conjuncts (``program.decompose``; ``G(ψ1 & ψ2) = Gψ1 & Gψ2``). The A and B of
every law-shaped conjunct ``G (A | F[a,b] B)`` / ``G (A | G[a,b] B)`` come from one offline
pass of a shared program; then, in truncated mode, ``kernels.law_chunk`` runs once over the
trace per conjunct; in interval mode lo is -inf (the top-level G stays open) and hi a
running minimum over the closed windows (inner F) or the truncated value (inner G). A
conjunct ``G ψ`` with ψ built from bounded F / G, connectives and atoms (temporal operators
inside the premise, e.g. LawBreaker's law47) runs ``kernels.tail_skip`` in truncated mode:
the running minimum over its final samples is the answer wherever a lower bound of the
non-final tail cannot go below it, and the incremental evaluator is run only on the other
prefixes. Any other conjunct runs the incremental evaluator. The prefix value of the spec
is the minimum over its conjuncts (eq. 6). See docs/engine.md §3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import ast
from .offline import program_of, signal_matrix
from .program import Shape, _lower, decompose

__all__ = ["prefix_by_shape", "Shape", "decompose"]


_DECOMP: dict[int, tuple[ast.Node, Any, Any]] = {}


def _decomposition(formula: ast.Node) -> Any:
    return _analysis(formula)[0]


def _analysis(formula: ast.Node) -> tuple[Any, dict[int, "TailPlan"]]:
    """The conjuncts of ``formula`` (``decompose``) and the tail plans of the conjuncts that
    are not law shapes (keyed by the conjunct's position), cached per formula object."""
    hit = _DECOMP.get(id(formula))
    if hit is not None and hit[0] is formula:
        return hit[1], hit[2]
    parts = decompose(formula)
    plans: dict[int, TailPlan] = {}
    for pos, (shape, conj) in enumerate(parts or ()):
        if shape is None:
            plan = tail_plan(conj.arg)  # type: ignore[attr-defined]
            if plan is not None:
                plans[pos] = plan
    if len(_DECOMP) > 256:
        _DECOMP.clear()
    _DECOMP[id(formula)] = (formula, parts, plans)
    return parts, plans


@dataclass(frozen=True)
class TailPlan:
    """A conjunct ``G body`` whose every-prefix value runs ``kernels.tail_skip``: ``lower``
    is a formula bounding body's value at sample i from below on every prefix k >= i,
    ``reach`` how far ahead of t_i body reads (trace time unit)."""

    body: ast.Node
    lower: ast.Node
    reach: float


def _causal(node: ast.Node, arg: ast.Node, lo: float, hi: float, empty: bool) -> ast.Node:
    # the part of the window [t_i + lo, t_i + hi] that lies at or before t_i: on every
    # prefix k >= i those samples are present
    if lo > 0:
        return ast.BoolConst(empty)
    if lo == 0:
        return arg  # the window [t_i, t_i] holds sample i alone
    return type(node)(arg, ast.Interval(lo, min(hi, 0.0)))


def _bounds(node: ast.Node) -> tuple[ast.Node, ast.Node, float] | None:
    """(lower, upper, reach): formulas whose offline values bound ``node``'s truncated value
    at sample i on every prefix k >= i, and its look-ahead; None outside bounded F / G,
    connectives and atoms. Truncation at k only removes window samples after t_k, so an
    F over a cut window lies between F over the window's part at or before t_i and F over the
    whole window (G the other way round); not swaps the bounds (eq. 5), and / or are
    monotone (eq. 6)."""
    node = _lower(node)  # implies / iff (eqs. 7-8)
    if isinstance(node, (ast.Compare, ast.BoolConst)):
        return node, node, 0.0
    if isinstance(node, ast.Not):
        r = _bounds(node.arg)
        return None if r is None else (ast.Not(r[1]), ast.Not(r[0]), r[2])
    if isinstance(node, (ast.And, ast.Or)):
        r1, r2 = _bounds(node.left), _bounds(node.right)
        if r1 is None or r2 is None:
            return None
        c = type(node)
        return c(r1[0], r2[0]), c(r1[1], r2[1]), max(r1[2], r2[2])
    if isinstance(node, (ast.Eventually, ast.Always)):
        iv = node.interval
        if iv is None or not math.isfinite(iv.hi) or not math.isfinite(iv.lo) or iv.lo > iv.hi:
            return None
        r = _bounds(node.arg)
        if r is None:
            return None
        lo, hi = float(iv.lo), float(iv.hi)
        lower, upper, reach = r
        whole = type(node)
        reach = max(0.0, hi + reach)
        if whole is ast.Eventually:
            return _causal(node, lower, lo, hi, False), whole(upper, ast.Interval(lo, hi)), reach
        return whole(lower, ast.Interval(lo, hi)), _causal(node, upper, lo, hi, True), reach
    return None


def tail_plan(body: ast.Node) -> TailPlan | None:
    """The ``TailPlan`` of ``G body``, or None when body is not built from bounded F / G,
    connectives and atoms (or is pointwise: a law shape)."""
    r = _bounds(body)
    if r is None:
        return None
    return TailPlan(body, r[0], r[2])


def _pointwise_signals(parts: list, trace: Any, plans: dict[int, TailPlan] | None = None) -> dict[int, np.ndarray]:
    """Offline values of every A and B of the law-shaped conjuncts, and of the body and
    lower bound of every tail plan, from one program (shared atoms are computed once)."""
    from .offline import evaluate_all
    from .program import compile_many

    nodes: list[ast.Node] = []
    for shape, _ in parts:
        if shape is not None:
            nodes += [x for x in (shape.a_node, shape.b_node) if x is not None]
    for plan in (plans or {}).values():
        nodes += [plan.body, plan.lower]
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


def _shape_prefix(shape: Shape, trace: Any, mode: int, vals: dict[int, np.ndarray], work: dict | None = None) -> np.ndarray:
    """Every-prefix values ((n, planes) array) of one law conjunct G (A | op[a,b] B).
    ``work``: scratch buffers shared by the conjuncts of one evaluation (fresh pages cost
    more than the kernel on a long trace)."""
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
    work = {} if work is None else work
    if "LI" not in work:
        work["LI"] = np.empty((4, n + 1), dtype=np.int64)
        work["LF"] = np.empty((5, n + 1))
    LI, LF = work["LI"], work["LF"]
    law_chunk(a_vals, b_vals, t, 0, n, shape.lo, shape.hi, shape.inner == "F", LI, LF, LS[0], LFS[0], res)
    out[:, -1] = res
    return out


# adjacent prefixes that need the evaluator are run as one chunk when fewer than this many
# prefixes lie between them (a call costs about as much as a few steps)
_MERGE_GAP = 16


def _tail_prefix(plan: TailPlan, conjunct: ast.Node, trace: Any, vals: dict[int, np.ndarray]) -> np.ndarray:
    """Every-prefix values ((n, 1) array, truncated mode) of a conjunct ``G body`` with a
    tail plan: ``kernels.tail_skip`` gives the prefixes whose value is the minimum over the
    final samples, the incremental evaluator the others (docs/engine.md §3b)."""
    from .kernels import tail_skip
    from .offline import EngineState
    from .program import NEED_FIRST

    n = len(trace)
    t = trace.time
    out = np.empty((n, 1))
    need = np.empty(n, dtype=np.bool_)
    tail_skip(vals[id(plan.body)], vals[id(plan.lower)], t, plan.reach, out[:, 0], need)
    ks = np.flatnonzero(need)
    if ks.size == 0:
        return out
    # chunks of consecutive needed prefixes; the evaluator's steps may skip prefixes (each
    # step recomputes every non-final sample for its own prefix end)
    cuts = np.flatnonzero(np.diff(ks) > _MERGE_GAP) + 1
    starts = np.concatenate([[ks[0]], ks[cuts]])
    ends = np.concatenate([ks[cuts - 1], [ks[-1]]]) + 1
    prog = program_of(conjunct, fused=True)
    sig = signal_matrix(prog, trace)
    st = EngineState.allocate(prog, n, root_need=NEED_FIRST, mode=0)
    buf = np.empty((n, 1))
    for k0, k1 in zip(starts.tolist(), ends.tolist()):
        st.run(sig, t, k0, k1, buf[k0:k1])
    out[need] = buf[need]
    return out


def prefix_by_shape(spec: Any, trace: Any, mode: int) -> np.ndarray | None:
    """Every-prefix robustness ((n, planes) array) by conjuncts, or None when the spec is
    not a conjunction of unbounded ``always`` formulas with a law-shaped conjunct (the
    caller then runs the incremental evaluator on the whole formula)."""
    from .prefix import _generic

    formula = getattr(spec, "kernel", spec)
    parts, plans = _analysis(formula)
    if parts is None or all(shape is None for shape, _ in parts) and not (plans and mode == 0):
        return None
    signal_matrix(program_of(formula), trace)  # the usual errors for missing signals, once
    if mode != 0:
        plans = {}
    vals = _pointwise_signals(parts, trace, plans)
    acc: np.ndarray | None = None
    work: dict = {}
    for pos, (shape, conjunct) in enumerate(parts):
        if shape is not None:
            part = _shape_prefix(shape, trace, mode, vals, work)
        elif pos in plans:
            part = _tail_prefix(plans[pos], conjunct, trace, vals)
        else:
            part = _generic(program_of(conjunct, fused=mode == 0), trace, mode)
        if acc is None:
            acc = part
        else:
            np.minimum(acc, part, out=acc)
    return acc
