"""The numeric environment a fitness was computed in, and when a re-evaluation stands for a recorded fitness."""
from __future__ import annotations

import math

from scone_py.core.environment import REFIT_TOLERANCE, numeric_environment, refit_agrees, same_numeric_environment


def test_the_environment_names_the_libraries_and_the_cpu():
    env = numeric_environment()
    assert {"python", "numpy", "numba", "llvmlite", "mujoco", "scipy", "machine", "cpu", "simd"} <= set(env)
    assert env["numpy"] and env["mujoco"] and isinstance(env["simd"], list)
    assert same_numeric_environment(dict(env)) and not same_numeric_environment(None)
    assert not same_numeric_environment({**env, "cpu": "another"})


def test_in_the_recorded_environment_a_refit_must_be_exact():
    here = numeric_environment()
    assert refit_agrees(0.6512391529952068, 0.6512391529952068, [here, here]) == (True, 0.0)
    ok, diff = refit_agrees(0.6512391529952068, math.nextafter(0.6512391529952068, 1.0), [here])
    assert not ok and 0 < diff < 1e-15  # one bit apart


def test_elsewhere_or_unrecorded_a_refit_may_differ_within_the_tolerance():
    """Measured 2026-12-23 (scone_py.core.environment): seed 002's level 0.0408 gave 0.6512391529952068 on the machine
    that made it and 0.6512390512197865 on another (1.6e-7); its reference run 2.2e-5."""
    other = {**numeric_environment(), "simd": ["X86_V3", "X86_V4", "AVX512_SKX"]}
    assert refit_agrees(0.6512391529952068, 0.6512390512197865, [other])[0]
    assert refit_agrees(0.6512391529952068, 0.6512390512197865, [None])[0]
    assert refit_agrees(0.6512391529952068, 0.6512390512197865, [])[0]
    assert not refit_agrees(1.0, 1.0 + 2 * REFIT_TOLERANCE, [None])[0]
    assert refit_agrees(1.0, 1.0 + 1e-12, [numeric_environment(), None])[0]  # one session unrecorded: the tolerance
