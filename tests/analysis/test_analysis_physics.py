"""The paper's claims on simulated AR1, AR2, R1, R2 (300 beads, 20 ms, 0.94 m/s), read by ldvkit.analysis.

Run with ``-s`` to see the numbers. Claims (paper Figs. 3-4, supplement I, III, V):
AR1/AR2 carry a constant leading-pulse energy (AR2 below 1), R1 loses ~80 % within ~80 particles
then levels off, R2 decays steadily; the resonant tails oscillate near 8 kHz and near k = pi/2.
"""
import numpy as np
import pytest

import sim
from ldvkit import SurfaceMap
from ldvkit import analysis as A

V0 = 0.94
N_BEADS = 300
T_END = 20e-3


@pytest.fixture(scope="module")
def cases():
    out = {}
    for name in ("AR1", "AR2", "R1", "R2"):
        res = sim.simulate(sim.paper_chain(name, n_beads=N_BEADS), T_END, striker=sim.Striker(velocity=V0))
        out[name] = (res, SurfaceMap.from_result(res))
    return out


def _at_particle(curve, centre, p):
    """Curve value when the window centre first reaches particle ``p``."""
    i = int(np.flatnonzero(centre >= p)[0])
    return float(curve[i])


def test_particle_energy_matches_simulator(cases):
    # cumulative trapezoid displacements + Hertz potentials against Result.particle_energy()
    for name in ("AR1", "R2"):
        res, m = cases[name]
        sel = m.select(t_window=(0.0, 6e-3))
        E = A.particle_energy(sel)[0]
        n_t = sel.n_t
        Er = res.particle_energy()[:, :n_t]
        err = np.max(np.abs(E - Er)) / m.E0_J
        u = A.displacement(sel)[0]
        du = np.max(np.abs(u - res.u[:, :n_t]))
        dmax = np.max(np.maximum(res.u[:-1, :n_t] - res.u[1:, :n_t], 0))
        print(f"\n{name}: max |E_n - sim| = {err:.2e} E0; max |u - sim| = {du:.2e} m = {du / dmax:.1e} of the "
              f"largest compression")
        assert err < 2e-3
        assert du / dmax < 2e-3
        # without the potential the energy is visibly lower: the comparison is not trivial
        Ek = A.particle_energy(sel, kinetic_only=True)[0]
        assert np.max(np.abs(Ek - Er)) / m.E0_J > 0.1


def test_leading_pulse_energy_reproduces_fig4(cases):
    got = {}
    for name in ("AR1", "AR2", "R1", "R2"):
        res, m = cases[name]
        ec = A.leading_pulse_energy(m, n_particles=9 if name == "R1" else 7)
        c = ec.centre[0]
        at = {p: _at_particle(ec.mean, c, p) for p in (20, 40, 80, 120, 160, 200, 240, 280)}
        got[name] = (ec, at)
        print(f"\n{name} (window {ec.n_particles}): E/E0 at centre particle " +
              ", ".join(f"{p}: {e:.3f}" for p, e in at.items()) +
              f"; curve stops at t = {m.t[np.flatnonzero(np.isfinite(ec.mean))[-1]] * 1e3:.2f} ms")
        assert np.all(ec.n[np.isfinite(ec.mean)] == 1)
    # AR1: constant near 1
    e = np.array(list(got["AR1"][1].values()))
    assert np.all(np.abs(e - 1) < 0.02) and np.ptp(e) < 0.005
    # AR2: constant, below 1 (the trailing solitary waves carry the rest)
    e = np.array(list(got["AR2"][1].values()))
    assert np.all(e < 0.99) and np.all(e > 0.85) and np.ptp(e) < 0.01
    # R1: about 80 % lost within the first ~80 particles, then levelling off (beating)
    r1 = got["R1"][1]
    assert r1[80] < 0.35 and r1[20] > 0.6
    late = np.array([r1[p] for p in (120, 160, 200, 240, 280)])
    assert np.all(late < 0.3) and np.all(late > 0.03)
    assert abs(late[-1] - late[0]) < 0.1
    # R2: steady decay toward zero, slower than R1 at first
    r2 = np.array(list(got["R2"][1].values()))
    assert np.all(np.diff(r2) < 0)
    assert r2[-1] < 0.6 and got["R2"][1][80] > r1[80]


def test_frequency_map_tail_component(cases):
    # the resonant tail shows a peak in 6-10 kHz (paper: ~9 kHz in R1); AR2's spectrum just decays
    peaks = {}
    for name in ("AR2", "R1", "R2"):
        res, m = cases[name]
        f, P = A.frequency_map(m.select(particles=(40, 150), t_window=(0.0, 7e-3)))
        S = P.mean(axis=0)
        band = (f >= 6e3) & (f <= 10e3)
        i = int(np.argmax(S[band]))
        fb, Sb = f[band], S[band]
        prominence = Sb[i] / np.median(S[(f > 4e3) & (f < 12e3)])
        peaks[name] = (fb[i], prominence, 0 < i < band.sum() - 1)
        print(f"\n{name}: 6-10 kHz maximum at {fb[i]:.0f} Hz, {prominence:.1f}x the 4-12 kHz median")
    assert peaks["R1"][2] and peaks["R1"][1] > 4 and 7.0e3 <= peaks["R1"][0] <= 9.5e3
    assert peaks["R2"][2] and peaks["R2"][1] > 4
    assert not peaks["AR2"][2] or peaks["AR2"][1] < 2     # no interior peak: monotone decay


def _tail(v_t, front):
    """Profile of the 40 particles behind the leading pulse (starting on a heavy bead)."""
    a = front - 48
    a -= a % 2
    return v_t[a:a + 40]


def test_wavenumber_tail_near_half_pi(cases):
    # supplement III: R2's tail keeps two lines symmetric about pi/2 (heavy and light wavenumbers
    # similar, slightly off pi/2); in R1 the pi/2 component is transient (until the beating forms)
    frac = {}
    for name in ("AR1", "R1", "R2"):
        res, m = cases[name]
        v = m.v[0]
        idx = A.leading_peak(v)
        row = []
        for t_ms in (1.5, 2.0, 3.0, 4.0, 5.0, 6.0):
            i = int(round(t_ms * 1e-3 * m.sample_rate))
            seg = _tail(v[:, i], idx[i])
            k, P = A.wavenumber_spectrum(seg, return_onesided=True, nfft=256)
            near = (k > 0.3 * np.pi) & (k < 0.7 * np.pi)
            r = A.true_wavenumbers(seg, band=(0.3, np.pi / 2))
            row.append((t_ms, P[near].sum() / P.sum(), float(r.k_heavy), float(r.k_light), int(r.n_peaks),
                        float(np.sum(seg ** 2))))
        frac[name] = row
        print(f"\n{name}: " + " | ".join(f"{t:.1f} ms: {fr:.2f} near pi/2, k_h {kh / np.pi:.3f}pi k_l "
                                       f"{kl / np.pi:.3f}pi, {n} peaks" for t, fr, kh, kl, n, _ in row))
    r2 = frac["R2"]
    assert all(fr > 0.7 for _, fr, *_ in r2)
    assert all(n == 2 for *_, n, _ in r2[1:])                    # the mirrored pair
    assert all(0.40 * np.pi < kh < 0.49 * np.pi and abs(kh - kl) < 0.03 * np.pi for _, _, kh, kl, _, _ in r2[1:])
    r1 = frac["R1"]
    assert r1[0][1] > 0.4 and r1[1][1] > 0.4                    # early: focused near pi/2
    assert r1[-1][1] < 0.25 and r1[-2][1] < 0.25                # later: gone (beating)
    assert max(s for *_, s in frac["AR1"]) < 1e-2 * min(s for *_, s in r2)   # AR1: (almost) no tail


def test_pulse_speed_nesterenko_and_speed_force(cases):
    res, m = cases["AR1"]
    sp = A.pulse_speed(m, particles=(20, 250))
    F = float(np.nanmean(sp.track.peak_force_N[0, 19:250]))
    a = 2 * res.chain.radii[0]
    Vn = A.nesterenko_speed(F, a)
    print(f"\nAR1: V = {sp.pulse_speed_m_s:.1f} +- {sp.stderr_m_s:.2f} m/s at F_m = {F:.1f} N; Nesterenko "
          f"{Vn:.1f} m/s ({(sp.pulse_speed_m_s / Vn - 1) * 100:+.2f} %)")
    assert abs(sp.pulse_speed_m_s / Vn - 1) < 0.03
    prof = sp.pulse_speed_profile["speed_m_s"][19:250]
    assert np.nanmax(np.abs(prof / sp.pulse_speed_m_s - 1)) < 0.01
    # speed-force across impact velocities (exact Hertz rescaling): exponent 1/6
    F_m, V = [], []
    for v0 in (0.3, 0.94, 3.0):
        mm = SurfaceMap.from_result(res.rescale(v0), particles=range(1, 121))
        s = A.pulse_speed(mm, particles=(20, 110))
        F_m.append(np.nanmean(s.track.peak_force_N[0, 19:110]))
        V.append(s.pulse_speed_m_s)
    fit = A.fit_speed_force(F_m, V)
    # R2: the decaying leading pulse keeps V ~ F_m^(1/6) particle by particle
    res2, m2 = cases["R2"]
    fit2 = A.speed_force_relation(m2, particles=(31, 280))
    print(f"AR1 over v0 = 0.3-3 m/s: V ~ F_m^{fit.exponent:.4f}; R2 along the chain: V ~ F_m^{fit2.exponent:.4f}")
    assert abs(fit.exponent - 1 / 6) < 0.003
    assert abs(fit2.exponent - 1 / 6) < 0.005


def test_solitary_wave_width(cases):
    w1 = A.solitary_wave_width(cases["AR1"][1], particles=(20, 280))
    w2 = A.solitary_wave_width(cases["AR2"][1], particles=(20, 280))
    print(f"\nwidth (n + 1, 0.1 % threshold): AR1 {w1.wavelength_particles:.2f} +- {w1.std:.2f} "
          f"({w1.n_frames} frames), AR2 {w2.wavelength_particles:.2f} +- {w2.std:.2f} ({w2.n_frames} frames)")
    assert 5.0 < w1.wavelength_particles < 7.0          # "slightly larger than five particles"
    assert w1.wavelength_particles + 1 < w2.wavelength_particles < 10.0   # wider in AR2, below Porter's limit
