"""The ZML grammar: tokens, blocks, arrays, comments and quoting, as SCONE's tokenizer reads them
(xo ``char_stream`` and ``prop_node_serializer_zml``; scone-semantics.md section 1)."""
from __future__ import annotations

from scone_py.dsl.parser import decode_token, parse_string


def kv(text):
    return [(c.key, c.value) for c in parse_string(text).children]


def test_equals_and_colon_space_separate_key_and_value():
    assert kv("a = 1 b: 2 c=3") == [("a", "1"), ("b", "2"), ("c", "3")]


def test_colon_without_space_is_part_of_the_token():
    # "a:b" is one token; as a label it needs a separator, so write it quoted as a value
    assert kv('x = a:b') == [("x", "a:b")]


def test_block_and_array():
    root = parse_string("Blk { x = 1 y = [ 1 2 3 ] } Arr [ { a = 1 } { a = 2 } ]")
    blk, arr = root.children
    assert blk.key == "Blk" and blk.keys() == ["x", "y"]
    assert blk.get("y").is_array and [c.value for c in blk.get("y")] == ["1", "2", "3"]
    assert arr.is_array and [c.get("a").value for c in arr] == ["1", "2"]


def test_separator_before_a_block_is_optional():
    root = parse_string("a = { x = 1 } b { x = 2 } c: [ 3 ]")
    assert [c.key for c in root] == ["a", "b", "c"]
    assert root.get("a").get("x").value == "1"
    assert root.get("c").is_array


def test_value_with_children():
    root = parse_string("key = value { child = 1 }")
    node = root.get("key")
    assert node.value == "value" and node.get("child").value == "1"


def test_duplicate_keys_are_kept_in_order_and_first_wins():
    root = parse_string("x = 1 y = 2 x = 3")
    assert root.keys() == ["x", "y", "x"]
    assert root.get("x").value == "1"
    assert [n.value for n in root.select("x")] == ["1", "3"]


def test_comments_hash_slashes_and_block():
    text = """
    a = 1 # comment
    b = 2 // comment
    /* block
       comment c = 9 */
    c = 3
    """
    assert kv(text) == [("a", "1"), ("b", "2"), ("c", "3")]


def test_hash_and_double_slash_start_comments_even_inside_a_token():
    # SCONE's operators split tokens: abc#x is abc; an unquoted URL is cut at //
    assert kv("a = abc#x\nb = http://example.org\nc = 'http://example.org'") == [
        ("a", "abc"), ("b", "http:"), ("c", "http://example.org")]


def test_parameter_specs_and_patterns_are_single_tokens():
    assert kv("KL = ~0.63<0,10> ex = *_tx;*_ty;*_u r = -30..120") == [
        ("KL", "~0.63<0,10>"), ("ex", "*_tx;*_ty;*_u"), ("r", "-30..120")]


def test_quoted_strings_and_escapes():
    assert kv(r'a = "two words" b = "tab\tq\"uote\\" d = ""' + " c = 'single'") == [
        ("a", "two words"), ("b", 'tab\tq"uote\\'), ("d", ""), ("c", "single")]


def test_newlines_inside_quotes_are_kept():
    assert kv('a = "line1\nline2"') == [("a", "line1\nline2")]


def test_octal_escapes_only_give_control_characters():
    # \NNN gives the character for values 1..31, anything else gives '?'
    assert decode_token(r'"\11"') == "\t"
    assert decode_token(r'"\101"') == "?"
    assert decode_token(r'"\x"') == "?x"


def test_text_before_a_quote_is_dropped_as_in_scone():
    # xo char_stream::get_token restarts the token at a quote: the unquoted prefix is lost, the suffix kept
    assert decode_token('abc"d e"f') == "d ef"
    assert decode_token('"abc"def') == "abcdef"


def test_operators_need_no_spaces():
    root = parse_string("a{b=1}c[2 3]")
    assert root.keys() == ["a", "c"]
    assert root.get("a").get("b").value == "1"
    assert [x.value for x in root.get("c")] == ["2", "3"]


def test_every_key_and_value_has_file_line_and_column(tmp_path):
    f = tmp_path / "x.scone"
    f.write_text("Outer {\n\tinner = 42\n}\n")
    from scone_py.dsl.parser import load_file

    inner = load_file(f).get("Outer").get("inner")
    assert (inner.key_loc.line, inner.key_loc.column) == (2, 2)
    assert (inner.value_loc.line, inner.value_loc.column) == (2, 10)
    assert inner.key_loc.file == str(f)


def test_query_paths_and_child_index():
    root = parse_string("A { B { c = 1 d = 2 } }")
    assert root.query("A.B.d").value == "2"
    assert root.query("A.B.#1").value == "1"
    assert root.query("A.X") is None


def test_the_built_parser_is_kept_beside_the_kernels_and_loaded_from_there(tmp_path, monkeypatch):
    """grammar() saves the built LALR parser in the cache folder (NUMBA_CACHE_DIR) and later processes load it:
    the loaded parser gives the same trees and the same errors; a damaged file is rebuilt and replaced."""
    from lark.exceptions import UnexpectedInput

    from scone_py.dsl import parser

    text = 'A { x = 1 y = "two words" B { z = [ 1 2 ] } } C = 3'
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    try:
        parser.grammar.cache_clear()
        built = parser.grammar()
        saved = list(tmp_path.glob("grammar-*.lark"))
        assert len(saved) == 1 and saved[0].stat().st_size > 1000
        parser.grammar.cache_clear()
        loaded = parser.grammar()
        assert loaded is not built and loaded.parse(text) == built.parse(text)
        for bad in ("A { x = 1", "A } x"):
            errors = []
            for p in (built, loaded):
                try:
                    p.parse(bad)
                except UnexpectedInput as e:
                    errors.append((type(e).__name__, e.line, e.column))
            assert len(errors) == 2 and errors[0] == errors[1]
        saved[0].write_bytes(b"not a parser")
        parser.grammar.cache_clear()
        assert parser.grammar().parse(text) == built.parse(text)
        assert saved[0].stat().st_size > 1000  # replaced by the rebuilt parser
    finally:
        parser.grammar.cache_clear()
