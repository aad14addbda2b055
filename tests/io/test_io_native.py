"""Native ldvkit shot CSV: exact round trip, header handling, bad input errors."""
import gzip

import numpy as np
import pytest

from ldvkit import Shot
from ldvkit.io import ShotReadError, detect_format, read_records, read_shot, write_shot


def make_shot(n=500, fs=1e6, phase=0.37e-6, **meta):
    t = -2e-4 + phase + np.arange(n) / fs
    rng = np.random.default_rng(0)
    q = 20 / 4096
    ldv = np.round((0.5 * np.sin(2 * np.pi * 5e3 * t) + rng.normal(0, 0.01, n)) / q) * q
    trig = rng.normal(0, 1, n)            # full float64 noise: shortest round-trip text must be exact
    m = dict(particle=3, repetition=2, angle_deg=45.0, scale_m_s_per_V=0.125, striker_velocity_m_s=0.9413,
             ldv_channel="ldv", trigger_channel="trigger", case="R1")
    m.update(meta)
    return Shot(t, {"ldv": ldv, "trigger": trig}, meta=m)


@pytest.mark.parametrize("name", ["shot.csv", "shot.csv.gz"])
def test_native_round_trip_is_exact(tmp_path, name):
    s = make_shot()
    s.channels["ldv"][7] = np.inf
    s.channels["trigger"][9] = -np.inf
    paths = write_shot(s, tmp_path / name)
    assert paths == [tmp_path / name]
    assert detect_format(paths[0]) == "native"
    r = read_shot(paths[0])
    np.testing.assert_array_equal(r.time, s.time)
    np.testing.assert_array_equal(r.ldv, s.ldv)
    np.testing.assert_array_equal(r.trigger, s.trigger)
    assert r.saturated and r.saturated_channels() == ["ldv", "trigger"]
    m = r.meta
    assert (m.particle, m.repetition, m.angle_deg, m.scale_m_s_per_V, m.striker_velocity_m_s, m.case) == \
        (3, 2, 45.0, 0.125, 0.9413, "R1")
    assert (m.ldv_channel, m.trigger_channel, m.format, m.record) == ("ldv", "trigger", "native", None)
    assert r.units == {"ldv": "V", "trigger": "V"}
    if name.endswith(".gz"):
        assert gzip.decompress(paths[0].read_bytes()).startswith(b"# ldvkit_shot: 1\n")
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]     # no temp file left


def test_native_layout_and_unknown_velocity(tmp_path):
    s = make_shot(n=3, striker_velocity_m_s=None, case=None)
    p = write_shot(s, tmp_path / "a.csv")[0]
    lines = p.read_text().splitlines()
    assert lines[0] == "# ldvkit_shot: 1"
    assert f"# sample_rate_hz: {s.sample_rate!r}" in lines
    assert not any("striker_velocity_m_s" in x for x in lines)
    assert lines[-4] == "time_s,ldv_V,trigger_V"
    assert read_shot(p).meta.striker_velocity_m_s is None


def test_digits_option_states_precision(tmp_path):
    s = make_shot()
    p = write_shot(s, tmp_path / "a.csv", digits=6)[0]
    r = read_shot(p)
    np.testing.assert_allclose(r.trigger, s.trigger, rtol=5e-6, atol=0)
    assert not np.array_equal(r.trigger, s.trigger)


def test_native_writer_refuses_nan_and_non_volts(tmp_path):
    s = make_shot()
    s.channels["ldv"][3] = np.nan
    with pytest.raises(ValueError, match="NaN at sample 3"):
        write_shot(s, tmp_path / "a.csv")
    s = make_shot()
    s.units["ldv"] = "m/s"
    with pytest.raises(ValueError, match="volts"):
        write_shot(s, tmp_path / "a.csv")
    with pytest.raises(ValueError, match="Unknown format: 'hdf'"):
        write_shot(make_shot(), tmp_path / "a.csv", format="hdf")
    assert not (tmp_path / "a.csv").exists()


def _native_text():
    return ("# ldvkit_shot: 1\n# particle: 2\n# repetition: 1\n# sample_rate_hz: 1000000.0\n"
            "time_s,ldv_V,trigger_V\n0.0,1.0,2.0\n1e-06,1.5,2.5\n2e-06,1.25,2.25\n")


@pytest.mark.parametrize("mangle, line, column, match", [
    (lambda s: s.replace("1e-06,1.5", "1e-06,abc"), 7, 2, "'abc'.*not a number"),
    (lambda s: s.replace("1e-06,1.5,2.5", "1e-06,1.5"), 7, 2, "2 fields, expected 3"),
    (lambda s: s.replace("2e-06", "1e-06"), 8, 1, "repeats the previous"),
    (lambda s: s.replace("2e-06", "-1e-06"), 8, 1, "goes backwards"),
    (lambda s: s[:-3], 8, None, "truncated"),
    (lambda s: s.replace("# particle: 2", "# particle: two"), 2, None, "particle = 'two', expected a positive int"),
    (lambda s: s.replace("1000000.0", "2000000.0"), 4, None, "disagrees with the time column"),
    (lambda s: s.replace("# ldvkit_shot: 1", "# ldvkit_shot: 7"), 1, None, "version '7', expected 1"),
    (lambda s: s.replace("time_s,ldv_V", "time,ldv_V"), 5, None, "expected time_s,ldv_V,trigger_V"),
    (lambda s: s.replace("1e-06,1.5,2.5", "1e-06,1.5,"), 7, 3, "empty cell"),
    (lambda s: s.replace("1e-06,1.5,2.5", "1e-06,1.5,nan"), 7, 3, "not a number|NaN"),
])
def test_native_bad_input_names_file_and_line(tmp_path, mangle, line, column, match):
    p = tmp_path / "bad.csv"
    p.write_text(mangle(_native_text()))
    with pytest.raises(ShotReadError, match=match) as e:
        read_shot(p, format="native")
    assert e.value.path == str(p) and e.value.line == line and e.value.column == column
    assert str(p) in str(e.value)


def test_native_accepts_bom_crlf_and_over_range_tokens(tmp_path):
    p = tmp_path / "w.csv"
    text = _native_text().replace("1.5,2.5", "9.9E37,-Infinity").replace("1.25,", "-9.91e37,")
    p.write_bytes(b"\xef\xbb\xbf" + text.replace("\n", "\r\n").encode())
    r = read_shot(p)
    np.testing.assert_array_equal(r.ldv, [1.0, np.inf, -np.inf])
    np.testing.assert_array_equal(r.trigger, [2.0, -np.inf, 2.25])
    assert r.saturated and r.meta.particle == 2


@pytest.mark.parametrize("content, match", [
    (b"", "empty"),
    (b"\x00\x01\x02binary\xff" * 50, "binary"),
    (b"\x1f\x8b\x08\x00garbage", "gzip"),
])
def test_empty_binary_and_broken_gzip(tmp_path, content, match):
    p = tmp_path / "x.csv.gz" if content.startswith(b"\x1f\x8b") else tmp_path / "x.csv"
    p.write_bytes(content)
    with pytest.raises(ShotReadError, match=match) as e:
        read_records(p)
    assert e.value.path == str(p)


def test_read_never_writes_next_to_data(tmp_path):
    p = write_shot(make_shot(), tmp_path / "a.csv.gz")[0]
    before = sorted(tmp_path.iterdir())
    mtime = p.stat().st_mtime_ns
    read_shot(p)
    assert sorted(tmp_path.iterdir()) == before and p.stat().st_mtime_ns == mtime
