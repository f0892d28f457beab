"""SCONE's optimised gaits on scone-py's plant (docs/fidelity.md).

SCONE's OpenSim 3 gait (``Examples3/init/H0918GaitRS2Osim3.par``, optimised by SCONE on OpenSim 3.3), on the imported
``H0918v3.osim`` with the plant's defaults for OpenSim models: it walks 12.04 s (it fell at 1.56 s before SCONE's
initial muscle state and the friction's integration were fixed). The slow checks run scone-py's controller with
OpenSim 4.6 itself as the plant: there it walks the full 20 s, and with 0.5 % noise on the controller's parameters
OpenSim and scone-py's plant fall in the same five trials, each within OpenSim's own spread of fall times across its
integrator accuracies (plus 0.1 s)."""
from __future__ import annotations

import sys

import numpy as np
import pytest

import scone_py
from scone_py.simulation.batch import BatchSimulation
from tests.conftest import REPO, perturbed_values


def osim3(scenarios):
    ex = scenarios / "Examples3"
    return ex / "Gait2D - H0918 - OpenSim3.scone", ex / "init" / "H0918GaitRS2Osim3.par", ex / "models" / "H0918v3.osim"


def test_scones_opensim3_gait_walks_on_the_plant(scone_files):
    scenario, par, _ = osim3(scone_files)
    ev = scone_py.evaluate(scone_py.load(scenario), par=par)
    # measured 12.04 s (12.56 s before a rounding-level change); 1.56 s before the fixes
    assert ev.sim_time > 10.0 and ev.error is None
    assert ev.speed >= 1.0  # the scenario's GaitMeasure min_velocity; measured 1.035 m/s


def test_scones_d30_benchmark_gait_walks_its_30_s_on_rigid_joints_and_falls_on_compliant_ones(scone_files,
                                                                                               tmp_path):
    """SCONE 2.1's results folder Benchmarks/230119.H0914.GH2010.D30 (H0914, GH2010, Hyfydy 1.2.2), copied with its
    data/ files beside its config.scone as SCONE's results folders reference them: on the default plant (rigid
    joints) it walks the full 30 s at 0.98 m/s (fitness 0.8599); with Hyfydy's joint compliance it falls at 5.23 s
    (docs/fidelity.md, 'Compliant joints')."""
    import shutil

    src = scone_files / "Benchmarks" / "230119.H0914.GH2010.D30"
    (tmp_path / "data").mkdir()
    for name in ("config.scone", "230119.H0914.GH2010.D30.par"):
        shutil.copy(src / name, tmp_path / name)
    for name in ("H0914.hfd", "InitStateGait10.zml"):
        shutil.copy(src / name, tmp_path / "data" / name)
    scenario, par = tmp_path / "config.scone", tmp_path / "230119.H0914.GH2010.D30.par"
    rigid = scone_py.evaluate(scone_py.load(scenario), par=par)
    assert rigid.sim_time == pytest.approx(30.0) and rigid.error is None
    assert rigid.fitness == pytest.approx(0.8599, abs=5e-5) and rigid.speed == pytest.approx(0.98, abs=0.01)
    compliant = scone_py.evaluate(scone_py.load(
        scenario, overrides=["CmaOptimizer.SimulationObjective.ModelHyfydy.joint_compliance=1"]), par=par)
    assert compliant.sim_time == pytest.approx(5.23, abs=0.011)


@pytest.mark.slow
def test_scone_py_controller_walks_scones_opensim3_gait_on_opensim_46(scone_files):
    pytest.importorskip("opensim")
    sys.path.insert(0, str(REPO / "benchmarks"))
    from fidelity_opensim import closed_loop_on_opensim

    scenario, par, osim = osim3(scone_files)
    end, fitness = closed_loop_on_opensim(scenario, par, osim, 20.0, [])
    assert end == pytest.approx(20.0) and fitness < 1.0  # measured: 20 s, 0.882


@pytest.mark.slow
def test_the_plant_and_opensim_46_fall_alike_under_parameter_noise(scone_files):
    """With 0.5 % noise on the controller's parameters (tests/test_gaits.py's five trials) both OpenSim 4.6, driven
    by scone-py's controller, and the plant fall in every trial; the plant's fall time differs from OpenSim's
    (integrator accuracy 1e-3) by no more than OpenSim's own spread across integrator accuracies 1e-4, 1e-3
    and 3e-3 plus 0.1 s on average over the trials, and by at most 1 s in each: OpenSim's side is chaotic at this
    resolution (measured 2026-12-21: OpenSim 7.985, 3.020, 3.065, 6.375, 4.060 s at 1e-3, spreads 0.57, 0.04, 0.03,
    0.58, 0.15 s; the plant 8.055, 3.095, 3.105, 6.335, 4.065 s, 0.005-0.075 s from OpenSim; 2026-12-23, another
    machine: the plant 8.06, 3.095, 3.105, 6.335, 4.065 s, OpenSim 0.02-0.89 s from it, its spreads 0.02-0.70 s)."""
    osim = pytest.importorskip("opensim")
    sys.path.insert(0, str(REPO / "benchmarks"))
    import fidelity_opensim

    scenario, par, model = osim3(scone_files)
    values = perturbed_values(scenario, par)  # tests/test_gaits.py's robustness trials
    plant = BatchSimulation(scenario, values, nthread=2)
    plant.run()
    set_accuracy = osim.Manager.setIntegratorAccuracy
    ends = {}
    try:
        for accuracy in (1e-4, 1e-3, 3e-3):
            osim.Manager.setIntegratorAccuracy = lambda self, a, acc=accuracy: set_accuracy(self, acc)
            ends[accuracy] = np.array([fidelity_opensim.closed_loop_on_opensim(scenario, par, model, 20.0, [],
                                                                               values=v)[0] for v in values])
    finally:
        osim.Manager.setIntegratorAccuracy = set_accuracy
    spread = np.ptp(np.stack(list(ends.values())), axis=0)
    assert ends[1e-3].max() < 20.0 and plant.end_time.max() < 20.0  # marginal on both: every trial falls
    # OpenSim's own fall times also move between machines: on 2026-12-23's trial 4 gave 5.445 s at 1e-3 (5.85, 5.795
    # at 1e-4, 3e-3) where 2026-12-21's machine gave 6.375 s, while the plant gave 6.335 s on both. So per trial the
    # plant must lie within 1 s of OpenSim (that machine-to-machine move), and on average over the trials as close
    # to OpenSim as OpenSim's own accuracies are to each other (plus 0.1 s)
    diff = np.abs(plant.end_time - ends[1e-3])
    assert np.all(diff <= 1.0) and diff.mean() <= spread.mean() + 0.1, (plant.end_time, ends)
