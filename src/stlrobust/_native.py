"""The compiled tier's own entry point of the online step (needs numba; imported by
``kernels``' users only once the compiled tier is active, ``tier``).

``fast_step(nsig)`` is ``kernels.step`` compiled for a sample of ``nsig`` floats, without
linking the whole evaluator into each per-length copy: the evaluator is compiled once as a C
callback (``_engine``) and the step calls it through the address the streaming state holds in
``I[PH_ENGINE]`` (an argument, not a constant of this process, so both stay cacheable on disk).
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np
from llvmlite import ir
from numba import carray, types
from numba.core.extending import intrinsic

from . import kernels as _kernels
from .kernel_cache import STLROBUST
from .kernel_cache import cfunc as cached_cfunc
from .kernel_cache import jit as cached_jit
from .kernels import PH_ENGINE, PH_STATUS, PO_OUT, ST_NO_ENGINE, ST_OK
from .tier import activate

activate()  # the kernels this module calls must be dispatchers before it compiles anything
_store = _kernels._store
_run_stored = _kernels._run_stored
# the online step keeps the GIL: releasing and taking it back around a call of a few hundred
# nanoseconds cost more than the step's own work (about 0.26 µs a call at load 8, a bare
# compiled call with the GIL held about 0.2 µs; docs/engine.md §4), and one sample leaves
# nothing for another thread to overlap with
_jit = cached_jit(STLROBUST, error_model="numpy", _nrt=False)

_ENGINE_SIG = types.int64(types.CPointer(types.int64), types.CPointer(types.float64), types.int64, types.int64)


@intrinsic
def _call_engine(typingctx, address, I, F):
    """Call the C function at ``address`` (``_engine``'s callback) with the data pointers and
    lengths of I and F. The address is an argument, not a constant, so the compiled caller
    refers to no object of this process and can be kept in the on-disk cache."""
    sig = types.int64(types.int64, I, F)

    def codegen(context, builder, signature, args):
        addr, i_val, f_val = args
        i_arr = context.make_array(signature.args[1])(context, builder, i_val)
        f_arr = context.make_array(signature.args[2])(context, builder, f_val)
        i64 = ir.IntType(64)
        fnty = ir.FunctionType(i64, [i64.as_pointer(), ir.DoubleType().as_pointer(), i64, i64])
        fn = builder.inttoptr(addr, fnty.as_pointer())
        nint = builder.extract_value(i_arr.shape, 0)
        nfloat = builder.extract_value(f_arr.shape, 0)
        return builder.call(fn, [i_arr.data, f_arr.data, nint, nfloat])

    return sig, codegen


@cached_cfunc(STLROBUST, _ENGINE_SIG, error_model="numpy", nogil=True)
def _engine(Ip, Fp, nint, nfloat):
    """The evaluator as a C callback: ``_run_stored`` on the buffers at Ip, Fp."""
    I = carray(Ip, (nint,))
    F = carray(Fp, (nfloat,))
    _run_stored(I, F)
    return 0


@_jit
def _fast_step(I, F, time, vals):
    """``step`` with the evaluator called through the C callback whose address is
    I[PH_ENGINE] (``fast_step``; a state without one refuses the sample)."""
    engine = I[PH_ENGINE]
    if engine == 0:
        I[PH_STATUS] = ST_NO_ENGINE
        return np.nan
    status = _store(I, F, time, vals)
    I[PH_STATUS] = status
    if status != ST_OK:
        return np.nan
    _call_engine(engine, I, F)
    return F[I[PO_OUT]]


def engine_address() -> int:
    """The address of the evaluator's C callback in this process (compiled or loaded from the
    on-disk cache on the first call); a streaming state's I[PH_ENGINE] for ``fast_step``."""
    return _engine().address


@functools.cache
def fast_step(nsig: int) -> Callable:
    """``step`` for a sample of ``nsig`` floats: the entry point of ``_fast_step`` compiled for
    ``UniTuple(float64, nsig)`` (calling it skips numba's dispatch by argument types). numba
    links every jitted callee into each caller, so a copy of ``step`` that called the
    evaluator directly would re-emit all of it (about 1.2 s per sample length); instead the
    evaluator is compiled once as a C callback (``_engine``) and each copy calls it through
    the address the state holds in I[PH_ENGINE] (about 0.07 s per sample length; both are
    kept in the on-disk cache, which a constant address would forbid)."""
    arrays = (types.Array(types.int64, 1, "C"), types.Array(types.float64, 1, "C"))
    return _fast_step.compile((*arrays, types.float64, types.UniTuple(types.float64, nsig)))
