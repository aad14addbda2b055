"""Binary instrument formats (RigolWFM, pyuff, scipy.io behind the registry): the real samples with the numbers of
``../shared/instrument_samples/README.md``, files built from the format specifications with known numbers, content
detection, and every refusal with its message.
"""
import gzip
import shutil

import numpy as np
import pytest

import _binfiles as B
from ldvkit.commands.inspect import inspect_file
from ldvkit.io import ShotReadError, detect_format, read_shot
from _io_helpers import _refused


# ------------------------------------------------------------------------------------ real samples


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


# ------------------------------------------------------------------------------------ refusals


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
