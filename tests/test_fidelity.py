"""SCONE's optimised gaits on scone-py's plant (docs/fidelity.md).

SCONE's OpenSim 3 gait (``Examples3/init/H0918GaitRS2Osim3.par``, optimised by SCONE on OpenSim 3.3) walks the full
20 s on the imported ``H0918v3.osim`` with the plant's defaults for OpenSim models. The slow check runs scone-py's
controller with OpenSim 4.6 itself as the plant: it walks 20 s there too, which is what shows the controller and the
initial state to be SCONE's."""
from __future__ import annotations

import sys

import pytest

import scone_py
from tests.conftest import REPO


def osim3(scenarios):
    ex = scenarios / "Examples3"
    return ex / "Gait2D - H0918 - OpenSim3.scone", ex / "init" / "H0918GaitRS2Osim3.par"


def test_scones_opensim3_gait_walks_20_s_on_the_plant(scone_files):
    scenario, par = osim3(scone_files)
    ev = scone_py.evaluate(scone_py.load(scenario), par=par)
    assert ev.sim_time == pytest.approx(20.0) and not ev.fell and ev.error is None
    assert ev.speed >= 1.0  # the scenario's GaitMeasure min_velocity
    assert ev.fitness < 1.0  # measured 0.902 (OpenSim 4.6 with scone-py's controller: 0.875)


@pytest.mark.slow
def test_scone_py_controller_walks_scones_opensim3_gait_on_opensim_46(scone_files):
    pytest.importorskip("opensim")
    sys.path.insert(0, str(REPO / "benchmarks"))
    from fidelity_opensim import closed_loop_on_opensim

    scenario, par = osim3(scone_files)
    end, fitness = closed_loop_on_opensim(scenario, par, scone_files / "Examples3" / "models" / "H0918v3.osim",
                                          20.0, [])
    assert end == pytest.approx(20.0) and fitness < 1.0  # measured: 20 s, 0.875
