"""Standing balance by muscle length and force feedback, as a scone-py Python ScriptController.

The reflexes of stand_reflexes.scone's ReflexController, without delay: each muscle's excitation is
``KL (L - L0) + KF (F - F0)``, L its fibre length / optimal fibre length and F its tendon force / maximal
isometric force, summed in the ReflexController's order (so that both simulate the same to the last bit). The
parameters are created in init() with the names the ReflexController gives them (Stand.soleus.KL ...), so one .par
fits both scenarios.

The script API (docs/scripts.md): init(model, par, side) once, update(model, time) every control step (return True
to stop the simulation), store_data(frame) when recording.
"""

#: muscle: (KL, L0, KF) means; stds 0.1, 0.05, 0.1 as in stand_reflexes.scone
REFLEXES = {
    "soleus": (1.0, 0.8, 0.5), "gastroc": (1.0, 0.8, 0.5), "tib_ant": (1.0, 0.8, 0.0), "vasti": (1.0, 0.8, 0.5),
    "hamstrings": (1.0, 0.8, 0.0), "glut_max": (1.0, 0.8, 0.5), "iliopsoas": (1.0, 0.8, 0.0),
}


def init(model, par, side):
    global reflexes
    reflexes = []
    for name, (kl, l0, kf) in REFLEXES.items():
        KL = par.create_from_mean_std(f"{name}.KL", kl, 0.1)
        L0 = par.create_from_mean_std(f"{name}.L0", l0, 0.05)
        KF = par.create_from_mean_std(f"{name}.KF", kf, 0.1)
        for s in ("l", "r"):  # the ReflexController's order: left, then right
            reflexes.append((model.find_muscle(f"{name}_{s}"), KL, L0, KF))


def update(model, time):
    for muscle, KL, L0, KF in reflexes:
        L, F = muscle.normalized_fiber_length(), muscle.normalized_force()
        muscle.add_input(0.0 + KL * (L - L0) + KF * (F - 0.0))
    return False


def store_data(frame):
    frame.set_value("soleus_r.length_feedback", reflexes[1][1] * (reflexes[1][0].normalized_fiber_length()
                                                                  - reflexes[1][2]))
