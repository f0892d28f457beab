"""numba's first kernel load in a scone-py process does not import scipy.linalg (core/numba_start.py), and BLAS
still works where a kernel uses it."""
from __future__ import annotations

import subprocess
import sys

from scone_py.core import numba_start

PROBE = """
import sys
import scone_py  # installs the hook
import numba
import numpy as np

@numba.njit
def plus_one(x):
    return x + 1.0

assert plus_one(1.0) == 2.0  # numba's CPU target is initialised now (numba.np.arraymath imported)
import numba.np.arraymath as arraymath
from scone_py.core import numba_start
print("scipy.linalg" in sys.modules, arraymath._HAVE_BLAS, numba_start.installed())

@numba.njit
def product(a, b):
    return np.dot(a, b)  # a matrix product: numba's BLAS path, which imports scipy at this compile

print(product(np.ones((3, 2)), np.full((2, 4), 2.0)).tolist()[0], "scipy.linalg" in sys.modules)
"""


def test_the_first_kernel_does_not_import_scipy_linalg_and_blas_still_works(tmp_path):
    r = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, cwd=tmp_path,
                       env={"NUMBA_CACHE_DIR": str(tmp_path), "PATH": "/usr/bin:/bin", "HOME": str(tmp_path)})
    assert r.returncode == 0, r.stderr
    first, second = r.stdout.splitlines()
    # scipy.linalg not imported; numba's BLAS check gave True (scipy is installed); the hook removed itself
    assert first == "False True False"
    assert second == "[4.0, 4.0, 4.0, 4.0] True"


def test_install_does_nothing_once_numba_is_initialised():
    import numba.np.arraymath  # noqa: F401  (initialised in this process)

    numba_start.install()
    assert not numba_start.installed()
