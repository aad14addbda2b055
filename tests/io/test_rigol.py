"""Rigol readers (ldvkit.io.formats.rigol): CSV exports (DS1000E/DS4000/MSO5000), .wfm and .bin.

Moved from test_io_binary.py, test_io_instruments.py, test_io_variants.py (issue 20: the io tests mirror the modules).
The layouts from test_io_variants.py reproduce the LAYOUT of a real export found in a public repository, with
synthetic numbers whose answer is known (each test's docstring names the model); no third-party file is copied.
"""
import shutil

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from ldvkit.io import ShotReadError, detect_format, read_shot
from ldvkit.io.formats import uniform_from_rounded
from _io_helpers import _inspect, _refused, _uniform, _write


def test_rigol_real(instrument_samples):
    p = instrument_samples / "rigol_DS1054Z-A.csv"
    assert detect_format(p) == "rigol"
    s = read_shot(p)
    assert list(s.channels) == ["CH1", "CH2", "CH3", "CH4"] and s.n_samples == 1200
    np.testing.assert_allclose(s.time, -3e-7 + np.arange(1200) * 5e-10, rtol=0, atol=1e-22)
    assert s.channels["CH1"][0] == 3.28 and s.channels["CH3"][-1] == 3.36


def test_rigol_ds1102e_wfm(samples, capfd):
    s = read_shot(samples / "rigol_DS1102E-D.wfm")
    assert s.meta.format == "rigol-wfm" and list(s.channels) == ["CH1", "CH2"]
    assert s.n_samples == 8192 and s.units == {"CH1": "V", "CH2": "V"}
    _uniform(s, -1.6384e-3, 4e-7)
    import RigolWFM.wfm
    w = RigolWFM.wfm.Wfm.from_file(str(samples / "rigol_DS1102E-D.wfm"))
    np.testing.assert_array_equal(s.channels["CH2"], w.channels[1].volts)
    assert s.meta.header["model"] == "DS1000E"
    out = capfd.readouterr()
    assert out.out == "" and out.err == ""


def test_refuse_rigol_no_channels_quietly(samples, tmp_path, capfd):
    raw = bytearray((samples / "rigol_DS1102E-D.wfm").read_bytes())
    raw[49] = raw[73] = 0                                   # DS1000E: both channels off
    (tmp_path / "off.wfm").write_bytes(bytes(raw))
    e = _refused(tmp_path / "off.wfm", "no analog channel data")
    assert "Sorry! No channels" in str(e)                  # RigolWFM's warning, kept in the message
    out = capfd.readouterr()
    assert out.out == "" and out.err == ""                 # ... and not printed


def test_refuse_rigol_logic_only(samples, tmp_path, monkeypatch):
    """A logic-only capture: RigolWFM returns no analog channel but logic channels (stand-in Wfm)."""
    import RigolWFM.wfm

    class Logic:
        channels, logic_channels, header_name = [], {"D0": np.zeros(8, np.uint8)}, "DS1104Z"
    monkeypatch.setattr(RigolWFM.wfm.Wfm, "from_file", classmethod(lambda cls, *a, **k: Logic()))
    shutil.copy(samples / "rigol_DS1102E-D.wfm", tmp_path / "logic.wfm")
    _refused(tmp_path / "logic.wfm", "only logic")


def test_rigol_ds4000_sequence_not_from_zero(tmp_path):
    """DS4024/DS1000Z ``X,CH1,CH2,Start,Increment,`` where the sequence number in X starts at 22 (the screen
    window); t = Start + X * Increment.  Layout: scottprahl/RigolWFM:wfm/DS4024-A.csv."""
    lines = ["X,CH1,CH2,Start,Increment,", "Sequence,Volt,Volt,-1.400000e-03,2.000000e-06,"]
    lines += [f"{k},{0.03125 * k:.6e},{-6.25e-3:.6e}," for k in range(22, 52)]
    p = _write(tmp_path / "DS4024.csv", lines)
    s = read_shot(p)
    assert s.n_samples == 30 and list(s.channels) == ["CH1", "CH2"]
    assert s.t0 == pytest.approx(-1.4e-3 + 22 * 2e-6, rel=1e-12)
    assert s.sample_interval == pytest.approx(2e-6, rel=1e-9)


def test_rigol_ds1000e_rounded_time(tmp_path):
    """DS1052E/DS1102E ``X,CH1,CH2`` / ``Second,Voltage,Voltage``: the time column is printed with 3
    significant digits, so neighbouring samples share a printed time (-8.19E-06 four times).  The reader
    rebuilds the uniform axis from the rounded column (checked to within half a print step).
    Layout: scottprahl/RigolWFM:wfm/DS1052E.csv."""
    dt, t0, n = 2e-9, -8.192e-6, 60
    t = t0 + dt * np.arange(n)
    lines = ["X,CH1,CH2", "Second,Voltage,Voltage"]
    lines += [f"{x:.2E},{0.004 * (i % 3):.2E},{-0.24:.2E}" for i, x in enumerate(t)]
    p = _write(tmp_path / "DS1052E.csv", lines)
    assert detect_format(p) == "rigol"
    s = read_shot(p)
    assert list(s.channels) == ["CH1", "CH2"] and s.units == {"CH1": "V", "CH2": "V"}
    assert s.n_samples == n
    assert s.sample_interval == pytest.approx(dt, rel=0.02)
    np.testing.assert_allclose(s.time, t, rtol=0, atol=0.6e-8)       # within the print step of 1e-8 s
    assert np.all(np.diff(s.time) > 0)
    assert "rounded" in " ".join(s.meta.processing) or "rounded" in str(s.meta.header)


def test_rigol_ds1000e_single_channel_trailing_comma(tmp_path):
    """``X,CH1,`` / ``Second,Volt,`` (single channel, trailing commas), exact times."""
    lines = ["X,CH1,", "Second,Volt,"] + [f"{-6e-6 + i * 1e-7:.4E},{0.2 * i:.2E}," for i in range(20)]
    p = _write(tmp_path / "NewFile1.csv", lines)
    s = read_shot(p)
    assert list(s.channels) == ["CH1"] and s.n_samples == 20 and s.t0 == pytest.approx(-6e-6)


def test_rigol_alternate_trigger_refused(tmp_path):
    """DS1000E alternate-trigger CSV has one time column per channel (``X(CH1),CH1,X(CH2),CH2,``): refused
    with the line and what is supported."""
    lines = ["X(CH1),CH1,X(CH2),CH2,", "Second,Volt,Second,Volt,", "0.0,1.0,0.0,2.0,"]
    p = _write(tmp_path / "alt.csv", lines)
    with pytest.raises(ShotReadError, match=r"alt\.csv, line 1: .*time column per channel"):
        read_shot(p)


def test_rigol_mso5000_screen_time_column(tmp_path):
    """MSO5000/DS1000Z 'Save Screen': ``Time(s),CH1(V),CH2(V)`` with an explicit time column; channels are
    named CH1, CH2 (as Rigol names them) with the unit from the parentheses."""
    lines = ["Time(s),CH1(V),CH2(V)"] + [f"{-1e-3 + i * 1e-5:.6e},{0.1 * i:.4f},{-0.1 * i:.4f}" for i in range(30)]
    p = _write(tmp_path / "proben0.csv", lines)
    assert detect_format(p) == "rigol"
    s = read_shot(p)
    assert list(s.channels) == ["CH1", "CH2"] and s.units == {"CH1": "V", "CH2": "V"}
    assert s.t0 == pytest.approx(-1e-3) and s.sample_interval == pytest.approx(1e-5, rel=1e-6)


def test_rigol_mso5000_memory_t0_tinc(tmp_path):
    """MSO5000 'Save Memory': ``CH1(V),CH2(V),t0 = -25s, tInc = 2e-06s,`` and value rows only;
    t = t0 + n * tInc."""
    lines = ["CH1(V),CH2(V),t0 = -25s, tInc = 2e-06s,"] + [f"{0.01 * i:.3e},{-0.01 * i:.3e}," for i in range(40)]
    p = _write(tmp_path / "proben1.csv", lines)
    assert detect_format(p) == "rigol"
    s = read_shot(p)
    assert list(s.channels) == ["CH1", "CH2"] and s.n_samples == 40
    assert s.t0 == -25.0 and s.sample_interval == pytest.approx(2e-6, rel=1e-9)
    assert s.channels["CH2"][4] == pytest.approx(-0.04)
    (rec,) = _inspect(p)
    assert rec["format"] == "rigol" and rec["t0_s"] == -25.0


def test_rigol_memory_bad_tinc_names_line(tmp_path):
    p = _write(tmp_path / "bad.csv", ["CH1(V),t0 = -25s, tInc = fast,", "0.1,"])
    with pytest.raises(ShotReadError, match=r"bad\.csv, line 1: .*tInc"):
        read_shot(p)


@settings(max_examples=60, deadline=None)
@given(dt_exp=st.floats(-9.5, -5.0), t0_frac=st.floats(-0.9, 0.0), digits=st.integers(2, 5),
       n=st.integers(20, 400))
def test_uniform_from_rounded_recovers_axis(dt_exp, t0_frac, digits, n):
    """Times printed with `digits` significant digits: when the print repeats values, the fitted axis is
    within half a print step of the truth everywhere and its interval within 2 %; an exact column is left
    alone."""
    dt = 10.0 ** dt_exp
    t = t0_frac * n * dt + dt * np.arange(n)
    printed = np.array([float(f"{x:.{digits - 1}e}") for x in t])
    fit, note = uniform_from_rounded("f.csv", printed, 3)
    d = np.diff(printed)
    if note is None:
        assert fit is printed
    else:
        step = d.max()
        assert np.max(np.abs(fit - t)) <= step + 1e-18
        assert abs((fit[1] - fit[0]) - dt) <= 0.02 * dt + 2 * step / n
        assert np.all(np.diff(fit) > 0)
    exact, note2 = uniform_from_rounded("f.csv", t, 3)
    assert note2 is None and exact is t


def test_rigol_time_column_with_t0_tinc(tmp_path):
    """Rigol 'Save Screen' with the time base appended to the header:
    ``Time(s),CH1(V),CH2(V),CH4(V),t0 = -5e-07s, tInc = 4e-10s,`` and rows ending in ``,,`` with
    ``+``-signed values (layout quoted in a public reader of these exports)."""
    n, dt = 30, 4e-10
    lines = ["Time(s),CH1(V),CH2(V),CH4(V),t0 = -5e-07s, tInc = 4e-10s,"]
    lines += [f"{-5e-7 + (i + 1) * dt:.4e},{1.343352e-2 * i:+.6E},{1.824256e-2:+.6E},{-1.364244e-2:+.6E},,"
              for i in range(n)]
    p = _write(tmp_path / "RigolDS0.csv", lines)
    assert detect_format(p) == "rigol"
    s = read_shot(p)
    assert list(s.channels) == ["CH1", "CH2", "CH4"] and s.n_samples == n
    assert s.sample_interval == pytest.approx(dt, rel=1e-3) and s.t0 == pytest.approx(-4.996e-7)
    assert s.meta.header["tInc"] == repr(4e-10) and s.channels["CH4"][0] == pytest.approx(-1.364244e-2)
    bad = _write(tmp_path / "bad.csv", [x.replace("tInc = 4e-10s", "tInc = 8e-10s") if i == 0 else x
                                        for i, x in enumerate(lines)])
    with pytest.raises(ShotReadError, match=r"bad\.csv, line 1: header tInc"):
        read_shot(bad)


def test_rigol_memory_per_channel_time_base(tmp_path):
    """'Save Memory' of two channels, each followed by its own (equal) t0 / tInc in the header; the rows
    hold the values in channel order.  Different t0 values are refused."""
    head = "CH1(V),t0 = -1ms, tInc = 1us,CH2(V),t0 = -1ms, tInc = 1us,"
    lines = [head] + [f"{0.1 * i:.2f},{-0.1 * i:.2f}," for i in range(10)]
    s = read_shot(_write(tmp_path / "mem.csv", lines))
    assert list(s.channels) == ["CH1", "CH2"] and s.channels["CH2"][3] == pytest.approx(-0.3)
    assert s.t0 == pytest.approx(-1e-3) and s.sample_interval == pytest.approx(1e-6)
    lines[0] = head.replace("CH2(V),t0 = -1ms", "CH2(V),t0 = -2ms")
    with pytest.raises(ShotReadError, match=r"mem2\.csv, line 1: channels give different t0"):
        read_shot(_write(tmp_path / "mem2.csv", lines))
