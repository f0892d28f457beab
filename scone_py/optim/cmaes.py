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

from scone_py.dsl.writer import to_zml
from scone_py.errors import SconeError
from scone_py.optim.parfile import ParEntry, fmt8, format_par, rounded, write_atomic
from scone_py.scenario import Scenario, load_scenario

HISTORY_HEADER = "generation\tbest_fitness\tmedian_fitness\tpredicted_fitness\tfitness_progress\n"


def reflect(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """SCONE's boundary transformer: a triangle wave mapping every value into [lo, hi]."""
    width = hi - lo
    out = np.abs(np.mod(x - hi, 2 * width) - width) + lo
    inside = (x >= lo) & (x <= hi)
    return np.where(inside, x, out)


def signature(sc: Scenario) -> str:
    opt = sc.optimizer
    objective = opt.children[0]
    model = next(c for c in objective.children if c.category == "Model")
    controller = next((c for c in objective.children if c.category == "Controller"), None)
    parts = [Path(model.values["model_file"]).stem]
    if controller is not None and controller.values.get("signature_postfix"):
        parts.append(controller.values["signature_postfix"])
    parts.append("D%.0f" % objective.values["max_duration"])
    if opt.values.get("random_seed", 123) != 123:
        parts.append(f"R{opt.values['random_seed']}")
    auto = opt.values.get("signature") or ".".join(parts)
    prefix = opt.values.get("signature_prefix") or ""
    prefix = prefix.replace("DATE_TIME", datetime.now().strftime("%y%m%d.%H%M%S"))
    postfix = objective.values.get("signature_postfix") or ""
    return ".".join(p for p in (prefix, auto, postfix, opt.values.get("signature_postfix") or "") if p)


def _copy_resources(sc: Scenario, folder: Path) -> None:
    objective = sc.optimizer.children[0]
    model = next(c for c in objective.children if c.category == "Model")
    files = [model.values["model_file"], model.values.get("state_init_file")]
    files += [r.file for r in getattr(sc.optimizer, "init_results", [])]
    for f in files:
        if f:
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


def _par_entries(sc: Scenario, best: np.ndarray, mean: np.ndarray, std: np.ndarray) -> list[ParEntry]:
    return [ParEntry(p.name, float(b), float(m), float(s)) for p, b, m, s in zip(sc.params, best, mean, std)]


def optimize(scenario_file: str | Path, overrides: list[str] | None = None, output_root: str | Path | None = None,
             jobs: int = 0, resume: str | Path | None = None, log=print) -> Path:
    """Run CMA-ES on a scenario; returns the results folder."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pycma warns when matplotlib is absent; scone-py does not plot with it
        import cma

    from scone_py.simulation import BatchSimulation

    resume_folder = Path(resume) if resume else None
    if resume_folder is not None:
        scenario_file = resume_folder / "config.scone"
    sc = load_scenario(scenario_file, overrides=overrides)
    opt = sc.optimizer
    if opt is None or opt.type_name not in ("CmaOptimizer", "CmaOptimizerSpot"):
        raise SconeError(f"{Path(scenario_file).name}: scone-py optimises CmaOptimizer scenarios", None)
    v = opt.values
    n = len(sc.params)
    if n == 0:
        raise SconeError("the scenario has no free parameters to optimise")
    mean = np.array([p.mean for p in sc.params])
    std = np.array([p.std for p in sc.params])
    lo = np.array([p.min for p in sc.params])
    hi = np.array([p.max for p in sc.params])
    lam = int(v["lambda"]) or 4 + int(math.floor(3 * math.log(n)))
    sigma0 = math.sqrt(float(np.mean(std ** 2)))
    seed = int(v["random_seed"])
    threads = jobs or os.cpu_count() or 1
    if resume_folder is not None:
        folder = resume_folder
        with open(folder / "optimizer.state", "rb") as f:
            state: OptimizerState = pickle.load(f)
    else:
        root = Path(output_root) if output_root else Path(v.get("output_root") or "results")
        folder = make_folder(root, signature(sc))
        write_atomic(folder / "config.scone", to_zml(sc.root))
        _copy_resources(sc, folder)
        es = cma.CMAEvolutionStrategy(mean, sigma0, {
            "CMA_stds": std / sigma0, "popsize": lam, "seed": seed if seed > 0 else 0, "CMA_active": False,
            "verbose": -9, "tolx": 0, "tolfun": 0, "tolfunhist": 0, "tolstagnation": 10 ** 9, "tolflatfitness": 10 ** 9,
            "maxiter": 10 ** 9})
        state = OptimizerState(es)
        write_atomic(folder / "history.txt", HISTORY_HEADER)
    config = folder / "config.scone"
    max_gen = int(v["max_generations"])
    flat_eps = float(v["flat_fitness_epsilon"])
    target = v.get("target_fitness")
    started = time.perf_counter()
    while state.generation < max_gen:
        es = state.es
        X = np.array(es.ask())
        Xe = np.array([[rounded(x) for x in row] for row in reflect(X, lo, hi)])
        values = [dict(zip((p.name for p in sc.params), row)) for row in Xe]
        sim = BatchSimulation(config, values, nthread=threads)
        sim.run()
        f = sim.fitness()
        f = np.where(np.isfinite(f), f, 1e12)
        es.tell(list(X), list(f))
        g = state.generation
        best_i = int(np.argmin(f))
        gen_best, gen_median = float(f[best_i]), float(np.median(f))
        state.history.append((g, gen_best, gen_median))
        with open(folder / "history.txt", "a") as hf:
            hf.write(f"{g}\t{gen_best!r}\t{gen_median!r}\t{gen_best!r}\t0\n")
        if gen_best < state.best:
            state.best, state.best_x = gen_best, Xe[best_i].tolist()
            dist_mean = reflect(np.array(es.mean), lo, hi)
            dist_std = np.asarray(es.stds)
            name = "%04d_%.3f_%.3f.par" % (g, min(gen_median, 999999.999), min(gen_best, 999999.999))
            write_atomic(folder / name, format_par(_par_entries(sc, Xe[best_i], dist_mean, dist_std)))
            state.recent_files.append(name)
        log(f"generation {g}: best {gen_best:.4f} median {gen_median:.4f} (all-time best {state.best:.4f}, "
            f"{time.perf_counter() - started:.1f} s)")
        state.generation += 1
        tmp = folder / "optimizer.state.tmp"
        with open(tmp, "wb") as sf:
            pickle.dump(state, sf)
        os.replace(tmp, folder / "optimizer.state")
        if g >= 1 and float(np.max(f) - np.min(f)) < flat_eps:
            log("stopped: flat fitness")
            break
        if target is not None and state.best <= float(target):
            log("stopped: target fitness reached")
            break
    return folder
