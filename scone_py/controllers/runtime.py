"""Reflex gait control at run time, vectorised over a batch of simulations.

Three pieces, each with SCONE's semantics (``scone/controllers/GaitStateController.cpp``, ``MuscleReflex.h/.cpp``,
``DofReflex.cpp``, ``ConditionalMuscleReflex.cpp``, ``model/SensorDelayAdapter.cpp``, ``core/Storage.h``):

* :class:`SensorHistory`: every delayed sensor is sampled into a shared table once per control step (a frame at
  t = 0 and one after every step); a delayed value is read at ``t - delay * sensor_delay_scaling_factor``, linearly
  interpolated between frames, clamped to the first / last frame.
* :class:`GaitStateMachine`: per leg the states EarlyStance, LateStance, Liftoff, Swing, Landing (and Unknown at the
  start), from leg load and the foot's sagittal position relative to the pelvis, with the contralateral-load rule
  for Liftoff. All legs' flags are computed first, then each leg is updated.
* :class:`ReflexSet`: all reflexes of a controller, one row each, evaluated at once:
  MuscleReflex ``u = C0 + sum_X K_X (X - X0)`` with ``(X - X0)`` clamped at zero *before* the gain when
  ``allow_neg_X = 0``; DofReflex ``u = C0 + KP (P0 - p) + KV (V0 - v) + KA (A0 - a)`` with each term clamped at zero
  *after* the gain when not allowed negative; a ConditionalMuscleReflex outputs only ``C0`` while its coordinate is
  outside ``[pos_min, pos_max]`` and moving further out. Each reflex output is clamped to its
  ``[min_control_value, max_control_value]``, outputs add up per target muscle, and only reflexes whose
  conditional controller is active contribute.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

#: gait states, as numbered in SCONE
UNKNOWN, EARLY_STANCE, LATE_STANCE, LIFTOFF, SWING, LANDING = -1, 0, 1, 2, 3, 4
STATE_NAMES = {UNKNOWN: "Unknown", EARLY_STANCE: "EarlyStance", LATE_STANCE: "LateStance", LIFTOFF: "Liftoff",
               SWING: "Swing", LANDING: "Landing"}


class SensorHistory:
    """Delayed sensor values of ``nsim`` simulations and ``nchannels`` channels, one frame per control step."""

    def __init__(self, nsim: int, nchannels: int, dt: float, max_delay: float):
        self.dt = float(dt)
        self.capacity = int(math.ceil(max_delay / dt)) + 3
        self.frames = np.zeros((self.capacity, nsim, nchannels))
        self.count = 0

    @property
    def time(self) -> float:
        """Time of the newest frame (frame k is at k * dt)."""
        return (self.count - 1) * self.dt

    def record(self, values: np.ndarray) -> None:
        self.frames[self.count % self.capacity] = values
        self.count += 1

    def next_slot(self) -> np.ndarray:
        """The (nsim, nchannels) frame the next record fills, to be written in place; commit() records it."""
        return self.frames[self.count % self.capacity]

    def commit(self) -> None:
        """Record the frame written into next_slot()."""
        self.count += 1

    def clear(self) -> None:
        """Forget every frame (the next record is the first)."""
        self.count = 0

    def delayed(self, channels: np.ndarray, delays: np.ndarray) -> np.ndarray:
        """Values of ``channels`` (R,) delayed by ``delays`` (nsim, R) [s] at the newest frame's time."""
        if self.count == 0:
            raise RuntimeError("no sensor frame recorded yet")
        shape = (self.frames.shape[1], len(channels))
        if delays.shape != shape or delays.dtype != np.float64 or not delays.flags.c_contiguous:
            delays = np.ascontiguousarray(np.broadcast_to(delays, shape), dtype=float)
        out = np.empty(shape)
        _delayed(self.frames, self.count, self.capacity, self.time, self.dt,
                 np.ascontiguousarray(channels, dtype=np.int64), delays, out)
        return out


@njit(cache=True)
def _delayed(frames, count, capacity, t, dt, channels, delays, out):
    """out[s, r] = channel channels[r] of simulation s at t - delays[s, r], linearly interpolated between frames
    (frame k at k * dt) and clamped to the oldest and newest frame kept."""
    oldest = max(0, count - capacity)
    for s in range(out.shape[0]):
        for r in range(out.shape[1]):
            if delays[s, r] == 0.0:  # no delay: the newest frame itself (see _delayed_value)
                out[s, r] = frames[(count - 1) % capacity, s, channels[r]]
                continue
            pos = min(max((t - delays[s, r]) / dt, float(oldest)), float(count - 1))
            i0 = np.int64(np.floor(pos))
            i1 = min(i0 + 1, count - 1)
            w = pos - i0
            f0 = frames[i0 % capacity, s, channels[r]]
            f1 = frames[i1 % capacity, s, channels[r]]
            out[s, r] = f0 + w * (f1 - f0)


@dataclass
class LegThresholds:
    """Per simulation and leg: (nsim, nlegs) arrays."""

    stance_load: np.ndarray
    swing_load: np.ndarray
    landing: np.ndarray
    late_stance: np.ndarray
    liftoff: np.ndarray


class GaitStateMachine:
    """SCONE's GaitStateController leg states for a batch; legs 0 and 1 are each other's contralateral leg."""

    def __init__(self, thresholds: LegThresholds, leg_length: np.ndarray, allow_stance_swing: bool = False):
        self.th = thresholds
        self.leg_length = np.asarray(leg_length, dtype=float)  # (nlegs,)
        nsim, nlegs = thresholds.stance_load.shape
        self.state = np.full((nsim, nlegs), UNKNOWN, dtype=np.int64)
        self.allow_stance_swing = allow_stance_swing

    def update(self, load: np.ndarray, sagittal_pos: np.ndarray) -> np.ndarray:
        """Advance the states from leg load [BW] and foot position relative to the pelvis [m], (nsim, nlegs)."""
        th = self.th
        _gait_kernel(self.state, np.ascontiguousarray(load, dtype=float),
                     np.ascontiguousarray(sagittal_pos, dtype=float), th.stance_load, th.swing_load, th.landing,
                     th.late_stance, th.liftoff, self.leg_length, self.allow_stance_swing)
        return self.state


@njit(cache=True)
def _gait_kernel(state, load, pos, stance_th, swing_th, landing_th, late_th, liftoff_th, leg_length, allow_ss):
    """GaitStateController::UpdateLegStates for every simulation: all flags first, then each leg."""
    nsim, nlegs = state.shape
    stance = np.empty(nlegs, dtype=np.bool_)
    swing = np.empty(nlegs, dtype=np.bool_)
    late = np.empty(nlegs, dtype=np.bool_)
    lift = np.empty(nlegs, dtype=np.bool_)
    land = np.empty(nlegs, dtype=np.bool_)
    for s in range(nsim):
        for leg in range(nlegs):
            L = leg_length[leg]
            stance[leg] = load[s, leg] > stance_th[s, leg]
            swing[leg] = load[s, leg] <= swing_th[s, leg]
            late[leg] = pos[s, leg] < L * late_th[s, leg]
            lift[leg] = pos[s, leg] < L * liftoff_th[s, leg]
            land[leg] = pos[s, leg] > L * landing_th[s, leg]
        for leg in range(nlegs):
            mir = leg ^ 1
            st = state[s, leg]
            behind = stance[mir] and pos[s, leg] < pos[s, mir]
            new = st
            if st == UNKNOWN:
                if stance[leg]:
                    new = LIFTOFF if behind else (LATE_STANCE if late[leg] else EARLY_STANCE)
                else:
                    new = LANDING if land[leg] else SWING
            elif st == EARLY_STANCE:
                if allow_ss and swing[leg]:
                    new = SWING
                elif behind:
                    new = LIFTOFF
                elif late[leg]:
                    new = LATE_STANCE
            elif st == LATE_STANCE:
                if allow_ss and swing[leg]:
                    new = SWING
                elif behind or lift[leg]:
                    new = LIFTOFF
            elif st == LIFTOFF:
                if swing[leg]:
                    new = SWING
            elif st == SWING:
                if stance[leg] and pos[s, leg] > pos[s, mir]:
                    new = EARLY_STANCE
                if not stance[leg] and land[leg]:
                    new = LANDING
            elif st == LANDING:
                if stance[leg]:
                    new = EARLY_STANCE
            state[s, leg] = new


@njit(cache=True)
def _delayed_value(frames, count, capacity, dt, s, ch, delay):
    """One delayed value of simulation s, channel ch (SensorHistory.delayed for a single entry); no delay reads the
    newest frame itself (``(t - 0) / dt`` can round below its index, which would blend in the frame before)."""
    if delay == 0.0:
        return frames[(count - 1) % capacity, s, ch]
    pos = ((count - 1) * dt - delay) / dt
    oldest = max(0, count - capacity)
    if pos < oldest:
        pos = oldest
    if pos > count - 1:
        pos = count - 1
    i0 = int(np.floor(pos))
    i1 = min(i0 + 1, count - 1)
    w = pos - i0
    f0 = frames[i0 % capacity, s, ch]
    return f0 + w * (frames[i1 % capacity, s, ch] - f0)


@njit(cache=True)
def _reflex_kernel(frames, count, capacity, dt, fr, fj, fch, sign, clamp_err, clamp_term, delay, scale, offset,
                   gain, C0, min_u, max_u, gate, active, cond, cond_ch, cond_delay, pos_min, pos_max, fpch, fpsign,
                   fmirror, override, out):
    """ReflexSet.outputs for every simulation (see the module docstring for the rules). A DofReflex's sensor value
    is (source + parent_sign x parent) x mirror, with the parent channel fpch (-1: none); a non-NaN
    override[s, r, j] replaces it (the filtered position and velocity of a filtered DofReflex)."""
    nsim, R = C0.shape
    for s in range(nsim):
        for r in range(R):
            out[s, r] = C0[s, r]
        for k in range(fr.shape[0]):
            r, j = fr[k], fj[k]
            x = override[s, r, j]
            if x != x:  # NaN: no override
                x = _delayed_value(frames, count, capacity, dt, s, fch[k], delay[s, r] * scale[s])
                if fpch[k] >= 0:
                    x += fpsign[k] * _delayed_value(frames, count, capacity, dt, s, fpch[k], delay[s, r] * scale[s])
                x *= fmirror[k]
            err = sign[k] * (x - offset[s, r, j])
            if clamp_err[k] and err < 0.0:
                err = 0.0
            term = gain[s, r, j] * err
            if clamp_term[k] and term < 0.0:
                term = 0.0
            out[s, r] += term
        for k in range(cond.shape[0]):
            r = cond[k]
            d = cond_delay[s, r] * scale[s]
            pos = _delayed_value(frames, count, capacity, dt, s, cond_ch[r, 0], d)
            vel = _delayed_value(frames, count, capacity, dt, s, cond_ch[r, 1], d)
            if pos < pos_min[s, r]:
                violation = pos - pos_min[s, r]
            elif pos > pos_max[s, r]:
                violation = pos - pos_max[s, r]
            else:
                violation = 0.0
            if violation != 0.0 and (violation < 0.0) == (vel < 0.0):
                out[s, r] = C0[s, r]
        for r in range(R):
            v = min(max(out[s, r], min_u[s, r]), max_u[s, r])
            if gate[r] >= 0 and not active[s, gate[r]]:
                v = 0.0
            out[s, r] = v


@njit(cache=True)
def reflex_excitation(frames, count, capacity, dt, fr, fj, fch, sign, clamp_err, clamp_term, delay, scale, offset,
                      gain, C0, min_u, max_u, gate, active, cond, cond_ch, cond_delay, pos_min, pos_max, fpch, fpsign,
                      fmirror, override, out, target, amin, amax, u):
    """The reflexes' outputs (_reflex_kernel into out), their sum per target muscle (_sum_by_target into u, from
    zero) and that sum clamped to each muscle's activation range [amin, amax] (clamp_excitation), in one call."""
    _reflex_kernel(frames, count, capacity, dt, fr, fj, fch, sign, clamp_err, clamp_term, delay, scale, offset, gain,
                   C0, min_u, max_u, gate, active, cond, cond_ch, cond_delay, pos_min, pos_max, fpch, fpsign, fmirror,
                   override, out)
    u[:] = 0.0
    _sum_by_target(out, target, u)
    wide = amax.shape[1] > 1
    for s in range(u.shape[0]):
        for m in range(u.shape[1]):
            u[s, m] = min(max(u[s, m], amin[s, m]), amax[s, m if wide else 0])


@njit(cache=True)
def _sum_by_target(outputs, target, out):
    """out[s, target[r]] += outputs[s, r], reflex by reflex in index order (np.add.at's order, compiled)."""
    for s in range(outputs.shape[0]):
        for r in range(outputs.shape[1]):
            out[s, target[r]] += outputs[s, r]


# -- reflexes ---------------------------------------------------------------------------------------------------------

#: sensor kinds of a muscle reflex, in the order of its gain columns
MUSCLE_SENSORS = ("L", "V", "F", "S", "A")
DOF_SENSORS = ("P", "V", "A")


@dataclass
class ReflexSet:
    """R reflexes of nsim simulations.

    Per reflex (R,): ``target`` muscle index, ``kind`` (0 muscle, 1 dof, 2 conditional muscle, 3 body), ``gate``
    (index of the conditional-controller instance that must be active, -1 for always), ``channels`` (R, 5) sensor
    channels (-1 where the gain is zero), ``allow_neg`` (R, 5), for conditional reflexes ``cond_channels`` (R, 2)
    with the dof position and velocity channels. Per simulation and reflex (nsim, R): ``gain`` and ``offset``
    (nsim, R, 5), ``C0``, ``delay``, ``min_u``, ``max_u``, and for conditional reflexes ``cond_delay``, ``pos_min``,
    ``pos_max``.
    """

    target: np.ndarray
    kind: np.ndarray
    gate: np.ndarray
    channels: np.ndarray
    allow_neg: np.ndarray
    gain: np.ndarray
    offset: np.ndarray
    C0: np.ndarray
    delay: np.ndarray
    min_u: np.ndarray
    max_u: np.ndarray
    cond_channels: np.ndarray
    cond_delay: np.ndarray
    pos_min: np.ndarray
    pos_max: np.ndarray
    n_muscles: int
    #: DofReflex source_parent: the parent coordinate's channels (R, 5; -1 none) and the sign it is added with (R,);
    #: mirror_left: -1 for a left-side reflex whose source is negated (R,)
    parent_channels: np.ndarray | None = None
    parent_sign: np.ndarray | None = None
    mirror: np.ndarray | None = None
    #: per simulation and reflex, the time window [from, until) in which its controller is active (nsim, R, 2)
    window: np.ndarray | None = None
    #: DofReflex filter_cutoff_frequency as a fraction of the control rate (R,; 0 = no filter)
    filter_cutoff: np.ndarray | None = None
    # made on first use: the all-NaN override array, the filters' coefficients and state, whether any reflex has a
    # time window, and the flat (reflex, column, channel) index of the sensor reads
    _no_override: np.ndarray | None = field(default=None, init=False, repr=False)
    _filter_coef: tuple | None = field(default=None, init=False, repr=False)
    _filter_state: list | None = field(default=None, init=False, repr=False)
    _timed: bool | None = field(default=None, init=False, repr=False)
    _flat: tuple | None = field(default=None, init=False, repr=False)

    def _filtered(self, history: SensorHistory, scale: np.ndarray) -> np.ndarray:
        """Override values (nsim, R, 5) for filtered DofReflexes, NaN elsewhere: the delayed source position through
        a 2nd-order Butterworth low-pass (bilinear transform, normalised cutoff = control step x frequency), and as
        velocity the filtered position's change per control step, as SCONE's DofReflex computes them."""
        nsim, R = self.C0.shape
        rows = np.flatnonzero(self.filter_cutoff) if self.filter_cutoff is not None else np.zeros(0, dtype=int)
        if rows.size == 0:  # no filtered reflex: one all-NaN array, made once (the kernel only reads it)
            if self._no_override is None:
                self._no_override = np.full((nsim, R, 5), np.nan)
            return self._no_override
        out = np.full((nsim, R, 5), np.nan)
        if self._filter_coef is None:
            K = np.tan(np.pi * self.filter_cutoff[rows])
            norm = 1.0 / (1.0 + math.sqrt(2.0) * K + K * K)
            b0 = K * K * norm
            self._filter_coef = (b0, 2 * b0, b0, 2 * (K * K - 1) * norm, (1 - math.sqrt(2.0) * K + K * K) * norm)
        P = self.channels[rows, 0]
        delays = self.delay[:, rows] * scale[:, None]
        x = history.delayed(P, delays)
        pch = self.parent_channels[rows, 0] if self.parent_channels is not None else np.full(rows.size, -1)
        if (pch >= 0).any():
            parent = history.delayed(np.maximum(pch, 0), delays)
            psign = self.parent_sign[rows] if self.parent_sign is not None else np.ones(rows.size)
            x = x + np.where(pch >= 0, psign * parent, 0.0)
        if self.mirror is not None:
            x = x * self.mirror[rows]
        b0, b1, b2, a1, a2 = self._filter_coef
        if self._filter_state is None:  # start at rest on the first input
            self._filter_state = [x.copy(), x.copy(), x.copy(), x.copy()]
        x1, x2, y1, y2 = self._filter_state
        y = b0 * x + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2
        self._filter_state = [x, x1, y, y1]
        out[:, rows, 0] = y
        out[:, rows, 1] = y - y1
        return out

    def in_window(self, t: float) -> np.ndarray | None:
        """(nsim, R) whether each reflex's controller is active at time t; None when all always are."""
        if self._timed is None:  # decided once: most controllers have no time windows
            w = self.window
            self._timed = w is not None and not (np.isneginf(w[..., 0]).all() and np.isposinf(w[..., 1]).all())
        if not self._timed:
            return None
        return (t >= self.window[..., 0]) & (t < self.window[..., 1])

    def _gather(self):
        """Flat list of the (reflex, column) pairs that read a sensor, built once."""
        if self._flat is None:
            r, j = np.nonzero(self.channels >= 0)
            self._flat = (r.astype(np.int64), j.astype(np.int64), self.channels[r, j].astype(np.int64))
            muscle = (self.kind[r] == 0) | (self.kind[r] == 2)  # dof and body reflexes: target - actual
            self._flat_sign = np.where(muscle, 1.0, -1.0)
            self._clamp_err = muscle & ~self.allow_neg[r, j]
            self._clamp_term = ~muscle & ~self.allow_neg[r, j]
            self._cond = np.nonzero(self.kind == 2)[0].astype(np.int64)
            R = self.target.size
            pch = self.parent_channels if self.parent_channels is not None else np.full((R, 5), -1)
            psign = self.parent_sign if self.parent_sign is not None else np.ones(R)
            mirror = self.mirror if self.mirror is not None else np.ones(R)
            self._parent = (pch[r, j].astype(np.int64), psign[r].astype(float), mirror[r].astype(float))
        return self._flat

    def _prepare(self, history: SensorHistory, active: np.ndarray, delay_scale):
        """What the reflex kernels read besides the tables: the sensor reads (reflex, column, channel), the delay
        scale per simulation (nsim,) and the gates (nsim, G >= 1)."""
        if history.count == 0:
            raise RuntimeError("no sensor frame recorded yet")
        r, j, ch = self._gather()
        nsim = self.C0.shape[0]
        cached = getattr(self, "_scale", None)
        if cached is not None and cached[0] is delay_scale:  # the same array every control step of a simulation
            scale = cached[1]
        else:
            scale = np.broadcast_to(np.asarray(delay_scale, dtype=float).reshape(-1), (nsim,)).copy()
            self._scale = (delay_scale, scale)
        if active.shape[1] == 0:
            active = np.ones((nsim, 1), dtype=bool)
        return r, j, ch, scale, active

    def outputs(self, history: SensorHistory, active: np.ndarray, delay_scale: np.ndarray | float = 1.0) -> np.ndarray:
        """Each reflex's clamped output (nsim, R); zero where its gate is inactive. active: (nsim, n_gates)."""
        r, j, ch, scale, active = self._prepare(history, active, delay_scale)
        out = np.empty_like(self.C0)
        _reflex_kernel(history.frames, history.count, history.capacity, history.dt, r, j, ch, self._flat_sign,
                       self._clamp_err, self._clamp_term, self.delay, scale, self.offset, self.gain, self.C0,
                       self.min_u, self.max_u, self.gate, np.ascontiguousarray(active), self._cond,
                       self.cond_channels, self.cond_delay, self.pos_min, self.pos_max, *self._parent,
                       self._filtered(history, scale), out)
        return out

    def clamped_excitation(self, history: SensorHistory, active: np.ndarray, delay_scale, amin: np.ndarray,
                           amax: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(outputs, excitation): ``outputs(...)`` and ``clamp_excitation(excitation(outputs), amin, amax)`` in one
        kernel call, for a controller of reflexes only (no feed-forward, time windows, scripts or noise)."""
        r, j, ch, scale, active = self._prepare(history, active, delay_scale)
        out = np.empty_like(self.C0)
        u = np.empty((self.C0.shape[0], self.n_muscles))
        head, tail = self.excitation_tables(history, delay_scale, r, j, ch, scale)
        reflex_excitation(history.frames, history.count, history.capacity, history.dt, *head,
                          np.ascontiguousarray(active), *tail, out, self.target.astype(np.int64, copy=False), amin,
                          amax, u)
        return out, u

    def excitation_tables(self, history: SensorHistory, delay_scale, *prepared) -> tuple[tuple, tuple]:
        """The tables ``reflex_excitation`` reads besides the history, the gates and the outputs: (those before the
        gates, those after), for a history of at least one frame. A reflex set without filtered reflexes gives the
        same arrays every control step (the compiled control step binds them once)."""
        r, j, ch, scale = prepared if prepared else self._prepare(history, np.zeros((self.C0.shape[0], 0),
                                                                                    dtype=bool), delay_scale)[:4]
        head = (r, j, ch, self._flat_sign, self._clamp_err, self._clamp_term, self.delay, scale, self.offset,
                self.gain, self.C0, self.min_u, self.max_u, self.gate)
        tail = (self._cond, self.cond_channels, self.cond_delay, self.pos_min, self.pos_max, *self._parent,
                self._filtered(history, scale))
        return head, tail

    def excitation(self, outputs: np.ndarray) -> np.ndarray:
        """Summed reflex outputs per target muscle (nsim, n_muscles), added in reflex order (a fixed order keeps
        every simulation's result independent of the batch size; a matrix product would not)."""
        out = np.zeros((outputs.shape[0], self.n_muscles))
        _sum_by_target(np.ascontiguousarray(outputs), self.target.astype(np.int64, copy=False), out)
        return out


# -- feed-forward functions -------------------------------------------------------------------------------------------

#: function types, in the order of FeedForwardSet.kind
FUNCTION_KINDS = ("PieceWiseConstant", "PieceWiseLinear", "Polynomial", "SineWave")


@njit(cache=True)
def _function_value(kind, n, flat, x, y, t):
    """One function of time: SCONE's PieceWiseConstant (the value of the last point at or before t; the first
    before it), PieceWiseLinear (interpolated; extrapolated along the first / last segment, or clamped to the
    points' range with flat_extrapolation), Polynomial (y holds the coefficients, lowest order first) and SineWave
    (y = amplitude, frequency [Hz], phase [rad], offset)."""
    if kind == 0:
        v = y[0]
        for k in range(n):
            if x[k] <= t:
                v = y[k]
        return v
    if kind == 1:
        if n == 1:
            return y[0]
        if flat:
            t = min(max(t, x[0]), x[n - 1])
        k = 1
        while k < n - 1 and x[k] < t:
            k += 1
        return y[k - 1] + (t - x[k - 1]) / (x[k] - x[k - 1]) * (y[k] - y[k - 1])
    if kind == 2:
        v = 0.0
        for k in range(n - 1, -1, -1):
            v = v * t + y[k]
        return v
    return y[3] + y[0] * math.sin(2.0 * math.pi * y[1] * t + y[2])


@njit(cache=True)
def _feed_forward_kernel(kind, count, flat, x, y, window, t, gate, active, since, out):
    """Each function's value (nsim, F): zero outside its time window or while its gate (a conditional controller
    instance, -1 for none) is inactive; a gated function's clock starts when its gate became active."""
    nsim, F = out.shape
    for s in range(nsim):
        for f in range(F):
            lo, hi, offset = window[s, f, 0], window[s, f, 1], window[s, f, 2]
            g = gate[f]
            if t < lo or t >= hi or (g >= 0 and not active[s, g]):
                out[s, f] = 0.0
                continue
            local = t - since[s, g] if g >= 0 else t - offset
            out[s, f] = _function_value(kind[f], count[f], flat[f], x[s, f], y[s, f], local)


@dataclass
class FeedForwardSet:
    """F functions of time for nsim simulations (FeedForwardController): per function its kind, point count and
    flat_extrapolation flag, per simulation its points x, y (nsim, F, n) and time window (from, until, clock
    offset) (nsim, F, 3); targets[f] lists the muscles it drives (both sides for a symmetric controller)."""

    kind: np.ndarray
    count: np.ndarray
    flat: np.ndarray
    x: np.ndarray
    y: np.ndarray
    window: np.ndarray
    targets: list
    n_muscles: int
    gate: np.ndarray | None = None  # (F,) conditional-controller instance of each function, -1 for none

    def values(self, t: float, active: np.ndarray | None = None, since: np.ndarray | None = None) -> np.ndarray:
        """Each function's value at time t [s] (nsim, F); 0 outside its window or while its gate is inactive.
        active, since: (nsim, G) gate states and the times they became active."""
        nsim, F = self.window.shape[:2]
        gate = self.gate if self.gate is not None else np.full(F, -1, dtype=np.int64)
        if active is None or active.shape[1] == 0:
            active, since = np.zeros((nsim, 1), dtype=bool), np.zeros((nsim, 1))
        out = np.empty((nsim, F))
        _feed_forward_kernel(self.kind, self.count, self.flat, self.x, self.y, self.window, float(t), gate,
                             np.ascontiguousarray(active), np.ascontiguousarray(since, dtype=float), out)
        return out

    def excitation(self, t: float, active: np.ndarray | None = None, since: np.ndarray | None = None) -> np.ndarray:
        """The feed-forward input per muscle (nsim, n_muscles), added in function order."""
        v = self.values(t, active, since)
        out = np.zeros((v.shape[0], self.n_muscles))
        for f, muscles in enumerate(self.targets):
            for m in muscles:
                out[:, m] += v[:, f]
        return out


def clamp_excitation(u: np.ndarray, min_activation: np.ndarray, max_activation: np.ndarray | float = 1.0):
    """The excitation sent to the muscles: the summed inputs clamped to each muscle's activation range."""
    return np.minimum(np.maximum(u, min_activation), max_activation)  # np.clip's result, without its dispatch


@dataclass
class PerturbationSet:
    """The PerturbationControllers of a batch: per simulation the pushes' (start, stop) times [s] (nsim, K), the
    push's row of ``force`` (K,), and per row the force and moment (world frame, 6 values) on external-force slot
    ``slot[row]``; a push is on for ``start <= t < stop`` (SCONE's PerturbationController)."""

    start: np.ndarray  # (nsim, K)
    stop: np.ndarray  # (nsim, K)
    row: np.ndarray  # (K,) index into force
    force: np.ndarray  # (P, 6): force [N], moment [N m]
    slot: np.ndarray  # (P,) external-force slot (one per body pushed)
    n_slots: int

    def __post_init__(self):
        # (K, n_slots * 6): what one push adds to the slots' forces
        add = np.zeros((self.row.size, self.n_slots, 6))
        for k, r in enumerate(self.row):
            add[k, self.slot[r]] += self.force[r]
        self._add = add.reshape(self.row.size, -1)

    def forces(self, t: float) -> np.ndarray:
        """(nsim, n_slots, 6) the force and moment on each slot at time t."""
        on = (self.start <= t + 1e-12) & (t + 1e-12 < self.stop)
        return (on.astype(float) @ self._add).reshape(-1, self.n_slots, 6)


def derived_seed(values) -> int:
    """SCONE's seed from a parameter set (``GetRandomSeed``): the XOR of the values' 64-bit patterns, folded to 32
    bits (``i >> 32 ^ i``)."""
    bits = np.asarray(list(values), dtype=np.float64).view(np.uint64)
    i = int(np.bitwise_xor.reduce(bits)) if bits.size else 0
    return ((i >> 32) ^ i) & 0xFFFFFFFF


class MotorNoise:
    """The NoiseControllers of a batch: per controller and simulation the base and proportional standard
    deviations, its time window and its own generator (one stream per controller and simulation, so that a
    simulation's noise does not depend on the batch it is in). Standard normal draws are made in blocks of
    ``BLOCK`` control steps, one generator call per simulation and block."""

    BLOCK = 512

    def __init__(self, base: np.ndarray, proportional: np.ndarray, window: np.ndarray, seeds: np.ndarray,
                 n_muscles: int):
        self.base, self.proportional, self.window = base, proportional, window  # (N, nsim), (N, nsim), (N, nsim, 2)
        self.rngs = [[np.random.default_rng(int(x)) for x in row] for row in seeds]
        self.n_muscles = n_muscles
        self._draws = np.zeros((len(self.rngs), base.shape[1], 0, n_muscles))
        self._next = 0

    def _draw(self) -> np.ndarray:
        if self._next >= self._draws.shape[2]:
            self._draws = np.array([[g.standard_normal((self.BLOCK, self.n_muscles)) for g in row]
                                    for row in self.rngs])
            self._next = 0
        z = self._draws[:, :, self._next]
        self._next += 1
        return z  # (N, nsim, n_muscles)

    def add(self, u: np.ndarray, t: float) -> np.ndarray:
        """The inputs ``u`` (nsim, n_muscles) with every controller's noise added at time t."""
        z = self._draw()
        out = u
        for k in range(len(self.rngs)):
            std = self.base[k][:, None] + self.proportional[k][:, None] * u
            on = (self.window[k, :, 0] <= t + 1e-12) & (t + 1e-12 < self.window[k, :, 1])
            out = out + np.where((std > 0.0) & on[:, None], std * z[k], 0.0)
        return out
