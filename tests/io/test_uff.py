"""UFF dataset 58 reader and writer (ldvkit.io.formats.uff).

Moved from test_io_binary.py (issue 20: the io tests mirror the modules).
"""

import numpy as np

import _binfiles as B
from ldvkit.io import read_records, read_shot
from _io_helpers import _refused, _uniform


def test_uff58_samples(samples):
    a = read_shot(samples / "uff58_mic_ascii.uff")
    assert a.meta.format == "uff58" and a.n_samples == 79292 and list(a.units.values()) == ["Pa"]
    _uniform(a, 0.0, 1.52588e-5)
    assert a.meta.header["channels"][0]["id1"] == "Mic 01.0Scalar"
    b = read_shot(samples / "uff58_binary8byte.uff")
    assert b.n_samples == 250
    _uniform(b, 0.0, 0.01)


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


def test_refuse_uff_not_time_response_and_truncated(tmp_path):
    spec = B.uff58_set(np.abs(np.sin(np.arange(64.0))), dt=10.0, func_type=4, id1="H1")
    spec["abscissa_spec_data_type"] = 18
    _refused(B.uff58(tmp_path / "frf.uff", [spec]), "frequency response function.*not a time response")
    psd = B.uff58_set(np.ones(64), dt=10.0, func_type=9, id1="PSD")
    _refused(B.uff58(tmp_path / "psd.uff", [psd]), "power spectral density")
    p = B.uff58(tmp_path / "t.uff", [B.uff58_set(np.ones(64), dt=1e-6)])
    (tmp_path / "cut.uff").write_bytes(p.read_bytes()[:-300])
    _refused(tmp_path / "cut.uff", "truncated")
