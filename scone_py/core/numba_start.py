"""Numba's start in a scone-py process without SciPy's linear algebra.

The first kernel a process loads from numba's cache initialises numba's CPU target, which imports
``numba.np.arraymath``; that module checks at import whether BLAS is available by importing
``scipy.linalg.cython_blas``, and so all of ``scipy.linalg`` (0.2-0.35 s here, a sixth of a warm ``scone-py
evaluate``). scone-py's kernels use no BLAS. :func:`install` defers that import: while ``numba.np.arraymath`` is
imported, numba's ``ensure_blas`` answers from whether SciPy is installed without importing it, so the check gives
the same answer; afterwards the original ``ensure_blas`` is back, and a kernel that uses BLAS (``np.dot`` of
matrices, ``np.linalg``) imports SciPy as numba always does, at its first compile. The BLAS functions themselves
are looked up by numba's C helpers when first called, as before. Nothing here imports numba: the hook waits on the
import system for numba's own import of that module and removes itself once it has run.
"""
from __future__ import annotations

import importlib.abc
import importlib.util
import sys

_MODULE = "numba.np.arraymath"


class _DeferredBlasCheck(importlib.abc.MetaPathFinder):
    """Finds ``numba.np.arraymath`` once, as the normal finders do, and gives it a loader that runs its import with
    :func:`_scipy_installed` in place of numba's ``ensure_blas``."""

    def find_spec(self, fullname, path, target=None):
        if fullname != _MODULE:
            return None
        uninstall()
        spec = importlib.util.find_spec(fullname)
        if spec is None or spec.loader is None or not _scipy_installed():
            return spec
        spec.loader = _Loader(spec.loader)
        return spec


class _Loader(importlib.abc.Loader):
    def __init__(self, loader):
        self.loader = loader

    def create_module(self, spec):
        return self.loader.create_module(spec)

    def exec_module(self, module) -> None:
        from numba.np import linalg

        original = linalg.ensure_blas
        linalg.ensure_blas = _check_scipy
        try:
            self.loader.exec_module(module)
        finally:
            linalg.ensure_blas = original


def _scipy_installed() -> bool:
    return importlib.util.find_spec("scipy") is not None


def _check_scipy() -> None:
    """numba's ensure_blas without the import: an ImportError where SciPy is missing, as numba's own."""
    if not _scipy_installed():
        raise ImportError("scipy 0.16+ is required for linear algebra")


def install() -> None:
    """Defer the BLAS check's SciPy import (see the module's docstring); nothing where numba's target is already
    initialised."""
    if _MODULE in sys.modules or installed():
        return
    sys.meta_path.insert(0, _DeferredBlasCheck())


def uninstall() -> None:
    sys.meta_path[:] = [f for f in sys.meta_path if not isinstance(f, _DeferredBlasCheck)]


def installed() -> bool:
    """Whether the hook is still waiting for numba's import of ``numba.np.arraymath``."""
    return any(isinstance(f, _DeferredBlasCheck) for f in sys.meta_path)
