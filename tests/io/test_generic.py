"""The generic CSV reader (ldvkit.io.formats.generic).

Moved from test_io_instruments.py (issue 20: the io tests mirror the modules).
"""
import numpy as np
import pytest

from ldvkit.io import ShotReadError, detect_format, read_shot


def test_generic_csv_columns_mapping(tmp_path):
    p = tmp_path / "g.csv"
    p.write_text("t,ldv,piezo\n0,1,2\n0.001,3,4\n0.002,5,6\n")
    assert detect_format(p) == "generic-csv"
    s = read_shot(p, columns={"time": "t", "CH1": "ldv", "CH2": "piezo"})
    assert list(s.channels) == ["CH1", "CH2"]
    np.testing.assert_array_equal(s.channels["CH2"], [2, 4, 6])
    np.testing.assert_array_equal(s.time, [0, 0.001, 0.002])
    s = read_shot(p)
    assert list(s.channels) == ["ldv", "piezo"]
    with pytest.raises(ShotReadError, match="columns \\['x'\\] not in the header"):
        read_shot(p, columns={"time": "x"})
    q = tmp_path / "h.csv"
    q.write_text("Time (ms);A [mV]\n1,5;2\n2,5;4\n")
    s = read_shot(q)
    np.testing.assert_allclose(s.time, [1.5e-3, 2.5e-3])
    np.testing.assert_allclose(s.channels["A [mV]"], [2e-3, 4e-3])
    r = tmp_path / "n.csv"
    r.write_text("a,b\n1,2\n3,4\n")
    with pytest.raises(ShotReadError, match="no time column"):
        read_shot(r)
