"""Diverged simulations simulated again at a finer integration step (scone_py.simulation.refine): the optimiser's
population and `evaluate` of one .par both give a set that diverges at the plant's fixed step the fitness of a run
at a quarter of that step, to the last bit; a set that diverges at every step is an error naming each step.

The case that made this necessary (seed 001's study, stiffness 3 seed 1, generation 219, measured 2026-12-24): one
of 17 samples had its left foot whipped into the ground at ~3 m/s, diverged at t = 9.230 s with the 0.5 ms step
and stopped the run (max_errors = 0); at 0.25 ms and 0.125 ms it falls at 7.98 s and 7.38 s, finite fitness."""
from __future__ import annotations

import numpy as np

from scone_py.api import evaluate
from scone_py.core.parfile import read_par
from scone_py.optim.cmaes import evaluate_population, start_folder
from scone_py.scenario.init import values_from_par
from scone_py.scenario.load import load_scenario
from scone_py.simulation.refine import MAX_REFINEMENTS, REFINEMENT, resimulate, run_refining
from tests.conftest import REPO

GAIT = REPO / "scenarios" / "gait"
RS2 = GAIT / "H0918v3_RS2.scone"
PAR = GAIT / "init" / "H0918v3_RS2.par"
MODEL = "CmaOptimizer.SimulationObjective.ModelMuJoCo"
#: Simbody's explicit friction law at a 2.5 ms step: diverges at t = 0.025 s (measured); at 0.625 ms it walks
DIVERGING = [f"{MODEL}.friction_integration=explicit", f"{MODEL}.integration_step=0.0025",
             "CmaOptimizer.SimulationObjective.max_duration=1"]


def _at_quarter_step(overrides):
    """The overrides with the diverging 2.5 ms step replaced by 0.625 ms (a direct run at the first finer step)."""
    return [o if "integration_step" not in o else f"{MODEL}.integration_step=0.000625" for o in overrides]


def _point():
    sc = load_scenario(RS2)
    return dict(zip(sc.params.names(), values_from_par(sc.params, read_par(PAR)).values))


def test_evaluate_resimulates_a_diverged_par_at_a_quarter_step(tmp_path):
    quarter = _at_quarter_step(DIVERGING)
    direct = evaluate(RS2, PAR, overrides=quarter, record=False)
    assert np.isfinite(direct.fitness) and direct.error is None
    refined = evaluate(RS2, PAR, overrides=DIVERGING, record=False)
    assert refined.error is None
    assert refined.fitness == direct.fitness
    assert refined.sim_time == direct.sim_time == 1.0 and refined.distance == direct.distance
    note = [w for w in refined.warnings if "simulated again" in w]
    assert len(note) == 1 and "with a 2.5 ms integration step" in note[0] and "0.625 ms" in note[0]


def test_population_sets_that_diverge_get_the_finer_steps_fitness(tmp_path):
    """evaluate_population reads the config.scone of a results folder: one made as the optimiser makes it."""
    folder = start_folder(load_scenario(RS2, overrides=DIVERGING), tmp_path, "run")
    point = _point()
    f, messages = evaluate_population(folder / "config.scone", [point, point], threads=1)
    quarter = evaluate(RS2, PAR, overrides=_at_quarter_step(DIVERGING), record=False)
    assert list(f) == [quarter.fitness, quarter.fitness]
    assert all(m is not None and m.startswith("simulation became numerically unstable") for m in messages)


class _Fake:
    """A stand-in BatchSimulation that diverges at every step coarser than ``stable_below`` [s]."""

    def __init__(self, n, step, stable_below):
        self.plant = type("P", (), {"dt": step})()
        self.n, self.ok = n, step < stable_below

    def run(self):
        pass

    def fitness(self):
        return np.full(self.n, 1.5 if self.ok else np.nan)

    def errors(self):
        return [None if self.ok else "simulation became numerically unstable at t = 1.000 s"] * self.n


def test_a_set_that_diverges_at_every_step_is_an_error_naming_each_step():
    made = []

    def make(values, step):
        made.append(step)
        return _Fake(len(values), 0.001 if step is None else step, stable_below=0.0)

    f, e, _, step, note = resimulate(make, {}, 0.001, "simulation became numerically unstable at t = 1.000 s")
    assert np.isnan(f) and step == 0.001 / REFINEMENT ** MAX_REFINEMENTS
    assert made == [0.001 / 4, 0.001 / 16]
    assert e.startswith("simulation became numerically unstable at t = 1.000 s with a 1 ms integration step")
    assert "0.0625 ms" in e and note.count("simulated again") == MAX_REFINEMENTS


def test_run_refining_resimulates_only_the_failed_sets_and_stops_at_the_first_finite_step():
    made = []

    class Mixed(_Fake):
        def fitness(self):
            return np.array([2.0, np.nan, 3.0]) if self.n == 3 else super().fitness()

        def errors(self):
            return [None, "simulation became numerically unstable at t = 0.500 s", None] if self.n == 3 \
                else super().errors()

    def make(values, step):
        made.append((len(values), step))
        if step is None:
            return Mixed(3, 0.0005, stable_below=0.0)
        return _Fake(len(values), step, stable_below=0.0002)

    r = run_refining(make, [{}, {}, {}])
    assert made == [(3, None), (1, 0.000125)]
    assert list(r.fitness) == [2.0, 1.5, 3.0] and r.errors == [None, None, None]
    assert [x.plant.dt for x in r.sims] == [0.0005, 0.000125, 0.0005] and list(r.notes) == [1]
    assert r.notes[1].startswith("simulation became numerically unstable at t = 0.500 s with a 0.5 ms integration")


def test_the_seed001_sample_that_stopped_its_run_now_falls_at_7_38_s():
    """data/seed001_stiffness3_gen219_sample9.par: sample 9 of generation 219 of seed 001's stiffness 3 seed 1
    (recovered by rewinding the run's saved generator; scone-py's own output). Measured 2026-12-24: with the 0.5 ms
    step MuJoCo finds it unstable at t = 9.230 s; the plant's speed bound (kernels.MAX_SPEED) flags it at 9.100 s,
    its left ankle turning at 1835 rad/s; at 0.125 ms it falls at 7.380 s, fitness 2.9646962e8."""
    study = REPO / "scenarios" / "studies" / "afo_stiffness_pf_weakness" / "pf_weakness_afo.scone"
    par = REPO / "tests" / "simulation" / "data" / "seed001_stiffness3_gen219_sample9.par"
    r = evaluate(study, par, overrides=[f"{MODEL}.LinearAfo.stiffness=3"], record=False)
    assert r.error is None and r.fell and abs(r.sim_time - 7.38) < 1e-9
    assert abs(r.fitness - 2.9646962e8) / 2.9646962e8 < 1e-6
    assert any("numerically unstable at t = 9.100 s with a 0.5 ms integration step" in w for w in r.warnings)


def test_noise_trials_resimulate_a_diverged_trial():
    """The robustness check gives a trial that diverges at the plant's step the end time of its finer re-run: with
    the diverging settings every trial diverges at 2.5 ms and is simulated again at 0.625 ms."""
    from scone_py.api import noise_trials

    quarter = _at_quarter_step(DIVERGING)
    direct = noise_trials(RS2, PAR, 2, overrides=quarter, jobs=1)
    refined = noise_trials(RS2, PAR, 2, overrides=DIVERGING, jobs=1)
    assert refined["end_times"] == direct["end_times"] and direct["resimulated"] == []
    assert len(refined["resimulated"]) == 2 and all("0.625 ms" in n for n in refined["resimulated"])


def test_a_blow_up_below_mujocos_own_bound_is_caught_by_the_speed_bound():
    """Explicit friction and contact damping at 2.5 ms throw the model forward at ~900 m/s within 0.02 s, far
    below MuJoCo's 1e10 reset bound; before the plant's speed bound (1e3 rad/s or m/s) the gait measure scored it as
    a fall (fitness 1.0207014e8, "distance 17.986 m"). Now it diverges at 0.015 s and is simulated again at
    0.625 ms, which gives the fitness of a direct run at that step."""
    explicit = DIVERGING + [f"{MODEL}.contact_damping=explicit"]
    refined = evaluate(RS2, PAR, overrides=explicit, record=False)
    quarter = evaluate(RS2, PAR, overrides=_at_quarter_step(explicit), record=False)
    assert refined.fitness == quarter.fitness and refined.sim_time == quarter.sim_time
    assert any("numerically unstable at t = 0.015 s with a 2.5 ms" in w for w in refined.warnings)


def test_the_optimisation_log_says_which_sample_was_simulated_again(tmp_path, monkeypatch):
    """A population in which sample 2 was re-simulated at a finer step: the run goes on (not an error), its log
    names the sample and its note, and the generation's line counts it."""
    from scone_py.optim import cmaes
    from scone_py.optim.run import optimize

    real = cmaes.evaluate_population
    note = "simulation became numerically unstable at t = 0.100 s with a 0.5 ms integration step; ..."

    def with_a_note(config, values, threads, **kw):
        f, messages = real(config, values, threads, **kw)
        messages[2] = note
        return f, messages

    monkeypatch.setattr(cmaes, "evaluate_population", with_a_note)
    res = optimize(RS2, overrides=["CmaOptimizer.SimulationObjective.max_duration=0.2", "CmaOptimizer.lambda=4",
                                   "CmaOptimizer.max_generations=1"], output_root=tmp_path, jobs=1,
                   log=lambda m: 0)
    log = (res.folder / "optimization.log").read_text()
    assert not res.error and f"generation 0, sample 2: {note}" in log
    assert "0 error(s); 1 simulated again at a finer step;" in log


def test_a_sample_that_diverges_at_every_step_is_an_error_naming_the_steps():
    """data/seed001_stiffness3_seed3_gen229_sample16.par (seed 001, stiffness 3 seed 3, generation 229, recovered
    as the other): its initial offsets leave the left foot slipping and the right ankle far dorsiflexed against the
    AFO; the left ankle's speed then grows exponentially at every step (measured 2026-12-24: unstable at 0.060 s
    with 0.5 ms, at 0.010 s with 0.125 and 0.03125 ms). An evaluation error, as SCONE's max_errors counts; without
    the AFO's spring, with the exponential friction scheme, or with the friction read from the normal force applied
    (friction_normal_force = clamped) it simulates and falls (1.17, 1.14 and 1.12 s). The growth is Simbody's
    friction law's: a left-foot sphere leaving the ground faster than 1 / (1.5 c) while still in it has a negative
    Hunt-Crossley force, no normal force, and a friction of mu times that negative force that pushes its slip on
    (test_friction_integration.py; docs/models.md)."""
    study = REPO / "scenarios" / "studies" / "afo_stiffness_pf_weakness" / "pf_weakness_afo.scone"
    par = REPO / "tests" / "simulation" / "data" / "seed001_stiffness3_seed3_gen229_sample16.par"
    r = evaluate(study, par, overrides=[f"{MODEL}.LinearAfo.stiffness=3"], record=False)
    assert np.isnan(r.fitness) and r.error == "simulation became numerically unstable at t = 0.010 s"
    note = next(w for w in r.warnings if "simulated again" in w)
    assert note.startswith("simulation became numerically unstable at t = 0.060 s with a 0.5 ms integration step")
    assert "0.125 ms" in note and "0.03125 ms" in note
    for fix, fell_at in ((f"{MODEL}.LinearAfo.stiffness=0", 1.17), (f"{MODEL}.friction_integration=exponential",
                                                                    1.14), (f"{MODEL}.friction_normal_force=clamped",
                                                                            1.12)):
        other = evaluate(study, par, overrides=[f"{MODEL}.LinearAfo.stiffness=3", fix], record=False)
        assert other.error is None and other.fell and abs(other.sim_time - fell_at) < 1e-9
