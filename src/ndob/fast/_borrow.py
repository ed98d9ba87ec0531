"""`borrow(array)`: the same array without its reference count, for the kernels' hot calls.

Every numba call that passes an array increfs and decrefs it, an atomic operation each;
with a dozen small calls per right-hand side that was about half of the kernel's time. A
borrowed array has a null meminfo, for which numba's reference counting is a no-op.

The caller must keep the original array alive (use it after the last use of the borrowed
one): `run_loop` allocates and owns every array it borrows, or receives it from Python.
"""

from __future__ import annotations

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


@intrinsic
def borrow(typingctx, array):  # type: ignore[no-untyped-def]
    if not isinstance(array, types.Array):
        return None

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        src = context.make_array(array)(context, builder, value=args[0])
        dst = context.make_array(array)(context, builder)
        for name in ("nitems", "itemsize", "data", "shape", "strides"):
            setattr(dst, name, getattr(src, name))
        dst.meminfo = cgutils.get_null_value(dst.meminfo.type)
        dst.parent = cgutils.get_null_value(dst.parent.type)
        return dst._getvalue()

    return array(array), codegen
