"""Finding files named in a scenario, as SCONE's FindFile does."""
from __future__ import annotations

from pathlib import Path


def find_file(name: str, folder: Path) -> Path | None:
    """``name`` relative to ``folder`` (or absolute), else its bare file name in ``folder``, else in ``folder/..``.

    The bare-name fallback is what lets a results folder's ``config.scone`` (which keeps paths such as
    ``models/H0918v3.hfd``, or the absolute path of the ``.par`` a chained round started from) find the flat copies
    written beside it, also when the folder has moved to another machine or checkout.
    """
    p = Path(name)
    candidates = [p if p.is_absolute() else folder / p, folder / p.name, folder.parent / p.name]
    for c in candidates:
        if c.is_file():
            return c
    return None
