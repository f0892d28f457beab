"""CMA-ES runs: results folder, exact re-evaluation, determinism, resume (short runs of the shipped RS2 gait)."""
from __future__ import annotations

import shutil

import numpy as np
import pytest

from scone_py.cli import main
from scone_py.optim.cmaes import reflect
from scone_py.optim.run import optimize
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
    return optimize(SCENARIO, overrides=SHORT, output_root=tmp_path_factory.mktemp("res"), jobs=1,
                    log=lambda m: 0).folder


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
    again = optimize(SCENARIO, overrides=SHORT, output_root=tmp_path / "a", jobs=2, log=lambda m: 0).folder
    assert history(again) == history(run)
    one = optimize(SCENARIO, overrides=[SHORT[0], "CmaOptimizer.max_generations=1"], output_root=tmp_path / "b",
                   jobs=1, log=lambda m: 0).folder
    # continue the interrupted run to two generations
    cfg = one / "config.scone"
    cfg.write_text(cfg.read_text().replace("max_generations = 1", "max_generations = 2"))
    resumed = optimize(None, resume=one, jobs=1, log=lambda m: 0).folder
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
    assert lines[1] == "version=1" and lines[5] == "endheader"
    assert lines[6].startswith("time\tpelvis_tx\tpelvis_tx_u\tpelvis_tx_acc")
    assert len(lines) == 7 + 31  # header, column names, a row at t = 0 and every 10 ms (100 Hz) of 0.3 s
    from scone_py.analysis.storage import read_sto

    data = read_sto(sto)
    for name in ("pelvis_tilt_u", "knee_angle_r_acc", "soleus_r.excitation", "soleus_r.fiber_length_norm",
                 "soleus_r.force", "soleus_r.mtu_length", "leg0_l.grf_norm_y", "leg1_r.cop_x", "leg0_l.state",
                 "com_x", "com_vel_x", "knee_angle_r.limit_torque", "soleus_r.reflex"):
        assert name in data, name
    assert data["time"][1] == pytest.approx(0.01)


def _rows(folder):
    return [line.split("\t") for line in (folder / "history.txt").read_text().splitlines()]


def test_history_has_scones_five_columns_and_the_log_records_the_versions(run):
    rows = _rows(run)
    assert rows[0] == ["generation", "best_fitness", "median_fitness", "predicted_fitness", "fitness_progress"]
    assert all(len(r) == 5 for r in rows)
    log = (run / "optimization.log").read_text()
    assert "versions: scone-py" in log and "mujoco" in log and "stopped: maximum number of generations (2)" in log
    assert (run / "config.scone").read_text().startswith("# written by scone-py")


@pytest.mark.parametrize("extra, generations, reason", [
    (["CmaOptimizer.min_progress=1e9", "CmaOptimizer.min_progress_samples=2"], 2, "below min_progress"),
    (["CmaOptimizer.target_fitness=1e9"], 1, "target fitness"),
])
def test_stop_conditions_end_the_run(tmp_path, extra, generations, reason):
    res = optimize(SCENARIO, overrides=[SHORT[0], "CmaOptimizer.max_generations=5"] + extra, output_root=tmp_path,
                   jobs=1, log=lambda m: 0)
    assert res.generations == generations and reason in res.stop_reason and not res.error
    assert len(_rows(res.folder)) == 1 + generations


def test_failed_evaluations_beyond_max_errors_stop_the_run_with_an_error(tmp_path, monkeypatch):
    from scone_py.simulation import batch as simulation

    real = simulation.BatchSimulation.fitness

    def one_fails(self):
        f = real(self)
        f[0] = np.nan
        return f

    monkeypatch.setattr(simulation.BatchSimulation, "fitness", one_fails)
    res = optimize(SCENARIO, overrides=SHORT, output_root=tmp_path / "a", jobs=1, log=lambda m: 0)
    assert res.error and res.generations == 0 and "errors found in 1 of 15 evaluations (0 allowed)" in res.stop_reason
    allowed = optimize(SCENARIO, overrides=SHORT + ["CmaOptimizer.max_errors=1"], output_root=tmp_path / "b",
                       jobs=1, log=lambda m: 0)
    assert not allowed.error and allowed.generations == 2
    negative = optimize(SCENARIO, overrides=SHORT + ["CmaOptimizer.max_errors=-14"], output_root=tmp_path / "c",
                        jobs=1, log=lambda m: 0)  # lambda 15 - 14 = 1 allowed
    assert not negative.error


def test_par_clean_up_keeps_files_that_improved_enough(tmp_path):
    from types import SimpleNamespace

    from scone_py.optim.cmaes import OptimizerState, _write_par

    sc = SimpleNamespace(params=[SimpleNamespace(name="a")])
    es = SimpleNamespace(mean=[0.5], stds=[0.1])
    state = OptimizerState(es)
    lo, hi = np.array([0.0]), np.array([1.0])
    for g, best in enumerate([10.0, 9.9, 9.85, 5.0]):  # 1% then 0.5%: the middle file (9.9) goes; then 49%
        _write_par(tmp_path, state, sc, g, best, best + 1, np.array([0.5]), es, lo, hi, 0.05, True,
                   lambda m, echo=True: None)
    assert sorted(p.name for p in tmp_path.glob("*.par")) == [
        "0000_11.000_10.000.par", "0002_10.850_9.850.par", "0003_6.000_5.000.par"]


def test_evaluate_json_has_the_documented_keys_and_overrides_reach_the_simulation(run, capsys):
    import json

    par = sorted(run.glob("*.par"))[-1]
    assert main(["evaluate", str(par), "--json", "CmaOptimizer.SimulationObjective.max_duration=0.1"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"fitness", "measures", "sim_time", "fell", "distance", "speed", "wall_time", "sto"} <= set(out)
    assert out["sim_time"] == pytest.approx(0.1)
    top = out["measures"]["CompositeMeasure"]
    assert {"raw", "weighted", "children"} <= set(top) and "Effort" in top["children"]


def test_pool_schedule_follows_spots_rule():
    from scone_py.optim.pool import schedule

    # before prediction_start every run ties (-inf): all are queued in seed order
    assert schedule([-np.inf] * 3, [False] * 3, 2) == [0, 1, 2]
    # ranked by prediction; stop once two are queued and the next one predicts worse
    assert schedule([3.0, 1.0, 2.0, 5.0], [False] * 4, 2) == [1, 2]
    # a stopped run (ranked last, +inf) ends the queue
    assert schedule([1.0, np.inf], [False, True], 3) == [0]


def test_cma_pool_runs_each_seed_as_a_cma_optimizer_would(tmp_path, capsys):
    shutil.copytree(SCENARIO.parents[1], tmp_path / "scenarios")
    pool_file = tmp_path / "scenarios" / "gait" / "pool.scone"
    pool_file.write_text(SCENARIO.read_text().replace(
        "CmaOptimizer {", "CmaPoolOptimizer {\n\toptimizations = 3\n\tconcurrent_optimizations = 2", 1))
    overrides = ["CmaPoolOptimizer.SimulationObjective.max_duration=0.3", "CmaPoolOptimizer.max_generations=2"]
    res = optimize(pool_file, overrides=overrides, output_root=tmp_path / "res", jobs=2, log=lambda m: 0)
    subs = sorted(p for p in res.folder.iterdir() if p.is_dir())
    assert [p.name.rsplit(".", 1)[-1] for p in subs] == ["R1", "R2", "R3"]
    assert all(len(history(p)) == 2 for p in subs) and not res.error
    assert res.best == min(min(r[1] for r in history(p)) for p in subs)
    # the pool's run with seed 2 is the CmaOptimizer run with random_seed = 2
    alone = optimize(SCENARIO, overrides=SHORT + ["CmaOptimizer.random_seed=2"], output_root=tmp_path / "alone",
                     jobs=1, log=lambda m: 0).folder
    assert history(alone) == history(subs[1])
    # the pool's best .par re-evaluates to the pool's best fitness from the pool folder
    import json

    best_par = sorted(res.folder.glob("*.par"))[-1]
    assert main(["evaluate", str(best_par), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["fitness"] == res.best
    # interrupted after one generation per run and resumed: the same runs as the uninterrupted pool
    short = optimize(pool_file, overrides=[overrides[0], "CmaPoolOptimizer.max_generations=1"],
                     output_root=tmp_path / "short", jobs=1, log=lambda m: 0).folder
    cfg = short / "config.scone"
    cfg.write_text(cfg.read_text().replace("max_generations = 1", "max_generations = 2"))
    resumed = optimize(None, resume=short, jobs=1, log=lambda m: 0)
    assert [history(p) for p in sorted(q for q in resumed.folder.iterdir() if q.is_dir())] == [history(p) for p in subs]
    assert resumed.best == res.best


def test_a_population_split_into_batches_gives_the_same_fitness():
    from scone_py.optim.cmaes import evaluate_population
    from scone_py.scenario.load import load_scenario

    cfg = SCENARIO
    sc = load_scenario(cfg, overrides=[SHORT[0]])
    rng = np.random.default_rng(5)
    values = [{p.name: p.mean + 0.5 * p.std * rng.standard_normal() for p in sc.params} for _ in range(5)]
    whole, _ = evaluate_population(cfg, values, threads=2)
    split, _ = evaluate_population(cfg, values, threads=2, max_batch=2)
    assert np.array_equal(whole, split) and len(set(whole.tolist())) == 5


def test_scone_tutorial_4a_hyfydy_optimises_and_its_best_par_reproduces_history(scone_files, tmp_path, capsys):
    # the acceptance run of the optimizer issue: SCONE's own scenario, unedited (durations shortened by override),
    # five generations; the best .par re-evaluates to exactly the fitness history.txt recorded, also after moving
    import json

    scenario = scone_files / "Tutorials3" / "Tutorial 4a - Gait - Hyfydy.scone"
    res = optimize(scenario, overrides=["CmaOptimizer.SimulationObjective.max_duration=0.5",
                                        "CmaOptimizer.max_generations=5"], output_root=tmp_path, jobs=2,
                   log=lambda m: 0)
    names = {p.name for p in res.folder.iterdir()}
    assert {"config.scone", "history.txt", "optimization.log", "H0918v3.hfd", "InitStateH0918Gait10ActA.zml"} <= names
    rows = history(res.folder)
    assert len(rows) == 5
    best_gen, best, _ = min(rows, key=lambda r: r[1])
    moved = tmp_path / "elsewhere" / "copy"
    shutil.copytree(res.folder, moved)
    for folder in (res.folder, moved):
        par = next(folder.glob("%04d_*.par" % best_gen))
        assert main(["evaluate", str(par), "--json"]) == 0
        assert json.loads(capsys.readouterr().out)["fitness"] == best


def test_resume_from_the_command_line_takes_overrides(tmp_path):
    one = optimize(SCENARIO, overrides=[SHORT[0], "CmaOptimizer.max_generations=1"], output_root=tmp_path,
                   jobs=1, log=lambda m: 0).folder
    assert main(["optimize", "--resume", str(one), "CmaOptimizer.max_generations=2", "-q"]) == 0
    assert len(history(one)) == 2


def test_resume_refuses_an_override_its_simulations_would_ignore(tmp_path, capsys):
    """The resumed generations are simulated with the folder's config.scone: an objective override (or lambda, or the
    seed) would be silently ignored, so it is a user error naming what may change, and nothing runs."""
    one = optimize(SCENARIO, overrides=[SHORT[0], "CmaOptimizer.max_generations=1"], output_root=tmp_path,
                   jobs=1, log=lambda m: 0).folder
    before = (one / "history.txt").read_text()
    for item in ["CmaOptimizer.SimulationObjective.max_duration=5", "CmaOptimizer.lambda=4",
                 "CmaOptimizer.random_seed=7"]:
        # a user error
        assert main(["optimize", "--resume", str(one), item, "CmaOptimizer.max_generations=2", "-q"]) == 2
        err = capsys.readouterr().err
        assert f"override '{item}'" in err and "max_generations" in err and "Traceback" not in err
        assert "start a new run" in err
    assert (one / "history.txt").read_text() == before  # no generation was added


def test_pool_stops_a_run_whose_prediction_is_no_better_than_the_pool_best(tmp_path):
    """spot's predicted_fitness_condition (optimizer_pool.cpp, stop_condition.cpp): from generation
    prediction_start on, a run stops when its predicted fitness is not better than the pool's best."""
    import pickle
    from types import SimpleNamespace

    from scone_py.optim.pool import stop_if_predicted_worse

    class Run:
        def __init__(self, generation, prediction):
            self.state = SimpleNamespace(generation=generation, stop_reason=None)
            self.folder, self.prediction = tmp_path, prediction

        @property
        def stopped(self):
            return self.state.stop_reason is not None

        def predicted_fitness(self, look_ahead):
            assert look_ahead == 7
            return self.prediction

    young, promising, stale = Run(4, 9.0), Run(5, 0.99), Run(5, 1.0)
    for run in (young, promising, stale):
        stop_if_predicted_worse(run, pool_best=1.0, start=5, look_ahead=7)
    assert not young.stopped  # before prediction_start
    assert not promising.stopped  # predicts better than the pool's best
    assert stale.stopped and "predicted fitness 1" in stale.state.stop_reason  # equal is not better
    with open(tmp_path / "optimizer.state", "rb") as f:  # the stop is saved, as every stop condition is
        assert pickle.load(f).stop_reason == stale.state.stop_reason


def test_progress_reports_simulated_seconds_per_wall_second(tmp_path):
    """Issue 24 item 4: each generation's line and the progress callback say how many seconds were simulated per
    second of wall time: here 4 simulations of at most 0.2 s each, so at most 0.8 simulated s in the generation."""
    infos = []
    res = optimize(SCENARIO, overrides=["CmaOptimizer.SimulationObjective.max_duration=0.2", "CmaOptimizer.lambda=4",
                                        "CmaOptimizer.max_generations=1"], output_root=tmp_path, jobs=1,
                   log=lambda m: 0, on_generation=infos.append)
    (info,) = infos
    simulated = info["simulated_per_second"] * info["elapsed"]
    assert 0.0 < simulated <= 4 * 0.2 + 1e-9
    line = next(x for x in (res.folder / "optimization.log").read_text().splitlines() if "generation 0:" in x)
    assert line.endswith(f"{info['simulated_per_second']:.1f} simulated s per s)")
