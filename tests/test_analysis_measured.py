"""The analysis on measured-like maps: sample_data (ldvkit synth: 45 deg LDV, 0.3 % noise, 200 kHz low-pass,
12-bit ADC, v0 scatter) read, aligned and stitched, against a noise-free simulation of the same chain.

Run with ``-s`` to see the numbers.
"""
from pathlib import Path

import numpy as np
import pytest

import sim
from ldvkit import SurfaceMap, align, read_folder, stitch
from ldvkit import analysis as A

SAMPLES = Path(__file__).resolve().parents[1] / "sample_data"


@pytest.fixture(scope="module")
def maps():
    out = {}
    for case in ("AR1", "AR2", "R1"):
        folder = SAMPLES / case
        if not (folder / "experiment.toml").is_file():
            pytest.skip(f"sample data not found at {folder}")
        measured = stitch.stitch(align.process(read_folder(folder)))
        res = sim.simulate(sim.paper_chain(case), 1.6e-3, striker=sim.Striker(velocity=measured.v0_nominal))
        out[case] = (measured, SurfaceMap.from_result(res))
    return out


def _at(ec, p):
    c = np.fmax.reduce(ec.centre, axis=0)           # the front-most repetition's centre (NaN ignored)
    i = int(np.flatnonzero(c >= p)[0])
    return ec.mean[i], ec.std[i], ec.n[i]


def test_leading_pulse_energy_measured_vs_simulated(maps):
    for case, (m, s) in maps.items():
        w = 9 if case == "R1" else 7
        em = A.leading_pulse_energy(m, n_particles=w, ci=0.95, seed=0)
        es = A.leading_pulse_energy(s, n_particles=w)
        rows = [(p, *_at(em, p), _at(es, p)[0]) for p in (8, 12, 16, 20, 24)]
        print(f"\n{case} ({m.n_rep} repetitions, {m.stitching}): " + "; ".join(
            f"p{p}: {e:.3f} +- {sd:.3f} (n={n}) vs sim {e_s:.3f}" for p, e, sd, n, e_s in rows))
        for p, e, sd, n, e_s in rows:
            assert n >= 3                               # AR2 has two missing shots (15 r2, 18 r5)
            assert abs(e - e_s) < 0.03                 # noise, filter and v0 scatter cost little
            assert sd < 0.02
        if case == "AR1":
            assert all(abs(e - 1) < 0.03 for _, e, *_ in rows)
        if case == "R1":
            assert rows[-1][1] < rows[0][1] - 0.2     # the resonance drains the leading pulse


def test_speed_and_width_measured_vs_simulated(maps):
    for case in ("AR1", "AR2"):
        m, s = maps[case]
        vm, vs = A.pulse_speed(m).pulse_speed_m_s, A.pulse_speed(s).pulse_speed_m_s
        wm = A.solitary_wave_width(m, particles=(8, 30))
        # the measured threshold is the noise floor (3 sigmas): compare at the same fraction of the peak
        frac = float(np.nanmedian(wm.threshold_m_s) / np.nanmax(s.v[0, 10:20]))
        ws = A.solitary_wave_width(s, threshold=frac, particles=(8, 30))
        w01 = A.solitary_wave_width(s, particles=(8, 30))
        print(f"\n{case}: speed {vm:.1f} m/s measured vs {vs:.1f} simulated; width {wm.wavelength_particles:.2f} "
              f"measured (threshold {frac * 100:.1f} % of the peak) vs {ws.wavelength_particles:.2f} simulated "
              f"at that threshold, {w01.wavelength_particles:.2f} at 0.1 %")
        assert abs(vm / vs - 1) < 0.01
        assert abs(wm.wavelength_particles - ws.wavelength_particles) < 0.4
        assert w01.wavelength_particles > ws.wavelength_particles      # a lower threshold counts more


def test_spectra_on_measured_map(maps):
    m, s = maps["R1"]
    f, P = A.frequency_map(m)
    assert P.shape == (m.n_p, f.size) and np.all(np.isfinite(P))
    t, k, Pk = A.wavenumber_map(m, mode="heavy")
    assert Pk.shape == (k.size, m.n_t) and k[-1] < np.pi
    # the measured and simulated frequency maps agree on where the power is (below the 200 kHz filter)
    fs, Ps = A.frequency_map(s)
    band = f < 20e3
    cm = np.sum(f[band] * P[:, band].mean(0)) / P[:, band].mean(0).sum()
    cs = np.sum(fs[fs < 20e3] * Ps[:, fs < 20e3].mean(0)) / Ps[:, fs < 20e3].mean(0).sum()
    print(f"\nR1 spectral centroid below 20 kHz: measured {cm:.0f} Hz, simulated {cs:.0f} Hz")
    assert abs(cm / cs - 1) < 0.1
