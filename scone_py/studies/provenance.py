"""What a sweep's runs were computed with: the scone-py commit the process's code was loaded from, whether the
package's own files differed from it, the version and the numeric environment (``source_commit``, written into
each round's provenance.json by ``scone_py.studies.sweep``; read once per process by the sweep and by each pool
worker, ``scone_py.studies.backends``)."""
from __future__ import annotations

import functools
from pathlib import Path

#: the paths whose changes change what a run computes: the package and its grammar (a study's own files, its
#: scenario and sweep file, are copied into each results folder as config.scone, and a sweep's manifest and runs
#: are written by the sweep itself while it runs)
CODE_PATHS = ("scone_py", "grammar", "pyproject.toml")


def code_state(root: Path) -> tuple[str | None, bool | None]:
    """(commit, dirty) of the git checkout at ``root``: HEAD, and whether a tracked file under CODE_PATHS differs
    from it; (None, None) where ``root`` is not a source checkout of the package (an installed copy, whose folders
    may lie inside some other git repository) or not in git."""
    import subprocess

    if not (root / "pyproject.toml").is_file() or not (root / "scone_py").is_dir():
        return None, None
    try:
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                                timeout=30, check=True).stdout.strip()
        changed = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no", "--",
                                  *CODE_PATHS], capture_output=True, text=True, timeout=30, check=True).stdout
    except (OSError, subprocess.SubprocessError):
        return None, None
    return commit, bool(changed.strip())


@functools.lru_cache(maxsize=None)
def _loaded_code() -> tuple[str | None, bool | None]:
    """code_state of this package's checkout, once per process: the first call (run_sweep's start, a pool worker's
    start) records what the process's code was loaded from; a commit made while the sweep runs does not move it."""
    return code_state(Path(__file__).resolve().parents[2])


def source_commit() -> dict:
    """The scone-py source the runs use: the git commit this process started on and whether the package's own files
    (CODE_PATHS) differed from it then (None outside a git checkout), the package version, and the numeric
    environment (library versions, CPU; what the last bits of a fitness depend on besides the sources:
    scone_py.core.environment)."""
    from scone_py.core.environment import numeric_environment
    from scone_py.core.version import __version__

    commit, dirty = _loaded_code()
    return {"commit": commit, "dirty": dirty, "version": __version__, "environment": numeric_environment()}
