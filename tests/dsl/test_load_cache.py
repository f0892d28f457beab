"""load_file keeps parsed trees: each call still returns its own tree, and editing the file or one of its includes
is seen at once."""
from __future__ import annotations

import os

from scone_py.dsl.parser import load_file
from tests.conftest import write


def test_each_load_is_an_independent_tree(tmp_path):
    f = write(tmp_path / "a.scone", "A { x = 1 B { y = 2 } }")
    first = load_file(f)
    first.children[0].get("x").value = "changed"
    first.children[0].get("B").children.clear()
    second = load_file(f)
    assert second.children[0].get("x").value == "1" and second.children[0].get("B").get("y").value == "2"


def test_editing_the_file_or_an_include_is_seen(tmp_path):
    inc = write(tmp_path / "inc.scone", "y = 2")
    f = write(tmp_path / "a.scone", "A { x = 1 << inc.scone >> }")
    included: list = []
    assert load_file(f, included).children[0].get("y").value == "2"
    assert included == [inc]
    again: list = []
    load_file(f, again)
    assert again == [inc]  # a cached load reports the includes too
    write(inc, "y = 3")
    os.utime(inc, ns=(os.stat(inc).st_atime_ns, os.stat(inc).st_mtime_ns + 10 ** 9))  # a later stamp
    assert load_file(f).children[0].get("y").value == "3"
    write(f, "A { x = 5 << inc.scone >> }")
    os.utime(f, ns=(os.stat(f).st_atime_ns, os.stat(f).st_mtime_ns + 10 ** 9))
    assert load_file(f).children[0].get("x").value == "5"
