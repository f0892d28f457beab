"""Two processes sharing the compiling of a fresh kernel cache.

On a fresh numba cache a command that simulates compiles its kernels in series; on two cores a helper process
(``scone_py.plant.callback.compile_in_background``) compiles the MuJoCo callback meanwhile and is then idle. The
command's last and largest compiles (the control step's kernels: issue 24, docs/performance.md "Cold start") have
argument types that only the built simulation knows, so the command hands them to the helper as a *plan*: a list of
units, each a numba dispatcher with its signature or a generated module's source. The two work the list from its two
ends; each unit is claimed by creating a marker file exclusively, so that one process compiles it and the other
loads it from numba's disk cache afterwards. The command then waits for the helper to end.

The plan and its markers live in the numba cache folder's ``compile_plans`` subfolder, named by the helper's
process id. A helper that is offered no plan ends once the command says so (:func:`decline`), or when its parent
ends, or after :data:`HELPER_WAIT` seconds.
"""
from __future__ import annotations

import os
import pickle
import tempfile
import time
from pathlib import Path

#: how long a helper waits for its command's plan once its own compile is done [s]
HELPER_WAIT = 180.0
_POLL = 0.05  #: how often a waiting process looks again [s]


def _folder() -> Path:
    base = Path(os.environ.get("NUMBA_CACHE_DIR") or tempfile.gettempdir()) / "compile_plans"
    base.mkdir(parents=True, exist_ok=True)
    return base


def _plan_path(helper_pid: int) -> Path:
    return _folder() / f"plan-{helper_pid}.pkl"


def _claim(helper_pid: int, index: int) -> bool:
    """Whether this process is the first to claim unit ``index`` of the plan (an exclusively created marker)."""
    try:
        os.close(os.open(_folder() / f"plan-{helper_pid}.{index}", os.O_CREAT | os.O_EXCL | os.O_WRONLY))
    except FileExistsError:
        return False
    return True


def _write_plan(helper_pid: int, units: list) -> None:
    path = _plan_path(helper_pid)
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    tmp.write_bytes(pickle.dumps(units))
    os.replace(tmp, path)  # the helper reads a whole plan or none


def _clean(helper_pid: int) -> None:
    for p in _folder().glob(f"plan-{helper_pid}.*"):
        try:
            p.unlink()
        except OSError:
            pass


def kernel_unit(kernel, signature: tuple) -> tuple:
    """A plan's unit: the numba dispatcher ``kernel`` (importable by its module and name) for ``signature`` (numba
    types, as ``typeof`` gives them)."""
    return ("kernel", kernel.__module__, kernel.__name__, tuple(signature))


def generated_unit(folder: str, name: str, source: str, attribute: str) -> tuple:
    """A plan's unit: a generated module (scone_py.core.generated) whose import compiles ``attribute`` (a cfunc)."""
    return ("generated", folder, name, source, attribute)


def compile_unit(unit: tuple) -> None:
    """Compile (or load from the disk cache) one unit in this process."""
    if unit[0] == "kernel":
        import importlib

        _, module, name, signature = unit
        getattr(importlib.import_module(module), name).compile(signature)
    else:
        from scone_py.core.generated import import_generated

        _, folder, name, source, attribute = unit
        getattr(import_generated(folder, name, source), attribute)


def share(helper, units: list) -> bool:
    """In the command: compile ``units`` together with the running helper process ``helper`` (a ``Popen``): this
    process from the front of the list, the helper from the back, then wait for the helper to end. Returns False
    (nothing done) where there is no running helper. The caller then loads every unit as usual, from numba's cache
    where the helper compiled it."""
    if helper is None or helper.poll() is not None:
        return False
    _write_plan(helper.pid, list(units))
    try:
        for i, unit in enumerate(units):
            if helper.poll() is not None or not _claim(helper.pid, i):
                break  # the helper has it and every unit after it (or has ended: the caller compiles the rest)
            compile_unit(unit)
        helper.wait()
    finally:
        _clean(helper.pid)
    return True


def decline(helper) -> None:
    """In the command: tell a waiting helper that no plan comes (it ends after its own compile)."""
    if helper is not None and helper.poll() is None and not _plan_path(helper.pid).exists():
        _write_plan(helper.pid, [])


def follow(parent: int | None = None, wait: float = HELPER_WAIT) -> int:
    """In the helper, after its own compile: wait for the parent command's plan and compile its units from the back
    until one is claimed already. ``parent``: the command's process id (by default this process's parent now; a
    helper whose command has ended stops waiting). Returns the number of units compiled here."""
    parent, me = parent or os.getppid(), os.getpid()
    path = _plan_path(me)
    end = time.monotonic() + wait
    while not path.exists():
        if os.getppid() != parent or time.monotonic() > end:
            return 0
        time.sleep(_POLL)
    units = pickle.loads(path.read_bytes())
    if not units:  # declined: the command cleans nothing up after this
        _clean(me)
        return 0
    done = 0
    for i in range(len(units) - 1, -1, -1):
        if not _claim(me, i):
            break
        compile_unit(units[i])
        done += 1
    return done
