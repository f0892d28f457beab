"""Fidelity of the plant against OpenSim 4.6, open loop: SCONE's optimised OpenSim 3 gait
(``Examples3/init/H0918GaitRS2Osim3.par`` on ``Gait2D - H0918 - OpenSim3.scone``, the model imported from
``H0918v3.osim``) is simulated on scone-py; its excitations, one value per 5 ms control step, are then replayed in
OpenSim 4.6 on the same .osim from the same initial state (coordinates, speeds, activations; muscles equilibrated by
each engine), integrated as SCONE integrates OpenSim models (SemiExplicitEuler2, accuracy 0.001). Printed: per
coordinate the largest difference within each time window, and when the first coordinate leaves a tolerance.

Usage: python benchmarks/fidelity_opensim.py [--duration 1.5] [--shared ../shared]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def scone_py_run(scenario: Path, par: Path, duration: float, overrides: list[str], dt: float | None = None,
                 explicit_friction: bool = False):
    from scone_py.scenario.init import par_point
    from scone_py.scenario.load import load_scenario
    from scone_py.simulation.batch import BatchSimulation

    ov = [f"CmaOptimizer.SimulationObjective.max_duration={duration}", *overrides]
    if explicit_friction:  # Simbody's friction force as it is
        ov.append("CmaOptimizer.SimulationObjective.ModelOpenSim3.friction_integration=explicit")
    sc = load_scenario(scenario, overrides=ov)
    values = par_point(sc.params, par)
    sim = BatchSimulation(scenario, [values], record=200.0, overrides=ov, integration_step=dt)  # a row per 5 ms
    sim.run()
    return sim, sim.recorder.arrays(0)


def opensim_run(osim_path: Path, ch: dict, muscles: list[str], dofs: list[str], step: float, duration: float):
    import opensim as osim

    osim.Logger.removeFileSink()
    osim.Logger.setLevelString("error")
    model = osim.Model(str(osim_path))
    ctrl = osim.PrescribedController()
    t = np.asarray(ch["time"])
    for name in muscles:
        m = model.getMuscles().get(name)
        ctrl.addActuator(m)
        f = osim.PiecewiseConstantFunction()  # y_i holds from x_i to x_i+1
        # the row at t_k records the excitation applied over the control step that ended at t_k
        for ti, u in zip(t[1:] - step, np.asarray(ch[f"{name}.excitation"])[1:]):
            f.addPoint(float(ti), float(u))
        ctrl.prescribeControlForActuator(name, f)
    model.addController(ctrl)
    state = model.initSystem()
    coords = model.getCoordinateSet()
    for d in dofs:
        coords.get(d).setValue(state, float(ch[d][0]), False)
        coords.get(d).setSpeedValue(state, float(ch[f"{d}_u"][0]))
    model.assemble(state)
    for name in muscles:
        model.getMuscles().get(name).setActivation(state, float(ch[f"{name}.activation"][0]))
    model.equilibrateMuscles(state)
    manager = osim.Manager(model)
    manager.setIntegratorMethod(osim.Manager.IntegratorMethod_SemiExplicitEuler2)
    manager.setIntegratorAccuracy(1e-3)
    manager.initialize(state)
    out = {d: [] for d in dofs}
    out.update({f"{m}.{k}": [] for m in muscles for k in ("force", "activation", "fiber_length")})
    times = np.arange(0.0, duration + 1e-9, step)
    wall = time.perf_counter()
    for tt in times:
        if tt > 0:
            state = manager.integrate(float(tt))
        for d in dofs:
            out[d].append(coords.get(d).getValue(state))
        model.realizeDynamics(state)
        for name in muscles:
            mu = model.getMuscles().get(name)
            out[f"{name}.force"].append(mu.getTendonForce(state))
            out[f"{name}.activation"].append(mu.getActivation(state))
            out[f"{name}.fiber_length"].append(mu.getFiberLength(state))
    wall = time.perf_counter() - wall
    return times, {k: np.array(v) for k, v in out.items()}, wall


def closed_loop_on_opensim(scenario: Path, par: Path, osim_path: Path, duration: float, overrides: list[str],
                           values: dict | None = None):
    """scone-py's controller driving OpenSim 4.6: every control step the controller reads scone-py's sensors computed
    at OpenSim's state (coordinates, speeds, activations, fibre lengths copied into the plant; the feet's ground
    reaction forces, which the leg loads come from, are OpenSim's own), and OpenSim integrates the step with the
    resulting excitations held. ``values``: the parameter values (default: the .par's best). Returns (time the
    gait lasted, final fitness)."""
    import opensim as osim

    from scone_py.scenario.init import par_point
    from scone_py.scenario.load import load_scenario
    from scone_py.simulation.batch import BatchSimulation

    ov = [f"CmaOptimizer.SimulationObjective.max_duration={duration}", *overrides]
    sc = load_scenario(scenario, overrides=ov)
    if values is None:
        values = par_point(sc.params, par)
    sim = BatchSimulation(scenario, [values], overrides=ov)
    pl = sim.plant
    muscles, dofs = list(pl.model.muscles), sim.dofs
    osim.Logger.removeFileSink()
    osim.Logger.setLevelString("error")
    model = osim.Model(str(osim_path))
    ctrl = osim.PrescribedController()
    for name in muscles:
        ctrl.addActuator(model.getMuscles().get(name))
        ctrl.prescribeControlForActuator(name, osim.Constant(0.0))
    model.addController(ctrl)
    state = model.initSystem()
    fns = [osim.Constant.safeDownCast(ctrl.upd_ControlFunctions().get(i)) for i in range(len(muscles))]
    coords = model.getCoordinateSet()
    for j, d in enumerate(dofs):
        coords.get(d).setValue(state, float(pl.qpos[0, sim.qpos_adr[j]]), False)
        coords.get(d).setSpeedValue(state, float(pl.qvel[0, sim.dof_adr[j]]))
    model.assemble(state)
    for i, name in enumerate(muscles):
        model.getMuscles().get(name).setActivation(state, float(pl.activation[0, i]))
    model.equilibrateMuscles(state)
    manager = osim.Manager(model)
    manager.setIntegratorMethod(osim.Manager.IntegratorMethod_SemiExplicitEuler2)
    manager.setIntegratorAccuracy(1e-3)
    manager.initialize(state)
    # the legs' ground reaction forces from OpenSim's contact forces: each foot's total on the leg's first sphere
    contact = {leg.side: model.getForceSet().get(f"{sim.model_block.values['leg_contact_force']}_{leg.side}")
               for leg in sim.legs}
    first_sphere = {leg.side: spheres[0] for leg, spheres in zip(sim.legs, sim._leg_spheres)}
    plant_update = pl.update_sensors
    current = {"state": state}

    def update_sensors(stepped_only=False):
        plant_update(stepped_only)
        model.realizeDynamics(current["state"])
        pl.contact_out[0, :, :7] = 0.0
        for side, force in contact.items():
            rv = force.getRecordValues(current["state"])
            i = first_sphere[side]
            pl.contact_out[0, i, 0:3] = [-rv.get(0), -rv.get(1), -rv.get(2)]  # the ground's force on the foot
            pl.contact_out[0, i, 6] = 1.0 if rv.get(1) != 0.0 else 0.0

    pl.update_sensors = update_sensors
    n = int(round(duration / sim.control_step))
    for _ in range(n):
        u = sim.control()[0]
        for fn, x in zip(fns, u):
            fn.setValue(float(x))
        state = manager.integrate(sim.time + sim.control_step)
        current["state"] = state
        qpos, qvel = pl.qpos.copy(), pl.qvel.copy()
        for j, d in enumerate(dofs):
            qpos[0, sim.qpos_adr[j]] = coords.get(d).getValue(state)
            qvel[0, sim.dof_adr[j]] = coords.get(d).getSpeedValue(state)
        act = np.array([[model.getMuscles().get(m).getActivation(state) for m in muscles]])
        pl.set_state(qpos, qvel, act, equilibrate=False)
        pl.fiber_length[0] = [model.getMuscles().get(m).getFiberLength(state) for m in muscles]
        pl.excitation[:] = u
        sim.time += sim.control_step
        sim._record()
        sim.update_measures()
        if not sim.running[0]:
            break
    return float(sim.end_time[0]), float(sim.fitness()[0])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=1.5, help="simulated time [s] (default 1.5; the gait falls "
                    "at 1.585 s on scone-py)")
    ap.add_argument("--shared", default=str(REPO.parent / "shared"), help="the shared reference folder")
    ap.add_argument("--dt", type=float, default=None, help="scone-py's integration step [s] (default: the "
                    "model's, 0.5 ms)")
    ap.add_argument("--explicit-friction", action="store_true", help="scone-py with Simbody's explicit friction "
                    "force instead of the plant's semi-implicit form")
    ap.add_argument("--closed-loop", action="store_true", help="also run scone-py's controller on OpenSim "
                    "(co-simulation, --duration long)")
    ap.add_argument("overrides", nargs="*", help="key.path=value overrides of the scenario (both runs)")
    args = ap.parse_args()
    ex = Path(args.shared) / "scone" / "scenarios" / "Examples3"
    scenario, par = ex / "Gait2D - H0918 - OpenSim3.scone", ex / "init" / "H0918GaitRS2Osim3.par"
    if not scenario.is_file():
        print(f"skipped: {scenario} not found")
        return
    if args.closed_loop:
        t = time.perf_counter()
        end, fitness = closed_loop_on_opensim(scenario, par, ex / "models" / "H0918v3.osim", args.duration,
                                              args.overrides)
        print(f"scone-py's controller on OpenSim 4.6: walked {end:.3f} s of {args.duration:g} s, fitness "
              f"{fitness:.3f} ({time.perf_counter() - t:.0f} s wall)")
        return
    sim, ch = scone_py_run(scenario, par, args.duration, args.overrides, args.dt, args.explicit_friction)
    print(f"scone-py closed loop: {sim.end_time[0]:.3f} s simulated at a {sim.plant.dt * 1000:g} ms step"
          + (" (fell)" if sim.end_time[0] < args.duration - 1e-9 else ""))
    dofs = [d for d in sim.dofs]
    muscles = list(sim.plant.model.muscles)
    times, ref, wall = opensim_run(ex / "models" / "H0918v3.osim", ch, muscles, dofs, sim.control_step,
                                   args.duration)
    ours = {d: np.interp(times, ch["time"], ch[d]) for d in dofs}
    print(f"open loop, {args.duration:g} s, excitations of scone-py's closed-loop run replayed in OpenSim 4.6 "
          f"({wall:.1f} s wall)")
    windows = [(a, min(a + 0.25, args.duration)) for a in np.arange(0.0, args.duration, 0.25)]
    print("largest |scone-py - OpenSim| per window (rad, or m for pelvis_tx / pelvis_ty):")
    print("coordinate      " + " ".join(f"{a:.2f}-{b:.2f}" for a, b in windows))
    for d in dofs:
        diff = np.abs(ours[d] - np.asarray(ref[d]))
        row = [diff[(times >= a) & (times <= b)].max() for a, b in windows]
        print(f"{d:15s} " + " ".join(f"{x:9.4f}" for x in row))
    print("muscles, first 0.1 s: largest |force difference| / Fmax, activation difference, fibre length "
          "difference [mm]:")
    early = times <= 0.1 + 1e-9
    fmax = {m: float(sim.plant.muscle_params[i, 0]) for i, m in enumerate(muscles)}
    for m in muscles:
        f_ours = np.interp(times, ch["time"], ch[f"{m}.force"])
        a_ours = np.interp(times, ch["time"], ch[f"{m}.activation"])
        l_ours = np.interp(times, ch["time"], ch[f"{m}.fiber_length"])
        print(f"  {m:13s} force {np.abs(f_ours - ref[m + '.force'])[early].max() / fmax[m]:.4f}  activation "
              f"{np.abs(a_ours - ref[m + '.activation'])[early].max():.4f}  fibre "
              f"{1000 * np.abs(l_ours - ref[m + '.fiber_length'])[early].max():.2f} (t = 0: "
              f"{1000 * (l_ours[0] - ref[m + '.fiber_length'][0]):+.2f})")
    tol = 0.05
    first = min(((times[np.argmax(np.abs(ours[d] - ref[d]) > tol)], d) for d in dofs
                 if (np.abs(ours[d] - ref[d]) > tol).any()), default=None)
    print(f"first difference above {tol} rad / m: " + (f"{first[1]} at t = {first[0]:.3f} s" if first else "none"))
    gl = [k for k in ch if k.endswith(".grf_norm_y")]
    print("scone-py leg loads [BW] at the window starts: " + "; ".join(
        f"{a:.2f} s: " + ", ".join(f"{k.split('.')[0]} {np.interp(a, ch['time'], ch[k]):.2f}" for k in gl)
        for a, _ in windows))


if __name__ == "__main__":
    main()
