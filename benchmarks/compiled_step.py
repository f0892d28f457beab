"""The closed loop with the compiled control step against its Python reference, in one run.

Simulates the scenario's .par (and BATCH - 1 copies with 1 % parameter noise) for DURATION s, alternating the
compiled step's fast path (one ``Batch.step`` and one bound kernel call per control step), its per-step path
(``use_fast_path = False``: the plant's step, its sensor update and the compiled step as separate calls) and the
Python reference (``compiled_step=False``) REPEATS times (each path's kernels loaded before anything is timed),
with or without SCONE's channels recorded at 100 Hz. Prints the median run times (the batch's build excluded), the
ratios, simulated seconds per wall second, and checks that all give the same fitness. They give the same numbers
to the last bit (tests/simulation/test_compiled_step.py).

Run: python benchmarks/compiled_step.py [--scenario S --par P] [--batch 1] [--duration 20] [--repeats 3] [--record]
     [key.path=value ...]   (scenario overrides)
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


#: the paths compared: (label, compiled_step, use_fast_path)
PATHS = (("fast path", True, True), ("compiled step", True, False), ("Python step", False, False))


def _run(scenario, values, overrides, path, record: bool) -> tuple[float, np.ndarray, str | None]:
    _, compiled, fast = path
    b = BatchSimulation(scenario, values, overrides=overrides, compiled_step=compiled, record=100 if record else None)
    b.use_fast_path = fast
    b.prepare()
    t = time.perf_counter()
    b.run()
    elapsed = time.perf_counter() - t
    if fast and not b.ran_fast_path:
        raise SystemExit(f"the scenario's control steps do not take the fast path: {b._compiled.fast_reason()}")
    return elapsed, b.fitness(), b.compiled_step_reason


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", type=Path, default=ROOT / "scenarios" / "gait" / "H0918v3_RS2.scone")
    ap.add_argument("--par", type=Path, default=ROOT / "scenarios" / "gait" / "init" / "H0918v3_RS2.par")
    ap.add_argument("--batch", type=int, default=1)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--record", action="store_true", help="record SCONE's channels at 100 Hz (what evaluate does)")
    ap.add_argument("overrides", nargs="*", help="scenario properties, key.path=value")
    args = ap.parse_args()
    overrides = list(args.overrides) + [f"CmaOptimizer.SimulationObjective.max_duration={args.duration}"]
    sc = load_scenario(args.scenario, overrides=overrides)
    nominal = dict(zip(sc.params.names(), values_from_par(sc.params, read_par(args.par)).values))
    values = [nominal] + (noise_trials(sc, nominal, args.batch - 1, noise=0.01) if args.batch > 1 else [])
    short = list(args.overrides) + [f"CmaOptimizer.SimulationObjective.max_duration={min(args.duration, 0.2)}"]
    for path in PATHS:
        _run(args.scenario, values, short, path, args.record)
    times = {p[0]: [] for p in PATHS}
    fitness = {}
    for _ in range(args.repeats):
        for path in PATHS:
            elapsed, f, reason = _run(args.scenario, values, overrides, path, args.record)
            if path[1] and reason is not None:
                raise SystemExit(f"the scenario's control steps do not run compiled: {reason}")
            times[path[0]].append(elapsed)
            fitness[path[0]] = f
    same = all(np.array_equal(fitness[p[0]], fitness["Python step"], equal_nan=True) for p in PATHS)
    sim_seconds = args.duration * args.batch
    print(f"{args.scenario.name}, {args.batch} simulation(s) of {args.duration:g} s, "
          f"{'with' if args.record else 'without'} recording, medians of {args.repeats}")
    medians = {label: statistics.median(t) for label, t in times.items()}
    for label, m in medians.items():
        print(f"  {label:14s} {m:7.3f} s  ({', '.join(f'{t:.3f}' for t in times[label])}); "
              f"{sim_seconds / m:6.1f} simulated s per wall s")
    print(f"  ratio Python / fast path: {medians['Python step'] / medians['fast path']:.2f}; compiled step / fast "
          f"path: {medians['compiled step'] / medians['fast path']:.2f}; same fitness: {same}")


if __name__ == "__main__":
    main()
