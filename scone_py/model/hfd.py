"""Importing Hyfydy ``.hfd`` models onto scone-py's plant (as scone-py MJCF).

Hyfydy conventions (Hyfydy user manual, model section; reference/model.md 2):

* every body frame is at its centre of mass; ``pos`` is the initial COM position; a ``joint`` joins a parent and a
  child at ``pos_in_parent`` / ``pos_in_child`` (both relative to the COMs) and has ``limits`` (ranges in degrees
  per axis), ``limit_stiffness`` [N m/rad] and ``limit_damping``, defaulting to ``model_options``;
* ``dof`` blocks name the coordinates: ``source`` is ``<root>_t?`` / ``<root>_r?`` for the root body, ``<joint>_r?``
  (the axis before the side suffix, ``hip_rz_r``) for a joint rotation;
* contact: sphere ``geometry`` on bodies against a ``plane``; materials combine as ``k1 k2 / (k1 + k2)``, mean
  damping, ``sqrt(mu1 mu2)``; the Hunt-Crossley stiffness includes the sphere radius. scone-py converts it back to
  OpenSim's form, ``k_osim = 3 / (4 sqrt(r)) k_hfd^(3/2)``, so that the plant's Simbody law gives the same force;
* joint limit torque (``joint_force_pnld``): ``-k theta (1 + d omega)``, with ``theta`` the violation. scone-py reads
  ``omega`` as the rate of further violation (``omega`` signed like ``theta``), so that the term damps on both
  limits; limits with all-zero ranges weld the joint.

The result is an MJCF text in scone-py's format (docs/models.md), written by ``scone-py convert``.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from scone_py.core.errors import SconeError
from scone_py.core.sides import side_of, without_side
from scone_py.dsl.parser import load_file
from scone_py.dsl.propnode import PropNode
from scone_py.model.mjcf import geom_and_site_lines, mjcf_text
from scone_py.scenario.model_names import dof_axis, dof_joint, geometry_name, is_planar

#: what SCONE's default Hyfydy contact force uses when the scenario does not set it
DEFAULT_TRANSITION_VELOCITY = 0.1
#: a 3D joint's hinges, outermost first (flexion, adduction, rotation), and the root's rotations (without and with
#: use_omnidirectional_root_dofs): the importer's reading, which Hyfydy's manual does not fix (docs/models.md)
JOINT_ROTATION_ORDER = "zxy"
ROOT_ROTATION_ORDER = ("zxy", "yzx")


def _f(x: float) -> str:
    return "0" if x == 0 else "%.10g" % x


def _float(node: PropNode, text: str | None = None) -> float:
    """A number of the model file, or a located error."""
    raw = node.value if text is None else text
    try:
        return float(raw)
    except ValueError:
        raise node.error(f"'{node.key}' must be a number, not {raw!r}") from None


def _plane_slope(g: PropNode) -> float:
    """The slope [rad] of a plane geometry: its normal (``normal``, default -x, turned by ``ori``, degrees, x-y-z)
    is +y turned about z by it (a sloped ground, SCONE's Tutorial 4d). A plane that is not through the origin, or
    whose normal leaves the sagittal plane, is refused."""
    from scipy.spatial.transform import Rotation

    normal = np.array(_vec(g.get("normal"), (-1.0, 0.0, 0.0)), dtype=float)
    ori = _vec(g.get("ori"))
    n = Rotation.from_euler("xyz", ori, degrees=True).apply(normal / np.linalg.norm(normal))
    pos = np.array(_vec(g.get("pos")))
    if abs(n[2]) > 1e-9 or n[1] <= 0.0 or np.abs(pos).max() > 0:
        raise g.error(f"ground plane {_text(g, 'name')} is offset from the origin or tilted out of the sagittal "
                      "plane: scone-py's contact is against a ground through the origin, level or sloped about z",
                      at_key=True)
    slope = math.atan2(-n[0], n[1])
    return 0.0 if abs(slope) < 1e-12 else slope


def _vec(node: PropNode | None, default=(0.0, 0.0, 0.0)) -> tuple[float, float, float]:
    if node is None:
        return default
    if node.is_array:
        if len(node.children) != 3:
            raise node.error(f"'{node.key}' needs 3 numbers, not {len(node.children)}")
        return tuple(_float(c) for c in node.children)  # type: ignore[return-value]
    if node.children:
        return tuple(_float(node.get(k)) if node.get(k) is not None else 0.0 for k in "xyz")  # type: ignore
    parts = node.value.split()
    if len(parts) != 3:
        if node.value:
            raise node.error(f"'{node.key}' needs 3 numbers, not {node.value!r}")
        return default
    return tuple(_float(node, p) for p in parts)  # type: ignore[return-value]


def _range(node: PropNode) -> tuple[float, float]:
    """``lo..hi`` (or one number) of a range key."""
    lo, _, hi = node.value.partition("..")
    return _float(node, lo), _float(node, hi if hi else lo)


#: Hyfydy's muscle components the importer reads (the manual's point_path_muscle and joint_point_path_muscle)
MUSCLE_TYPES = ("point_path_muscle", "joint_point_path_muscle")



def _text(node: PropNode, key: str) -> str:
    """The value of ``node``'s required key ``key``, or a located error naming what is missing."""
    c = node.get(key)
    if c is None or (c.children and not c.value):
        raise node.error(f"'{node.key}' needs '{key} = ...'", at_key=True)
    return c.value


def _num(node: PropNode, key: str, default=None):
    c = node.get(key)
    if c is None:
        if default is None:
            raise node.error(f"'{node.key}' needs '{key}'", at_key=True)
        return default
    try:
        return float(c.value)
    except (ValueError, TypeError):
        raise c.error(f"'{key}' must be a number, not {c.value!r}") from None


def _sub(a, b):
    return tuple(x - y for x, y in zip(a, b))


def hfd_to_mjcf(path: str | Path, transition_velocity: float = DEFAULT_TRANSITION_VELOCITY,
                timestep: float = 0.0005, omnidirectional_root: bool = False, joint_compliance: bool = False) -> str:
    """MJCF text (scone-py format) of a Hyfydy model, planar or 3D (:func:`hfd_import`)."""
    return hfd_import(path, transition_velocity, timestep, omnidirectional_root, joint_compliance)[0]


#: the name of the slide joint that holds a compliant joint's translation along an axis (x, y or z)
COMPLIANCE_JOINT = "{joint}_compliance_{axis}"


def hfd_import(path: str | Path, transition_velocity: float = DEFAULT_TRANSITION_VELOCITY,
               timestep: float = 0.0005, omnidirectional_root: bool = False,
               joint_compliance: bool = False) -> tuple[str, list[str]]:
    """MJCF text (scone-py format) of a Hyfydy model, and the importer's notes (what it approximated or leaves
    unapplied). A planar model (every coordinate about z or along x and y) keeps its planar form. A 3D model
    (docs/models.md, "3D models") gets a 6-DOF root (slides x, y, z, then hinges about z, x, y, or with
    ``omnidirectional_root`` y, z, x: the heading first) and, per joint, one hinge per rotation axis that has a
    ``dof``, nested about z, x, y (OpenSim's flexion, adduction, rotation order for these models); an inverted
    source (``-hip_rx_l``) turns the hinge's axis round. Axes with neither a dof nor a range are welded (Hyfydy keeps
    them compliant, at the joint's limit stiffness).

    Hyfydy holds a joint together with a force, ``F = -k_p p - k_v v`` on the displacement p of the child's anchor
    from the parent's (``joint_force_pnld``; ``stiffness`` / ``damping`` per joint, else ``model_options``
    ``joint_stiffness`` [N/m] / ``joint_damping``). By default the joints are rigid (MuJoCo hinges); with
    ``joint_compliance`` each joint with a positive stiffness gets slide joints (x and y, and z in 3D) before its
    hinges, springs of stiffness k_p with damping ``joint_damping * 2 sqrt(k_p m)``, m the child body's mass
    (``damping_mode = critical_mass``, read as the child's critical damping)."""
    p = Path(path)
    root = load_file(p)
    model = root.get("model")
    if model is None:
        raise SconeError(f"{p.name} has no 'model' block", hint="a Hyfydy model file starts with model { ... }")
    name_node = model.get("name")
    model_name = name_node.value if name_node is not None else p.stem
    options = model.get("model_options") or PropNode()
    default_limit_k = _num(options, "joint_limit_stiffness", 0.0)
    default_limit_d = _num(options, "joint_limit_damping", 0.0)
    default_joint_k = _num(options, "joint_stiffness", 0.0)
    default_joint_d = _num(options, "joint_damping", 1.0)
    damping_mode = options.get("damping_mode")
    if joint_compliance and damping_mode is not None and damping_mode.value != "critical_mass":
        raise damping_mode.error(f"damping_mode '{damping_mode.value}' is not supported with joint_compliance "
                                 "(critical_mass only)")
    compliant_joints: list[str] = []
    materials = {}
    for m in model.select("material"):
        materials[_text(m, "name")] = m
    bodies, joints = {}, {}
    order = []
    for b in model.select("body"):
        name = _text(b, "name")
        bodies[name] = b
        order.append(name)
        for j in b.select("joint"):
            joints[name] = j
    for j in model.select("joint"):
        child = j.get("child")
        if child is None:
            raise j.error("a joint outside a body needs 'child'", at_key=True)
        joints[child.value] = j
    for key in ("joint_6dof",):
        if model.get(key) is not None:
            raise model.get(key).error(f"{key} is not supported by the importer", at_key=True)
    parent_of = {c: _text(j, "parent") for c, j in joints.items()}
    children: dict[str, list[str]] = {}
    for c in order:
        if c in parent_of:
            children.setdefault(parent_of[c], []).append(c)
    ground = next((b for b in order if _num(bodies[b], "mass", 0.0) == 0.0 and b not in parent_of), None)
    roots = [b for b in order if b not in parent_of and b != ground]
    if len(roots) != 1:
        raise SconeError(f"{p.name}: expected one root body (the pelvis), found {roots}")
    root_body = roots[0]
    # dofs
    dofs = model.select("dof")
    three_d = not is_planar(dofs)
    notes: list[str] = []
    root_dofs: dict[str, tuple] = {}
    joint_dofs: dict[str, dict[str, tuple]] = {}
    for d in dofs:
        dname, source = _text(d, "name"), _text(d, "source")
        sign = -1.0 if source.startswith("-") else 1.0
        source = source.lstrip("-")
        if sign < 0 and not three_d:
            raise d.error("inverted dof sources are not supported by the importer yet", at_key=True)
        axis, owner = "_" + dof_axis(source), dof_joint(source)
        rng = d.get("range")
        entry = (dname, axis, _range(rng) if rng is not None else (-90.0, 90.0),
                 _num(d, "default", 0.0), d, sign)
        if owner == root_body:
            root_dofs[axis] = entry
        else:
            joint_dofs.setdefault(owner, {})[axis] = entry
    # muscles and sites
    sites: dict[str, list[tuple[str, tuple]]] = {}
    tendons, actuators, numerics = [], [], []
    joint_torque_muscles: list[str] = []
    for m in model.children:
        if not m.key.endswith("muscle"):
            continue
        if m.key not in MUSCLE_TYPES:
            raise m.error(f"{m.key} is not supported by the importer ({' or '.join(MUSCLE_TYPES)} only)", at_key=True)
        mname = _text(m, "name")
        if m.key == "joint_point_path_muscle":
            joint_torque_muscles.append(mname)
        path_node = m.get("path")
        if path_node is None or not path_node.children:
            raise m.error(f"muscle '{mname}' needs a path {{ ... }} of at least two points", at_key=True)
        points = []
        for i, pt in enumerate(path_node.children, start=1):
            body = _text(pt, "body")
            if body not in bodies:
                raise pt.get("body").error(f"muscle {mname}: unknown body '{body}'")
            sname = f"{mname}-P{i}"
            sites.setdefault(body, []).append((sname, _vec(pt.get("pos"))))
            points.append(f'      <site site="{sname}"/>')
        tendons.append(f'    <spatial name="{mname}">\n' + "\n".join(points) + "\n    </spatial>")
        actuators.append(f'    <general name="{mname}" tendon="{mname}" gainprm="-1" biastype="none" '
                         'ctrllimited="false"/>')
        vals = (_num(m, "max_isometric_force"), _num(m, "optimal_fiber_length"), _num(m, "tendon_slack_length"),
                _num(m, "pennation_angle", 0.0), 10.0, 0.01)
        if vals[1] <= 0 or vals[0] <= 0 or vals[2] <= 0:
            raise m.error(f"muscle {mname} needs positive max_isometric_force, optimal_fiber_length and "
                          "tendon_slack_length", at_key=True)
        numerics.append(f'    <numeric name="muscle:{mname}" data="{" ".join(_f(v) for v in vals)}"/>')
    # contact geometry
    geoms: dict[str, list[str]] = {}
    contact_groups: dict[str, list[str]] = {}
    contact_params: dict[str, tuple] = {}
    sphere_params: dict[str, tuple] = {}  # spheres whose OpenSim-form stiffness differs from their force's
    plane_name = None
    slope = 0.0
    capsules: list[str] = []
    if joint_torque_muscles:
        notes.append(f"muscles {', '.join(joint_torque_muscles)} are joint_point_path_muscle: Hyfydy applies their "
                     "force as joint torques instead of forces at the path points, which on rigid joints is the same "
                     "generalised force (with joint_compliance = 1 they also pull on the joints' springs, as point "
                     "path muscles do)")
    for index, g in enumerate(model.select("geometry")):
        gname, gtype = geometry_name(g, index), _text(g, "type")
        body = _text(g, "body")
        mat = materials.get(_text(g, "material") if g.get("material") is not None else "default_material")
        if gtype == "plane":
            if body != ground:
                raise g.error("only a static ground plane is supported", at_key=True)
            slope = _plane_slope(g)
            plane_name = gname
            continue
        if gtype == "capsule" and three_d:
            geoms.setdefault(body, []).append(_display_capsule(g, gname))
            capsules.append(gname)
            continue
        if gtype != "sphere":
            raise g.error(f"contact geometry type '{gtype}' is not supported (spheres on a plane only)",
                          at_key=True)
        r = _num(g, "radius")
        pos = _vec(g.get("pos"))
        geoms.setdefault(body, []).append(
            f'<geom name="{gname}" type="sphere" pos="{" ".join(_f(x) for x in pos)}" size="{_f(r)}" '
            'class="contact"/>')
        side = side_of(body)
        force = f"foot_{side}" if side in ("l", "r") else f"contact_{body}"
        contact_groups.setdefault(force, []).append(gname)
        if mat is None:
            raise g.error("contact geometry needs a material (or a default_material)", at_key=True)
        k_hfd = _num(mat, "stiffness", 1e6)
        # combined Hyfydy stiffness of two equal materials is k/2; OpenSim stores each surface's k
        k_osim = 3.0 / (4.0 * math.sqrt(r)) * k_hfd ** 1.5
        mu_s = _num(mat, "static_friction", 1.0)
        mu_d = _num(mat, "dynamic_friction", mu_s)
        params = (k_osim, _num(mat, "damping", 1.0), mu_s, mu_d, 0.0, transition_velocity)
        if contact_params.setdefault(force, params) != params:  # a sphere of another radius in the same force
            sphere_params[gname] = params
    if geoms and plane_name is None:
        raise SconeError(f"{p.name}: contact spheres but no ground plane geometry")
    if capsules:
        notes.append(f"capsules {', '.join(capsules)} are display geometry only: scone-py's contact is the spheres "
                     "against the ground (Hyfydy's default collision detection also puts the capsules against the "
                     "ground, not against each other)")
    # joint limits (Hyfydy law)
    limits = []

    def compliance_lines(j, body: str, mass: float, indent: str) -> list[str]:
        """The slide joints of a compliant joint (see hfd_import), or none: rigid joints, or a zero stiffness."""
        k = _num(j, "stiffness", default_joint_k)
        if k <= 0.0:
            return []
        jname = _text(j, "name") if j.get("name") is not None else body
        compliant_joints.append(jname)
        if not joint_compliance:
            return []
        c = _num(j, "damping", default_joint_d) * 2.0 * math.sqrt(k * mass)
        return [f'{indent}  <joint name="{COMPLIANCE_JOINT.format(joint=jname, axis=ax)}" type="slide" '
                f'axis="{_axis_text(ax, 1.0)}" limited="false" stiffness="{_f(k)}" damping="{_f(c)}"/>'
                for ax in ("xyz" if three_d else "xy")]

    def body_xml(name: str, indent: str) -> str:
        b = bodies[name]
        mass = _num(b, "mass")
        inertia = _vec(b.get("inertia"))
        lines = []
        if name == root_body:
            lines.append(f'{indent}<body name="{name}">')
            if three_d:
                order = ROOT_ROTATION_ORDER[bool(omnidirectional_root)]
                rotations = tuple(f"_r{ax}" for ax in order)
                axes = [("_tx", "slide"), ("_ty", "slide"), ("_tz", "slide")] + [(r, "hinge") for r in rotations]
            else:
                axes = [("_tx", "slide"), ("_ty", "slide"), ("_rz", "hinge")]
            for axis, jtype in axes:
                if axis not in root_dofs:
                    raise SconeError(f"{p.name}: the root body needs a dof with source {root_body}{axis}"
                                     + (" (a 3D model's root has all six)" if three_d else " (planar models only)"))
                dname, sign = root_dofs[axis][0], root_dofs[axis][5]
                ax = _axis_text(axis[-1], sign)
                lines.append(f'{indent}  <joint name="{dname}" type="{jtype}" axis="{ax}" limited="false"/>')
        elif three_d:
            lines.append(_joint_3d(name, indent, mass))
        else:
            j = joints[name]
            pin = _vec(j.get("pos_in_parent"))
            pic = _vec(j.get("pos_in_child"))
            ranges = _limit_ranges(j)
            free_axes = [ax for ax, (lo, hi) in ranges.items() if lo != hi] if ranges else ["z"]
            lines.append(f'{indent}<body name="{name}" pos="{" ".join(_f(x) for x in _sub(pin, pic))}">')
            lines += compliance_lines(j, name, mass, indent)
            if free_axes:
                if free_axes != ["z"]:
                    raise j.error(f"joint {j.get('name').value} rotates about {free_axes}; the importer supports "
                                  "planar models (rotation about z only)", at_key=True)
                jname = _text(j, "name")
                dof = joint_dofs.get(jname, {}).get("_rz")
                dname = dof[0] if dof else jname
                lo, hi = ranges.get("z", (-180.0, 180.0))
                lines.append(f'{indent}  <joint name="{dname}" pos="{" ".join(_f(x) for x in pic)}" axis="0 0 1" '
                             f'range="{_f(math.radians(lo))} {_f(math.radians(hi))}"/>')
                k = _num(j, "limit_stiffness", default_limit_k)
                d = _num(j, "limit_damping", default_limit_d)
                if k > 0:
                    limits.append((jname, dname, lo, hi, k, d))
        lines.append(f'{indent}  <inertial pos="0 0 0" mass="{_f(mass)}" diaginertia="'
                     f'{" ".join(_f(max(x, 1e-9)) for x in inertia)}"/>')
        lines += geom_and_site_lines(indent, geoms.get(name, []), sites.get(name, []))
        for c in children.get(name, []):
            lines.append(body_xml(c, indent + "  "))
        lines.append(f"{indent}</body>")
        return "\n".join(lines)

    def _joint_3d(name: str, indent: str, mass: float) -> str:
        """A 3D joint's body line and its hinges (one per rotation axis with a dof, nested about z, x, y)."""
        j = joints[name]
        jname = _text(j, "name")
        if j.get("ref_ori") is not None:
            raise j.get("ref_ori").error(f"joint {jname}: 'ref_ori' is not supported by the importer", at_key=True)
        pin, pic = _vec(j.get("pos_in_parent")), _vec(j.get("pos_in_child"))
        ranges = _limit_ranges(j)
        own = joint_dofs.get(jname, {})
        unknown = sorted(set(own) - {"_rx", "_ry", "_rz"})
        if unknown:
            raise own[unknown[0]][4].error(f"dof of joint {jname}: a joint rotates (_rx, _ry, _rz); "
                                           f"'{unknown[0]}' is a root body's translation", at_key=True)
        out = [f'{indent}<body name="{name}" pos="{" ".join(_f(x) for x in _sub(pin, pic))}">']
        out += compliance_lines(j, name, mass, indent)
        welded = []
        k = _num(j, "limit_stiffness", default_limit_k)
        d = _num(j, "limit_damping", default_limit_d)
        for ax in JOINT_ROTATION_ORDER:
            entry = own.get(f"_r{ax}")
            lo, hi = ranges[ax] if ranges else (-180.0, 180.0)
            if entry is None:
                if lo != hi:
                    raise j.error(f"joint {jname} rotates about {ax} ({_f(lo)}..{_f(hi)} deg) but no dof names that "
                                  f"rotation: add dof {{ name = ... source = {_source_name(jname, ax)} }}",
                                  at_key=True)
                welded.append(ax)
                continue
            dname, sign, (dlo, dhi) = entry[0], entry[5], entry[2]
            out.append(f'{indent}  <joint name="{dname}" pos="{" ".join(_f(x) for x in pic)}" '
                       f'axis="{_axis_text(ax, sign)}" range="{_f(math.radians(dlo))} {_f(math.radians(dhi))}"/>')
            if ranges and k > 0:  # the limits are the joint's rotation about +axis; the coordinate is sign * it
                qlo, qhi = (lo, hi) if sign > 0 else (-hi, -lo)
                limits.append((f"{jname}_r{ax}", dname, qlo, qhi, k, d))
        if welded:
            welded_axes.append(f"{jname} ({', '.join(welded)})")
        return "\n".join(out)

    welded_axes: list[str] = []
    world = body_xml(root_body, "    ")
    if compliant_joints and joint_compliance:
        notes.append(f"joints {', '.join(compliant_joints)} are compliant (joint_stiffness, joint_damping): each "
                     f"gives along slide joints {COMPLIANCE_JOINT.format(joint='<joint>', axis='x')}, _y"
                     + (", _z" if three_d else "") + " (docs/models.md, 'Compliant joints')")
    elif compliant_joints:
        notes.append(f"the joint constraint forces (joint_stiffness of joints {', '.join(compliant_joints)}) are not "
                     "applied: the joints are rigid (ModelHyfydy joint_compliance = 1, or scone-py convert "
                     "--joint-compliance, makes them Hyfydy's springs; docs/fidelity.md, 'Compliant joints')")
    if welded_axes:
        notes.append("rotations without a dof are welded (Hyfydy keeps them compliant at the joint's limit "
                     "stiffness): " + "; ".join(welded_axes))
    joint_names = " ".join(f"{j.get('name').value} {child}" for child, j in joints.items() if j.get("name") is not None)
    custom = ['    <text name="scone-py:format" data="1"/>',
              '    <text name="scone-py:source" data="' + p.name + '"/>',
              '    <text name="scone-py:joints" data="' + joint_names + '"/>',
              '    <text name="scone-py:muscle_columns" data="max_isometric_force optimal_fiber_length '
              'tendon_slack_length pennation_angle max_contraction_velocity minimum_activation"/>',
              '    <text name="scone-py:muscle_curves" data="m2012fast"/>'] + numerics
    custom.append('    <text name="scone-py:hunt_crossley_columns" data="stiffness dissipation static_friction '
                  'dynamic_friction viscous_friction transition_velocity"/>')
    for force, members in contact_groups.items():
        custom.append(f'    <text name="hunt_crossley:{force}" data="{" ".join([plane_name] + members)}"/>')
        custom.append(f'    <numeric name="hunt_crossley:{force}" '
                      f'data="{" ".join(_f(x) for x in contact_params[force])}"/>')
    for gname, params in sphere_params.items():
        custom.append(f'    <numeric name="hunt_crossley_sphere:{gname}" data="{" ".join(_f(x) for x in params)}"/>')
    if slope:
        custom.append(f'    <numeric name="ground_slope" data="{_f(slope)}"/>')
    custom.append('    <text name="scone-py:joint_limit_columns" data="lower_limit upper_limit limit_stiffness '
                  'limit_damping"/>')
    for jname, dname, lo, hi, k, d in limits:
        custom.append(f'    <text name="joint_limit:{jname}" data="{dname}"/>')
        custom.append(f'    <numeric name="joint_limit:{jname}" data="{_f(lo)} {_f(hi)} {_f(k)} {_f(d)}"/>')
    motors = model.select("joint_motor")
    if motors:
        custom.append('    <text name="scone-py:joint_motor_columns" data="max_torque stiffness damping target_x '
                      'target_y target_z"/>')
    for jm in motors:
        joint = _text(jm, "joint")
        name_node = jm.get("name")
        mname = name_node.value if name_node is not None and name_node.value else f"{joint}_motor"  # Hyfydy: optional
        if joint not in {c.value for c in (j.get("name") for j in joints.values()) if c is not None}:
            raise jm.get("joint").error(f"joint_motor {mname}: unknown joint '{joint}'")
        target = _vec(jm.get("target_ori"))
        vals = (_num(jm, "max_torque", 0.0), _num(jm, "stiffness", 0.0), _num(jm, "damping", 0.0)) + target
        custom.append(f'    <text name="joint_motor:{mname}" data="{joint}"/>')
        custom.append(f'    <numeric name="joint_motor:{mname}" data="{" ".join(_f(x) for x in vals)}"/>')
        notes.append(f"joint_motor {mname} (on {joint}) acts per coordinate of its joint, each an actuator named like "
                     "the coordinate (Hyfydy's acts on the 3D rotation vector; docs/models.md)")
    gravity = _vec(model.get("gravity"), (0.0, -9.81, 0.0))

    text = mjcf_text(model_name, f"{model_name}: imported by scone-py from {p.name} (Hyfydy model). Body frames at "
                     "the centres of mass,\n     as in Hyfydy. MuJoCo collisions off: scone-py computes contact and "
                     "joint limits (see <custom>).", timestep, gravity, plane_name, world, tendons, actuators, custom)
    return text, notes


def _limit_ranges(joint: PropNode) -> dict[str, tuple[float, float]]:
    """A joint's ``limits`` per axis [deg] (an axis left out is 0..0); empty when the joint has no limits."""
    lim = joint.get("limits")
    ranges = {}
    if lim is not None:
        for ax in "xyz":
            c = lim.get(ax)
            ranges[ax] = _range(c) if c is not None else (0.0, 0.0)
    return ranges


def _axis_text(axis: str, sign: float) -> str:
    """A coordinate's MJCF axis: the unit vector of x, y or z, turned round for an inverted dof source."""
    unit = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1)}[axis]
    return " ".join(str(int(sign * u)) if u else "0" for u in unit)


def _source_name(joint: str, axis: str) -> str:
    """The dof source of a joint's rotation about ``axis``: the axis before the side suffix (``hip_rx_r``)."""
    side = side_of(joint)
    if side in ("l", "r"):
        return f"{without_side(joint)}_r{axis}_{side}"
    return f"{joint}_r{axis}"


def _display_capsule(g: PropNode, name: str) -> str:
    """A Hyfydy capsule (axis along its y, ``height`` the cylinder's length, ``ori`` x-y-z Euler degrees) as an
    MJCF display geom (MuJoCo's capsule axis is z; no mass, no collisions)."""
    from scipy.spatial.transform import Rotation

    r, height = _num(g, "radius"), _num(g, "height")
    turn = Rotation.from_euler("xyz", _vec(g.get("ori")), degrees=True) * Rotation.from_euler("x", -90, degrees=True)
    x, y, z, w = turn.as_quat()
    pos = _vec(g.get("pos"))
    return (f'<geom name="{name}" type="capsule" pos="{" ".join(_f(v) for v in pos)}" '
            f'quat="{" ".join(_f(round(v, 12)) for v in (w, x, y, z))}" size="{_f(r)} {_f(height / 2)}" '
            'contype="0" conaffinity="0" group="1" mass="0" rgba="0.8 0.7 0.6 0.4"/>')
