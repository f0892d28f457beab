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
from dataclasses import dataclass

import numpy as np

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

    def delayed(self, channels: np.ndarray, delays: np.ndarray) -> np.ndarray:
        """Values of ``channels`` (R,) delayed by ``delays`` (nsim, R) [s] at the newest frame's time."""
        if self.count == 0:
            raise RuntimeError("no sensor frame recorded yet")
        pos = (self.time - delays) / self.dt
        oldest = max(0, self.count - self.capacity)
        pos = np.clip(pos, oldest, self.count - 1)
        i0 = np.floor(pos).astype(np.int64)
        i1 = np.minimum(i0 + 1, self.count - 1)
        w = pos - i0
        sims = np.arange(self.frames.shape[1])[:, None]
        f0 = self.frames[i0 % self.capacity, sims, channels[None, :]]
        f1 = self.frames[i1 % self.capacity, sims, channels[None, :]]
        return f0 + w * (f1 - f0)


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
        th, L = self.th, self.leg_length[None, :]
        stance_ok = load > th.stance_load
        swing_ok = load <= th.swing_load
        late_ok = sagittal_pos < L * th.late_stance
        liftoff_ok = sagittal_pos < L * th.liftoff
        landing_ok = sagittal_pos > L * th.landing
        new = self.state.copy()
        for leg in range(self.state.shape[1]):
            mir = leg ^ 1
            s = self.state[:, leg]
            behind_loaded_other = stance_ok[:, mir] & (sagittal_pos[:, leg] < sagittal_pos[:, mir])
            ahead = sagittal_pos[:, leg] > sagittal_pos[:, mir]
            n = new[:, leg]
            # Unknown: initialise
            u = s == UNKNOWN
            init = np.where(stance_ok[:, leg],
                            np.where(behind_loaded_other, LIFTOFF, np.where(late_ok[:, leg], LATE_STANCE,
                                                                            EARLY_STANCE)),
                            np.where(landing_ok[:, leg], LANDING, SWING))
            n[u] = init[u]
            to_swing = self.allow_stance_swing & swing_ok[:, leg]
            # EarlyStance
            e = s == EARLY_STANCE
            n[e] = np.where(to_swing, SWING, np.where(behind_loaded_other, LIFTOFF,
                                                      np.where(late_ok[:, leg], LATE_STANCE, EARLY_STANCE)))[e]
            # LateStance
            ls = s == LATE_STANCE
            n[ls] = np.where(to_swing, SWING, np.where(behind_loaded_other | liftoff_ok[:, leg], LIFTOFF,
                                                       LATE_STANCE))[ls]
            # Liftoff
            lo = s == LIFTOFF
            n[lo] = np.where(swing_ok[:, leg], SWING, LIFTOFF)[lo]
            # Swing: a loaded foot ahead of the other lands; an unloaded foot past the landing threshold -> Landing
            sw = s == SWING
            swing_next = np.where(stance_ok[:, leg] & ahead, EARLY_STANCE, SWING)
            swing_next = np.where(~stance_ok[:, leg] & landing_ok[:, leg], LANDING, swing_next)
            n[sw] = swing_next[sw]
            # Landing
            la = s == LANDING
            n[la] = np.where(stance_ok[:, leg], EARLY_STANCE, LANDING)[la]
            new[:, leg] = n
        self.state = new
        return new


# -- reflexes ---------------------------------------------------------------------------------------------------------

#: sensor kinds of a muscle reflex, in the order of its gain columns
MUSCLE_SENSORS = ("L", "V", "F", "S", "A")
DOF_SENSORS = ("P", "V", "A")


@dataclass
class ReflexSet:
    """R reflexes of nsim simulations.

    Per reflex (R,): ``target`` muscle index, ``kind`` (0 muscle, 1 dof, 2 conditional muscle), ``gate`` (index of
    the conditional-controller instance that must be active, -1 for always), ``channels`` (R, 5) sensor channels
    (-1 where the gain is zero), ``allow_neg`` (R, 5), for conditional reflexes ``cond_channels`` (R, 2) with the
    dof position and velocity channels. Per simulation and reflex (nsim, R): ``gain`` and ``offset`` (nsim, R, 5),
    ``C0``, ``delay``, ``min_u``, ``max_u``, and for conditional reflexes ``cond_delay``, ``pos_min``, ``pos_max``.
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

    def _gather(self):
        """Flat list of the (reflex, column) pairs that read a sensor, built once."""
        if not hasattr(self, "_flat"):
            r, j = np.nonzero(self.channels >= 0)
            self._flat = (r, j, self.channels[r, j])
            muscle = self.kind[r] != 1
            self._flat_sign = np.where(muscle, 1.0, -1.0)
            self._clamp_err = muscle & ~self.allow_neg[r, j]
            self._clamp_term = ~muscle & ~self.allow_neg[r, j]
            self._cond = np.nonzero(self.kind == 2)[0]
        return self._flat

    def outputs(self, history: SensorHistory, active: np.ndarray, delay_scale: np.ndarray | float = 1.0) -> np.ndarray:
        """Each reflex's clamped output (nsim, R); zero where its gate is inactive. active: (nsim, n_gates)."""
        r, j, ch = self._gather()
        u = self.C0.copy()
        if r.size:
            x = history.delayed(ch, self.delay[:, r] * delay_scale)
            # muscle reflexes: X - X0, clamped before the gain; dof reflexes: X0 - X, clamped after it
            err = self._flat_sign * (x - self.offset[:, r, j])
            err = np.where(self._clamp_err & (err < 0), 0.0, err)
            term = self.gain[:, r, j] * err
            term = np.where(self._clamp_term & (term < 0), 0.0, term)
            np.add.at(u.T, r, term.T)
        cond = self._cond
        if cond.size:
            d = self.cond_delay[:, cond] * delay_scale
            pos = history.delayed(self.cond_channels[cond, 0], d)
            vel = history.delayed(self.cond_channels[cond, 1], d)
            lo, hi = self.pos_min[:, cond], self.pos_max[:, cond]
            violation = np.where(pos < lo, pos - lo, np.where(pos > hi, pos - hi, 0.0))
            suppress = (violation != 0) & (np.signbit(violation) == np.signbit(vel))
            u[:, cond] = np.where(suppress, self.C0[:, cond], u[:, cond])
        u = np.clip(u, self.min_u, self.max_u)
        g = self.gate >= 0
        if g.any():
            on = np.ones(u.shape, dtype=bool)
            on[:, g] = active[:, self.gate[g]]
            u = np.where(on, u, 0.0)
        return u

    def excitation(self, outputs: np.ndarray) -> np.ndarray:
        """Summed reflex outputs per target muscle (nsim, n_muscles), added in reflex order (a fixed order keeps
        every simulation's result independent of the batch size; a matrix product would not)."""
        out = np.zeros((outputs.shape[0], self.n_muscles))
        np.add.at(out.T, self.target, outputs.T)
        return out


def clamp_excitation(u: np.ndarray, min_activation: np.ndarray, max_activation: np.ndarray | float = 1.0):
    """The excitation sent to the muscles: the summed inputs clamped to each muscle's activation range."""
    return np.clip(u, min_activation, max_activation)
