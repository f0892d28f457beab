"""A compiled kernel with its arguments bound once, called with no argument passing.

Calling a numba kernel from Python costs about 0.15 us per argument (each array is unboxed, its type checked): for
the control step's kernel of about 170 arrays and scalars that is more than the kernel's own work on one simulation.
:class:`BoundKernel` writes the arguments' addresses, shapes and values into one int64 context array once, and
calls a generated ``cfunc`` that rebuilds them (``numba.carray``, no copies) and calls the kernel: one ctypes call
of about 1 us. Non-contiguous views (a MuJoCo batch's bound fields) are rebuilt with their strides, read-only arrays
as read-only: each argument gets the type numba's typeof gives it, so the kernel's specialisation is the one a
direct call compiles. The kernel
sees the very arrays it was given, so its writes are theirs; scalars are copied into the
context, so a scalar that changes between calls belongs in an array.

The generated function's source is written into numba's cache folder and imported from there, so that numba caches
the compiled function on disk as it does the kernels (scone_py.core.generated).
"""
from __future__ import annotations

import ctypes
import hashlib
import threading

import numpy as np
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

#: the array element types a bound argument may have, by numpy dtype name
_DTYPES = {"float64": "np.float64", "int64": "np.int64", "int32": "np.int32", "uint8": "np.uint8", "bool": "np.bool_"}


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


def native_address(kernel, args: tuple) -> int:
    """The address of ``kernel``'s compiled specialisation for ``args`` (numba's typeof types, as a bound kernel
    rebuilds them), loaded from numba's cache or compiled now, for :func:`call_native`. It stays valid while the
    process runs (numba keeps a dispatcher's compiled code)."""
    from numba import typeof

    signature = tuple(typeof(a) for a in args)
    kernel.compile(signature)
    compiled = kernel.overloads[signature]
    return int(compiled.library.get_pointer_to_function(compiled.fndesc.llvm_func_name))


#: the views carray does not make: strided (layout "A") and read-only ones
strided = _view("strided", "A", False)
strided_readonly = _view("strided_readonly", "A", True)
contiguous_readonly = _view("contiguous_readonly", "C", True)


def _layout(args) -> tuple[list[str], list]:
    """The generated expressions of args (a tuple) and the context's entries: per array its address and shape, per
    scalar its value (a float's bits as int64)."""
    entries: list = []

    def visit(value) -> str:
        if isinstance(value, np.ndarray):
            name = value.dtype.name
            if name not in _DTYPES:
                raise TypeError(f"bound kernel: unsupported array dtype {name}")
            if value.ndim == 0:
                raise TypeError("bound kernel: arrays must have at least one dimension")
            j = len(entries)
            entries.append(value.ctypes.data)
            entries.extend(int(n) for n in value.shape)
            nd = value.ndim
            shape = ", ".join(f"c[{j + 1 + k}]" for k in range(nd))
            contiguous, writeable = value.flags.c_contiguous, value.flags.writeable
            if contiguous and writeable:
                return f"carray(pointer(c[{j}]), ({shape},), dtype={_DTYPES[name]})"
            if value.flags.f_contiguous and not contiguous:  # numba types it 'F', which a strided view is not
                raise TypeError("bound kernel: Fortran-ordered arrays are not supported")
            entries.extend(int(n) for n in value.strides)
            steps = ", ".join(f"c[{j + 1 + nd + k}]" for k in range(nd))
            view = "contiguous_readonly" if contiguous else "strided" if writeable else "strided_readonly"
            return f"{view}(c[{j}], ({shape},), ({steps},), {_DTYPES[name]})"
        if isinstance(value, tuple):
            return "(" + "".join(visit(v) + ", " for v in value) + ")"
        j = len(entries)
        if isinstance(value, (bool, np.bool_)):
            entries.append(int(bool(value)))
            return f"(c[{j}] != 0)"
        if isinstance(value, (int, np.integer)):
            entries.append(int(value))
            return f"c[{j}]"
        if isinstance(value, (float, np.floating)):
            entries.append(int(np.float64(value).view(np.int64)))
            return f"f[{j}]"
        raise TypeError(f"bound kernel: unsupported argument type {type(value).__name__}")

    exprs = [visit(a) for a in args]
    return exprs, entries


def _source(module: str, name: str, exprs: list[str], n: int) -> str:
    call = ",\n            ".join(exprs)
    return (f"# generated by scone_py.simulation.bound_kernel for {module}.{name}; do not edit\n"
            "import numpy as np\n"
            "from numba import carray, cfunc, types\n\n"
            "from scone_py.simulation.bound_kernel import contiguous_readonly, pointer, strided, strided_readonly\n"
            f"from {module} import {name} as kernel\n\n\n"
            "@cfunc(types.void(types.voidptr), nopython=True, cache=True)\n"
            "def bound(context):\n"
            f"    c = carray(context, ({n},), dtype=np.int64)\n"
            f"    f = carray(context, ({n},), dtype=np.float64)\n"
            f"    kernel({call})\n")


_lock = threading.Lock()
_loaded: dict[str, object] = {}


def _load(source: str):
    """The compiled cfunc of a generated source: loaded from numba's cache, or compiled now."""
    from scone_py.core.generated import import_generated

    key = hashlib.sha1(source.encode()).hexdigest()[:16]
    with _lock:
        if key not in _loaded:
            _loaded[key] = import_generated("scone_py_bound", f"bound_{key}", source).bound
        return _loaded[key]


class BoundKernel:
    """``kernel(*args)`` as a call without arguments: ``bound()``.

    kernel: a numba ``njit`` function of scone-py (importable as ``kernel.__module__``.``kernel.__name__``; numba's
    cache is per source state of the package, which keeps the generated caller in step with it); args: a tuple of
    numpy arrays (float64, int64, int32, uint8, bool; C-contiguous or strided views, not Fortran-ordered), Python or
    numpy scalars (bool, int, float) and tuples of them. The arrays are held while the object lives; :meth:`rebind`
    binds new arguments of the same types and ranks without recompiling."""

    def __init__(self, kernel, args: tuple):
        self._module, self._name = kernel.__module__, kernel.__name__
        exprs, entries = _layout(args)
        self._source = _source(self._module, self._name, exprs, max(len(entries), 1))
        self._cfunc = _load(self._source)
        self._call = self._cfunc.ctypes
        self._bind(args, entries)

    def _bind(self, args, entries) -> None:
        self._args = args  # kept alive with the context that points into them
        self._context = np.array(entries if entries else [0], dtype=np.int64)
        self._address = ctypes.c_void_p(self._context.ctypes.data)

    def rebind(self, args: tuple) -> None:
        """Bind new arguments of the same types (new arrays, other shapes)."""
        exprs, entries = _layout(args)
        if _source(self._module, self._name, exprs, max(len(entries), 1)) != self._source:
            raise TypeError("bound kernel: the new arguments' types differ from the bound ones")
        self._bind(args, entries)

    def __call__(self) -> None:
        self._call(self._address)
