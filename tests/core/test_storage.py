"""Reading .sto files: SCONE's layout, and a located error for anything else (issue 30)."""
from __future__ import annotations

import numpy as np
import pytest

from scone_py.core.errors import SconeError
from scone_py.core.storage import read_sto, write_sto


def test_round_trip(tmp_path):
    channels = {"time": np.array([0.0, 0.01]), "a": np.array([1.5, -2.0])}
    back = read_sto(write_sto(tmp_path / "x.sto", channels, "t"))
    assert back["time"].tolist() == [0.0, 0.01] and back["a"].tolist() == [1.5, -2.0]


def test_a_binary_file_is_refused(tmp_path):
    f = tmp_path / "x.sto"
    f.write_bytes(b"\x89PNG\r\n\x1a\n\0\0\0" * 20)
    with pytest.raises(SconeError, match="not a storage file: it holds binary data"):
        read_sto(f)


def test_a_row_cut_short_is_located(tmp_path):
    f = tmp_path / "x.sto"
    f.write_text("title\nversion=1\nendheader\ntime\ta\tb\n0\t1\t2\n0.01\t1\n")
    with pytest.raises(SconeError, match="line 6 has 2 values for 3 columns") as err:
        read_sto(f)
    assert err.value.loc.line == 6


def test_a_word_among_the_numbers_is_located(tmp_path):
    f = tmp_path / "x.sto"
    f.write_text("title\nendheader\ntime\ta\n0\t1\n0.01\toops\n")
    with pytest.raises(SconeError, match="'oops', not a number") as err:
        read_sto(f)
    assert (err.value.loc.line, err.value.loc.column) == (5, 6)


def test_missing_file_and_folder(tmp_path):
    with pytest.raises(SconeError, match="cannot find storage file"):
        read_sto(tmp_path / "none.sto")
    with pytest.raises(SconeError, match="is a folder"):
        read_sto(tmp_path)


def test_values_are_written_with_8_significant_digits_as_scone_does():
    """Each value as C's %.8g (SCONE's storage writer): rounding, exponents, signed zero, NaN and infinity."""
    from scone_py.core.storage import format_sto

    text = format_sto("t", {"time": np.array([0.0, 0.005]), "q": np.array([1 / 3, -0.0]),
                            "f": np.array([123456789.0, 1e-300]), "x": np.array([np.nan, -np.inf])})
    assert text.splitlines()[6:] == ["time\tq\tf\tx", "0\t0.33333333\t1.2345679e+08\tnan",
                                     "0.005\t-0\t1e-300\t-inf"]
