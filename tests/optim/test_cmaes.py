"""CMA-ES runs: results folder, exact re-evaluation, determinism, resume (short runs of the shipped RS2 gait)."""
from __future__ import annotations

import shutil

import numpy as np
import pytest

from scone_py.cli import main
from scone_py.optim.cmaes import optimize, reflect
from tests.conftest import REPO

SCENARIO = REPO / "scenarios" / "gait" / "H0918v3_RS2.scone"
SHORT = ["CmaOptimizer.SimulationObjective.max_duration=0.3", "CmaOptimizer.max_generations=2"]


def test_reflection_into_bounds():
    lo, hi = np.array([0.0]), np.array([1.0])
    # triangle wave: 1.2 -> 0.8, -0.3 -> 0.3, 2.5 -> 0.5, inside values unchanged
    assert reflect(np.array([1.2, -0.3, 2.5, 0.4]), lo, hi).tolist() == pytest.approx([0.8, 0.3, 0.5, 0.4])


def history(folder):
    rows = [line.split("\t") for line in (folder / "history.txt").read_text().splitlines()[1:]]
    return [(int(r[0]), float(r[1]), float(r[2])) for r in rows]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return optimize(SCENARIO, overrides=SHORT, output_root=tmp_path_factory.mktemp("res"), jobs=1, log=lambda m: 0)


def test_results_folder_looks_like_scones(run):
    names = sorted(p.name for p in run.iterdir())
    assert "config.scone" in names and "history.txt" in names and "H0918v3.xml" in names
    pars = sorted(p for p in names if p.endswith(".par"))
    assert pars and all(len(p.split("_")) == 3 for p in pars)  # GGGG_MEDIAN_BEST.par
    assert len(history(run)) == 2
    assert run.name.endswith("H0918v3.RS2.D0")  # DATE_TIME prefix, model, controller postfix, duration


def test_best_par_re_evaluates_to_the_recorded_fitness(run, tmp_path, capsys):
    best_gen, best, _ = min(history(run), key=lambda r: r[1])
    par = next(p for p in run.glob("%04d_*.par" % best_gen))
    import json

    assert main(["evaluate", str(par), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["fitness"] == best  # exactly, from the folder's config.scone
    moved = tmp_path / "moved"
    shutil.copytree(run, moved)
    assert main(["evaluate", str(moved / par.name), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["fitness"] == best


def test_same_seed_same_run_and_resume_matches(run, tmp_path):
    again = optimize(SCENARIO, overrides=SHORT, output_root=tmp_path / "a", jobs=2, log=lambda m: 0)
    assert history(again) == history(run)
    one = optimize(SCENARIO, overrides=[SHORT[0], "CmaOptimizer.max_generations=1"], output_root=tmp_path / "b",
                   jobs=1, log=lambda m: 0)
    # continue the interrupted run to two generations
    cfg = one / "config.scone"
    cfg.write_text(cfg.read_text().replace("max_generations = 1", "max_generations = 2"))
    resumed = optimize(None, resume=one, jobs=1, log=lambda m: 0)
    assert history(resumed) == history(run)


def test_evaluate_where_results_cannot_be_written_says_where_the_sto_went(run, tmp_path, capsys):
    # a path below a plain file cannot be created, even by root (CI runs as root, for whom chmod does not bite)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    par = sorted(run.glob("*.par"))[-1]
    assert main(["evaluate", str(par), "-r", str(blocker / "out")]) == 0
    out = capsys.readouterr().out
    assert "is not writable; wrote" in out and ".par.sto" in out


def test_evaluate_writes_the_sto_beside_the_par(run, capsys):
    par = sorted(run.glob("*.par"))[-1]
    assert main(["evaluate", str(par)]) == 0
    sto = par.with_name(par.name + ".sto")
    lines = sto.read_text().splitlines()
    assert lines[1] == "version=1" and lines[5] == "endheader" and lines[6].startswith("time\tpelvis_tx")
    assert len(lines) == 7 + 61  # header, column names, a row at t = 0 and every 5 ms of 0.3 s
