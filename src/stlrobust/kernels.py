"""The numba kernels: flat loops over arrays, no Python objects.

One incremental evaluator runs every mode (docs/engine.md):

* ``run(k0, k1)`` brings every row of a ``Program`` up to date for the prefixes ending at
  samples k0 .. k1 - 1 and records the root's value at the first sample (eq. 18, the
  truncated prefix robustness, or eq. 20's interval). Each row keeps ``fin``, the number
  of leading samples whose value is final (its windows are closed: no later sample can
  enter them, eq. 9, and its operands are final there); a step recomputes only the
  samples from ``fin`` to ``k``. Offline evaluation is a single step at ``k = n - 1``
  with nothing final yet; the online monitor calls ``run`` per update or chunk.
* ``law_chunk`` is the resumable O(1)-amortised-per-sample kernel of the law shape
  ``G (A | F[a,b] B)`` / ``G (A | G[a,b] B)`` with pointwise A, B (every prefix, and the
  fused law rows of the online monitor).

Planes: ``W[0]`` holds the value (truncated mode) or the lower bound of the robust
satisfaction interval (interval mode), ``W[1]`` the upper bound (eqs. 19-20).

No ``fastmath``: ±inf are meaningful robustness values. Compiled lazily on first call
(no ``cache=True``). ``error_model="numpy"`` makes ``x / 0`` IEEE (±inf), as eq. 2 says.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .program import (
    C_EQ,
    C_GT,
    C_LT,
    NEED_FIRST,
    OP_AND,
    OP_BOOL,
    OP_CMP,
    OP_F,
    OP_G,
    OP_H,
    OP_LAW,
    OP_NOT,
    OP_O,
    OP_OR,
    OP_S,
    OP_U,
    OP_X,
    OP_Y,
    T_ABS,
    T_ADD,
    T_CONST,
    T_DIV,
    T_MUL,
    T_NEG,
    T_SIG,
    T_SUB,
)

INF = np.inf
MODE_TRUNCATED = 0
MODE_INTERVAL = 1
# samples per block of the pointwise rows (run): 2,048 float64 = 16 KiB per row
BULK_BLOCK = 2048

_jit = njit(error_model="numpy", nogil=True)
# small helpers called per row and sample: inlined into run, because passing array
# arguments to a separate function costs reference counting on every call
_inline = njit(error_model="numpy", nogil=True, inline="always")


@_jit
def lower_bound(t, x, lo, hi):
    """First j in [lo, hi] with t[j] >= x, or hi + 1."""
    a = lo
    b = hi + 1
    while a < b:
        m = (a + b) >> 1
        if t[m] < x:
            a = m + 1
        else:
            b = m
    return a


@_jit
def upper_bound(t, x, lo, hi):
    """First j in [lo, hi] with t[j] > x, or hi + 1."""
    a = lo
    b = hi + 1
    while a < b:
        m = (a + b) >> 1
        if t[m] <= x:
            a = m + 1
        else:
            b = m
    return a


@_jit
def atom_range(tcode, targ, ts, te, sig, lo_i, hi_i, stack, cmp, W, nd):
    """W[:, nd, i] = robustness of the atom ``left cmp right`` at samples lo_i..hi_i."""
    if te - ts == 3 and tcode[ts] == T_SIG and tcode[ts + 1] == T_CONST and tcode[ts + 2] == T_SUB:
        # the common atom "signal cmp constant": no interpreter
        s = np.int64(targ[ts])
        c = targ[ts + 1]
        for i in range(lo_i, hi_i + 1):
            d = sig[s, i] - c
            if d != d:
                v = 0.0
            elif cmp == C_LT:
                v = -d
            elif cmp == C_GT:
                v = d
            elif cmp == C_EQ:
                v = -abs(d)
            else:
                v = abs(d)
            for p in range(W.shape[0]):
                W[p, nd, i] = v
        return
    for i in range(lo_i, hi_i + 1):
        v = atom_value(tcode, targ, ts, te, sig, i, stack, cmp)
        for p in range(W.shape[0]):
            W[p, nd, i] = v


@njit(error_model="numpy", nogil=True, inline="always")
def atom_value(tcode, targ, ts, te, sig, i, stack, cmp):
    """Robustness of the atom ``left cmp right`` at sample i (eqs. 2-4); the postfix code
    computes d = left - right. A NaN difference (inf - inf, 0 * inf) scores 0 (eq. 4).
    Inlined into ``atom_range`` (no per-sample call)."""
    sp = 0
    for p in range(ts, te):
        c = tcode[p]
        if c == T_CONST:
            stack[sp] = targ[p]
            sp += 1
        elif c == T_SIG:
            stack[sp] = sig[np.int64(targ[p]), i]
            sp += 1
        elif c == T_NEG:
            stack[sp - 1] = -stack[sp - 1]
        elif c == T_ABS:
            stack[sp - 1] = abs(stack[sp - 1])
        else:
            y = stack[sp - 1]
            x = stack[sp - 2]
            sp -= 1
            if c == T_ADD:
                r = x + y
            elif c == T_SUB:
                r = x - y
            elif c == T_MUL:
                r = x * y
            else:  # T_DIV
                r = x / y
            stack[sp - 1] = r
    d = stack[0]
    if d != d:
        return 0.0
    if cmp == C_LT:
        return -d
    if cmp == C_GT:
        return d
    if cmp == C_EQ:
        return -abs(d)
    return abs(d)


@_inline
def _pointwise_rows(o, nd, ca, cb, a, lo_i, hi_i, W, tcode, targ, ts, te, cmp, sig, stack):
    """Rows of the pointwise operators (eqs. 1-6) at samples lo_i .. hi_i, every plane."""
    nplanes = W.shape[0]
    if o == OP_BOOL:
        for p in range(nplanes):
            for i in range(lo_i, hi_i + 1):
                W[p, nd, i] = a
    elif o == OP_CMP:
        atom_range(tcode, targ, ts, te, sig, lo_i, hi_i, stack, cmp, W, nd)
    elif o == OP_NOT:
        for i in range(lo_i, hi_i + 1):
            if nplanes == 1:
                W[0, nd, i] = -W[0, ca, i]
            else:
                lo_v = -W[1, ca, i]
                W[1, nd, i] = -W[0, ca, i]
                W[0, nd, i] = lo_v
    elif o == OP_AND:
        for p in range(nplanes):
            for i in range(lo_i, hi_i + 1):
                W[p, nd, i] = min(W[p, ca, i], W[p, cb, i])
    else:  # OP_OR
        for p in range(nplanes):
            for i in range(lo_i, hi_i + 1):
                W[p, nd, i] = max(W[p, ca, i], W[p, cb, i])


@_jit
def slide(W, p, cs, nd, t, k, lo_i, hi_i, a, b, is_max, dq):
    """W[p, nd, i] = max (or min) of W[p, cs, j] over the samples j <= k with
    t[i] + a <= t[j] <= t[i] + b, for i in [lo_i, hi_i] (eqs. 9-11, 14, 15); an empty
    window gives -inf (max) / +inf (min). Rows are passed by index, not as views: a view
    per call costs more than a short window.

    Both window ends move forward with i, so a monotone deque of candidate indices makes
    the sweep O(hi_i - lo_i + window) (Lemire's streaming min/max)."""
    ident = -INF if is_max else INF
    head = 0
    tail = 0
    # the first sample of the first window: at or after lo_i when a >= 0 (a short search)
    nxt = lower_bound(t, t[lo_i] + a, lo_i, k) if a >= 0 else lower_bound(t, t[lo_i] + a, 0, lo_i)
    for i in range(lo_i, hi_i + 1):
        ta = t[i] + a
        tb = t[i] + b
        while nxt <= k and t[nxt] < ta:
            nxt += 1
        while nxt <= k and t[nxt] <= tb:
            v = W[p, cs, nxt]
            if is_max:
                while tail > head and W[p, cs, dq[tail - 1]] <= v:
                    tail -= 1
            else:
                while tail > head and W[p, cs, dq[tail - 1]] >= v:
                    tail -= 1
            dq[tail] = nxt
            tail += 1
            nxt += 1
        while head < tail and t[dq[head]] < ta:
            head += 1
        W[p, nd, i] = W[p, cs, dq[head]] if head < tail else ident


@_jit
def _closed(op, c1, c2, blo, bhi, fin, t, nd, i, k):
    """Is node nd's value at sample i final once samples 0..k are known? (docs/engine.md)"""
    o = op[nd]
    if o == OP_BOOL or o == OP_CMP:
        return True
    if o == OP_LAW:
        return False
    if o == OP_NOT:
        return i < fin[c1[nd]]
    if o == OP_AND or o == OP_OR:
        return i < fin[c1[nd]] and i < fin[c2[nd]]
    if o == OP_F or o == OP_G or o == OP_U:
        b = bhi[nd]
        if b == INF:
            return False
        tb = t[i] + b
        if tb > t[k]:
            return False  # a later sample may still enter the window
        # the last sample of the window, en <= k, must be final: no sample from fin on
        # lies in the window (t is increasing)
        f1 = fin[c1[nd]]
        if f1 <= k and t[f1] <= tb:
            return False
        if o == OP_U:
            f2 = fin[c2[nd]]
            if f2 <= k and t[f2] <= tb:
                return False
        return True
    if o == OP_X:
        return i + 1 <= k and i + 1 < fin[c1[nd]]
    if o == OP_Y:
        return i - 1 < fin[c1[nd]]
    # past windows lie inside 0..i: their last sample must be final
    tb = t[i] - blo[nd]
    f1 = fin[c1[nd]]
    if o == OP_S:
        if i >= f1:
            return False
        f2 = fin[c2[nd]]
        return not (f2 <= k and t[f2] <= tb)
    return not (f1 <= k and t[f1] <= tb)


@_jit
def run(op, c1, c2, blo, bhi, flag, need, tstart, tend, tcode, targ, auxrow, lawrow,
        sig, t, W, aux, fin, auxfin, fold, foldpos, mode, dq, tmp, stack, LI, LF, LS, LFS, k0, k1, out):
    """For k = k0 .. k1 - 1, bring every node up to date for the prefix ending at sample k
    (see the module doc) and record out[k - k0, p] = plane p of the root at sample 0."""
    nplanes = W.shape[0]
    nn = op.shape[0]
    root = nn - 1
    # rows whose value at a sample depends on that sample alone, read at every sample:
    # computed for the whole chunk at once, before the per-sample loop (their values never
    # change, and nothing reads a sample beyond the prefix end)
    bulk = np.zeros(nn, dtype=np.bool_)
    for nd in range(nn):
        o = op[nd]
        if o == OP_BOOL or o == OP_CMP:
            bulk[nd] = True
        elif o == OP_NOT or o == OP_AND or o == OP_OR:
            bulk[nd] = bulk[c1[nd]] and (o == OP_NOT or bulk[c2[nd]])
    # in blocks of samples, so that the rows of a block stay in the cache (an offline pass
    # over a long trace is otherwise bound by memory traffic: 3 rows of n floats per row)
    b0 = k1
    for nd in range(nn):
        if bulk[nd] and need[nd] != NEED_FIRST:
            b0 = min(b0, fin[nd])
    while b0 < k1:
        b1 = min(b0 + BULK_BLOCK, k1)
        for nd in range(nn):
            if bulk[nd] and need[nd] != NEED_FIRST:
                lo_b = max(fin[nd], b0)
                if lo_b < b1:
                    _pointwise_rows(op[nd], nd, c1[nd], c2[nd], blo[nd], lo_b, b1 - 1, W, tcode, targ,
                                    tstart[nd], tend[nd], flag[nd], sig, stack)
        b0 = b1
    for nd in range(nn):
        if bulk[nd] and need[nd] != NEED_FIRST:
            fin[nd] = k1
    # fused law rows read only pointwise rows: a whole chunk per row
    nlaw = LS.shape[0]
    lawout = np.empty((nlaw, k1 - k0))
    for nd in range(nn):
        if op[nd] == OP_LAW:
            r = lawrow[nd]
            law_chunk(W[0, c1[nd]], W[0, c2[nd]], t, k0, k1, blo[nd], bhi[nd], flag[nd] == 1,
                      LI[r], LF[r], LS[r], LFS[r], lawout[r])
    for k in range(k0, k1):
        for nd in range(nn):
            if bulk[nd] and need[nd] != NEED_FIRST:
                continue
            o = op[nd]
            first = need[nd] == NEED_FIRST
            f0 = fin[nd]
            lo_i = f0
            hi_i = k
            if first:
                lo_i = 0
                hi_i = 0 if f0 == 0 else -1
            a = blo[nd]
            b = bhi[nd]
            ca = c1[nd]
            cb = c2[nd]
            if hi_i >= lo_i:
                if o == OP_BOOL or o == OP_CMP or o == OP_NOT or o == OP_AND or o == OP_OR:
                    _pointwise_rows(o, nd, ca, cb, a, lo_i, hi_i, W, tcode, targ, tstart[nd], tend[nd],
                                    flag[nd], sig, stack)
                elif o == OP_X:
                    for p in range(nplanes):
                        if mode == MODE_INTERVAL:
                            pad = -INF if p == 0 else INF
                        else:
                            pad = -INF if flag[nd] == 1 else INF
                        for i in range(lo_i, hi_i + 1):
                            W[p, nd, i] = W[p, ca, i + 1] if i + 1 <= k else pad
                elif o == OP_Y:
                    pad = -INF if flag[nd] == 1 else INF
                    for p in range(nplanes):
                        for i in range(lo_i, hi_i + 1):
                            W[p, nd, i] = W[p, ca, i - 1] if i >= 1 else pad
                elif o == OP_LAW:
                    W[0, nd, 0] = lawout[lawrow[nd], k - k0]
                elif (o == OP_F or o == OP_G or o == OP_U) and first and b == INF:
                    _fold_first(o, ca, cb, nd, a, t, k, W, fin, fold, foldpos, mode, nplanes)
                elif o == OP_F or o == OP_G:
                    is_max = o == OP_F
                    for p in range(nplanes):
                        slide(W, p, ca, nd, t, k, lo_i, hi_i, a, b, is_max, dq)
                        # eq. 20: an open window may still receive any value
                        if mode == MODE_INTERVAL and ((p == 1) == is_max):
                            pad = INF if is_max else -INF
                            for i in range(lo_i, hi_i + 1):
                                if t[i] + b > t[k]:
                                    W[p, nd, i] = pad
                elif o == OP_U:
                    for p in range(nplanes):
                        open_pad = mode == MODE_INTERVAL and p == 1
                        if b == INF:
                            _until_unbounded(W, p, ca, cb, nd, t, k, lo_i, hi_i, a, open_pad, tmp)
                        else:
                            _until_bounded(W, p, ca, cb, nd, t, k, lo_i, hi_i, a, b, open_pad)
                elif o == OP_O or o == OP_H:
                    is_max = o == OP_O
                    if b == INF:
                        r = auxrow[nd]
                        for p in range(nplanes):
                            _prefix_agg(W[p, ca], auxfin[nd], k, is_max, aux[p, r])
                            ident = -INF if is_max else INF
                            for i in range(lo_i, hi_i + 1):
                                pe = upper_bound(t, t[i] - a, 0, k) - 1
                                W[p, nd, i] = aux[p, r, pe] if pe >= 0 else ident
                        auxfin[nd] = min(fin[ca], k + 1)
                    else:
                        for p in range(nplanes):
                            slide(W, p, ca, nd, t, k, lo_i, hi_i, -b, -a, is_max, dq)
                else:  # OP_S
                    if b == INF:
                        r = auxrow[nd]
                        for p in range(nplanes):
                            _since_unbounded(W, p, ca, cb, nd, t, k, lo_i, hi_i, a, auxfin[nd], aux[p, r])
                        auxfin[nd] = min(fin[ca], fin[cb], k + 1)
                    else:
                        for p in range(nplanes):
                            _since_bounded(W, p, ca, cb, nd, t, k, lo_i, hi_i, a, b)
            # advance the finality frontier
            if o == OP_BOOL or o == OP_CMP:
                fin[nd] = k + 1 if not first else 1
            elif o == OP_NOT:
                fin[nd] = fin[ca] if not first else min(fin[ca], 1)
            elif o == OP_AND or o == OP_OR:
                fin[nd] = min(fin[ca], fin[cb]) if not first else min(fin[ca], fin[cb], 1)
            elif first:
                # an unbounded future window (and a fused law) never closes
                never = o == OP_LAW or ((o == OP_F or o == OP_G or o == OP_U) and b == INF)
                if f0 == 0 and not never and _closed(op, c1, c2, blo, bhi, fin, t, nd, 0, k):
                    fin[nd] = 1
            else:
                # the loops of _closed, specialised per operator (no call per sample)
                f = f0
                tk = t[k]
                f1 = fin[ca]
                if o == OP_X:
                    f = max(f0, min(k, f1 - 1))
                elif o == OP_Y:
                    f = max(f0, min(k + 1, f1 + 1))
                elif o == OP_F or o == OP_G or o == OP_U:
                    if b != INF:
                        f2 = fin[cb] if o == OP_U else k + 1
                        while f <= k:
                            tb = t[f] + b
                            if tb > tk or (f1 <= k and t[f1] <= tb) or (f2 <= k and t[f2] <= tb):
                                break
                            f += 1
                else:  # past operators
                    f2 = fin[cb] if o == OP_S else k + 1
                    g1 = f2 if o == OP_S else f1  # the operand read over the window
                    while f <= k:
                        if o == OP_S and f >= f1:
                            break
                        if g1 <= k and t[g1] <= t[f] - a:
                            break
                        f += 1
                fin[nd] = f
        for p in range(nplanes):
            out[k - k0, p] = W[p, root, 0]


@_inline
def _fold_span(o, ca, cb, p, ta, t, W, j0, j1, best, m1):
    """Fold samples j0 .. j1 - 1 into (best, m1), the running state of ``_fold_first``: F is
    a max and G a min over the samples at or after ``ta``; U keeps the running min ``m1`` of
    its left operand and maxes min(right, m1) (eq. 13 at the first sample)."""
    for j in range(j0, j1):
        if o == OP_U:
            m1 = min(m1, W[p, ca, j])
            if t[j] >= ta:
                best = max(best, min(W[p, cb, j], m1))
        elif t[j] >= ta:
            if o == OP_F:
                best = max(best, W[p, ca, j])
            else:
                best = min(best, W[p, ca, j])
    return best, m1


@_inline
def _fold_first(o, ca, cb, nd, a, t, k, W, fin, fold, foldpos, mode, nplanes):
    """Value at the first sample of an unbounded F / G / U whose parent reads only that
    sample (the top-level ``always`` of a law): a running fold over the operands' final
    values plus a scan of their non-final tail, O(tail) per step (docs/engine.md)."""
    ta = t[0] + a
    limit = fin[ca]
    if o == OP_U:
        limit = min(limit, fin[cb])
    limit = min(limit, k + 1)
    for p in range(nplanes):
        best = fold[p, nd, 0]
        m1 = fold[p, nd, 1]
        # commit the operands' newly final samples
        best, m1 = _fold_span(o, ca, cb, p, ta, t, W, foldpos[nd], limit, best, m1)
        fold[p, nd, 0] = best
        fold[p, nd, 1] = m1
        # the non-final tail, not committed
        best, m1 = _fold_span(o, ca, cb, p, ta, t, W, limit, k + 1, best, m1)
        if mode == MODE_INTERVAL:
            # the window [t0 + a, inf) is always open (eq. 20)
            if o == OP_F and p == 1:
                best = INF
            elif o == OP_G and p == 0:
                best = -INF
            elif o == OP_U and p == 1:
                best = max(best, m1)
        W[p, nd, 0] = best
    foldpos[nd] = max(foldpos[nd], limit)


@_jit
def _until_bounded(W, p, i1, i2, nd, t, k, lo_i, hi_i, a, b, open_pad):
    """eq. 13 by a direct scan of each window: O(window) per sample."""
    for i in range(lo_i, hi_i + 1):
        ta = t[i] + a
        tb = t[i] + b
        best = -INF
        m1 = INF
        j = i
        while j <= k and t[j] <= tb:
            m1 = min(m1, W[p, i1, j])
            if t[j] >= ta:
                best = max(best, min(W[p, i2, j], m1))
            j += 1
        if open_pad and tb > t[k]:
            best = max(best, m1)
        W[p, nd, i] = best


@_jit
def _until_unbounded(W, p, i1, i2, nd, t, k, lo_i, hi_i, a, open_pad, tmp):
    """eq. 13 with I = [a, inf): U0(j) = max(min(r2, r1), min(r1, U0(j+1))) backwards from
    the prefix end (eq. 13a), then U(i) = min(min r1 over [i, st(i)), U0(st(i)))."""
    pad = INF if open_pad else -INF
    s0 = lower_bound(t, t[lo_i] + a, 0, k)
    tmp[k + 1] = pad
    for j in range(k, s0 - 1, -1):
        r1 = W[p, i1, j]
        tmp[j] = max(min(W[p, i2, j], r1), min(r1, tmp[j + 1]))
    st = s0
    for i in range(lo_i, hi_i + 1):
        ta = t[i] + a
        while st <= k and t[st] < ta:
            st += 1
        m1 = INF
        for j in range(i, st):
            m1 = min(m1, W[p, i1, j])
        W[p, nd, i] = min(m1, tmp[st])


@_jit
def _since_bounded(W, p, i1, i2, nd, t, k, lo_i, hi_i, a, b):
    """eq. 17 by a direct scan of each window: O(window) per sample."""
    for i in range(lo_i, hi_i + 1):
        ta = t[i] - b
        tb = t[i] - a
        best = -INF
        m1 = INF
        j = i
        while j >= 0 and t[j] >= ta:
            m1 = min(m1, W[p, i1, j])
            if t[j] <= tb:
                best = max(best, min(W[p, i2, j], m1))
            j -= 1
        W[p, nd, i] = best


@_jit
def _prefix_agg(src, start, k, is_max, acc):
    """acc[j] = max (min) of src[0..j] for j in [start, k] (eqs. 14-15, unbounded)."""
    for j in range(start, k + 1):
        v = src[j]
        if j > 0:
            v = max(v, acc[j - 1]) if is_max else min(v, acc[j - 1])
        acc[j] = v


@_jit
def _since_unbounded(W, p, i1, i2, nd, t, k, lo_i, hi_i, a, start, acc):
    """eq. 17 with I = [a, inf): S0(j) = max(min(r2, r1), min(r1, S0(j-1))) forwards
    (eq. 17a), then S(i) = min(min r1 over (pe(i), i], S0(pe(i)))."""
    for j in range(start, k + 1):
        r1 = W[p, i1, j]
        prev = acc[j - 1] if j > 0 else -INF
        acc[j] = max(min(W[p, i2, j], r1), min(r1, prev))
    for i in range(lo_i, hi_i + 1):
        pe = upper_bound(t, t[i] - a, 0, k) - 1
        m1 = INF
        for j in range(max(pe + 1, 0), i + 1):
            m1 = min(m1, W[p, i1, j])
        W[p, nd, i] = min(m1, acc[pe]) if pe >= 0 else -INF


# state of a fused law conjunct (row r of LI / LF / LS / LFS; docs/engine.md §3)
LI_LO, LI_HI, LI_DL, LI_DP = 0, 1, 2, 3  # per block: sample range; the two deques
LF_VAL, LF_MINA, LF_V, LF_CUMF, LF_CUMB = 0, 1, 2, 3, 4  # per block
(LS_FIRST, LS_LAST, LS_SPLIT, LS_DLH, LS_DLT, LS_DLUPTO, LS_DPH, LS_DPT, LS_PLO, LS_PHI, LS_C) = range(11)
LS_SIZE = 11


def law_state_init(LS, LFS):
    """Empty law states (plain numpy; called once per evaluation)."""
    LS[:, :] = 0
    LS[:, LS_LAST] = -1
    LS[:, LS_DLUPTO] = -1
    LS[:, LS_PHI] = -1
    LFS[:, 0] = np.inf


@_jit
def _rebalance(V, cumF, cumB, g_first, g_last, split):
    """Two-stack min-deque over block ids [g_first, g_last]: cumF[g] = min V[g..split-1],
    cumB[g] = min V[split..g]. Rebuilding around a new split point costs O(blocks) and
    happens O(1) times per block amortised (the classic two-stack deque)."""
    for g in range(split - 1, g_first - 1, -1):
        cumF[g] = V[g] if g == split - 1 else min(V[g], cumF[g + 1])
    for g in range(split, g_last + 1):
        cumB[g] = V[g] if g == split else min(V[g], cumB[g - 1])


@_jit
def law_chunk(A, B, t, k0, k1, a, b, is_max, LI, LF, S, FS, out):
    """Every-prefix robustness of G (A | F[a,b] B) (is_max) or G (A | G[a,b] B), truncated
    mode (eq. 18), for pointwise A, B and a >= 0: out[k] = ρ(φ, π^k).

    ρ(φ, π^k) = min over i <= k of max(A_i, M_k(i)), M_k(i) the max (min) of B over the
    window of i cut at k. A sample i is *final* once a sample beyond t_i + b arrived; the
    minimum over final samples is a running minimum. The live samples are grouped into
    blocks of equal M_k (M_k is monotone in i, so blocks are contiguous); a new B_k
    merges the right-most blocks whose value it dominates. A block contributes
    V = max(min A over the block, its M); a two-stack min-deque over the blocks keeps
    min V, monotone deques keep min A of the left-most block and of the samples whose
    window has not started. Every sample and block enters and leaves each structure once:
    O(n) amortised in total, independent of the window length (docs/engine.md §3).
    """
    g_lo, g_hi, dl, dp = LI[LI_LO], LI[LI_HI], LI[LI_DL], LI[LI_DP]
    g_val, g_minA, V, cumF, cumB = LF[LF_VAL], LF[LF_MINA], LF[LF_V], LF[LF_CUMF], LF[LF_CUMB]
    g_first = S[LS_FIRST]
    g_last = S[LS_LAST]
    split = S[LS_SPLIT]
    dl_h = S[LS_DLH]
    dl_t = S[LS_DLT]
    dl_upto = S[LS_DLUPTO]
    dp_h = S[LS_DPH]
    dp_t = S[LS_DPT]
    p_lo = S[LS_PLO]
    p_hi = S[LS_PHI]
    c = S[LS_C]
    finals = FS[0]
    for k in range(k0, k1):
        tk = t[k]
        # 1. samples whose window ended before t_k are final
        while c < k and t[c] + b < tk:
            if g_first <= g_last:
                g = g_first
                e = max(A[c], g_val[g])
                g_lo[g] += 1
                if g_lo[g] > g_hi[g]:
                    g_first += 1
                    if g >= split and g_first <= g_last:
                        # it was the bottom of the back stack: rebuild around a new split
                        split = max(g_first + 1, (g_first + g_last + 1) // 2)
                        _rebalance(V, cumF, cumB, g_first, g_last, split)
                    elif split < g_first:
                        split = g_first
                    dl_h = 0
                    dl_t = 0
                    dl_upto = -1
                else:
                    if dl_upto < g_lo[g] - 1:
                        dl_h = 0
                        dl_t = 0
                        dl_upto = g_lo[g] - 1
                    while dl_upto < g_hi[g]:
                        dl_upto += 1
                        v = A[dl_upto]
                        while dl_t > dl_h and A[dl[dl_t - 1]] >= v:
                            dl_t -= 1
                        dl[dl_t] = dl_upto
                        dl_t += 1
                    while dl_h < dl_t and dl[dl_h] < g_lo[g]:
                        dl_h += 1
                    g_minA[g] = A[dl[dl_h]]
                    V[g] = max(g_minA[g], g_val[g])
                    if split <= g:
                        # the left-most block sits in the back stack: move the split
                        split = max(g_first + 1, (g_first + g_last + 1) // 2)
                        _rebalance(V, cumF, cumB, g_first, g_last, split)
                    else:
                        cumF[g] = V[g] if g == split - 1 else min(V[g], cumF[g + 1])
            else:
                e = A[c] if is_max else INF
                p_lo += 1
                while dp_h < dp_t and dp[dp_h] < p_lo:
                    dp_h += 1
            finals = min(finals, e)
            c += 1
        # 2. sample k joins the pending samples
        if p_lo > p_hi:
            p_lo = k
            dp_h = 0
            dp_t = 0
        p_hi = k
        v = A[k]
        while dp_t > dp_h and A[dp[dp_t - 1]] >= v:
            dp_t -= 1
        dp[dp_t] = k
        dp_t += 1
        # 3. pending samples whose window starts at t_k
        q = p_lo
        mina_new = INF
        while q <= p_hi and t[q] + a <= tk:
            mina_new = min(mina_new, A[q])
            q += 1
        bk = B[k]
        new_lo = p_lo
        new_hi = q - 1
        merged = q > p_lo
        # 4. B_k dominates the right-most blocks: merge them
        while g_last >= g_first and ((g_val[g_last] <= bk) if is_max else (g_val[g_last] >= bk)):
            new_lo = g_lo[g_last]
            if not merged:
                new_hi = g_hi[g_last]
            merged = True
            mina_new = min(mina_new, g_minA[g_last])
            if g_last < split:
                # the back stack is empty: rebuild so that it holds the right half
                split = (g_first + g_last + 1) // 2
                _rebalance(V, cumF, cumB, g_first, g_last, split)
            g_last -= 1
        if merged:
            g_last += 1
            g_lo[g_last] = new_lo
            g_hi[g_last] = new_hi
            g_val[g_last] = bk
            g_minA[g_last] = mina_new
            V[g_last] = max(mina_new, bk)
            if g_last == split:
                cumB[g_last] = V[g_last]
            else:
                cumB[g_last] = min(V[g_last], cumB[g_last - 1])
        if q > p_lo:
            p_lo = q
            while dp_h < dp_t and dp[dp_h] < p_lo:
                dp_h += 1
        # 5. the prefix value
        r = finals
        if g_first < split:
            r = min(r, cumF[g_first])
        if g_last >= split:
            r = min(r, cumB[g_last])
        if is_max and p_lo <= p_hi:
            r = min(r, A[dp[dp_h]])
        out[k - k0] = r
    S[LS_FIRST] = g_first
    S[LS_LAST] = g_last
    S[LS_SPLIT] = split
    S[LS_DLH] = dl_h
    S[LS_DLT] = dl_t
    S[LS_DLUPTO] = dl_upto
    S[LS_DPH] = dp_h
    S[LS_DPT] = dp_t
    S[LS_PLO] = p_lo
    S[LS_PHI] = p_hi
    S[LS_C] = c
    FS[0] = finals


@_jit
def tail_skip(body, lb, t, reach, D, need):
    """The every-prefix value of G ψ for a bounded ψ, where it does not depend on the tail
    (docs/engine.md §3b). ``body`` is ψ offline (the whole trace), ``lb`` a lower bound of
    ψ's value at sample i on every prefix k >= i, ``reach`` how far ψ looks ahead.

    Sample i is final for prefix k once no sample of π^k's cut-off can lie within reach:
    t_i + reach < t_{k+1} (t_n = inf). D[k] = min of ``body`` over the final samples (a
    running minimum); need[k] says whether the non-final tail can go below it (its minimum
    ``lb``, a monotone deque over the tail, is < D[k]). Where need[k] is false, ρ_k = D[k]
    exactly: the tail's values are >= lb >= D[k]. O(n) in total."""
    n = t.shape[0]
    dq = np.empty(n, dtype=np.int64)
    head = 0
    tail = 0
    f = 0
    run_min = INF
    for k in range(n):
        v = lb[k]
        while tail > head and lb[dq[tail - 1]] >= v:
            tail -= 1
        dq[tail] = k
        tail += 1
        tn = t[k + 1] if k + 1 < n else INF
        while f <= k:
            tf = t[f] + reach
            # a margin far above the rounding of nested window ends (t_i + a) + b
            if not (tf + 1e-9 * (abs(tf) + 1.0) < tn):
                break
            run_min = min(run_min, body[f])
            f += 1
        while head < tail and dq[head] < f:
            head += 1
        D[k] = run_min
        need[k] = head < tail and lb[dq[head]] < run_min


# ------------------------------------------------------------ packed engine state
# The online monitor calls ``run`` once per sample. Unboxing its 30-odd array arguments
# costs numba about 0.1 µs each, far more than the step; ``run_packed`` takes the whole
# state as two flat buffers (``offline.EngineState.pack``) and slices them back into the
# arrays of ``run`` inside compiled code, where views are free.
# Header of the int64 buffer: sizes, then the offsets of the int arrays, then those of the
# float arrays (in the order of offline.PACK_INT / offline.PACK_FLOAT).
PH_NN, PH_NPLANES, PH_CAP, PH_MODE, PH_NAUX, PH_NLAW, PH_LCAP, PH_NTC, PH_NSTACK = range(9)
PH_SIZES = 9
PACK_NINT = 16
PACK_NFLOAT = 10
PH_SIZE = PH_SIZES + PACK_NINT + PACK_NFLOAT


@_jit
def run_packed(I, F, sig, t, k0, k1, out):
    """``run`` over a packed state: I (int64) and F (float64) as laid out by
    ``offline.EngineState.pack``."""
    nn = I[PH_NN]
    npl = I[PH_NPLANES]
    cap = I[PH_CAP]
    naux = I[PH_NAUX]
    nlaw = I[PH_NLAW]
    lcap = I[PH_LCAP]
    ntc = I[PH_NTC]
    nst = I[PH_NSTACK]
    o = PH_SIZES
    op = I[I[o]: I[o] + nn]
    c1 = I[I[o + 1]: I[o + 1] + nn]
    c2 = I[I[o + 2]: I[o + 2] + nn]
    flag = I[I[o + 3]: I[o + 3] + nn]
    need = I[I[o + 4]: I[o + 4] + nn]
    tstart = I[I[o + 5]: I[o + 5] + nn]
    tend = I[I[o + 6]: I[o + 6] + nn]
    tcode = I[I[o + 7]: I[o + 7] + ntc]
    auxrow = I[I[o + 8]: I[o + 8] + nn]
    lawrow = I[I[o + 9]: I[o + 9] + nn]
    fin = I[I[o + 10]: I[o + 10] + nn]
    auxfin = I[I[o + 11]: I[o + 11] + nn]
    foldpos = I[I[o + 12]: I[o + 12] + nn]
    dq = I[I[o + 13]: I[o + 13] + cap + 1]
    LI = I[I[o + 14]: I[o + 14] + nlaw * 4 * lcap].reshape((nlaw, 4, lcap))
    LS = I[I[o + 15]: I[o + 15] + nlaw * LS_SIZE].reshape((nlaw, LS_SIZE))
    o = PH_SIZES + PACK_NINT
    blo = F[I[o]: I[o] + nn]
    bhi = F[I[o + 1]: I[o + 1] + nn]
    targ = F[I[o + 2]: I[o + 2] + ntc]
    W = F[I[o + 3]: I[o + 3] + npl * nn * cap].reshape((npl, nn, cap))
    aux = F[I[o + 4]: I[o + 4] + npl * naux * cap].reshape((npl, naux, cap))
    fold = F[I[o + 5]: I[o + 5] + npl * nn * 2].reshape((npl, nn, 2))
    tmp = F[I[o + 6]: I[o + 6] + cap + 2]
    stack = F[I[o + 7]: I[o + 7] + nst]
    LF = F[I[o + 8]: I[o + 8] + nlaw * 5 * lcap].reshape((nlaw, 5, lcap))
    LFS = F[I[o + 9]: I[o + 9] + nlaw].reshape((nlaw, 1))
    run(op, c1, c2, blo, bhi, flag, need, tstart, tend, tcode, targ, auxrow, lawrow,
        sig, t, W, aux, fin, auxfin, fold, foldpos, I[PH_MODE], dq, tmp, stack, LI, LF, LS, LFS, k0, k1, out)
