"""scone-py sweep: spec checking, the tiny sweep of issue 10 (3 stiffness values x 2 seeds x 2 rounds) end to end on
the local backend, interrupted and resumed, and the same sweep on a local Ray cluster."""
from __future__ import annotations

import csv
import json
import os

import pytest

from scone_py.core.environment import numeric_environment
from scone_py.core.errors import SconeError
from scone_py.optim import cmaes
from scone_py.studies.backends import LocalBackend
from scone_py.studies.sweep import (
    _generation_pars,
    best_fitness,
    best_par,
    cpu_hours,
    load_spec,
    results_folder,
    run_sweep,
)
from tests.conftest import REPO, write

STUDY = REPO / "scenarios" / "studies" / "afo_stiffness_pf_weakness" / "pf_weakness_afo.scone"
STIFFNESS = "CmaOptimizer.SimulationObjective.ModelMuJoCo.LinearAfo.stiffness"

TINY = f"""Sweep {{
	scenario = {STUDY}
	random_seeds = [1 2]
	rounds = 2
	overrides {{
		CmaOptimizer.max_generations = 2
		CmaOptimizer.lambda = 4
		CmaOptimizer.SimulationObjective.max_duration = 0.5
	}}
	Vary {{ name = stiffness unit = "N m/deg" property = {STIFFNESS} values = [2 4 6] }}
	Fit {{ y = measure.Effort degree = 2 use = all }}
	Fit {{ y = fitness degree = 1 }}
}}
"""


def rows(folder):
    with open(folder / "summary.csv", newline="") as f:
        return list(csv.DictReader(f))


def check_finished(folder, out):
    assert out["runs"] == 6 and out["finished"] == 6 and out["failed"] == []
    table = rows(folder)
    assert [(r["stiffness"], r["seed"]) for r in table] == [(s, k) for s in ("2.0", "4.0", "6.0") for k in "12"]
    for r in table:
        assert r["status"] == "finished" and int(r["generations"]) == 4  # 2 rounds x 2 generations
        assert float(r["measure.Effort"]) > 0 and r["par"].endswith(".par")
    manifest = json.loads((folder / "manifest.json").read_text())
    assert [r["status"] for r in manifest["runs"]] == ["finished"] * 6
    fits = json.loads((folder / "fits.json").read_text())
    assert [f["y"] for f in fits] == ["measure.Effort", "fitness"]
    assert len(fits[0]["points"]) == 6 and len(fits[1]["points"]) == 3  # all runs; the best run per stiffness
    assert 0.0 <= fits[0]["r2"] <= 1.0 and "slope" in fits[1]
    for name in ("measure.Effort_vs_stiffness.png", "fitness_vs_stiffness.png", "history.png"):
        assert (folder / "plots" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def interrupt_at(monkeypatch, n: int):
    """Make the n-th population evaluation raise KeyboardInterrupt (Ctrl-C); returns the real function."""
    real = cmaes.evaluate_population
    calls = []

    def interrupting(*args, **kw):
        calls.append(1)
        if len(calls) == n:
            raise KeyboardInterrupt
        return real(*args, **kw)

    monkeypatch.setattr(cmaes, "evaluate_population", interrupting)
    return real


def test_round_two_starts_from_round_one_best(tmp_path):
    spec = load_spec(write(tmp_path / "tiny.scone", TINY.replace("values = [2 4 6]", "values = [4]")
                           .replace("random_seeds = [1 2]", "random_seeds = [1]")))
    out = run_sweep(spec, tmp_path / "out", cores=1, log=lambda m: None)
    assert out["finished"] == 1
    run = tmp_path / "out" / "runs" / "stiffness=4_seed1"
    first, second = results_folder(run / "round1"), results_folder(run / "round2")
    config = (second / "config.scone").read_text()
    assert f'file = "{best_par(first).resolve()}"' in config and "use_best_as_mean = 1" in config


def test_raising_rounds_continues_a_finished_run_from_its_last_round(tmp_path):
    """A run finished with rounds = 1 and run again with rounds = 2 keeps its round 1 (not re-run) and carries out
    round 2 from round 1's best; its summary is then round 2's (4 generations in all)."""
    one = (TINY.replace("values = [2 4 6]", "values = [4]").replace("random_seeds = [1 2]", "random_seeds = [1]")
           .replace("rounds = 2", "rounds = 1"))
    folder = tmp_path / "out"
    out = run_sweep(load_spec(write(tmp_path / "tiny.scone", one)), folder, cores=1, log=lambda m: None)
    run = folder / "runs" / "stiffness=4_seed1"
    first = results_folder(run / "round1")
    assert out["finished"] == 1 and int(rows(folder)[0]["generations"]) == 2
    history = (first / "history.txt").read_text()
    out = run_sweep(load_spec(write(tmp_path / "tiny.scone", one.replace("rounds = 1", "rounds = 2"))), folder,
                    cores=1, log=lambda m: None)
    assert out["finished"] == 1 and (first / "history.txt").read_text() == history
    second = results_folder(run / "round2")
    assert f'file = "{best_par(first).resolve()}"' in (second / "config.scone").read_text()
    assert int(rows(folder)[0]["generations"]) == 4 and "/round2/" in rows(folder)[0]["par"]


def test_best_of_seeds_starts_every_seed_of_round_two_from_the_best_round_one(tmp_path, monkeypatch):
    """chain = best_of_seeds (seeds 001/003): both seeds' round 2 start from the best .par of the two round-1 runs of
    the same stiffness, keeping the scenario's own initial stds (std_factor 0, std_offset 0.05: no use_std); round 2
    starts only once both round-1 runs are finished, and each round records its commit and CPU time. Interrupted in
    round 2 and run again, the sweep resumes that round and keeps the same start."""
    text = (TINY.replace("values = [2 4 6]", "values = [4]").replace("rounds = 2", "rounds = 2 chain = best_of_seeds"))
    spec = load_spec(write(tmp_path / "tiny.scone", text))
    assert spec.chain == "best_of_seeds"
    real = interrupt_at(monkeypatch, 6)  # 2 generations per round: calls 1-4 are round 1 of both seeds
    folder = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, folder, cores=1, log=lambda m: None)
    firsts = [results_folder(folder / "runs" / f"stiffness=4_seed{k}" / "round1") for k in (1, 2)]
    best = min(firsts, key=best_fitness)
    assert best_fitness(firsts[0]) != best_fitness(firsts[1])  # the two seeds differ: the choice matters
    monkeypatch.setattr(cmaes, "evaluate_population", real)
    out = run_sweep(spec, folder, cores=1, log=lambda m: None)
    assert out["finished"] == 2
    for k in (1, 2):
        config = (results_folder(folder / "runs" / f"stiffness=4_seed{k}" / "round2") / "config.scone").read_text()
        assert f'file = "{best_par(best).resolve()}"' in config and "use_best_as_mean = 1" in config
        assert "use_std" not in config and "std_offset = 0.05" in config
        for r in (1, 2):
            sessions = json.loads((folder / "runs" / f"stiffness=4_seed{k}" / f"round{r}" / "provenance.json")
                                  .read_text())["sessions"]
            assert sessions[-1]["outcome"] and sessions[-1]["cpu_seconds"] > 0 and "commit" in sessions[-1]
            assert sessions[-1]["environment"] == numeric_environment()  # what the last bits depend on
    assert cpu_hours(folder) > 0
    assert json.loads((folder / "manifest.json").read_text())["chain"] == "best_of_seeds"
    for f in folder.glob("runs/*/round*/*/config.scone"):  # finished rounds keep the best and newest .par only
        assert 1 <= len(_generation_pars(f.parent)) <= 2


def test_along_values_starts_each_level_from_the_previous_levels_result(tmp_path):
    """chain = along_values (seed 002's alteration levels): the first Vary's values are levels in the order given;
    level 4 of seed 1 starts from level 2's final best .par of seed 1 with the scenario's own initial stds, level 2
    from the scenario's init. A value with ';' gives each of the Vary's properties its own part."""
    text = (TINY.replace("values = [2 4 6]", "values = [2 4]").replace("random_seeds = [1 2]", "random_seeds = [1]")
            .replace("rounds = 2", "rounds = 1 chain = along_values"))
    text = text.replace("\tFit { y = measure.Effort degree = 2 use = all }\n", "").replace(
        "\tFit { y = fitness degree = 1 }\n",
        '\tVary { name = pair property = "CmaOptimizer.lambda;CmaOptimizer.max_generations" values = ["4;1"] }\n')
    spec = load_spec(write(tmp_path / "tiny.scone", text))
    assert spec.chain == "along_values"
    assert spec.runs()[0].overrides[-3:-1] == ["CmaOptimizer.lambda=4", "CmaOptimizer.max_generations=1"]
    folder = tmp_path / "out"
    out = run_sweep(spec, folder, cores=1, log=lambda m: None)
    assert out["finished"] == 2
    first = results_folder(folder / "runs" / "stiffness=2_pair=4-1_seed1" / "round1")
    second = results_folder(folder / "runs" / "stiffness=4_pair=4-1_seed1" / "round1")
    config = (second / "config.scone").read_text()
    assert f'file = "{best_par(first).resolve()}"' in config and "use_best_as_mean = 1" in config
    assert "use_std" not in config and "std_offset = 0.05" in config
    assert f"{best_par(first).resolve()}" not in (first / "config.scone").read_text()
    assert len(list(first.glob("*.par"))) >= 1 and "generation 1" not in (first / "optimization.log").read_text()


def test_a_value_with_the_wrong_number_of_parts_is_a_located_error(tmp_path):
    text = TINY.replace("property = " + STIFFNESS + " values = [2 4 6]",
                        'property = "' + STIFFNESS + ';CmaOptimizer.lambda" values = ["2;4;6"]')
    with pytest.raises(SconeError) as e:
        load_spec(write(tmp_path / "tiny.scone", text))
    assert "has 3 parts for 2 properties" in e.value.message and e.value.loc.line == 10


def test_prune_keeps_the_best_and_the_newest_generation(tmp_path):
    """A results folder with five generation .par files and its history: prune_pars keeps the best generation's
    (history.txt's lowest best fitness, full precision) and the newest one, and deletes the three others."""
    from scone_py.studies.sweep import prune_pars

    folder = tmp_path / "run"
    folder.mkdir()
    best = {0: 9.0, 1: 5.0, 2: 3.25, 3: 3.5, 4: 3.3}
    (folder / "history.txt").write_text("generation\tbest\n" + "".join(f"{g}\t{f}\n" for g, f in best.items()))
    for g, f in best.items():
        (folder / f"{g:04d}_{f:.3f}_{f:.3f}.par").write_text("x 1 1 0\n")
    (folder / "config.scone").write_text("")
    assert prune_pars(folder) == 3
    assert sorted(p.name for p in folder.glob("*.par")) == ["0002_3.250_3.250.par", "0004_3.300_3.300.par"]
    assert prune_pars(folder) == 0


def test_tiny_sweep_is_interrupted_and_resumed(tmp_path, monkeypatch):
    """Ctrl-C during round 2 of the second run (the 8th population evaluation: 4 per run): the first run is
    finished, the second's round 2 has saved its first generation. Running again keeps the finished run, resumes
    the interrupted round from its optimizer.state, and does the rest."""
    spec = load_spec(write(tmp_path / "tiny.scone", TINY))
    real = interrupt_at(monkeypatch, 8)
    folder = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, folder, cores=1, log=lambda m: None)
    first = folder / "runs" / "stiffness=2_seed1" / "summary.json"
    assert first.is_file() and not (folder / "runs" / "stiffness=2_seed2" / "summary.json").exists()
    interrupted = results_folder(folder / "runs" / "stiffness=2_seed2" / "round2")
    assert (interrupted / "optimizer.state").is_file()
    before = first.stat().st_mtime_ns
    monkeypatch.setattr(cmaes, "evaluate_population", real)
    messages = []
    out = run_sweep(spec, folder, cores=1, log=messages.append)
    assert "6 runs (1 finished before)" in messages[0]
    assert first.stat().st_mtime_ns == before  # not run again
    assert "resuming at generation 1" in (interrupted / "optimization.log").read_text()
    assert results_folder(folder / "runs" / "stiffness=2_seed2" / "round2") == interrupted  # no second folder
    check_finished(folder, out)


def test_a_generation_cap_written_after_a_round_started_caps_it_on_resume(tmp_path, monkeypatch):
    """Seed 001's sweep got its max_generations after its first rounds had run past it: interrupted in round 1 at
    generation 3 of 4 and run again with max_generations = 2 in the sweep file, the resumed round 1 stops at once
    ("maximum number of generations"), keeps its 3 generations, and round 2 runs its 2 generations."""
    one = TINY.replace("values = [2 4 6]", "values = [4]").replace("random_seeds = [1 2]", "random_seeds = [1]")
    four = one.replace("max_generations = 2", "max_generations = 4")
    real = interrupt_at(monkeypatch, 4)  # generations 0-2 of round 1 saved
    folder = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(load_spec(write(tmp_path / "tiny.scone", four)), folder, cores=1, log=lambda m: None)
    first = results_folder(folder / "runs" / "stiffness=4_seed1" / "round1")
    assert len((first / "history.txt").read_text().splitlines()) == 1 + 3
    monkeypatch.setattr(cmaes, "evaluate_population", real)
    out = run_sweep(load_spec(write(tmp_path / "tiny.scone", one)), folder, cores=1, log=lambda m: None)
    assert out["finished"] == 1
    assert len((first / "history.txt").read_text().splitlines()) == 1 + 3  # no generation added
    assert "maximum number of generations (2) reached" in (first / "optimization.log").read_text()
    assert int(rows(folder)[0]["generations"]) == 3 + 2
    sessions = json.loads((folder / "runs" / "stiffness=4_seed1" / "round1" / "provenance.json").read_text())
    assert [x["outcome"] for x in sessions["sessions"]] == ["interrupted", "maximum number of generations (2) reached"]


def test_a_round_cut_off_without_closing_its_session_keeps_its_last_recorded_time(tmp_path, monkeypatch):
    """Seed 001's sweep lost the CPU time of two rounds when its machine was shut down (2026-12-24): a session is
    recorded only when it ends. Now it records itself while it runs (here after every generation): cut off in
    round 1 at generation 3 of 4 with no chance to close the session (the closing record suppressed, as on a
    SIGKILL), provenance.json holds the open session with its CPU time; the next start closes it as "cut off" and
    cpu_seconds sums both sessions."""
    from scone_py.studies import sweep as sweep_module

    one = TINY.replace("values = [2 4 6]", "values = [4]").replace("random_seeds = [1 2]", "random_seeds = [1]")
    one = one.replace("max_generations = 2", "max_generations = 4")
    spec = load_spec(write(tmp_path / "tiny.scone", one))
    monkeypatch.setattr(sweep_module, "PROGRESS_INTERVAL_S", 0.0)
    real_close = sweep_module._record_session
    monkeypatch.setattr(sweep_module, "_record_session", lambda *a, **kw: None)  # the process dies first
    real = interrupt_at(monkeypatch, 4)
    folder = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, folder, cores=1, log=lambda m: None)
    prov = folder / "runs" / "stiffness=4_seed1" / "round1" / "provenance.json"
    cut = json.loads(prov.read_text())
    assert cut["sessions"] == [] and cut["open_session"]["outcome"] == "running"
    assert cut["open_session"]["cpu_seconds"] > 0 and cut["cpu_seconds"] == cut["open_session"]["cpu_seconds"]
    monkeypatch.setattr(cmaes, "evaluate_population", real)
    monkeypatch.setattr(sweep_module, "_record_session", real_close)
    run_sweep(spec, folder, cores=1, log=lambda m: None)
    done = json.loads(prov.read_text())
    assert "open_session" not in done
    assert [x["outcome"] for x in done["sessions"]] == [sweep_module.CUT_OFF,
                                                         "maximum number of generations (4) reached"]
    assert done["sessions"][0]["cpu_seconds"] == cut["open_session"]["cpu_seconds"]
    assert done["cpu_seconds"] == pytest.approx(sum(x["cpu_seconds"] for x in done["sessions"]), abs=0.11)


def test_the_tiny_sweep_on_a_local_ray_cluster(tmp_path):
    pytest.importorskip("ray", reason="the ray extra is not installed (pip install 'scone-py[ray]')")
    spec = load_spec(write(tmp_path / "tiny.scone", TINY))
    out = run_sweep(spec, tmp_path / "out", backend="ray", cores=2, log=lambda m: None)
    check_finished(tmp_path / "out", out)


def test_runs_at_once_times_threads_never_exceed_the_cores():
    assert LocalBackend(8, 3, log=lambda m: None).jobs == 2
    assert LocalBackend(2, 1, log=lambda m: None).jobs == 2
    assert LocalBackend(2, 4, log=lambda m: None).jobs == 1


def test_a_run_given_alone_simulates_on_all_the_cores(tmp_path):
    """A chain's level (or any batch of one run) gets every core the sweep was given as its simulation threads;
    several runs keep threads_per_run each (the pool's workers). The threads change no number (a simulation alone
    and in a batch on two threads give the same fitness to the last bit: tests/simulation/test_batch.py)."""
    spec = load_spec(write(tmp_path / "tiny.scone", TINY))
    seen = []

    def task(spec, run, runs_dir):
        seen.append(spec.threads_per_run)
        return {}

    backend = LocalBackend(2, 1, log=lambda m: None)
    backend.run_all(task, spec, spec.runs()[:1], tmp_path, 0, lambda *a: None)
    assert seen == [2] and spec.threads_per_run == 1  # the spec itself is left as it was
    LocalBackend(1, 1, log=lambda m: None).run_all(task, spec, spec.runs()[:1], tmp_path, 0, lambda *a: None)
    assert seen == [2, 1]


@pytest.mark.parametrize("edit, message", [
    (("rounds = 2", "rounds = 2\n\tround = 3"), "unknown key 'round' in Sweep"),
    (("values = [2 4 6]", ""), "needs values"),
    (("Fit { y = fitness degree = 1 }", "Fit { x = mass y = fitness }"), "not a varied property"),
    ((STIFFNESS, "CmaOptimizer.SimulationObjective.NoModel.stiffness"), "the scenario has no"),
    (("random_seeds = [1 2]", "random_seeds = [1 2]\n\tscenario = none.scone"), "duplicate"),
])
def test_bad_sweep_files_are_located_errors(tmp_path, edit, message):
    text = TINY.replace(*edit)
    path = write(tmp_path / "bad.scone", text)
    if message == "duplicate":  # a second scenario key: SCONE would take the first, scone-py warns; still loads
        spec = load_spec(path)
        assert spec.scenario == STUDY  # the first scenario key, as SCONE takes it
        (w,) = [w for w in spec.warnings if w.category == "duplicate-key"]
        assert "duplicate key 'scenario'" in w.message and w.loc.line == text.splitlines().index("\tscenario = "
                                                                                                  "none.scone") + 1
        return
    with pytest.raises(SconeError, match=message) as e:
        load_spec(path)
    if "unknown key" in message:
        assert (e.value.loc.line, e.value.loc.column) == (5, 2)  # the line after "rounds = 2"


def test_a_missing_sweep_file_or_scenario_is_a_clear_error(tmp_path):
    with pytest.raises(SconeError, match="sweep file"):
        load_spec(tmp_path / "none.scone")
    with pytest.raises(SconeError, match="cannot find file"):
        load_spec(write(tmp_path / "s.scone", TINY.replace(str(STUDY), "missing.scone")))


@pytest.mark.parametrize("edit, origin", [
    (("CmaOptimizer.lambda = 4", "CmaOptimizer.lambda = 4\n\t\tCmaOptimizer.init.file = none.par"),
     "set in the sweep file's overrides (CmaOptimizer.init.file=none.par), {path}:8:28"),
    (("values = [2 4 6] }\n\tFit { y = measure.Effort degree = 2 use = all }\n\tFit { y = fitness degree = 1 }",
      "values = [2 four 6] }"), f"set by the sweep file's Vary stiffness ({STIFFNESS}=four), {{path}}:10:2"),
])
def test_an_error_an_override_of_the_sweep_file_causes_names_its_place_in_the_sweep_file(tmp_path, edit, origin):
    """The scenario is built with every run's overrides before anything runs; where one is wrong (a missing init
    file, a value of the wrong type), the error is at the scenario's property and its note names the sweep file's
    line and column that set it (not "the command line")."""
    path = write(tmp_path / "bad.sweep", TINY.replace(*edit))
    with pytest.raises(SconeError) as e:
        load_spec(path)
    assert origin.format(path=path) in e.value.notes


def test_the_command_line_reports_a_bad_sweep_file_without_a_traceback(tmp_path, capsys):
    from scone_py.cli import main

    path = write(tmp_path / "bad.sweep", TINY.replace("rounds = 2", "rounds = two"))
    assert main(["sweep", str(path)]) != 0
    err = capsys.readouterr().err
    assert "Traceback" not in err and f"{path}:4" in err and "rounds" in err


@pytest.mark.parametrize("cores", [1, 2])
def test_sigterm_to_a_background_sweep_saves_the_round_and_its_session(tmp_path, cores):
    """A sweep started as a shell's background job ignores SIGINT; SIGTERM (or SIGINT) to its processes still ends
    the round as an interruption: optimizer.state saved, the session written to provenance.json with its CPU time;
    with a pool of workers (cores 2), no worker goes on to the next queued run."""
    import os
    import signal
    import subprocess
    import sys
    import time

    spec = write(tmp_path / "tiny.scone", TINY.replace("values = [2 4 6]", "values = [4 5 6 7]")
                 .replace("random_seeds = [1 2]", "random_seeds = [1]").replace("max_generations = 2",
                                                                                "max_generations = 200"))
    folder = tmp_path / "out"
    ignore = lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)  # noqa: E731 - as bash does for `cmd &`
    p = subprocess.Popen([sys.executable, "-m", "scone_py.cli", "sweep", str(spec), "-o", str(folder), "--cores",
                          str(cores)], preexec_fn=ignore, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                         start_new_session=True)
    history = None
    deadline = time.time() + 300
    while time.time() < deadline:
        found = list(folder.glob("runs/*/round1/*/history.txt"))
        if found and len(found[0].read_text().splitlines()) >= 3:  # two generations done
            history = found[0]
            break
        time.sleep(0.5)
    assert history is not None, "the sweep did not start"
    started = {d.name for d in folder.glob("runs/*")}
    os.killpg(p.pid, signal.SIGTERM)  # the sweep and its pool workers, as `kill -TERM -- -PGID` does
    out, _ = p.communicate(timeout=120)
    assert p.returncode == 130, out
    assert "Traceback" not in out, out
    time.sleep(2)
    assert {d.name for d in folder.glob("runs/*")} == started  # no worker went on to the next queued run
    round_dir = history.parent.parent
    session = json.loads((round_dir / "provenance.json").read_text())["sessions"][-1]
    assert session["outcome"] == "interrupted" and session["cpu_seconds"] > 0
    assert (history.parent / "optimizer.state").is_file()


def test_a_fit_over_part_of_the_swept_range(tmp_path):
    """Fit { ... x_min = 4 }: seed 001's ankle moment and power lines over 1-7 N m/deg; the sweep keeps the range
    and passes it to the fit (report.fit_rows, tested in test_report.py)."""
    spec = load_spec(write(tmp_path / "tiny.scone", TINY.replace("Fit { y = fitness degree = 1 }",
                                                                 "Fit { y = fitness degree = 1 x_min = 4 }")))
    assert [(f["y"], f["x_min"], f["x_max"]) for f in spec.fits] == [("measure.Effort", None, None),
                                                                     ("fitness", 4.0, None)]


def test_a_fit_without_x_is_over_the_vary_with_several_values(tmp_path):
    """Seed 004's sweep files set the weakness by a Vary with one value (strength = [0.2]) before the stiffness Vary:
    a Fit that names no x is over the stiffness (the first Vary with more than one numeric value), as is the default
    fit; with x named, the named Vary."""
    strength = ('\tVary { name = strength property = "CmaOptimizer.SimulationObjective.ModelMuJoCo.Properties.'
                'soleus_r.max_isometric_force.factor" values = [0.2] }\n')
    text = TINY.replace("\tVary {", strength + "\tVary {", 1)
    spec = load_spec(write(tmp_path / "tiny.scone", text))
    assert [v[0] for v in spec.varied] == ["strength", "stiffness"]
    assert [f["x"] for f in spec.fits] == ["stiffness", "stiffness"]
    bare = text.replace("\tFit { y = measure.Effort degree = 2 use = all }\n", "").replace(
        "\tFit { y = fitness degree = 1 }\n", "")
    assert [(f["x"], f["y"]) for f in load_spec(write(tmp_path / "bare.scone", bare)).fits] == [
        ("stiffness", "cost_of_transport")]
    named = text.replace("Fit { y = fitness degree = 1 }", "Fit { x = strength y = fitness degree = 1 }")
    assert [f["x"] for f in load_spec(write(tmp_path / "named.scone", named)).fits] == ["stiffness", "strength"]


def test_status_says_where_an_interrupted_sweep_stands(tmp_path, monkeypatch, capsys):
    """scone-py sweep FILE --status (nothing runs): the tiny sweep (2 generations a round) interrupted in round 2 of
    its second run: run 1's rounds finished with 2 generations each, run 2's round 2 interrupted after 1; the cap
    leaves 1 + 2 x 4 rounds' generations to go (the interrupted round's 1 and the 4 pending rounds' 2), priced at
    the core-seconds a generation of the rounds whose CPU time is recorded."""
    text = TINY.replace("values = [2 4 6]", "values = [2 4]")
    spec = load_spec(write(tmp_path / "tiny.scone", text))
    interrupt_at(monkeypatch, 8)
    folder = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, folder, cores=1, log=lambda m: None)
    from scone_py.studies.sweep import sweep_status

    st = sweep_status(spec, folder)
    states = [(r["run"], r["round"], r["state"], r["generations"]) for r in st["rounds"]]
    assert states[:4] == [("stiffness=2_seed1", 1, "finished", 2), ("stiffness=2_seed1", 2, "finished", 2),
                          ("stiffness=2_seed2", 1, "finished", 2), ("stiffness=2_seed2", 2, "interrupted", 1)]
    assert all(s == "pending" and g == 0 for _, _, s, g in states[4:]) and len(states) == 8
    assert st["cap"] == 2 and st["remaining_generations"] == 1 + 4 * 2 and st["generations"] == 7
    rate = sum(r["core_hours"] for r in st["rounds"]) * 3600 / 7
    assert st["core_seconds_per_generation"] == pytest.approx(rate)
    assert st["remaining_core_hours"] == pytest.approx(9 * rate / 3600)
    from scone_py.cli import main

    assert main(["sweep", str(tmp_path / "tiny.scone"), "-o", str(folder), "--status"]) == 0
    out = capsys.readouterr().out
    assert "3 of 8 rounds finished; 7 generations" in out and "9 to go" in out


def test_chain_stop_on_fall_starts_no_level_after_one_that_falls(tmp_path):
    """chain = along_values with chain_stop_on_fall = 1: the first level's GaitMeasure ends every simulation at once
    (termination_height 1.5: the centre of mass is below 1.5 times its initial height from the start), so its final
    best falls; the second and third levels are not started, reported with the level where the chain stopped and its
    fall time. Without the key the later levels start (from the falling gait)."""
    gait = "CmaOptimizer.SimulationObjective.CompositeMeasure.GaitMeasure.termination_height"
    base = (TINY.replace("random_seeds = [1 2]", "random_seeds = [1]")
            .replace("rounds = 2", "rounds = 1 chain = along_values chain_stop_on_fall = 1")
            .replace(f"property = {STIFFNESS} values = [2 4 6]", f"property = {gait} values = [1.5 0.85 0.9]")
            .replace("\tFit { y = measure.Effort degree = 2 use = all }\n", "")
            .replace("\tFit { y = fitness degree = 1 }\n", "")
            .replace("CmaOptimizer.max_generations = 2", "CmaOptimizer.max_generations = 1"))
    spec = load_spec(write(tmp_path / "tiny.scone", base))
    assert spec.chain_stop_on_fall
    folder = tmp_path / "out"
    out = run_sweep(spec, folder, cores=1, log=lambda m: None)
    first = json.loads((folder / "runs" / "stiffness=1.5_seed1" / "summary.json").read_text())
    assert first["fell"] and first["sim_time"] < 0.5
    assert out["finished"] == 1 and [run for run, _ in out["failed"]] == ["stiffness=0.85_seed1", "stiffness=0.9_seed1"]
    for _, message in out["failed"]:  # the level after the falling one, and every later one
        assert message.startswith("not started: the chain stopped at stiffness = 1.5, whose best gait falls at")
        assert message.endswith("(chain_stop_on_fall)")
    assert results_folder(folder / "runs" / "stiffness=0.85_seed1" / "round1") is None
    without = load_spec(write(tmp_path / "tiny2.scone", base.replace(" chain_stop_on_fall = 1", "")))
    again = run_sweep(without, folder, cores=1, log=lambda m: None)
    assert again["finished"] == 3, again["failed"]


def test_chain_stop_on_fall_needs_along_values(tmp_path):
    text = TINY.replace("rounds = 2", "rounds = 2 chain_stop_on_fall = 1")
    with pytest.raises(SconeError) as e:
        load_spec(write(tmp_path / "tiny.scone", text))
    assert "needs chain = along_values" in e.value.message and e.value.loc.line == 4


def test_chain_from_best_seed_starts_every_seed_from_the_best_of_the_previous_level(tmp_path):
    """chain = along_values, chain_from = best_seed (seed 002's chains with several seeds): both seeds of the second
    level start from the final best .par of whichever seed of the first level has the lower final fitness."""
    text = (TINY.replace("values = [2 4 6]", "values = [2 4]")
            .replace("rounds = 2", "rounds = 1 chain = along_values chain_from = best_seed")
            .replace("\tFit { y = measure.Effort degree = 2 use = all }\n", "")
            .replace("\tFit { y = fitness degree = 1 }\n", "")
            .replace("CmaOptimizer.max_generations = 2", "CmaOptimizer.max_generations = 1"))
    spec = load_spec(write(tmp_path / "tiny.scone", text))
    assert spec.chain_from == "best_seed"
    folder = tmp_path / "out"
    assert run_sweep(spec, folder, cores=1, log=lambda m: None)["finished"] == 4
    firsts = {k: json.loads((folder / "runs" / f"stiffness=2_seed{k}" / "summary.json").read_text()) for k in (1, 2)}
    assert firsts[1]["fitness"] != firsts[2]["fitness"]  # the choice matters
    best = min((1, 2), key=lambda k: firsts[k]["fitness"])
    start = best_par(results_folder(folder / "runs" / f"stiffness=2_seed{best}" / "round1")).resolve()
    for k in (1, 2):
        config = (results_folder(folder / "runs" / f"stiffness=4_seed{k}" / "round1") / "config.scone").read_text()
        assert f'file = "{start}"' in config


def test_chain_from_needs_along_values(tmp_path):
    with pytest.raises(SconeError) as e:
        load_spec(write(tmp_path / "tiny.scone", TINY.replace("rounds = 2", "rounds = 2 chain_from = best_seed")))
    assert "chain_from needs chain = along_values" in e.value.message


def test_a_round_stopped_by_an_error_is_reported_then_resumed_with_retry_errors(tmp_path, monkeypatch, capsys):
    """Seed 001's stiffness 3 seed 1 stopped at generation 219 with one diverged sample (max_errors = 0). Run
    again, the sweep reports the round as failed and names --retry-errors; with it (spec.retry_errors) the round
    resumes from its saved state at the generation that failed, and the run finishes."""
    one = TINY.replace("values = [2 4 6]", "values = [4]").replace("random_seeds = [1 2]", "random_seeds = [1]")
    spec = load_spec(write(tmp_path / "tiny.scone", one))
    real = cmaes.evaluate_population
    calls = []

    def diverging_once(config, values, threads, **kw):
        calls.append(1)
        f, messages = real(config, values, threads, **kw)
        if len(calls) == 2:  # generation 1 of round 1: one sample "diverges"
            f[0], messages[0] = float("nan"), "simulation became numerically unstable at t = 0.300 s"
        return f, messages

    monkeypatch.setattr(cmaes, "evaluate_population", diverging_once)
    folder = tmp_path / "out"
    out = run_sweep(spec, folder, cores=1, log=lambda m: None)
    assert out["finished"] == 0 and len(out["failed"]) == 1
    round1 = results_folder(folder / "runs" / "stiffness=4_seed1" / "round1")
    assert "stopped with an error: errors found in 1 of 4 evaluations (0 allowed)" in \
        (round1 / "optimization.log").read_text()
    again = run_sweep(spec, folder, cores=1, log=lambda m: None)  # without the option: still reported
    assert again["finished"] == 0 and "--retry-errors" in again["failed"][0][1]
    from scone_py.cli import main

    capsys.readouterr()
    assert main(["sweep", str(tmp_path / "tiny.scone"), "-o", str(folder), "--status"]) == 0
    out = capsys.readouterr().out
    assert "error" in out and "1 round(s) stopped with an error" in out and "--retry-errors" in out
    spec.retry_errors = True
    out = run_sweep(spec, folder, cores=1, log=lambda m: None)
    assert out["finished"] == 1 and out["failed"] == []
    assert "resuming at generation 1" in (round1 / "optimization.log").read_text()
    assert int(rows(folder)[0]["generations"]) == 2 + 2


def test_the_command_line_passes_retry_errors_to_the_sweep(tmp_path, monkeypatch, capsys):
    """scone-py sweep FILE --retry-errors sets the spec's retry_errors (without it: not set)."""
    import scone_py.studies.sweep as sweep_module
    from scone_py.cli import main

    seen = []

    def fake_run_sweep(spec, *args, **kw):
        seen.append(spec.retry_errors)
        return {"folder": tmp_path, "runs": 0, "finished": 0, "failed": [], "summary": tmp_path / "summary.csv",
                "fits": [], "plots": []}

    monkeypatch.setattr(sweep_module, "run_sweep", fake_run_sweep)
    spec = write(tmp_path / "tiny.scone", TINY)
    assert main(["sweep", str(spec), "--retry-errors"]) == 0
    assert main(["sweep", str(spec)]) == 0
    assert seen == [True, False]


def _pool_share(spec, run, runs_dir):
    """A pool worker's view of its core share while it runs a task (test_a_pool_shares_its_cores...)."""
    from scone_py.optim import cores

    return {"cores": cores.SHARE.cores, "active": cores.SHARE.active.value, "threads": cores.threads_now(1)}


def test_a_pool_shares_its_cores_among_the_runs_under_way(tmp_path):
    """In the local pool every worker knows the pool's cores and counts its run while it runs, so that a generation
    of a run still under way takes the cores of those finished (scone_py.optim.cores)."""
    spec = load_spec(write(tmp_path / "tiny.scone", TINY))
    rows = []
    LocalBackend(2, 1, log=lambda m: None).run_all(_pool_share, spec, spec.runs()[:3], tmp_path, 0,
                                                   lambda run, row, error, attempt: rows.append((row, error)))
    assert [e for _, e in rows] == [None] * 3
    for row, _ in rows:
        assert row["cores"] == 2 and 1 <= row["active"] <= 2 and row["threads"] == 2 // row["active"]


def _pool_signals(spec, run, runs_dir):
    """A pool worker's signal handlers: between runs, in a run (sweep.execute_run's), after it."""
    import signal

    from scone_py.studies import sweep

    def names():
        return [getattr(h, "__name__", str(h)) for h in map(signal.getsignal, (signal.SIGINT, signal.SIGTERM))]

    idle = names()
    sweep.stop_on_signals()
    running = names()
    alarm = getattr(signal.getsignal(signal.SIGALRM), "__name__", None)
    sweep.idle_in_pool()
    return {"idle": idle, "running": running, "after": names(), "alarm": (alarm, signal.getsignal(signal.SIGALRM))}


def test_an_idle_pool_worker_leaves_ctrl_c_to_the_sweep(tmp_path):
    """Ctrl-C reaches every process of the terminal's group: a pool worker between runs ignores it (the sweep's
    process ends the pool; no traceback from each idle worker), a worker in a run saves its round on it."""
    import signal

    spec = load_spec(write(tmp_path / "tiny.scone", TINY))
    rows = []
    LocalBackend(2, 1, log=lambda m: None).run_all(_pool_signals, spec, spec.runs()[:2], tmp_path, 0,
                                                   lambda run, row, error, attempt: rows.append((row, error)))
    assert [e for _, e in rows] == [None, None]
    for row, _ in rows:
        assert row["idle"][0] == row["after"][0] == str(signal.SIG_IGN)
        assert row["running"] == ["default_int_handler", "raise_interrupt"]
        assert row["after"][1] == str(signal.SIG_DFL)
        assert row["alarm"] == ("raise_interrupt", signal.SIG_IGN)  # core.signals' re-delivery: armed, then dropped


def test_the_command_line_runs_several_sweep_files_in_turn(tmp_path, monkeypatch, capsys):
    """scone-py sweep A B runs A's sweep, then B's (each in its own folder beside its file), after loading both: a
    mistake in B stops the command before A runs; an interruption stops the sweeps after it; -o and --json take
    one sweep file (located errors, no traceback)."""
    import scone_py.studies.sweep as sweep_module
    from scone_py.cli import main

    order = []

    def fake_run_sweep(spec, output, *args, **kw):
        order.append(spec.file.name)
        if spec.file.name == "stop.sweep":
            raise KeyboardInterrupt
        return {"folder": tmp_path, "runs": 0, "finished": 0, "failed": [], "summary": tmp_path / "summary.csv",
                "fits": [], "plots": []}

    monkeypatch.setattr(sweep_module, "run_sweep", fake_run_sweep)
    a, b = write(tmp_path / "a.sweep", TINY), write(tmp_path / "b.sweep", TINY)
    assert main(["sweep", str(a), str(b)]) == 0
    assert order == ["a.sweep", "b.sweep"]
    assert "sweep 2 of 2: " in capsys.readouterr().out
    bad = write(tmp_path / "bad.sweep", TINY.replace("rounds = 2", "rounds = two"))
    assert main(["sweep", str(a), str(bad)]) != 0
    assert order == ["a.sweep", "b.sweep"] and f"{bad}:4" in capsys.readouterr().err
    stop = write(tmp_path / "stop.sweep", TINY)
    assert main(["sweep", str(stop), str(a)]) == 130
    assert order[-1] == "stop.sweep"
    for option in (["-o", str(tmp_path / "out")], ["--json"]):
        assert main(["sweep", str(a), str(b), *option]) != 0
        err = capsys.readouterr().err
        assert "takes one sweep file" in err and "Traceback" not in err


def test_provenance_records_the_packages_own_files_not_the_sweeps(tmp_path):
    """code_state: HEAD, and dirty only where the package's own files (scone_py/, grammar/, pyproject.toml) differ
    from it. A running sweep rewrites its tracked manifest and history files, and a study's scenario is copied into
    each results folder, so neither makes the code dirty; outside a source checkout of the package both are None."""
    import shutil
    import subprocess

    from scone_py.studies.provenance import code_state

    if shutil.which("git") is None:
        pytest.skip("git is not installed")
    repo = tmp_path / "repo"
    for rel in ("pyproject.toml", "scone_py/kernel.py", "grammar/scone.lark", "scenarios/study/manifest.json"):
        write(repo / rel, "1\n")

    def git(*args):
        subprocess.run(["git", "-C", str(repo), *args], check=True, capture_output=True,
                       env={"GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t", "GIT_COMMITTER_NAME": "t",
                            "GIT_COMMITTER_EMAIL": "t@t", "HOME": str(tmp_path), "PATH": os.environ["PATH"]})

    git("init", "-q")
    git("add", ".")
    git("commit", "-q", "-m", "start")
    head = subprocess.run(["git", "-C", str(repo), "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
    assert code_state(repo) == (head, False)
    (repo / "scenarios" / "study" / "manifest.json").write_text("2\n")  # what a running sweep writes
    assert code_state(repo) == (head, False)
    (repo / "grammar" / "scone.lark").write_text("2\n")
    assert code_state(repo) == (head, True)
    assert code_state(tmp_path / "elsewhere") == (None, None)
    # an installed copy inside another repository (a virtual environment in a project): not the package's checkout
    assert code_state(repo / "scenarios") == (None, None)
