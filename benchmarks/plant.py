"""Plant throughput: scone-py's full plant step against a bare mujoco.batch step, and against OpenSim 4.6.

Prints medians of REPEATS runs (machines are noisy: compare the ratios, measured in the same run):

* microseconds per batch step for batch sizes 1, 16, 64: the full plant step (muscles, contact, limits, sensors)
  next to a bare ``mujoco.batch`` step of the same MJCF with the same number of simulations and threads;
* simulated seconds per wall second per core: scone-py simulating one H0918v3 from a standing state under constant
  excitations, next to OpenSim 4.6 simulating SCONE's H0918v3.osim from the same state under the same excitations,
  integrated as SCONE integrates OpenSim models (SemiExplicitEuler2, accuracy 0.001). Needs `pip install
  opensim==4.6` and SCONE's files in ../shared (skipped otherwise).

Run: python benchmarks/plant.py [--threads N] [--repeats R]
"""
from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import mujoco
import mujoco.batch
import numpy as np

from scone_py.model.mjcf import load_mjcf
from scone_py.model.plant import Plant

REPO = Path(__file__).resolve().parents[1]
MODEL = REPO / "scenarios" / "models" / "H0918v3.xml"
OSIM = REPO.parent / "shared" / "scone" / "scenarios" / "Tutorials3" / "models" / "H0918v3.osim"
EXCITATION = 0.1
STANDING_TY = 0.94


def median_time(fn, steps: int, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn(steps)
        times.append((time.perf_counter() - t) / steps)
    return statistics.median(times)


def standing_plant(pm, nsim, threads):
    pl = Plant(pm, nsim=nsim, nthread=threads)
    q = np.zeros(pm.mj.nq)
    q[1] = STANDING_TY
    pl.set_state(qpos=np.tile(q, (nsim, 1)), activation=np.full((nsim, pl.n_muscles), EXCITATION))
    pl.excitation[:] = EXCITATION
    return pl


def bench_batch(pm, threads, repeats, steps=400):
    print(f"{'batch':>5} {'plant us/step':>14} {'bare us/step':>13} {'ratio':>6}")
    for nsim in (1, 16, 64):
        pl = standing_plant(pm, nsim, threads)
        pl.step(10)  # compile and warm up
        bare = mujoco.batch.Batch(pm.mj, nsim, threads, persistent=True)
        bare.bind("qpos")[:, 1] = STANDING_TY
        bare.step(nstep=10)

        def bare_steps(n):
            for _ in range(n):
                bare.step(nstep=1)

        t_plant = median_time(pl.step, steps, repeats)
        t_bare = median_time(bare_steps, steps, repeats)
        print(f"{nsim:>5} {t_plant * 1e6:>14.1f} {t_bare * 1e6:>13.1f} {t_plant / t_bare:>6.2f}")


def bench_opensim(pm, repeats, duration=0.5):
    try:
        import opensim as osim
    except ImportError:
        print("OpenSim comparison skipped: opensim is not installed (pip install opensim==4.6)")
        return
    if not OSIM.is_file():
        print(f"OpenSim comparison skipped: {OSIM} not found")
        return
    osim.Logger.setLevelString("error")
    pl = standing_plant(pm, 1, 1)
    pl.step(10)
    steps = int(round(duration / pl.dt))
    t_ours = median_time(pl.step, steps, repeats) * steps
    walls = []
    for _ in range(repeats):
        model = osim.Model(str(OSIM))
        ctrl = osim.PrescribedController()
        for i in range(model.getMuscles().getSize()):
            ctrl.addActuator(model.getMuscles().get(i))
            ctrl.prescribeControlForActuator(model.getMuscles().get(i).getName(), osim.Constant(EXCITATION))
        model.addController(ctrl)
        state = model.initSystem()
        model.getCoordinateSet().get("pelvis_ty").setValue(state, STANDING_TY)
        for i in range(model.getMuscles().getSize()):
            model.getMuscles().get(i).setActivation(state, EXCITATION)
        model.equilibrateMuscles(state)
        manager = osim.Manager(model)
        manager.setIntegratorMethod(osim.Manager.IntegratorMethod_SemiExplicitEuler2)
        manager.setIntegratorAccuracy(1e-3)
        manager.initialize(state)
        t = time.perf_counter()
        manager.integrate(duration)
        walls.append(time.perf_counter() - t)
    t_osim = statistics.median(walls)
    print(f"one simulation, {duration:g} s simulated: scone-py {duration / t_ours:.0f}x real time, "
          f"OpenSim 4.6 {duration / t_osim:.1f}x real time; ratio {t_osim / t_ours:.0f}x (per core)")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--threads", type=int, default=2, help="threads of the batched runs (default 2)")
    ap.add_argument("--repeats", type=int, default=5, help="repeats per measurement (median; default 5)")
    args = ap.parse_args()
    pm = load_mjcf(MODEL)
    print(f"model {MODEL.name}, integration step {pm.mj.opt.timestep * 1000:g} ms, {args.threads} thread(s), "
          f"median of {args.repeats}")
    bench_batch(pm, args.threads, args.repeats)
    bench_opensim(pm, args.repeats)


if __name__ == "__main__":
    main()
