"""CSV and LVM layouts found on real files: Rigol DS1000E/D as the scope writes it, DS1000B/C and DS2000/DS4000
CSVs (RigolWFM test set: scottprahl/RigolWFM tests/files/wfm/DS1052E.csv, DS1204B-A-original.csv, DS2072A-2.csv,
DS4024-B.csv), LabVIEW ``Samples`` counts that are not row counts and irregular ``X_Value`` columns."""
import numpy as np
import pytest

from ldvkit.commands.inspect import inspect_file
from ldvkit.io import ShotReadError, detect_format, read_shot


def _write(path, text):
    path.write_bytes(text.encode())
    return path


def _ds1052e(n=40, *, declared=None, channel_row=True, trailing=True):
    head = [f'"Number of Data points =",{n if declared is None else declared},', '"Time Scale (s/DIV) =",1E-7,',
            '"Time Delay (s) =",0,', '"Sampling Frequency (Hz)=",500000000,', '"Trigger Mode = ",0,',
            '"Trigger Source = ",1,']
    if channel_row:
        head.append('"Channel Data","CH 1","CH 2"')
    head += ['"Attenuation = ",10,1', '"Pos (V) = ",0.2,-6', '"Scale (V/DIV) = ",0.1,2', '"Inverted = ","NO","NO"',
             '"Time (s)","Voltage (V)","Voltage (V)"']
    rows = [f"{2e-9 * i:.4G},{0.04 * (i % 7) - 0.12:.4G},{0.08 * i:.4G}" for i in range(n)]
    return "\n".join(head + rows + ([",,"] if trailing else [])) + "\n"


def test_rigol_ds1000e_key_block(tmp_path):
    p = _write(tmp_path / "DS1052E.csv", _ds1052e())
    assert detect_format(p) == "rigol"
    s = read_shot(p)
    assert list(s.channels) == ["CH1", "CH2"] and s.units == {"CH1": "V", "CH2": "V"} and s.n_samples == 40
    np.testing.assert_allclose(s.time, 2e-9 * np.arange(40), rtol=0, atol=1e-20)
    np.testing.assert_allclose(s.channels["CH2"], 0.08 * np.arange(40), rtol=1e-12)
    assert s.meta.header["Sampling Frequency (Hz)"] == "500000000" and s.meta.header["Attenuation"] == "10,1"
    s2 = read_shot(_write(tmp_path / "noname.csv", _ds1052e(channel_row=False, trailing=False)))
    assert list(s2.channels) == ["CH1", "CH2"]
    np.testing.assert_array_equal(s2.channels["CH1"], s.channels["CH1"])


def test_rigol_ds1000e_key_block_refusals(tmp_path):
    with pytest.raises(ShotReadError, match=r"Number of Data points 8192 but 40 data rows \(truncated file\?\)"):
        read_shot(_write(tmp_path / "short.csv", _ds1052e(declared=8192)))
    bad = _ds1052e().replace('"Sampling Frequency (Hz)=",500000000,', '"Sampling Frequency (Hz)=",250000000,')
    with pytest.raises(ShotReadError, match="Sampling Frequency"):
        read_shot(_write(tmp_path / "fs.csv", bad))
    cut = _ds1052e(trailing=False).rstrip("\n").rsplit("\n", 1)[0] + "\n4E-7,0.04\n"
    with pytest.raises(ShotReadError, match=r"cut\.csv, line \d+"):
        read_shot(_write(tmp_path / "cut.csv", cut))


def test_rigol_ds1000b_c_csv(tmp_path):
    rows = "".join(f"{-3.2768e-2 + i * 8e-6:.5e},{3.04 - 0.04 * (i % 3):.2e},9.40e+00,2.80e+00,9.60e+00, \n"
                   for i in range(30))
    p = _write(tmp_path / "DS1204B-A.csv", ",CH1,CH2,CH3,CH4\nSecond,Volt,Volt,Volt,Volt\n" + rows)
    assert detect_format(p) == "rigol"
    s = read_shot(p)
    assert list(s.channels) == ["CH1", "CH2", "CH3", "CH4"] and s.n_samples == 30
    assert s.t0 == pytest.approx(-3.2768e-2) and s.sample_interval == pytest.approx(8e-6, rel=1e-9)


def test_rigol_ds2000_ds4000_csv(tmp_path):
    rows = "".join(f"{i},{0.3125 * (-1) ** i:.6e},{1.25e-3 * (i % 2):.6e},\n" for i in range(25))
    p = _write(tmp_path / "DS4024-B.csv", "X,CH1,CH2,Start,Increment,\nSequence,Volt,Volt,-7.268000e-03,1.000000e-05,\n"
               + rows)
    s = read_shot(p)
    np.testing.assert_allclose(s.time, -7.268e-3 + 1e-5 * np.arange(25), rtol=0, atol=1e-18)
    assert s.channels["CH1"][1] == -0.3125


# ------------------------------------------------------------------------------------ LabVIEW
def _lvm(rows, *, samples, delta_x="1.000000E-3", xcols="One"):
    hdr = ["LabVIEW Measurement\t", "Writer_Version\t2", "Reader_Version\t2", "Separator\tTab",
           "Decimal_Separator\t.", "Multi_Headings\tNo", f"X_Columns\t{xcols}", "***End_of_Header***\t", "",
           "Channels\t2\t", f"Samples\t{samples}\t{samples}", "X_Dimension\tTime\tTime", "X0\t0.0E+0\t0.0E+0",
           f"Delta_X\t{delta_x}\t{delta_x}", "***End_of_Header***\t",
           ("X_Value\t" if xcols == "One" else "") + "ldv\ttrigger\tComment"]
    return "\n".join(hdr + rows) + "\n"


def test_lvm_samples_is_the_first_write_not_the_rows(tmp_path):
    """'One header only' mode: Samples 10 (first write), 30 rows appended under it: every row is read."""
    rows = [f"{i * 1e-3:.6f}\t{0.01 * i:.6f}\t{-0.01 * i:.6f}" for i in range(30)]
    p = _write(tmp_path / "appended.lvm", _lvm(rows, samples=10))
    s = read_shot(p)
    assert s.n_samples == 30 and s.channels["ldv"][29] == pytest.approx(0.29)
    assert "Samples 10" in s.meta.header["notes"][0] and "30 rows" in s.meta.header["notes"][0]
    (d,) = inspect_file(str(p))
    assert d["sample_interval_s"] == pytest.approx(1e-3) and "Samples 10" in d["notes"][0]
    fewer = _write(tmp_path / "fewer.lvm", _lvm(rows[:4], samples=10))
    assert read_shot(fewer).n_samples == 4 and "4 rows" in read_shot(fewer).meta.header["notes"][0]
    cut = _write(tmp_path / "cut.lvm", _lvm(rows[:5] + ["0.005000\t0.05"], samples=10))
    with pytest.raises(ShotReadError, match=r"cut\.lvm, line 22.*2 fields, expected 3"):
        read_shot(cut)


def test_lvm_irregular_x_value_has_no_interval(tmp_path):
    """Single-point writes timed by software: X_Value steps of 0.9..1.6 ms; no interval is made up."""
    t = np.cumsum([0.0, 1e-3, 1.6e-3, 0.9e-3, 1.1e-3, 1.5e-3, 1.0e-3])
    rows = [f"{x:.6f}\t{0.1 * i:.6f}\t{0.2 * i:.6f}" for i, x in enumerate(t)]
    p = _write(tmp_path / "irregular.lvm", _lvm(rows, samples=1, delta_x="1.000000"))
    s = read_shot(p)
    np.testing.assert_allclose(s.time, np.round(t, 6), rtol=0, atol=1e-12)
    assert s.meta.header["sample_interval_s"] is None
    assert any("not uniform" in n for n in s.meta.header["notes"])
    (d,) = inspect_file(str(p))
    assert d["sample_interval_s"] is None and any("irregular" in n for n in d["notes"])
    # uniform one-sample writes (Delta_X 1 written by LabVIEW): the column's step, only the Samples note
    rows = [f"{i * 2e-3:.6f}\t{0.1 * i:.6f}\t0" for i in range(8)]
    (d,) = inspect_file(str(_write(tmp_path / "uniform.lvm", _lvm(rows, samples=1, delta_x="1.000000"))))
    assert d["sample_interval_s"] == pytest.approx(2e-3) and not any("uniform" in n for n in d["notes"])
