"""Write init/healthy_1.5ms.par and init/healthy_1.5ms_motion.sto from healthy_1.5ms.sweep's result: the best .par
of the run's last round, and its simulated coordinates and their velocities (100 Hz), the motion afo_tracking.scone
follows. Run from this folder after the sweep: python make_motion.py"""
from __future__ import annotations

import shutil
from pathlib import Path

import scone_py
from scone_py.core.storage import write_sto
from scone_py.studies.sweep import best_par, load_spec, results_folder

HERE = Path(__file__).resolve().parent


def main() -> None:
    spec = load_spec(HERE / "healthy_1.5ms.sweep")
    last = results_folder(HERE / "healthy_1.5ms_sweep" / "runs" / "seed1" / f"round{spec.rounds}")
    par = best_par(last)
    shutil.copy2(par, HERE / "init" / "healthy_1.5ms.par")
    ev = scone_py.evaluate(HERE / "healthy_1.5ms.scone", par=HERE / "init" / "healthy_1.5ms.par")
    dofs = [k for k in ev.channels if k + "_u" in ev.channels]
    channels = {"time": ev.channels["time"], **{d: ev.channels[d] for d in dofs},
                **{d + "_u": ev.channels[d + "_u"] for d in dofs}}
    write_sto(HERE / "init" / "healthy_1.5ms_motion.sto", channels, "healthy_1.5ms: the coordinates and their "
              "velocities")
    print(f"{par.relative_to(HERE)}: fitness {ev.fitness:.4f}, {ev.sim_time:.2f} s at {ev.speed:.3f} m/s")


if __name__ == "__main__":
    main()
