"""``init`` blocks and evaluation values (spot objective_info::import_mean_std / import_locked; search_point)."""
from __future__ import annotations

import pytest

from scone_py.core.errors import SconeError
from scone_py.core.parfile import ParEntry, read_par
from scone_py.dsl.parser import parse_string
from scone_py.scenario.init import InitSettings, apply_init, par_point, values_from_par
from scone_py.scenario.load import load_scenario
from scone_py.scenario.params import ParamSet
from tests.conftest import scenario_text, write


def params():
    ps = ParamSet()
    for name, spec in [("a", "1~0.1<0,10>"), ("b", "2~0.2<0,10>"), ("c", "3~0.3<0,10>")]:
        ps.get(name, parse_string(f"v = {spec}").get("v"))
    return ps


FILE = [ParEntry("a", 5.0, 4.0, 0.5), ParEntry("b", 6.0, 7.0, 0.0), ParEntry("zzz", 1.0, 1.0, 1.0)]


def test_defaults_take_mean_and_std_and_lock_zero_std_lines():
    ps = params()
    res = apply_init(ps, FILE, InitSettings("f"))
    a = ps.find("a")
    assert (a.mean, a.std) == (4.0, 0.5)
    assert ps.names() == ["a", "c"] and ps.locked["b"] == 6.0   # std 0 locks at best
    assert res.not_found == ["zzz"] and res.applied == 1 and res.locked == 1


def test_best_as_mean_factors_and_offsets():
    ps = params()
    apply_init(ps, FILE, InitSettings("f", use_best_as_mean=True, std_factor=2, std_offset=0.1, value_factor=2,
                                      value_offset=1))
    a = ps.find("a")
    assert a.mean == pytest.approx(1 + 2 * 5.0) and a.std == pytest.approx(0.1 + 2 * 0.5)
    assert (a.min, a.max) == (0, 10)  # the scenario's bounds stay


def test_without_std_the_factor_applies_to_the_mean():
    ps = params()
    apply_init(ps, FILE, InitSettings("f", use_std=False, std_factor=0.1, std_offset=0.01))
    assert ps.find("a").std == pytest.approx(0.01 + 0.1 * 4.0)
    ps = params()
    apply_init(ps, FILE, InitSettings("f", use_std=False))  # factor 1: the scenario's std stays
    assert ps.find("a").std == pytest.approx(0.1)


def test_include_exclude_and_locked():
    ps = params()
    apply_init(ps, FILE, InitSettings("f", include=["a*", "b"], exclude=["b"]))
    assert ps.find("a").mean == 4.0 and ps.find("b") is not None
    ps = params()
    apply_init(ps, FILE, InitSettings("f", locked=True))
    assert ps.names() == ["c"] and ps.locked == {"a": 5.0, "b": 6.0}


def test_values_for_evaluation_use_column_two_and_fall_back_to_the_mean():
    ps = params()
    v = values_from_par(ps, [ParEntry("b", 9.5, 0, 1), ParEntry("other", 1, 1, 1)])
    assert v.values == [1.0, 9.5, 3.0] and v.unknown == ["other"] and v.missing == ["a", "c"]


def test_par_point_names_the_values_a_par_file_is_evaluated_with(tmp_path):
    par = tmp_path / "g.par"
    par.write_text("b\t9.5\t0\t1\nother\t1\t1\t1\n")
    assert par_point(params(), par) == {"a": 1.0, "b": 9.5, "c": 3.0}  # column 2 for b, the means for a and c
    with pytest.raises(SconeError, match="g.par does not fit the scenario"):
        par_point(params(), par, strict=True)
    par.write_text("b\t9.5\t4.25\t1\n")
    assert par_point(params(), par, use_mean=True) == {"a": 1.0, "b": 4.25, "c": 3.0}  # column 3 for b


def test_examples3_init_block_reproduces_scone_means_and_stds(scone_files):
    # init { file = init/H0918GaitRS2Osim3.par std_factor = 2 use_best_as_mean = 1 }
    sc = load_scenario(scone_files / "Examples3/Gait2D - H0918 - OpenSim3.scone")
    par = {e.name: e for e in read_par(scone_files / "Examples3/init/H0918GaitRS2Osim3.par")}
    for p in sc.params:
        assert p.mean == par[p.name].best
        assert p.std == pytest.approx(2 * par[p.name].std, rel=1e-15)
    first = sc.params.infos[0]
    assert (first.name, first.mean, first.std) == ("pelvis_tilt.offset", -0.034860724, 2 * 0.00065815472)
    assert (first.min, first.max) == (-0.5, 0.5)


def test_several_init_blocks_apply_in_order_after_init_file(tiny, tmp_path):
    write(tmp_path / "one.par", "offset_a\t1\t1\t1\t\n")
    write(tmp_path / "p1.par", "pelvis_tilt.offset\t0.1\t0.2\t0.03\t\n")
    write(tmp_path / "p2.par", "pelvis_tilt.offset\t0.4\t0.5\t0.06\t\n")
    text = scenario_text(model_extra='initial_state_offset = 0~0.01<-0.5,0.5> initial_state_offset_include = '
                                     'pelvis_tilt',
                         optimizer_extra="init_file = p1.par init { file = p2.par std_factor = 3 } "
                                         "init { file = p1.par use_best_as_mean = 1 use_std = 0 }")
    sc = load_scenario(tiny(text))
    p = sc.params.find("pelvis_tilt.offset")
    # init_file: mean 0.2 std 0.03; block 1: mean 0.5 std 3*0.06; block 2: mean = best 0.1, std unchanged
    assert p.mean == pytest.approx(0.1) and p.std == pytest.approx(0.18)
