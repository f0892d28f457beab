"""scone-py: predictive neuromusculoskeletal simulation in the style of SCONE, on MuJoCo.

The Python API (``scone_py.api``): ``load``, ``parameters``, ``evaluate``, ``optimize``.
"""
from scone_py.core.sources import NUMBA_CACHE  # noqa: F401  (re-exported; filled below)
from scone_py.core.version import __version__  # noqa: F401  (re-exported)


def _numba_cache_dir() -> None:
    """Point numba's cache at a folder named by a hash of this package's sources (unless NUMBA_CACHE_DIR is set).

    Numba keys a cached kernel on its own file only: a kernel that calls a kernel of another module keeps the old
    callee's machine code after that module changes. One cache per source state rules that out, and it also works
    where the installed package's folders are read-only. The four most recent cache folders are kept."""
    import hashlib
    import os
    import shutil
    import tempfile
    from pathlib import Path

    digest = hashlib.sha1()
    for path in sorted(Path(__file__).parent.rglob("*.py")):
        digest.update(path.read_bytes())
    NUMBA_CACHE["digest"] = digest.hexdigest()[:16]  # this source state (what cached results were made with)
    if "NUMBA_CACHE_DIR" in os.environ:  # the user's folder: fresh where it holds nothing yet
        folder = Path(os.environ["NUMBA_CACHE_DIR"])
        NUMBA_CACHE.update(folder=str(folder), fresh=not folder.is_dir() or not any(folder.iterdir()))
        return
    for root in (Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")), Path(tempfile.gettempdir())):
        base = root / "scone-py" / "numba"
        try:
            folder = base / digest.hexdigest()[:16]
            fresh = not folder.is_dir() or not any(folder.iterdir())
            folder.mkdir(parents=True, exist_ok=True)
            folder.touch()
        except OSError:
            continue
        os.environ["NUMBA_CACHE_DIR"] = str(folder)
        NUMBA_CACHE.update(folder=str(folder), fresh=fresh)
        old = sorted((p for p in base.iterdir() if p.is_dir()), key=lambda p: p.stat().st_mtime)[:-4]
        for p in old:
            shutil.rmtree(p, ignore_errors=True)
        return


_numba_cache_dir()

from scone_py.core import numba_start  # noqa: E402

numba_start.install()  # numba's first kernel load without importing scipy.linalg (core/numba_start.py)

from scone_py.api import Evaluation, evaluate, load, optimize, parameters  # noqa: E402

__all__ = ["Evaluation", "evaluate", "load", "optimize", "parameters", "__version__"]
