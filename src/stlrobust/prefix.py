"""Robustness of every prefix: ρ(φ, π^k) for k = 0 .. n-1 (eqs. 18-20).

``truncated`` (FixDrive, REDriver, rtamt discrete): each prefix is evaluated as if the
trace ended there. ``interval``: the robust satisfaction interval [lo, hi] of each prefix
over every continuation. See docs/engine.md for the algorithms and their cost:

* the incremental evaluator ``kernels.run_packed`` recomputes only the non-final samples of each
  node per prefix (a bounded until row: its tail plus one window per step; a bounded since
  row resumes its window): O(n · window) in total for bounded future formulas under a
  top-level always / eventually / until;
* the law shapes ``G (A | F[a,b] B)``, ``G (A | G[a,b] B)``, ``G (A | L U[a,b] B)``
  (``->`` included), and conjunctions of them, with A, L, B pointwise, run
  ``kernels.law_chunk`` per conjunct (an until law also ``kernels.until_fold``;
  ``lawshape``): O(n) amortised in total, independent of the window;
* a conjunct ``G ψ`` with bounded F / G or past-time sub-formulas inside ψ (temporal
  operators in the premise, ``G (A | L S[a,b] B)``) runs ``kernels.tail_skip``: O(n) plus
  the evaluator on the prefixes whose non-final tail can undercut the minimum over the
  final samples (none for a past-time ψ).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .errors import StlEvaluationError
from .offline import EngineState, mode_code, program_of, signal_matrix
from .program import NEED_FIRST
from .trace import Trace

__all__ = ["prefix_robustness", "first_below", "first_below_array"]


def _generic(prog: Any, trace: Trace, mode: int) -> np.ndarray:
    sig = signal_matrix(prog, trace)
    n = len(trace)
    st = EngineState.allocate(prog, n, root_need=NEED_FIRST, mode=mode)
    out = np.empty((n, st.nplanes))
    st.run(sig, trace.time, 0, n, out)
    return out


def prefix_robustness(spec: Any, trace: Trace, mode: str = "truncated", **kwargs: Any) -> np.ndarray:
    """ρ(φ, π^k) for every prefix π^k = samples 0..k of ``trace``.

    Returns a float64 array of length n in ``truncated`` mode, an (n, 2) array of
    [lo, hi] in ``interval`` mode (lo <= hi; the violation is inevitable at k when
    hi_k <= 0, and the prefix already guarantees satisfaction when lo_k > 0).
    """
    if kwargs:
        raise StlEvaluationError(f"prefix_robustness() got unexpected option(s) {', '.join(sorted(kwargs))}")
    code = mode_code(mode)
    from .lawshape import prefix_by_shape

    # the law-shape paths compile their conjuncts under the spec's semantics (an rtamt
    # kernel, semantics="rtamt", takes rtamt's until, since, iff and xor)
    out = prefix_by_shape(spec, trace, code, bool(getattr(spec, "rtamt", False)))
    if out is None:
        out = _generic(program_of(spec, fused=code == 0), trace, code)
    return out[:, 0].copy() if code == 0 else out


def first_below_array(values: np.ndarray, delta: float) -> int | None:
    """The smallest k with values[k] <= delta, or None (uses the upper bound of an interval
    array: "the violation is inevitable")."""
    v = values if values.ndim == 1 else values[:, 1]
    hits = np.flatnonzero(v <= delta)
    return int(hits[0]) if hits.size else None


def first_below(spec: Any, trace: Trace, delta: Any = 0.0, mode: str = "truncated", **kwargs: Any) -> Any:
    """The smallest prefix index k with ρ(φ, π^k) <= δ, or ``None``.

    δ = 0 gives the violation moment, δ > 0 a near-miss moment (FixDrive uses 15). Pass a
    sequence of thresholds to get a dict {δ: k or None} from one pass. In ``interval``
    mode the test is on the upper bound: the first k at which ρ <= δ is inevitable.
    Note that truncated prefix robustness is not monotone in k, so this is a linear scan,
    never a binary search (docs/semantics.md §4).
    """
    values = prefix_robustness(spec, trace, mode=mode, **kwargs)
    if isinstance(delta, (str, bytes)) or not isinstance(delta, Sequence) and not isinstance(delta, np.ndarray):
        return first_below_array(values, _delta(delta))
    return {float(d): first_below_array(values, _delta(d)) for d in delta}


def _delta(d: Any) -> float:
    try:
        x = float(d)
    except (TypeError, ValueError):
        raise StlEvaluationError(f"the threshold delta must be a number, got {d!r}") from None
    if math.isnan(x):
        raise StlEvaluationError("the threshold delta must not be NaN")
    return x
