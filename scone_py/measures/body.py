"""Measures of bodies, coordinates, muscles and loads at run time: DofMeasure (position, velocity, acceleration,
limit moment), ReactionForceMeasure, MuscleMeasure, BodyMeasure (position, velocity, acceleration, angular
velocity), JointLoadMeasure, and scone-py's GrfRateMeasure and HeadAccelerationMeasure (computed at every
integration step)."""
from __future__ import annotations

import math

import numpy as np

from scone_py.core.errors import SconeError
from scone_py.measures.base import MeasureRT, MeasureSetup, RangePenalty, SubstepInput, along, penalty_total, row_sum
from scone_py.model import muscles as mus
from scone_py.plant.probes import add_variation
from scone_py.scenario.blocks.measures import (
    BodyMeasure,
    DofMeasure,
    GrfRateMeasure,
    HeadAccelerationMeasure,
    JointLoadMeasure,
    MuscleMeasure,
    ReactionForceMeasure,
)


class DofRT(MeasureRT):
    declaration = DofMeasure

    @classmethod
    def create(cls, comp, setup: MeasureSetup) -> MeasureRT:
        return cls(comp, setup.nsim, setup.dofs, setup.rotational)

    def __init__(self, comp, nsim, dofs: list[str], rotational: list[bool]):
        super().__init__(comp, nsim)
        v = comp.settings
        self.d = dofs.index(comp.dof_name)
        deg = v.in_degrees if v.in_degrees is not None else rotational[self.d]
        self.scale = 180.0 / math.pi if deg else 1.0
        self.penalties = []
        for key, attr in (("position", "dof_pos"), ("velocity", "dof_vel"), ("acceleration", "dof_acc"),
                          ("force", "limit_torque")):
            block = getattr(v, key)
            if block is not None and not block.is_null:
                scale = 1.0 if key == "force" else self.scale
                self.penalties.append((attr, scale, RangePenalty(block.settings, nsim)))
        if v.actuator_torque is not None and not v.actuator_torque.is_null:
            raise SconeError("DofMeasure actuator_torque is not runnable in scone-py yet", comp.node.key_loc)

    def update(self, x, running):
        for attr, scale, rp in self.penalties:
            rp.add(x.time, getattr(x, attr)[:, self.d] * scale, running)
        return np.zeros(self.nsim, dtype=bool)

    def raw(self, end_time, duration):
        return penalty_total(self.nsim, (p[-1] for p in self.penalties))

    @property
    def needs_limit_torque(self) -> bool:  # type: ignore[override]
        """A limit_torque (force) penalty reads the coordinate limit moments."""
        return any(p[0] == "limit_torque" for p in self.penalties)


class ReactionForceRT(MeasureRT):
    declaration = ReactionForceMeasure

    def __init__(self, comp, nsim):
        super().__init__(comp, nsim)
        self.rp = RangePenalty(comp.settings, nsim)
        self.per_leg = bool(comp.settings.use_force_per_leg)

    def update(self, x, running):
        v = x.leg_load.max(axis=1) if self.per_leg else x.leg_load.sum(axis=1)
        self.rp.add(x.time, v, running)
        return np.zeros(self.nsim, dtype=bool)

    def raw(self, end_time, duration):
        return self.rp.result()


class MuscleRT(MeasureRT):
    """MuscleMeasure: range penalties on one muscle's input (excitation), activation, normalised fibre length,
    normalised fibre velocity and normalised force; raw = their sum."""
    declaration = MuscleMeasure

    @classmethod
    def create(cls, comp, setup: MeasureSetup) -> MeasureRT:
        return cls(comp, setup.nsim, setup.muscles, setup.params)

    def __init__(self, comp, nsim, muscles: list[str], params: np.ndarray):
        super().__init__(comp, nsim)
        v = comp.settings
        self.m = muscles.index(comp.muscle_name)
        self.fmax = params[:, self.m, mus.FMAX].copy()  # per simulation
        keys = ("input", "activation", "length", "velocity", "force")
        self.penalties = [(k, RangePenalty(getattr(v, k).settings, nsim)) for k in keys
                          if getattr(v, k) is not None and not getattr(v, k).is_null]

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
    declaration = BodyMeasure

    def __init__(self, comp, nsim):
        super().__init__(comp, nsim)
        v = comp.settings
        self.body = comp.body_name
        self.local = bool(v.use_local_direction)
        from scipy.spatial.transform import Rotation

        target = v.target_orientation
        self.target = None if target is None else Rotation.from_euler("xyz", target, degrees=True).as_matrix()
        self.point = np.array(v.offset, dtype=float)  # (self.offset is the measure's result_offset)
        self.target_position = np.array(v.target_position, dtype=float)
        self.direction = np.array(v.direction, dtype=float)
        mag = v.magnitude
        self.magnitude = bool(mag) if mag is not None else not self.direction.any()
        self.scale = np.array(v.scale, dtype=float)
        self.relative = bool(v.relative_to_model_com)
        keys = ("position", "orientation", "velocity", "angular_velocity", "acceleration", "angular_acceleration")
        self.penalties = [(k, RangePenalty(getattr(v, k).settings, nsim)) for k in keys
                          if getattr(v, k) is not None and not getattr(v, k).is_null]
        self.prev = None  # (time, velocity, angular velocity) of the last sample, for the accelerations
        self.prev_com = None

    def scalar(self, vec: np.ndarray, rotation: np.ndarray | None = None) -> np.ndarray:
        if self.magnitude:
            w = vec * self.scale
            return np.sqrt(w[:, 0] * w[:, 0] + w[:, 1] * w[:, 1] + w[:, 2] * w[:, 2])
        if self.local and rotation is not None:
            d = np.einsum("sij,j->si", rotation, self.direction)
            return vec[:, 0] * d[:, 0] + vec[:, 1] * d[:, 1] + vec[:, 2] * d[:, 2]
        return along(vec, self.direction)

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


class VariationRT(MeasureRT):
    """Base of the integration-rate measures: sums |change| of a (nsim, k) quantity over every integration step
    while a simulation runs (``substep``), divided at the end by the forward distance of the centre of mass."""

    def __init__(self, comp, nsim, inputs0):
        super().__init__(comp, nsim)
        self.total = np.zeros(nsim)
        self.prev = None
        self._started = False  # whether the probe path has seen the first integration step
        self.min_distance = float(comp.settings.min_distance)
        self.start_x = inputs0.com[:, 0].copy()
        self.last_x = inputs0.com[:, 0].copy()
        self.t_now = 0.0

    def substep(self, t: float, value: np.ndarray, active: np.ndarray) -> None:
        """Called by the simulation after every integration step with the quantity at that step (the Python
        reference of add_probe_samples)."""
        if self.active(t) and self.prev is not None:
            self.total += np.where(active, row_sum(np.abs(value - self.prev)), 0.0)
        self.prev = value.copy()

    def add_probe_samples(self, samples: np.ndarray, column: int, width: int, lag: int, nstep: int, t0: float,
                          dt: float, stepped: np.ndarray) -> None:
        """The integration steps 1 .. nstep of a control step that began at t0 [s], from the plant's probe table
        (scone_py.plant.probes.add_variation): the same sums as ``substep`` called after each of them."""
        if self.prev is None:
            self.prev = np.zeros((self.nsim, width))
        self._started = add_variation(samples, column, width, lag, nstep, float(t0), float(dt), float(self.start),
                                      float(self.stop), bool(self.disabled), stepped, self._started, self.total,
                                      self.prev)

    def update(self, x, running):
        self.last_x = np.where(running, x.com[:, 0], self.last_x)
        return np.zeros(self.nsim, dtype=bool)

    def raw(self, end_time, duration):
        return self.total / np.maximum(self.last_x - self.start_x, self.min_distance)


class GrfRateRT(VariationRT):
    """GrfRateMeasure: sum over integration steps of |change| of each leg's GRF x and y [BW], per metre."""
    declaration = GrfRateMeasure

    @classmethod
    def create(cls, comp, setup: MeasureSetup) -> MeasureRT:
        return cls(comp, setup.nsim, setup.inputs0)

    substep_input = SubstepInput.GRF


class HeadAccelerationRT(VariationRT):
    """HeadAccelerationMeasure: sum over integration steps of |change| of the head point's velocity x and y
    [m/s], per metre (the time integral of |acceleration| in both sagittal directions)."""
    declaration = HeadAccelerationMeasure

    @classmethod
    def create(cls, comp, setup: MeasureSetup) -> MeasureRT:
        return cls(comp, setup.nsim, setup.inputs0)

    substep_input = SubstepInput.HEAD

    def __init__(self, comp, nsim, inputs0):
        super().__init__(comp, nsim, inputs0)
        self.body = comp.body_name
        self.point = np.array(comp.settings.offset, dtype=float)  # (self.offset is the result_offset)


class JointLoadRT(MeasureRT):
    """JointLoadMeasure: a range penalty on the joint's load, |reaction force| / body weight (SCONE's
    Joint::GetLoad; ``method`` is read but, as in SCONE, not used).

    The reaction force is the force the parent body applies to the child body through the joint, muscles not
    included (they act on the bodies at their path points, as in Hyfydy): Newton's law for the subtree below the
    joint, F = m a_com - m g - (external forces on the subtree: contact, point-to-point devices) - (the forces of the
    muscles whose path crosses the joint, along the crossing path segment). a_com comes from the subtree's centre of
    mass velocity over the control step's last integration step, with the forces and muscle geometry of that step
    (``substep``, called by the simulation after every integration step)."""
    declaration = JointLoadMeasure

    substep_input = SubstepInput.JOINT_LOAD

    def __init__(self, comp, nsim):
        super().__init__(comp, nsim)
        self.rp = RangePenalty(comp.settings, nsim)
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
