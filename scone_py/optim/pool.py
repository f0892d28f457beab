"""``CmaPoolOptimizer``: several CMA-ES runs with consecutive seeds, the most promising stepped first (spot's
``optimizer_pool``, SCONE's ``CmaPoolOptimizer.cpp``).

Each run is a full ``CmaOptimizer`` with ``random_seed + i`` writing its own results folder inside the pool's
folder (``<signature>.R<seed>``). At each pool step, unless steps are still queued, the first
``active_optimizations`` runs that have not stopped are ranked by their predicted fitness ``prediction_look_ahead``
generations ahead (from generation ``prediction_start`` on; before that they come first); runs are queued in that
order until ``concurrent_optimizations`` are queued and the next one predicts worse. Up to
``concurrent_optimizations`` queued runs then take one generation each, simulated together in one batch. With
``use_predicted_fitness_stop_condition`` (SCONE's default) a run stops once its prediction is no better than the
pool's best (from generation ``prediction_start`` on). The pool stops when every run has stopped. The pool folder
holds ``config.scone``, the resources, ``optimization.log``, ``pool_history.txt`` (step, pool best, the runs
stepped) and a ``.par`` for every new pool best (named after the
pool step, the run generation's median and best).
"""
from __future__ import annotations

import math
import os
import pickle
import shutil
from contextlib import ExitStack
from pathlib import Path

from scone_py.core.errors import SconeError
from scone_py.core.parfile import write_atomic
from scone_py.optim.cmaes import (
    CmaRun,
    OptimizationResult,
    OptimizerState,
    RunLog,
    evaluate_population,
    save_state,
    signature,
    start_folder,
)
from scone_py.optim.cores import threads_now
from scone_py.optim.lock import FolderLock
from scone_py.scenario.load import Scenario, load_scenario


def schedule(predictions: list[float], stopped: list[bool], concurrent: int) -> list[int]:
    """The order in which runs are queued (spot's optimizer_pool): by prediction, best first, stopping at a stopped
    run or once ``concurrent`` are queued and the next prediction differs."""
    order = sorted(range(len(predictions)), key=lambda i: predictions[i])  # stable: ties keep the seed order
    queue: list[int] = []
    for k, i in enumerate(order):
        if stopped[i]:
            break
        queue.append(i)
        if k < len(order) - 1 and predictions[i] != predictions[order[k + 1]] and len(queue) >= concurrent:
            break
    return queue


def stop_if_predicted_worse(run: CmaRun, pool_best: float, start: int, look_ahead: int) -> None:
    """spot's predicted-fitness stop condition: from generation ``start`` on, a run whose fitness predicted
    ``look_ahead`` generations ahead is not better than the pool's best so far stops. The pool tests it whenever it
    chooses which runs to step next, against its best at that time (as spot's pool does)."""
    if run.stopped or run.state.generation < start:
        return
    predicted = run.predicted_fitness(look_ahead)
    if not predicted < pool_best:
        run.state.stop_reason = f"predicted fitness {predicted:.6g} is not better than the pool's best {pool_best:.6g}"
        save_state(run.folder, run.state)


def _int_or(v, key: str, default: int) -> int:
    return int(getattr(v, key)) if getattr(v, key) is not None else default


def optimize_pool(scenario_file, overrides=None, output_root=None, jobs: int = 0, resume=None, log=print,
                  on_generation=None, sc: Scenario | None = None) -> OptimizationResult:
    """Run a CmaPoolOptimizer scenario (or resume its folder); returns the pool's result (best over the runs)."""
    if sc is None:
        sc = load_scenario(scenario_file, overrides=overrides)
    v = sc.optimizer.settings
    measure = next((c for c in sc.objective.children if c.category == "Measure"), None)
    if measure is not None and not measure.settings.minimize:
        raise SconeError("a CmaPoolOptimizer of a maximised objective is not runnable in scone-py yet (its pool "
                         "compares runs by lower fitness)", measure.node.key_loc,
                         "use CmaOptimizer, which maximises a measure with minimize = 0")
    n_runs = int(v.optimizations)
    if n_runs < 1:
        raise SconeError("CmaPoolOptimizer needs optimizations >= 1", sc.optimizer.child_node("optimizations").loc)
    active = int(v.active_optimizations)
    concurrent = max(1, int(v.concurrent_optimizations))
    window = _int_or(v, "prediction_window", int(v.window_size))
    start = _int_or(v, "prediction_start", window)
    look_ahead = _int_or(v, "prediction_look_ahead", window)
    seed0 = int(v.random_seed)
    predicted_stop = bool(v.use_predicted_fitness_stop_condition)
    threads = jobs or os.cpu_count() or 1
    name = Path(scenario_file).name
    sub_log = lambda msg: None  # the runs log to their own optimization.log only (SCONE: "children don't log")
    with ExitStack() as held:
        if resume is not None:
            folder = Path(resume)
            held.enter_context(FolderLock(folder))  # released however the pool ends
            with open(folder / "pool.state", "rb") as f:
                pool = pickle.load(f)
            out = RunLog(folder, log)
            runs = []
            for i, sub in enumerate(pool["runs"]):
                with open(folder / sub / "optimizer.state", "rb") as f:
                    state: OptimizerState = pickle.load(f)
                runs.append(CmaRun(sc, folder / sub, seed0 + i, sub_log, state, name))
            out(f"resuming the pool at step {pool['step']}")
        else:
            root = Path(output_root) if output_root else Path(v.output_root or "results")
            folder = start_folder(sc, root, signature(sc, seed=123))
            held.enter_context(FolderLock(folder))  # released however the pool ends
            out = RunLog(folder, log)
            runs = []
            for i in range(n_runs):
                sub = start_folder(sc, folder, signature(sc, seed=seed0 + i))
                runs.append(CmaRun(sc, sub, seed0 + i, sub_log, None, name))
            pool = {"runs": [r.folder.name for r in runs], "queue": [], "step": 0, "best": math.inf, "best_run": -1}
            write_atomic(folder / "pool_history.txt", "step\tbest_fitness\truns\n")
            out(f"optimizing {name} with a pool of {n_runs} CMA-ES runs (seeds {seed0}-{seed0 + n_runs - 1}), "
                f"{concurrent} at a time; results in {folder}")
        config = folder / "config.scone"
        try:
            while not all(r.stopped for r in runs):
                if not pool["queue"]:
                    if predicted_stop:
                        for r in runs:
                            stop_if_predicted_worse(r, pool["best"], start, look_ahead)
                        if all(r.stopped for r in runs):
                            break
                    preds, count = [], 0
                    for r in runs:
                        if count < active and not r.stopped:
                            preds.append(r.predicted_fitness(look_ahead) if r.state.generation >= start else -math.inf)
                            count += 1
                        else:
                            preds.append(math.inf)
                    pool["queue"] = schedule(preds, [r.stopped for r in runs], concurrent)
                    if not pool["queue"]:
                        break
                stepping = [i for i in pool["queue"][:concurrent] if not runs[i].stopped]
                pool["queue"] = pool["queue"][concurrent:]
                populations = [runs[i].ask() for i in stepping]
                f, errors = evaluate_population(config, [x for pop in populations for x in pop], threads_now(threads))
                k = 0
                for i, pop in zip(stepping, populations):
                    run = runs[i]
                    run.tell(f[k:k + len(pop)], errors[k:k + len(pop)])
                    k += len(pop)
                    if run.error:
                        out(f"run {run.folder.name} stopped with an error: {run.state.stop_reason}")
                    elif run.stopped:
                        out(f"run {run.folder.name} stopped: {run.state.stop_reason}")
                    if run.state.best < pool["best"]:
                        pool["best"], pool["best_run"] = run.state.best, i
                        _copy_best(folder, run, pool["step"])
                write_atomic(folder / "pool_history.txt", (folder / "pool_history.txt").read_text()
                             + f"{pool['step']}\t{pool['best']!r}\t{','.join(runs[i].folder.name for i in stepping)}\n")
                out(f"step {pool['step']}: " + "; ".join(
                    f"{runs[i].folder.name} gen {runs[i].state.generation - 1} best {runs[i].state.best:.4f}"
                    for i in stepping) + f" (pool best {pool['best']:.4f})", echo=on_generation is None)
                if on_generation is not None:
                    gens = sum(r.state.generation for r in runs)
                    on_generation({"generation": pool["step"], "best": pool["best"], "median": pool["best"],
                                   "all_time_best": pool["best"], "progress": 0.0, "evaluations_per_second": 0.0,
                                   "elapsed": 0.0, "max_generations": gens})
                pool["step"] += 1
                tmp = folder / "pool.state.tmp"
                with open(tmp, "wb") as sf:
                    pickle.dump(pool, sf)
                os.replace(tmp, folder / "pool.state")
        except KeyboardInterrupt:
            out(f"interrupted at pool step {pool['step']}; continue with: scone-py optimize --resume \"{folder}\"")
            return OptimizationResult(folder, "interrupted", pool["step"], pool["best"])
        errors_only = all(r.error for r in runs)
        reason = "all optimizations have ended"
        out(("stopped with an error: every run failed" if errors_only else "stopped: ") + reason)
        return OptimizationResult(folder, reason, pool["step"], pool["best"], error=errors_only)


def _copy_best(folder: Path, run: CmaRun, step: int) -> None:
    """Copy the run's newest .par into the pool folder, named after the pool step."""
    pars = sorted(run.folder.glob("*.par"))
    if not pars:
        return
    newest = pars[-1]
    _, median, best = newest.stem.split("_")
    shutil.copy2(newest, folder / f"{step:04d}_{median}_{best}.par")
