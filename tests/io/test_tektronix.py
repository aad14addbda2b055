"""Tektronix readers (ldvkit.io.formats.tektronix): TDS/TBS/MSO/DPO CSV exports, .wfm and .isf.

Moved from test_io_binary.py, test_io_instruments.py, test_io_variants.py (issue 20: the io tests mirror the modules).
The layouts from test_io_variants.py reproduce the LAYOUT of a real export found in a public repository, with
synthetic numbers whose answer is known (each test's docstring names the model); no third-party file is copied.
"""

import numpy as np
import pytest

import _binfiles as B
from ldvkit.commands.inspect import inspect_file
from ldvkit.io import ShotReadError, detect_format, read_records, read_shot
from _io_helpers import _inspect, _refused, _tds_lines, _uniform, _write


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


def test_tektronix_tds_real(instrument_samples):
    p1 = instrument_samples / "tek_tds1012b_F0000CH1.CSV"
    p2 = instrument_samples / "tek_tds1012b_F0000CH2.CSV"
    assert detect_format(p1) == detect_format(p2) == "tektronix-tds"
    s = read_shot(p1)
    assert s.n_samples == 2500 and list(s.channels) == ["CH1"] and s.units == {"CH1": "V"}
    assert s.sample_interval == pytest.approx(2e-7, rel=1e-9)
    assert s.time[140] == pytest.approx(0.0, abs=1e-12)          # Trigger Point 140
    assert s.t0 == pytest.approx(-28e-6, rel=1e-12)
    assert s.channels["CH1"][0] == -9.8 and s.meta.header["Model Number"] == "TDS1012B"
    both = read_shot([p1, p2])
    assert list(both.channels) == ["CH1", "CH2"] and both.n_samples == 2500
    assert both.channels["CH2"][3] == 0.002
    assert both.meta.source == f"{p1}+{p2}"


def test_tektronix_mso_real(instrument_samples):
    p = instrument_samples / "tek_mso64_analog_waveform.csv"
    assert detect_format(p) == "tektronix-mso"
    s = read_shot(p)
    assert s.n_samples == 50000 and list(s.channels) == ["REF7"] and s.units["REF7"] == "V"
    assert s.sample_interval == pytest.approx(4e-11, rel=1e-6)
    zero = float(s.meta.header["Zero Index"])
    assert zero == 24999.16015625                                 # fractional Zero Index kept
    assert s.t0 == pytest.approx(-zero * 4e-11, abs=1e-3 * 4e-11)
    assert s.channels["REF7"][0] == -0.148


def test_tds_truncated_and_wrong_interval(instrument_samples, tmp_path):
    lines = (instrument_samples / "tek_tds1012b_F0000CH1.CSV").read_text().splitlines(keepends=True)
    p = tmp_path / "short.CSV"
    p.write_text("".join(lines[:-10]))
    with pytest.raises(ShotReadError, match="Record Length 2.500000e\\+03 but 2490 data rows") as e:
        read_shot(p)
    assert e.value.line == 1
    p.write_text("".join(lines).replace("Sample Interval,2.000000e-07", "Sample Interval,4.000000e-07"))
    with pytest.raises(ShotReadError, match="Sample Interval|sample interval") as e:
        read_shot(p)
    assert e.value.line == 2
    p.write_text("".join(lines)[:-30])            # cut inside the last line
    with pytest.raises(ShotReadError, match="truncated") as e:
        read_shot(p)
    assert e.value.line == 2500


def test_per_channel_files_must_share_time(instrument_samples, tmp_path):
    src = (instrument_samples / "tek_tds1012b_F0000CH2.CSV").read_text()
    p2 = tmp_path / "F0000CH2.CSV"
    p2.write_text(src.replace("-0.000028000000", "-0.000028100000"))
    p1 = instrument_samples / "tek_tds1012b_F0000CH1.CSV"
    with pytest.raises(ShotReadError, match="per-channel files") as e:
        read_shot([p1, p2])
    assert str(p1) in str(e.value) and str(p2) in str(e.value)


def test_tektronix_wfm_equals_its_csv(samples):
    w = read_shot(samples / "tek_mso64_analog_waveform.wfm")
    c = read_shot(samples / "tek_mso64_analog_waveform.csv")
    assert w.meta.format == "tektronix-wfm" and w.n_samples == c.n_samples == 50000
    _uniform(w, -1e-6, 4e-11)
    # the CSV places the samples Tek's tt_offset (0.84 sample) after the header's dim_offset
    assert abs(w.t0 - c.t0) < w.sample_interval
    shift = w.meta.header["tt_offset_samples"] * 4e-11
    np.testing.assert_allclose(c.time, w.time + shift, rtol=0, atol=1e-14)     # CSV: 9 significant digits
    # values sample by sample: the CSV prints 3 decimals of the same ADC codes (wfm values are float32)
    np.testing.assert_allclose(w.channels["CH1"], c.channels["REF7"], rtol=0, atol=1e-7)


def test_isf_axis_channel_and_wfid(tmp_path):
    codes = np.arange(-500, 500, dtype=np.int16)
    p = B.isf(tmp_path / "TEK0001.ISF", codes, xincr=4e-7, xzero=-2e-4, pt_off=5, ymult=2e-3, yoff=10, yzero=0.5,
              wfid="Ch2, DC coupling, 5.0E-1 V/div, 4.0E-5 s/div, 1000 points, Sample mode")
    s = read_shot(p)
    assert s.meta.format == "tektronix-isf" and list(s.channels) == ["CH2"]
    _uniform(s, -2e-4 - 5 * 4e-7, 4e-7)
    np.testing.assert_allclose(s.channels["CH2"], 0.5 + 2e-3 * (codes - 10.0), rtol=1e-6)
    assert s.meta.header["WFID"].startswith("Ch2, DC coupling")


def test_refuse_isf_envelope_and_truncated(tmp_path):
    codes = np.arange(100, dtype=np.int16)
    _refused(B.isf(tmp_path / "env.isf", codes, pt_fmt="ENV"), "PT_FMT ENV")
    _refused(B.isf(tmp_path / "short.isf", codes, nr_pt=200), r"NR_PT 200 but the curve holds 100.*truncated")


def test_refuse_tek_truncated(samples, tmp_path):
    (tmp_path / "cut.wfm").write_bytes((samples / "tek_mso64_analog_waveform.wfm").read_bytes()[:60000])
    _refused(tmp_path / "cut.wfm", r"header says 100974 bytes, the file has 60000")


def test_tek_fastframe_frames_are_records(samples, tmp_path):
    p, data0 = B.tek_fastframe(tmp_path / "ff.wfm", (samples / "tek_mso64_analog_waveform.wfm").read_bytes(), 4)
    recs = read_records(p)
    assert [r.meta.source for r in recs] == [f"{p}#{k}" for k in range(1, 5)]
    assert [r.meta.header["trigger_time_s"] for r in recs] == pytest.approx([0.0, 1e-3, 2e-3, 3e-3], abs=1e-12)
    for k, r in enumerate(recs):
        _uniform(r, -1e-6, 4e-11)            # each frame on its own trigger's axis
        np.testing.assert_array_equal(r.channels["CH1"], np.roll(recs[0].channels["CH1"], 100 * k))
    assert [r.meta.header["tt_offset_samples"] for r in recs][1:] == pytest.approx([0.1, 0.2, 0.3])
    rows = inspect_file(str(p))
    assert [r["record"] for r in rows] == [1, 2, 3, 4] and rows[2]["format"] == "tektronix-wfm"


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


def test_dpo_record_length_first_with_trailing_commas(tmp_path):
    """``Record Length,25,,,`` (header row padded with commas, no data in columns 4-5) is the key,value layout,
    not the TDS one."""
    lines = ["Record Length,25,,,", "Sample Interval,1e-06,,,", "Horizontal Units,s,,,", "TIME,CH1,,,"]
    lines += [f"{(i - 5) * 1e-6:.6e},{0.5 * i:.3f},,," for i in range(25)]
    p = _write(tmp_path / "dpo2.csv", lines)
    assert detect_format(p) == "tektronix-mso"
    assert read_shot(p).n_samples == 25
