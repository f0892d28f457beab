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
    assert "line 2 of the parameter file has 3 columns" in err.value.message and "'b'" in err.value.message
    assert err.value.loc.line == 2


def test_a_line_cut_short_is_reported_where_it_is():
    """Issue 30: a .par whose line 4 lost its std column was reported at line 53 under another parameter's name
    (the reader counted words across lines). One parameter per line, as SCONE writes them."""
    lines = [f"p{i} 0.{i} 0.{i} 0.01" for i in range(60)]
    lines[3] = "p3 0.3 0.3"
    with pytest.raises(SconeError) as err:
        parse_par("\n".join(lines), "cut.par")
    assert err.value.loc.line == 4 and "'p3'" in err.value.message and "cut short" in err.value.message


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "NaN"])
def test_a_value_that_is_not_finite_is_a_located_error(value):
    with pytest.raises(SconeError, match="not a finite number") as err:
        parse_par(f"a 1 2 3\nb 1 {value} 0.1\n", "x.par")
    assert (err.value.loc.line, err.value.loc.column) == (2, 5)


def test_a_binary_file_is_refused(tmp_path):
    f = tmp_path / "x.par"
    f.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(SconeError, match="not a parameter file: it holds binary data"):
        read_par(f)


def test_written_files_get_the_umask_mode(tmp_path):
    """Issue 30: atomically written files (.par, .sto, config.scone, ...) had mode 0600 whatever the umask."""
    import os

    old = os.umask(0o022)
    try:
        write_par(tmp_path / "a.par", [ParEntry("x", 1.0, 1.0, 0.1)])
        os.umask(0o077)
        write_par(tmp_path / "b.par", [ParEntry("x", 1.0, 1.0, 0.1)])
    finally:
        os.umask(old)
    assert (tmp_path / "a.par").stat().st_mode & 0o777 == 0o644
    assert (tmp_path / "b.par").stat().st_mode & 0o777 == 0o600


def test_write_is_atomic_and_leaves_no_temporary_files(tmp_path):
    write_par(tmp_path / "x.par", [ParEntry("a", 1, 1, 1)])
    assert [p.name for p in tmp_path.iterdir()] == ["x.par"]


def test_a_par_file_is_read_again_when_it_changes_and_its_entries_are_copies(tmp_path):
    """read_par keeps the parsed entries per file version: changing a returned entry changes nothing for the next
    reader, and a rewritten file (an optimiser writing its newest .par) is parsed again."""
    f = tmp_path / "a.par"
    f.write_text("x\t1\t2\t0.1\t\ny\t3\t4\t0.2\t\n")
    first = read_par(f)
    first[0].best = 99.0
    assert [(e.name, e.best, e.mean, e.std) for e in read_par(f)] == [("x", 1.0, 2.0, 0.1), ("y", 3.0, 4.0, 0.2)]
    f.write_text("x\t5\t6\t0.3\t\n")
    assert [(e.name, e.best) for e in read_par(f)] == [("x", 5.0)]
