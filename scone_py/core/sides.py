"""Body sides and SCONE's name rules for them (``scone/model/Side.h``, ``Location.cpp``).

A name ending in ``_l`` / ``_r`` (any case) has that side; ``_o`` means the opposite of the current side. A
:class:`Location` is the side a component acts on plus whether its parameters are symmetric: symmetric parameter
names drop the side (``tib_ant``), and a name on the other side gets ``_o`` (``tib_ant_o``).
"""
from __future__ import annotations

from dataclasses import dataclass

LEFT, RIGHT, OPPOSITE = "l", "r", "o"


def side_of(name: str) -> str | None:
    """'l', 'r', 'o' or None, from the last two characters of ``name``."""
    if len(name) >= 2:
        tail = name[-2:].lower()
        if tail == "_r":
            return RIGHT
        if tail == "_l":
            return LEFT
        if tail == "_o":
            return OPPOSITE
    return None


def without_side(name: str) -> str:
    return name[:-2] if side_of(name) is not None else name


def opposite(side: str | None) -> str | None:
    if side == LEFT:
        return RIGHT
    if side == RIGHT:
        return LEFT
    if side is None:
        return None
    raise ValueError("cannot take the opposite of the opposite side")


def with_side(name: str, side: str | None) -> str:
    return without_side(name) + (f"_{side}" if side else "")


@dataclass(frozen=True)
class Location:
    """The side a component acts on, and whether its parameter names are symmetric."""

    side: str | None = None
    symmetric: bool = True

    def sided_name(self, name: str) -> str:
        """The model name for ``name`` at this location: add the side if it has none, resolve ``_o``."""
        s = side_of(name)
        if s is None:
            return with_side(name, self.side)
        if s == OPPOSITE:
            return with_side(name, opposite(self.side))
        return name

    def par_name(self, name: str) -> str:
        """The parameter name for ``name``: side-less when symmetric (``_o`` for the other side)."""
        if self.symmetric:
            s = side_of(name)
            base = without_side(name)
            if s is None or s == self.side or self.side is None:
                return base
            return base + "_o"
        return self.sided_name(name)
