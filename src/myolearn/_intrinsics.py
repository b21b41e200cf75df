"""numba intrinsics for the compiled kernels (``features/_kernels.py``, ``learn/traces.py``,
``learn/_kernels.py``): loads that keep a few array entries in registers, where numba would reload them
after every store to another array, and a cache prefetch. Private: only the kernels use them; none checks its
bounds (each states what its caller guarantees), none changes a result.
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = ["load_tuple", "load_row", "prefetch_row", "add_row"]


@intrinsic
def load_tuple(typingctx, arr, like):
    """``(arr[0], ..., arr[n - 1])`` as a tuple, ``n = len(like)`` (a tuple): values a compiled loop keeps in
    registers, where array entries would be reloaded after every store to another array. ``arr`` is 1-D and
    contiguous with at least n entries (not checked)."""
    if not (isinstance(arr, types.Array) and arr.ndim == 1 and arr.layout == "C" and isinstance(like, types.BaseTuple)):
        return None
    n = len(like)
    sig = types.UniTuple(arr.dtype, n)(arr, like)

    def codegen(context, builder, sig, args):
        ary = context.make_array(sig.args[0])(context, builder, value=args[0])
        vals = [builder.load(cgutils.gep_inbounds(builder, ary.data, i)) for i in range(n)]
        return context.make_tuple(builder, sig.return_type, vals)

    return sig, codegen


@intrinsic
def load_row(typingctx, arr, i, like):
    """``(arr[i, 0], ..., arr[i, n - 1])`` as a tuple, ``n = len(like)`` (a tuple), for a C-contiguous 2-D ``arr``
    with at least n columns and a row ``i`` (0 <= i < arr.shape[0], not checked): a row a loop keeps in
    registers (array entries would be reloaded after every store to another array)."""
    if not (
        isinstance(arr, types.Array)
        and arr.ndim == 2
        and arr.layout == "C"
        and isinstance(i, types.Integer)
        and isinstance(like, types.BaseTuple)
    ):
        return None
    n = len(like)
    sig = types.UniTuple(arr.dtype, n)(arr, i, like)

    def codegen(context, builder, sig, args):
        ary = context.make_array(sig.args[0])(context, builder, value=args[0])
        ncols = builder.extract_value(ary.shape, 1)
        row = context.cast(builder, args[1], sig.args[1], types.intp)
        base = builder.mul(row, ncols)
        ptrs = [
            cgutils.gep_inbounds(builder, ary.data, builder.add(base, context.get_constant(types.intp, k)))
            for k in range(n)
        ]
        vals = [builder.load(q) for q in ptrs]
        return context.make_tuple(builder, sig.return_type, vals)

    return sig, codegen


@intrinsic
def prefetch_row(typingctx, W, f):
    """Hint the CPU to fetch row ``f`` of the C-contiguous 2-D ``W`` (entry ``f`` of a 1-D one) into cache: no
    effect on results, and ``f`` need not be valid (a prefetch never faults)."""
    if not (isinstance(W, types.Array) and W.ndim in (1, 2) and W.layout == "C" and isinstance(f, types.Integer)):
        return None
    sig = types.void(W, f)

    def codegen(context, builder, sig, args):
        ary = context.make_array(sig.args[0])(context, builder, value=args[0])
        row = context.cast(builder, args[1], sig.args[1], types.intp)
        if sig.args[0].ndim == 2:
            row = builder.mul(row, builder.extract_value(ary.shape, 1))
        ptr = builder.gep(ary.data, [row])
        i8p = ir.IntType(8).as_pointer()
        fn = cgutils.get_or_insert_function(
            builder.module,
            ir.FunctionType(ir.VoidType(), [i8p, ir.IntType(32), ir.IntType(32), ir.IntType(32)]),
            "llvm.prefetch.p0i8",
        )
        i32 = ir.IntType(32)
        builder.call(fn, [builder.bitcast(ptr, i8p), i32(1), i32(3), i32(1)])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def add_row(typingctx, acc, W, f):
    """``(acc[0] + W[f, 0], ..., acc[n - 1] + W[f, n - 1])`` for a tuple ``acc`` of n floats and a C-contiguous
    2-D ``W`` with at least n columns and a row ``f`` (0 <= f < W.shape[0], not checked)."""
    if not (
        isinstance(acc, types.UniTuple)
        and isinstance(W, types.Array)
        and W.ndim == 2
        and W.layout == "C"
        and isinstance(f, types.Integer)
    ):
        return None
    n = acc.count
    sig = acc(acc, W, f)

    def codegen(context, builder, sig, args):
        tup, arr, row = args
        ary = context.make_array(sig.args[1])(context, builder, value=arr)
        ncols = builder.extract_value(ary.shape, 1)
        row = context.cast(builder, row, sig.args[2], types.intp)
        base = builder.mul(row, ncols)
        out = []
        for i in range(n):
            ptr = cgutils.gep_inbounds(builder, ary.data, builder.add(base, context.get_constant(types.intp, i)))
            out.append(builder.fadd(builder.extract_value(tup, i), builder.load(ptr)))
        return context.make_tuple(builder, sig.return_type, out)

    return sig, codegen
