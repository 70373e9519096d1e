"""The compiled tier's views of the packed engine state (needs numba; used by ``tier`` only
once the compiled tier is active).

``kernels._table`` and ``kernels._cube`` cut a 2-D / 3-D view out of a flat buffer with
``buf[at:].reshape(...)``, which is what the Python tier runs. Compiled, a reshape calls
numba's runtime helper for every view (about 15 ns each; an online step builds seven or
eight of them, docs/engine.md §4), so the compiled tier uses these instead: they build the
array structure directly (data pointer, C-order shape and strides, no owner), which is what
the reshape of a contiguous slice returns. The kernels run without reference counting
(``_nrt=False``) and the buffers are owned by the Python caller for the whole call, so a
view without an owner is safe."""

from __future__ import annotations

from numba import types
from numba.core import cgutils
from numba.core.extending import intrinsic
from numba.np.arrayobj import populate_array

__all__ = ["_table", "_cube"]


def _view_codegen(ndim: int):
    def codegen(context, builder, signature, args):
        buf_ty = signature.args[0]
        ret_ty = signature.return_type
        buf_v, at_v, *dims = args
        src = context.make_array(buf_ty)(context, builder, buf_v)
        dst = context.make_array(ret_ty)(context, builder)
        itemsize = context.get_constant(types.intp, context.get_abi_sizeof(context.get_data_type(buf_ty.dtype)))
        data = builder.gep(src.data, [at_v])
        strides = []
        stride = itemsize
        for d in reversed(dims):
            strides.append(stride)
            stride = builder.mul(stride, d)
        strides.reverse()
        populate_array(dst, data=data, shape=cgutils.pack_array(builder, list(dims)),
                       strides=cgutils.pack_array(builder, strides), itemsize=itemsize, meminfo=None)
        return dst._getvalue()

    return codegen


@intrinsic
def _table(typingctx, buf, at, n0, n1):
    """buf[at : at + n0 * n1] as an (n0, n1) C-order array (kernels._table)."""
    ret = types.Array(buf.dtype, 2, "C")
    return ret(buf, types.intp, types.intp, types.intp), _view_codegen(2)


@intrinsic
def _cube(typingctx, buf, at, n0, n1, n2):
    """buf[at : at + n0 * n1 * n2] as an (n0, n1, n2) C-order array (kernels._cube)."""
    ret = types.Array(buf.dtype, 3, "C")
    return ret(buf, types.intp, types.intp, types.intp, types.intp), _view_codegen(3)
