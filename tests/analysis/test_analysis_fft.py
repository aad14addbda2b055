"""The pyFFTW scipy.fft backend: equal to scipy's own to rounding, scoped, and really used."""
import numpy as np
import pytest
import scipy.fft
import scipy.signal

import pyfftw.interfaces.cache
import pyfftw.interfaces.scipy_fft as pfs

from ldvkit.analysis import fft_backend, frequency_spectrum


@pytest.fixture
def spy(monkeypatch):
    """Count calls reaching pyFFTW's rfft."""
    calls = []
    real = pfs.rfft

    def rfft(*args, **kwargs):
        calls.append(kwargs)
        return real(*args, **kwargs)

    monkeypatch.setattr(pfs, "rfft", rfft)
    return calls


@pytest.mark.parametrize("dtype, rtol", [(np.float64, 1e-13), (np.float32, 1e-5)])
@pytest.mark.parametrize("shape, axis", [((30, 2001), -1), ((150, 64), 0), ((4096,), -1)])
def test_equal_to_scipy_to_rounding(dtype, rtol, shape, axis):
    x = np.random.default_rng(1).normal(size=shape).astype(dtype)
    ref = {f: getattr(scipy.fft, f)(x, axis=axis) for f in ("rfft", "fft")}
    ref_i = scipy.fft.irfft(ref["rfft"], n=x.shape[axis], axis=axis)
    with fft_backend():
        got = {f: getattr(scipy.fft, f)(x, axis=axis) for f in ("rfft", "fft")}
        got_i = scipy.fft.irfft(got["rfft"], n=x.shape[axis], axis=axis)
    for f in ref:
        scale = np.max(np.abs(ref[f]))
        assert got[f].dtype == ref[f].dtype                  # float precision kept
        assert np.max(np.abs(got[f] - ref[f])) <= rtol * scale
    assert np.max(np.abs(got_i - ref_i)) <= rtol * np.max(np.abs(ref_i))


def test_periodogram_through_backend_equals_scipy(spy):
    x = np.random.default_rng(2).normal(size=(20, 3000))
    f_ref, P_ref = scipy.signal.periodogram(x, fs=1e6, window="hann", detrend=False)
    assert not spy                                          # outside the block: scipy's pocketfft
    f, P = frequency_spectrum(x, 1e6)
    assert spy, "frequency_spectrum did not run through pyFFTW"
    np.testing.assert_array_equal(f, f_ref)
    np.testing.assert_allclose(P, P_ref, rtol=1e-12, atol=1e-16 * P_ref.max())


def test_backend_is_scoped_and_passes_effort_and_threads(spy):
    x = np.ones(64)
    with fft_backend(planner_effort="FFTW_MEASURE", threads=2):
        scipy.fft.rfft(x)
        assert pyfftw.interfaces.cache.is_enabled()        # plans are cached
    assert len(spy) == 1 and spy[0]["planner_effort"] == "FFTW_MEASURE" and spy[0]["workers"] == 2
    scipy.fft.rfft(x)
    assert len(spy) == 1                                     # the backend is gone after the block


def test_unimplemented_transforms_fall_back_to_scipy():
    # pyFFTW has no fast Hankel transform: scipy's own must answer inside the block too
    a = np.exp(-np.linspace(-3, 3, 64) ** 2)
    ref = scipy.fft.fht(a, dln=0.1, mu=0.5)
    with fft_backend():
        got = scipy.fft.fht(a, dln=0.1, mu=0.5)
    np.testing.assert_allclose(got, ref, rtol=1e-12)


def test_bad_options():
    with pytest.raises(ValueError, match="Unknown planner_effort: 'fast'"):
        with fft_backend(planner_effort="fast"):
            pass
    with pytest.raises(ValueError, match="threads=0"):
        with fft_backend(threads=0):
            pass


def test_awkward_lengths_go_to_pocketfft(spy):
    # 20001 = 3 * 59 * 113 (the simulator's 20 ms record): FFTW's generic radix is slower there
    from ldvkit.analysis._fft import uses_fftw
    assert uses_fftw(20000) and uses_fftw(13 * 11 * 7 * 2 ** 5) and not uses_fftw(20001) and not uses_fftw(34)
    x = np.random.default_rng(3).normal(size=(4, 20001))
    with fft_backend():
        X = scipy.fft.rfft(x)
        assert not spy
        scipy.fft.rfft(x[:, :20000])
        assert len(spy) == 1
    np.testing.assert_array_equal(X, scipy.fft.rfft(x))
