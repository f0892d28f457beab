"""PerturbationController (SCONE Tutorial 4c): pushes on a body at the times the scenario gives, as external forces
in the plant, recorded in the .sto (SCONE's ``scone/controllers/PerturbationController.cpp``)."""
from __future__ import annotations

import mujoco
import numpy as np
import pytest

import scone_py
from scone_py.core.errors import SconeError
from scone_py.scenario.init import par_point
from scone_py.simulation.batch import BatchSimulation
from tests.conftest import REPO

GAIT = REPO / "scenarios" / "gait"
PERTURBED = GAIT / "H0918v3_RS2_perturbed.scone"
PAR = GAIT / "init" / "H0918v3_RS2.par"

PUSH = """PerturbationController {{ name = Push start_time = {start} duration = {duration} {extra}
	force = [ -100 0 0 ] body = torso position_offset = [ 0 0.05 0 ] }}"""


def scenario(tmp_path, pushes: str, enable: bool = True, duration: float = 1.0):
    """The shipped RS2 scenario with ``pushes`` beside its controller in a CompositeController."""
    from tests.devices.conftest import scenario_with

    controller = f"CompositeController {{\n<< {REPO / 'scenarios/controllers/H0918v3_RS2.scone'} >>\n{pushes}\n}}"
    return scenario_with(tmp_path, "enable_external_forces = 1" if enable else "", duration=duration,
                         controller=controller)


def pushes_of(path) -> list:
    sc = scone_py.load(path)
    return [c for c in sc.controller.children if c.type_name == "PerturbationController"]


def test_a_fixed_interval_pushes_every_interval_from_start_time(tmp_path):
    (push,) = pushes_of(scenario(tmp_path, PUSH.format(start=3, duration=0.1, extra="interval = 4")))
    starts = [a for a, _ in push.schedule(20.0)]
    assert starts[:5] == [3.0, 7.0, 11.0, 15.0, 19.0]
    assert all(b - a == pytest.approx(0.1) for a, b in push.schedule(20.0))


def test_without_an_interval_there_is_one_push(tmp_path):
    (push,) = pushes_of(scenario(tmp_path, PUSH.format(start=0.5, duration=0.2, extra="")))
    assert push.schedule(20.0) == [(0.5, 0.7)]


@pytest.mark.parametrize("written", ['"2..6"', "[2 6]", "{ min = 2 max = 6 }"])
def test_a_ranged_interval_draws_each_push_from_the_range_reproducibly(tmp_path, written):
    (push,) = pushes_of(scenario(tmp_path, PUSH.format(start=1, duration=0.1, extra=f"interval = {written}")))
    assert push.interval == (2.0, 6.0)
    starts = [a for a, _ in push.schedule(60.0)]
    gaps = np.diff(starts)
    assert gaps.min() >= 2.0 and gaps.max() <= 6.0 and np.unique(gaps).size == gaps.size  # drawn, not fixed
    assert starts == [a for a, _ in pushes_of(scenario(tmp_path, PUSH.format(
        start=1, duration=0.1, extra=f"interval = {written}")))[0].schedule(60.0)]  # the same seed, the same pushes


def test_a_duration_longer_than_the_interval_is_a_located_error(tmp_path):
    f = scenario(tmp_path, PUSH.format(start=1, duration=0.5, extra="interval = 0.2"))
    with pytest.raises(SconeError) as e:
        scone_py.load(f)
    assert "duration cannot be longer than interval" in str(e.value) and e.value.loc.line > 0


def test_an_unknown_body_is_a_located_error(tmp_path):
    f = scenario(tmp_path, PUSH.format(start=1, duration=0.1, extra="").replace("torso", "torsoo"))
    with pytest.raises(SconeError) as e:
        scone_py.load(f)
    assert "no body 'torsoo'" in str(e.value) and "torso" in (e.value.hint or "")


def test_the_model_must_enable_external_forces(tmp_path):
    f = scenario(tmp_path, PUSH.format(start=1, duration=0.1, extra=""), enable=False)
    with pytest.raises(SconeError) as e:
        scone_py.evaluate(f, par=PAR)
    assert "external forces are not enabled" in str(e.value) and "enable_external_forces = 1" in e.value.hint
    assert e.value.loc.line > 0


def test_two_points_on_one_body_are_refused(tmp_path):
    two = PUSH.format(start=1, duration=0.1, extra="") + "\n" + PUSH.format(
        start=2, duration=0.1, extra="").replace("Push", "Other").replace("[ 0 0.05 0 ]", "[ 0 0.1 0 ]")
    with pytest.raises(SconeError) as e:
        scone_py.evaluate(scenario(tmp_path, two), par=PAR)
    assert "two different points" in str(e.value)


def test_the_push_acts_on_the_body_at_its_point_in_the_world_frame(tmp_path):
    """During a push the torso's xfrc_applied is the force and its moment about the torso's centre of mass, from
    the point 5 cm above the torso's origin in the torso's frame (computed here from MuJoCo's frames); before it,
    nothing (no contact sphere is on the torso); after it, nothing again."""
    f = scenario(tmp_path, PUSH.format(start=0.1, duration=0.1, extra=""), duration=0.3)
    sim = BatchSimulation(f, [par_point(scone_py.load(f).params, PAR)], copies=False)
    mj = sim.plant.mj
    b = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, "torso")
    while sim.time < 0.095 - 1e-9:
        sim.step()
    assert np.all(sim.plant.xfrc_applied[0, b] == 0.0)
    sim.step()  # at 0.1 s: the push acts from now on
    pl = sim.plant
    R = pl.batch.bind("xmat")[0, b].reshape(3, 3)
    point = pl.batch.bind("xpos")[0, b] + R @ np.array([0.0, 0.05, 0.0])
    force = np.array([-100.0, 0.0, 0.0])
    moment = np.cross(point - pl.xipos[0, b], force)
    np.testing.assert_allclose(pl.xfrc_applied[0, b], np.concatenate([force, moment]), rtol=0, atol=1e-9)
    assert moment[2] != 0.0  # the point is not the centre of mass: the push also turns the torso
    while sim.time < 0.2 - 1e-9:
        sim.step()
    assert np.all(sim.plant.xfrc_applied[0, b] == 0.0)


def test_tutorial_4c_pushes_appear_in_the_recording_at_the_scenarios_times():
    """Tutorial 4c's pushes on scone-py's RS2 gait (H0918v3_RS2_perturbed.scone), the first 5.5 s: the recorded
    torso force is -100 N from 3.0 s for 0.1 s, +100 N from 5.0 s, zero elsewhere; the gait walks through both
    pushes (measured: it falls at 6.7 s of 20), and it is the unperturbed gait to the last bit until the first push
    and a different one after it."""
    over = ["CmaOptimizer.SimulationObjective.max_duration=5.5"]
    pushed = scone_py.evaluate(scone_py.load(PERTURBED, overrides=over), par=PAR)
    plain = scone_py.evaluate(scone_py.load(GAIT / "H0918v3_RS2.scone", overrides=over), par=PAR)
    t, fx = pushed.channels["time"], pushed.channels["torso.external_force_x"]
    on_back = (t >= 3.0 - 1e-9) & (t < 3.1 - 1e-9)
    on_fwd = (t >= 5.0 - 1e-9) & (t < 5.1 - 1e-9)
    assert np.all(fx[on_back] == -100.0) and on_back.sum() == 10
    assert np.all(fx[on_fwd] == 100.0) and on_fwd.sum() == 10
    assert np.all(fx[~(on_back | on_fwd)] == 0.0)
    for k in ("torso.external_force_y", "torso.external_force_z", "torso.external_moment_z"):
        assert np.all(pushed.channels[k] == 0.0)
    assert pushed.sim_time == pytest.approx(5.5)
    before = t <= 3.0 + 1e-9
    x, x0 = pushed.channels["pelvis_tx"], plain.channels["pelvis_tx"][:t.size]
    assert np.array_equal(x[before], x0[before])
    assert np.abs(pushed.channels["pelvis_tilt"][t > 3.2] - plain.channels["pelvis_tilt"][:t.size][t > 3.2]
                  ).max() > 1e-3
