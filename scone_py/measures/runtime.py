"""Measures at run time, vectorised over a batch (SCONE's ``scone/measures/*.cpp``).

Each measure samples the simulation once per control step while it is active (``start_time <= t`` and ``t <
stop_time`` when a stop time is set), from t = dt on, and computes its raw result at the end. The weighted result is
``weight * m`` with ``m = raw + result_offset``, and for minimised measures with a threshold: ``m = 0`` below it and
``m (m - threshold) / threshold_transition`` within the transition (``Measure::GetWeightedResult``).

Implemented: CompositeMeasure, GaitMeasure, EffortMeasure (every SCONE measure_type, and scone-py's Umberger2003,
Umberger2010 and Bhargava2004), DofMeasure (position, velocity, acceleration, force), ReactionForceMeasure,
StepMeasure (stride length, duration, velocity), MuscleMeasure, BalanceMeasure and BodyMeasure (position, velocity,
acceleration, angular velocity), HeightMeasure, JumpMeasure (high jump), and scone-py's GrfRateMeasure and
HeadAccelerationMeasure (computed at every integration step), with SCONE's range penalties (modes average, sum,
highest, lowest; trapezoidal time integration).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from scone_py.core.errors import SconeError
from scone_py.model import muscles as mus


@dataclass
class Inputs:
    """What the measures read each step, for nsim simulations (filled by the simulation)."""

    time: float
    com: np.ndarray  # (nsim, 3) model centre of mass
    leg_load: np.ndarray  # (nsim, nlegs) |GRF| / BW
    foot_com: np.ndarray  # (nsim, nlegs, 3)
    dof_pos: np.ndarray  # (nsim, ndofs)
    dof_vel: np.ndarray
    dof_acc: np.ndarray
    limit_torque: np.ndarray  # (nsim, ndofs)
    excitation: np.ndarray  # (nsim, nmus)
    activation: np.ndarray
    muscle_out: np.ndarray  # (nsim, nmus, N_OUT) from the muscle kernel
    grf: np.ndarray | None = None  # (nsim, nlegs, 3) ground reaction force per leg [BW]
    cop: np.ndarray | None = None  # (nsim, nlegs, 3) its centre of pressure [m]
    body_point: object = None  # body_point(body, offset) -> (position, velocity, angular velocity), each (nsim, 3)
    muscle_moment: np.ndarray | None = None  # (nsim, ndofs) generalised force of all muscles on each coordinate
    com_velocity: np.ndarray | None = None  # (nsim, 3) velocity of the model's centre of mass [m/s]
    body_com_offset: object = None  # body_com_offset(body) -> the body's centre of mass in its frame [m]
    body_rotation: object = None  # body_rotation(body) -> (nsim, 3, 3) the body frame's rotation to world


MODES = {"average": 0, "sum": 1, "highest": 2, "lowest": 3}


@njit(cache=True)
def _penalty_add(t, v, mask, lo, hi, a, sq, mode, integral, prev_t, prev_p, first_t, extreme, count):
    for s in range(v.shape[0]):
        if not mask[s]:
            continue
        x = v[s]
        e = x - lo if x < lo else (x - hi if x > hi else 0.0)
        p = a * abs(e) + sq * e * e
        if count[s] == 0:
            first_t[s] = t
        else:
            integral[s] += 0.5 * (p + prev_p[s]) * (t - prev_t[s])
        prev_t[s] = t
        prev_p[s] = p
        count[s] += 1
        if mode == 2:
            extreme[s] = max(extreme[s], p)
        elif mode == 3:
            extreme[s] = min(extreme[s], p)


@njit(cache=True)
def _recruitment(r, x, slow_rate, fast_rate):
    """Bhargava's recruitment-weighted heat rate [W/kg]: slow fibres by sin(pi x / 2), fast by 1 - cos(pi x / 2)."""
    h = math.pi / 2
    return slow_rate * r * math.sin(h * x) + fast_rate * (1 - r) * (1 - math.cos(h * x))


@njit(cache=True)
def _length_factor(ln):
    """Maintenance heat's dependence on the normalised fibre length (SCONE's Wang2012 curve, metabolics.md 6.6)."""
    return 0.5 if ln < 0.5 else (ln if ln < 1.0 else (-2 * ln + 3 if ln < 1.5 else 0.0))


@njit(cache=True)
def _wang2012(u, a, muscle_out, cols, lnorm_ch, vel_ch, force_ch, active_ch, mass, slow, basal):
    """SCONE's Wang2012 effort [W] per simulation (EffortMeasure::GetWang2012) of the muscles ``cols``: excitation
    and activation (nsim, n_muscles), the muscle kernel's outputs (nsim, n_muscles, N_OUT) read at the given
    channels; mass (nsim, len(cols)) [kg] and slow-twitch ratio (len(cols),) per included muscle."""
    nsim = u.shape[0]
    out = np.empty(nsim)
    for s in range(nsim):
        e = basal
        for k in range(cols.shape[0]):
            i = cols[k]
            r = slow[k]
            fa = _recruitment(r, min(max(u[s, i], 0.0), 1.0), 40.0, 133.0)
            fm = _recruitment(r, a[s, i], 74.0, 111.0)
            g = _length_factor(muscle_out[s, i, lnorm_ch])
            v = muscle_out[s, i, vel_ch]
            m = mass[s, k]
            e += (m * fa + m * g * fm + max(0.0, 0.25 * muscle_out[s, i, force_ch] * -v)
                  + max(0.0, muscle_out[s, i, active_ch] * -v))
        out[s] = e
    return out


@njit(cache=True)
def _uchida2016(u, a, lnorm, fl, vel, active_force, lopt, vmax, mass, slow, basal):
    """SCONE's Uchida2016 effort [W] per simulation (EffortMeasure::GetUchida2016: Umberger 2003/2010 with
    Uchida et al. 2016's orderly recruitment, aerobic factor 1.5, slow-twitch shortening heat capped at 100 W/kg,
    negative total power absorbed in the shortening heat, total heat rate at least 1 W/kg)."""
    nsim, nm = u.shape
    out = np.empty(nsim)
    h = math.pi / 2
    S = 1.5
    for s in range(nsim):
        e = basal
        for i in range(nm):
            ui, ai = u[s, i], a[s, i]
            A = ui if ui > ai else 0.5 * (ui + ai)
            us = slow[i] * math.sin(h * ui)
            uf = (1.0 - slow[i]) * (1.0 - math.cos(h * ui))
            r = 1.0 if ui == 0.0 else us / (us + uf)
            am = 128.0 * (1.0 - r) + 25.0
            f_iso = fl[s, i]
            long_fibre = lnorm[s, i] > 1.0
            AMdot = S * A ** 0.6 * ((0.4 * am + 0.6 * am * f_iso) if long_fibre else am)
            a_fast = 153.0 / vmax[s, i]
            a_slow = 100.0 / (vmax[s, i] / 2.5)
            vn = vel[s, i] / lopt[s, i]
            if vn <= 0.0:
                slow_heat = min(-a_slow * vn, 100.0)
                Sdot = S * A * A * (slow_heat * r - a_fast * vn * (1.0 - r))
            else:
                Sdot = S * A * 4.0 * a_slow * vn
            if long_fibre:
                Sdot *= f_iso
            Wdot = -max(active_force[s, i], 0.0) * vel[s, i] / mass[s, i]
            total = AMdot + Sdot + Wdot
            if total < 0.0:
                Sdot -= total
            heat = max(AMdot + Sdot, 1.0)
            e += (heat + Wdot) * mass[s, i]
        out[s] = e
    return out


@njit(cache=True)
def _umberger(u, a, lnorm, fl, vel, active_force, lopt, vmax, mass, slow, basal, version):
    """Umberger, Gerritsen & Martin 2003 (version 2003) or Umberger 2010 (version 2010) metabolic rate [W] per
    simulation (metabolics.md 6.2, 6.3): aerobic factor 1.5; 2010 has the smaller lengthening coefficient and counts
    positive work only. OpenSim's clamps: a negative total is absorbed in the shortening heat, and the total heat
    rate is at least 1 W/kg."""
    nsim, nm = u.shape
    out = np.empty(nsim)
    S = 1.5
    for s in range(nsim):
        e = basal
        for i in range(nm):
            ui, ai, r = u[s, i], a[s, i], slow[i]
            A = ui if ui > ai else 0.5 * (ui + ai)
            h = 128.0 * (1.0 - r) + 25.0
            long_fibre = lnorm[s, i] > 1.0
            AM = (0.4 * h + 0.6 * h * fl[s, i] if long_fibre else h) * A ** 0.6 * S
            a_st = 100.0 / (vmax[s, i] / 2.5)
            a_ft = 153.0 / vmax[s, i]
            a_l = 4.0 * a_st if version == 2003 else 0.3 * a_st
            vn = vel[s, i] / lopt[s, i]
            if vn < 0.0:
                Sh = -(a_st * vn * r + a_ft * vn * (1.0 - r)) * A * A * S
            else:
                Sh = a_l * vn * A * S
            if long_fibre:
                Sh *= fl[s, i]
            W = -active_force[s, i] * vel[s, i] / mass[s, i]
            if version == 2010 and vel[s, i] >= 0.0:
                W = 0.0
            if AM + Sh + W < 0.0:
                Sh -= AM + Sh + W
            e += (max(AM + Sh, 1.0) + W) * mass[s, i]
        out[s] = e
    return out


@njit(cache=True)
def _bhargava2004(u, a, lnorm, fl, vel, active_force, fmax, mass, slow, basal):
    """Bhargava, Pandy & Anderson 2004 metabolic rate [W] per simulation (metabolics.md 6.5): activation and
    maintenance heat with the decay function 1 and the piecewise-linear length dependence of 6.6, force-dependent
    shortening heat, mechanical work including negative work; total at least 0 (through the shortening heat), heat
    at least 1 W/kg."""
    nsim, nm = u.shape
    out = np.empty(nsim)
    for s in range(nsim):
        e = basal
        for i in range(nm):
            ui, r, m = min(max(u[s, i], 0.0), 1.0), slow[i], mass[s, i]
            Adot = m * _recruitment(r, ui, 40.0, 133.0)
            Mdot = m * _length_factor(lnorm[s, i]) * _recruitment(r, ui, 74.0, 111.0)
            v, F = vel[s, i], active_force[s, i]
            if v < 0.0:
                alpha = 0.16 * a[s, i] * fl[s, i] * fmax[s, i] + 0.18 * F
            else:
                alpha = 0.157 * F
            Sdot = -alpha * v
            Wdot = -F * v
            if Adot + Mdot + Sdot + Wdot < 0.0:
                Sdot -= Adot + Mdot + Sdot + Wdot
            e += max(Adot + Mdot + Sdot, m) + Wdot
        out[s] = e
    return out


class RangePenalty:
    """Penalty on leaving [min, max], aggregated over time (``RangePenalty.h``, ``Statistic.h``)."""

    def __init__(self, values: dict, nsim: int):
        self.lo, self.hi = values["min"], values["max"]
        self.abs, self.sq = values["abs_penalty"], values["squared_penalty"]
        self.mode = values["mode"]
        self._constants = (float(self.lo), float(self.hi), float(self.abs), float(self.sq), MODES[self.mode])
        self.integral = np.zeros(nsim)
        self.prev_t = np.zeros(nsim)
        self.prev_p = np.zeros(nsim)
        self.first_t = np.zeros(nsim)
        self.extreme = np.full(nsim, -np.inf if self.mode == "highest" else np.inf)
        self.count = np.zeros(nsim, dtype=np.int64)

    def penalty(self, v: np.ndarray) -> np.ndarray:
        e = np.where(v < self.lo, v - self.lo, np.where(v > self.hi, v - self.hi, 0.0))
        return self.abs * np.abs(e) + self.sq * e * e

    def add(self, t: float, v: np.ndarray, mask: np.ndarray) -> None:
        if v.dtype != np.float64:
            v = v.astype(float)
        _penalty_add(float(t), v, mask, *self._constants, self.integral, self.prev_t, self.prev_p, self.first_t,
                     self.extreme, self.count)

    def result(self) -> np.ndarray:
        if self.mode in ("highest", "lowest"):
            return np.where(self.count > 0, self.extreme, 0.0)
        if self.mode == "sum":
            return self.integral
        span = self.prev_t - self.first_t
        return np.where(self.count == 0, 0.0, np.where(span > 0, self.integral / np.where(span > 0, span, 1.0),
                                                         self.prev_p))


def penalty_total(nsim: int, penalties) -> np.ndarray:
    """Sum of range-penalty results, in order."""
    total = np.zeros(nsim)
    for rp in penalties:
        total += rp.result()
    return total


def default_name(comp) -> str:
    """SCONE's default measure name: the measure type of an EffortMeasure, the coordinate of a DofMeasure, the
    muscle of a MuscleMeasure, the body of a BodyMeasure, else the block type."""
    t, v = comp.type_name, comp.values
    if t == "EffortMeasure":
        return str(v["measure_type"])
    for kind, attr in (("DofMeasure", "dof_name"), ("MuscleMeasure", "muscle_name")):
        if t == kind and getattr(comp, attr, None):
            return getattr(comp, attr)
    if t == "BodyMeasure" and v.get("body"):
        return str(v["body"])
    return t


class MeasureRT:
    """Base: activity window, threshold and weight."""

    def __init__(self, comp, nsim: int):
        v = comp.values
        self.comp = comp
        self.name = v.get("name") or default_name(comp)
        self.start, self.stop = float(v["start_time"]), float(v["stop_time"])
        self.weight = float(v["weight"])
        self.threshold = v.get("threshold")
        self.transition = float(v.get("threshold_transition") or 0.0)
        self.offset = float(v.get("result_offset") or 0.0)
        self.minimize = bool(v.get("minimize", True))
        if v.get("soft_threshold") is not None:
            self.offset, self.threshold = -float(v["soft_threshold"]), 0.0
        self.disabled = bool(v.get("disabled"))
        self.scale_by_duration = bool(v.get("scale_weight_by_relative_duration"))
        self.nsim = nsim
        self.children: list[MeasureRT] = []

    def active(self, t: float) -> bool:
        """Whether the measure samples at time t [s]: inside [start_time, stop_time) and not disabled."""
        return not self.disabled and t >= self.start and (self.stop == 0.0 or t < self.stop)

    def update(self, x: Inputs, running: np.ndarray) -> np.ndarray:
        """Sample; returns a (nsim,) mask of simulations this measure asks to terminate."""
        return np.zeros(self.nsim, dtype=bool)

    def raw(self, end_time: np.ndarray, duration: float) -> np.ndarray:
        raise NotImplementedError

    def weighted(self, end_time: np.ndarray, duration: float) -> np.ndarray:
        """SCONE's weighted result: weight x (raw + result_offset, thresholded), times the relative duration with
        ``scale_weight_by_relative_duration``; 0 for a disabled measure (it is switched off: it takes no samples and
        adds nothing to its parent)."""
        if self.disabled:
            return np.zeros(self.nsim)
        m = self.raw(end_time, duration) + self.offset
        if self.minimize and self.threshold is not None:
            thr = float(self.threshold)
            below = m < thr
            trans = (m >= thr) & (m < thr + self.transition)
            m = np.where(below, 0.0, np.where(trans, m * (m - thr) / max(self.transition, 1e-300), m))
        if self.scale_by_duration:
            m = m * self.relative_duration(end_time, duration)
        return self.weight * m

    def relative_duration(self, end_time: np.ndarray, duration: float) -> np.ndarray:
        """(min(stop, end) - start) / (min(stop, max_duration) - start) per simulation: the fraction of its active
        window the measure was simulated for (SCONE's scale_weight_by_relative_duration)."""
        stop = self.stop if self.stop > 0.0 else np.inf
        window = min(stop, duration) - self.start
        if not window > 0:
            return np.ones(self.nsim)
        return (np.minimum(stop, np.asarray(end_time, dtype=float)) - self.start) / window

    def report(self, end_time, duration) -> list[dict]:
        raw = np.zeros(self.nsim) if self.disabled else self.raw(end_time, duration)
        out = [{"name": self.name, "type": self.comp.type_name, "raw": raw.tolist(), "disabled": self.disabled,
                "weighted": self.weighted(end_time, duration).tolist(), "weight": self.weight,
                "threshold": self.threshold, "children": [c.report(end_time, duration)[0] for c in self.children]}]
        return out


class CompositeRT(MeasureRT):
    def update(self, x, running):
        term = np.zeros(self.nsim, dtype=bool)
        for c in self.children:
            if c.active(x.time):
                term |= c.update(x, running)
        return term

    def raw(self, end_time, duration):
        """The sum of the children's weighted results; with ``use_first_non_zero_result`` per simulation the first
        child's that is not zero."""
        total = np.zeros(self.nsim)
        first = bool(self.comp.values.get("use_first_non_zero_result"))
        for c in self.children:
            w = c.weighted(end_time, duration)
            if first:
                total = np.where(total == 0.0, w, total)
            else:
                total += w
        return total


@njit(cache=True)
def _gait_update(t, com, leg_load, running, height, continue_after_fall, load_threshold, termination_time,
                 prev_contact, terminate, new):
    """GaitRT.update's per-simulation part: schedule the termination of simulations whose centre of mass fell below
    ``height`` (nsim,), flag those due to terminate, and mark where a leg's load newly reached the threshold
    (prev_contact, the legs' contact flags, is updated in place)."""
    for s in range(com.shape[0]):
        if com[s, 1] < height[s] and math.isinf(termination_time[s]) and running[s]:
            termination_time[s] = t + continue_after_fall
        terminate[s] = running[s] and t >= termination_time[s]
        new[s] = False
        for leg in range(leg_load.shape[1]):
            contact = leg_load[s, leg] >= load_threshold
            if contact and not prev_contact[s, leg]:
                new[s] = True
            prev_contact[s, leg] = contact


class GaitRT(MeasureRT):
    """GaitMeasure: steps at new foot contacts; 1 - time-weighted normalised step velocity."""

    def __init__(self, comp, nsim, inputs0: Inputs):
        super().__init__(comp, nsim)
        v = comp.values
        self.vmin, self.vmax = float(v["min_velocity"]), float(v["max_velocity"])
        self.termination_height = float(v["termination_height"])
        self.load_threshold = float(v["load_threshold"])
        self.min_step = float(v["min_step_duration"])
        self.init_steps = int(v["initiation_steps"])
        self.min_norm_vel = float(v["min_norm_velocity"])
        self.continue_after_fall = float(v["continue_after_fall"])
        self.always_penalty = bool(v["always_apply_early_termination_penalty"])
        self.direction = np.array(v["direction"], dtype=float)
        self.direction /= np.linalg.norm(self.direction)
        if v.get("base_bodies"):
            raise SconeError("GaitMeasure base_bodies is not supported by scone-py's run time yet",
                             comp.child_node("base_bodies").loc)
        self.init_dist = self.prev_dist = self.gait_dist(inputs0)
        self.init_height = inputs0.com[:, 1].copy()
        self.prev_contact = None
        self.steps: list[list[tuple[float, float]]] = [[] for _ in range(nsim)]
        self.termination_time = np.full(nsim, np.inf)

    def gait_dist(self, x: Inputs) -> np.ndarray:
        d = np.stack([_along(x.com, self.direction), _along(x.foot_com[:, 0], self.direction),
                      _along(x.foot_com[:, 1], self.direction)], axis=1)
        d.sort(axis=1)
        return (d[:, 0] + d[:, 1]) / 2

    def add_step(self, s: int, t: float, dist: float) -> None:
        self.steps[s].append((t, dist - self.prev_dist[s]))
        self.prev_dist[s] = dist

    def update(self, x, running):
        t = x.time
        terminate = np.empty(self.nsim, dtype=np.bool_)
        first = self.prev_contact is None
        if first:
            self.prev_contact = np.zeros(x.leg_load.shape, dtype=np.bool_)
        new = np.empty(self.nsim, dtype=np.bool_)
        _gait_update(t, x.com, x.leg_load, running, self.termination_height * self.init_height,
                     self.continue_after_fall, self.load_threshold, self.termination_time, self.prev_contact,
                     terminate, new)
        if first:
            return terminate
        stepping = np.nonzero(new & running & ~terminate)[0]
        if stepping.size:  # the gait distance only where a foot has just landed
            dist = self.gait_dist(x)
            for s in stepping:
                last = self.steps[s][-1][0] if self.steps[s] else 0.0
                if t - last > self.min_step:
                    self.add_step(s, t, dist[s])
        return terminate

    def norm_vel(self, p: float) -> float:
        ref = max(min(abs(self.vmin), abs(self.vmax)), self.min_norm_vel)
        return min(max(1.0 - abs(p) / ref, -1.0), 1.0)

    def raw(self, end_time, duration):
        out = np.zeros(self.nsim)
        for s in range(self.nsim):
            steps = list(self.steps[s]) + [(float(end_time[s]), float(self._final_dist[s] - self.prev_dist[s]))]
            n = len(steps)
            start = min(max(n - self.init_steps, 0), self.init_steps)
            measure = step_time = 0.0
            prev_t = 0.0
            for k, (t, length) in enumerate(steps):
                dt = t - prev_t
                prev_t = t
                if k >= start:
                    vel = length / dt if dt > 0 else 0.0
                    p = vel - self.vmin if vel < self.vmin else (vel - self.vmax if vel > self.vmax else 0.0)
                    measure += dt * self.norm_vel(p)
                    step_time += dt
            ended_early = end_time[s] < duration and (np.isfinite(self.termination_time[s]) or self.always_penalty)
            if ended_early:
                step_time += duration - end_time[s]
            out[s] = 1.0 - measure / step_time if step_time > 0 else 1.0
        return out

    def finish(self, x: Inputs, mask: np.ndarray) -> None:
        """Keep the final gait distance of the simulations in mask (at their end or termination)."""
        if not hasattr(self, "_final_dist"):
            self._final_dist = np.zeros(self.nsim)
        self._final_dist[mask] = self.gait_dist(x)[mask]


#: the EffortMeasure types that are metabolic energy models (their muscle terms sum to a power in W)
METABOLIC_MODELS = ("Wang2012", "Uchida2016", "Umberger2003", "Umberger2010", "Bhargava2004")


class EffortRT(MeasureRT):
    """EffortMeasure: time integral (cost of transport) or time average of the instantaneous effort."""

    def __init__(self, comp, nsim, inputs0: Inputs, params: np.ndarray, muscles: list[str], body_mass: float):
        super().__init__(comp, nsim)
        v = comp.values
        from scone_py.scenario.init import matches, split_patterns

        inc, exc = split_patterns(v["include"]), split_patterns(v["exclude"])
        self.idx = np.array([i for i, m in enumerate(muscles) if matches(m, inc) and not (exc and matches(m, exc))])
        if self.idx.size == 0:
            raise SconeError("no muscles included in EffortMeasure", comp.node.key_loc)
        #: the included muscles as an index: a slice (a view, no copy) when they are all the muscles in order
        self._cols = slice(None) if np.array_equal(self.idx, np.arange(len(muscles))) else self.idx
        self._static_columns: dict = {}  # column range -> the muscles' fixed properties, contiguous (_metabolic)
        self.kind = v["measure_type"]
        supported = ("Constant", "TotalForce", "Wang2012", "Uchida2016", "MuscleActivation",
                     "SquaredMuscleActivation", "CubedMuscleActivation", "SquaredMuscleStress", "CubedMuscleStress",
                     "MechnicalWork", "MechanicalWork", "MotorTorque", "Umberger2003", "Umberger2010",
                     "Bhargava2004")
        if self.kind not in supported:
            raise SconeError(f"EffortMeasure measure_type {self.kind} is not runnable in scone-py yet",
                             comp.child_node("measure_type").loc, "runnable: " + ", ".join(supported))
        p = params[:, self.idx]  # each simulation's muscle table (nsim, n, columns)
        self.mass = np.ascontiguousarray(p[..., mus.FMAX] / v["specific_tension"] * v["muscle_density"]
                                         * p[..., mus.LOPT])
        self.lopt, self.vmax = np.ascontiguousarray(p[..., mus.LOPT]), np.ascontiguousarray(p[..., mus.VMAX])
        self.fmax = np.ascontiguousarray(p[..., mus.FMAX])
        self.pcsa = self.fmax / v["specific_tension"]  # SCONE's Muscle::GetPCSA [m^2]
        self.volume = self.pcsa * self.lopt  # Muscle::GetVolume [m^3]
        self.volume_weighting = bool(v["use_muscle_volume_weighting"])
        if self.volume_weighting and v["use_average_per_muscle"]:
            raise SconeError("cannot use both use_average_per_muscle and use_muscle_volume_weighting",
                             comp.child_node("use_muscle_volume_weighting").loc, "choose one (as SCONE requires)")
        self.order = float(v["mechanical_work_order"])
        ratio = np.full(self.idx.size, float(v["default_muscle_slow_twitch_ratio"]))
        for block in getattr(comp, "fibre_types", []):
            pats = split_patterns(block.values["muscle"])
            for j, i in enumerate(self.idx):
                if matches(muscles[i], pats):
                    ratio[j] = block.values["slow_twitch_ratio"]
        self.slow = ratio
        self.body_mass = body_mass
        self.cot = bool(v["use_cost_of_transport"])
        self.min_distance = float(v["min_distance"])
        self.per_muscle = bool(v["use_average_per_muscle"])
        self.init_com_x = inputs0.com[:, 0].copy()
        # a plain time statistic of the effort: a range penalty with range [0, 0] and abs_penalty 1 samples |e|,
        # and efforts are never negative
        self.stat = RangePenalty({"min": 0.0, "max": 0.0, "abs_penalty": 1.0, "squared_penalty": 0.0,
                                  "mode": "average"}, nsim)

    def effort(self, x: Inputs) -> np.ndarray:
        i = self._cols
        if self.kind == "Constant":
            return np.full(self.nsim, self.body_mass)
        out = x.muscle_out[:, i]
        if self.kind == "TotalForce":
            return 1.0 + row_sum(out[..., mus.OUT_TENDON_FORCE])
        if self.kind.endswith("MuscleActivation"):
            order = {"MuscleActivation": 1, "SquaredMuscleActivation": 2, "CubedMuscleActivation": 3}[self.kind]
            if self.volume_weighting:
                return row_sum(self.volume * x.activation[:, i] ** order) / row_sum(self.volume)
            return row_sum(x.activation[:, i] ** order)
        if self.kind.endswith("MuscleStress"):
            order = 2 if self.kind == "SquaredMuscleStress" else 3
            return row_sum((out[..., mus.OUT_TENDON_FORCE] / self.pcsa) ** order)
        if self.kind in ("MechnicalWork", "MechanicalWork"):
            # Afschrift et al. 2016: sum over the coordinates of |muscle moment x velocity| ^ order
            return row_sum(np.abs(x.muscle_moment * x.dof_vel) ** self.order)
        if self.kind == "MotorTorque":
            # sum over actuated coordinates of |actuator torque| ^ order; scone-py's models have no motors
            return np.zeros(self.nsim)
        return self._metabolic(x, slice(None), self.basal)

    @property
    def basal(self) -> float:
        """The basal metabolic rate [W] SCONE adds to the muscles' heat and work: 1.51 W/kg for Wang2012, 1.2 W/kg
        for the others."""
        return (1.51 if self.kind == "Wang2012" else 1.2) * self.body_mass

    def muscle_power(self, x: Inputs) -> np.ndarray:
        """(nsim, n_included) metabolic power [W] of each included muscle (no basal rate): the effort's terms, which
        sum with ``basal`` to ``effort(x)``. Only for the metabolic energy models (METABOLIC_MODELS)."""
        return np.stack([self._metabolic(x, slice(j, j + 1), 0.0) for j in range(self.idx.size)], axis=1)

    def _metabolic(self, x: Inputs, cols: slice, basal: float) -> np.ndarray:
        key = (cols.start, cols.stop)
        static = self._static_columns.get(key)
        if static is None:  # the muscles' indices and fixed properties, contiguous, once per column range
            static = self._static_columns[key] = (self.idx[cols].astype(np.int64),) + tuple(
                np.ascontiguousarray(arr) for arr in (self.mass[:, cols], self.slow[cols], self.lopt[:, cols],
                                                      self.vmax[:, cols], self.fmax[:, cols]))
        idx, mass, slow, lopt, vmax, fmax = static
        if self.kind == "Wang2012":  # reads the muscle outputs in place
            return _wang2012(x.excitation, x.activation, x.muscle_out, idx, mus.OUT_NORM_LENGTH,
                             mus.OUT_FIBER_VELOCITY, mus.OUT_TENDON_FORCE, mus.OUT_ACTIVE_FORCE, mass, slow, basal)
        i = self._cols if cols == slice(None) else idx
        out = x.muscle_out[:, i]
        c = lambda k: np.ascontiguousarray(out[..., k])
        u, a = np.ascontiguousarray(x.excitation[:, i]), np.ascontiguousarray(x.activation[:, i])
        if self.kind == "Uchida2016":
            return _uchida2016(u, a, c(mus.OUT_NORM_LENGTH), c(mus.OUT_FL), c(mus.OUT_FIBER_VELOCITY),
                               c(mus.OUT_ACTIVE_FORCE), lopt, vmax, mass, slow, basal)
        if self.kind in ("Umberger2003", "Umberger2010"):
            return _umberger(u, a, c(mus.OUT_NORM_LENGTH), c(mus.OUT_FL), c(mus.OUT_FIBER_VELOCITY),
                             c(mus.OUT_ACTIVE_FORCE), lopt, vmax, mass, slow, basal, int(self.kind[-4:]))
        return _bhargava2004(u, a, c(mus.OUT_NORM_LENGTH), c(mus.OUT_FL), c(mus.OUT_FIBER_VELOCITY),
                             c(mus.OUT_ACTIVE_FORCE), fmax, mass, slow, basal)

    def update(self, x, running):
        self.stat.add(x.time, self.effort(x), running)
        return np.zeros(self.nsim, dtype=bool)

    def finish(self, x: Inputs, mask: np.ndarray) -> None:
        if not hasattr(self, "_final_com_x"):
            self._final_com_x = np.zeros(self.nsim)
        self._final_com_x[mask] = x.com[mask, 0]

    def raw(self, end_time, duration):
        if self.cot:
            distance = np.maximum(self.min_distance, np.abs(self._final_com_x - self.init_com_x))
            result = self.stat.integral / (self.body_mass * distance)
        else:
            result = self.stat.result()
        return result / self.idx.size if self.per_muscle else result


class DofRT(MeasureRT):
    def __init__(self, comp, nsim, dofs: list[str], rotational: list[bool]):
        super().__init__(comp, nsim)
        v = comp.values
        self.d = dofs.index(comp.dof_name)
        deg = v["in_degrees"] if v["in_degrees"] is not None else rotational[self.d]
        self.scale = 180.0 / math.pi if deg else 1.0
        self.penalties = []
        for key, attr in (("position", "dof_pos"), ("velocity", "dof_vel"), ("acceleration", "dof_acc"),
                          ("force", "limit_torque")):
            block = v.get(key)
            if block is not None and not block.is_null:
                scale = 1.0 if key == "force" else self.scale
                self.penalties.append((attr, scale, RangePenalty(block.values, nsim)))
        if v.get("actuator_torque") is not None and not v["actuator_torque"].is_null:
            raise SconeError("DofMeasure actuator_torque is not runnable in scone-py yet", comp.node.key_loc)

    def update(self, x, running):
        for attr, scale, rp in self.penalties:
            rp.add(x.time, getattr(x, attr)[:, self.d] * scale, running)
        return np.zeros(self.nsim, dtype=bool)

    def raw(self, end_time, duration):
        return penalty_total(self.nsim, (p[-1] for p in self.penalties))


class ReactionForceRT(MeasureRT):
    def __init__(self, comp, nsim):
        super().__init__(comp, nsim)
        self.rp = RangePenalty(comp.values, nsim)
        self.per_leg = bool(comp.values["use_force_per_leg"])

    def update(self, x, running):
        v = x.leg_load.max(axis=1) if self.per_leg else x.leg_load.sum(axis=1)
        self.rp.add(x.time, v, running)
        return np.zeros(self.nsim, dtype=bool)

    def raw(self, end_time, duration):
        return self.rp.result()


@dataclass
class GaitCycle:
    """One stride of one leg (SCONE's ``GaitCycle``): touch-down, lift-off and next touch-down, and the centre of
    pressure at both touch-downs."""

    leg: int
    begin: float
    swing: float
    end: float
    begin_pos: np.ndarray
    end_pos: np.ndarray

    def duration(self) -> float:
        return self.end - self.begin

    def length(self) -> float:
        return float(np.linalg.norm(self.end_pos - self.begin_pos))

    def velocity(self) -> float:
        return self.length() / self.duration()


def extract_gait_cycles(t: np.ndarray, grf_y: np.ndarray, cop: np.ndarray, threshold: float,
                        min_stance: float) -> list[GaitCycle]:
    """SCONE's ``ExtractGaitCycles``: per leg, skip to the first touch-down after a flight (load above
    ``threshold``), then cycle touch-down -> lift-off -> touch-down; a stance shorter than ``min_stance`` is a bump that
    extends the leg's previous cycle. All cycles sorted by their start. grf_y: (T, legs) [BW]; cop: (T, legs, 3)."""
    cycles: list[GaitCycle] = []
    n = len(t)

    def next_touch(i, leg):
        while i < n and grf_y[i, leg] <= threshold:
            i += 1
        return i if i < n else -1

    def next_flight(i, leg):
        while i < n and grf_y[i, leg] > threshold:
            i += 1
        return i if i < n else -1

    for leg in range(grf_y.shape[1]):
        own: list[GaitCycle] = []
        flight = next_flight(0, leg)
        touch = next_touch(flight, leg) if flight >= 0 else -1
        while touch >= 0:
            begin, begin_pos = t[touch], cop[touch, leg].copy()
            flight = next_flight(touch, leg)
            if flight < 0:
                break
            swing = t[flight]
            touch = next_touch(flight, leg)
            if touch < 0:
                break
            end, end_pos = t[touch], cop[touch, leg].copy()
            if swing - begin < min_stance:
                if own:  # a bump: part of the previous cycle
                    own[-1].end, own[-1].end_pos = end, end_pos
            else:
                own.append(GaitCycle(leg, begin, swing, end, begin_pos, end_pos))
        cycles += own
    cycles.sort(key=lambda c: c.begin)
    return cycles


def sample_penalty(values: dict, samples: list[float]) -> float:
    """A range penalty over samples without time (RangePenalty::AddSample(value)): mean (mode average), sum,
    highest or lowest of the samples' penalties; 0 without samples."""
    if not samples:
        return 0.0
    p = RangePenalty(values, 1).penalty(np.array(samples))
    mode = values["mode"]
    return float({"average": p.mean, "sum": p.sum, "highest": p.max, "lowest": p.min}[mode]())


class StepRT(MeasureRT):
    """StepMeasure: range penalties on stride length, width, duration and velocity, over the gait cycles after the
    first ``initiation_cycles`` (SCONE's StepMeasure.cpp), from the legs' vertical GRF and centre of pressure."""

    KEYS = ("stride_length", "stride_width", "stride_duration", "stride_velocity")

    def __init__(self, comp, nsim):
        super().__init__(comp, nsim)
        v = comp.values
        self.penalties = {k: v[k].values for k in self.KEYS if v.get(k) is not None and not v[k].is_null}
        if "stride_width" in self.penalties:
            raise SconeError("StepMeasure stride_width is not runnable in scone-py yet (planar models)",
                             comp.child_node("stride_width").loc)
        self.threshold = float(v["load_threshold"])
        self.min_stance = float(v["min_stance_duration_threshold"])
        self.skip = int(v["initiation_cycles"])
        self.t, self.grf_y, self.cop, self.mask = [], [], [], []
        self._cache = None

    def update(self, x, running):
        self.t.append(x.time)
        self.grf_y.append(x.grf[..., 1].copy())
        self.cop.append(x.cop.copy())
        self.mask.append(running.copy())
        return np.zeros(self.nsim, dtype=bool)

    def cycles(self, s: int) -> list[GaitCycle]:
        """Gait cycles of simulation s, from the samples taken while it ran."""
        keep = np.array([m[s] for m in self.mask], dtype=bool) if self.mask else np.zeros(0, dtype=bool)
        t = np.array(self.t)[keep]
        grf = np.array([g[s] for g in self.grf_y])[keep] if self.t else np.zeros((0, 0))
        cop = np.array([c[s] for c in self.cop])[keep] if self.t else np.zeros((0, 0, 3))
        return extract_gait_cycles(t, grf, cop, self.threshold, self.min_stance) if len(t) else []

    def per_penalty(self) -> list[dict]:
        if self._cache is None or self._cache[0] != len(self.t):
            out = []
            for s in range(self.nsim):
                cyc = self.cycles(s)[self.skip:]
                samples = {"stride_length": [c.length() for c in cyc],
                           "stride_duration": [c.duration() for c in cyc],
                           "stride_velocity": [c.velocity() for c in cyc]}
                out.append({k: sample_penalty(vals, samples[k]) for k, vals in self.penalties.items()})
            self._cache = (len(self.t), out)
        return self._cache[1]

    def raw(self, end_time, duration):
        return np.array([sum(p.values()) for p in self.per_penalty()])


class MuscleRT(MeasureRT):
    """MuscleMeasure: range penalties on one muscle's input (excitation), activation, normalised fibre length,
    normalised fibre velocity and normalised force; raw = their sum."""

    def __init__(self, comp, nsim, muscles: list[str], params: np.ndarray):
        super().__init__(comp, nsim)
        v = comp.values
        self.m = muscles.index(comp.muscle_name)
        self.fmax = params[:, self.m, mus.FMAX].copy()  # per simulation
        self.penalties = [(k, RangePenalty(v[k].values, nsim)) for k in ("input", "activation", "length",
                                                                          "velocity", "force")
                          if v.get(k) is not None and not v[k].is_null]

    def value(self, x, key: str) -> np.ndarray:
        m = self.m
        if key == "input":
            return x.excitation[:, m]
        if key == "activation":
            return x.activation[:, m]
        out = x.muscle_out[:, m]
        if key == "length":
            return out[:, mus.OUT_NORM_LENGTH]
        if key == "velocity":
            return out[:, mus.OUT_NORM_VELOCITY]
        return out[:, mus.OUT_TENDON_FORCE] / self.fmax

    def update(self, x, running):
        for key, rp in self.penalties:
            rp.add(x.time, self.value(x, key), running)
        return np.zeros(self.nsim, dtype=bool)

    def raw(self, end_time, duration):
        return penalty_total(self.nsim, (p[-1] for p in self.penalties))


class BodyRT(MeasureRT):
    """BodyMeasure: range penalties on a body point's position (minus target_position), velocity and acceleration
    (finite differences of the velocity between measure samples), and on the body's orientation, angular velocity
    and angular acceleration (finite differences likewise). The orientation is SCONE's rotation vector of
    ori^-1 * target_orientation (target_orientation: Euler angles x, y, z in degrees; for a planar model the angle
    from the body's to the target's about z) [rad]. A vector becomes a value as |scale * v| when ``magnitude`` (the
    default for a zero ``direction``), else direction . v, with the direction in the body's frame when
    ``use_local_direction``; ``relative_to_model_com`` subtracts the model's centre of mass (position) and its
    velocity. Raw = sum of the penalties."""

    def __init__(self, comp, nsim):
        super().__init__(comp, nsim)
        v = comp.values
        self.body = comp.body_name
        self.local = bool(v.get("use_local_direction"))
        from scipy.spatial.transform import Rotation

        target = v.get("target_orientation")
        self.target = None if target is None else Rotation.from_euler("xyz", target, degrees=True).as_matrix()
        self.point = np.array(v["offset"], dtype=float)  # (self.offset is the measure's result_offset)
        self.target_position = np.array(v["target_position"], dtype=float)
        self.direction = np.array(v["direction"], dtype=float)
        mag = v.get("magnitude")
        self.magnitude = bool(mag) if mag is not None else not self.direction.any()
        self.scale = np.array(v["scale"], dtype=float)
        self.relative = bool(v["relative_to_model_com"])
        self.penalties = [(k, RangePenalty(v[k].values, nsim)) for k in ("position", "orientation", "velocity",
                                                                          "angular_velocity", "acceleration",
                                                                          "angular_acceleration")
                          if v.get(k) is not None and not v[k].is_null]
        self.prev = None  # (time, velocity, angular velocity) of the last sample, for the accelerations
        self.prev_com = None

    def scalar(self, vec: np.ndarray, rotation: np.ndarray | None = None) -> np.ndarray:
        if self.magnitude:
            w = vec * self.scale
            return np.sqrt(w[:, 0] * w[:, 0] + w[:, 1] * w[:, 1] + w[:, 2] * w[:, 2])
        if self.local and rotation is not None:
            d = np.einsum("sij,j->si", rotation, self.direction)
            return vec[:, 0] * d[:, 0] + vec[:, 1] * d[:, 1] + vec[:, 2] * d[:, 2]
        return _along(vec, self.direction)

    def orientation_error(self, rotation: np.ndarray) -> np.ndarray:
        """Rotation vectors (nsim, 3) of ori^-1 * target [rad] (the identity target when none is given)."""
        from scipy.spatial.transform import Rotation

        target = np.eye(3) if self.target is None else self.target
        return Rotation.from_matrix(np.einsum("sji,jk->sik", rotation, target)).as_rotvec()

    def update(self, x, running):
        pos, vel, ang = x.body_point(self.body, self.point)
        rotation = x.body_rotation(self.body) if x.body_rotation is not None else None
        if self.relative:
            com_vel = np.zeros_like(x.com) if self.prev_com is None else (x.com - self.prev_com[1]) / max(
                x.time - self.prev_com[0], 1e-12)
            self.prev_com = (x.time, x.com.copy())
            pos, vel = pos - x.com, vel - com_vel
        acc = ang_acc = None
        if self.prev is not None and x.time > self.prev[0]:
            acc = (vel - self.prev[1]) / (x.time - self.prev[0])
            ang_acc = (ang - self.prev[2]) / (x.time - self.prev[0])
        self.prev = (x.time, vel.copy(), ang.copy())
        for key, rp in self.penalties:
            if key == "position":
                rp.add(x.time, self.scalar(pos - self.target_position, rotation), running)
            elif key == "orientation":
                rp.add(x.time, self.scalar(self.orientation_error(rotation), rotation), running)
            elif key == "velocity":
                rp.add(x.time, self.scalar(vel, rotation), running)
            elif key == "angular_velocity":
                rp.add(x.time, self.scalar(ang, rotation), running)
            elif key == "acceleration" and acc is not None:
                rp.add(x.time, self.scalar(acc, rotation), running)
            elif key == "angular_acceleration" and ang_acc is not None:
                rp.add(x.time, self.scalar(ang_acc, rotation), running)
        return np.zeros(self.nsim, dtype=bool)

    def raw(self, end_time, duration):
        return penalty_total(self.nsim, (p[-1] for p in self.penalties))


class _VariationRT(MeasureRT):
    """Base of the integration-rate measures: sums |change| of a (nsim, k) quantity over every integration step
    while a simulation runs (``substep``), divided at the end by the forward distance of the centre of mass."""

    def __init__(self, comp, nsim, inputs0):
        super().__init__(comp, nsim)
        self.total = np.zeros(nsim)
        self.prev = None
        self.min_distance = float(comp.values["min_distance"])
        self.start_x = inputs0.com[:, 0].copy()
        self.last_x = inputs0.com[:, 0].copy()
        self.t_now = 0.0

    def substep(self, t: float, value: np.ndarray, active: np.ndarray) -> None:
        """Called by the simulation after every integration step with the quantity at that step."""
        if self.active(t) and self.prev is not None:
            self.total += np.where(active, row_sum(np.abs(value - self.prev)), 0.0)
        self.prev = value.copy()

    def update(self, x, running):
        self.last_x = np.where(running, x.com[:, 0], self.last_x)
        return np.zeros(self.nsim, dtype=bool)

    def raw(self, end_time, duration):
        return self.total / np.maximum(self.last_x - self.start_x, self.min_distance)


class GrfRateRT(_VariationRT):
    """GrfRateMeasure: sum over integration steps of |change| of each leg's GRF x and y [BW], per metre."""

    needs = "grf"


class HeadAccelerationRT(_VariationRT):
    """HeadAccelerationMeasure: sum over integration steps of |change| of the head point's velocity x and y
    [m/s], per metre (the time integral of |acceleration| in both sagittal directions)."""

    needs = "head"

    def __init__(self, comp, nsim, inputs0):
        super().__init__(comp, nsim, inputs0)
        self.body = comp.body_name
        self.point = np.array(comp.values["offset"], dtype=float)  # (self.offset is the result_offset)


class JointLoadRT(MeasureRT):
    """JointLoadMeasure: a range penalty on the joint's load, |reaction force| / body weight (SCONE's
    Joint::GetLoad; ``method`` is read but, as in SCONE, not used).

    The reaction force is the force the parent body applies to the child body through the joint, muscles not
    included (they act on the bodies at their path points, as in Hyfydy): Newton's law for the subtree below the
    joint, F = m a_com - m g - (external forces on the subtree: contact, point-to-point devices) - (the forces of the
    muscles whose path crosses the joint, along the crossing path segment). a_com comes from the subtree's centre of
    mass velocity over the control step's last integration step, with the forces and muscle geometry of that step
    (``substep``, called by the simulation after every integration step)."""

    needs = "joint_load"

    def __init__(self, comp, nsim):
        super().__init__(comp, nsim)
        self.rp = RangePenalty(comp.values, nsim)
        self.joint, self.child = comp.joint_name, comp.joint_body
        self.load = np.zeros(nsim)
        self.prev = None

    def setup(self, plant, bw: float) -> None:
        """Subtree, masses and the muscle path segments that cross the joint, from the plant's MuJoCo model."""
        import mujoco

        mj = plant.model.mj
        child = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, self.child)
        sub = [b for b in range(mj.nbody) if _descends(mj, b, child)]
        self.bodies = np.array(sub, dtype=np.int64)
        self.mass = mj.body_mass[self.bodies].copy()
        self.total_mass = float(self.mass.sum())
        self.gravity = np.asarray(mj.opt.gravity, dtype=float).copy()
        self.bw = bw
        inside, outside, owner = [], [], []
        for m in range(plant.n_muscles):
            t = int(mj.actuator_trnid[m, 0])
            adr, num = int(mj.tendon_adr[t]), int(mj.tendon_num[t])
            types = mj.wrap_type[adr:adr + num]
            if any(w != mujoco.mjtWrap.mjWRAP_SITE for w in types):
                raise SconeError(f"JointLoadMeasure: muscle {plant.model.muscles[m]}'s path wraps over geometry; "
                                 "scone-py computes joint loads for paths of via points only", self.comp.node.key_loc)
            sites = mj.wrap_objid[adr:adr + num]
            for a, b in zip(sites[:-1], sites[1:]):
                ia, ib = _descends(mj, int(mj.site_bodyid[a]), child), _descends(mj, int(mj.site_bodyid[b]), child)
                if ia != ib:
                    inside.append(a if ia else b)
                    outside.append(b if ia else a)
                    owner.append(m)
        self.inside = np.array(inside, dtype=np.int64)
        self.outside = np.array(outside, dtype=np.int64)
        self.owner = np.array(owner, dtype=np.int64)

    def _velocity(self, plant, subtree_com, cvel) -> np.ndarray:
        """The subtree's centre-of-mass velocity (nsim, 3) at the plant's current state."""
        b = self.bodies
        roots = plant.model.mj.body_rootid[b]
        w, v0 = cvel[:, b, :3], cvel[:, b, 3:]
        r = plant.xipos[:, b] - subtree_com[:, roots]
        return np.einsum("k,skj->sj", self.mass, v0 + np.cross(w, r)) / self.total_mass

    def _directions(self, plant) -> np.ndarray:
        """Unit vectors (nsim, crossings, 3) of the crossing path segments, from the subtree's side outwards."""
        d = plant.site_xpos[:, self.outside] - plant.site_xpos[:, self.inside]
        return d / np.linalg.norm(d, axis=2, keepdims=True)

    def substep(self, k: int, n: int, plant, subtree_com, cvel, dt: float, active: np.ndarray) -> None:
        """After integration step k of n of a control step. At step n: the step from state n-1 to n used the
        forces computed at state n-1 (still in xfrc_applied and the muscle outputs) and the geometry of state
        n-1 (kept at step n-1); the acceleration is the change of the subtree's COM velocity over that step."""
        if k < n - 1:
            return
        vel = self._velocity(plant, subtree_com, cvel)
        if k == n and self.prev is not None:
            prev_vel, prev_dirs = self.prev
            force = plant.xfrc_applied[:, self.bodies, :3].sum(axis=1)
            if self.owner.size:
                force = force + np.einsum("sk,skj->sj", plant.tendon_force[:, self.owner], prev_dirs)
            reaction = self.total_mass * ((vel - prev_vel) / dt - self.gravity) - force
            self.load = np.where(active, np.linalg.norm(reaction, axis=1) / self.bw, self.load)
        self.prev = (vel, self._directions(plant) if self.owner.size else None)

    def update(self, x, running):
        self.rp.add(x.time, self.load, running)
        return np.zeros(self.nsim, dtype=bool)

    def raw(self, end_time, duration):
        return self.rp.result()


def _descends(mj, body: int, ancestor: int) -> bool:
    while body > 0:
        if body == ancestor:
            return True
        body = int(mj.body_parentid[body])
    return ancestor == 0


class BalanceRT(MeasureRT):
    """BalanceMeasure: terminates a simulation whose centre of mass drops below termination_height times its
    initial height; raw = the fraction of max_duration not simulated (0 when it stood to the end)."""

    def __init__(self, comp, nsim, inputs0):
        super().__init__(comp, nsim)
        self.limit = float(comp.values["termination_height"]) * inputs0.com[:, 1].copy()

    def update(self, x, running):
        return (x.com[:, 1] < self.limit) & running

    def raw(self, end_time, duration):
        return np.clip((duration - np.asarray(end_time, dtype=float)) / duration, 0.0, 1.0)


class HeightRT(MeasureRT):
    """HeightMeasure (SCONE's HeightMeasure.cpp): the height gained by the model's (or a body's) centre of mass in
    a jump, in cm. Terminates when the height falls below termination_height times its first sample, and with
    terminate_on_peak when the jump's upward phase ends (after ignore_time: initial -> down (velocity below
    downward_velocity_threshold) -> up (above upward_velocity_threshold); an early rise ends it when
    require_downward_movement). Result: 100 (highest or latest - max(initial - max_admitted_counter_height,
    lowest)); a model that never moved scores as a fall, 100 (termination_height - 1) initial."""

    needs = "com_velocity"

    def __init__(self, comp, nsim, inputs0):
        super().__init__(comp, nsim)
        v = comp.values
        self.body = getattr(comp, "body_name", None)
        self.initial_height = self._height(inputs0)[0].copy()
        self.state = np.zeros(nsim, dtype=np.int64)  # 0 initial, 1 down, 2 up
        self.first = np.full(nsim, np.nan)
        self.lowest, self.highest = np.full(nsim, np.inf), np.full(nsim, -np.inf)
        self.latest = np.zeros(nsim)
        self.avg = RangePenalty({"min": 0.0, "max": 0.0, "abs_penalty": 1.0, "squared_penalty": 0.0,
                                 "mode": "average"}, nsim)
        self.v = v

    def _height(self, x):
        if self.body:
            p, vel, _ = x.body_point(self.body, x.body_com_offset(self.body))
            return p[:, 1], vel[:, 1]
        vel = x.com_velocity[:, 1] if x.com_velocity is not None else np.zeros(x.com.shape[0])
        return x.com[:, 1], vel

    def update(self, x, running):
        v = self.v
        pos, vel = self._height(x)
        run = running
        self.first = np.where(run & np.isnan(self.first), pos, self.first)
        self.lowest = np.where(run, np.minimum(self.lowest, pos), self.lowest)
        self.highest = np.where(run, np.maximum(self.highest, pos), self.highest)
        self.latest = np.where(run, pos, self.latest)
        self.avg.add(x.time, np.abs(pos), run)  # heights are positive: |pos| is pos
        terminate = pos < v["termination_height"] * self.first
        if x.time > v["ignore_time"]:
            down, up = vel <= v["downward_velocity_threshold"], vel >= v["upward_velocity_threshold"]
            initial = self.state == 0
            if v["require_downward_movement"]:
                terminate |= initial & ~down & up
            self.state = np.where(initial & down, 1, np.where(initial & up & ~down, 2, self.state))
            self.state = np.where((self.state == 1) & up, 2, self.state)
            if v["terminate_on_peak"]:
                terminate |= (self.state == 2) & (vel < 0.0) & ~(initial & up)
        return terminate & running

    def raw(self, end_time, duration):
        v = self.v
        if v["use_average_height"]:
            result = 100.0 * self.avg.result()
        else:
            lo = np.maximum(self.initial_height - v["max_admitted_counter_height"], self.lowest)
            hi = self.latest if v["terminate_on_peak"] else self.highest
            result = 100.0 * (hi - lo)
        return np.where(self.state == 0, 100.0 * (v["termination_height"] - 1.0) * self.initial_height, result)


class JumpRT(MeasureRT):
    """JumpMeasure (SCONE's JumpMeasure.cpp): states prepare -> takeoff (after prepare_time, once the COM rises or
    the feet leave the ground) -> flight (no ground contact) -> landing (the COM descends or the feet touch; the end
    with terminate_on_peak) -> recover (ground contact; the end after recover_time). A takeoff that sinks without
    leaving the ground recovers at once. Terminates when the COM drops below termination_height times its initial
    height.

    High jump (jump_type 1), in cm: the highest point reached along the jump direction, minus 100 x any rise of the
    COM before the takeoff; still preparing: the COM height projected to 1 s.

    Long jump (jump_type 2), in m and m/s, from the state at the end: still preparing, the COM's vertical velocity;
    taking off, its mean rise rate since prepare_time minus the early-jump penalty (the COM's rise before the
    takeoff divided by prepare_time); after the takeoff, 10 + (50 + 50 x time since landing / recover_time) x (the
    least of: where the COM's ballistic path from its final position and velocity meets the floor, the same for the
    body's centre of mass when a body is given, and the rearmost x of leg 0's foot while recovering; 1000 m each when
    absent) minus the early-jump penalty."""

    needs = "com_velocity"
    PREPARE, TAKEOFF, FLIGHT, LANDING, RECOVER = range(5)
    G = -9.81  # SCONE's GetLandingDist

    def __init__(self, comp, nsim, inputs0):
        super().__init__(comp, nsim)
        v = comp.values
        self.v = v
        self.long_jump = v["jump_type"] == 2
        self.body, self.offset = getattr(comp, "body_name", None), np.asarray(v["offset"], dtype=float)
        a = math.radians(v["jump_angle"])
        self.direction = np.array([math.sin(a), math.cos(a), 0.0])  # unit y rotated by -jump_angle about z
        self.init_com = inputs0.com.copy()
        self.prepare_com = self.init_com.copy()
        self.current = self._target(inputs0)
        self.peak = _along(self.current, self.direction)
        self.state = np.zeros(nsim, dtype=np.int64)
        self.recover_start = np.zeros(nsim)
        self.recover_cop = np.full(nsim, 1000.0)
        self.time = 0.0
        self.last_com = inputs0.com.copy()
        self.last_vel = np.zeros_like(self.last_com)
        self.last_body = None  # (position, velocity) of the body's centre of mass, long jump with a body

    def _target(self, x):
        if self.body:
            return x.body_point(self.body, self.offset)[0]
        return x.com.copy()

    def update(self, x, running):
        v, s = self.v, self.state
        com, vel = x.com, x.com_velocity if x.com_velocity is not None else np.zeros_like(x.com)
        grf = x.leg_load.sum(axis=1)  # total contact force [BW]: only its sign is used
        self.time = x.time
        terminate = com[:, 1] < v["termination_height"] * self.init_com[:, 1]
        self.current = np.where(running[:, None], self._target(x), self.current)
        self.peak = np.where(running, np.maximum(self.peak, _along(self.current, self.direction)), self.peak)
        up, airborne = vel[:, 1] > 0, grf <= 0
        new = s.copy()
        start = (s == self.PREPARE) & (x.time >= v["prepare_time"]) & (up | airborne)
        new[start] = self.TAKEOFF
        self.prepare_com = np.where(start[:, None], com, self.prepare_com)
        takeoff = s == self.TAKEOFF
        new[takeoff & airborne] = self.FLIGHT
        sink = takeoff & ~airborne & (vel[:, 1] < 0)  # unsuccessful take-off
        new[sink] = self.RECOVER
        flight = (s == self.FLIGHT) & ((vel[:, 1] < 0) | ~airborne)
        new[flight] = self.LANDING
        if v["terminate_on_peak"]:
            terminate |= sink | flight
        land = (s == self.LANDING) & ~airborne
        new[land] = self.RECOVER
        self.recover_start = np.where(land, x.time, self.recover_start)
        if self.long_jump:
            recovering = running & (s == self.RECOVER)
            if recovering.any() and x.foot_com is not None and x.foot_com.shape[1]:
                self.recover_cop = np.where(recovering, np.minimum(self.recover_cop, x.foot_com[:, 0, 0]),
                                            self.recover_cop)
            self.last_com = np.where(running[:, None], com, self.last_com)
            self.last_vel = np.where(running[:, None], vel, self.last_vel)
            if self.body:
                pos, bvel, _ = x.body_point(self.body, x.body_com_offset(self.body))
                if self.last_body is None:
                    self.last_body = (pos.copy(), bvel.copy())
                self.last_body = (np.where(running[:, None], pos, self.last_body[0]),
                                  np.where(running[:, None], bvel, self.last_body[1]))
        terminate |= (s == self.RECOVER) & (x.time - self.recover_start >= v["recover_time"])
        self.state = np.where(running, new, s)
        return terminate & running

    @classmethod
    def landing_distance(cls, pos: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """x where a ballistic path from (pos, vel) meets the floor (y = 0), SCONE's GetLandingDist (whose other
        branch, for a negative discriminant, takes the root with +2 g y0)."""
        y0, vy = pos[:, 1], vel[:, 1]
        disc = vy * vy - 2 * cls.G * y0
        root = np.sqrt(np.where(disc > 0, disc, vy * vy + 2 * cls.G * y0).clip(min=0.0))
        return pos[:, 0] + (-vy - root) / cls.G * vel[:, 0]

    def _long_jump(self, end_time: np.ndarray) -> np.ndarray:
        v = self.v
        t = np.asarray(end_time, dtype=float)
        early = np.maximum(0.0, self.prepare_com[:, 1] - self.init_com[:, 1]) / v["prepare_time"]
        with np.errstate(divide="ignore", invalid="ignore"):
            takeoff = (self.last_com[:, 1] - self.prepare_com[:, 1]) / (t - v["prepare_time"]) - early
        com_land = self.landing_distance(self.last_com, self.last_vel)
        body_land = (self.landing_distance(*self.last_body) if self.last_body is not None
                     else np.full(self.nsim, 1000.0))
        bonus = 50 + 50 * (t - self.recover_start) / v["recover_time"]
        jumped = 10 + bonus * (np.minimum(np.minimum(com_land, body_land), self.recover_cop) - early)
        return np.select([self.state == self.PREPARE, self.state == self.TAKEOFF], [self.last_vel[:, 1], takeoff],
                         jumped)

    def raw(self, end_time, duration):
        if self.long_jump:
            result = self._long_jump(end_time)
            return -result if self.v["negate_result"] else result
        early = 100 * np.maximum(0.0, self.prepare_com[:, 1] - self.init_com[:, 1])
        t = np.maximum(np.asarray(end_time, dtype=float), 1e-9)
        preparing = 100 * (self.init_com[:, 1] + (self.current[:, 1] - self.init_com[:, 1]) / t)
        result = np.where(self.state == self.PREPARE, preparing, 100 * self.peak - early)
        return -result if self.v["negate_result"] else result


def row_sum(a: np.ndarray) -> np.ndarray:
    """Sum over the last axis of (nsim, k), term by term in index order: unlike ``a.sum(axis=1)``, whose summation
    order (pairwise or sequential) NumPy picks from the array's shape and strides, the result of a simulation does
    not depend on how many simulations share the batch."""
    total = np.zeros(a.shape[0])
    _row_sum(a, total)
    return total


@njit(cache=True)
def _row_sum(a, total):
    for s in range(a.shape[0]):
        acc = total[s]
        for j in range(a.shape[1]):
            acc += a[s, j]
        total[s] = acc


def _along(p: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Positions (nsim, 3) projected on a direction, as explicit products (a matmul may sum in another order)."""
    return p[:, 0] * direction[0] + p[:, 1] * direction[1] + p[:, 2] * direction[2]


def build_measure(comp, nsim, inputs0, params, muscles, dofs, rotational, body_mass) -> MeasureRT:
    t = comp.type_name
    if t == "CompositeMeasure":
        rt = CompositeRT(comp, nsim)
        rt.children = [build_measure(c, nsim, inputs0, params, muscles, dofs, rotational, body_mass)
                       for c in comp.children]
        return rt
    if t == "GaitMeasure":
        return GaitRT(comp, nsim, inputs0)
    if t == "EffortMeasure":
        return EffortRT(comp, nsim, inputs0, params, muscles, body_mass)
    if t == "DofMeasure":
        return DofRT(comp, nsim, dofs, rotational)
    if t == "ReactionForceMeasure":
        return ReactionForceRT(comp, nsim)
    if t == "StepMeasure":
        return StepRT(comp, nsim)
    if t == "MuscleMeasure":
        return MuscleRT(comp, nsim, muscles, params)
    if t == "BalanceMeasure":
        return BalanceRT(comp, nsim, inputs0)
    if t == "HeightMeasure":
        return HeightRT(comp, nsim, inputs0)
    if t == "JumpMeasure":
        return JumpRT(comp, nsim, inputs0)
    if t == "BodyMeasure":
        return BodyRT(comp, nsim)
    if t == "JointLoadMeasure":
        return JointLoadRT(comp, nsim)
    if t == "GrfRateMeasure":
        return GrfRateRT(comp, nsim, inputs0)
    if t == "HeadAccelerationMeasure":
        return HeadAccelerationRT(comp, nsim, inputs0)
    raise SconeError(f"{t} is not runnable in this version of scone-py yet", comp.node.key_loc)


def walk(m: MeasureRT):
    yield m
    for c in m.children:
        yield from walk(c)
