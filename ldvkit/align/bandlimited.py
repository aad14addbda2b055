"""Band-limited resampling and cross-correlation of plain uniformly sampled arrays (no Shot).

:func:`resample` evaluates a trace at arbitrary times (Kaiser-windowed sinc); :func:`xcorr_lag`
measures the sub-sample lag of one trace against another.

Band-limited interpolation
--------------------------
Shifting by a fraction of a sample uses a Kaiser-windowed sinc kernel (``half_width`` = 16 samples
each side, ``beta`` = 8.6), normalised to unit DC gain.  Why this one: the LDV channel is low-passed
well below Nyquist (200 kHz at 1 MHz), so a sinc kernel reconstructs it essentially exactly, while
the window keeps the kernel local (an edge effect reaches 16 samples, not the whole record).  An FFT
shift (``scipy.ndimage.fourier_shift``) would treat the record as periodic: a record that starts at
rest and ends in motion wraps its end onto its start and rings over the whole trace.  Linear or cubic
interpolation attenuate and phase-shift the upper band (cubic: about 1 % amplitude error at 0.2 fs).
Measured here on band-limited noise the kernel's error is below 1e-4 of the signal up to 0.4 fs
(``tests/test_align.py``).  When the output grid is coarser than the input the kernel's cutoff is
"""
from __future__ import annotations

import math

import numpy as np

from .._stats import parabolic_vertex

__all__ = ["resample", "xcorr_lag", "KAISER_BETA", "HALF_WIDTH", "INTERPOLATION"]

#: Kaiser window shape parameter of the interpolation kernel.
KAISER_BETA = 8.6
#: Kernel half-width, samples each side.
HALF_WIDTH = 16
#: How the kernel is described in provenance and processing logs.
INTERPOLATION = f"Kaiser-windowed sinc, {HALF_WIDTH} taps each side, beta {KAISER_BETA}"
_KAISER_BETA, _HALF_WIDTH = KAISER_BETA, HALF_WIDTH


def resample(y, t0: float, dt: float, t_out, *, half_width: int = _HALF_WIDTH, beta: float = _KAISER_BETA,
             cutoff: float | None = None, first_sample: int = 0):
    """Evaluate a uniformly sampled signal at arbitrary times by Kaiser-windowed sinc interpolation.

    Parameters
    ----------
    y : ndarray, shape (n,)
        Samples at ``t0 + k dt``.
    t0, dt : float, s
        First sample time and sample interval of `y`.
    t_out : array_like, s
        Times to evaluate at.
    half_width : int
        Kernel half-width in (output-rate) samples.
    beta : float
        Kaiser window shape parameter.
    cutoff : float, optional
        Kernel cutoff as a fraction of the input Nyquist; default 1, lowered to the output Nyquist
        when `t_out` is coarser than `dt` by more than 10 %.
    first_sample : int
        `y` holds the samples ``first_sample, first_sample + 1, ...`` of a record whose sample 0 is at
        `t0` (a cut-out part of a longer record: the positions ``(t - t0) / dt - first_sample`` are
        exactly those of the whole record shifted, so the result is the same wherever the kernel
        stays inside the cut-out part).

    Returns
    -------
    ndarray, shape of `t_out`
        Interpolated values (float64, or float32 for float32 input); NaN at times outside
        ``[t0, t0 + (n - 1) dt]``.  Within `half_width` of the ends, missing neighbours are taken as
        the edge value.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(200) * 1e-6
    >>> y = np.sin(2 * np.pi * 50e3 * t)
    >>> out = resample(y, 0.0, 1e-6, [100.37e-6])
    >>> bool(abs(out[0] - np.sin(2 * np.pi * 50e3 * 100.37e-6)) < 1e-4)
    True
    """
    y = np.asarray(y)
    out_dtype = np.float32 if y.dtype == np.float32 else np.float64
    t_out = np.asarray(t_out, dtype=np.float64)
    shape = t_out.shape
    x = ((t_out.ravel() - t0) / dt)
    if first_sample:
        x = x - first_sample        # exact: an integer off a float of larger magnitude, same ulp
    n = y.size
    step = abs(x[-1] - x[0]) / (x.size - 1) if x.size > 1 else 1.0
    if cutoff is None:
        # a grid coarser by 10 % or more gets an anti-aliasing cutoff at its Nyquist; the Hertz
        # time rescaling (about 1 % at most) keeps the full-band kernel
        cutoff = 1.0 / step if step > 1.1 else 1.0
    hw = int(math.ceil(half_width / cutoff))
    out = np.full(x.size, np.nan)
    inside = (x >= -1e-9) & (x <= n - 1 + 1e-9)
    xi = x[inside]
    if xi.size and n:
        yy = np.asarray(y, dtype=np.float64)
        table = _kernel_table(hw, float(beta), float(cutoff))
        uniform = x.size > 1 and abs(step - 1.0) < 1e-9 and np.all(inside) and \
            abs(x[-1] - x[0] - (x.size - 1) * np.sign(x[-1] - x[0])) < 1e-6 and x[-1] > x[0]
        if uniform:
            # one fractional offset for every output sample: a single FIR (fast path)
            i_first = int(np.floor(xi[0]))
            f = xi[0] - i_first
            pos = f * _PHASES
            ip = min(int(pos), _PHASES - 1)
            a = pos - ip
            h = (1.0 - a) * table[ip] + a * table[ip + 1]
            lo, hi = i_first - hw + 1, i_first + (x.size - 1) + hw
            pad_lo, pad_hi = max(0, -lo), max(0, hi - (n - 1))
            seg = yy[max(lo, 0): min(hi, n - 1) + 1]
            if pad_lo or pad_hi:
                seg = np.concatenate([np.full(pad_lo, yy[0]), seg, np.full(pad_hi, yy[-1])])
            out = np.correlate(seg, h, mode="valid")[: x.size]
            return out.reshape(shape).astype(out_dtype, copy=False)
        # a varying fractional offset (e.g. the Hertz time rescaling): one compiled loop over the
        # outputs, 2 hw taps each (the numpy gather of (n, 2 hw) windows was ~20x slower)
        out[inside] = _compiled_sinc_at()(yy, np.ascontiguousarray(xi), table, hw, _PHASES)
    return out.reshape(shape).astype(out_dtype, copy=False)


_SINC_AT = None


def _compiled_sinc_at():
    """:func:`_sinc_at` compiled (``numba.njit(cache=True)``), built on the first varying-offset resample."""
    global _SINC_AT
    if _SINC_AT is None:
        from numba import njit      # lazy: numba (~0.4 s of imports) only when a compiled loop first runs (issue 21)
        _SINC_AT = njit(cache=True)(_sinc_at)
    return _SINC_AT


def _sinc_at(y, x, table, hw, phases):
    """Kernel sums at fractional sample positions `x` (inside the record); edge samples repeat."""
    n = y.size
    out = np.empty(x.size)
    for j in range(x.size):
        i0 = int(math.floor(x[j]))
        pos = (x[j] - i0) * phases
        ip = min(int(pos), phases - 1)
        a = pos - ip
        acc = 0.0
        for k in range(2 * hw):
            idx = i0 - hw + 1 + k
            if idx < 0:
                idx = 0
            elif idx > n - 1:
                idx = n - 1
            w0 = table[ip, k]
            acc += (w0 + a * (table[ip + 1, k] - w0)) * y[idx]
        out[j] = acc
    return out


_PHASES = 1024
_TABLES: dict = {}


def _kernel_table(hw: int, beta: float, cutoff: float) -> np.ndarray:
    """Kernel weights for fractional offsets f = p / _PHASES (rows, p = 0.._PHASES), taps k = -hw+1..hw.

    Row p holds the normalised (unit-sum) Kaiser-windowed sinc at distances ``f - k``; linear
    interpolation between rows is accurate to ~1e-6 of the weights.
    """
    key = (hw, beta, cutoff)
    tab = _TABLES.get(key)
    if tab is None:
        f = np.arange(_PHASES + 1)[:, None] / _PHASES
        d = f - np.arange(-hw + 1, hw + 1)[None, :]
        from scipy.special import i0    # lazy: scipy.special (~0.2 s) with the first kernel, not at start-up
        w = i0(beta * np.sqrt(np.clip(1.0 - (d / hw) ** 2, 0.0, None))) / i0(beta)
        tab = cutoff * np.sinc(cutoff * d) * w
        tab /= tab.sum(axis=1, keepdims=True)
        tab.setflags(write=False)
        _TABLES[key] = tab
    return tab


def xcorr_lag(a, b, *, max_lag: float | None = None, upsample: int = 8, refine: bool = True) -> float:
    """Sub-sample lag of `b` relative to `a` (positive when `b` is later), from their cross-correlation.

    Parameters
    ----------
    a, b : array_like, shape (n,)
        Two traces on the same uniform grid (NaN samples count as 0).
    max_lag : float, optional, samples
        Search only lags within +-max_lag.
    upsample : int
        Band-limited upsampling factor of the correlation (zero-padded cross spectrum) before the
        parabolic peak interpolation; 1 gives the parabolic interpolation of
        the plain cross-correlation (``numpy.correlate``, as ``scipy.signal.correlate``).
    refine : bool
        Refine the correlation peak by least squares: minimise ``sum (b(k + lag) - a(k))^2`` over the
        interior samples (Gauss-Newton, `b` shifted by :func:`resample`).  The plain correlation peak
        of finite records is biased toward zero lag when the traces do not vanish at both ends (the
        overlap shrinks with the lag; a velocity trace that ends in motion loses ~0.1 sample per
        sample of lag); the least-squares lag has no such bias.

    Returns
    -------
    float, samples
        NaN when either trace is all zero.

    Examples
    --------
    >>> import numpy as np
    >>> from scipy.ndimage import fourier_shift
    >>> a = np.exp(-0.5 * ((np.arange(256) - 100) / 6.0) ** 2)
    >>> b = np.fft.ifft(fourier_shift(np.fft.fft(a), 2.3)).real
    >>> round(xcorr_lag(a, b), 2)
    2.3
    """
    a = np.nan_to_num(np.asarray(a, dtype=np.float64))
    b = np.nan_to_num(np.asarray(b, dtype=np.float64))
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"xcorr_lag needs two 1-D traces of one length, got {a.shape} and {b.shape}")
    if not (np.any(a) and np.any(b)):
        return float("nan")
    n = a.size
    upsample = int(upsample)
    if upsample < 1:
        raise ValueError(f"upsample = {upsample}: expected an integer >= 1")
    if upsample == 1:
        c = np.correlate(b, a, mode="full")
        lags = np.arange(-(n - 1), n, dtype=float)
    else:
        from scipy import fft as _fft   # lazy: scipy.fft (~0.2 s) with the first cross-check, not at start-up
        nfft = _fft.next_fast_len(2 * n)
        cross = _fft.rfft(b, nfft) * np.conj(_fft.rfft(a, nfft))
        c = _fft.irfft(cross, nfft * upsample) * upsample
        c = np.fft.fftshift(c)
        lags = (np.arange(c.size) - c.size // 2) / upsample
    sel = np.ones(c.size, bool) if max_lag is None else np.abs(lags) <= max_lag
    cs = np.where(sel, c, -np.inf)
    j = int(np.argmax(cs))
    lag = lags[j]
    if 0 < j < c.size - 1 and np.isfinite(cs[j - 1]) and np.isfinite(cs[j + 1]):
        lag += parabolic_vertex(c[j - 1], c[j], c[j + 1])[0] * (lags[1] - lags[0])
    if refine:
        lag = _refine_lag(a, b, lag)
    return float(lag)


def _refine_lag(a, b, lag, iterations: int = 4):
    """Gauss-Newton least-squares refinement of the lag of `b` against `a` on the interior samples."""
    n = a.size
    k = np.arange(n, dtype=float)
    for _ in range(iterations):
        m = int(math.ceil(abs(lag))) + _HALF_WIDTH + 1
        if n - 2 * m < 8:
            break
        part = resample(b, 0.0, 1.0, k[m - 1:n - m + 1] + lag)     # inside the record: the FIR fast path
        bs = part[1:-1]
        g = 0.5 * (part[2:] - part[:-2])
        den = float(g @ g)
        if not den > 0:
            break
        step = float((a[m:n - m] - bs) @ g) / den
        lag += step
        if abs(step) < 1e-4:
            break
    return lag
