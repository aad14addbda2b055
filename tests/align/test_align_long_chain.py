"""Round trip of a long chain with long records (issue 9): synth -> folder -> read -> align -> stitch.

100 beads recorded for 4 ms: every shot ok, the map spans the records, the stitched field matches the
synthetic truth, and the R1 leading-pulse energy follows the truth beyond particle 80 (the paper's
plateau after the nonlinear beating sets in: E/E0 ~ 0.1-0.2).
"""
import math

import numpy as np
import pytest

from ldvkit import align, stitch, synth
from ldvkit.analysis.energy import leading_pulse_energy
from ldvkit.io import read_folder
from ldvkit.surface import SurfaceMap

pytestmark = pytest.mark.slow

N_BEADS = 100
POST = 4e-3


@pytest.fixture(scope="module")
def long_run(tmp_path_factory):
    cfg = synth.SynthConfig(post_trigger_s=POST)
    run = synth.generate("R1", repetitions=3, n_beads=N_BEADS, config=cfg, seed=77)
    folder = synth.write_folder(run, tmp_path_factory.mktemp("long") / "shots")
    P = align.process(read_folder(folder))
    return run, P, stitch.stitch(P)


def _truth_map(run, m):
    clean = run.truth["clean"]
    tc = np.asarray(clean["t_s"])
    vc = np.asarray(clean["velocity_m_s"])
    v = np.stack([np.interp(m.t, tc, vc[i], left=0.0, right=np.nan) for i in range(vc.shape[0])])
    return SurfaceMap(m.t, m.particles, v[None], m.positions_m, m.masses_kg, m.heavy,
                      np.full((1, m.n_p), m.v0_nominal), m.v0_nominal, m.striker_mass_kg, m.bead_beta,
                      "simulation", np.array([1]), m.chain)


def test_every_shot_ok_and_the_map_spans_the_records(long_run):
    run, P, m = long_run
    assert len(P.records) == 3 * N_BEADS
    assert [r.reason for r in P.records if not r.ok] == []
    assert not any(r.flag_codes for r in P.records if r.particle > 1 and "possible" not in " ".join(r.flags))
    assert m.v.shape == (3, N_BEADS, P.t.size) and not m.missing.any()
    dt = 1.0 / run.config.sample_rate_hz
    assert P.t[-1] > POST - 0.1e-3 and P.t[0] < -0.15e-3
    assert P.t[1] - P.t[0] == pytest.approx(dt)
    assert np.isfinite(m.v).all()


def test_stitched_field_matches_truth(long_run):
    """Per trace, RMS of (stitched - clean truth) over the record after the impact, in units of that
    shot's LDV noise sigma (m/s); the leading pulse reaches the last particles only in the long record."""
    run, P, m = long_run
    truth = _truth_map(run, m).v[0]
    cos = math.cos(math.radians(run.experiment.ldv.angle_deg))
    sigma = {(s["particle"], s["repetition"]): s["ldv_noise_V"] * run.experiment.ldv.scale_m_s_per_V / cos
             for s in run.truth["shots"]}
    after = (m.t >= 0) & np.isfinite(truth).all(axis=0)
    ratios = np.array([[np.sqrt(np.mean((m.v[j, i, after] - truth[i, after]) ** 2)) / sigma[(int(p), int(r))]
                        for i, p in enumerate(m.particles)] for j, r in enumerate(m.repetitions)])
    print(f"[long chain] stitched - truth after the impact: RMS/sigma median {np.median(ratios):.2f}, "
          f"max {ratios.max():.2f} over {ratios.size} traces")
    assert np.median(ratios) < 1.5 and ratios.max() < 3.0
    # the leading pulse is in the map at the far end of the chain
    k90 = int(np.argmax(np.abs(truth[89])))
    assert m.t[k90] > 1.5e-3 and np.all(np.abs(m.v[:, 89, k90] - truth[89, k90]) < 0.1 * abs(truth[89, k90]))


def test_r1_energy_plateau_follows_truth_beyond_particle_80(long_run, capsys):
    run, P, m = long_run
    meas = leading_pulse_energy(m, n_particles=9)
    ref = leading_pulse_energy(_truth_map(run, m), n_particles=9)
    centre = np.nanmax(np.where(np.isfinite(meas.centre), meas.centre, -1), axis=0)
    far = (centre > 80) & np.isfinite(meas.mean) & np.isfinite(ref.mean)
    assert far.sum() > 50
    e, e_ref = meas.mean[far], ref.mean[far]
    assert 0.05 < np.median(e_ref) < 0.3                       # the paper's plateau, E/E0 ~ 0.1-0.2
    err = np.abs(e - e_ref) / e_ref
    with capsys.disabled():
        print(f"\n[long chain] R1 {N_BEADS} beads, {POST * 1e3:g} ms: beyond particle 80 E/E0 median "
              f"{np.median(e):.3f} (truth {np.median(e_ref):.3f}), |rel. error| median {np.median(err):.3f}, "
              f"max {err.max():.3f} over {far.sum()} samples")
    assert np.median(err) < 0.1
    assert np.mean(meas.n[far] == 3) > 0.9          # every repetition contributes (the last samples excepted)


@pytest.mark.parametrize("case", ["AR1", "R1", "AR2", "R2"])
def test_no_good_shot_rejected_on_long_chains(case):
    """Issue 9: on synthetic folders of any chain and record length, no good shot is rejected (the
    pulse reaches only part of the chain within the record; the rest is at rest and flagged)."""
    cfg = synth.SynthConfig(post_trigger_s=3e-3)
    r = synth.generate(case, repetitions=3, n_beads=150, config=cfg, seed=150)
    P = align.process(r.shots)
    assert [x.reason for x in P.records if not x.ok] == []
    assert P.t[-1] > 2.9e-3
