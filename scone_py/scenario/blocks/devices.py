"""Device blocks: orthoses and the parts they add, written inside a model block (scone-py extensions).

Each block acts on one side or both (``side = left | right | both``); numeric properties marked as parameters take
the usual parameter syntax (``stiffness = 4~0.5<0,10>``) and are named ``<name>.<key>`` (``<name>_r.<key>`` and
``<name>_l.<key>`` with ``symmetric = 0``). Torque devices record ``<name>_<side>.moment`` [N m], ``.power`` [W]
and ``.work`` [J] (and ``.force`` [N] for the point-to-point form) in the ``.sto``; ``docs/devices.md`` has the laws,
units, presets and the evidence behind them.
"""
from __future__ import annotations

from scone_py.core.errors import did_you_mean
from scone_py.scenario.blocks import device_presets as presets
from scone_py.scenario.registry import BuildContext, Component, P, Prop, register

SIDES = {"left": ("l",), "right": ("r",), "both": ("l", "r")}
SHARED_MODEL = "every simulation of a batch shares one MuJoCo model, so segment masses are fixed values"
SIDE_PROP = Prop("side", "enum", "both", choices=tuple(SIDES), doc="the side(s) the device is worn on")


class Device(Component):
    """Base of the device blocks."""

    category = "Device"
    extension = True
    runnable = True
    default_name = "afo"
    #: props read per side as parameters (the others once)
    common_props = [
        Prop("name", "string", None, default_doc="the type's default name (afo, rom_limit, ...)",
             doc="device name: channel and parameter prefix"),
        SIDE_PROP,
        Prop("symmetric", "bool", True, doc="one parameter for both sides (else <name>_r. / <name>_l.)"),
    ]

    def build(self, ctx: BuildContext) -> None:
        for p in self.common_props:
            self.read(ctx, p.name)
        if not self.values["name"]:
            self.values["name"] = self.default_name
        self.sides = SIDES[self.values["side"]]
        self.check_model(ctx)
        self.side_values: dict[str, dict] = {}
        shared = self.values["symmetric"] or len(self.sides) == 1
        for side in self.sides:
            if shared and self.side_values:
                self.side_values[side] = dict(next(iter(self.side_values.values())))
                continue
            prefix = self.values["name"] + ("" if shared else f"_{side}") + "."
            with ctx.params.scoped_prefix(prefix):
                self.side_values[side] = self.read_side(ctx)
        self.validate(ctx)

    def read_side(self, ctx: BuildContext) -> dict:
        """The device's own props, read under the parameter prefix; returns name -> value."""
        out = {}
        common = {p.name for p in self.common_props} | {"dof"}
        for p in self.props:
            if p.name not in common:
                out[p.name] = self.read(ctx, p.name)
        return out

    def check_model(self, ctx: BuildContext) -> None:
        pass

    def validate(self, ctx: BuildContext) -> None:
        pass

    def require_model_name(self, ctx, key: str, kind: str, names: list[str], with_sides: bool = True) -> None:
        value = self.values.get(key)
        node = self.child_node(key)
        for side in (self.sides if with_sides else (None,)):
            full = f"{value}_{side}" if side else value
            if full not in names:
                bare = sorted({n[:-2] if n[-2:] in ("_l", "_r") else n for n in names})
                where = node if node is not None else self.node
                raise where.error(f"{self.type_name}: model {ctx.model.file.name} has no {kind} '{full}'",
                                  did_you_mean(value, bare) or f"name a {kind} without its side suffix ("
                                  + ", ".join(bare[:8]) + ")", at_key=node is None)

    def number(self, side: str, key: str) -> float:
        return float(self.side_values[side][key])


class JointDevice(Device):
    """A device acting on one coordinate of each side."""

    def check_model(self, ctx: BuildContext) -> None:
        self.read(ctx, "dof")
        self.require_model_name(ctx, "dof", "coordinate", ctx.model.dofs)


DOF_PROP = Prop("dof", "string", "ankle_angle", doc="the coordinate, without its side suffix")


@register
class LinearAfo(JointDevice):
    """Torsional AFO with a neutral range: OpenSim's CoordinateLimitForce on the ankle (seeds 001, 003, 004).

    No moment between ``lower_limit`` and ``upper_limit``; outside, ``stiffness`` (or the per-limit stiffnesses),
    ramped in over ``transition`` with Simbody's smooth step, plus ``damping`` outside the range."""

    type_name = "LinearAfo"
    props = Device.common_props + [
        DOF_PROP,
        P("stiffness", 0.0, "N m/deg", doc="stiffness outside the neutral range"),
        P("upper_stiffness", None, "N m/deg", default_doc="= stiffness", doc="stiffness above upper_limit"),
        P("lower_stiffness", None, "N m/deg", default_doc="= stiffness", doc="stiffness below lower_limit"),
        P("upper_limit", 0.0, "deg", doc="upper end of the neutral range (dorsiflexion for the ankle)"),
        P("lower_limit", 0.0, "deg", doc="lower end of the neutral range (plantarflexion for the ankle)"),
        P("damping", 0.001, "N m/(deg/s)", doc="damping outside the neutral range"),
        P("transition", 0.01, "deg", doc="width over which the stiffness ramps in"),
    ]

    def validate(self, ctx: BuildContext) -> None:
        for _side, v in self.side_values.items():
            for key in ("upper_stiffness", "lower_stiffness"):
                if v[key] is None:
                    v[key] = v["stiffness"]
            if not v["transition"] > 0:
                raise self._at("transition").error(f"{self.type_name}: transition must be positive, not "
                                                   f"{v['transition']:g} deg", "a width of 0.01 deg is OpenSim's "
                                                   "usual value")
            if v["lower_limit"] > v["upper_limit"]:
                raise self._at("lower_limit").error(
                    f"{self.type_name}: lower_limit ({v['lower_limit']:g} deg) is above upper_limit "
                    f"({v['upper_limit']:g} deg)", "swap them: the neutral range is [lower_limit, upper_limit]")
            if v["damping"] < 0:
                raise self._at("damping").error(f"{self.type_name}: damping must not be negative")

    def _at(self, key):
        return self.child_node(key) or self.node

    def law_params(self, side: str) -> list[float]:
        v = self.side_values[side]
        return [v["upper_limit"], v["upper_stiffness"], v["lower_limit"], v["lower_stiffness"], v["damping"],
                v["transition"]]


@register
class RangeOfMotionLimit(LinearAfo):
    """A mechanical range of motion (an AFO's hinge stops, seed 002: 60 deg plantarflexion, 20 deg dorsiflexion):
    a CoordinateLimitForce with its limits at ``min`` and ``max``."""

    type_name = "RangeOfMotionLimit"
    default_name = "rom_limit"
    props = Device.common_props + [
        DOF_PROP,
        P("min", None, "deg", required=True, doc="lowest angle (-60 for 60 deg plantarflexion)"),
        P("max", None, "deg", required=True, doc="highest angle (20 for 20 deg dorsiflexion)"),
        P("stiffness", 10.0, "N m/deg", doc="stiffness beyond the range"),
        P("damping", 0.1, "N m/(deg/s)", doc="damping beyond the range"),
        P("transition", 0.5, "deg", doc="width over which the stiffness ramps in"),
    ]

    def validate(self, ctx: BuildContext) -> None:
        for v in self.side_values.values():
            v.update(upper_limit=v["max"], lower_limit=v["min"], upper_stiffness=v["stiffness"],
                     lower_stiffness=v["stiffness"])
        super().validate(ctx)

    def _at(self, key):
        return self.child_node({"lower_limit": "min", "upper_limit": "max"}.get(key, key)) or self.node


@register
class ViscoelasticAfo(JointDevice):
    """Polypropylene spring-leaf AFO of seed 000 (eq. 1, Table 1): stiffness and damping that depend on the ankle
    velocity, separate coefficients for plantarflexing and dorsiflexing motion, blended in between."""

    type_name = "ViscoelasticAfo"
    props = Device.common_props + [
        DOF_PROP,
        Prop("size", "enum", "M", choices=tuple(presets.VISCOELASTIC),
             doc="Table 1 coefficients (S, M or L), or none: no moment (a control condition)"),
        *[P(k, None, u, default_doc="from size", doc=d) for k, u, d in presets.VISCOELASTIC_KEYS],
        P("blend_velocity", 5.0, "deg/s", doc="half-width of the velocity band where the two sides are blended"),
        P("neutral_angle", 0.0, "deg", doc="ankle angle at which the orthosis is undeformed"),
    ]

    def validate(self, ctx: BuildContext) -> None:
        table = presets.VISCOELASTIC[self.values.get("size") or self.read(ctx, "size")]
        for v in self.side_values.values():
            for (key, _, _), default in zip(presets.VISCOELASTIC_KEYS, table):
                if v[key] is None:
                    v[key] = default
            if not v["blend_velocity"] > 0:
                raise (self.child_node("blend_velocity") or self.node).error(
                    "ViscoelasticAfo: blend_velocity must be positive (Table 1 holds beyond 5 deg/s)")

    def read_side(self, ctx: BuildContext) -> dict:
        self.read(ctx, "size")
        out = super().read_side(ctx)
        out.pop("size", None)
        return out

    def law_params(self, side: str) -> list[float]:
        v = self.side_values[side]
        return [v[k] for k, _, _ in presets.VISCOELASTIC_KEYS] + [v["blend_velocity"], v["neutral_angle"]]


@register
class ExponentialAfo(JointDevice):
    """Negative-stiffness AFO of seed 002 as an ankle moment ``T = c1 exp(c2 (theta - c3))`` (eq. 2.2; presets
    AFO1-AFO6 of Appendix C Table 2 and the three compensation fits of Table 3)."""

    type_name = "ExponentialAfo"
    props = Device.common_props + [
        DOF_PROP,
        Prop("preset", "enum", None, choices=tuple(presets.EXPONENTIAL), doc="coefficients from the thesis"),
        P("c1", None, "N m", default_doc="from preset", doc="moment at theta = c3 (positive: dorsiflexing)"),
        P("c2", None, "1/deg", default_doc="from preset", doc="exponential rate"),
        P("c3", None, "deg", default_doc="from preset (0 without)", doc="angle offset"),
    ]

    def read_side(self, ctx: BuildContext) -> dict:
        self.read(ctx, "preset")
        out = super().read_side(ctx)
        out.pop("preset", None)
        return out

    def validate(self, ctx: BuildContext) -> None:
        preset = self.values.get("preset")
        table = presets.EXPONENTIAL.get(preset) if preset else None
        for v in self.side_values.values():
            for k, key in enumerate(("c1", "c2", "c3")):
                if v[key] is None:
                    if table is None and key != "c3":
                        raise self.node.error(f"ExponentialAfo needs '{key}' or a preset", "add preset = AFO1 (or "
                                              "AFO2-AFO6, GAS_L0_10/30/50), or c1, c2 and c3", at_key=True)
                    v[key] = table[k] if table is not None else 0.0

    def law_params(self, side: str) -> list[float]:
        v = self.side_values[side]
        return [v["c1"], v["c2"], v["c3"]]


@register
class PointToPointAfo(JointDevice):
    """Seed 002's AFO as OpenSim's ExpressionBasedPointToPointForce ``F = a exp(b d)`` between two body points
    (the soleus attachments by default); ``d`` is the points' distance or, as the thesis computed it, a muscle's
    fibre length. ``dof`` names the coordinate whose moment is recorded."""

    type_name = "PointToPointAfo"
    props = Device.common_props + [
        DOF_PROP,
        Prop("preset", "enum", None, choices=tuple(presets.POINT_TO_POINT), doc="coefficients from the thesis"),
        P("a", None, "N", default_doc="from preset", doc="force at d = 0 (positive: tension, pulls the points "
          "together)"),
        P("b", None, "1/m", default_doc="from preset", doc="exponential rate"),
        Prop("muscle", "string", "soleus", doc="muscle whose first and last path points are the two points"),
        Prop("length", "enum", "fiber_length", choices=("fiber_length", "distance"),
             doc="d: the muscle's fibre length (the thesis) or the distance between the points"),
        Prop("body1", "string", "", doc="first body, without side (instead of the muscle's origin)"),
        Prop("point1", "vec3", None, "m", doc="point on body1, in its frame"),
        Prop("body2", "string", "", doc="second body, without side (instead of the muscle's insertion)"),
        Prop("point2", "vec3", None, "m", doc="point on body2, in its frame"),
    ]

    def check_model(self, ctx: BuildContext) -> None:
        super().check_model(ctx)
        for key in ("muscle", "length", "body1", "point1", "body2", "point2", "preset"):
            self.read(ctx, key)
        v = self.values
        if v["length"] == "fiber_length" or not (v["body1"] and v["body2"]):
            self.require_model_name(ctx, "muscle", "muscle", ctx.model.muscles)
        for b, pt in (("body1", "point1"), ("body2", "point2")):
            if bool(v[b]) != (v[pt] is not None):
                raise self.node.error(f"PointToPointAfo: give both {b} and {pt}, or neither (the muscle's "
                                      "attachment points)", at_key=True)
            if v[b]:
                self.require_model_name(ctx, b, "body", ctx.model.bodies)

    def read_side(self, ctx: BuildContext) -> dict:
        return {"a": self.read(ctx, "a"), "b": self.read(ctx, "b")}

    def validate(self, ctx: BuildContext) -> None:
        preset = self.values.get("preset")
        table = presets.POINT_TO_POINT.get(preset) if preset else None
        for v in self.side_values.values():
            for k, key in enumerate(("a", "b")):
                if v[key] is None:
                    if table is None:
                        raise self.node.error(f"PointToPointAfo needs '{key}' or a preset",
                                              "add preset = thesis (a = 6.131e-5, b = 197.3), or a and b",
                                              at_key=True)
                    v[key] = table[k]

    def law_params(self, side: str) -> list[float]:
        v = self.side_values[side]
        return [v["a"], v["b"]]


@register
class AddedMass(Device):
    """A rigid part welded to a segment (an AFO's calf casing, footplate and shoe): its mass, centre of mass and
    inertia are merged into the segment's (parallel-axis theorem)."""

    type_name = "AddedMass"
    default_name = "added_mass"
    props = Device.common_props + [
        Prop("body", "string", required=True, doc="segment, without its side suffix (tibia, calcn, ...)"),
        Prop("mass", "number", required=True, unit="kg", doc="mass of the part (a fixed value: the simulations of "
             "a batch share one MuJoCo model)", fixed_reason=SHARED_MODEL),
        Prop("position", "vec3", None, "m", default_doc="the segment's centre of mass",
             doc="the part's centre of mass in the segment's frame"),
        Prop("inertia", "vec3", (0.0, 0.0, 0.0), "kg m^2", doc="the part's principal inertia about its centre of "
             "mass, along the segment's axes"),
    ]

    def check_model(self, ctx: BuildContext) -> None:
        for key in ("body", "mass", "position", "inertia"):
            self.read(ctx, key)
        self.require_model_name(ctx, "body", "body", ctx.model.bodies)
        if not self.values["mass"] > 0:
            raise (self.child_node("mass") or self.node).error("AddedMass: mass must be positive (kg)")
        if min(self.values["inertia"]) < 0:
            raise self.child_node("inertia").error("AddedMass: inertia must not be negative")

    def read_side(self, ctx: BuildContext) -> dict:
        return {}
