"""Time series of a simulation under SCONE's channel names (what ``scone-py evaluate`` writes to the ``.sto``).

A :class:`Recorder` samples a :class:`~scone_py.simulation.batch.BatchSimulation` at ``frequency`` (SCONE's
``data.frequency``, 100 Hz) after each control step and keeps, per simulation, one row per sample. The channels and
their units are listed in ``docs/storage.md``:

* per degree of freedom ``<dof>`` (position, m or rad), ``<dof>_u`` (velocity), ``<dof>_acc`` (acceleration, at the
  recorded state and forces), for coordinates with a limit force ``<dof>.limit_torque`` (N m or N), per joint
  coordinate (not the root's) ``<dof>.muscle_moment`` (the muscles' generalised force) and, where a device acts,
  ``<dof>.device_moment`` (the sum of its devices' moments);
* per muscle ``<muscle>.excitation``, ``.activation``, ``.fiber_length`` [m], ``.fiber_length_norm`` [Lopt],
  ``.fiber_velocity`` [m/s], ``.fiber_velocity_norm`` [Lopt/s], ``.force`` [N], ``.force_norm`` [Fmax],
  ``.active_fiber_force`` [N], ``.tendon_length`` [m], ``.mtu_length`` [m];
* per leg ``leg<i>_<side>.grf_x``, ``.grf_y`` [N], ``.grf_norm_y`` [body weight], ``.cop_x`` [m], ``.free_moment``
  [N m] (about the vertical through the centre of pressure), ``.state`` (gait state, SCONE's numbering),
  ``.moment_z`` [N m] (the sagittal moment of the leg's contact forces about the floor point below the centre of
  pressure: the contact points lie half the penetration below the floor);
* ``com_x``, ``com_y`` [m] and ``com_vel_x`` [m/s] of the whole body; for a 3D model also per leg ``.grf_z`` [N] and
  ``.cop_z`` [m], and ``com_z`` [m];
* per device ``<device>_<side>.moment`` [N m] (on its coordinate), ``.power`` [W] and ``.work`` [J] (cumulative),
  and ``.force`` [N] for point-to-point devices;
* per body a PerturbationController pushes, ``<body>.external_force_x`` .. ``_z`` [N] and
  ``<body>.external_moment_x`` .. ``_z`` [N m] (world frame), acting from the sample's time on;
* what each script's ``store_data(frame)`` sets (``frame:set_value(name, value)``), under the script's names;
* per reflex ``<target>[-<source>].reflex``: its clamped output (``#k`` appended where a name repeats);
* per muscle ``<muscle>.metabolic_power`` [W] and the total ``metabolic_power`` [W] (muscles plus the basal rate),
  in the energy model of the scenario's first metabolic EffortMeasure (``energy_model``), else Uchida2016 with
  SCONE's defaults.
"""
from __future__ import annotations

import weakref

import numpy as np
from numba import njit

from scone_py.devices.laws import OUT_MOMENT
from scone_py.model import muscles as mus
from scone_py.plant.kernels import path_moments
from scone_py.simulation.bound_kernel import call_c, call_native
from scone_py.simulation.legs import leg_contact

MUSCLE_CHANNELS = ("excitation", "activation", "fiber_length", "fiber_length_norm", "fiber_velocity",
                   "fiber_velocity_norm", "force", "force_norm", "active_fiber_force", "tendon_length", "mtu_length")
LEG_CHANNELS = ("grf_x", "grf_y", "grf_norm_y", "cop_x", "free_moment", "state", "moment_z")


@njit(cache=True)
def leg_channels(contact_out, spheres, first, grf, cop, bw, state, out):
    """The LEG_CHANNELS of every simulation and leg (out: nsim, nlegs, 7) from the contact spheres' outputs (force
    xyz, point xyz), the legs' GRF [BW] and centre of pressure (BatchSimulation.leg_grf_cop) and the gait states
    (state: nsim, nlegs; -1 without a gait state machine). Each leg's spheres (spheres[first[i]:first[i + 1]]) are
    summed in that order from 0.0, as numpy's sum over them does (the same numbers, the sign of a zero included)."""
    nsim, nlegs = out.shape[0], out.shape[1]
    for s in range(nsim):
        for i in range(nlegs):
            free = 0.0
            moment = 0.0
            for j in range(first[i], first[i + 1]):
                k = spheres[j]
                fx, fz = contact_out[s, k, 0], contact_out[s, k, 2]
                free += (contact_out[s, k, 5] - cop[s, i, 2]) * fx - (contact_out[s, k, 3] - cop[s, i, 0]) * fz
                moment += contact_out[s, k, 4] * fx
            out[s, i, 0] = grf[s, i, 0] * bw
            out[s, i, 1] = grf[s, i, 1] * bw
            out[s, i, 2] = grf[s, i, 1]
            out[s, i, 3] = cop[s, i, 0]
            out[s, i, 4] = free
            out[s, i, 5] = state[s, i]
            out[s, i, 6] = -moment


@njit(cache=True)
def _copy_row(source, s, target):
    """target[:] = source[s] for 1-D target, element by element."""
    for j in range(target.shape[0]):
        target[j] = source[s, j]


@njit(cache=True, no_cpython_wrapper=True)  # called only from its bound kernel
def bound_sample(counter, table, forward, scratch, applied, paths, kernels, fill_args):
    """Recorder.sample's compiled row without Python around it: row ``counter[0]`` of ``table`` (rows, nsim,
    channels). The accelerations by MuJoCo's forward dynamics on the scratch MjData, simulation by simulation
    (forward: mj_forward's address, the model's and the scratch data's; scratch: its qpos, qvel, ctrl,
    xfrc_applied, qfrc_applied and qacc; applied: the batch's qpos, qvel, ctrl, xfrc_applied, qfrc_applied and the
    (nsim, nv) output), the muscles' generalised forces from the kernel's paths (paths: path_moments' arguments),
    then fill_row with fill_args (its arguments after the row; the accelerations and moments are the outputs
    above). kernels: the addresses of path_moments' and fill_row's compiled code for these arguments
    (bound_kernel.native_address), called through them so that each is compiled once."""
    fn, model, data = forward
    d_qpos, d_qvel, d_ctrl, d_xfrc, d_qfrc, d_qacc = scratch
    qpos, qvel, ctrl, xfrc, qfrc, acc = applied
    nsim = qpos.shape[0]
    for s in range(nsim):  # Recorder._acceleration (element loops: a slice copy compiles numba's shape error text)
        _copy_row(qpos, s, d_qpos)
        _copy_row(qvel, s, d_qvel)
        _copy_row(ctrl, s, d_ctrl)
        _copy_row(qfrc, s, d_qfrc)
        for b in range(d_xfrc.shape[0]):
            for c in range(d_xfrc.shape[1]):
                d_xfrc[b, c] = xfrc[s, b, c]
        call_c(fn, model, data)
        for j in range(d_qacc.shape[0]):
            acc[s, j] = d_qacc[j]
    call_native(kernels[0], paths)  # path_moments: Plant.muscle_moment
    call_native(kernels[1], (table[counter[0]],) + fill_args)  # fill_row


class _MuscleState:
    """What the metabolic kernels read (EffortRT._metabolic): excitation, activation (nsim, n_muscles) and the
    muscle kernel's outputs (nsim, n_muscles, N_OUT)."""

    def __init__(self, excitation, activation, muscle_out):
        self.excitation, self.activation, self.muscle_out = excitation, activation, muscle_out


@njit(cache=True)
def fill_row(row, qpos, qvel, acc, qpos_adr, dof_adr, limit_out, limit_of, limit_cols, moment, moment_cols,
             device_out, on_dof, excitation, activation, fiber_length, mout, mtable, mtu_length, contact_out,
             spheres, first, bw, state, subtree_com, root, three_d, device_channels, power, total, reflex,
             has_reflex):
    """Recorder.sample's row (nsim, channels) in its column order (the module's docstring): each block as the
    Python assembly computes it (the limit moments summed per dof in force order, the device moments as the sum of
    each device's moment on its coordinate, the legs' GRF from leg_contact, their channels from leg_channels)."""
    nsim, nd, nm = qpos.shape[0], qpos_adr.shape[0], activation.shape[1]
    nlegs = first.shape[0] - 1
    limit = np.zeros((nsim, qvel.shape[1]))
    grf, cop = np.empty((nsim, nlegs, 3)), np.empty((nsim, nlegs, 3))
    raw, load = np.empty((nsim, nlegs, 3)), np.empty((nsim, nlegs))
    legs = np.empty((nsim, nlegs, len(LEG_CHANNELS)))
    for s in range(nsim):
        for i in range(limit_of.shape[0]):
            limit[s, limit_of[i]] += limit_out[s, i]
    if nlegs:
        leg_contact(contact_out, spheres, first, bw, grf, cop, raw, load)
        leg_channels(contact_out, spheres, first, grf, cop, bw, state.astype(np.float64), legs)
    for s in range(nsim):
        for d in range(nd):
            row[s, 3 * d] = qpos[s, qpos_adr[d]]
            row[s, 3 * d + 1] = qvel[s, dof_adr[d]]
            row[s, 3 * d + 2] = acc[s, dof_adr[d]]
        k = 3 * nd
        for c in range(limit_cols.shape[0]):
            row[s, k] = limit[s, limit_cols[c]]
            k += 1
        for c in range(moment_cols.shape[0]):
            row[s, k] = moment[s, moment_cols[c]]
            k += 1
        for c in range(on_dof.shape[1]):
            m = 0.0
            for i in range(on_dof.shape[0]):
                if on_dof[i, c] != 0.0:
                    m += device_out[s, i, OUT_MOMENT] * on_dof[i, c]
            row[s, k] = m
            k += 1
        for m in range(nm):
            f = mout[s, m, mus.OUT_TENDON_FORCE]
            row[s, k] = excitation[s, m]
            row[s, k + 1] = activation[s, m]
            row[s, k + 2] = fiber_length[s, m]
            row[s, k + 3] = mout[s, m, mus.OUT_NORM_LENGTH]
            row[s, k + 4] = mout[s, m, mus.OUT_FIBER_VELOCITY]
            row[s, k + 5] = mout[s, m, mus.OUT_NORM_VELOCITY]
            row[s, k + 6] = f
            row[s, k + 7] = f / mtable[s, m, mus.FMAX]
            row[s, k + 8] = mout[s, m, mus.OUT_ACTIVE_FORCE]
            row[s, k + 9] = mout[s, m, mus.OUT_TENDON_LENGTH]
            row[s, k + 10] = mtu_length[s, m]
            k += len(MUSCLE_CHANNELS)
        for i in range(nlegs):
            for c in range(len(LEG_CHANNELS)):
                row[s, k] = legs[s, i, c]
                k += 1
        row[s, k] = subtree_com[s, root, 0]
        row[s, k + 1] = subtree_com[s, root, 1]
        k += 2
        if three_d:
            for i in range(nlegs):
                row[s, k] = grf[s, i, 2] * bw
                row[s, k + 1] = cop[s, i, 2]
                k += 2
            row[s, k] = subtree_com[s, root, 2]
            k += 1
        for c in range(device_channels.shape[0]):
            row[s, k] = device_out[s, device_channels[c, 0], device_channels[c, 1]]
            k += 1
        for c in range(power.shape[1]):
            row[s, k] = power[s, c]
            k += 1
        row[s, k] = total[s]
        k += 1
        if has_reflex:
            for c in range(reflex.shape[1]):
                row[s, k] = reflex[s, c]
                k += 1


def energy_measure(sim):
    """The runtime EffortMeasure that gives the metabolic channels: the scenario's first EffortMeasure with a
    metabolic energy model, else Uchida2016 with SCONE's EffortMeasure defaults over all muscles."""
    from types import SimpleNamespace

    from scone_py.measures.metabolics import METABOLIC_MODELS, EffortRT
    from scone_py.scenario.blocks.measures import EffortMeasure
    from scone_py.scenario.registry import settings_type

    def efforts(comp):
        if comp.type_name == "EffortMeasure":
            yield comp
        for c in getattr(comp, "children", []):
            yield from efforts(c)

    objective = sim.scenarios[0].objective
    comp = next((c for c in efforts(objective) if c.settings.measure_type in METABOLIC_MODELS), None)
    if comp is None:
        values = {p.name: p.default for p in EffortMeasure.props}
        values.update(measure_type="Uchida2016", weight=1.0, start_time=0.0, stop_time=0.0)
        comp = SimpleNamespace(values=values, settings=settings_type(EffortMeasure)(**values), fibre_types=[],
                               type_name="EffortMeasure", node=None, child_node=lambda key: None)
    pl = sim.plant
    return EffortRT(comp, pl.nsim, sim.inputs(), pl.muscle_table, pl.model.muscles, pl.model.mass)


def mj_forward_address() -> int | None:
    """The address of MuJoCo's ``mj_forward`` in the library the mujoco package loaded (None where it is not
    found)."""
    import ctypes
    import glob
    import os

    import mujoco

    here = os.path.dirname(mujoco.__file__)
    for pattern in ("libmujoco.so*", "libmujoco.*dylib", "mujoco.dll"):
        for path in sorted(glob.glob(os.path.join(here, pattern))):
            try:
                return ctypes.cast(ctypes.CDLL(path).mj_forward, ctypes.c_void_p).value
            except (OSError, AttributeError):
                continue
    return None


class Recorder:
    """Samples SCONE's channels of all simulations of a batch at ``frequency`` [Hz]."""

    @property
    def sim(self):
        """The BatchSimulation recorded (held weakly)."""
        return self._sim()

    def __init__(self, sim, frequency: float = 100.0):
        # made on first use (None until then)
        self._scratch = None
        self._sim = weakref.ref(sim)  # the simulation holds its recorder: no reference cycle (batch._weak_methods)
        self.period = 1.0 / float(frequency)
        self.next_time = 0.0
        self.names = self._names()
        #: rows written by one kernel call (fill_row); the Python assembly (the reference, the same numbers) for a
        #: simulation built with compiled_step=False
        self.compiled = bool(getattr(sim, "use_compiled_step", True))
        self._tables = None
        nsim = sim.plant.nsim
        self._no_state = np.full((nsim, len(sim.legs)), -1, dtype=np.int64)
        self._no_reflex = np.zeros((nsim, len(sim.controller.reflex_names) if sim.controller is not None else 0))
        self.rows: list[np.ndarray] = []  # each (nsim, n_channels)
        self.times: list[float] = []
        #: the compiled row as one bound kernel call (bound_sample; None until the first sample decides, False where
        #: it does not apply: MuJoCo's tendons or contact sensors)
        self.bound = None

    def _names(self) -> list[str]:
        sim = self.sim
        pm = sim.plant.model
        names = []
        for d in sim.dofs:
            names += [d, f"{d}_u", f"{d}_acc"]
        self.limit_dofs = [int(x.dof) for x in pm.limit_forces]
        joint_of_dof = {int(a): j for j, a in enumerate(sim.dof_adr)}
        names += [f"{sim.dofs[joint_of_dof[d]]}.limit_torque" for d in self.limit_dofs]
        mj = pm.mj
        #: joint coordinates (not the root body's) and the dofs that devices act on, for the moment channels
        self.joint_dofs = [j for j in range(mj.njnt) if int(mj.jnt_bodyid[j]) != sim.root_body]
        names += [f"{sim.dofs[j]}.muscle_moment" for j in self.joint_dofs]
        devices = sim.plant.devices
        self.device_dofs = sorted({sim.dofs.index(d) for d in devices.dofs if d in sim.dofs})
        self.device_on_dof = np.array([[float(d == sim.dofs[j]) for j in self.device_dofs] for d in devices.dofs]
                                      ).reshape(len(devices), len(self.device_dofs))
        names += [f"{sim.dofs[j]}.device_moment" for j in self.device_dofs]
        for m in pm.muscles:
            names += [f"{m}.{c}" for c in MUSCLE_CHANNELS]
        for leg in sim.legs:
            names += [f"leg{leg.index}_{leg.side}.{c}" for c in LEG_CHANNELS]
        names += ["com_x", "com_y"]
        #: a 3D model's out-of-plane channels: per leg the GRF and centre of pressure along z, and com_z
        self.three_d = pm.is_3d()
        if self.three_d:
            for leg in sim.legs:
                names += [f"leg{leg.index}_{leg.side}.{c}" for c in ("grf_z", "cop_z")]
            names.append("com_z")
        self.device_channels = []
        for i, (name, kind) in enumerate(zip(devices.names, devices.types)):
            outs = ("moment", "power", "work") + (("force",) if kind == "PointToPointAfo" else ())
            for c in outs:
                names.append(f"{name}.{c}")
                self.device_channels.append((i, ("moment", "power", "work", "force").index(c)))
        self.energy = energy_measure(sim)
        self.energy_model = self.energy.kind
        names += [f"{pm.muscles[i]}.metabolic_power" for i in self.energy.idx] + ["metabolic_power"]
        for b in sim.pushed_bodies:
            names += [f"{b}.external_{q}_{a}" for q in ("force", "moment") for a in "xyz"]
        #: the channels the scripts' store_data(frame) set at the start (each script's, in order)
        self.script_channels = [list(per_sim[0].store_data(sim.time)) for per_sim in sim.scripts]
        for keys in self.script_channels:
            names += keys
        if sim.controller is not None:
            seen: dict[str, int] = {}
            for n in sim.controller.reflex_names:
                k = seen.get(n, 0)
                seen[n] = k + 1
                names.append(f"{n}.reflex" if k == 0 else f"{n}.reflex#{k}")
        return names

    def sample(self, reflex_outputs: np.ndarray | None = None, leg_state: np.ndarray | None = None) -> None:
        """Record a row if the simulation time has reached the next sample time: the reflexes' outputs and the legs'
        gait states (nsim, legs) are those given, by default the controller's current ones."""
        sim = self.sim
        if sim.time < self.next_time - 1e-9:
            return
        self.next_time += self.period
        pl = sim.plant
        P = pl.muscle_table
        nsim = pl.nsim
        if self.compiled and not sim.pushed_bodies and not any(self.script_channels):
            if self.bound is None:
                # the bound row computes the muscles' moments in its kernel, without the couplings' shares
                self.bound = self._bind() if pl.paths is not None and not pl.mujoco_contact and not pl.coupled \
                    else False
            if self.bound:
                self._bound_row(reflex_outputs, leg_state)
            else:
                row = np.empty((nsim, len(self.names)))
                self._compiled_row(row, reflex_outputs, leg_state)
                self.rows.append(row)
            self.times.append(sim.time)
            return
        row = np.empty((nsim, len(self.names)))
        k = 0

        def put(block: np.ndarray) -> None:  # the next columns of the row
            nonlocal k
            w = block.shape[1]
            row[:, k:k + w] = block
            k += w

        # per dof: position, velocity and the acceleration at this state and its forces (the integrator's qacc is
        # one step older); the simulation's own qacc, which controllers and measures read, is left as it was
        nd = len(sim.dof_adr)
        row[:, 0:3 * nd:3] = pl.qpos[:, sim.qpos_adr]
        row[:, 1:3 * nd:3] = pl.qvel[:, sim.dof_adr]
        row[:, 2:3 * nd:3] = self._acceleration()[:, sim.dof_adr]
        k = 3 * nd
        put(pl.limit_torque()[:, self.limit_dofs])
        put(pl.muscle_moment()[:, sim.dof_adr[self.joint_dofs]])
        put(pl.device_out[:, :, OUT_MOMENT] @ self.device_on_dof)
        ch = pl.muscle_channel
        force = pl.tendon_force
        muscle = (pl.excitation, pl.activation, pl.fiber_length, ch(mus.OUT_NORM_LENGTH), ch(mus.OUT_FIBER_VELOCITY),
                  ch(mus.OUT_NORM_VELOCITY), force, force / P[:, :, mus.FMAX], ch(mus.OUT_ACTIVE_FORCE),
                  ch(mus.OUT_TENDON_LENGTH), pl.mtu_length)
        nc, nm = len(muscle), pl.n_muscles
        for c, values in enumerate(muscle):  # per muscle its channels in MUSCLE_CHANNELS order
            row[:, k + c:k + nc * nm:nc] = values
        k += nc * nm
        if sim.legs:
            put(self._legs(leg_state).reshape(nsim, -1))
        put(sim.subtree_com[:, sim.root_body, :2])
        if self.three_d:
            if sim.legs:
                grf, cop, _ = sim.leg_grf_cop()
                put(np.stack([grf[:, :, 2] * float(sim.bw), cop[:, :, 2]], axis=2).reshape(nsim, -1))
            put(sim.subtree_com[:, sim.root_body, 2:3])
        for i, c in self.device_channels:
            row[:, k] = pl.device_out[:, i, c]
            k += 1
        power = self.energy.muscle_power(sim.inputs())
        put(power)
        row[:, k] = power.sum(axis=1) + self.energy.basal
        k += 1
        if sim.pushed_bodies:  # the pushed bodies' slots come first (scripts may push other bodies too)
            put(pl.external_force[:, :len(sim.pushed_bodies)].reshape(nsim, -1))
        for keys, per_sim in zip(self.script_channels, sim.scripts):
            if keys:
                frames = [script.store_data(sim.time) for script in per_sim]
                put(np.array([[f.get(key, np.nan) for key in keys] for f in frames]))
        if sim.controller is not None:
            R = len(sim.controller.reflex_names)
            put(reflex_outputs if reflex_outputs is not None else np.zeros((nsim, R)))
        assert k == row.shape[1], (k, row.shape)
        self.rows.append(row)
        self.times.append(sim.time)

    def _compiled_row(self, row: np.ndarray, reflex_outputs: np.ndarray | None, leg_state: np.ndarray | None) -> None:
        """The row sample() assembles, written by one kernel call (fill_row) from what Python computes around it:
        the accelerations (MuJoCo's forward dynamics on a scratch MjData), the muscles' moments and the metabolic
        terms (the energy measure's kernel) with their total. The same numbers; no pushes, no script channels."""
        sim = self.sim
        pl = sim.plant
        nsim, nm = pl.nsim, pl.n_muscles
        mout = pl.muscle_out.reshape(nsim, nm, pl.muscle_out.shape[-1])
        power = self.energy.muscle_power(_MuscleState(pl.excitation, pl.activation, mout))
        total = power.sum(axis=1) + self.energy.basal
        machine = sim.controller.machine if sim.controller is not None else None
        state = leg_state if leg_state is not None else machine.state if machine is not None else self._no_state
        reflex = reflex_outputs if reflex_outputs is not None else self._no_reflex
        if self._tables is None:
            self._compiled_tables()
        qpos_adr, dof_adr, limit_of, limit_cols, mm_cols, on_dof, spheres, first, dev_ch = self._tables
        fill_row(row, pl.qpos, pl.qvel, self._acceleration(), qpos_adr, dof_adr, pl.limit_out, limit_of, limit_cols,
                 pl.muscle_moment(), mm_cols, pl.device_out, on_dof, pl.excitation, pl.activation, pl.fiber_length,
                 mout, pl.muscle_table, pl.mtu_length, pl.contact_out, spheres, first, float(sim.bw), state,
                 sim.subtree_com, int(sim.root_body), self.three_d, dev_ch, power, total, reflex,
                 sim.controller is not None)

    def _bind(self, capacity: int = 256) -> bool:
        """The bound row kernel (bound_sample) on a table of ``capacity`` rows; the rows are views of it."""
        import mujoco

        from scone_py.simulation.bound_kernel import BoundKernel, native_address

        sim = self.sim
        pl = sim.plant
        nsim, nm = pl.nsim, pl.n_muscles
        if self._scratch is None:
            self._scratch = mujoco.MjData(pl.mj)
        if not hasattr(self, "_forward"):
            self._forward = mj_forward_address()
        if self._forward is None:
            return False
        d = self._scratch
        if self._tables is None:
            self._compiled_tables()
        qpos_adr, dof_adr, limit_of, limit_cols, mm_cols, on_dof, spheres, first, dev_ch = self._tables
        self._table = np.empty((capacity, nsim, len(self.names)))
        if getattr(self, "_kernel", None) is None:  # the kernel's own arrays, kept when the table grows
            self._counter = np.zeros(1, dtype=np.int64)
            self._acc = np.empty((nsim, pl.mj.nv))
            self._moment = np.zeros((nsim, pl.mj.nv))
            self._power = np.empty((nsim, self.energy.idx.size))
            self._total = np.empty(nsim)
            self._state = np.array(self._no_state)
            self._reflex = np.array(self._no_reflex)
        mout = pl.muscle_out
        fill = (pl.qpos, pl.qvel, self._acc, qpos_adr, dof_adr, pl.limit_out, limit_of, limit_cols, self._moment,
                mm_cols, pl.device_out, on_dof, pl.excitation, pl.activation, pl.fiber_length,
                mout.reshape(nsim, nm, mout.shape[-1]), pl.muscle_table, pl.mtu_length, pl.contact_out, spheres, first,
                float(sim.bw), self._state, sim.subtree_com, int(sim.root_body), self.three_d, dev_ch, self._power,
                self._total, self._reflex, sim.controller is not None)
        paths = (pl.site_xpos, pl._path_pts, pl._path_start, pl._path_fn, pl.qpos, *pl._frames, pl._path_jnt,
                 pl._path_moves, pl.xanchor, pl.xaxis, mout, self._moment)
        if getattr(self, "_kernel", None) is None:
            self._kernels = (native_address(path_moments, paths), native_address(fill_row, (self._table[0],) + fill))
        args = (self._counter, self._table, (int(self._forward), int(pl.mj._address), int(d._address)),
                (d.qpos, d.qvel, d.ctrl, d.xfrc_applied, d.qfrc_applied, d.qacc),
                (pl.qpos, pl.qvel, pl.ctrl, pl.xfrc_applied, pl.qfrc_applied, self._acc), paths, self._kernels, fill)
        if getattr(self, "_kernel", None) is None:
            self._kernel = BoundKernel(bound_sample, args)
        else:
            self._kernel.rebind(args)
        return True

    def _bound_row(self, reflex_outputs: np.ndarray | None, leg_state: np.ndarray | None) -> None:
        """_compiled_row's row by the bound kernel: the metabolic terms and their total from Python (the energy
        measure's kernels, numpy's sum), the rest in one call."""
        sim = self.sim
        pl = sim.plant
        k = int(self._counter[0])
        if k == self._table.shape[0]:  # a new table (the rows so far are views of the old one)
            self._bind(2 * k)
            k = self._counter[0] = 0
        mout = pl.muscle_out.reshape(pl.nsim, pl.n_muscles, pl.muscle_out.shape[-1])
        power = self.energy.muscle_power(_MuscleState(pl.excitation, pl.activation, mout))
        self._power[:] = power
        self._total[:] = power.sum(axis=1) + self.energy.basal
        machine = sim.controller.machine if sim.controller is not None else None
        self._state[:] = leg_state if leg_state is not None else machine.state if machine is not None else \
            self._no_state
        self._reflex[:] = reflex_outputs if reflex_outputs is not None else self._no_reflex
        self._kernel()
        self.rows.append(self._table[k])
        self._counter[0] = k + 1

    def _compiled_tables(self) -> None:
        sim = self.sim
        pl = sim.plant
        spheres, first = sim._leg_spheres_table() if sim.legs else (np.zeros(0, dtype=np.int64),
                                                                     np.zeros(1, dtype=np.int64))
        self._tables = (np.asarray(sim.qpos_adr, dtype=np.int64), np.asarray(sim.dof_adr, dtype=np.int64),
                        np.array([x.dof for x in pl.model.limit_forces], dtype=np.int64),
                        np.array(self.limit_dofs, dtype=np.int64),
                        np.asarray(sim.dof_adr[self.joint_dofs], dtype=np.int64).reshape(-1),
                        np.ascontiguousarray(self.device_on_dof, dtype=float), spheres, first,
                        np.array(self.device_channels, dtype=np.int64).reshape(-1, 2))

    def _acceleration(self) -> np.ndarray:
        """(nsim, nv) accelerations of MuJoCo's forward dynamics at the current state with the current applied
        forces, on a scratch MjData (the batch's own qacc stays as the integrator left it)."""
        import mujoco

        pl = self.sim.plant
        mj = pl.mj  # the model the plant steps, with its forces
        if self._scratch is None:
            self._scratch = mujoco.MjData(mj)
        d = self._scratch
        out = np.empty((pl.nsim, mj.nv))
        for s in range(pl.nsim):
            d.qpos[:], d.qvel[:], d.ctrl[:] = pl.qpos[s], pl.qvel[s], pl.ctrl[s]
            d.xfrc_applied[:], d.qfrc_applied[:] = pl.xfrc_applied[s], pl.qfrc_applied[s]
            mujoco.mj_forward(mj, d)
            out[s] = d.qacc
        return out

    def _legs(self, leg_state: np.ndarray | None = None) -> np.ndarray:
        sim = self.sim
        pl = sim.plant
        out = np.empty((pl.nsim, len(sim.legs), len(LEG_CHANNELS)))
        grf, cop, _ = sim.leg_grf_cop()
        machine = sim.controller.machine if sim.controller is not None else None
        state = (leg_state.astype(float) if leg_state is not None else machine.state.astype(float)
                 if machine is not None else np.full((pl.nsim, len(sim.legs)), -1.0))
        spheres, first = sim._leg_spheres_table()
        leg_channels(pl.contact_out, spheres, first, grf, cop, float(sim.bw), state, out)
        return out

    def arrays(self, sim_index: int = 0) -> dict[str, np.ndarray]:
        """Channel name -> samples of one simulation, with ``time`` first and ``com_vel_x`` (central differences of
        ``com_x``)."""
        data = np.array([r[sim_index] for r in self.rows]) if self.rows else np.zeros((0, len(self.names)))
        t = np.array(self.times)
        out = {"time": t}
        for k, n in enumerate(self.names):
            out[n] = data[:, k]
        com_x = out["com_x"]
        out["com_vel_x"] = np.gradient(com_x, t) if t.size > 1 else np.zeros_like(com_x)
        return out
