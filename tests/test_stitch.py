"""ldvkit.stitch: aligned shots -> SurfaceMap, Hertz rescaling, against synthetic truth and sim."""
import math

import numpy as np
import pytest

import sim
from ldvkit import align, stitch, synth
from ldvkit.shot import Shot
from ldvkit.surface import SurfaceMap


@pytest.fixture(scope="module")
def r1(tmp_path_factory):
    """A synthetic shot folder (native CSV files), read back and processed."""
    from ldvkit.io import read_folder
    run = synth.generate("R1", repetitions=4, particles=list(range(1, 13)), seed=31)
    folder = tmp_path_factory.mktemp("r1") / "shots"
    synth.write_folder(run, folder)
    shots = read_folder(folder)
    assert len(shots) == 48 and shots.errors == []
    return run, align.process(shots)


def _leading_window(v, frac=0.1, after=40, before=20):
    """Samples around the leading pulse of a clean trace: from `before` ahead of its first rise above
    `frac` of its maximum to `after` past the pulse peak."""
    k = int(np.argmax(v > frac * v.max()))
    kp = k + int(np.argmax(v[k:k + 80]))
    return slice(max(k - before, 0), kp + after)


def test_reexport():
    assert stitch.SurfaceMap is SurfaceMap


def test_stitched_map_matches_noise_free_truth(r1, capsys):
    """Metric: per trace, RMS over the leading pulse of (stitched - clean truth at the nominal v0)
    divided by that shot's LDV noise sigma (in m/s after scale and cosine); must be <= 2."""
    run, P = r1
    m = stitch.stitch(P)
    clean = run.truth["clean"]
    tc = np.asarray(clean["t_s"])
    vc = np.asarray(clean["velocity_m_s"])
    cos = math.cos(math.radians(run.experiment.ldv.angle_deg))
    sigma = {(s["particle"], s["repetition"]): s["ldv_noise_V"] * run.experiment.ldv.scale_m_s_per_V / cos
             for s in run.truth["shots"]}
    assert list(clean["particles"]) == list(m.particles)
    ratios, raw_ratios = [], []
    m_raw = stitch.stitch(P, rescale=False)
    for i, p in enumerate(m.particles):
        truth = np.interp(m.t, tc, vc[i], left=0.0)
        w = _leading_window(truth)
        for j, rep in enumerate(m.repetitions):
            sg = sigma[(int(p), int(rep))]
            ratios.append(np.sqrt(np.mean((m.v[j, i, w] - truth[w]) ** 2)) / sg)
            raw_ratios.append(np.sqrt(np.mean((m_raw.v[j, i, w] - truth[w]) ** 2)) / sg)
    ratios, raw_ratios = np.asarray(ratios), np.asarray(raw_ratios)
    with capsys.disabled():
        print(f"\n[stitch] leading pulse, {ratios.size} traces: RMS(stitched - truth)/sigma "
              f"median {np.median(ratios):.2f}"
              f", max {ratios.max():.2f} (rescaled); raw stitching median {np.median(raw_ratios):.2f}, "
              f"max {raw_ratios.max():.2f}")
    assert np.max(ratios) <= 2.0
    assert np.median(ratios) < 1.3
    # without rescaling, the v0 scatter (0.017 m/s) shows well above the noise
    assert np.median(raw_ratios) > 2 * np.median(ratios)


def test_map_fields_from_experiment(r1):
    run, P = r1
    m = stitch.stitch(P)
    chain = run.experiment.chain.to_sim()
    assert m.stitching == "rescaled" and m.v.shape == (4, 12, P.t.size)
    assert np.array_equal(m.particles, np.arange(1, 13)) and np.array_equal(m.repetitions, [1, 2, 3, 4])
    assert np.allclose(m.positions_m, chain.positions[:12])
    assert np.allclose(m.masses_kg, chain.masses[:12])
    assert np.array_equal(m.heavy, chain.heavy[:12])
    assert np.allclose(m.bead_beta, chain.bead_beta[:11])
    assert m.striker_mass_kg == pytest.approx(run.experiment.striker_mass_kg)
    assert m.chain == chain
    # the striker-bead 1 contact of the experiment's striker, as sim strikes the chain
    striker = sim.Striker(0.94, radius=run.experiment.striker.radius_m)
    assert m.striker_beta == pytest.approx(chain.contact_beta(striker)[0], rel=1e-12)
    assert m.v0_nominal == 0.94
    v0 = {(s["particle"], s["repetition"]): s["striker_velocity_m_s"] for s in run.truth["shots"]}
    assert m.striker_velocity_m_s[2, 4] == pytest.approx(v0[(5, 3)])
    assert not m.missing.any()
    assert stitch.stitch(P, rescale=False).stitching == "raw"
    # slicing and statistics
    sub = m.select(particles=(3, 6), t_window=(0.0, 0.5e-3))
    assert np.array_equal(sub.particles, [3, 4, 5, 6]) and sub.t[0] >= 0 and sub.t[-1] <= 0.5e-3
    assert m.mean().shape == m.std().shape == (12, P.t.size)


def test_hertz_rescaling_identity_with_sim():
    """Shots made by Result.rescale at several v0 and stitched back give the nominal field."""
    chain = sim.paper_chain("R1", n_beads=8)
    res = sim.simulate(chain, 0.4e-3, striker=sim.Striker(0.94), sample_rate=1e6)
    nominal = SurfaceMap.from_result(res)
    shots = []
    for rep, v0 in enumerate((0.90, 0.94, 0.99), start=1):
        r = res.rescale(v0)
        t = np.arange(-50, 380) * 1e-6
        for p in range(1, 9):
            v = np.interp(t, r.t, r.v[p - 1], left=0.0, right=np.nan)
            shots.append(Shot(t, {"ldv": v}, {"ldv": "m/s"},
                              {"particle": p, "repetition": rep, "striker_velocity_m_s": v0, "ldv_channel": "ldv"}))
    m = stitch.stitch(shots, v0_nominal=0.94)
    sel = (m.t >= 0) & (m.t <= 0.3e-3)
    truth = np.stack([np.interp(m.t[sel], nominal.t, nominal.v[0, i]) for i in range(8)])
    err = np.nanmax(np.abs(m.v[:, :, sel] - truth[None]))
    assert err < 5e-3 * np.max(np.abs(truth))       # linear interpolation of the sim samples dominates
    raw = stitch.stitch(shots, rescale=False)
    assert np.nanmax(np.abs(raw.v[:, :, sel] - truth[None])) > 5 * err
    assert np.isnan(raw.positions_m).all() and raw.striker_mass_kg is None


def test_unknown_v0_not_rescaled_and_flagged(r1):
    run, P = r1
    shots = [s.copy() for s in run.shots if s.meta.particle <= 3]
    shots[0].meta.striker_velocity_m_s = None
    trig = shots[0].channels["trigger"]
    shots[0].channels["trigger"] = np.minimum(trig, 0.8 * trig.max())     # clipped: no v0 from its peak
    P2 = align.process(shots)
    assert "v0 unknown" in P2.records[0]["flags"] and P2.records[0].v0_estimated_m_s is None
    with pytest.warns(UserWarning, match="unknown striker velocity"):
        m = stitch.stitch(P2, run.experiment)
    assert math.isnan(m.striker_velocity_m_s[0, 0])
    assert m.provenance["unrescaled_shots"] == [shots[0].meta.source]
    # that trace is the raw one
    raw = stitch.stitch(P2, run.experiment, rescale=False)
    assert np.allclose(m.v[0, 0], raw.v[0, 0], equal_nan=True)
    assert not np.allclose(m.v[1, 0], raw.v[1, 0], equal_nan=True)


def test_estimated_v0_rescales_like_the_stated_one(r1):
    run, P = r1
    shots = [s.copy() for s in run.shots if s.meta.particle <= 3]
    v0 = shots[0].meta.striker_velocity_m_s
    shots[0].meta.striker_velocity_m_s = None
    win = (-0.1e-3, 1.5e-3)
    P2 = align.process(shots, t_window=win)
    rec = P2.records[0]
    assert rec.flag_codes[0] == align.FlagCode.V0_ESTIMATED and abs(rec.v0_estimated_m_s / v0 - 1) < 3e-3
    m = stitch.stitch(P2, run.experiment)
    assert m.provenance["stitching"] == "rescaled (estimated v0)" and m.provenance["n_v0_estimated"] == 1
    ref = stitch.stitch(align.process([s.copy() for s in run.shots if s.meta.particle <= 3], t_window=win),
                        run.experiment)
    peak = np.nanmax(np.abs(ref.v[0, 0]))
    assert np.nanmax(np.abs(m.v[0, 0] - ref.v[0, 0])) < 0.01 * peak


def test_missing_particle_and_rejected_shots_are_nan(r1):
    run, _ = r1
    shots = [s.copy() for s in run.shots if s.meta.particle != 4]
    bad = next(s for s in shots if s.meta.particle == 6 and s.meta.repetition == 2)
    bad.channels["ldv"][500] = -np.inf
    P = align.process(run.shots.__class__(shots, run.experiment))
    m = stitch.stitch(P)
    assert np.array_equal(m.particles, np.arange(1, 13))
    i4, i6 = 3, 5
    assert m.missing[:, i4].all() and m.missing[1, i6] and m.missing.sum() == 5
    assert np.isnan(m.v[:, i4]).all() and np.isnan(m.striker_velocity_m_s[:, i4]).all()
    assert m.count()[i6] == 3
    assert np.isnan(m.mean()[i4]).all() and np.isfinite(m.mean()[i6]).all()


def test_stitch_errors():
    t = np.arange(10) * 1e-6
    a = Shot(t, {"ldv": np.zeros(10)}, {"ldv": "m/s"}, {"particle": 1, "repetition": 1, "ldv_channel": "ldv",
                                                         "striker_velocity_m_s": 0.9, "source": "a"})
    b = Shot(t + 0.5e-6, {"ldv": np.zeros(10)}, {"ldv": "m/s"}, {"particle": 2, "repetition": 1,
                                                                  "ldv_channel": "ldv", "source": "b"})
    with pytest.raises(ValueError, match="time grid"):
        stitch.stitch([a, b], v0_nominal=0.94)
    with pytest.raises(ValueError, match="also given by"):
        stitch.stitch([a, a.copy()], v0_nominal=0.94)
    volts = a.copy()
    volts.units["ldv"] = "V"
    with pytest.raises(ValueError, match="m/s"):
        stitch.stitch([volts], v0_nominal=0.94)
    with pytest.raises(ValueError, match="at least one"):
        stitch.stitch([])
    c = a.copy()
    c.meta.striker_velocity_m_s = None
    with pytest.raises(ValueError, match="nominal v0"):
        stitch.stitch([c])


def test_experiment_and_simulation_share_tools(r1):
    run, P = r1
    m = stitch.stitch(P)
    res = sim.simulate(run.experiment.chain.to_sim(), 1.5e-3, striker=sim.Striker(0.94), sample_rate=1e6)
    s = SurfaceMap.from_result(res, particles=list(m.particles), t_window=(m.t[0], m.t[-1]))
    assert np.allclose(s.positions_m, m.positions_m) and np.array_equal(s.heavy, m.heavy)
    w = (m.t >= 0) & (m.t <= 0.3e-3)
    sw = (s.t >= 0) & (s.t <= 0.3e-3)
    # mean over repetitions of the stitched map vs simulation, leading pulse region
    diff = m.mean()[:, w] - s.v[0][:, sw]
    assert np.sqrt(np.mean(diff ** 2)) < 0.02 * np.max(np.abs(s.v))
