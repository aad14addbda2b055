"""Keysight/Agilent readers (ldvkit.io.formats.keysight): CSV exports (InfiniiVision, Infiniium) and .bin.

Moved from test_io_binary.py, test_io_instruments.py, test_io_variants.py (issue 20: the io tests mirror the modules).
The layouts from test_io_variants.py reproduce the LAYOUT of a real export found in a public repository, with
synthetic numbers whose answer is known (each test's docstring names the model); no third-party file is copied.
"""

import numpy as np
import pytest

import _binfiles as B
from ldvkit.io import ShotReadError, detect_format, read_records, read_shot
from _io_helpers import _refused, _uniform, _write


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


def test_keysight_real(instrument_samples):
    p = instrument_samples / "keysight_scope_0.csv"
    assert detect_format(p) == "keysight"
    s = read_shot(p)
    assert list(s.channels) == ["1", "2"] and s.units == {"1": "V", "2": "V"}
    assert s.t0 == -1e-6 and s.n_samples == 2000
    assert s.sample_interval == pytest.approx(1e-9, rel=1e-6)
    assert s.channels["1"][0] == pytest.approx(-402.01005e-6, rel=1e-12)


def test_keysight_agilent_bin(samples):
    s = read_shot(samples / "keysight_agilent_1.bin")
    assert s.meta.format == "keysight-bin" and list(s.channels) == ["1"] and s.units["1"] == "V"
    assert s.n_samples == 2000
    _uniform(s, -5.000631603125e-4, 5e-7)
    assert s.t0 == pytest.approx(-5.000632e-4, abs=1e-10)


def test_keysight_segments_are_records(tmp_path):
    rng = np.random.default_rng(1)
    recs = []
    for seg in (1, 2, 3):
        for ch in ("1", "2"):
            recs.append(dict(label=ch, data=rng.normal(size=100).astype("f4"), x_origin=-2e-5, x_increment=2e-7,
                             segment=seg, time_tag=0.25 * (seg - 1)))
    p = B.keysight_bin(tmp_path / "seg.bin", recs)
    out = read_records(p)
    assert len(out) == 3 and [o.meta.header["time_tag_s"] for o in out] == [0.0, 0.25, 0.5]
    for k, o in enumerate(out):
        assert list(o.channels) == ["1", "2"] and o.meta.source == f"{p}#{k + 1}"
        _uniform(o, -2e-5, 2e-7)
        np.testing.assert_array_equal(o.channels["2"], recs[2 * k + 1]["data"].astype(np.float64))


def test_refuse_keysight_peak_detect_logic_truncated(tmp_path):
    d = np.zeros(50, dtype="<f4").tobytes()
    pk = dict(label="1", x_origin=0.0, x_increment=1e-6, n_pts=50, waveform_type=2, buffers=[(2, 4, d), (3, 4, d)])
    _refused(B.keysight_bin(tmp_path / "pk.bin", [pk]), "peak-detect")
    lg = dict(label="D0-7", x_origin=0.0, x_increment=1e-6, n_pts=50, waveform_type=6,
              buffers=[(5, 1, bytes(50))])
    _refused(B.keysight_bin(tmp_path / "lg.bin", [lg]), "only logic")
    ok = B.keysight_bin(tmp_path / "ok.bin", [dict(label="1", data=np.ones(50), x_origin=0.0, x_increment=1e-6)])
    (tmp_path / "cut.bin").write_bytes(ok.read_bytes()[:-40])
    _refused(tmp_path / "cut.bin", "truncated")
    _refused(B.keysight_bin(tmp_path / "n.bin", [dict(label="1", data=np.ones(5), x_origin=0.0, x_increment=1e-6)],
                            n_declared=2), "truncated")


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
