"""Binary instrument formats (RigolWFM, pyuff, scipy.io behind the registry): the real samples with the numbers of
``../shared/instrument_samples/README.md``, files built from the format specifications with known numbers, content
detection, and every refusal with its message.
"""
import gzip
import shutil
import struct
from pathlib import Path

import numpy as np
import pytest

import _binfiles as B
from ldvkit.commands.inspect import inspect_file
from ldvkit.io import ShotReadError, detect_format, read_records, read_shot

SAMPLES = Path(__file__).resolve().parents[1] / ".." / "shared" / "instrument_samples"


@pytest.fixture
def samples():
    d = SAMPLES.resolve()
    if not d.is_dir():
        pytest.skip("../shared/instrument_samples not present")
    return d


def _uniform(s, t0, dt):
    """The time axis is t0 + k dt exactly as the header states (not a library's time array)."""
    np.testing.assert_allclose(s.time, t0 + np.arange(s.n_samples) * dt, rtol=0, atol=1e-9 * abs(dt))


# ------------------------------------------------------------------------------------ real samples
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


def test_keysight_agilent_bin(samples):
    s = read_shot(samples / "keysight_agilent_1.bin")
    assert s.meta.format == "keysight-bin" and list(s.channels) == ["1"] and s.units["1"] == "V"
    assert s.n_samples == 2000
    _uniform(s, -5.000631603125e-4, 5e-7)
    assert s.t0 == pytest.approx(-5.000632e-4, abs=1e-10)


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


def test_uff58_samples(samples):
    a = read_shot(samples / "uff58_mic_ascii.uff")
    assert a.meta.format == "uff58" and a.n_samples == 79292 and list(a.units.values()) == ["Pa"]
    _uniform(a, 0.0, 1.52588e-5)
    assert a.meta.header["channels"][0]["id1"] == "Mic 01.0Scalar"
    b = read_shot(samples / "uff58_binary8byte.uff")
    assert b.n_samples == 250
    _uniform(b, 0.0, 0.01)


def test_inspect_json_binary_names(samples):
    names = {"rigol_DS1102E-D.wfm": "rigol-wfm", "keysight_agilent_1.bin": "keysight-bin",
             "lecroy_4.trc": "lecroy-trc", "tek_mso64_analog_waveform.wfm": "tektronix-wfm",
             "uff58_mic_ascii.uff": "uff58"}
    for f, fmt in names.items():
        (d,) = inspect_file(str(samples / f))
        assert d["format"] == fmt and {"n_samples", "sample_interval_s", "t0_s", "channels", "units"} <= set(d)
    rows = inspect_file(str(samples / "lecroy_3_sequence.trc"))
    assert [r["record"] for r in rows] == list(range(1, 21)) and rows[0]["sample_interval_s"] == pytest.approx(1e-9)


def test_detection_by_content_not_extension(samples, tmp_path):
    shutil.copy(samples / "lecroy_4.trc", tmp_path / "C2trace00000.000")
    shutil.copy(samples / "rigol_DS1102E-D.wfm", tmp_path / "scope_noext")
    shutil.copy(samples / "keysight_agilent_1.bin", tmp_path / "capture.dat")
    (tmp_path / "gz.trc.gz").write_bytes(gzip.compress((samples / "lecroy_4.trc").read_bytes()))
    assert detect_format(tmp_path / "C2trace00000.000") == "lecroy-trc"
    assert detect_format(tmp_path / "scope_noext") == "rigol-wfm"
    assert detect_format(tmp_path / "capture.dat") == "keysight-bin"
    g = read_shot(tmp_path / "gz.trc.gz")
    np.testing.assert_array_equal(g.channels["C2"], read_shot(samples / "lecroy_4.trc").channels["C2"])


# ------------------------------------------------------------------------------------ built from the specs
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


def test_isf_axis_channel_and_wfid(tmp_path):
    codes = np.arange(-500, 500, dtype=np.int16)
    p = B.isf(tmp_path / "TEK0001.ISF", codes, xincr=4e-7, xzero=-2e-4, pt_off=5, ymult=2e-3, yoff=10, yzero=0.5,
              wfid="Ch2, DC coupling, 5.0E-1 V/div, 4.0E-5 s/div, 1000 points, Sample mode")
    s = read_shot(p)
    assert s.meta.format == "tektronix-isf" and list(s.channels) == ["CH2"]
    _uniform(s, -2e-4 - 5 * 4e-7, 4e-7)
    np.testing.assert_allclose(s.channels["CH2"], 0.5 + 2e-3 * (codes - 10.0), rtol=1e-6)
    assert s.meta.header["WFID"].startswith("Ch2, DC coupling")


def test_uff58_points_and_reference_channels(tmp_path):
    t = np.arange(200) * 1e-6
    sets = []
    for node in (7, 8):
        # the vibrometer names the reference channel's DOF (node 100 +x) as its reference: one acquisition
        sets.append(B.uff58_set(np.sin(t * 1e4 * node), dt=1e-6, t0=-5e-5, node=node, id1="Vib", unit="m/s", spec=11,
                                binary=1, ref_node=100, ref_dir=1))
        sets.append(B.uff58_set(np.cos(t * 1e4), dt=1e-6, t0=-5e-5, node=100, direction=1, id1="Ref1", unit="V",
                                spec=0, binary=1))
    p = B.uff58(tmp_path / "scan.uff", sets)
    recs = read_records(p)
    assert len(recs) == 2 and [r.meta.header["point"] for r in recs] == [7, 8]
    for r, node in zip(recs, (7, 8)):
        assert r.units == {"Vib": "m/s", "Ref1": "V"}
        _uniform(r, -5e-5, 1e-6)
        np.testing.assert_array_equal(r.channels["Vib"], np.sin(t * 1e4 * node))


def test_picoscope_mat(tmp_path):
    a, b = np.linspace(-1, 1, 300), np.linspace(0, 2, 300)
    p = B.picoscope_mat(tmp_path / "shot_1.mat", {"A": a, "B": b}, t0=-1e-4, dt=1e-6)
    s = read_shot(p)
    assert s.meta.format == "picoscope-mat" and list(s.channels) == ["Channel A", "Channel B"]
    _uniform(s, -1e-4, 1e-6)
    np.testing.assert_array_equal(s.channels["Channel B"], b)
    assert "V assumed" in s.meta.header["units_note"]


# ------------------------------------------------------------------------------------ refusals
def _refused(path, match):
    with pytest.raises(ShotReadError, match=match) as e:
        read_records(path)
    assert str(path) in str(e.value)
    return e.value


def test_refuse_isf_envelope_and_truncated(tmp_path):
    codes = np.arange(100, dtype=np.int16)
    _refused(B.isf(tmp_path / "env.isf", codes, pt_fmt="ENV"), "PT_FMT ENV")
    _refused(B.isf(tmp_path / "short.isf", codes, nr_pt=200), r"NR_PT 200 but the curve holds 100.*truncated")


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


def test_refuse_lecroy_extrema_and_truncated(samples, tmp_path):
    raw = bytearray((samples / "lecroy_4.trc").read_bytes())
    pos = raw.find(b"WAVEDESC")
    raw[pos + 316:pos + 318] = struct.pack("<H", 6)          # RECORD_TYPE = extrema
    (tmp_path / "ext.trc").write_bytes(bytes(raw))
    _refused(tmp_path / "ext.trc", "extrema")
    (tmp_path / "cut.trc").write_bytes((samples / "lecroy_4.trc").read_bytes()[:700])
    _refused(tmp_path / "cut.trc", "truncated")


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


def test_refuse_tek_truncated(samples, tmp_path):
    (tmp_path / "cut.wfm").write_bytes((samples / "tek_mso64_analog_waveform.wfm").read_bytes()[:60000])
    _refused(tmp_path / "cut.wfm", r"header says 100974 bytes, the file has 60000")


def test_refuse_uff_not_time_response_and_truncated(tmp_path):
    spec = B.uff58_set(np.abs(np.sin(np.arange(64.0))), dt=10.0, func_type=4, id1="H1")
    spec["abscissa_spec_data_type"] = 18
    _refused(B.uff58(tmp_path / "frf.uff", [spec]), "frequency response function.*not a time response")
    psd = B.uff58_set(np.ones(64), dt=10.0, func_type=9, id1="PSD")
    _refused(B.uff58(tmp_path / "psd.uff", [psd]), "power spectral density")
    p = B.uff58(tmp_path / "t.uff", [B.uff58_set(np.ones(64), dt=1e-6)])
    (tmp_path / "cut.uff").write_bytes(p.read_bytes()[:-300])
    _refused(tmp_path / "cut.uff", "truncated")


def test_refuse_psdata_svd_pvd_with_what_to_do(tmp_path):
    for name in ("run1.psdata", "scan.svd", "point.pvd"):
        (tmp_path / name).write_bytes(b"\xd0\xcf\x11\xe0\xa1\xb1\x1a\xe1" + bytes(600))
    e = _refused(tmp_path / "run1.psdata", "PicoScope")
    assert "picoscope /c file.psdata /f mat /b all" in str(e)
    for name in ("scan.svd", "point.pvd"):
        e = _refused(tmp_path / name, "Polytec")
        assert "UFF" in str(e) and "time" in str(e)
    with pytest.raises(ShotReadError, match="Polytec"):
        detect_format(tmp_path / "scan.svd")


def test_refuse_picoscope_mat_length_and_unknown_binary(tmp_path):
    _refused(B.picoscope_mat(tmp_path / "m.mat", {"A": np.ones(10)}, t0=0.0, dt=1e-6, length=20), "truncated")
    (tmp_path / "blob.bin").write_bytes(bytes(range(256)) * 4)
    e = _refused(tmp_path / "blob.bin", "binary formats read")
    assert "LeCroy .trc" in str(e)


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
