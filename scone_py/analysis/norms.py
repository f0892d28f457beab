"""Normative gait curves in SCONE Studio's gait-analysis format (``gaitanalysis/default.zml``).

Each ``GaitPlot { ... }`` block names a curve: ``title``, ``left_channel`` / ``right_channel`` (channel names; after a
``;`` come OpenSim paths, ignored), ``channel_multiply`` (factor on the channel, e.g. 57.3 for radians to degrees,
-57.3 where the sign convention is flipped), ``norm_min`` / ``norm_mean`` / ``norm_max`` (one value per percent of
the gait cycle, 0-100), ``norm_offset`` (added to the norm values), ``y_label``, ``y_min``, ``y_max``, ``row``,
``column``.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from scone_py.dsl.parser import load_file
from scone_py.errors import SconeError


@dataclass
class NormCurve:
    title: str
    left_channel: str
    right_channel: str
    multiply: float
    mean: np.ndarray  # (101,) per percent of the cycle, offset applied
    low: np.ndarray
    high: np.ndarray
    y_label: str = ""
    y_range: tuple[float, float] | None = None


def _array(node, key: str, block) -> np.ndarray:
    n = node.get(key)
    if n is None or not n.children:
        raise block.error(f"GaitPlot '{node.get('title').value if node.get('title') else '?'}' has no {key} array",
                          f"add {key} = [ ... ] with one value per percent of the gait cycle")
    return np.array([float(c.value) for c in n.children])


def read_norms(path: str | Path) -> list[NormCurve]:
    """The curves of a gait-analysis file; SconeError (with file and line) when a block is malformed."""
    path = Path(path)
    if not path.is_file():
        raise SconeError(f"norms file {path} not found", None, "pass --norms FILE (SCONE's gaitanalysis/*.zml)")
    root = load_file(path)
    curves = []
    for block in root.children:
        if block.key != "GaitPlot":
            continue
        val = lambda k, d="": block.get(k).value if block.get(k) is not None else d
        offset = float(val("norm_offset", 0) or 0)
        lo, mean, hi = (_array(block, k, block) + offset for k in ("norm_min", "norm_mean", "norm_max"))
        yr = (float(val("y_min")), float(val("y_max"))) if val("y_min") != "" and val("y_max") != "" else None
        curves.append(NormCurve(val("title"), val("left_channel").split(";")[0].strip(),
                                val("right_channel").split(";")[0].strip(), float(val("channel_multiply", 1) or 1),
                                mean, lo, hi, val("y_label"), yr))
    return curves
