"""Loading a scenario: text -> property tree -> validated components with their free parameters.

>>> sc = load_scenario("Tutorial 4a - Gait - Hyfydy.scone")          # doctest: +SKIP
>>> [p.name for p in sc.params][:2]                                 # doctest: +SKIP
['pelvis_tilt.offset', 'hip_flexion_r.offset']
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

# importing the component modules registers their block types
import scone_py.scenario.blocks.controllers  # noqa: F401
import scone_py.scenario.blocks.devices  # noqa: F401
import scone_py.scenario.blocks.functions  # noqa: F401
import scone_py.scenario.blocks.measures  # noqa: F401
import scone_py.scenario.blocks.model  # noqa: F401
import scone_py.scenario.blocks.optimizers  # noqa: F401
from scone_py.core.errors import SconeError, SconeWarning
from scone_py.dsl.parser import load_file
from scone_py.dsl.propnode import PropNode
from scone_py.scenario.params import ParamSet
from scone_py.scenario.registry import (
    REGISTRY,
    BuildContext,
    Component,
    create,
    is_block_of,
    node_type,
    unknown_block_error,
)

TOP_CATEGORIES = ("Optimizer",)
STANDALONE_CATEGORIES = ("Optimizer", "Objective", "Model", "Controller", "Measure", "Function")


@dataclass
class Scenario:
    """A built scenario: its tree, its components and its free parameters (in SCONE's order)."""

    file: Path
    root: PropNode
    components: list[Component]
    params: ParamSet
    warnings: list[SconeWarning] = field(default_factory=list)
    included_files: list[Path] = field(default_factory=list)
    context: BuildContext | None = None
    overrides: list[str] = field(default_factory=list)

    @property
    def optimizer(self) -> Component | None:
        for c in self.components:
            if c.category == "Optimizer":
                return c
        return None

    @property
    def objective(self) -> Component:
        """The optimizer's objective block (``SimulationObjective``); a SconeError when there is none."""
        opt = self.optimizer
        if opt is None or not opt.children:
            raise SconeError(f"{self.file.name} has no optimizer block to simulate", None,
                             "a scenario starts with CmaOptimizer { SimulationObjective { ... } }")
        return opt.children[0]

    @property
    def model(self) -> Component:
        """The objective's model block (``ModelHyfydy``, ``ModelOpenSim3``, ...)."""
        return next(c for c in self.objective.children if c.category == "Model")

    @property
    def controller(self) -> Component | None:
        """The objective's controller block, or None."""
        return next((c for c in self.objective.children if c.category == "Controller"), None)

    @property
    def measure(self) -> Component | None:
        """The objective's measure block (its top measure), or None."""
        return next((c for c in self.objective.children if c.category == "Measure"), None)

    def parameter_table(self) -> list[dict]:
        return [p.as_dict() for p in self.params]

    def not_runnable(self) -> list[str]:
        used = self.context.used_types if self.context else {}
        return sorted(t for t, runnable in used.items() if not runnable)


def apply_overrides(root: PropNode, overrides: list[str], origins: dict[str, str] | None = None) -> None:
    """Apply ``key.path=value`` overrides (``CmaOptimizer.SimulationObjective.max_duration=5``). ``origins`` says
    where an override came from (an error at the property notes it), by default the command line."""
    for item in overrides:
        if "=" not in item:
            raise SconeError(f"override {item!r} must look like key.path=value",
                             hint="for example CmaOptimizer.max_generations=5")
        path, value = item.split("=", 1)
        path = path.strip()
        node = root.query(path)
        if node is None:
            parent_path, _, key = path.rpartition(".")
            parent = root.query(parent_path) if parent_path else root
            if parent is None:
                raise SconeError(f"override {item!r}: the scenario has no {parent_path!r}",
                                 hint="give the full dotted path from the top block, e.g. "
                                      "CmaOptimizer.SimulationObjective.max_duration=5")
            node = parent.add(PropNode(key))
        node.value = value.strip()
        node.children = []
        node.origin = (origins or {}).get(item) or f"set on the command line ({item})"


def _unused(node: PropNode, out: list[PropNode]) -> None:
    for c in node.children:
        if not c.accessed:
            out.append(c)
        elif c.children:
            _unused(c, out)


def build_tree(root: PropNode, file: Path, lenient: bool = False,
               values: dict[str, float] | None = None) -> tuple[list[Component], BuildContext]:
    ctx = BuildContext(ParamSet(values), file.parent, lenient=lenient)
    components: list[Component] = []
    tops = [c for c in root.children if is_block_of(c, TOP_CATEGORIES)]
    if tops:
        components.append(create(tops[0], ctx, TOP_CATEGORIES))
        for extra in tops[1:]:
            ctx.warn(f"second optimizer block '{extra.key}' is ignored (SCONE uses the first)", extra.key_loc,
                     "ignored-block")
            extra.mark_accessed(True)
        others = [c for c in root.children if c is not tops[0] and c not in tops]
    else:
        # a file of blocks without an optimizer (a measure or controller file): build each block on its own
        others = []
        for c in root.children:
            if is_block_of(c, STANDALONE_CATEGORIES):
                tname, _ = node_type(c)
                components.append(create(c, ctx, (REGISTRY.get(tname).category,)))
            else:
                others.append(c)
        if not components and not others:
            raise SconeError(f"{file.name} is empty", None, "a scenario starts with CmaOptimizer { ... }")
    for c in others:
        if c.key.startswith("$"):
            continue
        tname, _ = node_type(c)
        if REGISTRY.get(tname or "") is not None or c.children:
            err = unknown_block_error(c, TOP_CATEGORIES, "the top level") if REGISTRY.get(tname or "") is None \
                else c.error(f"{tname} cannot stand at the top level next to an optimizer",
                             "move it inside the objective", at_key=True)
        else:
            err = c.error(f"unknown key '{c.key}' at the top level", "a scenario file holds one optimizer block",
                          at_key=True)
        if lenient:
            ctx.warn(err.message + "; ignored (--lenient)", err.loc, "unknown-key")
            c.mark_accessed(True)
        else:
            raise err
    return components, ctx


def _dedupe(warnings: list[SconeWarning]) -> list[SconeWarning]:
    seen, out = set(), []
    for w in warnings:
        key = (w.message, str(w.loc))
        if key not in seen:
            seen.add(key)
            out.append(w)
    return out


def load_scenario(path: str | Path, overrides: list[str] | None = None, lenient: bool = False,
                  values: dict[str, float] | None = None, override_origins: dict[str, str] | None = None) -> Scenario:
    """Parse, resolve and build a scenario (or any file of scone-py blocks). Raises SconeError on bad input.

    ``values`` (parameter name -> value) builds the components with those values instead of the means, as SCONE
    builds a model from a search point; the parameter list itself (names, order, statistics) is unchanged.
    ``override_origins`` (override -> where it was set) words the note of an error at an overridden property.
    """
    p = Path(path)
    if p.is_dir():
        raise SconeError(f"'{path}' is a folder, not a scenario file", hint="give a .scone file")
    included: list[Path] = []
    root = load_file(p, included)
    file = Path(os.path.normpath(p.absolute()))
    if overrides:
        apply_overrides(root, overrides, override_origins)
    components, ctx = build_tree(root, file, lenient, values)
    unused: list[PropNode] = []
    _unused(root, unused)
    for n in unused:
        ctx.warn(f"unused property '{n.key}' (SCONE would log it as unused)", n.key_loc, "unused")
    not_runnable = sorted(t for t, runnable in ctx.used_types.items() if not runnable)
    if not_runnable:
        ctx.warn("declared, not yet runnable in this version of scone-py: " + ", ".join(not_runnable),
                 None, "not-runnable", types=not_runnable)
    warnings = _dedupe(ctx.warnings)
    return Scenario(file, root, components, ctx.params, warnings, included, ctx, list(overrides or []))
