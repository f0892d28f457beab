"""Write a symmetric controller's gait with per-side parameters, for seed 002's asymmetric controller (the thesis let
the right and left controller parameters differ: ``symmetric = 0`` in the GaitStateController).

    python make_asymmetric_init.py init/unimpaired.par init/unimpaired_asymmetric.par [altered.scone]

(the third argument: the scenario whose asymmetric parameters to write, altered_f0914.scone for the thesis's model)

Every parameter of altered.scone with the asymmetric controller takes the value of its symmetric counterpart
(``leg1_r.stance_load_threshold`` <- ``stance_load_threshold``, ``S11111.tib_ant_r-soleus_r.KF`` <-
``S11111.tib_ant-soleus.KF``), so both legs start with the unimpaired gait's controller. Parameters the .par already
holds per side (the initial-state offsets) keep their own values.
"""
from __future__ import annotations

import re
import sys
from pathlib import Path

from scone_py.core.parfile import ParEntry, read_par, write_par

#: the override that makes altered.scone's controller asymmetric (the sweep files set it too)
ASYMMETRIC = "CmaOptimizer.SimulationObjective.CompositeController.GaitStateController.symmetric=0"


def symmetric_name(name: str) -> str:
    """A per-side parameter's name in the symmetric controller: no ``legN_s.`` prefix, no side suffix on muscles."""
    name = re.sub(r"^leg\d+_[lr]\.", "", name)
    return re.sub(r"_[lr](?=$|[.-])", "", name)


def main(source: Path, target: Path, scenario: str = "altered.scone") -> None:
    from scone_py.scenario.load import load_scenario

    given = {e.name: e for e in read_par(source)}
    names = load_scenario(Path(__file__).with_name(scenario), overrides=[ASYMMETRIC]).params.names()
    out = []
    for name in names:
        e = given.get(name) or given.get(symmetric_name(name))
        if e is not None:
            out.append(ParEntry(name, e.best, e.mean, e.std))
    write_par(target, out)


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]), *sys.argv[3:4])
