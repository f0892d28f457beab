"""From built controller blocks (one tree per simulation) to the vectorised run-time controller.

Sensor channels of the shared history, per simulation: for each muscle its normalised fibre length ``L``
(l_m / l_opt), fibre velocity ``V`` (v_m / l_opt, per second), force ``F`` (tendon force / Fmax), spindle ``S``
(``max(0, L + 65/200 sign(V) sqrt|V|)``) and activation ``A``; for each coordinate its position, velocity and
acceleration; for each leg its load (|ground reaction force| / body weight).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from scone_py.controllers import runtime as rt
from scone_py.core.errors import SconeError
from scone_py.core.sides import LEFT, side_of
from scone_py.scenario.blocks.controllers import (
    NOT_RUNNABLE_DOF_REFLEX_KEYS,
    BodyOrientationReflex,
    BodyPointReflex,
    BodyReflex,
    CompositeController,
    DofReflex,
    FeedForwardController,
    GaitStateController,
    MuscleReflex,
    NoiseController,
    PerturbationController,
    ReflexController,
    ScriptController,
    SequentialController,
)
from scone_py.scenario.blocks.functions import PieceWiseLinear

SPINDLE_VELOCITY_FACTOR = 65.0 / 200.0


@dataclass(frozen=True)
class BodySensor:
    """A body sensor of the body reflexes: ``point`` (a body point's position and velocity along ``direction``,
    world frame) or ``orientation`` (a body's Euler angle about axis ``axis_index`` and its angular velocity about
    ``axis``); each gives two channels. A left-side orientation sensor is mirrored as SCONE mirrors it: ``scale``
    (-1 for the x and y angles) multiplies the angle, and ``axis`` is already the mirrored one (x and y negated)."""

    kind: str
    body: str
    offset: tuple = (0.0, 0.0, 0.0)
    direction: tuple = (0.0, 0.0, 0.0)
    axis_index: int = 2
    axis: tuple = (0.0, 0.0, 1.0)
    scale: float = 1.0


@dataclass
class Channels:
    n_muscles: int
    dofs: list[str]
    n_legs: int
    body_sensors: list = None  # BodySensor, two channels each after the leg loads

    @property
    def size(self) -> int:
        return 5 * self.n_muscles + 3 * len(self.dofs) + self.n_legs + 2 * len(self.body_sensors or ())

    def body(self, sensor: BodySensor, k: int) -> int:
        """Channel k (0: position or angle, 1: velocity) of a body sensor."""
        return 5 * self.n_muscles + 3 * len(self.dofs) + self.n_legs + 2 * self.body_sensors.index(sensor) + k

    def muscle(self, sensor: str, m: int) -> int:
        return rt.MUSCLE_SENSORS.index(sensor) * self.n_muscles + m

    def dof(self, sensor: str, d: int) -> int:
        return 5 * self.n_muscles + rt.DOF_SENSORS.index(sensor) * len(self.dofs) + d

    def leg_load(self, leg: int) -> int:
        return 5 * self.n_muscles + 3 * len(self.dofs) + leg


def sensor_frame(ch: Channels, norm_length, fiber_velocity, lopt, tendon_force, fmax, activation, dof_pos,
                 dof_vel, dof_acc, leg_load, out: np.ndarray | None = None) -> np.ndarray:
    """One history frame (nsim, channels) from plant quantities (each (nsim, n)), written into ``out`` when given
    (a history slot, SensorHistory.next_slot): per muscle the normalised fibre length, fibre velocity [l_opt/s],
    tendon force [F_max], spindle rate and activation; per DOF position, velocity and acceleration; per leg load."""
    if out is None:
        out = np.empty((norm_length.shape[0], ch.size))
    write_sensor_frame(norm_length, fiber_velocity, lopt, tendon_force, fmax, activation, dof_pos, dof_vel, dof_acc,
                       leg_load, SPINDLE_VELOCITY_FACTOR, out)
    return out


@njit(cache=True)
def write_sensor_frame(norm_length, fiber_velocity, lopt, tendon_force, fmax, activation, dof_pos, dof_vel, dof_acc,
                       leg_load, spindle_factor, out):
    nsim, nm = norm_length.shape
    nd, nl = dof_pos.shape[1], leg_load.shape[1]
    for s in range(nsim):
        for m in range(nm):
            v = fiber_velocity[s, m] / lopt[s, m]
            sign = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
            out[s, m] = norm_length[s, m]
            out[s, nm + m] = v
            out[s, 2 * nm + m] = tendon_force[s, m] / fmax[s, m]
            out[s, 3 * nm + m] = max(0.0, norm_length[s, m] + spindle_factor * sign * math.sqrt(abs(v)))
            out[s, 4 * nm + m] = activation[s, m]
        k = 5 * nm
        for d in range(nd):
            out[s, k + d] = dof_pos[s, d]
            out[s, k + nd + d] = dof_vel[s, d]
            out[s, k + 2 * nd + d] = dof_acc[s, d]
        k += 3 * nd
        for i in range(nl):
            out[s, k + i] = leg_load[s, i]


@dataclass
class CompiledController:
    """A gait (or plain reflex) controller for a batch."""

    reflexes: rt.ReflexSet
    machine: rt.GaitStateMachine | None
    gate_leg: np.ndarray  # (G,) leg of each conditional-controller instance
    gate_mask: np.ndarray  # (G,) state bitmask
    channels: Channels
    leg_load_delay: float
    max_delay: float
    reflex_names: list = None  # (R,) "<target>" or "<target>-<source>", for recorded channels
    feed_forward: object = None  # rt.FeedForwardSet of the FeedForwardControllers, or None
    perturbations: object = None  # rt.PerturbationSet of the PerturbationControllers, or None
    pushed_bodies: list = None  # per external-force slot (body, point in its frame, PerturbationController)
    noise: object = None  # rt.MotorNoise of the NoiseControllers, or None
    scripts: list = None  # a ScriptSet per ScriptController
    control_parameters: dict = None  # name -> [("gain" | "offset" | "C0", reflex row, column)]
    #: (nsim, R) False where a script disabled the controller a reflex row belongs to; None while none is disabled
    row_enabled: np.ndarray | None = None

    def set_rows_enabled(self, s: int, rows: set, enabled: bool) -> None:
        """Enable or disable the reflex rows ``rows`` of simulation s (a script's controller:set_child_enabled)."""
        if self.row_enabled is None:
            if enabled:
                return
            self.row_enabled = np.ones((self.reflexes.C0.shape[0], len(self.reflex_names)), dtype=bool)
        for r in rows:
            self.row_enabled[s, r] = enabled

    def control_parameter(self, s: int, name: str, rows=None) -> float | None:
        """SCONE's control parameter ``name`` (a reflex gain, offset or C0: ``S11111.soleus.KF``) of simulation s,
        among the reflex rows ``rows`` (default all); None if there is none."""
        for a, r, j in self._control_entries(name, rows):
            return float(a[s, r] if j < 0 else a[s, r, j])
        return None

    def set_control_parameter(self, s: int, name: str, value: float, rows=None) -> int:
        """Set a control parameter of simulation s in every matching reflex row; returns how many were set."""
        n = 0
        for a, r, j in self._control_entries(name, rows):
            if j < 0:
                a[s, r] = value
            else:
                a[s, r, j] = value
            n += 1
        return n

    def _control_entries(self, name: str, rows):
        """(array, reflex row, column; -1 for C0) of control parameter ``name`` in ``rows`` (None: all)."""
        arrays = {"gain": self.reflexes.gain, "offset": self.reflexes.offset, "C0": self.reflexes.C0}
        return [(arrays[kind], r, j) for kind, r, j in self.control_parameters.get(name, ())
                if rows is None or r in rows]

    def gates(self) -> np.ndarray:
        """(nsim, G) which conditional-controller instances are active in the current leg states."""
        if self.machine is None or self.gate_leg.size == 0:
            return np.zeros((self.reflexes.C0.shape[0], 0), dtype=bool)
        out = np.empty((self.machine.state.shape[0], self.gate_leg.size), dtype=np.bool_)
        _gates(self.machine.state, self.gate_leg.astype(np.int64, copy=False),
               self.gate_mask.astype(np.int64, copy=False), out)
        return out

    def update_states(self, history: rt.SensorHistory, channels: np.ndarray, delays: np.ndarray,
                      body_com: np.ndarray, foot_bodies: np.ndarray, pelvis: int) -> np.ndarray:
        """The gait state machine advanced from the legs' delayed loads (history channels, delays (nsim, legs))
        and the feet's forward position from the pelvis (the bodies' centres of mass body_com (nsim, nbody, 3)),
        and the conditional-controller gates of the new states, (nsim, G): ``machine.update`` and ``gates`` in one
        kernel call."""
        m, th = self.machine, self.machine.th
        out = np.empty((m.state.shape[0], self.gate_leg.size), dtype=np.bool_)
        states_and_gates(history.frames, history.count, history.capacity, history.time, history.dt, channels,
                         delays, body_com, foot_bodies, pelvis, m.state, th.stance_load, th.swing_load, th.landing,
                         th.late_stance, th.liftoff, m.leg_length, m.allow_stance_swing,
                         self.gate_leg.astype(np.int64, copy=False), self.gate_mask.astype(np.int64, copy=False),
                         out)
        return out


@njit(cache=True)
def states_and_gates(frames, count, capacity, t, dt, channels, delays, body_com, foot_bodies, pelvis, state,
                     stance_th, swing_th, landing_th, late_th, liftoff_th, leg_length, allow_ss, gate_leg, gate_mask,
                     out):
    """SensorHistory.delayed of the leg loads, the feet's x relative to the pelvis, _gait_kernel and _gates."""
    nsim = state.shape[0]
    load = np.empty((nsim, channels.shape[0]))
    rt._delayed(frames, count, capacity, t, dt, channels, delays, load)
    pos = np.empty((nsim, foot_bodies.shape[0]))
    for s in range(nsim):
        for i in range(foot_bodies.shape[0]):
            pos[s, i] = body_com[s, foot_bodies[i], 0] - body_com[s, pelvis, 0]
    rt._gait_kernel(state, load, pos, stance_th, swing_th, landing_th, late_th, liftoff_th, leg_length, allow_ss)
    _gates(state, gate_leg, gate_mask, out)


@njit(cache=True)
def _gates(state, gate_leg, gate_mask, out):
    """out[s, g]: leg gate_leg[g]'s state (-1: unknown) is one of the states in bitmask gate_mask[g]."""
    for s in range(state.shape[0]):
        for g in range(gate_leg.shape[0]):
            st = state[s, gate_leg[g]]
            out[s, g] = st >= 0 and ((gate_mask[g] >> st) & 1) == 1


#: an always-open time window: (from [s], until [s], time offset of the controller's clock [s])
ALWAYS = (-np.inf, np.inf, 0.0)


def _active_window(comp, window):
    """A controller's own start_time / stop_time (on its own clock) narrowed into its parent's window."""
    lo, hi, offset = window
    if comp.settings.disabled:  # switched off: never active (its parameters still exist, as in SCONE)
        return np.inf, -np.inf, offset
    start, stop = comp.settings.start_time or 0.0, comp.settings.stop_time or 0.0
    lo = max(lo, offset + start) if start else lo
    hi = min(hi, offset + stop) if stop else hi
    return lo, hi, offset


def _walk(comp, gate, out, window=ALWAYS):
    """(reflex component, gate index, time window) triples in creation order."""
    if isinstance(comp, (MuscleReflex, DofReflex, BodyReflex)):
        out.append((comp, gate, window))
        return
    for c in comp.children:
        _walk(c, gate, out, window)


@dataclass
class _Tree:
    """What collecting one simulation's controller tree gathers: reflex rows, gates (the GaitStateController's
    conditional controllers: their legs and state masks) and feed-forward functions."""

    s: int  # the simulation's index
    rows: list
    gate_leg: list
    gate_mask: list
    counter: list  # [the next gate's index]
    feed: list
    pushes: list = None  # (PerturbationController, window) pairs
    noise: list = None  # (NoiseController, window) pairs
    scripts: list = None  # (ScriptController, window) pairs


def _gait_state(root, tree: _Tree, window, gate: int):
    """A GaitStateController: its conditional controllers become gates, and their children run on a clock that
    starts when their state becomes active."""
    if gate >= 0:
        raise SconeError("a GaitStateController inside a GaitStateController is not runnable", root.node.key_loc)
    for cc in root.children:
        for child in cc.children:
            if tree.s == 0:
                tree.gate_leg.append(child.leg.index)
                tree.gate_mask.append(int(child.state_mask, 2))
            _collect(child, tree, window, gate=tree.counter[0])
            tree.counter[0] += 1
    return root


def _reflexes(root, tree: _Tree, window, gate: int):
    _walk(root, gate, tree.rows, window)
    return None


def _feed_forward(root, tree: _Tree, window, gate: int):
    for fn, targets in zip(root.children, root.function_targets):
        tree.feed.append((fn, targets, window, gate))
    return None


def body_sensor(comp) -> BodySensor:
    """The body sensor a BodyPointReflex or BodyOrientationReflex reads."""
    v = comp.settings
    if isinstance(comp, BodyPointReflex):
        return BodySensor("point", comp.source_body, tuple(v.offset), tuple(v.direction))
    return orientation_sensor(comp.source_body, comp.axis_index, tuple(float(a) for a in v.axis), comp.side)


def orientation_sensor(body: str, axis_index: int, axis: tuple, reflex_side: str | None) -> BodySensor:
    """SCONE's BodyEulerOriSensor and BodyAngularVelocitySensor of a BodyOrientationReflex (SCONE 2.0.6 on,
    ``Sensors.cpp``, ``Side.h``): the sensor's side is the body's (``femur_l``; so a right-side reflex reading
    ``femur_o`` has a left sensor) or, for a body without a side (``torso``), the reflex's; on the left side the
    Euler angles about x and y change sign (``GetSidedAxisScale``) and the angular velocity's axis has its x and y
    negated (``GetSidedAxis``), so that both legs read the same value in a mirror-symmetric gait. A planar model's z
    axis is not mirrored."""
    side = side_of(body) or reflex_side
    scale = 1.0
    if side == LEFT:
        axis = (-axis[0], -axis[1], axis[2])
        scale = -1.0 if axis_index != 2 else 1.0
    return BodySensor("orientation", body, axis_index=axis_index, axis=axis, scale=scale)


def _perturbation(root, tree: _Tree, window, gate: int):
    """A PerturbationController: its pushes, in its parent's time window (its own start_time is its first push,
    and a push that started before its stop_time lasts its duration, as in SCONE)."""
    if gate >= 0:
        raise SconeError("a PerturbationController inside a GaitStateController is not runnable",
                         root.node.key_loc, "put it beside the GaitStateController in a CompositeController")
    tree.pushes.append((root, window))
    return None


def _noise(root, tree: _Tree, window, gate: int):
    """A NoiseController: its noise is added to the sum of the other controllers' outputs."""
    if gate >= 0:
        raise SconeError("a NoiseController inside a GaitStateController is not runnable", root.node.key_loc,
                         "put it beside the GaitStateController in a CompositeController")
    tree.noise.append((root, window))
    return None


def _script(root, tree: _Tree, window, gate: int):
    """A ScriptController: its script runs every control step in its window; its children as a composite's."""
    if gate >= 0:
        raise SconeError("a ScriptController inside a GaitStateController is not runnable", root.node.key_loc,
                         "put it beside the GaitStateController in a CompositeController")
    tree.scripts.append((root, window))
    return _composite(root, tree, window, gate)


def _composite(root, tree: _Tree, window, gate: int):
    """Composite / Sequential controllers: the children's outputs add up; a Sequential one gives each child its time
    window and a clock that starts at the child's start, as SCONE's SequentialController."""
    found = None
    starts = None
    if isinstance(root, SequentialController):
        starts = np.concatenate([[0.0], np.cumsum(root.intervals)])
    for k, child in enumerate(root.children):
        w = window
        if starts is not None:  # child k runs from starts[k] (the first from -inf) to starts[k + 1]
            lo = -np.inf if k == 0 else max(window[0], window[2] + starts[k])
            hi = np.inf if k == len(root.children) - 1 else min(window[1], window[2] + starts[k + 1])
            w = (lo, hi, window[2] + starts[k])
        gait = _collect(child, tree, w, gate)
        if gait is not None:
            if found is not None:
                raise SconeError("scone-py runs one GaitStateController per scenario", gait.node.key_loc)
            found = gait
    return found


#: the runtime of each controller block type (a subclass finds its nearest declared base: SequentialController
#: is a CompositeController)
COLLECTORS = {GaitStateController: _gait_state, ReflexController: _reflexes, FeedForwardController: _feed_forward,
              CompositeController: _composite, PerturbationController: _perturbation,
              NoiseController: _noise, ScriptController: _script}


def _collect(root, tree: _Tree, window=ALWAYS, gate: int = -1):
    """Reflex rows and feed-forward functions of one simulation's controller tree; returns the GaitStateController
    found, if any."""
    if not isinstance(root, PerturbationController):  # its own start / stop times are its schedule's
        window = _active_window(root, window)
    elif root.settings.disabled:
        return None
    collector = next((COLLECTORS[k] for k in type(root).__mro__ if k in COLLECTORS), None)
    if collector is None:
        raise SconeError(f"{root.type_name} is not runnable in this version of scone-py yet", root.node.key_loc)
    return collector(root, tree, window, gate)


def compile_controller(trees: list, model_names: list[str], muscle_params: np.ndarray, dofs: list[str],
                       legs: list, leg_lengths: np.ndarray, control_step: float = 0.005,
                       duration: float = 0.0, param_values: list | None = None,
                       motors: list[str] | None = None) -> CompiledController:
    """Compile one controller component tree per simulation (same structure, different parameter values).
    ``model_names`` are the muscles; the controls are the muscles' and then those of the joint motors'
    coordinates ``motors`` (torque inputs, N m)."""
    nsim = len(trees)
    actuators = list(model_names) + list(motors or [])
    ch = Channels(len(model_names), dofs, len(legs))
    per_sim_rows = []
    gate_leg, gate_mask = [], []
    machines = []
    gait_roots = []
    per_sim_feed = []
    per_sim_pushes = []
    per_sim_noise = []
    per_sim_scripts = []
    for s, root in enumerate(trees):
        rows, feed, pushes, noise, scripts = [], [], [], [], []
        gait = _collect(root, _Tree(s, rows, gate_leg, gate_mask, [0], feed, pushes, noise, scripts))
        per_sim_scripts.append(scripts)
        per_sim_feed.append(feed)
        per_sim_pushes.append(pushes)
        per_sim_noise.append(noise)
        if gait is not None:
            machines.append(gait.leg_thresholds)
            if s == 0:
                gait_roots.append(gait)
        per_sim_rows.append(rows)
    R = len(per_sim_rows[0])
    if any(len(r) != R for r in per_sim_rows):
        raise ValueError("controller trees differ in structure")
    ch.body_sensors = list(dict.fromkeys(body_sensor(c) for c, _, _ in per_sim_rows[0] if isinstance(c, BodyReflex)))
    # the reflexes a ScriptController's script may retune (its control parameters): every gain column reads its
    # sensor, zero or not (a zero gain adds 0.0: the same result)
    script_rows = [_rows_below(comp, per_sim_rows[0]) for comp, _ in per_sim_scripts[0]]
    scripted = [any(r in rows for rows in script_rows) for r in range(R)]
    target = np.zeros(R, dtype=np.int64)
    kind = np.zeros(R, dtype=np.int64)
    gate = np.zeros(R, dtype=np.int64)
    channels = np.full((R, 5), -1, dtype=np.int64)
    allow = np.zeros((R, 5), dtype=bool)
    cond_ch = np.full((R, 2), -1, dtype=np.int64)
    parent_ch = np.full((R, 5), -1, dtype=np.int64)
    parent_sign, mirror = np.ones(R), np.ones(R)
    window = np.zeros((nsim, R, 2))
    filter_cutoff = np.zeros(R)
    gain = np.zeros((nsim, R, 5))
    offset = np.zeros((nsim, R, 5))
    C0, delay, lo, hi = (np.zeros((nsim, R)) for _ in range(4))
    cdelay, pmin, pmax = np.zeros((nsim, R)), np.full((nsim, R), -1e12), np.full((nsim, R), 1e12)
    reflex_names = []
    for r in range(R):
        comp, g, _ = per_sim_rows[0][r]
        source = comp.source_dof if isinstance(comp, DofReflex) else comp.source_body if isinstance(
            comp, BodyReflex) else comp.source_muscle
        reflex_names.append(comp.target_muscle if source == comp.target_muscle else f"{comp.target_muscle}-{source}")
        gate[r] = g
        target[r] = actuators.index(comp.target_muscle)
        if isinstance(comp, BodyReflex):
            kind[r] = 3
            sensor = body_sensor(comp)
            gains = ("KP", "KV", "KA") if isinstance(comp, BodyPointReflex) else ("KP", "KV")
            for j, k in enumerate(gains):
                used = any(getattr(per_sim_rows[s][r][0].settings, k) != 0 for s in range(nsim))
                if used or (scripted[r] and k != "KA"):
                    if k == "KA":
                        raise SconeError("BodyPointReflex KA (acceleration feedback) is not runnable in scone-py "
                                         "yet", (comp.child_node("KA") or comp.node).loc,
                                         "remove KA (SCONE's default is 0)")
                    channels[r, j] = ch.body(sensor, j)
                allow[r, j] = True if isinstance(comp, BodyPointReflex) else getattr(
                    comp.settings, ("allow_neg_P", "allow_neg_V")[j])
        elif isinstance(comp, DofReflex):
            for key in NOT_RUNNABLE_DOF_REFLEX_KEYS:
                if getattr(comp.settings, key):
                    raise SconeError(f"DofReflex {key} is not runnable in scone-py yet", (comp.child_node(key)
                                     or comp.node).loc, f"remove {key} (SCONE's default is 0)")
            kind[r] = 1
            d = dofs.index(comp.source_dof)
            keys = (("P0", "KP", "allow_neg_P", "P"), ("V0", "KV", "allow_neg_V", "V"),
                    ("A0", "KA", "allow_neg_A", "A"))
            parent = getattr(comp, "source_parent_dof", None)
            for j, (_ofs, k, neg, sensor) in enumerate(keys):
                if scripted[r] or any(getattr(per_sim_rows[s][r][0].settings, k) != 0 for s in range(nsim)):
                    channels[r, j] = ch.dof(sensor, d)
                    if parent:
                        parent_ch[r, j] = ch.dof(sensor, dofs.index(parent))
                allow[r, j] = getattr(comp.settings, neg)
            if parent:
                # SCONE (DofReflex, since 2025-06): a left-side coordinate subtracts an unsided parent
                parent_sign[r] = -1.0 if side_of(comp.source_dof) == "l" and side_of(parent) is None else 1.0
            if comp.settings.mirror_left and comp.side == "l":
                mirror[r] = -1.0
            fc = float(comp.settings.filter_cutoff_frequency)
            if fc:
                filter_cutoff[r] = fc * control_step
                if not 0 < filter_cutoff[r] < 0.5:
                    raise SconeError(f"DofReflex filter_cutoff_frequency {fc:g} Hz must be between 0 and half the "
                                     f"control rate ({0.5 / control_step:g} Hz)",
                                     comp.child_node("filter_cutoff_frequency").loc)
                if channels[r, 0] < 0:  # the filter reads the position even when only KV is set
                    channels[r, 0] = ch.dof("P", d)
                    if parent:
                        parent_ch[r, 0] = ch.dof("P", dofs.index(parent))
        else:
            kind[r] = 2 if hasattr(comp, "condition_dof") else 0
            m = model_names.index(comp.source_muscle)
            keys = (("L0", "KL", "allow_neg_L", "L"), ("V0", "KV", "allow_neg_V", "V"),
                    ("F0", "KF", "allow_neg_F", "F"), ("S0", "KS", "allow_neg_S", "S"),
                    ("A0", "KA", "allow_neg_A", "A"))
            for j, (_ofs, k, neg, sensor) in enumerate(keys):
                if scripted[r] or any(getattr(per_sim_rows[s][r][0].settings, k) != 0 for s in range(nsim)):
                    channels[r, j] = ch.muscle(sensor, m)
                allow[r, j] = getattr(comp.settings, neg)
            if kind[r] == 2:
                d = dofs.index(comp.condition_dof)
                cond_ch[r] = ch.dof("P", d), ch.dof("V", d)
        for s in range(nsim):
            c, _, (lo_t, hi_t, _) = per_sim_rows[s][r]
            window[s, r] = lo_t, hi_t
            v = c.settings
            names = ("L0", "V0", "F0", "S0", "A0") if kind[r] in (0, 2) else ("P0", "V0", "A0")
            gains = ("KL", "KV", "KF", "KS", "KA") if kind[r] in (0, 2) else ("KP", "KV", "KA")
            if isinstance(c, BodyOrientationReflex):
                names, gains = names[:2], gains[:2]
            for j, (o, k) in enumerate(zip(names, gains)):
                offset[s, r, j] = getattr(v, o)
                gain[s, r, j] = getattr(v, k)
            C0[s, r], delay[s, r] = v.C0, v.delay
            lo[s, r], hi[s, r] = v.min_control_value, v.max_control_value
            if kind[r] == 2:
                cdelay[s, r], pmin[s, r], pmax[s, r] = c.condition["delay"], c.condition["pos_min"], \
                    c.condition["pos_max"]
    reflexes = rt.ReflexSet(target, kind, gate, channels, allow, gain, offset, C0, delay, lo, hi, cond_ch, cdelay,
                            pmin, pmax, len(actuators), parent_ch, parent_sign, mirror)
    machine = None
    leg_delay = 0.0
    if machines:
        th = {k: np.array([[leg[k] for leg in m] for m in machines]) for k in machines[0][0]}
        machine = rt.GaitStateMachine(rt.LegThresholds(
            th["stance_load_threshold"], th["swing_load_threshold"], th["landing_threshold"],
            th["late_stance_threshold"], th["liftoff_threshold"]), leg_lengths,
            bool(gait_roots[0].settings.allow_stance_swing_transition))
        leg_delay = float(gait_roots[0].settings.leg_load_sensor_delay)
    max_delay = float(max(delay.max(initial=0.0), cdelay.max(initial=0.0), leg_delay))
    reflexes.window = window
    control_parameters: dict[str, list] = {}  # SCONE's control parameters: name -> [(array, reflex, column)]
    for r in range(R):
        comp = per_sim_rows[0][r][0]
        muscle = kind[r] in (0, 2)
        offsets = ("L0", "V0", "F0", "S0", "A0") if muscle else ("P0", "V0", "A0")
        gains = ("KL", "KV", "KF", "KS", "KA") if muscle else ("KP", "KV", "KA")
        prefix = getattr(comp, "param_prefix", "")
        for j, (o, k) in enumerate(zip(offsets, gains)):
            control_parameters.setdefault(prefix + o, []).append(("offset", r, j))
            control_parameters.setdefault(prefix + k, []).append(("gain", r, j))
        control_parameters.setdefault(prefix + "C0", []).append(("C0", r, -1))
    reflexes.filter_cutoff = filter_cutoff
    out = CompiledController(reflexes, machine, np.array(gate_leg, dtype=np.int64),
                             np.array(gate_mask, dtype=np.int64), ch, leg_delay, max_delay, reflex_names,
                             compile_feed_forward(per_sim_feed, actuators))
    out.control_parameters = control_parameters
    out.perturbations, out.pushed_bodies = compile_perturbations(per_sim_pushes, duration)
    out.noise = compile_noise(per_sim_noise, param_values, len(actuators))
    out.scripts = [ScriptSet([sims[k][0].script for sims in per_sim_scripts],
                             np.array([sims[k][1][:2] for sims in per_sim_scripts]), script_rows[k],
                             [(getattr(child.settings, "name", "") or child.type_name,
                               (child_reflex_rows(child, per_sim_rows[0]), child.type_name))
                              for child in per_sim_scripts[0][k][0].children])
                   for k in range(len(per_sim_scripts[0]))]
    return out


@dataclass
class ScriptSet:
    """One ScriptController of a batch: each simulation's script (scone_py.scenario.scripts.Script), its time
    window (nsim, 2) and the reflex rows inside it (whose control parameters its script may set)."""

    scripts: list
    window: np.ndarray
    rows: set
    #: per child controller of the ScriptController (in order): its name and the reflex rows below it
    children: list = None


def child_reflex_rows(child, rows: list) -> set:
    """The reflex rows of a ScriptController's child controller: the reflexes below it, or the child itself where it
    is a reflex."""
    return _rows_below(child, rows) | {r for r, (c, _, _) in enumerate(rows) if c is child}


def _rows_below(comp, rows: list) -> set:
    """The indices of the reflex rows (component, gate, window) whose component lies below ``comp``."""
    below = set()
    stack = list(comp.children)
    while stack:
        c = stack.pop()
        below.add(id(c))
        stack.extend(c.children)
    return {r for r, (c, _, _) in enumerate(rows) if id(c) in below}


def compile_noise(per_sim_noise: list, param_values: list | None, n_muscles: int):
    """rt.MotorNoise of the NoiseControllers (None without any). ``param_values``: each simulation's parameter
    values in the scenario's order, for random_seed = 0."""
    first = per_sim_noise[0]
    if not first:
        return None
    nsim, N = len(per_sim_noise), len(first)
    base, prop, seeds = np.zeros((N, nsim)), np.zeros((N, nsim)), np.zeros((N, nsim), dtype=np.int64)
    window = np.zeros((N, nsim, 2))
    for s, noise in enumerate(per_sim_noise):
        for k, (comp, (lo, hi, _)) in enumerate(noise):
            v = comp.settings
            base[k, s], prop[k, s] = v.base_noise, v.proportional_noise
            seed = int(v.random_seed)
            if seed == 0:
                seed = rt.derived_seed(param_values[s] if param_values else [])
            seeds[k, s] = seed
            window[k, s] = lo, hi
    return rt.MotorNoise(base, prop, window, seeds, n_muscles)


def compile_perturbations(per_sim_pushes: list, duration: float):
    """(rt.PerturbationSet or None, [(body, point, PerturbationController)] per external-force slot): one slot per
    body pushed; the PerturbationControllers on one body must push at one point (SCONE's rule)."""
    first = per_sim_pushes[0]
    if not first:
        return None, []
    slots: list = []
    slot_of = []
    for comp, _ in first:
        body, point = comp.settings.body, tuple(comp.settings.position_offset)
        k = next((i for i, (b, _, _) in enumerate(slots) if b == body), None)
        if k is None:
            slots.append((body, point, comp))
            k = len(slots) - 1
        elif not np.allclose(slots[k][1], point):
            raise SconeError(f"PerturbationControllers cannot push body '{body}' at two different points "
                             f"({slots[k][1]} and {point})", comp.child_node("position_offset").loc
                             if comp.child_node("position_offset") else comp.node.key_loc,
                             "give every PerturbationController on one body the same position_offset")
        slot_of.append(k)
    force = np.array([[*c.settings.force, *c.settings.moment] for c, _ in first], dtype=float)
    per_sim = []
    for pushes in per_sim_pushes:
        rows = []
        for r, (comp, (lo, hi, offset)) in enumerate(pushes):
            for a, b in comp.schedule(duration - offset):
                a, b = max(a + offset, lo), min(b + offset, hi)
                if a < b:
                    rows.append((r, a, b))
        per_sim.append(rows)
    # one column per (controller, k-th push): the simulations' k-th pushes of a controller share a column
    columns = sorted({(r, k) for rows in per_sim for r, k, _ in _numbered(rows)})
    col = {c: j for j, c in enumerate(columns)}
    start, stop = np.full((len(per_sim), len(columns)), np.inf), np.full((len(per_sim), len(columns)), np.inf)
    row = np.array([r for r, _ in columns], dtype=np.int64)
    for s, rows in enumerate(per_sim):
        for (r, k, (a, b)) in _numbered(rows):
            start[s, col[(r, k)]], stop[s, col[(r, k)]] = a, b
    return rt.PerturbationSet(start, stop, row, force, np.array(slot_of, dtype=np.int64), len(slots)), slots


def _numbered(rows):
    """(controller row, its k-th push, (start, stop)) for rows of (controller row, start, stop)."""
    count: dict = {}
    out = []
    for r, a, b in rows:
        k = count.get(r, 0)
        count[r] = k + 1
        out.append((r, k, (a, b)))
    return out


def compile_feed_forward(per_sim_feed: list, model_names: list[str]):
    """The feed-forward functions of a batch as one rt.FeedForwardSet (None without any)."""
    first = per_sim_feed[0]
    if not first:
        return None
    nsim, F = len(per_sim_feed), len(first)
    kinds = np.array([rt.FUNCTION_KINDS.index(getattr(fn, "kind", fn.type_name)) for fn, _, _, _ in first],
                     dtype=np.int64)
    gates = np.array([g for _, _, _, g in first], dtype=np.int64)
    npts = max(len(getattr(fn, "points", ())) or len(getattr(fn, "coefficients", ())) or 4 for fn, _, _, _ in first)
    x, y = np.zeros((nsim, F, npts)), np.zeros((nsim, F, npts))
    count = np.zeros(F, dtype=np.int64)
    flat = np.zeros(F, dtype=bool)
    win = np.zeros((nsim, F, 3))
    targets = []
    for f, (fn, names, _, _) in enumerate(first):
        targets.append([model_names.index(m) for m in names])
        flat[f] = isinstance(fn, PieceWiseLinear) and bool(fn.settings.flat_extrapolation)  # only it declares one
    for s, feed in enumerate(per_sim_feed):
        for f, (fn, _, w, _) in enumerate(feed):
            win[s, f] = w
            if hasattr(fn, "points"):
                pts = fn.points
                count[f] = len(pts)
                x[s, f, :len(pts)] = [p[0] for p in pts]
                y[s, f, :len(pts)] = [p[1] for p in pts]
            elif hasattr(fn, "coefficients"):
                count[f] = len(fn.coefficients)
                y[s, f, :count[f]] = fn.coefficients
            else:  # SineWave
                count[f] = 4
                y[s, f, :4] = [getattr(fn.settings, k) for k in ("amplitude", "frequency", "phase", "offset")]
    return rt.FeedForwardSet(kinds, count, flat, x, y, win, targets, len(model_names), gates)
