"""Impact moment of one shot from its trigger (sensor bead) channel: :func:`find_impact`.

By default a fit of the Hertzian contact onset (force rising as ``(t - t0)^{3/2}``); the plain
threshold crossing is offered too.  Failures come back as an :class:`ImpactEstimate` with ``ok``
False, a human ``reason`` and a :class:`~ldvkit.records.ReasonCode` (never raised for a bad signal).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._deprecation import deprecated_attribute
from ..records import ReasonCode
from ..shot import Shot

__all__ = ["ImpactEstimate", "find_impact", "METHODS", "HERTZ_TERMS", "EDGE_REASON"]

#: Impact-detection methods of :func:`find_impact`.
METHODS = ("hertz", "threshold")

#: Start of the rejection reason for a shot whose record does not hold the window it needs
#: (its code is :attr:`ReasonCode.RECORD_EDGE`).
EDGE_REASON = "trigger at the record's edge"

#: Powers of ``tau = t - t0`` in the Hertz onset model of the sensor-bead force (see :func:`find_impact`).
HERTZ_TERMS = (1.5, 4.0, 5.25)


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
    fit_residual_V : float or None, V
        RMS residual of the Hertz onset fit (None for the threshold method); also readable as
        ``residual_rms_V`` (its former name).
    n_fit : int
        Samples in the fit.
    coefficients : tuple of float
        Fitted coefficients of the onset terms (V per sample^power).
    sample_interval_s : float, s
    reason_code : ReasonCode or None
        The code of `reason` (``NO_IMPACT`` or ``RECORD_EDGE``; None when ok).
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
    fit_residual_V: float | None = None
    n_fit: int = 0
    coefficients: tuple = ()
    sample_interval_s: float = float("nan")
    reason_code: ReasonCode | None = None

    def __post_init__(self):
        if not self.ok and self.reason_code is None:
            self.reason_code = ReasonCode.NO_IMPACT

    @property
    def impact_offset_samples(self) -> float | None:
        """Threshold crossing minus impact moment, in samples (the trigger's delay); None if unknown."""
        if self.time_s is None or self.threshold_time_s is None:
            return None
        return (self.threshold_time_s - self.time_s) / self.sample_interval_s

    lag_samples = deprecated_attribute("lag_samples", "impact_offset_samples")
    residual_rms_V = deprecated_attribute("residual_rms_V", "fit_residual_V")

    @property
    def fit_quality(self) -> float | None:
        """Fit residual RMS over the pre-impact noise (about 1 for a good fit); None if unknown."""
        if self.fit_residual_V is None or not self.noise_V:
            return None
        return self.fit_residual_V / self.noise_V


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
                              reason_code=ReasonCode.RECORD_EDGE,
                              reason=f"{EDGE_REASON}: it crosses {level:.3g} V at sample {k} "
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
                              reason_code=ReasonCode.RECORD_EDGE,
                              reason=f"{EDGE_REASON}: only {n_pre} samples before the impact "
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
    from scipy import optimize      # lazy: scipy.optimize (~0.5 s) with the first onset fit, not at start-up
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
