"""SCONE's MimicMeasure: following a motion file's state channels (``MimicMeasure.cpp`` semantics).

Per measure update at time t, for the states matched by name in the file: error = mean over the channels of
(state - file value at t, linearly interpolated)^2. Without ``use_best_match`` the updates stop after the file's last
time. A simulation ends early when the time average of the errors so far exceeds ``average_error_limit`` or one
error exceeds ``peak_error_limit``. The result is the time average of the errors (trapezoidal, as SCONE's Statistic;
with ``use_best_match`` the lowest error) plus ``peak_error_limit`` x the simulated time that is missing
(min(stop_time, the simulation's duration) - end time).
"""
from __future__ import annotations

import numpy as np

from scone_py.core.errors import SconeError
from scone_py.core.storage import read_sto
from scone_py.measures.base import MeasureRT, MeasureSetup, RangePenalty
from scone_py.model import muscles as mus
from scone_py.scenario.blocks.measures import MimicMeasure
from scone_py.scenario.init import matches, split_patterns

#: the model state channels, as scone-py's .sto names them
VELOCITY_SUFFIX = "_u"


class MimicRT(MeasureRT):
    declaration = MimicMeasure

    @classmethod
    def create(cls, comp, setup: MeasureSetup) -> MeasureRT:
        return cls(comp, setup)

    def __init__(self, comp, setup: MeasureSetup):
        super().__init__(comp, setup.nsim)
        v = comp.settings
        data = read_sto(comp.file_path)
        if "time" not in data or data["time"].size < 1:
            raise SconeError(f"MimicMeasure: {comp.file_path.name} has no time column or no rows",
                             comp.child_node("file").loc)
        self.times = data["time"]
        include, exclude = split_patterns(v.include_states), split_patterns(v.exclude_states)
        #: per matched state: (kind, index, file column): kind 0 position, 1 velocity, 2 activation, 3 fibre length
        self.channels: list[tuple[int, int, np.ndarray]] = []
        names = [(0, d, name) for d, name in enumerate(setup.dofs)]
        names += [(1, d, name + VELOCITY_SUFFIX) for d, name in enumerate(setup.dofs)]
        for m, muscle in enumerate(setup.muscles):
            names += [(2, m, f"{muscle}.activation"), (3, m, f"{muscle}.fiber_length")]
        for kind, index, name in names:
            if matches(name, include) and not (exclude and matches(name, exclude)) and name in data:
                self.channels.append((kind, index, data[name]))
        if not self.channels:
            raise SconeError(f"MimicMeasure: no state of the model matches a channel of {comp.file_path.name}",
                             comp.child_node("file").loc, "the file's columns must be named as scone-py's .sto "
                             "names the states: pelvis_tilt, pelvis_tilt_u, soleus_r.activation, soleus_r.fiber_length")
        self.lopt = setup.params[:, :, mus.LOPT]  # (nsim, n_muscles) [m]
        self.best_match = bool(v.use_best_match)
        self.average_limit, self.peak_limit = float(v.average_error_limit), float(v.peak_error_limit)
        self.error = RangePenalty({"min": 0.0, "max": 0.0, "abs_penalty": 1.0, "squared_penalty": 0.0,
                                   "mode": "lowest" if self.best_match else "average"}, setup.nsim)
        self._average = RangePenalty({"min": 0.0, "max": 0.0, "abs_penalty": 1.0, "squared_penalty": 0.0,
                                      "mode": "average"}, setup.nsim) if self.best_match else self.error
        #: the last error of each simulation (SCONE's mimic_error channel)
        self.latest = np.zeros(setup.nsim)

    def state(self, x, kind: int, index: int) -> np.ndarray:
        if kind == 0:
            return x.dof_pos[:, index]
        if kind == 1:
            return x.dof_vel[:, index]
        if kind == 2:
            return x.activation[:, index]
        return x.muscle_out[:, index, mus.OUT_NORM_LENGTH] * self.lopt[:, index]

    def update(self, x, running):
        if not self.best_match and x.time > self.times[-1]:
            return np.zeros(self.nsim, dtype=bool)
        total = np.zeros(self.nsim)
        for kind, index, column in self.channels:  # channel by channel: a fixed order of the sums
            target = np.interp(x.time, self.times, column)
            total += (self.state(x, kind, index) - target) ** 2
        error = total / len(self.channels)
        self.latest = np.where(running, error, self.latest)
        self.error.add(x.time, error, running)
        if self._average is not self.error:
            self._average.add(x.time, error, running)
        return running & ((self._average.result() > self.average_limit) | (error > self.peak_limit))

    def raw(self, end_time, duration):
        stop = self.stop if self.stop > 0.0 else np.inf
        missing = np.maximum(0.0, np.minimum(duration, stop) - np.asarray(end_time, dtype=float))
        return self.error.result() + self.peak_limit * missing
