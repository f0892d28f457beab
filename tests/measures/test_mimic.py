"""MimicMeasure (SCONE's ``MimicMeasure.cpp``): following a motion file's state channels."""
from __future__ import annotations

import numpy as np
import pytest

import scone_py
from scone_py.core.errors import SconeError
from tests.conftest import REPO, write

GAIT = REPO / "scenarios" / "gait"


def mimic_scenario(tmp_path, sto, extra="", duration=1.0):
    text = (GAIT / "H0918v3_RS2.scone").read_text()
    for folder in ("init/", "../models/", "../measures/", "../controllers/"):
        text = text.replace(folder, str((GAIT / folder).resolve()) + "/")
    measure = text[text.index("<<", text.index("controllers")) + 2:]
    include = measure[:measure.index(">>")].strip()
    text = text.replace(f"<< {include} >>", f'MimicMeasure {{ file = "{sto}" {extra} }}')
    text = text.replace("max_duration = 20", f"max_duration = {duration}")
    return write(tmp_path / "mimic.scone", text)


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    """The shipped RS2 gait's first second, recorded as scone-py's .sto at the control rate (200 Hz: the measure's
    update times, so no interpolation between samples)."""
    from scone_py import api

    folder = tmp_path_factory.mktemp("mimic")
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(api, "STORAGE_FREQUENCY", 200)
        ev = scone_py.evaluate(GAIT / "H0918v3_RS2.scone", par=GAIT / "init" / "H0918v3_RS2.par", record=True,
                               overrides=["CmaOptimizer.SimulationObjective.max_duration=1"])
    from scone_py.api import write_sto

    return write_sto(folder / "walk.sto", ev.channels), ev


def test_a_gait_mimicking_its_own_recording_has_almost_no_error(tmp_path, walk):
    """The same gait against its own .sto (8 significant digits): a mean squared state error below 1e-9 over 1 s;
    the same controller with 5 % stronger reflexes deviates at least 100 times more (with limits it stays under: no
    early end)."""
    sto, _ = walk
    sc = scone_py.load(mimic_scenario(tmp_path, sto))
    same = scone_py.evaluate(sc, par=GAIT / "init" / "H0918v3_RS2.par")
    assert same.sim_time == pytest.approx(1.0) and 0 <= same.fitness < 1e-9
    from scone_py.core.parfile import read_par

    par = read_par(GAIT / "init" / "H0918v3_RS2.par")
    values = {e.name: (e.best * 1.05 if ".K" in e.name else e.best) for e in par}
    loose = scone_py.load(mimic_scenario(tmp_path, sto, "peak_error_limit = 1000 average_error_limit = 1000"))
    other = scone_py.evaluate(loose, values=values)
    assert other.sim_time == pytest.approx(1.0) and other.fitness > 100 * max(same.fitness, 1e-9)


def test_the_peak_error_limit_ends_the_simulation_and_charges_the_missing_time(tmp_path, walk):
    """A peak_error_limit below the perturbed gait's error ends it early: result = average error + limit x the
    seconds not simulated (SCONE's penalty)."""
    sto, _ = walk
    from scone_py.core.parfile import read_par

    values = {e.name: (e.best * 1.2 if ".K" in e.name else e.best) for e in read_par(GAIT / "init" /
                                                                                    "H0918v3_RS2.par")}
    ev = scone_py.evaluate(scone_py.load(mimic_scenario(tmp_path, sto, "peak_error_limit = 0.001")), values=values)
    assert ev.sim_time < 1.0
    (report,) = ev.measures.values()
    assert report["raw"] >= 0.001 * (1.0 - ev.sim_time)


def test_only_included_states_count(tmp_path, walk):
    """include_states = pelvis_tilt: the error is the squared pelvis tilt difference alone; a pattern that
    matches nothing is a located error."""
    sto, _ = walk
    from scone_py.core.parfile import read_par

    values = {e.name: (e.best * 1.05 if ".K" in e.name else e.best) for e in read_par(GAIT / "init" /
                                                                                     "H0918v3_RS2.par")}
    tilt = scone_py.evaluate(scone_py.load(mimic_scenario(tmp_path, sto, 'include_states = "pelvis_tilt"')),
                             values=values)
    both = scone_py.evaluate(scone_py.load(mimic_scenario(tmp_path, sto, 'include_states = "pelvis_tilt;*_u"')),
                             values=values)
    assert tilt.fitness > 0 and tilt.fitness != both.fitness
    with pytest.raises(SconeError) as e:
        scone_py.evaluate(scone_py.load(mimic_scenario(tmp_path, sto, 'include_states = "nothing*"')),
                          values=values)
    assert "no state of the model matches" in e.value.message and e.value.loc.file.endswith("mimic.scone")


def test_a_missing_motion_file_is_a_located_error(tmp_path):
    with pytest.raises(SconeError) as e:
        scone_py.load(mimic_scenario(tmp_path, tmp_path / "missing.sto"))
    assert "missing.sto" in e.value.message and e.value.loc.line > 0
    assert np.isfinite(e.value.loc.column)


def test_a_results_folder_keeps_the_motion_file_and_evaluates_on_its_own(tmp_path, walk):
    """An optimisation copies the motion file into its results folder (SCONE's external resources), so that the
    folder's config.scone finds it there when the file is written as a relative path (seed 000's sweep failed for
    want of it)."""
    import shutil

    from scone_py.optim.run import optimize

    sto, _ = walk
    here = tmp_path / "study"
    here.mkdir()
    shutil.copy2(sto, here / "motion.sto")
    f = mimic_scenario(here, "motion.sto", duration=0.2)
    over = ["CmaOptimizer.max_generations=1", "CmaOptimizer.lambda=4"]
    result = optimize(f, over, output_root=tmp_path / "out", jobs=1, log=lambda m: None)
    assert (result.folder / "motion.sto").is_file()
    par = sorted(result.folder.glob("*.par"))[-1]
    assert scone_py.evaluate(result.folder / "config.scone", par=par).fitness == pytest.approx(result.best, rel=1e-12)
