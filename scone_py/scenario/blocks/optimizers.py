"""Optimizer and objective blocks: ``CmaOptimizer``, ``CmaPoolOptimizer``, ``SimulationObjective``, ``init``.

Declared with SCONE's properties and defaults (``scone/optimization/Optimizer.cpp``, ``CmaOptimizerSpot.cpp``,
``SimulationObjective.cpp``, ``ParInitSettings.h``; ``spot/cma_optimizer.cpp``).
"""
from __future__ import annotations

from scone_py.core.parfile import read_par
from scone_py.scenario.init import InitResult, InitSettings, apply_init, split_patterns
from scone_py.scenario.params import info_from_node
from scone_py.scenario.registry import (
    GENERIC_KEYS,
    REGISTRY,
    BuildContext,
    Component,
    Prop,
    SubBlock,
    create,
    register,
    unknown_block_error,
)

_SIGNATURE = [
    Prop("signature_prefix", "string", "", doc="text before the automatic signature; DATE_TIME gives YYMMDD.HHMMSS"),
    Prop("signature_postfix", "string", "", doc="text after the automatic signature"),
    Prop("signature", "string", None, doc="replaces the automatic signature"),
]


class InitBlock(SubBlock):
    """``init { file = x.par ... }``: start the search from a .par file (several blocks apply in order)."""

    type_name = "init"
    props = [
        Prop("file", "path", required=True, doc=".par file (relative to the scenario)"),
        Prop("use_std", "bool", True, doc="use the file's standard deviations"),
        Prop("std_factor", "number", 1.0, doc="factor on the file's stds (or on |mean| when use_std = 0)"),
        Prop("std_offset", "number", 0.0, doc="added to the new stds"),
        Prop("value_factor", "number", 1.0, doc="factor on the file's values"),
        Prop("value_offset", "number", 0.0, doc="added to the file's values"),
        Prop("include", "pattern", "", doc="names to import (empty: all)"),
        Prop("exclude", "pattern", "", doc="names not to import"),
        Prop("locked", "bool", False, doc="lock the matching parameters at the file's best values"),
        Prop("use_best_as_mean", "bool", False, doc="use column 2 (best) instead of column 3 (mean) as mean"),
    ]

    def settings(self) -> InitSettings:
        v = self.values
        return InitSettings(v["file"], v["use_std"], v["std_factor"], v["std_offset"], v["value_factor"],
                            v["value_offset"], split_patterns(v["include"]), split_patterns(v["exclude"]),
                            v["locked"], v["use_best_as_mean"])


class Optimizer(Component):
    """Base of the optimizers: stop conditions, output and initialisation shared by all of them."""

    category = "Optimizer"
    child_categories = ("Objective",)
    props = _SIGNATURE + [
        Prop("init_file", "path", "", doc="legacy single init file (same rules as an init block)"),
        Prop("use_init_file", "bool", True, doc="legacy: apply init_file"),
        Prop("init_file_std_factor", "number", 1.0, doc="legacy: std_factor of init_file"),
        Prop("init_file_std_offset", "number", 0.0, doc="legacy: std_offset of init_file"),
        Prop("use_init_file_std", "bool", True, doc="legacy: use_std of init_file"),
        Prop("use_init_file_best_as_mean", "bool", False, doc="legacy: use_best_as_mean of init_file"),
        Prop("init_file_include", "pattern", "", doc="legacy: include of init_file"),
        Prop("init_file_exclude", "pattern", "", doc="legacy: exclude of init_file"),
        Prop("init", "block", block=InitBlock, repeat=True, doc="initialise from a .par file; may repeat"),
        Prop("log_level", "enum", "info", choices=("trace", "debug", "info", "warning", "error", "critical"),
             doc="optimization.log detail"),
        Prop("output_root", "path", None, doc="results root folder (scone-py -r overrides it)"),
        Prop("show_optimization_time", "bool", False, doc="log time per generation"),
        Prop("output_objective_result_files", "bool", False, doc="write result files per new best"),
        Prop("min_improvement_for_file_output", "number", 0.05, doc="relative improvement between kept .par files"),
        Prop("max_generations_without_file_output", "int", 1000, doc="write a .par at least this often"),
        Prop("max_threads", "int", 32, doc="deprecated in SCONE; scone-py uses --jobs",
             ignored="scone-py takes the number of worker processes from --jobs (SCONE from its "
                     "optimizer.max_threads setting)"),
        Prop("thread_priority", "int", 0, doc="worker thread priority (not used by scone-py)",
             ignored="scone-py does not change thread priorities"),
    ]

    def build(self, ctx: BuildContext) -> None:
        objectives = [c for c in self.node.children if _is_objective(c)]
        if not objectives:
            misspelt = _misspelt_block(self.node, "Objective", self.type_name)
            if misspelt is not None:
                raise misspelt
            raise self.node.error(f"{self.type_name} needs an objective block", "add SimulationObjective { ... }",
                                  at_key=True)
        for extra in objectives[1:]:
            ctx.warn(f"second objective block '{extra.key}' is ignored (SCONE uses the first)", extra.key_loc,
                     "ignored-block")
            extra.mark_accessed(True)
        self.children.append(create(objectives[0], ctx, ("Objective",)))
        self.read_all(ctx)
        self.init_results = self.apply_init(ctx)

    def apply_init(self, ctx: BuildContext) -> list[InitResult]:
        """Apply the legacy init_file, then each init block, to the objective's parameters."""
        settings: list[tuple[InitSettings, object]] = []
        v = self.values
        if v["use_init_file"] and v["init_file"]:
            settings.append((InitSettings(v["init_file"], v["use_init_file_std"], v["init_file_std_factor"],
                                          v["init_file_std_offset"], 1.0, 0.0,
                                          split_patterns(v["init_file_include"]),
                                          split_patterns(v["init_file_exclude"]), False,
                                          v["use_init_file_best_as_mean"]), self.child_node("init_file")))
        for block in v["init"] or []:
            settings.append((block.settings(), block.child_node("file")))
        results = []
        for s, node in settings:
            path = ctx.find_file(s.file, node)
            res = apply_init(ctx.params, read_par(path), s)
            res.file = str(path)
            if res.not_found:
                ctx.warn(f"{len(res.not_found)} parameter(s) of {path.name} are not in the scenario and were "
                         f"ignored: {', '.join(res.not_found)}", node.loc, "init-unknown", names=res.not_found)
            results.append(res)
        return results


def _misspelt_block(node, category: str, owner: str):
    """The located 'unknown block type ...; did you mean ...?' error for the first child block of ``node`` that is
    no known block type, as the missing ``category`` block misspelt (``SimulationObjectiv { ... }``); else None."""
    for c in node.children:
        if c.children and c.key[:1].isupper() and REGISTRY.get(c.key) is None and c.key not in GENERIC_KEYS:
            return unknown_block_error(c, (category,), owner)
    return None


def _is_objective(node) -> bool:
    from scone_py.scenario.registry import is_block_of

    return is_block_of(node, ("Objective",))


_CMA = [
    Prop("lambda", "int", 0, doc="population size; 0 = 4 + floor(3 ln N)", minimum=0),
    Prop("mu", "int", 0, doc="number of parents", ignored="SCONE reads it, but spot always uses mu = lambda / 2"),
    Prop("sigma", "number", 1.0, doc="initial step size",
         ignored="SCONE reads it, but computes the initial step size from the parameter stds; scale those with an "
                 "init block's std_factor instead"),
    Prop("random_seed", "int", 123, doc="random seed (0 = random); a non-default seed adds .R<seed> to the signature"),
    Prop("max_generations", "int", 100000, doc="stop after this many generations", minimum=0),
    Prop("min_progress", "number", 1e-5, doc="stop when the relative progress per generation is below this"),
    Prop("min_progress_samples", "int", None, default_doc="= window_size",
         doc="test progress only from this generation on"),
    Prop("window_size", "int", 500, doc="generations in the progress window", minimum=1),
    Prop("flat_fitness_epsilon", "number", 1e-6, doc="stop when a generation's fitness range is below this"),
    Prop("target_fitness", "number", None, doc="stop when the best fitness is better than this"),
    Prop("max_errors", "int", 0, doc="failed evaluations allowed per generation; negative: lambda + value"),
    Prop("enable_boundary_transformer", "bool", True, doc="reflect samples into the parameter bounds",
         only=(True,), ignored="samples are always reflected into the bounds (SCONE's default since 2025); "
                               "resampling and clamping are not implemented"),
    Prop("update_eigen_modulo", "int", -1, doc="generations between eigen decompositions (-1 = automatic)",
         only=(-1,), ignored="pycma chooses when to decompose the covariance matrix"),
]


@register
class CmaOptimizer(Optimizer):
    """CMA-ES (Hansen's c-cmaes as ported in SCONE's spot library): the optimizer of SCONE scenarios."""

    type_name = "CmaOptimizer"
    runnable = True
    aliases = ("CmaOptimizerSpot",)
    props = _CMA + Optimizer.props


def _pool_props() -> list[Prop]:
    """CmaOptimizer's properties with the pool's own defaults (CmaPoolOptimizer.cpp), then the pool's."""
    own_defaults = {"random_seed": Prop("random_seed", "int", 1, doc="seed of the first optimization; the others "
                                        "take the next seeds (random_seed + i)"),
                    "max_generations_without_file_output": Prop("max_generations_without_file_output", "int",
                                                                100000, doc="write a .par at least this often")}
    base = [own_defaults.get(p.name, p) for p in _CMA + Optimizer.props]
    return base + [
        Prop("optimizations", "int", 6, doc="total number of optimizations (seeds)"),
        Prop("active_optimizations", "int", 6, doc="optimizations competing for steps at any time"),
        Prop("concurrent_optimizations", "int", 2, doc="optimizations stepped together (in one batch in scone-py)"),
        Prop("prediction_window", "int", None, default_doc="= window_size",
             doc="generations of fitness history used to predict an optimization's fitness"),
        Prop("prediction_start", "int", None, default_doc="= prediction_window",
             doc="generation from which an optimization is ranked by its prediction (before: first priority)"),
        Prop("prediction_look_ahead", "int", None, default_doc="= prediction_window",
             doc="generations ahead of the prediction"),
        Prop("use_predicted_fitness_stop_condition", "bool", True,
             doc="stop an optimization whose fitness predicted prediction_look_ahead generations ahead is not "
                 "better than the pool's best (from generation prediction_start on)"),
    ]


@register
class CmaPoolOptimizer(Optimizer):
    """Several CmaOptimizers with consecutive seeds; the most promising ones (by predicted fitness) are stepped."""

    type_name = "CmaPoolOptimizer"
    runnable = True
    props = _pool_props()


class Objective(Component):
    category = "Objective"


@register
class SimulationObjective(Objective):
    """Simulate a model with its controller for max_duration and score it with its measure."""

    type_name = "SimulationObjective"
    runnable = True
    child_categories = ("Model", "Controller", "Measure")
    props = [
        Prop("Parameters", "any", doc="global parameters (unprefixed), for reference by name"),
        Prop("auto_std_factor", "number", 0.1, doc="std of ~x specs = max(factor |x|, auto_std_minimum)"),
        Prop("auto_std_minimum", "number", 0.01, doc="minimum std of ~x specs"),
        Prop("max_duration", "number", 1e12, unit="s", doc="simulated time", exclusive_minimum=0.0),
        Prop("robustness_trials", "int", 0, extension=True, minimum=0,
             doc="perturbed copies simulated with each parameter set; the fitness is the mean of the nominal "
                 "simulation's and theirs (0: the nominal simulation alone, as SCONE). Copy k multiplies every "
                 "parameter except the initial-state offsets by (1 + robustness_noise N(0, 1)), drawn as "
                 "robustness_draws says, the same at every evaluation of the same values, so a .par re-evaluates "
                 "to the fitness the optimiser wrote",
             fixed_reason="the number of simulations per evaluation is fixed"),
        Prop("robustness_noise", "number", 0.005, extension=True, minimum=0.0,
             doc="relative standard deviation of the robustness_trials' parameter perturbations",
             fixed_reason="the perturbations are part of the objective's definition"),
        Prop("robustness_draws", "enum", "shared", choices=("shared", "per_parameter_set"), extension=True,
             doc="shared: every parameter set gets the same robustness_trials perturbations (common random "
                 "numbers); per_parameter_set: copy k of a parameter set draws from default_rng([20261215, k, h]), "
                 "h a hash of the set's values, so each new set meets new perturbations and the optimiser cannot "
                 "fit a gait to a few fixed ones, while a .par still re-evaluates to the fitness the optimiser wrote",
             fixed_reason="the perturbations are part of the objective's definition"),
    ] + _SIGNATURE

    def build(self, ctx: BuildContext) -> None:
        pars = self.node.get("Parameters")
        if pars is not None:
            pars.mark_accessed(True)
            for p in pars.children:
                ctx.params.add(info_from_node(p.key, p, ctx.params.options))
        opts = ctx.params.options
        for key in ("auto_std_factor", "auto_std_minimum"):
            setattr(opts, key, self.read(ctx, key))
        self.values["Parameters"] = pars
        model_nodes = [c for c in self.node.children if _is(c, "Model")]
        if not model_nodes:
            misspelt = _misspelt_block(self.node, "Model", self.type_name)
            if misspelt is not None:
                raise misspelt
            raise self.node.error("SimulationObjective needs a model block", "add ModelHyfydy { model_file = ... }, "
                                  "ModelOpenSim3 { ... } or ModelMuJoCo { ... }", at_key=True)
        self._warn_extra(ctx, model_nodes, "model")
        self.children.append(create(model_nodes[0], ctx, ("Model",)))
        for cat in ("Controller", "Measure"):
            nodes = [c for c in self.node.children if _is(c, cat)]
            self._warn_extra(ctx, nodes, cat.lower())
            if nodes:
                self.children.append(create_block(nodes[0], ctx, cat))
        if not any(c.category == "Measure" for c in self.all_components()):
            from scone_py.scenario.registry import check_keys

            check_keys(ctx, self)  # a misspelt measure block is the likelier mistake: report it first
            raise self.node.error("SimulationObjective needs a measure", "add a measure block, such as "
                                  "CompositeMeasure { GaitMeasure { ... } }", at_key=True)
        self.read_all(ctx)

    @staticmethod
    def _warn_extra(ctx, nodes, what):
        for extra in nodes[1:]:
            ctx.warn(f"second {what} block '{extra.key}' is ignored (SCONE uses the first)", extra.key_loc,
                     "ignored-block")
            extra.mark_accessed(True)

    def all_components(self):
        stack = list(self.children)
        while stack:
            c = stack.pop()
            yield c
            stack.extend(c.children)


def _is(node, category: str) -> bool:
    from scone_py.scenario.registry import is_block_of

    return is_block_of(node, (category,))


def create_block(node, ctx: BuildContext, category: str) -> Component:
    """Create a model-level block: controllers get their name prefix and parameter options (CreateController)."""
    if category == "Controller":
        from scone_py.core.sides import Location
        from scone_py.scenario.blocks.controllers import create_controller

        return create_controller(node, ctx, Location())
    return create(node, ctx, (category,))
