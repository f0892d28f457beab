"""Located errors and warnings for scenario input.

Every mistake in a user's file is reported as a :class:`SconeError` that names the file, line and column, shows the
offending line with a caret under the culprit, and says what to do. The command line prints these and exits
non-zero; it never shows a traceback for them.
"""
from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable


@dataclass(frozen=True)
class Location:
    """A place in a text file: 1-based line and column."""

    file: str | None
    line: int
    column: int
    length: int = 1

    def __str__(self) -> str:
        name = self.file if self.file is not None else "<string>"
        return f"{name}:{self.line}:{self.column}"


_source_cache: dict[str, list[str]] = {}


def register_source(file: str | None, text: str) -> None:
    """Remember the text of a parsed file so that errors can quote it."""
    _source_cache[str(file)] = text.splitlines()


def _source_line(loc: Location) -> str | None:
    lines = _source_cache.get(str(loc.file))
    if lines is None and loc.file is not None:
        try:
            lines = Path(loc.file).read_text(encoding="utf-8", errors="replace").splitlines()
        except OSError:
            return None
        _source_cache[str(loc.file)] = lines
    if lines is None or not 1 <= loc.line <= len(lines):
        return None
    return lines[loc.line - 1]


def excerpt(loc: Location) -> str:
    """The source line of ``loc`` with a caret marker, as a few indented lines."""
    raw = _source_line(loc)
    if raw is None:
        return ""
    line = raw.replace("\t", "    ")
    # the column counts characters of the raw line: expand the tabs before it the same way
    prefix = raw[: max(loc.column - 1, 0)].replace("\t", "    ")
    width = max(1, min(loc.length, len(line) - len(prefix)))
    num = str(loc.line)
    pad = " " * len(num)
    return f"{pad} |\n{num} | {line}\n{pad} | {' ' * len(prefix)}{'^' * width}"


class SconeError(Exception):
    """An error in a scenario, model or parameter file, with its location and a hint."""

    def __init__(self, message: str, loc: Location | None = None, hint: str | None = None,
                 notes: Iterable[str] = ()):
        super().__init__(message)
        self.message = message
        self.loc = loc
        self.hint = hint
        self.notes = list(notes)

    def format(self) -> str:
        """The full, human-readable report (what ``scone-py`` prints)."""
        out = [f"error: {self.message}"]
        if self.loc is not None:
            out.append(f"  --> {self.loc}")
            ex = excerpt(self.loc)
            if ex:
                out.append(ex)
        for note in self.notes:
            out.append(f"  note: {note}")
        if self.hint:
            out.append(f"  help: {self.hint}")
        return "\n".join(out)

    def __str__(self) -> str:
        where = f"{self.loc}: " if self.loc is not None else ""
        hint = f" ({self.hint})" if self.hint else ""
        return f"{where}{self.message}{hint}"


@dataclass
class SconeWarning:
    """A non-fatal remark about the input (SCONE would log it and go on)."""

    message: str
    loc: Location | None = None
    category: str = "warning"
    data: dict = field(default_factory=dict)

    def __str__(self) -> str:
        where = f"{self.loc}: " if self.loc is not None else ""
        return f"{where}{self.message}"

    def as_dict(self) -> dict:
        return {"category": self.category, "message": self.message,
                "location": str(self.loc) if self.loc else None, **self.data}


def closest(name: str, candidates: Iterable[str], n: int = 3) -> list[str]:
    """Valid names that look like ``name`` (for 'did you mean' hints)."""
    cands = list(dict.fromkeys(candidates))
    found = difflib.get_close_matches(name, cands, n=n, cutoff=0.6)
    if not found:
        low = {c.lower(): c for c in cands}
        found = [low[m] for m in difflib.get_close_matches(name.lower(), list(low), n=n, cutoff=0.6)]
    return found


def did_you_mean(name: str, candidates: Iterable[str]) -> str | None:
    found = closest(name, candidates)
    if not found:
        return None
    return "did you mean " + " or ".join(f"'{f}'" for f in found) + "?"
