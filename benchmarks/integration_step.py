"""Integration-step study: the RS2 gait (SCONE's optimised Tutorial 4a parameters, when ../shared is present,
else the controller's initial guess) simulated for 0.5 s at several integration steps, each compared with a step
four times smaller: the largest joint-angle and pelvis-height differences over the first 0.1, 0.25 and 0.5 s.

Run: python benchmarks/integration_step.py [--contact mujoco] [--damping explicit] [--steps DT DT ...]
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from scone_py.core.parfile import read_par
from scone_py.scenario.load import load_scenario
from scone_py.simulation.batch import BatchSimulation

REPO = Path(__file__).resolve().parents[1]
SCENARIO = REPO / "scenarios" / "gait" / "H0918v3_RS2.scone"
PAR = REPO.parent / "shared" / "scone" / "scenarios" / "Tutorials3" / "init" / "H0918GaitRS2Hfd4.par"
STEPS = (0.0000625, 0.000125, 0.00025, 0.0005, 0.001)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--contact", choices=("hunt_crossley", "mujoco"), default="hunt_crossley")
    ap.add_argument("--damping", choices=("explicit", "semi_implicit"), default="semi_implicit",
                    help="the Hunt-Crossley dissipation's integration (contact_damping)")
    ap.add_argument("--steps", type=float, nargs="+", default=None,
                    help="steps compared with a step four times smaller (default 0.25, 0.5 and 1 ms)")
    args = ap.parse_args()
    compared = args.steps or list(STEPS[2:])
    steps = sorted(set(compared) | {dt / 4 for dt in compared})
    model = "CmaOptimizer.SimulationObjective.ModelMuJoCo."
    overrides = [f"{model}contact_model={args.contact}", f"{model}contact_damping={args.damping}"]
    print(f"contact: {args.contact}, damping: {args.damping}")
    if PAR.is_file():
        values = {e.name: e.best for e in read_par(PAR)}
        print(f"parameters: {PAR.name}")
    else:
        values = {p.name: p.mean for p in load_scenario(SCENARIO).params}
        print("parameters: the controller's initial guess")
    runs = {}
    for dt in steps:
        sim = BatchSimulation(SCENARIO, [values], nthread=1, integration_step=dt, overrides=overrides)
        sim.run(0.5)
        runs[dt] = np.array(sim.trajectory.qpos)[:, 0, :]
    for dt in compared:
        q, ref = runs[dt], runs[dt / 4]
        for T in (0.1, 0.25, 0.5):
            n = int(round(T / 0.005)) + 1
            angle = np.degrees(np.abs(q[:n, 2:] - ref[:n, 2:]).max())
            height = 1000 * np.abs(q[:n, 1] - ref[:n, 1]).max()
            print(f"step {dt * 1000:g} ms vs {dt * 250:g} ms, first {T:g} s: joint angles {angle:.3f} deg, "
                  f"pelvis height {height:.2f} mm")


if __name__ == "__main__":
    main()
