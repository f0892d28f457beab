"""The closed loop with the compiled control step against its Python reference, in one run.

Simulates the scenario's .par (and BATCH - 1 copies with 1 % parameter noise) for DURATION s, alternating
``BatchSimulation(compiled_step=True)`` and ``compiled_step=False`` REPEATS times (each path's kernels loaded before
anything is timed), with or without SCONE's channels recorded at 100 Hz. Prints the median run times (the batch's
build excluded), the ratio, simulated seconds per wall second, and checks that both give the same fitness. Both
paths give the same numbers to the last bit (tests/simulation/test_compiled_step.py).

Run: python benchmarks/compiled_step.py [--scenario S --par P] [--batch 1] [--duration 20] [--repeats 3] [--record]
"""
from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from scone_py.core.parfile import read_par
from scone_py.scenario.init import values_from_par
from scone_py.scenario.load import load_scenario
from scone_py.simulation.batch import BatchSimulation, noise_trials

ROOT = Path(__file__).resolve().parents[1]


def _run(scenario, values, overrides, compiled: bool, record: bool) -> tuple[float, np.ndarray, str | None]:
    b = BatchSimulation(scenario, values, overrides=overrides, compiled_step=compiled, record=100 if record else None)
    t = time.perf_counter()
    b.run()
    elapsed = time.perf_counter() - t
    return elapsed, b.fitness(), b.compiled_step_reason


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", type=Path, default=ROOT / "scenarios" / "gait" / "H0918v3_RS2.scone")
    ap.add_argument("--par", type=Path, default=ROOT / "scenarios" / "gait" / "init" / "H0918v3_RS2.par")
    ap.add_argument("--batch", type=int, default=1)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--record", action="store_true", help="record SCONE's channels at 100 Hz (what evaluate does)")
    args = ap.parse_args()
    overrides = [f"CmaOptimizer.SimulationObjective.max_duration={args.duration}"]
    sc = load_scenario(args.scenario, overrides=overrides)
    nominal = dict(zip(sc.params.names(), values_from_par(sc.params, read_par(args.par)).values))
    values = [nominal] + (noise_trials(sc, nominal, args.batch - 1, noise=0.01) if args.batch > 1 else [])
    short = [f"CmaOptimizer.SimulationObjective.max_duration={min(args.duration, 0.2)}"]
    for compiled in (True, False):
        _run(args.scenario, values, short, compiled, args.record)
    times = {True: [], False: []}
    fitness = {}
    for _ in range(args.repeats):
        for compiled in (True, False):
            elapsed, f, reason = _run(args.scenario, values, overrides, compiled, args.record)
            if compiled and reason is not None:
                raise SystemExit(f"the scenario's control steps do not run compiled: {reason}")
            times[compiled].append(elapsed)
            fitness[compiled] = f
    same = np.array_equal(fitness[True], fitness[False], equal_nan=True)
    sim_seconds = args.duration * args.batch
    print(f"{args.scenario.name}, {args.batch} simulation(s) of {args.duration:g} s, "
          f"{'with' if args.record else 'without'} recording, medians of {args.repeats}")
    for compiled, label in ((True, "compiled step"), (False, "Python step")):
        m = statistics.median(times[compiled])
        print(f"  {label:14s} {m:7.3f} s  ({', '.join(f'{t:.3f}' for t in times[compiled])}); "
              f"{sim_seconds / m:6.1f} simulated s per wall s")
    print(f"  ratio Python / compiled: {statistics.median(times[False]) / statistics.median(times[True]):.2f}; "
          f"same fitness: {same}")


if __name__ == "__main__":
    main()
