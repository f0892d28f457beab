"""The 3D model against the planar one, in the same run (issue 32): plant step and closed-loop evaluation.

* microseconds per plant step (muscles, contact, limits, the joint motor) at batch 1 and 16 for SCONE's 3D H1922v2n
  (imported from ../shared; 19 coordinates, 22 muscles, 7 contact spheres) next to scone-py's planar H0918v3
  (9 coordinates, 18 muscles, 4 spheres), both standing under constant excitations;
* one closed-loop evaluation (controller, measures, no recording) of SCONE's 3D gait
  (``Examples3/Gait3D - H1922 - Hyfydy.scone``, its own ``.par``, until it falls) and of the shipped planar RS2 gait
  for the same simulated time: simulated seconds per wall second, start-up excluded.

No OpenSim 3D model is shared here, so the OpenSim reference of benchmarks/plant.py has no 3D counterpart yet.
Run: python benchmarks/gait_3d.py [--threads N] [--repeats R]
"""
from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from scone_py.model.hfd import hfd_to_mjcf
from scone_py.model.mjcf import load_mjcf
from scone_py.plant.plant import Plant

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared" / "scone" / "scenarios"
MODEL_3D = SHARED / "Examples3" / "models" / "H1922v2n.hfd"
SCENARIO_3D = SHARED / "Examples3" / "Gait3D - H1922 - Hyfydy.scone"
PAR_3D = SHARED / "Examples3" / "init" / "H1922GaitRS2Hfd4.par"
MODEL_2D = REPO / "scenarios" / "models" / "H0918v3.xml"
SCENARIO_2D = REPO / "scenarios" / "gait" / "H0918v3_RS2.scone"
PAR_2D = REPO / "scenarios" / "gait" / "init" / "H0918v3_RS2.par"


def plant_step_us(pm, nsim: int, threads: int, repeats: int, steps: int = 400) -> float:
    pl = Plant(pm, nsim=nsim, nthread=threads)
    q = np.zeros(pm.mj.nq)
    q[1] = 0.95
    pl.set_state(qpos=np.tile(q, (nsim, 1)), activation=np.full((nsim, pl.n_muscles), 0.1))
    pl.excitation[:] = 0.1
    pl.step(10)
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        pl.step(steps)
        times.append((time.perf_counter() - t) / steps)
    return statistics.median(times) * 1e6


def closed_loop(scenario: Path, par: Path, duration: float | None, repeats: int) -> tuple[float, float]:
    """(simulated s, simulated s per wall s) of an evaluation without recording, the median of ``repeats``."""
    from scone_py import api

    overrides = [f"CmaOptimizer.SimulationObjective.max_duration={duration}"] if duration else None
    api.evaluate(scenario, par, overrides=overrides, record=False)  # compile and warm up
    runs = [api.evaluate(scenario, par, overrides=overrides, record=False) for _ in range(repeats)]
    sim_time = runs[0].sim_time
    return sim_time, sim_time / statistics.median(r.simulation_time for r in runs)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--threads", type=int, default=1, help="threads of the batched plant runs (default 1)")
    ap.add_argument("--repeats", type=int, default=5, help="repeats per measurement (median; default 5)")
    args = ap.parse_args()
    if not MODEL_3D.is_file():
        raise SystemExit(f"SCONE's 3D model is not at {MODEL_3D}")
    pm3 = load_mjcf(MODEL_3D, xml=hfd_to_mjcf(MODEL_3D, omnidirectional_root=True))
    pm2 = load_mjcf(MODEL_2D)
    print(f"plant step, {args.threads} thread(s), median of {args.repeats}")
    print(f"{'batch':>5} {'3D H1922 us/step':>17} {'planar H0918 us/step':>21} {'ratio':>6}")
    for nsim in (1, 16):
        t3 = plant_step_us(pm3, nsim, args.threads, args.repeats)
        t2 = plant_step_us(pm2, nsim, args.threads, args.repeats)
        print(f"{nsim:>5} {t3:>17.1f} {t2:>21.1f} {t3 / t2:>6.2f}")
    sim3, rate3 = closed_loop(SCENARIO_3D, PAR_3D, None, args.repeats)
    sim2, rate2 = closed_loop(SCENARIO_2D, PAR_2D, round(sim3, 3), args.repeats)
    print(f"closed loop, no recording: 3D gait {sim3:.3f} s simulated at {rate3:.1f}x real time; planar RS2 gait "
          f"{sim2:.3f} s at {rate2:.1f}x real time; ratio {rate2 / rate3:.2f}")


if __name__ == "__main__":
    main()
