"""CompositeController: a gait controller plus an always-active ReflexController, outputs added (seed 002's
spasticity: extra velocity, length or force feedback on the right soleus and gastrocnemius, 20 ms delay)."""
from __future__ import annotations

import numpy as np

import scone_py
from tests.conftest import REPO

SC = REPO / "scenarios"


def scenario(tmp_path, extra: str | None, name: str):
    """The shipped RS2 scenario (0.6 s), its controller wrapped with ``extra`` in a CompositeController."""
    from tests.devices.conftest import scenario_with

    controller = None
    if extra is not None:
        controller = f"CompositeController {{\n<< {SC / 'controllers/H0918v3_RS2.scone'} >>\n{extra}\n}}"
    return scenario_with(tmp_path, "", duration=0.6, name=name, controller=controller)


PAR = SC / "gait" / "init" / "H0918v3_RS2.par"


def test_a_zero_gain_extra_reflex_changes_nothing(tmp_path):
    plain = scone_py.evaluate(scenario(tmp_path, None, "plain.scone"), par=PAR)
    zero_file = scenario(tmp_path, "ReflexController { name = spastic dual_sided = 0 "
                                   "MuscleReflex { target = soleus_r delay = 0.02 KV = 0 } }", "zero.scone")
    zero = scone_py.evaluate(zero_file, par=PAR)
    assert zero.fitness == plain.fitness
    assert np.array_equal(zero.channels["soleus_r.excitation"], plain.channels["soleus_r.excitation"])


def test_a_right_side_velocity_reflex_adds_to_the_right_soleus_only(tmp_path):
    plain = scone_py.evaluate(scenario(tmp_path, None, "plain.scone"), par=PAR)
    f = scenario(tmp_path, "ReflexController { name = spastic dual_sided = 0 "
                 "MuscleReflex { target = soleus_r delay = 0.02 KV = 0.8 } }", "spastic.scone")
    # a fixed gain (a level of Table 2.2) adds no optimisation parameter; an optimised one is named after it
    assert len(scone_py.parameters(scone_py.load(f))) == 53
    g = scenario(tmp_path, "ReflexController { name = spastic dual_sided = 0 "
                 "MuscleReflex { target = soleus_r delay = 0.02 KV = ~0.8<0,2> } }", "optimised.scone")
    # SCONE drops the side at a symmetric location
    assert [p["name"] for p in scone_py.parameters(scone_py.load(g))][-1] == "spastic.soleus.KV"
    ev = scone_py.evaluate(f, par=PAR)
    ch = ev.channels
    extra = [k for k in ch if k.startswith("soleus_r.reflex")][-1]
    assert np.all(ch[extra] >= 0) and ch[extra].max() > 0.01  # KV (V - 0)+, no negative feedback by default
    # the left leg's first 50 ms (before any feedback of the changed right leg reaches it) are unchanged
    early = ch["time"] <= 0.05
    assert np.array_equal(ch["soleus_l.excitation"][early], plain.channels["soleus_l.excitation"][early])
    assert not np.array_equal(ch["soleus_r.excitation"], plain.channels["soleus_r.excitation"])
