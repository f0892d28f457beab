"""What this process's scone-py sources are: the digest of the package's files, and the numba cache folder made for
that source state (filled by ``scone_py/__init__.py`` when the package is imported)."""
from __future__ import annotations

#: ``folder``: scone-py's numba cache folder for this source state; ``fresh``: whether it held no compiled kernels
#: when this process started (the commands then say that they compile them once); ``digest``: the sources' digest
#: (what cached results were made with)
NUMBA_CACHE: dict = {"folder": None, "fresh": False, "digest": None}
