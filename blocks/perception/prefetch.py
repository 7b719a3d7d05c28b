"""A software prefetch for the compiled per-event loops: ``prefetch(array, index)`` asks the
CPU to start loading the cache line of ``array[index]`` (flat index), to be read and written
soon. The per-event loop's tables (hot pixels, the star lookup, the free-event grid: 8 MB
at 1280 x 720) are touched at random pixels, so between ticks their lines leave the cache;
fetched a few events ahead, the misses overlap instead of stalling the loop one by one."""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


@intrinsic
def prefetch(typingctx, array, index):
    """``llvm.prefetch`` of ``array[index]`` (of a 2-D array: its row ``index``), for a
    write, kept in all cache levels; a hint only: it never faults, whatever the index."""
    sig = types.void(array, index)

    def codegen(context, builder, signature, args):
        array_type = signature.args[0]
        view = context.make_array(array_type)(context, builder, args[0])
        zero = context.get_constant(signature.args[1], 0)
        at = [args[1]] + [zero] * (array_type.ndim - 1)
        ptr = cgutils.get_item_pointer(context, builder, array_type, view, at,
                                       wraparound=False, boundscheck=False)  # fmt: skip
        i8p, i32 = ir.PointerType(ir.IntType(8)), ir.IntType(32)
        fn_type = ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32])
        # the typed-pointer name: what LLVM 14 (numba 0.60) needs; newer LLVMs upgrade it
        fn = cgutils.get_or_insert_function(builder.module, fn_type, "llvm.prefetch.p0i8")
        # rw 1 (a write follows), locality 3 (keep), cache type 1 (data)
        builder.call(fn, [builder.bitcast(ptr, i8p), i32(1), i32(3), i32(1)])
        return context.get_dummy_value()

    return sig, codegen
