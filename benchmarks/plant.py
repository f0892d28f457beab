"""Plant throughput: scone-py's full plant step against a bare mujoco.batch step, and against OpenSim 4.6.

Prints medians of REPEATS runs (machines are noisy: compare the ratios, measured in the same run):

* microseconds per batch step for batch sizes 1, 16, 64: the full plant step (muscles, contact, limits, sensors)
  next to a bare ``mujoco.batch`` step of the same MJCF with the same number of simulations and threads;
* the plant step with MuJoCo's own contact (``contact_model = mujoco``) against the default Hunt-Crossley one;
* the controller's and the measures' cost per integration step at batch 16 (the shipped RS2 gait), next to the
  plant step;
* simulated seconds per wall second per core, one simulation of H0918v3 on scone-py next to OpenSim 4.6 simulating
  SCONE's H0918v3.osim from the same state under the same excitations, integrated as SCONE integrates OpenSim models
  (SemiExplicitEuler2, accuracy 0.001, advanced one control step at a time): (a) walking, the first second of the
  shipped RS2 gait (its excitations, one per 5 ms control step, recorded on scone-py and replayed open loop on both
  engines; the largest joint-angle difference between the two shows they simulated the same stride); (b) standing
  under constant excitations. Needs `pip install opensim==4.6` and SCONE's files in ../shared (skipped otherwise).

Run: python benchmarks/plant.py [--threads N] [--repeats R] [--contact mujoco] [--damping explicit] [--step DT]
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
from scone_py.plant.plant import Plant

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
    """The plant step next to two bare steps: the loaded MJCF (with its muscle tendons and actuators, no forces),
    and the model the plant steps (Plant.mj: without them where the kernel computes the muscle paths)."""
    print(f"{'batch':>5} {'plant us/step':>14} {'bare MJCF':>10} {'ratio':>6} {'bare stepped model':>19} "
          f"{'ratio':>6}")
    for nsim in (1, 16, 64):
        pl = standing_plant(pm, nsim, threads)
        pl.step(10)  # compile and warm up
        bares = []
        for mj in (pm.mj, pl.mj):
            bare = mujoco.batch.Batch(mj, nsim, threads, persistent=True)
            bare.bind("qpos")[:, 1] = STANDING_TY
            bare.step(nstep=10)
            bares.append(bare)

        def bare_steps(n, k, bares=bares):  # MuJoCo's best: all steps in one call, no Python between them
            bares[k].step(nstep=n)

        t_plant = median_time(pl.step, steps, repeats)
        t_mjcf = median_time(lambda n: bare_steps(n, 0), steps, repeats)
        t_stepped = median_time(lambda n: bare_steps(n, 1), steps, repeats)
        print(f"{nsim:>5} {t_plant * 1e6:>14.1f} {t_mjcf * 1e6:>10.1f} {t_plant / t_mjcf:>6.2f} "
              f"{t_stepped * 1e6:>19.1f} {t_plant / t_stepped:>6.2f}")


def bench_contact_models(threads, repeats, nsim=16, steps=400):
    """The plant step at batch 16 with MuJoCo's own contact (contact_model = mujoco) against the default
    Hunt-Crossley contact, both from the same standing state (the model sinks onto its feet)."""
    times = {}
    for contact in ("hunt_crossley", "mujoco"):
        pl = standing_plant(load_mjcf(MODEL, contact_model=contact), nsim, threads)
        pl.step(10)
        times[contact] = median_time(pl.step, steps, repeats)
    print(f"batch {nsim}, plant step with MuJoCo's contact {times['mujoco'] * 1e6:.1f} us, with Hunt-Crossley "
          f"{times['hunt_crossley'] * 1e6:.1f} us: ratio {times['mujoco'] / times['hunt_crossley']:.2f}")


def bench_control_and_measures(threads, repeats, nsim=16, control_steps=100):
    """Controller and measure update costs of the shipped gait at batch 16, per integration step (they run once per
    control step), next to the plant step of the same batch."""
    from scone_py.scenario.init import par_point
    from scone_py.scenario.load import load_scenario
    from scone_py.simulation.batch import BatchSimulation

    scenario = REPO / "scenarios" / "gait" / "H0918v3_RS2.scone"
    par = REPO / "scenarios" / "gait" / "init" / "H0918v3_RS2.par"
    sc = load_scenario(scenario)
    point = par_point(sc.params, par)
    ctrl, meas, plant = [], [], []
    for _ in range(repeats):
        sim = BatchSimulation(scenario, [point] * nsim, nthread=threads)
        sim.run(0.05)  # warm up (compilation)
        tc = tm = tp = 0.0
        for _ in range(control_steps):
            t0 = time.perf_counter()
            u = sim.control()
            t1 = time.perf_counter()
            sim.plant.excitation[:] = u
            sim.plant.step(sim.substeps, active=sim.running)
            sim.time += sim.control_step
            sim._record()
            t2 = time.perf_counter()
            sim.update_measures()
            t3 = time.perf_counter()
            tc, tp, tm = tc + t1 - t0, tp + t2 - t1, tm + t3 - t2
        n = control_steps * sim.substeps
        ctrl.append(tc / n)
        meas.append(tm / n)
        plant.append(tp / n)
    c, m, p = (statistics.median(x) * 1e6 for x in (ctrl, meas, plant))
    print(f"batch {nsim}, per integration step (the controller and measures run once per control step of "
          f"{sim.substeps} integration steps): plant step with sensor frame {p:.1f} us, controller {c:.1f} us "
          f"({c / p:.2f} of the plant step), measures {m:.1f} us ({m / p:.2f})")


def _opensim():
    """The opensim module, quiet, or None (with the reason printed)."""
    try:
        import opensim as osim
    except ImportError:
        print("OpenSim comparison skipped: opensim is not installed (pip install opensim==4.6)")
        return None
    if not OSIM.is_file():
        print(f"OpenSim comparison skipped: {OSIM} not found")
        return None
    osim.Logger.removeFileSink()  # OpenSim enters the model's folder while loading: no opensim.log there
    osim.Logger.setLevelString("error")
    return osim


def bench_opensim_gait(repeats, duration=1.0):
    """One simulation walking: the shipped RS2 gait's excitations replayed open loop on scone-py's plant and on
    OpenSim 4.6 (SCONE's H0918v3.osim), from the same initial state, each advanced one 5 ms control step at a time
    as SCONE advances its models."""
    osim = _opensim()
    if osim is None:
        return
    from scone_py.plant.callback import installed
    from scone_py.scenario.init import par_point
    from scone_py.scenario.load import load_scenario
    from scone_py.simulation.batch import BatchSimulation

    scenario = REPO / "scenarios" / "gait" / "H0918v3_RS2.scone"
    par = REPO / "scenarios" / "gait" / "init" / "H0918v3_RS2.par"
    sc = load_scenario(scenario)
    point = par_point(sc.params, par)
    sim = BatchSimulation(scenario, [point])  # closed loop: the controller's excitations, recorded
    q0, v0, a0 = sim.plant.qpos[0].copy(), sim.plant.qvel[0].copy(), sim.plant.activation[0].copy()
    excitations, ours = [], [q0]
    with installed():
        for _ in range(int(round(duration / sim.control_step))):
            u = sim.control()
            excitations.append(u[0].copy())
            sim.plant.excitation[:] = u
            sim.plant.step(sim.substeps)
            sim.time += sim.control_step
            sim._record()
            sim.update_measures()
            ours.append(sim.plant.qpos[0].copy())
    walls = []
    for _ in range(repeats):  # the open-loop replay on scone-py (it reproduces the closed-loop run exactly)
        replay = BatchSimulation(scenario, [point])
        with installed():
            t = time.perf_counter()
            for u in excitations:
                replay.plant.excitation[0] = u
                replay.plant.step(replay.substeps)
            walls.append(time.perf_counter() - t)
        if not np.array_equal(replay.plant.qpos[0], ours[-1]):
            print("warning: the open-loop replay on scone-py differs from its closed-loop run")
    t_ours = statistics.median(walls)

    muscles, dofs, step = list(sim.plant.model.muscles), sim.dofs, sim.control_step
    walls, theirs = [], []
    for r in range(repeats):
        model = osim.Model(str(OSIM))
        ctrl = osim.PrescribedController()
        for j, name in enumerate(muscles):
            ctrl.addActuator(model.getMuscles().get(name))
            f = osim.PiecewiseConstantFunction()  # the value at k * step holds over control step k
            for k, u in enumerate(excitations):
                f.addPoint(k * step, float(u[j]))
            ctrl.prescribeControlForActuator(name, f)
        model.addController(ctrl)
        state = model.initSystem()
        coords = model.getCoordinateSet()
        for i, d in enumerate(dofs):
            coords.get(d).setValue(state, float(q0[sim.qpos_adr[i]]), False)
            coords.get(d).setSpeedValue(state, float(v0[sim.dof_adr[i]]))
        model.assemble(state)
        for j, name in enumerate(muscles):
            model.getMuscles().get(name).setActivation(state, float(a0[j]))
        model.equilibrateMuscles(state)
        manager = osim.Manager(model)
        manager.setIntegratorMethod(osim.Manager.IntegratorMethod_SemiExplicitEuler2)
        manager.setIntegratorAccuracy(1e-3)
        manager.initialize(state)
        wall = 0.0
        for k in range(1, len(excitations) + 1):
            w = time.perf_counter()
            state = manager.integrate(k * step)
            wall += time.perf_counter() - w
            if r == 0:
                theirs.append([coords.get(d).getValue(state) for d in dofs])
        walls.append(wall)
    t_osim = statistics.median(walls)
    ours_q = np.array(ours[1:])[:, sim.qpos_adr]
    theirs = np.array(theirs)
    angles = [i for i, d in enumerate(dofs) if sim.rotational[i]]
    worst = np.degrees(np.abs(ours_q[:, angles] - theirs[:, angles]).max())
    print(f"one simulation walking, {duration:g} s of the RS2 gait's excitations: scone-py {duration / t_ours:.0f}x "
          f"real time, OpenSim 4.6 {duration / t_osim:.2f}x real time; ratio {t_osim / t_ours:.0f}x (per core); "
          f"pelvis forward {ours_q[-1, 0] - q0[0]:.2f} m on scone-py, {theirs[-1, 0] - q0[0]:.2f} m on OpenSim, "
          f"joint angles within {worst:.0f} deg of each other")


def bench_opensim(pm, repeats, duration=0.5):
    osim = _opensim()
    if osim is None:
        return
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
    print(f"one simulation standing, {duration:g} s under constant excitations: scone-py {duration / t_ours:.0f}x "
          f"real time, OpenSim 4.6 {duration / t_osim:.1f}x real time; ratio {t_osim / t_ours:.0f}x (per core)")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--threads", type=int, default=2, help="threads of the batched runs (default 2)")
    ap.add_argument("--repeats", type=int, default=5, help="repeats per measurement (median; default 5)")
    ap.add_argument("--contact", choices=("hunt_crossley", "mujoco"), default="hunt_crossley",
                    help="foot contact of the plant measured (default: hunt_crossley, the plant's default)")
    ap.add_argument("--damping", choices=("explicit", "semi_implicit"), default="semi_implicit",
                    help="the Hunt-Crossley dissipation's integration (contact_damping; default semi_implicit)")
    ap.add_argument("--step", type=float, default=None, help="integration step [s] (default: the model's, 0.5 ms)")
    args = ap.parse_args()
    pm = load_mjcf(MODEL, contact_model=args.contact)
    pm.contact_damping = args.damping
    if args.step:
        pm.mj.opt.timestep = args.step
    print(f"contact: {args.contact}, damping: {args.damping}")
    print(f"model {MODEL.name}, integration step {pm.mj.opt.timestep * 1000:g} ms, {args.threads} thread(s), "
          f"median of {args.repeats}")
    bench_batch(pm, args.threads, args.repeats)
    bench_contact_models(args.threads, args.repeats)
    bench_control_and_measures(args.threads, args.repeats)
    bench_opensim_gait(args.repeats)
    bench_opensim(pm, args.repeats)


if __name__ == "__main__":
    main()
