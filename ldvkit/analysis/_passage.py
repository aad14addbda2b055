"""The leading pulse's first passage at each particle, on plain arrays, and the one arrival-speed fit.

:func:`first_passage` is what :func:`ldvkit.analysis.track_pulse` (maps, the report) and the sweep's
metrics (``ldvkit.sweep.metrics``, simulations) both use; :func:`arrival_speed` is the one straight-line
fit of arrival times against positions behind ``pulse_speed_m_s`` and the sweep's ``speed_m_s``;
:func:`parabolic_vertex` (from the leaf :mod:`ldvkit._stats`, so align uses it too) is the one sub-sample peak refinement.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._stats import parabolic_vertex
from ._errors import AnalysisError
from ._tracking import leading_peak

__all__ = ["ARRIVAL", "ARRIVAL_RULES", "parabolic_vertex", "FirstPassage", "first_passage", "arrival_speed"]

#: Arrival rules: ``"half_max"``, the interpolated half-maximum crossing of the leading edge, and
#: ``"peak"``, the (parabola-refined) time of the velocity maximum.
ARRIVAL_RULES = ("half_max", "peak")
#: The arrival rule of every pulse speed ldvkit reports (report, sweep, paper): README, "Which pulse speed".
ARRIVAL = "half_max"


def check_arrival(arrival):
    """`arrival` if it is one of :data:`ARRIVAL_RULES`, else a ``ValueError`` naming them."""
    if arrival not in ARRIVAL_RULES:
        raise ValueError(f"Unknown arrival: {arrival!r}; use 'half_max' or 'peak'")
    return arrival


@dataclass
class FirstPassage:
    """The leading pulse's first passage at each particle of one trace set (result of :func:`first_passage`).

    Attributes
    ----------
    start, stop : ndarray of int, shape (n_p,)
        Samples ``start:stop`` during which the tracked leading peak is within ``reach`` particles of the
        particle (``start == stop``: never). ``stop`` is also the first sample at which the peak is beyond
        it (``n_t`` if never), so particle j's passage is complete inside the first ``k`` samples when
        ``stop[j] < k``.
    index : ndarray of int, shape (n_p,)
        Sample of the largest velocity in that interval (-1 where none).
    peak_s : ndarray, shape (n_p,), s
        Its time, refined by :func:`parabolic_vertex` (NaN where none).
    peak : ndarray, shape (n_p,), m/s
        The refined peak velocity (NaN where none).
    half_max_s : ndarray, shape (n_p,), s
        First rise through half of the peak velocity in the interval, linearly interpolated between the
        two samples around it (NaN where none).
    """

    start: np.ndarray
    stop: np.ndarray
    index: np.ndarray
    peak_s: np.ndarray
    peak: np.ndarray
    half_max_s: np.ndarray

    def arrival_s(self, arrival=ARRIVAL):
        """Arrival time at each particle, s, by the rule `arrival` (:data:`ARRIVAL_RULES`)."""
        return self.peak_s if check_arrival(arrival) == "peak" else self.half_max_s


def first_passage(v, t, *, dt=None, fraction=0.3, floor=None, reach=2, lead=None):
    """The leading pulse's first passage at every particle: its peak and its half-maximum arrival.

    Parameters
    ----------
    v : ndarray, shape (n_p, n_t), m/s
        Velocities of consecutive particles (time last); NaN samples are skipped.
    t : ndarray, shape (n_t,), s
    dt : float, optional, s
        Sample spacing of the sub-sample refinements (default ``t[1] - t[0]``).
    fraction, floor
        Thresholds of the leading-peak tracker (:func:`ldvkit.analysis.leading_peak`).
    reach : int
        A particle's passage is the interval in which the tracked peak is within ``reach`` particles of it
        (2 covers a diatomic chain, where the front-most peak sits on the light beads).
    lead : ndarray of int, shape (n_t,), optional
        The tracked leading peak, if already computed (``leading_peak(v, fraction=..., floor=...)``).

    Returns
    -------
    FirstPassage

    Notes
    -----
    The largest velocity in the interval is refined by a parabola through it and its two neighbours
    (:func:`parabolic_vertex`); the half-maximum arrival is the first sample of the interval at or above
    half of that refined peak, interpolated linearly with the sample before it (which may lie before the
    interval: the leading edge starts rising before the tracked peak is near).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(2000) * 1e-6; x = np.arange(30) * 0.0175
    >>> v = np.exp(-((t[None, :] - x[:, None] / 500.0 - 1e-4) / 2e-5) ** 2)
    >>> fp = first_passage(v, t)
    >>> round(float(fp.peak_s[10] * 1e6), 3), round(float((fp.half_max_s[10] - fp.peak_s[10]) * 1e6), 1)
    (450.0, -16.7)
    """
    v = np.asarray(v)
    t = np.asarray(t, dtype=float)
    if v.ndim != 2 or t.shape != (v.shape[1],):
        raise AnalysisError(f"first_passage needs v of shape (n_p, n_t) and t of shape (n_t,); got {v.shape} and "
                            f"{t.shape}")
    if isinstance(reach, bool) or not isinstance(reach, (int, np.integer)) or reach < 0:
        raise ValueError(f"reach={reach!r}; need an integer >= 0")
    n_p, n_t = v.shape
    if dt is None:
        dt = float(t[1] - t[0]) if n_t > 1 else 0.0
    idx = leading_peak(v, fraction=fraction, floor=floor) if lead is None else np.asarray(lead)
    # the tracked peak only moves forward: the samples where it is within reach of j are one interval
    start = np.searchsorted(idx, np.arange(n_p) - reach, side="left")
    stop = np.searchsorted(idx, np.arange(n_p) + reach, side="right")
    index = np.full(n_p, -1)
    peak_s = np.full(n_p, np.nan)
    peak = np.full(n_p, np.nan)
    half = np.full(n_p, np.nan)
    for j in range(n_p):
        a, b = int(start[j]), int(stop[j])
        if b <= a:
            continue
        vj = v[j]
        seg = vj[a:b]
        if np.all(np.isnan(seg)):
            continue
        i = a + int(np.nanargmax(seg))
        y1 = vj[i]
        vpk, tpk = y1, t[i]
        if 0 < i < n_t - 1 and np.isfinite(vj[i - 1]) and np.isfinite(vj[i + 1]):
            off, vpk = parabolic_vertex(vj[i - 1], y1, vj[i + 1])
            tpk = t[i] + off * dt
        index[j] = i
        peak_s[j] = tpk
        peak[j] = vpk
        # first rise through half the peak in the interval (the first hump of a double-humped light bead)
        k = a + int(np.argmax(seg >= 0.5 * vpk))
        if k > 0 and np.isfinite(vj[k - 1]) and vj[k - 1] < 0.5 * vpk:
            y_a, y_b = vj[k - 1], vj[k]
            half[j] = t[k - 1] + (0.5 * vpk - y_a) / (y_b - y_a) * dt
        else:
            half[j] = t[k]
    return FirstPassage(start, stop, index, peak_s, peak, half)


def arrival_speed(positions_m, arrival_s):
    """The one pulse-speed fit: a straight line ``t = x / V + t0`` through arrival times against positions.

    Least squares in time (the error is in the arrival time), as :func:`scipy.stats.linregress`.

    Parameters
    ----------
    positions_m : array_like, shape (n,), m
    arrival_s : array_like, shape (n,), s
        Arrival times (NaN where none: left out), by one rule of :data:`ARRIVAL_RULES`.

    Returns
    -------
    speed : float, m/s
        NaN with fewer than 3 finite pairs, no spread in time, or a pulse not moving forward.
    stderr : float, m/s
        Standard error of the speed, from the fit's slope.

    Examples
    --------
    >>> x = np.arange(10) * 0.02
    >>> round(float(arrival_speed(x, 1e-4 + x / 500.0)[0]), 6)
    500.0
    """
    x = np.asarray(positions_m, dtype=float)
    t = np.asarray(arrival_s, dtype=float)
    ok = np.isfinite(x) & np.isfinite(t)
    if ok.sum() < 3:
        return np.nan, np.nan
    x, t = x[ok], t[ok]
    if np.ptp(t) <= 0:
        return np.nan, np.nan
    slope, stderr = _line_slope(x, t)          # t = x / V + t0: the error is in time
    if not slope > 0:
        return np.nan, np.nan
    V = 1.0 / slope
    return V, V * stderr / slope


def _line_slope(x, y):
    """Least-squares slope of y against x and its standard error (n >= 3), as :func:`scipy.stats.linregress`
    computes them (the same arithmetic: a sweep's worker never loads scipy.stats, ~0.3 s)."""
    ssxm, ssxym, _, ssym = np.cov(x, y, bias=1).flat
    if ssxm == 0.0 or ssym == 0.0:
        return np.nan, np.nan
    r = min(max(ssxym / np.sqrt(ssxm * ssym), -1.0), 1.0)
    return ssxym / ssxm, np.sqrt((1 - r ** 2) * ssym / ssxm / (x.size - 2))
