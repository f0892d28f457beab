"""One CMA-ES generation against bare batched stepping of the same model, in the same run.

By default SCONE's "Tutorial 4a - Gait - Hyfydy.scone" (ModelHyfydy, imported from H0918v3.hfd) with its optimised
parameters (init/H0918GaitRS2Hfd4.par) from ../shared/scone; where that is absent, the shipped
scenarios/gait/H0918v3_RS2.scone with its initial parameters. Simulates lambda = 15 copies, perturbed as a CMA-ES
generation around the .par (its stds, fixed seed), for up to DURATION seconds on THREADS threads, then steps a bare
mujoco.batch of the same model and size for the same number of integration steps (and of the model the plant
steps, without the muscles' tendons where its kernel computes the muscle paths). Prints medians of REPEATS runs:
evaluations per second, simulated seconds per wall second (total and per core) and the ratio to the bare stepping.

Run: python benchmarks/generation.py [--scenario S --par P] [--duration 5] [--threads 2] [--repeats 5]
     [key.path=value ...]   (scenario overrides, e.g. CmaOptimizer.SimulationObjective.ModelMuJoCo.contact_model=mujoco)
"""
from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import mujoco.batch
import numpy as np

from scone_py.scenario.load import load_scenario
from scone_py.simulation.batch import BatchSimulation

ROOT = Path(__file__).resolve().parents[1]
TUTORIAL = ROOT.parent / "shared" / "scone" / "scenarios" / "Tutorials3"
SCENARIO = ROOT / "scenarios" / "gait" / "H0918v3_RS2.scone"
LAMBDA = 15


def population(scenario: Path, par: Path | None, n: int) -> list[dict]:
    """n parameter sets: the .par's best values (or the means) plus Gaussian noise with the parameter stds."""
    import numpy as np

    from scone_py.core.parfile import read_par
    from scone_py.scenario.init import values_from_par

    sc = load_scenario(scenario)
    base = np.array(values_from_par(sc.params, read_par(par)).values if par else [p.mean for p in sc.params])
    std = np.array([p.std for p in sc.params])
    lo, hi = np.array([p.min for p in sc.params]), np.array([p.max for p in sc.params])
    rng = np.random.default_rng(123)
    names = sc.params.names()
    return [dict(zip(names, np.clip(base + std * rng.standard_normal(base.size), lo, hi))) for _ in range(n)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", type=Path, default=None)
    ap.add_argument("--par", type=Path, default=None)
    ap.add_argument("--duration", type=float, default=5.0)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("overrides", nargs="*", help="scenario properties, key.path=value")
    args = ap.parse_args()
    scenario, par = args.scenario, args.par
    if scenario is None:
        tutorial = TUTORIAL / "Tutorial 4a - Gait - Hyfydy.scone"
        if tutorial.is_file():
            scenario, par = tutorial, TUTORIAL / "init" / "H0918GaitRS2Hfd4.par"
        else:
            scenario = SCENARIO
    print(f"scenario: {scenario.name}; parameters: {par.name if par else 'initial means'}; "
          f"overrides: {' '.join(args.overrides) or 'none'}")
    values = population(scenario, par, LAMBDA)
    walls, simulated = [], []
    for _ in range(args.repeats):
        sim = BatchSimulation(scenario, values, nthread=args.threads, overrides=args.overrides)
        t = time.perf_counter()
        sim.run(args.duration)
        walls.append(time.perf_counter() - t)
        simulated.append(float(np.minimum(sim.end_time, sim.time).sum()))  # still-running ones count to the cut
    total = statistics.median(simulated)  # simulated seconds over the whole population
    steps = int(round(sim.time / sim.plant.dt))  # the batch ran until its last member ended
    substeps = sim.substeps
    bare = mujoco.batch.Batch(sim.plant.model.mj, LAMBDA, args.threads, persistent=True)
    bare.bind("qpos")[:, 1] = 0.94
    # the same sim-steps as the generation: each simulation stops at the step where it ended
    last = np.round(np.minimum(sim.end_time, sim.time) / sim.plant.dt).astype(int)
    def reset():
        bare.bind("qpos")[:] = sim.plant.model.mj.qpos0
        bare.bind("qpos")[:, 1] = 0.94
        bare.bind("qvel")[:] = 0

    bares, bares_same, per_step, per_step_same = [], [], [], []
    for _ in range(args.repeats):
        reset()
        t = time.perf_counter()
        bare.step(nstep=steps)  # MuJoCo's best: one call, no Python between the steps
        bares.append(time.perf_counter() - t)
        reset()
        t = time.perf_counter()
        for k in range(0, steps, substeps):  # one call per control step, as the generation makes
            ids = None if (last > k).all() else np.flatnonzero(last > k)
            bare.step(ids=ids, nstep=min(substeps, steps - k))
        bares_same.append(time.perf_counter() - t)
        reset()
        t = time.perf_counter()
        for _k in range(steps):  # the baseline: one batch step per integration step
            bare.step(nstep=1)
        per_step.append(time.perf_counter() - t)
        reset()
        t = time.perf_counter()
        for k in range(steps):  # the same, stepping only the simulations still running at step k
            ids = None if (last > k).all() else np.flatnonzero(last > k)
            bare.step(ids=ids, nstep=1)
        per_step_same.append(time.perf_counter() - t)
    stepped = []  # the model the plant steps (without the muscles' tendons where its kernel computes the paths)
    if sim.plant.mj is not sim.plant.model.mj:
        lean = mujoco.batch.Batch(sim.plant.mj, LAMBDA, args.threads, persistent=True)
        for _ in range(args.repeats):
            lean.bind("qpos")[:] = sim.plant.mj.qpos0
            lean.bind("qpos")[:, 1] = 0.94
            lean.bind("qvel")[:] = 0
            t = time.perf_counter()
            for k in range(0, steps, substeps):
                ids = None if (last > k).all() else np.flatnonzero(last > k)
                lean.step(ids=ids, nstep=min(substeps, steps - k))
            stepped.append(time.perf_counter() - t)
    w, b, bs = statistics.median(walls), statistics.median(bares), statistics.median(bares_same)
    ps, pss = statistics.median(per_step), statistics.median(per_step_same)
    rate = total / w
    print(f"{LAMBDA} simulations, {total / LAMBDA:.2f} s simulated on average (they end early when they fall; the "
          f"batch ran {sim.time:.2f} s), {args.threads} thread(s), median of {args.repeats}")
    print(f"  scone-py generation: {w:.3f} s wall, {LAMBDA / w:.1f} evaluations per s, {rate:.0f} simulated s per "
          f"wall s ({rate / args.threads:.0f} per core)")
    print(f"  bare mujoco.batch, {LAMBDA} simulations for all {steps} steps: {b:.3f} s; ratio {w / b:.2f}")
    print(f"  bare mujoco.batch, each simulation for the steps it ran in the generation: {bs:.3f} s; "
          f"ratio {w / bs:.2f}")
    print(f"  bare mujoco.batch, one batch step per integration step, {LAMBDA} simulations for all {steps} steps: "
          f"{ps:.3f} s; ratio {w / ps:.2f}")
    print(f"  bare mujoco.batch, one batch step per integration step, each simulation for the steps it ran: "
          f"{pss:.3f} s; ratio {w / pss:.2f}")
    if stepped:
        st = statistics.median(stepped)
        print(f"  bare mujoco.batch of the model the plant steps (no muscle tendons), each simulation for the steps "
              f"it ran: {st:.3f} s; ratio {w / st:.2f}")


if __name__ == "__main__":
    main()
