"""Where the runs of a sweep execute: a local process pool (the default) or a Ray cluster (the ``ray`` extra).

Both run each sweep run (all its rounds) as one task, ``threads_per_run`` simulation threads each, and never more
tasks at once than the cores they were given allow: the local pool has ``cores // threads_per_run`` worker
processes; on Ray each task asks for ``threads_per_run`` CPUs, so the cluster's scheduler keeps concurrent runs x
threads within its CPUs. Worker processes are long-lived: numba's kernels are compiled (or loaded from its cache)
once per worker, not once per run. A task that raises is retried up to ``retries`` times and then reported to the
caller as failed with its message; none is dropped.
"""
from __future__ import annotations

import dataclasses
import multiprocessing
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path

from scone_py.core.environment import available_cores
from scone_py.core.errors import SconeError


class LocalBackend:
    """A pool of ``cores // threads_per_run`` worker processes (spawned: no state shared with the caller); with one
    worker the runs execute in this process, one after the other. A run given alone (a chain's level) simulates on
    all the cores, not on ``threads_per_run``, and in a pool each generation takes the cores of the runs that have
    finished (scone_py.optim.cores: the last runs of a round speed up): its batch is split over more threads, each
    simulation's numbers the same (MuJoCo's batch steps every simulation on its own)."""

    def __init__(self, cores: int, threads_per_run: int, log=print):
        self.cores = max(1, cores)
        self.jobs = max(1, cores // max(1, threads_per_run))
        if threads_per_run > cores:
            log(f"threads_per_run {threads_per_run} is more than the {cores} cores given: one run at a time")
        self.log = log

    def run_all(self, task, spec, runs: list, runs_dir: Path, retries: int, done) -> None:
        """task(spec, run, runs_dir) -> summary row, for every run (failed ones retried); done(run, row,
        error, attempt) after each."""
        if self.jobs == 1 or len(runs) <= 1:
            if len(runs) == 1 and self.cores > spec.threads_per_run:
                spec = dataclasses.replace(spec, threads_per_run=self.cores)
            for run in runs:
                for attempt in range(1, retries + 2):
                    try:
                        row = task(spec, run, runs_dir)
                    except RuntimeError as e:
                        if attempt <= retries:
                            self.log(f"run {run.id} failed ({e}); retrying")
                            continue
                        done(run, None, str(e), attempt)
                        break
                    done(run, row, None, attempt)
                    break
            return
        ctx = multiprocessing.get_context("spawn")
        active = ctx.Value("i", 0)  # the runs under way: their generations share the cores of those finished
        with ProcessPoolExecutor(max_workers=min(self.jobs, len(runs)), mp_context=ctx, initializer=_share_cores,
                                 initargs=(active, self.cores)) as pool:
            pending = {pool.submit(_counted, task, spec, run, runs_dir): (run, 1) for run in runs}
            try:
                while pending:
                    finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                    for fut in finished:
                        run, attempt = pending.pop(fut)
                        try:
                            row = fut.result()
                        except Exception as e:  # the worker's RuntimeError, or a worker that died
                            if attempt <= retries:
                                self.log(f"run {run.id} failed ({e}); retrying")
                                pending[pool.submit(_counted, task, spec, run, runs_dir)] = (run, attempt + 1)
                                continue
                            done(run, None, str(e), attempt)
                            continue
                        done(run, row, None, attempt)
            except KeyboardInterrupt:
                pool.shutdown(wait=False, cancel_futures=True)
                raise

    def close(self) -> None:
        pass


def _share_cores(active, cores: int) -> None:
    """A pool worker's start: its optimisations' generations take their threads from the pool's cores
    (scone_py.optim.cores), so that the cores of finished runs go to the runs still under way; it waits for its
    first run as between runs (idle_in_pool)."""
    from scone_py.optim import cores as share
    from scone_py.studies.provenance import _loaded_code

    share.SHARE = share.CoreShare(active, cores)
    _loaded_code()  # the commit this worker's code comes from, read at its start (provenance.source_commit)
    idle_in_pool()


def idle_in_pool() -> None:
    """A pool worker between runs ignores Ctrl-C and a SIGTERM ends it as by default: the sweep's own process ends
    the pool, without a traceback from each idle worker (a busy worker saves its round: sweep.execute_run sets its
    handlers for the run and calls this after it). Nothing changes outside a pool worker's main thread."""
    import signal
    import threading

    from scone_py.core.signals import drop_redelivery

    if multiprocessing.parent_process() is not None and threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        drop_redelivery()


def _counted(task, spec, run, runs_dir):
    """task(spec, run, runs_dir), counted among the pool's running optimisations while it runs."""
    from scone_py.optim import cores as share

    if share.SHARE is None:
        return task(spec, run, runs_dir)
    with share.SHARE.running():
        return task(spec, run, runs_dir)


class RayBackend:
    """Each run a Ray task asking for ``threads_per_run`` CPUs; ``address`` joins a running cluster (``auto``, or
    ``ray://host:10001``), none starts a local one with ``cores`` CPUs."""

    def __init__(self, cores: int, threads_per_run: int, address: str | None = None, log=print):
        try:
            import ray
        except ImportError:
            raise SconeError("the ray backend needs Ray", None, 'install it with: pip install "scone-py[ray]"') \
                from None
        self.ray = ray
        self.started = not ray.is_initialized()
        if self.started:
            kw = {"address": address} if address else {"num_cpus": cores}
            ray.init(include_dashboard=False, log_to_driver=False, **kw)
        self.threads_per_run = threads_per_run
        total = int(ray.cluster_resources().get("CPU", 0))
        log(f"ray cluster with {total} CPUs: up to {max(1, total // max(1, threads_per_run))} runs at once")
        self.log = log

    def run_all(self, task, spec, runs: list, runs_dir: Path, retries: int, done) -> None:
        """task(spec, run, runs_dir) -> summary row, for every run (failed ones retried); done(run, row,
        error, attempt) after each."""
        ray = self.ray
        remote = ray.remote(num_cpus=self.threads_per_run, max_retries=0)(task)
        pending = {remote.remote(spec, run, str(runs_dir)): (run, 1) for run in runs}
        try:
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1)
                for ref in ready:
                    run, attempt = pending.pop(ref)
                    try:
                        row = ray.get(ref)
                    except Exception as e:  # RayTaskError wrapping the worker's error, or a lost worker
                        message = str(getattr(e, "cause", None) or e).strip().splitlines()[-1]
                        if attempt <= retries:
                            self.log(f"run {run.id} failed ({message}); retrying")
                            pending[remote.remote(spec, run, str(runs_dir))] = (run, attempt + 1)
                            continue
                        done(run, None, message, attempt)
                        continue
                    done(run, row, None, attempt)
        except KeyboardInterrupt:
            for ref in pending:
                ray.cancel(ref, force=True)
            raise

    def close(self) -> None:
        if self.started:
            self.ray.shutdown()


def make_backend(name: str, cores: int = 0, threads_per_run: int = 1, address: str | None = None, log=print):
    cores = cores or default_cores()
    if name == "local":
        return LocalBackend(cores, threads_per_run, log)
    if name == "ray":
        return RayBackend(cores, threads_per_run, address, log)
    raise SconeError(f"unknown backend '{name}'", None, "use --backend local or --backend ray")


default_cores = available_cores  #: the cores this process may use
