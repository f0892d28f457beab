"""A kernel with its arguments bound once (scone_py.simulation.bound_kernel): the same writes as the direct call,
on the very arrays bound, strided views included, and clear errors for what it cannot bind."""
from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from scone_py.plant.kernels import add_by_column, flag_diverged
from scone_py.simulation.bound_kernel import BoundKernel, call_native, native_address


def test_a_bound_call_writes_what_the_direct_call_writes_into_the_bound_arrays():
    rng = np.random.default_rng(0)
    rows = rng.standard_normal((4, 11))
    values = rows[:, 2:7]  # a strided view, as a MuJoCo batch's bound fields are
    columns = np.array([3, 0, 3, 1, 2], dtype=np.int64)
    out, expected = np.zeros((4, 4)), np.zeros((4, 4))
    bound = BoundKernel(add_by_column, (values, columns, out))
    bound()
    add_by_column(values, columns, expected)
    assert np.array_equal(out, expected)
    rows[:, 2:7] = 1.0  # the bound view sees the change; the result accumulates in the same array
    bound()
    add_by_column(np.ones((4, 5)), columns, expected)
    assert np.array_equal(out, expected)


def test_scalars_booleans_and_one_dimensional_strided_views():
    """flag_diverged: a float tolerance, boolean masks and the batch's time, a 1-D view with a row stride."""
    state = np.zeros((3, 5))
    time = state[:, 0]
    time[:] = [0.005, 0.0, 0.005]  # simulation 1's clock was reset by MuJoCo
    expected = np.full(3, 0.005)
    activation, fiber_length, qvel = np.full((3, 2), 0.1), np.full((3, 2), 0.05), np.zeros((3, 4))
    qvel[2, 3] = 2e3  # simulation 2 moves too fast
    stepped = np.array([True, True, False])
    diverged = np.zeros(3, dtype=bool)
    BoundKernel(flag_diverged, (diverged, stepped, time, expected, 2.5e-4, activation, fiber_length, qvel))()
    assert diverged.tolist() == [False, True, False]  # simulation 2 was not stepped: not checked


def test_rebinding_takes_new_arrays_of_the_same_types_and_refuses_others():
    columns = np.array([0, 1], dtype=np.int64)
    out = np.zeros((2, 2))
    bound = BoundKernel(add_by_column, (np.ones((2, 2)), columns, out))
    bigger = np.zeros((5, 3))
    bound.rebind((np.full((5, 2), 2.0), columns, bigger))
    bound()
    assert out.sum() == 0.0 and bigger[:, :2].tolist() == [[2.0, 2.0]] * 5 and not bigger[:, 2].any()
    with pytest.raises(TypeError, match="types differ"):
        bound.rebind((np.ones((2, 2)), columns.astype(np.int32), out))


@njit
def _add_twice_by_column(values, columns, out):
    for _ in range(2):
        add_by_column(values, columns, out)


def test_kernels_of_the_same_argument_types_share_one_caller_and_compile_once():
    """The generated caller calls the kernel's compiled code through its address (context entry 0): it is not the
    kernel's, so a second kernel of the same argument types gets the same caller and its own result, and each kernel
    has one specialisation (the one a direct call with these arguments uses)."""
    from numba import typeof

    values, columns = np.ones((3, 2)), np.array([1, 0], dtype=np.int64)
    once, twice = np.zeros((3, 2)), np.zeros((3, 2))
    a = BoundKernel(add_by_column, (values, columns, once))
    b = BoundKernel(_add_twice_by_column, (values, columns, twice))
    assert a._cfunc is b._cfunc
    a()
    b()
    assert once.tolist() == [[1.0, 1.0]] * 3 and twice.tolist() == [[2.0, 2.0]] * 3
    assert list(_add_twice_by_column.overloads) == [tuple(typeof(x) for x in (values, columns, twice))]
    assert a._context[0] == native_address(add_by_column, (values, columns, once)) != b._context[0]


@pytest.mark.parametrize("args, message", [
    ((np.ones((2, 2), dtype=np.float32), np.zeros(1, dtype=np.int64), np.zeros((2, 2))), "dtype float32"),
    ((np.asfortranarray(np.ones((3, 2))), np.zeros(1, dtype=np.int64), np.zeros((3, 2))), "Fortran"),
    ((np.ones((2, 2)), [0, 1], np.zeros((2, 2))), "argument type list"),
])
def test_what_cannot_be_bound_is_refused_before_anything_is_compiled(args, message):
    with pytest.raises(TypeError, match=message):
        BoundKernel(add_by_column, args)


def test_read_only_and_strided_arrays_are_typed_as_numba_types_them():
    """Each argument gets numba's typeof type (a MuJoCo batch's derived fields are read-only views), so that the bound
    call runs the specialisation a direct call compiles, not a second one."""
    from numba import typeof

    from scone_py.simulation.bound_kernel import _layout

    rows = np.arange(24.0).reshape(4, 6)
    frozen = rows.copy()
    frozen.flags.writeable = False
    for value, view in ((rows, "carray"), (rows[:, 1:4], "strided"), (frozen, "contiguous_readonly"),
                        (frozen[:, 1:4], "strided_readonly")):
        (expr,), _ = _layout((value,))
        assert expr.startswith(view + "("), (expr, typeof(value))
    out = np.zeros((4, 2))
    BoundKernel(add_by_column, (frozen[:, 1:3], np.array([1, 0], dtype=np.int64), out))()
    assert out.tolist() == [[2.0, 1.0], [8.0, 7.0], [14.0, 13.0], [20.0, 19.0]]


@njit
def _accumulate(out, values, columns, factor):
    for s in range(values.shape[0]):
        for k in range(values.shape[1]):
            out[s, columns[k]] += factor * values[s, k]


@njit
def _refuse(values):
    if values[0] < 0.0:
        raise ValueError("negative")
    values[0] += 1.0


@njit
def _call_twice(address, out, values, columns):
    call_native(address, (out, values, columns, 2.0))
    call_native(address, (out, values, columns, -0.5))


@njit
def _call_one(address, values):
    call_native(address, (values,))


def test_a_kernel_called_through_its_native_address_does_what_the_direct_call_does():
    """call_native runs the callee's own compiled specialisation (native_address) on the caller's arrays, a strided
    view and a float scalar included: 2 x and then -0.5 x the values added, as two direct calls add them."""
    rng = np.random.default_rng(3)
    values = rng.standard_normal((3, 9))[:, 1:6]
    columns = np.array([0, 2, 2, 1, 3], dtype=np.int64)
    out, expected = np.zeros((3, 4)), np.zeros((3, 4))
    address = native_address(_accumulate, (out, values, columns, 2.0))
    assert address == native_address(_accumulate, (expected, values, columns, -0.5))  # one specialisation
    assert len(_accumulate.signatures) == 1
    _call_twice(address, out, values, columns)
    _accumulate(expected, values, columns, 2.0)
    _accumulate(expected, values, columns, -0.5)
    assert np.array_equal(out, expected)


def test_an_error_raised_behind_a_native_address_reaches_the_caller():
    values = np.array([1.0])
    address = native_address(_refuse, (values,))
    _call_one(address, values)
    assert values[0] == 2.0
    values[0] = -1.0
    with pytest.raises(ValueError, match="negative"):
        _call_one(address, values)
