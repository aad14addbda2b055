"""Property tests of the binary readers: a truncated or corrupted file is a ShotReadError naming the file, never
another exception, and never a silently shorter record (a read that succeeds returns the full file's records)."""
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import _binfiles as B
from ldvkit.io import ShotReadError, read_records

SAMPLES = (Path(__file__).resolve().parents[1] / ".." / "shared" / "instrument_samples").resolve()
SETTINGS = dict(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def _built(tmp: Path) -> dict:
    """Small binary files of every built kind (name -> bytes)."""
    rng = np.random.default_rng(3)
    out = {}
    out["k.bin"] = B.keysight_bin(tmp / "k.bin", [
        dict(label=c, data=rng.normal(size=64), x_origin=-1e-5, x_increment=1e-7, segment=s, time_tag=0.1 * s)
        for s in (1, 2) for c in ("1", "2")]).read_bytes()
    out["a.isf"] = B.isf(tmp / "a.isf", rng.integers(-3000, 3000, 128)).read_bytes()
    sets = [B.uff58_set(rng.normal(size=64), dt=1e-6, node=n, id1=i, binary=b)
            for n, b in ((1, 0), (2, 1)) for i in ("Vib", "Ref1")]
    out["a.uff"] = B.uff58(tmp / "a.uff", sets).read_bytes()
    out["a.mat"] = B.picoscope_mat(tmp / "a.mat", {"A": rng.normal(size=64), "B": rng.normal(size=64)}, t0=0.0,
                                   dt=1e-6).read_bytes()
    for f in ("lecroy_3_sequence.trc", "rigol_DS1102E-D.wfm", "keysight_agilent_1.bin"):
        if (SAMPLES / f).is_file():
            out[f] = (SAMPLES / f).read_bytes()
    return out


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("bin")
    raw = _built(tmp)
    full = {}
    for name, data in raw.items():
        p = tmp / name
        p.write_bytes(data)
        full[name] = read_records(p)
    return raw, full


def _same(a, b):
    return len(a) == len(b) and all(x.n_samples == y.n_samples and list(x.channels) == list(y.channels) and
                                    all(np.array_equal(x.channels[c], y.channels[c]) for c in x.channels)
                                    for x, y in zip(a, b))


@settings(**SETTINGS)
@given(data=st.data())
def test_truncation_is_a_shot_read_error(files, tmp_path, data):
    raw, full = files
    name = data.draw(st.sampled_from(sorted(raw)))
    cut = data.draw(st.integers(0, len(raw[name]) - 1))
    p = tmp_path / name
    p.write_bytes(raw[name][:cut])
    try:
        recs = read_records(p)
    except ShotReadError as e:
        assert str(p) in str(e)
        return
    assert _same(recs, full[name]), f"{name} cut at {cut}/{len(raw[name])} read as a different record"


@settings(**SETTINGS)
@given(data=st.data())
def test_corrupted_header_bytes_never_crash(files, tmp_path, data):
    raw, full = files
    name = data.draw(st.sampled_from(sorted(raw)))
    b = bytearray(raw[name])
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(0, min(len(b), 400) - 1))
        b[i] = data.draw(st.integers(0, 255))
    p = tmp_path / name
    p.write_bytes(bytes(b))
    try:
        read_records(p)
    except ShotReadError as e:
        assert str(p) in str(e)
