"""Pulse tracking, speed, speed-force fit, Nesterenko's speed and the n + 1 width, against known answers."""
import numpy as np
import pytest

from ldvkit import SurfaceMap
from ldvkit.analysis import (PulseTrack, fit_speed_force, nesterenko_speed, pulse_speed, solitary_wave_width,
                             track_pulse)

DX = 0.0175


def _gauss_map(speed=500.0, n_p=30, n_t=2000, width=2e-5, t_start=0.0, noise=0.0, n_rep=1, seed=0,
               amp=None):
    x = np.arange(n_p) * DX
    t = t_start + np.arange(n_t) * 1e-6
    a = np.ones(n_p) if amp is None else amp
    v = a[:, None] * np.exp(-((t[None, :] - x[:, None] / speed - 1e-4) / width) ** 2)
    v = np.repeat(v[None], n_rep, axis=0)
    if noise:
        v = v + np.random.default_rng(seed).normal(scale=noise, size=v.shape)
    return SurfaceMap(t, np.arange(1, n_p + 1), v, x, np.full(n_p, 0.028), np.ones(n_p, bool), 1.0, 1.0,
                      striker_mass_kg=0.028)


@pytest.mark.parametrize("arrival", ["half_max", "peak"])
def test_speed_of_a_travelling_gaussian(arrival):
    m = _gauss_map()
    tr = track_pulse(m, arrival=arrival)
    shift = 0.0 if arrival == "peak" else -2e-5 * np.sqrt(np.log(2))
    np.testing.assert_allclose(tr.arrival_s[0], m.positions_m / 500.0 + 1e-4 + shift, atol=5e-8)
    np.testing.assert_allclose(tr.peak_velocity_m_s[0], 1.0, atol=2e-3)
    sp = pulse_speed(tr)
    assert sp.pulse_speed_m_s == pytest.approx(500.0, rel=1e-4)
    assert sp["pulse_speed_m_s"] == sp.pulse_speed_m_s            # summary.json-style access
    prof = sp.pulse_speed_profile["speed_m_s"]
    assert np.isnan(prof[0]) and np.isnan(prof[-1])
    np.testing.assert_allclose(prof[1:-1], 500.0, rtol=1e-3)
    np.testing.assert_array_equal(sp.pulse_speed_profile["particle"], np.arange(1, 31))


def test_speed_on_noisy_repetitions_with_baseline():
    m = _gauss_map(t_start=-2e-4, noise=0.01, n_rep=3)
    sp = pulse_speed(m, span=5)
    assert sp.pulse_speed_m_s == pytest.approx(500.0, rel=0.01)
    assert sp.stderr_m_s < 5.0
    assert pulse_speed(m, particles=(5, 20)).particles_used.tolist() == list(range(5, 21))


def test_peak_force_from_contacts():
    # the force follows beta [u_n - u_{n+1}]_+^{3/2} of the integrated velocities; the larger of a
    # particle's two contacts is its peak force
    m = _gauss_map(n_p=12, speed=400.0)
    m.bead_beta = np.full(11, 1e10)
    tr = track_pulse(m)
    from scipy.integrate import cumulative_trapezoid
    u = cumulative_trapezoid(m.v[0], m.t, axis=-1, initial=0)
    d = np.maximum(u[:-1] - u[1:], 0)
    F = 1e10 * d ** 1.5
    j = 6
    assert tr.peak_force_N[0, j] == pytest.approx(max(F[j - 1].max(), F[j].max()), rel=1e-6)


def test_fit_speed_force_recovers_exponent_and_errors():
    F = np.geomspace(1, 1000, 7)
    fit = fit_speed_force(F, 250.0 * F ** (1 / 6) * (1 + 1e-4 * np.sin(np.arange(7))))
    assert fit.exponent == pytest.approx(1 / 6, abs=1e-4) and fit.prefactor == pytest.approx(250.0, rel=1e-3)
    assert fit(64.0) == pytest.approx(500.0, rel=1e-3)
    with pytest.raises(ValueError, match="one speed per force"):
        fit_speed_force([1, 2], [1, 2, 3])
    with pytest.raises(ValueError, match="at least 2 distinct"):
        fit_speed_force([5, 5], [1, 2])


def test_nesterenko_speed_known_value_and_scaling():
    # chrome steel, a = 19.05 mm, F_m = 100 N, by hand:
    # 2E/(a rho^1.5 (1-nu^2)) = 4.2e11 / (0.01905 * 690220 * 0.9159) = 3.4877e7; ^(1/3) = 326.85;
    # * 0.6802 * 100^(1/6) = 478.8 m/s
    assert nesterenko_speed(100.0, 19.05e-3) == pytest.approx(478.8, abs=0.1)
    V = nesterenko_speed(np.array([1.0, 64.0]), 19.05e-3)
    assert V[1] / V[0] == pytest.approx(2.0)                     # F^(1/6)
    with pytest.raises(ValueError, match="diameter"):
        nesterenko_speed(1.0, -1.0)


def _profile_map(profile, n_t=3, t_start=0.0, noise=0.0):
    n_p = profile.size
    t = t_start + np.arange(n_t) * 1e-6
    v = profile[:, None] * np.ones(n_t) + noise * np.random.default_rng(1).normal(size=(n_p, n_t))
    return SurfaceMap(t, np.arange(1, n_p + 1), v, np.arange(n_p) * 0.019, np.ones(n_p), np.ones(n_p, bool), 1.0, 1.0)


def test_width_n_plus_one_and_trailing_pulse_not_counted():
    n = np.arange(40)
    lead = np.clip(1 - np.abs(n - 25) / 3.5, 0, None)          # 7 particles > 0 around 25
    trail = 0.5 * np.clip(1 - np.abs(n - 15) / 2.5, 0, None)   # separated by particles at rest
    w = solitary_wave_width(_profile_map(lead + trail))
    assert w.wavelength_particles == 8.0 and w.n_frames == 3 and float(w) == 8.0
    assert np.all(w.counts == 7)
    # the threshold matters: 30 % of the peak leaves 5 particles
    assert solitary_wave_width(_profile_map(lead + trail), threshold=0.3).wavelength_particles == 6.0
    # a trailing pulse touching the leading one is part of the block (contiguous)
    touching = lead + 0.5 * np.clip(1 - np.abs(n - 20) / 2.5, 0, None)
    assert solitary_wave_width(_profile_map(touching)).wavelength_particles > 8.0


def test_width_threshold_raised_to_noise():
    n = np.arange(40)
    prof = np.exp(-0.5 * ((n - 25) / 1.5) ** 2)                   # Gaussian: many particles above 0.1 %
    quiet = solitary_wave_width(_profile_map(prof, n_t=60, t_start=-40e-6))
    noisy = solitary_wave_width(_profile_map(prof, n_t=60, t_start=-40e-6, noise=0.02))
    assert quiet.wavelength_particles == np.sum(prof > 1e-3) + 1
    # the threshold is 3 baseline sigmas (the largest of the repetition's traces), ~0.06 m/s here
    from ldvkit.analysis import noise_sigma
    sig = noise_sigma(_profile_map(prof, n_t=60, t_start=-40e-6, noise=0.02))
    assert 0.016 < sig.min() and sig.max() < 0.025
    np.testing.assert_allclose(noisy.threshold_m_s[np.isfinite(noisy.widths)], 3 * sig.max())
    assert noisy.wavelength_particles < quiet.wavelength_particles


def test_width_errors():
    n = np.arange(10)
    m = _profile_map(np.clip(1 - np.abs(n - 1) / 2, 0, None))        # peak touching the first particle
    with pytest.raises(ValueError, match="no frame to count"):
        solitary_wave_width(m)
    with pytest.raises(ValueError, match="threshold="):
        solitary_wave_width(m, threshold=1.5)
    with pytest.raises(ValueError, match="Unknown arrival"):
        track_pulse(m, arrival="foot")
    assert isinstance(track_pulse(_gauss_map(n_p=5)), PulseTrack)


def test_width_noise_floor_ignores_missing_traces():
    # a missing trace (NaN sigma) must not make the threshold infinite for its repetition
    n = np.arange(40)
    prof = np.exp(-0.5 * ((n - 25) / 1.5) ** 2)
    m = _profile_map(prof, n_t=60, t_start=-40e-6, noise=0.02)
    ref = solitary_wave_width(m)
    m.v[0, 5] = np.nan
    w = solitary_wave_width(m)
    assert np.all(np.isfinite(w.threshold_m_s[np.isfinite(w.widths)]))
    assert w.wavelength_particles == pytest.approx(ref.wavelength_particles, abs=0.5)
    # a block ending at a missing trace is not counted (it could extend past it)
    m.v[0, 22] = np.nan
    with pytest.raises(ValueError, match="no frame to count"):
        solitary_wave_width(m)
