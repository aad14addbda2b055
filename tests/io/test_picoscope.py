"""PicoScope readers (ldvkit.io.formats.picoscope): CSV exports and .mat.

Moved from test_io_binary.py, test_io_instruments.py, test_io_variants.py (issue 20: the io tests mirror the modules).
The layouts from test_io_variants.py reproduce the LAYOUT of a real export found in a public repository, with
synthetic numbers whose answer is known (each test's docstring names the model); no third-party file is copied.
"""
import numpy as np
import pytest

import _binfiles as B
from ldvkit.io import ShotReadError, detect_format, read_shot
from _io_helpers import _uniform, _write


NEG_INF = "-\u221e"     # PicoScope's over-range marker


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


def test_picoscope_mat(tmp_path):
    a, b = np.linspace(-1, 1, 300), np.linspace(0, 2, 300)
    p = B.picoscope_mat(tmp_path / "shot_1.mat", {"A": a, "B": b}, t0=-1e-4, dt=1e-6)
    s = read_shot(p)
    assert s.meta.format == "picoscope-mat" and list(s.channels) == ["Channel A", "Channel B"]
    _uniform(s, -1e-4, 1e-6)
    np.testing.assert_array_equal(s.channels["Channel B"], b)
    assert "V assumed" in s.meta.header["units_note"]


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
