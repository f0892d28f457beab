"""scone_py.optim.cores: a generation's threads where optimisations share a pool's cores."""
from __future__ import annotations

import multiprocessing

from scone_py.optim import cores


def test_the_cores_are_divided_among_the_running_optimisations():
    share = cores.CoreShare(multiprocessing.get_context("spawn").Value("i", 0), 4)
    assert share.threads(1) == 4  # nothing counted yet: all of them
    with share.running():
        assert share.threads(1) == 4  # one optimisation under way: all four cores
        with share.running():
            assert share.threads(1) == 2  # two: two each
            assert share.threads(3) == 3  # never fewer than the run's own setting
        assert share.threads(1) == 4  # the other one finished: its cores come back
    assert share.active.value == 0


def test_without_a_share_the_threads_are_the_runs_own(monkeypatch):
    monkeypatch.setattr(cores, "SHARE", None)
    assert cores.threads_now(3) == 3
    monkeypatch.setattr(cores, "SHARE", cores.CoreShare(multiprocessing.get_context("spawn").Value("i", 1), 2))
    assert cores.threads_now(1) == 2
