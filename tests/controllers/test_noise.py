"""NoiseController (SCONE Tutorial 3b, the 3D gait example): motor noise with standard deviation
``base_noise + proportional_noise * input`` per muscle and control step (``scone/controllers/NoiseController.cpp``;
the seed rule of ``scone/core/random_tools.h``)."""
from __future__ import annotations

import numpy as np
import pytest

import scone_py
from scone_py.controllers.runtime import MotorNoise, derived_seed
from scone_py.core.errors import SconeError
from scone_py.scenario.init import par_point
from scone_py.simulation.batch import BatchSimulation
from tests.conftest import REPO

PAR = REPO / "scenarios" / "gait" / "init" / "H0918v3_RS2.par"


def scenario(tmp_path, noise: str, name: str = "noise.scone"):
    from tests.devices.conftest import scenario_with

    controller = f"CompositeController {{\n<< {REPO / 'scenarios/controllers/H0918v3_RS2.scone'} >>\n{noise}\n}}"
    return scenario_with(tmp_path, "", duration=0.5, name=name, controller=controller)


def test_the_derived_seed_is_scones_xor_of_the_value_bits():
    # 1.0 = 0x3FF0000000000000, 2.0 = 0x4000000000000000: XOR 0x7FF0000000000000, folded: 0x7FF00000
    assert derived_seed([1.0, 2.0]) == 0x7FF00000
    assert derived_seed([]) == 0 and derived_seed([1.0, 1.0]) == 0


def noise(base, prop, window=(-np.inf, np.inf), seed=123, nsim=1):
    return MotorNoise(np.full((1, nsim), base), np.full((1, nsim), prop), np.tile(window, (1, nsim, 1)),
                      np.full((1, nsim), seed), n_muscles=3)


def test_the_noise_has_the_base_plus_proportional_standard_deviation():
    n = noise(0.02, 0.1)
    u = np.array([[0.0, 0.5, -1.0]])  # std 0.02, 0.07, and none (0.02 - 0.1 < 0: no draw, as in SCONE)
    d = np.array([n.add(u, 0.0)[0] - u[0] for _ in range(20000)])
    np.testing.assert_allclose(d.std(axis=0)[:2], [0.02, 0.07], rtol=0.03)
    assert abs(d.mean(axis=0)[:2]).max() < 0.002 and np.all(d[:, 2] == 0.0)


def test_the_noise_is_off_outside_its_window_and_the_same_seed_gives_the_same_draws():
    n = noise(0.05, 0.0, window=(1.0, 2.0))
    u = np.full((1, 3), 0.3)
    assert np.array_equal(n.add(u, 0.5), u) and not np.array_equal(n.add(u, 1.5), u)
    a, b = noise(0.05, 0.0), noise(0.05, 0.0)
    assert all(np.array_equal(a.add(u, t), b.add(u, t)) for t in range(5))
    c = noise(0.05, 0.0, seed=7)
    assert not np.array_equal(noise(0.05, 0.0).add(u, 0.0), c.add(u, 0.0))


def test_zero_noise_changes_nothing(tmp_path):
    plain = scone_py.evaluate(scenario(tmp_path, "", "plain.scone"), par=PAR)
    zero = scone_py.evaluate(scenario(tmp_path, "NoiseController { base_noise = 0 }"), par=PAR)
    assert zero.fitness == plain.fitness
    assert np.array_equal(zero.channels["soleus_r.excitation"], plain.channels["soleus_r.excitation"])


def test_noisy_gaits_are_reproducible_and_do_not_depend_on_the_batch(tmp_path):
    """With random_seed 123 (the default) every simulation draws the same noise: the same parameters walk the
    same way alone, again, and beside another parameter set; the noise changes the excitations."""
    f = scenario(tmp_path, "NoiseController { base_noise = 0.02 proportional_noise = 0.1 }")
    plain = scone_py.evaluate(scenario(tmp_path, "", "plain.scone"), par=PAR)
    one, again = scone_py.evaluate(f, par=PAR), scone_py.evaluate(f, par=PAR)
    assert one.fitness == again.fitness
    diff = one.channels["soleus_r.excitation"] - plain.channels["soleus_r.excitation"]
    assert np.abs(diff).max() > 0.005
    values = par_point(scone_py.load(f).params, PAR)
    other = {k: v * 1.01 for k, v in values.items()}
    alone = BatchSimulation(f, [values], copies=False)
    alone.run()
    pair = BatchSimulation(f, [other, values], copies=False)
    pair.run()
    assert np.array_equal(np.array(alone.trajectory.qpos)[:, 0], np.array(pair.trajectory.qpos)[:, 1])


def test_random_seed_zero_derives_each_simulations_seed_from_its_parameters(tmp_path):
    f = scenario(tmp_path, "NoiseController { base_noise = 0.02 random_seed = 0 }")
    values = par_point(scone_py.load(f).params, PAR)
    sim = BatchSimulation(f, [values, {k: v * 1.01 for k, v in values.items()}], copies=False)
    rngs = sim.controller.noise.rngs[0]
    ordered = [values[p.name] for p in scone_py.load(f).params]
    expected = np.random.default_rng(derived_seed(ordered)).standard_normal(3)
    assert np.array_equal(rngs[0].standard_normal(3), expected)
    assert not np.array_equal(np.random.default_rng(derived_seed(ordered)).standard_normal(3),
                              rngs[1].standard_normal(3))


def test_a_noise_controller_inside_a_gait_state_controller_is_refused(tmp_path):
    from tests.devices.conftest import scenario_with

    text = """GaitStateController { ConditionalControllers { ConditionalController { states = "EarlyStance"
        NoiseController { base_noise = 0.1 } } } }"""
    f = scenario_with(tmp_path, "", duration=0.2, controller=text)
    with pytest.raises(SconeError, match="NoiseController inside a GaitStateController"):
        scone_py.evaluate(f, par=PAR)
