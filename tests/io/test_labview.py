"""LabVIEW readers (ldvkit.io.formats.labview): .lvm measurement files.

Moved from test_io_instruments.py, test_io_variants.py (issue 20: the io tests mirror the modules).
The layouts from test_io_variants.py reproduce the LAYOUT of a real export found in a public repository, with
synthetic numbers whose answer is known (each test's docstring names the model); no third-party file is copied.
"""
import numpy as np
import pytest

from ldvkit.io import ShotReadError, detect_format, read_records, read_shot
from _io_helpers import _write


def test_labview_real(instrument_samples):
    p = instrument_samples / "labview_short.lvm"
    assert detect_format(p) == "labview-lvm"
    s = read_shot(p)
    assert list(s.channels) == ["Excitation (Trigger)", "Response (Trigger)"]
    assert s.units == {"Excitation (Trigger)": "Newtons", "Response (Trigger)": "m/s^2"}
    np.testing.assert_allclose(s.time, np.arange(10) * 3.90625e-5, rtol=1e-15)   # t = X0 + n Delta_X
    assert s.channels["Excitation (Trigger)"][0] == 0.914018                      # decimal comma
    assert s.channels["Response (Trigger)"][-1] == 1.212775
    c = read_shot(instrument_samples / "labview_with_comments.lvm")
    assert c.n_samples == 9 and len(c.channels) == 3
    assert c.time[1] == 0.328878 and c.time[-1] == 9.723275        # X_Columns One: the X column is the time
    assert c.meta.header["comments"][0] == "LOST COMMUNICATION" and c.meta.header["comments"][1] == "OK"
    assert list(c.units.values()) == ["MPa", "\u00b0C", "ml"]


def test_lvm_segments_and_errors(instrument_samples, tmp_path):
    text = (instrument_samples / "labview_short.lvm").read_text()
    head, _, rest = text.partition("***End_of_Header***")
    seg = rest[rest.index("Channels"):]
    two = head + "***End_of_Header***" + rest + "\n" + seg.replace("0,914018", "9,5")
    p = tmp_path / "two.lvm"
    p.write_text(two)
    recs = read_records(p)
    assert len(recs) == 2 and [r.meta.record for r in recs] == [1, 2]
    assert recs[1].channels["Excitation (Trigger)"][0] == 9.5
    p.write_text(text.replace("0,537321", "0,5x7321"))
    with pytest.raises(ShotReadError, match="'0,5x7321'") as e:
        read_shot(p)
    assert (e.value.line, e.value.column) == (25, 2)


def test_lvm_x_columns_multi(tmp_path):
    """``X_Columns Multi``: one X_Value column before each channel, header values separated by empty
    fields (``Y_Unit_Label Volts <tab><tab> g``).  Layout: ladisk/lvm_read:data/multi_time_column.lvm."""
    hdr = ["LabVIEW Measurement\t", "Writer_Version\t2", "Reader_Version\t2", "Separator\tTab", "Decimal_Separator\t.",
           "Multi_Headings\tYes", "X_Columns\tMulti", "Time_Pref\tAbsolute", "Operator\tLab", "Date\t2016/08/23",
           "Time\t10:45:47.03", "***End_of_Header***\t", "\t", "Channels\t2\t\t\t", "Samples\t6\t\t6\t",
           "Date\t2016/08/23\t\t2016/08/23\t", "Time\t10:45:47.03\t\t10:45:47.03\t", "Y_Unit_Label\tVolts\t\tg\t",
           "X_Dimension\tTime\t\tTime\t", "X0\t0.0000000000000000E+0\t\t0.0000000000000000E+0\t",
           "Delta_X\t1.953125E-5\t\t1.953125E-5\t", "***End_of_Header***\t\t\t\t",
           "X_Value\tVoltage\tX_Value\tAcceleration\tComment"]
    rows = [f"{i * 1.953125e-5:.6E}\t{0.1 * i:.6f}\t{i * 1.953125e-5:.6E}\t{-0.2 * i:.6f}" for i in range(6)]
    p = _write(tmp_path / "multi.lvm", hdr + rows + [""])
    s = read_shot(p)
    assert list(s.channels) == ["Voltage", "Acceleration"] and s.units == {"Voltage": "Volts", "Acceleration": "g"}
    assert s.n_samples == 6 and s.sample_interval == pytest.approx(1.953125e-5, rel=1e-6)
    assert s.channels["Acceleration"][5] == pytest.approx(-1.0)


def test_lvm_multi_different_time_refused(tmp_path):
    hdr = ["LabVIEW Measurement\t", "Separator\tTab", "X_Columns\tMulti", "***End_of_Header***\t", "\t",
           "Channels\t2\t\t\t", "Samples\t3\t\t3\t", "X0\t0\t\t0\t", "Delta_X\t1\t\t1\t", "***End_of_Header***",
           "X_Value\ta\tX_Value\tb\tComment"]
    rows = ["0\t1\t0\t1", "1\t1\t1.5\t1", "2\t1\t2\t1"]
    p = _write(tmp_path / "m.lvm", hdr + rows)
    with pytest.raises(ShotReadError, match=r"m\.lvm, line 13.*X_Value"):
        read_shot(p)


def test_lvm_empty_channels(tmp_path):
    """Channels with ``Samples 0`` and empty cells (``Untitled`` columns of a DAQ task): kept out of the
    shot and named in meta.header, the others read.  Layout: ladisk/lvm_read:data/with_empty_fields.lvm."""
    hdr = ["LabVIEW Measurement", "Writer_Version\t2", "Separator\tTab", "Decimal_Separator\t.", "Multi_Headings\tNo",
           "X_Columns\tOne", "***End_of_Header***", "", "Notes\tX values guaranteed valid only for Dev0/Ai0",
           "Channels\t4", "Samples\t5\t5\t0\t5", "X_Dimension\tTime\tTime\tTime\tTime",
           "X0\t0.0E+0\t0.0E+0\t0.0E+0\t0.0E+0", "Delta_X\t0.001000\t0.001000\t1.000000\t0.001000",
           "***End_of_Header***", "X_Value\tDev0/Ai0\tDev0/Ai2\tUntitled\tDev0/Ai0 1\tComment"]
    rows = [f"{i * 0.001:.6f}\t{0.1 * i:.6f}\t7.25\t\t{0.1 * i:.6f}" for i in range(5)]
    p = _write(tmp_path / "empty.lvm", hdr + rows)
    s = read_shot(p)
    assert list(s.channels) == ["Dev0/Ai0", "Dev0/Ai2", "Dev0/Ai0 1"] and s.n_samples == 5
    assert s.meta.header["empty_channels"] == ["Untitled"]
    assert s.sample_interval == pytest.approx(1e-3)
