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
    """The buffers of one incremental evaluation (capacity ``cap`` samples).

    Every array lives in one of two flat buffers, ``packed_int`` (int64) and
    ``packed_float`` (float64), laid out by ``pack_layout``; the attributes are views into
    them. ``kernels.run_packed`` takes the two buffers instead of 30-odd arrays, which is
    what a per-sample call costs (numba unboxes every array argument)."""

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
    packed_int: np.ndarray | None = None
    packed_float: np.ndarray | None = None

    @classmethod
    def allocate(cls, prog: Program, cap: int, *, root_need: int, mode: int) -> "EngineState":
        nplanes = 2 if mode == 1 else 1
        # the template holds the program, the needs and the initial state
        I, nfloat, fold0 = _template(prog, cap, nplanes, mode, root_need)
        st, _ = _views(prog, I, np.empty(nfloat), nplanes, mode)
        st.fold[...] = fold0
        st.LFS[:, 0] = np.inf
        return st

    def grow(self, cap: int) -> None:
        """Enlarge the per-sample buffers to ``cap`` samples, keeping their contents."""
        I, nfloat, _ = _template(self.prog, cap, self.nplanes, self.mode, NEED_ALL)
        new, _ = _views(self.prog, I, np.empty(nfloat), self.nplanes, self.mode)
        for name in ("need", "fin", "auxfin", "foldpos", "fold", "LS", "LFS"):
            getattr(new, name)[...] = getattr(self, name)
        for name in ("W", "aux", "LI", "LF"):
            old = getattr(self, name)
            getattr(new, name)[..., : old.shape[-1]] = old
        for name in _STATE_FIELDS:
            setattr(self, name, getattr(new, name))

    def bind(self, sig: np.ndarray, time: np.ndarray) -> tuple:
        """The arguments of ``kernels.run`` before (k0, k1, out) (rebind after ``grow``)."""
        p = self.prog
        return (p.op, p.c1, p.c2, p.lo, p.hi, p.flag, self.need, p.tstart, p.tend, p.tcode, p.targ, p.auxrow,
                p.lawrow, sig, time, self.W, self.aux, self.fin, self.auxfin, self.fold, self.foldpos, self.mode,
                self.dq, self.tmp, self.stack, self.LI, self.LF, self.LS, self.LFS)

    def run(self, sig: np.ndarray, time: np.ndarray, k0: int, k1: int, out: np.ndarray) -> None:
        """Steps k0 .. k1 - 1 (kernels.run); out[k - k0] = the root at the first sample."""
        from .kernels import run_packed

        run_packed(self.packed_int, self.packed_float, sig, time, k0, k1, out)


# the arrays of the packed layout, in the order kernels.run_packed reads their offsets
PACK_INT = ("op", "c1", "c2", "flag", "need", "tstart", "tend", "tcode", "auxrow", "lawrow",
            "fin", "auxfin", "foldpos", "dq", "LI", "LS")
PACK_FLOAT = ("lo", "hi", "targ", "W", "aux", "fold", "tmp", "stack", "LF", "LFS")
_STATE_FIELDS = ("need", "W", "aux", "fin", "auxfin", "fold", "foldpos", "dq", "tmp", "stack", "LI", "LF", "LS",
                 "LFS", "packed_int", "packed_float")


def _shapes(prog: Program, cap: int, nplanes: int) -> tuple[dict[str, tuple], dict[str, tuple]]:
    from .kernels import LS_SIZE

    nn = len(prog)
    naux = max(prog.naux, 1)
    nlaw = max(prog.nlaw, 1)
    lcap = cap + 1 if prog.nlaw else 1
    ntc = len(prog.tcode)
    ints = {
        "op": (nn,), "c1": (nn,), "c2": (nn,), "flag": (nn,), "need": (nn,), "tstart": (nn,), "tend": (nn,),
        "tcode": (ntc,), "auxrow": (nn,), "lawrow": (nn,), "fin": (nn,), "auxfin": (nn,), "foldpos": (nn,),
        "dq": (cap + 1,), "LI": (nlaw, 4, lcap), "LS": (nlaw, LS_SIZE),
    }
    floats = {
        "lo": (nn,), "hi": (nn,), "targ": (ntc,), "W": (nplanes, nn, cap), "aux": (nplanes, naux, cap),
        "fold": (nplanes, nn, 2), "tmp": (cap + 2,), "stack": (ntc + 2,), "LF": (nlaw, 5, lcap), "LFS": (nlaw, 1),
    }
    return ints, floats


def _size(shape: tuple) -> int:
    out = 1
    for d in shape:
        out *= d
    return out


_TEMPLATES: dict[tuple, tuple] = {}
# int arrays with one entry per sample (left uninitialised: the kernels write before reading)
_PER_SAMPLE = ("dq", "LI")


def _template(prog: Program, cap: int, nplanes: int, mode: int, root_need: int) -> tuple[np.ndarray, int, np.ndarray]:
    """The packed int64 buffer of a fresh state (header, program arrays, needs, zeroed
    frontiers, empty law states), the float buffer's size and the initial folds; cached per
    program, capacity and mode (an online monitor or a prefix pass allocates often)."""
    key = (id(prog), cap, nplanes, mode, root_need)
    hit = _TEMPLATES.get(key)
    if hit is not None and hit[0] is prog:
        I = np.empty(hit[2], dtype=np.int64)
        I[: hit[1].shape[0]] = hit[1]
        return I, hit[3], hit[4]
    from . import kernels as K

    ints, floats = _shapes(prog, cap, nplanes)
    nn = len(prog)
    I = np.zeros(K.PH_SIZE + sum(_size(ints[n]) for n in PACK_INT), dtype=np.int64)
    naux = max(prog.naux, 1)
    nlaw = max(prog.nlaw, 1)
    lcap = cap + 1 if prog.nlaw else 1
    ntc = len(prog.tcode)
    I[[K.PH_NN, K.PH_NPLANES, K.PH_CAP, K.PH_MODE, K.PH_NAUX, K.PH_NLAW, K.PH_LCAP, K.PH_NTC, K.PH_NSTACK]] = (
        nn, nplanes, cap, mode, naux, nlaw, lcap, ntc, ntc + 2)
    # in memory the per-sample arrays come last: the template keeps only what precedes them
    pos = K.PH_SIZE
    for name in sorted(PACK_INT, key=lambda name: name in _PER_SAMPLE):
        I[K.PH_SIZES + PACK_INT.index(name)] = pos
        pos += _size(ints[name])
    head = int(I[K.PH_SIZES + PACK_INT.index(_PER_SAMPLE[0])])
    pos = 0
    for j, name in enumerate(PACK_FLOAT):
        I[K.PH_SIZES + K.PACK_NINT + j] = pos
        pos += _size(floats[name])
    nfloat = max(pos, 1)
    st, views = _views(prog, I, np.empty(nfloat), nplanes, mode)
    for name in ("op", "c1", "c2", "flag", "tstart", "tend", "tcode", "auxrow", "lawrow"):
        views[name][...] = getattr(prog, name)
    # offline: every row at every sample (a program may hold several formulas)
    st.need[:] = prog.need(root_need) if root_need != NEED_ALL else NEED_ALL
    K.law_state_init(st.LS, np.empty((nlaw, 1)))
    fold0 = np.empty((nplanes, nn, 2))
    fold0[:, :, 0] = np.where(prog.op == OP_G, np.inf, -np.inf)[None, :]
    fold0[:, :, 1] = np.inf
    small = I[:head].copy()
    small.setflags(write=False)
    if len(_TEMPLATES) > 64:
        _TEMPLATES.clear()
    _TEMPLATES[key] = (prog, small, I.shape[0], nfloat, fold0)
    return I, nfloat, fold0


def _views(prog: Program, I: np.ndarray, Fb: np.ndarray, nplanes: int, mode: int) -> tuple[EngineState, dict]:
    """An ``EngineState`` whose arrays are views into the packed buffers I and Fb (the
    program's float arrays copied into Fb), and every view by name."""
    from . import kernels as K

    ints, floats = _shapes(prog, int(I[K.PH_CAP]), nplanes)
    views: dict[str, np.ndarray] = {}
    for j, name in enumerate(PACK_INT):
        at = int(I[K.PH_SIZES + j])
        views[name] = I[at : at + _size(ints[name])].reshape(ints[name])
    for j, name in enumerate(PACK_FLOAT):
        at = int(I[K.PH_SIZES + K.PACK_NINT + j])
        views[name] = Fb[at : at + _size(floats[name])].reshape(floats[name])
    for name in ("lo", "hi", "targ"):
        views[name][...] = getattr(prog, name)
    st = EngineState(
        prog=prog, need=views["need"], mode=mode, nplanes=nplanes, W=views["W"], aux=views["aux"],
        fin=views["fin"], auxfin=views["auxfin"], fold=views["fold"], foldpos=views["foldpos"], dq=views["dq"],
        tmp=views["tmp"], stack=views["stack"], LI=views["LI"], LF=views["LF"], LS=views["LS"], LFS=views["LFS"],
        packed_int=I, packed_float=Fb,
    )
    return st, views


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
