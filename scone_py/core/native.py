"""Numba intrinsics for compiled code that works on raw addresses: an address as a pointer, array views of memory
typed as numba's typeof types numpy's views (strided, read-only), a call of a C function by address, and a call of a
numba-compiled specialisation by address (which keeps its code out of the caller's module).

Used by the plant's MuJoCo callback (scone_py.plant.callback) and the bound kernels (scone_py.simulation.bound_kernel).
"""
from __future__ import annotations

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


@intrinsic
def pointer(typingctx, address):
    """An int64 address as a void pointer (for numba.carray)."""
    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], cgutils.voidptr_t)
    return types.voidptr(types.int64), codegen


def _view(name: str, layout: str, readonly: bool):
    """An intrinsic ``view(address, shape, strides, dtype)``: the array of element type dtype (a numpy scalar class)
    at an int64 address with the given shape and strides [bytes] (tuples of int64), typed with this layout and
    writability, as numba's typeof types a numpy view of them (a MuJoCo batch's bound state fields are strided, its
    derived fields read-only); not memory-managed, as numba.carray's arrays."""
    def view(typingctx, address, shape, strides, dtype):
        from numba.core.imputils import impl_ret_borrowed
        from numba.np.arrayobj import make_array, populate_array

        ndim = len(shape)
        arrty = types.Array(dtype.instance_type, ndim, layout, readonly=readonly)

        def codegen(context, builder, signature, args):
            ptr, shp, strd = args[0], args[1], args[2]
            ary = make_array(arrty)(context, builder)
            itemsize = context.get_abi_sizeof(context.get_data_type(arrty.dtype))
            data = builder.inttoptr(ptr, context.get_data_type(arrty.dtype).as_pointer())
            populate_array(ary, data=data, shape=cgutils.unpack_tuple(builder, shp, ndim),
                           strides=cgutils.unpack_tuple(builder, strd, ndim), itemsize=cgutils.intp_t(itemsize),
                           meminfo=None)
            return impl_ret_borrowed(context, builder, arrty, ary._getvalue())
        return arrty(address, shape, strides, dtype), codegen
    view.__name__ = view.__qualname__ = name  # distinct intrinsics, by name
    return intrinsic(view)


@intrinsic
def call_c(typingctx, function, first, second):
    """Call the C function ``void f(void*, void*)`` at the int64 address ``function`` with two int64 addresses (such
    as MuJoCo's ``mj_forward(m, d)``). The address is an argument, not a constant, so that numba can cache the
    caller."""
    from llvmlite import ir

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.VoidType(), [cgutils.voidptr_t, cgutils.voidptr_t])
        fn = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(fn, [builder.inttoptr(args[1], cgutils.voidptr_t), builder.inttoptr(args[2], cgutils.voidptr_t)])
        return context.get_dummy_value()
    return types.void(types.int64, types.int64, types.int64), codegen


@intrinsic
def call_native(typingctx, address, args):
    """Call the numba-compiled function at the int64 ``address`` (:func:`native_address`) with the tuple ``args``,
    through its address: the callee's code is not linked into the caller, so numba does not optimise it again in
    every kernel that calls it (each caller's module is optimised with its linked callees: a big kernel called from
    another costs its compile twice). An error status of the callee is propagated as a direct call's would be."""
    argtys = list(args.types)

    def codegen(context, builder, signature, llargs):
        fnty = context.call_conv.get_function_type(types.none, argtys)
        fn = builder.inttoptr(llargs[0], fnty.as_pointer())
        values = cgutils.unpack_tuple(builder, llargs[1], len(argtys))
        status, _ = context.call_conv.call_function(builder, fn, types.none, argtys, values)
        with cgutils.if_unlikely(builder, status.is_error):
            context.call_conv.return_status_propagate(builder, status)
        return context.get_dummy_value()
    return types.void(address, args), codegen


def signature(args: tuple) -> tuple:
    """The numba types of ``args`` as ``typeof`` gives them: the specialisation a call with them compiles."""
    from numba import typeof

    return tuple(typeof(a) for a in args)


def native_address(kernel, args: tuple) -> int:
    """The address of ``kernel``'s compiled specialisation for ``args`` (numba's typeof types, as a bound kernel
    rebuilds them), loaded from numba's cache or compiled now, for :func:`call_native`. It stays valid while the
    process runs (numba keeps a dispatcher's compiled code)."""
    types_ = signature(args)
    kernel.compile(types_)
    compiled = kernel.overloads[types_]
    return int(compiled.library.get_pointer_to_function(compiled.fndesc.llvm_func_name))


#: the views carray does not make: strided (layout "A") and read-only ones
strided = _view("strided", "A", False)
strided_readonly = _view("strided_readonly", "A", True)
contiguous_readonly = _view("contiguous_readonly", "C", True)
