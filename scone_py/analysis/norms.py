"""Normative gait curves in SCONE Studio's gait-analysis format (``gaitanalysis/default.zml``).

Each ``GaitPlot { ... }`` block names a curve: ``title``, ``left_channel`` / ``right_channel`` (channel names; after a
``;`` come OpenSim paths, ignored), ``channel_multiply`` (factor on the channel, e.g. 57.3 for radians to degrees,
-57.3 where the sign convention is flipped), ``norm_min`` / ``norm_mean`` / ``norm_max`` (one value per percent of
the gait cycle, 0-100), ``norm_offset`` (added to the norm values), ``y_label``, ``y_min``, ``y_max``, ``row``,
``column``.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from scone_py.core.errors import SconeError
from scone_py.dsl.parser import load_file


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
        val = lambda k, d="", block=block: block.get(k).value if block.get(k) is not None else d
        offset = float(val("norm_offset", 0) or 0)
        lo, mean, hi = (_array(block, k, block) + offset for k in ("norm_min", "norm_mean", "norm_max"))
        yr = (float(val("y_min")), float(val("y_max"))) if val("y_min") != "" and val("y_max") != "" else None
        curves.append(NormCurve(val("title"), val("left_channel").split(";")[0].strip(),
                                val("right_channel").split(";")[0].strip(), float(val("channel_multiply", 1) or 1),
                                mean, lo, hi, val("y_label"), yr))
    return curves


def read_csv_norms(path: str | Path) -> list[NormCurve]:
    """Normative curves from a plain CSV: a ``percent`` column (0-100, resampled to every percent) and per curve two
    columns ``<channel> mean`` and ``<channel> sd``. ``<channel>`` is a recorded channel name with ``{side}`` where
    the side goes (``ankle_angle_{side}``) and ``*`` for a leg's index (``leg*_{side}.grf_norm_y``), optionally
    followed by ``*factor`` for a factor on the model's channel (``knee_angle_{side}*-57.3``). The band is mean +- SD.
    """
    import csv

    path = Path(path)
    if not path.is_file():
        raise SconeError(f"norms file {path} not found", None, "pass --norms FILE (.zml or .csv)")
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    where = lambda line, col: f"{path}:{line}:{col}"
    if not rows or not rows[0] or rows[0][0].strip().lower() != "percent":
        raise SconeError(f"{where(1, 1)}: the first column of a CSV norms file must be 'percent'", None,
                         "write a header: percent,<channel> mean,<channel> sd,...")
    header = [h.strip() for h in rows[0]]
    try:
        data = np.array([[float(x) for x in r] for r in rows[1:] if any(c.strip() for c in r)])
    except ValueError as e:
        raise SconeError(f"{path}: a value is not a number ({e})", None,
                         "every cell below the header is a number") from None
    if data.ndim != 2 or data.shape[1] != len(header) or len(data) < 2:
        raise SconeError(f"{path}: every row needs {len(header)} numbers, and at least two rows", None)
    pct = data[:, 0]
    grid = np.arange(101.0)
    curves = []
    for col, name in enumerate(header[1:], start=1):
        if not name.endswith(" mean"):
            continue
        base = name[:-5].strip()
        if f"{base} sd" not in header:
            raise SconeError(f"{where(1, col + 1)}: column '{name}' has no '{base} sd' column", None)
        sd_col = header.index(f"{base} sd")
        m = re.match(r"^(.*?)\*([-+]?[0-9.]+(?:[eE][-+]?[0-9]+)?)$", base)
        channel, factor = (m.group(1), float(m.group(2))) if m else (base, 1.0)
        mean = np.interp(grid, pct, data[:, col])
        sd = np.interp(grid, pct, data[:, sd_col])
        curves.append(NormCurve(channel.replace("{side}", "").strip("_"), channel.replace("{side}", "l"),
                                channel.replace("{side}", "r"), factor, mean, mean - sd, mean + sd))
    if not curves:
        raise SconeError(f"{path}: no '<channel> mean' columns", None, "name columns '<channel> mean' and "
                         "'<channel> sd'")
    return curves


def load_norms(path: str | Path) -> list[NormCurve]:
    """SCONE Studio's .zml gait-analysis file, or a CSV (``read_csv_norms``), by the file's extension."""
    return read_csv_norms(path) if str(path).lower().endswith(".csv") else read_norms(path)
