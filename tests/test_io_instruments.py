"""Instrument readers on real exports (../shared/instrument_samples) and on files ldvkit's writers made."""
import gzip
import shutil
import sys

import numpy as np
import pytest

from ldvkit import Shot
from ldvkit.io import ShotReadError, detect_format, read_records, read_shot, write_shot


# ------------------------------------------------------------------ real exports (README table numbers)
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


def test_keysight_real(instrument_samples):
    p = instrument_samples / "keysight_scope_0.csv"
    assert detect_format(p) == "keysight"
    s = read_shot(p)
    assert list(s.channels) == ["1", "2"] and s.units == {"1": "V", "2": "V"}
    assert s.t0 == -1e-6 and s.n_samples == 2000
    assert s.sample_interval == pytest.approx(1e-9, rel=1e-6)
    assert s.channels["1"][0] == pytest.approx(-402.01005e-6, rel=1e-12)


def test_rigol_real(instrument_samples):
    p = instrument_samples / "rigol_DS1054Z-A.csv"
    assert detect_format(p) == "rigol"
    s = read_shot(p)
    assert list(s.channels) == ["CH1", "CH2", "CH3", "CH4"] and s.n_samples == 1200
    np.testing.assert_allclose(s.time, -3e-7 + np.arange(1200) * 5e-10, rtol=0, atol=1e-22)
    assert s.channels["CH1"][0] == 3.28 and s.channels["CH3"][-1] == 3.36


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


def test_real_file_gzipped(instrument_samples, tmp_path):
    src = instrument_samples / "keysight_scope_0.csv"
    gz = tmp_path / "scope.csv.gz"
    gz.write_bytes(gzip.compress(src.read_bytes()))
    a, b = read_shot(src), read_shot(gz)
    np.testing.assert_array_equal(a.time, b.time)
    np.testing.assert_array_equal(a.channels["2"], b.channels["2"])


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


# ------------------------------------------------------------------ round trips through ldvkit's writers
def demo_shot(n=300, over=True):
    t = -3e-5 + 0.123e-6 + np.arange(n) * 1e-7
    rng = np.random.default_rng(3)
    ldv, trig = rng.normal(size=n), 4 * np.exp(-((t - 1e-6) / 2e-6) ** 2)
    if over:
        ldv[10], ldv[11] = np.inf, -np.inf
    return Shot(t, {"trig": trig, "vel": ldv}, meta=dict(ldv_channel="vel", trigger_channel="trig"))


@pytest.mark.parametrize("fmt, detected, names", [
    ("keysight", "keysight", ["1", "2"]),
    ("tektronix", "tektronix-mso", ["CH1", "CH2"]),
    ("picoscope", "picoscope", ["Channel A", "Channel B"]),
    ("tektronix-tds", "tektronix-tds", ["CH1", "CH2"]),
])
@pytest.mark.parametrize("gz", [False, True])
def test_writer_reader_round_trip(tmp_path, fmt, detected, names, gz):
    s = demo_shot()
    paths = write_shot(s, tmp_path / ("shot.csv" + (".gz" if gz else "")), format=fmt)
    assert len(paths) == (2 if fmt == "tektronix-tds" else 1)
    assert all(detect_format(p) == detected for p in paths)
    r = read_shot(paths if len(paths) > 1 else paths[0])
    assert list(r.channels) == names                                  # LDV first, trigger second
    np.testing.assert_array_equal(r.channels[names[0]], s.channels["vel"])
    np.testing.assert_array_equal(r.channels[names[1]], s.channels["trig"])
    if fmt == "picoscope":                                            # time written in ms
        np.testing.assert_allclose(r.time, s.time, rtol=4e-16, atol=0)
    else:
        np.testing.assert_array_equal(r.time, s.time)
    assert r.saturated and r.saturated_channels() == [names[0]]
    assert r.meta.format == detected


def test_over_range_values(tmp_path):
    p = tmp_path / "k.csv"
    p.write_text("x-axis,1,2\nsecond,Volt,Volt\n0,9.9E37,1\n1E-09,-9.91E+37,2\n2E-09,1e38,-Infinity\n")
    s = read_shot(p)
    np.testing.assert_array_equal(s.channels["1"], [np.inf, -np.inf, np.inf])
    np.testing.assert_array_equal(s.channels["2"], [1, 2, -np.inf])
    assert s.saturated


def test_picoscope_localized(tmp_path):
    p = tmp_path / "pico.csv"
    text = ("Time;Channel A;Channel B\n(\u00b5s);(mV);(V)\n\n"
            "-1,5;10,0;0,5\n-0,5;\u221e;0,25\n0,5;-20,5;-\u221e\n")
    p.write_bytes(text.replace("\n", "\r\n").encode("utf-8"))
    assert detect_format(p) == "picoscope"
    s = read_shot(p)
    np.testing.assert_allclose(s.time, [-1.5e-6, -0.5e-6, 0.5e-6], rtol=1e-15)
    np.testing.assert_allclose(s.channels["Channel A"], [0.01, np.inf, -0.0205], rtol=1e-15)
    assert s.units == {"Channel A": "V", "Channel B": "V"}
    np.testing.assert_array_equal(s.channels["Channel B"], [0.5, 0.25, -np.inf])
    p.write_bytes(text.replace("0,25", "0.25").encode())
    with pytest.raises(ShotReadError, match="'0.25'") as e:
        read_shot(p)
    assert (e.value.line, e.value.column) == (5, 3)


def test_lecroy_segments(tmp_path):
    p = tmp_path / "C1Trace00000.csv"
    lines = ["LECROYWR6100A,13017,Waveform", "Segments,3,SegmentSize,4", "Segment,TrigTime,TimeSinceSegment1"]
    lines += [f"#{k},10-Feb-2014 15:22:0{k},{k - 1}.0" for k in (1, 2, 3)] + ["Time,Ampl"]
    for k in range(3):
        lines += [f"{(i - 1) * 1e-6!r},{10 * k + i}" for i in range(4)]
    p.write_text("\n".join(lines) + "\n")
    assert detect_format(p) == "lecroy"
    recs = read_records(p)
    assert [r.meta.record for r in recs] == [1, 2, 3]
    assert [r.meta.source for r in recs] == [f"{p}#{k}" for k in (1, 2, 3)]
    np.testing.assert_array_equal(recs[2].channels["Ampl"], [20, 21, 22, 23])
    np.testing.assert_allclose(recs[1].time, [-1e-6, 0, 1e-6, 2e-6])
    with pytest.raises(ShotReadError, match="holds 3 records"):
        read_shot(p)
    assert read_shot(p, record=2).channels["Ampl"][0] == 10
    with pytest.raises(ShotReadError, match="record 4 requested, file holds 3"):
        read_shot(p, record=4)
    p.write_text("\n".join(lines[:-2]) + "\n")
    with pytest.raises(ShotReadError, match="expected Segments x SegmentSize"):
        read_records(p)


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


def test_columns_on_instrument_file_selects_and_renames(tmp_path):
    p = write_shot(demo_shot(over=False), tmp_path / "k.csv", format="keysight")[0]
    s = read_shot(p, columns={"ldv": "1"})
    assert list(s.channels) == ["ldv"]
    with pytest.raises(ShotReadError, match="not in the file"):
        read_shot(p, columns={"ldv": "7"})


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


def test_tdms_groups_are_records(tmp_path):
    nptdms = pytest.importorskip("nptdms")
    p = tmp_path / "shot.tdms"
    with nptdms.TdmsWriter(str(p)) as w:
        for g, off in (("shot1", -2e-4), ("shot2", -1e-4)):
            props = {"wf_increment": 1e-6, "wf_start_offset": off, "unit_string": "V"}
            w.write_segment([nptdms.GroupObject(g),
                             nptdms.ChannelObject(g, "CH1", np.arange(5.0) + (off > -2e-4), properties=props),
                             nptdms.ChannelObject(g, "CH2", np.array([0, 1, 9.9e37, 1, 0.0]), properties=props)])
    assert detect_format(p) == "tdms"
    recs = read_records(p)
    assert [r.meta.source for r in recs] == [f"{p}#1", f"{p}#2"]
    np.testing.assert_allclose(recs[1].time, -1e-4 + np.arange(5) * 1e-6)
    np.testing.assert_array_equal(recs[1].channels["CH1"], np.arange(5.0) + 1)
    assert recs[0].saturated and recs[0].channels["CH2"][2] == np.inf


def test_tdms_without_nptdms(tmp_path, monkeypatch):
    p = tmp_path / "x.tdms"
    p.write_bytes(b"TDSm" + b"\x00" * 60)
    monkeypatch.setitem(sys.modules, "nptdms", None)
    with pytest.raises(ShotReadError, match="npTDMS"):
        read_records(p)


def test_unrecognized_and_missing(tmp_path):
    p = tmp_path / "x.csv"
    p.write_text("# just a comment\n")
    with pytest.raises(ShotReadError, match="not recognized"):
        detect_format(p)
    with pytest.raises(FileNotFoundError):
        read_shot(tmp_path / "nope.csv")
    with pytest.raises(ValueError, match="Unknown format: 'scope'"):
        shutil.copy(p, tmp_path / "y.csv")
        read_shot(tmp_path / "y.csv", format="scope")
