"""SCONE's ``.par`` files: read and write exactly as spot does.

A ``.par`` file has no header and one line per free parameter, in creation order: ``name best mean std``. The name
is left-aligned and padded to the longest name, then a TAB; each value is printed with 8 significant digits
(C++ ``setprecision(8)``, i.e. ``%.8g``) and followed by a TAB (``spot/search_point.cpp``). Column 2 (best) is what
evaluation uses; columns 3 and 4 are the search distribution's mean and std, which ``init`` blocks read.
"""
from __future__ import annotations

import copy
import functools
import math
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
    """Parse .par text: one parameter per line, ``name best mean std`` (SCONE writes them tab-separated)."""
    register_source(file, text)
    entries = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        words = [(m.group(0), Location(file, lineno, m.start() + 1, len(m.group(0)))) for m in _WORD.finditer(line)]
        if not words:
            continue
        (name, loc), *vals = words
        if len(words) != 4:
            where = vals[-1][1] if len(words) > 4 else loc
            raise SconeError(f"line {lineno} of the parameter file has {len(words)} columns, not 4 (name best mean "
                             f"std), for {name!r}" + ("; the file may be cut short" if len(words) < 4 else ""),
                             where, "each .par line is: name best mean std")
        nums = []
        for text_v, vloc in vals:
            try:
                x = float(text_v)
            except ValueError:
                raise SconeError(f"error reading parameter {name!r}: {text_v!r} is not a number", vloc,
                                 "each .par line is: name best mean std") from None
            if not math.isfinite(x):
                raise SconeError(f"parameter {name!r}: {text_v!r} is not a finite number", vloc,
                                 "a .par holds finite values; re-create it, or replace the value")
            nums.append(x)
        best, mean, std = nums
        entries.append(ParEntry(name, best, mean, std, loc=loc))
    return entries


def read_text_file(path: str | Path, what: str) -> str:
    """The text of a user's input file (UTF-8, else Latin-1), or a SconeError that says what is wrong: missing, a
    folder, unreadable, or not text (a binary file)."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        raise SconeError(f"cannot find {what} '{path}'", None, "check the path") from None
    except IsADirectoryError:
        raise SconeError(f"'{path}' is a folder, not a {what}", None, "name the file") from None
    except OSError as e:
        raise SconeError(f"cannot read {what} '{path}': {e.strerror}") from None
    if b"\0" in data[:65536]:
        raise SconeError(f"'{path}' is not a {what}: it holds binary data", None, "name the text file itself")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def read_par(path: str | Path) -> list[ParEntry]:
    """The entries of a ``.par`` file; a SconeError with the location for anything that is not one. The parsed
    entries are kept per file version (path, modification time, size): a batch reads the init file once per
    parameter set, and each generation again."""
    try:
        st = os.stat(path)
    except OSError:  # read_text_file says what is wrong with the path
        return parse_par(read_text_file(path, "parameter file"), str(Path(path)))
    return [copy.copy(e) for e in _parsed_par(str(Path(path)), st.st_mtime_ns, st.st_size)]


@functools.lru_cache(maxsize=32)
def _parsed_par(path: str, mtime_ns: int, size: int) -> tuple[ParEntry, ...]:
    return tuple(parse_par(read_text_file(path, "parameter file"), path))


def format_par(entries: list[ParEntry]) -> str:
    """The text SCONE writes for these entries."""
    width = max((len(e.name) for e in entries), default=0)
    return "".join(f"{e.name:<{width}}\t{fmt8(e.best)}\t{fmt8(e.mean)}\t{fmt8(e.std)}\t\n" for e in entries)


def _file_mode() -> int:
    """The mode a newly created file gets: 0666 less the process's umask (read by setting and restoring it)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


def write_atomic(path: str | Path, text: str | bytes) -> None:
    """Write ``text`` (UTF-8 text, or bytes as they are) to ``path`` so that readers see the old file or the new one,
    never a half-written one."""
    p = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent if str(p.parent) else ".")
    except FileNotFoundError:
        raise SconeError(f"cannot write '{p}': there is no folder '{p.parent}'", hint="create it first") from None
    try:
        os.fchmod(fd, _file_mode())  # mkstemp's file is private (0600); a written file gets the umask's mode
        data = text if isinstance(text, bytes) else text.encode("utf-8")
        with os.fdopen(fd, "wb") as f:
            f.write(data)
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
