"""Write the start of seed 002 on the thesis's model from SCONE 1.x's Tutorial 4a (scone-core's
``scenarios/Tutorials/data``, Apache-2.0; commit 6a315db7 was used): its initial state (``InitStateGait10.sto``,
first row: coordinates and their velocities) as ``init/f0914_walk_state.zml``, and its optimised gait
(``ResultGait10.par``, the GH2010v8 controller on Human0914) as ``init/f0914_gait10.par``, the numbers unchanged.

    python make_f0914_init.py PATH/TO/scone-core/scenarios/Tutorials/data

On Human0914 that gait walks the full 10 s of unimpaired_f0914.scone (the thesis's objective scores it 169, mostly
for its ankle velocities), where H0914v3's init/unimpaired.par falls after 0.6 s.
"""
from __future__ import annotations

import sys
from pathlib import Path

from scone_py.core.parfile import read_par, write_par
from scone_py.core.storage import read_sto

HERE = Path(__file__).resolve().parent
COORDINATES = ("pelvis_tilt", "pelvis_tx", "pelvis_ty", "hip_flexion_r", "knee_angle_r", "ankle_angle_r",
               "hip_flexion_l", "knee_angle_l", "ankle_angle_l")


def state_zml(sto: Path) -> str:
    columns = read_sto(sto)

    def row(suffix: str) -> str:
        return "\n".join(f"\t{c} = {float(columns[c + suffix][0]):.9g}" for c in COORDINATES)

    return (f"# The first row of SCONE 1.x's Tutorials/data/{sto.name} (Human0914 walking at about 1.1 m/s),\n"
            "# written by make_f0914_init.py: coordinates [rad, m] and their velocities; no activations (SCONE's\n"
            "# OpenSim models read none from a state file).\n"
            f"values {{\n{row('')}\n}}\nvelocities {{\n{row('_u')}\n}}\n")


def main(data: Path) -> None:
    (HERE / "init" / "f0914_walk_state.zml").write_text(state_zml(data / "InitStateGait10.sto"))
    write_par(HERE / "init" / "f0914_gait10.par", read_par(data / "ResultGait10.par"))


if __name__ == "__main__":
    main(Path(sys.argv[1]))
