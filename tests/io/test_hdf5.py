"""ldvkit.io.hdf5: SurfaceMap and ShotSet round trips, layout, atomic writes, input protection."""
import os

import h5py
import numpy as np
import pytest

import sim
from ldvkit import align, stitch, synth
from ldvkit.io import hdf5
from ldvkit.shot import Shot
from ldvkit.surface import SurfaceMap


@pytest.fixture(scope="module")
def processed():
    run = synth.generate("R1", repetitions=3, particles=[1, 2, 3, 5], seed=41)
    return run, align.process(run.shots)


@pytest.fixture
def surface(processed):
    return stitch.stitch(processed[1])


def _same_map(a: SurfaceMap, b: SurfaceMap):
    for name in ("t", "particles", "v", "positions_m", "masses_kg", "heavy", "striker_velocity_m_s", "repetitions",
                 "bead_beta"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype.kind == y.dtype.kind, name
        assert np.array_equal(x, y, equal_nan=True), name
    assert a.v0_nominal == b.v0_nominal and a.striker_mass_kg == b.striker_mass_kg
    assert a.stitching == b.stitching
    assert a.chain == b.chain


def test_map_round_trip_and_layout(surface, tmp_path):
    assert surface.missing[:, 3].all()             # particle 4 was not measured: NaN
    path = hdf5.save_map(surface, tmp_path / "stitched.h5", provenance={"run": "test"})
    back = hdf5.load_map(path)
    _same_map(surface, back)
    assert back.provenance["run"] == "test" and back.provenance["stitching"] == "rescaled"
    with h5py.File(path, "r") as f:
        g = f["map"]
        assert g["v"].shape == surface.v.shape and g["t"].attrs["units"] == "s"
        assert g["heavy"].dtype == bool and list(g["particles"][()]) == [1, 2, 3, 4, 5]
        assert g["striker_velocity_m_s"].shape == (3, 5)
        assert g.attrs["format_version"] == hdf5.FORMAT_VERSION and "ldvkit_version" in g.attrs
        assert "provenance" in g.attrs and f.attrs["kind"] == "surface_map"
    assert os.listdir(tmp_path) == ["stitched.h5"]        # no temporary file left behind


def test_simulation_map_round_trip(tmp_path):
    res = sim.simulate(sim.paper_chain("AR1", n_beads=5), 0.1e-3, striker=sim.Striker(0.9))
    m = SurfaceMap.from_result(res)
    _same_map(m, hdf5.load_map(hdf5.save_map(m, tmp_path / "sim_map.h5")))


def test_shotset_round_trip(processed, tmp_path):
    run, P = processed
    raw = run.shots.copy()
    raw.errors = [("x.csv", "line 2: bad")]
    raw.ignored_files = ["notes.txt"]
    back = hdf5.load_shotset(hdf5.save_shotset(raw, tmp_path / "raw.h5"))
    assert len(back) == len(raw) and back.errors == [("x.csv", "line 2: bad")] and back.ignored_files == ["notes.txt"]
    for a, b in zip(raw, back):
        assert np.array_equal(a.time, b.time)
        assert a.channels.keys() == b.channels.keys()
        assert all(np.array_equal(a.channels[k], b.channels[k]) for k in a.channels)
        assert a.units == b.units and a.meta == b.meta
    assert back.experiment.to_toml() == raw.experiment.to_toml()
    # aligned shots of a Processed keep their processing logs
    back2 = hdf5.load_shotset(hdf5.save_shotset(P, tmp_path / "aligned.h5"))
    assert back2[0].meta.processing == P.shots[0].meta.processing and len(back2[0].meta.processing) >= 5
    assert back2[0].units["ldv"] == "m/s"
    with h5py.File(tmp_path / "aligned.h5", "r") as f:
        procs = f["shotset/shots/000000"].attrs["processing"]
        assert any("cosine correction" in (p.decode() if isinstance(p, bytes) else p) for p in procs)
    # a plain list of shots
    shots = [Shot(np.arange(4.0), {"a": np.ones(4)}, meta={"particle": 2, "header": {"k": "v"}})]
    b3 = hdf5.load_shotset(hdf5.save_shotset(shots, tmp_path / "list.h5"))
    assert b3[0].meta.particle == 2 and b3[0].meta.header == {"k": "v"} and b3.experiment is None


def test_crash_leaves_the_old_file(surface, tmp_path, monkeypatch):
    path = tmp_path / "stitched.h5"
    hdf5.save_map(surface, path)
    before = path.read_bytes()
    original = h5py.Group.create_dataset
    calls = {"n": 0}

    def failing(self, name, *a, **k):
        calls["n"] += 1
        if calls["n"] == 3:
            raise OSError("disk full (simulated)")
        return original(self, name, *a, **k)
    monkeypatch.setattr(h5py.Group, "create_dataset", failing)
    with pytest.raises(OSError, match="disk full"):
        hdf5.save_map(surface, path)
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert os.listdir(tmp_path) == ["stitched.h5"]


def test_refuses_to_overwrite_inputs(tmp_path, processed, surface):
    folder = tmp_path / "shots"
    run = synth.generate("AR1", repetitions=1, particles=[1, 2], seed=3)
    synth.write_folder(run, folder)
    from ldvkit.io import read_folder
    ss = read_folder(folder)
    first = folder / ss.shots[0].meta.source
    for target in (first, folder / "experiment.toml"):
        before = target.read_bytes()
        with pytest.raises(ValueError, match="input"):
            hdf5.save_shotset(ss, target)
        with pytest.raises(ValueError, match="input"):
            hdf5.save_shotset(align.process(ss, xcorr_check=False), target)
        assert target.read_bytes() == before
    # a map loaded from a file is not written back onto it (also through another spelling of the path)
    p = hdf5.save_map(surface, tmp_path / "m.h5")
    m = hdf5.load_map(p)
    with pytest.raises(ValueError, match="input"):
        hdf5.save_map(m, tmp_path / "." / "m.h5")
    ssb = hdf5.load_shotset(hdf5.save_shotset(ss, tmp_path / "s.h5"))
    with pytest.raises(ValueError, match="input"):
        hdf5.save_shotset(ssb, tmp_path / "s.h5")
    hdf5.save_map(m, tmp_path / "m2.h5")            # elsewhere is fine
    # an existing file that is not HDF5 is never replaced
    notes = tmp_path / "notes.txt"
    notes.write_text("keep me")
    with pytest.raises(ValueError, match="not an HDF5"):
        hdf5.save_map(surface, notes)
    assert notes.read_text() == "keep me"


def test_bad_files(tmp_path, surface):
    p = hdf5.save_map(surface, tmp_path / "m.h5")
    with h5py.File(p, "a") as f:
        f["map"].attrs["format_version"] = hdf5.FORMAT_VERSION + 1
    with pytest.raises(ValueError, match="newer"):
        hdf5.load_map(p)
    q = tmp_path / "other.h5"
    with h5py.File(q, "w") as f:
        f.create_group("stuff")
    with pytest.raises(ValueError, match="no /map"):
        hdf5.load_map(q)
    with pytest.raises(ValueError, match="no /shotset"):
        hdf5.load_shotset(q)
    r = hdf5.save_map(surface, tmp_path / "r.h5")
    with h5py.File(r, "a") as f:
        del f["map/v"]
    with pytest.raises(KeyError, match="map/v"):
        hdf5.load_map(r)


def test_surfacemap_save_load_methods(surface, tmp_path):
    p = surface.save(tmp_path / "x.h5")
    _same_map(surface, SurfaceMap.load(p))


def test_unreadable_files_keep_their_identity_through_hdf5(processed, tmp_path):
    from ldvkit.shot import UnreadableFile
    run, _ = processed
    raw = run.shots.copy()
    raw.errors = [UnreadableFile("p04_r2.csv", "line 2: bad", 4, 2, 0.95), ("y.csv", "gone")]
    back = hdf5.load_shotset(hdf5.save_shotset(raw, tmp_path / "raw.h5"))
    assert back.errors == [("p04_r2.csv", "line 2: bad"), ("y.csv", "gone")]
    e, f = back.errors
    assert (e.particle, e.repetition, e.striker_velocity_m_s) == (4, 2, 0.95) and f.particle is None
    # a Processed writes its rejected records, identity included
    P = align.process(raw)
    back = hdf5.load_shotset(hdf5.save_shotset(P, tmp_path / "p.h5"))
    assert [(x.file, x.particle) for x in back.errors] == [("p04_r2.csv", 4), ("y.csv", None)]


def test_surface_layer_does_not_import_io():
    """The map's HDF5 layout lives at the surface layer (ldvkit._h5map); io.hdf5 re-exports it."""
    import ast
    import pathlib

    import ldvkit
    root = pathlib.Path(ldvkit.__file__).parent
    for name in ("surface.py", "_h5map.py", "shot.py", "_stats.py", "records.py"):
        tree = ast.parse((root / name).read_text())
        mods = [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
        mods += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
        assert not [m for m in mods if m.startswith(("io", ".io", "ldvkit.io", "report", "ldvkit.report"))], name
    assert hdf5.save_map.__module__ == "ldvkit._h5map" and hdf5.load_map is __import__(
        "ldvkit._h5map", fromlist=["load_map"]).load_map


def test_map_layout_is_the_documented_one_stored_uncompressed(surface, tmp_path):
    """save_map stores every dataset contiguous and uncompressed (fast on big maps: noisy float64 barely
    compresses), with the names, shapes, dtypes, units and attributes of the documented layout; the map
    round-trips bit for bit, NaN included."""
    surface.v[1, 0, ::7] = np.nan
    path = hdf5.save_map(surface, tmp_path / "stitched.h5", provenance={"run": "test", "n": 3})
    _same_map(surface, hdf5.load_map(path))
    n_rep, n_p, n_t = surface.v.shape
    with h5py.File(path, "r") as f:
        assert set(f.attrs) == {"format_version", "ldvkit_version", "kind", "created_utc"}
        g = f["map"]
        assert {"format_version", "ldvkit_version", "v0_nominal", "stitching", "provenance",
                "provenance.run", "provenance.n"} <= set(g.attrs)
        want = {"t": ((n_t,), "f", "s"), "particles": ((n_p,), "i", None), "v": ((n_rep, n_p, n_t), "f", "m/s"),
                "positions_m": ((n_p,), "f", "m"), "masses_kg": ((n_p,), "f", "kg"), "heavy": ((n_p,), "b", None),
                "striker_velocity_m_s": ((n_rep, n_p), "f", "m/s"), "repetitions": ((n_rep,), "i", None)}
        for name, (shape, kind, unit) in want.items():
            ds = g[name]
            assert ds.shape == shape and ds.dtype.kind == kind, name
            assert ds.attrs.get("units") == unit, name
            assert ds.compression is None and ds.chunks is None, name
        assert g["v"].dtype == surface.v.dtype
        np.testing.assert_array_equal(g["v"][()], surface.v)
