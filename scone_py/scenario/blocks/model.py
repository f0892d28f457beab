"""Model blocks: ``ModelHyfydy``, ``ModelOpenSim3``, ``ModelOpenSim4`` and ``ModelMuJoCo``.

The properties and the order in which SCONE turns them into parameters follow ``scone/model/Model.cpp`` and
``sconeopensim3/ModelOpenSim3.cpp``: the base model parameters (``initial_load``, ...), then ``Properties``, then
``max_individual_muscle_activation`` per muscle, then ``muscle_activation`` blocks, then the initial-state offsets
(in model state order), then a controller and measure written inside the model block.
"""
from __future__ import annotations

from scone_py.core.errors import did_you_mean
from scone_py.core.sides import without_side
from scone_py.dsl.propnode import PropNode
from scone_py.scenario.init import matches, split_patterns
from scone_py.scenario.model_names import ModelNames, read_model_names
from scone_py.scenario.registry import (
    BuildContext,
    Component,
    P,
    Prop,
    SubBlock,
    create,
    is_block_of,
    register,
    to_number,
)

#: foot contact models (``contact_model``): scone-py's Hunt-Crossley kernel (scone_py.model.contact), or MuJoCo's
#: own soft contact between the contact spheres and the ground
CONTACT_MODELS = ("hunt_crossley", "mujoco")
#: why the integrator settings of SCONE's engines have no effect
FIXED_STEP = ("scone-py's plant integrates with a fixed step (the model's integration_step, a scone-py key), "
              "semi-implicit Euler in MuJoCo")
#: why Hyfydy's own configuration blocks have no effect
HYFYDY_BLOCK = "a Hyfydy engine setting; scone-py reads only composite_force's contact transition_velocity"
#: Hyfydy's integrator blocks (its manual's Integrator Configuration, and those SCONE's results folders carry)
HYFYDY_INTEGRATORS = ("error_control_integrator_psem", "error_control_integrator_sem", "adaptive_integrator_psem",
                      "adaptive_integrator_sem", "forward_euler_integrator", "symplectic_euler_integrator",
                      "midpoint_euler_integrator", "planar_symplectic_euler_integrator")
HYFYDY_INTEGRATOR = ("its integration settings (accuracy, step limits) are Hyfydy's; scone-py steps at its fixed "
                     "integration_step (the block's activation_rate and deactivation_rate are applied to Hyfydy's "
                     "activation dynamics)")
GROUPS = "MuscleGroup blocks are not used by scone-py's controllers"

#: State name patterns SCONE never offsets (``ModelOpenSim3.cpp``).
ALWAYS_EXCLUDED_STATES = ("*.activation", "*.fiber_length")


class MuscleActivationBlock(SubBlock):
    """``muscle_activation { include exclude min_activation max_activation symmetric }``: per-muscle limits."""

    type_name = "muscle_activation"
    props = [
        Prop("include", "pattern", "*", doc="muscles affected"),
        Prop("exclude", "pattern", "", doc="muscles not affected"),
        Prop("min_activation", "any", None, doc="parameter spec of the minimum activation"),
        Prop("max_activation", "any", None, doc="parameter spec of the maximum activation"),
        Prop("symmetric", "bool", True, doc="one parameter for both sides"),
    ]


class Model(Component):
    """Base of the model blocks: initial state, control step, activation limits and property overrides."""

    category = "Model"
    child_categories = ("Controller", "Measure", "Device")
    props = [
        Prop("model_file", "path", required=True, doc="model file (.hfd, .osim or MuJoCo .xml)"),
        Prop("state_init_file", "path", "", doc="initial state: .zml with values / velocities / activations, or .sto"),
        Prop("state_init_file_ignore_activations", "bool", False, doc="do not read activations from state_init_file"),
        P("initial_load", 0.2, "BW", "initial vertical ground load; the pelvis height is adjusted to reach it"),
        Prop("initial_load_dof", "string", "pelvis_ty", doc="coordinate moved to reach initial_load"),
        P("sensor_delay_scaling_factor", 1.0, "", "factor on every reflex and sensor delay"),
        P("initial_equilibration_activation", 0.05, "", "activation used to equilibrate muscles at the start"),
        P("min_muscle_activation", 0.01, "", "minimum muscle activation; when set, every muscle's (else each "
          "muscle's minimum_activation in the model file, 0.01 in scone-py's models)"),
        P("max_muscle_activation", 1.0, "", "maximum muscle activation"),
        Prop("max_individual_muscle_activation", "any", None,
             doc="parameter spec: one <muscle>.max_activation parameter per muscle (side-less)"),
        Prop("muscle_input_soft_limits", "list", (0.0, 1.0), doc="[lower upper (type)] relative soft input limits",
             ignored="excitations are clamped to the hard activation limits"),
        Prop("muscle_input_limit_type", "int", None, default_doc="2 when soft limits are set, else 0",
             doc="soft limit type (1 = C1, 2 = C2)", ignored="excitations are clamped to the hard activation limits"),
        Prop("dual_sided_muscle_groups", "bool", True, doc="MuscleGroup blocks apply to both sides", ignored=GROUPS),
        Prop("normalize_muscles_in_multiple_muscle_groups", "bool", False, doc="share muscles between groups",
             ignored=GROUPS),
        Prop("remove_actuators_in_muscle_groups", "bool", False, doc="group muscles leave the actuator list",
             ignored=GROUPS),
        Prop("replace_muscles_with_muscle_groups", "bool", False, doc="group muscles leave the muscle list",
             ignored=GROUPS),
        Prop("MuscleGroup", "any", None, repeat=True, doc="a named group of muscles { name muscles }",
             ignored=GROUPS),
        Prop("initialize_activations_from_controller", "bool", None, doc="start from the controller's output"),
        Prop("neural_delays", "any", None, "s", doc="{ name = two-way delay } [s]: what scripts read with "
             "model:find_one_way_neural_delay(name) (half the entry) and find_two_way_neural_delay (SCONE's; its "
             "spinal and neural-network controllers, which scone-py does not run, read it too); reflexes take their "
             "delays from their own delay keys"),
        Prop("planar", "bool", None, doc="planar model (automatic when not given)",
             ignored="scone-py's plant is planar or 3D as the model's coordinates are"),
        Prop("user_input_file", "path", "", doc="file with user inputs", ignored="user inputs are not supported"),
        Prop("scone_version", "string", None, doc="SCONE version, written by SCONE into results folders",
             ignored="SCONE writes it into results folders; scone-py records it but does not change defaults by it"),
        Prop("initial_state_offset", "any", None, doc="parameter spec added to each matching initial state"),
        Prop("initial_state_offset_symmetric", "bool", False, doc="left and right states share one offset"),
        Prop("initial_state_offset_include", "pattern", "*", doc="states that get an offset"),
        Prop("initial_state_offset_exclude", "pattern", "", doc="states that do not (activations and fibre "
             "lengths never do)"),
        Prop("state_init_optimization", "any", None, doc="legacy form { offset symmetric include_states "
             "exclude_states }"),
        Prop("use_fixed_control_step_size", "bool", True, doc="run controllers at a fixed step", only=(True,),
             ignored="controllers always run at the fixed fixed_control_step_size"),
        Prop("fixed_control_step_size", "number", 0.001, "s", doc="controller (and sensor history) step",
             exclusive_minimum=0.0),
        Prop("fixed_measure_step_size", "number", None, "s", default_doc="= fixed_control_step_size",
             doc="measure step", ignored="measures sample at every control step (fixed_control_step_size)"),
        Prop("max_integration_step_size", "number", None, "s", default_doc="= fixed_control_step_size",
             doc="largest integration step",
             ignored="the plant integrates with one fixed step, integration_step (a scone-py key), not with "
                     "an error-controlled step"),
        Prop("enable_external_forces", "bool", None, default_doc="0 (ModelOpenSim3 / ModelOpenSim4: 1 when a "
             "PerturbationController is there)",
             doc="allow external forces on bodies (a PerturbationController needs it on ModelHyfydy and ModelMuJoCo, "
                 "as SCONE's Hyfydy models do)"),
        Prop("leg_upper_body", "string", "femur", doc="upper body of each leg (side added)"),
        Prop("leg_lower_body", "string", "", doc="foot body of each leg ('' = two levels below the upper body)",
             only=("",), ignored="each leg's foot is the body two levels below leg_upper_body"),
        Prop("leg_contact_force", "string", "foot", doc="contact force of each leg (side added)"),
        Prop("Properties", "any", None, doc="{ object { key = spec  key.factor = spec  vec.offset { x y z } } }"),
        Prop("MuscleModifier", "any", None, repeat=True,
             doc="{ include = \"vasti*;soleus*\" exclude = ... <muscle property> { factor = x } or { value = x } }: "
                 "muscle properties of the matching muscles, applied before Properties (fixed values)"),
        Prop("ModelModifier", "any", None,
             doc="{ mass = total mass [kg] }: every segment's mass and inertia scaled to it"),
        Prop("BodyModifier", "any", None, repeat=True, doc="{ include = bodies scale = [x y z] }: segment scaling",
             ignored="segment scaling (geometry, attachments, inertia) is not applied by scone-py yet"),
        Prop("muscle_activation", "block", block=MuscleActivationBlock, repeat=True,
             doc="per-muscle activation limits; may repeat"),
        Prop("muscle_curves", "enum", None, choices=("m2012fast", "millard2012"), extension=True,
             default_doc="the model's (OpenSim models: millard2012, Hyfydy models: m2012fast)",
             doc="muscle curve family of scone-py's plant"),
        Prop("activation_dynamics", "enum", None, choices=("opensim", "opensim3", "hyfydy"), extension=True,
             default_doc="Hyfydy's for ModelHyfydy (OpenSim's with use_opensim_activation_dynamics = 1), OpenSim's "
                         "for the others",
             doc="the muscles' activation dynamics: OpenSim 4's first-order model (deactivation tau_deact / (0.5 + "
                 "1.5 a)), OpenSim 3.3's (the Millard muscle's MuscleFirstOrderActivationDynamicModel: activation "
                 "scaled by the minimum activation, deactivation tau_deact (0.5 + 1.5 a)), or Hyfydy's "
                 "(docs/models.md, 'Activation dynamics')"),
        Prop("contact_model", "enum", "hunt_crossley", choices=CONTACT_MODELS, extension=True,
             doc="foot contact: Simbody's Hunt-Crossley law computed by scone-py, or MuJoCo's own soft contact "
                 "between the contact spheres and the ground (the force's dynamic friction; MuJoCo's solref / "
                 "solimp as the model file sets them)"),
        Prop("contact_damping", "enum", "semi_implicit", choices=("explicit", "semi_implicit"), extension=True,
             doc="integration of the Hunt-Crossley dissipation: semi-implicit (the backward-Euler force of the "
                 "damper on the sphere's body; more accurate, and allows a 1 ms integration_step) or explicit "
                 "(scone-py before 2026-12-15; docs/models.md)"),
        Prop("friction_integration", "enum", None, choices=("explicit", "semi_implicit", "implicit", "exponential"),
             extension=True,
             default_doc="exponential for ModelOpenSim3 / ModelOpenSim4 / ModelHyfydy, else semi_implicit",
             doc="integration of the Hunt-Crossley friction law: semi_implicit (per sphere the backward-Euler "
                 "force of the law's damper on the sphere's body), implicit (backward Euler per body, the body's "
                 "other accelerations predicted from the last step: the steady slip of the explicit law at any "
                 "step), exponential (the same with the damper's exact decay) or explicit (Simbody's law as it "
                 "is: chatters above a 0.25 ms step); docs/fidelity.md"),
        Prop("friction_normal_force", "enum", "hunt_crossley", choices=("hunt_crossley", "clamped"), extension=True,
             doc="the normal force of the explicit and semi-implicit friction: hunt_crossley (Simbody's "
                 "HuntCrossleyForce, OpenSim's: mu times the Hunt-Crossley force, which is negative while a sphere "
                 "leaves the ground faster than 1 / (1.5 dissipation), a friction that pushes the slip on) or "
                 "clamped (mu times the normal force applied, never negative, as the implicit and exponential "
                 "schemes read it); docs/models.md"),
        Prop("integration_step", "number", None, "s", extension=True, exclusive_minimum=0.0,
             default_doc="0.25 ms for ModelOpenSim3 / ModelOpenSim4 / ModelHyfydy, else the model file's "
                         "timestep (0.5 ms in scone-py's models)",
             doc="fixed integration step of scone-py's plant; fixed_control_step_size must be a multiple of it "
                 "(docs/models.md: 0.5 ms for the Hunt-Crossley contact, up to 2.5 ms with contact_model = mujoco)",
             fixed_reason="every simulation of a batch steps with one integration step"),
        Prop("mass_scale", "number", 1.0, extension=True, exclusive_minimum=0.0,
             doc="factor on the mass and inertia of every segment (body-mass scaling; a fixed value)",
             fixed_reason="every simulation of a batch shares one MuJoCo model, so segment masses are fixed values"),
        Prop("muscle_force_multiplier", "number", 1.0, exclusive_minimum=0.0,
             doc="factor on every muscle's max_isometric_force, applied when the model is loaded (before "
                 "Properties: a Properties value replaces it, a .factor multiplies it)"),
        Prop("signature_postfix", "string", "", doc="text after the model's name in the results folder's "
             "signature (older SCONE scenarios put it here)"),
        Prop("move_static_bodies", "bool", False, doc="SCONE: move bodies without degrees of freedom with the model",
             only=(False,), ignored="scone-py's planar models have no free static bodies to move"),
        Prop("blueprint", "any", None, doc="SCONE: a model blueprint", ignored="model blueprints are not supported"),
    ]
    #: props that only the backend reads (declared by subclasses), read after the base ones
    backend_props: list[Prop] = []

    def build(self, ctx: BuildContext) -> None:
        v = self.values
        file_node = self.child_node("model_file")
        if file_node is None:
            raise self.node.error(f"{self.type_name} needs 'model_file'", "add model_file = path/to/model",
                                  at_key=True)
        file_node.accessed = True
        path = ctx.find_file(file_node.value, file_node)
        self.check_model_file(path, file_node)
        self.model_path = path
        self.state_offsets: list[tuple[str, float]] = []  # (state name, offset) in model state order
        self.property_values: list[tuple[str, str, float, PropNode]] = []  # (object, key, value, node)
        names = read_model_names(path)
        self.names: ModelNames = names
        ctx.model = names
        v["model_file"] = str(path)
        skip = {"Properties", "max_individual_muscle_activation", "muscle_activation", "initial_state_offset",
                "state_init_optimization", "MuscleModifier", "ModelModifier", "BodyModifier"}
        for p in self.props:
            if p.name not in skip and p.name not in v:
                self.read(ctx, p.name)
        ctx.legs = names.legs(self.values["leg_upper_body"])
        ctx.neural_delays = self.neural_delay_table()
        ctx.control_step = float(self.values["fixed_control_step_size"])
        self.check_state_init_file(ctx)
        self.build_modifiers(ctx, names)
        self.build_properties(ctx, names)
        self.build_muscle_limits(ctx, names)
        self.build_initial_state_offsets(ctx, names)
        self.build_devices(ctx)
        for cat in ("Controller", "Measure"):
            nodes = [c for c in self.node.children if is_block_of(c, (cat,))]
            if nodes:
                from scone_py.scenario.blocks.optimizers import create_block

                self.children.append(create_block(nodes[0], ctx, cat))

    def check_model_file(self, path, node) -> None:
        pass

    def neural_delay_table(self) -> dict[str, float]:
        """The neural_delays block as name -> two-way delay [s] (a located error for a value that is not a
        number)."""
        node = self.node.get("neural_delays")
        out: dict[str, float] = {}
        for c in node.children if node is not None else []:
            try:
                out[c.key] = float(c.value)
            except (TypeError, ValueError):
                raise c.error(f"neural_delays {c.key}: {c.value!r} is not a delay in seconds",
                              "write name = seconds, e.g. soleus = 0.040") from None
        return out

    def build_devices(self, ctx: BuildContext) -> None:
        """Device blocks (orthoses, added parts), in file order; their parameters follow the model's own."""
        for node in self.node.children:
            if is_block_of(node, ("Device",)):
                self.children.append(create(node, ctx, ("Device",)))
        if not self.values["mass_scale"] > 0:
            raise self.child_node("mass_scale").error("mass_scale must be positive")

    # -- initial state --------------------------------------------------------------------------------------------
    def check_state_init_file(self, ctx: BuildContext) -> None:
        name = self.values.get("state_init_file")
        if not name:
            return
        node = self.child_node("state_init_file")
        path = ctx.find_file(name, node)
        self.values["state_init_file"] = str(path)
        if path.suffix.lower() != ".zml":
            return
        from scone_py.dsl.parser import load_file

        state = load_file(path)
        known = set(self.names.dofs) | set(self.names.muscles)
        for section in ("values", "velocities", "activations"):
            block = state.get(section)
            if block is None:
                continue
            for c in block.children:
                if c.key not in known:
                    ctx.warn(f"initial state '{section}.{c.key}' is not in model {self.names.file.name}; "
                             "skipped, as SCONE does", c.key_loc, "state-unknown")

    def build_initial_state_offsets(self, ctx: BuildContext, names: ModelNames) -> None:
        sio = self.node.get("state_init_optimization")
        if sio is not None:
            sio.mark_accessed(True)
            spec = sio.get("offset")
            symmetric = (sio.get("symmetric") is not None and sio.get("symmetric").value in ("1", "true", "yes"))
            include = sio.get("include_states").value if sio.get("include_states") is not None else "*"
            exclude = sio.get("exclude_states").value if sio.get("exclude_states") is not None else ""
        else:
            spec = self.child_node("initial_state_offset")
            symmetric = self.values["initial_state_offset_symmetric"]
            include = self.values["initial_state_offset_include"]
            exclude = self.values["initial_state_offset_exclude"]
        if spec is None:
            return
        spec.accessed = True
        inc = split_patterns(include)
        exc = split_patterns(exclude) + list(ALWAYS_EXCLUDED_STATES)
        if self.type_name == "ModelOpenSim4":  # SCONE names OpenSim 4 states by their paths
            states = names.opensim4_state_names()
            exc += ["*/activation", "*/fiber_length"]
        else:
            states = [(s, s) for s in names.state_names()]
        for written, state in states:
            if matches(written, inc) and not matches(written, exc):
                par_name = without_side(written) if symmetric else written
                self.state_offsets.append((state, ctx.params.get(par_name + ".offset", spec)))
                if written != state:  # a .par written with the coordinate names fits too
                    short = without_side(state) if symmetric else state
                    ctx.params.par_aliases[short + ".offset"] = ctx.params.full_name(par_name + ".offset")

    # -- properties -----------------------------------------------------------------------------------------------
    def build_modifiers(self, ctx: BuildContext, names: ModelNames) -> None:
        """SCONE's ModelHyfydy modifiers: MuscleModifier blocks become muscle properties of every matching muscle
        (applied before Properties, in file order), ModelModifier's ``mass`` the total mass the segments are scaled
        to (``target_mass``). Their values are fixed numbers."""
        self.modifier_values: list[tuple[str, str, float, PropNode]] = []
        self.target_mass: float | None = None
        for mod in self.node.select("MuscleModifier"):
            mod.mark_accessed(True)
            inc = split_patterns(mod.get("include").value if mod.get("include") is not None else "*")
            exc = split_patterns(mod.get("exclude").value if mod.get("exclude") is not None else "")
            muscles = [m for m in names.muscles if matches(m, inc) and not (exc and matches(m, exc))]
            if not muscles:
                raise mod.error("MuscleModifier: no muscle of the model matches include / exclude", at_key=True)
            for prop in mod.children:
                if prop.key in ("include", "exclude"):
                    continue
                base, _, qualifier = prop.key.rpartition(".")
                if not base:
                    base, qualifier = prop.key, ""
                if prop.children:  # max_isometric_force { factor = 0.9 } / { value = 1000 }
                    entries = [(base if c.key == "value" else f"{base}.{c.key}", c) for c in prop.children]
                else:
                    entries = [(prop.key, prop)]
                for key, node in entries:
                    if key.rpartition(".")[2] not in (base, "factor") or qualifier not in ("", "factor"):
                        raise node.error(f"MuscleModifier: '{node.key}' is not a value or a factor",
                                         "write { factor = x } or { value = x }", at_key=True)
                    value = to_number(node, fixed_reason="scone-py reads MuscleModifier values as fixed numbers")
                    self.modifier_values += [(m, key, value, node) for m in muscles]
        for bm in self.node.select("BodyModifier"):  # each one named, not only the first
            bm.mark_accessed(True)
            ctx.warn(f"'BodyModifier' has no effect in scone-py: {self.prop_map()['BodyModifier'].ignored}",
                     bm.key_loc, "ignored-key")
        mm = self.node.get("ModelModifier")
        if mm is not None:
            mm.mark_accessed(True)
            for c in mm.children:
                if c.key != "mass":
                    raise c.error(f"ModelModifier: '{c.key}' is not applied by scone-py (it applies mass)",
                                  at_key=True)
                self.target_mass = to_number(c, fixed_reason="the total mass is a fixed value")
                if not self.target_mass > 0:
                    raise c.error("ModelModifier mass must be positive")

    def build_properties(self, ctx: BuildContext, names: ModelNames) -> None:
        props = self.node.get("Properties")
        if props is None:
            return
        props.accessed = True
        objects = names.objects()
        for obj in props.children:
            obj.accessed = True
            if obj.key not in objects:
                raise obj.error(f"Properties: model {names.file.name} has no object named '{obj.key}'",
                                did_you_mean(obj.key, objects) or "name a muscle, body, joint, coordinate or "
                                "contact geometry of the model", at_key=True)
            with ctx.params.scoped_prefix(obj.key + "."):
                self._object_properties(ctx, obj)

    def _object_properties(self, ctx: BuildContext, obj: PropNode, owner: PropNode | None = None) -> None:
        for prop in obj.children:
            prop.accessed = True
            base, _, qualifier = prop.key.rpartition(".")
            if not base:
                base, qualifier = prop.key, ""
            if prop.children and not _is_vec3_block(prop):
                self._object_properties(ctx, prop, owner or obj)  # a nested object property (same prefix, as SCONE)
                continue
            if prop.children:  # a vector: one parameter per component
                if qualifier not in ("", "offset"):
                    raise prop.error(f"unsupported qualifier '.{qualifier}' for vector property '{base}'",
                                     "use key.offset { x y z } or key { x y z }", at_key=True)
                for comp_node, axis in _vec3_components(prop):
                    value = ctx.params.get(f"{prop.key}.{axis}", comp_node)
                    self.property_values.append(((owner or obj).key, f"{prop.key}.{axis}", value, comp_node))
                continue
            if qualifier not in ("", "factor"):
                raise prop.error(f"unsupported qualifier '.{qualifier}' in '{prop.key}'",
                                 "use key = value or key.factor = value (key.offset for vectors)", at_key=True)
            if not prop.value:
                raise prop.error(f"'{prop.key}' must have a value", at_key=True)
            self.property_values.append(((owner or obj).key, prop.key, ctx.params.get(prop.key, prop), prop))

    # -- activation limits ----------------------------------------------------------------------------------------
    def build_muscle_limits(self, ctx: BuildContext, names: ModelNames) -> None:
        mima = self.node.get("max_individual_muscle_activation")
        if mima is not None:
            mima.accessed = True
            for m in names.muscles:
                ctx.params.get(without_side(m) + ".max_activation", mima)
        blocks = self.read(ctx, "muscle_activation") or []
        for block in blocks:
            inc = split_patterns(block.values["include"])
            exc = split_patterns(block.values["exclude"])
            for m in names.muscles:
                if matches(m, inc) and not (exc and matches(m, exc)):
                    par_name = without_side(m) if block.values["symmetric"] else m
                    for key in ("min_activation", "max_activation"):
                        spec = block.node.get(key)
                        if spec is not None:
                            ctx.params.get(f"{par_name}.{key}", spec)


def _is_vec3_block(node: PropNode) -> bool:
    return node.is_array and len(node.children) == 3 or all(c.key in ("x", "y", "z") for c in node.children)


def _vec3_components(node: PropNode):
    if node.is_array:
        return list(zip(node.children, "xyz"))
    out = []
    for axis in "xyz":
        c = node.get(axis)
        if c is None:
            raise node.error(f"vector '{node.key}' needs x, y and z (all three, as SCONE requires)", at_key=True)
        out.append((c, axis))
    return out


def _backend(extra: list[Prop]) -> list[Prop]:
    return Model.props + extra


@register
class ModelHyfydy(Model):
    """A Hyfydy model (.hfd) as SCONE runs it, here on scone-py's MuJoCo plant."""

    type_name = "ModelHyfydy"
    #: SCONE's Hyfydy model with its engine's precise settings: the same model on scone-py's plant
    aliases = ("ModelHyfydyPrecise",)
    runnable = True
    props = _backend([
        Prop("use_opensim_activation_dynamics", "bool", False, doc="OpenSim's activation dynamics instead of "
             "Hyfydy's"),
        Prop("zero_velocity_equilibration", "bool", False, doc="equilibrate muscles assuming zero fibre velocity",
             only=(False,), ignored="the plant's muscle equilibration is the same with either value"),
        Prop("use_omnidirectional_root_dofs", "bool", False, doc="a 3D model's root rotations with the heading "
             "first (about y, then z and x; docs/models.md, 3D Hyfydy models)"),
        Prop("joint_compliance", "bool", False, doc="scone-py: hold each joint together with Hyfydy's joint "
             "constraint force (the model's joint_stiffness [N/m] and joint_damping) as translational springs, "
             "instead of rigid joints (docs/fidelity.md, 'Compliant joints')"),
        Prop("composite_force", "any", None, doc="Hyfydy force configuration block (scone-py reads "
             "contact_force_hunt_crossley_sb.transition_velocity from it)"),
        *[Prop(name, "any", None, doc="Hyfydy integrator configuration block (scone-py applies its "
               "activation_rate and deactivation_rate to Hyfydy's activation dynamics)", ignored=HYFYDY_INTEGRATOR)
          for name in HYFYDY_INTEGRATORS],
        Prop("planar_joint_force_pnld", "any", None, doc="Hyfydy joint force configuration block",
             ignored=HYFYDY_BLOCK),
        Prop("contact_force_hunt_crossley_sb", "any", None, doc="Hyfydy contact force configuration block",
             ignored=HYFYDY_BLOCK),
        Prop("muscle_force_m2012fast", "any", None, doc="Hyfydy muscle force configuration block",
             ignored=HYFYDY_BLOCK),
        Prop("integration_accuracy", "number", None, doc="integrator accuracy", ignored=FIXED_STEP),
        Prop("hyfydy_version", "string", None, doc="Hyfydy version, written by SCONE into results folders",
             ignored="SCONE writes it into results folders; scone-py does not use Hyfydy"),
    ])

    def check_model_file(self, path, node) -> None:
        if path.suffix.lower() != ".hfd":
            raise node.error(f"ModelHyfydy needs a .hfd model file, not '{path.name}'",
                             "use ModelOpenSim3 / ModelOpenSim4 for .osim and ModelMuJoCo for .xml models")


_OPENSIM = [
    Prop("integration_method", "enum", "SemiExplicitEuler2",
         choices=("SemiExplicitEuler2", "SemiExplicitEuler", "RungeKutta2", "RungeKutta3", "RungeKuttaMerson"),
         doc="Simbody integrator", ignored=FIXED_STEP),
    Prop("integration_accuracy", "number", 0.001, doc="integrator accuracy", ignored=FIXED_STEP),
    Prop("safe_mode", "bool", True, doc="extra checks in OpenSim", ignored="an OpenSim option; OpenSim does not run"),
    Prop("probe_class", "string", "", doc="OpenSim probe to add (SCONE marks Umberger2010 as not working)",
         ignored="OpenSim probes do not run; an EffortMeasure gives the metabolic energy"),
]


class _OpenSimModel(Model):
    runnable = True

    def check_model_file(self, path, node) -> None:
        if path.suffix.lower() != ".osim":
            raise node.error(f"{self.type_name} needs an .osim model file, not '{path.name}'",
                             "use ModelHyfydy for .hfd and ModelMuJoCo for .xml models")


@register
class ModelOpenSim3(_OpenSimModel):
    """An OpenSim 3 model (.osim) as SCONE runs it, here on scone-py's MuJoCo plant."""

    type_name = "ModelOpenSim3"
    aliases = ("OpenSimModel", "OpenSim3Model", "Simbody")
    props = _backend(_OPENSIM)


@register
class ModelOpenSim4(_OpenSimModel):
    """An OpenSim 4 model (.osim) as SCONE runs it, here on scone-py's MuJoCo plant."""

    type_name = "ModelOpenSim4"
    props = _backend(_OPENSIM)


@register
class ModelMuJoCo(Model):
    """A scone-py MJCF model (MuJoCo .xml with scone-py's muscle data)."""

    type_name = "ModelMuJoCo"
    runnable = True
    extension = True
    props = _backend([])

    def check_model_file(self, path, node) -> None:
        if path.suffix.lower() not in (".xml", ".mjcf"):
            raise node.error(f"ModelMuJoCo needs a MuJoCo .xml model file, not '{path.name}'")
