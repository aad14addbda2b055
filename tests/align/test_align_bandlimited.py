"""ldvkit.align.bandlimited: band-limited resampling and the cross-correlation lag against known shifts."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.ndimage import fourier_shift

from ldvkit import align

from _align_shots import DT


def _bandlimited(n, rng, fmax=0.4):
    """A periodic signal with components up to fmax * fs (exactly shiftable with fourier_shift)."""
    spec = np.zeros(n // 2 + 1, complex)
    kmax = int(fmax * n)
    spec[1:kmax] = rng.normal(size=kmax - 1) + 1j * rng.normal(size=kmax - 1)
    return np.fft.irfft(spec, n)


@pytest.mark.parametrize("shift", [0.0, 0.25, 0.5, 0.77, 3.4])
def test_resample_matches_fourier_shift(shift):
    rng = np.random.default_rng(2)
    y = _bandlimited(1024, rng)
    truth = np.fft.ifft(fourier_shift(np.fft.fft(y), -shift)).real     # y(k + shift)
    out = align.resample(y, 0.0, DT, (np.arange(1024) + shift) * DT)
    core = slice(64, 900)
    assert np.max(np.abs(out[core] - truth[core])) < 1e-4 * np.max(np.abs(y))


def test_resample_time_scaled_and_outside():
    rng = np.random.default_rng(3)
    n = 1024
    spec = np.zeros(n // 2 + 1, complex)
    spec[1:300] = rng.normal(size=299) + 1j * rng.normal(size=299)
    k = np.arange(n // 2 + 1)

    def exact(x):   # the periodic band-limited signal at real-valued sample positions x
        return (np.real(np.exp(2j * np.pi * np.outer(x, k) / n) @ (spec * np.where((k == 0) | (k == n // 2), 1, 2)))
                / n)
    y = exact(np.arange(n))
    x = 100.3 + np.arange(700) * 1.0043          # a Hertz time rescaling
    out = align.resample(y, 0.0, DT, x * DT)
    assert np.max(np.abs(out - exact(x))) < 1e-4 * np.max(np.abs(y))
    assert np.isnan(align.resample(y, 0.0, DT, [-1e-6, n * DT])).all()
    assert align.resample(y.astype(np.float32), 0.0, DT, x * DT).dtype == np.float32


def test_xcorr_lag_recovers_fourier_shift():
    a = np.exp(-0.5 * ((np.arange(512) - 200) / 5.0) ** 2) * np.sin(np.arange(512) / 3.0)
    for lag in (-3.3, -0.41, 0.0, 0.17, 2.5):
        b = np.fft.ifft(fourier_shift(np.fft.fft(a), lag)).real
        assert align.xcorr_lag(a, b) == pytest.approx(lag, abs=0.01)
        assert align.xcorr_lag(a, b, upsample=1) == pytest.approx(lag, abs=0.15)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000))
def test_xcorr_lag_of_itself_is_zero(seed):
    a = np.random.default_rng(seed).normal(size=128)
    assert abs(align.xcorr_lag(a, a)) < 1e-9


def test_resample_coarser_grid_is_antialiased():
    n = 4096
    k = np.arange(n)
    low = np.sin(2 * np.pi * 0.05 * k)           # below the output Nyquist (0.25 of the input rate)
    high = np.sin(2 * np.pi * 0.4 * k)           # above it: must not alias into the output
    x = np.arange(200, 1800) * 2.0
    out = align.resample(low + high, 0.0, DT, x * DT)
    assert np.max(np.abs(out - np.sin(2 * np.pi * 0.05 * x))) < 5e-3
