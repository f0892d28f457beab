"""scone-py results (a table of results folders) and scone-py evaluate FOLDER --all, on a real short optimisation."""
from __future__ import annotations

import json
import os
import time

import pytest

from scone_py.cli import main
from scone_py.optim.results import RUNNING_WITHIN, read_folder, scan
from tests.conftest import REPO

SCENARIO = REPO / "scenarios" / "gait" / "H0918v3_RS2.scone"


@pytest.fixture(scope="module")
def results_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("results")
    assert main(["optimize", str(SCENARIO), "CmaOptimizer.max_generations=3",
                 "CmaOptimizer.SimulationObjective.max_duration=0.3", "-r", str(root), "-q"]) == 0
    return root


def test_results_table_reads_the_folders(results_root, capsys):
    [f] = scan(results_root)
    history = (results_root / f.folder / "history.txt").read_text().splitlines()[1:]
    bests = [float(line.split("\t")[1]) for line in history]
    assert f.scenario == "H0918v3_RS2.scone" and f.generations == 3 == len(bests)
    assert f.best_fitness == min(bests) and f.best_generation == bests.index(min(bests))
    assert f.status == "finished" and "maximum number of generations (3)" in f.reason
    capsys.readouterr()
    assert main(["results", str(results_root), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)[0]["status"] == "finished"
    assert main(["results", str(results_root)]) == 0
    assert f.folder in capsys.readouterr().out


def test_results_plot_the_optimisation_history(results_root, tmp_path, capsys):
    pytest.importorskip("matplotlib")
    png = tmp_path / "history.png"
    assert main(["results", str(results_root), "--plot", str(png)]) == 0
    assert f"wrote {png}" in capsys.readouterr().out and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_status_of_unfinished_folders(results_root, tmp_path):
    import shutil

    [f] = scan(results_root)
    copy = tmp_path / f.folder
    shutil.copytree(results_root / f.folder, copy)
    log = copy / "optimization.log"
    lines = log.read_text().splitlines()
    log.write_text("\n".join(lines[:-1]) + "\n")  # no final line: still running ...
    assert read_folder(copy).status == "running"
    old = time.time() - RUNNING_WITHIN - 60
    os.utime(log, (old, old))  # ... unless nothing was written for longer than RUNNING_WITHIN
    assert read_folder(copy).status == "stopped"


def test_evaluate_all_pars_of_a_folder(results_root, capsys):
    [f] = scan(results_root)
    folder = results_root / f.folder
    pars = sorted(folder.glob("*.par"))
    capsys.readouterr()
    assert main(["evaluate", str(folder), "--all", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["par"] for r in rows] == [str(p) for p in pars]
    for r, p in zip(rows, pars):
        # the .par's name ends with its fitness (SCONE's naming): the evaluation reproduces it
        assert r["fitness"] == pytest.approx(float(p.stem.rsplit("_", 1)[1]), abs=5e-4)
        assert (folder / (p.name + ".sto")).is_file()
    assert main(["evaluate", str(folder)]) == 2
    assert "add --all" in capsys.readouterr().err
