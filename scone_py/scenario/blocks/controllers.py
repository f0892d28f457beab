"""Controller, reflex and function blocks, with SCONE's parameter naming.

Sources: ``scone/controllers/*.cpp`` (GaitStateController, ReflexController, Reflex, MuscleReflex, DofReflex,
ConditionalMuscleReflex, FeedForwardController, CompositeController, SequentialController), ``scone/core/Factories.cpp``
(``CreateController`` pushes the controller's ``name`` as a parameter prefix and scopes ``auto_std_*``), and the
function blocks in ``scone/core``.
"""
from __future__ import annotations

from contextlib import contextmanager

from scone_py.core.errors import did_you_mean
from scone_py.core.sides import LEFT, RIGHT, Location, side_of, without_side
from scone_py.dsl.propnode import PropNode
from scone_py.scenario.init import matches, split_patterns
from scone_py.scenario.registry import (
    BuildContext,
    Component,
    P,
    Prop,
    SubBlock,
    check_keys,
    create,
    is_block_of,
    register,
    unknown_block_error,
)

#: GaitStateController states and their bit in the state mask (``GaitStateController.h``).
GAIT_STATES = {"EarlyStance": 0, "LateStance": 1, "Liftoff": 2, "Swing": 3, "Landing": 4}

LOWEST = -1.7976931348623157e308
HIGHEST = 1.7976931348623157e308

_BASE = [
    Prop("name", "string", "", doc="name; for controllers also the parameter prefix (name.)"),
    P("start_time", 0.0, "s", "active from this time"),
    P("stop_time", 0.0, "s", "active until this time (0 = always)"),
    Prop("disabled", "bool", False, doc="switch the block off"),
    Prop("Parameters", "any", None, doc="extra parameters { name = spec }, prefixed like the block's own"),
    Prop("signature_prefix", "string", "", doc="text before the automatic signature"),
    Prop("signature_postfix", "string", "", doc="text after the automatic signature"),
    Prop("signature", "string", None, doc="replaces the automatic signature"),
]
_OPTIONS = [
    Prop("auto_std_factor", "number", None, default_doc="inherited (0.1)", doc="std of ~x specs in this controller"),
    Prop("auto_std_offset", "number", None, default_doc="inherited (0)", doc="offset of the automatic std"),
    Prop("auto_std_minimum", "number", None, default_doc="inherited (0.01)", doc="minimum automatic std"),
    Prop("parameter_aliases", "any", None, doc="{ from = to } replacements in parameter names"),
]


def read_base(comp: Component, ctx: BuildContext) -> None:
    """The base Controller/Measure properties, in SCONE's order; ``Parameters`` create prefixed parameters."""
    for p in _BASE:
        comp.read(ctx, p.name)
    pars = comp.values.get("Parameters")
    if pars is not None:
        for p in pars.children:
            ctx.params.get(p.key, p)
    for p in comp.props:
        if p.name in ("auto_std_factor", "auto_std_offset", "auto_std_minimum", "parameter_aliases"):
            comp.read(ctx, p.name)


@contextmanager
def at_location(ctx: BuildContext, loc: Location):
    saved = ctx.location
    ctx.location = loc
    try:
        yield
    finally:
        ctx.location = saved


def create_controller(node: PropNode, ctx: BuildContext, loc: Location) -> Component:
    """SCONE's CreateController: push the ``name`` prefix and the block's parameter options, then build."""
    name_node = node.get("name")
    name = name_node.value if name_node is not None else ""
    with at_location(ctx, loc), ctx.params.scoped_prefix(name, add_dot=True), ctx.params.scoped_options(node):
        comp = create(node, ctx, ("Controller",))
    comp.side = loc.side
    return comp


def first_block(node: PropNode, category: str, owner: str) -> PropNode:
    for c in node.children:
        if is_block_of(c, (category,)):
            return c
    raise node.error(f"{owner} needs a {category.lower()} block", at_key=True)


class Controller(Component):
    category = "Controller"
    props = _BASE + _OPTIONS

    def build(self, ctx: BuildContext) -> None:
        read_base(self, ctx)
        self.read_all(ctx)
        self.build_children(ctx)


# ----------------------------------------------------------------------------------------------------------------
# GaitStateController


class ConditionalController(SubBlock):
    """``ConditionalController { states = "..." <controller> }``: a controller active in the given gait states."""

    type_name = "ConditionalController"
    runnable = True
    child_categories = ("Controller",)
    props = [
        Prop("states", "string", required=True,
             doc="gait states (EarlyStance LateStance Liftoff Swing Landing); ';' or ',' separates instances"),
        Prop("legs", "enum", None, choices=("left", "right", "Left", "Right"), doc="only this leg"),
    ]

    def build(self, ctx: BuildContext) -> None:
        self.read_all(ctx)

    @property
    def label(self) -> str:
        try:
            masks = " ".join("S" + m for m in self.masks())
        except Exception:
            masks = "?"
        return f"ConditionalController {self.values.get('states', '')!r} ({masks})"

    def masks(self) -> list[str]:
        """One 5-bit mask per instance, printed as SCONE does (MSB = Landing): ``S11111``, ``S00011`` ..."""
        states = self.values["states"]
        node = self.child_node("states")
        instances = [s for s in states.replace(",", ";").split(";") if s.strip()]
        out = []
        for inst in instances:
            bits = 0
            for name in inst.split():
                if name not in GAIT_STATES:
                    hint = ("SCONE spells it 'Liftoff'" if name.lower() == "liftoff"
                            else did_you_mean(name, GAIT_STATES) or "states: " + " ".join(GAIT_STATES))
                    raise node.error(f"unknown gait state '{name}'", hint)
                bits |= 1 << GAIT_STATES[name]
            if not bits:
                raise node.error("ConditionalController has an empty state mask", "name at least one gait state")
            out.append(format(bits, "05b"))
        if not out:
            raise node.error("ConditionalController has an empty state mask", "name at least one gait state")
        return out


@register
class GaitStateController(Controller):
    """Per-leg gait phase detection (EarlyStance, LateStance, Liftoff, Swing, Landing) switching child
    controllers on and off."""

    type_name = "GaitStateController"
    runnable = True
    container_keys = ("ConditionalControllers",)
    props = _BASE + _OPTIONS + [
        P("stance_load_threshold", 0.1, "BW", "leg load above which a leg is in stance (code default 0.1)"),
        P("swing_load_threshold", None, "BW", "leg load at or below which a leg can swing",
          default_doc="= stance_load_threshold"),
        P("landing_threshold", 0.0, "leg length", "foot ahead of the pelvis by more than this: Landing"),
        P("late_stance_threshold", 0.0, "leg length", "foot behind the pelvis by more than this: LateStance"),
        P("liftoff_threshold", -1.0, "leg length", "foot position below which LateStance goes to Liftoff"),
        Prop("override_leg_length", "number", None, "m", default_doc="model leg length", doc="leg length used"),
        Prop("leg_load_sensor_delay", "number", 0.0, "s", doc="delay of the leg load sensor"),
        Prop("use_model_com_reference_pos", "bool", False, doc="foot position relative to the model COM"),
        Prop("symmetric", "bool", True, doc="left and right share parameter names"),
        Prop("omnidirectional", "bool", False, doc="foot position in the root body's heading frame"),
        Prop("allow_stance_swing_transition", "bool", False, doc="a stance leg with low load may go to Swing"),
        Prop("ConditionalControllers", "any", None, required=True,
             doc="{ ConditionalController { states = ... <controller> } ... }"),
    ]
    _LEG_PARS = ("stance_load_threshold", "swing_load_threshold", "landing_threshold", "late_stance_threshold",
                 "liftoff_threshold")

    def build(self, ctx: BuildContext) -> None:
        read_base(self, ctx)
        for key in ("leg_load_sensor_delay", "use_model_com_reference_pos", "symmetric", "omnidirectional",
                    "allow_stance_swing_transition", "override_leg_length"):
            self.read(ctx, key)
        if self.values["leg_load_sensor_delay"] < 0:
            raise self.child_node("leg_load_sensor_delay").error("leg_load_sensor_delay must not be negative")
        legs = ctx.legs
        if not legs and ctx.model is None:  # a controller file checked on its own: assume a left and a right leg
            from scone_py.scenario.model_names import Leg

            legs = [Leg(0, "l", "femur_l", "calcn_l"), Leg(1, "r", "femur_r", "calcn_r")]
            ctx.warn("no model: GaitStateController assumed two legs (leg0_l, leg1_r); muscle and coordinate names "
                     "are not checked", self.node.key_loc, "no-model")
        if not legs:
            raise self.node.error("GaitStateController could not find any legs in the model",
                                  "check leg_upper_body (default 'femur', with _l / _r), leg_lower_body and "
                                  "leg_contact_force of the model block", at_key=True)
        if len(legs) % 2:
            raise self.node.error(f"GaitStateController needs an even number of legs, the model has {len(legs)}",
                                  at_key=True)
        symmetric = self.values["symmetric"]
        self.leg_thresholds = []
        for leg in legs:
            with ctx.params.scoped_prefix("" if symmetric else leg.name + "."):
                vals = {}
                stance = ctx.params.try_get_par("stance_load_threshold", self.node, 0.1)
                vals["stance_load_threshold"] = stance
                vals["swing_load_threshold"] = ctx.params.try_get_par("swing_load_threshold", self.node, stance)
                vals["landing_threshold"] = ctx.params.try_get_par("landing_threshold", self.node, 0.0)
                vals["late_stance_threshold"] = ctx.params.try_get_par("late_stance_threshold", self.node, 0.0)
                vals["liftoff_threshold"] = ctx.params.try_get_par("liftoff_threshold", self.node, -1.0)
                self.leg_thresholds.append(vals)
        for k in self._LEG_PARS:
            self.values[k] = self.leg_thresholds[0][k]
        ccs = self.child_node("ConditionalControllers")
        ccs.accessed = True
        self.values["ConditionalControllers"] = ccs
        for cc_node in ccs.children:
            if cc_node.key != "ConditionalController":
                raise cc_node.error(f"unexpected '{cc_node.key}' in ConditionalControllers",
                                    "each entry is ConditionalController { states = ... <controller> }",
                                    at_key=True)
            cc_node.accessed = True
            cc = ConditionalController(cc_node)
            cc.build(ctx)
            check_keys(ctx, cc)
            self.children.append(cc)
            target = cc.values["legs"]
            target_side = {"left": LEFT, "right": RIGHT}.get((target or "").lower())
            controller_node = first_block(cc_node, "Controller", "ConditionalController")
            for mask in cc.masks():
                for leg in legs:
                    if target_side is not None and leg.side != target_side:
                        continue
                    with ctx.params.scoped_prefix(f"S{mask}."):
                        child = create_controller(controller_node, ctx, Location(leg.side, symmetric))
                    child.state_mask = mask
                    child.leg = leg
                    cc.children.append(child)


# ----------------------------------------------------------------------------------------------------------------
# reflexes


class Reflex(Component):
    category = "Reflex"
    props = [
        Prop("target", "string", required=True, doc="target actuator: a muscle, or a coordinate that a joint motor "
             "drives (side taken from the location)"),
        P("min_control_value", LOWEST, "", "lower clamp of this reflex's output (prefix of the enclosing "
          "controller, as SCONE names it)", default_doc="-inf"),
        P("max_control_value", HIGHEST, "", "upper clamp of this reflex's output", default_doc="+inf"),
        Prop("par_name", "string", None, doc="base name for the reflex's parameters"),
    ]

    def build_target(self, ctx: BuildContext) -> None:
        for k in ("target", "min_control_value", "max_control_value", "par_name"):
            self.read(ctx, k)
        loc = ctx.location
        self.location = loc
        self.side = loc.side
        self.target_muscle = self.resolve_muscle(ctx, self.values["target"], "target", actuators=True)

    def resolve_muscle(self, ctx: BuildContext, name: str, key: str, actuators: bool = False) -> str:
        """The side-resolved muscle ``name`` (with ``actuators``, also a coordinate a joint motor drives)."""
        full = ctx.location.sided_name(name)
        muscles = ctx.model.muscles if ctx.model else []
        motors = ctx.model.motors if ctx.model is not None and actuators else []
        if ctx.model is not None and full not in muscles and full not in motors:
            what = "actuator" if motors else "muscle"
            raise self.child_node(key).error(
                f"{self.type_name} {key}: model {ctx.model.file.name} has no {what} '{full}'",
                did_you_mean(full, muscles + motors) or f"{what}s: " + ", ".join(muscles + motors))
        return full

    def resolve_dof(self, ctx: BuildContext, name: str, key: str, try_as_given: bool) -> str:
        dofs = ctx.model.dofs if ctx.model else []
        if ctx.model is None:
            return name
        if try_as_given and name in dofs and side_of(name) != "o":
            return name
        full = ctx.location.sided_name(name)
        if full not in dofs:
            raise self.child_node(key).error(
                f"{self.type_name} {key}: model {ctx.model.file.name} has no coordinate '{full}'",
                did_you_mean(full, dofs) or "coordinates: " + ", ".join(dofs))
        return full

    def par_name(self, ctx: BuildContext) -> str:
        """``Reflex::GetParName``: ``par_name`` if given, else ``target`` or ``target-source``, side-resolved."""
        loc = ctx.location
        if self.values.get("par_name"):
            return loc.par_name(self.values["par_name"])
        trg = loc.par_name(self.values["target"])
        src = loc.par_name(self.values.get("source") or trg)
        return trg if trg == src else f"{trg}-{src}"

    def read_parameters(self, ctx: BuildContext, skip=()) -> None:
        """The reflex's own properties, its parameters named ``<par_name>.<key>``; then check the delay."""
        self.base_name = self.par_name(ctx)
        with ctx.params.scoped_prefix(self.base_name + "."):
            #: the full parameter prefix of its keys (``S11111.soleus.``): its control parameters' names
            self.param_prefix = ctx.params.full_name("")
            self.read_all(ctx, skip=skip)
        self.check_delay()

    @property
    def label(self) -> str:
        return f"{self.type_name} {self.base_name} ({self.side})"

    def check_delay(self) -> None:
        d = self.values.get("delay")
        if d is not None and d < 0:
            raise self.child_node("delay").error(f"delay must not be negative ({d:g} s)")


def _gain(name: str, default: float, doc: str, unit: str = "") -> Prop:
    return P(name, default, unit, doc)


_MUSCLE_REFLEX = [
    Prop("source", "string", None, default_doc="= target", doc="source muscle of the feedback"),
    P("delay", 0.0, "s", "neural delay (scaled by sensor_delay_scaling_factor)"),
    _gain("KL", 0.0, "length feedback gain (fibre length / optimal fibre length)"),
    _gain("L0", 1.0, "length offset", "l_opt"),
    Prop("allow_neg_L", "bool", True, doc="allow negative length feedback"),
    _gain("KV", 0.0, "velocity feedback gain (fibre velocity / optimal fibre length)"),
    _gain("V0", 0.0, "velocity offset", "l_opt/s"),
    Prop("allow_neg_V", "bool", False, doc="allow negative velocity feedback"),
    _gain("KF", 0.0, "force feedback gain (tendon force / max isometric force)"),
    _gain("F0", 0.0, "force offset", "Fmax"),
    Prop("allow_neg_F", "bool", True, doc="allow negative force feedback"),
    _gain("KS", 0.0, "spindle feedback gain"),
    _gain("S0", 0.0, "spindle offset"),
    Prop("allow_neg_S", "bool", False, doc="allow negative spindle feedback"),
    _gain("KA", 0.0, "activation feedback gain"),
    _gain("A0", 0.0, "activation offset"),
    Prop("allow_neg_A", "bool", False, doc="allow negative activation feedback"),
    _gain("C0", 0.0, "constant excitation"),
]


@register
class MuscleReflex(Reflex):
    """Feedback from a muscle's length, velocity, force, spindle or activation to a target muscle."""

    type_name = "MuscleReflex"
    runnable = True
    props = Reflex.props + _MUSCLE_REFLEX

    def build(self, ctx: BuildContext) -> None:
        self.build_target(ctx)
        self.read(ctx, "source")
        self.source_muscle = self.resolve_muscle(ctx, self.values["source"] or self.values["target"],
                                                 "source" if self.values["source"] else "target")
        self.read_parameters(ctx)


@register
class ConditionalMuscleReflex(MuscleReflex):
    """A MuscleReflex that only outputs C0 while a coordinate is outside [pos_min, pos_max] and moving away."""

    type_name = "ConditionalMuscleReflex"
    runnable = True
    props = MuscleReflex.props + [
        Prop("dof", "string", required=True, doc="coordinate whose position is tested (side from the location)"),
        P("pos_max", 1e12, "rad", "upper bound of the coordinate (parameter <reflex>-<dof>.pos_max)"),
        P("pos_min", -1e12, "rad", "lower bound of the coordinate (parameter <reflex>-<dof>.pos_min)"),
    ]
    _CONDITION = (("delay", 0.0), ("pos_max", 1e12), ("pos_min", -1e12))

    def build(self, ctx: BuildContext) -> None:
        self.build_target(ctx)
        self.read(ctx, "source")
        self.source_muscle = self.resolve_muscle(ctx, self.values["source"] or self.values["target"],
                                                 "source" if self.values["source"] else "target")
        self.read_parameters(ctx, skip=("dof", "pos_max", "pos_min"))
        dof = self.read(ctx, "dof")
        self.condition_dof = self.resolve_dof(ctx, dof, "dof", try_as_given=False)
        # the condition's own delay and range, named <reflex>-<dof as written>.*
        cond: dict = {}
        with ctx.params.scoped_prefix(f"{self.base_name}-{dof}."):
            for key, default in self._CONDITION:
                cond[key] = ctx.params.try_get_par(key, self.node, default)
        self.condition = cond
        self.values.update(pos_max=cond["pos_max"], pos_min=cond["pos_min"])
        if cond["pos_min"] > cond["pos_max"]:
            raise self.child_node("dof").error(f"pos_min ({cond['pos_min']:g}) is greater than pos_max "
                                               f"({cond['pos_max']:g})")


@register
class DofReflex(Reflex):
    """Feedback from a coordinate's position, velocity and acceleration to a target muscle
    (error = target - actual)."""

    type_name = "DofReflex"
    runnable = True
    props = Reflex.props + [
        Prop("source", "string", required=True, doc="source coordinate (tried as written, then with the side)"),
        Prop("source_parent", "string", "", doc="coordinate added to the source (global orientation)"),
        Prop("mirror_left", "bool", False, doc="negate the source on the left side"),
        P("delay", 0.0, "s", "neural delay"),
        P("P0", 0.0, "rad", "target position"),
        P("KP", 0.0, "1/rad", "position gain"),
        Prop("allow_neg_P", "bool", True, doc="allow negative position feedback"),
        P("V0", 0.0, "rad/s", "target velocity"),
        P("KV", 0.0, "s/rad", "velocity gain"),
        Prop("allow_neg_V", "bool", True, doc="allow negative velocity feedback"),
        P("A0", 0.0, "rad/s^2", "target acceleration"),
        P("KA", 0.0, "s^2/rad", "acceleration gain"),
        Prop("allow_neg_A", "bool", True, doc="allow negative acceleration feedback"),
        P("C0", 0.0, "", "constant excitation"),
        Prop("condition", "int", 0, doc="deprecated: 1 / -1 output only when both errors are positive / negative"),
        Prop("filter_cutoff_frequency", "number", 0.0, "Hz", doc="2nd-order Butterworth filter on the position "
             "(0 = off)"),
        Prop("P0_source", "string", None, doc="read but unused by SCONE",
             ignored="SCONE acquires its sensor but never uses it"),
    ]

    def build(self, ctx: BuildContext) -> None:
        self.build_target(ctx)
        for k in ("source", "source_parent", "mirror_left"):
            self.read(ctx, k)
        self.source_dof = self.resolve_dof(ctx, self.values["source"], "source", try_as_given=True)
        if self.values["source_parent"]:
            self.source_parent_dof = self.resolve_dof(ctx, self.values["source_parent"], "source_parent", True)
        self.read_parameters(ctx)
        if any(self.values[k] for k in NOT_RUNNABLE_DOF_REFLEX_KEYS):
            ctx.used_types["DofReflex"] = False  # scone-py check lists it among the blocks not runnable yet


#: DofReflex keys scone-py's runtime does not implement yet: a scenario that sets them is refused, not approximated
NOT_RUNNABLE_DOF_REFLEX_KEYS = ("condition",)


class BodyReflex(Reflex):
    """Base of the reflexes whose source is a body (SCONE's ``BodyPointReflex``, ``BodyOrientationReflex``)."""

    def resolve_body(self, ctx: BuildContext, name: str) -> str:
        """SCONE's FindByNameTrySided / FindByLocation: the name with the location's side, else as written."""
        bodies = ctx.model.bodies if ctx.model else []
        if ctx.model is None:
            return name
        sided = ctx.location.sided_name(name) if ctx.location.side is not None else name
        for candidate in (sided, name):
            if candidate in bodies:
                return candidate
        raise self.child_node("source").error(
            f"{self.type_name} source: model {ctx.model.file.name} has no body '{name}'"
            + (f" (nor '{sided}')" if sided != name else ""),
            did_you_mean(sided, bodies) or "bodies: " + ", ".join(bodies))

    def build(self, ctx: BuildContext) -> None:
        self.build_target(ctx)
        self.read(ctx, "source")
        self.source_body = self.resolve_body(ctx, self.values["source"])
        for p in self.props:
            if p.kind == "vec3" or p.name in ("use_rotation_vector", "axis_name"):
                self.read(ctx, p.name)
        self.read_parameters(ctx)


@register
class BodyPointReflex(BodyReflex):
    """Feedback from the position and velocity of a point on a body, along a direction in the world frame, to a
    target muscle (SCONE's vestibular reflexes): ``u = C0 + KP (P0 - p) + KV (V0 - v) + KA (A0 - a)``, p the
    point's world position [m] projected on ``direction``."""

    type_name = "BodyPointReflex"
    runnable = True
    props = Reflex.props + [
        Prop("source", "string", required=True, doc="source body (tried with the location's side, then as written)"),
        Prop("offset", "vec3", (0.0, 0.0, 0.0), "m", doc="the point in the body's frame"),
        Prop("direction", "vec3", (0.0, 0.0, 0.0), doc="direction (world frame) along which the point is measured"),
        P("delay", 0.0, "s", "neural delay"),
        P("P0", 0.0, "m", "target position"),
        P("KP", 0.0, "1/m", "position gain"),
        P("V0", 0.0, "m/s", "target velocity"),
        P("KV", 0.0, "s/m", "velocity gain"),
        P("A0", 0.0, "m/s^2", "target acceleration"),
        P("KA", 0.0, "s^2/m", "acceleration gain (not runnable yet: a non-zero KA is refused)"),
        P("C0", 0.0, "", "constant excitation"),
    ]


@register
class BodyOrientationReflex(BodyReflex):
    """Feedback from a body's global orientation and angular velocity about an axis to a target muscle:
    ``u = C0 + KP (P0 - angle) + KV (V0 - angular velocity)``, each term clamped at zero when not allowed negative.
    The angle is the axis's component of the body's YZX Euler angles (for a planar model's z axis: the body's
    tilt from upright) [rad]."""

    type_name = "BodyOrientationReflex"
    runnable = True
    props = Reflex.props + [
        Prop("source", "string", required=True, doc="source body (_o: the opposite side's)"),
        Prop("axis", "vec3", (0.0, 0.0, 1.0), doc="orientation axis (the body's frame): x, y or z"),
        Prop("axis_name", "string", "", doc="the axis's name in the sensor name"),
        Prop("use_rotation_vector", "bool", False, doc="use the rotation vector instead of the Euler angle "
             "(SCONE before 2.0.4)", only=(False,), ignored="the Euler angle is used (the same for a planar z axis)"),
        P("delay", 0.0, "s", "neural delay"),
        P("P0", 0.0, "rad", "target orientation"),
        P("KP", 0.0, "1/rad", "orientation gain"),
        Prop("allow_neg_P", "bool", True, doc="allow negative orientation feedback"),
        P("V0", 0.0, "rad/s", "target angular velocity"),
        P("KV", 0.0, "s/rad", "angular velocity gain"),
        Prop("allow_neg_V", "bool", True, doc="allow negative velocity feedback"),
        P("C0", 0.0, "", "constant excitation"),
    ]

    def build(self, ctx: BuildContext) -> None:
        super().build(ctx)
        axis = [float(x) for x in self.values["axis"]]
        if sorted(abs(a) for a in axis) != [0.0, 0.0, 1.0]:
            raise (self.child_node("axis") or self.node).error(
                f"BodyOrientationReflex axis must be x, y or z ([1 0 0], [0 1 0] or [0 0 1]), not {axis}",
                at_key=True)
        self.axis_index = [abs(a) for a in axis].index(1.0)


def create_reflex(node: PropNode, ctx: BuildContext, loc: Location) -> Component:
    with at_location(ctx, loc):
        comp = create(node, ctx, ("Reflex",))
    return comp


@register
class ReflexController(Controller):
    """A set of reflexes, each adding to its target muscle's excitation every control step."""

    type_name = "ReflexController"
    runnable = True
    child_categories = ("Reflex",)
    container_keys = ("Reflexes",)
    props = _BASE + _OPTIONS + [
        Prop("symmetric", "bool", None, default_doc="the location's (1 at top level)",
             doc="left and right reflexes share parameter names"),
        Prop("dual_sided", "bool", None, default_doc="1 at top level, 0 inside a GaitStateController",
             doc="create each reflex for both sides"),
        Prop("Reflexes", "any", None, doc="reflexes may also be listed inside Reflexes { }"),
    ]

    def build(self, ctx: BuildContext) -> None:
        read_base(self, ctx)
        loc = ctx.location
        symmetric = self.read(ctx, "symmetric", loc.symmetric)
        dual = self.read(ctx, "dual_sided", loc.side is None)
        self.side = loc.side
        direct = [c for c in self.node.children if is_block_of(c, ("Reflex",))]
        listed = []
        for cont in self.node.select("Reflexes"):
            cont.accessed = True
            for c in cont.children:
                if not is_block_of(c, ("Reflex",)):
                    raise unknown_block_error(c, ("Reflex",), "Reflexes")
                listed.append(c)
        for rnode in direct + listed:
            sides = (LEFT, RIGHT) if dual else (loc.side,)
            for side in sides:
                self.children.append(create_reflex(rnode, ctx, Location(side, symmetric)))


# ----------------------------------------------------------------------------------------------------------------
# other controllers


@register
class FeedForwardController(Controller):
    """Open-loop control: one function of time per actuator (shared by both sides when symmetric), as SCONE's over
    the model's actuators: its muscles (excitation), then the coordinates its joint motors drive (torque input
    [N m])."""

    type_name = "FeedForwardController"
    runnable = True
    child_categories = ("Function",)
    props = _BASE + _OPTIONS + [
        Prop("symmetric", "bool", None, default_doc="the location's", doc="one function per actuator pair"),
        Prop("include", "pattern", "*", doc="actuators driven (muscles, joint-motor coordinates)"),
        Prop("exclude", "pattern", "", doc="actuators not driven"),
    ]

    def build(self, ctx: BuildContext) -> None:
        read_base(self, ctx)
        loc = ctx.location
        symmetric = self.read(ctx, "symmetric", loc.symmetric)
        inc, exc = split_patterns(self.read(ctx, "include")), split_patterns(self.read(ctx, "exclude"))
        actuators = (list(ctx.model.muscles) + list(ctx.model.motors)) if ctx.model else []
        acts = [m for m in actuators if matches(m, inc) and not (exc and matches(m, exc))
                and (loc.side is None or side_of(m) == loc.side)]
        if not acts:
            raise self.node.error(f"no matching actuators (include={self.values['include']!r}, "
                                  f"exclude={self.values['exclude']!r})", at_key=True)
        fnode = first_block(self.node, "Function", "FeedForwardController")
        done: dict[str, list[str]] = {}
        #: per function (child), the actuators it drives: both sides of one when symmetric
        self.function_targets: list[list[str]] = []
        for m in acts:
            base = without_side(m)
            if symmetric and base in done:
                done[base].append(m)
                continue
            with ctx.params.scoped_prefix((base if symmetric else m) + "."):
                self.children.append(create(fnode, ctx, ("Function",)))
            self.function_targets.append([m])
            done[base] = self.function_targets[-1]


@register
class CompositeController(Controller):
    """Several controllers whose outputs add up."""

    type_name = "CompositeController"
    runnable = True
    child_categories = ("Controller",)
    container_keys = ("Controllers",)
    props = _BASE + _OPTIONS + [
        Prop("dual_sided", "bool", False, doc="create each child for both sides"),
        Prop("symmetric", "bool", None, default_doc="the location's", doc="children share left/right names"),
        Prop("child_names", "any", None, doc="[ names ]: parameter prefixes for the children, in order"),
        Prop("Controllers", "any", None, doc="children may also be listed inside Controllers { }"),
    ]

    def build(self, ctx: BuildContext) -> None:
        read_base(self, ctx)
        loc = ctx.location
        dual = self.read(ctx, "dual_sided")
        symmetric = self.read(ctx, "symmetric", loc.symmetric)
        names_node = self.read(ctx, "child_names")
        child_names = [c.value for c in names_node.children] if names_node is not None else []
        nodes = [c for c in self.node.children if is_block_of(c, ("Controller",))]
        for cont in self.node.select("Controllers"):
            cont.accessed = True
            nodes += [c for c in cont.children if is_block_of(c, ("Controller",))]
        count = len(child_names) or len(nodes)
        i = 0
        while nodes and i < count:
            node = nodes[i % len(nodes)]
            prefix = child_names[i % len(child_names)] if child_names else ""
            with ctx.params.scoped_prefix(prefix):
                for side in ((LEFT, RIGHT) if dual else (loc.side,)):
                    self.children.append(create_controller(node, ctx, Location(side, symmetric)))
            i += 1
        self.after_children(ctx)

    def after_children(self, ctx: BuildContext) -> None:
        pass


@register
class SequentialController(CompositeController):
    """Child controllers that take over one after the other, after the given intervals."""

    type_name = "SequentialController"
    runnable = True
    props = CompositeController.props + [
        Prop("transition_intervals", "any", None, required=True,
             doc="[ intervals ] between successive children (parameters transition1, transition2, ...)"),
    ]

    def after_children(self, ctx: BuildContext) -> None:
        node = self.read(ctx, "transition_intervals")
        if not self.children:
            raise self.node.error("no controllers defined in SequentialController", at_key=True)
        if len(node.children) != len(self.children) - 1:
            raise node.error(f"wrong number of transition_intervals, expected {len(self.children) - 1}")
        self.intervals = [ctx.params.get(f"transition{i + 1}", c) for i, c in enumerate(node.children)]


def to_bounds(node: PropNode, key: str) -> tuple[float, float]:
    """SCONE's ``xo::bounds``: a number (fixed), ``"lo..hi"``, ``[lo hi]`` or ``{ min = lo max = hi }``."""
    try:
        if node.children:
            node.mark_accessed(True)
            if node.is_array:
                lo, hi = (float(c.value) for c in node.children)
            else:
                lo, hi = float(node.get("min").value), float(node.get("max").value)
        elif ".." in node.value:
            lo, hi = (float(x) for x in node.value.split(".."))
        else:
            lo = hi = float(node.value)
    except (TypeError, ValueError, AttributeError):
        raise node.error(f"'{key}' must be a number or a range: 4, \"2..6\", [2 6] or {{ min = 2 max = 6 }}",
                         at_key=True) from None
    if hi < lo:
        raise node.error(f"'{key}': the upper bound {hi:g} is below the lower bound {lo:g}", at_key=True)
    return lo, hi


@register
class PerturbationController(Controller):
    """External force and moment pushes on a body (SCONE's ``PerturbationController``): the first at start_time,
    then one every ``interval`` seconds (until stop_time, when given), each lasting ``duration`` seconds. The force
    acts at ``position_offset`` in the body's frame; force and moment are in the world frame. ``interval`` and
    ``duration`` may be ranges: each push then draws its own from a uniform distribution seeded by
    ``random_seed`` (scone-py's generator: the sequence is not SCONE's). The model needs
    ``enable_external_forces = 1`` (ModelHyfydy, ModelMuJoCo); the recording has each pushed body's
    ``<body>.external_force_x`` ... ``<body>.external_moment_z``."""

    type_name = "PerturbationController"
    runnable = True
    props = _BASE + _OPTIONS + [
        Prop("body", "string", required=True, doc="body pushed"),
        Prop("position_offset", "vec3", (0.0, 0.0, 0.0), "m", doc="point of application in the body's frame"),
        Prop("force", "vec3", (0.0, 0.0, 0.0), "N", doc="force while a push is on (world frame)"),
        Prop("moment", "vec3", (0.0, 0.0, 0.0), "N m", doc="moment while a push is on (world frame)"),
        Prop("interval", "any", None, "s", default_doc="0 (one push)",
             doc="time between the starts of two pushes: a number, or a range \"lo..hi\" drawn per push"),
        Prop("duration", "any", None, "s", default_doc="0.1", doc="how long each push lasts: a number or a range"),
        Prop("random_seed", "int", 5489, doc="seed of the draws of ranged intervals and durations"),
    ]

    def build(self, ctx: BuildContext) -> None:
        read_base(self, ctx)
        self.read_all(ctx)
        body = self.values["body"]
        bodies = ctx.model.bodies if ctx.model is not None else []
        if ctx.model is not None and body not in bodies:
            raise self.child_node("body").error(f"PerturbationController: model {ctx.model.file.name} has no body "
                                                f"'{body}'", did_you_mean(body, bodies) or
                                                "bodies: " + ", ".join(bodies))
        iv, du = self.child_node("interval"), self.child_node("duration")
        self.interval = to_bounds(iv, "interval") if iv is not None else (0.0, 0.0)
        self.duration = to_bounds(du, "duration") if du is not None else (0.1, 0.1)
        if self.interval[1] > 0 and self.duration[1] > self.interval[0]:
            raise (du or self.node).error("PerturbationController: duration cannot be longer than interval",
                                          at_key=True)

    def schedule(self, until: float) -> list[tuple[float, float]]:
        """(start, stop) of every push that begins before ``until`` [s], on the controller's own clock, in SCONE's
        order of draws (the first starts at start_time; then interval, then duration, per push)."""
        import numpy as np

        rng = np.random.default_rng(int(self.values["random_seed"]))

        def draw(b):
            return b[0] if b[0] == b[1] else float(rng.uniform(b[0], b[1]))

        start = float(self.settings.start_time or 0.0)
        stop_time = float(self.settings.stop_time or 0.0)
        out = [(start, start + draw(self.duration))]
        if self.interval[1] <= 0:
            return out
        while out[-1][0] < until and (stop_time == 0.0 or out[-1][0] < stop_time):
            start = out[-1][0] + draw(self.interval)
            out.append((start, start + draw(self.duration)))
        return out


@register
class NoiseController(Controller):
    """Motor noise (SCONE's ``NoiseController``): every control step, each muscle's input gets a draw from a normal
    distribution with standard deviation ``base_noise + proportional_noise * input`` (no draw where that is not
    positive), the input being what the other controllers gave it. ``random_seed = 0`` derives each simulation's
    seed from its parameter values (SCONE's rule: the same parameters, the same noise); otherwise every simulation
    draws the same sequence. The draws are scone-py's generator's, not SCONE's."""

    type_name = "NoiseController"
    runnable = True
    props = _BASE + _OPTIONS + [
        Prop("base_noise", "number", 0.0, doc="standard deviation of the noise [excitation]", minimum=0.0),
        Prop("proportional_noise", "number", 0.0, doc="standard deviation per unit of input", minimum=0.0),
        Prop("random_seed", "int", 123, doc="seed of the noise; 0: derived from the parameter values"),
    ]


_SCRIPT_PROPS = [
    Prop("script_file", "path", required=True, doc="the script: a Lua file (.lua, SCONE's) or a Python file (.py)"),
    Prop("external_files", "any", None, doc="[ files ] the script uses (kept with the results in SCONE)"),
]


def make_script(comp, ctx: BuildContext, required: str):
    """The block's script for this simulation (scone_py.scenario.scripts.Script), its init() run with the block's
    parameters. Every plain key of the block is a string in the script's ``scone`` table."""
    from scone_py.scenario.scripts import Script

    node = comp.child_node("script_file")
    path = ctx.find_file(comp.values["script_file"], node)
    properties = {c.key: c.value for c in comp.node.children if not c.children}
    script = Script(path, properties, ctx.model, float("nan"), comp.node, required,
                    neural_delays=ctx.neural_delays, control_step=ctx.control_step)
    if script.model is not None and comp.category != "Controller":
        script.model.delays = None  # delayed sensors and actuators are a controller's (SCONE steps them there)
    extra = comp.child_node("external_files")
    if extra is not None:  # files the script reads, copied into the results folder with it (SCONE's resources)
        nodes = extra.children if extra.children else [extra]
        script.external_files = [ctx.find_file(n.value, n) for n in nodes]
    side = {LEFT: -1, RIGHT: 1}.get(ctx.location.side, 0)
    if comp.category == "Controller":  # SCONE passes a controller's script its controller too
        from scone_py.scenario.scripts import ScriptControllerHandle

        children = [(c.values.get("name") or c.type_name, c.type_name) for c in comp.children]
        script.extra_args = (ScriptControllerHandle(comp.values.get("name") or "", control_values(comp), children),)
    script.init(ctx.params, side, comp.node)
    return script


#: the keys of a reflex that are control parameters (SCONE's TrySetControlParameter): gains, offsets, C0
CONTROL_KEYS = ("KL", "L0", "KV", "V0", "KF", "F0", "KS", "S0", "KA", "A0", "KP", "P0", "C0")


def control_values(comp) -> dict[str, float]:
    """The control parameters of the reflexes below a controller: ``<parameter prefix><key>`` -> value."""
    out: dict[str, float] = {}
    stack = list(comp.children)
    while stack:
        c = stack.pop(0)
        stack.extend(c.children)
        prefix = getattr(c, "param_prefix", None)
        if prefix is None:
            continue
        for key in CONTROL_KEYS:
            if key in c.values and isinstance(c.values[key], (int, float)):
                out.setdefault(prefix + key, float(c.values[key]))
    return out


@register
class ScriptController(CompositeController):
    """A controller written as a script (SCONE's ScriptController; Lua or Python, docs/scripts.md): ``init(model,
    par, side)`` creates its parameters, ``update(model, time)`` adds to the actuators' inputs every control step
    (``actuator:add_input(u)``) and returns true to stop the simulation; ``store_data(frame)`` records values.
    Child controllers, if any, run as in a CompositeController. Scripts run in Python (or Lua) every control step,
    for every simulation: the one part of a simulation that is not compiled."""

    type_name = "ScriptController"
    runnable = True
    open_keys = True
    props = CompositeController.props + _SCRIPT_PROPS

    def resource_files(self) -> list:
        return [self.script.path, *self.script.external_files]

    def after_children(self, ctx: BuildContext) -> None:
        self.read(ctx, "script_file")
        self.read(ctx, "external_files")
        self.script = make_script(self, ctx, "update")
