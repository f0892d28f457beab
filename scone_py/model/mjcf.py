"""scone-py MJCF models: a MuJoCo model plus the muscle, contact and limit-force data stored in its ``<custom>``.

File format (docs/models.md): standard MJCF with

* one spatial tendon and one ``general`` actuator (``gainprm="-1"``, no bias, no control limits) per muscle, both
  named after the muscle, so that ``ctrl`` is the tendon force in N and ``actuator_length`` the MTU length;
* ``<numeric name="muscle:<name>" data="Fmax l_opt l_slack pennation v_max a_min"/>`` per muscle (columns listed in
  ``<text name="scone-py:muscle_columns">``), and ``<text name="scone-py:muscle_curves">`` naming the curve family;
* per Hunt-Crossley force ``<text name="hunt_crossley:<force>" data="plane sphere sphere ..."/>`` and
  ``<numeric name="hunt_crossley:<force>" data="stiffness dissipation mu_s mu_d mu_v v_transition"/>`` (and
  ``<numeric name="ground_slope" data="angle"/>`` for a ground plane turned about z [rad]); spheres are
  sphere geoms (MuJoCo collisions off), the plane a plane geom;
* per limit force ``<text name="limit_force:<name>" data="<coordinate>"/>`` and ``<numeric
  name="limit_force:<name>" data="upper_deg k_upper lower_deg k_lower damping transition_deg"/>``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from scone_py.core.errors import SconeError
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
class JointMotor:
    """One coordinate of a Hyfydy ``joint_motor`` (devices.laws.MOTOR): the actuator is named like the coordinate."""

    name: str
    motor: str
    joint: int
    stiffness: float  # [N m/rad]
    damping: float  # [N m s/rad]
    target: float  # [rad], in the coordinate's sign
    max_torque: float  # [N m]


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
    #: the ground plane's slope [rad]: through the origin, turned about z (its normal (-sin, cos, 0)); from a
    #: ``<numeric name="ground_slope" data="angle"/>`` (SCONE's sloped ground, Tutorial 4d)
    ground_slope: float = 0.0
    #: the Hunt-Crossley dissipation integrated "semi_implicit" (default: a backward-Euler damper) or "explicit"
    contact_damping: str = "semi_implicit"
    #: the friction law's integration (contact.FRICTION_SCHEMES); compile_model sets it per model kind
    friction_integration: str = "semi_implicit"
    #: the normal force the explicit and semi-implicit friction read (contact.FRICTION_NORMAL_FORCES)
    friction_normal_force: str = "hunt_crossley"
    #: the muscle paths computed by the plant's kernel (MusclePaths), and the model the plant then steps: ``mj``
    #: without the muscles' tendons and actuators (MuJoCo's tendon stage is about half of its step). None where a
    #: path is not one of fixed via points, or something else refers to a muscle's tendon or actuator: the plant
    #: then steps ``mj`` and MuJoCo computes the paths
    paths: "MusclePaths | None" = None
    mj_plant: mujoco.MjModel | None = None
    #: the joint motors' coordinates, whose torque inputs the controllers drive (``<custom>`` joint_motor:NAME)
    motors: list[JointMotor] = field(default_factory=list)
    #: what the importer of a .hfd model approximated or left unapplied (scone_py.model.hfd.hfd_import's notes)
    import_notes: list[str] = field(default_factory=list)

    def is_3d(self) -> bool:
        """Whether any coordinate leaves the sagittal plane (a hinge not about z, a slide along z, a ball or free
        joint)."""
        m = self.mj
        for j in range(m.njnt):
            t, axis = m.jnt_type[j], m.jnt_axis[j]
            if t in (mujoco.mjtJoint.mjJNT_BALL, mujoco.mjtJoint.mjJNT_FREE):
                return True
            if t == mujoco.mjtJoint.mjJNT_HINGE and (abs(axis[0]) > 1e-12 or abs(axis[1]) > 1e-12):
                return True
            if t == mujoco.mjtJoint.mjJNT_SLIDE and abs(axis[2]) > 1e-12:
                return True
        return False

    def stepping_model(self) -> mujoco.MjModel:
        """The MjModel the plant steps: ``mj_plant`` brought up to date with ``mj`` (a scenario changes masses and
        inertias after loading, AddedMass and body-mass scaling; a benchmark the options), or ``mj`` itself."""
        if self.mj_plant is None:
            return self.mj
        copy_model_values(self.mj, self.mj_plant)
        return self.mj_plant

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


@dataclass
class MusclePaths:
    """Muscle paths of via points, as the plant's kernel reads them: per point (site, body, kind, coordinate's qpos
    address, its dof address, first row in ``functions``), the points of muscle m at rows ``start[m]`` to
    ``start[m + 1] - 1``; per joint (1 for a hinge, 0 for a slide; its dof), and per (body, joint) whether the joint
    moves the body. A point's kind (plant.kernels): fixed, conditional (active while its coordinate lies in the
    range of its ``functions`` row: low, high) or moving (its location in its body three SIMM splines of its
    coordinate, x, y, z, each a header row (number of knots) and a row per knot (x, y, b, c, d))."""

    points: np.ndarray  # (n_points, 6) int64
    start: np.ndarray  # (n_muscles + 1,) int64
    joints: np.ndarray  # (njnt, 2) int64
    moves: np.ndarray  # (nbody, njnt) int64
    functions: np.ndarray  # (rows, 5) float64


#: columns of a path point row (MusclePaths.points)
POINT_COLUMNS = ("site", "body", "kind", "coordinate_qpos", "coordinate_dof", "function_row")
#: kinds of path point (its "kind" column): fixed in its body, active only while a coordinate lies in a range
#: (OpenSim's ConditionalPathPoint), located by functions of a coordinate (MovingPathPoint)
FIXED_POINT, CONDITIONAL_POINT, MOVING_POINT = 0, 1, 2


def path_point_functions(p: Path, m: mujoco.MjModel, texts: dict, numerics: dict) -> dict[int, tuple]:
    """The conditional and moving path points of an MJCF's custom data, by site id: (kind, qpos address, dof
    address, function rows). ``<text name="path_point:SITE" data="conditional COORD">`` with ``<numeric
    name="path_point:SITE" data="low high">``, or ``data="moving COORD"`` with the numeric ``n x1..xn y1..yn``
    three times (the x, y and z locations' SIMM spline knots, OpenSim's MovingPathPoint)."""
    from scone_py.model.osim_functions import SimmSpline

    out = {}
    for key, value in texts.items():
        if not key.startswith("path_point:"):
            continue
        site_name = key.split(":", 1)[1]
        site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, site_name)
        kind, _, coord = value.strip().partition(" ")
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, coord.strip())
        prm = numerics.get(key)
        if site < 0 or j < 0 or kind not in ("conditional", "moving") or prm is None:
            raise SconeError(f"{p.name}: {key} needs a site, 'conditional COORD' or 'moving COORD' of a joint of the "
                             "model, and its numeric")
        if kind == "conditional":
            if prm.size != 2:
                raise SconeError(f"{p.name}: {key} needs its range (low high)")
            rows = np.array([[prm[0], prm[1], 0.0, 0.0, 0.0]])
            code = CONDITIONAL_POINT
        else:
            rows, at = [], 0
            for _ in range(3):
                n = int(prm[at]) if prm.size > at else 0
                if n < 2 or prm.size < at + 1 + 2 * n:
                    raise SconeError(f"{p.name}: {key} needs three splines (n x1..xn y1..yn each)")
                spline = SimmSpline.through(prm[at + 1:at + 1 + n], prm[at + 1 + n:at + 1 + 2 * n])
                rows.append(np.array([[n, 0.0, 0.0, 0.0, 0.0]]))
                rows.append(np.column_stack([spline.x, spline.y, spline.b, spline.c, spline.d]))
                at += 1 + 2 * n
            rows = np.vstack(rows)
            code = MOVING_POINT
        out[site] = (code, int(m.jnt_qposadr[j]), int(m.jnt_dofadr[j]), rows)
    return out


def muscle_paths(m: mujoco.MjModel, n_muscles: int, point_functions: dict | None = None) -> MusclePaths | None:
    """The paths of the first n_muscles actuators' tendons, or None where the kernel cannot compute them in
    MuJoCo's stead: a path with wrapping geometry or a pulley, a tendon with limits, springs, damping, friction
    loss or armature, a sensor, equality or other actuator that refers to a muscle's tendon or actuator, or a joint
    other than a hinge or a slide. ``point_functions``: the conditional and moving points (path_point_functions)."""
    if n_muscles == 0 or m.nu < n_muscles:
        return None
    tendons = [int(m.actuator_trnid[i, 0]) for i in range(n_muscles)]
    tendon = int(mujoco.mjtTrn.mjTRN_TENDON)
    if len(set(tendons)) != n_muscles or any(int(m.actuator_trntype[i]) != tendon for i in range(n_muscles)):
        return None
    if any(int(m.actuator_trnid[i, 0]) in tendons for i in range(n_muscles, m.nu)
           if int(m.actuator_trntype[i]) == tendon):
        return None
    for t in tendons:
        if (m.tendon_limited[t] or m.tendon_frictionloss[t] > 0 or np.any(m.tendon_stiffness[t] != 0)
                or np.any(m.tendon_damping[t] != 0) or np.any(m.tendon_armature[t] != 0)):
            return None
    # (MuJoCo's enums compare with Python ints, not with numpy's)
    refers = {int(mujoco.mjtObj.mjOBJ_TENDON), int(mujoco.mjtObj.mjOBJ_ACTUATOR)}
    tendon_sensors = {int(getattr(mujoco.mjtSensor, f"mjSENS_{k}"))
                      for k in ("TENDONPOS", "TENDONVEL", "ACTUATORPOS", "ACTUATORVEL", "ACTUATORFRC")}
    for i in range(m.nsensor):
        if int(m.sensor_objtype[i]) in refers or int(m.sensor_type[i]) in tendon_sensors:
            return None
    if any(int(m.eq_type[i]) == int(mujoco.mjtEq.mjEQ_TENDON) for i in range(m.neq)):
        return None
    if any(int(t) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)) for t in m.jnt_type):
        return None
    points, start = [], [0]
    for t in tendons:
        adr, num = int(m.tendon_adr[t]), int(m.tendon_num[t])
        if num < 2 or any(int(w) != int(mujoco.mjtWrap.mjWRAP_SITE) for w in m.wrap_type[adr:adr + num]):
            return None
        points += [int(s) for s in m.wrap_objid[adr:adr + num]]
        start.append(len(points))
    rows, functions = [], [np.zeros((0, 5))]
    at = 0
    for site in points:
        kind, qadr, dadr, fn = (point_functions or {}).get(site, (FIXED_POINT, 0, 0, None))
        rows.append((site, int(m.site_bodyid[site]), kind, qadr, dadr, at if fn is not None else 0))
        if fn is not None:
            functions.append(fn)
            at += fn.shape[0]
    joints = np.array([[int(int(m.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_HINGE)), int(m.jnt_dofadr[j])]
                       for j in range(m.njnt)], dtype=np.int64).reshape(-1, 2)
    moves = np.zeros((m.nbody, m.njnt), dtype=np.int64)
    for b in range(m.nbody):
        a = b
        while a > 0:
            for j in range(m.body_jntadr[a], m.body_jntadr[a] + m.body_jntnum[a]):
                moves[b, j] = 1
            a = int(m.body_parentid[a])
    return MusclePaths(np.array(rows, dtype=np.int64).reshape(-1, len(POINT_COLUMNS)), np.array(start, dtype=np.int64),
                       joints, moves, np.ascontiguousarray(np.vstack(functions), dtype=np.float64))


def couple_joints(m: mujoco.MjModel, qpos: np.ndarray, qvel: np.ndarray | None = None) -> None:
    """Put the joints that joint equality constraints couple to another joint where the constraints hold (in place,
    the last axis of qpos and qvel the model's): y - y0 = c0 + c1 x + ... + c4 x^4 with x the other joint's position
    less its reference x0 (MuJoCo's mjEQ_JOINT), and its velocity (c1 + 2 c2 x + ... ) times the other's. An imported
    OpenSim model's transform axes that are functions of a coordinate are such joints (scone_py.model.osim); an
    initial state that starts them where the constraint holds starts without a jolt."""
    for j1, j2, coef in joint_couplings(m):
        a1 = int(m.jnt_qposadr[j1])
        x = _followed(m, qpos, j2)
        qpos[..., a1] = m.qpos0[a1] + np.polynomial.polynomial.polyval(x, coef)
        if qvel is not None:
            qvel[..., int(m.jnt_dofadr[j1])] = _slope(x, coef) * qvel[..., int(m.jnt_dofadr[j2])]


def joint_couplings(m: mujoco.MjModel) -> list[tuple[int, int, np.ndarray]]:
    """The active joint equality constraints that couple a joint to another (couple_joints): per constraint the
    coupled joint, the joint it follows and the polynomial's coefficients (lowest power first)."""
    return [(int(m.eq_obj1id[i]), int(m.eq_obj2id[i]), np.asarray(m.eq_data[i, :5], dtype=float))
            for i in range(m.neq) if int(m.eq_type[i]) == int(mujoco.mjtEq.mjEQ_JOINT)
            and int(m.eq_obj2id[i]) >= 0 and m.eq_active0[i]]


def onto_coordinates(m: mujoco.MjModel, qpos: np.ndarray, force: np.ndarray, couplings=None) -> np.ndarray:
    """Generalised forces (last axis the model's dofs) with each coupled joint's share moved onto the joint it follows:
    the coordinate's force is its own plus the coupled joint's times dy/dx (the virtual work of a coupled slide,
    y = p(x), is F_y dy = F_y p'(x) dx), as an OpenSim coordinate's generalised force includes its joint's
    translations that are functions of it. The coupled joints' entries are left as they were."""
    out = np.array(force, dtype=float, copy=True)
    for j1, j2, coef in joint_couplings(m) if couplings is None else couplings:
        out[..., int(m.jnt_dofadr[j2])] += _slope(_followed(m, qpos, j2), coef) * force[..., int(m.jnt_dofadr[j1])]
    return out


def _followed(m: mujoco.MjModel, qpos: np.ndarray, j: int) -> np.ndarray:
    """The position of joint j that a coupled joint follows, less its reference (MuJoCo's x - x0)."""
    return qpos[..., int(m.jnt_qposadr[j])] - m.qpos0[int(m.jnt_qposadr[j])]


def _slope(x: np.ndarray, coef: np.ndarray) -> np.ndarray:
    """dy/dx of a coupling's polynomial (coefficients lowest power first) at x."""
    return np.polynomial.polynomial.polyval(x, np.polynomial.polynomial.polyder(coef))


def without_muscle_tendons(spec: mujoco.MjSpec, muscles: list[str]) -> mujoco.MjModel:
    """The model of ``spec`` without the named muscles' tendons and actuators (bodies, joints, sites, geometries
    and sensors keep their ids), with the same stages skipped."""
    s = spec.copy()
    names = set(muscles)
    for a in [a for a in s.actuators if a.name in names]:
        s.delete(a)
    for t in [t for t in s.tendons if t.name in names]:
        s.delete(t)
    m = s.compile()
    skip_unused_stages(m)
    return m


#: MjModel array fields of the elements a model without its muscle tendons keeps, with the same ids
_KEPT_PREFIXES = ("body_", "jnt_", "dof_", "geom_", "site_", "sensor_", "qpos0", "qpos_spring")


def copy_model_values(src: mujoco.MjModel, dst: mujoco.MjModel) -> None:
    """Copy into dst (src without some tendons and actuators) src's options and the values of its bodies, joints,
    dofs, geometries, sites and sensors; recompute dst's derived constants (mj_setConst) where any changed."""
    copy_options(src, dst)
    changed = False
    for name in dir(src):
        if not name.startswith(_KEPT_PREFIXES):
            continue
        a = getattr(src, name)
        if not isinstance(a, np.ndarray):
            continue
        b = getattr(dst, name)
        if b.shape != a.shape:
            raise ValueError(f"the plant's model differs from the loaded one in {name}")
        if not np.array_equal(a, b, equal_nan=a.dtype.kind == "f"):
            b[...] = a
            changed = True
    if changed:
        mujoco.mj_setConst(dst, mujoco.MjData(dst))


def copy_options(src: mujoco.MjModel, dst: mujoco.MjModel) -> None:
    """Copy the physics options (``opt``: timestep, gravity, integrator, disable flags, ...) of src into dst."""
    for name in dir(src.opt):
        if name.startswith("_"):
            continue
        value = getattr(src.opt, name)
        if callable(value):
            continue
        if isinstance(value, np.ndarray):
            getattr(dst.opt, name)[...] = value
        else:
            try:
                setattr(dst.opt, name, value)
            except AttributeError:  # read-only
                pass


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
            own = numerics.get(f"hunt_crossley_sphere:{gname}", prm)  # a sphere's own parameters, if given
            if own.size != len(hc.PARAM_COLUMNS):
                raise SconeError(f"{p.name}: hunt_crossley_sphere:{gname} needs {len(hc.PARAM_COLUMNS)} values")
            sphere_specs.append((gname, float(g.size[0]), force, own, body.name))
            spec.add_sensor(name=f"{gname}__linvel", type=mujoco.mjtSensor.mjSENS_FRAMELINVEL,
                            objtype=mujoco.mjtObj.mjOBJ_SITE, objname=site.name)
            spec.add_sensor(name=f"{gname}__angvel", type=mujoco.mjtSensor.mjSENS_FRAMEANGVEL,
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
                    contact_model=contact_model, motors=_joint_motors(p, m, texts, numerics))
    point_functions = path_point_functions(p, m, texts, numerics)
    pm.paths = muscle_paths(m, len(muscles), point_functions)
    if pm.paths is None and point_functions:
        raise SconeError(f"{p.name}: its conditional and moving path points need the plant's own muscle paths, "
                         "which this model rules out (muscle_paths: wrapping, tendon sensors, ...)")
    if pm.paths is not None:
        pm.mj_plant = without_muscle_tendons(spec, muscles)
    if "ground_slope" in numerics:
        pm.ground_slope = float(numerics["ground_slope"][0])
        if pm.ground_slope and contact_model == "mujoco":
            raise SconeError(f"{p.name}: a sloped ground is simulated by scone-py's Hunt-Crossley contact only",
                             hint="leave contact_model out (hunt_crossley)")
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


def _joint_motors(p: Path, m: mujoco.MjModel, texts: dict, numerics: dict) -> list[JointMotor]:
    """The coordinates of each ``joint_motor:NAME`` (its joint's hinges, through ``scone-py:joints``), with the
    motor's stiffness, damping, torque limit and the target's component about each hinge's axis."""
    pairs = (texts.get("scone-py:joints") or "").split()
    body_of = dict(zip(pairs[::2], pairs[1::2]))
    out = []
    for key, joint in texts.items():
        if not key.startswith("joint_motor:"):
            continue
        name, joint = key.split(":", 1)[1], joint.strip()
        prm = numerics.get(key)
        if prm is None or prm.size != 6:
            raise SconeError(f"{p.name}: {key} needs 6 values (max_torque stiffness damping target_x target_y "
                             "target_z)")
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body_of.get(joint, ""))
        if b < 0:
            raise SconeError(f"{p.name}: joint_motor {name} names joint '{joint}', which the model lacks")
        for j in range(m.njnt):
            if m.jnt_bodyid[j] != b or m.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
                continue
            axis = m.jnt_axis[j]
            a = int(np.argmax(np.abs(axis)))
            target = float(np.sign(axis[a])) * math.radians(prm[3 + a])
            out.append(JointMotor(m.joint(j).name, name, j, float(prm[1]), float(prm[2]), target,
                                  float(prm[0]) if prm[0] > 0 else math.inf))
    return out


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
