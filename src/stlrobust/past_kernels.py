"""numba kernels of ``stlrobust.past``: one sample of a multi-output past-time monitor.

The state of a whole monitor lives in two flat arrays, ``I`` (int64) and ``F`` (float64),
so that an update passes two arrays and one float to numba (the dispatch cost grows with
every array argument). ``past.py`` builds them; the layout is given by the ``H_*`` (header
slots of ``I``), ``N_*`` (per-node fields) constants below, and docs/past.md §3 describes it.

Every node is evaluated once per sample, children before parents, with a persistent state
of its own (docs/past.md §2):

* atoms and connectives: eqs. 1-6 of docs/semantics.md at the new sample;
* ``previous`` (eq. 16): the operand's value one row back in the value ring;
* ``once`` / ``historically`` over [a, inf) (eqs. 14-15): a running max / min of the
  operand over the samples j with t_j <= t_k - a (a pointer ``pend`` to the first sample
  not folded yet);
* ``once`` / ``historically`` over [a, b]: a monotone deque of candidate samples
  (Lemire's streaming max / min), fed by the same pointer and trimmed at t_k - b;
* ``since`` over [0, inf): the recursion of eq. 17a, S(k) = max(min(ψ_k, φ_k), min(φ_k, S(k-1)));
* ``since`` over [a, inf): eq. 17a folded up to pe(k) = the last j with t_j <= t_k - a, and
  min φ over (pe(k), k] from a monotone deque;
* ``since`` over [a, b]: a deque of capped candidates c_j = min(ψ_j, min φ over [j, pe(k)])
  (every candidate is capped by the same φ when pe advances, so only the head can exceed
  the cap: amortised O(1)), combined with min φ over (pe(k), k];
* ``semantics="rtamt"`` (docs/semantics.md §6): since takes φ over (t1, t] (eq. 17r: the
  candidate j enters uncapped by φ_j, S(k) = max(ψ_k, min(φ_k, S(k-1)))), iff and xor are
  -|a - b| and |a - b| (eq. 8r, scored as the atoms == and !=).

Every operation is a min or max of values that the offline engine also combines, so the
results are bit for bit those of ``Spec.robustness_signal`` (up to the sign of a zero).
No ``fastmath``: ±inf is meaningful. Plain Python until the compiled tier is active (``tier``),
then compiled and kept in the on-disk kernel cache (``kernel_cache``).
"""

from __future__ import annotations

import numpy as np
from .kernel_cache import STLROBUST
from .kernels import apply_binary, apply_function, score_difference
from .program import C_EQ, C_NE
from .tier import kernel

__all__ = ["update", "run"]

INF = np.inf

# node opcodes of the past-time monitor (past.py maps stlrobust.program's onto these)
P_CONST, P_ATOM, P_ATOM_SC, P_NOT, P_AND, P_OR, P_Y = range(7)
P_O_UNB, P_H_UNB, P_O_WIN, P_H_WIN, P_S0, P_S_UNB, P_S_WIN = range(7, 14)
# rtamt's iff (flag 0) and xor (flag 1), eq. 8r; a since node's flag 1 is rtamt's since (eq. 17r)
P_ADIFF = 14
# postfix term codes: the same numbers as stlrobust.program (the comparison codes are
# scored by kernels.score_difference)
T_CONST, T_SIG, T_ADD, T_SUB, T_MUL, T_DIV, T_NEG, T_ABS = range(8)
T_SQRT, T_EXP, T_LOG, T_POW = range(8, 12)

# header slots of I
(H_NN, H_NSIG, H_M, H_C, H_K, H_NQ, H_OLDEST, H_ERR,
 H_NODE, H_QTAB, H_ROWS, H_TCODE, H_DQ,
 H_FNODE, H_TARG, H_STACK, H_X, H_OUT, H_HOLD, H_TR, H_V, H_DV) = range(22)
H_SIZE = 22
# per-node int fields (stride NI) and float fields (stride NF)
N_OP, N_C1, N_C2, N_FLAG, N_TS, N_TE, N_Q1, N_Q2, N_PEND = range(9)
NI = 9
N_A, N_B, N_ACC = range(3)
NF = 3

# update() status codes (past.py turns them into errors)
S_OK, S_NAN, S_TIME_BACK, S_TIME_NONFINITE, S_GROW = range(5)

_inline = kernel(STLROBUST, error_model="numpy", nogil=True, inline="always")
# _step is compiled once and called by both update and run (one call per sample costs a
# few ns; inlining it into both would compile the largest function twice)
_jit = kernel(STLROBUST, error_model="numpy", nogil=True)
# one sample per call keeps the GIL: releasing and taking it back costs more than a
# sample's work (docs/engine.md §4); the batch ``run`` releases it
_jit_sample = kernel(STLROBUST, error_model="numpy")


@_inline
def _atom(I, F, xs, xbase, xstride, ts, te, stack, cmp):
    """eqs. 2-4: the postfix program of ``left - right`` at this sample; NaN scores 0."""
    tco = I[H_TCODE]
    tar = I[H_TARG]
    sp = 0
    for p in range(ts, te):
        c = I[tco + p]
        if c == T_CONST:
            F[stack + sp] = F[tar + p]
            sp += 1
        elif c == T_SIG:
            F[stack + sp] = xs[xbase + np.int64(F[tar + p]) * xstride]
            sp += 1
        elif c == T_NEG:
            F[stack + sp - 1] = -F[stack + sp - 1]
        elif c == T_ABS:
            F[stack + sp - 1] = abs(F[stack + sp - 1])
        elif c == T_SQRT or c == T_EXP or c == T_LOG:
            F[stack + sp - 1] = apply_function(c, F[stack + sp - 1])
        else:
            sp -= 1
            F[stack + sp - 1] = apply_binary(c, F[stack + sp - 1], F[stack + sp])
    return score_difference(F[stack], cmp)


@_jit
def _step(I, F, xs, xbase, xstride, tk):
    """Evaluate every node at the new sample k = I[H_K] (time tk, signal s at
    xs[xbase + s * xstride]); returns 1 when the rings must grow before the next sample."""
    nn = I[H_NN]
    C = I[H_C]
    mask = C - 1
    k = I[H_K]
    slot = k & mask
    nb = I[H_NODE]
    fb = I[H_FNODE]
    qt = I[H_QTAB]
    dq = I[H_DQ]
    tr = I[H_TR]
    vb = I[H_V]
    dv = I[H_DV]
    stack = I[H_STACK]
    cur = vb + slot * nn
    prv = vb + ((k - 1) & mask) * nn
    F[tr + slot] = tk
    oldest = k
    for nd in range(nn):
        ib = nb + nd * NI
        o = I[ib + N_OP]
        if o == P_ATOM_SC:
            # the common atom "signal cmp constant" (c1 = the signal, a = the constant)
            v = score_difference(xs[xbase + I[ib + N_C1] * xstride] - F[fb + nd * NF + N_A], I[ib + N_FLAG])
        elif o == P_AND:
            v = min(F[cur + I[ib + N_C1]], F[cur + I[ib + N_C2]])
        elif o == P_OR:
            v = max(F[cur + I[ib + N_C1]], F[cur + I[ib + N_C2]])
        elif o == P_NOT:
            v = -F[cur + I[ib + N_C1]]
        elif o == P_Y:
            # eq. 16: the operand one row back; at the first sample +inf (weak), -inf (strong)
            if k == 0:
                v = -INF if I[ib + N_FLAG] == 1 else INF
            else:
                v = F[prv + I[ib + N_C1]]
        elif o == P_S0:
            # eq. 17a with I = [0, inf): S(k) = max(min(psi, phi), min(phi, S(k-1)));
            # rtamt (eq. 17r): S(k) = max(psi, min(phi, S(k-1)))
            r1 = F[cur + I[ib + N_C1]]
            fa = fb + nd * NF + N_ACC
            if I[ib + N_FLAG] == 1:
                v = max(F[cur + I[ib + N_C2]], min(r1, F[fa]))
            else:
                v = max(min(F[cur + I[ib + N_C2]], r1), min(r1, F[fa]))
            F[fa] = v
        elif o == P_ADIFF:
            # eq. 8r: rtamt's iff -|a - b| / xor |a - b|, scored as the atoms == / != (eq. 4)
            d = F[cur + I[ib + N_C1]] - F[cur + I[ib + N_C2]]
            v = score_difference(d, C_NE if I[ib + N_FLAG] == 1 else C_EQ)
        elif o == P_CONST:
            v = F[fb + nd * NF + N_A]
        elif o == P_ATOM:
            v = _atom(I, F, xs, xbase, xstride, I[ib + N_TS], I[ib + N_TE], stack, I[ib + N_FLAG])
        elif o == P_O_UNB or o == P_H_UNB:
            # eqs. 14-15 over [a, inf): fold the samples with t_j <= t_k - a into a running max / min
            c = I[ib + N_C1]
            fa = fb + nd * NF + N_ACC
            lim = tk - F[fb + nd * NF + N_A]
            pend = I[ib + N_PEND]
            acc = F[fa]
            while pend <= k and F[tr + (pend & mask)] <= lim:
                x = F[vb + (pend & mask) * nn + c]
                acc = max(acc, x) if o == P_O_UNB else min(acc, x)
                pend += 1
            F[fa] = acc
            I[ib + N_PEND] = pend
            v = acc
            oldest = min(oldest, pend)
        elif o == P_O_WIN or o == P_H_WIN:
            # eqs. 14-15 over [a, b]: a monotone deque of the samples in [t_k - b, t_k - a]
            is_max = o == P_O_WIN
            c = I[ib + N_C1]
            q = qt + 2 * I[ib + N_Q1]
            qb = dq + I[ib + N_Q1] * C
            head = I[q]
            tail = I[q + 1]
            lim = tk - F[fb + nd * NF + N_A]
            pend = I[ib + N_PEND]
            while pend <= k and F[tr + (pend & mask)] <= lim:
                x = F[vb + (pend & mask) * nn + c]
                if is_max:
                    while tail > head and F[vb + (I[qb + ((tail - 1) & mask)] & mask) * nn + c] <= x:
                        tail -= 1
                else:
                    while tail > head and F[vb + (I[qb + ((tail - 1) & mask)] & mask) * nn + c] >= x:
                        tail -= 1
                I[qb + (tail & mask)] = pend
                tail += 1
                pend += 1
            lo = tk - F[fb + nd * NF + N_B]
            while head < tail and F[tr + (I[qb + (head & mask)] & mask)] < lo:
                head += 1
            if head < tail:
                j = I[qb + (head & mask)]
                v = F[vb + (j & mask) * nn + c]
                oldest = min(oldest, j)
            else:
                v = -INF if is_max else INF
            I[q] = head
            I[q + 1] = tail
            I[ib + N_PEND] = pend
            oldest = min(oldest, pend)
        elif o == P_S_UNB:
            # eq. 17a over [a, inf): S0 folded up to pe = the last j with t_j <= t_k - a,
            # then S(k) = min(min phi over (pe, k], S0(pe)); -inf while pe < 0
            c1 = I[ib + N_C1]
            c2 = I[ib + N_C2]
            fa = fb + nd * NF + N_ACC
            q = qt + 2 * I[ib + N_Q1]
            qb = dq + I[ib + N_Q1] * C
            head = I[q]
            tail = I[q + 1]
            # the min-deque of phi over [pend, k]: push k
            x = F[cur + c1]
            while tail > head and F[vb + (I[qb + ((tail - 1) & mask)] & mask) * nn + c1] >= x:
                tail -= 1
            I[qb + (tail & mask)] = k
            tail += 1
            lim = tk - F[fb + nd * NF + N_A]
            pend = I[ib + N_PEND]
            s0 = F[fa]
            rt = I[ib + N_FLAG] == 1
            while pend <= k and F[tr + (pend & mask)] <= lim:
                row = vb + (pend & mask) * nn
                r1 = F[row + c1]
                if rt:
                    s0 = max(F[row + c2], min(r1, s0))
                else:
                    s0 = max(min(F[row + c2], r1), min(r1, s0))
                pend += 1
            while head < tail and I[qb + (head & mask)] < pend:
                head += 1
            F[fa] = s0
            if pend == 0:
                v = -INF
            elif head < tail:
                v = min(F[vb + (I[qb + (head & mask)] & mask) * nn + c1], s0)
            else:
                v = s0
            I[q] = head
            I[q + 1] = tail
            I[ib + N_PEND] = pend
            oldest = min(oldest, pend)
        else:  # P_S_WIN
            # eq. 17 over [a, b]: capped candidates c_j over [t_k - b, pe], min phi over (pe, k]
            c1 = I[ib + N_C1]
            c2 = I[ib + N_C2]
            q = qt + 2 * I[ib + N_Q1]
            qb = dq + I[ib + N_Q1] * C
            head = I[q]
            tail = I[q + 1]
            p = qt + 2 * I[ib + N_Q2]
            pb = dq + I[ib + N_Q2] * C
            ph = I[p]
            pt = I[p + 1]
            x = F[cur + c1]
            while pt > ph and F[vb + (I[pb + ((pt - 1) & mask)] & mask) * nn + c1] >= x:
                pt -= 1
            I[pb + (pt & mask)] = k
            pt += 1
            lim = tk - F[fb + nd * NF + N_A]
            pend = I[ib + N_PEND]
            qv = dv + I[ib + N_Q1] * C
            rt = I[ib + N_FLAG] == 1
            while pend <= k and F[tr + (pend & mask)] <= lim:
                row = vb + (pend & mask) * nn
                r1 = F[row + c1]
                # cap every candidate by phi_pend: only the head can exceed it (values fall
                # from head to tail), and of two capped equals the later one outlives
                while tail - head >= 2 and F[qv + ((head + 1) & mask)] >= r1:
                    head += 1
                if tail > head:
                    hv = qv + (head & mask)
                    F[hv] = min(F[hv], r1)
                # rtamt: phi over (j, pe], so the new candidate is not capped by its own phi
                cj = F[row + c2] if rt else min(F[row + c2], r1)
                while tail > head and F[qv + ((tail - 1) & mask)] <= cj:
                    tail -= 1
                I[qb + (tail & mask)] = pend
                F[qv + (tail & mask)] = cj
                tail += 1
                pend += 1
            while ph < pt and I[pb + (ph & mask)] < pend:
                ph += 1
            lo = tk - F[fb + nd * NF + N_B]
            while head < tail and F[tr + (I[qb + (head & mask)] & mask)] < lo:
                head += 1
            if head < tail:
                v = F[qv + (head & mask)]
                oldest = min(oldest, I[qb + (head & mask)])
            else:
                v = -INF
            if ph < pt:
                v = min(v, F[vb + (I[pb + (ph & mask)] & mask) * nn + c1])
            I[q] = head
            I[q + 1] = tail
            I[p] = ph
            I[p + 1] = pt
            I[ib + N_PEND] = pend
            oldest = min(oldest, pend)
        F[cur + nd] = v
    I[H_K] = k + 1
    I[H_OLDEST] = oldest
    # the next sample overwrites row k + 1 - C: every sample still referenced must be newer
    return 1 if oldest < k + 2 - C else 0


@_jit_sample
def update(I, F, tk):
    """One sample: its signal values are in F[I[H_X]:], its time is tk. Returns a status
    (S_OK, S_GROW, or an input error that leaves the state untouched)."""
    k = I[H_K]
    if tk != tk or tk == INF or tk == -INF:
        return S_TIME_NONFINITE
    if k > 0 and not tk > F[I[H_TR] + ((k - 1) & (I[H_C] - 1))]:
        return S_TIME_BACK
    xb = I[H_X]
    for s in range(I[H_NSIG]):
        if F[xb + s] != F[xb + s]:
            I[H_ERR] = s
            return S_NAN
    grow = _step(I, F, F, xb, np.int64(1), tk)  # not a literal 1: run shares this compiled _step
    # the newest values of the outputs, and whether each holds (one byte per output)
    nn = I[H_NN]
    cur = I[H_V] + (k & (I[H_C] - 1)) * nn
    ro = I[H_ROWS]
    ob = I[H_OUT]
    hb = I[H_HOLD]
    m = I[H_M]
    holds = F[hb : hb + (m + 7) // 8].view(np.uint8)
    for j in range(m):
        v = F[cur + I[ro + j]]
        F[ob + j] = v
        holds[j] = 1 if v > 0.0 else 0
    return S_GROW if grow else S_OK


@_jit
def run(I, F, xs, ts, n, k1, out):
    """Samples I[H_K] .. k1 - 1 of a batch (signal s of sample k at xs[s * n + k], its time
    ts[k]; checked by the caller); out[k, j] = output j at sample k. Returns the next
    sample to evaluate: k1, or earlier when the rings must grow first."""
    nn = I[H_NN]
    ro = I[H_ROWS]
    m = I[H_M]
    while I[H_K] < k1:
        k = I[H_K]
        grow = _step(I, F, xs, k, n, ts[k])
        cur = I[H_V] + (k & (I[H_C] - 1)) * nn
        for j in range(m):
            out[k, j] = F[cur + I[ro + j]]
        if grow:
            break
    return I[H_K]
