"""Optimisation parameters exactly as SCONE reads them (spot's ``par_info`` / ``par_io`` / ``objective_info``).

A parameterisable property holds a *spec* such as ``0.3~0.01<0,1>``. Reading it under a full name (the current
prefix plus the key) does one of four things:

1. a parameter of that full name already exists (free or locked): its value is reused (left and right instances of
   a symmetric controller share one parameter this way);
2. the spec starts with a letter: it names another parameter, looked up with each prefix level (longest first),
   then globally;
3. the spec is a constant (standard deviation 0): its value is returned and no parameter is created;
4. otherwise a free parameter is appended. The order of creation is the order of ``.par`` files.

Spec rules (``spot/par_info.cpp``): parts are read left to right: a number is the mean, ``~x`` the standard
deviation, ``<a,b>`` / ``[a,b]`` / ``(a,b)`` the range. ``~x`` without a mean means mean ``x`` and an automatic std
of ``max(auto_std_factor*|x| + auto_std_offset, auto_std_minimum)``. When both bounds are given, a missing mean is
the middle of the range and a zero std is a quarter of it. The default range is +-1e12.
"""
from __future__ import annotations

import math
import re
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from typing import Iterator

from scone_py.core.errors import Location, SconeError, did_you_mean
from scone_py.dsl.propnode import PropNode

#: Default parameter bounds (``spot/par_options.h``).
LOWER_BOUND = -1e12
UPPER_BOUND = 1e12

_NUMBER = re.compile(r"\s*([+-]?(?:(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|inf(?:inity)?|nan))", re.IGNORECASE)


@dataclass
class ParamOptions:
    """Options that shape new parameters; scoped per objective and per controller."""

    auto_std_factor: float = 0.1
    auto_std_offset: float = 0.0
    auto_std_minimum: float = 0.01
    #: (from, to) substring replacements applied to full parameter names (``parameter_aliases``)
    aliases: list[tuple[str, str]] = field(default_factory=list)


@dataclass
class ParamInfo:
    """One parameter: name, mean, standard deviation and bounds."""

    name: str
    mean: float
    std: float
    min: float = LOWER_BOUND
    max: float = UPPER_BOUND
    loc: Location | None = None

    @property
    def is_constant(self) -> bool:
        return self.std == 0

    def is_valid(self) -> bool:
        return (not math.isnan(self.mean) and self.std >= 0 and self.min <= self.max
                and self.min <= self.mean <= self.max)

    def as_dict(self) -> dict:
        return {"name": self.name, "mean": self.mean, "std": self.std, "min": self.min, "max": self.max}


class ParamSpecError(ValueError):
    """A malformed parameter spec (converted to a located SconeError by the caller)."""


def _read_number(text: str, pos: int) -> tuple[float, int]:
    m = _NUMBER.match(text, pos)
    if not m:
        raise ParamSpecError(f"could not read a number at {text[pos:]!r}")
    return float(m.group(1)), m.end()


def parse_spec(text: str, options: ParamOptions | None = None, name: str = "") -> ParamInfo:
    """Parse a spec string such as ``~0.3<0,1>`` into a ParamInfo (no name lookup, no registration)."""
    opt = options or ParamOptions()
    mean, std = math.nan, 0.0
    lo, hi = LOWER_BOUND, UPPER_BOUND
    std_is_set = False
    pos = 0
    n = len(text)
    while pos < n:
        c = text[pos]
        if c == "~":
            if std != 0:
                raise ParamSpecError("standard deviation already set")
            std, pos = _read_number(text, pos + 1)
            std_is_set = True
        elif c in "[<(":
            close = {"[": "]", "<": ">", "(": ")"}[c]
            try:
                lo, pos = _read_number(text, pos + 1)
            except ParamSpecError:
                raise ParamSpecError("could not read the minimum of the range") from None
            if pos >= n or text[pos] != ",":
                raise ParamSpecError("expected ',' between the minimum and maximum of the range")
            try:
                hi, pos = _read_number(text, pos + 1)
            except ParamSpecError:
                raise ParamSpecError("could not read the maximum of the range") from None
            c2 = text[pos] if pos < n else "end of value"
            if c2 != close:
                raise ParamSpecError(f"opening bracket {c} does not match closing bracket {c2}")
            pos += 1
        elif c.isspace():
            pos += 1
        else:
            try:
                v, pos = _read_number(text, pos)
            except ParamSpecError:
                raise ParamSpecError(f"could not read a value starting at {text[pos:]!r}") from None
            if not math.isnan(mean):
                raise ParamSpecError("mean already defined")
            mean = v
    return _finish(name, mean, std, lo, hi, std_is_set, opt)


def _finish(name, mean, std, lo, hi, std_is_set, opt: ParamOptions) -> ParamInfo:
    if not math.isnan(mean) and (mean < lo or mean > hi):
        raise ParamSpecError(f"mean {mean:g} is outside the range [{lo:g}, {hi:g}]")
    if lo >= hi:
        raise ParamSpecError(f"min >= max (range [{lo:g}, {hi:g}])")
    if math.isnan(mean) and std == 0 and lo == LOWER_BOUND and hi == UPPER_BOUND:
        raise ParamSpecError("no parameter defined (write a mean, ~mean, or a range)")
    if std_is_set and math.isnan(mean):
        mean = std
        std = max(opt.auto_std_factor * abs(mean) + opt.auto_std_offset, opt.auto_std_minimum)
    if lo != LOWER_BOUND and hi != UPPER_BOUND:
        if math.isnan(mean):
            mean = lo + (hi - lo) / 2
        if std == 0:
            std = (hi - lo) / 4
    info = ParamInfo(name, mean, std, lo, hi)
    if not info.is_valid():
        raise ParamSpecError(f"invalid parameter (mean={mean:g} std={std:g} min={lo:g} max={hi:g})")
    return info


def _node_float(node: PropNode, key: str, default: float | None, alias: str | None = None) -> float:
    child = node.get(key)
    if child is None and alias is not None:
        child = node.get(alias)
    if child is None:
        if default is None:
            raise node.error(f"parameter block needs '{key}'" + (f" (or '{alias}')" if alias else ""),
                             "write { mean = ... std = ... min = ... max = ... }", at_key=True)
        return default
    child.accessed = True
    try:
        return float(child.value)
    except ValueError:
        raise child.error(f"'{key}' must be a number, not {child.value!r}") from None


def info_from_node(name: str, node: PropNode, options: ParamOptions) -> ParamInfo:
    """ParamInfo from a spec node: a string value, or the block form ``{ mean std min max }``."""
    if node.children:
        mean = _node_float(node, "mean", None, "init_mean")
        std = _node_float(node, "std", None, "init_std")
        lo = _node_float(node, "min", LOWER_BOUND)
        hi = _node_float(node, "max", UPPER_BOUND)
        try:
            info = _finish(name, mean, std, lo, hi, False, options)
        except ParamSpecError as e:
            raise node.error(f"bad parameter {name!r}: {e}", at_key=True) from None
    else:
        try:
            info = parse_spec(node.value, options, name)
        except ParamSpecError as e:
            raise node.error(f"bad parameter value {node.value!r} for {name!r}: {e}",
                             "write mean~std<min,max>, e.g. 0.3~0.01<0,1>, ~0.3<0,1> or a plain number") from None
    info.loc = node.loc
    return info


#: a character a parameter name may not hold: a control character, a space or a double quote
_BAD_NAME_CHAR = re.compile(r'[\x00-\x20"]')


def _invalid_name(name: str) -> bool:
    return not name or _BAD_NAME_CHAR.search(name) is not None


_OPENSIM4_STATE = re.compile(r"^/jointset/[^/]+/([^/]+)/(value|speed)\.offset$")


class ParamSet:
    """The ordered set of free parameters of an objective, with locked values and the naming context.

    This is spot's ``objective_info`` together with ``par_io``'s prefix and option stacks.
    """

    def __init__(self, values: dict[str, float] | None = None) -> None:
        #: values to use instead of the means (a search point); names still get created and checked as usual
        self.values = values
        self.infos: list[ParamInfo] = []
        self._index: dict[str, int] = {}
        self.locked: dict[str, float] = {}
        #: other spellings of parameter names that .par files may use -> this scenario's name (a ModelOpenSim4's
        #: initial-state offsets: 'pelvis_tilt.offset' -> '/jointset/ground_pelvis/pelvis_tilt/value.offset')
        self.par_aliases: dict[str, str] = {}
        self._prefix: list[str] = []
        self._options: list[ParamOptions] = [ParamOptions()]

    # -- naming context -------------------------------------------------------------------------------------------
    @property
    def prefix(self) -> str:
        return "".join(self._prefix)

    @property
    def options(self) -> ParamOptions:
        return self._options[-1]

    @contextmanager
    def scoped_prefix(self, prefix: str, add_dot: bool = False) -> Iterator[None]:
        if add_dot and prefix and not prefix.endswith("."):
            prefix += "."
        self._prefix.append(prefix)
        try:
            yield
        finally:
            self._prefix.pop()

    @contextmanager
    def replaced_prefix(self, prefix: str) -> Iterator[None]:
        """Set the whole prefix (``scoped_prefix_setter``)."""
        saved = self._prefix
        self._prefix = [prefix]
        try:
            yield
        finally:
            self._prefix = saved

    @contextmanager
    def scoped_options(self, node: PropNode | None = None) -> Iterator[None]:
        """Push a copy of the current options, overridden by ``auto_std_*`` / ``parameter_aliases`` in ``node``."""
        opt = replace(self.options, aliases=list(self.options.aliases))
        if node is not None:
            for key in ("auto_std_factor", "auto_std_offset", "auto_std_minimum"):
                child = node.get(key)
                if child is not None:
                    child.accessed = True
                    try:
                        setattr(opt, key, float(child.value))
                    except ValueError:
                        raise child.error(f"'{key}' must be a number, not {child.value!r}") from None
            aliases = node.get("parameter_aliases")
            if aliases is not None:
                aliases.mark_accessed(True)
                for a in aliases.children:
                    opt.aliases.append((a.key, a.value))
        self._options.append(opt)
        try:
            yield
        finally:
            self._options.pop()

    # -- lookup ---------------------------------------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self.infos)

    def __iter__(self) -> Iterator[ParamInfo]:
        return iter(self.infos)

    def names(self) -> list[str]:
        return [p.name for p in self.infos]

    def find(self, name: str) -> ParamInfo | None:
        i = self._index.get(name)
        return self.infos[i] if i is not None else None

    def index(self, name: str) -> int | None:
        return self._index.get(name)

    def par_name(self, name: str) -> str:
        """The scenario's name for a name read from a .par file: itself, an alias (par_aliases), or for an
        OpenSim 4 state path ``/jointset/<joint>/<coordinate>/value.offset`` (``speed``) the coordinate form
        ``<coordinate>.offset`` (``<coordinate>_u.offset``) where the scenario has that one; else the name itself."""
        if name in self._index:
            return name
        alias = self.par_aliases.get(name)
        if alias is not None:
            return alias
        m = _OPENSIM4_STATE.match(name)
        if m:
            short = m.group(1) + ("_u" if m.group(2) == "speed" else "") + ".offset"
            if short in self._index:
                return short
        return name

    def try_get(self, full_name: str) -> float | None:
        """The mean of a free parameter (or its search-point value), or the value of a locked one."""
        if self.values is not None and full_name in self.values and full_name in self._index:
            return self.values[full_name]
        info = self.find(full_name)
        if info is not None:
            return info.mean
        return self.locked.get(full_name)

    def _reindex(self) -> None:
        self._index = {p.name: i for i, p in enumerate(self.infos)}

    # -- creation -------------------------------------------------------------------------------------------------
    def add(self, info: ParamInfo) -> float:
        """Add a parameter under its own name; a constant becomes a locked value (``objective_info::add``)."""
        if info.name in self._index or info.name in self.locked:
            raise SconeError(f"parameter already exists: {info.name}", info.loc)
        if _invalid_name(info.name):
            raise SconeError(f"invalid parameter name: {info.name!r}", info.loc,
                             "names may not contain spaces or quotes")
        if info.is_constant:
            self.locked[info.name] = info.mean
            return info.mean
        self._index[info.name] = len(self.infos)
        self.infos.append(info)
        return info.mean

    def full_name(self, name: str) -> str:
        full = self.prefix + name
        for a, b in self.options.aliases:
            full = full.replace(a, b)
        return full

    def get(self, name: str, node: PropNode) -> float:
        """Read the spec in ``node`` as parameter ``name`` under the current prefix (``par_io::get``)."""
        full = self.full_name(name)
        node.accessed = True
        existing = self.try_get(full)
        if existing is not None:
            return existing
        text = node.value
        if text and text[0].isalpha() and not node.children:
            return self._reference(text, node)
        if _invalid_name(full):
            raise node.error(f"invalid parameter name: {full!r}", "names may not contain spaces or quotes")
        info = info_from_node(full, node, self.options)
        if info.is_constant:
            return info.mean
        self._index[full] = len(self.infos)
        self.infos.append(info)
        if self.values is not None and full in self.values:
            return self.values[full]
        return info.mean

    def _reference(self, ref: str, node: PropNode) -> float:
        for level in range(len(self._prefix), 0, -1):
            v = self.try_get("".join(self._prefix[:level]) + ref)
            if v is not None:
                return v
        v = self.try_get(ref)
        if v is None:
            known = self.names() + list(self.locked)
            hint = did_you_mean(ref, known) or ("a value starting with a letter names another parameter; "
                                                "define it first (for example in a Parameters block)")
            raise node.error(f"could not find parameter {ref!r}", hint)
        return v

    def get_value(self, name: str, mean: float, std: float, lo: float = LOWER_BOUND, hi: float = UPPER_BOUND) -> float:
        """A parameter with explicit statistics (``par_io::get(name, mean, std, min, max)``)."""
        full = self.prefix + name
        existing = self.try_get(full)
        if existing is not None:
            return existing
        mean = self.add(ParamInfo(full, mean, std, lo, hi))
        if self.values is not None and full in self.values and full in self._index:
            return self.values[full]
        return mean

    def try_get_par(self, name: str, parent: PropNode, default):
        """``spot::try_get_par``: the child ``name`` of ``parent`` (or a dotted query) as a parameter, else default."""
        child = parent.get(name)
        if child is None and "." in name:
            child = parent.query(name)
        if child is None:
            return default
        return self.get(name, child)

    # -- locking (init files) -------------------------------------------------------------------------------------
    def lock(self, name: str, value: float) -> bool:
        """Turn a free parameter into a locked value, or overwrite a locked value. False if unknown."""
        i = self._index.get(name)
        if i is not None:
            del self.infos[i]
            self._reindex()
            self.locked[name] = value
            return True
        if name in self.locked:
            self.locked[name] = value
            return True
        return False

    def means(self) -> list[float]:
        return [p.mean for p in self.infos]
