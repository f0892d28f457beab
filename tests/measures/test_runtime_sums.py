"""Reductions in the measures are independent of the batch size (term by term, in index order)."""
from __future__ import annotations

import numpy as np

from scone_py.measures.base import row_sum


def test_row_sum_of_a_simulation_is_the_same_alone_and_in_any_batch():
    rng = np.random.default_rng(1)
    for _ in range(200):
        n, k = int(rng.integers(2, 40)), int(rng.integers(2, 40))
        a = rng.standard_normal((n, k, 3)) * 10.0 ** rng.integers(-3, 4, size=(n, k, 3))
        full = row_sum(a[..., 1])  # a strided view, as the muscle outputs are
        for s in range(n):
            assert row_sum(a[s:s + 1, :, 1])[0] == full[s]
            expected = 0.0
            for j in range(k):
                expected += a[s, j, 1]
            assert full[s] == expected  # left to right, as written
