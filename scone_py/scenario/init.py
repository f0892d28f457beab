"""Initialising parameters from ``.par`` files: ``init { ... }`` blocks and evaluation values.

Rules (``spot/objective_info.cpp`` ``import_mean_std`` / ``import_locked``, ``scone/optimization/Optimizer.cpp``):

* lines are skipped unless their name passes ``include`` / ``exclude`` (``;``-separated fnmatch patterns; empty
  include means all);
* a line whose std is 0 *locks* the parameter at its best value (it leaves the free set);
* otherwise, for a free parameter of that name: ``mean = value_offset + value_factor * (best if use_best_as_mean
  else mean)``; with ``use_std``, ``std = std_offset + std_factor * std``; without it and with ``std_factor != 1``,
  ``std = std_offset + std_factor * |new mean|``; else the scenario's std stays;
* names the scenario does not define are ignored; the scenario's bounds always stay;
* ``locked = 1`` locks every matching line at its best value.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from fnmatch import fnmatchcase
from pathlib import Path

from scone_py.core.errors import SconeError, SconeWarning
from scone_py.core.parfile import ParEntry, read_par, rounded
from scone_py.scenario.params import ParamSet


def split_patterns(text: str) -> list[str]:
    return [p for p in text.split(";") if p]


def matches(name: str, patterns: list[str]) -> bool:
    """SCONE's pattern_matcher: true when any ``;``-separated fnmatch pattern matches."""
    return any(fnmatchcase(name, p) for p in patterns)


@dataclass
class InitSettings:
    """One ``init`` block (or the legacy ``init_file`` properties) of an optimizer."""

    file: str
    use_std: bool = True
    std_factor: float = 1.0
    std_offset: float = 0.0
    value_factor: float = 1.0
    value_offset: float = 0.0
    include: list[str] = field(default_factory=list)
    exclude: list[str] = field(default_factory=list)
    locked: bool = False
    use_best_as_mean: bool = False

    def passes(self, name: str) -> bool:
        if self.include and not matches(name, self.include):
            return False
        if self.exclude and matches(name, self.exclude):
            return False
        return True


@dataclass
class InitResult:
    file: str
    applied: int = 0
    locked: int = 0
    not_found: list[str] = field(default_factory=list)


def apply_init(params: ParamSet, entries: list[ParEntry], s: InitSettings) -> InitResult:
    """Apply one init block to ``params`` in place."""
    res = InitResult(s.file)
    for e in entries:
        if not s.passes(e.name):
            continue
        name = params.par_name(e.name)
        if s.locked or e.std == 0:
            if params.lock(name, e.best):
                res.locked += 1
            else:
                res.not_found.append(e.name)
            continue
        p = params.find(name)
        if p is None:
            res.not_found.append(e.name)
            continue
        p.mean = s.value_offset + s.value_factor * (e.best if s.use_best_as_mean else e.mean)
        if s.use_std:
            p.std = s.std_offset + s.std_factor * e.std
        elif s.std_factor != 1.0:
            p.std = s.std_offset + s.std_factor * abs(p.mean)
        res.applied += 1
    return res


@dataclass
class ParValues:
    """Parameter values for one evaluation, from a .par file, with what did not fit."""

    values: list[float]
    unknown: list[str]  # in the file, not in the scenario (ignored, as SCONE does)
    missing: list[str]  # in the scenario, not in the file (fall back to the mean, as SCONE does)

    def warnings(self, file: str) -> list[SconeWarning]:
        out = []
        if self.unknown:
            out.append(SconeWarning(f"{len(self.unknown)} parameter(s) in {file} are not in the scenario and were "
                                    f"ignored: {', '.join(self.unknown)}", category="par-unknown",
                                    data={"names": self.unknown}))
        if self.missing:
            out.append(SconeWarning(f"{len(self.missing)} scenario parameter(s) are not in {file} and use their "
                                    f"mean: {', '.join(self.missing)}", category="par-missing",
                                    data={"names": self.missing}))
        return out


def par_point(params: ParamSet, par: str | Path, strict: bool = False, use_mean: bool = False) -> dict[str, float]:
    """The parameter values (name -> value) that evaluating the .par file ``par`` simulates: ``values_from_par`` of
    its entries, keyed by the scenario's parameter names in order."""
    return dict(zip(params.names(), values_from_par(params, read_par(par), str(par), strict, use_mean).values))


def values_from_par(params: ParamSet, entries: list[ParEntry], file: str = ".par file",
                    strict: bool = False, use_mean: bool = False) -> ParValues:
    """Values for evaluation: column 2 (``use_mean``: column 3, the search distribution's mean) for known names, the
    scenario's (rounded) mean for the rest (``search_point``)."""
    values = [rounded(p.mean) for p in params]
    seen = set()
    unknown = []
    for e in entries:
        name = params.par_name(e.name)
        i = params.index(name)
        if i is None:
            unknown.append(e.name)
        else:
            values[i] = e.mean if use_mean else e.best
            seen.add(name)
    missing = [p.name for p in params if p.name not in seen]
    result = ParValues(values, unknown, missing)
    if strict and (unknown or missing):
        notes = [w.message for w in result.warnings(file)]
        raise SconeError(f"{file} does not fit the scenario", entries[0].loc if entries else None,
                         "remove --strict to ignore unknown names and use the mean for missing ones", notes)
    return result
