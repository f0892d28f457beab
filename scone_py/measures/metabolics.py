"""EffortMeasure at run time: every SCONE measure_type, with the metabolic energy models Wang2012 and Uchida2016
(SCONE's) and scone-py's Umberger2003, Umberger2010 and Bhargava2004 as compiled kernels (units: W, J, m/s; the
models' formulas: ../shared/reference/metabolics.md)."""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from scone_py.core.errors import SconeError
from scone_py.measures.base import Inputs, MeasureRT, MeasureSetup, RangePenalty, row_sum
from scone_py.model import muscles as mus
from scone_py.scenario.blocks.measures import EffortMeasure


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
def wang2012_power(u, a, muscle_out, cols, lnorm_ch, vel_ch, force_ch, active_ch, mass, slow, basal, terms):
    """SCONE's Wang2012 effort [W] per simulation (EffortMeasure::GetWang2012) of the muscles ``cols``: excitation
    and activation (nsim, n_muscles), the muscle kernel's outputs (nsim, n_muscles, N_OUT) read at the given
    channels; mass (nsim, len(cols)) [kg] and slow-twitch ratio (len(cols),) per included muscle."""
    nsim = u.shape[0]
    out = np.empty(nsim)
    store = terms.shape[1] > 0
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
            t = (m * fa + m * g * fm + max(0.0, 0.25 * muscle_out[s, i, force_ch] * -v)
                 + max(0.0, muscle_out[s, i, active_ch] * -v))
            e += t
            if store:
                terms[s, k] = 0.0 + t
        out[s] = e
    return out


@njit(cache=True)
def uchida2016_power(u, a, lnorm, fl, vel, active_force, lopt, vmax, mass, slow, basal, terms):
    """SCONE's Uchida2016 effort [W] per simulation (EffortMeasure::GetUchida2016: Umberger 2003/2010 with
    Uchida et al. 2016's orderly recruitment, aerobic factor 1.5, slow-twitch shortening heat capped at 100 W/kg,
    negative total power absorbed in the shortening heat, total heat rate at least 1 W/kg)."""
    nsim, nm = u.shape
    out = np.empty(nsim)
    store = terms.shape[1] > 0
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
            t = (heat + Wdot) * mass[s, i]
            e += t
            if store:
                terms[s, i] = 0.0 + t
        out[s] = e
    return out


@njit(cache=True)
def umberger_power(u, a, lnorm, fl, vel, active_force, lopt, vmax, mass, slow, basal, version, terms):
    """Umberger, Gerritsen & Martin 2003 (version 2003) or Umberger 2010 (version 2010) metabolic rate [W] per
    simulation (metabolics.md 6.2, 6.3): aerobic factor 1.5; 2010 has the smaller lengthening coefficient and counts
    positive work only. OpenSim's clamps: a negative total is absorbed in the shortening heat, and the total heat
    rate is at least 1 W/kg."""
    nsim, nm = u.shape
    out = np.empty(nsim)
    store = terms.shape[1] > 0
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
            t = (max(AM + Sh, 1.0) + W) * mass[s, i]
            e += t
            if store:
                terms[s, i] = 0.0 + t
        out[s] = e
    return out


@njit(cache=True)
def bhargava2004_power(u, a, lnorm, fl, vel, active_force, fmax, mass, slow, basal, terms):
    """Bhargava, Pandy & Anderson 2004 metabolic rate [W] per simulation (metabolics.md 6.5): activation and
    maintenance heat with the decay function 1 and the piecewise-linear length dependence of 6.6, force-dependent
    shortening heat, mechanical work including negative work; total at least 0 (through the shortening heat), heat
    at least 1 W/kg."""
    nsim, nm = u.shape
    out = np.empty(nsim)
    store = terms.shape[1] > 0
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
            t = max(Adot + Mdot + Sdot, m) + Wdot
            e += t
            if store:
                terms[s, i] = 0.0 + t
        out[s] = e
    return out


#: the kernels' ``terms`` argument when only the sum is wanted (no column: nothing stored)
NO_TERMS = np.empty((0, 0))

METABOLIC_MODELS = ("Wang2012", "Uchida2016", "Umberger2003", "Umberger2010", "Bhargava2004")


class EffortRT(MeasureRT):
    """EffortMeasure: time integral (cost of transport) or time average of the instantaneous effort."""
    declaration = EffortMeasure

    @classmethod
    def create(cls, comp, setup: MeasureSetup) -> MeasureRT:
        return cls(comp, setup.nsim, setup.inputs0, setup.params, setup.muscles, setup.body_mass)

    def __init__(self, comp, nsim, inputs0: Inputs, params: np.ndarray, muscles: list[str], body_mass: float):
        # made on first use (None until then)
        self.final_com_x = None
        super().__init__(comp, nsim)
        v = comp.settings
        from scone_py.scenario.init import matches, split_patterns

        inc, exc = split_patterns(v.include), split_patterns(v.exclude)
        self.idx = np.array([i for i, m in enumerate(muscles) if matches(m, inc) and not (exc and matches(m, exc))],
                            dtype=np.int64)
        if self.idx.size == 0 and comp.node is not None:  # the recorder's own (no node) may meet a model without
            raise SconeError("no muscles included in EffortMeasure", comp.node.key_loc)  # muscles: basal rate only
        #: the included muscles as an index: a slice (a view, no copy) when they are all the muscles in order
        self._cols = slice(None) if np.array_equal(self.idx, np.arange(len(muscles))) else self.idx
        self._static_columns: dict = {}  # column range -> the muscles' fixed properties, contiguous (_metabolic)
        self.kind = v.measure_type
        supported = ("Constant", "TotalForce", "Wang2012", "Uchida2016", "MuscleActivation",
                     "SquaredMuscleActivation", "CubedMuscleActivation", "SquaredMuscleStress", "CubedMuscleStress",
                     "MechnicalWork", "MechanicalWork", "MotorTorque", "Umberger2003", "Umberger2010",
                     "Bhargava2004")
        if self.kind not in supported:
            raise SconeError(f"EffortMeasure measure_type {self.kind} is not runnable in scone-py yet",
                             comp.child_node("measure_type").loc, "runnable: " + ", ".join(supported))
        p = params[:, self.idx]  # each simulation's muscle table (nsim, n, columns)
        self.mass = np.ascontiguousarray(p[..., mus.FMAX] / v.specific_tension * v.muscle_density
                                         * p[..., mus.LOPT])
        self.lopt, self.vmax = np.ascontiguousarray(p[..., mus.LOPT]), np.ascontiguousarray(p[..., mus.VMAX])
        self.fmax = np.ascontiguousarray(p[..., mus.FMAX])
        self.pcsa = self.fmax / v.specific_tension  # SCONE's Muscle::GetPCSA [m^2]
        self.volume = self.pcsa * self.lopt  # Muscle::GetVolume [m^3]
        self.volume_weighting = bool(v.use_muscle_volume_weighting)
        if self.volume_weighting and v.use_average_per_muscle:
            raise SconeError("cannot use both use_average_per_muscle and use_muscle_volume_weighting",
                             comp.child_node("use_muscle_volume_weighting").loc, "choose one (as SCONE requires)")
        self.order = float(v.mechanical_work_order)
        ratio = np.full(self.idx.size, float(v.default_muscle_slow_twitch_ratio))
        for block in getattr(comp, "fibre_types", []):
            pats = split_patterns(block.settings.muscle)
            for j, i in enumerate(self.idx):
                if matches(muscles[i], pats):
                    ratio[j] = block.settings.slow_twitch_ratio
        self.slow = ratio
        self.body_mass = body_mass
        self.cot = bool(v.use_cost_of_transport)
        self.min_distance = float(v.min_distance)
        self.per_muscle = bool(v.use_average_per_muscle)
        self.init_com_x = inputs0.com[:, 0].copy()
        # a plain time statistic of the effort: a range penalty with range [0, 0] and abs_penalty 1 samples |e|,
        # and efforts are never negative
        self.stat = RangePenalty({"min": 0.0, "max": 0.0, "abs_penalty": 1.0, "squared_penalty": 0.0,
                                  "mode": "average"}, nsim)

    @property
    def needs_muscle_moment(self) -> bool:  # type: ignore[override]
        """Mechanical work reads the muscles' moments about the coordinates."""
        return self.kind in ("MechnicalWork", "MechanicalWork")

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
        terms = np.empty((self.nsim, self.idx.size))
        self._metabolic(x, slice(None), 0.0, terms)
        return terms

    def _metabolic(self, x: Inputs, cols: slice, basal: float, terms: np.ndarray | None = None) -> np.ndarray:
        """The summed metabolic power [W] of the muscles ``cols`` plus ``basal``; with ``terms`` (nsim, n) each
        muscle's own term is written there too (its value as it would be alone: 0 + term)."""
        if terms is None:
            terms = NO_TERMS
        key = (cols.start, cols.stop)
        static = self._static_columns.get(key)
        if static is None:  # the muscles' indices and fixed properties, contiguous, once per column range
            static = self._static_columns[key] = (self.idx[cols].astype(np.int64),) + tuple(
                np.ascontiguousarray(arr) for arr in (self.mass[:, cols], self.slow[cols], self.lopt[:, cols],
                                                      self.vmax[:, cols], self.fmax[:, cols]))
        idx, mass, slow, lopt, vmax, fmax = static
        if self.kind == "Wang2012":  # reads the muscle outputs in place
            return wang2012_power(x.excitation, x.activation, x.muscle_out, idx, mus.OUT_NORM_LENGTH,
                                  mus.OUT_FIBER_VELOCITY, mus.OUT_TENDON_FORCE, mus.OUT_ACTIVE_FORCE, mass, slow, basal,
                                  terms)
        i = self._cols if cols == slice(None) else idx
        out = x.muscle_out[:, i]
        c = lambda k: np.ascontiguousarray(out[..., k])
        u, a = np.ascontiguousarray(x.excitation[:, i]), np.ascontiguousarray(x.activation[:, i])
        if self.kind == "Uchida2016":
            return uchida2016_power(u, a, c(mus.OUT_NORM_LENGTH), c(mus.OUT_FL), c(mus.OUT_FIBER_VELOCITY),
                                    c(mus.OUT_ACTIVE_FORCE), lopt, vmax, mass, slow, basal, terms)
        if self.kind in ("Umberger2003", "Umberger2010"):
            return umberger_power(u, a, c(mus.OUT_NORM_LENGTH), c(mus.OUT_FL), c(mus.OUT_FIBER_VELOCITY),
                                  c(mus.OUT_ACTIVE_FORCE), lopt, vmax, mass, slow, basal, int(self.kind[-4:]), terms)
        return bhargava2004_power(u, a, c(mus.OUT_NORM_LENGTH), c(mus.OUT_FL), c(mus.OUT_FIBER_VELOCITY),
                                  c(mus.OUT_ACTIVE_FORCE), fmax, mass, slow, basal, terms)

    def update(self, x, running):
        self.stat.add(x.time, self.effort(x), running)
        return np.zeros(self.nsim, dtype=bool)

    def finish(self, x: Inputs, mask: np.ndarray) -> None:
        if self.final_com_x is None:
            self.final_com_x = np.zeros(self.nsim)
        self.final_com_x[mask] = x.com[mask, 0]

    def raw(self, end_time, duration):
        if self.cot:
            distance = np.maximum(self.min_distance, np.abs(self.final_com_x - self.init_com_x))
            result = self.stat.integral / (self.body_mass * distance)
        else:
            result = self.stat.result()
        return result / self.idx.size if self.per_muscle else result
