"""Impact-moment detection on the trigger channel, alignment of shots to the impact, velocity conversion.

Every shot of an LDV experiment measures one particle; the wave field is rebuilt by putting t = 0 of
every shot at the striker's impact and stacking the particles (:mod:`ldvkit.stitch`).  This module

1. finds the impact moment on each shot's own time axis from the trigger (sensor bead) channel
   (:func:`find_impact`): by default a fit of the Hertzian contact onset, force rising as
   ``(t - t0)^{3/2}``; the plain threshold crossing is offered too;
2. converts the LDV channel to particle velocity (decoder scale, then the beam-angle cosine
   correction; :func:`to_velocity`) and removes the pre-impact baseline (:func:`remove_baseline`);
3. shifts each shot onto a common time grid with t = 0 at its impact, removing the decoder delay
   (``[ldv] delay_s``), by band-limited interpolation (:func:`resample`, :func:`align_shot`);
4. checks quality with reasons (:func:`process`): no impact found, saturated LDV, trigger at the
   record's edge, alignment disagreeing with the repetitions of the same particle (cross-correlation,
   :func:`xcorr_lag`), duplicates, particles missing.  Rejected shots stay listed with their reason.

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
lowered to the output Nyquist (no aliasing).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import fft as _fft
from scipy import optimize, signal, special

from .shot import Shot, ShotSet

__all__ = ["ImpactEstimate", "Processed", "find_impact", "to_velocity", "remove_baseline", "resample",
           "align_shot", "xcorr_lag", "process", "HERTZ_TERMS", "METHODS", "DEFAULT_WINDOW"]

#: Impact-detection methods of :func:`find_impact`.
METHODS = ("hertz", "threshold")

#: Start of the rejection reason for a shot whose record does not hold the window it needs.
_EDGE = "trigger at the record's edge"

#: Powers of ``tau = t - t0`` in the Hertz onset model of the sensor-bead force (see :func:`find_impact`).
HERTZ_TERMS = (1.5, 4.0, 5.25)

_KAISER_BETA = 8.6
_HALF_WIDTH = 16


# ---------------------------------------------------------------------------------------------------
# impact moment
# ---------------------------------------------------------------------------------------------------
@dataclass
class ImpactEstimate:
    """The impact moment of one shot, found on its trigger channel.

    Attributes
    ----------
    time_s : float or None, s
        Impact moment on the shot's own time axis (None when not found).
    method : str
        ``"hertz"`` or ``"threshold"``.
    ok : bool
        True when an impact was found.
    reason : str or None
        Why not (None when ok).
    threshold_time_s : float or None, s
        Linearly interpolated first upward crossing of the threshold level (the plain trigger instant).
    threshold_V : float or None, V
        Threshold level used (on ``polarity * trigger``).
    baseline_V, noise_V : float or None, V
        Mean and standard deviation of the trigger before the impact.
    peak_V : float or None, V
        Peak of ``polarity * trigger`` above the baseline.
    residual_rms_V : float or None, V
        RMS residual of the Hertz onset fit (None for the threshold method).
    n_fit : int
        Samples in the fit.
    coefficients : tuple of float
        Fitted coefficients of the onset terms (V per sample^power).
    sample_interval_s : float, s
    """

    time_s: float | None
    method: str
    ok: bool
    reason: str | None = None
    threshold_time_s: float | None = None
    threshold_V: float | None = None
    baseline_V: float | None = None
    noise_V: float | None = None
    peak_V: float | None = None
    residual_rms_V: float | None = None
    n_fit: int = 0
    coefficients: tuple = ()
    sample_interval_s: float = float("nan")

    @property
    def lag_samples(self) -> float | None:
        """Threshold crossing minus impact moment, in samples (the trigger's delay); None if unknown."""
        if self.time_s is None or self.threshold_time_s is None:
            return None
        return (self.threshold_time_s - self.time_s) / self.sample_interval_s

    @property
    def fit_quality(self) -> float | None:
        """Fit residual RMS over the pre-impact noise (about 1 for a good fit); None if unknown."""
        if self.residual_rms_V is None or not self.noise_V:
            return None
        return self.residual_rms_V / self.noise_V


def _crossing(t, y, level, start=0):
    """First index k >= max(start, 1) with y[k] >= level > y[k-1] and the interpolated crossing time."""
    above = y[start:] >= level
    idx = np.flatnonzero(above)
    if idx.size == 0:
        return None, None
    k = int(idx[0]) + start
    if k == 0:
        return 0, float(t[0])
    y0, y1 = y[k - 1], y[k]
    if not np.isfinite(y1):
        return k, float(t[k - 1] + (t[k] - t[k - 1]) * 0.5)
    frac = (level - y0) / (y1 - y0) if y1 != y0 else 0.0
    return k, float(t[k - 1] + frac * (t[k] - t[k - 1]))


def find_impact(shot: Shot, *, method: str = "hertz", polarity: int = 1, threshold: float | None = None,
                fit_fraction: float = 0.8, terms=HERTZ_TERMS, search_samples: float = 3.0,
                min_pre_samples: int = 20, channel: str | None = None) -> ImpactEstimate:
    """Find the impact moment of a shot on its own time axis from the trigger (sensor bead) channel.

    Parameters
    ----------
    shot : Shot
        The shot; its trigger channel (``shot.meta.trigger_channel``, or `channel`) is used.
    method : {"hertz", "threshold"}
        ``"hertz"`` (default) fits the Hertzian onset; ``"threshold"`` returns the first upward
        crossing of the threshold level, linearly interpolated between samples (what the recorder
        calls its trigger instant; it lags the impact by the time the force needs to reach the level).
    polarity : {1, -1}
        Sign of the trigger voltage under compression (``[trigger] polarity``).
    threshold : float, optional, V
        Level on ``polarity * trigger`` (absolute volts, like the recorder's trigger level).  Default:
        the baseline plus 10 % of the peak height.
    fit_fraction : float
        The Hertz fit uses the rising edge up to this fraction of the peak height (0 < f <= 1).
    terms : sequence of float
        Powers of ``tau = t - t0`` in the onset model (default :data:`HERTZ_TERMS`; the first should be
        1.5).
    search_samples : float
        Half-width, in samples, of the search for t0 around the two-level initial guess.
    min_pre_samples : int
        Samples needed before the impact to measure the baseline and noise; fewer means the trigger
        lies at the record's edge and the shot is not ok.
    channel : str, optional
        Channel to use instead of the shot's trigger channel.

    Returns
    -------
    ImpactEstimate
        ``ok`` False with a ``reason`` when no impact is found (never raises for a bad signal).

    Raises
    ------
    ValueError
        For an unknown `method`, a `polarity` other than +-1 or a bad `fit_fraction`.
    KeyError
        When the trigger channel is not in the shot.

    Notes
    -----
    Near first contact the striker-bead force is Hertzian, ``F = beta delta^{3/2}`` with compression
    ``delta = v0 tau - ...``: it rises as ``tau^{3/2}``; the striker's deceleration corrects it by a
    ``tau^4`` term, and the bead 1-2 contact (whose compression grows as ``tau^{7/2}``) adds
    ``tau^{21/4}``.  The sensor reads the mean of both forces, so the model is

        y(t) = b + sum_j c_j [t - t0]_+^{p_j},   p = (3/2, 4, 21/4),

    with the baseline ``b`` measured before the impact, the ``c_j`` linear and ``t0`` found by a
    grid search (1/5 sample) refined with Brent's method.  The model holds on the rising edge
    (``fit_fraction`` 0.8 of the peak by default).  On the synthetic default (4 V peak, 5 mV noise,
    1 MHz) the error is about 0.04 sample RMS, where the threshold crossing lags by 4-6 samples
    (numbers in benchmarks/README.md, ``## stitch``).

    Examples
    --------
    >>> import numpy as np
    >>> from ldvkit.shot import Shot
    >>> t = np.arange(-100, 100) * 1e-6
    >>> y = 4.0 * np.clip((t - 0.3e-6) / 30e-6, 0, None) ** 1.5
    >>> shot = Shot(t, {"ldv": np.zeros_like(t), "trigger": y}, meta={"trigger_channel": "trigger"})
    >>> est = find_impact(shot)
    >>> round(est.time_s * 1e6, 3)
    0.3
    """
    if method not in METHODS:
        raise ValueError(f"Unknown method: {method!r}; use one of {list(METHODS)}")
    if polarity not in (1, -1):
        raise ValueError(f"polarity = {polarity!r}: expected 1 or -1")
    if not 0.0 < fit_fraction <= 1.0:
        raise ValueError(f"fit_fraction = {fit_fraction!r}: expected 0 < fit_fraction <= 1")
    y_raw = shot.channel(channel, "trigger") if channel is not None else shot.trigger
    t = shot.time
    dt = shot.sample_interval
    y = polarity * np.asarray(y_raw, dtype=np.float64)
    fail = dict(method=method, ok=False, sample_interval_s=dt)
    n = y.size
    if n < 2 * min_pre_samples:
        return ImpactEstimate(None, reason=f"no impact found: record has only {n} samples", **fail)
    if np.isnan(y).any():
        return ImpactEstimate(None, reason="no impact found: trigger channel holds NaN samples", **fail)
    finite = np.isfinite(y)
    k_pk = int(np.argmax(y))
    peak = float(y[k_pk]) if np.isfinite(y[k_pk]) else float(np.max(y[finite]))
    # rough baseline from the record's start (the pre-trigger part), well before the peak
    m0 = max(3, min(n // 10, 50, k_pk // 4))
    b0 = float(np.median(y[:m0]))
    height = peak - b0
    noise0 = float(1.4826 * np.median(np.abs(y[:m0] - b0)))
    if not height > max(10.0 * noise0, 0.0) or height <= 0:
        return ImpactEstimate(None, reason=f"no impact found: trigger peak {peak + 0:.3g} V is not above the "
                                           f"noise ({noise0:.2g} V) of the record's start", **fail)
    level = b0 + 0.1 * height if threshold is None else float(threshold)
    k, t_c = _crossing(t, y, level)
    if k is None:
        return ImpactEstimate(None, threshold_V=level, reason=f"no impact found: trigger never reaches the "
                                                             f"threshold {level:.3g} V (peak {peak:.3g} V)",
                              **fail)
    if k < min_pre_samples:
        return ImpactEstimate(None, threshold_V=level, threshold_time_s=t_c,
                              reason=f"{_EDGE}: it crosses {level:.3g} V at sample {k} "
                                     f"(t = {t_c:.6g} s), fewer than {min_pre_samples} samples after the "
                                     f"record's start", **fail)
    if method == "threshold":
        pre = y[: max(k - 3, 1)]
        return ImpactEstimate(t_c, method, True, None, t_c, level, float(np.mean(pre)),
                              float(np.std(pre, ddof=1)) if pre.size > 1 else None, height,
                              sample_interval_s=dt)

    # --- Hertz onset fit -----------------------------------------------------------------------
    # two-level initial guess: for y = A tau^1.5, tau(40 %) / tau(10 %) = 4^(2/3)
    _, t10 = _crossing(t, y, b0 + 0.1 * height)
    _, t40 = _crossing(t, y, b0 + 0.4 * height)
    t0g = t10 - (t40 - t10) / (4.0 ** (2.0 / 3.0) - 1.0)
    pre_mask = t < t0g - (search_samples + 1.0) * dt
    n_pre = int(np.count_nonzero(pre_mask))
    if n_pre < min_pre_samples:
        return ImpactEstimate(None, threshold_V=level, threshold_time_s=t_c,
                              reason=f"{_EDGE}: only {n_pre} samples before the impact "
                                     f"(near t = {t0g:.6g} s; need {min_pre_samples} for the baseline)", **fail)
    pre = y[pre_mask]
    b = float(np.mean(pre))
    sigma = float(np.std(pre, ddof=1))
    height = peak - b
    i_lo = int(np.searchsorted(t, t0g - (search_samples + 2.0) * dt))
    k_end, _ = _crossing(t, y, b + fit_fraction * height, start=i_lo)
    k_end = min(k_end if k_end is not None else k_pk, k_pk)
    seg = slice(i_lo, k_end + 1)
    ts = t[seg]
    ys = y[seg] - b
    good = np.isfinite(ys)
    ts, ys = ts[good], ys[good]
    powers = np.asarray(terms, dtype=float)
    n_rise = int(np.count_nonzero(ts > t0g))
    if n_rise < powers.size + 2:
        return ImpactEstimate(None, threshold_V=level, threshold_time_s=t_c, baseline_V=b, noise_V=sigma,
                              peak_V=height, reason=f"no impact found: only {n_rise} samples on the rising edge "
                                                    f"for the Hertz fit (use method='threshold')", **fail)
    scale = max(float(ts[-1] - t0g), dt)

    def design(t0):
        tau = np.clip((ts - t0) / scale, 0.0, None)
        return tau[..., None] ** powers

    def rss(t0):
        X = design(t0)
        c, *_ = np.linalg.lstsq(X, ys, rcond=None)
        r = ys - X @ c
        return float(r @ r), c

    grid = t0g + np.linspace(-search_samples, search_samples, int(round(5 * search_samples)) + 1) * dt
    X = np.clip((ts[None, :] - grid[:, None]) / scale, 0.0, None)[..., None] ** powers   # (G, n, q)
    G = np.einsum("gni,gnj->gij", X, X)
    rhs = np.einsum("gni,n->gi", X, ys)
    with np.errstate(all="ignore"):
        try:
            c_all = np.linalg.solve(G + 1e-14 * np.eye(powers.size), rhs[..., None])[..., 0]
        except np.linalg.LinAlgError:
            c_all = np.full(rhs.shape, np.nan)
    res_all = ys[None, :] - np.einsum("gni,gi->gn", X, c_all)
    r_all = np.sum(res_all ** 2, axis=1)
    r_all[~np.isfinite(r_all)] = np.inf
    j = int(np.argmin(r_all))
    if j == 0 or j == grid.size - 1:
        return ImpactEstimate(None, threshold_V=level, threshold_time_s=t_c, baseline_V=b, noise_V=sigma,
                              peak_V=height, reason=f"no impact found: the Hertz onset fit ran to the edge of its "
                                                    f"+-{search_samples} sample search near t = {t0g:.6g} s",
                              **fail)
    # refine in samples from the best grid point: the bounded search's tolerance grows with |x|
    # (sqrt(eps) |x|), which on an absolute time axis (t ~ 1e3 s) would exceed the bracket itself
    tj = float(grid[j])
    opt = optimize.minimize_scalar(lambda x: rss(tj + x * dt)[0],
                                   bounds=((grid[j - 1] - tj) / dt, (grid[j + 1] - tj) / dt), method="bounded",
                                   options={"xatol": 1e-4})
    t0 = tj + float(opt.x) * dt
    r2, c = rss(t0)
    if not c[0] > 0:
        return ImpactEstimate(None, threshold_V=level, threshold_time_s=t_c, baseline_V=b, noise_V=sigma,
                              peak_V=height, reason="no impact found: the onset fit gives a non-positive "
                                                    "tau^1.5 coefficient (not a Hertzian rise)", **fail)
    coef = tuple(float(ci / (scale / dt) ** p) for ci, p in zip(c, powers))
    return ImpactEstimate(t0, method, True, None, t_c, level, b, sigma, height,
                          math.sqrt(r2 / ts.size), int(ts.size), coef, dt)


# ---------------------------------------------------------------------------------------------------
# conversion
# ---------------------------------------------------------------------------------------------------
_VOLT_UNITS = {"V": 1.0, "mV": 1e-3}
_VEL_UNITS = {"m/s": 1.0, "mm/s": 1e-3}


def to_velocity(shot: Shot, *, scale_m_s_per_V: float | None = None, angle_deg: float | None = None) -> Shot:
    """Convert the LDV channel to particle velocity along the chain, in place.

    Two steps, each logged: the decoder scale (V -> m/s along the beam; skipped for a channel already
    in m/s), then the beam-angle cosine correction (velocity = measured / cos(angle)).

    Parameters
    ----------
    shot : Shot
        Modified in place; its LDV channel becomes m/s.
    scale_m_s_per_V : float, optional, (m/s)/V
        Decoder sensitivity (default ``shot.meta.scale_m_s_per_V``).
    angle_deg : float, optional, degrees
        Beam angle to the chain axis (default ``shot.meta.angle_deg``), 0 <= angle < 90.

    Returns
    -------
    Shot
        ``shot`` itself.

    Raises
    ------
    ValueError
        When the scale or angle is unknown or invalid, or the LDV unit is not V, mV, m/s or mm/s.
    """
    name = shot.meta.ldv_channel
    data = shot.ldv
    unit = shot.units.get(name, "V")
    scale = shot.meta.scale_m_s_per_V if scale_m_s_per_V is None else scale_m_s_per_V
    angle = shot.meta.angle_deg if angle_deg is None else angle_deg
    if angle is None or not (0.0 <= float(angle) < 90.0):
        raise ValueError(f"{shot.label}: beam angle {angle!r} deg: expected 0 <= angle < 90 "
                         f"(set [ldv] angle_deg or the file's angle_deg)")
    if unit in _VOLT_UNITS:
        if scale is None or not (math.isfinite(float(scale)) and float(scale) > 0):
            raise ValueError(f"{shot.label}: decoder scale {scale!r} (m/s)/V: expected a positive number "
                             f"(set [ldv] scale_m_s_per_V or the file's scale_m_s_per_V)")
        factor = _VOLT_UNITS[unit] * float(scale)
        v = data * factor
        step1 = f"LDV {name}: decoder scale x {float(scale):.6g} (m/s)/V ({unit} -> m/s along the beam)"
    elif unit in _VEL_UNITS:
        v = data * _VEL_UNITS[unit]
        step1 = f"LDV {name}: already a velocity ({unit}), no decoder scale"
    else:
        raise ValueError(f"{shot.label}: LDV channel {name!r} has unit {unit!r}; expected one of "
                         f"{sorted(_VOLT_UNITS) + sorted(_VEL_UNITS)}")
    c = math.cos(math.radians(float(angle)))
    v = v / c
    shot.channels[name] = v
    shot.units[name] = "m/s"
    shot.log(step1)
    shot.log(f"LDV {name}: cosine correction / cos({float(angle):.6g} deg) = x {1.0 / c:.6g} "
             f"(beam -> chain axis)")
    return shot


def remove_baseline(shot: Shot, t_end: float, *, t_start: float | None = None, channel: str | None = None) -> Shot:
    """Subtract the mean of a channel over ``[t_start, t_end)`` (own time axis), in place.

    Parameters
    ----------
    shot : Shot
    t_end : float, s
        End of the baseline window (before the impact).
    t_start : float, optional, s
        Start of the window (default the record's start).
    channel : str, optional
        Default the LDV channel.

    Returns
    -------
    Shot
        ``shot`` itself.

    Raises
    ------
    ValueError
        When the window holds fewer than 2 finite samples.
    """
    name = shot.meta.ldv_channel if channel is None else channel
    data = shot.channel(name, "baseline")
    t = shot.time
    lo = t[0] if t_start is None else t_start
    sel = (t >= lo) & (t < t_end)
    vals = data[sel]
    vals = vals[np.isfinite(vals)]
    if vals.size < 2:
        raise ValueError(f"{shot.label}: baseline window [{lo:.6g}, {t_end:.6g}) s holds {vals.size} finite "
                         f"samples; need at least 2 before the impact")
    mean = float(np.mean(vals))
    shot.channels[name] = data - mean
    shot.log(f"{name}: removed pre-impact baseline {mean:.6g} {shot.units.get(name, '')} "
             f"(mean over {vals.size} samples, t in [{lo:.6g}, {t_end:.6g}) s)")
    return shot


# ---------------------------------------------------------------------------------------------------
# band-limited interpolation
# ---------------------------------------------------------------------------------------------------
def resample(y, t0: float, dt: float, t_out, *, half_width: int = _HALF_WIDTH, beta: float = _KAISER_BETA,
             cutoff: float | None = None):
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
        i0 = np.floor(xi).astype(np.int64)
        pos = (xi - i0) * _PHASES
        ip = np.minimum(pos.astype(np.int64), _PHASES - 1)
        a = (pos - ip)[:, None]
        h = table[ip]
        h += a * (table[ip + 1] - h)
        # windows of 2 hw samples (edge-padded), row j starting at sample i0[j] - hw + 1
        ypad = np.concatenate([np.full(hw, yy[0]), yy, np.full(hw, yy[-1])])
        win = np.lib.stride_tricks.sliding_window_view(ypad, 2 * hw)
        vals = win[i0 + 1]
        out[inside] = np.einsum("ij,ij->i", h, vals)
    return out.reshape(shape).astype(out_dtype, copy=False)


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
        w = special.i0(beta * np.sqrt(np.clip(1.0 - (d / hw) ** 2, 0.0, None))) / special.i0(beta)
        tab = cutoff * np.sinc(cutoff * d) * w
        tab /= tab.sum(axis=1, keepdims=True)
        tab.setflags(write=False)
        _TABLES[key] = tab
    return tab


def align_shot(shot: Shot, t_impact: float, t_grid, *, delay_s: float = 0.0, time_scale: float = 1.0,
               amplitude_scale: float = 1.0) -> Shot:
    """Put a shot on a common time grid with t = 0 at its impact, in place.

    The LDV channel is sampled at own-axis times ``t_impact + delay_s + t * time_scale`` (the decoder
    delay removed), other channels at ``t_impact + t * time_scale``, by :func:`resample`.  The LDV
    channel is multiplied by `amplitude_scale` (the Hertz rescaling of :mod:`ldvkit.stitch` uses
    ``time_scale = (v_nom / v0)^(1/5)``, ``amplitude_scale = v_nom / v0``).

    Parameters
    ----------
    shot : Shot
        Modified in place: its time axis becomes `t_grid`.
    t_impact : float, s
        Impact moment on the shot's own axis (:func:`find_impact`).
    t_grid : array_like, s
        Common grid, t = 0 at the impact.
    delay_s : float, s
        Decoder group delay to remove from the LDV channel (``[ldv] delay_s``).
    time_scale, amplitude_scale : float

    Returns
    -------
    Shot
        ``shot`` itself; samples outside the record become NaN.
    """
    t_grid = np.asarray(t_grid, dtype=np.float64)
    t0, dt = shot.t0, shot.sample_interval
    ldv = shot.meta.ldv_channel
    chans = {}
    for name, data in shot.channels.items():
        off = delay_s if name == ldv else 0.0
        val = resample(data, t0, dt, t_impact + off + t_grid * time_scale)
        if name == ldv and amplitude_scale != 1.0:
            val = val * amplitude_scale
        chans[name] = val
    shot.replace_data(t_grid.copy(), chans, dict(shot.units))
    msg = (f"aligned: t = 0 at the impact {t_impact:.9g} s (own axis); Kaiser-windowed sinc interpolation "
           f"({_HALF_WIDTH} taps each side) onto {t_grid.size} samples from {t_grid[0]:.6g} s, dt {_grid_dt(t_grid):.6g} s")
    if delay_s:
        msg += f"; LDV decoder delay {delay_s:.6g} s removed"
    if time_scale != 1.0 or amplitude_scale != 1.0:
        msg += f"; Hertz rescaling t x {1.0 / time_scale:.6g}, v x {amplitude_scale:.6g}"
    shot.log(msg)
    return shot


def _grid_dt(t):
    return float((t[-1] - t[0]) / (t.size - 1)) if t.size > 1 else float("nan")


# ---------------------------------------------------------------------------------------------------
# cross-correlation
# ---------------------------------------------------------------------------------------------------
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
        parabolic peak interpolation; 1 gives the plain parabolic interpolation of
        ``scipy.signal.correlate``.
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
        c = signal.correlate(b, a, mode="full")
        lags = signal.correlation_lags(n, n, mode="full").astype(float)
    else:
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
        y0, y1, y2 = c[j - 1], c[j], c[j + 1]
        den = y0 - 2 * y1 + y2
        if den < 0:
            lag += 0.5 * (y0 - y2) / den * (lags[1] - lags[0])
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


# ---------------------------------------------------------------------------------------------------
# whole shot sets
# ---------------------------------------------------------------------------------------------------
@dataclass
class Processed:
    """Aligned, velocity-converted shots of one experiment, with a record of every input shot.

    Attributes
    ----------
    shots : list of Shot
        The ok shots, aligned (t = 0 at the impact) on the common grid `t`, LDV channel in m/s
        (decoder scale, cosine correction, baseline and decoder delay removed).
    records : list of dict
        One per input shot and one per ``shotset.errors`` entry, in input order, with keys ``file,
        particle, repetition, status ("ok"|"rejected"), reason, impact_time_s, striker_velocity_m_s``
        and extras: ``method``, ``threshold_time_s`` (the plain trigger instant), ``impact_offset_samples``
        (threshold instant minus impact, samples), ``xcorr_lag_samples`` (lag against the other
        repetitions of the particle, samples; None when not checked), ``fit_residual_V``, ``flags``.
    missing : dict of int to list of int
        ``{particle: [repetitions without an ok shot]}`` for particles between the first and last
        one listed (every repetition for a particle absent altogether).
    t : ndarray, s
        The common time grid (t = 0 at the impact).
    experiment : Experiment or None
    folder : str or None
    options : dict
        The options :func:`process` ran with.
    sources : list of Shot
        For each of `shots`, the same shot before alignment (own time axis, LDV in m/s, baseline
        removed): :mod:`ldvkit.stitch` resamples these once, Hertz rescaling included.
    impact_times_s : list of float
        Impact moment of each of `shots` on its own axis.
    delay_s : float
        Decoder delay removed from the LDV channel, s.
    ignored_files : list of str
    """

    shots: list
    records: list
    missing: dict
    t: np.ndarray
    experiment: object = None
    folder: str | None = None
    options: dict = field(default_factory=dict)
    sources: list = field(default_factory=list)
    impact_times_s: list = field(default_factory=list)
    delay_s: float = 0.0
    ignored_files: list = field(default_factory=list)

    @property
    def ok(self) -> list:
        """Records of the ok shots."""
        return [r for r in self.records if r["status"] == "ok"]

    @property
    def rejected(self) -> list:
        """Records of the rejected shots (and unreadable files)."""
        return [r for r in self.records if r["status"] != "ok"]

    def __len__(self) -> int:
        return len(self.shots)

    def __repr__(self) -> str:
        return (f"Processed({len(self.shots)} ok of {len(self.records)} records, {self.t.size} samples from "
                f"{self.t[0] if self.t.size else float('nan'):.3g} s, missing {self.missing})")


def _record(shot, **kw):
    m = shot.meta
    rec = {"file": m.source, "particle": m.particle, "repetition": m.repetition, "status": "ok", "reason": None,
           "impact_time_s": None,
           "striker_velocity_m_s": None if m.striker_velocity_m_s is None else float(m.striker_velocity_m_s),
           "method": None, "threshold_time_s": None, "impact_offset_samples": None, "xcorr_lag_samples": None,
           "fit_residual_V": None, "flags": []}
    rec.update(kw)
    return rec


def _first_stage(shot: Shot, opts: dict):
    """Impact detection and conversion of one shot: (record, converted shot or None)."""
    rec = _record(shot, method=opts["method"])
    v0 = shot.meta.striker_velocity_m_s
    if v0 is None:
        rec["flags"].append("v0 unknown")
    elif not (math.isfinite(v0) and v0 > 0):
        rec["flags"].append("v0 unknown")
        rec["striker_velocity_m_s"] = None
    if shot.meta.particle is None or shot.meta.repetition is None:
        rec.update(status="rejected", reason="no particle/repetition number for this shot")
        return rec, None
    exp = opts["experiment"]
    if exp is not None and not 1 <= shot.meta.particle <= exp.chain.n_beads:
        rec.update(status="rejected", reason=f"particle {shot.meta.particle} is not in the chain of "
                                             f"{exp.chain.n_beads} beads ({exp.source or 'experiment.toml'})")
        return rec, None
    try:
        est = find_impact(shot, method=opts["method"], polarity=opts["polarity"], threshold=opts["threshold"])
    except KeyError as e:
        rec.update(status="rejected", reason=f"missing channel: {e.args[0] if e.args else e}")
        return rec, None
    rec["threshold_time_s"] = est.threshold_time_s
    if not est.ok:
        rec.update(status="rejected", reason=est.reason)
        return rec, None
    rec["impact_time_s"] = float(est.time_s)
    lag = est.lag_samples
    rec["impact_offset_samples"] = None if lag is None else float(lag)
    rec["fit_residual_V"] = est.residual_rms_V
    q = est.fit_quality
    if q is not None and q > 3.0:
        rec["flags"].append(f"Hertz fit residual {q:.1f} x the trigger noise")
    try:
        ldv = shot.ldv
    except KeyError as e:
        rec.update(status="rejected", reason=f"missing channel: {e.args[0] if e.args else e}")
        return rec, None
    n_inf = int(np.count_nonzero(np.isinf(ldv)))
    if n_inf:
        first = float(shot.time[np.flatnonzero(np.isinf(ldv))[0]])
        rec.update(status="rejected", reason=f"saturated LDV: {n_inf} samples over range (first at t = {first:.6g} s)")
        return rec, None
    if np.isnan(ldv).any():
        rec.update(status="rejected", reason="LDV channel holds NaN samples")
        return rec, None
    if ldv.size and np.min(ldv) == np.max(ldv):
        rec.update(status="rejected", reason=f"LDV channel is constant ({float(ldv[0]):.6g}): no signal")
        return rec, None
    n_pre = int(np.count_nonzero(shot.time < est.time_s - 2 * shot.sample_interval))
    noise = float(np.std(ldv[:n_pre])) if n_pre > 2 else 0.0
    run = _flat_extreme(ldv, noise)
    if run is not None and not run[3]:
        rec["flags"].append(f"possible LDV clipping: flat top of {run[0]} samples at {run[1]:.6g} "
                            f"{shot.units.get(shot.meta.ldv_channel, '')}, within 3 noise sigma of the pulse shape")
    elif run is not None:
        rec.update(status="rejected", reason=f"saturated LDV: flat top of {run[0]} samples at {run[1]:.6g} "
                                             f"{shot.units.get(shot.meta.ldv_channel, '')} (clipped at the "
                                             f"recorder's range, first at t = {float(shot.time[run[2]]):.6g} s)")
        return rec, None
    # edges: the window (with room for the Hertz time rescaling and the kernel) must lie in the record
    t_imp = est.time_s
    dt = shot.sample_interval
    delay = opts["delay_s"]
    tw = opts["t_window"]
    if tw is not None:
        s_max = opts["time_scale_max"]
        need_lo = t_imp + delay + tw[0] * (s_max if tw[0] < 0 else 1.0)
        need_hi = t_imp + delay + tw[1] * (s_max if tw[1] > 0 else 1.0)
        if need_lo < shot.time[0] or need_hi > shot.time[-1]:
            rec.update(status="rejected",
                       reason=f"{_EDGE}: the window {tw[0]:.6g}..{tw[1]:.6g} s from the impact "
                              f"needs own-axis times {need_lo:.6g}..{need_hi:.6g} s; the record spans "
                              f"{shot.time[0]:.6g}..{shot.time[-1]:.6g} s")
            return rec, None
    conv = shot.copy()
    conv.log(f"impact at t = {t_imp:.9g} s on the own axis ({est.method}"
             + (f" onset fit, residual {est.residual_rms_V:.3g} V" if est.residual_rms_V is not None else " crossing")
             + (f", trigger crossing {est.lag_samples:.3f} samples later)" if est.lag_samples is not None else ")"))
    exp = opts["experiment"]
    scale = conv.meta.scale_m_s_per_V
    angle = conv.meta.angle_deg
    if exp is not None:
        if scale is None:
            scale = exp.ldv.scale_m_s_per_V
        elif not math.isclose(scale, exp.ldv.scale_m_s_per_V, rel_tol=1e-9):
            rec["flags"].append(f"file's decoder scale {scale:g} (m/s)/V differs from experiment.toml's "
                                f"{exp.ldv.scale_m_s_per_V:g}: the file's is used")
        if angle is None:
            angle = exp.ldv.angle_deg
        elif not math.isclose(angle, exp.ldv.angle_deg, rel_tol=1e-9):
            rec["flags"].append(f"file's beam angle {angle:g} deg differs from experiment.toml's "
                                f"{exp.ldv.angle_deg:g}: the file's is used")
    try:
        to_velocity(conv, scale_m_s_per_V=scale, angle_deg=angle)
        remove_baseline(conv, t_imp + min(delay, 0.0) - 2 * dt)
    except ValueError as e:
        rec.update(status="rejected", reason=str(e))
        return rec, None
    return rec, conv


def _flat_extreme(x, noise: float, min_run: int = 4, flank: int = 6):
    """(length, value, first index, clipped) of the longest flat top at the record's extreme, or None.

    A candidate is a run of >= `min_run` consecutive samples equal to the record's maximum (or
    minimum).  Such runs also happen by chance at a slow, quantized peak, so the run counts as clipped
    only when a parabola fitted to the `flank` samples on each side rises above the run by more than
    3 x `noise` (the pulse would have gone beyond the rail); otherwise ``clipped`` is False (a
    possible, harmless clip: within the noise).
    """
    best = None
    for sign in (1.0, -1.0):
        y = sign * x
        val = np.max(y)
        hit = np.flatnonzero(y == val)
        if hit.size < min_run:
            continue
        breaks = np.flatnonzero(np.diff(hit) != 1)
        starts = np.concatenate([[0], breaks + 1])
        ends = np.concatenate([breaks, [hit.size - 1]])
        for a, b in zip(hit[starts], hit[ends]):
            length = int(b - a + 1)
            if length < min_run:
                continue
            lo, hi = max(0, a - flank), min(y.size, b + 1 + flank)
            idx = np.r_[lo:a, b + 1:hi]
            if idx.size < 4 or a - lo < 2 or hi - b - 1 < 2:
                excess = np.inf          # at the record's edge: cannot tell, treat as clipped
            else:
                c = np.polyfit(idx - a, y[idx], 2)
                excess = float(np.max(np.polyval(c, np.arange(length))) - val)
            clipped = bool(excess > 3.0 * noise)
            if best is None or (clipped, length) > (best[3], best[0]):
                best = (length, float(sign * val), int(a), clipped)
    return best


def _chunk_first_stage(args):
    shots, opts = args
    return [_first_stage(s, opts) for s in shots]


def _missing(records, n_beads=None):
    # a particle outside the chain (rejected with its reason) does not stretch the range
    parts = sorted({r["particle"] for r in records if r["particle"] is not None
                    and (n_beads is None or 1 <= r["particle"] <= n_beads)})
    reps = sorted({r["repetition"] for r in records if r["repetition"] is not None})
    have: dict = {}
    for r in records:
        if r["status"] == "ok":
            have.setdefault(r["particle"], set()).add(r["repetition"])
    out = {}
    if parts:
        for p in range(parts[0], parts[-1] + 1):
            gap = [q for q in reps if q not in have.get(p, set())]
            if gap:
                out[p] = gap
    return out


#: Default common window from the impact, s: the leading pulse and its wall reflection in the paper's chains.
DEFAULT_WINDOW = (-0.1e-3, 1.5e-3)


def process(shotset, *, method: str = "hertz", t_window="auto", dt: float | None = None,
            tolerance_samples: float = 2.0, xcorr_check: bool = True, progress: bool = False, jobs: int = 1,
            polarity: int | None = None, threshold: float | None = None, v0_nominal: float | None = None) -> Processed:
    """Find every shot's impact, convert the LDV channel to velocity and align the shots on one grid.

    Parameters
    ----------
    shotset : ShotSet or sequence of Shot
        The raw shots (own time axes, volts); ``shotset.experiment`` supplies the decoder scale, beam
        angle, ``delay_s`` and trigger polarity where a shot's metadata lacks them.
    method : {"hertz", "threshold"}
        Impact detection (:func:`find_impact`).
    t_window : "auto", (float, float) or None, s
        Common grid range from the impact.  None: the largest window every ok shot covers.
        ``"auto"`` (default): :data:`DEFAULT_WINDOW` (-0.1..1.5 ms), or, when no shot's record covers
        it (an instrument set to a shorter record or pre-trigger), the largest window every ok shot
        covers; ``Processed.options["window_fallback"]`` then says so.
    dt : float, optional, s
        Grid step (default: the median sample interval of the shots).
    tolerance_samples : float, samples
        A shot whose cross-correlation lag against the median of its particle's other repetitions
        exceeds this is rejected (needs 3 or more ok repetitions; with 2 the disagreement is flagged).
        The traces are Hertz-rescaled to the nominal v0 before correlating, so v0 scatter does not
        count; on the synthetic default the lags are ~0.03 sample RMS.  The default, 2 samples, leaves
        room for what synthetic data lacks (a v0 known to ~0.5 %, i.e. ~1 sample of time scale at
        1 ms, dissipation) while catching gross misalignments.
    xcorr_check : bool
        Run that check.
    progress : bool
        Show a tqdm bar over the shots.
    jobs : int
        Worker processes for impact detection and conversion (1: in this process).
    polarity : {1, -1}, optional
        Trigger polarity (default ``experiment.trigger.polarity``, else 1).
    threshold : float, optional, V
        Trigger level (see :func:`find_impact`).
    v0_nominal : float, optional, m/s
        Nominal striker velocity, used only to leave room in the record for the Hertz time rescaling
        of :func:`ldvkit.stitch.stitch` (default ``experiment.striker.velocity_m_s``).

    Returns
    -------
    Processed

    Raises
    ------
    ValueError
        For an unknown method, a bad window or grid step, or when no shot is ok and ``t_window`` is
        None (no grid; the reasons are in the message).  With a window and no ok shot, a Processed
        without shots is returned (its records say why).

    Notes
    -----
    The records' reasons: ``no particle/repetition number``, ``particle ... is not in the chain``,
    ``missing channel``, ``no impact found:
    ...``, ``trigger at the record's edge: ...``, ``saturated LDV: ...`` (over-range +-inf samples, or a
    clipped flat top: 4 or more consecutive samples at the record's extreme value where the flanks'
    parabola rises more than 3 noise sigma above it), ``duplicate of ...``,
    ``alignment disagrees with its repetitions ...``, and ``unreadable: ...`` for ``shotset.errors``.
    Flags (kept, not rejected): ``v0 unknown`` (stitched without Hertz rescaling), a poor Hertz fit,
    metadata disagreeing with experiment.toml, two repetitions disagreeing.
    """
    if method not in METHODS:
        raise ValueError(f"Unknown method: {method!r}; use one of {list(METHODS)}")
    auto = isinstance(t_window, str)
    if auto:
        if t_window != "auto":
            raise ValueError(f"t_window = {t_window!r}: expected 'auto', None or (t_min, t_max) in s")
        t_window = DEFAULT_WINDOW
    if t_window is not None:
        t_window = (float(t_window[0]), float(t_window[1]))
        if not t_window[0] < t_window[1]:
            raise ValueError(f"t_window = {t_window}: expected (t_min, t_max) with t_min < t_max")
    if dt is not None and not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt = {dt!r}: expected a positive grid step in s")
    if not tolerance_samples > 0:
        raise ValueError(f"tolerance_samples = {tolerance_samples!r}: expected > 0")
    if isinstance(shotset, ShotSet):
        shots, exp, folder = list(shotset.shots), shotset.experiment, shotset.folder
        errors, ignored = list(shotset.errors), list(shotset.ignored_files)
    else:
        shots, exp, folder, errors, ignored = list(shotset), None, None, [], []
    if polarity is None:
        polarity = exp.trigger.polarity if exp is not None else 1
    delay = float(exp.ldv.delay_s) if exp is not None else 0.0
    if v0_nominal is None and exp is not None:
        v0_nominal = exp.striker.velocity_m_s
    v0s = [s.meta.striker_velocity_m_s for s in shots if s.meta.striker_velocity_m_s]
    s_max = 1.0
    if v0_nominal and v0s:
        s_max = max(1.0, (v0_nominal / min(v0s)) ** 0.2)
    opts = dict(method=method, polarity=polarity, threshold=threshold, delay_s=delay, t_window=t_window,
                time_scale_max=s_max, experiment=exp)

    results = _run_first_stage(shots, opts, progress=progress, jobs=jobs)
    fallback = False
    if (auto and not any(r["status"] == "ok" for r, _ in results)
            and any((r["reason"] or "").startswith(_EDGE) for r, _ in results)):
        # no record covers the default window: align on the largest window every shot covers
        retry = _run_first_stage(shots, {**opts, "t_window": None}, progress=progress, jobs=jobs)
        if any(r["status"] == "ok" for r, _ in retry):
            results, t_window, fallback = retry, None, True
    records = [r for r, _ in results]
    # duplicates: the first ok shot of a (particle, repetition) wins
    seen = {}
    for rec, conv in results:
        if rec["status"] != "ok":
            continue
        key = (rec["particle"], rec["repetition"])
        if key in seen:
            rec.update(status="rejected", reason=f"duplicate of particle {key[0]} repetition {key[1]} "
                                                 f"(also given by {seen[key]})")
        else:
            seen[key] = rec["file"]
    ok = [(rec, conv) for rec, conv in results if rec["status"] == "ok"]
    if not ok and (t_window is None or not shots):
        lines = "; ".join(f"{r['file']}: {r['reason']}" for r in records[:10])
        raise ValueError(f"no shot could be aligned ({len(records)} shots) and t_window=None leaves no grid: {lines}")
    # grid
    if dt is None:
        dt = float(np.median([c.sample_interval for _, c in ok] if ok else [s.sample_interval for s in shots]))
    if t_window is None:
        lo = max(c.time[0] - r["impact_time_s"] - delay for r, c in ok)
        hi = min((c.time[-1] - r["impact_time_s"] - delay) / s_max for r, c in ok)
        t_window = (lo, hi)
    k0 = math.ceil(t_window[0] / dt - 1e-6)
    k1 = math.floor(t_window[1] / dt + 1e-6)
    if k1 <= k0:
        raise ValueError(f"t_window {t_window} holds no sample of step {dt:g} s")
    t = np.arange(k0, k1 + 1) * dt
    aligned = []
    for rec, conv in ok:
        a = conv.copy()
        align_shot(a, rec["impact_time_s"], t, delay_s=delay)
        aligned.append(a)
    # cross-correlation check between repetitions of one particle
    if xcorr_check:
        _xcorr_check(ok, aligned, t, delay, v0_nominal, tolerance_samples)
    keep = [i for i, (rec, _) in enumerate(ok) if rec["status"] == "ok"]
    for rec in records:
        rec["flags"] = list(rec["flags"])
    for file, reason in errors:
        records.append({"file": file, "particle": None, "repetition": None, "status": "rejected",
                        "reason": f"unreadable: {reason}", "impact_time_s": None, "striker_velocity_m_s": None,
                        "method": None, "threshold_time_s": None, "impact_offset_samples": None,
                        "xcorr_lag_samples": None, "fit_residual_V": None, "flags": []})
    options = dict(method=method, t_window=tuple(float(x) for x in t_window), dt=dt,
                   tolerance_samples=tolerance_samples, xcorr_check=xcorr_check, polarity=polarity,
                   threshold=threshold, delay_s=delay, window_fallback=fallback, interpolation=f"Kaiser-windowed sinc, {_HALF_WIDTH} taps "
                                                                     f"each side, beta {_KAISER_BETA}")
    return Processed([aligned[i] for i in keep], records, _missing(records, exp.chain.n_beads if exp is not None else None), t, exp, folder, options,
                     [ok[i][1] for i in keep], [ok[i][0]["impact_time_s"] for i in keep], delay, ignored)


def _run_first_stage(shots, opts, *, progress, jobs):
    jobs = int(jobs)
    if jobs < 1:
        raise ValueError(f"jobs = {jobs}: expected >= 1")
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=len(shots), desc="align", unit="shot")
    out = []
    try:
        if jobs == 1 or len(shots) < 2 * jobs:
            for s in shots:
                out.append(_first_stage(s, opts))
                if bar is not None:
                    bar.update(1)
        else:
            from concurrent.futures import ProcessPoolExecutor
            size = max(1, len(shots) // (4 * jobs))
            chunks = [(shots[i:i + size], opts) for i in range(0, len(shots), size)]
            with ProcessPoolExecutor(max_workers=jobs) as ex:
                for res in ex.map(_chunk_first_stage, chunks):
                    out.extend(res)
                    if bar is not None:
                        bar.update(len(res))
    finally:
        if bar is not None:
            bar.close()
    return out


def _xcorr_check(ok, aligned, t, delay, v0_nominal, tol):
    """Lag of each ok shot against the median of its particle's other repetitions (Hertz-rescaled)."""
    by_particle: dict = {}
    for i, (rec, _) in enumerate(ok):
        by_particle.setdefault(rec["particle"], []).append(i)
    max_lag = max(10.0, 4 * tol)
    for p, idx in by_particle.items():
        if len(idx) < 2:
            continue
        traces = []
        for i in idx:
            rec, conv = ok[i]
            v0 = rec["striker_velocity_m_s"]
            if v0 and v0_nominal:
                s = (v0_nominal / v0) ** 0.2
                tr = resample(conv.ldv, conv.t0, conv.sample_interval, rec["impact_time_s"] + delay + t * s)
                tr = tr * (v0_nominal / v0)
            else:
                tr = aligned[i].ldv
            traces.append(np.nan_to_num(tr))
        traces = np.asarray(traces)
        if len(idx) == 2:
            lag = xcorr_lag(traces[0], traces[1], max_lag=max_lag)
            for j, i in enumerate(idx):
                ok[i][0]["xcorr_lag_samples"] = float(lag if j == 1 else -lag) / 2.0 if np.isfinite(lag) else None
            if np.isfinite(lag) and abs(lag) > tol:
                for i in idx:
                    ok[i][0]["flags"].append(f"the two repetitions of particle {p} disagree by {lag:+.2f} samples "
                                             f"(tolerance {tol:g}); with two it is not known which is off")
            continue
        for j, i in enumerate(idx):
            others = np.delete(traces, j, axis=0)
            ref = np.median(others, axis=0)
            lag = xcorr_lag(ref, traces[j], max_lag=max_lag)
            rec = ok[i][0]
            rec["xcorr_lag_samples"] = float(lag) if np.isfinite(lag) else None
            if np.isfinite(lag) and abs(lag) > tol:
                rec.update(status="rejected",
                           reason=f"alignment disagrees with its repetitions by {lag:+.2f} samples "
                                  f"(cross-correlation with the median of the other {len(idx) - 1}; "
                                  f"tolerance {tol:g} samples)")

