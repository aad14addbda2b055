"""Frequency and wavenumber spectra against analytic signals; the supplement's aliasing demonstrations."""
import numpy as np
import pytest
import scipy.signal
from hypothesis import given, settings, strategies as st
from hypothesis.extra.numpy import arrays

from ldvkit import SurfaceMap
from ldvkit.analysis import (frequency_map, frequency_spectrum, true_wavenumbers, wavenumber_map,
                             wavenumber_spectrum)

FS = 1e6


def _peaks(k, P, rel=0.05):
    i, _ = scipy.signal.find_peaks(np.r_[0.0, P, 0.0], height=rel * P.max())
    return k[i - 1]


# ------------------------------------------------------------------------------------- frequency
@pytest.mark.parametrize("window", ["hann", "boxcar", ("tukey", 0.25)])
def test_sine_amplitude_and_frequency(window):
    t = np.arange(20000) / FS
    f, P = frequency_spectrum(0.3 * np.sin(2 * np.pi * 8e3 * t + 0.4), FS, window=window, scaling="spectrum")
    assert f[np.argmax(P)] == 8e3
    assert P.max() == pytest.approx(0.3 ** 2 / 2, rel=1e-9)         # A^2 / 2 for a bin-centred sine


def test_parseval_density_boxcar():
    x = np.random.default_rng(3).normal(size=5000)
    f, P = frequency_spectrum(x, FS, window="boxcar")
    assert np.sum(P) * (f[1] - f[0]) == pytest.approx(np.mean(x ** 2), rel=1e-10)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_dtype_kept_and_axis(dtype):
    x = np.random.default_rng(4).normal(size=(3, 1000)).astype(dtype)
    f, P = frequency_spectrum(x.T, FS, axis=0, nfft=2048)
    assert P.dtype == dtype and P.shape == (1025, 3)
    f2, P2 = frequency_spectrum(x, FS, nfft=2048)
    np.testing.assert_allclose(P.T, P2, rtol=1e-5)


def test_frequency_spectrum_errors():
    with pytest.raises(ValueError, match="Unknown scaling: 'foo'; use 'density' or 'spectrum'"):
        frequency_spectrum(np.zeros(10), FS, scaling="foo")
    with pytest.raises(ValueError, match="nfft=5"):
        frequency_spectrum(np.zeros(10), FS, nfft=5)
    with pytest.raises(ValueError, match="fs="):
        frequency_spectrum(np.zeros(10), -1.0)


def _map(v, t, heavy=None, positions=None):
    n_p = v.shape[-2]
    heavy = np.arange(n_p) % 2 == 0 if heavy is None else heavy
    positions = np.arange(n_p) * 0.0175 if positions is None else positions
    return SurfaceMap(t, np.arange(1, n_p + 1), v, positions, np.where(heavy, 0.028, 0.0167), heavy, 0.94, 0.94,
                      striker_mass_kg=0.028)


def test_frequency_map_mean_over_repetitions_and_missing():
    t = np.arange(4000) / FS
    freqs = np.array([3e3, 8e3, 9e3])
    v = np.sin(2 * np.pi * freqs[:, None] * t)[None] * np.array([1.0, 2.0])[:, None, None]   # (2, 3, n_t)
    v[1, 2] = np.nan                                      # particle 3 missing in repetition 2
    f, P = frequency_map(_map(v, t), scaling="spectrum")
    assert P.shape == (3, f.size)
    np.testing.assert_array_equal(f[np.argmax(P, axis=1)], freqs)
    assert P[0].max() == pytest.approx((1 + 4) / 2 / 2, rel=1e-9)   # mean of the two repetitions' A^2/2
    assert P[2].max() == pytest.approx(0.5, rel=1e-9)                # only repetition 1
    f, Pall = frequency_map(_map(v, t), repetitions="all")
    assert Pall.shape == (2, 3, f.size) and np.all(np.isnan(Pall[1, 2]))
    with pytest.raises(ValueError, match="Unknown repetitions"):
        frequency_map(_map(v, t), repetitions="median")


# ------------------------------------------------------------------------------------ wavenumber
def _two_profiles(k_heavy, k_light, n=400, a_heavy=0.3, a_light=1.0):
    """Supplement Figs. 5-6: a heavy and a light profile mixed in an alternating way."""
    i = np.arange(n)
    return np.where(i % 2 == 0, a_heavy * np.cos(k_heavy * i + 0.3), a_light * np.cos(k_light * i + 1.1))


def test_supplement_demonstration_half_pi():
    x = _two_profiles(np.pi / 2, np.pi / 2)
    for mode in ("heavy", "light"):
        k, P = wavenumber_spectrum(x, mode=mode, nfft=2048)
        assert k[-1] < np.pi and k.size == 2048                        # sub-lattice: [0, pi)
        np.testing.assert_allclose(_peaks(k, P) / np.pi, [0.5], atol=1e-3)   # single peak at pi/2
    k, P = wavenumber_spectrum(x, mode="mixed", nfft=4096)
    assert k[-1] < 2 * np.pi
    np.testing.assert_allclose(_peaks(k, P) / np.pi, [0.5, 1.5], atol=1e-3)  # symmetric about pi
    r = true_wavenumbers(x)
    assert r.n_peaks == 1 and r.peaks[0] == pytest.approx(np.pi / 2, abs=1e-6)


def test_supplement_demonstration_048_pi():
    x = _two_profiles(0.48 * np.pi, 0.48 * np.pi)
    for mode in ("heavy", "light"):
        k, P = wavenumber_spectrum(x, mode=mode, nfft=2048)
        np.testing.assert_allclose(_peaks(k, P) / np.pi, [0.48, 0.52], atol=2e-3)   # mirrored about pi/2
    k, P = wavenumber_spectrum(x, mode="mixed", nfft=4096)
    np.testing.assert_allclose(_peaks(k, P) / np.pi, [0.48, 0.52, 1.48, 1.52], atol=2e-3)
    r = true_wavenumbers(x)
    assert r.n_peaks == 2
    np.testing.assert_allclose(r.peaks[:2] / np.pi, [0.48, 0.52], atol=1e-4)
    assert r.k_heavy == pytest.approx(0.48 * np.pi, abs=1e-4) and r.k_light == pytest.approx(0.48 * np.pi, abs=1e-4)


def test_different_wavenumbers_give_four_peaks():
    x = _two_profiles(0.40 * np.pi, 0.46 * np.pi)
    r = true_wavenumbers(x)
    assert r.n_peaks == 4
    np.testing.assert_allclose(r.peaks / np.pi, [0.40, 0.46, 0.54, 0.60], atol=1e-4)
    # the mixed spectrum really has power at each reported peak
    k, P = wavenumber_spectrum(x, mode="mixed", nfft=4096, return_onesided=True)
    np.testing.assert_allclose(_peaks(k, P, rel=0.01) / np.pi, [0.40, 0.46, 0.54, 0.60], atol=2e-3)
    # heavy pair (amplitude 0.3) against light pair (amplitude 1): power ratio 0.3^2
    assert r.mixed_power[0] / r.mixed_power[1] == pytest.approx(0.09, rel=0.03)
    assert r.mixed_power[3] / r.mixed_power[2] == pytest.approx(0.09, rel=0.03)


def test_true_wavenumbers_vectorised_and_band():
    x = np.stack([_two_profiles(0.48 * np.pi, 0.48 * np.pi), _two_profiles(np.pi / 2, np.pi / 2)], axis=1)  # (n, 2)
    r = true_wavenumbers(x, axis=0)
    np.testing.assert_array_equal(r.n_peaks, [2, 1])
    # a strong low-wavenumber component is skipped by the band
    i = np.arange(400)
    y = _two_profiles(0.45 * np.pi, 0.45 * np.pi) + 5 * np.cos(0.05 * np.pi * i)
    assert true_wavenumbers(y).k_heavy == pytest.approx(0.05 * np.pi, abs=1e-3)
    assert true_wavenumbers(y, band=(0.3, np.pi / 2)).k_heavy == pytest.approx(0.45 * np.pi, abs=1e-3)
    with pytest.raises(ValueError, match="band="):
        true_wavenumbers(y, band=(0.5, 3.0))


def test_wavenumber_density_parseval_and_onesided():
    x = np.random.default_rng(5).normal(size=256)
    k, P = wavenumber_spectrum(x, window="boxcar")
    assert np.sum(P) * (k[1] - k[0]) == pytest.approx(np.mean(x ** 2), rel=1e-10)    # per rad/particle
    k1, P1 = wavenumber_spectrum(x, window="boxcar", return_onesided=True)
    assert k1[-1] == pytest.approx(np.pi) and np.sum(P1) * (k1[1] - k1[0]) == pytest.approx(np.mean(x ** 2), rel=1e-10)


@settings(max_examples=30, deadline=None)
@given(arrays(np.float64, st.integers(8, 64).map(lambda n: 2 * n),
              elements=st.floats(-10, 10, allow_nan=False, allow_subnormal=False)),
       st.sampled_from(["mixed", "heavy", "light"]))
def test_wavenumber_spectrum_nonnegative_and_symmetric(x, mode):
    k, P = wavenumber_spectrum(x, mode=mode)
    a = 1 if mode == "mixed" else 2
    assert np.all(P >= 0)
    # real profile: P(k) = P(2 pi / a - k): symmetric about pi (mixed) or pi/2 (sub-lattice)
    np.testing.assert_allclose(P[1:], P[1:][::-1], rtol=1e-9, atol=1e-12 * max(P.max(), 1e-300))
    assert k[-1] < 2 * np.pi / a


def test_homogeneous_chain_splits_by_parity_and_bad_flags():
    x = np.cos(0.3 * np.arange(40))
    k, P = wavenumber_spectrum(x, mode="light", heavy=np.ones(40, bool))
    assert P.shape == (20,)
    bad = np.zeros(40, bool)
    bad[[0, 1, 4]] = True
    with pytest.raises(ValueError, match="do not alternate"):
        wavenumber_spectrum(x, mode="heavy", heavy=bad)
    with pytest.raises(ValueError, match="Unknown mode: 'odd'"):
        wavenumber_spectrum(x, mode="odd")


def test_wavenumber_map_travelling_wave_and_gaps():
    n = np.arange(120)
    t = np.arange(50) / FS
    k0 = 0.3 * np.pi
    v = np.cos(k0 * n[:, None] - 2 * np.pi * 5e3 * t[None, :])[None].repeat(2, axis=0)
    v[1, 7] = np.nan                                       # one trace missing: filled from the other repetition
    m = _map(v, t)
    tt, k, P = wavenumber_map(m, return_onesided=True, nfft=1024)
    assert P.shape == (k.size, t.size) and np.array_equal(tt, t)
    np.testing.assert_allclose(k[np.argmax(P, axis=0)], k0, atol=2 * np.pi / 1024)
    tt, k, Ph = wavenumber_map(m, mode="heavy", nfft=512)
    assert Ph.shape == (512, t.size) and k[-1] < np.pi
    v2 = v.copy()
    v2[:, 10] = np.nan
    with pytest.raises(ValueError, match=r"particles \[11\] have no trace"):
        wavenumber_map(_map(v2, t))
    assert wavenumber_map(_map(v2, t), particles=(12, 120))[2].shape[1] == t.size
    with pytest.raises(ValueError, match="consecutive particles"):
        wavenumber_map(m.select(particles=[1, 2, 3, 5, 6]))
