"""A clock for MuJoCo's profiler that always reads 0 s.

MuJoCo (4.x) times each stage of ``mj_step`` for ``mjData.timer``, reading the system clock where no ``mjcb_time``
is set: about a dozen ``clock_gettime`` calls a step, 5-10 % of a closed-loop walk's time on this machine
(``perf``, docs/performance.md). scone-py never reads those timers, so while a plant steps, MuJoCo's clock is this
compiled function (``installed`` in :mod:`scone_py.plant.callback`) unless the user has set one; ``mjData.timer``
then stays at 0.
"""
from __future__ import annotations

from numba import cfunc, types


@cfunc(types.float64(), cache=True)
def zero_clock():
    """The profiler's time [s]: always 0."""
    return 0.0
