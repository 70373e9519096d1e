"""``OnlineMonitor``: prefix robustness one sample at a time (eq. 18 / eq. 20 per update).

The monitor runs the incremental evaluator of ``kernels`` (docs/engine.md): each update
recomputes only the values that are not final yet, so an update costs O(window) for the
bounded formulas the laws use, and an unbounded top-level ``always`` is fine (it is folded
over the final values of its operand). The value after the k-th update equals
``spec.prefix_robustness(trace)[k]`` for the trace of the samples given so far.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .errors import TraceError
from .offline import EngineState, mode_code, program_of
from .program import NEED_FIRST

__all__ = ["OnlineMonitor"]

_INF = math.inf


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
        self._cap0 = max(int(capacity), 16)
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Forget every sample (the next update starts a new trace)."""
        cap = self._cap0
        self._st = EngineState.allocate(self._prog, cap, root_need=NEED_FIRST, mode=self._code)
        self._t = np.empty(cap)
        self._sig = np.zeros((max(len(self.signals), 1), cap))
        self._k = 0
        self._out = np.empty((1, self._st.nplanes))
        from .kernels import run_packed

        self._run = run_packed  # looked up once: update() is called per sample

    def __len__(self) -> int:
        return self._k

    def _ensure(self, extra: int) -> None:
        need = self._k + extra
        cap = self._t.shape[0]
        if need <= cap:
            return
        while cap < need:
            cap *= 2
        self._st.grow(cap)
        t = np.empty(cap)
        t[: self._k] = self._t[: self._k]
        sig = np.zeros((self._sig.shape[0], cap))
        sig[:, : self._k] = self._sig[:, : self._k]
        self._t, self._sig = t, sig

    def _check_time(self, first: float, index: int) -> None:
        if not math.isfinite(first):
            raise TraceError(f"time stamp {first!r} of update {index} is not finite", signal="time", index=index)
        if self._k and first <= self._t[self._k - 1]:
            raise TraceError(
                f"time stamp {first!r} of update {index} is not after the previous one ({self._t[self._k - 1]!r})",
                signal="time",
                index=index,
            )

    def _result(self, row: np.ndarray) -> Any:
        return float(row[0]) if self._code == 0 else (float(row[0]), float(row[1]))

    # ---------------------------------------------------------------- updates
    def update(self, time: float, sample: Mapping[str, float] | Sequence[float] | np.ndarray) -> Any:
        """Add one sample; return ρ of the prefix so far.

        ``sample`` maps every signal name to a float, or is a sequence (tuple, list, 1-D
        array) of floats in the order of ``self.signals`` — the faster form for a caller
        that builds its samples once in that order (no name look-ups)."""
        k = self._k
        time = float(time)
        tt = self._t
        if not (k == 0 or time > tt[k - 1]) or time != time or time in (_INF, -_INF):
            self._check_time(time, k)
        if k >= tt.shape[0]:
            self._ensure(1)
            tt = self._t
        sig = self._sig
        if isinstance(sample, Mapping):
            for j, name in enumerate(self.signals):
                try:
                    v = float(sample[name])
                except KeyError:
                    raise TraceError(f"update {k} has no value for signal {name!r}", signal=name, index=k) from None
                except (TypeError, ValueError):
                    raise TraceError(f"update {k}: signal {name!r} is {sample[name]!r}, not a number", signal=name, index=k) from None
                if v != v:
                    raise TraceError(f"update {k}: signal {name!r} is NaN", signal=name, index=k)
                sig[j, k] = v
        else:
            self._store_sequence(sample, k)
        tt[k] = time
        out = self._out
        st = self._st
        self._run(st.packed_int, st.packed_float, sig, tt, k, k + 1, out)
        self._k = k + 1
        return float(out[0, 0]) if self._code == 0 else (float(out[0, 0]), float(out[0, 1]))

    def _store_sequence(self, sample: Any, k: int) -> None:
        names = self.signals
        try:
            m = len(sample)
        except TypeError:
            raise TraceError(f"update {k}: the sample must be a mapping or a sequence of {len(names)} floats, "
                             f"got {type(sample).__name__}", index=k) from None
        if m != len(names):
            raise TraceError(f"update {k}: the sample has {m} values, expected {len(names)} (in the order of "
                             f"monitor.signals: {', '.join(names)})", index=k)
        sig = self._sig
        for j in range(m):
            try:
                v = float(sample[j])
            except (TypeError, ValueError):
                raise TraceError(f"update {k}: signal {names[j]!r} is {sample[j]!r}, not a number", signal=names[j], index=k) from None
            if v != v:
                raise TraceError(f"update {k}: signal {names[j]!r} is NaN", signal=names[j], index=k)
            sig[j, k] = v

    def update_many(self, times: Sequence[float] | np.ndarray, columns: Mapping[str, Any]) -> np.ndarray:
        """Add a chunk of samples; return ρ after each one ((m,) or (m, 2) array)."""
        t = np.asarray(times, dtype=np.float64)
        if t.ndim != 1:
            raise TraceError("times must be a one-dimensional sequence", signal="time")
        m = t.shape[0]
        if m == 0:
            return np.empty((0,) if self._code == 0 else (0, 2))
        bad = np.flatnonzero(~np.isfinite(t))
        if bad.size:
            raise TraceError(f"time stamp {t[bad[0]]!r} of update {self._k + bad[0]} is not finite", signal="time", index=int(self._k + bad[0]))
        self._check_time(float(t[0]), self._k)
        steps = np.flatnonzero(np.diff(t) <= 0)
        if steps.size:
            i = int(steps[0]) + 1
            raise TraceError(f"time stamp {t[i]!r} of update {self._k + i} is not after the previous one", signal="time", index=self._k + i)
        cols = []
        for name in self.signals:
            if name not in columns:
                raise TraceError(f"the chunk has no column for signal {name!r}", signal=name)
            col = np.asarray(columns[name], dtype=np.float64)
            if col.shape != (m,):
                raise TraceError(f"column {name!r} has shape {col.shape}, expected ({m},)", signal=name)
            nan = np.flatnonzero(np.isnan(col))
            if nan.size:
                raise TraceError(f"signal {name!r} is NaN at update {self._k + nan[0]}", signal=name, index=int(self._k + nan[0]))
            cols.append(col)
        k0 = self._k
        self._ensure(m)
        self._t[k0 : k0 + m] = t
        for j, col in enumerate(cols):
            self._sig[j, k0 : k0 + m] = col
        out = np.empty((m, self._st.nplanes))
        self._st.run(self._sig, self._t, k0, k0 + m, out)
        self._k = k0 + m
        return out[:, 0].copy() if self._code == 0 else out
