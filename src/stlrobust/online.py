"""``OnlineMonitor``: prefix robustness one sample at a time (eq. 18 / eq. 20 per update).

The monitor runs the incremental evaluator of ``kernels`` (docs/engine.md): each update
recomputes only the values that are not final yet, so an update costs O(window) for
bounded future formulas in general, O(1) amortised for the fused law rows (the law shapes
and the until laws ``G (A | L U[a,b] B)``) and for bounded since, once and historically
rows (their window is resumed), and an unbounded top-level ``always`` is fine (it is folded over the final
values of its operand). The value after the k-th update equals
``spec.prefix_robustness(trace)[k]`` for the trace of the samples given so far.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from . import kernels, tier
from .errors import TraceError, shown_value as _shown
from .offline import EngineState, mode_code, program_of
from .program import NEED_FIRST

__all__ = ["OnlineMonitor"]



class OnlineMonitor:
    """Online prefix robustness of one spec.

    ``update(time, sample)`` takes the sample's time stamp (strictly increasing, the
    trace's time unit) and a mapping from every signal the spec reads to a float (or the
    floats as a sequence in the order of ``signals``, the faster form); it
    returns ρ of the prefix seen so far (a float in ``truncated`` mode, a ``(lo, hi)`` tuple
    in ``interval`` mode). ``update_many(times, columns)`` takes a chunk and returns the
    values after each of its samples. ``reset()`` forgets every sample.

    Buffers grow with the stream (8 bytes per formula node and sample per plane).
    """

    def __init__(self, spec: Any, *, mode: str = "truncated", capacity: int = 1024) -> None:
        self._code = mode_code(mode)
        self.mode = mode
        # law conjuncts are fused into O(1)-per-sample nodes in truncated mode
        self._prog = program_of(spec, fused=self._code == 0)
        self.signals: tuple[str, ...] = self._prog.signals
        names = self.signals
        # the fast path's sample reader: a mapping's values as a tuple in signal order
        # (operator.itemgetter returns a bare value for one name)
        if len(names) > 1:
            self._pick: Any = operator.itemgetter(*names)
        elif names:
            name = names[0]
            self._pick = lambda sample: (sample[name],)
        else:
            # no signals (one row of zeros in the engine): every update takes the checked path
            self._pick = None
            self.update = self._update_checked  # type: ignore[method-assign]
        self._step: Any = self._first_step  # compiled on the first update, not here
        self._engine = 0  # the evaluator's address once the compiled step is bound (kernels.PH_ENGINE)
        self._cap0 = max(int(capacity), 16)
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Forget every sample (the next update starts a new trace). The buffers are kept
        at the capacity they grew to: a new trace of similar length reuses their memory."""
        if getattr(self, "_st", None) is None:
            self._st = EngineState.allocate(self._prog, self._cap0, root_need=NEED_FIRST, mode=self._code, stream=True)
        else:
            self._st.clear()
        self._bind()

    def _bind(self) -> None:
        st = self._st
        self._I = st.packed_int
        self._F = st.packed_float
        from .kernels import PH_ENGINE, PO_OUT

        self._hi_at = int(self._I[PO_OUT]) + 1  # the upper bound of an interval (plane 1)
        # the evaluator's address in this process (_native.fast_step), once the step is bound
        self._I[PH_ENGINE] = self._engine

    def __len__(self) -> int:
        return self._st.length

    def _first_step(self, I: np.ndarray, F: np.ndarray, time: Any, vals: tuple) -> float:
        if not tier.use_compiled(len(self._prog)):
            self._step = self._python_step
            return self._python_step(I, F, time, vals)
        self._step, self._engine = _step_entry(max(len(self.signals), 1))
        self._bind()
        return self._step(self._I, self._F, time, vals)

    def _python_step(self, I: np.ndarray, F: np.ndarray, time: Any, vals: tuple) -> float:
        """``kernels.step`` in the Python tier (tier.py), until the process has spent its
        Python budget; then the compiled step takes over, on the same state."""
        if tier.use_compiled(len(self._prog)):
            return self._first_step(I, F, time, vals)
        return float(tier.python_call(kernels.step, I, F, time, vals))

    def _ensure(self, extra: int) -> None:
        need = self._st.length + extra
        cap = self._st.time.shape[0]
        if need <= cap:
            return
        while cap < need:
            cap *= 2
        self._st.grow(cap)
        self._bind()

    def _check_time(self, first: float, index: int) -> None:
        k = self._st.length
        if not math.isfinite(first):
            raise TraceError(f"time stamp {float(first)!r} of update {index} is not finite", signal="time", index=index)
        if k and first <= self._st.time[k - 1]:
            raise TraceError(
                f"time stamp {float(first)!r} of update {index} is not after the previous one ({float(self._st.time[k - 1])!r})",
                signal="time",
                index=index,
            )

    # ---------------------------------------------------------------- updates
    def update(self, time: float, sample: Mapping[str, float] | Sequence[float] | np.ndarray) -> Any:
        """Add one sample; return ρ of the prefix so far.

        ``sample`` maps every signal name to a float, or is a sequence (tuple, list, 1-D
        array) of floats in the order of ``self.signals`` — the faster form for a caller
        that builds its samples once in that order (no name look-ups)."""
        # the fast path: the sample's values as a tuple go straight to kernels.step, which
        # stores and checks the sample (docs/engine.md §4); anything it does not take, and
        # every bad sample, goes through the checked path, which raises the TraceError
        kind = type(sample)
        if kind is dict:
            try:
                vals = self._pick(sample)
            except KeyError:
                return self._update_checked(time, sample)
        elif kind is tuple:
            vals = sample
        elif kind is list:
            vals = tuple(sample)
        elif kind is np.ndarray and sample.ndim == 1:
            vals = tuple(sample.tolist())
        elif isinstance(sample, Mapping):
            try:
                vals = self._pick(sample)
            except KeyError:
                return self._update_checked(time, sample)
        else:
            return self._update_checked(time, sample)
        try:
            r = self._step(self._I, self._F, time, vals)
        except (TypeError, ValueError, OverflowError):
            # a value float() refuses, or a tuple of the wrong length
            return self._update_checked(time, sample)
        if r != r:  # NaN: the sample was refused (kernels.step's status)
            return self._update_checked(time, sample)
        return r if self._code == 0 else (r, float(self._F[self._hi_at]))

    def _update_checked(self, time: Any, sample: Any) -> Any:
        """``update`` with every check in Python, in the order of the messages."""
        from .kernels import PH_STATUS, ST_OK

        k = self._st.length
        time = float(time)
        self._check_time(time, k)
        self._ensure(1)
        if isinstance(sample, Mapping):
            vals = []
            for name in self.signals:
                try:
                    v = float(sample[name])
                except KeyError:
                    raise TraceError(f"update {k} has no value for signal {name!r}", signal=name, index=k) from None
                except (TypeError, ValueError):
                    raise TraceError(f"update {k}: signal {name!r} is {_shown(sample[name])}, not a number", signal=name, index=k) from None
                if v != v:
                    raise TraceError(f"update {k}: signal {name!r} is NaN", signal=name, index=k)
                vals.append(v)
        else:
            vals = self._sequence_values(sample, k)
        if not vals:
            vals = [0.0]  # a spec without signals: one row of zeros
        r = self._step(self._I, self._F, time, tuple(vals))
        status = int(self._I[PH_STATUS])
        if status != ST_OK:  # cannot happen: every check above passed
            raise TraceError(f"update {k}: the sample was refused (status {status})", index=k)
        return r if self._code == 0 else (r, float(self._F[self._hi_at]))

    def _sequence_values(self, sample: Any, k: int) -> list[float]:
        names = self.signals
        try:
            m = len(sample)
        except TypeError:
            raise TraceError(f"update {k}: the sample must be a mapping or a sequence of {len(names)} floats, "
                             f"got {type(sample).__name__}", index=k) from None
        if m != len(names):
            raise TraceError(f"update {k}: the sample has {m} values, expected {len(names)} (in the order of "
                             f"monitor.signals: {', '.join(names)})", index=k)
        vals = []
        for j in range(m):
            try:
                v = float(sample[j])
            except (TypeError, ValueError):
                raise TraceError(f"update {k}: signal {names[j]!r} is {_shown(sample[j])}, not a number", signal=names[j], index=k) from None
            if v != v:
                raise TraceError(f"update {k}: signal {names[j]!r} is NaN", signal=names[j], index=k)
            vals.append(v)
        return vals

    def update_many(self, times: Sequence[float] | np.ndarray, columns: Mapping[str, Any]) -> np.ndarray:
        """Add a chunk of samples; return ρ after each one ((m,) or (m, 2) array)."""

        t = np.asarray(times, dtype=np.float64)
        m = t.shape[0] if t.ndim == 1 else 0
        cols = []
        for name in self.signals:
            col = columns.get(name) if isinstance(columns, Mapping) else None
            col = None if col is None else np.asarray(col, dtype=np.float64)
            if col is None or col.shape != (m,):
                cols = None
                break
            cols.append(col)
        if m == 0 or cols is None:
            return self._update_many_checked(times, columns)
        # the chunk is stored first and checked in one compiled pass; the state advances
        # only when it is valid (kernels.check_stored), else the checked path reports it
        k0 = self._st.length
        self._ensure(m)
        st = self._st
        st.time[k0 : k0 + m] = t
        for j, col in enumerate(cols):
            st.sig[j, k0 : k0 + m] = col
        if not tier.call(m * max(len(self.signals), 1), kernels, "check_stored", st.packed_int, st.packed_float, k0, k0 + m):
            return self._update_many_checked(times, columns)
        out = np.empty((m, st.nplanes))
        st.run(st.sig, st.time, k0, k0 + m, out)
        st.length = k0 + m
        return out[:, 0] if self._code == 0 else out

    def _update_many_checked(self, times: Any, columns: Any) -> np.ndarray:
        """``update_many`` with every check in Python, in the order of the messages."""
        t = np.asarray(times, dtype=np.float64)
        if t.ndim != 1:
            raise TraceError("times must be a one-dimensional sequence", signal="time")
        m = t.shape[0]
        if m == 0:
            return np.empty((0,) if self._code == 0 else (0, 2))
        k0 = self._st.length
        bad = np.flatnonzero(~np.isfinite(t))
        if bad.size:
            raise TraceError(f"time stamp {float(t[bad[0]])!r} of update {k0 + bad[0]} is not finite", signal="time", index=int(k0 + bad[0]))
        self._check_time(float(t[0]), k0)
        steps = np.flatnonzero(np.diff(t) <= 0)
        if steps.size:
            i = int(steps[0]) + 1
            raise TraceError(f"time stamp {float(t[i])!r} of update {k0 + i} is not after the previous one", signal="time", index=k0 + i)
        cols = []
        for name in self.signals:
            if name not in columns:
                raise TraceError(f"the chunk has no column for signal {name!r}", signal=name)
            col = np.asarray(columns[name], dtype=np.float64)
            if col.shape != (m,):
                raise TraceError(f"column {name!r} has shape {col.shape}, expected ({m},)", signal=name)
            nan = np.flatnonzero(np.isnan(col))
            if nan.size:
                raise TraceError(f"signal {name!r} is NaN at update {k0 + nan[0]}", signal=name, index=int(k0 + nan[0]))
            cols.append(col)
        self._ensure(m)
        st = self._st
        st.time[k0 : k0 + m] = t
        for j, col in enumerate(cols):
            st.sig[j, k0 : k0 + m] = col
        out = np.empty((m, st.nplanes))
        st.run(st.sig, st.time, k0, k0 + m, out)
        st.length = k0 + m
        return out[:, 0] if self._code == 0 else out


def _step_entry(nsig: int) -> tuple[Any, int]:
    """``kernels.step`` compiled for a sample of ``nsig`` floats, as the compiled function's
    own entry point (``_native.fast_step``): calling it skips numba's dispatch by argument
    types (about 0.1 µs a call). The entry point converts each value as ``float()`` does
    and raises TypeError / ValueError for a value it cannot convert or a tuple of another
    length. Returned with the address the state must hold in I[PH_ENGINE]. Without the JIT
    (NUMBA_DISABLE_JIT=1) it is the plain function."""
    tier.activate()
    if getattr(kernels.step, "compile", None) is None:
        step = kernels.step
        return (lambda I, F, time, vals: float(step(I, F, time, vals))), 0
    from . import _native

    return _native.fast_step(nsig), _native.engine_address()
