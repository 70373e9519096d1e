"""Offline robustness: ρ(φ, w, t) at every sample of a whole trace (eqs. 1-17).

The whole trace is one prefix (k = n - 1), so offline evaluation is a single step of the
incremental evaluator of ``kernels`` with nothing final yet: every node is computed over
all samples, children first, in O(n) per node (O(n·window) for a bounded until / since).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from . import ast
from .errors import StlEvaluationError, TraceError
from .program import NEED_ALL, NEED_FIRST, OP_G, Program, compile_program
from .trace import Trace

__all__ = ["robustness", "robustness_signal", "program_of", "EngineState"]

MODES = ("truncated", "interval")


def mode_code(mode: str) -> int:
    from .kernels import MODE_INTERVAL, MODE_TRUNCATED

    if mode == "truncated":
        return MODE_TRUNCATED
    if mode == "interval":
        return MODE_INTERVAL
    raise StlEvaluationError(f"unknown mode {mode!r}: expected one of {', '.join(MODES)}")


def program_of(spec_or_formula: Any, *, fused: bool = False) -> Program:
    """The (cached) program of a ``Spec`` or a formula; ``fused=True`` gives the
    every-prefix / online program with its law conjuncts fused (``OP_LAW``)."""
    formula = getattr(spec_or_formula, "kernel", spec_or_formula)
    if not isinstance(formula, ast.Node):
        raise StlEvaluationError(f"expected a Spec or an ast formula, got {type(spec_or_formula).__name__}")
    key = (id(formula), fused)
    cache = _PROGRAMS.get(key)
    if cache is not None and cache[0] is formula:
        return cache[1]
    prog = compile_program(formula, fuse_laws=fused)
    if len(_PROGRAMS) > 512:
        _PROGRAMS.clear()
    _PROGRAMS[key] = (formula, prog)
    return prog


_PROGRAMS: dict[tuple[int, bool], tuple[ast.Node, Program]] = {}


def signal_matrix(prog: Program, trace: Trace) -> np.ndarray:
    """The trace's signals in program order, as a (n_signals, n) float64 array."""
    if not isinstance(trace, Trace):
        raise TraceError(f"expected a stlrobust.Trace, got {type(trace).__name__}")
    trace.require(prog.signals)
    n = len(trace)
    if not prog.signals:
        return np.zeros((1, n))
    return np.ascontiguousarray(np.stack([trace[name] for name in prog.signals]))


@dataclass
class EngineState:
    """The buffers of one incremental evaluation (capacity ``cap`` samples)."""

    prog: Program
    need: np.ndarray
    mode: int
    nplanes: int
    W: np.ndarray
    aux: np.ndarray
    fin: np.ndarray
    auxfin: np.ndarray
    fold: np.ndarray
    foldpos: np.ndarray
    dq: np.ndarray
    tmp: np.ndarray
    stack: np.ndarray
    LI: np.ndarray
    LF: np.ndarray
    LS: np.ndarray
    LFS: np.ndarray

    @classmethod
    def allocate(cls, prog: Program, cap: int, *, root_need: int, mode: int) -> "EngineState":
        from .kernels import LS_SIZE, law_state_init

        nn = len(prog)
        nplanes = 2 if mode == 1 else 1
        fold = np.empty((nplanes, nn, 2))
        fold[:, :, 0] = np.where(prog.op == OP_G, np.inf, -np.inf)[None, :]
        fold[:, :, 1] = np.inf
        nlaw = max(prog.nlaw, 1)
        LS = np.empty((nlaw, LS_SIZE), dtype=np.int64)
        LFS = np.empty((nlaw, 1))
        law_state_init(LS, LFS)
        lcap = cap + 1 if prog.nlaw else 1
        return cls(
            prog=prog,
            # offline: every row at every sample (a program may hold several formulas)
            need=prog.need(root_need) if root_need != NEED_ALL else np.full(nn, NEED_ALL, dtype=np.int64),
            mode=mode,
            nplanes=nplanes,
            W=np.empty((nplanes, nn, cap)),
            aux=np.empty((nplanes, max(prog.naux, 1), cap)),
            fin=np.zeros(nn, dtype=np.int64),
            auxfin=np.zeros(nn, dtype=np.int64),
            fold=fold,
            foldpos=np.zeros(nn, dtype=np.int64),
            dq=np.empty(cap + 1, dtype=np.int64),
            tmp=np.empty(cap + 2),
            stack=np.empty(len(prog.tcode) + 2),
            LI=np.empty((nlaw, 4, lcap), dtype=np.int64),
            LF=np.empty((nlaw, 5, lcap)),
            LS=LS,
            LFS=LFS,
        )

    def grow(self, cap: int) -> None:
        """Enlarge the per-sample buffers to ``cap`` samples, keeping their contents."""

        def bigger(arr: np.ndarray, size: int) -> np.ndarray:
            out = np.empty(arr.shape[:-1] + (size,), dtype=arr.dtype)
            out[..., : arr.shape[-1]] = arr
            return out

        self.W = bigger(self.W, cap)
        self.aux = bigger(self.aux, cap)
        if self.prog.nlaw:
            self.LI = bigger(self.LI, cap + 1)
            self.LF = bigger(self.LF, cap + 1)
        self.dq = np.empty(cap + 1, dtype=np.int64)
        self.tmp = np.empty(cap + 2)

    def bind(self, sig: np.ndarray, time: np.ndarray) -> tuple:
        """The arguments of ``kernels.run`` before (k0, k1, out), gathered once (the online
        monitor calls ``run`` per sample; rebind after ``grow``)."""
        p = self.prog
        return (p.op, p.c1, p.c2, p.lo, p.hi, p.flag, self.need, p.tstart, p.tend, p.tcode, p.targ, p.auxrow,
                p.lawrow, sig, time, self.W, self.aux, self.fin, self.auxfin, self.fold, self.foldpos, self.mode,
                self.dq, self.tmp, self.stack, self.LI, self.LF, self.LS, self.LFS)

    def run(self, sig: np.ndarray, time: np.ndarray, k0: int, k1: int, out: np.ndarray) -> None:
        """Steps k0 .. k1 - 1 (kernels.run); out[k - k0] = the root at the first sample."""
        from .kernels import run

        run(*self.bind(sig, time), k0, k1, out)


def evaluate_all(prog: Program, trace: Trace, mode: int = 0) -> EngineState:
    """One step at k = n - 1 with every node needed at every sample: offline values."""
    sig = signal_matrix(prog, trace)
    n = len(trace)
    st = EngineState.allocate(prog, n, root_need=NEED_ALL, mode=mode)
    st.run(sig, trace.time, n - 1, n, np.empty((1, st.nplanes)))
    return st


def robustness_signal(spec: Any, trace: Trace, **kwargs: Any) -> np.ndarray:
    """ρ(φ, trace, t_i) for every sample i (eqs. 1-17), a float64 array of length n.

    Windows are cut at the end of the trace (the truncated semantics of eq. 9): an
    eventually with no sample left in its window is -inf, an always +inf.
    """
    _no_options(kwargs, "robustness_signal")
    prog = program_of(spec)
    st = evaluate_all(prog, trace)
    out = st.W[0, prog.root, : len(trace)].copy()
    return out


def robustness(spec: Any, trace: Trace, **kwargs: Any) -> float:
    """ρ(φ, trace) at the first sample (offline), a float (may be ±inf)."""
    _no_options(kwargs, "robustness")
    # only the first sample of the root is read: one step at k = n - 1 with the root marked
    # NEED_FIRST folds a top-level always instead of sliding it over every sample
    prog = program_of(spec)
    sig = signal_matrix(prog, trace)
    n = len(trace)
    st = EngineState.allocate(prog, n, root_need=NEED_FIRST, mode=0)
    out = np.empty((1, 1))
    st.run(sig, trace.time, n - 1, n, out)
    return float(out[0, 0])


def _no_options(kwargs: dict[str, Any], what: str) -> None:
    if kwargs:
        raise StlEvaluationError(f"{what}() got unexpected option(s) {', '.join(sorted(kwargs))}")
