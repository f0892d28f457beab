"""Writing a property tree as ZML, following SCONE's writer (``xo/serialization/prop_node_serializer_zml.cpp``).

Tabs indent; ``key = value``; a key or value is quoted (with escapes) when it is empty or contains a character below
33, a quote, or one of ``{}[]#<>\\/``; a block with at most two levels and five children goes on one line when that
fits in 80 characters. Comments, macros and includes are gone: the tree is written as resolved.
"""
from __future__ import annotations

from scone_py.dsl.propnode import PropNode

SPECIAL = set('{}[]#<>\\/"')


def needs_quotes(s: str) -> bool:
    return s == "" or any(ord(c) < 33 or c in SPECIAL for c in s)


def quoted(s: str) -> str:
    out = s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n").replace("\r", "\\r").replace("\t", "\\t")
    return f'"{out}"'


def token(s: str) -> str:
    return quoted(s) if needs_quotes(s) else s


def _layers(n: PropNode) -> int:
    return 1 + max((_layers(c) for c in n.children), default=0) if n.children else 0


def _count(n: PropNode) -> int:
    return sum(1 + _count(c) for c in n.children)


def _kvp(key: str, n: PropNode, inside_array: bool, eq: str = " = ") -> str:
    show_value = n.value != "" or not n.children
    out = token(key) if key else ""
    if key and show_value:
        out += eq
    if show_value:
        out += token(n.value)
    return out


def _one_line(key: str, n: PropNode, inside_array: bool) -> str:
    out = _kvp(key, n, inside_array)
    if n.children:
        if key:
            out += " "
        arr = n.is_array
        parts = [_one_line(c.key, c, arr) for c in n.children]
        out += ("[ " if arr else "{ ") + " ".join(parts) + (" ]" if arr else " }")
    return out


def _node(key: str, n: PropNode, level: int, inside_array: bool, lines: list[str]) -> None:
    indent = "\t" * max(level - 1, 0)
    if not n.children:
        lines.append(indent + _kvp(key, n, inside_array))
        return
    if level != 0 and _layers(n) <= 2 and _count(n) <= 5:
        one = _one_line(key, n, inside_array)
        if level + len(key) + 1 + len(one) <= 80:
            lines.append(indent + one)
            return
    arr = n.is_array
    if level != 0:
        head = _kvp(key, n, inside_array)
        lines.append(indent + (head + " " if key else head) + ("[" if arr else "{"))
    for c in n.children:
        _node(c.key, c, level + 1, arr, lines)
    if level != 0:
        lines.append(indent + ("]" if arr else "}"))


def to_zml(root: PropNode) -> str:
    """The ZML text of a tree (its children at the top level)."""
    lines: list[str] = []
    _node("", root, 0, False, lines)
    return "\n".join(lines) + "\n"
