"""Issue 19, section 3: results that print and plot themselves, the user's own chain in one call, the map in
xarray (in memory and from stitched.h5's dimension scales), sweep.png."""
import dataclasses
import inspect
import json
import pickle
import re
import shutil
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import h5py  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402

import sim  # noqa: E402
from ldvkit import SurfaceMap, align, analysis, io, plot, stitch  # noqa: E402
from ldvkit._h5map import _json  # noqa: E402
from ldvkit.experiment import read_experiment  # noqa: E402

R1 = Path(__file__).resolve().parents[1] / "sample_data" / "R1"


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def sim_map():
    res = sim.simulate(sim.paper_chain("R1", n_beads=30), t_end=0.6e-3, striker=sim.Striker(0.94))
    return SurfaceMap.from_result(res)


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    """Particles 1-6, repetitions 1-3 of the bundled R1 folder; p02_r2 over range (10 samples +inf), p03_r3 never
    recorded."""
    folder = tmp_path_factory.mktemp("notebook") / "R1 <part>"
    folder.mkdir()
    shutil.copy(R1 / "experiment.toml", folder)
    lines = (R1 / "shots.csv").read_text().splitlines()
    keep = [lines[0]]
    for line in lines[1:]:
        name, p, r = line.split(",")[:3]
        if int(p) <= 6 and int(r) <= 3 and name != "p03_r3.csv.gz":
            keep.append(line)
            shutil.copy(R1 / name, folder)
    (folder / "shots.csv").write_text("\n".join(keep) + "\n")
    over = io.read_shot(folder / "p02_r2.csv.gz")
    v = over.ldv.copy()
    v[500:510] = np.inf
    over.channels[over.meta.ldv_channel] = v
    io.write_shot(over, folder / "p02_r2.csv.gz")
    shots = io.read_folder(folder)
    processed = align.process(shots, jobs=1)
    return shots, processed, stitch.stitch(processed)


@pytest.fixture(scope="module")
def results(sim_map):
    m = sim_map
    return {
        "energy": analysis.leading_pulse_energy(m, n_particles=analysis.pulse_energy_particles(m)),
        "speed": analysis.pulse_speed(m.select(particles=(2, 24))),
        "width": analysis.solitary_wave_width(m.select(particles=(1, 24))),
        "speed_force": analysis.speed_force_relation(m.select(particles=(2, 24))),
        "frequency": analysis.frequency_map(m),
        "wavenumber": analysis.wavenumber_map(m, mode="heavy"),
        "reading": analysis.true_wavenumbers(m.v[0][:, 200]),
    }


# ---- reprs ----------------------------------------------------------------------------------------------
def test_reprs_are_one_short_line_with_the_headline(sim_map, results, measured):
    shots, processed, smap = measured
    objs = dict(results, map=sim_map, measured_map=smap, track=results["speed"].track, shots=shots,
                processed=processed)
    for name, obj in objs.items():
        text = repr(obj)
        assert "\n" not in text and 40 < len(text) <= 300, (name, len(text), text)
    # the dataclass reprs these replace dumped every array (thousands of characters)
    e = results["energy"]
    assert len(dataclasses.fields(e)) and len(str(e.curves.tolist())) > 3000
    sp = results["speed"]
    assert f"{sp.pulse_speed_m_s:.4g} ± {sp.stderr_m_s:.4g} m/s" in repr(sp)
    w = results["width"]
    assert f"{w.wavelength_particles:.3g} ± {w.std:.3g} particles" in repr(w) and f"{w.n_frames} frames" in repr(w)
    i = int(np.flatnonzero(e.n == e.n.max())[-1])
    assert f"E/E0 = {e.mean[i]:.3g}" in repr(e) and f"{e.n_particles} particles" in repr(e)
    peak = float(np.nanmax(np.abs(smap.v)))
    assert f"peak |v| {peak:.4g} m/s" in repr(smap)
    assert f"{smap.n_rep} rep x {smap.n_p} particles 1..{smap.n_p}" in repr(smap)
    assert f"{int(smap.missing.sum())} missing traces" in repr(smap) and smap.missing.sum() == 2
    fr = results["frequency"]
    assert f"{sim_map.n_p}x{fr.f.size}" in repr(fr) and "resolution 1.67 kHz" in repr(fr)   # 1 / 0.6 ms


def test_html_tables_count_rejections_by_reason_and_escape_text(measured):
    shots, processed, smap = measured
    h = processed._repr_html_()
    assert "<table" in h and "rejected: saturated" in h
    rows = h.split("<tr>")
    bad = next(r for r in rows if "rejected: saturated" in r)
    assert ">1</td>" in bad and ">2</td>" in bad                 # one shot, of particle 2
    never = next(r for r in rows if "never recorded" in r)
    assert ">1</td>" in never and ">3</td>" in never              # particle 3's repetition 3
    ok = next(r for r in rows if re.match(r'<td style="[^"]*">ok</td>', r))
    assert f">{len(processed.ok)}</td>" in ok and len(processed.ok) == 16
    hs = shots._repr_html_()
    assert "&lt;part&gt;" in hs and "<part>" not in hs            # the folder's name, escaped
    assert ">3: 3</td>" in hs                                    # missing: particle 3, repetition 3
    hm = smap._repr_html_()
    assert "6 particles" in hm and "2 of 18" in hm               # p02_r2 rejected and p03_r3 missing


# ---- plots ----------------------------------------------------------------------------------------------
def test_plot_methods_return_axes(sim_map, results, measured):
    smap = measured[2]
    for name, obj in dict(results, map=sim_map, measured=smap, track=results["speed"].track).items():
        if name == "reading":
            continue
        ax = obj.plot()
        assert isinstance(ax, Axes), name
        fig, given = plt.subplots()
        assert obj.plot(ax=given) is given, name
    fr, wk = results["frequency"], results["wavenumber"]
    for obj in (fr, wk):
        assert isinstance(obj.plot(mode="mean"), Axes)
        with pytest.raises(ValueError, match="mode='bogus'"):
            obj.plot(mode="bogus")


def test_plots_draw_the_results_arrays(sim_map, results):
    # the map's image is plot.surface_image's
    ax = sim_map.plot()
    t, z = plot.surface_image(sim_map)
    np.testing.assert_array_equal(np.ma.getdata(ax.images[0].get_array()), z)
    # the frequency map is particle (x) versus frequency (y): transposed for spectrum_map, no hand work
    fr = results["frequency"]
    ax = fr.plot(fmax_hz=fr.f[-1])
    img = np.ma.getdata(ax.images[0].get_array())
    assert img.shape == (fr.f.size, sim_map.n_p)
    P = np.asarray(fr.P)
    with np.errstate(divide="ignore"):
        expect = 10 * np.log10(P.T / P.max())
    shown = np.isfinite(expect)
    assert shown.mean() > 0.9
    np.testing.assert_allclose(img[shown], expect[shown], rtol=1e-12, atol=1e-9)
    assert ax.images[0].get_clim() == (-60.0, 0.0)
    # the energy with the simulation beside it
    e = results["energy"]
    ax = e.plot(sim=(e.t_s, 0.5 * e.mean))
    sim_line = next(ln for ln in ax.lines if ln.get_label() == "simulation")
    np.testing.assert_allclose(sim_line.get_ydata(), 0.5 * e.mean)
    # the speed: the local profile and the fitted speed
    sp = results["speed"]
    ax = sp.plot(sim=sp)
    pts = next(ln for ln in ax.lines if ln.get_label() == "measured")
    np.testing.assert_array_equal(pts.get_ydata(), sp.pulse_speed_profile["speed_m_s"])


def test_spectrum_results_unpack_as_before(sim_map, results):
    fr = results["frequency"]
    f, P = fr
    f2, P2 = analysis.frequency_spectrum(sim_map.v[0], sim_map.sample_rate)
    np.testing.assert_array_equal(f, f2)
    np.testing.assert_allclose(P, P2, rtol=1e-12, atol=0)
    assert isinstance(fr, tuple) and len(fr) == 2 and fr[0] is fr.f and fr.P is P
    np.testing.assert_array_equal(fr.particles, sim_map.particles)
    t, k, W = results["wavenumber"]
    assert W.shape == (k.size, t.size) and results["wavenumber"].mode == "heavy"
    back = pickle.loads(pickle.dumps(fr))
    assert type(back) is type(fr) and np.array_equal(back.P, fr.P) and np.array_equal(back.particles, fr.particles)
    all_reps = analysis.frequency_map(sim_map, repetitions="all")
    assert all_reps.P.shape == (1, sim_map.n_p, f.size)


# ---- xarray ---------------------------------------------------------------------------------------------
def test_to_xarray_round_trip(measured):
    pytest.importorskip("xarray")
    m = measured[2]
    ds = m.to_xarray()
    assert ds["v"].dims == ("repetition", "particle", "time")
    assert np.shares_memory(ds["v"].values, m.v)                       # no copy of the map
    np.testing.assert_array_equal(ds["time"].values, m.t)
    np.testing.assert_array_equal(ds["particle"].values, m.particles)
    np.testing.assert_array_equal(ds["repetition"].values, m.repetitions)
    np.testing.assert_array_equal(ds["positions_m"].values, m.positions_m)
    assert ds["time"].attrs["units"] == "s" and ds["v"].attrs["units"] == "m/s"
    assert ds["positions_m"].attrs["units"] == "m" and ds["masses_kg"].attrs["units"] == "kg"
    assert ds["bead_beta"].attrs["units"] == "N/m^1.5"
    assert ds.attrs["v0_nominal"] == m.v0_nominal and ds.attrs["stitching"] == m.stitching
    assert ds.attrs["striker_mass_kg"] == m.striker_mass_kg
    # one trace by label: particle 2, repetition 2 was rejected (all NaN), particle 4 repetition 1 is there
    assert np.isnan(ds["v"].sel(particle=2, repetition=2)).all()
    np.testing.assert_array_equal(ds["v"].sel(particle=4, repetition=1).values, m.v[0, 3])
    back = SurfaceMap.from_xarray(ds)
    for name in ("t", "particles", "v", "positions_m", "masses_kg", "heavy", "striker_velocity_m_s",
                 "repetitions", "bead_beta"):
        np.testing.assert_array_equal(getattr(back, name), getattr(m, name), err_msg=name)
    assert (back.v0_nominal, back.striker_mass_kg, back.stitching) == (m.v0_nominal, m.striker_mass_kg, m.stitching)
    assert back.provenance == json.loads(_json(m.provenance)) and back.provenance["folder"] == m.provenance["folder"]
    assert ds.attrs["provenance.method"] == "hertz" and ds.attrs["provenance.n_ok"] == 16


def _walk(f):
    out = {}
    f.visititems(lambda name, obj: out.__setitem__(name, obj))
    return out


SCALE_ATTRS = {"CLASS", "NAME", "DIMENSION_LIST", "REFERENCE_LIST", "coordinates", "long_name", "_Netcdf4Dimid"}


def test_stitched_h5_dimension_scales_change_no_existing_dataset(measured, tmp_path, monkeypatch):
    xr = pytest.importorskip("xarray")
    pytest.importorskip("h5netcdf")
    from ldvkit import _h5map
    m = measured[2]
    m.chain = m.chain or sim.paper_chain("R1", n_beads=34)
    new = m.save(tmp_path / "stitched.h5")
    with monkeypatch.context() as mp:
        mp.setattr(_h5map, "_dimension_scales", lambda g, m: None)     # the layout before dimension scales
        old = m.save(tmp_path / "before.h5")
    with h5py.File(old, "r") as fo, h5py.File(new, "r") as fn:
        before, after = _walk(fo), _walk(fn)
        assert set(before) <= set(after)
        assert set(after) - set(before) == {"map/repetition", "map/particle", "map/time", "map/contact",
                                            "map/chain/bead"}
        for name, obj in before.items():
            other = after[name]
            assert type(obj) is type(other), name
            if isinstance(obj, h5py.Dataset):
                assert (obj.shape, obj.dtype) == (other.shape, other.dtype), name
                np.testing.assert_array_equal(obj[()], other[()], err_msg=name)
            for k, v in obj.attrs.items():
                np.testing.assert_array_equal(other.attrs[k], v, err_msg=f"{name}@{k}")
            assert set(other.attrs) - set(obj.attrs) <= SCALE_ATTRS, name
        assert {k: v for k, v in fo.attrs.items() if k != "created_utc"} == \
            {k: v for k, v in fn.attrs.items() if k != "created_utc"}
    # ldvkit's own loader reads identical arrays
    a, b = SurfaceMap.load(old), SurfaceMap.load(new)
    for name in ("t", "particles", "v", "positions_m", "masses_kg", "heavy", "striker_velocity_m_s", "repetitions",
                 "bead_beta"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
        np.testing.assert_array_equal(getattr(b, name), getattr(m, name), err_msg=name)
    # xarray opens the map with its coordinates, as to_xarray builds it
    with xr.open_dataset(new, engine="h5netcdf", group="map") as ds:
        mine = m.to_xarray()
        assert ds["v"].dims == ("repetition", "particle", "time")
        for c in ("time", "particle", "repetition", "positions_m", "masses_kg", "heavy", "contact"):
            assert c in ds.coords, c
            np.testing.assert_array_equal(ds[c].values, mine[c].values, err_msg=c)
        np.testing.assert_array_equal(ds["v"].values, m.v)
        assert ds["time"].attrs["units"] == "s" and ds["v"].attrs["units"] == "m/s"
        assert ds.attrs["v0_nominal"] == m.v0_nominal and ds.attrs["provenance"] == mine.attrs["provenance"]
        back = SurfaceMap.from_xarray(ds)
        np.testing.assert_array_equal(back.v, m.v)
    with xr.open_dataset(new, engine="h5netcdf", group="map/chain") as ch:
        np.testing.assert_array_equal(ch["radii"].values, m.chain.radii)


def test_to_xarray_without_xarray_says_what_to_install(sim_map, monkeypatch):
    import builtins
    real = builtins.__import__

    def fake(name, *a, **k):
        if name == "xarray":
            raise ImportError("no xarray")
        return real(name, *a, **k)
    monkeypatch.setattr(builtins, "__import__", fake)
    with pytest.raises(ImportError, match=r"ldvkit\[xarray\]"):
        sim_map.to_xarray()


# ---- the user's own chain -------------------------------------------------------------------------------
def test_experiment_simulate_is_sim_simulate_of_the_same_chain():
    ex = read_experiment(R1 / "experiment.toml")
    res = ex.simulate(t_end=0.3e-3)
    ref = sim.simulate(ex.chain.to_sim(), t_end=0.3e-3,
                       striker=sim.Striker(velocity=ex.striker.velocity_m_s, radius=ex.striker.radius_m))
    np.testing.assert_array_equal(res.v, ref.v)
    np.testing.assert_array_equal(res.striker_v, ref.striker_v)
    assert res.striker.mass == pytest.approx(ex.striker_mass_kg, rel=1e-12)
    assert res.chain.n_beads == ex.chain.n_beads and res.v0 == ex.striker.velocity_m_s
    m = ex.simulate(t_end=0.3e-3, v0=0.5, as_map=True, method="rkn4")
    ref = sim.simulate(ex.chain.to_sim(), t_end=0.3e-3, method="rkn4",
                       striker=sim.Striker(velocity=0.5, radius=ex.striker.radius_m))
    assert isinstance(m, SurfaceMap) and m.v0_nominal == 0.5
    np.testing.assert_array_equal(m.v[0], ref.v)
    with pytest.raises(TypeError, match="striker is the experiment's"):
        ex.simulate(t_end=1e-4, striker=sim.Striker())


def test_cli_simulate_experiment(tmp_path):
    from ldvkit.cli import main
    ex = read_experiment(R1 / "experiment.toml")
    out = tmp_path / "ex.h5"
    assert main(["simulate", "--experiment", str(R1 / "experiment.toml"), "--t-end", "2e-4", "-q", "-o", str(out)]) == 0
    got = sim.load_result(out)
    np.testing.assert_allclose(got.v, ex.simulate(t_end=2e-4).v, rtol=0, atol=0)
    assert main(["simulate", "--experiment", str(R1 / "experiment.toml"), "--t-end", "2e-4", "--v0", "0.5", "-q",
                 "-o", str(out)]) == 0
    assert sim.load_result(out).v0 == 0.5
    assert main(["simulate", "--experiment", str(R1 / "experiment.toml"), "--case", "AR1", "-o", str(out)]) == 2
    assert main(["simulate", "--experiment", str(tmp_path / "none.toml"), "-o", str(out)]) == 2


def test_pulse_energy_particles_takes_a_chain_or_a_map(sim_map):
    assert analysis.pulse_energy_particles(sim.paper_chain("R1")) == 9           # first resonance: wider packet
    assert analysis.pulse_energy_particles(sim.paper_chain("AR2")) == 7
    assert analysis.pulse_energy_particles(sim.paper_chain("AR1")) == 7          # homogeneous
    ex = read_experiment(R1 / "experiment.toml")
    assert analysis.pulse_energy_particles(ex) == analysis.pulse_energy_particles(ex.chain) == 9
    assert analysis.pulse_energy_particles(sim_map) == analysis.pulse_energy_particles(sim_map.chain) == 9
    with pytest.raises(TypeError, match="SurfaceMap, a sim.Chain"):
        analysis.pulse_energy_particles([1, 2, 3])


def test_build_report_is_quiet_from_python_and_the_cli_shows_bars():
    from ldvkit.commands import report as cmd
    from ldvkit.report.build import build_report
    assert inspect.signature(build_report).parameters["progress"].default is False
    assert "progress=not args.quiet" in inspect.getsource(cmd.run)


# ---- sweep.png ------------------------------------------------------------------------------------------
def test_sweep_writes_a_figure_of_each_metric_against_each_swept_parameter(tmp_path):
    from PIL import Image

    from ldvkit.cli import main
    from ldvkit.sweep.outputs import metric_columns, read_csv, write_figure
    out = tmp_path / "sw"
    assert main(["sweep", "mass_ratio=0.6,1.0", "--beads", "24", "--energy-at", "8,16", "-j", "1", "-q",
                 "-o", str(out)]) == 0
    with Image.open(out / "sweep.png") as im:
        im.verify()
    with Image.open(out / "sweep.png") as im:
        w, h = im.size
    frame = read_csv(out / "sweep.csv")
    metrics = [c for c in metric_columns(frame) if np.isfinite(frame[c].to_numpy(dtype=float)).any()]
    assert {"speed_m_s", "E_lead_p8", "E_lead_p16"} <= set(metrics)
    assert h > w                                     # one column (mass_ratio), one row per metric
    # one swept parameter (the light diameter follows the mass ratio: not drawn against)
    assert write_figure(tmp_path / "one.png", frame, swept=["mass_ratio"]) is not None
    assert write_figure(tmp_path / "none.png", frame.iloc[:1]) is None and not (tmp_path / "none.png").exists()

