"""One CMA-ES generation of the shipped RS2 gait scenario against bare batched stepping, in the same run.

Simulates lambda = 15 copies of scenarios/gait/H0918v3_RS2.scone (the controller's initial parameters) for up to
DURATION seconds on THREADS threads, then steps a bare mujoco.batch of the same model and size for the same number
of integration steps. Prints medians of REPEATS runs: simulated seconds per wall second (total and per core) and the
ratio to the bare stepping.

Run: python benchmarks/generation.py [--duration 5] [--threads 2] [--repeats 5]
"""
from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import mujoco.batch

from scone_py.scenario import load_scenario
from scone_py.simulation import BatchSimulation

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "gait" / "H0918v3_RS2.scone"
LAMBDA = 15


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=5.0)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    sc = load_scenario(SCENARIO)
    values = [{p.name: p.mean for p in sc.params}] * LAMBDA
    walls, simulated = [], []
    for _ in range(args.repeats):
        sim = BatchSimulation(SCENARIO, values, nthread=args.threads)
        t = time.perf_counter()
        sim.run(args.duration)
        walls.append(time.perf_counter() - t)
        simulated.append(sim.time)
    sim_time = statistics.median(simulated)
    steps = int(round(sim_time / sim.plant.dt))
    bare = mujoco.batch.Batch(sim.plant.model.mj, LAMBDA, args.threads, persistent=True)
    bare.bind("qpos")[:, 1] = 0.94
    bares = []
    for _ in range(args.repeats):
        t = time.perf_counter()
        for _ in range(steps):
            bare.step(nstep=1)
        bares.append(time.perf_counter() - t)
    w, b = statistics.median(walls), statistics.median(bares)
    rate = LAMBDA * sim_time / w
    print(f"{LAMBDA} simulations, {sim_time:.2f} s simulated each (median; they end early when they fall), "
          f"{args.threads} thread(s), median of {args.repeats}")
    print(f"  scone-py generation: {w:.3f} s wall, {rate:.0f} simulated s per wall s ({rate / args.threads:.0f} "
          f"per core)")
    print(f"  bare mujoco.batch, same steps: {b:.3f} s; ratio {w / b:.2f}")


if __name__ == "__main__":
    main()
