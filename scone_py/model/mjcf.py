"""scone-py MJCF models: a MuJoCo model plus the muscle, contact and limit-force data stored in its ``<custom>``.

File format (docs/models.md): standard MJCF with

* one spatial tendon and one ``general`` actuator (``gainprm="-1"``, no bias, no control limits) per muscle, both
  named after the muscle, so that ``ctrl`` is the tendon force in N and ``actuator_length`` the MTU length;
* ``<numeric name="muscle:<name>" data="Fmax l_opt l_slack pennation v_max a_min"/>`` per muscle (columns listed in
  ``<text name="scone-py:muscle_columns">``), and ``<text name="scone-py:muscle_curves">`` naming the curve family;
* per Hunt-Crossley force ``<text name="hunt_crossley:<force>" data="plane sphere sphere ..."/>`` and
  ``<numeric name="hunt_crossley:<force>" data="stiffness dissipation mu_s mu_d mu_v v_transition"/>``; spheres are
  sphere geoms (MuJoCo collisions off), the plane a plane geom;
* per limit force ``<text name="limit_force:<name>" data="<coordinate>"/>`` and ``<numeric
  name="limit_force:<name>" data="upper_deg k_upper lower_deg k_lower damping transition_deg"/>``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from scone_py.errors import SconeError
from scone_py.model import contact as hc
from scone_py.model import limits as lim
from scone_py.model import muscles as mus


@dataclass
class ContactSphere:
    name: str
    body: int  # MuJoCo body id
    radius: float
    force: str  # the HuntCrossley force it belongs to
    params: np.ndarray  # contact parameter row
    site: int = -1  # site at the sphere centre (added on load)
    linvel_sensor: int = -1  # sensordata offset of the centre's linear velocity
    angvel_sensor: int = -1  # sensordata offset of the body's angular velocity
    contact_sensor: int = -1  # sensordata offset of MuJoCo's contact sensor with the ground (contact_model mujoco)


@dataclass
class LimitForce:
    name: str
    coordinate: str
    dof: int
    qpos: int
    rotational: bool
    params: np.ndarray  # limits.PARAM_COLUMNS for OpenSim's law, limits.HYFYDY_COLUMNS (+ padding) for Hyfydy's
    law: int = lim.OPENSIM


@dataclass
class PlantModel:
    """A compiled MuJoCo model with scone-py's muscle, contact and limit-force tables."""

    file: Path
    mj: mujoco.MjModel
    muscles: list[str]
    muscle_params: np.ndarray  # (n_muscles, 6), columns muscles.PARAM_COLUMNS
    muscle_curves: str
    spheres: list[ContactSphere] = field(default_factory=list)
    limit_forces: list[LimitForce] = field(default_factory=list)

    #: per-muscle Millard curve parameters (None: OpenSim's defaults); see scone_py.model.millard
    millard: list = field(default_factory=list)
    #: foot contact: "hunt_crossley" (scone-py's kernel, Simbody's law) or "mujoco" (MuJoCo's own soft contact)
    contact_model: str = "hunt_crossley"
    #: the Hunt-Crossley dissipation integrated "semi_implicit" (default: a backward-Euler damper) or "explicit"
    contact_damping: str = "semi_implicit"
    #: the friction law's integration (contact.FRICTION_SCHEMES); compile_model sets it per model kind
    friction_integration: str = "semi_implicit"

    def curve_tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Curve tables for the kernel: (sets, 4, N, 2) values and slopes, (sets, 4, 8) headers, and per muscle
        the index of its set (muscles with the same curves share one set; placeholders for m2012fast)."""
        n = len(self.muscles)
        if self.muscle_curves != "millard2012":
            return mus.no_tables(n)
        from scone_py.model.millard import MillardCurves

        sets: dict = {}
        index = np.zeros(n, dtype=np.int64)
        for i in range(n):
            curves = self.millard[i] if i < len(self.millard) else None
            key = id(curves)
            if key not in sets:
                sets[key] = (len(sets), (curves or MillardCurves()).tables())
            index[i] = sets[key][0]
        ordered = sorted(sets.values())
        tabs = np.ascontiguousarray(np.stack([t[1][0] for t in ordered]))
        hdrs = np.ascontiguousarray(np.stack([t[1][1] for t in ordered]))
        return tabs, hdrs, index

    @property
    def dofs(self) -> list[str]:
        return [self.mj.joint(i).name for i in range(self.mj.njnt)]

    @property
    def mass(self) -> float:
        return float(np.sum(self.mj.body_mass))

    def joint_index(self, name: str) -> int:
        return mujoco.mj_name2id(self.mj, mujoco.mjtObj.mjOBJ_JOINT, name)


def _text(spec, name):
    for t in spec.texts:
        if t.name == name:
            return "".join(t.data) if not isinstance(t.data, str) else t.data
    return None


#: MuJoCo contact sensor data per sphere: found, force (3, contact frame), point (3), normal (3), first tangent (3)
CONTACT_SENSOR_DATA = (mujoco.mjtConDataField.mjCONDATA_FOUND, mujoco.mjtConDataField.mjCONDATA_FORCE,
                       mujoco.mjtConDataField.mjCONDATA_POS, mujoco.mjtConDataField.mjCONDATA_NORMAL,
                       mujoco.mjtConDataField.mjCONDATA_TANGENT)


def contact_sensor_force(sensordata: np.ndarray, adr: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """From MuJoCo's contact sensor of a sphere at sensordata offset ``adr`` (the last axis; any leading axes, e.g.
    simulations): the ground's force on the sphere [N] (world; minus the sensor's net force, which is the sphere's
    force on the ground), the contact point [m] and whether it touches."""
    f = sensordata[..., adr + 1:adr + 4]
    n, t = sensordata[..., adr + 7:adr + 10], sensordata[..., adr + 10:adr + 13]
    world = f[..., 0:1] * n + f[..., 1:2] * t + f[..., 2:3] * np.cross(n, t)
    return -world, sensordata[..., adr + 4:adr + 7], sensordata[..., adr] > 0


def _use_mujoco_contact(spec, sphere_geom, plane_geom, friction: float) -> None:
    """Make MuJoCo collide a contact sphere with the ground (spheres never with each other), with the Hunt-Crossley
    force's dynamic friction, and add a contact sensor: the sphere's net contact force and point."""
    sphere_geom.contype, sphere_geom.conaffinity, sphere_geom.condim = 1, 0, 3
    sphere_geom.friction[0] = friction
    plane_geom.contype, plane_geom.conaffinity = 0, 1
    plane_geom.friction[0] = friction  # MuJoCo takes the larger of the two geoms' friction
    sensor = spec.add_sensor(name=f"{sphere_geom.name}__contact", type=mujoco.mjtSensor.mjSENS_CONTACT,
                             objtype=mujoco.mjtObj.mjOBJ_GEOM, objname=sphere_geom.name,
                             reftype=mujoco.mjtObj.mjOBJ_GEOM, refname=plane_geom.name)
    sensor.intprm[0] = sum(1 << int(f) for f in CONTACT_SENSOR_DATA)
    sensor.intprm[1] = 3  # reduce="netforce": the net force of all the sphere's contacts, in the world frame
    sensor.intprm[2] = 1


def skip_unused_stages(m: mujoco.MjModel) -> None:
    """Disable MuJoCo's collision detection and constraint solver where the model can have neither contacts (no two
    geometries' contype and conaffinity match, no explicit pairs) nor constraints (no equality constraints, joint or
    tendon limits, or friction loss): the plant's Hunt-Crossley contact and limit forces are applied forces, and
    with nothing for the solver, skipping it leaves every step unchanged. About a tenth of a bare step of H0918v3."""
    contype, conaffinity = m.geom_contype.astype(np.int64), m.geom_conaffinity.astype(np.int64)
    collides = bool(((contype[:, None] & conaffinity[None, :]) != 0).any()) or m.npair > 0
    if not collides:
        m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    constrained = (m.neq > 0 or bool(m.jnt_limited.any()) or bool(m.tendon_limited.any())
                   or bool((m.dof_frictionloss > 0).any()) or bool((m.tendon_frictionloss > 0).any()))
    if not collides and not constrained:
        m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)


def load_mjcf(path: str | Path, xml: str | None = None, extra_sites=(),
              contact_model: str = "hunt_crossley") -> PlantModel:
    """Load a scone-py MJCF model file (or its text, ``xml``), adding the sites and sensors the plant reads, and a
    site per (body name, point, site name) in ``extra_sites`` (device attachment points). ``contact_model`` (one of
    contact.CONTACT_MODELS) chooses who computes the foot contact."""
    p = Path(path)
    try:
        spec = mujoco.MjSpec.from_string(xml) if xml is not None else mujoco.MjSpec.from_file(str(p))
    except Exception as e:  # MuJoCo reports XML problems as ValueError with the line
        raise SconeError(f"cannot load MuJoCo model {p.name}: {e}", hint="check the MJCF file") from None
    numerics = {n.name: np.array(n.data, dtype=float) for n in spec.numerics}
    spec.nuserdata = max(spec.nuserdata, 3)  # the plant's control callback finds each simulation there (callback.py)
    texts = {t.name: _text(spec, t.name) for t in spec.texts}
    columns = (texts.get("scone-py:muscle_columns") or " ".join(mus.PARAM_COLUMNS)).split()
    if tuple(columns) != mus.PARAM_COLUMNS:
        raise SconeError(f"{p.name}: unexpected muscle columns {columns}", hint=f"expected {mus.PARAM_COLUMNS}")
    curves = texts.get("scone-py:muscle_curves") or "m2012fast"
    if curves not in mus.CURVE_FAMILIES:
        raise SconeError(f"{p.name}: unknown muscle curve family '{curves}'",
                         hint="use " + " or ".join(mus.CURVE_FAMILIES))

    # sites and velocity sensors at the contact spheres
    geoms = {g.name: g for g in spec.geoms}
    sphere_specs = []
    for key, text in texts.items():
        if not key.startswith("hunt_crossley:"):
            continue
        force = key.split(":", 1)[1]
        prm = numerics.get(key)
        if prm is None or prm.size != len(hc.PARAM_COLUMNS):
            raise SconeError(f"{p.name}: hunt_crossley:{force} needs a numeric with {len(hc.PARAM_COLUMNS)} values "
                             f"({' '.join(hc.PARAM_COLUMNS)})")
        planes = [geoms[n] for n in text.split() if n in geoms and geoms[n].type == mujoco.mjtGeom.mjGEOM_PLANE]
        if contact_model == "mujoco" and not planes:
            raise SconeError(f"{p.name}: hunt_crossley:{force} has no ground plane for MuJoCo's contact")
        for gname in text.split():
            g = geoms.get(gname)
            if g is None:
                raise SconeError(f"{p.name}: hunt_crossley:{force} names geometry '{gname}', which the model lacks")
            if g.type == mujoco.mjtGeom.mjGEOM_PLANE:
                continue
            if g.type != mujoco.mjtGeom.mjGEOM_SPHERE:
                raise SconeError(f"{p.name}: contact geometry '{gname}' must be a sphere or the ground plane")
            body = g.parent
            site = body.add_site(name=f"{gname}__contact", pos=g.pos, size=[g.size[0], 0, 0])
            sphere_specs.append((gname, float(g.size[0]), force, prm, body.name))
            s1 = spec.add_sensor(name=f"{gname}__linvel", type=mujoco.mjtSensor.mjSENS_FRAMELINVEL,
                                 objtype=mujoco.mjtObj.mjOBJ_SITE, objname=site.name)
            s2 = spec.add_sensor(name=f"{gname}__angvel", type=mujoco.mjtSensor.mjSENS_FRAMEANGVEL,
                                 objtype=mujoco.mjtObj.mjOBJ_SITE, objname=site.name)
            if contact_model == "mujoco":
                _use_mujoco_contact(spec, g, planes[0], float(prm[hc.PARAM_COLUMNS.index("dynamic_friction")]))
    bodies = {b.name: b for b in spec.bodies}
    for body, point, name in extra_sites:
        if body not in bodies:
            raise SconeError(f"{p.name} has no body '{body}'")
        bodies[body].add_site(name=name, pos=list(point), size=[0.005, 0, 0])
    m = spec.compile()
    skip_unused_stages(m)
    muscles, rows = [], []
    for i in range(m.nu):
        name = m.actuator(i).name
        if m.actuator_trntype[i] != mujoco.mjtTrn.mjTRN_TENDON:
            continue
        prm = numerics.get(f"muscle:{name}")
        if prm is None or prm.size != len(mus.PARAM_COLUMNS):
            raise SconeError(f"{p.name}: muscle actuator '{name}' has no 'muscle:{name}' numeric with "
                             f"{len(mus.PARAM_COLUMNS)} values")
        if prm[mus.LOPT] <= 0 or prm[mus.FMAX] <= 0 or prm[mus.LSLACK] <= 0:
            raise SconeError(f"{p.name}: muscle '{name}' needs positive max force, optimal fibre length and tendon "
                             f"slack length (got {prm[:3].tolist()})")
        muscles.append(name)
        rows.append(prm)
    if muscles and [m.actuator(i).name for i in range(len(muscles))] != muscles:
        raise SconeError(f"{p.name}: muscle actuators must come before other actuators")
    spheres = []
    for gname, radius, force, prm, body in sphere_specs:
        sph = ContactSphere(gname, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body), radius, force, prm)
        sph.site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{gname}__contact")
        sph.linvel_sensor = m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, f"{gname}__linvel")]
        sph.angvel_sensor = m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, f"{gname}__angvel")]
        if contact_model == "mujoco":
            sph.contact_sensor = m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, f"{gname}__contact")]
        spheres.append(sph)
    limits = []
    for key, coord in texts.items():
        if key.startswith("limit_force:"):
            law, columns = lim.OPENSIM, lim.PARAM_COLUMNS
        elif key.startswith("joint_limit:"):
            law, columns = lim.HYFYDY, lim.HYFYDY_COLUMNS
        else:
            continue
        name = key.split(":", 1)[1]
        prm = numerics.get(key)
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, coord.strip())
        if j < 0:
            raise SconeError(f"{p.name}: limit force {name} names coordinate '{coord}', which the model lacks")
        if prm is None or prm.size != len(columns):
            raise SconeError(f"{p.name}: {key} needs {len(columns)} values ({' '.join(columns)})")
        prm = np.concatenate([prm, np.zeros(len(lim.PARAM_COLUMNS) - prm.size)])
        limits.append(LimitForce(name, coord.strip(), int(m.jnt_dofadr[j]), int(m.jnt_qposadr[j]),
                                 m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE, prm, law))
    pm = PlantModel(p, m, muscles, np.array(rows).reshape(-1, len(mus.PARAM_COLUMNS)), curves, spheres, limits,
                    contact_model=contact_model)
    given = {k.split(":", 1)[1]: v for k, v in texts.items() if k.startswith("millard_curves:")}
    if given:
        from scone_py.model.millard import curves_from_opensim

        unknown = sorted(set(given) - set(muscles))
        if unknown:
            raise SconeError(f"{p.name}: millard_curves for unknown muscles {', '.join(unknown)}")
        try:
            pm.millard = [curves_from_opensim(dict(kv.split("=", 1) for kv in given[mn].split()))
                          if mn in given else None for mn in muscles]
        except (ValueError, KeyError) as e:
            raise SconeError(f"{p.name}: cannot read the millard_curves of a muscle: {e}") from None
    return pm


def _num_text(x: float) -> str:
    return "0" if x == 0 else "%.10g" % x


def mjcf_text(model_name: str, comment: str, timestep: float, gravity, plane: str | None, world: str,
              tendons: list[str], actuators: list[str], custom: list[str], extra: str = "") -> str:
    """An imported model's MJCF in scone-py's format: Euler integration, MuJoCo's collisions off (scone-py computes
    contact and limit forces), the ground plane, the bodies, spatial tendons and their force actuators, ``extra``
    sections and the ``<custom>`` data (docs/models.md)."""
    f = _num_text
    return f'''<!-- {comment} -->
<mujoco model="{model_name}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{f(timestep)}" gravity="{" ".join(f(g) for g in gravity)}" integrator="Euler"/>
  <default>
    <joint type="hinge" limited="false" damping="0" armature="0"/>
    <site size="0.004"/>
    <default class="contact">
      <geom contype="0" conaffinity="0" group="2" rgba="0.2 0.4 0.9 0.6" mass="0"/>
    </default>
  </default>
  <worldbody>
    <geom name="{plane or 'ground'}" type="plane" size="50 50 0.1" quat="0.7071067811865476 -0.7071067811865476 0 0" contype="0" conaffinity="0"/>
{world}
  </worldbody>
  <tendon>
{chr(10).join(tendons)}
  </tendon>
  <actuator>
{chr(10).join(actuators)}
  </actuator>
{extra}  <custom>
{chr(10).join(custom)}
  </custom>
</mujoco>
'''


def geom_and_site_lines(indent: str, geoms: list[str], sites: list[tuple[str, object]]) -> list[str]:
    """A body's contact geometry elements and its path-point sites (name, position), for imported models."""
    out = [f"{indent}  {g}" for g in geoms]
    out += [f'{indent}  <site name="{n}" pos="{" ".join(_num_text(x) for x in pos)}"/>' for n, pos in sites]
    return out
