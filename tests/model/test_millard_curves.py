"""The Millard curve tables are built with C's pow (not numpy's power, whose SIMD code on AVX-512 CPUs has other
last bits), so a simulation with these curves does not depend on the CPU (scone_py.core.environment)."""
from __future__ import annotations

import math

import numpy as np

from scone_py.model import contact
from scone_py.model import millard as mc
from scone_py.model import muscles as mus


def test_the_bezier_powers_are_cs_pow_bit_for_bit():
    u = np.random.default_rng(3).uniform(0.0, 1.0, 2000)
    got = mc._powers(u, np.arange(6))
    want = np.array([[math.pow(x, float(k)) for k in range(6)] for x in u])
    assert got.shape == (2000, 6) and np.array_equal(got, want)
    assert mc._powers(np.float64(0.25), np.arange(3)).tolist() == [1.0, 0.25, 0.0625]  # a scalar base


def test_contact_stiffness_and_fibre_width_use_cs_functions():
    rows = np.array([[5e6, 1, 0.9, 0.6, 0.6, 0.15], [11006.4, 1, 0.9, 0.6, 0.6, 0.15]])
    assert contact.derived_table(rows)[:, -1].tolist() == [math.pow(5e6, 2 / 3) * 0.5, math.pow(11006.4, 2 / 3) * 0.5]
    p = np.array([[3549, 0.044, 0.248, 0.4939, 10, 0.01]])
    assert mus.derived_table(p)[0, mus.WIDTH] == 0.044 * math.sin(0.4939)
