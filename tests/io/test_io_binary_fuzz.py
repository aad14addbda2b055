"""Property tests of the binary readers: a truncated or corrupted file is a ShotReadError naming the file, never
another exception, and never a silently shorter record (a read that succeeds returns the full file's records; a UFF file cut exactly on a
dataset boundary is a valid UFF file of its first datasets, which is all a reader can tell)."""
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import _binfiles as B
from ldvkit.io import ShotReadError, read_records

SAMPLES = (Path(__file__).resolve().parents[2] / ".." / "shared" / "instrument_samples").resolve()
SETTINGS = dict(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def _built(tmp: Path) -> dict:
    """Small binary files of every built kind (name -> bytes)."""
    rng = np.random.default_rng(3)
    out = {}
    out["k.bin"] = B.keysight_bin(tmp / "k.bin", [
        dict(label=c, data=rng.normal(size=64), x_origin=-1e-5, x_increment=1e-7, segment=s, time_tag=0.1 * s)
        for s in (1, 2) for c in ("1", "2")]).read_bytes()
    out["a.isf"] = B.isf(tmp / "a.isf", rng.integers(-3000, 3000, 128)).read_bytes()
    sets = [B.uff58_set(rng.normal(size=64), dt=1e-6, binary=b,
                        **(dict(node=n, id1="Vib", ref_node=100, ref_dir=1) if i == "Vib" else
                           dict(node=100, direction=1, id1="Ref1")))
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


def _leading_datasets(a, b):
    """`a` holds the first datasets of `b`: its points in order, all complete but the last, which holds a leading
    subset of that point's channels; every value equal."""
    if not a or len(a) > len(b):
        return False
    for k, (x, y) in enumerate(zip(a, b)):
        names, full_names = list(x.channels), list(y.channels)
        if x.n_samples != y.n_samples or names != full_names[:len(names)]:
            return False
        if k < len(a) - 1 and names != full_names:
            return False
        if not all(np.array_equal(x.channels[c], y.channels[c]) for c in names):
            return False
    return True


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
    if name.endswith(".uff") and raw[name][:cut].rstrip().endswith(b"-1"):
        # UFF has no dataset count: a cut on a dataset boundary is a valid file of the first datasets.
        assert _same(recs, full[name]) or _leading_datasets(recs, full[name]), \
            f"{name} cut at a dataset boundary ({cut}/{len(raw[name])}) is not its leading datasets"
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
