"""AST -> ``Program``: a flat, topologically ordered op table the numba kernels run.

Each formula node becomes one row (children before parents, the root last); each atom
(``Compare``) carries a small postfix program for ``left - right`` over the trace's
signals. The table ``OPS`` maps every kernel AST class (``ast.KERNEL_NODES``) to its
opcode and the equation of ``docs/semantics.md`` it implements; adding an operator means
adding an AST class, a kernel branch and a row here.

Interval bounds stay in the trace's time unit: windows are selected by comparing time
stamps (eq. 9), so there is no seconds -> samples conversion anywhere in the engine.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from . import ast
from .errors import StlEvaluationError
from .normalize import normalize

__all__ = ["OpSpec", "OPS", "Program", "compile_program", "NEED_ALL", "NEED_FIRST", "Shape", "decompose", "merge_shapes"]

# opcodes (kernels.py switches on these; keep the two lists in step)
OP_BOOL, OP_CMP, OP_NOT, OP_AND, OP_OR, OP_F, OP_G, OP_X, OP_U, OP_O, OP_H, OP_Y, OP_S = range(13)
# a fused law conjunct G (A | F[a,b] B) / G (A | G[a,b] B) / G (A | L U[a,b] B), read at the
# first sample only (every-prefix and online evaluation, truncated mode; docs/engine.md §3, §3a)
OP_LAW = 13
# the flag of an OP_LAW row: its inner operator (an until's left operand L is the row's c3)
LAW_G, LAW_F, LAW_U, LAW_U_RTAMT = 0, 1, 2, 3
# rtamt 0.4.10's iff / xor (semantics="rtamt", docs/semantics.md §6): -|a - b| (flag 0) and
# |a - b| (flag 1), pointwise
OP_ADIFF = 14
# the flag of OP_U / OP_S under semantics="rtamt": the left operand over [t, t1) / (t1, t]
FLAG_RTAMT = 1
# postfix term codes
T_CONST, T_SIG, T_ADD, T_SUB, T_MUL, T_DIV, T_NEG, T_ABS = range(8)
# the functions of eq. 2a: unary sqrt, exp, log; binary pow
T_SQRT, T_EXP, T_LOG, T_POW = range(8, 12)
_FUNCTIONS = {ast.Sqrt: T_SQRT, ast.Exp: T_EXP, ast.Log: T_LOG}
# comparison codes: '<' and '<=' share one robustness (anchors trap 2), likewise '>' and '>='
C_LT, C_GT, C_EQ, C_NE = range(4)
_CMP = {"<": C_LT, "<=": C_LT, ">": C_GT, ">=": C_GT, "==": C_EQ, "!=": C_NE}
_ARITH = {"+": T_ADD, "-": T_SUB, "*": T_MUL, "/": T_DIV}

# what a node's parent reads from it: every sample, or only the first one (the root of a
# prefix / online evaluation); see docs/engine.md "needed indices"
NEED_ALL, NEED_FIRST = 0, 1


@dataclass(frozen=True)
class OpSpec:
    """One row of the op table: opcode, arity and the equation it implements."""

    code: int
    name: str
    arity: int
    equation: str


OPS: dict[type, OpSpec] = {
    ast.BoolConst: OpSpec(OP_BOOL, "const", 0, "eq. 1"),
    ast.Compare: OpSpec(OP_CMP, "compare", 0, "eqs. 2-4"),
    ast.Not: OpSpec(OP_NOT, "not", 1, "eq. 5"),
    ast.And: OpSpec(OP_AND, "and", 2, "eq. 6"),
    ast.Or: OpSpec(OP_OR, "or", 2, "eq. 6"),
    ast.Eventually: OpSpec(OP_F, "eventually", 1, "eq. 10"),
    ast.Always: OpSpec(OP_G, "always", 1, "eq. 11"),
    ast.Next: OpSpec(OP_X, "next", 1, "eq. 12"),
    ast.Until: OpSpec(OP_U, "until", 2, "eq. 13"),
    ast.Once: OpSpec(OP_O, "once", 1, "eq. 14"),
    ast.Historically: OpSpec(OP_H, "historically", 1, "eq. 15"),
    ast.Previous: OpSpec(OP_Y, "previous", 1, "eq. 16"),
    ast.Since: OpSpec(OP_S, "since", 2, "eq. 17"),
}

# the rows semantics="rtamt" adds (docs/semantics.md §6): iff and xor kept by normalize
RTAMT_OPS: dict[type, OpSpec] = {
    ast.Iff: OpSpec(OP_ADIFF, "iff (rtamt)", 2, "eq. 8r"),
    ast.Xor: OpSpec(OP_ADIFF, "xor (rtamt)", 2, "eq. 8r"),
}
POINTWISE_CONNECTIVES = (OP_NOT, OP_AND, OP_OR, OP_ADIFF)

FUTURE_WINDOW_OPS = (OP_F, OP_G, OP_U)
PAST_WINDOW_OPS = (OP_O, OP_H, OP_S)


def _lower(node: ast.Node, rtamt: bool = False) -> ast.Node:
    """Rewrite the derived operators (eqs. 7, 8, 8a, 13b, 16a) so a raw AST can be compiled
    too; ``Spec.kernel`` has none left (``stlrobust.normalize`` removed them). Under
    ``rtamt`` iff and xor stay (``RTAMT_OPS``)."""
    if rtamt and isinstance(node, (ast.Iff, ast.Xor)):
        return node
    if isinstance(node, (ast.Xor, ast.Unless, ast.Rise, ast.Fall)):
        return normalize(node)
    if isinstance(node, ast.Implies):
        return ast.Or(ast.Not(node.left), node.right, span=node.span)
    if isinstance(node, ast.Iff):
        a, b = node.left, node.right
        return ast.And(ast.Or(ast.Not(a), b), ast.Or(a, ast.Not(b)), span=node.span)
    return node


@dataclass(frozen=True, eq=False)
class Program:
    """The flat op table of one formula (children before parents; root = last row).

    Arrays (one entry per node): ``op`` opcode, ``c1``/``c2`` child rows (-1 if none),
    ``lo``/``hi`` interval bounds in the trace's time unit (``hi`` may be inf),
    ``flag`` (comparison code of an atom; 1 for a strong next / previous), ``tstart``/``tend``
    the atom's slice of the postfix term code ``tcode``/``targ``, ``auxrow`` the row of the
    auxiliary prefix-aggregate buffer used by unbounded past operators (-1 if none),
    ``lawrow`` the state row of a fused law conjunct (``OP_LAW``, -1 otherwise), ``c3``
    the row of an until law's left operand (-1 otherwise).
    """

    nodes: tuple[ast.Node, ...]
    signals: tuple[str, ...]
    op: np.ndarray
    c1: np.ndarray
    c2: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    flag: np.ndarray
    tstart: np.ndarray
    tend: np.ndarray
    tcode: np.ndarray
    targ: np.ndarray
    auxrow: np.ndarray
    naux: int
    lawrow: np.ndarray
    nlaw: int
    c3: np.ndarray

    def __len__(self) -> int:
        return len(self.nodes)

    @property
    def root(self) -> int:
        return len(self.nodes) - 1

    def need(self, root_need: int) -> np.ndarray:
        """For each node, whether its parents read every sample (``NEED_ALL``) or only the
        first (``NEED_FIRST``); connectives pass the root's need down, temporal operators
        read their operands at every sample."""
        # identical sub-formulas share one row (the program is a DAG): a row read at
        # every sample by any parent is computed at every sample
        need = np.full(len(self.nodes), NEED_FIRST, dtype=np.int64)
        need[self.root] = root_need
        for i in range(self.root, -1, -1):
            pass_down = need[i] if self.op[i] in POINTWISE_CONNECTIVES else NEED_ALL
            for c in (self.c1[i], self.c2[i], self.c3[i]):
                if c >= 0 and pass_down == NEED_ALL:
                    need[c] = NEED_ALL
        return need

    @cached_property
    def is_pointwise(self) -> np.ndarray:
        """True for nodes whose value at a sample depends on that sample alone."""
        pw = np.zeros(len(self.nodes), dtype=bool)
        for i, code in enumerate(self.op):
            if code in (OP_BOOL, OP_CMP):
                pw[i] = True
            elif code in POINTWISE_CONNECTIVES:
                pw[i] = pw[self.c1[i]] and (self.c2[i] < 0 or pw[self.c2[i]])
        return pw


def _check_interval(node: ast.Node, interval: ast.Interval | None, *, nonneg: bool) -> tuple[float, float]:
    if interval is None:
        return 0.0, math.inf
    lo, hi = float(interval.lo), float(interval.hi)
    where = f" at {interval.span.line}:{interval.span.column}" if interval.span is not None else ""
    if math.isnan(lo) or math.isnan(hi) or not math.isfinite(lo) or lo > hi:
        raise StlEvaluationError(
            f"ill-formed interval [{lo}, {hi}] of {type(node).__name__}{where}: need a finite lower bound <= upper bound"
        )
    if nonneg and lo < 0:
        raise StlEvaluationError(
            f"the interval [{lo}, {hi}] of {type(node).__name__}{where} has a negative lower bound; "
            "only eventually and always accept one"
        )
    return lo, hi


class _Builder:
    def __init__(self, rtamt: bool = False) -> None:
        self.rtamt = rtamt
        self.nodes: list[ast.Node] = []
        self.rows: list[tuple[int, int, int, float, float, int, int, int, int]] = []
        self.signals: dict[str, int] = {}
        self.tcode: list[int] = []
        self.targ: list[float] = []
        self.naux = 0
        self.nlaw = 0
        # common sub-formulas: equal nodes (structural equality, spans ignored) share a row
        self.rows_of: dict[ast.Node, int] = {}

    def term(self, t: ast.Node) -> None:
        if isinstance(t, ast.Const):
            self.tcode.append(T_CONST)
            self.targ.append(float(t.value))
        elif isinstance(t, ast.Signal):
            idx = self.signals.setdefault(t.name, len(self.signals))
            self.tcode.append(T_SIG)
            self.targ.append(float(idx))
        elif isinstance(t, ast.Arith):
            self.term(t.left)
            self.term(t.right)
            self.tcode.append(_ARITH[t.op])
            self.targ.append(0.0)
        elif isinstance(t, ast.Neg):
            self.term(t.arg)
            self.tcode.append(T_NEG)
            self.targ.append(0.0)
        elif isinstance(t, ast.Abs):
            self.term(t.arg)
            self.tcode.append(T_ABS)
            self.targ.append(0.0)
        elif type(t) in _FUNCTIONS:
            self.term(t.arg)  # type: ignore[attr-defined]
            self.tcode.append(_FUNCTIONS[type(t)])
            self.targ.append(0.0)
        elif isinstance(t, ast.Pow):
            self.term(t.base)
            self.term(t.exponent)
            self.tcode.append(T_POW)
            self.targ.append(0.0)
        else:
            raise StlEvaluationError(f"{type(t).__name__} is not a numeric term")

    def formula(self, node: ast.Node) -> int:
        node = _lower(node, self.rtamt)
        row = self.rows_of.get(node)
        if row is not None:
            return row
        row = self._formula(node)
        self.rows_of[node] = row
        return row

    def _formula(self, node: ast.Node) -> int:
        spec = OPS.get(type(node)) or (RTAMT_OPS.get(type(node)) if self.rtamt else None)
        if spec is None:
            raise StlEvaluationError(f"{type(node).__name__} is not a formula the engine evaluates")
        c1 = c2 = -1
        lo, hi, flag, ts, te, aux = 0.0, 0.0, 0, 0, 0, -1
        code = spec.code
        if code == OP_BOOL:
            lo = math.inf if node.value else -math.inf  # type: ignore[union-attr]
        elif code == OP_CMP:
            ts = len(self.tcode)
            # the atom's program computes left - right (eqs. 2-4)
            self.term(ast.Arith("-", node.left, node.right))  # type: ignore[union-attr]
            te = len(self.tcode)
            flag = _CMP[node.op]  # type: ignore[union-attr]
        elif code in (OP_NOT, OP_F, OP_G, OP_X, OP_O, OP_H, OP_Y):
            c1 = self.formula(node.arg)  # type: ignore[union-attr]
        else:  # binary
            c1 = self.formula(node.left)  # type: ignore[union-attr]
            c2 = self.formula(node.right)  # type: ignore[union-attr]
        if code in (OP_F, OP_G):
            lo, hi = _check_interval(node, node.interval, nonneg=False)  # type: ignore[union-attr]
        elif code in (OP_U, OP_O, OP_H, OP_S):
            lo, hi = _check_interval(node, node.interval, nonneg=True)  # type: ignore[union-attr]
        if code in (OP_X, OP_Y):
            flag = 1 if node.strong else 0  # type: ignore[union-attr]
        elif code in (OP_U, OP_S) and self.rtamt:
            flag = FLAG_RTAMT
        elif code == OP_ADIFF:
            flag = 1 if isinstance(node, ast.Xor) else 0
        if code in (OP_O, OP_H, OP_S) and math.isinf(hi):
            aux = self.naux
            self.naux += 1
        elif code == OP_S:
            # a bounded since keeps its window between steps: candidates' values and
            # indices, the gap deque (kernels._window_until)
            aux = self.naux
            self.naux += 3
        elif code in (OP_O, OP_H):
            # a bounded once / historically keeps its window's monotone deque between
            # steps (kernels._window_minmax)
            aux = self.naux
            self.naux += 1
        self.nodes.append(node)
        self.rows.append((code, c1, c2, lo, hi, flag, ts, te, aux, -1, -1))
        return len(self.nodes) - 1

    def law(self, shape: "Shape", node: ast.Node) -> int:
        # no pointwise disjunct: A is false (-inf), the neutral element of max
        c1 = self.formula(shape.a_node if shape.a_node is not None else ast.BoolConst(False))
        c2 = self.formula(shape.b_node)  # type: ignore[arg-type]
        c3 = self.formula(shape.u_node) if shape.u_node is not None else -1
        self.nodes.append(node)
        flag = _LAW_FLAGS[shape.inner, shape.rtamt]  # type: ignore[index]
        self.rows.append((OP_LAW, c1, c2, shape.lo, shape.hi, flag, 0, 0, -1, self.nlaw, c3))
        self.nlaw += 1
        return len(self.nodes) - 1

    def fused(self, formula: ast.Node) -> int:
        """The root of an every-prefix / online program: law conjuncts fused (OP_LAW)."""
        parts = decompose(formula, self.rtamt)
        if parts is None or all(shape is None or shape.inner is None for shape, _ in parts):
            return self.formula(formula)
        # law conjuncts sharing inner operator, interval and B run as one (merge_shapes)
        groups: dict[tuple, list[tuple[Shape, ast.Node]]] = {}
        items: list[tuple[Shape | None, ast.Node]] = []
        for shape, conj in parts:
            if shape is not None and shape.inner is not None:
                key = shape.group_key
                if key not in groups:
                    groups[key] = []
                    items.append((shape, conj))  # a placeholder, replaced below
                groups[key].append((shape, conj))
            else:
                items.append((None, conj))
        root = -1
        root_node: ast.Node | None = None
        for shape, conj in items:
            if shape is not None:
                members = groups[shape.group_key]
                label = members[0][1]
                for _, other in members[1:]:
                    label = ast.And(label, other)
                row = self.law(merge_shapes([m for m, _ in members])[0], label)
                conj = label
            else:
                row = self.formula(conj)
            if root < 0:
                root, root_node = row, conj
            else:
                root_node = ast.And(root_node, conj)  # type: ignore[arg-type]
                self.nodes.append(root_node)
                self.rows.append((OP_AND, root, row, 0.0, 0.0, 0, 0, 0, -1, -1, -1))
                root = len(self.nodes) - 1
        return root


def compile_many(formulas: list[ast.Node], rtamt: bool = False) -> tuple[Program, list[int]]:
    """One program holding several formulas (the root is the last one); also returns the
    row of each formula, so one offline pass gives every formula's signal. ``rtamt``: as
    for ``compile_program``."""
    b = _Builder(rtamt)
    rows = [b.formula(f) for f in formulas]
    return _finish(b), rows


def compile_program(formula: ast.Node, *, fuse_laws: bool = False, rtamt: bool = False) -> Program:
    """Flatten ``formula`` (kernel operators, plus ``Implies``/``Iff``) into a ``Program``.

    ``fuse_laws``: for an evaluation that reads the root at the first sample only
    (every prefix, online; truncated mode), replace each top-level conjunct of a law shape
    (``decompose``) by one ``OP_LAW`` node. Raises ``StlEvaluationError`` for ill-formed
    intervals or nodes the engine cannot run. ``rtamt``: rtamt 0.4.10's until, since, iff
    and xor (docs/semantics.md §6; pass ``normalize(formula, "rtamt")``).
    """
    b = _Builder(rtamt)
    limit = sys.getrecursionlimit()
    try:
        sys.setrecursionlimit(max(limit, 20_000))
        if fuse_laws:
            b.fused(formula)
        else:
            b.formula(formula)
    finally:
        sys.setrecursionlimit(limit)
    return _finish(b)


def _finish(b: _Builder) -> Program:
    rows = list(zip(*b.rows))

    def col(i: int, dtype: type) -> np.ndarray:
        arr = np.ascontiguousarray(np.array(rows[i], dtype=dtype))
        arr.setflags(write=False)
        return arr

    tcode = np.array(b.tcode or [0], dtype=np.int64)
    targ = np.array(b.targ or [0.0], dtype=np.float64)
    return Program(
        nodes=tuple(b.nodes),
        signals=tuple(b.signals),
        op=col(0, np.int64),
        c1=col(1, np.int64),
        c2=col(2, np.int64),
        lo=col(3, np.float64),
        hi=col(4, np.float64),
        flag=col(5, np.int64),
        tstart=col(6, np.int64),
        tend=col(7, np.int64),
        tcode=tcode,
        targ=targ,
        auxrow=col(8, np.int64),
        naux=b.naux,
        lawrow=col(9, np.int64),
        nlaw=b.nlaw,
        c3=col(10, np.int64),
    )


# --------------------------------------------------------------- law shapes


@dataclass(frozen=True)
class Shape:
    """One conjunct ``G (A | op[a,b] B)``: ``inner`` is "F", "G" or None (``G A``), or "U"
    for ``G (A | L U[a,b] B)`` (``u_node`` = L; ``rtamt``: rtamt's until, eq. 13r)."""

    a_node: ast.Node | None  # pointwise A (None: -inf, i.e. no pointwise disjunct)
    inner: str | None
    b_node: ast.Node | None
    lo: float
    hi: float
    u_node: ast.Node | None = None
    rtamt: bool = False

    @property
    def group_key(self) -> tuple:
        """Conjuncts with the same key differ in A only and merge (``merge_shapes``)."""
        return (self.inner, self.lo, self.hi, self.b_node, self.u_node, self.rtamt)


_LAW_FLAGS = {("G", False): LAW_G, ("G", True): LAW_G, ("F", False): LAW_F, ("F", True): LAW_F,
              ("U", False): LAW_U, ("U", True): LAW_U_RTAMT}


def _pointwise(node: ast.Node) -> bool:
    if isinstance(node, (ast.Compare, ast.BoolConst)):
        return True
    if isinstance(node, ast.Not):
        return _pointwise(node.arg)
    if isinstance(node, (ast.And, ast.Or, ast.Implies, ast.Iff, ast.Xor)):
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


def _body_shape(body: ast.Node, rtamt: bool = False) -> Shape | None:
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
    if isinstance(d, ast.Until) and _pointwise(d.left) and _pointwise(d.right):
        # G (A | L U[a,b] B): the law kernel of F[a,b] B and the clamp fold of
        # docs/engine.md §3a
        lo, hi = (0.0, math.inf) if d.interval is None else (float(d.interval.lo), float(d.interval.hi))
        if lo < 0 or lo > hi:
            return None
        return Shape(a_node, "U", d.right, lo, hi, d.left, rtamt)
    if isinstance(d, ast.Not) and isinstance(d.arg, (ast.Eventually, ast.Always)):
        dual = ast.Always if isinstance(d.arg, ast.Eventually) else ast.Eventually
        d = dual(ast.Not(d.arg.arg), d.arg.interval)
    if not isinstance(d, (ast.Eventually, ast.Always)) or not _pointwise(d.arg):
        return None
    lo, hi = (0.0, math.inf) if d.interval is None else (float(d.interval.lo), float(d.interval.hi))
    if lo < 0 or lo > hi:
        return None
    return Shape(a_node, "F" if isinstance(d, ast.Eventually) else "G", d.arg, lo, hi)


def decompose(formula: ast.Node, rtamt: bool = False) -> list[tuple[Shape | None, ast.Node]] | None:
    """Split a kernel formula into law-shaped conjuncts; None if its root is not a
    conjunction of unbounded ``always`` formulas. A conjunct that is not a law shape comes
    back as ``(None, conjunct)``. ``rtamt``: the formula is evaluated under
    ``semantics="rtamt"`` (an until conjunct takes rtamt's until)."""
    out: list[tuple[Shape | None, ast.Node]] = []
    for c in _flatten(formula, ast.And):
        if not isinstance(c, ast.Always) or not _unbounded(c.interval):
            return None
        for body in _flatten(c.arg, ast.And):
            shape = _body_shape(body, rtamt)
            out.append((shape, ast.Always(body)))
    return out


def merge_shapes(shapes: list[Shape]) -> list[Shape]:
    """Law conjuncts with the same inner operator, interval and B merged into one:
    G (A1 | F B) & G (A2 | F B) = G ((A1 & A2) | F B), because
    min(max(A1, M), max(A2, M)) = max(min(A1, A2), M) for every M (min distributes over
    max; exact in float64, ±inf included), likewise for an inner G and for G A (no inner
    operator). The prefix value of the conjunction is unchanged in both modes: the closed
    windows of interval mode depend on the interval alone. The 13-law LawBreaker file has
    24 law conjuncts in 4 groups (docs/engine.md §3)."""
    groups: dict[tuple, list[ast.Node | None]] = {}
    for shape in shapes:
        groups.setdefault(shape.group_key, []).append(shape.a_node)
    out = []
    for (inner, lo, hi, b_node, u_node, rtamt), a_nodes in groups.items():
        a_node: ast.Node | None = None
        if all(a is not None for a in a_nodes):  # a missing A is -inf, absorbing for min
            for a in a_nodes:
                a_node = a if a_node is None else ast.And(a_node, a)
        out.append(Shape(a_node, inner, b_node, lo, hi, u_node, rtamt))
    return out
