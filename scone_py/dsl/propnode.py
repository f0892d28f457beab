"""The property tree: SCONE's ``prop_node`` with source locations.

A node has a string value and an ordered list of children; a node may have both. Keys are plain strings, order is
kept and duplicate keys are allowed (lookups return the first). A node whose children all have empty keys is an
array. Every node remembers where its key and its value were written, and whether a component has read it, so
that unread keys can be reported as SCONE does.
"""
from __future__ import annotations

from typing import Iterator

from scone_py.core.errors import Location, SconeError


class PropNode:
    """One node of the property tree."""

    __slots__ = ("key", "value", "children", "key_loc", "value_loc", "accessed", "origin")

    def __init__(self, key: str = "", value: str = "", children: list[PropNode] | None = None,
                 key_loc: Location | None = None, value_loc: Location | None = None):
        self.key = key
        self.value = value
        self.children: list[PropNode] = children if children is not None else []
        self.key_loc = key_loc
        self.value_loc = value_loc
        self.accessed = False
        # where a macro or @reference copied this node from (for error notes)
        self.origin: str | None = None

    # -- structure ----------------------------------------------------------------------------------------------
    def add(self, child: PropNode) -> PropNode:
        self.children.append(child)
        return child

    def __iter__(self) -> Iterator[PropNode]:
        return iter(self.children)

    def __len__(self) -> int:
        return len(self.children)

    def __bool__(self) -> bool:  # a node is always truthy, even without children
        return True

    @property
    def is_array(self) -> bool:
        """True when the node has children and none of them has a key."""
        return bool(self.children) and all(c.key == "" for c in self.children)

    @property
    def is_block(self) -> bool:
        """True for ``key { ... }`` / ``key [ ... ]``, even when empty (a plain value always has a value location)."""
        return bool(self.children) or (self.value == "" and self.value_loc is None and self.key_loc is not None)

    @property
    def has_value(self) -> bool:
        return self.value != ""

    @property
    def loc(self) -> Location | None:
        """Best location for messages about this node: its value, else its key."""
        return self.value_loc or self.key_loc

    def keys(self) -> list[str]:
        return [c.key for c in self.children]

    def get(self, key: str) -> PropNode | None:
        """The first child named ``key``, or None."""
        for c in self.children:
            if c.key == key:
                return c
        return None

    def select(self, key: str) -> list[PropNode]:
        """All children named ``key``, in order."""
        return [c for c in self.children if c.key == key]

    def query(self, path: str) -> PropNode | None:
        """Follow a ``.``-separated path of keys; ``#N`` selects the N-th child (1-based)."""
        return self._query(path.split("."))

    def _query(self, parts: list[str]) -> PropNode | None:
        """query() on the split path; a key that holds dots itself (``max_isometric_force.factor``) matches the
        parts it spans."""
        if not parts:
            return self
        first = parts[0]
        if first.startswith("#") and first[1:].isdigit():
            i = int(first[1:]) - 1
            return self.children[i]._query(parts[1:]) if 0 <= i < len(self.children) else None
        child = self.get(first)
        if child is not None:
            found = child._query(parts[1:])
            if found is not None:
                return found
        for n in range(len(parts), 1, -1):  # a dotted key: the longest match first
            child = self.get(".".join(parts[:n]))
            if child is not None:
                return child._query(parts[n:])
        return None

    def copy(self) -> PropNode:
        """A deep copy of the tree; locations (immutable) are shared."""
        out = PropNode.__new__(PropNode)
        out.key, out.value, out.key_loc, out.value_loc = self.key, self.value, self.key_loc, self.value_loc
        out.accessed, out.origin = self.accessed, self.origin
        out.children = [c.copy() for c in self.children]
        return out

    def mark_accessed(self, recursive: bool = False) -> None:
        self.accessed = True
        if recursive:
            for c in self.children:
                c.mark_accessed(True)

    # -- conversions --------------------------------------------------------------------------------------------
    def to_plain(self):
        """Plain Python data: a value, a dict (first key wins), or a list for arrays."""
        if not self.children:
            return self.value
        if self.is_array:
            return [c.to_plain() for c in self.children]
        out: dict = {}
        if self.value:
            out["_value"] = self.value
        for c in self.children:
            out.setdefault(c.key, c.to_plain())
        return out

    def __repr__(self) -> str:
        return f"PropNode({self.key!r}, {self.value!r}, {len(self.children)} children)"

    def dump(self, indent: int = 0) -> str:
        """Debug text of the tree (not ZML)."""
        pad = "  " * indent
        lines = []
        for c in self.children:
            head = f"{pad}{c.key or '-'}"
            if c.value:
                head += f" = {c.value!r}"
            lines.append(head)
            if c.children:
                lines.append(c.dump(indent + 1))
        return "\n".join(lines)

    def error(self, message: str, hint: str | None = None, at_key: bool = False) -> SconeError:
        loc = self.key_loc if at_key and self.key_loc else self.loc
        notes = [self.origin] if self.origin else []
        return SconeError(message, loc, hint, notes)
