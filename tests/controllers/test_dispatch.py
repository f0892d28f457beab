"""Each runnable controller block type has its runtime (issue 23, item 2: a table by declaration, not a chain of
type tests)."""
from __future__ import annotations

import scone_py.scenario.load  # noqa: F401  (registers every block type)
from scone_py.controllers.compile import COLLECTORS
from scone_py.scenario.registry import REGISTRY


def test_every_runnable_controller_block_has_a_collector():
    runnable = {name: cls for name, cls in REGISTRY.of_category("Controller").items() if cls.runnable}
    assert {"GaitStateController", "ReflexController", "FeedForwardController", "CompositeController",
            "SequentialController"} <= set(runnable)
    for name, cls in runnable.items():
        assert any(k in COLLECTORS for k in cls.__mro__), name
