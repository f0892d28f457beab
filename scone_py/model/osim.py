"""Importing OpenSim ``.osim`` models (OpenSim 3, file version 30000, and OpenSim 4, 40000 and later) onto
scone-py's plant, as scone-py MJCF, without OpenSim.

What is read (OpenSim's own property names and units):

* bodies: ``mass``, ``mass_center``, inertia (``inertia_xx`` ... in OpenSim 3, six values ``inertia`` in 4); the
  MJCF body frame is the OpenSim body frame;
* joints: ``PinJoint`` (a hinge about the joint frame's z axis), ``WeldJoint`` (fixed), ``CustomJoint`` whose
  transform axes are the identity of one coordinate each (``LinearFunction`` 1 0), constant (a fixed translation
  or rotation, any value), or a function of one of the joint's coordinates (``SimmSpline``, ``LinearFunction``,
  ``PolynomialFunction``: an OpenSim 3 knee's translations): a slide or hinge of its own, coupled to the
  coordinate by a MuJoCo joint equality constraint on the function's quartic fit over the coordinate's range
  (the largest difference reported; ``couple_joints`` starts such joints where the constraint holds); the joint
  frames are ``location_in_parent`` / ``orientation_in_parent`` and ``location`` / ``orientation`` in OpenSim 3,
  ``PhysicalOffsetFrame``s in 4 (orientations: body-fixed x-y-z rotations in rad); translations come first, in the
  parent frame, then the rotations, as OpenSim applies them;
* coordinates: ``range`` (rad or m) and ``default_value`` (the model's default pose, an MJCF keyframe ``default``);
* muscles: ``Millard2012EquilibriumMuscle`` and ``Thelen2003Muscle`` with ``PathPoint`` paths:
  ``max_isometric_force``, ``optimal_fiber_length``, ``tendon_slack_length``, ``pennation_angle_at_optimal``,
  ``max_contraction_velocity`` (default 10), ``minimum_activation`` (default 0.01); Millard curve properties given
  in the file (``ActiveForceLengthCurve``, ``ForceVelocityCurve``, ``FiberForceLengthCurve``,
  ``TendonForceLengthCurve``) go to ``<text name="millard_curves:MUSCLE">``; the plant uses Millard's curves
  (``muscle_curves = millard2012``); a Thelen muscle runs on them too (reported: the importer's one approximation);
* contact: ``ContactHalfSpace`` on the ground (normal +y), ``ContactSphere``s, ``HuntCrossleyForce`` parameters in
  OpenSim's units (the plant's law is Simbody's);
* ``CoordinateLimitForce``.

Paths may hold ``ConditionalPathPoint``s and ``MovingPathPoint``s (one coordinate; SimmSpline, Constant or
LinearFunction locations): the MJCF keeps them as ``path_point:SITE`` custom data, which the plant's path kernel
reads (``mjcf.path_point_functions``). A locked coordinate is held at its default value: its axes are constants,
its conditional and moving points fixed (reported). Wrap objects, other joint functions and other joint or force
types are a located error naming the element (file, line, column). Display geometry is ignored.
"""
from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path
from xml.parsers import expat

import numpy as np

from scone_py.core.errors import Location, SconeError
from scone_py.model.mjcf import geom_and_site_lines, mjcf_text
from scone_py.model.osim_functions import FUNCTION_TAGS, Composed, Polynomial, SimmSpline, quartic_fit

MUSCLES = ("Millard2012EquilibriumMuscle", "Thelen2003Muscle")
IGNORED_FORCES = ()
#: Millard curve properties (OpenSim names) the plant reads, per curve block
CURVE_KEYS = {
    "ActiveForceLengthCurve": ("min_norm_active_fiber_length", "transition_norm_fiber_length",
                               "max_norm_active_fiber_length", "shallow_ascending_slope", "minimum_value"),
    "ForceVelocityCurve": ("concentric_slope_at_vmax", "concentric_slope_near_vmax", "isometric_slope",
                           "eccentric_slope_at_vmax", "eccentric_slope_near_vmax",
                           "max_eccentric_velocity_force_multiplier"),
    "FiberForceLengthCurve": ("strain_at_zero_force", "strain_at_one_norm_force", "stiffness_at_low_force",
                              "stiffness_at_one_norm_force", "curviness"),
    "TendonForceLengthCurve": ("strain_at_one_norm_force", "stiffness_at_one_norm_force", "norm_force_at_toe_end",
                               "curviness"),
}


def _f(x: float) -> str:
    return "0" if x == 0 else "%.10g" % x


class OsimDocument:
    """An .osim file's elements with their line numbers (for located errors)."""

    def __init__(self, path: Path):
        self.path = path
        #: locked coordinates (no coordinates of the import) -> the value they are held at
        self.locked: dict[str, float] = {}
        #: coordinates a CoordinateCouplerConstraint makes functions of another -> (that coordinate, the function)
        self.couplers: dict[str, tuple[str, object]] = {}
        #: every joint's coordinate elements by name
        self.coordinate_elements: dict[str, ET.Element] = {}
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as e:
            raise SconeError(f"cannot read model file '{path}': {e.strerror}") from None
        text = re.sub(r"(</?[\w.]+)::", r"\1__", text)
        self.lines: dict[int, tuple[int, int]] = {}
        stack: list[ET.Element] = []
        parser = expat.ParserCreate()
        root = []

        def start(tag, attrs):
            el = ET.Element(tag, attrs)
            self.lines[id(el)] = (parser.CurrentLineNumber, parser.CurrentColumnNumber + 1)
            if stack:
                stack[-1].append(el)
            else:
                root.append(el)
            stack.append(el)

        def end(tag):
            stack.pop()

        def data(text):
            if stack:
                stack[-1].text = (stack[-1].text or "") + text

        parser.StartElementHandler, parser.EndElementHandler, parser.CharacterDataHandler = start, end, data
        try:
            parser.Parse(text, True)
        except expat.ExpatError as e:
            raise SconeError(f"malformed OpenSim model: {expat.ErrorString(e.code)}",
                             Location(str(path), e.lineno, e.offset + 1)) from None
        self.root = root[0]
        self.version = int(self.root.get("Version", "30000") or 30000)
        model = self.root.find("Model")
        if model is None:
            raise self.error(self.root, "no <Model> element", "an .osim file holds <OpenSimDocument><Model>")
        self.model = model

    def error(self, el: ET.Element, message: str, hint: str | None = None) -> SconeError:
        line, col = self.lines.get(id(el), (1, 1))
        return SconeError(message, Location(str(self.path), line, col), hint)

    def text(self, el: ET.Element, key: str, default: str | None = None) -> str:
        c = el.find(key)
        if c is None or c.text is None or not c.text.strip():
            if default is None:
                raise self.error(el, f"<{el.tag} name=\"{el.get('name', '')}\"> has no <{key}>")
            return default
        return c.text.strip()

    def number(self, el: ET.Element, key: str, default: float | None = None) -> float:
        raw = self.text(el, key, None if default is None else repr(default))
        try:
            return float(raw)
        except ValueError:
            raise self.error(el.find(key) if el.find(key) is not None else el,
                             f"<{key}> of {el.get('name', el.tag)} must be a number, not {raw!r}") from None

    def vector(self, el: ET.Element, key: str, n: int = 3, default=None) -> np.ndarray:
        raw = self.text(el, key, None if default is None else " ".join(map(str, default)))
        parts = raw.split()
        if len(parts) != n:
            raise self.error(el.find(key) if el.find(key) is not None else el,
                             f"<{key}> of {el.get('name', el.tag)} needs {n} numbers, not {raw!r}")
        try:
            return np.array([float(x) for x in parts])
        except ValueError:
            raise self.error(el.find(key) if el.find(key) is not None else el,
                             f"<{key}> of {el.get('name', el.tag)} must be {n} numbers, not {raw!r}") from None

    def numbers(self, el: ET.Element, key: str, default: str | None = None) -> list[float]:
        """The whitespace-separated numbers of a child element (any count)."""
        raw = self.text(el, key, default)
        try:
            return [float(x) for x in raw.split()]
        except ValueError:
            raise self.error(el.find(key) if el.find(key) is not None else el,
                             f"<{key}> of {el.get('name', el.tag)} must be numbers, not {raw!r}") from None

    def objects(self, parent: ET.Element | None, set_tag: str) -> list[ET.Element]:
        s = parent.find(set_tag) if parent is not None else None
        objs = s.find("objects") if s is not None else None
        return list(objs) if objs is not None else []


def _rotation(xyz: np.ndarray) -> np.ndarray:
    """OpenSim's body-fixed x-y-z rotation (rad) as a matrix."""
    cx, cy, cz = np.cos(xyz)
    sx, sy, sz = np.sin(xyz)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return rx @ ry @ rz


def _quat(R: np.ndarray) -> np.ndarray:
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, R.reshape(-1))
    return q


def _frame_of(doc: OsimDocument, joint: ET.Element, socket: str) -> tuple[str, np.ndarray, np.ndarray]:
    """OpenSim 4: (body, translation, rotation matrix) of a joint's parent or child frame."""
    ref = doc.text(joint, socket).split("/")[-1]
    frames = {f.get("name"): f for f in (joint.find("frames") or [])}
    if ref in frames:
        f = frames[ref]
        body = doc.text(f, "socket_parent").split("/")[-1]
        return body, doc.vector(f, "translation", default=(0, 0, 0)), _rotation(
            doc.vector(f, "orientation", default=(0, 0, 0)))
    return ref, np.zeros(3), np.eye(3)


class _Joint:
    def __init__(self, name, kind, parent, child, t_p, r_p, t_c, r_c, coords, axes, el, constant=None,
                 turn=None):
        self.name, self.kind, self.parent, self.child = name, kind, parent, child
        self.t_p, self.r_p, self.t_c, self.r_c = t_p, r_p, t_c, r_c
        self.coords, self.axes, self.el = coords, axes, el
        #: constant translation of the child in the joint frame [m] (CustomJoint Constant translation axes)
        self.constant = np.zeros(3) if constant is None else constant
        #: the product of the constant rotations (CustomJoint Constant rotation axes), in the joint frame
        self.turn = np.eye(3) if turn is None else turn


def _axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix of ``angle`` [rad] about the unit vector ``axis`` (Rodrigues)."""
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def _coordinate_elements(doc: OsimDocument, joint: ET.Element) -> list[ET.Element]:
    """All of a joint's Coordinate elements (OpenSim 3: its CoordinateSet; OpenSim 4: its ``coordinates``)."""
    if doc.version < 40000:
        return doc.objects(joint, "CoordinateSet")
    holder = joint.find("coordinates")
    return list(holder) if holder is not None else []


def _coordinates(doc: OsimDocument, joint: ET.Element) -> dict[str, ET.Element]:
    """A joint's coordinates by name; a locked one (``<locked>true``) is no coordinate of the import: its value,
    ``default_value``, goes to ``doc.locked`` and its axes become constants (as OpenSim holds it there)."""
    out = {}
    for c in _coordinate_elements(doc, joint):
        if doc.text(c, "locked", "false").lower() == "true":
            doc.locked[c.get("name")] = doc.number(c, "default_value", 0.0)
            continue
        if c.get("name") in doc.couplers:  # a function of another coordinate: no coordinate of the import
            continue
        out[c.get("name")] = c
    return out


#: OpenSim constraints the importer reads
CONSTRAINTS = ("CoordinateCouplerConstraint",)


def _read_couplers(doc: OsimDocument, notes: list[str]) -> None:
    """The enforced CoordinateCouplerConstraints into ``doc.couplers``: dependent coordinate -> (independent
    coordinate, scale_factor x coupled_coordinates_function). Another enforced constraint is a located error."""
    for c in doc.objects(doc.model, "ConstraintSet"):
        off = doc.text(c, "isDisabled", "false").lower() == "true" or \
            doc.text(c, "isEnforced", "true").lower() == "false"
        if off:
            notes.append(f"{c.tag} {c.get('name')} is not enforced in the file and not imported")
            continue
        if c.tag not in CONSTRAINTS:
            raise doc.error(c, f"{c.tag} {c.get('name')} is not supported by the importer",
                            f"the importer reads {', '.join(CONSTRAINTS)}")
        independent = doc.text(c, "independent_coordinate_names", "").split()
        dependent = doc.text(c, "dependent_coordinate_name", "")
        if len(independent) != 1 or not dependent:
            raise doc.error(c, f"{c.tag} {c.get('name')}: the importer reads couplers of one independent "
                            f"coordinate, not {len(independent)}")
        holder = c.find("coupled_coordinates_function")
        fn = holder[0] if holder is not None and len(holder) else None
        function = _function(doc, fn, c, c).scaled(doc.number(c, "scale_factor", 1.0))
        doc.couplers[dependent] = (independent[0], function)


def _transform_axes(doc: OsimDocument, joint: ET.Element, coords: dict
                    ) -> tuple[list[tuple[str, str, np.ndarray]], np.ndarray, np.ndarray]:
    """CustomJoint: (slide or hinge, joint name, axis in the joint frame, coupling), translations first: the joint of
    a coordinate where the axis is the coordinate itself (coupling None), else a joint of its own named
    ``<joint>_<axis name>`` with coupling (coordinate, function of it); the constant
    translation [m] of its translation axes without a coordinate (``Constant`` functions), in the joint frame; and
    the product K of its constant rotations. The rotations compose in their order, R1 R2 R3; a constant rotation C
    before a coordinate's rotation R(a, q) turns that coordinate's axis (C R(a, q) = R(C a, q) C), so the joint's
    rotation is the coordinates' rotations about the turned axes, then K."""
    st = joint.find("SpatialTransform")
    if st is None:
        raise doc.error(joint, f"CustomJoint {joint.get('name')} has no SpatialTransform")
    out = {"translation": [], "rotation": []}
    constant = np.zeros(3)
    turn = np.eye(3)  # the product of the constant rotations so far
    coupled_axes: dict[str, ET.Element] = {}  # the axes that are functions of a coordinate, by their joint's name
    for ta in st.findall("TransformAxis"):
        kind = "rotation" if ta.get("name", "").startswith("rotation") else "translation"
        names = (doc.text(ta, "coordinates", "")).split()
        fn = _axis_function(ta)
        unit_axis = doc.vector(ta, "axis")
        unit_axis = unit_axis / np.linalg.norm(unit_axis)
        if not names:
            value = doc.number(fn, "value", 0.0) if fn is not None and fn.tag == "Constant" else 0.0
            if value != 0.0 and kind == "translation":  # a fixed offset of the child along the axis
                constant += value * unit_axis
            elif value != 0.0:  # a fixed turn of the child about the axis [rad]
                turn = turn @ _axis_rotation(unit_axis, value)
            continue
        if len(names) != 1:
            raise doc.error(ta, f"{joint.get('name')} {ta.get('name')}: the importer supports transform axes of one "
                            f"coordinate, not {len(names)}")
        if names[0] in doc.locked:  # held at its value: the axis is that constant
            value = float(_function(doc, fn, joint, ta).value(doc.locked[names[0]]))
            if kind == "translation":
                constant += value * unit_axis
            else:
                turn = turn @ _axis_rotation(unit_axis, value)
            continue
        function = _function(doc, fn, joint, ta)
        if names[0] in doc.couplers:  # a function of another coordinate: this axis too, through it
            independent, inner = doc.couplers[names[0]]
            composed = inner if isinstance(function, Polynomial) and function.is_identity() else \
                Composed(function, inner)
            name = names[0] if composed is inner else f"{joint.get('name')}_{ta.get('name')}"
            if independent in doc.locked:
                raise doc.error(ta, f"{joint.get('name')} {ta.get('name')}: {names[0]} is coupled to locked "
                                f"coordinate {independent}, which the importer does not support")
            axis = turn @ unit_axis if kind == "rotation" else unit_axis
            out[kind].append(("slide" if kind == "translation" else "hinge", name, axis, (independent, composed)))
            coupled_axes[name] = fn if fn is not None else ta
            continue
        if names[0] not in coords:
            raise doc.error(ta, f"{joint.get('name')} {ta.get('name')}: unknown coordinate {names[0]}")
        axis = turn @ unit_axis if kind == "rotation" else unit_axis  # turned by the constant rotations before it
        joint_kind = "slide" if kind == "translation" else "hinge"
        unit = _unit_slope(function)
        if unit is not None:  # +-q + b: the coordinate itself about (along) +-axis, and a constant b
            sign, offset = unit
            out[kind].append((joint_kind, names[0], sign * axis, None))
            if offset and kind == "translation":
                constant += offset * unit_axis
            elif offset:  # a turn about the same axis: it commutes with the coordinate's
                turn = turn @ _axis_rotation(unit_axis, offset)
        else:  # a joint of its own, coupled to the coordinate's joint (a MuJoCo joint equality constraint)
            out[kind].append((joint_kind, f"{joint.get('name')}_{ta.get('name')}", axis, (names[0], function)))
            coupled_axes[f"{joint.get('name')}_{ta.get('name')}"] = fn if fn is not None else ta
    own = {name for _, name, _, coupling in out["translation"] + out["rotation"] if coupling is None}
    for _, name, _, coupling in out["translation"] + out["rotation"]:
        if coupling is not None and coupling[0] in coords and coupling[0] not in own:
            raise doc.error(coupled_axes[name], f"{joint.get('name')}: coordinate {coupling[0]} moves the joint "
                            f"only through a function ({name}); the importer needs an axis that is the coordinate "
                            "itself (LinearFunction 1 0) beside the axes that are functions of it",
                            "give the coordinate an axis of its own")
    return out["translation"] + out["rotation"], constant, turn


def _axis_function(ta: ET.Element) -> ET.Element | None:
    """A transform axis's function element: inside ``<function>`` (OpenSim 3), or the axis's own child named
    ``function`` (OpenSim 4: ``<SimmSpline name="function">``); None where it has none."""
    holder = ta.find("function")
    if holder is not None:
        return holder[0] if len(holder) else None
    return next((c for c in ta if c.get("name") == "function" or c.tag in FUNCTION_TAGS), None)


def _unit_slope(function) -> tuple[float, float] | None:
    """(sign, offset) where a transform axis's function is sign * q + offset with sign +-1 (OpenSim's mirrored
    axes: LinearFunction -1 0 on a left hip), else None."""
    if not isinstance(function, Polynomial):
        return None
    c = np.trim_zeros(np.asarray(function.coefficients, dtype=float), "f")
    if len(c) == 2 and abs(c[0]) == 1.0:
        return float(c[0]), float(c[1])
    return None


def _function(doc: OsimDocument, fn: ET.Element | None, joint: ET.Element, ta: ET.Element):
    """The transform axis's function of its coordinate (scone_py.model.osim_functions)."""
    where = f"{joint.get('name')} {ta.get('name') or ta.tag}"
    if fn is None or fn.tag not in FUNCTION_TAGS:
        raise doc.error(fn if fn is not None else ta,
                        f"{where}: the importer reads {', '.join(FUNCTION_TAGS)} transform functions, not "
                        f"{fn.tag if fn is not None else 'this'}", "give the axis one of these functions")
    if fn.tag == "MultiplierFunction":  # scale x its function (OpenSim's scale tool)
        holder = fn.find("function")
        inner = holder[0] if holder is not None and len(holder) else None
        if inner is None:
            raise doc.error(fn, f"{where}: a MultiplierFunction needs a function inside it")
        return _function(doc, inner, joint, ta).scaled(doc.number(fn, "scale", 1.0))
    if fn.tag == "Constant":
        return Polynomial((doc.number(fn, "value", 0.0),))
    if fn.tag == "SimmSpline":
        try:
            return SimmSpline.through(doc.numbers(fn, "x"), doc.numbers(fn, "y"))
        except ValueError as e:
            raise doc.error(fn, f"{where}: {e}") from None
    coefficients = tuple(doc.numbers(fn, "coefficients"))
    if not coefficients or (fn.tag == "LinearFunction" and len(coefficients) != 2):
        raise doc.error(fn, f"{where}: {fn.tag} needs its coefficients"
                        + (" (slope and intercept)" if fn.tag == "LinearFunction" else ""))
    return Polynomial(coefficients)


#: the path points the importer reads
PATH_POINTS = ("PathPoint", "ConditionalPathPoint", "MovingPathPoint")


def _point_coordinate(doc: OsimDocument, pt: ET.Element, key: str, coords: set) -> str:
    """The coordinate a conditional or moving path point names (OpenSim 3 ``<coordinate>``, OpenSim 4
    ``socket_coordinate``, a path ending in the coordinate's name)."""
    el = pt.find(key) if pt.find(key) is not None else pt.find(f"socket_{key}")
    name = (el.text or "").strip().split("/")[-1] if el is not None else ""
    if name not in coords:
        raise doc.error(pt, f"{pt.tag} {pt.get('name')}: unknown or missing coordinate '{name}'")
    return name


def _through_coupler(doc: OsimDocument, pt: ET.Element, coord: str) -> str:
    """A path point's coordinate, or where a coupler makes it the identity of another, that one (a point that
    follows another function of it is a located error)."""
    if coord not in doc.couplers:
        return coord
    independent, function = doc.couplers[coord]
    if not (isinstance(function, Polynomial) and function.is_identity()):
        raise doc.error(pt, f"{pt.tag} {pt.get('name')} follows {coord}, which a coupler makes a function of "
                        f"{independent}; the importer reads such points only where that function is the identity")
    return independent


def _moving_point(doc: OsimDocument, pt: ET.Element, coords: set) -> tuple[str, list]:
    """A MovingPathPoint's coordinate and the knots (x, y) of its x, y and z locations' SIMM splines (a Constant
    or LinearFunction as the spline of two knots that is the same line; a MultiplierFunction's values scaled)."""
    names, knots = set(), []
    for axis in "xyz":
        names.add(_point_coordinate(doc, pt, f"{axis}_coordinate", coords))
        holder = pt.find(f"{axis}_location")
        fn = holder[0] if holder is not None and len(holder) else None
        location = _function(doc, fn, pt, holder if holder is not None else pt)
        if isinstance(location, SimmSpline):
            knots.append((list(location.x), list(location.y)))
        elif len(np.trim_zeros(np.asarray(location.coefficients, dtype=float), "f")) <= 2:  # a line: two knots
            knots.append(([-1.0, 1.0], [float(location.value(-1.0)), float(location.value(1.0))]))
        else:
            raise doc.error(fn, f"{pt.tag} {pt.get('name')}: its {axis}_location must be a SimmSpline or a line "
                            "(Constant, LinearFunction), scaled or not")
    if len(names) != 1:
        raise doc.error(pt, f"{pt.tag} {pt.get('name')}: its locations follow different coordinates "
                        f"({', '.join(sorted(names))}); the importer needs one")
    return names.pop(), knots


def _joints(doc: OsimDocument) -> list[_Joint]:
    out = []
    if doc.version < 40000:
        for body in doc.objects(doc.model, "BodySet"):
            holder = body.find("Joint") if body.find("Joint") is not None else body.find("joint")
            if holder is None or not len(holder):
                continue
            j = holder[0]
            parent = doc.text(j, "parent_body")
            t_p, r_p = doc.vector(j, "location_in_parent"), _rotation(doc.vector(j, "orientation_in_parent"))
            t_c, r_c = doc.vector(j, "location"), _rotation(doc.vector(j, "orientation"))
            out.append((j, parent, body.get("name"), t_p, r_p, t_c, r_c))
    else:
        for j in doc.objects(doc.model, "JointSet"):
            parent, t_p, r_p = _frame_of(doc, j, "socket_parent_frame")
            child, t_c, r_c = _frame_of(doc, j, "socket_child_frame")
            out.append((j, parent, child, t_p, r_p, t_c, r_c))
    for j, *_ in out:
        doc.coordinate_elements.update({c.get("name"): c for c in _coordinate_elements(doc, j)})
    joints = []
    for j, parent, child, t_p, r_p, t_c, r_c in out:
        coords = _coordinates(doc, j)
        constant = turn = None
        if j.tag == "PinJoint":
            names = [c.get("name") for c in _coordinate_elements(doc, j)]
            locked = [c for c in names if c in doc.locked]
            dependent = [c for c in names if c in doc.couplers]
            if locked and not coords:  # held at its value: a fixed turn about z
                axes, turn = [], _axis_rotation(np.array([0.0, 0.0, 1.0]), doc.locked[locked[0]])
            elif dependent and not coords:  # a function of another coordinate: a hinge coupled to it
                axes = [("hinge", dependent[0], np.array([0.0, 0.0, 1.0]), doc.couplers[dependent[0]])]
            elif len(coords) != 1:
                raise doc.error(j, f"PinJoint {j.get('name')} needs one coordinate")
            else:
                axes = [("hinge", next(iter(coords)), np.array([0.0, 0.0, 1.0]), None)]
        elif j.tag == "WeldJoint":
            axes = []
        elif j.tag == "CustomJoint":
            axes, constant, turn = _transform_axes(doc, j, coords)
        else:
            raise doc.error(j, f"{j.tag} {j.get('name')} is not supported by the importer",
                            "PinJoint, WeldJoint and CustomJoint (identity transform axes) are")
        if doc.text(j, "reverse", "false").lower() == "true":
            raise doc.error(j, f"joint {j.get('name')} is reversed; the importer does not support reversed joints")
        joints.append(_Joint(j.get("name"), j.tag, parent, child, t_p, r_p, t_c, r_c, coords, axes, j, constant,
                             turn))
    return joints


def _body_of(doc: OsimDocument, el: ET.Element) -> str:
    if doc.version < 40000:
        return doc.text(el, "body") if el.find("body") is not None else doc.text(el, "body_name")
    key = "socket_parent_frame" if el.find("socket_parent_frame") is not None else "socket_frame"
    return doc.text(el, key).split("/")[-1]


def osim_to_mjcf(path: str | Path, timestep: float = 0.0005) -> tuple[str, list[str]]:
    """MJCF text (scone-py format) of a planar OpenSim model, and the approximations made (reported)."""
    p = Path(path)
    doc = OsimDocument(p)
    model = doc.model
    notes: list[str] = []
    bodies = {}
    for b in doc.objects(model, "BodySet"):
        name = b.get("name")
        if name == "ground":
            continue
        if doc.version < 40000:
            inertia = [doc.number(b, f"inertia_{k}", 0.0) for k in ("xx", "yy", "zz", "xy", "xz", "yz")]
        else:
            inertia = list(doc.vector(b, "inertia", 6, default=(0, 0, 0, 0, 0, 0)))
        bodies[name] = (doc.number(b, "mass"), doc.vector(b, "mass_center", default=(0, 0, 0)), inertia, b)
    _read_couplers(doc, notes)
    joints = _joints(doc)
    by_child = {j.child: j for j in joints}
    children: dict[str, list[str]] = {}
    for j in joints:
        children.setdefault(j.parent, []).append(j.child)
    roots = children.get("ground", [])
    for name, (_, _, _, el) in bodies.items():
        if name not in by_child:
            raise doc.error(el, f"body {name} has no joint to a parent", "every body needs a joint")
    # muscles
    sites: dict[str, list[tuple[str, np.ndarray]]] = {}
    tendons, actuators, numerics, curve_texts, point_texts = [], [], [], [], []
    coord_names = {c for j in joints for c in j.coords}
    point_kinds = {"conditional": 0, "moving": 0}
    forces = doc.objects(model, "ForceSet")
    for m in forces:
        if m.tag not in MUSCLES:
            continue
        name = m.get("name")
        gp = m.find("GeometryPath")
        if gp is None:
            raise doc.error(m, f"muscle {name} has no GeometryPath")
        wraps = doc.objects(gp, "PathWrapSet")
        if wraps:
            raise doc.error(wraps[0], f"muscle {name} wraps over {doc.text(wraps[0], 'wrap_object', '?')}; the "
                            "importer supports paths of fixed via points only")
        points = []
        for i, pt in enumerate(doc.objects(gp, "PathPointSet"), start=1):
            if pt.tag not in PATH_POINTS:
                raise doc.error(pt, f"muscle {name}: {pt.tag} {pt.get('name')} is not supported by the importer",
                                f"the importer reads {', '.join(PATH_POINTS)}")
            body = _body_of(doc, pt)
            if body not in bodies:
                raise doc.error(pt, f"muscle {name}: path point on unknown body '{body}'")
            sname = f"{name}-P{i}"
            location = doc.vector(pt, "location", default=(0, 0, 0))
            known = coord_names | set(doc.locked) | set(doc.couplers)
            if pt.tag == "ConditionalPathPoint":
                coord = _point_coordinate(doc, pt, "coordinate", known)
                coord = _through_coupler(doc, pt, coord)
                lo, hi = doc.vector(pt, "range", 2)
                if coord in doc.locked:  # its coordinate held: always in the path, or never
                    if not lo <= doc.locked[coord] <= hi:
                        continue
                else:
                    point_kinds["conditional"] += 1
                    point_texts.append(f'    <text name="path_point:{sname}" data="conditional {coord}"/>')
                    point_texts.append(f'    <numeric name="path_point:{sname}" data="{_f(lo)} {_f(hi)}"/>')
            elif pt.tag == "MovingPathPoint":
                coord, knots = _moving_point(doc, pt, known)
                coord = _through_coupler(doc, pt, coord)
                if coord in doc.locked:  # its coordinate held: a fixed point where it holds it
                    location = np.array([float(SimmSpline.through(x, y).value(doc.locked[coord])) for x, y in knots])
                else:
                    if pt.find("location") is None:  # where plain MuJoCo draws it: at the coordinate's zero
                        location = np.array([float(SimmSpline.through(x, y).value(0.0)) for x, y in knots])
                    data = " ".join(f"{len(x)} " + " ".join(_f(v) for v in list(x) + list(y)) for x, y in knots)
                    point_kinds["moving"] += 1
                    point_texts.append(f'    <text name="path_point:{sname}" data="moving {coord}"/>')
                    point_texts.append(f'    <numeric name="path_point:{sname}" data="{data}"/>')
            sites.setdefault(body, []).append((sname, location))
            points.append(f'      <site site="{sname}"/>')
        if len(points) < 2:
            raise doc.error(gp, f"muscle {name} needs at least two path points")
        tendons.append(f'    <spatial name="{name}">\n' + "\n".join(points) + "\n    </spatial>")
        actuators.append(f'    <general name="{name}" tendon="{name}" gainprm="-1" biastype="none" '
                         'ctrllimited="false"/>')
        vals = (doc.number(m, "max_isometric_force"), doc.number(m, "optimal_fiber_length"),
                doc.number(m, "tendon_slack_length"), doc.number(m, "pennation_angle_at_optimal", 0.0),
                doc.number(m, "max_contraction_velocity", 10.0), doc.number(m, "minimum_activation", 0.01))
        if min(vals[:3]) <= 0:
            raise doc.error(m, f"muscle {name} needs positive max_isometric_force, optimal_fiber_length and "
                            "tendon_slack_length")
        numerics.append(f'    <numeric name="muscle:{name}" data="{" ".join(_f(v) for v in vals)}"/>')
        if m.tag == "Thelen2003Muscle":
            notes.append(f"{name} is a Thelen2003Muscle; scone-py runs it with Millard 2012 curves")
            continue
        given = []
        for block, keys in CURVE_KEYS.items():
            c = m.find(block)
            for k in keys if c is not None else ():
                if c.find(k) is not None and (c.find(k).text or "").strip():
                    given.append(f"{block}.{k}={_f(doc.number(c, k))}")
        if given:
            curve_texts.append(f'    <text name="millard_curves:{name}" data="{" ".join(given)}"/>')
    # contact
    geoms: dict[str, list[str]] = {}
    plane = None
    slope_text = ""
    spheres = {}
    for g in doc.objects(model, "ContactGeometrySet"):
        name, body = g.get("name"), _body_of(doc, g)
        loc = doc.vector(g, "location", default=(0, 0, 0))
        if g.tag == "ContactHalfSpace":
            ori = doc.vector(g, "orientation", default=(0, 0, 0))
            normal = _rotation(ori) @ np.array([-1.0, 0.0, 0.0])  # a half-space's outward normal: its frame's -x
            if body != "ground" or abs(normal[2]) > 1e-6 or normal[1] <= 0.0 or np.abs(loc).max() > 0:
                raise doc.error(g, f"contact half-space {name} must be the ground through the origin, level "
                                "(orientation 0 0 -pi/2) or sloped about z")
            plane = name
            slope = math.atan2(-normal[0], normal[1])  # the ground turned about z (SCONE's Tutorial 4d)
            if abs(slope) > 1e-12:
                slope_text = f'    <numeric name="ground_slope" data="{_f(slope)}"/>'
        elif g.tag == "ContactSphere":
            if body not in bodies:
                raise doc.error(g, f"contact sphere {name} on unknown body '{body}'")
            r = doc.number(g, "radius")
            spheres[name] = body
            geoms.setdefault(body, []).append(f'<geom name="{name}" type="sphere" pos="{" ".join(_f(x) for x in loc)}"'
                                              f' size="{_f(r)}" class="contact"/>')
        else:
            raise doc.error(g, f"contact geometry {g.tag} {name} is not supported (spheres on a half-space only)")
    hunt_crossley, limits = [], []
    for f in forces:
        if f.tag in MUSCLES:
            continue
        if doc.text(f, "isDisabled", "false").lower() == "true" or doc.text(f, "appliesForce", "true").lower() == \
                "false":
            notes.append(f"{f.tag} {f.get('name')} is disabled in the file and not imported")
            continue
        if f.tag == "HuntCrossleyForce":
            cps = f.find("HuntCrossleyForce__ContactParametersSet")
            if cps is None:
                cps_holder = f.find("contact_parameters")
                cps = cps_holder.find("HuntCrossleyForce__ContactParametersSet") if cps_holder is not None else None
            params = list(cps.find("objects")) if cps is not None and cps.find("objects") is not None else []
            if len(params) != 1:
                raise doc.error(f, f"HuntCrossleyForce {f.get('name')} needs one ContactParameters")
            cp = params[0]
            members = doc.text(cp, "geometry").split()
            unknown = [g for g in members if g != plane and g not in spheres]
            if unknown or plane not in members:
                raise doc.error(cp, f"HuntCrossleyForce {f.get('name')}: geometry {' '.join(members)} must be the "
                                "ground half-space and contact spheres"
                                + (f" (unknown: {unknown})" if unknown else ""))
            vals = (doc.number(cp, "stiffness"), doc.number(cp, "dissipation"), doc.number(cp, "static_friction"),
                    doc.number(cp, "dynamic_friction"), doc.number(cp, "viscous_friction"),
                    doc.number(f, "transition_velocity", 0.01))
            hunt_crossley.append((f.get("name"), [plane] + [g for g in members if g != plane], vals))
        elif f.tag == "CoordinateLimitForce":
            vals = tuple(doc.number(f, k) for k in ("upper_limit", "upper_stiffness", "lower_limit",
                                                     "lower_stiffness", "damping", "transition"))
            limits.append((f.get("name"), doc.text(f, "coordinate"), vals))
        else:
            raise doc.error(f, f"{f.tag} {f.get('name')} is not supported by the importer",
                            "muscles (Millard2012EquilibriumMuscle, Thelen2003Muscle), HuntCrossleyForce and "
                            "CoordinateLimitForce are")
    held = [x for x in limits if x[1] in doc.locked or x[1] in doc.couplers]
    for name, coord, _ in held:
        notes.append(f"CoordinateLimitForce {name} acts on {coord}, which is locked or a function of another "
                     "coordinate, and is not imported")
    limits = [x for x in limits if x not in held]
    for _, coord, _ in limits:
        if coord not in coord_names:
            raise SconeError(f"{p.name}: CoordinateLimitForce on unknown coordinate {coord}")
    if doc.couplers:
        notes.append("coordinates that CoordinateCouplerConstraints make functions of another, imported as joints "
                     "coupled to it: " + ", ".join(f"{d} of {i}" for d, (i, _) in doc.couplers.items()))
    if doc.locked:
        notes.append("locked coordinates held at their default values, as fixed parts of their joints: "
                     + ", ".join(f"{c} = {_f(v)}" for c, v in doc.locked.items()))

    defaults = []
    couplings: list[tuple[str, str, np.ndarray, float, str]] = []  # (joint, coordinate, polycoef, fit error, kind)

    def body_xml(name: str, indent: str) -> str:
        mass, com, inertia, _ = bodies[name]
        j = by_child[name]
        rel = j.r_p @ j.turn @ j.r_c.T  # child body frame in the parent body frame at zero coordinates
        pos = j.t_p + j.r_p @ j.constant - rel @ j.t_c  # a constant translation moves the child in the joint frame
        q = _quat(rel)
        quat = "" if np.allclose(q, [1, 0, 0, 0]) else f' quat="{" ".join(_f(x) for x in q)}"'
        lines = [f'{indent}<body name="{name}" pos="{" ".join(_f(x) for x in pos)}"{quat}>']
        for kind, cname, axis, coupling in j.axes:
            ax = j.r_c @ j.turn.T @ axis  # joint-frame axis in the child body frame
            where = f'{indent}  <joint name="{cname}" type="{kind}" pos="{" ".join(_f(x) for x in j.t_c)}" ' \
                    f'axis="{" ".join(_f(x) for x in ax)}"'
            if coupling is not None:
                coord, function = coupling
                c = doc.coordinate_elements[coord]
                lo, hi = doc.vector(c, "range", 2, default=(-math.pi, math.pi))
                coef, err = quartic_fit(function, lo, hi)
                couplings.append((cname, coord, coef, err, kind))
                defaults.append((cname, float(function.value(doc.number(c, "default_value", 0.0)))))
                lines.append(f'{where} limited="false"/>')
                continue
            c = j.coords[cname]
            lo, hi = doc.vector(c, "range", 2, default=(-math.pi, math.pi))
            defaults.append((cname, doc.number(c, "default_value", 0.0)))
            lines.append(f'{where} range="{_f(lo)} {_f(hi)}" limited="false"/>')
        full = inertia[3:] != [0, 0, 0]
        ine = (f'fullinertia="{" ".join(_f(x) for x in inertia)}"' if full else
               f'diaginertia="{" ".join(_f(max(x, 1e-9)) for x in inertia[:3])}"')
        lines.append(f'{indent}  <inertial pos="{" ".join(_f(x) for x in com)}" mass="{_f(mass)}" {ine}/>')
        lines += geom_and_site_lines(indent, geoms.get(name, []), sites.get(name, []))
        for c in children.get(name, []):
            lines.append(body_xml(c, indent + "  "))
        lines.append(f"{indent}</body>")
        return "\n".join(lines)

    world = "\n".join(body_xml(r, "    ") for r in roots)
    model_name = model.get("name") or p.stem
    joint_names = " ".join(f"{j.name} {j.child}" for j in joints)
    custom = ['    <text name="scone-py:format" data="1"/>',
              f'    <text name="scone-py:source" data="{p.name}"/>',
              f'    <text name="scone-py:joints" data="{joint_names}"/>',
              '    <text name="scone-py:muscle_columns" data="max_isometric_force optimal_fiber_length '
              'tendon_slack_length pennation_angle max_contraction_velocity minimum_activation"/>',
              '    <text name="scone-py:muscle_curves" data="millard2012"/>'] + numerics + curve_texts + point_texts
    if slope_text:
        custom.append(slope_text)
    custom.append('    <text name="scone-py:hunt_crossley_columns" data="stiffness dissipation static_friction '
                  'dynamic_friction viscous_friction transition_velocity"/>')
    for force, members, vals in hunt_crossley:
        custom.append(f'    <text name="hunt_crossley:{force}" data="{" ".join(members)}"/>')
        custom.append(f'    <numeric name="hunt_crossley:{force}" data="{" ".join(_f(x) for x in vals)}"/>')
    custom.append('    <text name="scone-py:limit_force_columns" data="upper_limit upper_stiffness lower_limit '
                  'lower_stiffness damping transition"/>')
    for name, coord, vals in limits:
        custom.append(f'    <text name="limit_force:{name}" data="{coord}"/>')
        custom.append(f'    <numeric name="limit_force:{name}" data="{" ".join(_f(x) for x in vals)}"/>')
    gravity = doc.vector(model, "gravity", default=(0, -9.80665, 0))
    qpos = " ".join(_f(v) for _, v in defaults)

    extra = f'  <keyframe>\n    <key name="default" qpos="{qpos}"/>\n  </keyframe>\n'
    if couplings:
        extra += _coupling_xml(couplings, timestep)
        notes.append(_coupling_note(couplings))
    if any(point_kinds.values()):
        notes.append(f"{point_kinds['conditional']} conditional and {point_kinds['moving']} moving path points, "
                     "followed by scone-py's path kernel (in plain MuJoCo the converted MJCF's tendons keep every "
                     "point in the path, at its file location)")
    xml = mjcf_text(model_name, f"{model_name}: imported by scone-py from {p.name} (OpenSim model, file version "
                    f"{doc.version}). Body\n     frames are OpenSim's body frames. MuJoCo collisions off: scone-py "
                    "computes contact and limit forces.", timestep, gravity, plane, world, tendons, actuators, custom,
                    extra=extra)
    return xml, notes


#: a coupling constraint's time constant, in integration steps (MuJoCo's solref; it takes at least 2)
COUPLING_TIME_STEPS = 4
#: its impedance (MuJoCo's solimp: d from 0.9999 to 0.9999 over 1 mm). MuJoCo's default (0.9 to 0.95) lets H0918v3's
#: knee translation give 4.9 mm under 1800 N of muscle force along the tibia, this 0.01 mm (tests/model/test_osim.py)
COUPLING_IMPEDANCE = "0.9999 0.9999 0.001 0.5 2"


def _coupling_xml(couplings, timestep: float) -> str:
    """MuJoCo joint equality constraints: each coupled joint at the quartic of its coordinate (y = c0 + c1 q + ...
    + c4 q^4, both joints' reference positions 0)."""
    lines = [f'    <joint name="{name}" joint1="{name}" joint2="{coord}" polycoef="{" ".join(_f(c) for c in coef)}" '
             f'solref="{_f(COUPLING_TIME_STEPS * timestep)} 1" solimp="{COUPLING_IMPEDANCE}"/>'
             for name, coord, coef, _, _ in couplings]
    return "  <equality>\n" + "\n".join(lines) + "\n  </equality>\n"


def _coupling_note(couplings) -> str:
    """What importing the transform functions approximated (reported at load)."""
    worst = max(couplings, key=lambda c: c[3] * (1000.0 if c[4] == "slide" else 180.0 / math.pi))
    unit, scale = ("mm", 1000.0) if worst[4] == "slide" else ("deg", 180.0 / math.pi)
    names = ", ".join(c[0] for c in couplings)
    return (f"{len(couplings)} joint transform axes are functions of a coordinate ({names}): "
            "each is a joint of its own, coupled to its coordinate by a MuJoCo equality constraint on the quartic "
            f"fit of the function over the coordinate's range (largest difference {worst[3] * scale:.3g} {unit}, "
            f"{worst[0]})")
