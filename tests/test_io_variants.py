"""Layouts of instrument exports as different models and firmware write them.

Each fixture reproduces the LAYOUT of a real export found in a public repository (header lines,
separators, units rows, trailing commas, number formats), with synthetic numbers whose answer is
known; the docstring of each test names the model and where the layout was learned.  No third-party
file is copied.
"""
import json
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from ldvkit.io import ShotReadError, detect_format, read_records, read_shot
from ldvkit.io.formats import uniform_from_rounded

NEG_INF = "-\u221e"     # PicoScope's over-range marker


def _write(path, lines, *, crlf=False, encoding="utf-8"):
    end = "\r\n" if crlf else "\n"
    path.write_bytes((end.join(lines) + end).encode(encoding))
    return path


def _inspect(path):
    r = subprocess.run([sys.executable, "-m", "ldvkit", "inspect", str(path), "--json"], capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr + r.stdout
    return [json.loads(x) for x in r.stdout.splitlines() if x.strip()]


# ------------------------------------------------------------------------------------ Tektronix TDS/TBS
def _tds_lines(n, dt, trig, source="CH1", vunit="V", trailing=False):
    """TDS1000/2000/TBS1000 CSV: 18 metadata rows in columns 1-2 (3rd empty), time/value in 4-5."""
    meta = [("Record Length", f"{n:.6e}"), ("Sample Interval", f"{dt:.6e}"), ("Trigger Point", f"{trig:.12e}"),
            ("", ""), ("", ""), ("", ""), ("Source", source), ("Vertical Units", vunit),
            ("Vertical Scale", "5.000000e-01"), ("Vertical Offset", "0.000000e+00"), ("Horizontal Units", "s"),
            ("Horizontal Scale", "1.000000e-05"), ("Pt Fmt", "Y"), ("Yzero", "0.000000e+00"),
            ("Probe Atten", "1.000000e+00"), ("Model Number", "TBS1052B"), ("Serial Number", "C012345"),
            ("Firmware Version", "FV:v4.00")]
    out = []
    for i in range(n):
        k, v = meta[i] if i < len(meta) else ("", "")
        t = (i - trig) * dt
        out.append(f"{k},{v},,{t: .12f},{0.01 * i:.5f}" + ("," if trailing else ""))
    return out


@pytest.mark.parametrize("trailing", [False, True])
def test_tds_tbs_trailing_comma_crlf_math_amps(tmp_path, trailing):
    """TBS1000B/TDS2000C firmware ends every row with a comma (6 fields) and writes CRLF; a MATH source
    in amperes (current probe) keeps its unit; the file sits in ALL0001/ as F0001CH2.CSV.
    Layout: mbieker/V354:Messwerte/ALL0000/F0000CH1.CSV (TDS1012B) and Tektronix's TDS/TBS CSV notes."""
    d = tmp_path / "ALL0001"
    d.mkdir()
    p = _write(d / "F0001CH2.CSV", _tds_lines(40, 2e-7, 10, source="MATH", vunit="A", trailing=trailing), crlf=True)
    assert detect_format(p) == "tektronix-tds"
    s = read_shot(p)
    assert list(s.channels) == ["MATH"] and s.units == {"MATH": "A"}
    assert s.n_samples == 40 and s.sample_interval == pytest.approx(2e-7, rel=1e-9)
    assert s.t0 == pytest.approx(-10 * 2e-7, rel=1e-9) and s.time[10] == pytest.approx(0.0, abs=1e-15)
    assert s.channels["MATH"][5] == pytest.approx(0.05)
    (rec,) = _inspect(p)
    assert rec["format"] == "tektronix-tds" and rec["channels"] == ["MATH"] and rec["units"] == ["A"]
    assert rec["n_samples"] == 40


def test_tds_ref_source_pair(tmp_path):
    """A REF waveform and CH2 saved as two TDS files of one acquisition are merged (names from Source)."""
    a = _write(tmp_path / "F0002CH1.CSV", _tds_lines(30, 1e-6, 5, source="REFA"))
    b = _write(tmp_path / "F0002CH2.CSV", _tds_lines(30, 1e-6, 5, source="CH2"))
    s = read_shot([a, b])
    assert list(s.channels) == ["REFA", "CH2"] and s.n_samples == 30


# ------------------------------------------------------------------------------------ Tektronix 4/5/6, DPO
def _mso_header(model, n, dt, units, chans, trailing):
    c = "," if trailing else ""
    pad = "," * (len(chans) - 1) if not trailing else "," * len(chans)

    def row(key, value):
        return f"{key},{','.join([value] * len(chans))}{c}"
    return [f"Model,{model}{c}", f"Firmware Version,1.28{c}", pad, row("Waveform Type", "ANALOG"),
            row("Point Format", "Y"), row("Horizontal Units", "s"), row("Horizontal Scale", "1e-05"),
            row("Horizontal Delay", "0"), row("Sample Interval", repr(dt)), row("Record Length", str(n)),
            row("Gating", "0.0% to 100.0%"), row("Probe Attenuation", "1"), f"Vertical Units,{','.join(units)}{c}",
            row("Vertical Offset", "0"), row("Vertical Scale", "0.1"), row("Label", ""), f"TIME,{','.join(chans)}{c}"]


@pytest.mark.parametrize("trailing", [False, True])
def test_mso_multichannel_units(tmp_path, trailing):
    """MSO44/MSO64 'Save As CSV' of several channels: per-channel values on every header row (trailing comma
    on firmware 1.x), ``Vertical Units,V,A``.  Layout: tektronix/tm_data_types:tests/waveforms/analog_waveform.csv."""
    n, dt = 50, 4e-9
    lines = _mso_header("MSO64", n, dt, ["V", "A"], ["CH1", "CH3"], trailing)
    c = "," if trailing else ""
    lines += [f"{(i - 20) * dt:.6e},{0.001 * i:.4f},{-0.002 * i:.4f}{c}" for i in range(n)]
    p = _write(tmp_path / "tek0000ALL.csv", lines)
    assert detect_format(p) == "tektronix-mso"
    s = read_shot(p)
    assert list(s.channels) == ["CH1", "CH3"] and s.units == {"CH1": "V", "CH3": "A"}
    assert s.n_samples == n and s.sample_interval == pytest.approx(dt, rel=1e-6)
    assert s.t0 == pytest.approx(-20 * dt, rel=1e-6)
    assert s.channels["CH3"][10] == pytest.approx(-0.02)
    (rec,) = _inspect(p)
    assert rec["channels"] == ["CH1", "CH3"] and rec["units"] == ["V", "A"]


def test_dpo_record_length_first(tmp_path):
    """Older DPO/MSO2000-4000 CSV: ``Record Length`` first, no Model line, then ``TIME,CH1``."""
    n, dt = 25, 1e-6
    lines = [f"Record Length,{n}", f"Sample Interval,{dt}", "Trigger Point,5", "Trigger Time,0", "Horizontal Units,s",
             "Vertical Units,V", "", "TIME,CH1"]
    lines += [f"{(i - 5) * dt:.6e},{0.5 * i:.3f}" for i in range(n)]
    p = _write(tmp_path / "dpo.csv", lines)
    assert detect_format(p) == "tektronix-mso"
    s = read_shot(p)
    assert s.n_samples == n and s.t0 == pytest.approx(-5e-6) and list(s.channels) == ["CH1"]


# ------------------------------------------------------------------------------------ Keysight
def test_keysight_single_channel_plus_signs(tmp_path):
    """InfiniiVision 1000/2000 X single channel ``x-axis,1`` / ``second,Volt`` with explicit ``+`` signs and
    engineering exponents (``+15.42000E-06``); layout seen in several public READMEs quoting DSOX exports."""
    n, dt = 40, 10e-9
    lines = ["x-axis,1", "second,Volt"]
    for i in range(n):
        t = 15.42e-6 + i * dt
        lines.append(f"{t * 1e6:+.5f}E-06,{'+' if i % 2 == 0 else '-'}{21.76381648 + i:.8f}E-03")
    p = _write(tmp_path / "scope_3.csv", lines)
    assert detect_format(p) == "keysight"
    s = read_shot(p)
    assert list(s.channels) == ["1"] and s.units == {"1": "V"}
    assert s.n_samples == n and s.t0 == pytest.approx(15.42e-6) and s.sample_interval == pytest.approx(dt, rel=1e-6)
    assert s.channels["1"][1] == pytest.approx(-22.76381648e-3)


def test_keysight_trailing_comma_and_over_range(tmp_path):
    """``x-axis,1,2,`` with a trailing comma on every row; a clipped sample written as 9.9E+37."""
    lines = ["x-axis,1,2,", "second,Volt,Volt,"]
    lines += [f"{-1e-6 + i * 1e-8:.6E},{0.1 * i:.3E},{'9.9E+37' if i == 3 else '0.0E+00'}," for i in range(10)]
    p = _write(tmp_path / "scope_1.csv", lines)
    s = read_shot(p)
    assert list(s.channels) == ["1", "2"] and s.saturated and s.channels["2"][3] == np.inf
    assert s.n_samples == 10


# ------------------------------------------------------------------------------------ Rigol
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


# ------------------------------------------------------------------------------------ PicoScope
def test_picoscope_german_kanal_amperes(tmp_path):
    """German PicoScope 6: ``Zeit;Kanal A;Kanal B`` / ``(ms);(V);(A)``, decimal comma, blank line after the
    units row.  Channel names as written (``Kanal A``), a current channel keeps unit A."""
    lines = ["Zeit;Kanal A;Kanal B", "(ms);(V);(A)", ""]
    lines += [f"{-0.1 + i * 0.002:.8f};{0.5 * i:.8f};{-0.25 * i:.8f}".replace(".", ",") for i in range(30)]
    p = _write(tmp_path / "20251027-0003_15Pulse_02.csv", lines, crlf=True)
    assert detect_format(p) == "picoscope"
    s = read_shot(p)
    assert list(s.channels) == ["Kanal A", "Kanal B"] and s.units == {"Kanal A": "V", "Kanal B": "A"}
    assert s.t0 == pytest.approx(-1e-4) and s.sample_interval == pytest.approx(2e-6, rel=1e-6)
    assert s.channels["Kanal B"][2] == pytest.approx(-0.5)


def test_picoscope_lowercase_units_and_us(tmp_path):
    """``Zeit;Kanal A`` / ``(s);(v)`` (lower-case volt) and an English ``(us)`` export with ``Invert A`` math."""
    p = _write(tmp_path / "a.csv", ["Zeit;Kanal A", "(s);(v)"] + [f"{i * 1e-3:.5f};12,{i:05d}".replace(".", ",")
                                                                   for i in range(10)])
    s = read_shot(p)
    assert s.units == {"Kanal A": "V"} and s.sample_interval == pytest.approx(1e-3)
    lines = ["Time,Channel A,Channel B,Invert A", "(us),(mV),(V),(mV)", ""]
    lines += [f"{-5 + i * 0.5:.4f},{100 * i:.3f},{NEG_INF if i == 4 else '0.5'},{-100 * i:.3f}" for i in range(12)]
    p2 = _write(tmp_path / "b.csv", lines)
    s2 = read_shot(p2)
    assert list(s2.channels) == ["Channel A", "Channel B", "Invert A"]
    assert s2.units == {"Channel A": "V", "Channel B": "V", "Invert A": "V"}      # mV converted to V
    assert s2.channels["Channel A"][3] == pytest.approx(0.3) and s2.channels["Channel B"][4] == -np.inf
    assert s2.t0 == pytest.approx(-5e-6) and s2.sample_interval == pytest.approx(0.5e-6)


# ------------------------------------------------------------------------------------ LeCroy
def test_lecroy_maui_multichannel_latin1(tmp_path):
    """LeCroy MAUI 'Time, Ampl1, Ampl2' (spaces after commas), padded segment line, and an instrument line
    with a registered-sign byte in Latin-1 (``LECROYWaveRunner\\xae``).  Layout quoted in public readers
    of LeCroy CSV (``LECROYMAUI,0,Waveform`` ... ``Time, Ampl1, Ampl2, Ampl3, Ampl4``)."""
    lines = ["LECROYWaveRunner\u00ae,21153,Waveform", "Segments,1,SegmentSize,20", "Segment,TrigTime,TimeSinceSegment1",
             "#1,24-Feb-2016 16:34:36,0                 ", "Time, Ampl1, Ampl2"]
    lines += [f"{-5e-6 + i * 5e-7:.7e},{0.01 * i:.2f}, {-0.01 * i:.2f}" for i in range(20)]
    p = _write(tmp_path / "C1--trace--00000.txt", lines, encoding="latin-1")
    assert detect_format(p) == "lecroy"
    s = read_shot(p)
    assert list(s.channels) == ["Ampl1", "Ampl2"] and s.n_samples == 20
    assert s.t0 == pytest.approx(-5e-6) and s.sample_interval == pytest.approx(5e-7, rel=1e-6)
    assert s.channels["Ampl2"][3] == pytest.approx(-0.03)


def test_lecroy_histogram_refused(tmp_path):
    """A LeCroy histogram export (``Amplitude,Counts``) is not a waveform: the error names the line."""
    lines = ["LECROYWR620Zi,00000,Histogram", "Segments,1,SegmentSize,3", "Segment,TrigTime,TimeSinceSegment1",
             "#1,data,ora,0", "Amplitude,Counts", "0.1,3", "0.2,4", "0.3,5"]
    p = _write(tmp_path / "histo.txt", lines)
    with pytest.raises(ShotReadError, match=r"histo\.txt.*Histogram"):
        read_shot(p)


# ------------------------------------------------------------------------------------ LabVIEW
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


# ------------------------------------------------------------------------------------ Tektronix FastFrame
def test_mso_fastframe_frames_are_records(tmp_path):
    """MSO 4/5/6 FastFrame '_ALL.csv': ``FastFrame Count,3`` in the key,value header, then ``TIME,CH3,CH4`` and
    the frames one after another, each frame's time relative to its own trigger (layout read by a public
    FastFrame analysis script that splits rows by ``FastFrame Count``)."""
    n, dt, frames = 8, 1e-9, 3
    lines = ["Model,MSO58", "Firmware Version,1.30", "Waveform Type,ANALOG,ANALOG", "Horizontal Units,s,s",
             f"Sample Interval,{dt},{dt}", f"Record Length,{n},{n}", f"FastFrame Count,{frames},{frames}",
             "Vertical Units,V,V", "Label,,", "TIME,CH3,CH4"]
    for k in range(frames):
        lines += [f"{(i - 2) * dt:.4e},{k + 0.1 * i:.3f},{-k:.3f}" for i in range(n)]
    p = _write(tmp_path / "and-16mV-big_ALL.csv", lines)
    recs = read_records(p)
    assert len(recs) == frames and [r.meta.record for r in recs] == [1, 2, 3]
    assert recs[2].meta.source == f"{p}#3"
    for k, r in enumerate(recs):
        assert r.n_samples == n and r.t0 == pytest.approx(-2 * dt) and list(r.channels) == ["CH3", "CH4"]
        assert r.channels["CH3"][0] == pytest.approx(k) and r.channels["CH4"][0] == pytest.approx(-k)
    info = _inspect(p)
    assert [d["record"] for d in info] == [1, 2, 3] and info[1]["file"] == f"{p}#2"
    bad = _write(tmp_path / "cut_ALL.csv", lines[:-1])
    with pytest.raises(ShotReadError, match=r"cut_ALL\.csv, line 6: FastFrame Count 3 x Record Length 8 but 23"):
        read_records(bad)


def test_dpo_tds_layout_fastframe(tmp_path):
    """DPO/MSO5000/7000 one-channel CSV in the TDS layout (metadata columns 1-2, data 4-5) with a
    ``FastFrame Count`` row: frames of ``Record Length`` rows each (as read by a public read_scope_cvs)."""
    n, frames, dt = 10, 2, 2e-10
    meta = [("Record Length", str(n)), ("Sample Interval", repr(dt)), ("Trigger Point", "3"), ("Source", "CH2"),
            ("Vertical Units", "V"), ("Horizontal Units", "s"), ("FastFrame Count", str(frames))]
    lines = []
    for r in range(n * frames):
        k, v = meta[r] if r < len(meta) else ("", "")
        lines.append(f"{k},{v},,{((r % n) - 3) * dt:.5e},{r // n + 0.01 * (r % n):.3f}")
    p = _write(tmp_path / "C2_ff.csv", lines)
    assert detect_format(p) == "tektronix-tds"
    recs = read_records(p)
    assert len(recs) == 2 and all(r.n_samples == n for r in recs)
    assert recs[1].channels["CH2"][0] == pytest.approx(1.0) and recs[1].t0 == pytest.approx(-3 * dt)


# ------------------------------------------------------------------------------------ Keysight Infiniium
def _infiniium_header(n_seg, npts, xinc, xorgs):
    def row(label, vals):
        return f"{label}," + ",".join(str(v) for v in vals)
    return [row("", ["Channel 2"] * n_seg), row("Revision:", [0] * n_seg), row("Type:", ["raw"] * n_seg),
            row("Start:", [0] * n_seg), row("Points:", [npts] * n_seg), row("Count:", [1] * n_seg),
            row("XDispRange:", [1e-6] * n_seg), row("XDispOrg:", [-5e-7] * n_seg), row("XInc:", [xinc] * n_seg),
            row("XOrg:", xorgs), row("Units:", ["Second"] * n_seg), row("XReference:", [0] * n_seg),
            row("YDispRange:", [0.8] * n_seg), row("YDispOrg:", [0] * n_seg), row("YInc:", [1e-4] * n_seg),
            row("YOrg:", [0] * n_seg), row("Units:", ["Volt"] * n_seg), row("YReference:", [0] * n_seg),
            row("Frame:", ["DSO9254A:MY12345678"] * n_seg), row("Date:", ["13 DEC 2026"] * n_seg),
            row("Time:", ["10:00:00:00"] * n_seg), row("Time Since Seg 1::", [k * 1e-3 for k in range(n_seg)]),
            row("Max Bandwidth:", [2.5e9] * n_seg), row("Min Bandwidth:", [0] * n_seg)]


def test_infiniium_segmented_time_value_pairs(tmp_path):
    """Infiniium 'header on' CSV of a segmented acquisition: label rows with one value per segment
    (``Points:``, ``XInc:``, ``XOrg:``, ``Units:`` X then Y, ``Time Since Seg 1::``), then rows of
    time,value pairs, one pair per segment.  Layout described (row by row, checked against real files)
    in a public Infiniium CSV -> HDF5 converter."""
    npts, xinc, xorgs = 12, 5e-10, [-2e-9, -2.5e-9]
    lines = _infiniium_header(2, npts, xinc, xorgs)
    lines += [",".join(f"{xorgs[k] + i * xinc:.6e},{0.01 * i + k:.4f}" for k in range(2)) for i in range(npts)]
    p = _write(tmp_path / "CH2.csv", lines)
    assert detect_format(p) == "keysight"
    recs = read_records(p)
    assert len(recs) == 2 and [list(r.channels) for r in recs] == [["2"], ["2"]]
    assert recs[1].t0 == pytest.approx(-2.5e-9) and recs[0].sample_interval == pytest.approx(xinc, rel=1e-6)
    assert recs[1].channels["2"][3] == pytest.approx(1.03) and recs[0].units == {"2": "V"}
    assert recs[1].meta.header["Time Since Seg 1"] == "0.0,0.001"


def test_infiniium_key_value_values_only(tmp_path):
    """``Key:value`` header ending in ``Data:`` and one value per row (Keysight's own bin2csv/csv2bin
    tools write and read this form): t = XOrg + n XInc, no channel title -> ``1``."""
    npts = 15
    lines = ["Revision:0", "Type:raw", "Start:0", f"Points:{npts}", "Count:1", "XDispRange:1e-06",
             "XDispOrg:-5e-07", "XInc:2e-09", "XOrg:-1e-08", "XUnits:Second", "YUnits:Volt", "Frame:MSOS804A:MY1",
             "Date:13 DEC 2026", "Time:10:00:00:00", "Max Bandwidth:8000000000", "Min Bandwidth:0", "Data:"]
    lines += [f"{0.1 * i:.3f}" for i in range(npts)]
    p = _write(tmp_path / "wave.csv", lines)
    assert detect_format(p) == "keysight"
    s = read_shot(p)
    assert list(s.channels) == ["1"] and s.n_samples == npts and s.t0 == pytest.approx(-1e-8)
    assert s.sample_interval == pytest.approx(2e-9) and s.channels["1"][4] == pytest.approx(0.4)
    with pytest.raises(ShotReadError, match=r"wave2\.csv, line 4: Points 16 but 15 data rows"):
        read_shot(_write(tmp_path / "wave2.csv", [x.replace(f"Points:{npts}", "Points:16") for x in lines]))


def test_picoscope_digital_and_ns(tmp_path):
    """PicoScope MSO export ``Time,Channel A,D15,D12`` / ``(ns),(mV),(Binary),(Binary)`` (layout quoted in a
    public CTF write-up of PicoScope traces): digital channels keep unit 'Binary', mV becomes V."""
    lines = ["Time,Channel A,D15,D12", "(ns),(mV),(Binary),(Binary)", ""]
    lines += [f"{-100 + 8 * i:.1f},{250.0 * (i % 2):.2f},{i % 2},{(i // 2) % 2}" for i in range(16)]
    p = _write(tmp_path / "trace_01.csv", lines)
    s = read_shot(p)
    assert s.units == {"Channel A": "V", "D15": "Binary", "D12": "Binary"}
    assert s.t0 == pytest.approx(-1e-7) and s.sample_interval == pytest.approx(8e-9)
    assert s.channels["Channel A"][1] == pytest.approx(0.25) and s.channels["D12"][2] == 1.0


# ------------------------------------------------------------------------------------ TDMS
def test_tdms_time_channel_group(tmp_path):
    """A TDMS group written from arrays (no waveform properties) with a ``Time`` channel, as LabVIEW's
    Write to TDMS does for plain arrays: the time channel is the axis, the others are channels."""
    nptdms = pytest.importorskip("nptdms")
    p = tmp_path / "arrays.tdms"
    t = -1e-4 + np.arange(20) * 1e-6
    with nptdms.TdmsWriter(str(p)) as w:
        w.write_segment([nptdms.GroupObject("Measured"),
                         nptdms.ChannelObject("Measured", "Time", t * 1e3, properties={"unit_string": "ms"}),
                         nptdms.ChannelObject("Measured", "LDV", np.sin(np.arange(20.0)),
                                              properties={"unit_string": "V"}),
                         nptdms.ChannelObject("Measured", "Piezo", np.arange(20.0))])
    s = read_shot(p)
    assert list(s.channels) == ["LDV", "Piezo"] and s.units == {"LDV": "V", "Piezo": "V"}
    np.testing.assert_allclose(s.time, t, rtol=1e-12)
    (rec,) = _inspect(p)
    assert rec["format"] == "tdms" and rec["n_samples"] == 20
    q = tmp_path / "notime.tdms"
    with nptdms.TdmsWriter(str(q)) as w:
        w.write_segment([nptdms.GroupObject("g"), nptdms.ChannelObject("g", "a", np.arange(3.0))])
    with pytest.raises(ShotReadError, match=r"notime\.tdms: group 'g' channel 'a' has no wf_increment"):
        read_shot(q)


def test_tbs1000c_key_value_capital_s(tmp_path):
    """TBS1052C/TBS2000 single-channel CSV: key,value header with a truly empty line and
    ``Horizontal Units,S`` (capital S), then ``TIME,CH1`` (layout quoted in a public TBS1052C shock-test parser)."""
    lines = ["Model,TBS1052C", "Firmware Version,v2015-08-04", "", "Point Format,Y", "Horizontal Units,S",
             "Sample Interval,0.00016", "Record Length,20", "Vertical Units,V", "Vertical Scale,0.5", "Label,",
             "TIME,CH1"] + [f"{-1.6e-3 + i * 1.6e-4:.3e},{0.02 * i:.2f}" for i in range(20)]
    p = _write(tmp_path / "TEK0000.CSV", lines, crlf=True)
    assert detect_format(p) == "tektronix-mso"
    s = read_shot(p)
    assert list(s.channels) == ["CH1"] and s.n_samples == 20 and s.sample_interval == pytest.approx(1.6e-4)
    assert s.t0 == pytest.approx(-1.6e-3) and s.meta.header["Model"] == "TBS1052C"


# ------------------------------------------------------------------------------------ Siglent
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


@pytest.mark.parametrize("fmt", ["tds", "keysight", "rigol"])
def test_values_beyond_named_columns_are_refused(tmp_path, fmt):
    """A value in a field the header does not name (a third data column) is an error naming the line and
    column, not silently left out; empty trailing fields are fine."""
    if fmt == "tds":
        lines = _tds_lines(12, 1e-6, 2, trailing=True)
        lines[7] = lines[7] + "0.5"
        line, col = 8, 6
    elif fmt == "keysight":
        lines = ["x-axis,1", "second,Volt"] + [f"{i}e-6,0.1," for i in range(8)]
        lines[5] = "3e-6,0.1,7.0"
        line, col = 6, 3
    else:
        lines = ["X,CH1,Start,Increment,", "Sequence,Volt,0,1e-6,"] + [f"{i},0.1," for i in range(8)]
        lines[4] = "2,0.1,0.2"
        line, col = 5, 3
    p = _write(tmp_path / "extra.csv", lines)
    with pytest.raises(ShotReadError, match=rf"extra\.csv, line {line}, column {col}: field {col} holds"):
        read_shot(p)


# ------------------------------------------------------------------------------------ rounded time columns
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


def test_dpo_record_length_first_with_trailing_commas(tmp_path):
    """``Record Length,25,,,`` (header row padded with commas, no data in columns 4-5) is the key,value layout,
    not the TDS one."""
    lines = ["Record Length,25,,,", "Sample Interval,1e-06,,,", "Horizontal Units,s,,,", "TIME,CH1,,,"]
    lines += [f"{(i - 5) * 1e-6:.6e},{0.5 * i:.3f},,," for i in range(25)]
    p = _write(tmp_path / "dpo2.csv", lines)
    assert detect_format(p) == "tektronix-mso"
    assert read_shot(p).n_samples == 25
