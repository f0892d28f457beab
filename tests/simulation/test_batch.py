"""Closed-loop simulation of the shipped RS2 gait scenario: plant and reflex controller in lockstep."""
from __future__ import annotations

import numpy as np
import pytest

from scone_py.controllers import runtime as rt
from scone_py.scenario.load import load_scenario
from scone_py.simulation.batch import BatchSimulation
from tests.conftest import REPO

SCENARIO = REPO / "scenarios" / "gait" / "H0918v3_RS2.scone"


@pytest.fixture(scope="module")
def means():
    return {p.name: p.mean for p in load_scenario(SCENARIO).params}


def test_batch_members_with_equal_parameters_are_identical_and_others_differ(means):
    other = dict(means, **{"S00011.vasti.KF": 1.5})
    sim = BatchSimulation(SCENARIO, [means, means, other])
    sim.run(0.3)
    q = sim.plant.qpos
    assert np.array_equal(q[0], q[1]) and not np.array_equal(q[0], q[2])
    assert sim.time == pytest.approx(0.3)
    assert len(sim.trajectory.time) == 61  # a frame at t = 0 and one per 5 ms control step


def test_controller_drives_the_muscles_within_their_limits(means):
    sim = BatchSimulation(SCENARIO, [means])
    sim.run(0.5)
    u = sim.plant.excitation
    assert (u >= sim.amin - 1e-12).all() and (u <= 1.0).all() and u.max() > 0.05
    states = np.array(sim.trajectory.leg_state)[:, 0, :]
    # both legs have a gait state after the first step, and the states change over half a second
    assert (states[1:] != rt.UNKNOWN).all() and len(np.unique(states)) >= 2
    # the reflex set holds SCONE's 53-parameter RS2 controller: per leg 7 + 9 + 7 reflexes
    assert sim.controller.reflexes.target.size == 2 * (7 + 9 + 7)


def test_search_point_values_reach_the_reflexes(means):
    vals = dict(means, **{"S11111.soleus.KF": 2.5})
    sim = BatchSimulation(SCENARIO, [vals])
    rs = sim.controller.reflexes
    sol = [i for i in range(rs.target.size) if rs.kind[i] == 0 and rs.gain[0, i, 2] == 2.5]
    assert len(sol) == 2  # the left and right soleus force reflexes share the parameter


def test_an_unstable_simulation_drops_out_as_an_error_and_the_others_carry_on(means):
    # MuJoCo resets a simulation whose velocities stop being finite and carries on from the initial state; the
    # plant must catch that, stop stepping it and report it, while the rest of the batch is unaffected
    clean = BatchSimulation(SCENARIO, [means, means])
    clean.run(0.1)
    sim = BatchSimulation(SCENARIO, [means, means])
    sim.run(0.05)
    sim.plant.qvel[1, 3] = np.nan
    sim.run(0.05)
    assert sim.failed.tolist() == [False, True] and sim.running.tolist() == [True, False]
    assert sim.end_time[1] == pytest.approx(0.055)
    assert np.array_equal(sim.plant.qpos[0], clean.plant.qpos[0])
    f = sim.fitness()
    assert np.isfinite(f[0]) and np.isnan(f[1])
    assert sim.errors()[0] is None and "numerically unstable at t = 0.055 s" in sim.errors()[1]


def test_a_simulation_alone_and_in_a_batch_gives_the_same_fitness_to_the_last_bit(means):
    # evaluate runs one simulation, the optimizer a batch: NumPy picks summation orders from array shapes, so every
    # reduction over muscles or spheres is written out term by term. (The discriminating regression test is
    # tests/optim/test_cmaes.py's Tutorial 4a run, whose best .par re-evaluated 1 ulp away from history.txt.)
    other = dict(means, **{"S00011.vasti.KF": 1.5})
    alone = BatchSimulation(SCENARIO, [means])
    alone.run(0.4)
    batch = BatchSimulation(SCENARIO, [other, means, other, other], nthread=2)
    batch.run(0.4)
    assert alone.fitness()[0] == batch.fitness()[1]



def test_body_point_velocity_is_the_derivative_of_its_position(means):
    # a point 0.5 m above the pelvis origin (head height on the torso): MuJoCo's spatial velocity, shifted to the
    # point, against central differences of the point's position over one 0.5 ms integration step
    sim = BatchSimulation(SCENARIO, [means])
    sim.run(0.3)
    offset = np.array([0.0, 0.5, 0.0])
    p0, v0, _ = sim.body_point("pelvis", offset)
    sim.plant.excitation[:] = sim.control()
    sim.plant.step(1)
    p1, v1, w1 = sim.body_point("pelvis", offset)
    fd = (p1 - p0) / sim.plant.dt
    assert np.allclose(fd, 0.5 * (v0 + v1), atol=2e-3 * max(1.0, np.abs(fd).max()))
    assert abs(w1[0, 2] - sim.plant.qvel[0, 2]) < 1e-9  # planar: the pelvis spins about z at pelvis_tilt's rate


def test_body_measure_scores_a_point_velocity(means, tmp_path):
    import shutil

    shutil.copytree(SCENARIO.parents[1], tmp_path / "scenarios")
    sc = tmp_path / "scenarios" / "gait" / "H0918v3_RS2.scone"
    sc.write_text(sc.read_text().replace("<< ../measures/gait_walk_1ms.scone >>",
                                         "BodyMeasure { body = pelvis direction = [ 1 0 0 ] "
                                         "velocity { min = 2 max = 3 abs_penalty = 1 mode = highest } }"))
    sim = BatchSimulation(sc, [means])
    sim.run(0.2)
    vx = []
    # the walking model moves at about 1 m/s, so the penalty is 2 - (lowest forward velocity) at its highest
    sim2 = BatchSimulation(sc, [means])
    for _ in range(40):
        sim2.step()
        vx.append(sim2.body_point("pelvis", np.zeros(3))[1][0, 0])
    f = sim.fitness()[0]
    assert f == pytest.approx(2.0 - min(vx), rel=1e-9) and f > 0.5


def test_body_measure_orientation_and_angular_acceleration(means, tmp_path):
    """SCONE's orientation penalty is on the rotation vector of ori^-1 * target: for the planar pelvis, with a
    target of 10 deg about z, |10 deg - pelvis_tilt| in rad; the angular acceleration is the change of the
    angular velocity between measure samples (the 5 ms control steps)."""
    import shutil

    shutil.copytree(SCENARIO.parents[1], tmp_path / "scenarios")
    sc = tmp_path / "scenarios" / "gait" / "H0918v3_RS2.scone"
    sc.write_text(sc.read_text().replace(
        "<< ../measures/gait_walk_1ms.scone >>",
        "CompositeMeasure { BodyMeasure { name = Ori body = pelvis target_orientation = [ 0 0 10 ] "
        "orientation { max = 0 abs_penalty = 1 mode = highest } } "
        "BodyMeasure { name = AngAcc body = pelvis direction = [ 0 0 1 ] "
        "angular_acceleration { min = 0 max = 0 abs_penalty = 1 mode = highest } } }"))
    sim = BatchSimulation(sc, [means])
    tilt, omega = [sim.plant.qpos[0, 2]], [sim.plant.qvel[0, 2]]
    for _ in range(40):
        sim.step()
        tilt.append(sim.plant.qpos[0, 2])
        omega.append(sim.plant.qvel[0, 2])
    rt = {m.name: m for m in sim.measure.children}
    ori = rt["Ori"].raw(np.array([0.2]), 1.0)[0]
    assert ori == pytest.approx(max(abs(np.radians(10) - t) for t in tilt), rel=1e-9)
    alpha = np.abs(np.diff(omega)) / 0.005
    assert rt["AngAcc"].raw(np.array([0.2]), 1.0)[0] == pytest.approx(alpha.max(), rel=1e-6)


def test_activations_from_the_controller_are_its_excitations_at_the_equilibrated_start():
    """SCONE's InitializeController: equilibrate at initial_equilibration_activation (0.05), compute the controls,
    start from them. So the initial activations equal the first excitations of a simulation that starts at 0.05
    everywhere (the state file's activations ignored) from the same pose."""
    scenario = REPO / "scenarios" / "gait" / "H0918v3_RS2.scone"
    par = REPO / "scenarios" / "gait" / "init" / "H0918v3_RS2.par"
    from scone_py.scenario.init import par_point

    params = load_scenario(scenario).params
    values = par_point(params, par)
    key = "CmaOptimizer.SimulationObjective.ModelMuJoCo."
    at_05 = BatchSimulation(scenario, [values], overrides=[key + "state_init_file_ignore_activations=1",
                                                            key + "initialize_activations_from_controller=0"])
    assert np.all(at_05.plant.activation == 0.05)
    first = at_05.control()
    sim = BatchSimulation(scenario, [values], overrides=[key + "initialize_activations_from_controller=1"])
    assert np.array_equal(sim.plant.activation, first)
    assert not np.allclose(first, 0.05)
    assert sim.history.count == 1  # the sensor history restarts at the initialised state


ROBUST = ["CmaOptimizer.SimulationObjective.max_duration=1", "CmaOptimizer.SimulationObjective.robustness_trials=2"]


def test_robustness_trials_average_the_nominal_and_two_perturbed_copies(means):
    """robustness_trials = 2: each parameter set is simulated three times in the batch (itself, then copies 1 and 2
    with every parameter but the initial-state offsets times 1 + 0.005 N(0, 1), default_rng([20261215, k])); the
    fitness is the mean of the three, what the three sets simulated on their own score."""
    import scone_py
    from scone_py.simulation.batch import robustness_copies

    sc = load_scenario(SCENARIO, overrides=ROBUST)
    other = dict(means, **{"S00011.vasti.KF": 1.0})
    sim = BatchSimulation(SCENARIO, [means, other], overrides=ROBUST)
    assert sim.n_candidates == 2 and sim.plant.nsim == 6
    sim.run()
    robust = sim.fitness()
    assert robust.shape == (2,)
    copies = robustness_copies(sc, [means, other], 2)  # copy 1 of each set, then copy 2 of each
    for c, base in zip(copies, [means, other] * 2):
        assert all(c[k] == base[k] for k in c if k.endswith(".offset"))  # the initial-state offsets stay
        assert c["S00011.vasti.KF"] != base["S00011.vasti.KF"]  # the controller gains move
    rel = [abs(c[k] / means[k] - 1) for c in copies[0::2] for k in c if not k.endswith(".offset") and means[k]]
    assert 0.001 < np.median(rel) < 0.01  # about 0.5 % relative noise
    alone = BatchSimulation(SCENARIO, [means, other] + copies, overrides=ROBUST[:1])
    alone.run()
    f = alone.fitness().reshape(3, 2)
    assert np.allclose(robust, f.mean(axis=0), rtol=1e-12)
    assert not np.allclose(f[0], f[1])  # the copies score differently from the nominal sets
    # a .par re-evaluates to what the optimiser saw: evaluate simulates the same copies
    assert scone_py.evaluate(SCENARIO, values=means, overrides=ROBUST).fitness == pytest.approx(robust[0], rel=1e-12)


def test_per_parameter_set_draws_give_each_set_its_own_perturbations_reproducibly(means, tmp_path):
    """robustness_draws = per_parameter_set: copy k of a set draws from default_rng([20261215, k, values_hash(set)]):
    two sets meet different perturbations (shared draws give them the same relative ones), the same values always
    meet the same ones, and a .par written from a set re-evaluates to the fitness of that set in a batch."""
    import scone_py
    from scone_py.core.parfile import ParEntry, write_par
    from scone_py.simulation.batch import robustness_copies, values_hash

    per_set = ROBUST + ["CmaOptimizer.SimulationObjective.robustness_draws=per_parameter_set"]
    sc = load_scenario(SCENARIO, overrides=per_set)
    other = dict(means, **{"S00011.vasti.KF": 1.0})
    assert values_hash(means, sc.params) == values_hash(dict(means), sc.params) != values_hash(other, sc.params)
    key = "S00011.hamstrings.KL"  # a gain both sets share
    ratio = lambda copies: [c[key] / b[key] for c, b in zip(copies, [means, other] * 2)]
    shared = ratio(robustness_copies(load_scenario(SCENARIO, overrides=ROBUST), [means, other], 2))
    assert shared[0] == shared[1] and shared[2] == shared[3]
    mine = ratio(robustness_copies(sc, [means, other], 2))
    assert mine[0] != mine[1] and mine[2] != mine[3] and mine[0] != mine[2]
    assert robustness_copies(sc, [means, other], 2) == robustness_copies(sc, [means, other], 2)
    assert robustness_copies(sc, [other], 2) == robustness_copies(sc, [means, other], 2)[1::2]  # batch-independent
    sim = BatchSimulation(SCENARIO, [means, other], overrides=per_set)
    sim.run()
    par = tmp_path / "other.par"
    write_par(par, [ParEntry(p.name, other[p.name], other[p.name], 0.1) for p in sc.params])
    assert scone_py.evaluate(scone_py.load(SCENARIO, overrides=per_set), par=par).fitness == sim.fitness()[1]


def test_robustness_draws_names_its_choices(means):
    from scone_py.core.errors import SconeError

    with pytest.raises(SconeError, match="per_parameter_set"):
        BatchSimulation(SCENARIO, [means],
                        overrides=ROBUST + ["CmaOptimizer.SimulationObjective.robustness_draws=fresh"])


def test_negative_robustness_trials_is_a_located_error(means):
    from scone_py.core.errors import SconeError

    with pytest.raises(SconeError, match="'robustness_trials' must be >= 0, not -1"):
        BatchSimulation(SCENARIO, [means], overrides=["CmaOptimizer.SimulationObjective.robustness_trials=-1"])


def test_noise_trials_perturb_every_parameter_but_the_offsets_from_seeds_first_seed_plus_k(means):
    """``noise_trials`` (the robustness check of tests/test_gaits.py and ``scone-py evaluate --noise-trials``): trial
    k draws from default_rng(first_seed + k), one N(0, 1) per perturbed parameter in parameter order."""
    from scone_py.core.errors import SconeError
    from scone_py.simulation.batch import noise_trials

    sc = load_scenario(SCENARIO)
    trials = noise_trials(sc, means, 3, 0.005)
    moved = [k for k in sc.params.names() if not k.endswith(".offset")]
    expected = 1 + 0.005 * np.random.default_rng(1).standard_normal(len(moved))
    np.testing.assert_allclose([trials[1][k] / means[k] for k in moved if means[k]],
                               [f for k, f in zip(moved, expected) if means[k]], rtol=1e-12)
    assert all(t[k] == means[k] for t in trials for k in means if k.endswith(".offset"))
    assert noise_trials(sc, means, 1, 0.005, first_seed=2)[0] == trials[2]
    assert noise_trials(sc, means, 2, 0.0) == [means, means]
    with pytest.raises(SconeError, match="noise >= 0"):
        noise_trials(sc, means, 2, -0.1)


@pytest.mark.parametrize("form,tau", [(None, [0.01, 0.04]), ("opensim", [0.01, 0.04]), ("opensim3", [0.01, 0.04, 1.0]),
                                      ("hyfydy", [100.0, 25.0])])
def test_the_activation_dynamics_option_reaches_the_plant(means, form, tau):
    """``activation_dynamics`` picks the plant's form (docs/models.md, 'Activation dynamics'): a ModelMuJoCo
    defaults to OpenSim 4's time constants; OpenSim 3.3's form carries a third entry; Hyfydy's its two rates."""
    overrides = [] if form is None else [f"CmaOptimizer.SimulationObjective.ModelMuJoCo.activation_dynamics={form}"]
    short = ["CmaOptimizer.SimulationObjective.max_duration=0.1"]
    sim = BatchSimulation(SCENARIO, [means], overrides=overrides + short)
    assert sim.plant.tau.tolist() == tau
    sim.run(0.1)
    if form == "opensim3":  # the same excitations relax more slowly: some activation differs after 0.1 s
        base = BatchSimulation(SCENARIO, [means], overrides=short)
        base.run(0.1)
        assert np.abs(sim.plant.activation - base.plant.activation).max() > 1e-3


def test_an_unknown_activation_dynamics_is_a_located_error():
    from scone_py.core.errors import SconeError

    with pytest.raises(SconeError) as e:
        load_scenario(SCENARIO, overrides=["CmaOptimizer.SimulationObjective.ModelMuJoCo.activation_dynamics=opensim5"])
    assert "opensim3" in str(e.value) + (e.value.hint or "")


def _d30_with(scone_files, tmp_path, old: str, new: str):
    """SCONE's Benchmarks/230119.H0914.GH2010.D30 results folder copied (its data/ beside it), config edited."""
    import shutil

    src = scone_files / "Benchmarks" / "230119.H0914.GH2010.D30"
    (tmp_path / "data").mkdir(parents=True)
    for name in ("H0914.hfd", "InitStateGait10.zml"):
        shutil.copy(src / name, tmp_path / "data" / name)
    text = (src / "config.scone").read_text()
    assert old in text
    (tmp_path / "config.scone").write_text(text.replace(old, new, 1))
    return tmp_path / "config.scone"


def test_hyfydy_integrator_blocks_give_their_activation_rates(scone_files, tmp_path):
    """Hyfydy keeps the activation dynamics' rates in its integrator block, whichever it is (SCONE's results
    folders carry error_control_integrator_psem, error_control_integrator_sem, adaptive_integrator_psem and
    adaptive_integrator_sem): the plant takes activation_rate and deactivation_rate from it, the rest of the block
    is Hyfydy's integration and has no effect, with a warning."""
    f = _d30_with(scone_files, tmp_path, "error_control_integrator_psem {\n\t\t\t\tactivation_rate = 100\n\t\t\t\t"
                  "deactivation_rate = 25", "adaptive_integrator_sem {\n\t\t\t\tactivation_rate = 80\n\t\t\t\t"
                  "deactivation_rate = 20")
    sc = load_scenario(f)
    assert any("adaptive_integrator_sem" in str(w) and "activation_rate and deactivation_rate are applied" in str(w)
               for w in sc.warnings)
    sim = BatchSimulation(f, [None], overrides=["CmaOptimizer.SimulationObjective.max_duration=0.01"])
    assert sim.plant.tau.tolist() == [80.0, 20.0]
    sim.run(0.01)
    unedited = _d30_with(scone_files, tmp_path / "unedited", "accuracy", "accuracy")
    assert BatchSimulation(unedited, [None]).plant.tau.tolist() == [100.0, 25.0]


def test_a_deactivation_rate_above_the_activation_rate_is_a_located_error(scone_files, tmp_path):
    from scone_py.core.errors import SconeError

    f = _d30_with(scone_files, tmp_path, "deactivation_rate = 25", "deactivation_rate = 200")
    with pytest.raises(SconeError) as e:
        BatchSimulation(f, [None])
    assert "deactivation_rate (200) above activation_rate (100)" in e.value.message and e.value.loc.line > 20


@pytest.mark.parametrize("compiled_step, record", [(True, None), (True, 100), (False, 100)])
def test_a_finished_simulation_is_freed_without_the_cyclic_collector(means, compiled_step, record):
    """A simulation, its plant, its compiled step and its recorder hold no reference cycle: dropping the last
    reference frees its MuJoCo data and arrays at once. (With the measures' Inputs holding bound methods and the
    compiled step and recorder holding the simulation, every CMA-ES generation's simulations waited for the cyclic
    collector, which runs by object counts: a resumed seed-002 run grew by 20-50 MB a generation, a sweep's process
    to 3.4 GB, 2026-12-25.)"""
    import gc
    import weakref

    sim = BatchSimulation(SCENARIO, [means, means], compiled_step=compiled_step, record=record)
    sim.run(0.2)
    sim.inputs()  # the measures' Inputs of the last frame, cached by the simulation
    refs = [weakref.ref(o) for o in (sim, sim.plant, sim.plant.batch)]
    gc.disable()
    try:
        del sim
        assert [r() for r in refs] == [None, None, None]
    finally:
        gc.enable()
