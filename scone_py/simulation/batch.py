"""Closed-loop simulation of a scenario for a batch of parameter vectors: plant + reflex controller in lockstep.

SCONE's control loop (``ModelOpenSim3::AdvanceSimulationTo``), per control step of ``fixed_control_step_size``:
controllers compute the excitations from the delayed sensor history; the plant integrates the step with the
excitations held; a new sensor frame is recorded at the new time. Before the first step the muscles are equilibrated
and the first frame is recorded at t = 0. Gait states are updated at the start of every control step.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from scone_py.controllers.compile import compile_controller, sensor_frame
from scone_py.controllers.runtime import SensorHistory, clamp_excitation
from scone_py.core.errors import SconeError
from scone_py.model import muscles as mus
from scone_py.plant.compile import compile_model, hyfydy_activation_rates
from scone_py.plant.plant import Plant
from scone_py.scenario.load import load_scenario
from scone_py.simulation.legs import leg_contact


@dataclass
class Trajectory:
    """Recorded channels, one row per control step (time first)."""

    time: list = field(default_factory=list)
    qpos: list = field(default_factory=list)
    leg_state: list = field(default_factory=list)
    com: list = field(default_factory=list)

    def arrays(self):
        return {k: np.array(v) for k, v in self.__dict__.items()}


def _check_one_plant(models: list, block) -> None:
    """The simulations of a batch share one MuJoCo model: only the muscle table may differ between them."""
    first = models[0]
    curves = lambda pm: [t for t in pm.curve_tables()[:2]] if any(c is not None for c in pm.millard) else None
    first_curves = curves(first)
    for other in models[1:]:
        oc = curves(other)
        same_curves = (oc is None and first_curves is None) or (
            oc is not None and first_curves is not None and all(a.shape == b.shape and np.array_equal(a, b)
                                                                  for a, b in zip(oc, first_curves)))
        same = (same_curves and len(other.limit_forces) == len(first.limit_forces)
                and all(np.array_equal(a.params, b.params) for a, b in zip(other.limit_forces, first.limit_forces))
                and np.array_equal(other.mj.body_mass, first.mj.body_mass)
                and all(a.radius == b.radius and np.array_equal(a.params, b.params)
                        for a, b in zip(other.spheres, first.spheres)))
        if not same:
            raise SconeError("optimised Properties of curves, limit forces, foot contact or segment masses differ "
                             "between the "
                             "simulations of a batch; scone-py optimises muscle table properties (max_isometric_force, "
                             "optimal_fiber_length, tendon_slack_length, pennation_angle, max_contraction_velocity, "
                             "minimum_activation) only", block.node.key_loc,
                             "give the other Properties fixed values (no ~ std)")


def _robustness_trials(scenario) -> int:
    objective = scenario.objective
    trials = int(objective.settings.robustness_trials or 0)
    if trials < 0:
        raise SconeError(f"robustness_trials must be 0 or more, not {trials}",
                         objective.child_node("robustness_trials").loc)
    return trials


#: robustness copy k draws its perturbations from numpy's default_rng([ROBUSTNESS_SEED, k]) (a stream of its own:
#: not the seeds 0, 1, ... that the shipped-gait noise trials of the tests draw from)
ROBUSTNESS_SEED = 20261215


def _scaled(values: dict[str, float], params, factors, clip: bool) -> dict[str, float]:
    """``values`` with each parameter of ``params`` but the initial-state offsets (``*.offset``) times its factor
    (clipped to the parameter's range if ``clip``)."""
    out = dict(values)
    for p, f in zip(params, factors):
        if p.name in out and not p.name.endswith(".offset"):
            out[p.name] = float(min(max(out[p.name] * f, p.min), p.max)) if clip else out[p.name] * f
    return out


def robustness_copies(scenario, values: list[dict[str, float]], trials: int) -> list[dict[str, float]]:
    """The perturbed copies k = 1 .. trials of each parameter set (copy-major): every parameter except the
    initial-state offsets (``*.offset``) times (1 + noise N(0, 1)), one draw per parameter from the generator
    default_rng([ROBUSTNESS_SEED, k]) (``robustness_draws = shared``) or default_rng([ROBUSTNESS_SEED, k, h]) with h
    the set's ``values_hash`` (``per_parameter_set``), clipped to the parameter's range."""
    objective = scenario.objective
    noise = float(objective.settings.robustness_noise)
    if noise < 0:
        raise SconeError(f"robustness_noise must be 0 or more, not {noise:g}",
                         objective.child_node("robustness_noise").loc)
    params = list(scenario.params)
    per_set = objective.settings.robustness_draws == "per_parameter_set"
    out = []
    for k in range(1, trials + 1):
        for v in values:
            seed = [ROBUSTNESS_SEED, k, values_hash(v, params)] if per_set else [ROBUSTNESS_SEED, k]
            factors = 1.0 + noise * np.random.default_rng(seed).standard_normal(len(params))
            out.append(_scaled(v, params, factors, clip=True))
    return out


def values_hash(values: dict[str, float], params) -> int:
    """A 63-bit hash of a parameter set's values in the scenario's parameter order (their float64 bytes; a missing
    name counts as NaN): equal values give equal hashes on every platform."""
    data = np.array([values.get(p.name, np.nan) for p in params], dtype="<f8").tobytes()
    return int.from_bytes(hashlib.blake2b(data, digest_size=8).digest(), "little") >> 1


def noise_trials(scenario, values: dict[str, float], trials: int, noise: float = 0.005,
                 first_seed: int = 0) -> list[dict[str, float]]:
    """A robustness check's parameter sets: ``trials`` copies of ``values`` (name -> value) in which every parameter
    except the initial-state offsets (``*.offset``) is multiplied by (1 + noise N(0, 1)), not clipped. Trial k draws
    from ``numpy.random.default_rng(first_seed + k)``, one normal per perturbed parameter in the scenario's
    parameter order; these streams are apart from the objective's ``robustness_trials`` copies (ROBUSTNESS_SEED)."""
    if trials < 1 or noise < 0:
        raise SconeError(f"noise trials need trials >= 1 and noise >= 0, not {trials} and {noise:g}", None,
                         "pass --noise-trials 1 or more and --noise 0 or more")
    params = list(scenario.params)
    moved = [i for i, p in enumerate(params) if p.name in values and not p.name.endswith(".offset")]
    out = []
    for k in range(trials):
        factors = np.ones(len(params))
        factors[moved] = 1.0 + noise * np.random.default_rng(first_seed + k).standard_normal(len(moved))
        out.append(_scaled(values, params, factors, clip=False))
    return out


class BatchSimulation:
    """``len(values)`` simulations of a scenario, one per parameter-value dict (name -> value)."""

    def __init__(self, scenario_file: str | Path, values: list[dict[str, float]], nthread: int = 1,
                 integration_step: float | None = None, record: float | None = None,
                 overrides: list[str] | None = None, copies: bool = True, probes: bool = True,
                 bank: bool = True, fused_control: bool = True, compiled_step: bool = True):
        """``record``: sample SCONE's channels (``scone_py.simulation.recording``) at this frequency [Hz] into
        ``self.recorder``; None records only the coordinates in ``self.trajectory``. ``copies=False`` simulates
        only the given sets, without the objective's ``robustness_trials`` copies. ``probes=False`` samples the
        integration-rate measures from Python after every integration step (the readable reference of the plant's
        probes; slower, the same numbers). ``bank=False`` lets every measure sample its own range penalties each
        control step (the readable reference of ``scone_py.measures.bank``; slower, the same numbers).
        ``fused_control=False`` runs the controller's steps one call each (the gait states, the gates, the reflexes,
        their sum, the clamp), the readable reference of its fused kernels; the same numbers. ``compiled_step=False``
        runs each control step's work after the plant's step (sensor frame, trajectory, measures, terminations, the
        next excitations) as Python calls, the readable reference of ``scone_py.simulation.compiled_step``, which
        does it in one compiled call where the scenario allows (``compiled_step_reason`` says why not); the same
        numbers."""
        self.use_probes = bool(probes)
        self.use_compiled_step = bool(compiled_step)
        #: the compiled step (made at the first run), or None
        self._compiled = None
        #: why the control steps run as Python calls (None while undecided or when they run compiled)
        self.compiled_step_reason: str | None = None
        self._excitation_ready = False  # the compiled step has computed the next control step's excitations
        #: whether run() may take the compiled step's fast path (CompiledStep.fast_step: one Batch.step and one bound
        #: kernel call per control step); the same numbers as without it
        self.use_fast_path = True
        self._fast_run = False
        #: whether the last run() took the fast path
        self.ran_fast_path = False
        self._bank = None
        self.fused_control = bool(fused_control)
        self._plain_reflexes = None
        #: (measure, first column, width, lag) of each measure fed from the plant's probes
        self._probed: list = []
        # what the measures read beyond the default frame: all until the measures are built and say (the limit
        # moments are read while they are being built)
        self._needs_limit_torque, self._needs_muscle_moment, self._needs_com_velocity = True, False, False
        self._inputs_cache = None  # (frame and what is read, the measures' Inputs of that frame)
        self._body_queries = _weak_methods(self, ("body_point", "body_com_offset", "body_rotation"))
        # made on first use (None until then)
        self._body_ids = None
        self._gate_since = None
        self._leg_load_read = None
        self._leg_sphere_lists = None
        self._leg_sphere_table = None
        self._body_sensor_table = None  # the body reflexes' sensors (_body_sensors)
        #: what scripts have pushed the bodies with (nsim, slots, 6), where the model allows external forces
        self.script_external = None
        self.external_slots: dict[str, int] = {}  # body -> its external-force slot (scripts)
        self._xmat = None
        self._xpos = None
        values = list(values)
        first = load_scenario(scenario_file, overrides=overrides, values=values[0] if values else None)
        #: parameter sets given; with robustness_trials, the batch also simulates each one's perturbed copies
        #: (simulation k * n_candidates + i is copy k of set i; copy 0 is the set itself)
        self.n_candidates = len(values)
        self.robustness_trials = _robustness_trials(first) if copies else 0
        if self.robustness_trials and values:
            values = values + robustness_copies(first, values, self.robustness_trials)
        self.scenarios = [first] + [load_scenario(scenario_file, overrides=overrides, values=v) for v in values[1:]]
        sc0 = self.scenarios[0]
        objective, model, controller = sc0.objective, sc0.model, sc0.controller
        self.max_duration = float(objective.settings.max_duration)
        self.control_step = float(model.settings.fixed_control_step_size)
        compiled = [compile_model(sc.model) for sc in self.scenarios]
        pm = compiled[0][0]
        #: what building the plant and its initial state found (initial_load not met, keys without effect)
        self.warnings = list(compiled[0][1].warnings)
        _check_one_plant([c[0] for c in compiled], model)
        nsim = len(values)
        form = model.settings.activation_dynamics
        if not form:
            hyfydy = model.type_name == "ModelHyfydy" and not model.settings.use_opensim_activation_dynamics
            form = "hyfydy" if hyfydy else "opensim"
        from scone_py.devices.compile import compile_devices

        devices = compile_devices([sc.model for sc in self.scenarios], pm)
        if integration_step is None and model.settings.integration_step:
            integration_step = float(model.settings.integration_step)
            if integration_step <= 0:
                raise SconeError("integration_step must be positive", model.child_node("integration_step").loc)
        if integration_step is None:
            from scone_py.plant.compile import default_integration_step

            integration_step = default_integration_step(model)
        self.plant = Plant(pm, nsim=nsim, nthread=nthread, dt=integration_step,
                           opensim_activation=form != "hyfydy", opensim3_activation=form == "opensim3",
                           hyfydy_rates=hyfydy_activation_rates(model) if model.type_name == "ModelHyfydy" else None,
                           devices=devices,
                           muscle_params=np.stack([c[0].muscle_params for c in compiled]))
        steps = self.control_step / self.plant.dt
        if abs(steps - round(steps)) > 1e-9:
            raise SconeError(f"fixed_control_step_size {self.control_step:g} s is not a multiple of the integration "
                             f"step {self.plant.dt:g} s", model.child_node("fixed_control_step_size").loc)
        self.substeps = int(round(steps))
        self.model_block = model
        names = model.names
        legs = names.legs(model.settings.leg_upper_body)
        self.legs = legs
        mj = pm.mj
        import mujoco

        body = lambda n: mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, n)
        self.foot_bodies = np.array([body(leg.foot_body) for leg in legs], dtype=np.int64)
        self.pelvis = body(names.body_parents.get(legs[0].upper_body, "pelvis")) if legs else 0
        self.leg_forces = [self.plant.force_names.index(f"{model.settings.leg_contact_force}_{leg.side}")
                           for leg in legs]
        lengths = []
        for leg in legs:
            chain, b = [], leg.foot_body
            while b and b != leg.upper_body:
                chain.append(b)
                b = names.body_parents.get(b, "")
            chain.append(leg.upper_body)
            origins = [mj.body_pos[body(c)] for c in chain[:-1]]
            lengths.append(float(sum(np.linalg.norm(o) for o in origins)))
        self.leg_lengths = np.array(lengths)
        self.dofs = [mj.joint(i).name for i in range(mj.njnt)]
        self.qpos_adr = np.array([mj.jnt_qposadr[i] for i in range(mj.njnt)])
        self.dof_adr = np.array([mj.jnt_dofadr[i] for i in range(mj.njnt)])
        # every coordinate in model order (hinges and slides only): the columns are the arrays themselves
        self._qpos_all = bool(np.array_equal(self.qpos_adr, np.arange(mj.nq)))
        self._dof_all = bool(np.array_equal(self.dof_adr, np.arange(mj.nv)))
        self.controller = None
        self.pushed_bodies: list[str] = []
        if controller is not None:
            trees = [sc.controller for sc in self.scenarios]
            self.controller = compile_controller(trees, pm.muscles, pm.muscle_params, self.dofs, legs,
                                                 self.leg_lengths, self.control_step, self.max_duration,
                                                 [[sc.params.try_get(p.name) for p in sc.params]
                                                  for sc in self.scenarios], [mo.name for mo in pm.motors])
            if self.controller.perturbations is not None:
                self._enable_external_forces(model, self.controller.pushed_bodies, body)
        self.delay_scale = np.array([float(sc.model.settings.sensor_delay_scaling_factor)
                                     for sc in self.scenarios])[:, None]
        self.amin = self.plant.muscle_table[:, :, mus.AMIN]
        self.amax = np.array([float(sc.model.settings.max_muscle_activation) for sc in self.scenarios])[:, None]
        self.bw = pm.mass * abs(mj.opt.gravity[1])
        self.qacc = self.plant.batch.bind("qacc")
        qpos = np.stack([c[1].qpos for c in compiled])
        qvel = np.stack([c[1].qvel for c in compiled])
        act = np.stack([c[1].activation for c in compiled])
        self.plant.set_state(qpos=qpos, qvel=qvel, activation=act)
        self.time = 0.0
        max_delay = (self.controller.max_delay if self.controller else 0.0) * float(self.delay_scale.max())
        nch = self.controller.channels.size if self.controller else 1
        self.history = SensorHistory(nsim, nch, self.control_step, max_delay)
        self.trajectory = Trajectory()
        self.recorder = None
        self._reflex_out = None
        self._frame = 0  # number of frames recorded (the cache key of per-state quantities)
        self._grf_cop = None
        self.subtree_com = self.plant.batch.bind("subtree_com")
        self.root_body = int(mj.jnt_bodyid[0]) if mj.njnt else 1
        self.rotational = [mj.jnt_type[i] == mujoco.mjtJoint.mjJNT_HINGE for i in range(mj.njnt)]
        self.running = np.ones(nsim, dtype=bool)
        #: simulations that became numerically unstable (an evaluation error in SCONE's terms, see errors())
        self.failed = np.zeros(nsim, dtype=bool)
        self.end_time = np.full(nsim, self.max_duration)
        self._bind_scripts()
        self._initialize_activations(np.array([c[1].activations_from_controller for c in compiled]),
                                     np.array([float(sc.model.settings.initial_equilibration_activation)
                                               for sc in self.scenarios]))
        if record:
            from scone_py.simulation.recording import Recorder

            self.recorder = Recorder(self, record)
        self._record()
        measure = next((c for c in objective.children if c.category == "Measure"), None)
        self.measure = None
        if measure is not None:
            from scone_py.measures.build import build_measure

            self.measure = build_measure(measure, nsim, self.inputs(), self.plant.muscle_table, pm.muscles, self.dofs,
                                         self.rotational, pm.mass, per_simulation=self._per_simulation(
                                             [next(c for c in sc.objective.children if c.category == "Measure")
                                              for sc in self.scenarios]))
            from scone_py.measures.base import walk

            self._needs_muscle_moment = any(m.needs_muscle_moment for m in walk(self.measure))
            self._needs_com_velocity = any(m.needs_com_velocity for m in walk(self.measure))
            self._needs_limit_torque = any(m.needs_limit_torque for m in walk(self.measure))
            self._add_substep_measures()
            if bank:
                from scone_py.measures.bank import bank_measures

                self._bank = bank_measures(self.measure, nsim)

    @staticmethod
    def _per_simulation(roots: list):
        """comp -> [the same component in each simulation's tree], for trees of the same structure."""
        table: dict[int, list] = {}

        def visit(nodes):
            table[id(nodes[0])] = nodes
            for kids in zip(*(n.children for n in nodes)):
                visit(list(kids))

        visit(roots)
        return lambda comp: table[id(comp)]

    def _bind_scripts(self) -> None:
        """Every script of the controllers and measures reads its own simulation's state from now on; the
        actuator inputs the controller scripts add go to ``script_inputs``."""
        from scone_py.simulation.scripting import ScriptState

        self.script_inputs = np.zeros_like(self.plant.excitation)
        self.scripts: list[list] = []  # per script block, each simulation's Script
        table = self._per_simulation([sc.objective for sc in self.scenarios])
        stack = [self.scenarios[0].objective]
        while stack:  # depth first, in the scenario's order
            comp = stack.pop()
            stack.extend(reversed(comp.children))
            if getattr(comp, "script", None) is not None:
                self.scripts.append([c.script for c in table(comp)])
        if not self.scripts:
            return
        self._script_force_slots()
        states = [ScriptState(self, s, self.script_inputs) for s in range(self.plant.nsim)]
        for per_sim in self.scripts:
            for script, state in zip(per_sim, states):
                script.model.bind(state)
        c = self.controller
        for k in (c.scripts if c is not None else []):  # each ScriptController's reflexes, for its control parameters
            for s, script in enumerate(k.scripts):
                script.extra_args[0].bind(c, s, k.rows, k.children)

    def _script_force_slots(self) -> None:
        """Scripts may push any body (``body:add_external_force``, ``add_external_moment``): where the model
        allows external forces, every body gets an external-force slot (a pushed body keeps its
        PerturbationController's point, the others act at their origin), and ``script_external`` (nsim, slots, 6)
        holds what the scripts have added, which stays until they add its opposite (SCONE's rule)."""
        import mujoco

        from scone_py.plant.compile import OPENSIM_MODELS

        model = self.model_block
        if model.type_name not in OPENSIM_MODELS and not model.settings.enable_external_forces:
            self.script_external = None  # scripts that push get SCONE's error (ScriptState.add_external)
            return
        mj = self.plant.model.mj
        names = [mj.body(b).name for b in range(1, mj.nbody)]
        slots = list(self.pushed_bodies) + [n for n in names if n not in self.pushed_bodies]
        points = [tuple(self.plant.ext_point[i]) for i in range(len(self.pushed_bodies))]
        points += [(0.0, 0.0, 0.0)] * (len(slots) - len(points))
        self.plant.set_external_forces([mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, n) for n in slots], points)
        self.external_slots = {n: i for i, n in enumerate(slots)}
        self.script_external = np.zeros((self.plant.nsim, len(slots), 6))

    def _apply_external_forces(self) -> None:
        """The plant's external forces now: the pushes acting from this time on plus what scripts have added."""
        pl, c = self.plant, self.controller
        if pl.external_force.shape[1] == 0:
            return
        out = np.zeros_like(pl.external_force)
        if c is not None and c.perturbations is not None:
            out[:, :len(self.pushed_bodies)] = c.perturbations.forces(self.time)
        if self.script_external is not None:
            out += self.script_external
        pl.external_force[:] = out

    def _run_controller_scripts(self) -> None:
        """Each ScriptController's update() for every running simulation in its window; a script that returns true
        ends its simulation (SCONE's ComputeControls result)."""
        self.script_inputs[:] = 0.0
        t = self.time
        first = t <= 0.0  # SCONE's Model::UpdateControlValues: GetTime() > 0 or not
        for k in self.controller.scripts:
            on = (k.window[:, 0] <= t + 1e-12) & (t + 1e-12 < k.window[:, 1]) & self.running
            for s in np.flatnonzero(self.running):
                script = k.scripts[s]
                lines = script.model.delays if script.model is not None else None
                if lines is not None and (lines.sensors or lines.actuators):
                    lines.before_update(script.model.state(), first)
                if on[s] and script.update(t):
                    self.running[s] = False
                    self.end_time[s] = t
                if lines is not None and (lines.sensors or lines.actuators):
                    lines.after_update(script.model.state(), first)

    def _enable_external_forces(self, model, pushed: list, body_id) -> None:
        """External-force slots on the pushed bodies; SCONE's Hyfydy models need enable_external_forces = 1 (its
        OpenSim models turn it on by themselves)."""
        from scone_py.plant.compile import OPENSIM_MODELS

        if model.type_name not in OPENSIM_MODELS and not model.settings.enable_external_forces:
            comp = pushed[0][2]
            raise SconeError("external forces are not enabled for this model", comp.node.key_loc,
                             f"add enable_external_forces = 1 to the {model.type_name} block (SCONE needs it too)")
        ids = []
        for name, _, comp in pushed:
            b = body_id(name)
            if b < 0:
                raise SconeError(f"PerturbationController: the plant has no body '{name}'", comp.node.key_loc)
            ids.append(b)
        self.plant.set_external_forces(ids, [p for _, p, _ in pushed])
        #: the names of the pushed bodies, per external-force slot (the recorded <body>.external_force_* channels)
        self.pushed_bodies = [name for name, _, _ in pushed]

    def _initialize_activations(self, from_controller: np.ndarray, equilibration_activation: np.ndarray) -> None:
        """SCONE's muscle initialisation (``ModelOpenSim3::InitializeController``) for the simulations flagged in
        ``from_controller``: equilibrate the muscles at ``equilibration_activation``, sample the sensors, compute
        the controls at t = 0, set each activation to its muscle's excitation and equilibrate again. The sensor
        history then starts afresh; the gait state machine keeps the leg states of this first update, as SCONE's
        does (and updates them again in the first control step)."""
        if self.controller is None or not from_controller.any():
            return
        pl = self.plant
        kept = pl.activation.copy()
        pl.set_state(activation=np.where(from_controller[:, None], equilibration_activation[:, None], kept))
        self._record()
        u = self.control()
        pl.set_state(activation=np.where(from_controller[:, None], u, kept))
        self.history.clear()
        self.trajectory = Trajectory()
        self._reflex_out = None
        if self._gate_since is not None:
            del self._gate_since, self._gate_was

    def _add_substep_measures(self) -> None:
        """Measures that integrate over every integration step: the legs' GRF and a body point's velocity are the
        plant's probes, sampled inside its step (scone_py.plant.probes; a Python hook per integration step with
        ``probes=False``, the reference); the joint loads are a Python hook."""
        from scone_py.measures.base import SubstepInput, walk
        from scone_py.plant import probes

        spec, prm, index = [], [], []
        for m in walk(self.measure):
            need = m.substep_input
            if need in (SubstepInput.GRF, SubstepInput.HEAD) and self.use_probes:
                column = 2 * len(spec)
                if need is SubstepInput.GRF:  # per leg x and y [BW]; sample j is the contact of step j + 1's hook
                    for leg in self._leg_spheres:
                        spec.append((probes.GRF_XY, len(index), len(index) + len(leg), 2 * len(spec)))
                        prm.append((float(self.bw), 0.0, 0.0, 0.0))
                        index.extend(leg)
                    self._probed.append((m, column, 2 * len(self._leg_spheres), 1))
                else:  # the point's x and y velocity [m/s] after each integration step
                    import mujoco

                    mj = self.plant.model.mj
                    b = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, m.body)
                    spec.append((probes.POINT_VELOCITY_XY, b, int(mj.body_rootid[b]), column))
                    prm.append((*np.asarray(m.point, dtype=float), 0.0))
                    self._probed.append((m, column, 2, 0))
                continue
            if need is SubstepInput.GRF:
                def grf_hook(k, mask, m=m):
                    xy = self._leg_contact()[2][..., :2].reshape(self.plant.nsim, -1)  # x, y per leg
                    m.substep(self.time + k * self.plant.dt, xy / self.bw, mask & self.running)
                self.plant.substep_hooks.append(grf_hook)
            elif need is SubstepInput.JOINT_LOAD:
                m.setup(self.plant, self.bw)
                cvel = self.plant.batch.bind("cvel")

                def load_hook(k, mask, m=m, cvel=cvel):
                    m.substep(k, self.substeps, self.plant, self.subtree_com, cvel, self.plant.dt,
                              mask & self.running)
                self.plant.substep_hooks.append(load_hook)
            elif need is SubstepInput.HEAD:
                def head_hook(k, mask, m=m):
                    _, vel, _ = self.body_point(m.body, m.point)
                    m.substep(self.time + k * self.plant.dt, vel[:, :2], mask & self.running)
                self.plant.substep_hooks.append(head_hook)
        if spec:
            self.plant.set_probes(np.array(spec), np.array(prm), np.array(index), self.substeps + 1)

    # -- sensors ----------------------------------------------------------------------------------------------------
    def leg_load(self) -> np.ndarray:
        """Per simulation and leg: the norm of the leg's ground reaction force [body weight] at the current state
        (computed once per frame with leg_grf_cop; do not modify the array)."""
        self.leg_grf_cop()
        return self._grf_cop[4]

    @property
    def _leg_spheres(self) -> list[list[int]]:
        """Per leg, its contact spheres (indices into the plant's spheres) in model order."""
        if self._leg_sphere_lists is None:
            pl = self.plant
            names = pl.force_names
            forces = [s.force for s in pl.model.spheres]
            self._leg_sphere_lists = [[k for k, f in enumerate(forces) if f == names[fi]] for fi in self.leg_forces]
        return self._leg_sphere_lists

    def _leg_spheres_table(self) -> tuple[np.ndarray, np.ndarray]:
        """The legs' spheres flat, and where each leg's start (leg_contact's spheres and first)."""
        if self._leg_sphere_table is None:
            per_leg = self._leg_spheres
            self._leg_sphere_table = (np.array([k for leg in per_leg for k in leg], dtype=np.int64),
                                      np.cumsum([0] + [len(leg) for leg in per_leg]).astype(np.int64))
        return self._leg_sphere_table

    def leg_grf_cop(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per simulation and leg at the current state (computed once per frame): the ground reaction force [body
        weight] (nsim, nlegs, 3), its centre of pressure [m] (nsim, nlegs, 3; zero without load) and the force
        [N]."""
        if self._grf_cop is not None and self._grf_cop[0] == self._frame:
            return self._grf_cop[1:4]
        self._grf_cop = (self._frame, *self._leg_contact())
        return self._grf_cop[1:4]

    def _leg_contact(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """leg_contact at the current contact outputs: grf [body weight], cop [m], raw force [N], load [body weight]."""
        shape = (self.plant.nsim, len(self.legs))
        grf, cop, raw, load = np.empty(shape + (3,)), np.empty(shape + (3,)), np.empty(shape + (3,)), np.empty(shape)
        spheres, first = self._leg_spheres_table()
        leg_contact(self.plant.contact_out, spheres, first, float(self.bw), grf, cop, raw, load)
        return grf, cop, raw, load

    def body_point(self, body: str, offset: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World position [m], velocity [m/s] of the point ``offset`` (body frame) of ``body``, and the body's
        angular velocity [rad/s], each (nsim, 3), from MuJoCo's velocity stage (cvel is the spatial velocity about
        the subtree centre of mass of the body's tree root)."""
        import mujoco

        mj = self.plant.model.mj
        if self._body_ids is None:
            self._body_ids = {}
        b = self._body_ids.get(body)
        if b is None:
            b = self._body_ids[body] = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, body)
        if self._xpos is None:
            batch = self.plant.batch
            self._xpos, self._xmat, self._cvel = batch.bind("xpos"), batch.bind("xmat"), batch.bind("cvel")
        R = self._xmat[:, b].reshape(-1, 3, 3)
        o = np.asarray(offset, dtype=float)
        p = self._xpos[:, b] + R[:, :, 0] * o[0] + R[:, :, 1] * o[1] + R[:, :, 2] * o[2]  # term by term
        root = int(mj.body_rootid[b])
        w, v0 = self._cvel[:, b, :3], self._cvel[:, b, 3:]
        r = p - self.subtree_com[:, root]
        vel = v0 + np.cross(w, r)
        return p, vel, w.copy()

    def body_rotation(self, body: str) -> np.ndarray:
        """(nsim, 3, 3) rotation matrices of a body's frame (body to world)."""
        import mujoco

        mj = self.plant.model.mj
        if self._xmat is None:
            self._xpos, self._xmat, self._cvel = (self.plant.batch.bind(k) for k in ("xpos", "xmat", "cvel"))
        b = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, body)
        return self._xmat[:, b].reshape(-1, 3, 3).copy()

    def body_com_offset(self, body: str) -> np.ndarray:
        """A body's centre of mass in its own frame [m]."""
        import mujoco

        mj = self.plant.model.mj
        return mj.body_ipos[mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, body)].copy()

    def com_velocity(self) -> np.ndarray:
        """Velocity of the model's centre of mass (nsim, 3) [m/s]: the mass-weighted velocities of the bodies'
        centres of mass, from MuJoCo's velocity stage."""
        mj = self.plant.model.mj
        if self._xpos is None:
            batch = self.plant.batch
            self._xpos, self._xmat, self._cvel = batch.bind("xpos"), batch.bind("xmat"), batch.bind("cvel")
        xipos = self.plant.xipos
        roots = mj.body_rootid
        out = np.zeros((self.plant.nsim, 3))
        for b in range(1, mj.nbody):  # body by body: each simulation's sum is independent of the batch
            w, v0 = self._cvel[:, b, :3], self._cvel[:, b, 3:]
            out += mj.body_mass[b] * (v0 + np.cross(w, xipos[:, b] - self.subtree_com[:, roots[b]]))
        return out / float(mj.body_mass[1:].sum())

    def sagittal_pos(self) -> np.ndarray:
        x = self.plant.xipos
        return x[:, self.foot_bodies, 0] - x[:, self.pelvis, 0][:, None]

    def _record(self) -> None:
        pl = self.plant
        self._apply_external_forces()  # the pushes acting from now on (in xfrc_applied too)
        pl.update_sensors(stepped_only=True)
        self._frame += 1
        if self.controller is not None:
            P = pl.muscle_table
            sensor_frame(self.controller.channels, pl.muscle_channel(mus.OUT_NORM_LENGTH),
                         pl.muscle_channel(mus.OUT_FIBER_VELOCITY), P[:, :, mus.LOPT], pl.tendon_force,
                         P[:, :, mus.FMAX], pl.activation, self._at_qpos(pl.qpos), self._at_dof(pl.qvel),
                         self._at_dof(self.qacc), self.leg_load(), out=self.history.next_slot())
            if self.controller.channels.body_sensors:
                self._body_sensors(self.history.next_slot())
            self.history.commit()
        if self.recorder is not None:
            self.recorder.sample(self._reflex_out)
        tr = self.trajectory
        tr.time.append(self.time)
        tr.qpos.append(pl.qpos.copy())
        tr.com.append(self.subtree_com[:, self.root_body].copy())
        if self.controller is not None and self.controller.machine is not None:
            tr.leg_state.append(self.controller.machine.state.copy())

    def _body_sensors(self, frame: np.ndarray) -> None:
        """The body reflexes' sensor channels into a history frame (nsim, channels), all sensors at once: per point
        sensor the point's world position and velocity along its direction [m, m/s]; per orientation sensor the
        body's YZX Euler angle about its axis [rad] (for z: asin of the rotation matrix's (1, 0) element) and the
        angular velocity about the axis in the world frame [rad/s], both mirrored for a left-side sensor
        (``BodySensor.scale`` and its mirrored axis, as SCONE's)."""
        import mujoco

        ch = self.controller.channels
        if self._body_sensor_table is None:
            mj = self.plant.model.mj
            bid = lambda n: mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, n)
            pts = [b for b in ch.body_sensors if b.kind == "point"]
            ori = [b for b in ch.body_sensors if b.kind == "orientation"]
            self._body_sensor_table = (
                np.array([bid(b.body) for b in pts], dtype=np.int64), np.array([b.offset for b in pts]).reshape(-1, 3),
                np.array([b.direction for b in pts]).reshape(-1, 3),
                np.array([ch.body(b, 0) for b in pts], dtype=np.int64),
                np.array([bid(b.body) for b in ori], dtype=np.int64),
                np.array([b.axis_index for b in ori], dtype=np.int64),
                np.array([b.axis for b in ori], dtype=float).reshape(-1, 3),
                np.array([ch.body(b, 0) for b in ori], dtype=np.int64),
                np.array([mj.body_rootid[bid(b.body)] for b in pts], dtype=np.int64),
                np.array([b.scale for b in ori], dtype=float))
            if self._xpos is None:
                batch = self.plant.batch
                self._xpos, self._xmat, self._cvel = batch.bind("xpos"), batch.bind("xmat"), batch.bind("cvel")
        pb, off, direction, pcol, ob, axis_index, axis, ocol, roots, scale = self._body_sensor_table
        if pb.size:
            R = self._xmat[:, pb].reshape(-1, pb.size, 3, 3)
            p = self._xpos[:, pb] + np.einsum("sbij,bj->sbi", R, off)
            w, v0 = self._cvel[:, pb, :3], self._cvel[:, pb, 3:]
            vel = v0 + np.cross(w, p - self.subtree_com[:, roots])
            frame[:, pcol] = (p * direction).sum(axis=2)
            frame[:, pcol + 1] = (vel * direction).sum(axis=2)
        if ob.size:
            R = self._xmat[:, ob].reshape(-1, ob.size, 3, 3)
            yzx = np.stack([np.arctan2(-R[..., 1, 2], R[..., 1, 1]), np.arctan2(-R[..., 2, 0], R[..., 0, 0]),
                            np.arcsin(np.clip(R[..., 1, 0], -1.0, 1.0))], axis=2)
            frame[:, ocol] = np.take_along_axis(yzx, axis_index[None, :, None], axis=2)[..., 0] * scale
            frame[:, ocol + 1] = (np.einsum("sbij,bj->sbi", R, axis) * self._cvel[:, ob, :3]).sum(axis=2)

    def inputs(self):
        """What the measures (and the recorder's metabolic channels) read at the current state: made once per frame
        and shared by everything that asks in that frame (nothing changes the state in between)."""
        from scone_py.measures.base import Inputs

        key = (self._frame, self._needs_limit_torque, self._needs_muscle_moment, self._needs_com_velocity)
        if self._inputs_cache is not None and self._inputs_cache[0] == key:
            return self._inputs_cache[1]
        pl = self.plant
        grf, cop, _ = self.leg_grf_cop()
        # the limit-force moments only where a measure reads them (read while the measures are being built)
        limit = self._at_dof(pl.limit_torque()) if self._needs_limit_torque else None
        # leg loads, GRF and COP are new arrays every frame, and fancy indexing copies the foot positions
        x = Inputs(self.time, self.subtree_com[:, self.root_body].copy(), self.leg_load(),
                      pl.xipos[:, self.foot_bodies], self._at_qpos(pl.qpos), self._at_dof(pl.qvel),
                      self._at_dof(self.qacc), limit, pl.excitation.copy(), pl.activation.copy(),
                      pl.muscle_out.reshape(pl.nsim, pl.n_muscles, pl.muscle_out.shape[-1]), grf, cop,
                      self._body_queries[0], self._coordinate_moment() if self._needs_muscle_moment else None,
                      self.com_velocity() if self._needs_com_velocity else None, *self._body_queries[1:])
        self._inputs_cache = (key, x)
        return x

    def _coordinate_moment(self) -> np.ndarray:
        """The muscles' moments about the coordinates (nsim, joints), in joint order: Plant.muscle_moment, whose
        coordinates include the shares of the joints that follow them; those joints, no coordinates, get 0 (so that
        a sum over the joints, as MechanicalWork's, counts each share once)."""
        out = self._at_dof(self.plant.muscle_moment())
        if self.plant.coupled:
            out[:, [j1 for j1, _, _ in self.plant.couplings]] = 0.0
        return out

    def _at_qpos(self, a: np.ndarray) -> np.ndarray:
        """The coordinates' columns of a (nsim, nq) array, in coordinate order (a new array)."""
        return a.copy() if self._qpos_all else a[:, self.qpos_adr]

    def _at_dof(self, a: np.ndarray) -> np.ndarray:
        """The coordinates' columns of a (nsim, nv) array, in coordinate order (a new array)."""
        return a.copy() if self._dof_all else a[:, self.dof_adr]

    def update_measures(self) -> None:
        if self.measure is None or not self.measure.active(self.time):
            return
        x = self.inputs()
        if self._bank is not None:
            self._bank.update(x, self.running)
        if self.measure.banked:
            return
        terminate = self.measure.update(x, self.running) & self.running
        if terminate.any():
            from scone_py.measures.base import walk

            self.end_time[terminate] = self.time
            for m in walk(self.measure):
                m.finish(x, terminate)  # a terminated simulation's measures keep their state at termination
            self.running &= ~terminate

    def errors(self) -> list[str | None]:
        """Per parameter set: why its evaluation failed (SCONE counts these against ``max_errors``), or None (with
        robustness_trials: the nominal simulation's)."""
        n = self.n_candidates
        return [f"simulation became numerically unstable at t = {t:.3f} s" if bad else None
                for bad, t in zip(self.failed[:n], self.end_time[:n])]

    def fitness(self) -> np.ndarray:
        """The weighted result of the top measure, per simulation (SCONE's fitness); NaN where the simulation
        failed (see errors())."""
        from scone_py.measures.base import walk

        final = self.inputs()
        for m in walk(self.measure):
            m.finish(final, self.running)
        self.running[:] = False
        f = np.asarray(self.measure.weighted(self.end_time, self.max_duration), dtype=float)
        f = np.where(self.failed | ~np.isfinite(f), np.nan, f)
        n = self.n_candidates
        if not self.robustness_trials:
            return f
        # the mean over the nominal simulation and its perturbed copies that did not fail; NaN where the nominal did
        copies = f.reshape(self.robustness_trials + 1, n)
        ok = np.isfinite(copies)
        mean = np.where(ok, copies, 0.0).sum(axis=0) / np.maximum(ok.sum(axis=0), 1)
        return np.where(ok[0], mean, np.nan)

    def control(self) -> np.ndarray:
        c = self.controller
        if c is None:
            return np.zeros_like(self.plant.excitation)
        if c.scripts:  # first, as SCONE's ScriptController: what it sets (control parameters) counts this step
            self._run_controller_scripts()
            if self.script_external is not None:
                self._apply_external_forces()  # a script's push acts from this step on
        if c.machine is not None:
            if self._leg_load_read is None:  # the leg-load channels and their delays, once
                legs = len(self.legs)
                self._leg_load_read = (np.array([c.channels.leg_load(i) for i in range(legs)], dtype=np.int64),
                                       np.ascontiguousarray(np.full((self.plant.nsim, legs), c.leg_load_delay)
                                                            * self.delay_scale))
            if self.fused_control:
                gates = c.update_states(self.history, *self._leg_load_read, self.plant.xipos, self.foot_bodies,
                                        int(self.pelvis))
            else:
                loads = self.history.delayed(*self._leg_load_read)
                c.machine.update(loads, self.sagittal_pos())
                gates = c.gates()
        else:
            gates = c.gates()
        if self.fused_control and self._reflexes_only(c):
            self._reflex_out, u = c.reflexes.clamped_excitation(self.history, gates, self.delay_scale, self.amin,
                                                                self.amax)
            return u
        out = c.reflexes.outputs(self.history, gates, self.delay_scale)
        if c.feed_forward is not None and gates.shape[1]:
            # the time each conditional-controller instance became active (its children's clocks start there)
            if self._gate_since is None:
                self._gate_since = np.zeros(gates.shape)
                self._gate_was = np.zeros(gates.shape, dtype=bool)
            started = gates & ~self._gate_was
            self._gate_since[started] = self.time
            self._gate_was = gates.copy()
        active = c.reflexes.in_window(self.time)
        if active is not None:
            out = np.where(active, out, 0.0)
        if c.row_enabled is not None:  # a script disabled some of its child controllers
            out = np.where(c.row_enabled, out, 0.0)
        self._reflex_out = out
        u = c.reflexes.excitation(out)
        if c.feed_forward is not None:
            u = u + c.feed_forward.excitation(self.time, gates, getattr(self, "_gate_since", None))
        nm = self.plant.n_muscles
        if c.scripts:
            u = u + self.script_inputs if u.shape[1] == nm else np.concatenate(
                [u[:, :nm] + self.script_inputs, u[:, nm:]], axis=1)
        if c.noise is not None:
            u = c.noise.add(u, self.time)
        if u.shape[1] > nm:  # the joint motors' torque inputs [N m] follow the muscles' excitations
            self.plant.set_motor_input(u[:, nm:])
            u = u[:, :nm]
        return clamp_excitation(u, self.amin, self.amax)

    def _reflexes_only(self, c) -> bool:
        """Whether the controller's excitation is its reflexes' outputs summed and clamped, nothing else: no
        feed-forward, time windows, scripts, motor noise or joint motors (the fused kernel's case)."""
        if self._plain_reflexes is None:
            self._plain_reflexes = (c.feed_forward is None and not c.scripts and c.noise is None
                                    and c.row_enabled is None and c.reflexes.in_window(0.0) is None
                                    and int(c.reflexes.target.max(initial=-1)) < self.plant.n_muscles)
        return self._plain_reflexes

    def step(self) -> None:
        """One control step for all simulations."""
        if self._compiled is not None:
            if self._excitation_ready:
                self.plant.excitation[:] = self._compiled.next_excitation
            else:  # the first step: the Python controller (the same kernels)
                self.plant.excitation[:] = self.control()
                self._compiled.reflex_out[:] = self._reflex_out
            if self._fast_run:
                self._compiled.fast_step()
            else:
                self._advance()
                self._compiled.after_step()
            self._excitation_ready = True
            return
        self.plant.excitation[:] = self.control()
        self._advance()
        self._record()
        self.update_measures()

    def _advance(self) -> None:
        """The plant's integration steps of one control step, their probes, the clock and the divergence check;
        then (with the compiled step) the plant's outputs at the new state."""
        self.plant.step(self.substeps, active=self.running)
        if self._probed:
            stepped = self.plant.last_stepped & self.running
            self.plant.sample_probes(stepped)  # the state after the last integration step
            for m, column, width, lag in self._probed:
                m.add_probe_samples(self.plant.probe_out, column, width, lag, self.substeps, self.time,
                                    self.plant.dt, stepped)
        self.time += self.control_step
        unstable = self.plant.diverged & self.running
        if unstable.any():
            self.failed |= unstable
            self.running &= ~unstable
            self.end_time[unstable] = self.time
        if self._compiled is not None:  # what _record does before the sensor frame
            self.plant.update_sensors(stepped_only=True)
            self._frame += 1

    def prepare(self) -> None:
        """Decide whether the control steps run compiled and load (or compile) the kernel now; run() does it at its
        start when not done before (api.evaluate calls it first, so that loading counts as start-up)."""
        if self._compiled is not None or self.compiled_step_reason is not None:
            return
        from scone_py.simulation import compiled_step

        reason = "switched off (compiled_step=False)" if not self.use_compiled_step else compiled_step.why_not(self)
        if reason is None:
            self._compiled = compiled_step.CompiledStep(self)
            self._compiled.load_kernels()
        else:
            self.compiled_step_reason = reason

    def run(self, duration: float | None = None) -> Trajectory:
        end = self.max_duration if duration is None else duration
        n = int(round(end / self.control_step))
        from contextlib import nullcontext

        from scone_py.plant.callback import installed

        # the plant's control callback stays installed for the whole run (each plant step would otherwise install
        # and remove it: about 10 us per control step)
        self.prepare()
        try:
            with installed() if self.plant.callback else nullcontext():
                # the fast path (CompiledStep.fast_step) needs the callback installed: only inside run()
                self._fast_run = self._compiled is not None and self.use_fast_path and self._compiled.start_fast()
                self.ran_fast_path = self._fast_run
                for _ in range(n):
                    if not self.running.any():
                        break
                    self.step()
        finally:
            self._fast_run = False
            if self._compiled is not None:
                self._compiled.finish_run()
        return self.trajectory


def _weak_methods(obj, names: tuple[str, ...]) -> tuple:
    """Callables for obj's methods ``names`` that hold obj weakly. The measures' Inputs of a frame carries them, and
    the simulation keeps its last Inputs: with bound methods that would be a reference cycle, which leaves a finished
    simulation (its MuJoCo data and plant arrays, hundreds of MB a CMA-ES generation) to the cyclic garbage collector,
    which runs by object counts, not by memory: a long optimisation's memory grew by GBs (2026-12-25)."""
    import weakref

    ref = weakref.ref(obj)

    def method(name: str):
        def call(*args):
            return getattr(ref(), name)(*args)

        call.__name__ = name
        return call

    return tuple(method(n) for n in names)
