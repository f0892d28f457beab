"""ScriptMeasure (SCONE's ``sconelua/ScriptMeasure.cpp``): a user script's ``update`` every measure step and its
``result`` at the end, one script per simulation (scone_py.scenario.scripts)."""
from __future__ import annotations

import numpy as np

from scone_py.core.errors import SconeError
from scone_py.measures.base import MeasureRT, MeasureSetup
from scone_py.scenario.blocks.measures import ScriptMeasure


class ScriptRT(MeasureRT):
    declaration = ScriptMeasure

    @classmethod
    def create(cls, comp, setup: MeasureSetup) -> MeasureRT:
        rt = cls(comp, setup.nsim)
        if setup.per_simulation is None:
            raise SconeError("a ScriptMeasure needs each simulation's script", comp.node.key_loc)
        rt.scripts = [c.script for c in setup.per_simulation(comp)]
        rt._result = None
        return rt

    def update(self, x, running):
        stop = np.zeros(self.nsim, dtype=bool)
        if not any(s.has("update") for s in self.scripts[:1]):
            return stop
        for s in np.flatnonzero(running):
            stop[s] = self.scripts[s].update(x.time)
        return stop

    def raw(self, end_time, duration):
        if self._result is None:  # result() once per simulation (a script may count its calls)
            self._result = np.array([s.result() for s in self.scripts])
        return self._result
