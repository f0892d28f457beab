"""Diverged simulations, simulated again at a finer integration step.

SCONE's engines control their integration error: Hyfydy's ``error_control_integrator_psem`` (accuracy 0.01 in
SCONE's scenarios) and OpenSim's Runge-Kutta-Merson (``integration_accuracy``) shorten the step where the dynamics
stiffen. scone-py's plant steps a whole batch at one fixed step, so where a simulation stiffens beyond what that
step resolves (seen: a light swing foot whipped into the ground at several m/s, the Hunt-Crossley friction
damper of its contact spheres far stiffer than the foot's inertia allows at 0.5 ms) its explicit forces grow
without bound and MuJoCo reports the state numerically unstable. Such a parameter set is simulated again, on its
own, at 1/4 of the step, then 1/16; only a set that diverges at the finest step is an evaluation error (what
SCONE's ``max_errors`` counts). The re-simulation is deterministic, so a .par evaluated later gives the fitness the
optimiser saw.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

#: each re-simulation steps this many times finer than the one before
REFINEMENT = 4
#: re-simulations at most per parameter set (steps 1/4 and 1/16 of the scenario's)
MAX_REFINEMENTS = 2


@dataclass
class Refined:
    """What a batch gave after the re-simulations: per parameter set its fitness (NaN: failed), its error (None:
    none) and the simulation object that gave them (its ``plant.dt``: the step it ran at); ``notes`` says, per set
    that was simulated again (by index), why and what each re-simulation gave."""

    fitness: np.ndarray
    errors: list
    sims: list
    notes: dict = field(default_factory=dict)


def run_refining(make: Callable, values: list[dict]) -> Refined:
    """Simulate ``values`` with ``make(values, None)`` (a BatchSimulation at the scenario's integration step), then
    every set whose fitness is not finite again (``resimulate``)."""
    sim = make(values, None)
    sim.run()
    fitness = np.array(sim.fitness(), dtype=float)
    errors = list(sim.errors())
    sims = [sim] * len(values)
    notes: dict[int, str] = {}
    for i in np.flatnonzero(~np.isfinite(fitness)):
        fitness[i], errors[i], sims[i], _, notes[int(i)] = resimulate(make, values[i], float(sim.plant.dt),
                                                                      errors[i])
    return Refined(fitness, errors, sims, notes)


def resimulate(make: Callable, value: dict, step: float, error: str | None) -> tuple:
    """A set whose fitness was not finite at ``step`` [s] (``error``: why), simulated on its own with
    ``make([value], finer)`` at steps REFINEMENT, REFINEMENT**2 ... times finer until its fitness is finite or
    MAX_REFINEMENTS are spent. Returns (fitness, error or None, the simulation, its step [s], a note saying
    what was done)."""
    first = f"{error or 'the fitness is not a finite number'} with a {step * 1e3:g} ms integration step"
    note = first
    for k in range(1, MAX_REFINEMENTS + 1):
        finer = step / REFINEMENT ** k
        sim = make([value], finer)
        sim.run()
        f, e = float(sim.fitness()[0]), sim.errors()[0]
        outcome = f"fitness {f:.8g}" if np.isfinite(f) else (e or "the fitness is not a finite number")
        note += f"; simulated again with {finer * 1e3:g} ms: {outcome}"
        if np.isfinite(f):
            return f, None, sim, finer, note
    return f, f"{first}, and {outcome} with {finer * 1e3:g} ms", sim, finer, note
