"""SCONE's ``.par`` files: read and write exactly as spot does.

A ``.par`` file has no header and one line per free parameter, in creation order: ``name best mean std``. The name
is left-aligned and padded to the longest name, then a TAB; each value is printed with 8 significant digits
(C++ ``setprecision(8)``, i.e. ``%.8g``) and followed by a TAB (``spot/search_point.cpp``). Column 2 (best) is what
evaluation uses; columns 3 and 4 are the search distribution's mean and std, which ``init`` blocks read.
"""
from __future__ import annotations

import os
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path

from scone_py.core.errors import Location, SconeError, register_source


@dataclass
class ParEntry:
    """One line of a .par file."""

    name: str
    best: float
    mean: float
    std: float
    loc: Location | None = None


def fmt8(value: float) -> str:
    """A number as SCONE writes it: 8 significant digits, C++ default float format."""
    return "%.8g" % value


def rounded(value: float) -> float:
    """Round to 8 significant digits (``search_point::rounded``; applied before every evaluation)."""
    return float(fmt8(value))


_WORD = re.compile(r"\S+")


def parse_par(text: str, file: str | None = None) -> list[ParEntry]:
    """Parse .par text: whitespace-separated quadruples ``name best mean std``."""
    register_source(file, text)
    words: list[tuple[str, Location]] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        for m in _WORD.finditer(line):
            words.append((m.group(0), Location(file, lineno, m.start() + 1, len(m.group(0)))))
    if len(words) % 4 != 0:
        name, loc = words[len(words) - len(words) % 4]
        raise SconeError(f"incomplete parameter line for {name!r}: a .par line has 4 columns "
                         "(name best mean std)", loc)
    entries = []
    for i in range(0, len(words), 4):
        (name, loc), *vals = words[i:i + 4]
        nums = []
        for text_v, vloc in vals:
            try:
                nums.append(float(text_v))
            except ValueError:
                raise SconeError(f"error reading parameter {name!r}: {text_v!r} is not a number", vloc,
                                 "each .par line is: name best mean std") from None
        best, mean, std = nums
        entries.append(ParEntry(name, best, mean, std, loc=loc))
    return entries


def read_par(path: str | Path) -> list[ParEntry]:
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SconeError(f"cannot find parameter file '{path}'", None, "check the path") from None
    except OSError as e:
        raise SconeError(f"cannot read parameter file '{path}': {e.strerror}") from None
    return parse_par(text, str(p))


def format_par(entries: list[ParEntry]) -> str:
    """The text SCONE writes for these entries."""
    width = max((len(e.name) for e in entries), default=0)
    return "".join(f"{e.name:<{width}}\t{fmt8(e.best)}\t{fmt8(e.mean)}\t{fmt8(e.std)}\t\n" for e in entries)


def write_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` so that readers see the old file or the new one, never a half-written one."""
    p = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent if str(p.parent) else ".")
    except FileNotFoundError:
        raise SconeError(f"cannot write '{p}': there is no folder '{p.parent}'", hint="create it first") from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, p)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def write_par(path: str | Path, entries: list[ParEntry]) -> None:
    write_atomic(path, format_par(entries))
