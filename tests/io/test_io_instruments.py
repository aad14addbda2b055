"""Instrument readers on real exports (../shared/instrument_samples) and on files ldvkit's writers made."""
import gzip
import shutil

import numpy as np
import pytest

from ldvkit import Shot
from ldvkit.io import ShotReadError, detect_format, read_shot, write_shot


# ------------------------------------------------------------------ real exports (README table numbers)


def test_real_file_gzipped(instrument_samples, tmp_path):
    src = instrument_samples / "keysight_scope_0.csv"
    gz = tmp_path / "scope.csv.gz"
    gz.write_bytes(gzip.compress(src.read_bytes()))
    a, b = read_shot(src), read_shot(gz)
    np.testing.assert_array_equal(a.time, b.time)
    np.testing.assert_array_equal(a.channels["2"], b.channels["2"])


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


def test_columns_on_instrument_file_selects_and_renames(tmp_path):
    p = write_shot(demo_shot(over=False), tmp_path / "k.csv", format="keysight")[0]
    s = read_shot(p, columns={"ldv": "1"})
    assert list(s.channels) == ["ldv"]
    with pytest.raises(ShotReadError, match="not in the file"):
        read_shot(p, columns={"ldv": "7"})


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
