"""OpenSim motion files (``.mot``): the coordinates of a simulation, rotations in degrees, OpenSim's names.

scone-py's models name their coordinates as OpenSim's gait models do (``pelvis_tilt``, ``hip_flexion_r``, ...), so
the file opens on SCONE's ``H0918v3.osim`` in OpenSim's GUI or API. Coordinates are the channels ``<dof>`` that
have ``<dof>_u`` and ``<dof>_acc`` beside them; which ones rotate comes from the model when it is known, else
from OpenSim's naming (``_tx`` / ``_ty`` / ``_tz`` are translations).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from scone_py.analysis.storage import format_sto
from scone_py.core.errors import SconeError
from scone_py.core.parfile import write_atomic

TRANSLATION_SUFFIXES = ("_tx", "_ty", "_tz")


def coordinates(channels: dict[str, np.ndarray]) -> list[str]:
    """The coordinate channels of a recording, in recording order."""
    return [k for k in channels if f"{k}_u" in channels and f"{k}_acc" in channels]


def motion_channels(channels: dict[str, np.ndarray], rotational: dict[str, bool] | None = None) -> dict:
    """time and each coordinate, rotations converted to degrees."""
    coords = coordinates(channels)
    if not coords:
        raise SconeError("the recording has no coordinate channels (<dof>, <dof>_u, <dof>_acc)",
                         hint="export a .par (it is simulated first) or a .sto that scone-py evaluate wrote")
    out = {"time": np.asarray(channels["time"], dtype=float)}
    for c in coords:
        rot = rotational[c] if rotational is not None and c in rotational else not c.endswith(TRANSLATION_SUFFIXES)
        out[c] = np.asarray(channels[c], dtype=float) * (180.0 / math.pi if rot else 1.0)
    return out


def write_mot(path: str | Path, channels: dict[str, np.ndarray], rotational: dict[str, bool] | None = None,
              title: str | None = None) -> Path:
    """Write the coordinates of ``channels`` as an OpenSim motion file (atomically); returns its path."""
    path = Path(path)
    write_atomic(path, format_sto(title or path.stem, motion_channels(channels, rotational), in_degrees=True))
    return path
