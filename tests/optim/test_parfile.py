"""``.par`` files: SCONE's layout, byte-identical round trips (spot/search_point.cpp operator<<)."""
from __future__ import annotations

import pytest

from scone_py.core.errors import SconeError
from scone_py.core.parfile import ParEntry, fmt8, format_par, parse_par, read_par, rounded, write_par


def test_layout_pads_names_and_uses_tabs_and_8_digits():
    text = format_par([ParEntry("a", 0.123456789, -1.0, 1e-5), ParEntry("longer.name", 12345678.9, 0.5, 0.0011)])
    assert text == ("a          \t0.12345679\t-1\t1e-05\t\n"
                    "longer.name\t12345679\t0.5\t0.0011\t\n")


def test_eight_significant_digits_like_cpp():
    assert fmt8(1.0) == "1"
    assert fmt8(-0.0010869563) == "-0.0010869563"
    assert fmt8(123456789.0) == "1.2345679e+08"
    assert rounded(0.123456789123) == 0.12345679


@pytest.mark.parametrize("rel", ["Tutorials3/init/H0918GaitRS2Hfd4.par", "Examples3/init/H0918GaitRS2Osim3.par"])
def test_scone_par_files_round_trip_byte_identical(scone_files, tmp_path, rel):
    src = scone_files / rel
    entries = read_par(src)
    out = tmp_path / "out.par"
    write_par(out, entries)
    assert out.read_bytes() == src.read_bytes()


def test_reading_values(scone_files):
    e = read_par(scone_files / "Tutorials3/init/H0918GaitRS2Hfd4.par")
    assert len(e) == 53
    assert (e[0].name, e[0].best, e[0].mean, e[0].std) == ("pelvis_tilt.offset", -0.023923001, -0.02207726,
                                                           0.0010869563)
    assert e[-1].name == "S11100.glut_max.L0"


def test_incomplete_line_is_a_located_error():
    with pytest.raises(SconeError) as err:
        parse_par("a 1 2 3\nb 1 2\n", "x.par")
    assert "incomplete parameter line for 'b'" in err.value.message and err.value.loc.line == 2


def test_write_is_atomic_and_leaves_no_temporary_files(tmp_path):
    write_par(tmp_path / "x.par", [ParEntry("a", 1, 1, 1)])
    assert [p.name for p in tmp_path.iterdir()] == ["x.par"]
