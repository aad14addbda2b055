"""Siglent readers (ldvkit.io.formats.siglent): CSV exports.

Moved from test_io_variants.py (issue 20: the io tests mirror the modules).
The layouts from test_io_variants.py reproduce the LAYOUT of a real export found in a public repository, with
synthetic numbers whose answer is known (each test's docstring names the model); no third-party file is copied.
"""

import pytest

from ldvkit.io import detect_format, read_shot
from _io_helpers import _inspect, _write


def test_siglent_bin2csv_two_channels(tmp_path):
    """Siglent SDS1104X-E CSV (bin2csv / newer firmware): ``Record Length,Analog:N,``,
    ``Sample Interval,Analog:dt,``, ``Vertical Units,CH1:V,CH3:V,,`` ..., ``Source,CH1,CH3``,
    ``Second,Value,Value``, ``+``-signed values (layout quoted in several public Siglent viewers)."""
    n, dt = 25, 5e-5
    lines = [f"Record Length,Analog:{n},", f"Sample Interval,Analog:{dt:E},", "Vertical Units,CH1:V,CH3:V,,",
             "Vertical Scale,CH1:5.00E-01,CH3:1.00E+00,,", "Vertical Offset,CH1:0.00E+00,CH3:0.00E+00,,",
             "Horizontal Units,s,", "Horizontal Scale,1.00E-04,", "Model Number,SDS1104X-E,",
             "Serial Number,SDSMMEBX000000,", "Software Version,8.2.6.1.37R9,", "Source,CH1,CH3", "Second,Value,Value"]
    lines += [f"{12.4 + i * dt:+.6E},{0.04 * i:+.6E},{-0.02 * i:+.6E}" for i in range(n)]
    p = _write(tmp_path / "SDS00001.csv", lines)
    assert detect_format(p) == "siglent"
    s = read_shot(p)
    assert list(s.channels) == ["CH1", "CH3"] and s.units == {"CH1": "V", "CH3": "V"}
    assert s.n_samples == n and s.t0 == pytest.approx(12.4) and s.sample_interval == pytest.approx(dt, rel=1e-6)
    assert s.channels["CH3"][5] == pytest.approx(-0.1)
    (rec,) = _inspect(p)
    assert rec["format"] == "siglent" and rec["channels"] == ["CH1", "CH3"]


def test_siglent_older_header_and_menu_save(tmp_path):
    """Older Siglent header (``Sample Rate``, ``Vertical Scale,CH1: 0.05``, ``Second,Volt``: channel from the
    ``CH1:`` prefix) and the scope-menu save with only ``Source,CH2`` / ``Second,Volt``."""
    rows = [f"{-7e-5 + i * 1e-8:.11f},{-0.194 + 0.002 * i:.5f}" for i in range(12)]
    head = ["Record Length,Analog:12", "Sample Rate,100000000.0", "Vertical Scale,CH1: 0.05",
            "Vertical Offset,CH1:0.00000", "Horizontal Scale, 0.000010000", "Second,Volt"]
    a = _write(tmp_path / "a.csv", head + rows)
    s = read_shot(a)
    assert list(s.channels) == ["CH1"] and s.sample_interval == pytest.approx(1e-8, rel=1e-6)
    b = _write(tmp_path / "b.csv", ["Source,CH2", "Second,Volt"] + rows)
    assert detect_format(b) == "siglent" and list(read_shot(b).channels) == ["CH2"]
