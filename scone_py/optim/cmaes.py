"""CMA-ES optimisation of a scenario (SCONE's ``CmaOptimizer`` on pycma), writing a SCONE-style results folder.

Set up as SCONE's spot c-cmaes port (scone-semantics.md 4): population ``lambda`` (default ``4 + floor(3 ln N)``),
``mu = lambda / 2`` with logarithmic weights (pycma's default recombination), active CMA off, initial step size
``sigma0 = sqrt(mean(std_i^2))`` and per-parameter scaling ``std_i / sigma0``, seed ``random_seed`` (123); samples
outside the bounds are reflected into them for evaluation (SCONE's boundary transformer) while the update uses the
sample itself, and values are rounded to 8 significant digits before evaluation. Each generation is simulated as one
batch. Differences to c-cmaes that remain are listed in docs/optimizer.md.

Results folder (``Optimizer.cpp``, ``spot/file_reporter.cpp``): ``config.scone`` (the resolved scenario), flat copies
of the model, initial-state and init files, ``history.txt``, and a ``.par`` file ``GGGG_MEDIAN_BEST.par`` for every
new best. ``optimizer.state`` holds what ``--resume`` needs; all files are written atomically.
"""
from __future__ import annotations

import math
import os
import pickle
import shutil
import time
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

import numpy as np

from scone_py.core.errors import SconeError
from scone_py.core.parfile import ParEntry, format_par, rounded, write_atomic
from scone_py.dsl.writer import to_zml
from scone_py.optim.progress import FitnessTracker
from scone_py.scenario.load import Scenario

HISTORY_HEADER = "generation\tbest_fitness\tmedian_fitness\tpredicted_fitness\tfitness_progress\n"


def reflect(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """SCONE's boundary transformer: a triangle wave mapping every value into [lo, hi]."""
    width = hi - lo
    out = np.abs(np.mod(x - hi, 2 * width) - width) + lo
    inside = (x >= lo) & (x <= hi)
    return np.where(inside, x, out)


def signature(sc: Scenario, seed: int | None = None) -> str:
    """SCONE's results-folder name; ``seed`` replaces the optimizer's random_seed (the runs of a pool)."""
    opt, objective, model, controller = sc.optimizer, sc.objective, sc.model, sc.controller
    parts = [Path(model.settings.model_file).stem]
    if model.settings.signature_postfix:
        parts.append(model.settings.signature_postfix)
    if controller is not None and controller.settings.signature_postfix:
        parts.append(controller.settings.signature_postfix)
    parts.append("D%.0f" % objective.settings.max_duration)
    seed = opt.settings.random_seed if seed is None else seed
    if seed != 123:
        parts.append(f"R{seed}")
    auto = opt.settings.signature or ".".join(parts)
    prefix = opt.settings.signature_prefix or ""
    prefix = prefix.replace("DATE_TIME", datetime.now().strftime("%y%m%d.%H%M%S"))
    postfix = objective.settings.signature_postfix or ""
    return ".".join(p for p in (prefix, auto, postfix, opt.settings.signature_postfix or "") if p)


def _copy_resources(sc: Scenario, folder: Path) -> None:
    model = sc.model
    files = [model.settings.model_file, model.settings.state_init_file]
    files += [r.file for r in getattr(sc.optimizer, "init_results", [])]
    stack = [sc.objective]
    while stack:  # the files blocks read: scripts, motion files (SCONE's external resources)
        comp = stack.pop()
        stack.extend(comp.children)
        files += comp.resource_files()
    for f in files:
        if f and not (folder / Path(f).name).exists():
            shutil.copy2(f, folder / Path(f).name)


def make_folder(root: Path, name: str) -> Path:
    folder = root / name
    k = 1
    while folder.exists():
        folder = root / f"{name} ({k})"
        k += 1
    folder.mkdir(parents=True)
    return folder


@dataclass
class OptimizerState:
    es: object
    generation: int = 0
    best: float = math.inf
    best_x: list = field(default_factory=list)
    history: list = field(default_factory=list)
    recent_files: list = field(default_factory=list)
    tracker: FitnessTracker | None = None
    last_output: int = -1
    stop_reason: str | None = None


@dataclass
class OptimizationResult:
    """What optimize() returns: the results folder, why the run stopped, and the best fitness found."""

    folder: Path
    stop_reason: str
    generations: int
    best: float
    error: bool = False


def versions() -> dict[str, str]:
    """The versions a results folder records (optimization.log and the first line of config.scone)."""
    import platform

    import mujoco

    from scone_py.core.version import __version__

    return {"scone-py": __version__, "mujoco": mujoco.__version__, "numpy": np.__version__,
            "python": platform.python_version(), "platform": platform.platform()}


def _par_entries(sc: Scenario, best: np.ndarray, mean: np.ndarray, std: np.ndarray) -> list[ParEntry]:
    return [ParEntry(p.name, float(b), float(m), float(s)) for p, b, m, s in zip(sc.params, best, mean, std)]


class RunLog:
    """Messages to the caller's log and, time-stamped, to the folder's optimization.log."""

    def __init__(self, folder: Path, log):
        self.path = folder / "optimization.log"
        self.log = log

    def __call__(self, msg: str, echo: bool = True) -> None:
        with open(self.path, "a") as f:
            f.write(f"{datetime.now().strftime('%Y-%m-%d %H:%M:%S')} {msg}\n")
        if echo:
            self.log(msg)


def _history_row(g: int, best: float, median: float, predicted: float, progress: float) -> str:
    return f"{g}\t{best!r}\t{median!r}\t{predicted!r}\t{progress!r}\n"


def _write_par(folder: Path, state: OptimizerState, sc: Scenario, g: int, gen_best: float, gen_median: float,
               x_best: np.ndarray, es, lo, hi, min_improvement: float, cleanup: bool, log,
               minimize: bool = True) -> None:
    """Write GGGG_MEDIAN_BEST.par; after a new best, SCONE's clean-up: of the last three new-best files, the middle
    one is deleted when both relative improvements (decreases, or increases for a maximised objective) are below
    min_improvement."""
    lim = 999999.999
    name = "%04d_%.3f_%.3f.par" % (g, min(max(gen_median, -lim), lim), min(max(gen_best, -lim), lim))
    dist_mean = reflect(np.array(es.mean), lo, hi)
    write_atomic(folder / name, format_par(_par_entries(sc, x_best, dist_mean, np.asarray(es.stds))))
    state.last_output = g
    if not cleanup:
        return
    state.recent_files.append((name, gen_best))
    if len(state.recent_files) == 3:
        (_, f1), (n2, f2), (_, f3) = state.recent_files
        sign = 1.0 if minimize else -1.0
        imp1, imp2 = -sign * (f2 - f1) / abs(f1), -sign * (f3 - f2) / abs(f2)
        if imp1 < min_improvement and imp2 < min_improvement:
            (folder / n2).unlink(missing_ok=True)
            log(f"removed {n2} (improvement below min_improvement_for_file_output)", echo=False)
            state.recent_files.pop(1)
        else:
            state.recent_files.pop(0)


def save_state(folder: Path, state: OptimizerState) -> None:
    tmp = folder / "optimizer.state.tmp"
    with open(tmp, "wb") as sf:
        pickle.dump(state, sf)
    os.replace(tmp, folder / "optimizer.state")


class _Randn:
    """A run's own normal samples for pycma (its ``randn`` option): pycma's default draws from NumPy's global
    generator, which several runs in one process (a pool) would share. Picklable, so a resumed run continues it."""

    def __init__(self, seed: int):
        self.rng = np.random.default_rng(seed if seed > 0 else None)

    def __call__(self, *shape):
        return self.rng.standard_normal(shape)


def _new_es(mean, std, lam: int, seed: int):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pycma warns when matplotlib is absent; scone-py does not plot with it
        import cma

    sigma0 = math.sqrt(float(np.mean(std ** 2)))
    return cma.CMAEvolutionStrategy(mean, sigma0, {
        "CMA_stds": std / sigma0, "popsize": lam, "seed": seed if seed > 0 else 0, "randn": _Randn(seed),
        "CMA_active": False,
        "verbose": -9, "tolx": 0, "tolfun": 0, "tolfunhist": 0, "tolstagnation": 10 ** 9, "tolflatfitness": 10 ** 9,
        "maxiter": 10 ** 9}), sigma0


#: the most simulations evaluated in one batch; larger populations (or pools) are split into batches of this size
MAX_BATCH = 64


#: simulated seconds of every population this process evaluated (the progress shows simulated s per wall s)
SIMULATED = {"seconds": 0.0}


def evaluate_population(config: Path, values: list[dict], threads: int,
                        max_batch: int = MAX_BATCH) -> tuple[np.ndarray, list]:
    """Fitness (NaN for failures) and a message per parameter set, in batches of at most max_batch: why its
    evaluation failed, or for a set that diverged and was simulated again at a finer integration step
    (``scone_py.simulation.refine``) what that gave; None for the others."""
    from scone_py.simulation.batch import BatchSimulation
    from scone_py.simulation.refine import run_refining

    def make(chunk, step):
        return BatchSimulation(config, chunk, nthread=threads, integration_step=step)

    fit, messages = [], []
    for i in range(0, len(values), max_batch):
        r = run_refining(make, values[i:i + max_batch])
        fit.append(r.fitness)
        messages += [e if e else r.notes.get(k) for k, e in enumerate(r.errors)]
        # with the robustness copies and the re-simulations: all that was simulated
        SIMULATED["seconds"] += sum(float(np.sum(s.end_time)) for s in {id(s): s for s in r.sims}.values())
    return np.concatenate(fit), messages


class CmaRun:
    """One CMA-ES run on a scenario writing its results folder: ask a population, tell its fitness, repeat until
    ``stop_reason`` is set. Shared by ``optimize`` (one run) and ``optimize_pool`` (several seeds)."""

    def __init__(self, sc: Scenario, folder: Path, seed: int, log, state: OptimizerState | None = None,
                 scenario_name: str = ""):
        self.sc, self.folder = sc, folder
        v = sc.optimizer.settings
        self.v = v
        n = len(sc.params)
        if n == 0:
            raise SconeError("the scenario has no free parameters to optimise")
        mean = np.array([p.mean for p in sc.params])
        std = np.array([p.std for p in sc.params])
        self.lo = np.array([p.min for p in sc.params])
        self.hi = np.array([p.max for p in sc.params])
        self.lam = int(v.lambda_) or 4 + int(math.floor(3 * math.log(n)))
        self.window = int(v.window_size)
        self.seed = seed
        measure = next((c for c in sc.objective.children if c.category == "Measure"), None)
        #: SCONE's objective direction: its measure's ``minimize`` (a JumpMeasure's or a ScriptMeasure with
        #: minimize = 0 is maximised); CMA-ES minimises the negated fitness then, the files keep the fitness itself
        self.minimize = bool(measure.settings.minimize) if measure is not None else True
        self._better = (lambda a, b: a < b) if self.minimize else (lambda a, b: a > b)
        if state is None:
            es, sigma0 = _new_es(mean, std, self.lam, seed)
            state = OptimizerState(es, tracker=FitnessTracker(self.window, self.minimize),
                                   best=math.inf if self.minimize else -math.inf)
            write_atomic(folder / "history.txt", HISTORY_HEADER)
            self.out = RunLog(folder, log)
            ver = versions()
            self.out("versions: " + ", ".join(f"{k} {x}" for k, x in ver.items()), echo=False)
            self.out(f"{'optimizing' if self.minimize else 'maximizing'} {scenario_name}: {n} parameters, lambda "
                     f"{self.lam}, sigma0 {sigma0:.6g}, seed "
                     f"{seed}; results in {folder}")
            save_state(folder, state)  # resumable from generation 0 on (an interrupt during it loses nothing)
        else:
            state.stop_reason = None  # the stop conditions are tested again against the (possibly edited) config
            if state.tracker is None:
                state.tracker = FitnessTracker(self.window, self.minimize)
            # drop rows of a generation that was running when the run stopped
            write_atomic(folder / "history.txt", HISTORY_HEADER + "".join(_history_row(*r) for r in state.history))
            self.out = RunLog(folder, log)
            self.out(f"resuming at generation {state.generation}")
        self.state = state
        self.max_gen = int(v.max_generations)
        self.error = False
        self.evaluated = 0
        self.started = time.perf_counter()
        self.simulated_at_start = SIMULATED["seconds"]
        self._check_max_generations()

    def _check_max_generations(self) -> None:
        if self.state.stop_reason is None and self.state.generation >= self.max_gen:
            self.state.stop_reason = f"maximum number of generations ({self.max_gen}) reached"

    @property
    def stopped(self) -> bool:
        return self.state.stop_reason is not None

    def ask(self) -> list[dict]:
        """The next population as parameter dicts (reflected into the bounds, rounded to 8 digits)."""
        X = np.array(self.state.es.ask())
        self._X = X
        self._Xe = np.array([[rounded(x) for x in row] for row in reflect(X, self.lo, self.hi)])
        names = [p.name for p in self.sc.params]
        return [dict(zip(names, row)) for row in self._Xe]

    def tell(self, f: np.ndarray, errors: list, on_generation=None) -> None:
        """Update with the population's fitness (NaN: failed), write the folder's files, test the stop conditions."""
        v, state, X, Xe = self.v, self.state, self._X, self._Xe
        f = np.asarray(f, dtype=float)
        self.evaluated += len(f)
        failed = ~np.isfinite(f)
        max_errors = int(v.max_errors) if int(v.max_errors) >= 0 else self.lam + int(v.max_errors)
        refined = [f"sample {j}: {m}" for j, (m, bad) in enumerate(zip(errors, failed)) if m and not bad]
        if failed.sum() > max_errors:
            msgs = sorted({m for m, bad in zip(errors, failed) if m and bad} or {"the fitness is not a finite number"})
            state.stop_reason = (f"errors found in {int(failed.sum())} of {len(f)} evaluations ({max_errors} "
                                 f"allowed): " + "; ".join(msgs))
            self.error = True
            save_state(self.folder, state)
            return
        f = np.where(failed, 1e12 if self.minimize else -1e12, f)  # allowed errors rank last
        es = state.es
        es.tell(list(X), list(f if self.minimize else -f))
        g = state.generation
        best_i = int(np.argmin(f) if self.minimize else np.argmax(f))
        gen_best, gen_median = float(f[best_i]), float(np.median(f))
        new_best = self._better(gen_best, state.best)
        min_improvement = float(v.min_improvement_for_file_output)
        if new_best:
            state.best, state.best_x = gen_best, Xe[best_i].tolist()
            _write_par(self.folder, state, self.sc, g, gen_best, gen_median, Xe[best_i], es, self.lo, self.hi,
                       min_improvement, True, self.out, self.minimize)
        elif g - state.last_output >= int(v.max_generations_without_file_output):
            _write_par(self.folder, state, self.sc, g, gen_best, gen_median, Xe[best_i], es, self.lo, self.hi,
                       min_improvement, False, self.out, self.minimize)
        self.new_best = new_best
        tracker = state.tracker
        tracker.add(gen_best)
        row = (g, gen_best, gen_median, tracker.predicted(g, self.window), tracker.progress())
        state.history.append(row)
        with open(self.folder / "history.txt", "a") as hf:
            hf.write(_history_row(*row))
        elapsed = time.perf_counter() - self.started
        simulated = SIMULATED["seconds"] - self.simulated_at_start
        state.generation += 1
        for m in refined:
            self.out(f"generation {g}, {m}", echo=False)
        self.out(f"generation {g}: best {gen_best:.4f} median {gen_median:.4f} (all-time best {state.best:.4f}"
                 f"{', new best' if new_best else ''}; {int(failed.sum())} error(s); "
                 + (f"{len(refined)} simulated again at a finer step; " if refined else "") + f"{elapsed:.1f} s; "
                 f"{simulated / max(elapsed, 1e-9):.1f} simulated s per s)", echo=on_generation is None)
        if on_generation is not None:
            on_generation({"generation": g, "best": gen_best, "median": gen_median, "all_time_best": state.best,
                           "progress": row[4], "evaluations_per_second": self.evaluated / max(elapsed, 1e-9),
                           "simulated_per_second": simulated / max(elapsed, 1e-9),
                           "elapsed": elapsed, "max_generations": self.max_gen})
        # SCONE's order: flat fitness, max generations, min progress, target fitness
        flat_eps = float(v.flat_fitness_epsilon)
        min_progress = float(v.min_progress)
        min_samples = int(v.min_progress_samples if v.min_progress_samples is not None else self.window)
        target = v.target_fitness
        if g >= 1 and float(np.max(f) - np.min(f)) < flat_eps:
            state.stop_reason = f"flat fitness (range below {flat_eps:g})"
        elif state.generation >= self.max_gen:
            state.stop_reason = f"maximum number of generations ({self.max_gen}) reached"
        elif state.generation >= min_samples and tracker.progress() < min_progress:
            state.stop_reason = f"progress {tracker.progress():.3g} below min_progress {min_progress:g}"
        elif target is not None and not self._better(float(target), state.best):
            state.stop_reason = f"target fitness {float(target):g} reached"
        save_state(self.folder, state)

    def predicted_fitness(self, look_ahead: int) -> float:
        return self.state.tracker.predicted(self.state.generation, look_ahead)

    def result(self) -> OptimizationResult:
        return OptimizationResult(self.folder, self.state.stop_reason or "interrupted", self.state.generation,
                                  self.state.best, self.error)


def start_folder(sc: Scenario, root: Path, name: str) -> Path:
    folder = make_folder(root, name)
    ver = versions()
    write_atomic(folder / "config.scone", "# written by " + ", ".join(f"{k} {x}" for k, x in ver.items())
                 + "\n" + to_zml(sc.root))
    _copy_resources(sc, folder)
    return folder


#: the optimizer settings an override may change when a run is resumed: its stop conditions and its output. The
#: objective, the parameters and the rest of the CMA-ES settings stay those of the folder's config.scone, which the
#: resumed generations are simulated with, so that every generation of one run is scored the same way.
RESUMABLE_SETTINGS = ("max_generations", "min_progress", "min_progress_samples", "window_size",
                      "flat_fitness_epsilon", "target_fitness", "max_errors", "min_improvement_for_file_output",
                      "max_generations_without_file_output", "log_level", "show_optimization_time",
                      "output_objective_result_files")


def is_resumable(override: str) -> bool:
    """Whether ``key.path=value`` sets one of the optimizer's RESUMABLE_SETTINGS (``CmaOptimizer.max_generations``)."""
    parts = override.split("=", 1)[0].strip().split(".")
    return len(parts) == 2 and parts[1] in RESUMABLE_SETTINGS


def check_resume_overrides(folder: Path, overrides: list[str]) -> None:
    """Refuse an override that a resumed run could not honour (anything but RESUMABLE_SETTINGS of the optimizer):
    the simulations read the folder's config.scone, so such a change would otherwise be silently ignored."""
    for item in overrides:
        if is_resumable(item):
            continue
        raise SconeError(
            f"override {item!r}: a resumed run keeps the objective, parameters and CMA-ES settings it started with "
            f"({folder / 'config.scone'}); on --resume only the optimizer's stop conditions and output settings "
            f"can change ({', '.join(RESUMABLE_SETTINGS)})",
            hint="to change it, start a new run with the override, initialised from this run's best .par "
                 "(an init { file = ... } block in the optimizer)")
