"""scone-py export --mot: OpenSim motion files that OpenSim 4.6 loads on SCONE's H0918v3.osim, whose muscle lengths
at the file's frames equal the .sto's mtu_length channels."""
from __future__ import annotations

import math

import numpy as np
import pytest

from scone_py.analysis.motion import motion_channels
from scone_py.analysis.storage import read_sto
from scone_py.cli import main
from tests.conftest import REPO, opensim_or_skip

GAIT = REPO / "scenarios" / "gait"


def test_rotations_are_degrees_and_translations_metres():
    ch = {"time": np.array([0.0, 0.01]), "pelvis_tx": np.array([0.1, 0.2]), "pelvis_tx_u": np.zeros(2),
          "pelvis_tx_acc": np.zeros(2), "knee_angle_r": np.array([-0.5, 0.25]), "knee_angle_r_u": np.zeros(2),
          "knee_angle_r_acc": np.zeros(2), "soleus_r.activation": np.ones(2)}
    m = motion_channels(ch)
    assert list(m) == ["time", "pelvis_tx", "knee_angle_r"]
    assert m["pelvis_tx"].tolist() == [0.1, 0.2]
    assert m["knee_angle_r"] == pytest.approx([-0.5 * 180 / math.pi, 0.25 * 180 / math.pi])


def test_exported_motion_loads_in_opensim_with_the_sto_muscle_lengths(tmp_path, scone_files):
    osim = opensim_or_skip()
    par, scenario = GAIT / "init" / "H0918v3_RS2.par", GAIT / "H0918v3_RS2.scone"
    short = "CmaOptimizer.SimulationObjective.max_duration=2"
    mot, out = tmp_path / "gait.mot", tmp_path / "out"
    assert main(["export", str(par), "--scenario", str(scenario), "--mot", str(mot), short]) == 0
    assert main(["evaluate", str(par), "--scenario", str(scenario), "-r", str(out), short]) == 0
    sto = read_sto(out / (par.name + ".sto"))

    model = osim.Model(str(scone_files / "Tutorials3" / "models" / "H0918v3.osim"))
    state = model.initSystem()
    coords, muscles = model.getCoordinateSet(), model.getMuscles()
    table = osim.TimeSeriesTable(str(mot))
    labels = list(table.getColumnLabels())
    assert sorted(labels) == sorted(coords.get(i).getName() for i in range(coords.getSize()))
    assert table.getTableMetaDataAsString("inDegrees") == "yes"
    times = np.array(table.getIndependentColumn())
    assert times.tolist() == pytest.approx(sto["time"].tolist())
    worst = 0.0
    for row in range(0, table.getNumRows(), 20):
        values = table.getRowAtIndex(row)
        for k, name in enumerate(labels):
            c = coords.get(name)
            v = values[k]
            if c.getMotionType() == osim.Coordinate.Rotational:
                v = math.radians(v)
            c.setValue(state, v, False)
        model.realizePosition(state)
        for j in range(muscles.getSize()):
            mu = muscles.get(j)
            worst = max(worst, abs(mu.getLength(state) - sto[f"{mu.getName()}.mtu_length"][row]))
    assert worst < 1e-4  # 0.1 mm
    assert np.ptp(sto["soleus_r.mtu_length"]) > 0.01  # the frames differ: the muscles change length as it walks
