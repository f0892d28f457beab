"""Measure blocks (the terms of an objective), declared with SCONE's properties and defaults.

Sources: ``scone/measures/*.cpp`` (Measure, CompositeMeasure, GaitMeasure, EffortMeasure, DofMeasure, StepMeasure,
ReactionForceMeasure, BodyMeasure, MuscleMeasure, JointLoadMeasure, BalanceMeasure, JumpMeasure, HeightMeasure) and
``RangePenalty.h``. A measure inherits SCONE's Controller base (``start_time``, ``stop_time`` are parameters) but,
unlike a controller, gets no name prefix.
"""
from __future__ import annotations

from scone_py.core.errors import did_you_mean
from scone_py.core.sides import LEFT, RIGHT, Location
from scone_py.scenario.blocks.controllers import _BASE, _SCRIPT_PROPS, at_location, make_script, read_base
from scone_py.scenario.registry import (
    BuildContext,
    Component,
    Prop,
    SubBlock,
    check_range,
    create,
    is_block_of,
    register,
)

INF = float("inf")
#: why the effort measure's recording options have no effect
RECORDED_EFFORT = ("every recording has each muscle's metabolic power (<muscle>.metabolic_power, docs/storage.md) "
                   "whatever this says")
_PENALTY = [
    Prop("min", "number", -INF, doc="lower bound of the allowed range", default_doc="-inf"),
    Prop("max", "number", INF, doc="upper bound of the allowed range", default_doc="+inf"),
    Prop("abs_penalty", "number", 0.0, aliases=("abs_range_penalty",), doc="penalty per unit outside the range"),
    Prop("squared_penalty", "number", 0.0, aliases=("squared_range_penalty",),
         doc="penalty per squared unit outside the range"),
    Prop("mode", "enum", "average", choices=("average", "highest", "lowest", "sum"),
         doc="how samples combine: time average, max, min, or time integral"),
]


class RangePenalty(SubBlock):
    """``{ min max abs_penalty squared_penalty mode }``: a penalty on leaving a range (null when both penalties
    are 0)."""

    type_name = "RangePenalty"
    props = _PENALTY

    def build(self, ctx: BuildContext) -> None:
        self.read_all(ctx)
        check_range(self)

    @property
    def is_null(self) -> bool:
        return self.values["abs_penalty"] == 0 and self.values["squared_penalty"] == 0


def penalty(name: str, doc: str, unit: str = "", **kw) -> Prop:
    return Prop(name, "block", None, unit, doc, block=RangePenalty, **kw)


_MEASURE = _BASE + [
    Prop("weight", "number", 1.0, doc="factor on the result"),
    Prop("threshold", "number", None, doc="results below this count as 0 (minimizing measures only)"),
    Prop("soft_threshold", "number", None, doc="subtract this and use threshold 0"),
    Prop("threshold_transition", "number", 0.0, doc="smooth transition width above the threshold"),
    Prop("result_offset", "number", 0.0, doc="added to the raw result"),
    Prop("minimize", "bool", True, doc="lower is better"),
    Prop("scale_weight_by_relative_duration", "bool", False, doc="weight x fraction of the duration simulated"),
]


class Measure(Component):
    category = "Measure"
    props = _MEASURE

    def build(self, ctx: BuildContext) -> None:
        read_base(self, ctx)
        self.side = ctx.location.side
        self.read_all(ctx)
        if self.values.get("threshold") is not None and self.values.get("soft_threshold") is not None:
            raise self.child_node("soft_threshold").error("soft_threshold cannot be combined with threshold")
        self.resolve_names(ctx)

    def resolve_names(self, ctx: BuildContext) -> None:
        pass

    def resolve(self, ctx: BuildContext, key: str, names: list[str], what: str, sided: bool = True) -> str | None:
        value = self.values.get(key)
        if not value or ctx.model is None:
            return value
        full = ctx.location.sided_name(value) if sided else value
        if full not in names and value in names:
            full = value
        if full not in names:
            raise self.child_node(key).error(f"{self.type_name} {key}: model {ctx.model.file.name} has no {what} "
                                             f"'{full}'", did_you_mean(full, names) or f"{what}s: {', '.join(names)}")
        return full


@register
class CompositeMeasure(Measure):
    """A weighted sum of child measures (created for both sides when dual_sided)."""

    type_name = "CompositeMeasure"
    runnable = True
    child_categories = ("Measure",)
    container_keys = ("Measures",)
    props = _MEASURE + [
        Prop("dual_sided", "bool", False, aliases=("symmetric",), doc="create each child for the left and "
             "right side"),
        Prop("use_first_non_zero_result", "bool", False, doc="result = first non-zero child result"),
        Prop("Measures", "any", None, doc="children may also be listed inside Measures { }"),
    ]

    def build(self, ctx: BuildContext) -> None:
        read_base(self, ctx)
        self.side = ctx.location.side
        dual = self.read(ctx, "dual_sided")
        nodes = [c for c in self.node.children if is_block_of(c, ("Measure",))]
        for cont in self.node.select("Measures"):
            cont.accessed = True
            nodes += [c for c in cont.children if is_block_of(c, ("Measure",))]
        for node in nodes:
            locs = (Location(LEFT, True), Location(RIGHT, True)) if dual else (ctx.location,)
            for loc in locs:
                with at_location(ctx, loc):
                    self.children.append(create(node, ctx, ("Measure",)))
        self.read_all(ctx)


@register
class GaitMeasure(Measure):
    """Walking without falling: 1 - the time-weighted share of steps within [min_velocity, max_velocity]."""

    type_name = "GaitMeasure"
    runnable = True
    props = _MEASURE + [
        Prop("min_velocity", "number", 0.0, "m/s", doc="lowest step velocity scored fully"),
        Prop("max_velocity", "number", 299792458.0, "m/s", doc="highest step velocity scored fully"),
        Prop("termination_height", "number", 0.5, "", doc="fall when COM height < this x initial height"),
        Prop("use_height_wrt_feet", "bool", False, doc="COM height relative to the feet", only=(False,),
             ignored="the fall test uses the centre of mass height above the ground"),
        Prop("continue_after_fall", "number", 0.0, "s", doc="simulate this long after a fall"),
        Prop("load_threshold", "number", 0.1, "BW", doc="leg load that starts a step"),
        Prop("min_step_duration", "number", 0.1, "s", doc="shortest step"),
        Prop("initiation_steps", "int", 2, doc="first steps not scored"),
        Prop("base_bodies", "string", "", doc="bodies for the gait distance (default: the feet)"),
        Prop("direction", "vec3", (1.0, 0.0, 0.0), doc="walking direction"),
        Prop("use_initial_heading", "bool", False, doc="direction from the initial heading", only=(False,),
             ignored="the walking direction is the x axis: scone-py does not turn it by a 3D model's initial "
             "heading yet"),
        Prop("min_norm_velocity", "number", 0.1, "m/s", doc="lower bound of the velocity normalisation"),
        Prop("always_apply_early_termination_penalty", "bool", False, doc="count remaining time as unscored"),
    ]

    def resolve_names(self, ctx: BuildContext) -> None:
        if self.values["min_velocity"] > self.values["max_velocity"]:
            raise self.child_node("min_velocity").error(
                f"min_velocity ({self.values['min_velocity']:g}) is greater than max_velocity "
                f"({self.values['max_velocity']:g})")


EFFORT_TYPES = ("Constant", "TotalForce", "Wang2012", "Uchida2016", "SquaredMuscleStress", "CubedMuscleStress",
                "MuscleActivation", "SquaredMuscleActivation", "CubedMuscleActivation", "MechnicalWork",
                "MotorTorque")
#: scone-py additions: the correct spelling of MechnicalWork, and energy models SCONE lacks (metabolics.md)
EFFORT_EXTENSIONS = ("MechanicalWork", "Umberger2003", "Umberger2010", "Bhargava2004")


class MuscleFibreBlock(SubBlock):
    """``<key> { muscle = pattern slow_twitch_ratio = 0..1 }`` inside MuscleProperties."""

    type_name = "MuscleProperties entry"
    props = [
        Prop("muscle", "pattern", required=True, doc="muscles (full names, wildcards)"),
        Prop("slow_twitch_ratio", "number", required=True, doc="fraction of slow-twitch fibres"),
    ]

    def build(self, ctx: BuildContext) -> None:
        self.read_all(ctx)
        r = self.values["slow_twitch_ratio"]
        if not 0 <= r <= 1:
            raise self.child_node("slow_twitch_ratio").error("slow_twitch_ratio must be between 0 and 1")


@register
class EffortMeasure(Measure):
    """Energy or effort of the muscles (SCONE's metabolic and activation models), per second or per metre."""

    type_name = "EffortMeasure"
    runnable = True
    props = _MEASURE + [
        Prop("measure_type", "enum", None, required=True, choices=EFFORT_TYPES + EFFORT_EXTENSIONS,
             doc="effort model (MechanicalWork, Umberger2003, Umberger2010, Bhargava2004: scone-py extensions)"),
        Prop("include", "pattern", "*", doc="muscles counted"),
        Prop("exclude", "pattern", "", doc="muscles not counted"),
        Prop("use_cost_of_transport", "bool", False, doc="divide by body mass x distance"),
        Prop("specific_tension", "number", 0.25e6, "Pa", doc="muscle specific tension (for muscle mass)"),
        Prop("muscle_density", "number", 1059.7, "kg/m^3", doc="muscle density (for muscle mass)"),
        Prop("default_muscle_slow_twitch_ratio", "number", 0.5, doc="slow-twitch fraction of unlisted muscles"),
        Prop("use_symmetric_fiber_ratios", "bool", True, doc="read but not used by SCONE",
             ignored="SCONE reads it but does not use it either"),
        Prop("min_distance", "number", 1.0, "m", doc="smallest distance for cost of transport"),
        Prop("use_average_per_muscle", "bool", False, doc="divide by the number of muscles"),
        Prop("use_muscle_volume_weighting", "bool", False, doc="volume-weighted mean for activation types"),
        Prop("omnidirectional", "bool", False, doc="3D distance for cost of transport"),
        Prop("store_individual_muscle_efforts", "bool", None, doc="record each muscle's effort",
             ignored=RECORDED_EFFORT),
        Prop("store_individual_muscle_effort_details", "bool", False, doc="record effort components",
             ignored=RECORDED_EFFORT),
        Prop("mechanical_work_order", "number", 1.0, aliases=("order",), doc="exponent of MechnicalWork and "
             "MotorTorque"),
        Prop("MuscleProperties", "any", None, doc="{ key { muscle = pattern slow_twitch_ratio = r } ... }"),
    ]

    def resolve_names(self, ctx: BuildContext) -> None:
        mp = self.values.get("MuscleProperties")
        self.fibre_types = []
        if mp is not None:
            for entry in mp.children:
                block = MuscleFibreBlock(entry)
                block.build(ctx)
                from scone_py.scenario.registry import check_keys

                check_keys(ctx, block)
                self.fibre_types.append(block)
        if self.values["measure_type"] in EFFORT_EXTENSIONS:
            ctx.warn(f"measure_type {self.values['measure_type']} is a scone-py extension; SCONE does not read it",
                     self.child_node("measure_type").loc, "extension")


@register
class DofMeasure(Measure):
    """Penalties on a coordinate's position, velocity, acceleration and limit torque (degrees for rotations)."""

    type_name = "DofMeasure"
    runnable = True
    props = _MEASURE + [
        Prop("dof", "string", required=True, doc="coordinate (side from the location)"),
        Prop("parent", "string", None, doc="coordinate added to dof"),
        Prop("in_degrees", "bool", None, default_doc="1 for rotational coordinates", doc="compare in degrees"),
        penalty("position", "range of the position", "deg or m"),
        penalty("velocity", "range of the velocity", "deg/s or m/s"),
        penalty("acceleration", "range of the acceleration", "deg/s^2 or m/s^2"),
        penalty("force", "range of the limit-force moment", "N m", aliases=("limit_torque",)),
        penalty("actuator_torque", "range of the actuator torque", "N m"),
        Prop("use_average_acceleration_per_frame", "bool", False, doc="acceleration from frame differences",
             only=(False,), ignored="the acceleration is the plant's at each control step"),
    ]

    def resolve_names(self, ctx: BuildContext) -> None:
        if ctx.model is not None:
            self.dof_name = self.resolve(ctx, "dof", ctx.model.dofs, "coordinate")
            if self.values.get("parent"):
                self.resolve(ctx, "parent", ctx.model.dofs, "coordinate")


@register
class StepMeasure(Measure):
    """Penalties on stride length, width, duration and velocity, one sample per gait cycle."""

    type_name = "StepMeasure"
    runnable = True
    props = _MEASURE + [
        penalty("stride_length", "range of the stride length", "m"),
        penalty("stride_width", "range of the stride width", "m"),
        penalty("stride_duration", "range of the stride duration", "s"),
        penalty("stride_velocity", "range of the stride velocity", "m/s"),
        Prop("load_threshold", "number", 0.01, "BW", doc="vertical GRF that marks contact"),
        Prop("min_stance_duration_threshold", "number", 0.2, "s", doc="shorter contacts merge into the previous"),
        Prop("initiation_cycles", "int", 1, doc="first cycles not scored (>= 1)"),
    ]

    def resolve_names(self, ctx: BuildContext) -> None:
        if all(self.values.get(k) is None for k in ("stride_length", "stride_duration", "stride_velocity")):
            raise self.node.error("StepMeasure needs stride_length, stride_duration or stride_velocity",
                                  at_key=True)
        if self.values["initiation_cycles"] < 1:
            raise self.child_node("initiation_cycles").error("initiation_cycles must be at least 1")


@register
class ReactionForceMeasure(Measure):
    """A range penalty on the total ground reaction force in body weights."""

    type_name = "ReactionForceMeasure"
    runnable = True
    props = _MEASURE + _PENALTY + [
        Prop("use_force_per_leg", "bool", False, doc="largest leg force instead of the sum"),
    ]

    def resolve_names(self, ctx: BuildContext) -> None:
        check_range(self)


@register
class BodyMeasure(Measure):
    """Penalties on the position, orientation, velocity or acceleration of a point on a body."""

    type_name = "BodyMeasure"
    runnable = True
    props = _MEASURE + [
        Prop("body", "string", required=True, doc="body (side from the location)"),
        Prop("offset", "vec3", (0.0, 0.0, 0.0), "m", doc="point in body coordinates"),
        Prop("target_position", "vec3", (0.0, 0.0, 0.0), "m", doc="subtracted from the position"),
        Prop("target_orientation", "vec3", None, "deg", doc="reference orientation (Euler angles x, y, z)"),
        Prop("direction", "vec3", (0.0, 0.0, 0.0), doc="project on this direction (0: use the magnitude)"),
        Prop("magnitude", "bool", None, default_doc="1 when direction is zero", doc="use |v|"),
        Prop("scale", "vec3", (1.0, 1.0, 1.0), doc="component scaling"),
        Prop("relative_to_model_com", "bool", False, doc="relative to the model COM"),
        Prop("use_local_direction", "bool", False, doc="direction in the body's frame"),
        penalty("position", "range of the position", "m"),
        penalty("orientation", "range of the orientation", "rad"),
        penalty("velocity", "range of the velocity", "m/s"),
        penalty("angular_velocity", "range of the angular velocity", "rad/s"),
        penalty("acceleration", "range of the acceleration", "m/s^2"),
        penalty("angular_acceleration", "range of the angular acceleration", "rad/s^2"),
    ]

    def resolve_names(self, ctx: BuildContext) -> None:
        self.body_name = None
        if ctx.model is not None:
            self.body_name = self.resolve(ctx, "body", ctx.model.bodies, "body")


@register
class MuscleMeasure(Measure):
    """Penalties on a muscle's input, activation, length, velocity or force."""

    type_name = "MuscleMeasure"
    runnable = True
    props = _MEASURE + [
        Prop("muscle", "string", required=True, doc="muscle (side from the location)"),
        penalty("input", "range of the excitation"),
        penalty("activation", "range of the activation"),
        penalty("length", "range of the normalised fibre length", "l_opt"),
        penalty("velocity", "range of the normalised fibre velocity", "l_opt/s"),
        penalty("force", "range of the normalised force", "Fmax"),
    ]

    def resolve_names(self, ctx: BuildContext) -> None:
        self.muscle_name = None
        if ctx.model is not None:
            self.muscle_name = self.resolve(ctx, "muscle", ctx.model.muscles, "muscle")


@register
class JointLoadMeasure(Measure):
    """A range penalty on a joint's reaction force in body weights."""

    type_name = "JointLoadMeasure"
    runnable = True
    props = _MEASURE + _PENALTY + [
        Prop("joint", "string", required=True, doc="joint (side from the location)"),
        Prop("method", "int", 1, doc="load computation method", only=(1,),
             ignored="the load is the joint reaction force's norm (SCONE's method 1)"),
    ]

    def resolve_names(self, ctx: BuildContext) -> None:
        check_range(self)
        self.joint_name = self.joint_body = None
        if ctx.model is not None:
            self.joint_name = self.resolve(ctx, "joint", ctx.model.joints, "joint")
            self.joint_body = ctx.model.joint_bodies.get(self.joint_name)


@register
class BalanceMeasure(Measure):
    """Standing: the fraction of the duration before the COM drops below termination_height."""

    type_name = "BalanceMeasure"
    runnable = True
    props = _MEASURE + [Prop("termination_height", "number", 0.5, doc="fraction of the initial COM height")]


@register
class JumpMeasure(Measure):
    """Jump height (jump_type 1) or distance (jump_type 2) of the model's centre of mass or a body point."""

    type_name = "JumpMeasure"
    runnable = True
    props = [p if p.name != "minimize" else Prop("minimize", "bool", False, doc="lower is better (SCONE: false "
             "for jumps)") for p in _MEASURE] + [
        Prop("body", "string", None, aliases=("target_body",), doc="body whose point counts (default: the COM)"),
        Prop("jump_type", "int", 1, doc="1 = high jump, 2 = long jump"),
        Prop("offset", "vec3", (0.0, 0.0, 0.0), "m", doc="point on the body"),
        Prop("jump_angle", "number", 0.0, "deg", doc="direction of the jump from the vertical, towards forward"),
        Prop("prepare_time", "number", 0.2, "s", doc="time before the jump"),
        Prop("recover_time", "number", 1.0, "s", doc="time after landing"),
        Prop("terminate_on_peak", "bool", True, doc="stop at the peak"),
        Prop("termination_height", "number", 0.5, doc="fall threshold (fraction of the initial COM height)"),
        Prop("negate_result", "bool", False, doc="negate the result"),
    ]

    def resolve_names(self, ctx: BuildContext) -> None:
        self.body_name = None
        if self.values["jump_type"] not in (1, 2):
            raise self.child_node("jump_type").error("jump_type must be 1 (high jump) or 2 (long jump)")
        if ctx.model is not None and self.values.get("body"):
            self.body_name = self.resolve(ctx, "body", ctx.model.bodies, "body")


@register
class HeightMeasure(Measure):
    """Peak height of a body (legacy jump measure)."""

    type_name = "HeightMeasure"
    runnable = True
    props = _MEASURE + [
        Prop("target_body", "string", "", doc="body (empty: the COM)"),
        Prop("use_average_height", "bool", False, doc="average instead of peak"),
        Prop("terminate_on_peak", "bool", True, doc="stop at the peak"),
        Prop("termination_height", "number", 0.5, doc="fall threshold"),
        Prop("max_admitted_counter_height", "number", 0.0, doc="allowed counter-movement"),
        Prop("require_downward_movement", "bool", False, doc="require a counter-movement"),
        Prop("downward_velocity_threshold", "number", -0.05, "m/s", doc="downward movement threshold"),
        Prop("upward_velocity_threshold", "number", 0.05, "m/s", doc="upward movement threshold"),
        Prop("ignore_time", "number", 0.05, "s", doc="initial time ignored"),
    ]

    def resolve_names(self, ctx: BuildContext) -> None:
        self.body_name = None
        if ctx.model is not None and self.values.get("target_body"):
            self.body_name = self.resolve(ctx, "target_body", ctx.model.bodies, "body")


@register
class GrfRateMeasure(Measure):
    """scone-py extension (seed 001's GRF-jerk term): the time integral of |dGRF/dt| over both legs and both
    sagittal directions (x, y), in body weights, divided by the distance travelled. Computed at every integration
    step as the total variation of the force, so it does not depend on a sampling rate."""

    type_name = "GrfRateMeasure"
    runnable = True
    extension = True
    props = _MEASURE + [
        Prop("min_distance", "number", 1.0, "m", doc="the distance divided by is at least this"),
    ]


@register
class MimicMeasure(Measure):
    """How well the simulation follows a motion file (SCONE's MimicMeasure): at every measure update, the mean over
    the matched state channels of the squared difference between the model's state and the file's value
    (interpolated at the same time); the result is its time average (or, with use_best_match, its lowest sample)
    plus peak_error_limit x the time not simulated. The states are the coordinates (``pelvis_tilt``), their
    velocities (``pelvis_tilt_u``) and per muscle ``.activation`` and ``.fiber_length`` [m], matched by name in
    the file (scone-py's own .sto channels)."""

    type_name = "MimicMeasure"
    runnable = True
    props = _MEASURE + [
        Prop("file", "path", required=True, doc="motion file (.sto) with the state channels to follow"),
        Prop("include_states", "pattern", "*", doc="states compared (patterns separated by ';', * wildcards)"),
        Prop("exclude_states", "pattern", "", doc="states left out"),
        Prop("use_best_match", "bool", False, doc="the lowest error sample instead of the average; also keep "
             "comparing after the file's last time (its last row)"),
        Prop("average_error_limit", "number", 1.0, doc="end the simulation when the average error exceeds this"),
        Prop("peak_error_limit", "number", 1.0, doc="end the simulation when one sample's error exceeds this; "
             "also the penalty per second not simulated"),
    ]

    def resource_files(self) -> list:
        return [self.file_path]

    def resolve_names(self, ctx: BuildContext) -> None:
        node = self.child_node("file")
        self.file_path = ctx.find_file(node.value, node)


@register
class HeadAccelerationMeasure(Measure):
    """scone-py extension (seed 001's head-acceleration term): the time integral of |acceleration| of a point on
    the upper body, in both sagittal directions (x, y), divided by the distance travelled. Computed at every
    integration step as the total variation of the point's velocity."""

    type_name = "HeadAccelerationMeasure"
    runnable = True
    extension = True
    props = _MEASURE + [
        Prop("body", "string", "torso", doc="body carrying the head point (H0918v3: torso, welded to the pelvis)"),
        Prop("offset", "vec3", (0.0, 0.0, 0.0), "m", doc="the head point in body coordinates"),
        Prop("min_distance", "number", 1.0, "m", doc="the distance divided by is at least this"),
    ]

    def resolve_names(self, ctx: BuildContext) -> None:
        self.body_name = None
        if ctx.model is not None:
            self.body_name = self.resolve(ctx, "body", ctx.model.bodies, "body", sided=False)


@register
class ScriptMeasure(Measure):
    """A measure written as a script (SCONE's ScriptMeasure; Lua or Python, docs/scripts.md): ``init(model, par,
    side)``, ``update(model, time)`` every control step (true stops the simulation), ``result(model)`` the raw
    result at the end, ``store_data(frame)`` recorded values. Every other key of the block (``target_body``) is a
    string in the script's ``scone`` table."""

    type_name = "ScriptMeasure"
    runnable = True
    open_keys = True
    props = _MEASURE + _SCRIPT_PROPS

    def resource_files(self) -> list:
        return [self.script.path, *self.script.external_files]

    def resolve_names(self, ctx: BuildContext) -> None:
        self.script = make_script(self, ctx, "result")
