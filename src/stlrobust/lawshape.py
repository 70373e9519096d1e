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

from . import ast, kernels, tier
from .errors import TraceError
from .offline import program_of, signal_matrix
from .program import Shape, _lower, decompose, merge_shapes
from .trace import Trace

__all__ = ["prefix_by_shape", "Shape", "decompose"]


_DECOMP: dict[tuple[int, bool], tuple[ast.Node, Any, Any, Any]] = {}


def _decomposition(formula: ast.Node) -> Any:
    return _analysis(formula)[0]


def _analysis(formula: ast.Node, rtamt: bool = False) -> tuple[Any, dict[int, "TailPlan"], list[Shape]]:
    """The conjuncts of ``formula`` (``decompose``), the tail plans of the conjuncts that
    are not law shapes (keyed by the conjunct's position) and the law-shaped conjuncts
    merged (``merge_shapes``), cached per formula object and semantics."""
    key = (id(formula), rtamt)
    hit = _DECOMP.get(key)
    if hit is not None and hit[0] is formula:
        return hit[1], hit[2], hit[3]
    parts = decompose(formula, rtamt)
    plans: dict[int, TailPlan] = {}
    for pos, (shape, conj) in enumerate(parts or ()):
        if shape is None:
            plan = tail_plan(conj.arg, rtamt)  # type: ignore[attr-defined]
            if plan is not None:
                plans[pos] = plan
    merged = merge_shapes([shape for shape, _ in parts or () if shape is not None])
    if len(_DECOMP) > 256:
        _DECOMP.clear()
    _DECOMP[key] = (formula, parts, plans, merged)
    return parts, plans, merged


@dataclass(frozen=True)
class TailPlan:
    """A conjunct ``G body`` whose every-prefix value runs ``kernels.tail_skip``: ``lower``
    is a formula bounding body's value at sample i from below on every prefix k >= i,
    ``reach`` how far ahead of t_i body reads (trace time unit)."""

    body: ast.Node
    lower: ast.Node
    reach: float
    back: float = 0.0  # how far behind t_i body reads
    late: ast.Node | None = None  # G[cut, inf) body, for slices of the trace (_tail_prefix)
    cut: float = 0.0
    margin: float = 0.0  # cut - back


def _causal(node: ast.Node, arg: ast.Node, lo: float, hi: float, empty: bool) -> ast.Node:
    # the part of the window [t_i + lo, t_i + hi] that lies at or before t_i: on every
    # prefix k >= i those samples are present
    if lo > 0:
        return ast.BoolConst(empty)
    if lo == 0:
        return arg  # the window [t_i, t_i] holds sample i alone
    return type(node)(arg, ast.Interval(lo, min(hi, 0.0)))


_PAST = (ast.Once, ast.Historically, ast.Since, ast.Previous)
_POINTWISE = (ast.Compare, ast.BoolConst, ast.Not, ast.And, ast.Or, ast.Implies, ast.Iff, ast.Xor)


def _reads_no_future(node: ast.Node) -> bool:
    """Does ``node`` read no sample after t_i (atoms, connectives, past operators)? Its
    truncated value at sample i is then the same on every prefix k >= i."""
    stack = [node]
    while stack:
        n = stack.pop()
        if not isinstance(n, _PAST + _POINTWISE):
            return False
        stack.extend(c for c in ast.children(n) if isinstance(c, ast.FORMULA_NODES))
    return True


def _bounds(node: ast.Node, rtamt: bool = False) -> tuple[ast.Node, ast.Node, float] | None:
    """(lower, upper, reach): formulas whose offline values bound ``node``'s truncated value
    at sample i on every prefix k >= i, and its look-ahead; None outside bounded F / G,
    connectives, atoms and past-time sub-formulas. Truncation at k only removes window
    samples after t_k, so an F over a cut window lies between F over the window's part at
    or before t_i and F over the whole window (G the other way round); not swaps the bounds
    (eq. 5), and / or are monotone (eq. 6); a past-time sub-formula reads nothing after
    t_i: its offline value is its value on every prefix (both bounds, reach 0)."""
    if _reads_no_future(node):
        return node, node, 0.0
    node = _lower(node, rtamt)  # implies / iff (eqs. 7-8); rtamt's iff / xor stay
    if isinstance(node, (ast.Compare, ast.BoolConst)):
        return node, node, 0.0
    if isinstance(node, ast.Not):
        r = _bounds(node.arg, rtamt)
        return None if r is None else (ast.Not(r[1]), ast.Not(r[0]), r[2])
    if isinstance(node, (ast.And, ast.Or)):
        r1, r2 = _bounds(node.left, rtamt), _bounds(node.right, rtamt)
        if r1 is None or r2 is None:
            return None
        c = type(node)
        return c(r1[0], r2[0]), c(r1[1], r2[1]), max(r1[2], r2[2])
    if isinstance(node, (ast.Eventually, ast.Always)):
        iv = node.interval
        if iv is None or not math.isfinite(iv.hi) or not math.isfinite(iv.lo) or iv.lo > iv.hi:
            return None
        r = _bounds(node.arg, rtamt)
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


def tail_plan(body: ast.Node, rtamt: bool = False) -> TailPlan | None:
    """The ``TailPlan`` of ``G body``, or None when body is not built from bounded F / G,
    connectives, atoms and past-time sub-formulas (or is pointwise: a law shape)."""
    r = _bounds(body, rtamt)
    if r is None:
        return None
    ext = _extent(body, rtamt)
    if ext is None:
        # a past-time body with an unbounded or sample-counted window (previous): every
        # prefix is the running minimum of its offline values, no chunk runs on a slice
        return TailPlan(body, r[0], r[2]) if r[2] == 0.0 and r[0] is body else None
    back = ext[0]
    # a slice's first covered sample is cut after its start: more than body looks back,
    # by a margin far above the rounding of t_i + lo (checked against the trace's time
    # stamps before use)
    margin = 1e-3 * (1.0 + back)
    cut = back + margin
    return TailPlan(body, r[0], r[2], back, ast.Always(body, ast.Interval(cut, math.inf)), cut, margin)


def _pointwise_signals(shapes: list[Shape], trace: Any, plans: dict[int, TailPlan] | None = None,
                       rtamt: bool = False) -> dict[int, np.ndarray]:
    """Offline values of every A, B (and an until's left operand) of the law shapes, and of
    the body and lower bound of every tail plan, from one program (shared atoms are
    computed once)."""
    from .offline import evaluate_all
    from .program import compile_many

    nodes: list[ast.Node] = []
    for shape in shapes:
        nodes += [x for x in (shape.a_node, shape.b_node, shape.u_node) if x is not None]
    for plan in (plans or {}).values():
        nodes += [plan.body, plan.lower]
    if not nodes:
        return {}
    key = (rtamt, *(id(x) for x in nodes))
    hit = _MANY.get(key)
    if hit is None or any(a is not b for a, b in zip(hit[0], nodes)):
        ext = [_extent(x, rtamt) for x in nodes]
        extent = None if any(x is None for x in ext) else (max(x[0] for x in ext), max(x[1] for x in ext))  # type: ignore[index]
        hit = (nodes, *compile_many(nodes, rtamt), extent)
        _MANY.clear()
        _MANY[key] = hit
    _, prog, rows, extent = hit
    if extent is None or len(trace) <= 2 * _BLOCK or len(prog) < _BLOCK_MIN_ROWS:
        W = evaluate_all(prog, trace).W[0]
        return {id(x): W[r, : len(trace)] for x, r in zip(nodes, rows)}
    out = _blocked_offline(prog, rows, trace, *extent)
    return {id(x): out[j] for j, x in enumerate(nodes)}


_MANY: dict[tuple[Any, ...], Any] = {}


def _extent(node: ast.Node, rtamt: bool = False) -> tuple[float, float] | None:
    """(back, ahead): ``node``'s offline value at sample i reads only the samples with
    t_i - back <= t_j <= t_i + ahead; None for unbounded windows and operators other than
    F / G, once / historically / since, connectives and atoms."""
    node = _lower(node, rtamt)
    if isinstance(node, (ast.Compare, ast.BoolConst)):
        return 0.0, 0.0
    if isinstance(node, ast.Not):
        return _extent(node.arg, rtamt)
    if isinstance(node, (ast.And, ast.Or, ast.Iff, ast.Xor)):
        r1, r2 = _extent(node.left, rtamt), _extent(node.right, rtamt)
        if r1 is None or r2 is None:
            return None
        return max(r1[0], r2[0]), max(r1[1], r2[1])
    if isinstance(node, (ast.Eventually, ast.Always, ast.Once, ast.Historically, ast.Since)):
        iv = node.interval
        if iv is None or not (math.isfinite(iv.lo) and math.isfinite(iv.hi)):
            return None
        if isinstance(node, ast.Since):
            r1, r2 = _extent(node.left, rtamt), _extent(node.right, rtamt)
            if r1 is None or r2 is None:
                return None
            # the left operand over [t_j, t_i], the right one at t_j in [t_i - b, t_i - a]
            return max(r1[0] + float(iv.hi), r2[0] + float(iv.hi)), max(r1[1], r2[1] - float(iv.lo), 0.0)
        r = _extent(node.arg, rtamt)
        if r is None:
            return None
        if isinstance(node, (ast.Once, ast.Historically)):  # the window [t_i - b, t_i - a]
            return max(0.0, r[0] + float(iv.hi)), max(0.0, r[1] - float(iv.lo))
        return max(0.0, r[0] - float(iv.lo)), max(0.0, float(iv.hi) + r[1])
    return None


# samples per block of a blocked offline pass (200 rows x 1,024 floats: under 2 MiB)
_BLOCK = 1024
# below this many rows one pass stays in the cache and a block's call costs more than it saves
_BLOCK_MIN_ROWS = 48


def _blocked_offline(prog: Any, rows: list[int], trace: Any, back: float, ahead: float) -> np.ndarray:
    """The offline values of ``rows`` ((len(rows), n) array), one block of samples at a time.

    The value at sample i reads only samples within [t_i - back, t_i + ahead] (``_extent``),
    so a block evaluated on the slice of the trace widened by that much (plus a margin far
    above float rounding) gets the values of the whole trace. Only the rows asked for are
    kept for the whole trace: a one-pass evaluation would fill every row of the program
    (tens of MiB of fresh memory on a long trace, which costs more than the arithmetic)."""
    from .offline import EngineState
    from .program import NEED_ALL

    n = len(trace)
    t = trace.time
    sig = signal_matrix(prog, trace)
    out = np.empty((len(rows), n))
    margin = 1e-6 * (1.0 + abs(float(t[0])) + abs(float(t[-1])) + back + ahead)
    starts = np.arange(0, n, _BLOCK)
    ends = np.minimum(starts + _BLOCK, n)
    los = np.searchsorted(t, t[starts] - back - margin, side="left")
    his = np.searchsorted(t, t[ends - 1] + ahead + margin, side="right")
    st = EngineState.allocate(prog, int((his - los).max()), root_need=NEED_ALL, mode=0)
    row_idx = np.asarray(rows, dtype=np.int64)
    done = np.empty((1, 1))
    for s, e, lo, hi in zip(starts.tolist(), ends.tolist(), los.tolist(), his.tolist()):
        # a fresh evaluation per block (the state is what run() advances)
        st.fin[:] = 0
        st.auxfin[:] = 0
        st.foldpos[:] = 0
        st.run(np.ascontiguousarray(sig[:, lo:hi]), np.ascontiguousarray(t[lo:hi]), hi - lo - 1, hi - lo, done)
        out[:, s:e] = st.W[0][row_idx, s - lo : e - lo]
    return out


def _shape_prefix(shape: Shape, trace: Any, mode: int, vals: dict[int, np.ndarray], work: dict | None = None) -> np.ndarray:
    """Every-prefix values ((n, planes) array) of one law conjunct G (A | op[a,b] B).
    ``work``: scratch buffers shared by the conjuncts of one evaluation (fresh pages cost
    more than the kernel on a long trace)."""
    from .kernels import FB_COLS, FC_FOLD, LF_ROWS, LI_ROWS, T_COLS, law_state_init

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
        full = np.empty(n)
        tier.call(n, kernels, "slide", b_vals, full, t, n - 1, 0, n - 1, shape.lo, shape.hi, True, np.empty(n + 1))
        e_min = np.minimum.accumulate(np.maximum(a_vals, full))
        if math.isfinite(shape.hi):
            closed = np.searchsorted(t + shape.hi, t, side="right")
        else:
            closed = np.zeros(n, dtype=np.int64)
        out[:, 1] = np.where(closed > 0, e_min[np.maximum(closed - 1, 0)], np.inf)
        return out
    # truncated mode; and for G (A | G B) in interval mode the upper bound of the inner G
    # is the minimum over the samples seen, so hi_k is the truncated value
    res = np.empty((1, n))
    S = np.empty((1, T_COLS), dtype=np.int64)
    FS = np.empty((1, FB_COLS))
    law_state_init(S, FS)
    FS[0, FC_FOLD] = FS[0, FC_FOLD + 1] = np.inf  # an until law's clamp (kernels.until_fold)
    work = {} if work is None else work
    if "LI" not in work:
        work["LI"] = np.empty((1, LI_ROWS, n + 1), dtype=np.int64)
        work["LF"] = np.empty((1, LF_ROWS, n + 1))
    LI, LF = work["LI"], work["LF"]
    tier.call(n, kernels, "law_chunk", a_vals[None, :], 0, b_vals[None, :], 0, t, 0, n, shape.lo, shape.hi,
              shape.inner != "G", LI, LF, 0, S, 0, FS, 0, res, 0)
    if shape.inner == "U":
        # G (A | L U[a,b] B) = min(G (A | F[a,b] B), the clamp fold) (docs/engine.md §3a)
        tier.call(n, kernels, "until_fold", vals[id(shape.u_node)][None, :], 0, b_vals[None, :], 0, a_vals[None, :], 0,
                  t, 0, n, shape.lo, shape.rtamt, FS, 0, S, 0, LI, 0, res, 0)
    out[:, -1] = res[0]
    return out


# adjacent prefixes that need the evaluator are run as one chunk when fewer than this many
# prefixes lie between them (a call costs about as much as a few steps)
_MERGE_GAP = 32
# a chunk further than this many prefixes beyond the previous one of the evaluation from
# sample 0 runs on a slice of the trace (stepping the evaluation over the gap would cost
# more than a fresh evaluation)
_SLICE_GAP = 1024


def _tail_prefix(plan: TailPlan, conjunct: ast.Node, trace: Any, vals: dict[int, np.ndarray], rtamt: bool = False) -> np.ndarray:
    """Every-prefix values ((n, 1) array, truncated mode) of a conjunct ``G body`` with a
    tail plan: ``kernels.tail_skip`` gives the prefixes whose value is the minimum over the
    final samples, the incremental evaluator the others (docs/engine.md §3b)."""
    from .offline import EngineState
    from .program import NEED_FIRST

    n = len(trace)
    t = trace.time
    out = np.empty((n, 1))
    need = np.empty(n, dtype=np.bool_)
    tier.call(n, kernels, "tail_skip", vals[id(plan.body)], vals[id(plan.lower)], t, plan.reach, out[:, 0], need)
    ks = np.flatnonzero(need)
    if ks.size == 0:
        return out
    # chunks of consecutive needed prefixes; the evaluator's steps may skip prefixes (each
    # step recomputes every non-final sample for its own prefix end)
    cuts = np.flatnonzero(np.diff(ks) > _MERGE_GAP) + 1
    starts = np.concatenate([[ks[0]], ks[cuts]])
    ends = np.concatenate([ks[cuts - 1], [ks[-1]]]) + 1
    prog = _program(conjunct, True, rtamt)
    sig = signal_matrix(prog, trace)
    # A chunk far from the start runs on a slice [s, k1) of the trace with the conjunct
    # G[c, inf) body (plan.late): it covers the slice samples at or after t_s + c, whose
    # backward windows (c >= plan.back) lie inside the slice, so their values are those of
    # the whole trace cut at k; s is early enough that they include the non-final tail of
    # every prefix of the chunk (u <= the first non-final sample). The other samples it
    # covers are final, >= D[k]: ρ_k = min(D[k], the slice's value). Chunks near the start
    # share one evaluation of the trace from sample 0 (its steps may skip prefixes: each
    # step recomputes every non-final sample for its own prefix end).
    pad = 1e-6 * (1.0 + abs(float(t[0])) + abs(float(t[-1])) + plan.reach + plan.back)
    sliced = plan.late is not None and 16.0 * float(np.spacing(abs(t).max() + plan.reach + plan.back)) < plan.margin
    head: list[tuple[int, int]] = []
    for k0, k1 in zip(starts.tolist(), ends.tolist()):
        u = int(np.searchsorted(t, t[k0] - plan.reach - pad, side="left"))
        start = int(np.searchsorted(t, t[u] - plan.cut - pad, side="right")) - 1 if sliced else -1
        if start <= 0 or k0 - (head[-1][1] if head else 0) <= _SLICE_GAP:
            head.append((k0, k1))
            continue
        late = _program(plan.late, True, rtamt)
        lsig = np.ascontiguousarray(signal_matrix(late, trace)[:, start:k1])
        st = EngineState.allocate(late, k1 - start, root_need=NEED_FIRST, mode=0)
        buf = np.empty((k1 - k0, 1))
        st.run(lsig, np.ascontiguousarray(t[start:k1]), k0 - start, k1 - start, buf)
        sel = need[k0:k1]
        out[k0:k1][sel] = np.minimum(out[k0:k1], buf)[sel]
    if head:
        cap = head[-1][1]
        st = EngineState.allocate(prog, cap, root_need=NEED_FIRST, mode=0)
        buf = np.empty((cap, 1))
        hsig = np.ascontiguousarray(sig[:, :cap])
        for k0, k1 in head:
            st.run(hsig, t, k0, k1, buf[k0:k1])
            sel = need[k0:k1]
            out[k0:k1][sel] = buf[k0:k1][sel]
    return out


def _program(node: ast.Node, fused: bool, rtamt: bool) -> Any:
    """The (cached) program of a conjunct under the spec's semantics."""
    if rtamt:
        return program_of(_rtamt_kernel(node), fused=fused)
    return program_of(node, fused=fused)


def _rtamt_kernel(node: ast.Node) -> Any:
    from .offline import RtamtKernel

    hit = _RTAMT_KERNELS.get(id(node))
    if hit is None or hit.kernel is not node:
        if len(_RTAMT_KERNELS) > 256:
            _RTAMT_KERNELS.clear()
        hit = _RTAMT_KERNELS[id(node)] = RtamtKernel(node, None)
    return hit


_RTAMT_KERNELS: dict[int, Any] = {}


def prefix_by_shape(spec: Any, trace: Any, mode: int, rtamt: bool = False) -> np.ndarray | None:
    """Every-prefix robustness ((n, planes) array) by conjuncts, or None when the spec is
    not a conjunction of unbounded ``always`` formulas with a law-shaped conjunct (the
    caller then runs the incremental evaluator on the whole formula). ``rtamt``: the
    kernel is evaluated under ``semantics="rtamt"`` (truncated mode)."""
    from .prefix import _generic

    formula = getattr(spec, "kernel", spec)
    parts, plans, merged = _analysis(formula, rtamt)
    if mode != 0:
        # interval mode: the until laws and the tail plans run the incremental evaluator
        plans = {}
        merged = [shape for shape in merged if shape.inner != "U"]
        parts = None if parts is None else [(None if s is not None and s.inner == "U" else s, c) for s, c in parts]
    if parts is None or all(shape is None for shape, _ in parts) and not plans:
        return None
    whole = _program(formula, False, rtamt)  # the usual errors for ill-formed intervals
    if not isinstance(trace, Trace):
        raise TraceError(f"expected a stlrobust.Trace, got {type(trace).__name__}")
    trace.require(whole.signals)  # the usual errors for missing signals, once
    vals = _pointwise_signals(merged, trace, plans, rtamt)
    acc: np.ndarray | None = None
    work: dict = {}
    for shape in merged:
        part = _shape_prefix(shape, trace, mode, vals, work)
        acc = _meet(acc, part)
    for pos, (shape, conjunct) in enumerate(parts):
        if shape is not None:
            continue
        if pos in plans:
            part = _tail_prefix(plans[pos], conjunct, trace, vals, rtamt)
        else:
            part = _generic(_program(conjunct, mode == 0, rtamt), trace, mode)
        acc = _meet(acc, part)
    return acc


def _meet(acc: np.ndarray | None, part: np.ndarray) -> np.ndarray:
    """The conjunction of two every-prefix arrays (eq. 6); ``part`` is a fresh array."""
    if acc is None:
        return part
    np.minimum(acc, part, out=acc)
    return acc
