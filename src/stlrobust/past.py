"""``PastMonitor``: the robustness of several past-time formulas at every new sample.

A past-time formula (atoms, ``not``/``and``/``or``, ``previous``, ``once``,
``historically``, ``since``) has a value at sample k that depends on samples 0..k only, so
it is final as soon as sample k is seen. ``PastMonitor`` evaluates a set of such formulas
incrementally, one sample per ``update``, with a persistent O(1)-amortised state per
formula node (docs/past.md)::

    import stlrobust as stl
    mon = stl.PastMonitor(["once[0, 2] (speed > 50)", "(gap > 2) since (light == 1)"])
    mon.signals                       # ('speed', 'gap', 'light'): the order of the values
    mon.update(0.0, [40.0, 3.0, 1.0]) # array([ρ_0, ρ_1]) at this sample
    mon.evaluate(times, columns)      # (n, 2): the same for a whole run, one batch

The values are those of ``Spec.robustness_signal`` for the trace seen so far (eqs. 1-17 of
docs/semantics.md), sample by sample: a test checks this differentially. Equal
sub-formulas of different formulas are evaluated once (the op table of
``stlrobust.program`` is a DAG).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from . import ast
from . import past_kernels as pk
from . import tier
from .errors import Diagnostic, StlCheckError, StlError, StlEvaluationError, TraceError
from .errors import shown_value as _shown

__all__ = ["PastMonitor"]

_FUTURE = {ast.Always: "always", ast.Eventually: "eventually", ast.Next: "next", ast.Until: "until"}
_MIN_RING = 8  # samples kept per node at first (a power of two; grows by doubling)


def _formula(item: Any, index: int, rtamt: bool = False) -> ast.Node:
    """A formula, a ``Spec`` or formula text -> the formula the monitor evaluates (under
    ``rtamt``: ``normalize(formula, "rtamt")``, which keeps iff and xor)."""
    if isinstance(item, str):
        from .compiler import compile as stl_compile

        item = stl_compile(item, dialect="plain", source_name=f"<formula {index}>")
    if rtamt and (isinstance(item, ast.Node) or isinstance(getattr(item, "formula", None), ast.Node)):
        from .offline import rtamt_view

        view = rtamt_view(item)
        return getattr(view, "kernel", view)
    if isinstance(item, ast.Node):
        return item
    kernel = getattr(item, "kernel", None)
    if isinstance(kernel, ast.Node):
        return kernel
    raise TypeError(f"PastMonitor: formula {index} is a {type(item).__name__}; expected an stlrobust formula, Spec or text")


def _semantics(semantics: Any) -> bool:
    """True for semantics="rtamt"; an error naming the keyword for anything else than
    "textbook" and "rtamt"."""
    if semantics == "textbook":
        return False
    if semantics == "rtamt":
        return True
    if semantics == "lawbreaker":
        raise StlEvaluationError(
            "PastMonitor(semantics='lawbreaker'): the lawbreaker semantics has no past-time monitor "
            "(rtamt 0.2.8's dense-time numbers are computed over a whole record)",
            hint="use semantics='textbook' or 'rtamt', or spec.robustness_signal(trace, semantics='lawbreaker')",
        )
    raise StlEvaluationError(f"PastMonitor(semantics={semantics!r}): unknown semantics",
                             hint="use semantics='textbook' (the default) or 'rtamt'")


def _in_place(arr: np.ndarray) -> np.ndarray:
    """``arr`` itself when the kernels can read it as is (C order, writable), else a copy."""
    if arr.flags.c_contiguous and arr.flags.writeable:
        return arr
    return np.array(arr, dtype=np.float64, order="C")


def _reject_future(node: ast.Node, index: int, top: ast.Node) -> None:
    stack = [node]
    while stack:
        n = stack.pop()
        name = _FUTURE.get(type(n))
        if name is not None:
            raise StlCheckError(
                [
                    Diagnostic(
                        f"formula {index} ({top}) uses the future-time operator {name!r} ({n}); "
                        "a past-time monitor evaluates atoms, not/and/or, previous, once, historically and since",
                        span=n.span,
                        hint="its value at a sample would depend on later samples; use stlrobust.OnlineMonitor "
                        "or Spec.robustness_signal for future-time formulas",
                        code="future-operator",
                    )
                ]
            )
        stack.extend(ast.children(n))


class PastMonitor:
    """Online robustness of several past-time formulas, all read at the newest sample.

    Args:
        formulas: a sequence of stlrobust formulas (``stlrobust.ast`` trees), ``Spec`` objects
            or plain-STL text. A future-time operator (``always``, ``eventually``, ``next``,
            ``until``) is an ``StlCheckError`` naming the formula and the operator.
        signals: the order in which ``update`` takes the signal values (a sequence of
            names; it may name signals no formula reads: their values are ignored).
            Default: every signal the formulas read, in order of first appearance.

    ``update(time, values)`` adds one sample (time strictly increasing, in the unit of the
    formulas' intervals; ``values`` a sequence in ``signals`` order or a mapping name ->
    value) and returns a new float64 array: ρ(φ_j, w, t_k) of every formula j at it.
    ``update_holds`` is the same update returning ``bytes``, one per formula, 1 where
    ρ > 0 (hashable: a rule engine keys on it); ``latest`` is a read-only view of the last
    ρ. ``evaluate(times, columns)`` gives the (n, len(formulas)) values of a whole run,
    independent of the online state. ``reset()`` starts a new run.

        semantics: "textbook" (default, eqs. 1-17 of docs/semantics.md) or "rtamt" (rtamt
            0.4.10's since over (t1, t] and iff -|a - b|, xor |a - b|: eqs. 17r, 8r).

    Memory is bounded by the windows: each node keeps the samples its windows still
    reach (plus a ring of 8), not the whole run.
    """

    def __init__(self, formulas: Sequence[Any], *, signals: Sequence[str] | None = None,
                 semantics: str = "textbook") -> None:
        from .program import (OP_ADIFF, OP_AND, OP_BOOL, OP_CMP, OP_H, OP_NOT, OP_O, OP_OR, OP_S, OP_Y, T_CONST, T_SIG,
                              T_SUB, compile_many)

        rtamt = _semantics(semantics)
        self.semantics = semantics
        if isinstance(formulas, (str, ast.Node)) or not isinstance(formulas, Sequence):
            formulas = [formulas]
        nodes = [_formula(f, i, rtamt) for i, f in enumerate(formulas)]
        if not nodes:
            raise StlError("PastMonitor needs at least one formula")
        for i, node in enumerate(nodes):
            _reject_future(node, i, node)
        self.formulas: tuple[ast.Node, ...] = tuple(nodes)
        prog, rows = compile_many(nodes, rtamt)
        if signals is None:
            order = tuple(prog.signals)
        else:
            order = tuple(str(s) for s in signals)
            if len(set(order)) != len(order):
                dup = next(s for s in order if order.count(s) > 1)
                raise StlError(f"PastMonitor: signal {dup!r} appears twice in signals")
            missing = [s for s in prog.signals if s not in order]
            if missing:
                raise StlCheckError(
                    [Diagnostic(f"the formulas read signal {missing[0]!r}, which is not in signals ({', '.join(order)})",
                                code="unknown-signal")]
                )
        self.signals: tuple[str, ...] = order
        where = {name: order.index(name) for name in prog.signals}
        remap = [where[name] for name in prog.signals]  # program signal index -> position in order

        nn, m, nsig = len(prog), len(rows), len(order)
        tcode = np.array(prog.tcode, dtype=np.int64)
        targ = np.array(prog.targ, dtype=np.float64)
        for p in range(tcode.shape[0]):
            if tcode[p] == T_SIG:
                targ[p] = float(remap[int(targ[p])])
        node_i = np.zeros((nn, pk.NI), dtype=np.int64)
        node_f = np.zeros((nn, pk.NF), dtype=np.float64)
        nq = 0
        stack = 1
        for i in range(nn):
            o = int(prog.op[i])
            c1, c2, a, b = int(prog.c1[i]), int(prog.c2[i]), float(prog.lo[i]), float(prog.hi[i])
            ni, nf = node_i[i], node_f[i]
            ni[pk.N_C1], ni[pk.N_C2], ni[pk.N_Q1], ni[pk.N_Q2] = c1, c2, -1, -1
            nf[pk.N_A], nf[pk.N_B] = a, b
            if o == OP_BOOL:
                ni[pk.N_OP] = pk.P_CONST
            elif o == OP_CMP:
                ts, te = int(prog.tstart[i]), int(prog.tend[i])
                ni[pk.N_FLAG] = int(prog.flag[i])
                if te - ts == 3 and list(prog.tcode[ts:te]) == [T_SIG, T_CONST, T_SUB]:
                    ni[pk.N_OP] = pk.P_ATOM_SC
                    ni[pk.N_C1] = int(targ[ts])
                    nf[pk.N_A] = float(targ[ts + 1])
                else:
                    ni[pk.N_OP] = pk.P_ATOM
                    ni[pk.N_TS], ni[pk.N_TE] = ts, te
                    stack = max(stack, te - ts)
            elif o in (OP_NOT, OP_AND, OP_OR):
                ni[pk.N_OP] = {OP_NOT: pk.P_NOT, OP_AND: pk.P_AND, OP_OR: pk.P_OR}[o]
            elif o == OP_ADIFF:
                ni[pk.N_OP] = pk.P_ADIFF
                ni[pk.N_FLAG] = int(prog.flag[i])  # 0 iff, 1 xor
            elif o == OP_Y:
                ni[pk.N_OP] = pk.P_Y
                ni[pk.N_FLAG] = int(prog.flag[i])
            elif o in (OP_O, OP_H):
                is_once = o == OP_O
                if math.isinf(b):
                    ni[pk.N_OP] = pk.P_O_UNB if is_once else pk.P_H_UNB
                    nf[pk.N_ACC] = -math.inf if is_once else math.inf
                else:
                    ni[pk.N_OP] = pk.P_O_WIN if is_once else pk.P_H_WIN
                    ni[pk.N_Q1] = nq
                    nq += 1
            elif o == OP_S:
                nf[pk.N_ACC] = -math.inf
                ni[pk.N_FLAG] = int(prog.flag[i])  # 1: rtamt's since (eq. 17r)
                if math.isinf(b) and a == 0.0:
                    ni[pk.N_OP] = pk.P_S0
                elif math.isinf(b):
                    ni[pk.N_OP] = pk.P_S_UNB
                    ni[pk.N_Q1] = nq
                    nq += 1
                else:
                    ni[pk.N_OP] = pk.P_S_WIN
                    ni[pk.N_Q1], ni[pk.N_Q2] = nq, nq + 1
                    nq += 2
            else:  # pragma: no cover - _reject_future ran first
                raise StlError(f"PastMonitor: node {prog.nodes[i]} is not a past-time operator")
        self._nodes = nn
        self._nq = nq
        # the fixed part of I and F; the rings (whose size changes) come last in both
        hdr = np.zeros(pk.H_SIZE, dtype=np.int64)
        parts_i = [hdr, node_i.reshape(-1), np.zeros(2 * nq, dtype=np.int64), np.array(rows, dtype=np.int64), tcode]
        off = 0
        offs_i = []
        for part in parts_i:
            offs_i.append(off)
            off += part.shape[0]
        hdr[pk.H_NN], hdr[pk.H_NSIG], hdr[pk.H_M], hdr[pk.H_NQ] = nn, nsig, m, nq
        hdr[pk.H_NODE], hdr[pk.H_QTAB], hdr[pk.H_ROWS], hdr[pk.H_TCODE] = offs_i[1:]
        hdr[pk.H_DQ] = off
        parts_f = [
            node_f.reshape(-1),
            targ,
            np.zeros(stack),
            np.zeros(max(nsig, 1)),
            np.zeros(m),
            np.zeros((m + 7) // 8),
        ]
        off = 0
        offs_f = []
        for part in parts_f:
            offs_f.append(off)
            off += part.shape[0]
        hdr[pk.H_FNODE], hdr[pk.H_TARG], hdr[pk.H_STACK], hdr[pk.H_X], hdr[pk.H_OUT], hdr[pk.H_HOLD] = offs_f
        hdr[pk.H_TR] = off
        self._fixed_i = np.concatenate(parts_i)
        self._fixed_f = np.concatenate(parts_f)
        # looked up once: update() runs per sample (the Python tier until the process has
        # spent its budget there, tier.py)
        self._update = self._first_update
        self.reset()

    # ------------------------------------------------------------------ state
    def _fresh(self, ring: int) -> tuple[np.ndarray, np.ndarray]:
        """Initial I and F with rings of ``ring`` samples (a power of two)."""
        fi, ff = self._fixed_i, self._fixed_f
        nn, nq = self._nodes, self._nq
        I = np.concatenate([fi, np.zeros(nq * ring, dtype=np.int64)])
        I[pk.H_C] = ring
        F = np.concatenate([ff, np.zeros(ring + ring * nn + nq * ring)])
        I[pk.H_V] = I[pk.H_TR] + ring
        I[pk.H_DV] = I[pk.H_V] + ring * nn
        return I, F

    def _views(self) -> None:
        I, F = self._I, self._F
        nsig, m = len(self.signals), int(I[pk.H_M])
        self._x = F[I[pk.H_X] : I[pk.H_X] + nsig]
        self._out = F[I[pk.H_OUT] : I[pk.H_OUT] + m]
        latest = self._out.view()
        latest.flags.writeable = False
        self._latest = latest
        self._holds = F[I[pk.H_HOLD] : I[pk.H_HOLD] + (m + 7) // 8].view(np.uint8)[:m]

    def reset(self) -> None:
        """Forget every sample: the next update is sample 0 of a new run."""
        self._I, self._F = self._fresh(_MIN_RING)
        self._views()

    def __len__(self) -> int:
        """Samples seen since the last reset."""
        return int(self._I[pk.H_K])

    @property
    def nodes(self) -> int:
        """Formula nodes evaluated per sample (equal sub-formulas counted once)."""
        return self._nodes

    @property
    def nbytes(self) -> int:
        """Bytes of state the monitor holds now (it follows the windows, not the run's length)."""
        return int(self._I.nbytes + self._F.nbytes)

    @property
    def last_time(self) -> float | None:
        """The time stamp of the newest sample (``None`` before the first)."""
        k = len(self)
        if k == 0:
            return None
        return float(self._F[self._I[pk.H_TR] + ((k - 1) & (self._I[pk.H_C] - 1))])

    @property
    def latest(self) -> np.ndarray:
        """ρ of every formula at the newest sample (a read-only view, overwritten by the next update)."""
        return self._latest

    def _grown(self, I: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """I and F with rings large enough for every sample the windows still reach
        (doubling; the rings are indexed by sample number modulo their size)."""
        ring, k, oldest = int(I[pk.H_C]), int(I[pk.H_K]), int(I[pk.H_OLDEST])
        new = ring * 2
        while new < k + 2 - oldest:
            new *= 2
        I2, F2 = self._fresh(new)
        nfix_i = self._fixed_i.shape[0]
        I2[:nfix_i] = I[:nfix_i]
        I2[pk.H_C], I2[pk.H_V], I2[pk.H_DV] = new, I2[pk.H_TR] + new, I2[pk.H_TR] + new + new * self._nodes
        F2[: self._fixed_f.shape[0]] = F[: self._fixed_f.shape[0]]
        om, nm = ring - 1, new - 1
        js = np.arange(max(0, k - ring), k)
        tr = int(I[pk.H_TR])
        F2[tr + (js & nm)] = F[tr + (js & om)]
        nn = self._nodes
        v_old = F[int(I[pk.H_V]) : int(I[pk.H_V]) + ring * nn].reshape(ring, nn)
        v_new = F2[int(I2[pk.H_V]) : int(I2[pk.H_V]) + new * nn].reshape(new, nn)
        v_new[js & nm] = v_old[js & om]
        qt, dq, dv, dv2 = int(I[pk.H_QTAB]), int(I[pk.H_DQ]), int(I[pk.H_DV]), int(I2[pk.H_DV])
        for q in range(self._nq):
            ps = np.arange(int(I[qt + 2 * q]), int(I[qt + 2 * q + 1]))
            I2[dq + q * new + (ps & nm)] = I[dq + q * ring + (ps & om)]
            F2[dv2 + q * new + (ps & nm)] = F[dv + q * ring + (ps & om)]
        return I2, F2

    def _first_update(self, I: np.ndarray, F: np.ndarray, tk: float) -> int:
        if tier.use_compiled(self._nodes):
            self._update = pk.update  # the dispatcher, now that the compiled tier is active
            return self._update(I, F, tk)
        return int(tier.python_call(pk.update, I, F, tk))

    # ---------------------------------------------------------------- updates
    def _store(self, values: Any, k: int) -> None:
        """The slow path of a sample's values: a mapping, or a bad sequence (clear errors)."""
        names = self.signals
        if isinstance(values, Mapping):
            row = []
            for name in names:
                if name not in values:
                    raise TraceError(f"update {k} has no value for signal {name!r}", signal=name, index=k)
                row.append(values[name])
            values = row
        try:
            n = len(values)
        except TypeError:
            raise TraceError(
                f"update {k}: the values must be a mapping or a sequence of {len(names)} numbers, got {type(values).__name__}",
                index=k,
            ) from None
        if n != len(names):
            raise TraceError(
                f"update {k}: {n} values given, expected {len(names)} (in the order of monitor.signals: {', '.join(names)})",
                index=k,
            )
        for j in range(n):
            try:
                self._x[j] = values[j]
            except (TypeError, ValueError):
                raise TraceError(f"update {k}: signal {names[j]!r} is {_shown(values[j])}, not a number", signal=names[j], index=k) from None

    def _slow(self, time: Any, values: Any) -> float:
        """The values stored the careful way, and the time stamp as a float."""
        self._store(values, len(self))
        try:
            return float(time)
        except (TypeError, ValueError):
            raise TraceError(f"update {len(self)}: the time stamp {time!r} is not a number", signal="time", index=len(self)) from None

    def _status(self, rc: int, tk: float) -> None:
        k = len(self)
        if rc == pk.S_GROW:
            self._I, self._F = self._grown(self._I, self._F)
            self._views()
            return
        if rc == pk.S_NAN:
            name = self.signals[int(self._I[pk.H_ERR])]
            raise TraceError(f"update {k}: signal {name!r} is NaN", signal=name, index=k, hint="use ±inf for 'nothing there'")
        if rc == pk.S_TIME_NONFINITE:
            raise TraceError(f"update {k}: the time stamp {tk!r} is not finite", signal="time", index=k)
        raise TraceError(
            f"update {k}: the time stamp {tk!r} is not after the previous one ({self.last_time!r})",
            signal="time",
            index=k,
            hint="time stamps must increase strictly; call reset() to start a new run",
        )

    def update(self, time: float, values: Sequence[float] | Mapping[str, float] | np.ndarray) -> np.ndarray:
        """Add one sample; return ρ of every formula at it (a new float64 array).

        An input error (a NaN value, a time stamp not after the previous one, a wrong
        number of values) raises ``TraceError`` and leaves the monitor as it was."""
        self._advance(time, values)
        return self._out.copy()

    def update_holds(self, time: float, values: Sequence[float] | Mapping[str, float] | np.ndarray) -> bytes:
        """Add one sample; return one byte per formula, 1 where ρ > 0 at it, else 0
        (``latest`` holds the values). The per-sample call of a rule engine: the same
        work as ``update`` without a new array."""
        self._advance(time, values)
        return self._holds.tobytes()

    def _advance(self, time: Any, values: Any) -> None:
        """Store one sample in the input row and step the compiled monitor over it."""
        x = self._x
        try:
            if len(values) != x.shape[0]:
                raise ValueError
            x[:] = values
            tk = float(time)
        except (TypeError, ValueError):
            tk = self._slow(time, values)
        rc = self._update(self._I, self._F, tk)
        if rc:
            self._status(rc, tk)

    # ------------------------------------------------------------------ batch
    def evaluate(self, times: Any, columns: Any) -> np.ndarray:
        """ρ of every formula at every sample of a whole run: an (n, len(formulas)) array.

        ``columns`` is a mapping signal name -> n values, or an array of shape
        (len(signals), n) in ``signals`` order. The same values as ``update`` sample by
        sample; the online state is not touched."""
        t = np.asarray(times, dtype=np.float64)
        if t.ndim != 1 or t.shape[0] == 0:
            raise TraceError("times must be a non-empty one-dimensional sequence", signal="time")
        n = t.shape[0]
        bad = np.flatnonzero(~np.isfinite(t))
        if bad.size:
            raise TraceError(f"time stamp {float(t[bad[0]])!r} of sample {int(bad[0])} is not finite", signal="time", index=int(bad[0]))
        back = np.flatnonzero(np.diff(t) <= 0)
        if back.size:
            i = int(back[0]) + 1
            raise TraceError(f"time stamp {float(t[i])!r} of sample {i} is not after the previous one ({float(t[i - 1])!r})", signal="time", index=i)
        nsig = len(self.signals)
        if isinstance(columns, Mapping):
            xs = np.empty(max(nsig * n, 1))
            for j, name in enumerate(self.signals):
                if name not in columns:
                    raise TraceError(f"no column for signal {name!r}", signal=name)
                col = np.asarray(columns[name], dtype=np.float64)
                if col.shape != (n,):
                    raise TraceError(f"column {name!r} has shape {col.shape}, expected ({n},)", signal=name)
                xs[j * n : (j + 1) * n] = col
        else:
            arr = np.asarray(columns, dtype=np.float64)
            if arr.shape != (nsig, n):
                raise TraceError(f"columns have shape {arr.shape}, expected ({nsig}, {n}) (signals {', '.join(self.signals)})")
            # a writable C-ordered float64 array is read in place (the kernel never writes
            # it); numba compiles read-only arrays separately, so those are copied
            xs = _in_place(arr).reshape(-1) if nsig else np.empty(1)
        nan = np.flatnonzero(np.isnan(xs[: nsig * n]))
        if nan.size:
            j, i = divmod(int(nan[0]), n)
            raise TraceError(f"signal {self.signals[j]!r} is NaN at sample {i}", signal=self.signals[j], index=i)
        out = np.empty((n, len(self.formulas)))
        I, F = self._fresh(_MIN_RING)
        while tier.call(n * self._nodes, pk, "run", I, F, xs, _in_place(t), n, n, out) < n:
            I, F = self._grown(I, F)
        return out
