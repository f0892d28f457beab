"""A measure with minimize = 0 is maximised (SCONE: the objective's direction is its measure's ``minimize``), and
the results folder keeps the fitness itself: its best is the highest."""
from __future__ import annotations

import pytest

from scone_py.optim.results import maximizes, read_folder
from scone_py.optim.run import optimize
from scone_py.studies.sweep import best_fitness, best_par
from tests.conftest import REPO, write

MEASURE = """def init(model, par, side):
    global x
    x = par.create_from_mean_std("x", 0.0, 1.0, -10, 10)


def result(model):
    return -(x - 2.0) ** 2  # highest (0) at x = 2
"""


def scenario(tmp_path, minimize: int):
    write(tmp_path / "peak.py", MEASURE)
    return write(tmp_path / "peak.scone", f"""CmaOptimizer {{ lambda = 6 max_generations = 40 random_seed = 5
	SimulationObjective {{ max_duration = 0.01
		ModelMuJoCo {{ model_file = {REPO / 'scenarios/models/H0918v3.xml'} initial_load = 1
			fixed_control_step_size = 0.005 }}
		ScriptMeasure {{ minimize = {minimize} script_file = peak.py }} }} }}""")


def test_a_measure_with_minimize_0_is_maximised(tmp_path):
    result = optimize(scenario(tmp_path, 0), output_root=tmp_path / "out", jobs=1, log=lambda m: None)
    folder = result.folder
    assert maximizes(folder) and "maximizing" in (folder / "optimization.log").read_text()
    rows = [line.split("\t") for line in (folder / "history.txt").read_text().splitlines()[1:]]
    best = [float(r[1]) for r in rows]
    assert result.best == max(best) and result.best > -1e-3  # x found within about 0.03 of 2
    assert read_folder(folder).best_fitness == max(best) and best_fitness(folder) == max(best)
    par = best_par(folder)
    assert float(par.stem.split("_")[2]) == pytest.approx(max(best), abs=1e-3)


def test_the_same_measure_minimised_goes_the_other_way(tmp_path):
    result = optimize(scenario(tmp_path, 1), output_root=tmp_path / "out", jobs=1, log=lambda m: None)
    assert not maximizes(result.folder) and result.best < -20.0  # x driven to a bound, far from 2
