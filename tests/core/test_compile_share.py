"""Two processes sharing a fresh cache's compiling (scone_py.core.compile_share): each unit is compiled by one of
them, the command from the front of the plan, the helper from the back; a declined helper ends at once."""
from __future__ import annotations

import os
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest
from numba import types

import scone_py  # noqa: F401  (numba's cache folder set first)
from scone_py.core import compile_share

KERNELS = 6


@pytest.fixture()
def kernel_module(tmp_path, monkeypatch):
    """A module of four cached njit kernels under a fresh name (nothing of it in numba's cache yet)."""
    name = f"share_kernels_{uuid.uuid4().hex[:12]}"
    body = "".join(f"@njit(cache=True)\ndef k{i}(x):\n    s = 0\n    for j in range(x):\n        s += j % {i + 2}\n"
                   f"    return x * {i + 2} + {i} + 0 * s\n\n\n" for i in range(KERNELS))
    (tmp_path / f"{name}.py").write_text("from numba import njit\n\n\n" + body)
    monkeypatch.syspath_prepend(str(tmp_path))
    yield name, tmp_path
    sys.modules.pop(name, None)


def start_helper(folder: Path) -> subprocess.Popen:
    """A helper as compile_in_background starts one, without the callback: it follows this process's plan."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(folder), os.environ.get("PYTHONPATH", "")]))
    return subprocess.Popen([sys.executable, "-c", "from scone_py.core.compile_share import follow; follow()"],
                            env=env)


def cache_index(folder_name: str, kernel: str) -> list[Path]:
    cache = Path(os.environ["NUMBA_CACHE_DIR"])
    return [p for p in cache.rglob(f"*{folder_name}*.nbi") if f".{kernel}-" in p.name]


def test_each_unit_is_compiled_by_one_process_from_its_end_of_the_plan(kernel_module):
    import importlib

    name, folder = kernel_module
    module = importlib.import_module(name)
    units = [compile_share.kernel_unit(getattr(module, f"k{i}"), (types.int64,)) for i in range(KERNELS)]
    helper = start_helper(folder)
    time.sleep(2.0)  # the helper is up and waiting: the plan is found by a waiting helper, as after its callback
    assert compile_share.share(helper, units)
    assert helper.returncode == 0
    compiled_here = [(types.int64,) in getattr(module, f"k{i}").overloads for i in range(KERNELS)]
    assert compiled_here[0] and not compiled_here[-1]  # the front here, the back in the helper
    assert compiled_here == sorted(compiled_here, reverse=True)  # one split point, no unit compiled twice here
    for i in range(KERNELS):  # every unit is in the disk cache, wherever it was compiled
        assert cache_index(name, f"k{i}"), f"k{i} not cached"
    assert not list(compile_share._folder().glob(f"plan-{helper.pid}.*"))  # plan and markers cleaned up
    assert module.k5(5) == 5 * 7 + 5  # a unit the helper compiled loads and runs here


def test_a_declined_helper_ends_without_waiting_for_a_plan(kernel_module):
    _, folder = kernel_module
    helper = start_helper(folder)
    time.sleep(1.0)
    start = time.monotonic()
    compile_share.decline(helper)
    helper.wait(timeout=30)
    assert time.monotonic() - start < 10  # not HELPER_WAIT (180 s)
    assert helper.returncode == 0
    assert not list(compile_share._folder().glob(f"plan-{helper.pid}.*"))


def _running(pid: int) -> bool:
    """Whether the process runs (an ended one that nobody has reaped yet, a zombie, does not)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    if not Path("/proc").is_dir():
        return True  # no process table to read: os.kill found it
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False  # it ended meanwhile


def test_a_helper_whose_command_has_ended_stops_waiting(tmp_path):
    """A helper started by a command that then ends (an error, Ctrl-C) does not wait HELPER_WAIT for its plan."""
    code = ("import os, subprocess, sys, time; "
            "p = subprocess.Popen([sys.executable, '-c', 'import time, sys; "
            "from scone_py.core.compile_share import follow; time.sleep(0.5); "
            "t = time.monotonic(); follow(int(sys.argv[1])); print(round(time.monotonic() - t, 1))', "
            "str(os.getpid())]); print(p.pid, flush=True)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60)
    helper = int(out.stdout.split()[0])
    start = time.monotonic()
    while time.monotonic() - start < 30:  # the orphaned helper ends within a poll of its parent's end
        if not _running(helper):
            break
        time.sleep(0.1)
    else:
        pytest.fail("the helper is still waiting 30 s after its command ended")


def test_no_sharing_without_a_running_helper(kernel_module):
    import importlib

    name, folder = kernel_module
    module = importlib.import_module(name)
    assert not compile_share.share(None, [compile_share.kernel_unit(module.k0, (types.int64,))])
    ended = subprocess.Popen([sys.executable, "-c", "pass"])
    ended.wait()
    assert not compile_share.share(ended, [compile_share.kernel_unit(module.k0, (types.int64,))])
    assert (types.int64,) not in module.k0.overloads  # nothing compiled: the caller compiles as usual


@pytest.mark.parametrize("contents, fresh", [(False, True), (True, False)])
def test_a_users_numba_cache_folder_is_fresh_where_it_holds_nothing(tmp_path, contents, fresh):
    """With NUMBA_CACHE_DIR set, the commands still say that they compile (and start the helper) on an empty one."""
    if contents:
        (tmp_path / "something.nbi").write_bytes(b"")
    out = subprocess.run([sys.executable, "-c", "import scone_py; print(scone_py.NUMBA_CACHE['fresh'])"],
                         env=dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path)), capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == str(fresh)
