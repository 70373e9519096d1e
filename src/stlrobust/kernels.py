"""The numba kernels: flat loops over arrays, no Python objects.

One incremental evaluator runs every mode (docs/engine.md):

* ``run_packed(I, F, sig, t, k0, k1, out)`` brings every row of a ``Program`` (laid out in
  the packed state I, F) up to date for the prefixes ending at samples k0 .. k1 - 1 and records the root's value at the first sample (eq. 18, the
  truncated prefix robustness, or eq. 20's interval). Each row keeps ``fin``, the number
  of leading samples whose value is final (its windows are closed: no later sample can
  enter them, eq. 9, and its operands are final there); a step recomputes only the
  samples from ``fin`` to ``k``. Offline evaluation is a single step at ``k = n - 1``
  with nothing final yet; the online monitor calls ``step`` per update (it stores and
  checks the sample, then runs one step) and ``run_packed`` per chunk.
* ``law_chunk`` is the resumable O(1)-amortised-per-sample kernel of the law shape
  ``G (A | F[a,b] B)`` / ``G (A | G[a,b] B)`` with pointwise A, B (every prefix, and the
  fused law rows of the online monitor).

Planes: ``W[0]`` holds the value (truncated mode) or the lower bound of the robust
satisfaction interval (interval mode), ``W[1]`` the upper bound (eqs. 19-20).

No ``fastmath``: ±inf are meaningful robustness values. ``error_model="numpy"`` makes
``x / 0`` IEEE (±inf), as eq. 2 says. This module imports no numba: its functions run as
plain Python until the compiled tier is activated (``tier``; small jobs never need it), then
each is compiled on first call and kept in the on-disk kernel cache (``kernel_cache``: keyed
on every source file of the package, so a changed constant of ``program.py`` is never
served from a stale entry). The online step's C-callback entry point lives in ``_native``.
"""

from __future__ import annotations

import math

import numpy as np

from .kernel_cache import STLROBUST
from .tier import kernel

from .program import (
    C_EQ,
    C_GT,
    C_LT,
    C_NE,
    NEED_FIRST,
    OP_ADIFF,
    OP_AND,
    OP_BOOL,
    OP_CMP,
    OP_F,
    OP_G,
    OP_H,
    OP_LAW,
    LAW_F,
    LAW_U,
    LAW_U_RTAMT,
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
    T_EXP,
    T_LOG,
    T_MUL,
    T_NEG,
    T_POW,
    T_SIG,
    T_SQRT,
    T_SUB,
)

INF = np.inf
MODE_TRUNCATED = 0
MODE_INTERVAL = 1
# samples per block of the pointwise rows (run): 2,048 float64 = 16 KiB per row
BULK_BLOCK = 2048

# ------------------------------------------------------------ packed engine state
# The whole state of an evaluation lives in two flat buffers, I (int64) and F (float64),
# laid out by ``offline.EngineState``: numba unboxes every array argument of a call from
# Python (about 0.1 µs each) and every view built in compiled code costs reference
# counting, so the program and the per-node state are grouped into two node tables and the
# kernels index the buffers directly where they can.
# The header of I: sizes, the stream position and status, then the regions' offsets.
(PH_NN, PH_NPLANES, PH_CAP, PH_MODE, PH_NAUX, PH_NLAW, PH_LAWS, PH_LAWTREE, PH_LCAP, PH_NTC, PH_NSIG, PH_K,
 PH_STATUS, PH_STATUS_ARG, PH_ENGINE) = range(15)
# PH_ENGINE: the address of the evaluator's C callback in this process (``fast_step``), set by
# the online monitor; 0 in a template
PH_SIZES = 15
# offsets of the regions (offline.PACK_INT, then offline.PACK_FLOAT, in this order)
PO_T, PO_TCODE, PO_LI = range(PH_SIZES, PH_SIZES + 3)
PO_FB, PO_TARG, PO_STACK, PO_OUT, PO_W, PO_AUX, PO_TMP, PO_LF, PO_TIME, PO_SIG = range(PH_SIZES + 3, PH_SIZES + 13)
PH_SIZE = PH_SIZES + 13
# the int node table T (one row per node): program, needs, the bulk flag (a pointwise row
# read at every sample), frontiers, and the scalars of a fused law row (law_chunk)
(TC_OP, TC_C1, TC_C2, TC_FLAG, TC_NEED, TC_TS, TC_TE, TC_AUX, TC_LAW, TC_BULK, TC_FIN, TC_AUXFIN, TC_FOLDPOS,
 LS_FIRST, LS_LAST, LS_SPLIT, LS_DLB, LS_DLUPTO, LS_DPH, LS_DPT, LS_PLO, LS_PHI, LS_C, TC_C3) = range(24)
# TC_C3: the left operand's row of an until law (OP_LAW with flag LAW_U / LAW_U_RTAMT);
# LS_UG, LS_UH, LS_UT: its last sample whose window has started, the slots of its gap deque
LS_UG, LS_UH, LS_UT = 24, 25, 26
# TC_SS + SS_COLS * p + SS_*: the window state of a bounded since row in plane p, kept
# between steps (_window_until): candidate deque slots, gap deque slots, the window's near
# and far ends, the farthest candidate not pushed yet, the next sample to resume at; a
# bounded once / historically row keeps its deque slots in SS_H, SS_TL, the next sample to
# push in SS_NR and the next sample to resume at in SS_NEXT (_window_minmax)
TC_SS = 27
SS_H, SS_TL, SS_DH, SS_DT, SS_NR, SS_FR, SS_PB, SS_NEXT = range(8)
SS_COLS = 8
T_COLS = TC_SS + 2 * SS_COLS
# the float node table FB: interval bounds, a law row's minimum over its final samples,
# the first-sample fold of plane p at FC_FOLD + 2p (best) and FC_FOLD + 2p + 1 (U's m1),
# a law row's running minimum of A over the newest samples of its left-most block; an
# until law row (one plane) keeps its clamp (until_fold) in FC_FOLD (H) and FC_FOLD + 1 (L)
FC_LO, FC_HI, FC_FINALS, FC_FOLD, FC_BACK = 0, 1, 2, 3, 7
FB_COLS = 8

# The engine's kernels allocate nothing: every array they touch is a view of the packed
# buffers or an argument, owned by the Python caller for the whole call. So they are
# compiled without numba's reference counting (``_nrt=False``, the option numba's own
# tests use): with it, every view and every array argument of an inner call costs a call
# to NRT_incref / NRT_decref, about half of an online step (docs/engine.md §4).
_jit = kernel(STLROBUST, error_model="numpy", nogil=True, _nrt=False)
# small helpers called per row and sample: inlined into run_packed (no cache entry of their own)
_inline = kernel(STLROBUST, error_model="numpy", nogil=True, inline="always", _nrt=False)
# kernels that allocate their own scratch arrays
_jit_alloc = kernel(STLROBUST, error_model="numpy", nogil=True)


# views of the packed buffers: a reshape in the Python tier; compiled, the same view built
# directly (``_views``: a compiled reshape calls numba's runtime for every view)
_view = kernel(STLROBUST, compiled_by="stlrobust._views")


@_view
def _table(buf, at, n0, n1):
    """buf[at : at + n0 * n1] as an (n0, n1) array."""
    return buf[at: at + n0 * n1].reshape((n0, n1))


@_view
def _cube(buf, at, n0, n1, n2):
    """buf[at : at + n0 * n1 * n2] as an (n0, n1, n2) array."""
    return buf[at: at + n0 * n1 * n2].reshape((n0, n1, n2))


@_inline
def apply_binary(c, x, y):
    """x op y for the postfix term code c (T_ADD, T_SUB, T_MUL or T_DIV): the arithmetic
    of an atom's terms, shared by the offline, online and past-time kernels."""
    if c == T_ADD:
        return x + y
    if c == T_SUB:
        return x - y
    if c == T_MUL:
        return x * y
    if c == T_POW:
        # C's pow with its IEEE special cases (eq. 2a); on float64 scalars numpy's power in
        # the Python tier is the same C pow
        return x ** y
    return x / y  # T_DIV


# the largest x with exp(x) finite in float64: above it C's exp overflows to +inf
EXP_MAX = 709.782712893384


@_inline
def apply_function(c, x):
    """sqrt, exp or log of x for the postfix term code c (eq. 2a): C's functions, with the
    IEEE results of a domain error (sqrt(-1) and log(-1) are NaN, log(0) is -inf, an
    overflow of exp +inf), which an atom scores by eq. 4. The domain is tested here, so
    that the Python tier (where ``math`` raises instead) gives the same values as compiled
    code. Shared by the offline, online and past-time kernels."""
    if x != x:
        return x
    if c == T_SQRT:
        return np.nan if x < 0.0 else math.sqrt(x)
    if c == T_EXP:
        return INF if x > EXP_MAX else math.exp(x)
    if x < 0.0:  # T_LOG
        return np.nan
    return -INF if x == 0.0 else math.log(x)


@_inline
def score_difference(d, cmp):
    """The robustness of an atom whose difference left - right is d (eqs. 2-4): -d for <
    and <=, d for > and >=, -|d| for ==, |d| for !=; a NaN difference (inf - inf, 0 * inf)
    scores 0. Shared by the offline, online and past-time kernels."""
    if d != d:
        return 0.0
    if cmp == C_LT:
        return -d
    if cmp == C_GT:
        return d
    if cmp == C_EQ:
        return -abs(d)
    return abs(d)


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
def atom_range(I, F, ts, te, dta, st0, sig, lo_i, hi_i, cmp, W, nd):
    """W[:, nd, i] = robustness of the atom ``left cmp right`` at samples lo_i..hi_i. Its
    postfix code is I[ts:te], the code's arguments F[ts + dta : te + dta], the interpreter's
    stack F[st0:] (the packed buffers: no views per call)."""
    if te - ts == 3 and I[ts] == T_SIG and I[ts + 1] == T_CONST and I[ts + 2] == T_SUB:
        # the common atom "signal cmp constant": no interpreter
        s = np.int64(F[ts + dta])
        c = F[ts + 1 + dta]
        for i in range(lo_i, hi_i + 1):
            v = score_difference(sig[s, i] - c, cmp)
            for p in range(W.shape[0]):
                W[p, nd, i] = v
        return
    for i in range(lo_i, hi_i + 1):
        v = atom_value(I, F, ts, te, dta, st0, sig, i, cmp)
        for p in range(W.shape[0]):
            W[p, nd, i] = v


@_inline
def atom_value(I, F, ts, te, dta, st0, sig, i, cmp):
    """Robustness of the atom ``left cmp right`` at sample i (eqs. 2-4); the postfix code
    computes d = left - right. A NaN difference (inf - inf, 0 * inf) scores 0 (eq. 4).
    Inlined into ``atom_range`` (no per-sample call)."""
    sp = st0
    for p in range(ts, te):
        c = I[p]
        if c == T_CONST:
            F[sp] = F[p + dta]
            sp += 1
        elif c == T_SIG:
            F[sp] = sig[np.int64(F[p + dta]), i]
            sp += 1
        elif c == T_NEG:
            F[sp - 1] = -F[sp - 1]
        elif c == T_ABS:
            F[sp - 1] = abs(F[sp - 1])
        elif c == T_SQRT or c == T_EXP or c == T_LOG:
            F[sp - 1] = apply_function(c, F[sp - 1])
        else:
            sp -= 1
            F[sp - 1] = apply_binary(c, F[sp - 1], F[sp])
    return score_difference(F[st0], cmp)


@_inline
def _pointwise_rows(o, nd, ca, cb, a, lo_i, hi_i, W, I, F, ts, te, dta, st0, cmp, sig):
    """Rows of the pointwise operators (eqs. 1-6) at samples lo_i .. hi_i, every plane."""
    nplanes = W.shape[0]
    if o == OP_BOOL:
        for p in range(nplanes):
            for i in range(lo_i, hi_i + 1):
                W[p, nd, i] = a
    elif o == OP_CMP:
        atom_range(I, F, ts, te, dta, st0, sig, lo_i, hi_i, cmp, W, nd)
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
    elif o == OP_ADIFF:
        # rtamt's iff -|a - b| (cmp 0) and xor |a - b| (cmp 1), eq. 8r: scored as the
        # atoms a == b / a != b are (eqs. 3-4), so inf - inf gives 0; truncated mode only
        sc = C_NE if cmp == 1 else C_EQ
        for p in range(nplanes):
            for i in range(lo_i, hi_i + 1):
                W[p, nd, i] = score_difference(W[p, ca, i] - W[p, cb, i], sc)
    else:  # OP_OR
        for p in range(nplanes):
            for i in range(lo_i, hi_i + 1):
                W[p, nd, i] = max(W[p, ca, i], W[p, cb, i])


@_jit
def slide(src, dst, t, k, lo_i, hi_i, a, b, is_max, S):
    """dst[i] = max (or min) of src[j] over the samples j <= k with
    t[i] + a <= t[j] <= t[i] + b, for i in [lo_i, hi_i] (eqs. 9-11, 14, 15); an empty
    window gives -inf (max) / +inf (min). ``S`` is scratch for k + 1 floats.

    Both window ends move forward with i, so the window is a queue: a *back* part
    [B, R) kept as one running max, and a *front* part [L, B) as suffix maxima S[j] =
    max src[j .. B-1], rebuilt from the back when the window start passes B (the
    two-stack queue; van Herk / Gil-Werman with blocks cut where the window needs them).
    Each sample is combined at most twice and the loops have no data-dependent branches
    (a monotone deque, Lemire's streaming max, pops a data-dependent number of entries and
    costs about 2.5x as much offline). Ties go to the later sample (``x if x > y else y``
    with x the earlier), so the result is the value of the last sample attaining the
    maximum, as the deque gives it: -0.0 and 0.0 compare equal but differ in bits."""
    ident = -INF if is_max else INF
    # the first sample of the first window: at or after lo_i when a >= 0 (a short search)
    R = lower_bound(t, t[lo_i] + a, lo_i, k) if a >= 0 else lower_bound(t, t[lo_i] + a, 0, lo_i)
    L = R
    B = R
    back = ident
    for i in range(lo_i, hi_i + 1):
        ta = t[i] + a
        tb = t[i] + b
        while R <= k and t[R] < ta:
            R += 1  # never in a window: later windows start later
        if is_max:
            while R <= k and t[R] <= tb:
                v = src[R]
                back = back if back > v else v
                R += 1
        else:
            while R <= k and t[R] <= tb:
                v = src[R]
                back = back if back < v else v
                R += 1
        while L < R and t[L] < ta:
            L += 1
        if L >= B:
            # the front is used up: the window's samples [L, R) become the front
            if R > L:
                acc = src[R - 1]
                S[R - 1] = acc
                if is_max:
                    for j in range(R - 2, L - 1, -1):
                        v = src[j]
                        acc = v if v > acc else acc
                        S[j] = acc
                else:
                    for j in range(R - 2, L - 1, -1):
                        v = src[j]
                        acc = v if v < acc else acc
                        S[j] = acc
            B = R
            back = ident
        if L < B:
            x = S[L]
            if is_max:
                dst[i] = x if x > back else back
            else:
                dst[i] = x if x < back else back
        else:
            dst[i] = back


@_jit
def _window_minmax(src, dst, t, lo_i, hi_i, a, b, is_max, D, scratch, S, srow, so):
    """dst[i] = max (or min) of src[j] over the samples j with t[i] - b <= t[j] <= t[i] - a
    (bounded once / historically, eqs. 14-15), for i in [lo_i, hi_i]; an empty window
    gives -inf (max) / +inf (min).

    A call that starts where the previous one ended (lo_i = the stored next sample, which
    happens only when the previous samples became final, so the window's samples are final
    too) resumes the streaming maximum of Lemire ("Streaming maximum-minimum filter using no
    more than three comparisons per element", 2006; the form of Donzé, Ferrère and Maler,
    CAV 2013): a deque of the window's sample indices (D, slots [h, tl), oldest first) whose
    values decrease (max) from the oldest to the newest, so the oldest is the window's
    maximum. Every sample enters and leaves the deque once: an online step costs O(1)
    amortised whatever the window's length. A call that cannot resume (an offline pass, or
    samples that were not final) computes lo_i .. hi_i - 1 with ``slide`` (cheaper for a
    whole trace: no data-dependent branches) and rebuilds the deque for hi_i alone.

    Ties go to the later sample (a new sample removes the older ones it equals), as in
    ``slide``: the value is the last sample attaining the maximum (-0.0 and 0.0 compare
    equal but differ in bits). Indices are stored as floats (exact below 2^53). The
    comparisons with the window ends are ``slide``'s (t[j] >= t[i] + (-b),
    t[j] <= t[i] + (-a)), so the two give the same windows."""
    ident = -INF if is_max else INF
    lo = lo_i
    if S[srow, so + SS_NEXT] == lo_i:
        h = S[srow, so + SS_H]
        tl = S[srow, so + SS_TL]
        r = S[srow, so + SS_NR]  # the next sample to push
    else:
        if hi_i > lo_i:
            slide(src, dst, t, hi_i, lo_i, hi_i - 1, -b, -a, is_max, scratch)
            lo = hi_i
        h = 0
        tl = 0
        r = lower_bound(t, t[lo] + -b, 0, lo)
    for i in range(lo, hi_i + 1):
        ta = t[i] + -b
        tb = t[i] + -a
        # samples after i lie after t[i] >= tb: r never passes i + 1
        while r <= i and t[r] <= tb:
            if t[r] >= ta:
                v = src[r]
                if is_max:
                    while tl > h and src[np.int64(D[tl - 1])] <= v:
                        tl -= 1
                else:
                    while tl > h and src[np.int64(D[tl - 1])] >= v:
                        tl -= 1
                D[tl] = r
                tl += 1
            r += 1
        while tl > h and t[np.int64(D[h])] < ta:
            h += 1
        dst[i] = src[np.int64(D[h])] if tl > h else ident
    S[srow, so + SS_H] = h
    S[srow, so + SS_TL] = tl
    S[srow, so + SS_NR] = r
    S[srow, so + SS_NEXT] = hi_i + 1


@_jit
def _closed(T, FB, t, nd, i, k):
    """Is node nd's value at sample i final once samples 0..k are known? (docs/engine.md)"""
    o = T[nd, TC_OP]
    if o == OP_BOOL or o == OP_CMP:
        return True
    if o == OP_LAW:
        return False
    c1 = T[nd, TC_C1]
    c2 = T[nd, TC_C2]
    if o == OP_NOT:
        return i < T[c1, TC_FIN]
    if o == OP_AND or o == OP_OR or o == OP_ADIFF:
        return i < T[c1, TC_FIN] and i < T[c2, TC_FIN]
    if o == OP_F or o == OP_G or o == OP_U:
        b = FB[nd, FC_HI]
        if b == INF:
            return False
        tb = t[i] + b
        if tb > t[k]:
            return False  # a later sample may still enter the window
        # the last sample of the window, en <= k, must be final: no sample from fin on
        # lies in the window (t is increasing)
        f1 = T[c1, TC_FIN]
        if f1 <= k and t[f1] <= tb:
            return False
        if o == OP_U:
            f2 = T[c2, TC_FIN]
            if f2 <= k and t[f2] <= tb:
                return False
        return True
    if o == OP_X:
        return i + 1 <= k and i + 1 < T[c1, TC_FIN]
    if o == OP_Y:
        return i - 1 < T[c1, TC_FIN]
    # past windows lie inside 0..i: their last sample must be final
    tb = t[i] - FB[nd, FC_LO]
    f1 = T[c1, TC_FIN]
    if o == OP_S:
        if i >= f1:
            return False
        f2 = T[c2, TC_FIN]
        return not (f2 <= k and t[f2] <= tb)
    return not (f1 <= k and t[f1] <= tb)


@_jit
def run_packed(I, F, sig, t, k0, k1, out):
    """For k = k0 .. k1 - 1, bring every node up to date for the prefix ending at sample k
    (see the module doc) and record out[k - k0, p] = plane p of the root at sample 0.

    The state is the two packed buffers I (int64) and F (float64) laid out by
    ``offline.EngineState`` (see "packed engine state" below): the per-node program and
    frontiers are one (nodes, T_COLS) int table, the bounds, folds and law minima one
    (nodes, FB_COLS) float table, so a call builds three views (a view costs reference
    counting); the scratch arrays are sliced only in the branches that use them."""
    nn = I[PH_NN]
    nplanes = I[PH_NPLANES]
    cap = I[PH_CAP]
    mode = I[PH_MODE]
    T = _table(I, I[PO_T], nn, T_COLS)
    FB = _table(F, I[PO_FB], nn, FB_COLS)
    W = _cube(F, I[PO_W], nplanes, nn, cap)
    dta = I[PO_TARG] - I[PO_TCODE]  # an atom's code arguments sit at its code's position + dta
    st0 = I[PO_STACK]
    root = nn - 1
    # rows whose value at a sample depends on that sample alone, read at every sample
    # (TC_BULK, set with the needs): computed for the whole chunk at once, before the
    # per-sample loop (their values never change, and nothing reads a sample beyond the
    # prefix end), in blocks of samples, so that the rows of a block stay in the cache (an
    # offline pass over a long trace is otherwise bound by memory traffic)
    b0 = k1
    for nd in range(nn):
        if T[nd, TC_BULK]:
            b0 = min(b0, T[nd, TC_FIN])
    while b0 < k1:
        b1 = min(b0 + BULK_BLOCK, k1)
        for nd in range(nn):
            if T[nd, TC_BULK]:
                lo_b = max(T[nd, TC_FIN], b0)
                if lo_b < b1:
                    _pointwise_rows(T[nd, TC_OP], nd, T[nd, TC_C1], T[nd, TC_C2], FB[nd, FC_LO], lo_b, b1 - 1, W,
                                    I, F, T[nd, TC_TS], T[nd, TC_TE], dta, st0, T[nd, TC_FLAG], sig)
        b0 = b1
    for nd in range(nn):
        if T[nd, TC_BULK]:
            T[nd, TC_FIN] = k1
    # fused law rows read only pointwise rows: a whole chunk per row, written into the
    # law row's own samples k0 .. k1 - 1 (read back by the per-sample loop)
    if I[PH_LAWS] > 0:
        _law_rows(I, F, T, FB, W[0], t, k0, k1)
        if I[PH_LAWTREE]:
            # every other row is pointwise or a connective over law rows read at the first
            # sample (a conjunction of laws): a chunk per row, as for the law rows, instead
            # of the per-sample loop (the same min / max / negation; no row ever becomes
            # final, so no frontier moves)
            _law_tree(T, W[0], k0, k1, out)
            return
    for k in range(k0, k1):
        for nd in range(nn):
            if T[nd, TC_BULK]:
                continue
            o = T[nd, TC_OP]
            first = T[nd, TC_NEED] == NEED_FIRST
            f0 = T[nd, TC_FIN]
            lo_i = f0
            hi_i = k
            if first:
                lo_i = 0
                hi_i = 0 if f0 == 0 else -1
            a = FB[nd, FC_LO]
            b = FB[nd, FC_HI]
            ca = T[nd, TC_C1]
            cb = T[nd, TC_C2]
            if hi_i >= lo_i:
                if o == OP_BOOL or o == OP_CMP or o == OP_NOT or o == OP_AND or o == OP_OR or o == OP_ADIFF:
                    _pointwise_rows(o, nd, ca, cb, a, lo_i, hi_i, W, I, F, T[nd, TC_TS], T[nd, TC_TE], dta, st0,
                                    T[nd, TC_FLAG], sig)
                elif o == OP_X:
                    for p in range(nplanes):
                        if mode == MODE_INTERVAL:
                            pad = -INF if p == 0 else INF
                        else:
                            pad = -INF if T[nd, TC_FLAG] == 1 else INF
                        for i in range(lo_i, hi_i + 1):
                            W[p, nd, i] = W[p, ca, i + 1] if i + 1 <= k else pad
                elif o == OP_Y:
                    pad = -INF if T[nd, TC_FLAG] == 1 else INF
                    for p in range(nplanes):
                        for i in range(lo_i, hi_i + 1):
                            W[p, nd, i] = W[p, ca, i - 1] if i >= 1 else pad
                elif o == OP_LAW:
                    W[0, nd, 0] = W[0, nd, k]
                elif (o == OP_F or o == OP_G or o == OP_U) and first and b == INF:
                    _fold_first(o, ca, cb, nd, a, t, k, W, T, FB, mode, nplanes, T[nd, TC_FLAG])
                elif o == OP_F or o == OP_G:
                    is_max = o == OP_F
                    scratch = F[I[PO_TMP]: I[PO_TMP] + cap + 2]
                    for p in range(nplanes):
                        slide(W[p, ca], W[p, nd], t, k, lo_i, hi_i, a, b, is_max, scratch)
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
                            tmp = F[I[PO_TMP]: I[PO_TMP] + cap + 2]
                            _until_unbounded(W, p, ca, cb, nd, t, k, lo_i, hi_i, a, open_pad, tmp, T[nd, TC_FLAG])
                        else:
                            m = cap + 2
                            t0 = I[PO_TMP]
                            _window_until(W, p, ca, cb, nd, t, k, lo_i, hi_i, a, b, open_pad, T[nd, TC_FLAG], False,
                                          F[t0: t0 + m], F[t0 + m: t0 + 2 * m], F[t0 + 2 * m: t0 + 3 * m],
                                          F[t0 + 3 * m: t0 + 4 * m], T, -1, 0)
                elif o == OP_O or o == OP_H:
                    is_max = o == OP_O
                    if b == INF:
                        r = T[nd, TC_AUX]
                        aux = _aux_view(I, F)
                        for p in range(nplanes):
                            _prefix_agg(W[p, ca], T[nd, TC_AUXFIN], k, is_max, aux[p, r])
                            ident = -INF if is_max else INF
                            for i in range(lo_i, hi_i + 1):
                                pe = upper_bound(t, t[i] - a, 0, k) - 1
                                W[p, nd, i] = aux[p, r, pe] if pe >= 0 else ident
                        T[nd, TC_AUXFIN] = min(T[ca, TC_FIN], k + 1)
                    else:
                        # the window's monotone deque persists in the row's auxiliary row
                        # and its T columns, so that an online step resumes it
                        r = T[nd, TC_AUX]
                        aux = _aux_view(I, F)
                        scratch = F[I[PO_TMP]: I[PO_TMP] + cap + 2]
                        for p in range(nplanes):
                            _window_minmax(W[p, ca], W[p, nd], t, lo_i, hi_i, a, b, is_max, aux[p, r], scratch, T,
                                           nd, TC_SS + SS_COLS * p)
                else:  # OP_S
                    if b == INF:
                        r = T[nd, TC_AUX]
                        aux = _aux_view(I, F)
                        for p in range(nplanes):
                            _since_unbounded(W, p, ca, cb, nd, t, k, lo_i, hi_i, a, T[nd, TC_AUXFIN], aux[p, r], T[nd, TC_FLAG])
                        T[nd, TC_AUXFIN] = min(T[ca, TC_FIN], T[cb, TC_FIN], k + 1)
                    else:
                        # the window state persists in the row's three auxiliary rows and
                        # its T columns, so that an online step resumes it (_window_until)
                        r = T[nd, TC_AUX]
                        aux = _aux_view(I, F)
                        t0 = I[PO_TMP]
                        for p in range(nplanes):
                            _window_until(W, p, ca, cb, nd, t, k, lo_i, hi_i, a, b, False, T[nd, TC_FLAG], True,
                                          aux[p, r], aux[p, r + 1], aux[p, r + 2], F[t0: t0 + cap + 2], T, nd,
                                          TC_SS + SS_COLS * p)
            # advance the finality frontier
            if o == OP_BOOL or o == OP_CMP:
                T[nd, TC_FIN] = k + 1 if not first else 1
            elif o == OP_NOT:
                T[nd, TC_FIN] = T[ca, TC_FIN] if not first else min(T[ca, TC_FIN], 1)
            elif o == OP_AND or o == OP_OR or o == OP_ADIFF:
                T[nd, TC_FIN] = min(T[ca, TC_FIN], T[cb, TC_FIN]) if not first else min(T[ca, TC_FIN], T[cb, TC_FIN], 1)
            elif first:
                # an unbounded future window (and a fused law) never closes
                never = o == OP_LAW or ((o == OP_F or o == OP_G or o == OP_U) and b == INF)
                if f0 == 0 and not never and _closed(T, FB, t, nd, 0, k):
                    T[nd, TC_FIN] = 1
            else:
                # the loops of _closed, specialised per operator (no call per sample)
                f = f0
                tk = t[k]
                f1 = T[ca, TC_FIN]
                if o == OP_X:
                    f = max(f0, min(k, f1 - 1))
                elif o == OP_Y:
                    f = max(f0, min(k + 1, f1 + 1))
                elif o == OP_F or o == OP_G or o == OP_U:
                    if b != INF:
                        f2 = T[cb, TC_FIN] if o == OP_U else k + 1
                        f = _advance(False, t, f0, k, b, tk, f1, f2, False)
                else:  # past operators
                    f2 = T[cb, TC_FIN] if o == OP_S else k + 1
                    g1 = f2 if o == OP_S else f1  # the operand read over the window
                    f = _advance(True, t, f0, k, a, tk, f1, g1, o == OP_S)
                T[nd, TC_FIN] = f
        for p in range(nplanes):
            out[k - k0, p] = W[p, root, 0]


@_inline
def _stops(past, t, f, k, x, tk, f1, f2, is_s):
    """Is sample f not final yet (docs/engine.md §2)? Future window [t_f, t_f + x]: it is
    still open at t_k, or holds a non-final operand sample (f1, f2: the operands' first
    non-final samples). Past window (x = its lower bound a): it holds a non-final sample
    of the operand read over it (f2), or (since) the left operand is not final at f."""
    if past:
        return (is_s and f >= f1) or (f2 <= k and t[f2] <= t[f] - x)
    tb = t[f] + x
    return tb > tk or (f1 <= k and t[f1] <= tb) or (f2 <= k and t[f2] <= tb)


@_jit
def _advance(past, t, f, k, x, tk, f1, f2, is_s):
    """The first f' in [f, k] at which ``_stops`` holds, or k + 1: the new finality frontier.
    ``_stops`` is monotone in f' (false, then true: its times t_f' + x, t_f' - x do not
    decrease with f', and rounding is monotone), so a galloping search finds the same f'
    as a scan in O(log(f' - f)): one test when the frontier moves by a sample (a step),
    a few dozen for an offline pass over the whole trace."""
    if f > k or _stops(past, t, f, k, x, tk, f1, f2, is_s):
        return f
    lo = f  # _stops(lo) is false
    width = 1
    hi = lo + 1
    while hi <= k and not _stops(past, t, hi, k, x, tk, f1, f2, is_s):
        lo = hi
        width *= 2
        hi = lo + width
    if hi > k + 1:
        hi = k + 1
    # _stops(hi) holds (or hi = k + 1), _stops(lo) does not
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if _stops(past, t, mid, k, x, tk, f1, f2, is_s):
            hi = mid
        else:
            lo = mid
    return hi


@_jit
def _law_tree(T, W0, k0, k1, out):
    """The connectives over law rows (docs/engine.md §4): W0[nd, k] = the row's value on
    prefix k for k = k0 .. k1 - 1, as law_chunk leaves it for a law row; out[k - k0, 0] the
    root's; W0[nd, 0] ends as the last prefix's value (what the per-sample loop leaves)."""
    nn = T.shape[0]
    for nd in range(nn):
        o = T[nd, TC_OP]
        if T[nd, TC_BULK] or o == OP_LAW:
            continue
        ca = T[nd, TC_C1]
        cb = T[nd, TC_C2]
        if o == OP_NOT:
            for k in range(k0, k1):
                W0[nd, k] = -W0[ca, k]
        elif o == OP_AND:
            for k in range(k0, k1):
                W0[nd, k] = min(W0[ca, k], W0[cb, k])
        else:  # OP_OR
            for k in range(k0, k1):
                W0[nd, k] = max(W0[ca, k], W0[cb, k])
    root = nn - 1
    for k in range(k0, k1):
        out[k - k0, 0] = W0[root, k]
    if k1 > k0:
        for nd in range(nn):
            if not T[nd, TC_BULK]:
                W0[nd, 0] = W0[nd, k1 - 1]


@_inline
def _aux_view(I, F):
    """The prefix aggregates of the unbounded past operators, (planes, rows, cap)."""
    nplanes = I[PH_NPLANES]
    naux = I[PH_NAUX]
    cap = I[PH_CAP]
    return _cube(F, I[PO_AUX], nplanes, naux, cap)


@_jit
def _law_rows(I, F, T, FB, W0, t, k0, k1):
    """Steps k0 .. k1 - 1 of every fused law row: W0[nd, k] = its value on the prefix k."""
    nlaw = I[PH_NLAW]
    lcap = I[PH_LCAP]
    LI = _cube(I, I[PO_LI], nlaw, LI_ROWS, lcap)
    LF = _cube(F, I[PO_LF], nlaw, LF_ROWS, lcap)
    for nd in range(I[PH_NN]):
        if T[nd, TC_OP] == OP_LAW:
            flag = T[nd, TC_FLAG]
            # an until law G (A | L U[a,b] B) runs the law kernel of F[a,b] B, then its clamp
            # fold (docs/engine.md §3a)
            law_chunk(W0, T[nd, TC_C1], W0, T[nd, TC_C2], t, k0, k1, FB[nd, FC_LO], FB[nd, FC_HI],
                      flag >= LAW_F, LI, LF, T[nd, TC_LAW], T, nd, FB, nd, W0, nd)
            if flag >= LAW_U:
                until_fold(W0, T[nd, TC_C3], W0, T[nd, TC_C2], W0, T[nd, TC_C1], t, k0, k1, FB[nd, FC_LO],
                           flag == LAW_U_RTAMT, FB, nd, T, nd, LI, T[nd, TC_LAW], W0, nd)


@_inline
def _fold_span(o, ca, cb, p, ta, t, W, j0, j1, best, m1, rtamt):
    """Fold samples j0 .. j1 - 1 into (best, m1), the running state of ``_fold_first``: F is
    a max and G a min over the samples at or after ``ta``; U keeps the running min ``m1`` of
    its left operand and maxes min(right, m1) (eq. 13 at the first sample; rtamt's until
    takes m1 before sample j joins it, eq. 13r)."""
    for j in range(j0, j1):
        if o == OP_U:
            if rtamt:
                if t[j] >= ta:
                    best = max(best, min(W[p, cb, j], m1))
                m1 = min(m1, W[p, ca, j])
                continue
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
def _fold_first(o, ca, cb, nd, a, t, k, W, T, FB, mode, nplanes, rtamt):
    """Value at the first sample of an unbounded F / G / U whose parent reads only that
    sample (the top-level ``always`` of a law): a running fold over the operands' final
    values plus a scan of their non-final tail, O(tail) per step (docs/engine.md). The fold
    of plane p is FB[nd, FC_FOLD + 2p] (best) and FB[nd, FC_FOLD + 2p + 1] (U's running
    minimum of its left operand); T[nd, TC_FOLDPOS] the samples folded in so far."""
    ta = t[0] + a
    limit = T[ca, TC_FIN]
    if o == OP_U:
        limit = min(limit, T[cb, TC_FIN])
    limit = min(limit, k + 1)
    for p in range(nplanes):
        best = FB[nd, FC_FOLD + 2 * p]
        m1 = FB[nd, FC_FOLD + 2 * p + 1]
        # commit the operands' newly final samples
        best, m1 = _fold_span(o, ca, cb, p, ta, t, W, T[nd, TC_FOLDPOS], limit, best, m1, rtamt)
        FB[nd, FC_FOLD + 2 * p] = best
        FB[nd, FC_FOLD + 2 * p + 1] = m1
        # the non-final tail, not committed
        best, m1 = _fold_span(o, ca, cb, p, ta, t, W, limit, k + 1, best, m1, rtamt)
        if mode == MODE_INTERVAL:
            # the window [t0 + a, inf) is always open (eq. 20)
            if o == OP_F and p == 1:
                best = INF
            elif o == OP_G and p == 0:
                best = -INF
            elif o == OP_U and p == 1:
                best = max(best, m1)
        W[p, nd, 0] = best
    T[nd, TC_FOLDPOS] = max(T[nd, TC_FOLDPOS], limit)


@_jit
def _window_until(W, p, i1, i2, nd, t, k, lo_i, hi_i, a, b, open_pad, rtamt, past, V, X, D, NW, S, srow, so):
    """Bounded until (eq. 13; rtamt: eq. 13r) or, ``past``, bounded since (eq. 17; rtamt:
    eq. 17r) for I = [a, b] at samples lo_i .. hi_i, prefix end k, in O(hi_i - lo_i +
    window) time whatever the window's length: the streaming maximum of Donzé, Ferrère and
    Maler ("Efficient Robust Monitoring for STL", CAV 2013) on samples. One implementation
    serves both: since is until with time and index order mirrored.

    The samples are visited in *processing order*: until from hi_i down to lo_i, since from
    lo_i up to hi_i, so that the window of the current sample i always lies among the
    samples already passed (behind i), at a time distance in [a, b]. Its *near* end (the
    window sample closest to i) and its *far* end move forward with i. Every candidate
    t1 = j of the window keeps v_j = min(ρψ(j), min ρφ between i and j, both included)
    (rtamt: j excluded), so moving on to the next i caps all of them by ρφ(i) at once.
    Candidates enter at the near end (their min of ρφ over the gap between i and the near
    end comes from a monotone min-deque over the gap) and leave at the far end. They sit in
    a deque of values increasing from near to far: a candidate goes once a nearer one
    (which stays longer) is at least as large, the cap merges the values it reaches into
    the nearest of them, and the window's maximum is the farthest. Every sample enters and
    leaves each deque once.

    Buffers: V, X the candidates' values and indices (slots [h, tl), far end first), D the
    gap deque's indices (slots [dh, dt), far end first), NW scratch for one batch of new
    candidates; each holds k + 1 entries (indices are stored as floats, exact below 2^53).
    ``S[srow, so + SS_*]`` (srow >= 0, since only) keeps the scalars between calls: a call that starts
    where the previous one ended (lo_i = the stored next sample, which the caller ensures
    only when the previous samples are final) resumes instead of rebuilding the window, so
    an online step costs O(1) amortised. The comparisons with the window ends are the
    scan's (t[j] >= t[i] + a, t[j] <= t[i] + b; since: t[j] <= t[i] - a, t[j] >= t[i] - b):
    with u = -t for until, both read u[j] <= u[i] - a and u[j] >= u[i] - b, and negation
    is exact (rounding is symmetric)."""
    # d: the index step of the processing order; sg: the sign making times increase along it
    if past:
        d = 1
        sg = 1.0
        i = lo_i
        n_i = hi_i - lo_i + 1
    else:
        d = -1
        sg = -1.0
        i = hi_i
        n_i = hi_i - lo_i + 1
    resume = srow >= 0 and S[srow, so + SS_NEXT] == lo_i and past
    if resume:
        h = S[srow, so + SS_H]
        tl = S[srow, so + SS_TL]
        dh = S[srow, so + SS_DH]
        dt = S[srow, so + SS_DT]
        nr = S[srow, so + SS_NR]
        fr = S[srow, so + SS_FR]
        pb = S[srow, so + SS_PB]
    else:
        h = 0
        tl = 0
        dh = 0
        dt = 0
        if past:
            nr = upper_bound(t, t[i] - a, 0, i) - 1  # the window's last sample, or -1
            fr = lower_bound(t, t[i] - b, 0, i)
            pb = fr  # the farthest candidate not pushed yet
            j0 = max(nr + 1, 0)
        else:
            nr = lower_bound(t, t[i] + a, i, k)  # the window's first sample, or k + 1
            fr = upper_bound(t, t[i] + b, i, k) - 1
            pb = fr
            j0 = min(nr, k + 1) - 1
        # the gap deque starts with rho-phi over the gap, i excluded (it joins in the loop),
        # pushed from the far end to the near one
        j = j0
        while j * d < i * d:
            v = W[p, i1, j]
            while dt > dh and W[p, i1, np.int64(D[dt - 1])] >= v:
                dt -= 1
            D[dt] = j
            dt += 1
            j += d
    # the open window's pad (eq. 20, until in interval mode): min rho-phi over [i, k]
    suf = INF
    if open_pad:
        for j in range(hi_i, k + 1):
            v = W[p, i1, j]
            suf = v if v < suf else suf
    first = not resume
    for _ in range(n_i):
        phi_i = W[p, i1, i]
        ui = sg * t[i]
        ua = ui - a
        ub = ui - b
        if not first:
            # 1. every candidate's min of rho-phi now reaches i
            if tl > h and V[h] >= phi_i:
                while tl > h and V[h] >= phi_i:
                    h += 1
                h -= 1  # the nearest of the capped ones keeps their common value
                V[h] = phi_i
            if open_pad:
                suf = phi_i if phi_i < suf else suf
            # the near and far ends move forward (never past i)
            while (i - nr - d) * d >= 0 and sg * t[nr + d] <= ua:
                nr += d
            while (i - fr) * d >= 0 and sg * t[fr] < ub:
                fr += d
        first = False
        # 2. rho-phi(i) joins the gap deque; samples from the near end on leave it
        while dt > dh and W[p, i1, np.int64(D[dt - 1])] >= phi_i:
            dt -= 1
        D[dt] = i
        dt += 1
        while dt > dh and (np.int64(D[dh]) - nr) * d <= 0:
            dh += 1
        mi = W[p, i1, np.int64(D[dh])] if dt > dh else INF  # min rho-phi over the gap
        # 3. the window's new candidates, from the farthest not pushed (or the far end) to
        # the near end: values computed from the near end outwards, pushed far to near
        jf = pb if (pb - fr) * d >= 0 else fr
        if (nr - jf) * d >= 0:
            r = mi
            c = 0
            j = nr
            while True:
                v = W[p, i1, j]
                x = W[p, i2, j]
                if rtamt:
                    NW[c] = x if x < r else r
                    r = v if v < r else r
                else:
                    r = v if v < r else r
                    NW[c] = x if x < r else r
                c += 1
                if j == jf:
                    break
                j -= d
            for q in range(c - 1, -1, -1):
                x = NW[q]
                while tl > h and V[tl - 1] <= x:
                    tl -= 1
                V[tl] = x
                X[tl] = j
                tl += 1
                j += d
            pb = nr + d
        # 4. candidates beyond the far end leave
        while tl > h and (np.int64(X[h]) - fr) * d < 0:
            h += 1
        best = V[h] if tl > h else -INF
        if open_pad and -ub > t[k]:
            best = best if best > suf else suf
        W[p, nd, i] = best
        i += d
    if srow >= 0:
        S[srow, so + SS_H] = h
        S[srow, so + SS_TL] = tl
        S[srow, so + SS_DH] = dh
        S[srow, so + SS_DT] = dt
        S[srow, so + SS_NR] = nr
        S[srow, so + SS_FR] = fr
        S[srow, so + SS_PB] = pb
        S[srow, so + SS_NEXT] = hi_i + 1


@_jit
def _until_unbounded(W, p, i1, i2, nd, t, k, lo_i, hi_i, a, open_pad, tmp, rtamt):
    """eq. 13 with I = [a, inf): U0(j) = max(min(r2, r1), min(r1, U0(j+1))) backwards from
    the prefix end (eq. 13a; rtamt: U0(j) = max(r2, min(r1, U0(j+1))), eq. 13r), then
    U(i) = min(min r1 over [i, st(i)), U0(st(i)))."""
    pad = INF if open_pad else -INF
    s0 = lower_bound(t, t[lo_i] + a, 0, k)
    tmp[k + 1] = pad
    for j in range(k, s0 - 1, -1):
        r1 = W[p, i1, j]
        if rtamt:
            tmp[j] = max(W[p, i2, j], min(r1, tmp[j + 1]))
        else:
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
def _prefix_agg(src, start, k, is_max, acc):
    """acc[j] = max (min) of src[0..j] for j in [start, k] (eqs. 14-15, unbounded)."""
    for j in range(start, k + 1):
        v = src[j]
        if j > 0:
            v = max(v, acc[j - 1]) if is_max else min(v, acc[j - 1])
        acc[j] = v


@_jit
def _since_unbounded(W, p, i1, i2, nd, t, k, lo_i, hi_i, a, start, acc, rtamt):
    """eq. 17 with I = [a, inf): S0(j) = max(min(r2, r1), min(r1, S0(j-1))) forwards
    (eq. 17a; rtamt: S0(j) = max(r2, min(r1, S0(j-1))), eq. 17r), then
    S(i) = min(min r1 over (pe(i), i], S0(pe(i)))."""
    for j in range(start, k + 1):
        r1 = W[p, i1, j]
        prev = acc[j - 1] if j > 0 else -INF
        if rtamt:
            acc[j] = max(W[p, i2, j], min(r1, prev))
        else:
            acc[j] = max(min(W[p, i2, j], r1), min(r1, prev))
    for i in range(lo_i, hi_i + 1):
        pe = upper_bound(t, t[i] - a, 0, k) - 1
        m1 = INF
        for j in range(max(pe + 1, 0), i + 1):
            m1 = min(m1, W[p, i1, j])
        W[p, nd, i] = min(m1, acc[pe]) if pe >= 0 else -INF


# state of a fused law conjunct (docs/engine.md §3): per block, LI[r, LI_*, g] and
# LF[r, LF_*, g] (r = the conjunct's law row); its scalars in the columns LS_* of its row
# of the int node table and the minimum over its final samples in FB[row, FC_FINALS]
LI_LO, LI_HI, LI_DP = 0, 1, 2  # per block: sample range; the pending samples' deque
LI_GAP = 3  # per sample: an until law's min-deque of L over the gap before the window start
LI_ROWS = 4
LF_VAL, LF_MINA, LF_V, LF_CUMF, LF_CUMB = 0, 1, 2, 3, 4  # per block
LF_SUF = 5  # per sample: suffix minima of A over the older part of the left-most block
LF_ROWS = 6


def law_state_init(S, FS):
    """Empty law states in every row of the tables S (int, T_COLS columns) and FS (float,
    FB_COLS columns); plain numpy, called once per evaluation."""
    S[:, LS_FIRST:LS_C + 1] = 0
    S[:, LS_LAST] = -1
    S[:, LS_DLUPTO] = -1
    FS[:, FC_BACK] = np.inf
    S[:, LS_PHI] = -1
    FS[:, FC_FINALS] = np.inf
    S[:, LS_UG] = -1
    S[:, LS_UH] = 0
    S[:, LS_UT] = 0


@_jit
def _rebalance(LF, r, g_first, g_last, split):
    """Two-stack min-deque over block ids [g_first, g_last]: cumF[g] = min V[g..split-1],
    cumB[g] = min V[split..g]. Rebuilding around a new split point costs O(blocks) and
    happens O(1) times per block amortised (the classic two-stack deque)."""
    for g in range(split - 1, g_first - 1, -1):
        LF[r, LF_CUMF, g] = LF[r, LF_V, g] if g == split - 1 else min(LF[r, LF_V, g], LF[r, LF_CUMF, g + 1])
    for g in range(split, g_last + 1):
        LF[r, LF_CUMB, g] = LF[r, LF_V, g] if g == split else min(LF[r, LF_V, g], LF[r, LF_CUMB, g - 1])


@_jit
def law_chunk(A, ia, B, ib, t, k0, k1, a, b, is_max, LI, LF, r, S, srow, FS, frow, out, io):
    """Every-prefix robustness of G (A | F[a,b] B) (is_max) or G (A | G[a,b] B), truncated
    mode (eq. 18), for pointwise A = A[ia], B = B[ib] and a >= 0: out[io, k] = ρ(φ, π^k)
    for k = k0 .. k1 - 1. The state: blocks LI[r], LF[r]; scalars S[srow, LS_*] and
    FS[frow, FC_FINALS] (2-D arrays and row indices, not views: a view costs reference
    counting on every call, and the online monitor calls this once per sample).

    ρ(φ, π^k) = min over i <= k of max(A_i, M_k(i)), M_k(i) the max (min) of B over the
    window of i cut at k. A sample i is *final* once a sample beyond t_i + b arrived; the
    minimum over final samples is a running minimum. The live samples are grouped into
    blocks of equal M_k (M_k is monotone in i, so blocks are contiguous); a new B_k
    merges the right-most blocks whose value it dominates. A block contributes
    V = max(min A over the block, its M); a two-stack min-deque over the blocks keeps
    min V, a two-stack queue keeps min A of the left-most block and a monotone deque that
    of the samples whose window has not started. Every sample and block enters and leaves each structure once:
    O(n) amortised in total, independent of the window length (docs/engine.md §3).
    """
    g_first = S[srow, LS_FIRST]
    g_last = S[srow, LS_LAST]
    split = S[srow, LS_SPLIT]
    dl_b = S[srow, LS_DLB]
    dl_upto = S[srow, LS_DLUPTO]
    dl_back = FS[frow, FC_BACK]
    dp_h = S[srow, LS_DPH]
    dp_t = S[srow, LS_DPT]
    p_lo = S[srow, LS_PLO]
    p_hi = S[srow, LS_PHI]
    c = S[srow, LS_C]
    finals = FS[frow, FC_FINALS]
    for k in range(k0, k1):
        tk = t[k]
        # 1. samples whose window ended before t_k are final
        while c < k and t[c] + b < tk:
            if g_first <= g_last:
                g = g_first
                e = max(A[ia, c], LF[r, LF_VAL, g])
                LI[r, LI_LO, g] += 1
                if LI[r, LI_LO, g] > LI[r, LI_HI, g]:
                    g_first += 1
                    if g >= split and g_first <= g_last:
                        # it was the bottom of the back stack: rebuild around a new split
                        split = max(g_first + 1, (g_first + g_last + 1) // 2)
                        _rebalance(LF, r, g_first, g_last, split)
                    elif split < g_first:
                        split = g_first
                    dl_upto = -1
                else:
                    # min A over the block [lo_g, hi_g], which loses samples at the left
                    # and gains them at the right: a two-stack queue as in ``slide``
                    # (suffix minima LF_SUF over [lo_g, dl_b), a running minimum dl_back
                    # over [dl_b, dl_upto]; ties to the later sample)
                    lo_g = LI[r, LI_LO, g]
                    if dl_upto < lo_g - 1:
                        # a new left-most block: nothing of it is tracked yet
                        dl_upto = lo_g - 1
                        dl_b = lo_g
                        dl_back = INF
                    hi_g = LI[r, LI_HI, g]
                    while dl_upto < hi_g:
                        dl_upto += 1
                        v = A[ia, dl_upto]
                        dl_back = dl_back if dl_back < v else v
                    if lo_g >= dl_b:
                        # the older part is used up: [lo_g, dl_upto] becomes it
                        acc = A[ia, dl_upto]
                        LF[r, LF_SUF, dl_upto] = acc
                        for j in range(dl_upto - 1, lo_g - 1, -1):
                            v = A[ia, j]
                            acc = v if v < acc else acc
                            LF[r, LF_SUF, j] = acc
                        dl_b = dl_upto + 1
                        dl_back = INF
                    x = LF[r, LF_SUF, lo_g]
                    LF[r, LF_MINA, g] = x if x < dl_back else dl_back
                    LF[r, LF_V, g] = max(LF[r, LF_MINA, g], LF[r, LF_VAL, g])
                    if split <= g:
                        # the left-most block sits in the back stack: move the split
                        split = max(g_first + 1, (g_first + g_last + 1) // 2)
                        _rebalance(LF, r, g_first, g_last, split)
                    else:
                        LF[r, LF_CUMF, g] = LF[r, LF_V, g] if g == split - 1 else min(LF[r, LF_V, g], LF[r, LF_CUMF, g + 1])
            else:
                e = A[ia, c] if is_max else INF
                p_lo += 1
                while dp_h < dp_t and LI[r, LI_DP, dp_h] < p_lo:
                    dp_h += 1
            finals = min(finals, e)
            c += 1
        # 2. sample k joins the pending samples
        if p_lo > p_hi:
            p_lo = k
            dp_h = 0
            dp_t = 0
        p_hi = k
        v = A[ia, k]
        while dp_t > dp_h and A[ia, LI[r, LI_DP, dp_t - 1]] >= v:
            dp_t -= 1
        LI[r, LI_DP, dp_t] = k
        dp_t += 1
        # 3. pending samples whose window starts at t_k
        q = p_lo
        mina_new = INF
        while q <= p_hi and t[q] + a <= tk:
            mina_new = min(mina_new, A[ia, q])
            q += 1
        bk = B[ib, k]
        new_lo = p_lo
        new_hi = q - 1
        merged = q > p_lo
        # 4. B_k dominates the right-most blocks: merge them
        while g_last >= g_first and ((LF[r, LF_VAL, g_last] <= bk) if is_max else (LF[r, LF_VAL, g_last] >= bk)):
            new_lo = LI[r, LI_LO, g_last]
            if not merged:
                new_hi = LI[r, LI_HI, g_last]
            merged = True
            mina_new = min(mina_new, LF[r, LF_MINA, g_last])
            if g_last < split:
                # the back stack is empty: rebuild so that it holds the right half
                split = (g_first + g_last + 1) // 2
                _rebalance(LF, r, g_first, g_last, split)
            g_last -= 1
        if merged:
            g_last += 1
            LI[r, LI_LO, g_last] = new_lo
            LI[r, LI_HI, g_last] = new_hi
            LF[r, LF_VAL, g_last] = bk
            LF[r, LF_MINA, g_last] = mina_new
            LF[r, LF_V, g_last] = max(mina_new, bk)
            if g_last == split:
                LF[r, LF_CUMB, g_last] = LF[r, LF_V, g_last]
            else:
                LF[r, LF_CUMB, g_last] = min(LF[r, LF_V, g_last], LF[r, LF_CUMB, g_last - 1])
        if q > p_lo:
            p_lo = q
            while dp_h < dp_t and LI[r, LI_DP, dp_h] < p_lo:
                dp_h += 1
        # 5. the prefix value
        res = finals
        if g_first < split:
            res = min(res, LF[r, LF_CUMF, g_first])
        if g_last >= split:
            res = min(res, LF[r, LF_CUMB, g_last])
        if is_max and p_lo <= p_hi:
            res = min(res, A[ia, LI[r, LI_DP, dp_h]])
        out[io, k] = res
    S[srow, LS_FIRST] = g_first
    S[srow, LS_LAST] = g_last
    S[srow, LS_SPLIT] = split
    S[srow, LS_DLB] = dl_b
    S[srow, LS_DLUPTO] = dl_upto
    FS[frow, FC_BACK] = dl_back
    S[srow, LS_DPH] = dp_h
    S[srow, LS_DPT] = dp_t
    S[srow, LS_PLO] = p_lo
    S[srow, LS_PHI] = p_hi
    S[srow, LS_C] = c
    FS[frow, FC_FINALS] = finals


@_jit
def until_fold(L, il, B, ib, A, ia, t, k0, k1, a, rtamt, FS, frow, S, srow, LI, r, out, io):
    """The second half of the every-prefix robustness of an until law G (A | L U[a,b] B)
    (truncated mode, pointwise A, L, B; docs/engine.md §3a): out[io, k] = min(out[io, k],
    Q_k) for k = k0 .. k1 - 1, where out[io, k] holds the law kernel's value of
    G (A | F[a,b] B) on prefix k and Q_k = min over the samples i whose window has started
    (s_i <= k, s_i the first sample with t_i + a <= t_s) of
    max(A_i, min(P_i, (L U B)_k(s_i))), P_i = min L over [i, s_i), (L U B)_k the unbounded
    until on the prefix k.

    Why this is the until law: on every prefix, L U[a,b] B at i is
    min(P_i, F[a,b] B, (L U B)(s_i)) (the earliest sample j >= s_i where B holds comes no
    later than any j in the window and has L at least as long; Donzé, Ferrère and Maler,
    "Efficient Robust Monitoring for STL", CAV 2013, on samples; rtamt's eq. 13r likewise),
    max(A, min(x, y)) = min(max(A, x), max(A, y)), and a sample whose window has not started
    contributes A_i to the law kernel's half. The unbounded until is a chain of clamps:
    (L U B)_k(s) = g_s((L U B)_k(s + 1)), (L U B)_k(k + 1) = -inf, with
    g_s(x) = min(L_s, max(B_s, x)) (eq. 13a; rtamt, eq. 13r: max(B_s, min(L_s, x))). So
    Φ_k(x) = min over the started i of max(A_i, min(P_i, g_{s_i} ∘ ... ∘ g_k(x))) is a
    lattice polynomial in x, a clamp min(H, max(Lo, x)), and
    Φ_k = (y -> min(Φ_{k-1}(y), h_k(y))) ∘ g_k with h_k(y) = min over the samples whose
    window starts at k of max(A_i, min(P_i, y)) = min(min max(A_i, P_i), max(min A_i, y)):
    two numbers per step, Q_k = Φ_k(-inf) = min(H, Lo). P_i is min L over [i, g1] (the
    group of samples starting at k, g1 its last) and over (g1, k), a monotone min-deque
    LI[r, LI_GAP] (both ends move forward). min and max select one of their arguments, so
    the values are those of the literal evaluation. State: H, Lo in FS[frow, FC_FOLD],
    FS[frow, FC_FOLD + 1] (both +inf: Φ_{-1} = +inf); g1 and the deque's slots in
    S[srow, LS_UG / LS_UH / LS_UT]. O(1) amortised per sample."""
    h = FS[frow, FC_FOLD]
    lo = FS[frow, FC_FOLD + 1]
    g1 = S[srow, LS_UG]
    dh = S[srow, LS_UH]
    dt = S[srow, LS_UT]
    for k in range(k0, k1):
        tk = t[k]
        if a > 0:
            # sample k - 1 joins the gap deque (min L over (g1, k)); then the samples whose
            # window starts at k form the group (g0, g1]
            if k >= 1:
                v = L[il, k - 1]
                while dt > dh and L[il, LI[r, LI_GAP, dt - 1]] >= v:
                    dt -= 1
                LI[r, LI_GAP, dt] = k - 1
                dt += 1
            g0 = g1
            while g1 + 1 <= k and t[g1 + 1] + a <= tk:
                g1 += 1
            while dh < dt and LI[r, LI_GAP, dh] <= g1:
                dh += 1
            if g1 > g0:
                m = L[il, LI[r, LI_GAP, dh]] if dt > dh else INF  # min L over (g1, k)
                hh = INF
                la = INF
                for i in range(g1, g0, -1):
                    # P_i = min L over [i, k): sample k itself only when t_k + a rounds to t_k
                    x = L[il, i] if i < k else INF
                    m = x if x < m else m
                    c = A[ia, i]
                    e = c if c > m else m
                    hh = e if e < hh else hh
                    la = c if c < la else la
                h = hh if hh < h else h
                lo = la if la < lo else lo
        else:
            # a = 0: sample k alone starts at k, P_k = +inf: h_k(y) = max(A_k, y)
            x = A[ia, k]
            lo = x if x < lo else lo
        # compose with g_k, a clamp min(hg, max(B_k, x)): min(h, max(lo, hg)), max(lo, B_k)
        bk = B[ib, k]
        lk = L[il, k]
        if rtamt:
            hg = lk if lk > bk else bk
        else:
            hg = lk
        m2 = lo if lo > hg else hg
        h = m2 if m2 < h else h
        lo = lo if lo > bk else bk
        q = h if h < lo else lo
        rr = out[io, k]
        out[io, k] = q if q < rr else rr
    FS[frow, FC_FOLD] = h
    FS[frow, FC_FOLD + 1] = lo
    S[srow, LS_UG] = g1
    S[srow, LS_UH] = dh
    S[srow, LS_UT] = dt


@_jit_alloc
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


# ------------------------------------------------------------ online step
@_jit
def check_stored(I, F, k0, k1):
    """True when the samples k0 .. k1 - 1 written into a streaming state's time and signal
    buffers are valid: finite, strictly increasing time stamps (after sample k0 - 1), no
    NaN value. One pass over the chunk (the monitor then runs the chunk; when this is
    false, it finds and reports the first problem in Python)."""
    cap = I[PH_CAP]
    t0 = I[PO_TIME]
    s0 = I[PO_SIG]
    prev = F[t0 + k0 - 1] if k0 > 0 else -INF
    for k in range(k0, k1):
        x = F[t0 + k]
        if not x - x == 0.0 or not x > prev:
            return False
        prev = x
    for j in range(I[PH_NSIG]):
        for k in range(s0 + j * cap + k0, s0 + j * cap + k1):
            if F[k] != F[k]:
                return False
    return True


# status codes of ``step`` (the monitor raises the matching TraceError)
ST_OK, ST_TIME_NOT_FINITE, ST_TIME_ORDER, ST_FULL, ST_NAN, ST_ARITY, ST_NO_ENGINE = range(7)


@_inline
def _store(I, F, time, vals):
    """Check the sample (``time``, the floats ``vals`` in the order of the program's
    signals) and store it at position I[PH_K] of a streaming state's own time and signal
    buffers; ST_OK, or the status code of the first problem (I[PH_STATUS_ARG]: the
    signal's position for a NaN). A refused sample leaves the state as it was."""
    k = I[PH_K]
    cap = I[PH_CAP]
    t0 = I[PO_TIME]
    if not time - time == 0.0:  # inf - inf and NaN - NaN are NaN
        return ST_TIME_NOT_FINITE
    if k > 0 and not time > F[t0 + k - 1]:
        return ST_TIME_ORDER
    if k >= cap:
        return ST_FULL
    if len(vals) != I[PH_NSIG]:
        return ST_ARITY
    s0 = I[PO_SIG]
    for j in range(len(vals)):
        v = float(vals[j])
        if v != v:
            I[PH_STATUS_ARG] = j
            return ST_NAN
        F[s0 + j * cap + k] = v
    F[t0 + k] = time
    return ST_OK


@_jit
def _run_stored(I, F):
    """One step for the sample stored at I[PH_K] (``_store``); the root's planes go to the
    state's ``out`` row."""
    k = I[PH_K]
    cap = I[PH_CAP]
    nplanes = I[PH_NPLANES]
    run_packed(I, F, _table(F, I[PO_SIG], I[PH_NSIG], cap), F[I[PO_TIME]: I[PO_TIME] + cap], k, k + 1,
               _table(F, I[PO_OUT], 1, nplanes))
    I[PH_K] = k + 1


@_jit
def step(I, F, time, vals):
    """One online update on a packed streaming state: store and check the sample
    (``_store``), run the evaluator for it and return the root's value (plane 0; every
    plane is in the ``out`` region).

    The sample is checked here, not in Python: a non-finite or non-increasing time stamp,
    a NaN value, a wrong count or a full buffer leaves the state unchanged, stores a status
    code (ST_*) in I[PH_STATUS] and returns NaN, which no robustness value is (eq. 4 scores
    a NaN difference 0). One call, two array arguments: numba's dispatch costs about 0.1 µs
    per array argument. ``fast_step`` is the same, compiled per sample length without
    linking the evaluator into each copy."""
    status = _store(I, F, time, vals)
    I[PH_STATUS] = status
    if status != ST_OK:
        return np.nan
    _run_stored(I, F)
    return F[I[PO_OUT]]
