"""Where the grammar and the shipped scenarios live, installed or in a source checkout."""
from __future__ import annotations

from pathlib import Path

_PKG = Path(__file__).resolve().parents[1]  # the scone_py package folder


def data_path(name: str) -> Path:
    """The folder ``name`` ('grammar' or 'scenarios').

    A wheel carries them inside the package (``scone_py/_data/<name>``, force-included by the build); a source
    checkout or an editable install has them at the top of the repository.
    """
    for candidate in (_PKG / "_data" / name, _PKG.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"scone-py data folder '{name}' is missing from this installation ({_PKG})")
