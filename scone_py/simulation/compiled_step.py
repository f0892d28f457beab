"""A control step's work between two plant steps in one compiled call.

After the plant has integrated a control step (``Plant.step``) and computed its outputs at the new state
(``Plant.update_sensors``), :class:`BatchSimulation` records a sensor frame into the controller's history, appends
the trajectory row, lets every measure sample the new state, ends the simulations a measure terminates and computes
the next control step's excitations. In Python that is one call per measure, controller stage and recorded array,
about three quarters of a single simulation's run time. :class:`CompiledStep` does all of it in one call of
:func:`_after_step` on arrays prepared once per run, and writes the results into the same arrays the Python objects
hold (the measures' states are views of the kernel's tables), so everything after the run (fitness, reports) is
unchanged; the numbers are the same to the last bit (``tests/simulation/test_compiled_step.py``).

It runs what the optimiser's objectives are made of: a gait-state or reflex controller of reflexes only (the fused
kernels' case), and measure trees of composites, banked penalties (Dof, Muscle and ReactionForce measures),
GaitMeasure, the EffortMeasure types in EFFORT_KINDS, StepMeasure's samples and the integration-rate measures fed by
the plant's probes. With SCONE's channels recorded, the recorder samples after the call, from the step's gait states
and reflex outputs kept for it. Anything else (no controller, scripts, feed-forward or noise controllers, pushes,
other measures) keeps the Python step; :func:`why_not` says why.
"""
from __future__ import annotations

import weakref

import mujoco
import numpy as np
from numba import njit

from scone_py.controllers import runtime as rt
from scone_py.controllers.compile import SPINDLE_VELOCITY_FACTOR, states_and_gates, write_sensor_frame
from scone_py.measures import metabolics as met
from scone_py.measures.bank import chain_window
from scone_py.measures.base import penalty_add
from scone_py.model import muscles as mus
from scone_py.plant.kernels import add_by_column
from scone_py.simulation.legs import leg_contact

_STAGE_VEL = mujoco.mjtStage.mjSTAGE_VEL

#: the EffortMeasure types the kernel computes, by code
EFFORT_KINDS = {"Constant": 0, "Wang2012": 1, "Uchida2016": 2, "Umberger2003": 3, "Umberger2010": 4,
                "Bhargava2004": 5, "MuscleActivation": 6, "SquaredMuscleActivation": 7, "CubedMuscleActivation": 8,
                "TotalForce": 9, "SquaredMuscleStress": 10, "CubedMuscleStress": 11}


def _measure_leaves(sim):
    """(kind, measure, chain) for every measure of the tree below composites, kind one of "bank", "gait",
    "effort", "variation", "step", or ("other", reason)."""
    from scone_py.measures.base import CompositeRT
    from scone_py.measures.body import VariationRT
    from scone_py.measures.gait import GaitRT, StepRT
    from scone_py.measures.metabolics import EffortRT

    probed = {id(m) for m, *_ in sim._probed}
    out = []

    def visit(m, chain):
        chain = chain + [m]
        if type(m) is CompositeRT:
            for c in m.children:
                visit(c, chain)
        elif m.banked:
            out.append(("bank", m, chain))
        elif type(m) is GaitRT:
            out.append(("gait", m, chain))
        elif type(m) is EffortRT:
            ok = m.kind in EFFORT_KINDS
            out.append(("effort" if ok else ("other", f"EffortMeasure {m.kind}"), m, chain))
        elif isinstance(m, VariationRT) and id(m) in probed:
            out.append(("variation", m, chain))
        elif type(m) is StepRT:
            out.append(("step", m, chain))
        else:
            out.append((("other", type(m).__name__), m, chain))

    visit(sim.measure, [])
    return out


def why_not(sim) -> str | None:
    """Why the simulation's control steps cannot run compiled (None: they can)."""
    if sim.plant.substep_hooks:
        return "a measure sampled from Python at every integration step"
    if sim.script_external is not None or sim.pushed_bodies:
        return "external forces"
    if sim._needs_muscle_moment or sim._needs_com_velocity:
        return "a measure that reads the muscle moments or the centre-of-mass velocity"
    c = sim.controller
    if c is None:
        return "no controller"
    if c.scripts or c.perturbations is not None:
        return "a script or perturbation controller"
    if not sim.fused_control or not sim._reflexes_only(c):
        return "a controller that is not reflexes only"
    if c.channels.body_sensors:
        return "body sensors"
    if c.reflexes.filter_cutoff is not None and np.any(c.reflexes.filter_cutoff):
        return "filtered reflexes"
    if sim.measure is not None:
        for kind, _, _ in _measure_leaves(sim):
            if isinstance(kind, tuple):
                return f"measure {kind[1]}"
    return None


def _stack_views(objects, names, nsim, dtype=float):
    """One (len(objects), nsim, ...) array per attribute name; each object's attribute becomes a view of its row
    (its values so far carried over), so that the kernel's writes are the object's own."""
    tables = []
    for name in names:
        rows = [np.asarray(getattr(o, name)) for o in objects]
        shape = (len(objects),) + (rows[0].shape if rows else (nsim,))
        table = np.zeros(shape, dtype=rows[0].dtype if rows else dtype)
        for k, (o, r) in enumerate(zip(objects, rows)):
            table[k] = r
            setattr(o, name, table[k])
        tables.append(table)
    return tables


def _share_compiling(calls) -> None:
    """On a fresh kernel cache, compile the fast path's kernels (``calls``: pairs of a kernel and its arguments, the
    last the bound one) that are not loaded yet, and the bound kernel's caller, together with the helper process that
    compiled the MuJoCo callback (scone_py.plant.callback.share_compiling; nothing where there is none): this process
    from the front (_frame_part), the helper from the back (the caller, _after_plant_step, _control_part)."""
    from scone_py.core.compile_share import kernel_unit
    from scone_py.core.native import signature
    from scone_py.plant.callback import helper_running, share_compiling
    from scone_py.simulation.bound_kernel import caller_unit

    if not helper_running():
        return
    units = [kernel_unit(kernel, signature(args)) for kernel, args in calls
             if signature(args) not in kernel.overloads]
    share_compiling(units + [caller_unit(calls[-1][1])])


class CompiledStep:
    """The kernel's tables for one BatchSimulation (see the module's docstring); ``after_step()`` is one control
    step's work after the plant's step and sensor update."""

    @property
    def sim(self):
        """The BatchSimulation these tables are of (held weakly)."""
        return self._sim()

    def __init__(self, sim):
        self._sim = weakref.ref(sim)  # the simulation holds this object: no reference cycle (batch._weak_methods)
        pl = sim.plant
        nsim = pl.nsim
        self.n_rows = int(round(sim.max_duration / sim.control_step)) + 2
        self._row = 0  # trajectory rows written
        ntraj_state = sim.controller.machine.state.shape[1] if (
            sim.controller is not None and sim.controller.machine is not None) else 0
        self.traj_time = np.zeros(self.n_rows)
        self.traj_qpos = np.zeros((self.n_rows, nsim, pl.qpos.shape[1]))
        self.traj_com = np.zeros((self.n_rows, nsim, 3))
        self.traj_state = np.zeros((self.n_rows, nsim, ntraj_state), dtype=np.int64)
        spheres, first = sim._leg_spheres_table()
        self.legs = (spheres, first, float(sim.bw))
        nlegs = len(sim.legs)
        nd = len(sim.dofs)
        self.buffers = (np.zeros((nsim, nd)), np.zeros((nsim, nd)), np.zeros((nsim, nd)), np.zeros((nsim, nd)),
                        np.zeros((nsim, pl.mj.nv)), np.zeros((nsim, nlegs, 3)), np.zeros((nsim, nlegs, 3)),
                        np.zeros((nsim, nlegs, 3)), np.zeros((nsim, nlegs)))
        self._controller_tables()
        self._measure_tables()
        self._bind()
        self._fast = None  # the fast path's bound kernel (_bind_fast)

    # -- controller --------------------------------------------------------------------------------------------
    def _controller_tables(self):
        sim = self.sim
        c = sim.controller
        nsim = sim.plant.nsim
        self.has_machine = c.machine is not None
        if self.has_machine:
            if sim._leg_load_read is None:
                legs = len(sim.legs)
                sim._leg_load_read = (np.array([c.channels.leg_load(i) for i in range(legs)], dtype=np.int64),
                                      np.ascontiguousarray(np.full((nsim, legs), c.leg_load_delay)
                                                           * sim.delay_scale))
            m, th = c.machine, c.machine.th
            self.machine = (sim._leg_load_read[0], sim._leg_load_read[1], m.state, th.stance_load, th.swing_load,
                            th.landing, th.late_stance, th.liftoff, m.leg_length, bool(m.allow_stance_swing),
                            c.gate_leg.astype(np.int64, copy=False), c.gate_mask.astype(np.int64, copy=False))
        else:
            z1i = np.zeros(0, dtype=np.int64)
            self.machine = (z1i, np.zeros((nsim, 0)), np.zeros((nsim, 0), dtype=np.int64)) + (
                np.zeros((nsim, 0)),) * 5 + (np.zeros(0), False, z1i, z1i)
        self.n_gates = int(c.gate_leg.size) if self.has_machine else 0
        rf = c.reflexes
        head, tail = rf.excitation_tables(sim.history, sim.delay_scale)
        self.reflex = (head, tail, rf.target.astype(np.int64, copy=False), sim.amin, sim.amax)
        self.reflex_out = np.empty_like(rf.C0)
        self.applied_reflex_out = np.empty_like(rf.C0)
        #: the next control step's excitations (nsim, n_muscles): the plant's are those of the step just taken
        self.next_excitation = np.zeros_like(sim.plant.excitation)

    # -- measures ----------------------------------------------------------------------------------------------
    def _measure_tables(self):
        sim = self.sim
        nsim = sim.plant.nsim
        nlegs = len(sim.legs)
        leaves = _measure_leaves(sim) if sim.measure is not None else []
        self.has_measure = sim.measure is not None
        top = sim.measure
        self.top_window = np.array(chain_window([top]) if top is not None else (0.0, 0.0, 1.0))
        self.top_banked = bool(top is not None and top.banked)
        b = sim._bank
        if b is not None:
            self.bank = (b.kind, b.source, b.index, b.scale, b.window, b.consts, b.fmax, b.state, b.count)
        else:
            self.bank = (np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64),
                         np.zeros(0), np.zeros((0, 3)), np.zeros((0, 5)), np.zeros((0, nsim)),
                         np.zeros((5, 0, nsim)), np.zeros((0, nsim), dtype=np.int64))
        self.need_limit = bool(b is not None and sim._needs_limit_torque)
        self.limit_dofs = np.array([x.dof for x in sim.plant.model.limit_forces], dtype=np.int64)

        gaits = [m for kind, m, _ in leaves if kind == "gait"]
        self.gaits = gaits
        for g in gaits:
            if g.prev_contact is None:
                g.prev_contact = np.zeros((nsim, nlegs), dtype=np.bool_)
                g._compiled_first = True  # the first update only initialises the contacts (GaitRT.update)
            if g.final_dist is None:
                g.final_dist = np.zeros(nsim)
        # the first update of each gait measure (GaitRT.update) only records the contacts
        self.gait_first = np.array([bool(getattr(g, "_compiled_first", False)) for g in gaits], dtype=np.bool_)
        term, prev, contact, final = _stack_views(gaits, ("termination_time", "prev_dist", "prev_contact",
                                                          "final_dist"), nsim)
        if not gaits:
            contact = np.zeros((0, nsim, nlegs), dtype=np.bool_)
        cap = self.n_rows
        self.gait_state = (term, prev, contact, final, np.zeros((len(gaits), nsim, cap)),
                           np.zeros((len(gaits), nsim, cap)),
                           np.zeros((len(gaits), nsim), dtype=np.int64),  # steps in this run's rows
                           np.array([[s[-1][0] if s else 0.0 for s in g.steps] for g in gaits]).reshape(-1, nsim))
        self.gait_params = (
            np.array([[g.termination_height * h for h in g.init_height] for g in gaits]).reshape(-1, nsim),
            np.array([[g.continue_after_fall, g.load_threshold, g.min_step] for g in gaits]).reshape(-1, 3),
            np.array([g.direction for g in gaits]).reshape(-1, 3),
            np.array([chain_window(ch) for kind, _, ch in leaves if kind == "gait"]).reshape(-1, 3))

        efforts = [m for kind, m, _ in leaves if kind == "effort"]
        self.efforts = efforts
        nmax = max([e.idx.size for e in efforts], default=0)
        E = len(efforts)
        idx = np.zeros((E, nmax), dtype=np.int64)
        n = np.zeros(E, dtype=np.int64)
        mass, lopt, vmax, fmax, pcsa, volume = (np.zeros((E, nsim, nmax)) for _ in range(6))
        slow = np.zeros((E, nmax))
        for k, e in enumerate(efforts):
            m = e.idx.size
            idx[k, :m], n[k] = e.idx, m
            mass[k, :, :m], lopt[k, :, :m], vmax[k, :, :m], fmax[k, :, :m] = e.mass, e.lopt, e.vmax, e.fmax
            slow[k, :m] = e.slow
            pcsa[k, :, :m], volume[k, :, :m] = e.pcsa, e.volume
            if e.final_com_x is None:
                e.final_com_x = np.zeros(nsim)
        stats = [e.stat for e in efforts]
        integral, prev_t, prev_p, first_t, extreme, count = _stack_views(
            stats, ("integral", "prev_t", "prev_p", "first_t", "extreme", "count"), nsim)
        if not efforts:
            count = np.zeros((0, nsim), dtype=np.int64)
        (final_x,) = _stack_views(efforts, ("final_com_x",), nsim)
        self.effort = (np.array([EFFORT_KINDS[e.kind] for e in efforts], dtype=np.int64), idx, n, mass, lopt, vmax,
                       fmax, slow, pcsa, volume, np.array([e.volume_weighting for e in efforts], dtype=np.bool_),
                       np.array([e.basal for e in efforts], dtype=float),
                       np.array([e.body_mass for e in efforts], dtype=float),
                       np.array([s._constants[:4] for s in stats], dtype=float).reshape(-1, 4),
                       np.array([chain_window(ch) for kind, _, ch in leaves if kind == "effort"]).reshape(-1, 3),
                       integral, prev_t, prev_p, first_t, extreme, count, final_x)

        steps = [m for kind, m, _ in leaves if kind == "step"]
        self.step_measures = steps
        S = len(steps)
        self.step_records = (np.zeros((S, cap)), np.zeros((S, cap, nsim, nlegs)), np.zeros((S, cap, nsim, nlegs, 3)),
                             np.zeros((S, cap, nsim), dtype=np.bool_), np.zeros(S, dtype=np.int64),
                             np.array([chain_window(ch) for kind, _, ch in leaves if kind == "step"]).reshape(-1, 3))

        variations = [m for kind, m, _ in leaves if kind == "variation"]
        (last_x,) = _stack_views(variations, ("last_x",), nsim)
        self.variation = (last_x, np.array([chain_window(ch) for kind, _, ch in leaves if kind == "variation"])
                          .reshape(-1, 3))

    def load_kernels(self) -> None:
        """Compile the kernel for this simulation's argument types, or load it from numba's cache, now (rather than
        at the first step)."""
        from numba import typeof

        if self.sim.use_fast_path and self.fast_reason() is None:
            # the fast path's kernels and its bound caller, compiled (or loaded) for the types typeof gives
            self._ensure_fast()
            return
        args = (float(self.sim.time), self._row, self.sim.history.count, self._frame_args, self._control_args)
        _after_step.compile(tuple(typeof(a) for a in args))

    # -- the fast path: the plant's step and everything after it in two calls -------------------------------------
    def fast_reason(self) -> str | None:
        """Why a control step cannot be one ``Batch.step`` and one bound kernel call (None: it can)."""
        pl = self.sim.plant
        if not pl.callback:
            return "the plant's forces computed from Python (Plant(callback=False))"
        if pl.mujoco_contact:
            return "MuJoCo's contact sensors (contact_model mujoco)"
        if bool(pl.probe_spec.shape[0]) != bool(self.sim._probed):
            return "probes without a measure that reads them"
        return None

    def _probe_tables(self) -> None:
        """The probe-fed measures' state as tables whose rows the measures hold (their totals, previous quantities
        and whether they have started), and their fixed settings."""
        sim = self.sim
        pl = sim.plant
        nsim = pl.nsim
        probed = sim._probed
        if probed and pl._probe_state is None:  # the batch's fields the probes read (Plant.sample_probes)
            b = pl.batch
            pl._probe_state = (b.bind("xpos"), b.bind("xmat"), b.bind("cvel"), b.bind("subtree_com"))
        if probed:
            self.probe_fields = pl._probe_state
        else:  # stand-ins of the same types (read-only, as the batch's derived fields), never read
            self.probe_fields = tuple(np.zeros((nsim, 1, n)) for n in (3, 9, 6, 3))
            for a in self.probe_fields:
                a.flags.writeable = False
        width = max([w for _, _, w, _ in probed], default=1)
        prev = np.zeros((len(probed), nsim, width))
        for k, (m, _, w, _) in enumerate(probed):
            if m.prev is not None:
                prev[k, :, :w] = m.prev
            m.prev = prev[k, :, :w]
        (total,) = _stack_views([m for m, *_ in probed], ("total",), nsim)
        self.probe_started = np.array([m._started for m, *_ in probed], dtype=np.bool_)
        self.probed = np.array([[c, w, lag] for _, c, w, lag in probed], dtype=np.int64).reshape(-1, 3)
        self.probe_window = np.array([[m.start, m.stop, float(m.disabled)] for m, *_ in probed],
                                     dtype=float).reshape(-1, 3)
        self.probe_mask = np.zeros(nsim, dtype=np.bool_)
        self.probe_state = (total.reshape(-1, nsim), prev)

    def _bind_fast(self) -> None:
        """The bound kernel of the fast path (made on the first fast step; bound again when the tables grow)."""
        from scone_py.simulation.bound_kernel import BoundKernel, native_address

        sim = self.sim
        pl = sim.plant
        head, tail, _ = pl.force_arguments()
        steps = (self.next_mask, self.stepped, self.ids, pl.diverged, pl.time, pl._expected, sim.running, sim.failed,
                 sim.end_time, pl.activation, pl.fiber_length, pl.qvel, pl.active, pl.actuator_copies())
        probes = (bool(self.probed.shape[0]), pl.probe_spec, pl.probe_prm, pl.probe_idx, pl.contact_out,
                  *self.probe_fields, self.probe_mask, pl.probe_count, pl.probe_out, self.probed, self.probe_window,
                  self.probe_started, *self.probe_state, int(sim.substeps), float(pl.dt))

        def fast_args(kernels):  # _after_plant_step's, with the three kernels' addresses
            return (self.clock, self.counters, steps, probes, kernels[0], head, tail, kernels[1], self._frame_args,
                    kernels[2], self._control_args)

        if self._fast is None:  # the big kernels' compiled code, called through its address
            called = ((outputs_at_state, (self.stepped, pl.active) + pl.actuator_copies() + (head, tail)),
                      (_frame_part, (0.0, 0, 0) + self._frame_args), (_control_part, (0,) + self._control_args))
            # the addresses are int64s whatever their values: 0 stands in for them
            _share_compiling(called + ((_after_plant_step, fast_args((0, 0, 0))),))
            self._kernels = tuple(native_address(kernel, args) for kernel, args in called)
            self._fast = BoundKernel(_after_plant_step, fast_args(self._kernels))
        else:
            self._fast.rebind(fast_args(self._kernels))

    def _ensure_fast(self) -> None:
        """The fast path's arrays and bound kernel (loaded from numba's cache or compiled), once."""
        if self._fast is not None:
            return
        nsim = self.sim.plant.nsim
        self.next_mask = np.zeros(nsim, dtype=np.bool_)
        self.stepped = np.zeros(nsim, dtype=np.bool_)
        self.ids = np.zeros(nsim, dtype=np.int32)
        self.clock = np.zeros(4)
        self.counters = np.zeros(3, dtype=np.int64)
        self._probe_tables()
        self._bind_fast()

    def start_fast(self) -> bool:
        """Prepare the fast path for a run (True) or say it cannot be taken (False, ``fast_reason``): the first step's
        simulations and expected end times, as Plant.step computes them."""
        if self.fast_reason() is not None:
            return False
        sim = self.sim
        pl = sim.plant
        self._ensure_fast()
        self.clock[1], self.clock[2] = sim.substeps * pl.dt, 0.5 * pl.dt
        pl.probe_count[:] = 0
        self.counters[2] = _next_step(sim.running, pl.diverged, pl.time, self.clock[1], self.next_mask, self.ids,
                                      pl._expected)
        pl._last_stepped = self.stepped  # what the plant's step sets (Plant.last_stepped)
        return True

    def fast_step(self) -> None:
        """One control step after the excitations are set: the integration steps (``Batch.step`` of the simulations
        the last call chose), the clock, then the bound kernel (:func:`_after_plant_step`), within the plant's
        installed callback (BatchSimulation.run)."""
        sim = self.sim
        pl = sim.plant
        n = int(self.counters[2])
        pl.batch.step(ids=None if n == pl.nsim else self.ids[:n], nstep=sim.substeps, stage=_STAGE_VEL)
        self.clock[3] = sim.time  # the step's start (the probe-fed measures' clock)
        sim.time += sim.control_step
        sim._frame += 1
        self.after_step(fast=True)

    # -- the step ------------------------------------------------------------------------------------------------
    def after_step(self, fast: bool = False) -> None:
        """Sensor frame, trajectory row, measures, terminations and the next excitations at the current state."""
        sim = self.sim
        h = sim.history
        row = self._row
        if row >= self.n_rows:  # a run longer than max_duration: the tables grow
            self._grow()
        recorder = sim.recorder
        sampling = recorder is not None and sim.time >= recorder.next_time - 1e-9  # (Recorder.sample's test)
        if sampling:  # the outputs of the step just taken: the kernel's controller computes the next ones
            self.applied_reflex_out[:] = self.reflex_out
        if fast:
            self.clock[0] = sim.time
            self.counters[0], self.counters[1] = row, h.count
            self._fast()
        else:
            _after_step(sim.time, row, h.count, self._frame_args, self._control_args)
        h.count += 1
        if sampling:  # the gait states before the controller moved them on: the trajectory row's
            recorder.sample(self.applied_reflex_out, leg_state=self.traj_state[row] if self.has_machine else None)
        self._row = row + 1

    def _bind(self) -> None:
        """The kernel's arguments after the time, the row and the history's frame count: arrays that stay the
        same objects for the whole run (the plant's and the batch's are bound once)."""
        sim = self.sim
        pl = sim.plant
        h = sim.history
        self._frame_args = (sim.running, sim.end_time, pl.qpos, pl.qvel, sim.qacc, pl.xipos, sim.subtree_com,
                            int(sim.root_body), sim.foot_bodies, sim.qpos_adr, sim.dof_adr, pl.contact_out,
                            *self.legs, pl.muscle_out.reshape(pl.nsim, pl.n_muscles, pl.muscle_out.shape[-1]),
                            pl.muscle_table,
                            pl.activation, pl.excitation, pl.limit_out, self.limit_dofs, self.need_limit,
                            *self.buffers, h.frames, h.capacity, SPINDLE_VELOCITY_FACTOR,
                            self.traj_time, self.traj_qpos, self.traj_com, self.traj_state,
                            self.has_measure, self.top_window, self.top_banked, *self.bank, self.gait_first,
                            *self.gait_state, *self.gait_params, *self.effort, *self.variation, *self.step_records,
                            self.machine[2])
        self._control_args = (h.frames, h.capacity, h.dt, pl.xipos, sim.foot_bodies, int(sim.pelvis),
                              self.has_machine, self.n_gates, *self.machine, *self.reflex, self.reflex_out,
                              self.next_excitation)

    def _grow(self):
        n = self.n_rows
        self.traj_time = np.concatenate([self.traj_time, np.zeros(n)])
        for name in ("traj_qpos", "traj_com", "traj_state"):
            a = getattr(self, name)
            setattr(self, name, np.concatenate([a, np.zeros_like(a)]))
        term, prev, contact, final, st, sl, ns, last = self.gait_state
        self.gait_state = (term, prev, contact, final, np.concatenate([st, np.zeros_like(st)], axis=2),
                           np.concatenate([sl, np.zeros_like(sl)], axis=2), ns, last)
        rec_t, rec_grf, rec_cop, rec_mask, rec_n, win = self.step_records
        self.step_records = (*(np.concatenate([a, np.zeros_like(a)], axis=1) for a in (rec_t, rec_grf, rec_cop,
                                                                                       rec_mask)), rec_n, win)
        self.n_rows = 2 * n
        self._bind()
        if self._fast is not None:
            self._bind_fast()

    def finish_run(self) -> None:
        """Hand the run's rows to the Python objects: the trajectory lists and the gait measures' steps."""
        sim = self.sim
        k = self._row
        tr = sim.trajectory
        tr.time.extend(float(t) for t in self.traj_time[:k])
        tr.qpos.extend(self.traj_qpos[:k].copy())
        tr.com.extend(self.traj_com[:k].copy())
        if self.has_machine:
            tr.leg_state.extend(self.traj_state[:k].copy())
        self._row = 0
        if self._fast is not None:
            for (m, *_), started in zip(sim._probed, self.probe_started):
                m._started = bool(started)
        _, _, _, _, st, sl, ns, last = self.gait_state
        for g_i, g in enumerate(self.gaits):
            for s in range(sim.plant.nsim):
                g.steps[s].extend((float(st[g_i, s, j]), float(sl[g_i, s, j])) for j in range(ns[g_i, s]))
            g._compiled_first = bool(self.gait_first[g_i])
        ns[:] = 0
        rec_t, rec_grf, rec_cop, rec_mask, rec_n, _ = self.step_records
        for k, m in enumerate(self.step_measures):
            for j in range(rec_n[k]):
                m.t.append(float(rec_t[k, j]))
                m.grf_y.append(rec_grf[k, j].copy())
                m.cop.append(rec_cop[k, j].copy())
                m.mask.append(rec_mask[k, j].copy())
        rec_n[:] = 0


@njit(cache=True)
def _active(window, t):
    """MeasureRT.active over a chain's window (latest start, earliest stop or 0, disabled)."""
    return window[2] == 0.0 and t >= window[0] and (window[1] == 0.0 or t < window[1])


@njit(cache=True)
def _gait_dist(com, xipos, foot_bodies, s, direction):
    """GaitRT.gait_dist of simulation s: the mean of the two smallest of the centre of mass's and the two feet's
    positions along the direction (two legs)."""
    f0, f1 = foot_bodies[0], foot_bodies[1]
    a = com[s, 0] * direction[0] + com[s, 1] * direction[1] + com[s, 2] * direction[2]
    b = xipos[s, f0, 0] * direction[0] + xipos[s, f0, 1] * direction[1] + xipos[s, f0, 2] * direction[2]
    c = xipos[s, f1, 0] * direction[0] + xipos[s, f1, 1] * direction[1] + xipos[s, f1, 2] * direction[2]
    if a > b:
        a, b = b, a
    if b > c:
        b, c = c, b
    if a > b:
        a, b = b, a
    return (a + b) / 2


@njit(cache=True)
def _effort_value(kind, k, n, idx, u, a, mout, mass, lopt, vmax, fmax, slow, pcsa, volume, weighted, basal,
                  body_mass):
    """EffortRT.effort of effort k (nsim,), the same arithmetic in the same order (row_sum: term by term from 0;
    a power as ``**`` of a float exponent, which is NumPy's)."""
    nsim = u.shape[0]
    m = n[k]
    cols = idx[k, :m]
    if kind == 0:
        return np.full(nsim, body_mass)
    if kind >= 6:
        out = np.zeros(nsim)
        order = 1.0 if kind == 6 else (2.0 if kind == 7 or kind == 10 else 3.0)
        for s in range(nsim):
            acc, vol = 0.0, 0.0
            for j in range(m):
                i = cols[j]
                if kind == 9:
                    acc += mout[s, i, mus.OUT_TENDON_FORCE]
                elif kind >= 10:
                    acc += (mout[s, i, mus.OUT_TENDON_FORCE] / pcsa[k, s, j]) ** order
                elif kind == 6:
                    acc += volume[k, s, j] * a[s, i] if weighted else a[s, i]
                else:
                    acc += volume[k, s, j] * a[s, i] ** order if weighted else a[s, i] ** order
                vol += volume[k, s, j]
            if kind == 9:
                out[s] = 1.0 + acc
            elif kind <= 8 and weighted:
                out[s] = acc / vol
            else:
                out[s] = acc
        return out
    ms = np.ascontiguousarray(mass[k, :, :m])
    sl = np.ascontiguousarray(slow[k, :m])
    if kind == 1:
        return met.wang2012_power(u, a, mout, cols, mus.OUT_NORM_LENGTH, mus.OUT_FIBER_VELOCITY, mus.OUT_TENDON_FORCE,
                                  mus.OUT_ACTIVE_FORCE, ms, sl, basal, met.NO_TERMS)
    uu, aa = np.empty((nsim, m)), np.empty((nsim, m))
    ln, fl, vel, af = np.empty((nsim, m)), np.empty((nsim, m)), np.empty((nsim, m)), np.empty((nsim, m))
    for s in range(nsim):
        for j in range(m):
            i = cols[j]
            uu[s, j], aa[s, j] = u[s, i], a[s, i]
            ln[s, j], fl[s, j] = mout[s, i, mus.OUT_NORM_LENGTH], mout[s, i, mus.OUT_FL]
            vel[s, j], af[s, j] = mout[s, i, mus.OUT_FIBER_VELOCITY], mout[s, i, mus.OUT_ACTIVE_FORCE]
    lo, vm = np.ascontiguousarray(lopt[k, :, :m]), np.ascontiguousarray(vmax[k, :, :m])
    if kind == 2:
        return met.uchida2016_power(uu, aa, ln, fl, vel, af, lo, vm, ms, sl, basal, met.NO_TERMS)
    if kind == 3 or kind == 4:
        return met.umberger_power(uu, aa, ln, fl, vel, af, lo, vm, ms, sl, basal, 2003 if kind == 3 else 2010,
                                  met.NO_TERMS)
    return met.bhargava2004_power(uu, aa, ln, fl, vel, af, np.ascontiguousarray(fmax[k, :, :m]), ms, sl, basal,
                                  met.NO_TERMS)


@njit(cache=True, no_cpython_wrapper=True)  # called only from compiled code
def _after_plant_step(clock, counters, steps, probes, outputs_kernel, force_head, force_tail, frame_kernel,
                      frame_args, control_kernel, control_args):
    """What a control step does after ``Batch.step`` (the fast path of :meth:`CompiledStep.fast_step`), in the
    order of ``Plant.step``, ``BatchSimulation._advance`` and :meth:`CompiledStep.after_step`: the divergence check of
    the simulations just stepped, their ends, the plant's outputs at the new state (a zero-length force step of the
    simulations stepped), the control step's work (_after_step), then the next step's simulations (their mask, ids
    and count) and expected end times.

    clock: (time after the step [s], the step's length nstep * dt [s], the divergence check's tolerance [s], time
    at the step's start [s]); counters: (trajectory row, history frame count, simulations the next step advances),
    the last written here. The probe-fed measures (BatchSimulation._advance) sample before the sensor update.
    outputs_kernel, frame_kernel, control_kernel: the addresses of the compiled code of outputs_at_state,
    _frame_part and _control_part for these arguments (bound_kernel.native_address), called through them so that
    each is compiled once, not again inside the kernel that calls it."""
    t, span, tolerance, t0 = clock[0], clock[1], clock[2], clock[3]
    (next_mask, stepped, ids, diverged, ptime, expected, running, failed, end_time, activation, fiber_length, qvel,
     active, copies) = steps
    (probing, spec, prm, index, contact_out, xpos, xmat, cvel, subtree_com, probe_mask, probe_count, probe_out,
     probed, probe_window, probe_started, probe_total, probe_prev, nstep, dt) = probes
    nsim = running.shape[0]
    for s in range(nsim):
        stepped[s] = next_mask[s]
    flag_diverged(diverged, stepped, ptime, expected, tolerance, activation, fiber_length, qvel)
    if probing:  # the state after the last integration step, then each probe-fed measure's integration steps
        for s in range(nsim):
            probe_mask[s] = stepped[s] and running[s]
        sample_probes(spec, prm, index, contact_out, xpos, xmat, cvel, subtree_com, probe_mask, probe_count,
                      probe_out)
        for k in range(probed.shape[0]):
            probe_started[k] = add_variation(probe_out, probed[k, 0], probed[k, 1], probed[k, 2], nstep, t0, dt,
                                             probe_window[k, 0], probe_window[k, 1], probe_window[k, 2] != 0.0,
                                             probe_mask, probe_started[k], probe_total[k], probe_prev[k])
    for s in range(nsim):  # BatchSimulation._advance: the unstable end at the new time
        if diverged[s] and running[s]:
            failed[s] = True
            running[s] = False
            end_time[s] = t
    # Plant.update_sensors(stepped_only=True), then the control step's work
    call_native(outputs_kernel, (stepped, active) + copies + (force_head, force_tail))
    call_native(frame_kernel, (t, counters[0], counters[1]) + frame_args)  # _after_step's two parts
    call_native(control_kernel, (counters[1] + 1,) + control_args)
    if probing:
        for s in range(nsim):
            probe_count[s] = 0
    counters[2] = _next_step(running, diverged, ptime, span, next_mask, ids, expected)


@njit(cache=True)
def _next_step(running, diverged, ptime, span, mask, ids, expected):
    """What Plant.step computes before its integration steps: the simulations it advances (mask, and their ids in
    order), when each must end (time + span [s]); returns how many it advances."""
    n = step_mask(running, diverged, mask)
    k = 0
    for s in range(mask.shape[0]):
        if mask[s]:
            ids[k] = s
            k += 1
    for s in range(ptime.shape[0]):
        expected[s] = ptime[s] + span
    return n


@njit(cache=True)
def _after_step(t, row, count, frame_args, control_args):
    """One control step's work after the plant's step (see the module's docstring): the sensor frame, the
    trajectory row, the measures and the terminations (_frame_part), then the next excitations (_control_part).
    count: the history's frame count before this step's frame."""
    _frame_part(t, row, count, *frame_args)
    _control_part(count + 1, *control_args)


@njit(cache=True, no_cpython_wrapper=True)  # called only from compiled code
def _control_part(count, frames, capacity, hdt, xipos, foot_bodies, pelvis, has_machine, n_gates, ll_channels,
                  ll_delays, state, stance_th, swing_th, landing_th, late_th, liftoff_th, leg_length, allow_ss,
                  gate_leg, gate_mask, head, tail, target, amin, amax, reflex_out, next_excitation):
    """BatchSimulation.control's fused path: the gait states and gates (states_and_gates), the reflexes, their
    sum per muscle and the clamp (reflex_excitation) into next_excitation, at the history's newest frame."""
    nsim = xipos.shape[0]
    if has_machine:
        gates = np.empty((nsim, n_gates), dtype=np.bool_)
        states_and_gates(frames, count, capacity, (count - 1) * hdt, hdt, ll_channels, ll_delays, xipos,
                         foot_bodies, pelvis, state, stance_th, swing_th, landing_th, late_th, liftoff_th,
                         leg_length, allow_ss, gate_leg, gate_mask, gates)
    else:
        gates = np.empty((nsim, 0), dtype=np.bool_)
    if gates.shape[1] == 0:
        gates = np.ones((nsim, 1), dtype=np.bool_)
    rt.reflex_excitation(frames, count, capacity, hdt, *head, gates, *tail, reflex_out, target, amin, amax,
                         next_excitation)


@njit(cache=True, no_cpython_wrapper=True)  # called only from compiled code
def _frame_part(t, row, count, running, end_time, qpos, qvel, qacc, xipos, subtree_com, root_body, foot_bodies,
                qpos_adr, dof_adr, contact_out, spheres, first, bw, mout, mtable, activation, excitation,
                limit_out, limit_dofs, need_limit, dof_pos, dof_vel, dof_acc, limit, limit_all, grf, cop, raw,
                load, frames, capacity, spindle_factor, traj_time, traj_qpos, traj_com, traj_state, has_measure,
                top_window, top_banked, b_kind, b_source, b_index, b_scale, b_window, b_consts, b_fmax, b_state,
                b_count, gait_first, g_term, g_prev, g_contact, g_final, g_step_t, g_step_len, g_nstep, g_last,
                g_height, g_prm, g_dir, g_window, e_kind, e_idx, e_n, e_mass, e_lopt, e_vmax, e_fmax, e_slow,
                e_pcsa, e_volume, e_weighted, e_basal, e_body_mass, e_consts, e_window, e_integral, e_prev_t,
                e_prev_p, e_first_t, e_extreme, e_count, e_final_x, v_last_x, v_window, rec_t, rec_grf, rec_cop,
                rec_mask, rec_n, rec_window, state):
    """The sensor frame into the history slot of frame ``count``, the trajectory row, the measures' samples and
    the terminations."""
    nsim = qpos.shape[0]
    nd = qpos_adr.shape[0]
    # the frame: coordinates, leg contact (BatchSimulation.inputs, _leg_contact)
    for s in range(nsim):
        for d in range(nd):
            dof_pos[s, d] = qpos[s, qpos_adr[d]]
            dof_vel[s, d] = qvel[s, dof_adr[d]]
            dof_acc[s, d] = qacc[s, dof_adr[d]]
    leg_contact(contact_out, spheres, first, bw, grf, cop, raw, load)
    # the sensor frame (BatchSimulation._record, controllers.compile.sensor_frame)
    write_sensor_frame(mout[:, :, mus.OUT_NORM_LENGTH], mout[:, :, mus.OUT_FIBER_VELOCITY], mtable[:, :, mus.LOPT],
                       mout[:, :, mus.OUT_TENDON_FORCE], mtable[:, :, mus.FMAX], activation, dof_pos, dof_vel,
                       dof_acc, load, spindle_factor, frames[count % capacity])
    # the trajectory row
    traj_time[row] = t
    for s in range(nsim):
        for q in range(qpos.shape[1]):
            traj_qpos[row, s, q] = qpos[s, q]
        for c in range(3):
            traj_com[row, s, c] = subtree_com[s, root_body, c]
        for i in range(traj_state.shape[2]):
            traj_state[row, s, i] = state[s, i]
    # the measures (BatchSimulation.update_measures)
    if has_measure and _active(top_window, t):
        if b_kind.shape[0] > 0:
            if need_limit:
                limit_all[:] = 0.0
                add_by_column(limit_out, limit_dofs, limit_all)
                for s in range(nsim):
                    for d in range(nd):
                        limit[s, d] = limit_all[s, dof_adr[d]]
            _bank_rows(t, running, b_kind, b_source, b_index, b_scale, b_window, b_consts, b_fmax, b_state, b_count,
                       dof_pos, dof_vel, dof_acc, limit, excitation, activation, mout, load)
        if not top_banked:
            terminate = np.zeros(nsim, dtype=np.bool_)
            new = np.empty(nsim, dtype=np.bool_)
            term_g = np.empty(nsim, dtype=np.bool_)
            com = subtree_com[:, root_body]
            for g in range(g_term.shape[0]):
                if not _active(g_window[g], t):
                    continue
                gait_update(t, com, load, running, g_height[g], g_prm[g, 0], g_prm[g, 1], g_term[g],
                            g_contact[g], term_g, new)
                for s in range(nsim):
                    terminate[s] = terminate[s] or term_g[s]
                if gait_first[g]:
                    gait_first[g] = False
                    continue
                for s in range(nsim):
                    if new[s] and running[s] and not term_g[s]:
                        if t - g_last[g, s] > g_prm[g, 2]:
                            dist = _gait_dist(com, xipos, foot_bodies, s, g_dir[g])
                            k = g_nstep[g, s]
                            g_step_t[g, s, k] = t
                            g_step_len[g, s, k] = dist - g_prev[g, s]
                            g_prev[g, s] = dist
                            g_nstep[g, s] = k + 1
                            g_last[g, s] = t
            for e in range(e_kind.shape[0]):
                if not _active(e_window[e], t):
                    continue
                v = _effort_value(e_kind[e], e, e_n, e_idx, excitation, activation, mout, e_mass, e_lopt, e_vmax,
                                  e_fmax, e_slow, e_pcsa, e_volume, e_weighted[e], e_basal[e], e_body_mass[e])
                penalty_add(t, v, running, e_consts[e, 0], e_consts[e, 1], e_consts[e, 2], e_consts[e, 3], 0,
                            e_integral[e], e_prev_t[e], e_prev_p[e], e_first_t[e], e_extreme[e], e_count[e])
            for k in range(rec_t.shape[0]):  # StepRT.update: the samples its gait cycles are found from
                if not _active(rec_window[k], t):
                    continue
                n = rec_n[k]
                rec_t[k, n] = t
                for s in range(nsim):
                    rec_mask[k, n, s] = running[s]
                    for i in range(grf.shape[1]):
                        rec_grf[k, n, s, i] = grf[s, i, 1]
                        for c in range(3):
                            rec_cop[k, n, s, i, c] = cop[s, i, c]
                rec_n[k] = n + 1
            for k in range(v_last_x.shape[0]):
                if not _active(v_window[k], t):
                    continue
                for s in range(nsim):
                    if running[s]:
                        v_last_x[k, s] = subtree_com[s, root_body, 0]
            any_term = False
            for s in range(nsim):
                terminate[s] = terminate[s] and running[s]
                any_term = any_term or terminate[s]
            if any_term:
                for s in range(nsim):
                    if not terminate[s]:
                        continue
                    end_time[s] = t
                    for g in range(g_term.shape[0]):
                        g_final[g, s] = _gait_dist(com, xipos, foot_bodies, s, g_dir[g])
                    for e in range(e_kind.shape[0]):
                        e_final_x[e, s] = subtree_com[s, root_body, 0]
                    running[s] = False


from scone_py.measures.bank import bank_add as _bank_rows  # noqa: E402
from scone_py.measures.gait import gait_update  # noqa: E402
from scone_py.plant.kernels import flag_diverged, outputs_at_state, step_mask  # noqa: E402
from scone_py.plant.probes import add_variation, sample_probes  # noqa: E402
from scone_py.simulation.bound_kernel import call_native  # noqa: E402
