"""LeCroy readers (ldvkit.io.formats.lecroy): MAUI CSV exports and .trc.

Moved from test_io_binary.py, test_io_instruments.py, test_io_variants.py (issue 20: the io tests mirror the modules).
The layouts from test_io_variants.py reproduce the LAYOUT of a real export found in a public repository, with
synthetic numbers whose answer is known (each test's docstring names the model); no third-party file is copied.
"""
import struct

import numpy as np
import pytest

from ldvkit.io import ShotReadError, detect_format, read_records, read_shot
from _io_helpers import _refused, _uniform, _write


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


def test_lecroy_single_and_sequence(samples):
    s = read_shot(samples / "lecroy_4.trc")
    assert s.meta.format == "lecroy-trc" and list(s.channels) == ["C2"] and s.n_samples == 502
    assert s.sample_interval == pytest.approx(9.9999997e-10, rel=1e-7)
    assert s.t0 == pytest.approx(-1.20745e-7, rel=1e-5)
    assert s.meta.header["instrument"] == "LECROYWR64Xi-A"
    recs = read_records(samples / "lecroy_3_sequence.trc")
    assert len(recs) == 20 and all(r.n_samples == 502 for r in recs)
    assert [r.meta.source for r in recs] == [f"{samples / 'lecroy_3_sequence.trc'}#{k}" for k in range(1, 21)]
    trig = [r.meta.header["trigger_time_s"] for r in recs]
    assert trig[0] == 0.0 and np.all(np.diff(trig) > 0)
    for r in recs:       # each segment on its own trigger's axis: t0 = its trigger offset, within one sample
        _uniform(r, r.meta.header["trigger_offset_s"], 9.999999717180685e-10)
        assert -3.7e-7 < r.t0 < -3.6e-7
    from RigolWFM import lecroy
    joined = lecroy.from_file(str(samples / "lecroy_3_sequence.trc")).header.channel_data[1]
    np.testing.assert_array_equal(np.concatenate([r.channels["C2"] for r in recs]), joined)


def test_refuse_lecroy_extrema_and_truncated(samples, tmp_path):
    raw = bytearray((samples / "lecroy_4.trc").read_bytes())
    pos = raw.find(b"WAVEDESC")
    raw[pos + 316:pos + 318] = struct.pack("<H", 6)          # RECORD_TYPE = extrema
    (tmp_path / "ext.trc").write_bytes(bytes(raw))
    _refused(tmp_path / "ext.trc", "extrema")
    (tmp_path / "cut.trc").write_bytes((samples / "lecroy_4.trc").read_bytes()[:700])
    _refused(tmp_path / "cut.trc", "truncated")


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
