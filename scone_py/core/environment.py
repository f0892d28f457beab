"""What a simulation's last bits depend on besides scone-py's own sources: the numeric libraries' versions and the
CPU's vector instruction level.

The same sources and the same ``.par`` give the same fitness to the last bit on one machine. Across machines they
need not: numpy dispatches its transcendental functions (``power``, ``exp``, ``sin`` ...) to SIMD implementations
chosen by the CPU at run time, whose results differ in the last bits between instruction levels, and the Millard
curve tables are built with them; a walking simulation then grows those differences. Measured on 2026-12-23: seed
002's committed levels (made on another machine of the same kind on 2026-12-22) re-evaluate here to within 2.2e-5
relative for 10 s walks and 1.2e-13 for early falls, while today's runs re-evaluate to the last bit, and so do every
run with the m2012fast curves (seed 000's, the shipped RS2 gait), made on either machine.

Since then the Millard tables' powers, the contact's effective stiffness and the muscles' fibre width use C's
``pow`` / ``sin`` (the same values numpy gives on CPUs without AVX-512; checked bit for bit here), so they no longer
depend on the CPU. Not yet audited for it (numpy's matmul / einsum / LAPACK, whose kernels are chosen per CPU): the
orthoses' inertia (``devices.compile``: matrix products and ``eigh``), the body measures' ``einsum``, the OpenSim
import's rotations, the perturbations' matrix product.
"""
from __future__ import annotations

import functools
import os
import platform
import sys

#: the largest relative difference accepted between a recorded fitness and its re-evaluation in another numeric
#: environment (10 s walks: up to 2.2e-5 measured, see above); in the same environment it must be exact
REFIT_TOLERANCE = 1e-4


def available_cores() -> int:
    """The cores this process may use (its CPU affinity, else the machine's count)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _simd() -> list[str]:
    """The numpy dispatch targets this CPU supports (numpy's own names, e.g. X86_V3, AVX512_SKX)."""
    import importlib

    umath = None
    for name in ("numpy._core._multiarray_umath", "numpy.core._multiarray_umath"):  # numpy 2, numpy 1
        try:
            umath = importlib.import_module(name)
            break
        except ImportError:
            continue
    features = getattr(umath, "__cpu_features__", {})
    return [name for name in getattr(umath, "__cpu_dispatch__", []) if features.get(name)]


@functools.cache
def numeric_environment() -> dict:
    """{"python", "numpy", "numba", "llvmlite", "mujoco", "scipy": versions; "machine"; "cpu": model name; "simd":
    the numpy dispatch targets found}: what, with the sources, decides a simulation's last bits."""
    from importlib.metadata import PackageNotFoundError, version

    out: dict = {"python": platform.python_version()}
    for package in ("numpy", "numba", "llvmlite", "mujoco", "scipy"):
        try:
            out[package] = version(package)
        except PackageNotFoundError:
            out[package] = None
    out.update(machine=platform.machine(), cpu=_cpu_model(), simd=_simd(), platform=sys.platform)
    return out


def same_numeric_environment(recorded: dict | None) -> bool:
    """Whether a recorded numeric_environment() is this process's (None, an unrecorded one, is not)."""
    return recorded is not None and dict(recorded) == numeric_environment()


def refit_agrees(recorded: float, now: float, environments: list) -> tuple[bool, float]:
    """Whether a re-evaluated fitness ``now`` stands for the ``recorded`` one: equal to the last bit when every
    recorded environment (each working session's numeric_environment(), None where not recorded) is this one, else
    within REFIT_TOLERANCE relative. Returns (agrees, relative difference)."""
    diff = 0.0 if now == recorded else abs(now - recorded) / max(abs(recorded), 1e-300)
    if environments and all(same_numeric_environment(e) for e in environments):
        return now == recorded, diff
    return diff <= REFIT_TOLERANCE, diff
