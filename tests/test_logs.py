"""Log reader: good files parse; every bad case is rejected with a one-line reason."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autocomplete3d.logs import LogError, read_position_log, read_velocity_log, write_log

BAD_CASES = {
    "empty": ("", "empty"),
    "blank_lines": ("\n\n  \n", "empty"),
    "header_only": ("t,vx,vy,vz\n", "header only"),
    "one_row": ("t,vx,vy,vz\n0,1,0,0\n", "only 1 data row"),
    "one_row_letters": ("t,vx,vy,vz\n0,1,x2,0\n", "line 2: non-numeric value 'x2' in column vy"),
    "letters_row": ("t,vx,vy,vz\nlog of flight 3\n", "line 2: non-numeric value 'log of flight 3'"),
    "missing_column": ("t,vx,vy\n0,1,0\n1,1,0\n", "missing column(s) vz"),
    "non_numeric": ("t,vx,vy,vz\n0,1,0,0\n1,abc,0,0\n", "non-numeric value 'abc' in column vx"),
    "nan": ("t,vx,vy,vz\n0,1,0,0\n1,nan,0,0\n", "not finite"),
    "inf": ("t,vx,vy,vz\n0,1,0,0\n1,inf,0,0\n", "not finite"),
    "short_row": ("t,vx,vy,vz\n0,1,0,0\n1,1\n", "missing value for column vy"),
    "time_repeats": ("t,vx,vy,vz\n0,1,0,0\n0,1,0,0\n", "line 3: time not strictly increasing"),
    "time_backwards": ("t,vx,vy,vz\n0,1,0,0\n1,1,0,0\n0.5,1,0,0\n", "line 4: time not"),
    "absurd_speed": ("t,vx,vy,vz\n0,1,0,0\n1,5000,0,0\n", "implausibly large"),
}


@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_bad_velocity_logs(tmp_path, case):
    text, expected = BAD_CASES[case]
    path = tmp_path / f"{case}.csv"
    path.write_text(text)
    with pytest.raises(LogError) as info:
        read_velocity_log(path)
    message = str(info.value)
    assert expected in message
    assert "\n" not in message and str(path) in message


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(LogError, match="no such file"):
        read_velocity_log(tmp_path / "nope.csv")
    with pytest.raises(LogError, match="directory"):
        read_velocity_log(tmp_path)


def test_good_log_with_extra_columns_and_any_order(tmp_path):
    path = tmp_path / "v.csv"
    path.write_text("vz,extra,t,vx,vy\n0.1,x,0.0,1,2\n0.2,y,0.5,3,4\n0.3,z,1.0,5,6\n")
    log = read_velocity_log(path)
    np.testing.assert_array_equal(log.t, [0.0, 0.5, 1.0])
    np.testing.assert_array_equal(log.values, [[1, 2, 0.1], [3, 4, 0.2], [5, 6, 0.3]])
    assert len(log) == 3


def test_position_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    t = np.cumsum(rng.uniform(0.01, 0.1, 50))
    p = rng.normal(0, 10, (50, 3))
    path = tmp_path / "p.csv"
    write_log(path, t, p, ("t", "x", "y", "z"))
    log = read_position_log(path)
    np.testing.assert_allclose(log.t, t, atol=1e-6)
    np.testing.assert_allclose(log.values, p, atol=1e-6)
    with pytest.raises(LogError, match="missing column"):
        read_velocity_log(path)


def test_write_log_checks_shape(tmp_path):
    with pytest.raises(ValueError, match="shape"):
        write_log(tmp_path / "x.csv", np.arange(3.0), np.zeros((2, 3)), ("t", "x", "y", "z"))


finite = st.floats(min_value=-99.0, max_value=99.0, allow_nan=False, allow_infinity=False)
spellings = st.sampled_from([repr, lambda x: f"{x:.6f}", lambda x: f"{x:e}", lambda x: f"{x:+.17g}"])


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(finite, finite, finite), min_size=2, max_size=40), spellings)
def test_numbers_read_as_python_reads_them(tmp_path_factory, rows, spell):
    """Every cell is the double Python's ``float`` gives for its text, in every spelling."""
    path = tmp_path_factory.mktemp("log") / "v.csv"
    cells = [[spell(float(i)), *(spell(x) for x in row)] for i, row in enumerate(rows)]
    path.write_text("t,vx,vy,vz\n" + "\n".join(",".join(c) for c in cells) + "\n")
    log = read_velocity_log(path)
    expected = np.array([[float(c) for c in row] for row in cells])
    assert np.array_equal(log.t, expected[:, 0]) and np.array_equal(log.values, expected[:, 1:])


@pytest.mark.parametrize("text", [
    "\ufeffT, VX ,vy,vz\r\n0,1.5,2,3\r\n0.5,4,5,6\r\n",  # BOM, case, spaces, CRLF
    "\n\nt,vx,vy,vz\n0,1.5,2,3\n\n0.5,4,5,6\n\n",  # blank lines
    't,vx,vy,vz\n"0","1.5",2,3\n0.5,4,"5",6\n',  # quoted cells
    "t,vx,vy,vz\n 0, 1.5,2 ,3\n0.5,4,5,6\n",  # spaces around cells: the careful pass
    "t,vx,vy,vz,note\n0,1.5,2,3,a\n0.5,4,5,6,\n",  # a text column, an empty cell in it
])
def test_unusual_but_valid_files(tmp_path, text):
    path = tmp_path / "v.csv"
    path.write_text(text, encoding="utf-8")
    log = read_velocity_log(path)
    np.testing.assert_array_equal(log.t, [0.0, 0.5])
    np.testing.assert_array_equal(log.values, [[1.5, 2, 3], [4, 5, 6]])


@pytest.mark.parametrize("data", [b"t,vx,vy,vz\n0,1,0,0\n1,\xff,0,0\n", b"t,v\xffx,vy,vz\n0,1,0,0\n"])
def test_not_utf8(tmp_path, data):
    path = tmp_path / "v.csv"
    path.write_bytes(data)
    with pytest.raises(LogError, match="cannot be read"):
        read_velocity_log(path)
