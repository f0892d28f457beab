"""What recording SCONE's channels costs: one closed-loop simulation with the .sto channels sampled at 100 Hz against
the same simulation without them, in the same run (issue 24's target: at most 25 % more).

By default the shipped RS2 gait walking its 20 s (scenarios/gait/H0918v3_RS2.scone, init/H0918v3_RS2.par). The two
variants alternate, REPEATS times each, after one warm-up run each; only BatchSimulation.run is timed (start-up
excluded). Prints the medians and their ratio.

Run: python benchmarks/recording.py [--scenario S --par P] [--duration 20] [--repeats 5]
"""
from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from scone_py.core.parfile import read_par
from scone_py.scenario.init import values_from_par
from scone_py.scenario.load import load_scenario
from scone_py.simulation.batch import BatchSimulation

ROOT = Path(__file__).resolve().parents[1]


def timed(scenario: Path, values: dict, duration: float, record: float | None) -> tuple[float, float]:
    """(seconds of BatchSimulation.run, simulated seconds) of one simulation."""
    sim = BatchSimulation(scenario, [values], record=record)
    t0 = time.perf_counter()
    sim.run(duration)
    return time.perf_counter() - t0, float(sim.end_time[0]) if sim.end_time[0] > 0 else float(sim.time)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", type=Path, default=ROOT / "scenarios/gait/H0918v3_RS2.scone")
    ap.add_argument("--par", type=Path, default=ROOT / "scenarios/gait/init/H0918v3_RS2.par")
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    sc = load_scenario(args.scenario)
    values = dict(zip(sc.params.names(), values_from_par(sc.params, read_par(args.par)).values))
    for record in (None, 100.0):  # warm-up: kernels loaded, caches filled
        timed(args.scenario, values, 0.2, record)
    bare, recorded = [], []
    simulated = 0.0
    for _ in range(args.repeats):
        t, simulated = timed(args.scenario, values, args.duration, None)
        bare.append(t)
        recorded.append(timed(args.scenario, values, args.duration, 100.0)[0])
    b, r = statistics.median(bare), statistics.median(recorded)
    print(f"{args.scenario.name}: {simulated:.2f} s simulated, medians of {args.repeats}")
    print(f"  without recording: {b:.3f} s ({simulated / b:.1f}x real time)")
    print(f"  with the .sto channels at 100 Hz: {r:.3f} s ({simulated / r:.1f}x real time)")
    print(f"  recording costs {100 * (r / b - 1):+.1f} % (target: at most +25 %)")


if __name__ == "__main__":
    main()
