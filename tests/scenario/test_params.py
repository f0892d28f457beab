"""Parameter specs, read as spot's par_info does (spot/par_info.cpp; scone-semantics.md 2.1-2.2)."""
from __future__ import annotations

import math

import pytest

from scone_py.core.errors import SconeError
from scone_py.dsl.parser import parse_string
from scone_py.scenario.params import (
    LOWER_BOUND,
    UPPER_BOUND,
    ParamInfo,
    ParamOptions,
    ParamSet,
    ParamSpecError,
    parse_spec,
)

# spec -> (mean, std, min, max); expected values computed by hand from the rules in the module docstring
TABLE = [
    ("0.3~0.01<0,1>", (0.3, 0.01, 0.0, 1.0)),
    ("~0.3<0,1>", (0.3, 0.03, 0.0, 1.0)),           # std = max(0.1 * 0.3, 0.01)
    ("~0.3", (0.3, 0.03, LOWER_BOUND, UPPER_BOUND)),
    ("~0.05", (0.05, 0.01, LOWER_BOUND, UPPER_BOUND)),  # 0.1 * 0.05 = 0.005 < minimum 0.01
    ("~-0.08<-10,0>", (-0.08, 0.01, -10.0, 0.0)),   # 0.1 * 0.08 = 0.008 -> 0.01
    ("0~0.01<-0.5,0.5>", (0.0, 0.01, -0.5, 0.5)),
    ("0.3<0,1>", (0.3, 0.25, 0.0, 1.0)),            # both bounds: std = (1 - 0) / 4
    ("<0,1>", (0.5, 0.25, 0.0, 1.0)),               # mean = middle of the range
    ("[2,4]", (3.0, 0.5, 2.0, 4.0)),
    ("(-1,1)", (0.0, 0.5, -1.0, 1.0)),
    ("<0,1>~0.1", (0.1, 0.01, 0.0, 1.0)),           # parts in any order: ~0.1 alone is mean 0.1, std 0.01
    ("0.7~0.2", (0.7, 0.2, LOWER_BOUND, UPPER_BOUND)),
    ("0~0.1", (0.0, 0.1, LOWER_BOUND, UPPER_BOUND)),
    ("~2<0,4>", (2.0, 0.2, 0.0, 4.0)),
    ("1e-3~1e-4<0,1e-2>", (1e-3, 1e-4, 0.0, 1e-2)),
    ("0.3", (0.3, 0.0, LOWER_BOUND, UPPER_BOUND)),  # a constant
]


@pytest.mark.parametrize("spec,expected", TABLE)
def test_spec_forms(spec, expected):
    p = parse_spec(spec)
    assert (p.mean, p.std, p.min, p.max) == pytest.approx(expected)


def test_plain_number_is_a_constant_and_a_range_makes_it_free():
    assert parse_spec("0.3").is_constant
    assert not parse_spec("0.3<0,1>").is_constant


@pytest.mark.parametrize("spec,message", [
    ("~0", "no parameter defined"),
    ("~0.1~0.2", "standard deviation already set"),
    ("1 2", "mean already defined"),
    ("<1,0>", "min >= max"),
    ("<1,1>", "min >= max"),
    ("5<0,1>", "outside the range"),
    ("<0;1>", "expected ','"),
    ("<0,1]", "does not match"),
    ("<a,1>", "minimum"),
    ("0.5~-0.1", "invalid parameter"),
    ("0.5x", "could not read a value"),
])
def test_malformed_specs(spec, message):
    with pytest.raises(ParamSpecError, match=message):
        parse_spec(spec)


def test_auto_std_options():
    opt = ParamOptions(auto_std_factor=0.02, auto_std_minimum=0.01)
    assert parse_spec("~2<0,4>", opt).std == pytest.approx(0.04)     # 0.02 * 2
    assert parse_spec("~0.3<0,1>", opt).std == pytest.approx(0.01)   # 0.006 -> minimum
    opt = ParamOptions(auto_std_factor=0.05, auto_std_offset=0.001, auto_std_minimum=0.0)
    assert parse_spec("~1.2", opt).std == pytest.approx(0.061)


def node(text):
    return parse_string(f"v = {text}").get("v")


def test_same_full_name_shares_one_parameter():
    ps = ParamSet()
    with ps.scoped_prefix("S00011."):
        a = ps.get("vasti.KL", node("~2<0,4>"))
        b = ps.get("vasti.KL", node("~3<0,4>"))  # the second spec is ignored: the parameter exists
    assert a == b == 2.0 and ps.names() == ["S00011.vasti.KL"]


def test_constants_create_no_parameter():
    ps = ParamSet()
    assert ps.get("delay", node("0.035")) == 0.035
    assert len(ps) == 0


def test_references_try_each_prefix_level_then_global():
    ps = ParamSet()
    ps.add(ParamInfo("gain", 1.0, 0.1))
    with ps.scoped_prefix("A."):
        ps.get("gain", node("~5"))                    # A.gain
        with ps.scoped_prefix("B."):
            assert ps.get("x", node("gain")) == 5.0  # A.B.gain? no; A.gain: yes (longest prefix first)
            assert ps.get("y", node("A.gain")) == 5.0
    assert ps.get("z", node("gain")) == 1.0
    assert ps.names() == ["gain", "A.gain"]
    with pytest.raises(SconeError, match="could not find parameter 'gian'"):
        ps.get("w", node("gian"))


def test_objective_level_constant_parameters_are_locked_values():
    ps = ParamSet()
    ps.add(ParamInfo("dt", 0.25, 0.0))
    assert ps.try_get("dt") == 0.25 and len(ps) == 0
    assert ps.get("control_point_dt", node("dt")) == 0.25


def test_block_form():
    ps = ParamSet()
    v = ps.get("k", parse_string("k { mean = 0.5 std = 0.1 min = 0 max = 1 }").get("k"))
    p = ps.find("k")
    assert v == 0.5 and (p.mean, p.std, p.min, p.max) == (0.5, 0.1, 0.0, 1.0)
    with pytest.raises(SconeError, match="needs 'std'"):
        ps.get("k2", parse_string("k2 { mean = 0.5 }").get("k2"))


def test_aliases_rewrite_full_names():
    ps = ParamSet()
    with ps.scoped_options(parse_string("o { parameter_aliases { tib_ant = TA } }").get("o")):
        ps.get("tib_ant.KL", node("~1"))
    assert ps.names() == ["TA.KL"]


def test_options_are_scoped():
    ps = ParamSet()
    with ps.scoped_options(parse_string("c { auto_std_factor = 0.5 }").get("c")):
        ps.get("a", node("~1"))
    ps.get("b", node("~1"))
    assert [p.std for p in ps] == [0.5, 0.1]


def test_lock_removes_a_free_parameter():
    ps = ParamSet()
    ps.get("a", node("~1"))
    ps.get("b", node("~2"))
    assert ps.lock("a", 1.5)
    assert ps.names() == ["b"] and ps.try_get("a") == 1.5 and ps.index("b") == 0
    assert not ps.lock("nope", 1.0)


def test_nan_is_never_a_valid_mean():
    assert not ParamInfo("x", math.nan, 0.1).is_valid()
