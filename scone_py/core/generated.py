"""Generated kernel modules that numba caches on disk like the package's own.

Numba caches a compiled function by its module's file, so a function generated at run time (a callback for this
MuJoCo build's struct layout, a kernel call with its arguments bound) is written as a module into numba's cache
folder (scone-py's, one per source state of the package: ``scone_py._numba_cache_dir``) and imported from there.
"""
from __future__ import annotations

import importlib.util
import os
import sys
import tempfile
from pathlib import Path
from types import ModuleType


def import_generated(folder: str, name: str, source: str) -> ModuleType:
    """The module ``name`` with this source, written (atomically, where it is missing or differs) into the numba
    cache folder's subfolder ``folder`` and imported from it."""
    base = Path(os.environ.get("NUMBA_CACHE_DIR") or tempfile.gettempdir()) / folder
    base.mkdir(parents=True, exist_ok=True)
    path = base / f"{name}.py"
    if not path.is_file() or path.read_text() != source:
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(source)
        os.replace(tmp, path)  # atomic: processes starting together all read a whole file
    spec = importlib.util.spec_from_file_location(f"scone_py_{name}", path)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot import the generated module {path}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # numba's cache finds the module of a cached function by its name
    spec.loader.exec_module(module)
    return module
