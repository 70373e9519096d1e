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
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from . import ast
from .errors import StlEvaluationError

__all__ = ["OpSpec", "OPS", "Program", "compile_program", "NEED_ALL", "NEED_FIRST"]

# opcodes (kernels.py switches on these; keep the two lists in step)
OP_BOOL, OP_CMP, OP_NOT, OP_AND, OP_OR, OP_F, OP_G, OP_X, OP_U, OP_O, OP_H, OP_Y, OP_S = range(13)
# postfix term codes
T_CONST, T_SIG, T_ADD, T_SUB, T_MUL, T_DIV, T_NEG, T_ABS = range(8)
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

FUTURE_WINDOW_OPS = (OP_F, OP_G, OP_U)
PAST_WINDOW_OPS = (OP_O, OP_H, OP_S)


def _lower(node: ast.Node) -> ast.Node:
    """Rewrite the two derived connectives (eq. 7, 8) so a raw AST can be compiled too;
    ``Spec.kernel`` has none left (``stlrobust.normalize`` removed them)."""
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
    auxiliary prefix-aggregate buffer used by unbounded past operators (-1 if none).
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

    def __len__(self) -> int:
        return len(self.nodes)

    @property
    def root(self) -> int:
        return len(self.nodes) - 1

    def need(self, root_need: int) -> np.ndarray:
        """For each node, whether its parents read every sample (``NEED_ALL``) or only the
        first (``NEED_FIRST``); connectives pass the root's need down, temporal operators
        read their operands at every sample."""
        need = np.full(len(self.nodes), NEED_ALL, dtype=np.int64)
        need[self.root] = root_need
        for i in range(self.root, -1, -1):
            pass_down = need[i] if self.op[i] in (OP_NOT, OP_AND, OP_OR) else NEED_ALL
            for c in (self.c1[i], self.c2[i]):
                if c >= 0:
                    need[c] = pass_down
        return need

    @cached_property
    def is_pointwise(self) -> np.ndarray:
        """True for nodes whose value at a sample depends on that sample alone."""
        pw = np.zeros(len(self.nodes), dtype=bool)
        for i, code in enumerate(self.op):
            if code in (OP_BOOL, OP_CMP):
                pw[i] = True
            elif code in (OP_NOT, OP_AND, OP_OR):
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
    def __init__(self) -> None:
        self.nodes: list[ast.Node] = []
        self.rows: list[tuple[int, int, int, float, float, int, int, int, int]] = []
        self.signals: dict[str, int] = {}
        self.tcode: list[int] = []
        self.targ: list[float] = []
        self.naux = 0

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
        else:
            raise StlEvaluationError(f"{type(t).__name__} is not a numeric term")

    def formula(self, node: ast.Node) -> int:
        node = _lower(node)
        spec = OPS.get(type(node))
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
        if code in (OP_O, OP_H, OP_S) and math.isinf(hi):
            aux = self.naux
            self.naux += 1
        self.nodes.append(node)
        self.rows.append((code, c1, c2, lo, hi, flag, ts, te, aux))
        return len(self.nodes) - 1


def compile_program(formula: ast.Node) -> Program:
    """Flatten ``formula`` (kernel operators, plus ``Implies``/``Iff``) into a ``Program``.

    Raises ``StlEvaluationError`` for ill-formed intervals or nodes the engine cannot run.
    """
    b = _Builder()
    import sys

    limit = sys.getrecursionlimit()
    try:
        sys.setrecursionlimit(max(limit, 20_000))
        b.formula(formula)
    finally:
        sys.setrecursionlimit(limit)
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
    )
