"""The closed loop's per-control-step Python: the fused kernels against their step-by-step references, in one run.

Runs the scenario's .par for a second, then times, on that same simulation state and alternating REPEATS times,
``BatchSimulation.control()`` with the controller's fused kernels and with ``fused_control = False``, and
``update_measures()`` with the penalty bank and with every measure sampling its own penalties (a second simulation
built with ``bank = False``: the bank is made when the measures are built). Prints medians and the ratios. Both
paths give the same numbers to the last bit (tests/simulation/test_fused_control.py, tests/measures/test_bank.py).

Run: python benchmarks/control_step.py [--scenario S --par P] [--batch 1] [--repeats 5] [--calls 2000]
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


def _timed(f, calls: int) -> float:
    t = time.perf_counter()
    for _ in range(calls):
        f()
    return (time.perf_counter() - t) / calls * 1e6


def _measures_call(b: BatchSimulation):
    """update_measures() at the current frame, the running simulations kept as they were (nothing terminates)."""
    running = b.running.copy()

    def call() -> None:
        b.update_measures()
        b.running[:] = running
    return call


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", type=Path, default=ROOT / "scenarios" / "gait" / "H0918v3_RS2.scone")
    ap.add_argument("--par", type=Path, default=ROOT / "scenarios" / "gait" / "init" / "H0918v3_RS2.par")
    ap.add_argument("--batch", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--calls", type=int, default=2000)
    args = ap.parse_args()
    sc = load_scenario(args.scenario)
    values = [dict(zip(sc.params.names(), values_from_par(sc.params, read_par(args.par)).values))] * args.batch
    banked, own = (BatchSimulation(args.scenario, values, bank=bank) for bank in (True, False))
    for b in (banked, own):
        b.run(1.0)
    for fused in (True, False):  # each path's kernels loaded before anything is timed
        banked.fused_control = fused
        banked.control()
    control = {True: [], False: []}
    measures = {True: [], False: []}
    for _ in range(args.repeats):
        for fused in (True, False):
            banked.fused_control = fused
            control[fused].append(_timed(banked.control, args.calls))
        for b, key in ((banked, True), (own, False)):
            measures[key].append(_timed(_measures_call(b), args.calls))
    med = {k: statistics.median(v) for k, v in control.items()}
    mm = {k: statistics.median(v) for k, v in measures.items()}
    print(f"{args.scenario.name}, batch {args.batch}, medians of {args.repeats} x {args.calls} calls")
    print(f"  control(): fused {med[True]:.1f} us, step by step {med[False]:.1f} us; "
          f"ratio {med[False] / med[True]:.2f}")
    print(f"  update_measures(): penalty bank {mm[True]:.1f} us, per measure {mm[False]:.1f} us; "
          f"ratio {mm[False] / mm[True]:.2f}")


if __name__ == "__main__":
    main()
