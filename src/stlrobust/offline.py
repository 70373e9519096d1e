"""Offline robustness: ρ(φ, w, t) at every sample of a whole trace (eqs. 1-17).

The whole trace is one prefix (k = n - 1), so offline evaluation is a single step of the
incremental evaluator of ``kernels`` with nothing final yet: every node is computed over
all samples, children first, in O(n) per node (bounded until and since included: the
streaming window maximum of ``kernels._window_until``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import ast, kernels, tier
from .errors import StlEvaluationError, TraceError
from .program import NEED_ALL, NEED_FIRST, OP_G, OP_LAW, Program, compile_program
from .trace import Trace

__all__ = ["robustness", "robustness_signal", "program_of", "rtamt_view", "RtamtKernel", "EngineState"]

MODES = ("truncated", "interval")


def mode_code(mode: str) -> int:
    from .kernels import MODE_INTERVAL, MODE_TRUNCATED

    if mode == "truncated":
        return MODE_TRUNCATED
    if mode == "interval":
        return MODE_INTERVAL
    raise StlEvaluationError(f"unknown mode {mode!r}: expected one of {', '.join(MODES)}")


class RtamtKernel:
    """A formula under ``semantics="rtamt"`` (docs/semantics.md §6): ``kernel`` is
    ``normalize(formula, "rtamt")``, which keeps iff and xor, and its program evaluates
    until, since, iff and xor as rtamt 0.4.10 does. Built by ``rtamt_view``."""

    __slots__ = ("kernel", "signals", "source")
    rtamt = True

    def __init__(self, kernel: ast.Node, source: Any) -> None:
        self.kernel = kernel
        self.source = source
        self.signals = getattr(source, "signals", frozenset())


_RTAMT_DEPARTS = (ast.Until, ast.Since, ast.Iff, ast.Xor)


def rtamt_view(spec_or_formula: Any) -> Any:
    """What ``semantics="rtamt"`` evaluates: an ``RtamtKernel`` when the formula has an
    operator on which rtamt departs from the textbook (until, since, iff, xor), otherwise
    the spec or formula itself (the numbers are the same, so every fast path applies)."""
    if isinstance(spec_or_formula, RtamtKernel):
        return spec_or_formula
    cached = _RTAMT_VIEWS.get(id(spec_or_formula))
    if cached is not None and cached[0] is spec_or_formula:
        return cached[1]
    from .normalize import normalize

    formula = getattr(spec_or_formula, "formula", spec_or_formula)
    if not isinstance(formula, ast.Node):
        raise StlEvaluationError(f"expected a Spec or an ast formula, got {type(spec_or_formula).__name__}")
    kernel = normalize(formula, "rtamt")
    stack, departs = [kernel], False
    while stack and not departs:
        node = stack.pop()
        departs = isinstance(node, _RTAMT_DEPARTS)
        stack.extend(c for c in ast.children(node) if isinstance(c, ast.FORMULA_NODES))
    view = RtamtKernel(kernel, spec_or_formula) if departs else spec_or_formula
    if len(_RTAMT_VIEWS) > 512:
        _RTAMT_VIEWS.clear()
    _RTAMT_VIEWS[id(spec_or_formula)] = (spec_or_formula, view)
    return view


_RTAMT_VIEWS: dict[int, tuple[Any, Any]] = {}


def program_of(spec_or_formula: Any, *, fused: bool = False) -> Program:
    """The (cached) program of a ``Spec`` or a formula; ``fused=True`` gives the
    every-prefix / online program with its law conjuncts fused (``OP_LAW``). An
    ``RtamtKernel`` gives rtamt 0.4.10's program (``compile_program(..., rtamt=True)``)."""
    formula = getattr(spec_or_formula, "kernel", spec_or_formula)
    if not isinstance(formula, ast.Node):
        raise StlEvaluationError(f"expected a Spec or an ast formula, got {type(spec_or_formula).__name__}")
    rtamt = isinstance(spec_or_formula, RtamtKernel)
    key = (id(formula), fused, rtamt)
    cache = _PROGRAMS.get(key)
    if cache is not None and cache[0] is formula:
        return cache[1]
    prog = compile_program(formula, fuse_laws=fused, rtamt=rtamt)
    if len(_PROGRAMS) > 512:
        _PROGRAMS.clear()
    _PROGRAMS[key] = (formula, prog)
    return prog


_PROGRAMS: dict[tuple[int, bool, bool], tuple[ast.Node, Program]] = {}


def signal_matrix(prog: Program, trace: Trace) -> np.ndarray:
    """The trace's signals in program order, as a (n_signals, n) float64 array."""
    if not isinstance(trace, Trace):
        raise TraceError(f"expected a stlrobust.Trace, got {type(trace).__name__}")
    trace.require(prog.signals)
    n = len(trace)
    if not prog.signals:
        return np.zeros((1, n))
    return np.ascontiguousarray(np.stack([trace[name] for name in prog.signals]))


class EngineState:
    """The buffers of one incremental evaluation (capacity ``cap`` samples).

    Everything lives in two flat buffers, ``packed_int`` (int64) and ``packed_float``
    (float64), with a header of sizes and offsets (``kernels.PH_*``); the attributes are
    views into them. ``kernels.run_packed(I, F, sig, t, k0, k1, out)`` takes the two
    buffers instead of 30-odd arrays (numba unboxes every array argument of a call). The
    per-node program and state are two node tables, ``T`` (int: opcode, children, needs,
    frontiers, law scalars; columns ``kernels.TC_*`` / ``LS_*``) and ``FB`` (float: bounds,
    folds, law minima; ``kernels.FC_*``). A *streaming* state (``stream=True``, the online
    monitor) also holds the samples themselves (``time``, ``sig``) and an ``out`` row, so
    that ``kernels.step`` takes a sample and nothing else."""

    def __init__(self, prog: Program, mode: int, nplanes: int, I: np.ndarray, Fb: np.ndarray, root_need: int) -> None:
        self.prog = prog
        self.mode = mode
        self.nplanes = nplanes
        self.root_need = root_need
        self._bind(I, Fb)

    def _bind(self, I: np.ndarray, Fb: np.ndarray) -> None:
        from . import kernels as K

        self.packed_int = I
        self.packed_float = Fb
        ints, floats = _shapes(self.prog, int(I[K.PH_CAP]), self.nplanes, int(I[K.PH_NSIG]))
        for j, name in enumerate(PACK_INT):
            at = int(I[K.PO_T + j])
            setattr(self, name, I[at : at + _size(ints[name])].reshape(ints[name]))
        for j, name in enumerate(PACK_FLOAT):
            at = int(I[K.PO_FB + j])
            setattr(self, name, Fb[at : at + _size(floats[name])].reshape(floats[name]))

    # the node tables' columns, as views (lawshape resets the frontiers of a state)
    @property
    def need(self) -> np.ndarray:
        from .kernels import TC_NEED

        return self.T[:, TC_NEED]

    @property
    def fin(self) -> np.ndarray:
        from .kernels import TC_FIN

        return self.T[:, TC_FIN]

    @property
    def auxfin(self) -> np.ndarray:
        from .kernels import TC_AUXFIN

        return self.T[:, TC_AUXFIN]

    @property
    def foldpos(self) -> np.ndarray:
        from .kernels import TC_FOLDPOS

        return self.T[:, TC_FOLDPOS]

    @property
    def length(self) -> int:
        """Samples a streaming state holds (``kernels.step`` advances it)."""
        from .kernels import PH_K

        return int(self.packed_int[PH_K])

    @length.setter
    def length(self, k: int) -> None:
        from .kernels import PH_K

        self.packed_int[PH_K] = k

    @classmethod
    def allocate(cls, prog: Program, cap: int, *, root_need: int, mode: int, stream: bool = False) -> "EngineState":
        nplanes = 2 if mode == 1 else 1
        nsig = max(len(prog.signals), 1) if stream else 0
        # the templates hold the header, the program, the needs and the initial state
        I, Fb = _template(prog, cap, nplanes, mode, root_need, nsig)
        return cls(prog, mode, nplanes, I, Fb, root_need)

    def clear(self) -> None:
        """Back to the initial state, keeping the buffers (and their capacity): a monitor
        restarted for a new trace reuses memory it has already touched."""
        from . import kernels as K

        I = self.packed_int
        _, ihead, fhead, _, _ = _template_of(self.prog, int(I[K.PH_CAP]), self.nplanes, self.mode, self.root_need,
                                             int(I[K.PH_NSIG]))
        I[: ihead.shape[0]] = ihead
        self.packed_float[: fhead.shape[0]] = fhead

    def grow(self, cap: int) -> None:
        """Enlarge the per-sample buffers to ``cap`` samples, keeping their contents."""
        from . import kernels as K

        old = {name: getattr(self, name) for name in PACK_INT + PACK_FLOAT}
        I, Fb = _template(self.prog, cap, self.nplanes, self.mode, self.root_need, int(self.packed_int[K.PH_NSIG]))
        I[K.PH_K : K.PH_STATUS_ARG + 1] = self.packed_int[K.PH_K : K.PH_STATUS_ARG + 1]
        self._bind(I, Fb)
        for name in ("T", "FB"):
            getattr(self, name)[...] = old[name]
        for name in ("W", "aux", "LI", "LF", "time", "sig"):
            getattr(self, name)[..., : old[name].shape[-1]] = old[name]

    def run(self, sig: np.ndarray, time: np.ndarray, k0: int, k1: int, out: np.ndarray) -> None:
        """Steps k0 .. k1 - 1 (kernels.run_packed); out[k - k0] = the root at the first sample."""
        work = max(k1 - k0, 1) * len(self.prog) * self.nplanes
        tier.call(work, kernels, "run_packed", self.packed_int, self.packed_float, sig, time, k0, k1, out)


# the regions of the packed layout, in the order of the offsets kernels.PO_* (int ones
# first); the per-sample ones come last in each buffer (a template keeps only the rest)
PACK_INT = ("T", "tcode", "LI")
PACK_FLOAT = ("FB", "targ", "stack", "out", "W", "aux", "tmp", "LF", "time", "sig")


def _shapes(prog: Program, cap: int, nplanes: int, nsig: int) -> tuple[dict[str, tuple], dict[str, tuple]]:
    from . import kernels as K

    nn = len(prog)
    naux = max(prog.naux, 1)
    nlaw = max(prog.nlaw, 1)
    lcap = cap + 1 if prog.nlaw else 1
    ntc = len(prog.tcode)
    ints = {"T": (nn, K.T_COLS), "tcode": (ntc,), "LI": (nlaw, K.LI_ROWS, lcap)}
    floats = {
        "FB": (nn, K.FB_COLS), "targ": (ntc,), "stack": (ntc + 2,), "out": (1, nplanes), "W": (nplanes, nn, cap),
        "aux": (nplanes, naux, cap), "tmp": (4 * (cap + 2),), "LF": (nlaw, K.LF_ROWS, lcap), "time": (cap if nsig else 0,),
        "sig": (nsig, cap if nsig else 0),
    }
    return ints, floats


def _size(shape: tuple) -> int:
    out = 1
    for d in shape:
        out *= d
    return out


_TEMPLATES: dict[tuple, tuple] = {}


def _template(prog: Program, cap: int, nplanes: int, mode: int, root_need: int, nsig: int) -> tuple[np.ndarray, np.ndarray]:
    """Fresh packed buffers: the header, program, needs, zeroed frontiers, initial folds
    and empty law states copied from a template cached per program, capacity, mode and
    need (an online monitor or a prefix pass allocates often); the per-sample regions are
    left uninitialised (the kernels write before they read)."""
    _, ihead, fhead, nint, nfloat = _template_of(prog, cap, nplanes, mode, root_need, nsig)
    I = np.empty(nint, dtype=np.int64)
    I[: ihead.shape[0]] = ihead
    Fb = np.empty(nfloat)
    Fb[: fhead.shape[0]] = fhead
    return I, Fb


def _is_law_tree(prog: Program, bulk: np.ndarray) -> bool:
    """Is every row pointwise and read everywhere (``bulk``), a fused law row, or a
    not / and / or read at the first sample whose operands are law rows or such
    connectives? Then a step needs no per-sample loop (``kernels._law_tree``)."""
    from .program import OP_AND, OP_LAW, OP_NOT, OP_OR

    if not prog.nlaw:
        return False
    tree = np.zeros(len(prog), dtype=bool)
    for i, code in enumerate(prog.op):
        if code == OP_LAW:
            tree[i] = True
        elif bulk[i]:
            continue
        elif code in (OP_NOT, OP_AND, OP_OR) and all(tree[c] for c in (prog.c1[i], prog.c2[i]) if c >= 0):
            tree[i] = True
        else:
            return False
    return bool(tree[prog.root])


def _template_of(prog: Program, cap: int, nplanes: int, mode: int, root_need: int, nsig: int) -> tuple:
    key = (id(prog), cap, nplanes, mode, root_need, nsig)
    hit = _TEMPLATES.get(key)
    if hit is None or hit[0] is not prog:
        hit = _build_template(prog, cap, nplanes, mode, root_need, nsig)
        if len(_TEMPLATES) > 64:
            _TEMPLATES.clear()
        _TEMPLATES[key] = hit
    return hit


def _build_template(prog: Program, cap: int, nplanes: int, mode: int, root_need: int, nsig: int) -> tuple:
    from . import kernels as K

    ints, floats = _shapes(prog, cap, nplanes, nsig)
    nn = len(prog)
    I = np.zeros(K.PH_SIZE + sum(_size(ints[n]) for n in PACK_INT), dtype=np.int64)
    I[[K.PH_NN, K.PH_NPLANES, K.PH_CAP, K.PH_MODE, K.PH_NAUX, K.PH_NLAW, K.PH_LAWS, K.PH_LCAP, K.PH_NTC, K.PH_NSIG]] = (
        nn, nplanes, cap, mode, max(prog.naux, 1), max(prog.nlaw, 1), prog.nlaw, ints["LI"][2], len(prog.tcode), nsig)
    pos = K.PH_SIZE
    for j, name in enumerate(PACK_INT):
        I[K.PO_T + j] = pos
        pos += _size(ints[name])
    pos = 0
    for j, name in enumerate(PACK_FLOAT):
        I[K.PO_FB + j] = pos
        pos += _size(floats[name])
    Fb = np.zeros(max(pos, 1))
    st = EngineState(prog, mode, nplanes, I, Fb, root_need)
    T, FB = st.T, st.FB
    T[:, K.TC_OP] = prog.op
    T[:, K.TC_C1] = prog.c1
    T[:, K.TC_C2] = prog.c2
    T[:, K.TC_FLAG] = prog.flag
    # an atom's code as positions in I; its arguments sit at the same positions + dta in F
    T[:, K.TC_TS] = prog.tstart + I[K.PO_TCODE]
    T[:, K.TC_TE] = prog.tend + I[K.PO_TCODE]
    T[:, K.TC_AUX] = prog.auxrow
    T[:, K.TC_LAW] = prog.lawrow
    T[:, K.TC_C3] = prog.c3
    for p in range(2):
        T[:, K.TC_SS + K.SS_COLS * p + K.SS_NEXT] = -1  # no since window to resume
    st.tcode[:] = prog.tcode
    st.targ[:] = prog.targ
    # offline: every row at every sample (a program may hold several formulas)
    need = prog.need(root_need) if root_need != NEED_ALL else np.full(nn, NEED_ALL, dtype=np.int64)
    T[:, K.TC_NEED] = need
    T[:, K.TC_BULK] = prog.is_pointwise & (need != NEED_FIRST)
    I[K.PH_LAWTREE] = _is_law_tree(prog, T[:, K.TC_BULK])
    FB[:, K.FC_LO] = prog.lo
    FB[:, K.FC_HI] = prog.hi
    K.law_state_init(T, FB)
    for p in range(nplanes):
        FB[:, K.FC_FOLD + 2 * p] = np.where(prog.op == OP_G, np.inf, -np.inf)
        FB[:, K.FC_FOLD + 2 * p + 1] = np.inf
    # an until law row's clamp starts as the constant +inf (kernels.until_fold)
    law = prog.op == OP_LAW
    FB[law, K.FC_FOLD] = np.inf
    FB[law, K.FC_FOLD + 1] = np.inf
    ihead = I[: int(I[K.PO_LI])].copy()
    fhead = Fb[: int(I[K.PO_W])].copy()
    ihead.setflags(write=False)
    fhead.setflags(write=False)
    return (prog, ihead, fhead, I.shape[0], Fb.shape[0])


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
