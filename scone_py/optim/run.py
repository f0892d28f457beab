"""Running an optimisation: ``optimize`` starts (or resumes) a ``CmaOptimizer`` run or a ``CmaPoolOptimizer``
pool on a scenario and returns when a stop condition holds or the user interrupts it."""
from __future__ import annotations

import os
import pickle
import shutil
from pathlib import Path

from scone_py.core.errors import SconeError
from scone_py.optim import cmaes
from scone_py.optim.cmaes import (
    CmaRun,
    OptimizationResult,
    OptimizerState,
    check_resume_overrides,
    signature,
    start_folder,
)
from scone_py.optim.cores import threads_now
from scone_py.optim.lock import FolderLock
from scone_py.optim.pool import optimize_pool
from scone_py.scenario.load import load_scenario


def optimize(scenario_file: str | Path | None, overrides: list[str] | None = None,
             output_root: str | Path | None = None, jobs: int = 0, resume: str | Path | None = None, log=print,
             on_generation=None) -> OptimizationResult:
    """Run CMA-ES on a scenario (or continue the run in folder ``resume``) until a stop condition holds.

    ``log(msg)`` receives progress messages; ``on_generation(info)``, if given, a dict per generation with
    ``generation``, ``best``, ``median``, ``all_time_best``, ``progress``, ``evaluations_per_second``, ``elapsed`` and
    ``max_generations``. Ctrl-C stops after saving the last completed generation (resume with ``resume=folder``).
    A ``CmaPoolOptimizer`` scenario runs ``optimize_pool``.
    """
    resume_folder = Path(resume) if resume else None
    if resume_folder is not None:
        check_resume_overrides(resume_folder, overrides or [])
        if (resume_folder / "pool.state").is_file():
            return optimize_pool(resume_folder / "config.scone", overrides, None, jobs, resume_folder, log,
                                 on_generation)
        if not (resume_folder / "optimizer.state").is_file():
            raise SconeError(f"{resume_folder} holds no optimizer.state to resume from", None,
                             "pass a results folder written by scone-py optimize")
        scenario_file = resume_folder / "config.scone"
    sc = load_scenario(scenario_file, overrides=overrides)
    for w in sc.warnings:
        log(f"warning: {w}")
    opt = sc.optimizer
    if opt is not None and opt.type_name == "CmaPoolOptimizer":
        return optimize_pool(scenario_file, overrides, output_root, jobs, None, log, on_generation, sc=sc)
    if opt is None or opt.type_name not in ("CmaOptimizer", "CmaOptimizerSpot"):
        raise SconeError(f"{Path(scenario_file).name}: scone-py optimises CmaOptimizer and CmaPoolOptimizer "
                         "scenarios", None)
    threads = jobs or os.cpu_count() or 1
    if resume_folder is not None:
        folder = resume_folder
    else:
        root = Path(output_root) if output_root else Path(opt.settings.output_root or "results")
        folder = start_folder(sc, root, signature(sc))
    with FolderLock(folder):  # before reading the state another process may be writing
        state: OptimizerState | None = None
        if resume_folder is not None:
            with open(folder / "optimizer.state", "rb") as f:
                state = pickle.load(f)
        return _run(sc, folder, state, scenario_file, threads, log, on_generation, new=resume_folder is None)


def _run(sc, folder: Path, state, scenario_file, threads: int, log, on_generation, new: bool) -> OptimizationResult:
    """The generations of one run in its (locked) folder. A new run that fails before its first generation is
    written leaves no folder behind."""
    try:
        run = CmaRun(sc, folder, int(sc.optimizer.settings.random_seed), log, state, Path(scenario_file).name)
        config = folder / "config.scone"
        while not run.stopped:
            values = run.ask()
            f, errors = cmaes.evaluate_population(config, values, threads_now(threads))
            run.tell(f, errors, on_generation)
    except KeyboardInterrupt:
        run.out(f"interrupted during generation {run.state.generation}; continue with: scone-py optimize "
                f"--resume \"{folder}\"")
        return OptimizationResult(folder, "interrupted", run.state.generation, run.state.best, error=False)
    except Exception:
        if new and (state is None) and not _has_generations(folder):
            shutil.rmtree(folder, ignore_errors=True)
        raise
    run.out(("stopped with an error: " if run.error else "stopped: ") + run.state.stop_reason)
    return run.result()


def _has_generations(folder: Path) -> bool:
    """Whether the folder's history.txt has a generation's row."""
    try:
        return len((folder / "history.txt").read_text().splitlines()) > 1
    except OSError:
        return False
