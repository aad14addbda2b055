"""NI TDMS reader (ldvkit.io.formats.tdms, optional npTDMS).

Moved from test_io_instruments.py, test_io_variants.py (issue 20: the io tests mirror the modules).
The layouts from test_io_variants.py reproduce the LAYOUT of a real export found in a public repository, with
synthetic numbers whose answer is known (each test's docstring names the model); no third-party file is copied.
"""
import sys

import numpy as np
import pytest

from ldvkit.io import ShotReadError, detect_format, read_records, read_shot
from _io_helpers import _inspect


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
