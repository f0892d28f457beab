"""The plant's forces computed in MuJoCo's control callback give exactly the numbers of the kernel called from Python
(scone_py/plant/callback.py)."""
from __future__ import annotations

import ctypes
import pickle

import mujoco
import numpy as np
import pytest

from scone_py.core import compile_share
from scone_py.model.mjcf import load_mjcf
from scone_py.plant import callback as cb
from scone_py.plant import plant as plant_module
from scone_py.plant.plant import Plant
from scone_py.simulation.batch import BatchSimulation
from tests.conftest import REPO

MODEL = REPO / "scenarios" / "models" / "H0918v3.xml"


@pytest.fixture(scope="module")
def model():
    return load_mjcf(MODEL)


def _run(model, callback, nsim=3, control_steps=60, substeps=10, active_from=None):
    """Random excitations from a standing pose (the model falls onto the ground: contact and limits act)."""
    rng = np.random.default_rng(7)
    pl = Plant(model, nsim=nsim, nthread=2, callback=callback)
    assert pl.callback == callback
    q = np.zeros(model.mj.nq)
    q[1] = 0.94
    pl.set_state(qpos=np.tile(q, (nsim, 1)), activation=np.full((nsim, pl.n_muscles), 0.1))
    out = []
    for k in range(control_steps):
        pl.excitation[:] = rng.uniform(0.01, 0.8, size=pl.excitation.shape)
        active = None if active_from is None or k < active_from else np.arange(nsim) != 1
        pl.step(substeps, active=active)
        out.append(np.concatenate([pl.qpos.ravel(), pl.qvel.ravel(), pl.activation.ravel(), pl.fiber_length.ravel(),
                                   pl.muscle_out.ravel(), pl.contact_out.ravel(), pl.limit_out.ravel()]))
    return np.array(out), pl


@pytest.mark.parametrize("kernel_paths", [True, False])
def test_callback_equals_the_python_loop_bit_for_bit(model, kernel_paths):
    """With the muscle paths in the kernel (the plant's model has no muscle tendons) and with MuJoCo's tendons."""
    if not kernel_paths:
        model = load_mjcf(MODEL)
        model.mj_plant = None
    a, _ = _run(model, False)
    b, pl = _run(model, True)
    assert (pl.paths is not None) == kernel_paths
    assert np.isfinite(a).all()
    assert np.abs(pl.contact_out[:, :, :3]).max() > 100  # the feet are loaded: contact is part of the comparison
    assert np.array_equal(a, b)


def test_a_simulation_left_out_keeps_its_state_with_the_callback(model):
    a, _ = _run(model, False, active_from=30)
    b, pl = _run(model, True, active_from=30)
    assert np.array_equal(a, b)
    n = model.mj.nq * 3
    held = b[30:, :n].reshape(-1, 3, model.mj.nq)[:, 1]  # simulation 1's positions after it was left out
    assert np.array_equal(held, np.repeat(held[:1], len(held), axis=0))


def test_another_mjdata_stepped_while_the_callback_is_installed_is_left_alone(model):
    d1, d2 = mujoco.MjData(model.mj), mujoco.MjData(model.mj)
    for d in (d1, d2):
        d.qpos[1] = 0.94
        d.ctrl[:] = 50.0
    mujoco.mj_step(model.mj, d1, nstep=200)
    with cb.installed():
        mujoco.mj_step(model.mj, d2, nstep=200)
    assert np.array_equal(d1.qpos, d2.qpos)
    assert np.all(d2.ctrl == 50.0)


def test_mujocos_profiler_clock_reads_zero_while_plants_step_and_a_users_clock_is_kept(model):
    """MuJoCo 4 reads the system clock for mjData.timer about a dozen times a step where no mjcb_time is set (5-10 %
    of a walk, docs/performance.md); the plant installs a clock that reads 0 while it steps, and removes it after,
    unless the user has set a clock, which stays."""
    d = mujoco.MjData(model.mj)
    d.qpos[1] = 0.94
    assert mujoco.get_mjcb_time() is None
    with cb.installed():
        assert mujoco.get_mjcb_time() is not None
        mujoco.mj_step(model.mj, d, nstep=20)
    assert mujoco.get_mjcb_time() is None
    assert d.timer[mujoco.mjtTimer.mjTIMER_STEP].number == 20 and d.timer[mujoco.mjtTimer.mjTIMER_STEP].duration == 0
    calls = []

    def users_clock():
        calls.append(1)
        return float(len(calls))

    mujoco.set_mjcb_time(users_clock)
    try:
        with cb.installed():
            mujoco.mj_step(model.mj, d, nstep=2)
        assert mujoco.get_mjcb_time() is users_clock and calls
    finally:
        mujoco.set_mjcb_time(None)


def test_field_offsets_hold_this_models_pointers(model):
    assert cb.fits(model.mj)
    d = mujoco.MjData(model.mj)
    for name, off in zip(cb.FIELDS, cb.mjdata_offsets()):
        word = np.ctypeslib.as_array((ctypes.c_int64 * 1).from_address(d._address + 8 * off))[0]
        assert word == getattr(d, name).ctypes.data, name


def test_a_model_without_userdata_runs_the_python_loop(model):
    mj = mujoco.MjModel.from_xml_path(str(MODEL))  # loaded without scone-py's load_mjcf: nuserdata 0
    assert mj.nuserdata == 0 and not cb.fits(mj)


def test_gait_with_an_orthosis_is_the_same_with_and_without_the_callback(monkeypatch):
    """A whole simulation (controller, measures, an AFO device) with the callback and with the Python loop."""
    scenario = REPO / "scenarios" / "studies" / "viscoelastic_afo" / "afo.scone"
    runs = []
    for use in (False, True):
        monkeypatch.setattr(plant_module, "USE_CALLBACK", use)
        sim = BatchSimulation(scenario, [{}, {}])
        assert sim.plant.callback == use and len(sim.plant.devices) > 0
        sim.run(0.6)
        runs.append((sim.plant.qpos.copy(), sim.plant.device_out.copy(), sim.fitness()))
    assert np.array_equal(runs[0][0], runs[1][0])
    assert np.array_equal(runs[0][1], runs[1][1])
    assert np.abs(runs[1][1][..., 0]).max() > 0  # the orthosis acted
    assert np.array_equal(runs[0][2], runs[1][2])


def test_plants_stepping_in_two_threads_get_their_forces(model):
    """MuJoCo's callback is global: one thread leaving the block must not remove it under another's step."""
    import threading

    reference, _ = _run(model, False, control_steps=6, substeps=200)  # long steps: the threads' steps overlap
    results = [None] * 3

    def work(k):
        results[k] = _run(model, True, control_steps=6, substeps=200)[0]

    threads = [threading.Thread(target=work, args=(k,)) for k in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert all(np.array_equal(r, reference) for r in results)


def test_replacing_an_array_the_callback_reads_is_refused(model):
    pl = Plant(model, nsim=2, callback=True)
    pl.excitation[:] = 0.2  # assigning into it is how inputs change
    with pytest.raises(AttributeError, match="assign into it"):
        pl.excitation = np.zeros((2, pl.n_muscles))


class _FakeHelper:
    """Stands in for the helper process of compile_in_background."""

    pid = 2**31 - 7  #: no process's: the plan file the command writes for it is this test's

    def __init__(self, argv, **kwargs):
        self.argv, self.waited = argv, False
        _FakeHelper.started.append(self)

    def poll(self):
        return 0 if self.waited else None

    def wait(self):
        self.waited = True
        return 0


def test_a_fresh_cache_compiles_the_callback_in_a_helper_that_plant_callback_waits_for(monkeypatch):
    import os
    import subprocess

    _FakeHelper.started = []
    loaded = cb.plant_callback()  # this process's callback (loaded from the cache)
    monkeypatch.setattr(subprocess, "Popen", _FakeHelper)
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1}, raising=False)
    assert not cb.compile_in_background()  # loaded already: nothing to compile
    monkeypatch.setattr(cb, "_callback", None)
    assert cb.compile_in_background()
    assert not cb.compile_in_background()  # one helper at a time
    (helper,) = _FakeHelper.started
    assert "plant_callback()" in helper.argv[-1] and f"follow({os.getpid()})" in helper.argv[-1] and not helper.waited
    assert cb.plant_callback() is not None and helper.waited and cb._helper is None
    plan = compile_share._plan_path(helper.pid)  # told that no plan of kernels comes: it ends after the callback
    assert pickle.loads(plan.read_bytes()) == []
    plan.unlink()
    assert type(cb._callback) is type(loaded) and cb._callback.address != 0  # loaded again from the cache


def test_one_core_compiles_the_callback_in_this_process(monkeypatch):
    import os
    import subprocess

    _FakeHelper.started = []
    monkeypatch.setattr(subprocess, "Popen", _FakeHelper)
    monkeypatch.setattr(cb, "_callback", None)
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0}, raising=False)
    monkeypatch.setattr(os, "cpu_count", lambda: 1)
    assert not cb.compile_in_background() and _FakeHelper.started == []
    cb.plant_callback()
