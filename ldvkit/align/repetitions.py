"""The repetition cross-check: each ok shot's alignment against the other repetitions of its particle.

The Hertz-rescaled traces of one particle's repetitions should coincide; :func:`_xcorr_check` measures
each one's lag against the median of the others (:func:`~ldvkit.align.xcorr_lag`) over the span where
the signal stands above the noise (:func:`_signal_span`), and rejects (3 or more repetitions) or flags
(2) the ones beyond the tolerance.
"""
from __future__ import annotations

import math

import numpy as np

from ..records import FlagCode, ReasonCode
from .bandlimited import HALF_WIDTH, xcorr_lag

#: The repetition cross-check compares traces where their median exceeds this many noise sigmas
#: (the span from the first to the last such sample, plus :data:`_SPAN_MARGIN` samples each side) ...
_SPAN_SIGMAS = 5.0
#: ... and only when the median's peak reaches this many noise sigmas (else: "no signal to cross-check").
_SIGNAL_SIGMAS = 10.0
_SPAN_MARGIN = 2 * HALF_WIDTH


def _noise_sigma(trace, t):
    """Noise sigma of one trace: its pre-impact part (t < 0), else a robust estimate from differences."""
    pre = trace[(t < 0) & np.isfinite(trace)]
    if pre.size >= 20:
        return float(np.std(pre))
    d = np.diff(trace[np.isfinite(trace)])
    return float(1.4826 * np.median(np.abs(d - np.median(d))) / math.sqrt(2.0)) if d.size else 0.0


def _signal_span(traces, t):
    """(slice, text) of the span where the median trace moves well above the noise, or (None, why)."""
    med = np.median(traces, axis=0)
    sigma = float(np.median([_noise_sigma(tr, t) for tr in traces]))
    mag = np.abs(med)
    peak = float(np.max(mag)) if mag.size else 0.0
    if not (sigma > 0 and peak >= _SIGNAL_SIGMAS * sigma):
        return None, (f"peak {peak:.3g} m/s of the median trace below {_SIGNAL_SIGMAS:g} noise sigma "
                      f"({sigma:.3g} m/s)")
    above = np.flatnonzero(mag > _SPAN_SIGMAS * sigma)
    lo = max(int(above[0]) - _SPAN_MARGIN, 0)
    hi = min(int(above[-1]) + _SPAN_MARGIN + 1, t.size)
    return slice(lo, hi), f"t = {t[lo] * 1e3:.4g}..{t[hi - 1] * 1e3:.4g} ms"


def _xcorr_check(items, t, tol, span_rule):
    """Lag of each ok shot against the median of its particle's other repetitions (Hertz-rescaled traces)."""
    by_particle: dict = {}
    for i, it in enumerate(items):
        by_particle.setdefault(it.record.particle, []).append(i)
    max_lag = max(10.0, 4 * tol)
    for p, idx in by_particle.items():
        if len(idx) < 2:
            continue
        traces = np.asarray([np.nan_to_num(items[i].trace) for i in idx])
        where = ""
        if span_rule == "signal":
            span, text = _signal_span(traces, t)
            if span is None:
                for i in idx:
                    items[i].record.flag(FlagCode.NO_SIGNAL, f"no signal to cross-check the repetitions of "
                                                             f"particle {p}: {text}")
                continue
            traces = traces[:, span]
            where = f" over {text}"
        if len(idx) == 2:
            lag = xcorr_lag(traces[0], traces[1], max_lag=max_lag)
            for j, i in enumerate(idx):
                items[i].record.xcorr_lag_samples = float(lag if j == 1 else -lag) / 2.0 if np.isfinite(lag) else None
            if np.isfinite(lag) and abs(lag) > tol:
                for i in idx:
                    items[i].record.flag(FlagCode.TWO_DISAGREE,
                                         f"the two repetitions of particle {p} disagree by {lag:+.2f} samples"
                                         f"{where} (tolerance {tol:g}); with two it is not known which is off")
            continue
        for j, i in enumerate(idx):
            ref = np.median(np.delete(traces, j, axis=0), axis=0)
            lag = xcorr_lag(ref, traces[j], max_lag=max_lag)
            rec = items[i].record
            rec.xcorr_lag_samples = float(lag) if np.isfinite(lag) else None
            if np.isfinite(lag) and abs(lag) > tol:
                rec.reject(ReasonCode.REPETITIONS_DISAGREE,
                           f"alignment disagrees with its repetitions by {lag:+.2f} samples "
                           f"(cross-correlation with the median of the other {len(idx) - 1}{where}; "
                           f"tolerance {tol:g} samples)")

