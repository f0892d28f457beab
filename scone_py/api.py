"""scone-py's Python API, in the spirit of SCONE's ``sconepy``: load a scenario, list its parameters, evaluate a
``.par`` file or a parameter vector, run an optimisation.

>>> import scone_py
>>> sc = scone_py.load("gait/H0918v3_RS2.scone", ["CmaOptimizer.SimulationObjective.max_duration=2"])  # doctest: +SKIP
>>> [p["name"] for p in scone_py.parameters(sc)][:2]                                              # doctest: +SKIP
['S00011.vasti.C0', 'S00011.vasti.KF']
>>> ev = scone_py.evaluate(sc, par="0123_1.234_1.100.par")                                       # doctest: +SKIP
>>> ev.fitness, ev.channels["soleus_r.activation"][:3]                                          # doctest: +SKIP

Everything here is plain data: dicts, floats and NumPy arrays.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from scone_py.core.errors import SconeError
from scone_py.scenario.load import Scenario, load_scenario

#: SCONE's data.frequency: samples per second in the recorded time series and the .sto
STORAGE_FREQUENCY = 100.0


def load(file: str | Path, overrides: list[str] | None = None) -> Scenario:
    """Load and validate a scenario (``key.path=value`` overrides as on the command line)."""
    return load_scenario(file, overrides=overrides)


def parameters(scenario: Scenario) -> list[dict]:
    """The free parameters in SCONE's order: dicts with ``name``, ``mean``, ``std``, ``min``, ``max``."""
    return scenario.parameter_table()


@dataclass
class Evaluation:
    """The result of simulating one parameter set."""

    fitness: float  #: SCONE's fitness (the top measure's weighted result); NaN when the simulation failed
    measures: dict  #: {name: {"raw", "weighted", "children": {...}}} of the measure tree
    sim_time: float  #: simulated time [s] until the end or termination
    fell: bool  #: a measure ended the simulation before max_duration (for gait: the body fell)
    distance: float  #: forward displacement of the centre of mass [m]
    speed: float  #: distance / sim_time [m/s]
    wall_time: float  #: seconds the evaluation took
    channels: dict = field(repr=False, default_factory=dict)  #: name -> samples at 100 Hz, "time" first
    error: str | None = None  #: why the simulation failed, or None
    warnings: list = field(default_factory=list)  #: the scenario's warnings (located), then the .par's misfits

    def as_json(self) -> dict:
        """The summary ``scone-py evaluate --json`` prints (without the channels)."""
        return {"fitness": self.fitness, "measures": self.measures, "sim_time": self.sim_time, "fell": self.fell,
                "distance": self.distance, "speed": self.speed, "wall_time": self.wall_time, "error": self.error}


def _measure_tree(node: dict) -> dict:
    """{name: {raw, weighted, type, children}}; siblings with the same name get ``#1``, ``#2``, ... appended."""
    children: dict = {}
    for c in node["children"]:
        (name, sub), = _measure_tree(c).items()
        key, k = name, 0
        while key in children:
            k += 1
            key = f"{name}#{k}"
        children[key] = sub
    return {node["name"]: {"raw": node["raw"][0], "weighted": node["weighted"][0], "type": node["type"],
                           "children": children}}


def evaluate(scenario: str | Path | Scenario, par: str | Path | None = None,
             values: dict[str, float] | list[float] | np.ndarray | None = None, overrides: list[str] | None = None,
             strict: bool = False, record: bool = True, use_mean: bool = False) -> Evaluation:
    """Simulate the scenario with the parameters of a ``.par`` file (its best column, or with ``use_mean`` its mean
    column; missing names take the scenario's mean), a dict of name -> value, or a vector in parameter order;
    neither gives the means.

    ``record`` keeps SCONE's channels (see ``scone_py.simulation.recording``) in ``Evaluation.channels``.
    """
    from scone_py.core.parfile import read_par, rounded
    from scone_py.scenario.init import values_from_par
    from scone_py.simulation.batch import BatchSimulation

    if isinstance(scenario, Scenario):
        sc, file = scenario, scenario.file
        if overrides:
            sc = load_scenario(file, overrides=overrides)
        overrides = sc.overrides
    else:
        file = Path(scenario)
        sc = load_scenario(file, overrides=overrides)
    names = sc.params.names()
    warnings: list = list(sc.warnings)  # the scenario's own: keys without effect, unused keys, ...
    if par is not None:
        vals = values_from_par(sc.params, read_par(Path(par)), str(par), strict=strict, use_mean=use_mean)
        warnings += vals.warnings(str(par))
        point = dict(zip(names, vals.values))
    elif values is None:
        point = {p.name: rounded(p.mean) for p in sc.params}
    elif isinstance(values, dict):
        unknown = sorted(set(values) - set(names))
        if unknown:
            raise SconeError(f"unknown parameter(s): {', '.join(unknown)}", None,
                             "scone_py.parameters(scenario) lists the names")
        point = {p.name: rounded(p.mean) for p in sc.params}
        point.update({k: float(v) for k, v in values.items()})
    else:
        vec = np.asarray(values, dtype=float).ravel()
        if vec.size != len(names):
            raise SconeError(f"the vector has {vec.size} values; the scenario has {len(names)} parameters")
        point = dict(zip(names, vec.tolist()))
    start = time.perf_counter()
    sim = BatchSimulation(file, [point], nthread=1, overrides=overrides,
                          record=STORAGE_FREQUENCY if record else None)
    sim.run()
    fitness = float(sim.fitness()[0])
    wall = time.perf_counter() - start
    if sim.measure is None:
        raise SconeError(f"{file.name}: the objective has no measure to evaluate", None,
                         "add a measure block (a CompositeMeasure, a GaitMeasure, ...) to the objective")
    report = sim.measure.report(sim.end_time, sim.max_duration)[0]
    channels = sim.recorder.arrays(0) if sim.recorder is not None else {}
    com_x = np.array([c[0, 0] for c in sim.trajectory.com]) if sim.trajectory.com else None
    sim_time = float(sim.end_time[0])
    distance = float(com_x[-1] - com_x[0]) if com_x is not None and com_x.size else 0.0
    error = sim.errors()[0]
    return Evaluation(fitness, _measure_tree(report), sim_time, bool(sim_time < sim.max_duration - 1e-9 and not error),
                      distance, distance / sim_time if sim_time > 0 else 0.0, wall, channels, error,
                      [str(w) for w in warnings])


def optimize(scenario: str | Path, overrides: list[str] | None = None, results: str | Path | None = None,
             jobs: int = 0, resume: str | Path | None = None, log=print, on_generation=None):
    """Run CMA-ES (see ``scone_py.optim.run.optimize``); returns an ``OptimizationResult`` with the folder."""
    from scone_py.optim.run import optimize as _optimize

    return _optimize(scenario, overrides=overrides, output_root=results, jobs=jobs, resume=resume, log=log,
                     on_generation=on_generation)
