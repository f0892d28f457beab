"""The names a model defines (coordinates, muscles, bodies, ...), read from ``.hfd``, ``.osim`` and MJCF files.

Parameter naming needs them before any plant exists: initial-state offsets are named after the model's state
variables, ``Properties`` after its objects, reflexes after its muscles and coordinates, and the gait controller
needs the legs. Reading the full plant is the plant's job; this module only reads names, in model order.
"""
from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from scone_py.core.errors import Location, SconeError
from scone_py.core.sides import side_of, without_side
from scone_py.dsl.propnode import PropNode

#: Suffixes SCONE uses for velocity states and muscle states.
VELOCITY_SUFFIX = "_u"
MUSCLE_STATES = ("activation", "fiber_length")


@dataclass(frozen=True)
class Leg:
    """A leg as SCONE names it: index 0 is the left leg, 1 the right (``scone/model/Leg.cpp``)."""

    index: int
    side: str  # "l" or "r"
    upper_body: str
    foot_body: str

    @property
    def name(self) -> str:
        return f"leg{self.index}_{self.side}"


@dataclass
class ModelNames:
    """Names of a model's components, each list in the model's own order."""

    file: Path
    kind: str  # "hfd", "osim" or "mjcf"
    dofs: list[str] = field(default_factory=list)
    muscles: list[str] = field(default_factory=list)
    bodies: list[str] = field(default_factory=list)
    joints: list[str] = field(default_factory=list)
    contact_geometries: list[str] = field(default_factory=list)
    forces: list[str] = field(default_factory=list)
    body_parents: dict[str, str] = field(default_factory=dict)
    #: joint name -> the body it moves (its child body)
    joint_bodies: dict[str, str] = field(default_factory=dict)
    #: coordinate -> the joint that owns it (OpenSim models)
    dof_joints: dict[str, str] = field(default_factory=dict)
    #: coordinates that a joint motor drives (Hyfydy's ``joint_motor``): actuators besides the muscles
    motors: list[str] = field(default_factory=list)

    def state_names(self) -> list[str]:
        """State variables in order: coordinate positions, velocities (``<dof>_u``), then per muscle
        ``<muscle>.activation`` and ``<muscle>.fiber_length``."""
        out = list(self.dofs) + [d + VELOCITY_SUFFIX for d in self.dofs]
        for m in self.muscles:
            out += [f"{m}.{s}" for s in MUSCLE_STATES]
        return out

    def opensim4_state_names(self) -> list[tuple[str, str]]:
        """(OpenSim 4 state path, state name of state_names()) in OpenSim 4's order: per coordinate its value and
        speed (``/jointset/<joint>/<coordinate>/value``, ``/speed``), then per muscle ``/forceset/<muscle>/
        activation`` and ``/fiber_length`` (OpenSim 4.6's ``getStateVariableNames`` for these models)."""
        out = []
        for d in self.dofs:
            joint = self.dof_joints.get(d, "")
            out += [(f"/jointset/{joint}/{d}/value", d), (f"/jointset/{joint}/{d}/speed", d + VELOCITY_SUFFIX)]
        for m in self.muscles:
            out += [(f"/forceset/{m}/{s}", f"{m}.{s}") for s in MUSCLE_STATES]
        return out

    def objects(self) -> list[str]:
        """Everything a ``Properties`` block may name."""
        return list(dict.fromkeys(self.muscles + self.bodies + self.joints + self.dofs
                                  + self.contact_geometries + self.forces))

    def legs(self, upper_body: str = "femur") -> list[Leg]:
        """Left then right leg, found from ``<upper_body>_l`` / ``_r`` and the body two levels below it."""
        out = []
        children: dict[str, list[str]] = {}
        for child, parent in self.body_parents.items():
            children.setdefault(parent, []).append(child)
        for index, side in enumerate(("l", "r")):
            upper = f"{upper_body}_{side}"
            if upper not in self.bodies:
                continue
            foot = upper
            for _ in range(2):
                below = children.get(foot, [])
                if not below:
                    break
                foot = below[0]
            out.append(Leg(index, side, upper, foot))
        return out


#: the coordinate axes of a planar (sagittal) model: rotation about z, translation along x and y
PLANAR_AXES = ("rz", "tx", "ty")


def dof_axis(source: str) -> str:
    """The axis of a dof source (``hip_rx_r`` -> ``rx``, ``-pelvis_tz`` -> ``tz``)."""
    base = source.lstrip("-")
    side = side_of(base)
    return (without_side(base) if side in ("l", "r") else base)[-2:]


def is_planar(dofs: list[PropNode]) -> bool:
    """Whether every coordinate of a model's dofs lies in the sagittal plane (about z, along x and y)."""
    return all(dof_axis(d.get("source").value) in PLANAR_AXES for d in dofs if d.get("source") is not None)


def _hfd_names(path: Path) -> ModelNames:
    from scone_py.dsl.parser import load_file

    root = load_file(path)
    model = root.get("model")
    if model is None:
        raise SconeError(f"{path.name} has no 'model' block", Location(str(path), 1, 1),
                         "a Hyfydy model file starts with model { ... }")
    names = ModelNames(path, "hfd")

    def name_of(node):
        n = node.get("name")
        if n is None or not n.value:
            raise node.error(f"'{node.key}' without a name", at_key=True)
        return n.value

    for node in model.children:
        if node.key == "body":
            body = name_of(node)
            names.bodies.append(body)
            for joint in node.select("joint"):
                names.joints.append(name_of(joint))
                names.joint_bodies[name_of(joint)] = body
                parent = joint.get("parent")
                if parent is not None:
                    names.body_parents[body] = parent.value
        elif node.key == "joint":
            names.joints.append(name_of(node))
            child, parent = node.get("child"), node.get("parent")
            if child is not None:
                names.joint_bodies[name_of(node)] = child.value
            if child is not None and parent is not None:
                names.body_parents[child.value] = parent.value
        elif node.key.endswith("muscle"):
            names.muscles.append(name_of(node))
        elif node.key == "geometry":
            names.contact_geometries.append(geometry_name(node, len(names.contact_geometries)))
        elif node.key == "dof":
            names.dofs.append(name_of(node))
    motor_joints = {m.get("joint").value for m in model.select("joint_motor") if m.get("joint") is not None}
    for d in model.select("dof"):
        source = d.get("source")
        if source is not None and dof_joint(source.value) in motor_joints:
            names.motors.append(name_of(d))
    return names


def geometry_name(node: PropNode, index: int) -> str:
    """A Hyfydy geometry's name; Hyfydy allows none, and scone-py then calls it ``geometry<index>`` (its place among
    the model's geometries, from 0)."""
    n = node.get("name")
    return n.value if n is not None and n.value else f"geometry{index}"


def dof_joint(source: str) -> str:
    """The joint (or root body) of a dof source: ``hip_rx_r`` -> ``hip_r``, ``-lumbar_joint_ry`` -> ``lumbar_joint``."""
    base = source.lstrip("-")
    side = side_of(base)
    if side in ("l", "r"):
        return without_side(base)[:-3] + f"_{side}"
    return base[:-3]


_OSIM_JOINT_SUFFIX = "Joint"


def parse_osim_xml(path: Path) -> ET.Element:
    """The root element of an ``.osim`` file.

    OpenSim writes tag names such as ``HuntCrossleyForce::ContactParametersSet``, which XML parsers reject; the
    ``::`` is read as ``__`` (line numbers are kept).
    """
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as e:
        raise SconeError(f"cannot read model file '{path}': {e.strerror}") from None
    text = re.sub(r"(</?[\w.]+)::", r"\1__", text)
    try:
        return ET.fromstring(text)
    except ET.ParseError as e:
        line, col = e.position
        raise SconeError(f"malformed OpenSim model: {e.msg if hasattr(e, 'msg') else e}",
                         Location(str(path), line, col + 1)) from None


def _coupled_coordinates(root) -> set[str]:
    """The dependent coordinates of an .osim's enforced CoordinateCouplerConstraints (functions of another)."""
    out = set()
    for c in root.iter("CoordinateCouplerConstraint"):
        off = (c.findtext("isDisabled") or "").strip().lower() == "true" or \
            (c.findtext("isEnforced") or "true").strip().lower() == "false"
        if not off and (c.findtext("dependent_coordinate_name") or "").strip():
            out.add(c.findtext("dependent_coordinate_name").strip())
    return out


def _osim_names(path: Path) -> ModelNames:
    root = parse_osim_xml(path)
    names = ModelNames(path, "osim")
    coupled = _coupled_coordinates(root)
    for el in root.iter():
        tag, name = el.tag, el.get("name")
        if name is None:
            continue
        if tag == "Coordinate":
            if (el.findtext("locked") or "").strip().lower() != "true" and name not in coupled:
                names.dofs.append(name)  # a locked one is held, a coupled one follows another: no state
        elif tag == "Body":
            names.bodies.append(name)
            for joint in el.iter():
                if joint.tag.endswith(_OSIM_JOINT_SUFFIX) and joint.get("name"):
                    parent = joint.findtext("parent_body") or joint.findtext("parent_frame") or ""
                    if parent:
                        names.body_parents[name] = parent.strip().split("/")[-1].replace("_offset", "")
        elif tag.endswith(_OSIM_JOINT_SUFFIX) and tag != "Joint":
            names.joints.append(name)
        elif tag.endswith("Muscle"):
            names.muscles.append(name)
        elif tag.startswith("Contact") and tag != "ContactGeometrySet":
            names.contact_geometries.append(name)
        elif tag.endswith("Force") and tag not in ("ForceSet",):
            names.forces.append(name)
    for joint in root.iter():  # the joint of each coordinate (OpenSim 3: inside the joint; OpenSim 4: likewise)
        if joint.tag.endswith(_OSIM_JOINT_SUFFIX) and joint.tag != "Joint" and joint.get("name"):
            for c in joint.iter("Coordinate"):
                if c.get("name"):
                    names.dof_joints.setdefault(c.get("name"), joint.get("name"))
    # OpenSim 4: joints list their child frame
    for joint in root.iter():
        if joint.tag.endswith(_OSIM_JOINT_SUFFIX) and joint.find("child_frame") is not None:
            child = (joint.findtext("child_frame") or "").strip().split("/")[-1].replace("_offset", "")
            parent = (joint.findtext("parent_frame") or "").strip().split("/")[-1].replace("_offset", "")
            if child and parent:
                names.body_parents[child] = parent
    return names


def _mjcf_names(path: Path) -> ModelNames:
    try:
        tree = ET.parse(path)
    except ET.ParseError as e:
        line, col = e.position
        raise SconeError(f"malformed MJCF model: {e}", Location(str(path), line, col + 1)) from None
    names = ModelNames(path, "mjcf")
    root = tree.getroot()
    world = root.find("worldbody")

    def walk(body_el, parent_name):
        for b in body_el.findall("body"):
            name = b.get("name")
            if name:
                names.bodies.append(name)
                if parent_name:
                    names.body_parents[name] = parent_name
            for j in b.findall("joint"):
                if j.get("name") and j.get("type", "hinge") != "free":
                    names.dofs.append(j.get("name"))
            for g in b.findall("geom"):
                if g.get("name"):
                    names.contact_geometries.append(g.get("name"))
            walk(b, name)

    if world is not None:
        walk(world, "")
    equality = root.find("equality")
    if equality is not None:  # a joint coupled to another (an imported OpenSim knee's translation) is no coordinate
        coupled = {e.get("joint1") for e in equality.findall("joint") if e.get("joint2")}
        names.dofs = [d for d in names.dofs if d not in coupled]
    actuator = root.find("actuator")
    if actuator is not None:
        for a in actuator:
            if a.get("tendon") and a.get("name"):
                names.muscles.append(a.get("name"))
    custom = root.find("custom")
    if custom is not None:  # limit and contact forces are <text name="limit_force:NAME"> (scone_py.model.mjcf)
        for t in custom.findall("text"):
            key = t.get("name") or ""
            if key.startswith(("limit_force:", "joint_limit:", "hunt_crossley:")):
                names.forces.append(key.split(":", 1)[1])
            if key == "scone-py:joints":  # SCONE's joint names: "hip_r femur_r knee_r tibia_r ..." (joint, body)
                words = (t.get("data") or "").split()
                for joint, body in zip(words[::2], words[1::2]):
                    names.joints.append(joint)
                    names.joint_bodies[joint] = body
    return names


def read_model_names(path: str | Path) -> ModelNames:
    """Read the component names of a ``.hfd``, ``.osim`` or MJCF (``.xml``) model file."""
    p = Path(path)
    ext = p.suffix.lower()
    if ext == ".hfd":
        return _hfd_names(p)
    if ext == ".osim":
        return _osim_names(p)
    if ext in (".xml", ".mjcf"):
        return _mjcf_names(p)
    raise SconeError(f"unsupported model file type '{p.suffix}' ({p.name})", None,
                     "scone-py reads .hfd (Hyfydy), .osim (OpenSim) and .xml (MJCF) models")
