"""The measures' runtime base: the input frame a measure samples, SCONE's range penalties, the weighted result
(``Measure::GetWeightedResult``) and the CompositeMeasure, vectorised over a batch (the simulations first).

Each measure samples the simulation once per control step while it is active (``start_time <= t`` and ``t <
stop_time`` when a stop time is set, and not ``disabled``), from t = dt on, and computes its raw result at the end.
The weighted result is ``weight * m`` with ``m = raw + result_offset``, and for minimised measures with a threshold:
``m = 0`` below it and ``m (m - threshold) / threshold_transition`` within the transition; range penalties have
SCONE's modes (average, sum, highest, lowest) with trapezoidal time integration.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
from numba import njit

from scone_py.scenario.blocks.measures import CompositeMeasure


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
def penalty_add(t, v, mask, lo, hi, a, sq, mode, integral, prev_t, prev_p, first_t, extreme, count):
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


class RangePenalty:
    """Penalty on leaving [min, max], aggregated over time (``RangePenalty.h``, ``Statistic.h``)."""

    def __init__(self, settings, nsim: int):
        """``settings``: a range penalty block's typed settings (min, max, abs_penalty, squared_penalty, mode), or a
        dict of the same keys for a statistic of the runtime's own."""
        get = settings.__getitem__ if isinstance(settings, dict) else lambda k: getattr(settings, k)
        self.lo, self.hi = get("min"), get("max")
        self.abs, self.sq = get("abs_penalty"), get("squared_penalty")
        self.mode = get("mode")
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
        penalty_add(float(t), v, mask, *self._constants, self.integral, self.prev_t, self.prev_p, self.first_t,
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
    t, v = comp.type_name, comp.settings
    if t == "EffortMeasure":
        return str(v.measure_type)
    for kind, attr in (("DofMeasure", "dof_name"), ("MuscleMeasure", "muscle_name")):
        if t == kind and getattr(comp, attr, None):
            return getattr(comp, attr)
    if t == "BodyMeasure" and v.body:
        return str(v.body)
    return t


class SubstepInput(enum.Enum):
    """What a measure samples at every integration step."""

    GRF = "grf"  # the legs' ground reaction force x and y [BW]
    HEAD = "head"  # the velocity of a point on a body [m/s]
    JOINT_LOAD = "joint_load"  # joint reaction forces (the measure computes them from the plant)


@dataclass
class MeasureSetup:
    """What building a measure's runtime may need besides its block: the batch size, the first input frame, the
    simulations' parameter values, the model's muscles and coordinates, and the body mass [kg]. ``build`` makes the
    runtime of a (child) measure block."""

    nsim: int
    inputs0: Inputs
    params: list
    muscles: list
    dofs: list
    rotational: list
    body_mass: np.ndarray
    build: object  # (measure block) -> MeasureRT
    per_simulation: object = None  # (measure block) -> [the same block in each simulation's scenario]


class MeasureRT:
    """Base: activity window, threshold and weight. A subclass names the block type it runs (``declaration``, a
    class of ``scone_py.scenario.blocks.measures``) and builds itself from it in ``create``."""

    declaration: type | None = None
    #: the quantity it samples at every integration step (``substep``), if any: the legs' GRF, the head point's
    #: velocity or the joint loads; the simulation installs the matching plant hook
    substep_input: SubstepInput | None = None
    #: the inputs it reads beyond the default frame (the simulation computes them only when a measure needs them)
    needs_com_velocity: bool = False
    needs_muscle_moment: bool = False
    needs_limit_torque: bool = False
    #: its penalties are sampled by the tree's PenaltyBank (scone_py.measures.bank), not by its own update
    banked: bool = False

    @classmethod
    def create(cls, comp, setup: MeasureSetup) -> MeasureRT:
        """The runtime of measure block ``comp`` (the default: one that needs only the block and the batch size)."""
        return cls(comp, setup.nsim)

    def __init__(self, comp, nsim: int):
        v = comp.settings
        self.comp = comp
        self.name = v.name or default_name(comp)
        self.start, self.stop = float(v.start_time), float(v.stop_time)
        self.weight = float(v.weight)
        self.threshold = v.threshold
        self.transition = float(v.threshold_transition or 0.0)
        self.offset = float(v.result_offset or 0.0)
        self.minimize = bool(v.minimize)
        if v.soft_threshold is not None:
            self.offset, self.threshold = -float(v.soft_threshold), 0.0
        self.disabled = bool(v.disabled)
        self.scale_by_duration = bool(v.scale_weight_by_relative_duration)
        self.nsim = nsim
        self.children: list[MeasureRT] = []

    def active(self, t: float) -> bool:
        """Whether the measure samples at time t [s]: inside [start_time, stop_time) and not disabled."""
        return not self.disabled and t >= self.start and (self.stop == 0.0 or t < self.stop)

    def update(self, x: Inputs, running: np.ndarray) -> np.ndarray:
        """Sample; returns a (nsim,) mask of simulations this measure asks to terminate."""
        return np.zeros(self.nsim, dtype=bool)

    def finish(self, x: Inputs, mask: np.ndarray) -> None:
        """The simulations in ``mask`` ended (terminated, or at the end): take the last sample if the measure needs
        one. Nothing by default."""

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
    declaration = CompositeMeasure

    @classmethod
    def create(cls, comp, setup: MeasureSetup) -> MeasureRT:
        rt = cls(comp, setup.nsim)
        rt.children = [setup.build(c) for c in comp.children]  # type: ignore[operator]
        return rt

    def update(self, x, running):
        term = np.zeros(self.nsim, dtype=bool)
        for c in self.children:
            if not c.banked and c.active(x.time):
                term |= c.update(x, running)
        return term

    def raw(self, end_time, duration):
        """The sum of the children's weighted results; with ``use_first_non_zero_result`` per simulation the first
        child's that is not zero."""
        total = np.zeros(self.nsim)
        first = bool(self.comp.settings.use_first_non_zero_result)
        for c in self.children:
            w = c.weighted(end_time, duration)
            if first:
                total = np.where(total == 0.0, w, total)
            else:
                total += w
        return total


def sample_penalty(values, samples: list[float]) -> float:
    """A range penalty over samples without time (RangePenalty::AddSample(value)): mean (mode average), sum,
    highest or lowest of the samples' penalties; 0 without samples."""
    if not samples:
        return 0.0
    rp = RangePenalty(values, 1)
    p = rp.penalty(np.array(samples))
    mode = rp.mode
    return float({"average": p.mean, "sum": p.sum, "highest": p.max, "lowest": p.min}[mode]())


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


def along(p: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Positions (nsim, 3) projected on a direction, as explicit products (a matmul may sum in another order)."""
    return p[:, 0] * direction[0] + p[:, 1] * direction[1] + p[:, 2] * direction[2]


def walk(m: MeasureRT):
    yield m
    for c in m.children:
        yield from walk(c)
