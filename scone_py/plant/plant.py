"""The batched plant: a population of simulations of one model, stepped in lockstep on MuJoCo.

Each integration step, one compiled kernel computes for each simulation the muscle paths (MTU lengths from the via
points, ``path_lengths``), the muscle forces (elastic-tendon equilibrium, ``scone_py.model.muscles``), the
Hunt-Crossley foot contact (``contact``) and the coordinate limit forces (``limits``) from the position- and
velocity-stage quantities of the state being stepped, writes them into ``qfrc_applied`` (the muscles' generalised
force, ``path_generalized_force``, and the limits) and ``xfrc_applied`` (contact), and advances the muscle states.
The model stepped (``Plant.mj``) then lacks the muscles' MuJoCo tendons and actuators; where the kernel cannot compute
a model's paths (``mjcf.muscle_paths``), MuJoCo does, and the tendon forces go to the actuators' ``ctrl``.
It runs as MuJoCo's control callback inside ``mj_step`` (``scone_py.plant.callback``), on the batch's threads, so
that ``mujoco.batch`` steps a whole control step in one call; or, with ``Plant(callback=False)``, from Python
before each one-step ``Batch.step`` (the same numbers). Each call ends with the velocity stage (``mjSTAGE_VEL``) at
the new state, which a persistent batch carries into the next step at no extra cost.
"""
from __future__ import annotations

import mujoco
import mujoco.batch
import numpy as np

from scone_py.devices import laws as dev
from scone_py.model import contact as hc
from scone_py.model import limits as lim
from scone_py.model import muscles as mus
from scone_py.model.mjcf import POINT_COLUMNS, PlantModel, contact_sensor_force, joint_couplings, onto_coordinates
from scone_py.plant import callback as cb
from scone_py.plant import probes
from scone_py.plant.kernels import (
    add_by_column,
    flag_diverged,
    outputs_at_state,
    path_lengths,
    path_moments,
    plant_forces,
    sphere_index,
    sphere_table,
    step_mask,
)

#: OpenSim's activation and deactivation time constants [s] (Millard2012EquilibriumMuscle defaults)
OPENSIM_TAU = (0.01, 0.04)
#: Hyfydy's activation and deactivation rates [1/s]
HYFYDY_RATES = (100.0, 25.0)
#: default of Plant(callback=...): forces computed in MuJoCo's control callback (True) or by the kernel called from
#: Python before each integration step (False); both give the same numbers, the callback is faster
USE_CALLBACK = True


class Plant:
    """``nsim`` simulations of a :class:`PlantModel` on ``nthread`` threads (0: all cores).

    Muscle states are ``activation`` and ``fiber_length`` (nsim, n_muscles); ``excitation`` (same shape) is the
    input, held over each step. ``dt`` is the integration step [s] (default: the model's timestep).
    ``opensim_activation``: OpenSim's first-order activation dynamics (OpenSim 3.3's form with
    ``opensim3_activation``), else Hyfydy's (with ``hyfydy_rates``, its activation and deactivation rates [1/s]).
    """

    def __init__(self, model: PlantModel, nsim: int = 1, nthread: int = 1, dt: float | None = None,
                 opensim_activation: bool = True, devices=None, muscle_params: np.ndarray | None = None,
                 callback: bool | None = None, opensim3_activation: bool = False,
                 hyfydy_rates: tuple[float, float] | None = None):
        # made on first use (None until then)
        self._limit_dofs = None
        self._sphere_of_force = None
        self._tendon_nz = None
        self.model = model
        if dt is not None:
            model.mj.opt.timestep = dt
        #: the MjModel stepped: model.mj, or without the muscles' tendons and actuators where the kernel computes the
        #: muscle paths (model.paths); bodies, joints, sites and sensors have the same ids in both
        self.mj = mj = model.stepping_model()
        self.dt = float(mj.opt.timestep)
        self.nsim = nsim
        self.batch = mujoco.batch.Batch(mj, nsim, nthread, persistent=True)
        b = self.batch
        self.qpos, self.qvel, self.ctrl = b.bind("qpos"), b.bind("qvel"), b.bind("ctrl")
        self.xfrc_applied, self.qfrc_applied = b.bind("xfrc_applied"), b.bind("qfrc_applied")
        self.actuator_length, self.site_xpos = b.bind("actuator_length"), b.bind("site_xpos")
        self.sensordata, self.xipos, self.time = b.bind("sensordata"), b.bind("xipos"), b.bind("time")
        nm = len(model.muscles)
        self.n_muscles = nm
        paths = model.paths if mj is not model.mj else None
        #: muscle paths computed by the kernel (mjcf.MusclePaths), or None: MuJoCo's tendons
        self.paths = paths
        #: the joint equality constraints that make joints follow others (mjcf.joint_couplings), found once;
        #: ``coupled``: whether there are any (muscle_moment moves their share onto the coordinates)
        self.couplings = joint_couplings(mj)
        self.coupled = bool(self.couplings)
        self._path_pts = paths.points if paths else np.zeros((0, len(POINT_COLUMNS)), dtype=np.int64)
        self._path_start = paths.start if paths else np.zeros(0, dtype=np.int64)
        self._path_jnt = paths.joints if paths else np.zeros((0, 2), dtype=np.int64)
        self._path_moves = paths.moves if paths else np.zeros((0, 0), dtype=np.int64)
        #: the conditional and moving points' ranges and splines (mjcf.MusclePaths.functions)
        self._path_fn = paths.functions if paths else np.zeros((0, 5))
        #: MTU length per muscle [m] at the last computed step (nsim, n_muscles)
        self.mtu_length = np.zeros((nsim, nm))
        #: the muscles' generalised force per dof [N m or N] at the last computed step, where the kernel computes
        #: the paths (nsim, nv; added to qfrc_applied)
        self.muscle_qfrc = np.zeros((nsim, mj.nv))
        self.excitation = np.zeros((nsim, nm))
        self.activation = np.full((nsim, nm), 0.05)
        self.fiber_length = np.zeros((nsim, nm))
        self.muscle_out = np.zeros((nsim * nm, mus.N_OUT))
        self.contact_out = np.zeros((nsim, len(model.spheres), hc.N_OUT))
        self.opensim_activation = opensim_activation
        #: the activation dynamics' constants: OpenSim's time constants (a third entry 1: OpenSim 3.3's form,
        #: muscles.activation_step) or Hyfydy's rates
        self.tau = np.array(OPENSIM_TAU + ((1.0,) if opensim3_activation else ()) if opensim_activation
                            else hyfydy_rates or HYFYDY_RATES)
        #: the model's muscle table (n_muscles, 8), and each simulation's (nsim, n_muscles, 8): they differ where a
        #: scenario optimises muscle Properties (``muscle_params``: (nsim, n_muscles, 6) per simulation)
        self.muscle_params = mus.derived_table(model.muscle_params)
        per_sim = np.broadcast_to(model.muscle_params, (nsim, nm, model.muscle_params.shape[1])) \
            if muscle_params is None else np.asarray(muscle_params, dtype=float)
        if per_sim.shape[:2] != (nsim, nm):
            raise ValueError("muscle_params needs one table per simulation")
        # row s * nm + m (the column count given: a model without muscles has an empty table)
        self.sim_muscle_params = mus.derived_table(per_sim.reshape(nsim * nm, per_sim.shape[-1]))
        self.family = mus.CURVE_FAMILIES[model.muscle_curves]
        self.curve_tables = model.curve_tables()
        sp = model.spheres
        self._sph_idx = sphere_index(model)
        self._sph_prm = sphere_table(model, self.dt)
        #: sensordata offsets of MuJoCo's contact sensors, one per sphere, when MuJoCo computes the foot contact (the
        #: kernel then computes none; contact_out is read from the sensors, see read_mujoco_contact)
        self.mujoco_contact = model.contact_model == "mujoco"
        if self.mujoco_contact:
            self._contact_sensors = [s.contact_sensor for s in sp]
            self._sph_idx, self._sph_prm = np.zeros((0, 4), dtype=np.int64), np.zeros((0, 13))
        lf = model.limit_forces
        self._lim_idx = np.array([[x.qpos, x.dof, int(x.rotational), x.law] for x in lf],
                                 dtype=np.int64).reshape(-1, 4)
        self._lim_prm = np.array([x.params for x in lf]).reshape(-1, len(lim.PARAM_COLUMNS))
        #: torque of each limit force at the last computed step (nsim, n_limits)
        self.limit_out = np.zeros((nsim, len(lf)))
        from scone_py.devices.compile import motor_table

        #: the orthoses and the model's joint motors (scone_py.devices.compile.DeviceTable) and their outputs
        #: (nsim, n_devices, laws.N_OUT): moment [N m], power [W], cumulative work [J], force [N] (then the work
        #: integrator's state)
        self.devices = devices if devices is not None else motor_table(model, nsim)
        if self.devices.params.shape[0] != nsim:
            raise ValueError("device parameters need one row per simulation")
        self.device_out = np.zeros((nsim, len(self.devices), dev.N_OUT))
        self.device_out[:, :, dev.LAST_X] = np.nan
        self._device_params = np.ascontiguousarray(self.devices.params, dtype=float)
        self._motor_rows = self.devices.motor_rows()
        self.xanchor, self.xaxis = b.bind("xanchor"), b.bind("xaxis")
        self._ctrl_muscles = np.zeros((nsim, nm))
        #: simulations that became unstable (see step); they are no longer stepped
        self.diverged = np.zeros(nsim, dtype=bool)
        self._everyone = np.ones(nsim, dtype=bool)
        self._expected = np.zeros(nsim)
        #: simulations the force kernel computes (1) or skips (0); set by step()
        self.active = np.ones(nsim, dtype=np.uint8)
        self._force_args = None
        self._last_stepped = None  # the simulations the last step advanced (update_sensors(stepped_only=True))
        self.family_is_millard = self.family == mus.MILLARD
        #: forces computed inside MuJoCo's step by the compiled control callback (scone_py.plant.callback), on the
        #: batch's threads, rather than by the kernel called from Python before each integration step; the two give
        #: the same numbers
        self.callback = bool(USE_CALLBACK if callback is None else callback) and cb.fits(mj)
        self._tmp_rows = np.zeros((nsim, hc.N_OUT))
        #: the probes (scone_py.plant.probes): quantities sampled at every integration step into probe_out
        #: (nsim, samples, columns); probe_count[s] is the number of samples taken since the step began
        for name, array in probes.empty_tables(nsim).items():
            setattr(self, name, array)
        #: external forces (perturbations; see set_external_forces): the bodies, their application points (body
        #: frame) [m], and per simulation the force [N] and moment [N m] on each, world frame (nsim, n, 6)
        self.ext_body = np.zeros(0, dtype=np.int64)
        self.ext_point = np.zeros((0, 3))
        self.external_force = np.zeros((nsim, 0, 6))
        self._frames = (b.bind("xpos"), b.bind("xmat"))
        self._probe_state = None
        if self.callback:
            self._context = cb.context(self)
            ud = b.bind("userdata")
            ud[:, 0] = cb.MARKER
            ud[:, 1] = np.array([self._context.ctypes.data], dtype=np.int64).view(np.float64)[0]
            ud[:, 2] = np.arange(nsim)
        #: callables hook(substep, stepped_mask) run after every integration step (measures that integrate at the
        #: integration rate); empty by default
        self.substep_hooks: list = []

    #: attributes the control callback holds the addresses of: assign into them (``plant.excitation[:] = u``), never
    #: replace them
    _CALLBACK_ATTRIBUTES = frozenset({"excitation", "activation", "fiber_length", "sim_muscle_params", "muscle_out",
                                      "tau", "curve_tables", "_sph_idx", "_sph_prm", "_lim_idx", "_lim_prm",
                                      "contact_out", "limit_out", "_tmp_rows", "active", "_device_params",
                                      "device_out", "mtu_length", "muscle_qfrc", "_path_pts", "_path_start",
                                      "_path_jnt", "_path_moves", "_path_fn", "external_force"})

    def __setattr__(self, name, value):
        if name in Plant._CALLBACK_ATTRIBUTES and "_context" in self.__dict__:
            raise AttributeError(f"Plant.{name} is read by the control callback: assign into it ({name}[...] = ...)")
        super().__setattr__(name, value)

    def callback_arrays(self) -> dict[str, np.ndarray]:
        """The arrays the control callback reads and writes (scone_py.plant.callback.ARRAYS)."""
        tabs, hdrs, cidx = self.curve_tables
        return dict(excitation=self.excitation, activation=self.activation, fiber_length=self.fiber_length,
                    muscle_params=self.sim_muscle_params, muscle_out=self.muscle_out, tau=self.tau, tabs=tabs,
                    hdrs=hdrs, cidx=cidx, sph_idx=self._sph_idx, sph_prm=self._sph_prm, lim_idx=self._lim_idx,
                    lim_prm=self._lim_prm, contact_out=self.contact_out, limit_out=self.limit_out,
                    tmp=self._tmp_rows, active=self.active, dev_idx=self.devices.index,
                    dev_prm=self._device_params, dev_out=self.device_out, mtu_length=self.mtu_length,
                    path_pts=self._path_pts, path_start=self._path_start, path_jnt=self._path_jnt,
                    path_moves=self._path_moves, path_fn=self._path_fn, mqfrc=self.muscle_qfrc,
                    probe_spec=self.probe_spec, probe_prm=self.probe_prm, probe_idx=self.probe_idx,
                    probe_out=self.probe_out, probe_count=self.probe_count, ext_body=self.ext_body,
                    ext_point=self.ext_point, ext_force=self.external_force)

    def set_external_forces(self, bodies, points) -> None:
        """Let external forces act on ``bodies`` (MuJoCo body ids), each at its body-frame point ``points[i]`` [m]:
        from then on ``external_force[s, i]`` (force [N], then moment [N m], world frame; zero until assigned into)
        acts on body i of simulation s at every integration step."""
        self.ext_body = np.ascontiguousarray(bodies, dtype=np.int64).reshape(-1)
        self.ext_point = np.ascontiguousarray(points, dtype=float).reshape(-1, 3)
        self.__dict__["external_force"] = np.zeros((self.nsim, self.ext_body.size, 6))
        self._force_args = None
        if self.callback:  # the callback reads the new arrays' addresses (the context array stays where it is)
            self._context[:] = cb.context(self)

    def set_probes(self, spec: np.ndarray, prm: np.ndarray, index: np.ndarray, samples: int) -> None:
        """Sample the probes ``spec``, ``prm``, ``index`` (scone_py.plant.probes) at every integration step, up to
        ``samples`` per step() call (one more than its integration steps holds the state after the last one; see
        sample_probes)."""
        spec = np.ascontiguousarray(spec, dtype=np.int64).reshape(-1, len(probes.SPEC_COLUMNS))
        width = int((spec[:, 3] + 2).max()) if spec.shape[0] else 0
        self.probe_spec, self.probe_prm = spec, np.ascontiguousarray(prm, dtype=float).reshape(-1, 4)
        self.probe_idx = np.ascontiguousarray(index, dtype=np.int64).reshape(-1)
        self.probe_out = np.zeros((self.nsim, int(samples), width))
        self.probe_count[:] = 0
        if self.callback:  # the callback reads the new arrays' addresses (the context array stays where it is)
            self._context[:] = cb.context(self)

    def sample_probes(self, mask: np.ndarray | None = None) -> None:
        """One more sample of every probe at the present state of the simulations in ``mask`` (default: those the
        last step advanced): the state after a step's last integration step, which the callback does not see."""
        if self._probe_state is None:
            b = self.batch
            self._probe_state = (b.bind("xpos"), b.bind("xmat"), b.bind("cvel"), b.bind("subtree_com"))
        if mask is None:
            mask = self._last_stepped if self._last_stepped is not None else self._everyone
        probes.sample_probes(self.probe_spec, self.probe_prm, self.probe_idx, self.contact_out, *self._probe_state,
                             np.asarray(mask, dtype=np.bool_), self.probe_count, self.probe_out)

    # -- state ----------------------------------------------------------------------------------------------------
    def set_state(self, qpos: np.ndarray | None = None, qvel: np.ndarray | None = None,
                  activation: np.ndarray | None = None, equilibrate: bool = True) -> None:
        """Set positions, velocities and activations, recompute the velocity stage, and (by default) put every
        muscle in static equilibrium (zero fibre velocity)."""
        if qpos is not None:
            self.qpos[:] = qpos
        if qvel is not None:
            self.qvel[:] = qvel
        if activation is not None:
            self.activation[:] = activation
        self.contact_out[..., hc.OUT_VALID] = 0.0  # the implicit friction starts without a last step
        if self.mujoco_contact:  # the contact sensors are computed with the accelerations
            self.batch.forward(stage=mujoco.mjtStage.mjSTAGE_ACC)
        self.batch.forward(stage=mujoco.mjtStage.mjSTAGE_VEL)
        if equilibrate:
            self.equilibrate()
        if self.mujoco_contact:
            self.read_mujoco_contact()

    def update_mtu_length(self) -> None:
        """mtu_length at the current position stage."""
        if self.paths is not None:
            for s in range(self.nsim):
                path_lengths(s, self.site_xpos, self._path_pts, self._path_start, self._path_fn, self.qpos,
                             *self._frames, self.mtu_length)
        else:
            self.mtu_length[:] = self.actuator_length[:, :self.n_muscles]

    def equilibrate(self) -> None:
        self.update_mtu_length()
        L = self.mtu_length.copy().reshape(-1)
        lm = np.empty_like(L)
        mus.equilibrate_family(L, np.ascontiguousarray(self.activation).reshape(-1), self.sim_muscle_params, lm,
                               self.family, self.curve_tables)
        self.fiber_length[:] = lm.reshape(self.nsim, self.n_muscles)

    # -- stepping -------------------------------------------------------------------------------------------------
    def compute_forces(self) -> None:
        """Muscle, contact and limit forces at the current state of the simulations flagged in ``self.active``;
        advances their muscle states by one step."""
        head, tail, ctrl = self.force_arguments()
        if self.paths is None:  # MuJoCo's actuator lengths (the kernel computes its own paths)
            self.update_mtu_length()
        plant_forces(*head, self.dt, *tail)
        if ctrl is not self.ctrl and self.paths is None:
            self.ctrl[:, :self.n_muscles] = ctrl

    def force_arguments(self) -> tuple[tuple, tuple, np.ndarray]:
        """The force kernel's arguments before and after the step length (``plant_forces(*head, dt, *tail)``), and
        the array the kernel writes the muscles' tendon forces into for MuJoCo's actuators (ctrl, or a separate
        array that compute_forces copies into ctrl). Made once; the same objects while the plant's arrays are."""
        if self._force_args is None:
            nm = self.n_muscles
            ctrl = self.ctrl if self.ctrl.shape[1] == nm else self._ctrl_muscles
            head = (self.mtu_length, self.excitation, self.activation, self.fiber_length, self.sim_muscle_params)
            tail = (self.opensim_activation, self.tau, self.muscle_out, self.family == mus.MILLARD,
                    *self.curve_tables, self.site_xpos, self.sensordata, self.xipos, self._sph_idx, self._sph_prm,
                    self.qpos, self.qvel, self._lim_idx, self._lim_prm, ctrl, self.xfrc_applied, self.qfrc_applied,
                    self.contact_out, self.limit_out, self._tmp_rows[0], self.active, self.devices.index,
                    self._device_params, self.xanchor, self.xaxis, self.device_out, self._path_pts,
                    self._path_start, self._path_jnt, self._path_moves, self._path_fn, self.muscle_qfrc, self.ext_body,
                    self.ext_point, self.external_force, self._frames[0], self._frames[1])
            self._force_args = (head, tail, ctrl)
        return self._force_args

    def actuator_copies(self) -> tuple[bool, np.ndarray, bool, np.ndarray, np.ndarray]:
        """Where MuJoCo's tendons carry the muscles (no kernel paths): whether the force kernel's MTU lengths are
        MuJoCo's actuator lengths, those lengths, whether its tendon forces go to ctrl through a separate array,
        ctrl and that array (outputs_at_state's arguments after the mask)."""
        _, _, ctrl = self.force_arguments()
        mujoco_paths = self.paths is None
        return mujoco_paths, self.actuator_length, mujoco_paths and ctrl is not self.ctrl, self.ctrl, ctrl

    def update_sensors(self, stepped_only: bool = False) -> None:
        """Muscle, contact and limit outputs at the current state, without advancing anything (a zero-length step
        of the force kernel). With ``stepped_only``, only for the simulations the last ``step`` advanced: the
        others' states, and so their outputs, have not changed since they were last computed."""
        mask = self._last_stepped if stepped_only and self._last_stepped is not None else self._everyone
        head, tail, _ = self.force_arguments()
        outputs_at_state(mask, self.active, *self.actuator_copies(), head, tail)
        if self.mujoco_contact:
            self.read_mujoco_contact()

    def read_mujoco_contact(self) -> None:
        """contact_out from MuJoCo's contact sensors (contact_model mujoco): per sphere the ground's force on it
        [N] (minus the sensor's net force, which is the sphere's force on the ground), the contact point [m] and
        whether it touches. MuJoCo computes them with the accelerations, so after a step they belong to the state
        at the start of its last integration step (0.5 ms earlier)."""
        for i, a in enumerate(self._contact_sensors):
            force, point, touching = contact_sensor_force(self.sensordata, a)
            self.contact_out[:, i, 0:3] = force
            self.contact_out[:, i, 3:6] = point
            self.contact_out[:, i, 6] = touching

    @property
    def n_motors(self) -> int:
        """Coordinates driven by the model's joint motors (their actuators follow the muscles')."""
        return len(self._motor_rows)

    def set_motor_input(self, torque: np.ndarray) -> None:
        """The joint motors' torque inputs (nsim, n_motors) [N m], held until set again."""
        self._device_params[:, self._motor_rows, dev.MOTOR_INPUT] = torque

    def step(self, nstep: int = 1, active: np.ndarray | None = None) -> None:
        """Advance the simulations by nstep integration steps with the current excitations: all of them, or those
        where the boolean mask ``active`` is set (the others keep their state).

        A simulation that MuJoCo finds unstable (a non-finite or huge acceleration or velocity makes it reset that
        simulation to its initial state and carry on) is flagged in ``diverged`` and is not stepped again; so is one
        whose muscle states stop being finite.
        """
        mask = np.empty(self.nsim, dtype=bool)
        n = step_mask(self._everyone if active is None else np.asarray(active, dtype=bool), self.diverged, mask)
        if n == 0:
            return
        ids = None if n == self.nsim else np.flatnonzero(mask)
        if ids is not None:
            self.active[:] = mask
        expected = np.add(self.time, nstep * self.dt, out=self._expected)
        probing = self.probe_spec.shape[0] > 0
        if probing:
            self.probe_count[:] = 0
        if self.callback:
            with cb.installed():
                if self.substep_hooks:
                    for k in range(nstep):
                        self.batch.step(ids=ids, nstep=1, stage=mujoco.mjtStage.mjSTAGE_VEL)
                        for hook in self.substep_hooks:
                            hook(k + 1, mask)
                else:
                    self.batch.step(ids=ids, nstep=nstep, stage=mujoco.mjtStage.mjSTAGE_VEL)
        else:
            for k in range(nstep):
                self.compute_forces()
                if probing:  # where the callback samples them: after the contact, before the integration
                    self.sample_probes(mask)
                self.batch.step(ids=ids, nstep=1, stage=mujoco.mjtStage.mjSTAGE_VEL)
                for hook in self.substep_hooks:
                    hook(k + 1, mask)
        self._last_stepped = mask
        flag_diverged(self.diverged, mask, self.time, expected, 0.5 * self.dt, self.activation, self.fiber_length,
                       self.qvel)
        if ids is not None:
            self.active[:] = 1  # sensor updates (update_sensors) compute every simulation

    @property
    def last_stepped(self) -> np.ndarray | None:
        """The simulations the last step() advanced (nsim,), None before the first."""
        return self._last_stepped

    # -- sensors --------------------------------------------------------------------------------------------------
    def muscle_moment(self) -> np.ndarray:
        """Generalised force of all muscles on each degree of freedom (nsim, nv) [N m or N], from the tendon
        Jacobians of the current position stage and the last computed tendon forces: ``-sum_m F_m dL_m/dq``. Where
        joints follow a coordinate (an imported OpenSim knee's translations, scone_py.model.mjcf.couple_joints), the
        coordinate's entry includes their share (``mjcf.onto_coordinates``), as OpenSim's moment about a coordinate
        does; the following joints' own entries are their forces as they were."""
        out = self._dof_muscle_moment()
        if self.coupled:
            out = onto_coordinates(self.mj, self.qpos, out, self.couplings)
        return out

    def _dof_muscle_moment(self) -> np.ndarray:
        """muscle_moment on every degree of freedom, before the couplings' shares are moved."""
        if self.paths is not None:
            out = np.zeros((self.nsim, self.mj.nv))
            path_moments(self.site_xpos, self._path_pts, self._path_start, self._path_fn, self.qpos, *self._frames,
                         self._path_jnt, self._path_moves, self.xanchor, self.xaxis, self.muscle_out, out)
            return out
        if self._tendon_nz is None:
            mj = self.model.mj
            cols, owners, adrs = [], [], []
            for m in range(self.n_muscles):
                t = int(mj.actuator_trnid[m, 0])
                adr, nnz = int(mj.ten_J_rowadr[t]), int(mj.ten_J_rownnz[t])
                cols += [int(mj.ten_J_colind[adr + k]) for k in range(nnz)]
                owners += [m] * nnz
                adrs += list(range(adr, adr + nnz))
            self._tendon_nz = (np.array(cols, dtype=np.int64), np.array(owners, dtype=np.int64),
                               np.array(adrs, dtype=np.int64))
            self._ten_J = self.batch.bind("ten_J")
        cols, owners, adrs = self._tendon_nz
        contrib = -self.tendon_force[:, owners] * self._ten_J[:, adrs]
        out = np.zeros((self.nsim, self.mj.nv))
        for k in range(cols.size):  # fixed order: each simulation's sum is independent of the batch
            out[:, cols[k]] += contrib[:, k]
        return out

    @property
    def muscle_table(self) -> np.ndarray:
        """Each simulation's muscle table (nsim, n_muscles, 8), columns muscles.FMAX, LOPT, ..."""
        return self.sim_muscle_params.reshape(self.nsim, self.n_muscles, self.sim_muscle_params.shape[-1])

    def muscle_channel(self, channel: int) -> np.ndarray:
        """A muscle output channel (muscles.OUT_*) as (nsim, n_muscles), from the last computed step."""
        return self.muscle_out[:, channel].reshape(self.nsim, self.n_muscles)

    def limit_torque(self) -> np.ndarray:
        """Generalised force of the limit forces per simulation and degree of freedom (nsim, nv), from the last
        computed step (devices excluded)."""
        out = np.zeros((self.nsim, self.mj.nv))
        if self._limit_dofs is None:
            self._limit_dofs = np.array([x.dof for x in self.model.limit_forces], dtype=np.int64)
        add_by_column(self.limit_out, self._limit_dofs, out)
        return out

    @property
    def tendon_force(self) -> np.ndarray:
        return self.muscle_channel(mus.OUT_TENDON_FORCE)

    def ground_reaction(self) -> np.ndarray:
        """Total contact force per simulation and Hunt-Crossley force set (nsim, n_forces, 3), forces order as in
        ``force_names``. Spheres are added one by one in model order, so each simulation's sum does not depend on
        the batch size (a vectorised reduction may change its summation order with the array shape)."""
        if self._sphere_of_force is None:
            names = self.force_names
            self._sphere_of_force = [[i for i, s in enumerate(self.model.spheres) if s.force == n] for n in names]
        out = np.zeros((self.nsim, len(self._sphere_of_force), 3))
        for j, spheres in enumerate(self._sphere_of_force):
            for i in spheres:
                out[:, j] += self.contact_out[:, i, :3]
        return out

    @property
    def force_names(self) -> list[str]:
        return list(dict.fromkeys(s.force for s in self.model.spheres))
