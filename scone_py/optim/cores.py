"""The simulation threads of a generation when several optimisations share a machine's cores.

A sweep's local pool runs ``cores // threads_per_run`` optimisations at once; when fewer are running (the last runs
of a round, a chain's single level), the cores of the finished ones would idle. Each generation of an optimisation
that runs in such a pool asks :func:`threads_now` how many threads its batch may use: its own setting, or the
pool's cores shared among the optimisations running at that moment, whichever is more. The thread count changes no
number: MuJoCo's batch steps each simulation on its own, on whichever thread (tests/simulation/test_batch.py).
"""
from __future__ import annotations

from contextlib import contextmanager


class CoreShare:
    """The cores of a pool and a process-shared count of the optimisations running on them (``active``: a
    ``multiprocessing.Value('i')``)."""

    def __init__(self, active, cores: int):
        self.active, self.cores = active, max(1, int(cores))

    def threads(self, minimum: int) -> int:
        """Threads for a generation now: the cores divided among the running optimisations, at least ``minimum``."""
        return max(int(minimum), self.cores // max(1, int(self.active.value)))

    @contextmanager
    def running(self):
        """Count this process's optimisation as running while the block runs."""
        with self.active.get_lock():
            self.active.value += 1
        try:
            yield
        finally:
            with self.active.get_lock():
                self.active.value -= 1


#: this process's share of a pool's cores (set in a sweep's worker processes), or None: a fixed thread count
SHARE: CoreShare | None = None


def threads_now(threads: int) -> int:
    """The threads a generation may use: ``threads``, or more where this process shares a pool's idle cores."""
    return SHARE.threads(threads) if SHARE is not None else int(threads)
