"""The component registry: every block type declares its properties once.

In the spirit of SCONE's component factory, each block type (``CmaOptimizer``, ``GaitStateController``,
``EffortMeasure``, ...) is a :class:`Component` subclass with a list of :class:`Prop` declarations: name, kind,
default, unit and a one-line doc, and whether SCONE reads it as an optimisation parameter. From that one
declaration the registry

* validates a block (unknown keys with the closest valid names, wrong types, missing required keys, ``min > max``),
* reads the values in SCONE's order, creating optimisation parameters in the order SCONE creates them, and
* writes the reference documentation (``docs/reference.md``).
"""
from __future__ import annotations

import dataclasses
import functools
import keyword
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, Iterable

from scone_py.core.errors import SconeError, SconeWarning, closest
from scone_py.core.sides import Location as SideLocation
from scone_py.dsl.propnode import PropNode
from scone_py.scenario.params import ParamSet, ParamSpecError, parse_spec

MISSING = object()

#: Value kinds a property can have, with the text used in the reference docs.
KINDS = {
    "number": "number",
    "int": "integer",
    "bool": "boolean (1/0, true/false, yes/no)",
    "string": "string",
    "enum": "one of a fixed set of names",
    "path": "file path, relative to the scenario",
    "pattern": "`;`-separated wildcard patterns",
    "vec3": "3-vector: [x y z], { x = .. y = .. z = .. } or \"x y z\"",
    "list": "array of numbers",
    "block": "block with its own keys",
    "any": "free-form block",
}

#: The Python type of each value kind in a block's typed settings (``Component.settings``); every field may also be
#: None (not set, where the declaration has no default)
KIND_TYPES = {"number": float, "int": int, "bool": bool, "string": str, "enum": str, "path": str, "pattern": str,
              "vec3": tuple, "list": list, "block": Any, "any": Any}


def field_name(prop_name: str) -> str:
    """The settings attribute of a property: its name, with ``_`` appended to a Python keyword (``lambda_``)."""
    return prop_name + "_" if keyword.iskeyword(prop_name) else prop_name


@functools.cache
def settings_type(cls: type) -> type:
    """The frozen dataclass of a block type's declared properties, in declaration order (one per class)."""
    fields = []
    seen = set()
    for p in cls.props:
        name = field_name(p.name)
        if name not in seen:
            seen.add(name)
            fields.append((name, KIND_TYPES[p.kind] | None if p.kind not in ("block", "any") else Any,
                           dataclasses.field(default=None)))
    return dataclasses.make_dataclass(f"{cls.__name__}Settings", fields, frozen=True)


#: Generic keys that create a block of a category from a ``type = ...`` key (``Controller { type = ... }``).
GENERIC_KEYS = {"Optimizer": "Optimizer", "Objective": "Objective", "Model": "Model", "Controller": "Controller",
                "Measure": "Measure", "Reflex": "Reflex", "Function": "Function"}

#: SCONE block types that scone-py knows by name but does not offer (a clear error instead of 'unknown').
SCONE_ONLY_TYPES = {
    "ImitationObjective", "ReplicationObjective", "SimilarityObjective", "TestObjective", "TrackingController",
    "MirrorController", "NeuralController", "ExternalController", "SpinalController",
    "NeuralNetworkController", "GaitCycleMeasure", "DofLimitMeasure", "JointMeasure", "SimulationMeasure",
    "BodyPostureMuscleReflex", "ComPivotReflex", "Bezier", "RaisedCosine", "RaiseFallProfileFunction",
    "InterpolataryCubicSpline", "MesOptimizer", "EvaOptimizer",
}


@dataclass
class Prop:
    """One declared property of a block type."""

    name: str
    kind: str = "number"
    default: Any = None
    unit: str = ""
    doc: str = ""
    param: bool = False  # SCONE reads it as an optimisation parameter (INIT_PAR)
    required: bool = False
    choices: tuple = ()
    aliases: tuple = ()
    ignored: str | None = None  # accepted but without effect: why (the warning text)
    only: tuple = ()  # with ``ignored``: the values that are applied (the warning is for the others)
    block: type | None = None  # kind "block": the sub-block type
    repeat: bool = False  # may appear more than once (each one counts)
    extension: bool = False  # a scone-py extension, not in SCONE
    default_doc: str | None = None  # how to print a computed default
    fixed_reason: str | None = None  # why a number cannot be an optimisation parameter (default: SCONE's rule)
    minimum: float | None = None  # the smallest value allowed (number and int kinds)
    exclusive_minimum: float | None = None  # values must be above this
    maximum: float | None = None  # the largest value allowed

    def range_doc(self) -> str:
        """The allowed values as the reference prints them ('> 0', '>= 1', '0 ... 1'), or ''."""
        lo = f"> {self.exclusive_minimum:g}" if self.exclusive_minimum is not None else (
            f">= {self.minimum:g}" if self.minimum is not None else "")
        if self.maximum is None:
            return lo
        return f"{lo[3:] if lo.startswith('>=') else lo} ... {self.maximum:g}" if lo else f"<= {self.maximum:g}"

    def check_range(self, node: PropNode, value: float) -> None:
        """A located error when ``value`` is outside the declared range."""
        low = (self.exclusive_minimum is not None and not value > self.exclusive_minimum) or \
            (self.minimum is not None and value < self.minimum)
        if low or (self.maximum is not None and value > self.maximum) or math.isnan(value):
            origin = f", {node.origin}" if getattr(node, "origin", None) else ""
            raise node.error(f"'{self.name}' must be {self.range_doc()}, not {node.value}{origin}")

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"unknown prop kind {self.kind}")

    @property
    def keys(self) -> tuple[str, ...]:
        return (self.name, *self.aliases)


def P(name: str, default: Any = None, unit: str = "", doc: str = "", **kw) -> Prop:
    """A parameterisable number (SCONE ``INIT_PAR``)."""
    return Prop(name, "number", default, unit, doc, param=True, **kw)


# ----------------------------------------------------------------------------------------------------------------
# value conversion


def to_bool(node: PropNode) -> bool:
    v = node.value
    if v in ("1", "true", "yes"):
        return True
    if v in ("0", "false", "no"):
        return False
    raise node.error(f"'{node.key}' must be a boolean (1 or 0, true or false, yes or no), not {v!r}")


def to_number(node: PropNode, integer: bool = False, fixed_reason: str | None = None) -> float | int:
    v = node.value
    if node.children:
        raise node.error(f"'{node.key}' must be a {'whole ' if integer else ''}number, not a block", at_key=True)
    try:
        x = float(v)
    except ValueError:
        x = None
    if x is None:
        looks_like_param = any(c in v for c in "~<[(")
        try:
            if looks_like_param:
                parse_spec(v)
                why = fixed_reason or "SCONE reads it as a plain value"
                raise node.error(f"'{node.key}' cannot be optimised: {why}, not {v!r}", "write a plain number")
        except ParamSpecError:
            pass
        raise node.error(f"'{node.key}' must be a number, not {v!r}")
    if integer:
        if not x.is_integer():
            raise node.error(f"'{node.key}' must be a whole number, not {v!r}")
        return int(x)
    return x


def to_vec3(node: PropNode) -> tuple[float, float, float]:
    if node.children:
        if node.is_array:
            vals = [c.value for c in node.children]
            for c in node.children:
                c.accessed = True
        else:
            vals = []
            for k in "xyz":
                c = node.get(k)
                vals.append(c.value if c is not None else "0")
            for c in node.children:
                c.accessed = True
                if c.key not in "xyz":
                    raise c.error(f"unknown vector component '{c.key}'", "use x, y and z", at_key=True)
    else:
        vals = node.value.split()
    if len(vals) != 3:
        raise node.error(f"'{node.key}' must have 3 components, it has {len(vals)}", "write [x y z]")
    try:
        return tuple(float(v) for v in vals)  # type: ignore[return-value]
    except ValueError:
        raise node.error(f"'{node.key}' must be 3 numbers, not {vals}") from None


def to_list(node: PropNode) -> list[float]:
    vals = [c.value for c in node.children] if node.children else node.value.split()
    for c in node.children:
        c.accessed = True
    try:
        return [float(v) for v in vals]
    except ValueError:
        raise node.error(f"'{node.key}' must be a list of numbers") from None


# ----------------------------------------------------------------------------------------------------------------
# build context


@dataclass
class BuildContext:
    """What building a scenario needs besides the block itself."""

    params: ParamSet
    scenario_dir: Path
    lenient: bool = False
    warnings: list[SconeWarning] = field(default_factory=list)
    model: Any = None  # scone_py.scenario.model_names.ModelNames, once the model block is built
    legs: list = field(default_factory=list)  # the model's legs (scone_py.scenario.model_names.Leg), left first
    location: SideLocation = field(default_factory=SideLocation)
    used_types: dict[str, bool] = field(default_factory=dict)  # type name -> runnable
    #: the model block's neural_delays (name -> two-way delay [s]) and control step [s], for scripts
    neural_delays: dict[str, float] = field(default_factory=dict)
    control_step: float | None = None

    def warn(self, message: str, loc=None, category: str = "warning", **data) -> None:
        self.warnings.append(SconeWarning(message, loc, category, data))

    def find_file(self, name: str, node: PropNode) -> Path:
        """SCONE's FindFile: relative to the scenario folder, then the bare file name there, then one level up."""
        from scone_py.dsl.files import find_file

        found = find_file(name, self.scenario_dir)
        if found is None:
            raise node.error(f"cannot find file '{name}'",
                             f"looked in {self.scenario_dir} (paths are relative to the scenario file)")
        return found


# ----------------------------------------------------------------------------------------------------------------
# components


class Component:
    """A block of a scenario, built from its property node.

    Subclasses declare ``type_name``, ``category`` and ``props``; the default :meth:`build` reads the props in
    declaration order (so parameters are created in that order) and then the child blocks. Components with
    SCONE-specific construction orders override :meth:`build`.
    """

    type_name: ClassVar[str] = ""
    category: ClassVar[str] = ""
    aliases: ClassVar[tuple[str, ...]] = ()
    props: ClassVar[list[Prop]] = []
    #: categories of child blocks this block accepts
    child_categories: ClassVar[tuple[str, ...]] = ()
    #: extra structural keys holding child blocks (``Measures``, ``Reflexes``, ``ConditionalControllers``)
    container_keys: ClassVar[tuple[str, ...]] = ()
    runnable: ClassVar[bool] = False
    extension: ClassVar[bool] = False
    #: whether keys it does not declare are accepted (a script block passes them to its script)
    open_keys: ClassVar[bool] = False

    def __init__(self, node: PropNode):
        self.node = node
        self.values: dict[str, Any] = {}
        self.children: list[Component] = []
        self.side = None

    def resource_files(self) -> list:
        """Files the block reads when it is built (a motion file, a script), which a results folder keeps beside its
        config.scone so that the folder evaluates on its own (SCONE's external resources); none by default."""
        return []

    # -- declarations ---------------------------------------------------------------------------------------------
    @classmethod
    def prop_map(cls) -> dict[str, Prop]:
        """key (name or alias) -> Prop; kept per class while ``props`` is the same list (reading a scenario asks for
        it for every key of every block)."""
        cached = cls.__dict__.get("_prop_map")
        if cached is not None and cached[0] is cls.props and cached[1] == len(cls.props):
            return cached[2]
        out = {}
        for p in cls.props:
            for k in p.keys:
                out[k] = p
        cls._prop_map = (cls.props, len(cls.props), out)
        return out

    @classmethod
    def doc(cls) -> str:
        return (cls.__doc__ or "").strip().split("\n\n")[0].replace("\n", " ")

    # -- reading --------------------------------------------------------------------------------------------------
    def child_node(self, key: str) -> PropNode | None:
        return self._node_of(self.prop_map().get(key), key)

    def _node_of(self, prop: Prop | None, key: str) -> PropNode | None:
        """The node of prop (under any of its keys), or of the undeclared key."""
        for k in (prop.keys if prop else (key,)):
            n = self.node.get(k)
            if n is not None:
                return n
        return None

    def read(self, ctx: BuildContext, key: str, default: Any = MISSING, param_name: str | None = None) -> Any:
        """Read property ``key`` (as SCONE would), store it in ``self.values`` and return it."""
        prop = self.prop_map()[key]
        node = self._node_of(prop, key)
        if default is MISSING:
            default = prop.default
        if node is None:
            if prop.required:
                raise self.node.error(f"{self.type_name} needs '{prop.name}'",
                                      f"add {prop.name} = ... ({prop.doc})" if prop.doc else None, at_key=True)
            self.values[prop.name] = default
            return default
        node.accessed = True
        value = self.convert(ctx, prop, node, param_name)
        if prop.ignored and not (prop.only and value in prop.only):
            what = f"'{prop.name} = {node.value}'" if prop.only else f"'{prop.name}'"
            ctx.warn(f"{what} has no effect in scone-py: {prop.ignored}", node.key_loc, "ignored-key")
        self.values[prop.name] = value
        return value

    def convert(self, ctx: BuildContext, prop: Prop, node: PropNode, param_name: str | None = None) -> Any:
        kind = prop.kind
        if prop.param:
            return ctx.params.get(param_name or prop.name, node)
        if kind in ("number", "int"):
            x = to_number(node, integer=kind == "int", fixed_reason=prop.fixed_reason)
            prop.check_range(node, x)
            return x
        if kind == "bool":
            return to_bool(node)
        if kind == "vec3":
            return to_vec3(node)
        if kind == "list":
            return to_list(node)
        if kind == "enum":
            if node.value not in prop.choices:
                hint = closest(node.value, prop.choices)
                raise node.error(f"'{prop.name}' must be one of {', '.join(prop.choices)}, not {node.value!r}",
                                 f"did you mean '{hint[0]}'?" if hint else None)
            return node.value
        if kind == "block":
            blocks = self.node.select(node.key) if prop.repeat else [node]
            built = []
            for b in blocks:
                b.accessed = True
                sub = prop.block(b)
                sub.build(ctx)
                check_keys(ctx, sub)
                built.append(sub)
            return built if prop.repeat else built[0]
        if kind == "any":
            node.mark_accessed(True)
            return node
        if node.children and kind in ("string", "path", "pattern"):
            raise node.error(f"'{prop.name}' must be a single value, not a block", at_key=True)
        return node.value

    def read_all(self, ctx: BuildContext, skip: Iterable[str] = ()) -> None:
        """Read every declared prop not read yet, in declaration order."""
        skip = set(skip)
        for p in self.props:
            if p.name not in self.values and p.name not in skip:
                self.read(ctx, p.name)

    def build(self, ctx: BuildContext) -> None:
        self.read_all(ctx)
        self.build_children(ctx)

    def build_children(self, ctx: BuildContext) -> None:
        for node in child_block_nodes(self):
            self.children.append(create(node, ctx, self.child_categories))

    @property
    def settings(self):
        """The block's declared properties as typed attributes (``comp.settings.min_velocity``), made once from its
        values after the block is built: what the runtime reads (a misspelt name is an AttributeError at once,
        where ``values["..."]`` would quietly read nothing)."""
        s = self.__dict__.get("_settings")
        if s is None:
            names = {p.name for p in self.props}
            s = settings_type(type(self))(**{field_name(n): self.values.get(n) for n in names})
            self.__dict__["_settings"] = s
        return s

    # -- reporting ------------------------------------------------------------------------------------------------
    @property
    def label(self) -> str:
        name = self.values.get("name") or ""
        side = f" ({self.side})" if self.side else ""
        return f"{self.type_name}{' ' + repr(name) if name else ''}{side}"

    def tree(self) -> dict:
        return {"type": self.type_name, "name": self.values.get("name") or None, "side": self.side,
                "runnable": self.runnable,
                "location": str(self.node.key_loc) if self.node.key_loc else None,
                "children": [c.tree() for c in self.children]}


class SubBlock(Component):
    """A block that belongs to its parent (a range penalty, an ``init`` block, ...), not a factory type."""

    category = "Block"
    runnable = True


# ----------------------------------------------------------------------------------------------------------------
# the registry


class Registry:
    def __init__(self) -> None:
        self.types: dict[str, type[Component]] = {}

    def register(self, cls: type[Component]) -> type[Component]:
        for name in (cls.type_name, *cls.aliases):
            if name in self.types:
                raise ValueError(f"duplicate block type {name}")
            self.types[name] = cls
        return cls

    def get(self, name: str) -> type[Component] | None:
        return self.types.get(name)

    def of_category(self, *categories: str) -> dict[str, type[Component]]:
        return {k: v for k, v in self.types.items() if v.category in categories}

    def classes(self) -> list[type[Component]]:
        return list(dict.fromkeys(self.types.values()))


REGISTRY = Registry()


def register(cls):
    """Class decorator: add a block type to the registry."""
    return REGISTRY.register(cls)


def node_type(node: PropNode) -> tuple[str | None, str | None]:
    """(type name, generic category) of a node: ``GaitMeasure {..}`` or ``Measure { type = GaitMeasure }``."""
    if node.key in GENERIC_KEYS:
        t = node.get("type")
        if t is not None:
            t.accessed = True
            return t.value, GENERIC_KEYS[node.key]
        return None, GENERIC_KEYS[node.key]
    return node.key, None


def is_block_of(node: PropNode, categories: tuple[str, ...]) -> bool:
    tname, generic = node_type(node)
    if generic is not None:
        return generic in categories
    cls = REGISTRY.get(tname or "")
    return cls is not None and cls.category in categories


def child_block_nodes(comp: Component) -> list[PropNode]:
    """The child nodes of ``comp`` that are blocks of the categories it accepts, direct first, then containers."""
    out = [c for c in comp.node.children if is_block_of(c, comp.child_categories)]
    for key in comp.container_keys:
        for cont in comp.node.select(key):
            cont.accessed = True
            out += [c for c in cont.children if is_block_of(c, comp.child_categories)]
            check_container(cont, comp.child_categories)
    return out


def check_container(cont: PropNode, categories: tuple[str, ...]) -> None:
    for c in cont.children:
        if not is_block_of(c, categories):
            raise unknown_block_error(c, categories, f"'{cont.key}'")


def unknown_block_error(node: PropNode, categories: tuple[str, ...], where: str) -> SconeError:
    tname, generic = node_type(node)
    if generic is not None and tname is None:
        return node.error(f"'{node.key}' needs a 'type' key naming the block type", at_key=True)
    if tname in SCONE_ONLY_TYPES:
        return node.error(f"{tname} is a SCONE block type that scone-py does not support yet", at_key=True)
    cls = REGISTRY.get(tname or "")
    if cls is not None:
        return node.error(f"a {cls.category} block ({tname}) cannot appear in {where}",
                          f"{where} accepts {', '.join(categories) or 'no blocks'}", at_key=True)
    names = list(REGISTRY.of_category(*categories)) or list(REGISTRY.types)
    match = closest(tname or "", names)
    hint = f"did you mean '{match[0]}'?" if match else (f"valid types here: {', '.join(sorted(names))}"
                                                         if names else None)
    return node.error(f"unknown block type '{tname}' in {where}", hint, at_key=True)


def create(node: PropNode, ctx: BuildContext, categories: tuple[str, ...]) -> Component:
    """Create, build and validate the component that ``node`` describes."""
    tname, generic = node_type(node)
    cls = REGISTRY.get(tname or "")
    if cls is None or cls.category not in categories or (generic is not None and cls.category != generic):
        raise unknown_block_error(node, categories, "this block")
    if generic is None and not node.is_block:
        raise node.error(f"{tname} is a block: write {tname} {{ ... }}, not {tname} = {node.value}",
                         f"see docs/reference.md for the keys of {tname}", at_key=True)
    node.accessed = True
    comp = cls(node)
    comp.build(ctx)
    check_keys(ctx, comp)
    ctx.used_types.setdefault(cls.type_name, cls.runnable)
    return comp


def check_keys(ctx: BuildContext, comp: Component) -> None:
    """Report keys of ``comp``'s block that its type does not declare, and duplicated single keys."""
    pmap = comp.prop_map()
    seen: set[str] = set()
    for c in comp.node.children:
        key = c.key
        if key == "type" and comp.node.key in GENERIC_KEYS:
            continue
        if key in pmap:
            prop = pmap[key]
            if prop.name in seen and not prop.repeat:
                ctx.warn(f"duplicate key '{key}' in {comp.type_name}: SCONE uses the first one and ignores this",
                         c.key_loc, "duplicate-key")
            seen.add(prop.name)
            continue
        if key in comp.container_keys or is_block_of(c, comp.child_categories):
            continue
        if comp.open_keys and not c.children:
            c.accessed = True
            continue
        tname, generic = node_type(c)
        looks_like_block = c.is_block and key[:1].isupper()
        if generic is not None or REGISTRY.get(key) is not None or key in SCONE_ONLY_TYPES or looks_like_block:
            err = unknown_block_error(c, comp.child_categories, comp.type_name)
        else:
            valid = list(pmap) + list(comp.container_keys) + list(REGISTRY.of_category(*comp.child_categories))
            match = closest(key, valid)
            hint = f"did you mean '{match[0]}'?" if match else f"see docs/reference.md for the keys of {comp.type_name}"
            err = c.error(f"unknown key '{key}' in {comp.type_name}", hint, at_key=True)
        if ctx.lenient:
            ctx.warn(err.message + (f" ({err.hint})" if err.hint else "") + "; ignored (--lenient)", err.loc,
                     "unknown-key")
        else:
            raise err


def check_range(node_owner: Component, lo_key: str = "min", hi_key: str = "max") -> None:
    lo, hi = node_owner.values.get(lo_key), node_owner.values.get(hi_key)
    if isinstance(lo, (int, float)) and isinstance(hi, (int, float)) and not math.isnan(lo) and lo > hi:
        n = node_owner.child_node(lo_key)
        raise (n or node_owner.node).error(f"{lo_key} ({lo:g}) is greater than {hi_key} ({hi:g})",
                                           "swap them, or check the units")
