"""The state a script's model reads (scone_py.scenario.scripts.ScriptModel.bind): one simulation of a batch.

Scripts run in Python (or Lua) per control step and per simulation; each value they ask for is read from the
plant's arrays of that simulation (no batch-wide computation per call)."""
from __future__ import annotations

import mujoco
import numpy as np

from scone_py.model import muscles as mus

#: muscle quantity -> where it is read: a column of the muscle kernel's outputs, of the muscle table, or a plant array
_MUSCLE_QUANTITIES = {
    "excitation": ("excitation", None), "activation": ("activation", None), "fiber_length": ("fiber_length", None),
    "normalized_fiber_length": ("out", mus.OUT_NORM_LENGTH), "optimal_fiber_length": ("table", mus.LOPT),
    "fiber_velocity": ("out", mus.OUT_FIBER_VELOCITY), "normalized_fiber_velocity": ("out", mus.OUT_NORM_VELOCITY),
    "tendon_length": ("out", mus.OUT_TENDON_LENGTH), "tendon_slack_length": ("table", mus.LSLACK),
    "muscle_tendon_length": ("mtu_length", None), "force": ("out", mus.OUT_TENDON_FORCE),
    "normalized_force": ("", None),
    "active_fiber_force": ("out", mus.OUT_ACTIVE_FORCE), "max_isometric_force": ("table", mus.FMAX),
    "min_input": ("amin", None), "max_input": ("", None),
}


class ScriptState:
    """Simulation ``s`` of a BatchSimulation as a script sees it; ``inputs`` (nsim, n_muscles) collects the
    actuator inputs scripts add during a control step."""

    def __init__(self, sim, s: int, inputs: np.ndarray):
        self.sim, self.s, self.inputs = sim, s, inputs
        mj = sim.plant.model.mj
        self._bodies = {mj.body(b).name: b for b in range(1, mj.nbody)}
        self._frames = None

    # -- the clock and the whole body -----------------------------------------------------------------------------
    def time(self) -> float:
        return float(self.sim.time)

    def delta_time(self) -> float:
        return float(self.sim.control_step)

    def max_duration(self) -> float:
        return float(self.sim.max_duration)

    def mass(self) -> float:
        return float(self.sim.plant.model.mass)

    def gravity(self):
        return tuple(float(g) for g in self.sim.plant.mj.opt.gravity)

    def com_position(self):
        """The model's centre of mass [m]."""
        return tuple(self.sim.subtree_com[self.s, self.sim.root_body])

    def com_velocity(self):
        """The velocity of the model's centre of mass [m/s] (BatchSimulation.com_velocity for one simulation)."""
        sim = self.sim
        mj = sim.plant.model.mj
        xipos, roots = sim.plant.xipos[self.s], mj.body_rootid
        cvel, subtree = self._state()[2][self.s], sim.subtree_com[self.s]
        mass = mj.body_mass
        v = np.zeros(3)
        for b in range(1, mj.nbody):
            v += mass[b] * (cvel[b, 3:] + np.cross(cvel[b, :3], xipos[b] - subtree[roots[b]]))
        return tuple(v / mass[1:].sum())

    # -- parts ----------------------------------------------------------------------------------------------------
    def _state(self):
        if self._frames is None:
            b = self.sim.plant.batch
            self._frames = (b.bind("xpos"), b.bind("xmat"), b.bind("cvel"))
        return self._frames

    def add_input(self, m: int, value: float) -> None:
        self.inputs[self.s, m] += value

    def input(self, m: int) -> float:
        return float(self.inputs[self.s, m])

    def muscle(self, quantity: str, m: int) -> float:
        """One muscle quantity (scone_py.scenario.scripts.ScriptMuscle) of this simulation."""
        pl, s = self.sim.plant, self.s
        source, column = _MUSCLE_QUANTITIES[quantity]
        if source == "out":
            return float(pl.muscle_out[s * pl.n_muscles + m, column])
        if source == "table":
            return float(pl.muscle_table[s, m, column])
        if quantity == "normalized_force":
            return float(pl.muscle_out[s * pl.n_muscles + m, mus.OUT_TENDON_FORCE] / pl.muscle_table[s, m, mus.FMAX])
        if quantity == "max_input":
            return float(self.sim.amax[s, 0])
        return float(getattr(pl if quantity != "min_input" else self.sim, source)[s, m])

    def dof(self, quantity: str, d: int) -> float:
        sim, s = self.sim, self.s
        if quantity == "position":
            return float(sim.plant.qpos[s, sim.qpos_adr[d]])
        if quantity == "velocity":
            return float(sim.plant.qvel[s, sim.dof_adr[d]])
        return float(sim.plant.limit_torque()[s, sim.dof_adr[d]])

    def body_mass(self, name: str) -> float:
        return float(self.sim.plant.model.mj.body_mass[self._bodies[name]])

    def body_point(self, name: str, point):
        """(position, velocity, angular velocity) of a body point (body frame; None: its centre of mass)."""
        b = self._bodies[name]
        xpos, xmat, cvel = (a[self.s] for a in self._state())
        mj = self.sim.plant.model.mj
        R = xmat[b].reshape(3, 3)
        local = mj.body_ipos[b] if point is None else np.asarray(point, dtype=float)
        p = xpos[b] + R @ local
        w = cvel[b, :3]
        v = cvel[b, 3:] + np.cross(w, p - self.sim.subtree_com[self.s, mj.body_rootid[b]])
        return tuple(p), tuple(v), tuple(w)

    def body_contact(self, name: str):
        """(force [N], centre of pressure [m]) of the contact spheres on a body, world frame; the force summed over
        its spheres in model order, the centre of pressure from their moments about the vertical axis (as
        BatchSimulation.leg_grf_cop for a leg)."""
        b = self._bodies[name]
        c = self.sim.plant.contact_out[self.s]
        force, mx, mz = np.zeros(3), 0.0, 0.0
        for k, sphere in enumerate(self.sim.plant.model.spheres):
            if sphere.body == b:
                force += c[k, 0:3]
                mx += c[k, 3] * c[k, 1]
                mz += c[k, 5] * c[k, 1]
        loaded = abs(force[1]) > 1e-9
        cop = (mx / force[1] if loaded else 0.0, 0.0, mz / force[1] if loaded else 0.0)
        return tuple(force), cop

    def body_rotation_vector(self, name: str):
        """The body's orientation as a rotation vector [rad] (axis times angle)."""
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, self._state()[1][self.s, self._bodies[name]])
        v = np.zeros(3)
        mujoco.mju_quat2Vel(v, q, 1.0)
        return tuple(v)

    def add_external(self, name: str, kind: str, vector) -> None:
        """Add a force [N] (at the body's force point: its origin, or a PerturbationController's point) or a moment
        [N m], world frame, to what scripts apply to a body; it stays until a script adds its opposite."""
        ext = self.sim.script_external
        if ext is None:
            from scone_py.scenario.scripts import ScriptError

            raise ScriptError("External forces are not enabled for this model",
                              hint="add enable_external_forces = 1 to the model block (SCONE needs it too)")
        k = 0 if kind == "force" else 3
        ext[self.s, self.sim.external_slots[name], k:k + 3] += np.asarray(vector, dtype=float)
