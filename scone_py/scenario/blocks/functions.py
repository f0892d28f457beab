"""Function blocks of a FeedForwardController (SCONE's ``scone/core/*Function*.cpp``, ``Polynomial``,
``SineWave``, ``ConstantFunction``): functions of time whose coefficients or control points are parameters."""
from __future__ import annotations

from scone_py.scenario.registry import BuildContext, Component, P, Prop, register


class Function(Component):
    category = "Function"
    runnable = True


class _ControlPoints(Function):
    props = [
        Prop("control_points", "int", None, required=True, doc="number of control points (1-99)"),
        Prop("control_point_y", "any", None, required=True, doc="parameter spec of each value (Y0, Y1, ...)"),
        Prop("control_point_dt", "any", None, doc="parameter spec of each interval (DT0, DT1, ...)"),
    ]

    def build(self, ctx: BuildContext) -> None:
        self.read_all(ctx)
        n = self.values["control_points"]
        if not 1 <= n <= 99:
            raise self.child_node("control_points").error("control_points must be between 1 and 99")
        y, dt = self.child_node("control_point_y"), self.child_node("control_point_dt")
        self.points = []
        x = 0.0
        for i in range(n):
            if i > 0:
                if dt is None:
                    raise self.node.error(f"{self.type_name} needs control_point_dt when control_points > 1",
                                          at_key=True)
                d = ctx.params.get(f"DT{i - 1}", dt)
                if d <= 0:
                    raise dt.error("control_point_dt must be > 0")
                x += d
            self.points.append((x, ctx.params.get(f"Y{i}", y)))


@register
class PieceWiseConstant(_ControlPoints):
    """Piecewise-constant function of time: parameters Y0, DT0, Y1, DT1, ..."""

    type_name = "PieceWiseConstant"
    aliases = ("PieceWiseConstantFunction",)


@register
class PieceWiseLinear(_ControlPoints):
    """Piecewise-linear function of time: parameters Y0, DT0, Y1, DT1, ..."""

    type_name = "PieceWiseLinear"
    aliases = ("PieceWiseLinearFunction",)
    props = _ControlPoints.props + [Prop("flat_extrapolation", "bool", False, doc="constant outside the points")]


@register
class Polynomial(Function):
    """Polynomial of time: parameters C0 ... C<degree> from coefficient0 ... coefficient<degree>."""

    type_name = "Polynomial"
    props = [Prop("degree", "int", None, aliases=("order",), required=True, doc="polynomial degree")]

    def build(self, ctx: BuildContext) -> None:
        self.read_all(ctx)
        degree = self.values["degree"]
        self.coefficients = []
        for i in range(degree + 1):
            c = self.node.get(f"coefficient{i}")
            if c is None:
                raise self.node.error(f"Polynomial of degree {degree} needs coefficient{i}", at_key=True)
            self.coefficients.append(ctx.params.get(f"C{i}", c))

    @classmethod
    def prop_map(cls):
        m = super().prop_map()
        for i in range(10):
            m[f"coefficient{i}"] = Prop(f"coefficient{i}", "any", doc=f"parameter spec of coefficient {i}")
        return m


@register
class Constant(Function):
    """A constant: ``value`` (a parameter spec; SCONE's ConstantFunction, which reads its one child as a parameter of
    that name). Evaluated as a polynomial of degree 0."""

    type_name = "Constant"
    aliases = ("ConstantFunction",)
    #: the runtime's function kind (controllers.runtime.FUNCTION_KINDS)
    kind = "Polynomial"
    props = [Prop("value", "any", None, required=True, doc="parameter spec of the value")]

    def build(self, ctx: BuildContext) -> None:
        self.read_all(ctx)
        self.coefficients = [ctx.params.get("value", self.child_node("value"))]


@register
class SineWave(Function):
    """offset + amplitude * sin(2 pi frequency t + phase)."""

    type_name = "SineWave"
    props = [
        P("amplitude", 0.5, "", "amplitude"),
        P("frequency", 1.0, "Hz", "frequency"),
        P("phase", 0.0, "rad", "phase"),
        P("offset", 0.5, "", "offset"),
    ]

