"""Memory of a long optimisation: the process's resident memory over the generations of one CMA-ES run.

A run's memory should level off after its first generations (numba's kernels, the model, the first batches): every
generation's simulations are freed when the next starts. Printed: the resident set size after generation 2 (the
baseline of the same run) and after the last, and the growth per generation. Before 2026-12-25 a simulation sat in
a reference cycle until Python's cyclic collector ran, and a resumed seed-002 run grew by 20-50 MB a generation.

    python benchmarks/memory.py [--scenario S] [--generations N] [--duration T] [overrides ...]
"""
from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

from scone_py.optim.run import optimize

ROOT = Path(__file__).resolve().parents[1]


def resident_mb() -> float:
    """This process's resident set size [MB] (Linux: /proc/self/statm)."""
    with open(f"/proc/{os.getpid()}/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", type=Path, default=ROOT / "scenarios" / "gait" / "H0918v3_RS2.scone")
    ap.add_argument("--generations", type=int, default=30)
    ap.add_argument("--duration", type=float, default=2.0, help="simulated seconds of each evaluation")
    ap.add_argument("overrides", nargs="*", help="scenario properties, key.path=value")
    args = ap.parse_args()
    rss: list[float] = []
    overrides = list(args.overrides) + [f"CmaOptimizer.max_generations={args.generations}",
                                        f"CmaOptimizer.SimulationObjective.max_duration={args.duration}"]
    with tempfile.TemporaryDirectory() as out:
        optimize(args.scenario, overrides=overrides, output_root=out, log=lambda m: None,
                 on_generation=lambda info: rss.append(resident_mb()))
    if len(rss) < 3:
        raise SystemExit("too few generations to measure (give --generations 3 or more)")
    base, last = rss[1], rss[-1]
    print(f"{args.scenario.name}, {len(rss)} generations of {args.duration:g} s evaluations")
    print(f"  resident memory after generation 2: {base:.0f} MB; after generation {len(rss)}: {last:.0f} MB "
          f"(ratio {last / base:.3f}); growth {(last - base) / (len(rss) - 2):.2f} MB per generation")


if __name__ == "__main__":
    main()
