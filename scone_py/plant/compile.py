"""From a built model block to the plant: the model file, ``Properties`` overrides and the initial state.

``compile_model(model_block)`` returns the :class:`PlantModel` (muscle table after ``Properties``) and the
:class:`InitialState` SCONE would start from (``Model.cpp``, ``ModelOpenSim3.cpp``):

1. coordinates and speeds from the model's defaults, then ``state_init_file`` (``.zml`` with ``values``,
   ``velocities`` and ``activations``; names the model lacks are skipped with a warning);
2. the initial-state offsets (parameters ``<state>.offset``) added to the matching states;
3. with ``initial_load > 0``: ``initial_load_dof`` (pelvis_ty) moved so that the total contact force is within 10 %
   of ``initial_load`` body weights, by SCONE's search: up in 0.1 m steps until no contact, down until contact,
   then bisection (at most 100 halvings); on failure the original value is kept, with a warning.
"""
from __future__ import annotations

import copy
import dataclasses
import functools
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from scone_py.core.errors import SconeError, SconeWarning, did_you_mean
from scone_py.model import contact as hc
from scone_py.model import muscles as mus
from scone_py.model.mjcf import PlantModel, contact_sensor_force, couple_joints, load_mjcf

#: Properties of a muscle that scone-py applies, and their column in the muscle table
MUSCLE_PROPERTIES = {
    "max_isometric_force": mus.FMAX, "optimal_fiber_length": mus.LOPT, "tendon_slack_length": mus.LSLACK,
    "pennation_angle": mus.PENNATION, "pennation_angle_at_optimal": mus.PENNATION,
    "max_contraction_velocity": mus.VMAX, "minimum_activation": mus.AMIN,
}
#: SCONE's initial_load search (ModelOpenSim3::FixTkState)
LOAD_STEP, LOAD_MAX_RANGE, LOAD_ACCURACY, LOAD_ITERATIONS = 0.1, 10.0, 0.1, 100


@dataclass
class InitialState:
    qpos: np.ndarray
    qvel: np.ndarray
    activation: np.ndarray
    warnings: list[SconeWarning] = field(default_factory=list)
    load_fixed: bool | None = None  # None: initial_load not applied
    #: start from the controller's excitations at t = 0 (SCONE's InitializeController step 2), see
    #: activations_from_controller
    activations_from_controller: bool = True


def _limit_property(out: PlantModel, obj, prop, qualifier, value, node) -> None:
    from scone_py.model import limits as lim

    i = [x.name for x in out.limit_forces].index(obj)
    x = out.limit_forces[i]
    if x.law != lim.OPENSIM or prop not in lim.PARAM_COLUMNS:
        raise node.error(f"unknown property '{prop}' of limit force {obj}",
                         did_you_mean(prop, lim.PARAM_COLUMNS) or "limit force properties (OpenSim's "
                         "CoordinateLimitForce): " + ", ".join(lim.PARAM_COLUMNS), at_key=True)
    params = x.params.copy()
    c = lim.PARAM_COLUMNS.index(prop)
    params[c] = params[c] * value if qualifier == "factor" else value
    if prop == "transition" and not params[c] > 0:
        raise node.error(f"{obj}.transition must be positive (it would become {params[c]:g})")
    out.limit_forces[i] = dataclasses.replace(x, params=params)


def _contact_property(out: PlantModel, obj, prop, qualifier, value, node) -> None:
    """A Hunt-Crossley force's parameter (OpenSim's HuntCrossleyForce keys: stiffness [N/m], dissipation [s/m],
    static_friction, dynamic_friction, viscous_friction, transition_velocity [m/s]) on each of its spheres, or a
    contact sphere's ``radius`` [m]."""
    names = ", ".join(hc.PARAM_COLUMNS)
    if obj in [s.name for s in out.spheres]:
        if prop != "radius":
            raise node.error(f"unknown property '{prop}' of contact sphere {obj}", "contact spheres have radius; "
                             f"their force ({', '.join(dict.fromkeys(s.force for s in out.spheres))}) has {names}",
                             at_key=True)
        targets = [i for i, s in enumerate(out.spheres) if s.name == obj]
    else:
        if prop not in hc.PARAM_COLUMNS:
            raise node.error(f"unknown property '{prop}' of contact force {obj}",
                             did_you_mean(prop, hc.PARAM_COLUMNS) or f"contact force properties: {names}",
                             at_key=True)
        targets = [i for i, s in enumerate(out.spheres) if s.force == obj]
    for i in targets:
        sphere = out.spheres[i]
        if prop == "radius":
            new = sphere.radius * value if qualifier == "factor" else value
            params = sphere.params
        else:
            params = np.array(sphere.params, dtype=float).copy()
            c = hc.PARAM_COLUMNS.index(prop)
            new = params[c] * value if qualifier == "factor" else value
            params[c] = new
        if not new >= 0 or (prop in ("radius", "stiffness", "transition_velocity") and not new > 0):
            raise node.error(f"{obj}.{prop} must stay positive (it would become {new:g})")
        out.spheres[i] = dataclasses.replace(sphere, params=params,
                                             radius=new if prop == "radius" else sphere.radius)


def apply_properties(pm: PlantModel, values) -> PlantModel:
    """A copy of pm with ``Properties`` overrides (object, key, value, node) applied to its muscle table, its
    Millard curves (``scone_py.model.millard``), its limit forces (OpenSim's CoordinateLimitForce keys) and its
    foot contact (a Hunt-Crossley force's parameters, a sphere's radius)."""
    out = copy.copy(pm)
    out.muscle_params = pm.muscle_params.copy()
    out.limit_forces = list(pm.limit_forces)
    out.spheres = list(pm.spheres)
    curve_values: dict[int, dict] = {}
    keep_passive: list = []
    contact = {s.name for s in pm.spheres} | {s.force for s in pm.spheres}
    for obj, key, value, node in values:
        prop, _, qualifier = key.rpartition(".")
        if not prop:
            prop, qualifier = key, ""
        if obj in [x.name for x in out.limit_forces]:
            _limit_property(out, obj, prop, qualifier, value, node)
            continue
        if obj in contact:
            _contact_property(out, obj, prop, qualifier, value, node)
            continue
        if obj not in pm.muscles:
            raise node.error(f"Properties of '{obj}' are not supported by scone-py's plant yet (muscles, limit "
                             "forces and foot contact)", at_key=True)
        if prop == "keep_passive":
            if qualifier:
                raise node.error("'keep_passive' takes 0 or 1", at_key=True)
            if value:
                keep_passive.append((pm.muscles.index(obj), node))
            continue
        if prop in CURVE_PROPERTIES:
            if qualifier == "factor":
                raise node.error(f"'{prop}' takes a value, not a factor", "write the new value", at_key=True)
            curve_values.setdefault(pm.muscles.index(obj), {})[prop] = (value, node)
            continue
        col = MUSCLE_PROPERTIES.get(prop)
        if col is None:
            raise node.error(f"unknown muscle property '{prop}' for {obj}",
                             did_you_mean(prop, MUSCLE_PROPERTIES) or "muscle properties: "
                             + ", ".join(MUSCLE_PROPERTIES), at_key=True)
        i = pm.muscles.index(obj)
        new = out.muscle_params[i, col] * value if qualifier == "factor" else value
        if col in (mus.FMAX, mus.LOPT, mus.LSLACK) and new <= 0:
            raise node.error(f"{obj}.{prop} must stay positive (it would become {new:g})")
        out.muscle_params[i, col] = new
    if curve_values:
        _apply_curves(out, curve_values)
    if keep_passive:
        _keep_passive(pm, out, keep_passive)
    return out


def _keep_passive(pm: PlantModel, out: PlantModel, muscles: list) -> None:
    """``keep_passive = 1`` (seed 004: weakness "while passive muscle and tendon stiffness were adapted" so that the
    passive curves stay normal): the passive fibre and tendon force-length curves of a muscle whose
    max_isometric_force changed from F0 to F are scaled by F0 / F, so the passive fibre force and the tendon force
    at any strain stay those of the unchanged muscle [N]. Applied to the Millard curves after any curve
    Properties."""
    from scone_py.model import millard

    if out.muscle_curves != "millard2012":
        raise muscles[0][1].error("keep_passive needs Millard's curves", "add muscle_curves = millard2012 to the "
                                  "model block", at_key=True)
    curves = list(out.millard) + [None] * (len(out.muscles) - len(out.millard))
    for i, _node in muscles:
        factor = float(pm.muscle_params[i, mus.FMAX] / out.muscle_params[i, mus.FMAX])
        base = curves[i] or millard.MillardCurves()
        curves[i] = dataclasses.replace(base, passive=base.passive.scaled(factor), tendon=base.tendon.scaled(factor))
    out.millard = curves


#: Properties that re-parameterise a muscle's Millard curves (OpenSim's FiberForceLengthCurve and
#: TendonForceLengthCurve property names, prefixed with the curve): seed 001 Appendix B, seed 002's passive strain
CURVE_PROPERTIES = {
    "fiber_strain_at_zero_force": ("passive", "e_zero"), "fiber_strain_at_one_norm_force": ("passive", "e_iso"),
    "fiber_stiffness_at_low_force": ("passive", "k_low"),
    "fiber_stiffness_at_one_norm_force": ("passive", "k_iso"), "fiber_curviness": ("passive", "curviness"),
    "tendon_strain_at_one_norm_force": ("tendon", "e_iso"),
    "tendon_stiffness_at_one_norm_force": ("tendon", "k_iso"),
    "tendon_norm_force_at_toe_end": ("tendon", "f_toe"), "tendon_curviness": ("tendon", "curviness"),
}


def _apply_curves(out: PlantModel, curve_values: dict[int, dict]) -> None:
    """Rebuild the Millard passive-fibre and tendon curves of the muscles named in curve_values. Keys not given
    keep OpenSim's defaults, the stiffnesses and curviness as OpenSim fits them to the strains when none of them is
    given."""
    from scone_py.model import millard

    if out.muscle_curves != "millard2012":
        node = next(iter(next(iter(curve_values.values())).values()))[1]
        raise node.error("fibre and tendon curve properties need Millard's curves",
                         "add muscle_curves = millard2012 to the model block", at_key=True)
    curves = list(out.millard) + [None] * (len(out.muscles) - len(out.millard))
    for i, given in curve_values.items():
        base = curves[i] or millard.MillardCurves()
        kwargs = {"passive": {}, "tendon": {}}
        for prop, (value, _node) in given.items():
            curve, arg = CURVE_PROPERTIES[prop]
            kwargs[curve][arg] = value
        new = dataclasses.replace(base)
        try:
            if kwargs["passive"]:
                new.passive = _fiber_curve(kwargs["passive"])
            if kwargs["tendon"]:
                new.tendon = _tendon_curve(kwargs["tendon"])
        except ValueError as e:
            node = next(iter(given.values()))[1]
            raise node.error(f"{out.muscles[i]}: {e}", at_key=True) from None
        curves[i] = new
    out.millard = curves


def _fiber_curve(kw: dict):
    """OpenSim's FiberForceLengthCurve: the optional stiffnesses and curviness default to its fitted values."""
    from scone_py.model import millard

    e_zero, e_iso = kw.get("e_zero", 0.0), kw.get("e_iso", 0.7)
    if e_iso <= e_zero:
        raise ValueError(f"fibre strain at one norm force ({e_iso:g}) must exceed the strain at zero force "
                         f"({e_zero:g})")
    k_iso = kw.get("k_iso", 2.0 / (e_iso - e_zero))
    return millard.fiber_force_length(e_zero, e_iso, kw.get("k_low", 0.2), k_iso, kw.get("curviness", 0.75))


def _tendon_curve(kw: dict):
    from scone_py.model import millard

    e_iso = kw.get("e_iso", 0.049)
    if e_iso <= 0:
        raise ValueError(f"tendon strain at one norm force must be positive, not {e_iso:g}")
    return millard.tendon_force_length(e_iso, kw.get("k_iso", 1.375 / e_iso), kw.get("f_toe", 2.0 / 3.0),
                                       kw.get("curviness", 0.5))


def scale_body_masses(pm: PlantModel, factor: float) -> None:
    """Multiply every segment's mass and inertia by ``factor`` (in place): body-mass scaling at constant
    segment geometry and density distribution (seed 004's +10 % / +30 % body mass)."""
    if factor == 1.0:
        return
    m = pm.mj
    m.body_mass[1:] *= factor
    m.body_inertia[1:] *= factor
    mujoco.mj_setConst(m, mujoco.MjData(m))


def read_state_file(path) -> dict[str, dict[str, float]]:
    """An initial state file's values (coordinates), velocities (``<coordinate>_u``) and activations
    (``<muscle>.activation``): a ``.zml`` (sections ``values``, ``velocities``, ``activations``) or a storage file
    (``.sto``: its first row by column name, as SCONE's OpenSim models read one; other columns are ignored)."""
    if Path(path).suffix.lower() == ".sto":
        return _state_from_storage(path)
    from scone_py.dsl.parser import load_file

    root = load_file(path)
    out: dict[str, dict[str, float]] = {}
    for section in ("values", "velocities", "activations"):
        block = root.get(section)
        out[section] = {}
        if block is None:
            continue
        for c in block.children:
            try:
                out[section][c.key] = float(c.value)
            except ValueError:
                raise c.error(f"initial state '{section}.{c.key}' must be a number, not {c.value!r}") from None
    return out


def _state_from_storage(path) -> dict[str, dict[str, float]]:
    from scone_py.core.errors import Location
    from scone_py.core.storage import read_sto

    columns = read_sto(path)
    if not columns or next(iter(columns.values())).size == 0:
        raise SconeError(f"{Path(path).name} has no rows: an initial state needs one", Location(str(path), 1, 1))
    out: dict[str, dict[str, float]] = {"values": {}, "velocities": {}, "activations": {}}
    for name, column in columns.items():
        if name == "time":
            continue
        if name.endswith(".activation"):
            out["activations"][name[:-len(".activation")]] = float(column[0])
        elif name.endswith("_u") and "." not in name:
            out["velocities"][name[:-2]] = float(column[0])
        elif "." not in name:
            out["values"][name] = float(column[0])
    return out


def total_contact_force(pm: PlantModel, data: mujoco.MjData) -> float:
    """Sum over the Hunt-Crossley forces of the length of each force's total vector (Model::GetTotalContactForce).
    With MuJoCo's contact (contact_model mujoco), the forces its constraint solver finds at this state with no
    muscle forces."""
    if pm.contact_model == "mujoco":
        mujoco.mj_forward(pm.mj, data)
        totals: dict[str, np.ndarray] = {}
        for s in pm.spheres:
            force = contact_sensor_force(data.sensordata, s.contact_sensor)[0]
            totals[s.force] = totals.get(s.force, np.zeros(3)) + force
        return float(sum(np.linalg.norm(f) for f in totals.values()))
    mujoco.mj_fwdPosition(pm.mj, data)
    mujoco.mj_fwdVelocity(pm.mj, data)
    mujoco.mj_sensorVel(pm.mj, data)
    per_force: dict[str, np.ndarray] = {}
    from scone_py.plant.kernels import contact_forces, sphere_index, sphere_table

    prm = sphere_table(pm, float(pm.mj.opt.timestep))  # the plant's rows: the same damping and friction
    cout = np.zeros((1, len(pm.spheres), hc.N_OUT))
    site_xpos, sensordata = data.site_xpos[None], data.sensordata[None]
    site_xpos.flags.writeable = sensordata.flags.writeable = False  # typed as the plant's views: one compile
    contact_forces(0, site_xpos, sensordata, sphere_index(pm), prm, cout, np.zeros(hc.N_OUT), False)
    for i, s in enumerate(pm.spheres):
        per_force[s.force] = per_force.get(s.force, np.zeros(3)) + cout[0, i, :3]
    return float(sum(np.linalg.norm(f) for f in per_force.values()))


def fix_initial_load(pm: PlantModel, qpos: np.ndarray, qvel: np.ndarray, dof: str, load: float):
    """SCONE's search for the height at which the feet carry ``load`` body weights. Returns (qpos, success)."""
    j = pm.joint_index(dof)
    if j < 0:
        return qpos, None
    adr = pm.mj.jnt_qposadr[j]
    data = mujoco.MjData(pm.mj)
    data.qvel[:] = qvel
    target = load * pm.mass * abs(pm.mj.opt.gravity[1])

    def force_at(y):
        data.qpos[:] = qpos
        data.qpos[adr] = y
        return abs(total_contact_force(pm, data))

    initial = qpos[adr]
    top = initial
    while force_at(top) > target and top - initial < LOAD_MAX_RANGE:
        top += LOAD_STEP
    bottom = top
    while True:
        bottom -= LOAD_STEP
        if not (force_at(bottom) <= target and bottom - initial > -LOAD_MAX_RANGE):
            break
    force = new = initial
    for _ in range(LOAD_ITERATIONS):
        new = 0.5 * (top + bottom)
        force = force_at(new)
        if abs(force - target) / target <= LOAD_ACCURACY:
            break
        if force > target:
            bottom = new
        else:
            top = new
    out = qpos.copy()
    if abs(force - target) / target > LOAD_ACCURACY:
        return out, False
    out[adr] = new
    return out, True


@functools.lru_cache(maxsize=16)
def _imported(path: str, mtime: float, transition_velocity: float, omnidirectional_root: bool = False,
              joint_compliance: bool = False) -> tuple[str, list[str]]:
    """The MJCF text of an imported .hfd model and the importer's notes."""
    from scone_py.model.hfd import hfd_import

    return hfd_import(path, transition_velocity, omnidirectional_root=omnidirectional_root,
                      joint_compliance=joint_compliance)


def hyfydy_activation_rates(block) -> tuple[float, float] | None:
    """(activation_rate, deactivation_rate) [1/s] of a ModelHyfydy block's integrator block (Hyfydy keeps its muscle
    activation dynamics' rates there), or None when it has none (Hyfydy's defaults, 100 and 25, apply)."""
    from scone_py.scenario.blocks.model import HYFYDY_INTEGRATORS

    for name in HYFYDY_INTEGRATORS:
        node = getattr(block.settings, name, None)
        if node is None:
            continue
        rates = []
        for key, default in (("activation_rate", 100.0), ("deactivation_rate", 25.0)):
            child = node.get(key)
            try:
                rate = float(child.value) if child is not None else default
            except ValueError:
                raise child.error(f"{name}.{key} must be a number, not '{child.value}'") from None
            if rate <= 0.0:
                raise child.error(f"{name}.{key} must be positive, not {rate:g}")
            rates.append(rate)
        if rates[1] > rates[0]:
            raise node.error(f"{name}: deactivation_rate ({rates[1]:g}) above activation_rate ({rates[0]:g}): "
                             "Hyfydy's activation rate c1 + c2 includes the deactivation rate c2", at_key=True)
        return rates[0], rates[1]
    return None


def hyfydy_transition_velocity(block) -> float:
    """transition_velocity of a contact_force_hunt_crossley_sb block in the model block, else Hyfydy's default."""
    from scone_py.model.hfd import DEFAULT_TRANSITION_VELOCITY

    cf = block.settings.composite_force
    if cf is not None:
        hc_node = cf.get("contact_force_hunt_crossley_sb")
        if hc_node is not None and hc_node.get("transition_velocity") is not None:
            return float(hc_node.get("transition_velocity").value)
    return DEFAULT_TRANSITION_VELOCITY


def load_plant_model(block) -> PlantModel:
    """The PlantModel of a model block's file: scone-py MJCF as is, Hyfydy .hfd imported; with a site per explicit
    device attachment point. A copy of what the file gave when this process first loaded it (the file's path and
    modification time, the sites and the loading options are the key): a batch builds one model per parameter set,
    and each generation a batch, from the same file."""
    from scone_py.devices.compile import device_site_requests, site_name

    path = Path(block.model_path)
    if block.type_name not in ("ModelMuJoCo", "ModelHyfydy") + OPENSIM_MODELS:
        raise SconeError(f"{block.type_name} models are not runnable in this version of scone-py", block.node.key_loc,
                         "use ModelHyfydy (.hfd), ModelOpenSim3 / ModelOpenSim4 (.osim) or ModelMuJoCo (.xml)")
    sites = tuple(dict.fromkeys((b, tuple(p), site_name(b, p)) for b, p in device_site_requests(block)))
    contact = block.settings.contact_model or "hunt_crossley"
    hyfydy = (hyfydy_transition_velocity(block), bool(block.settings.use_omnidirectional_root_dofs),
              bool(block.settings.joint_compliance)) if block.type_name == "ModelHyfydy" else ()
    try:
        mtime = path.stat().st_mtime
    except OSError:
        mtime = None  # load_mjcf says what is wrong with the path
    return copy.deepcopy(_loaded_plant_model(block.type_name, str(path), mtime, sites, contact, hyfydy))


@functools.lru_cache(maxsize=8)
def _loaded_plant_model(type_name: str, path: str, mtime, sites: tuple, contact: str, hyfydy: tuple) -> PlantModel:
    """load_plant_model's model, once per key (never handed out: callers get copies, which they change)."""
    extra = list(sites)
    if type_name == "ModelMuJoCo":
        return load_mjcf(path, extra_sites=extra, contact_model=contact)
    if type_name == "ModelHyfydy":
        xml, notes = _imported(path, mtime, *hyfydy)
        pm = load_mjcf(path, xml=xml, extra_sites=extra, contact_model=contact)
        pm.import_notes = list(notes)
        return pm
    xml, notes = _imported_osim(path, mtime)
    pm = load_mjcf(path, xml=xml, extra_sites=extra, contact_model=contact)
    pm.import_notes = list(notes)  # what the import approximated: warnings of the scenario (compile_model)
    return pm


@functools.lru_cache(maxsize=16)
def _imported_osim(path: str, mtime: float) -> tuple[str, list[str]]:
    from scone_py.model.osim import osim_to_mjcf

    return osim_to_mjcf(path)


#: the model blocks that import an OpenSim model (they read no activations from a state file)
OPENSIM_MODELS = ("ModelOpenSim3", "ModelOpenSim4")
#: the model blocks of engines that integrate with error control (OpenSim, Hyfydy): their plant defaults to
#: IMPORT_INTEGRATION_STEP and the exponential friction, which follow such an engine through the heel strikes
IMPORTED_MODELS = OPENSIM_MODELS + ("ModelHyfydy",)
#: integration step [s] of the imported models' plant by default: SCONE's OpenSim gait follows OpenSim 4.6 through
#: the heel strikes at 0.25 ms, not at 0.5 ms (docs/fidelity.md)
IMPORT_INTEGRATION_STEP = 0.00025


def default_friction_integration(block, pm: PlantModel | None = None) -> str:
    """``exponential`` for the imported planar models (with their 0.25 ms step: Simbody's friction law integrated
    without chatter at any load and without the per-sphere damper's too fast slip), ``semi_implicit`` for scone-py's
    own (the scheme its shipped gaits were optimised with) and for 3D models: the per-foot schemes move a foot's
    spheres as one point mass, which in 3D ignores the foot's turning about the vertical (SCONE's 3D gait yawed to
    -4.2 rad with them; docs/fidelity.md)."""
    if pm is not None and pm.is_3d():
        return "semi_implicit"
    return "exponential" if block.type_name in IMPORTED_MODELS else "semi_implicit"


def default_integration_step(block) -> float | None:
    """The plant's integration step when the model block sets none: IMPORT_INTEGRATION_STEP for the imported
    models, else None (the model file's timestep)."""
    return IMPORT_INTEGRATION_STEP if block.type_name in IMPORTED_MODELS else None


def activations_from_controller(block) -> bool:
    """Whether the simulation starts from the controller's excitations at t = 0, as SCONE initialises muscles
    (``ModelOpenSim3::InitializeController``): equilibrate at ``initial_equilibration_activation``, sample the
    sensors, compute the controls, set each activation to its muscle's excitation and equilibrate again.

    SCONE's OpenSim backends always do (they read no activations from a state file); for the others SCONE documents
    ``initialize_activations_from_controller`` as "default = true unless state_init_file contains activations"
    (``scone/model/Model.h``)."""
    v = block.settings
    if block.type_name in OPENSIM_MODELS:
        return True
    if v.initialize_activations_from_controller is not None:
        return bool(v.initialize_activations_from_controller)
    if v.state_init_file and not v.state_init_file_ignore_activations:
        return not read_state_file(v.state_init_file)["activations"]
    return True


def set_min_muscle_activation(pm: PlantModel, block) -> None:
    """``min_muscle_activation``, where the scenario sets it, becomes every muscle's minimum activation (SCONE's
    Hyfydy and OpenSim 4 backends); unset, each muscle keeps the model file's ``minimum_activation``. SCONE's
    OpenSim 3 backend uses the model's value whatever the key says (the block's declaration warns)."""
    if block.child_node("min_muscle_activation") is None or block.type_name == "ModelOpenSim3":
        return
    pm.muscle_params[:, mus.AMIN] = float(block.settings.min_muscle_activation)


def compile_model(block) -> tuple[PlantModel, InitialState]:
    """The plant model and initial state of a built model block (scone_py.scenario.blocks.model.Model)."""
    v = block.settings
    pm = load_plant_model(block)
    pm.contact_damping = v.contact_damping or "semi_implicit"
    pm.friction_integration = v.friction_integration or default_friction_integration(block, pm)
    pm.friction_normal_force = v.friction_normal_force or "hunt_crossley"
    if v.muscle_curves:
        pm.muscle_curves = v.muscle_curves
    if v.muscle_force_multiplier != 1.0:  # at load, before Properties (on a copy: loaded models are cached)
        pm = copy.copy(pm)
        pm.muscle_params = pm.muscle_params.copy()
        pm.muscle_params[:, mus.FMAX] *= float(v.muscle_force_multiplier)
    pm = apply_properties(pm, block.modifier_values + block.property_values)  # MuscleModifiers first
    set_min_muscle_activation(pm, block)
    factor = v.mass_scale or 1.0
    if block.target_mass is not None:  # ModelModifier { mass }: the segments scaled to that total
        factor *= block.target_mass / float(pm.mj.body_mass[1:].sum())
    scale_body_masses(pm, factor)
    from scone_py.devices.compile import add_masses

    add_masses(pm, block)
    m = pm.mj
    # the model's default pose: an imported .osim's coordinate defaults (keyframe "default"), else qpos0
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "default")
    qpos, qvel = (m.key_qpos[key].copy() if key >= 0 else m.qpos0.copy()), np.zeros(m.nv)
    act = np.full(len(pm.muscles), float(v.initial_equilibration_activation))
    warnings: list[SconeWarning] = []
    if pm.import_notes:  # what importing the model file approximated or left unapplied
        node = block.child_node("model_file")
        for note in pm.import_notes:
            warnings.append(SconeWarning(f"{Path(block.model_path).name}: {note}",
                                         node.loc if node is not None else block.node.key_loc, category="import-note"))
    if getattr(v, "use_omnidirectional_root_dofs", False) and not pm.is_3d():  # a ModelHyfydy key
        node = block.child_node("use_omnidirectional_root_dofs")
        warnings.append(SconeWarning("'use_omnidirectional_root_dofs = 1' has no effect on a planar model (its root "
                                     "turns about z only)", node.loc if node is not None else block.node.key_loc))
    joints = {m.joint(i).name: i for i in range(m.njnt)}
    if v.state_init_file:
        state = read_state_file(v.state_init_file)
        for name, x in state["values"].items():
            if name in joints:
                qpos[m.jnt_qposadr[joints[name]]] = x
        for name, x in state["velocities"].items():
            if name in joints:
                qvel[m.jnt_dofadr[joints[name]]] = x
        # SCONE's OpenSim backends read no activations from a state file (ModelOpenSim3::ReadState)
        if not v.state_init_file_ignore_activations and block.type_name not in OPENSIM_MODELS:
            for name, x in state["activations"].items():
                if name in pm.muscles:
                    act[pm.muscles.index(name)] = x
    for state, offset in block.state_offsets:
        if state.endswith("_u") and state[:-2] in joints:
            qvel[m.jnt_dofadr[joints[state[:-2]]]] += offset
        elif state in joints:
            qpos[m.jnt_qposadr[joints[state]]] += offset
    couple_joints(m, qpos, qvel)  # joints coupled to a coordinate (an .osim's spline knee) follow it
    init = InitialState(qpos, qvel, act, warnings, activations_from_controller=activations_from_controller(block))
    if v.initial_load > 0 and v.initial_load_dof and pm.spheres:
        qpos2, ok = fix_initial_load(pm, qpos, qvel, v.initial_load_dof, v.initial_load)
        init.qpos, init.load_fixed = qpos2, ok
        if ok is False:
            warnings.append(SconeWarning(f"could not find an initial {v.initial_load_dof} with a contact force of "
                                         f"{v.initial_load:g} BW; kept the initial value", block.node.key_loc))
        elif ok is None:
            warnings.append(SconeWarning(f"ignoring initial_load: no coordinate {v.initial_load_dof}",
                                         block.node.key_loc))
    return pm, init
