"""Each runtime class names the block type it runs; a block finds its runtime by that (issue 23, item 2)."""
from __future__ import annotations

import scone_py.scenario.load  # noqa: F401  (registers every block type)
from scone_py.measures.build import RUNTIME_CLASSES, RUNTIMES
from scone_py.scenario.registry import REGISTRY


def test_every_runnable_measure_block_has_a_runtime_and_every_runtime_a_block():
    runnable = {name for name, cls in REGISTRY.of_category("Measure").items() if cls.runnable}
    assert runnable == set(RUNTIMES)
    assert len(RUNTIMES) == len(RUNTIME_CLASSES) == 16  # CompositeMeasure ... MimicMeasure, ScriptMeasure
    for name, cls in RUNTIMES.items():
        assert REGISTRY.get(name) is cls.declaration
