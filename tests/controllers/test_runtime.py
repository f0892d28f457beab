"""Run-time reflex control: delayed sensors, the gait state machine, reflex outputs (SCONE's semantics, hand-computed
expected values; sources in scone_py/controllers/runtime.py)."""
from __future__ import annotations

import numpy as np
import pytest

from scone_py.controllers import runtime as rt


def history(values, dt=0.005, max_delay=0.1):
    """One simulation, channels = columns of values, one row per control step starting at t = 0."""
    values = np.asarray(values, dtype=float)
    h = rt.SensorHistory(1, values.shape[1], dt, max_delay)
    for row in values:
        h.record(row[None, :])
    return h


def test_delayed_values_are_interpolated_between_frames():
    h = history([[0.0], [1.0], [2.0], [3.0]])  # t = 0, 0.005, 0.010, 0.015
    ch = np.array([0])
    assert h.time == pytest.approx(0.015)
    assert h.delayed(ch, np.array([[0.0]]))[0, 0] == 3.0
    assert h.delayed(ch, np.array([[0.0075]]))[0, 0] == pytest.approx(1.5)   # t - d = 0.0075, between frames 1, 2
    assert h.delayed(ch, np.array([[0.012]]))[0, 0] == pytest.approx(0.6)    # t - d = 0.003
    assert h.delayed(ch, np.array([[1.0]]))[0, 0] == 0.0                     # before the first frame: the first
    # sensor_delay_scaling_factor multiplies the delay: 0.005 * 1.5 = 0.0075
    assert h.delayed(ch, np.array([[0.005]]) * 1.5)[0, 0] == pytest.approx(1.5)


def test_ring_buffer_keeps_the_frames_a_delay_needs():
    h = rt.SensorHistory(2, 1, 0.005, 0.02)
    for k in range(50):
        h.record(np.array([[k], [10 * k]], dtype=float))
    out = h.delayed(np.array([0]), np.array([[0.02], [0.01]]))
    assert out[:, 0].tolist() == pytest.approx([45.0, 470.0])


def machine(nsim=1, allow_stance_swing=False, **overrides):
    th = dict(stance_load=0.1, swing_load=0.1, landing=0.0, late_stance=0.0, liftoff=-1.0)  # SCONE's defaults
    th.update(overrides)
    return rt.GaitStateMachine(rt.LegThresholds(**{k: np.full((nsim, 2), v) for k, v in th.items()}),
                               np.array([0.9, 0.9]), allow_stance_swing)


def step(m, load, pos):
    return m.update(np.array([load], dtype=float), np.array([pos], dtype=float))[0].tolist()


E, L, O, S, D = rt.EARLY_STANCE, rt.LATE_STANCE, rt.LIFTOFF, rt.SWING, rt.LANDING


def test_a_stride_through_all_transitions():
    m = machine()
    # loads [BW] and foot positions relative to the pelvis [m] of (leg0, leg1)
    assert step(m, (1.0, 0.0), (0.1, -0.2)) == [E, S]    # loaded and ahead: EarlyStance; unloaded, behind: Swing
    assert step(m, (1.0, 0.0), (-0.05, 0.1)) == [L, D]   # behind the pelvis: LateStance; unloaded ahead: Landing
    assert step(m, (1.0, 0.5), (-0.1, 0.2)) == [O, E]    # other leg loaded and ahead: Liftoff; Landing -> stance
    # leg0: load 0.1 <= swing threshold: Swing. leg1: the other leg is not loaded above 0.1 and leg1 is still ahead
    # of the pelvis, so it stays in EarlyStance
    assert step(m, (0.1, 1.0), (-0.2, 0.1)) == [S, E]
    assert step(m, (0.0, 1.0), (0.05, -0.05)) == [D, L]  # leg0 ahead of the pelvis, unloaded: Landing


def test_late_stance_and_liftoff_thresholds():
    m = machine(late_stance=-0.1, liftoff=-0.3)
    assert step(m, (1.0, 0.0), (0.0, 0.2)) == [E, D]
    assert step(m, (1.0, 0.0), (-0.05, 0.2)) == [E, D]   # -0.05 > 0.9 * -0.1: still early stance
    assert step(m, (1.0, 0.0), (-0.1, 0.2)) == [L, D]    # -0.1 < -0.09: late stance
    assert step(m, (1.0, 0.0), (-0.28, 0.2)) == [O, D]   # -0.28 < 0.9 * -0.3 = -0.27: liftoff by position


def test_loaded_swing_leg_behind_the_other_stays_in_swing():
    m = machine()
    step(m, (1.0, 0.0), (0.1, -0.2))
    assert step(m, (1.0, 0.5), (0.1, -0.3)) == [E, S]    # leg1 loaded but behind leg0: stays in Swing


def test_initial_state_with_both_legs_loaded():
    m = machine()
    # both loaded: the leg behind the other starts in Liftoff
    assert step(m, (0.6, 0.6), (0.15, -0.2)) == [E, O]


def test_stance_swing_transition_option():
    m = machine(allow_stance_swing=True)
    step(m, (1.0, 0.0), (0.1, -0.2))
    assert step(m, (0.05, 0.0), (0.1, -0.2)) == [S, S]
    m = machine(allow_stance_swing=False)
    step(m, (1.0, 0.0), (0.1, -0.2))
    assert step(m, (0.05, 0.0), (0.1, -0.2)) == [E, S]


def reflexes(rows, n_muscles=2):
    """Build a one-simulation ReflexSet from dict rows."""

    f = lambda key, default: np.array([[r.get(key, default) for r in rows]], dtype=float)
    chans = np.array([r.get("channels", [-1] * 5) for r in rows], dtype=np.int64)
    return rt.ReflexSet(
        target=np.array([r["target"] for r in rows], dtype=np.int64),
        kind=np.array([r.get("kind", 0) for r in rows], dtype=np.int64),
        gate=np.array([r.get("gate", -1) for r in rows], dtype=np.int64),
        channels=chans,
        allow_neg=np.array([r.get("allow_neg", [True, False, True, False, False]) for r in rows], dtype=bool),
        gain=np.array([[r.get("gain", [0.0] * 5) for r in rows]], dtype=float),
        offset=np.array([[r.get("offset", [0.0] * 5) for r in rows]], dtype=float),
        C0=f("C0", 0.0), delay=f("delay", 0.0), min_u=f("min_u", -np.inf), max_u=f("max_u", np.inf),
        cond_channels=np.array([r.get("cond_channels", [-1, -1]) for r in rows], dtype=np.int64),
        cond_delay=f("cond_delay", 0.0), pos_min=f("pos_min", -1e12), pos_max=f("pos_max", 1e12),
        n_muscles=n_muscles)


# channels: 0 soleus L (l_opt), 1 soleus V (l_opt/s), 2 soleus F (Fmax), 3 knee angle, 4 knee velocity
FRAMES = [[0.9, -0.4, 0.5, -0.05, 1.0], [0.7, -0.6, 0.9, 0.02, 1.0], [0.5, -0.8, 1.3, 0.05, -1.0]]


def test_muscle_reflex_gains_offsets_and_clamping_before_the_gain():
    h = history(FRAMES)
    rs = reflexes([
        # KL = 2, L0 = 0.8 at the newest frame: 2 (0.5 - 0.8) = -0.6 (allow_neg_L = 1)
        dict(target=0, channels=[0, -1, -1, -1, -1], gain=[2, 0, 0, 0, 0], offset=[0.8, 0, 0, 0, 0]),
        # same with allow_neg_L = 0: clamped to 0 before the gain
        dict(target=0, channels=[0, -1, -1, -1, -1], gain=[2, 0, 0, 0, 0], offset=[0.8, 0, 0, 0, 0],
             allow_neg=[False, False, True, False, False]),
        # negative gain on a positive error passes: KF = -1, F0 = 0 -> -1.3 (clamping is on the error, not the term)
        dict(target=1, channels=[-1, -1, 2, -1, -1], gain=[0, 0, -1, 0, 0], allow_neg=[True, False, False, False,
                                                                                          False]),
        # velocity feedback with the default allow_neg_V = 0: V - V0 = -0.8 < 0 -> 0
        dict(target=1, channels=[-1, 1, -1, -1, -1], gain=[0, 3, 0, 0, 0]),
    ])
    u = rs.outputs(h, np.ones((1, 0), dtype=bool))[0]
    assert u.tolist() == pytest.approx([-0.6, 0.0, -1.3, 0.0])


def test_delayed_reflex_reads_the_interpolated_history():
    h = history(FRAMES)
    # delay 0.0075 s: t - d = 0.0025, halfway between frames 0 and 1: L = 0.8; KL 2, L0 0.5 -> 0.6; C0 0.1
    rs = reflexes([dict(target=0, channels=[0, -1, -1, -1, -1], gain=[2, 0, 0, 0, 0], offset=[0.5, 0, 0, 0, 0],
                        delay=0.0075, C0=0.1)])
    assert rs.outputs(h, np.ones((1, 0), dtype=bool))[0, 0] == pytest.approx(0.1 + 2 * (0.8 - 0.5))


def test_dof_reflex_uses_target_minus_actual_and_clamps_the_term():
    h = history(FRAMES)
    base = dict(target=0, kind=1, channels=[3, 4, -1, -1, -1], offset=[-0.105, 0.0, 0, 0, 0])
    # KP 1.5, KV 0.2: 1.5 (-0.105 - 0.05) + 0.2 (0 - (-1.0)) = -0.2325 + 0.2
    rs = reflexes([dict(base, gain=[1.5, 0.2, 0, 0, 0], allow_neg=[True, True, True, False, False]),
                   dict(base, gain=[1.5, 0.2, 0, 0, 0], allow_neg=[False, True, True, False, False])])
    u = rs.outputs(h, np.ones((1, 0), dtype=bool))[0]
    assert u[0] == pytest.approx(1.5 * (-0.105 - 0.05) + 0.2 * 1.0)
    assert u[1] == pytest.approx(0.2 * 1.0)  # the negative position term is dropped after the gain


def test_conditional_reflex_only_outputs_c0_when_moving_out_of_range():
    base = dict(target=0, kind=2, channels=[-1, -1, 2, -1, -1], gain=[0, 0, 1.15, 0, 0], C0=0.09,
                cond_channels=[3, 4], pos_max=0.0)
    # newest frame: knee 0.05 > pos_max 0 and velocity -1 (moving back in): normal output 0.09 + 1.15 * 1.3
    h = history(FRAMES)
    assert reflexes([base]).outputs(h, np.ones((1, 0), dtype=bool))[0, 0] == pytest.approx(0.09 + 1.15 * 1.3)
    # frames ending with knee 0.02 > 0 and velocity +1 (moving further out): only C0
    h = history(FRAMES[:2])
    assert reflexes([base]).outputs(h, np.ones((1, 0), dtype=bool))[0, 0] == pytest.approx(0.09)


def test_outputs_are_clamped_gated_and_summed_per_muscle():
    h = history(FRAMES)
    rs = reflexes([dict(target=0, C0=0.7, max_u=0.5), dict(target=0, C0=0.3, gate=0),
                   dict(target=1, C0=-0.4, min_u=-0.1, gate=1), dict(target=1, C0=0.2)])
    active = np.array([[True, False]])
    out = rs.outputs(h, active)
    assert out[0].tolist() == pytest.approx([0.5, 0.3, 0.0, 0.2])
    assert rs.excitation(out)[0].tolist() == pytest.approx([0.8, 0.2])
    # the muscle's activation range clamps the sum
    assert rt.clamp_excitation(rs.excitation(out), 0.01, 1.0)[0].tolist() == pytest.approx([0.8, 0.2])
    assert rt.clamp_excitation(np.array([[1.4, -0.3]]), 0.01, 1.0)[0].tolist() == [1.0, 0.01]


def test_dof_reflex_source_parent_and_mirror_left():
    """DofReflex: the sensor value is source + parent (SCONE's source_parent, a global orientation), negated for a
    left-side reflex with mirror_left; error = target - value."""
    h = history(FRAMES)  # newest frame: knee angle 0.05 (channel 3), knee velocity -1.0 (channel 4)
    base = dict(target=0, kind=1, channels=[3, -1, -1, -1, -1], gain=[2, 0, 0, 0, 0], offset=[0.1, 0, 0, 0, 0],
                allow_neg=[True, True, True, False, False])
    rows = [dict(base), dict(base), dict(base), dict(base)]
    rs = reflexes(rows)
    # reflex 1: parent = channel 4 added; reflex 2: the same parent subtracted (a left coordinate with an unsided
    # parent); reflex 3: mirrored (left side, mirror_left)
    rs.parent_channels = np.array([[-1] * 5, [4, -1, -1, -1, -1], [4, -1, -1, -1, -1], [-1] * 5])
    rs.parent_sign = np.array([1.0, 1.0, -1.0, 1.0])
    rs.mirror = np.array([1.0, 1.0, 1.0, -1.0])
    u = rs.outputs(h, np.ones((1, 0), dtype=bool))[0]
    assert u.tolist() == pytest.approx([2 * (0.1 - 0.05), 2 * (0.1 - (0.05 - 1.0)), 2 * (0.1 - (0.05 + 1.0)),
                                        2 * (0.1 + 0.05)])


def test_dof_reflex_options_compile_from_a_scenario(tmp_path):
    """source_parent, mirror_left and filter_cutoff_frequency reach the compiled reflexes; the deprecated condition
    (not implemented) is a located refusal, not a silent approximation."""
    from scone_py.core.errors import SconeError
    from scone_py.simulation.batch import BatchSimulation
    from tests.conftest import REPO

    def scenario(reflex: str):
        models = REPO / "scenarios" / "models"
        f = tmp_path / "dof.scone"
        f.write_text(f"""CmaOptimizer {{ SimulationObjective {{ max_duration = 0.1
	ModelMuJoCo {{ model_file = {models / 'H0918v3.xml'} }}
	ReflexController {{ {reflex} }}
	GaitMeasure {{ min_velocity = 1 }}
}} }}""")
        return f

    reflex = "DofReflex { target = hamstrings source = hip_flexion source_parent = pelvis_tilt mirror_left = 1 KP = 1 }"
    sim = BatchSimulation(scenario(reflex), [{}])
    rs = sim.controller.reflexes
    rs._gather()
    pch, psign, mirror = rs._parent
    names = sim.controller.reflex_names
    assert (pch >= 0).all() and len(names) == 2
    # the left reflex (hip_flexion_l, unsided parent) subtracts the parent and is mirrored; the right one is not
    rows = rs._flat[0]
    left = [k for k, r in enumerate(rows) if names[r].endswith("_l")]
    right = [k for k, r in enumerate(rows) if names[r].endswith("_r")]
    assert psign[left].tolist() == [-1.0] and mirror[left].tolist() == [-1.0]
    assert psign[right].tolist() == [1.0] and mirror[right].tolist() == [1.0]
    filtered = BatchSimulation(scenario(reflex.replace("KP = 1", "KP = 1 filter_cutoff_frequency = 10")), [{}])
    assert filtered.controller.reflexes.filter_cutoff.tolist() == pytest.approx([0.01, 0.01])  # 10 Hz x 1 ms
    filtered.run()
    with pytest.raises(SconeError, match="condition is not runnable"):
        BatchSimulation(scenario(reflex.replace("KP = 1", "KP = 1 condition = 1")), [{}])
    with pytest.raises(SconeError, match="half the control rate"):
        BatchSimulation(scenario(reflex.replace("KP = 1", "KP = 1 filter_cutoff_frequency = 600")), [{}])


def test_filtered_dof_reflex_is_a_butterworth_low_pass_at_the_control_rate():
    """filter_cutoff_frequency: the position through a 2nd-order Butterworth low-pass with normalised cutoff
    (control step x frequency), starting at rest on the first input, and the velocity as the filtered position's
    change per control step (SCONE's DofReflex); compared with scipy.signal's Butterworth design."""
    from scipy import signal

    fc = 10.0 * 0.005  # 10 Hz at the 5 ms control step
    rng = np.random.default_rng(5)
    pos = np.concatenate([np.full(5, 0.2), 0.2 + np.cumsum(rng.normal(0, 0.05, 40))])
    b, a = signal.butter(2, 2 * fc)  # scipy normalises to the Nyquist frequency
    expected = signal.lfilter(b, a, pos, zi=signal.lfilter_zi(b, a) * pos[0])[0]
    rs = reflexes([dict(target=0, kind=1, channels=[0, 0, -1, -1, -1], gain=[1.0, 0.5, 0, 0, 0],
                        offset=[0.1, 0.0, 0, 0, 0], allow_neg=[True, True, True, False, False])], n_muscles=1)
    rs.filter_cutoff = np.array([fc])
    h = rt.SensorHistory(1, 1, 0.005, 0.1)
    got = []
    for _k, p in enumerate(pos):
        h.record(np.array([[p]]))
        got.append(rs.outputs(h, np.ones((1, 0), dtype=bool))[0, 0])
    vel = np.diff(np.concatenate([[expected[0]], expected]))
    assert np.array(got) == pytest.approx(1.0 * (0.1 - expected) + 0.5 * (0.0 - vel), abs=1e-12)
