"""Building the runtime of an objective's measure tree: each runtime class names the block type it runs
(``MeasureRT.declaration``), so a block finds its runtime by its type (no chain of type tests)."""
from __future__ import annotations

from scone_py.core.errors import SconeError
from scone_py.measures.base import CompositeRT, MeasureRT, MeasureSetup
from scone_py.measures.body import (
    BodyRT,
    DofRT,
    GrfRateRT,
    HeadAccelerationRT,
    JointLoadRT,
    MuscleRT,
    ReactionForceRT,
)
from scone_py.measures.gait import BalanceRT, GaitRT, HeightRT, JumpRT, StepRT
from scone_py.measures.metabolics import EffortRT
from scone_py.measures.mimic import MimicRT
from scone_py.measures.script import ScriptRT

#: every measure runtime; its declaration's type name is the key
RUNTIME_CLASSES: tuple[type[MeasureRT], ...] = (
    CompositeRT, GaitRT, EffortRT, DofRT, ReactionForceRT, StepRT, MuscleRT, BalanceRT, HeightRT, JumpRT, BodyRT,
    JointLoadRT, GrfRateRT, HeadAccelerationRT, MimicRT, ScriptRT)
RUNTIMES: dict[str, type[MeasureRT]] = {cls.declaration.type_name: cls for cls in RUNTIME_CLASSES
                                        if cls.declaration is not None}


def build_measure(comp, nsim, inputs0, params, muscles, dofs, rotational, body_mass, per_simulation=None
                  ) -> MeasureRT:
    """The runtime of measure block ``comp`` and its children, for a batch of ``nsim`` simulations.
    ``per_simulation(comp)``: the same block in each simulation's scenario (what a ScriptMeasure needs)."""
    setup = MeasureSetup(nsim, inputs0, params, muscles, dofs, rotational, body_mass, build=None,
                         per_simulation=per_simulation)
    setup.build = lambda c: _build(c, setup)
    return _build(comp, setup)


def _build(comp, setup: MeasureSetup) -> MeasureRT:
    cls = RUNTIMES.get(comp.type_name)
    if cls is None:
        raise SconeError(f"{comp.type_name} is not runnable in this version of scone-py yet", comp.node.key_loc)
    return cls.create(comp, setup)
