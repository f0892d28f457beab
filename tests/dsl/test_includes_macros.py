"""Includes, macros and references (scone-semantics.md 1.5-1.7; xo prop_node_serializer_zml.cpp, serialize.cpp)."""
from __future__ import annotations

import pytest

from scone_py.core.errors import SconeError
from scone_py.dsl.parser import load_file, parse_string
from tests.conftest import write


def test_include_appends_top_level_children_at_the_include_point(tmp_path):
    write(tmp_path / "measures" / "two.scone", "GaitMeasure { weight = 1 }\nEffortMeasure { weight = 2 }\n")
    main = write(tmp_path / "main.scone", "CompositeMeasure { first = 0 << measures/two.scone >> last = 9 }")
    comp = load_file(main).get("CompositeMeasure")
    assert comp.keys() == ["first", "GaitMeasure", "EffortMeasure", "last"]


def test_nested_includes_resolve_against_the_including_file(tmp_path):
    write(tmp_path / "a" / "b" / "leaf.scone", "leaf = 1")
    write(tmp_path / "a" / "mid.scone", "Mid { << b/leaf.scone >> }")
    main = write(tmp_path / "main.scone", "<< a/mid.scone >>")
    included = []
    root = load_file(main, included)
    assert root.get("Mid").get("leaf").value == "1"
    assert {p.name for p in included} == {"mid.scone", "leaf.scone"}
    # locations point into the included file
    assert root.get("Mid").get("leaf").key_loc.file.endswith("leaf.scone")


def test_includes_inside_arrays(tmp_path):
    write(tmp_path / "items.zml", "1 2")
    # an included file of bare values is not valid ZML (values need keys): include key = value pairs instead
    write(tmp_path / "pairs.zml", "a = 1 b = 2")
    root = load_file(write(tmp_path / "m.scone", "arr [ << pairs.zml >> 3 ]"))
    assert [(c.key, c.value) for c in root.get("arr")] == [("a", "1"), ("b", "2"), ("", "3")]


def test_include_cycle_is_an_error(tmp_path):
    write(tmp_path / "a.scone", "x = 1 << b.scone >>")
    write(tmp_path / "b.scone", "y = 2 << a.scone >>")
    with pytest.raises(SconeError) as e:
        load_file(tmp_path / "a.scone")
    assert "include cycle: a.scone -> b.scone -> a.scone" in e.value.message
    assert e.value.loc.file.endswith("b.scone") and e.value.loc.line == 1


def test_missing_include_names_the_file_and_location(tmp_path):
    main = write(tmp_path / "m.scone", "A {\n  << nothere.scone >>\n}")
    with pytest.raises(SconeError) as e:
        load_file(main)
    assert "nothere.scone" in e.value.message
    assert (e.value.loc.line, e.value.loc.column) == (2, 6)


def test_macros_whole_node_and_inline():
    root = parse_string('$d = 0.035 $ofs = [ 0 0.5 0 ] a = $d b = $ofs c = "x${d}y"')
    assert root.get("a").value == "0.035"
    assert [c.value for c in root.get("b")] == ["0", "0.5", "0"]
    assert root.get("c").value == "x0.035y"
    assert root.keys() == ["a", "b", "c"]  # macro definitions are not nodes


def test_macros_are_scoped_to_their_block_and_shadow():
    root = parse_string("$v = 1 A { $v = 2 a = $v } b = $v")
    assert root.get("A").get("a").value == "2"
    assert root.get("b").value == "1"
    with pytest.raises(SconeError, match="undefined variable \\$w"):
        parse_string("A { $w = 1 } b = $w")


def test_macros_do_not_cross_include_boundaries(tmp_path):
    write(tmp_path / "inc.scone", "a = $outer")
    with pytest.raises(SconeError, match="undefined variable \\$outer"):
        load_file(write(tmp_path / "m.scone", "$outer = 1 << inc.scone >>"))


def test_macro_copies_are_independent():
    root = parse_string("$KL = ~1 A { KL = $KL } B { KL = $KL }")
    a, b = root.get("A").get("KL"), root.get("B").get("KL")
    assert a is not b and a.value == b.value == "~1"


def test_at_reference_copies_earlier_content():
    root = parse_string("Model { mass = 70 pos { x = 1 } } copy = @Model.pos mass = @Model.mass")
    assert root.get("copy").get("x").value == "1"
    assert root.get("mass").value == "70"
    with pytest.raises(SconeError, match="could not find @Later"):
        parse_string("a = @Later Later = 1")


def test_legacy_include_inserts_the_included_root_node(tmp_path):
    write(tmp_path / "ctrl.zml", "ReflexController { symmetric = 1 }")
    root = load_file(write(tmp_path / "m.scone", "Obj { a = 1 INCLUDE { file = ctrl.zml } b = 2 }"))
    assert root.get("Obj").keys() == ["a", "ReflexController", "b"]


def test_legacy_include_merge_children_keeps_existing_keys(tmp_path):
    write(tmp_path / "defaults.zml", "Defaults { a = 10 c = 30 sub { x = 1 y = 2 } }")
    root = load_file(write(tmp_path / "m.scone",
                           "Obj { a = 1 sub { x = 5 } INCLUDE { file = defaults.zml merge_children = 1 } }"))
    obj = root.get("Obj")
    assert [(c.key, c.value) for c in obj if not c.children] == [("a", "1"), ("c", "30")]
    assert [(c.key, c.value) for c in obj.get("sub")] == [("x", "5"), ("y", "2")]


def test_legacy_include_needs_a_single_root(tmp_path):
    write(tmp_path / "two.zml", "A { } B { }")
    with pytest.raises(SconeError, match="single root node"):
        load_file(write(tmp_path / "m.scone", "Obj { INCLUDE { file = two.zml } }"))


def test_an_override_path_runs_through_a_key_that_holds_a_dot(tmp_path):
    """``max_isometric_force.factor = 0.2`` is one key; the override path ...soleus_r.max_isometric_force.factor
    reaches it (seed 004's weakness sweeps), and a plain key with the same first part is still found first."""
    from scone_py.scenario.load import apply_overrides

    root = parse_string("A { Properties { soleus_r { max_isometric_force.factor = 0.2 max_isometric_force = 1 } } }")
    apply_overrides(root, ["A.Properties.soleus_r.max_isometric_force.factor=0.6"])
    muscle = root.query("A.Properties.soleus_r")
    assert [(c.key, c.value) for c in muscle.children] == [("max_isometric_force.factor", "0.6"),
                                                             ("max_isometric_force", "1")]
    assert root.query("A.Properties.soleus_r.max_isometric_force").value == "1"
    assert root.query("A.Properties.soleus_r.no_such.factor") is None


def test_a_moved_results_folder_finds_its_copies_by_their_bare_names(tmp_path):
    """SCONE's FindFile as scone-py reads it: a path relative to the scenario's folder, or absolute; else the bare
    file name in that folder, else one folder up. A chained round's config.scone names the .par it started from by
    its absolute path, and the results folder holds a copy: moved to another checkout, the copy is found."""
    from scone_py.dsl.files import find_file

    (tmp_path / "start.par").write_text("x 1 0.1 1\n")
    (tmp_path / "models").mkdir()
    assert find_file("/elsewhere/checkout/runs/round1/start.par", tmp_path) == tmp_path / "start.par"
    assert find_file("../../models/start.par", tmp_path) == tmp_path / "start.par"
    assert find_file(str(tmp_path / "start.par"), tmp_path / "models") == tmp_path / "start.par"
    assert find_file("/elsewhere/none.par", tmp_path) is None
