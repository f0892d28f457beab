"""Measures of gait and jumps at run time: GaitMeasure (falls and speed per step), StepMeasure (stride length,
duration and velocity per gait cycle), BalanceMeasure, HeightMeasure and JumpMeasure (high jump)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from scone_py.core.errors import SconeError
from scone_py.measures.base import Inputs, MeasureRT, MeasureSetup, RangePenalty, along, sample_penalty
from scone_py.scenario.blocks.measures import BalanceMeasure, GaitMeasure, HeightMeasure, JumpMeasure, StepMeasure


@njit(cache=True)
def gait_update(t, com, leg_load, running, height, continue_after_fall, load_threshold, termination_time,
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
    declaration = GaitMeasure

    @classmethod
    def create(cls, comp, setup: MeasureSetup) -> MeasureRT:
        return cls(comp, setup.nsim, setup.inputs0)

    def __init__(self, comp, nsim, inputs0: Inputs):
        # made on first use (None until then)
        self.final_dist = None
        super().__init__(comp, nsim)
        v = comp.settings
        self.vmin, self.vmax = float(v.min_velocity), float(v.max_velocity)
        self.termination_height = float(v.termination_height)
        self.load_threshold = float(v.load_threshold)
        self.min_step = float(v.min_step_duration)
        self.init_steps = int(v.initiation_steps)
        self.min_norm_vel = float(v.min_norm_velocity)
        self.continue_after_fall = float(v.continue_after_fall)
        self.always_penalty = bool(v.always_apply_early_termination_penalty)
        self.direction = np.array(v.direction, dtype=float)
        self.direction /= np.linalg.norm(self.direction)
        if v.base_bodies:
            raise SconeError("GaitMeasure base_bodies is not supported by scone-py's run time yet",
                             comp.child_node("base_bodies").loc)
        self.init_dist = self.prev_dist = self.gait_dist(inputs0)
        self.init_height = inputs0.com[:, 1].copy()
        self.prev_contact = None
        self.steps: list[list[tuple[float, float]]] = [[] for _ in range(nsim)]
        self.termination_time = np.full(nsim, np.inf)

    def gait_dist(self, x: Inputs) -> np.ndarray:
        d = np.stack([along(x.com, self.direction), along(x.foot_com[:, 0], self.direction),
                      along(x.foot_com[:, 1], self.direction)], axis=1)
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
        gait_update(t, x.com, x.leg_load, running, self.termination_height * self.init_height,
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
            steps = list(self.steps[s]) + [(float(end_time[s]), float(self.final_dist[s] - self.prev_dist[s]))]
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
        if self.final_dist is None:
            self.final_dist = np.zeros(self.nsim)
        self.final_dist[mask] = self.gait_dist(x)[mask]


#: the EffortMeasure types that are metabolic energy models (their muscle terms sum to a power in W)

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
    #: where the other leg's latest earlier cycle ended (SCONE's ``opposite_end_pos_``; zero where there is none)
    opposite_end_pos: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def duration(self) -> float:
        return self.end - self.begin

    def width(self) -> float:
        """Distance [m] from the other foot's touch-down to the line through this stride's two touch-downs
        (``GaitCycle::width``)."""
        d = self.end_pos - self.begin_pos
        rel = self.opposite_end_pos - self.begin_pos
        dd = float(d @ d)
        along = float(rel @ d) / dd if dd > 0.0 else 0.0
        return float(np.linalg.norm(rel - along * d))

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
    # each cycle's opposite end: the latest earlier cycle of the other leg. SCONE's loop stops before the first cycle
    # (j > 0), so that one never serves; kept as SCONE computes it
    for i in range(1, len(cycles)):
        for j in range(i - 1, 0, -1):
            if cycles[j].leg != cycles[i].leg:
                cycles[i].opposite_end_pos = cycles[j].end_pos
                break
    return cycles


class StepRT(MeasureRT):
    """StepMeasure: range penalties on stride length, width, duration and velocity, over the gait cycles after the
    first ``initiation_cycles`` (SCONE's StepMeasure.cpp), from the legs' vertical GRF and centre of pressure."""
    declaration = StepMeasure

    KEYS = ("stride_length", "stride_width", "stride_duration", "stride_velocity")

    def __init__(self, comp, nsim):
        super().__init__(comp, nsim)
        v = comp.settings
        self.penalties = {k: getattr(v, k).settings for k in self.KEYS
                          if getattr(v, k) is not None and not getattr(v, k).is_null}
        self.threshold = float(v.load_threshold)
        self.min_stance = float(v.min_stance_duration_threshold)
        self.skip = int(v.initiation_cycles)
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
                           "stride_width": [c.width() for c in cyc],
                           "stride_duration": [c.duration() for c in cyc],
                           "stride_velocity": [c.velocity() for c in cyc]}
                out.append({k: sample_penalty(vals, samples[k]) for k, vals in self.penalties.items()})
            self._cache = (len(self.t), out)
        return self._cache[1]

    def raw(self, end_time, duration):
        return np.array([sum(p.values()) for p in self.per_penalty()])


class BalanceRT(MeasureRT):
    """BalanceMeasure: terminates a simulation whose centre of mass drops below termination_height times its
    initial height; raw = the fraction of max_duration not simulated (0 when it stood to the end)."""
    declaration = BalanceMeasure

    @classmethod
    def create(cls, comp, setup: MeasureSetup) -> MeasureRT:
        return cls(comp, setup.nsim, setup.inputs0)

    def __init__(self, comp, nsim, inputs0):
        super().__init__(comp, nsim)
        self.limit = float(comp.settings.termination_height) * inputs0.com[:, 1].copy()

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
    declaration = HeightMeasure

    @classmethod
    def create(cls, comp, setup: MeasureSetup) -> MeasureRT:
        return cls(comp, setup.nsim, setup.inputs0)

    needs_com_velocity = True

    def __init__(self, comp, nsim, inputs0):
        super().__init__(comp, nsim)
        v = comp.settings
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
        terminate = pos < v.termination_height * self.first
        if x.time > v.ignore_time:
            down, up = vel <= v.downward_velocity_threshold, vel >= v.upward_velocity_threshold
            initial = self.state == 0
            if v.require_downward_movement:
                terminate |= initial & ~down & up
            self.state = np.where(initial & down, 1, np.where(initial & up & ~down, 2, self.state))
            self.state = np.where((self.state == 1) & up, 2, self.state)
            if v.terminate_on_peak:
                terminate |= (self.state == 2) & (vel < 0.0) & ~(initial & up)
        return terminate & running

    def raw(self, end_time, duration):
        v = self.v
        if v.use_average_height:
            result = 100.0 * self.avg.result()
        else:
            lo = np.maximum(self.initial_height - v.max_admitted_counter_height, self.lowest)
            hi = self.latest if v.terminate_on_peak else self.highest
            result = 100.0 * (hi - lo)
        return np.where(self.state == 0, 100.0 * (v.termination_height - 1.0) * self.initial_height, result)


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
    declaration = JumpMeasure

    @classmethod
    def create(cls, comp, setup: MeasureSetup) -> MeasureRT:
        return cls(comp, setup.nsim, setup.inputs0)

    needs_com_velocity = True
    PREPARE, TAKEOFF, FLIGHT, LANDING, RECOVER = range(5)
    G = -9.81  # SCONE's GetLandingDist

    def __init__(self, comp, nsim, inputs0):
        super().__init__(comp, nsim)
        v = comp.settings
        self.v = v
        self.long_jump = v.jump_type == 2
        # the point on the body (self.offset is the measure's result_offset)
        self.body, self.point = getattr(comp, "body_name", None), np.asarray(v.offset, dtype=float)
        a = math.radians(v.jump_angle)
        self.direction = np.array([math.sin(a), math.cos(a), 0.0])  # unit y rotated by -jump_angle about z
        self.init_com = inputs0.com.copy()
        self.prepare_com = self.init_com.copy()
        self.current = self._target(inputs0)
        self.peak = along(self.current, self.direction)
        self.state = np.zeros(nsim, dtype=np.int64)
        self.recover_start = np.zeros(nsim)
        self.recover_cop = np.full(nsim, 1000.0)
        self.time = 0.0
        self.last_com = inputs0.com.copy()
        self.last_vel = np.zeros_like(self.last_com)
        self.last_body = None  # (position, velocity) of the body's centre of mass, long jump with a body

    def _target(self, x):
        if self.body:
            return x.body_point(self.body, self.point)[0]
        return x.com.copy()

    def update(self, x, running):
        v, s = self.v, self.state
        com, vel = x.com, x.com_velocity if x.com_velocity is not None else np.zeros_like(x.com)
        grf = x.leg_load.sum(axis=1)  # total contact force [BW]: only its sign is used
        self.time = x.time
        terminate = com[:, 1] < v.termination_height * self.init_com[:, 1]
        self.current = np.where(running[:, None], self._target(x), self.current)
        self.peak = np.where(running, np.maximum(self.peak, along(self.current, self.direction)), self.peak)
        up, airborne = vel[:, 1] > 0, grf <= 0
        new = s.copy()
        start = (s == self.PREPARE) & (x.time >= v.prepare_time) & (up | airborne)
        new[start] = self.TAKEOFF
        self.prepare_com = np.where(start[:, None], com, self.prepare_com)
        takeoff = s == self.TAKEOFF
        new[takeoff & airborne] = self.FLIGHT
        sink = takeoff & ~airborne & (vel[:, 1] < 0)  # unsuccessful take-off
        new[sink] = self.RECOVER
        flight = (s == self.FLIGHT) & ((vel[:, 1] < 0) | ~airborne)
        new[flight] = self.LANDING
        if v.terminate_on_peak:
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
        terminate |= (s == self.RECOVER) & (x.time - self.recover_start >= v.recover_time)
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
        early = np.maximum(0.0, self.prepare_com[:, 1] - self.init_com[:, 1]) / v.prepare_time
        with np.errstate(divide="ignore", invalid="ignore"):
            takeoff = (self.last_com[:, 1] - self.prepare_com[:, 1]) / (t - v.prepare_time) - early
        com_land = self.landing_distance(self.last_com, self.last_vel)
        body_land = (self.landing_distance(*self.last_body) if self.last_body is not None
                     else np.full(self.nsim, 1000.0))
        bonus = 50 + 50 * (t - self.recover_start) / v.recover_time
        jumped = 10 + bonus * (np.minimum(np.minimum(com_land, body_land), self.recover_cop) - early)
        return np.select([self.state == self.PREPARE, self.state == self.TAKEOFF], [self.last_vel[:, 1], takeoff],
                         jumped)

    def raw(self, end_time, duration):
        if self.long_jump:
            result = self._long_jump(end_time)
            return -result if self.v.negate_result else result
        early = 100 * np.maximum(0.0, self.prepare_com[:, 1] - self.init_com[:, 1])
        t = np.maximum(np.asarray(end_time, dtype=float), 1e-9)
        preparing = 100 * (self.init_com[:, 1] + (self.current[:, 1] - self.init_com[:, 1]) / t)
        result = np.where(self.state == self.PREPARE, preparing, 100 * self.peak - early)
        return -result if self.v.negate_result else result
