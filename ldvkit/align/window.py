"""The time-window rule: which common window the aligned shots share, and on which grid.

``t_window="records"`` (the default): the span every ok shot's record covers, from the latest start to
the earliest end relative to each shot's impact (with room for its Hertz time rescaling); records much
shorter than the others are rejected or flagged (:data:`SHORT_RECORD_FRACTION`,
:data:`SHORT_FLAG_FRACTION`).  ``(t0, t1)``: that window.  ``"auto"``: the former default
:data:`LEGACY_WINDOW`, falling back to the records' span.  The choice and why: :class:`WindowChoice`.
"""
from __future__ import annotations

import math

import numpy as np

from ..records import FlagCode, ReasonCode
from .convert import hertz_scales
from .processed import WindowChoice

__all__ = ["LEGACY_WINDOW", "WINDOW_RULES", "SHORT_RECORD_FRACTION", "SHORT_FLAG_FRACTION"]

#: The former fixed default window from the impact, s (-0.1..1.5 ms: the leading pulse and its
#: wall reflection in the paper's 31-bead chains).  No longer a default: pass it as ``t_window=``.
LEGACY_WINDOW = (-0.1e-3, 1.5e-3)
#: Named window rules of :func:`~ldvkit.align.process`.
WINDOW_RULES = ("records", "auto")

#: A record covering less than this fraction of the median span of the ok shots is rejected.
SHORT_RECORD_FRACTION = 0.5
#: A record covering less than this fraction of the median span (but not rejected) is flagged.
SHORT_FLAG_FRACTION = 0.9


def window_rule(t_window):
    """``(rule, t_window, need_grid)`` of :func:`ldvkit.align.process`'s `t_window` argument.

    `rule` is ``"explicit"``, ``"records"`` or ``"auto"``; `t_window` the explicit (or legacy) window in s,
    None for the records' span; `need_grid`: True for ``t_window=None`` (no ok shot is then an error).

    Raises
    ------
    ValueError
        An unknown rule name, or not ``(t_min, t_max)`` with finite ``t_min < t_max``.
    """
    need_grid = t_window is None        # None: the records' span, and an error when there is none
    if t_window is None:
        t_window = "records"
    rule = "explicit"
    if isinstance(t_window, str):
        if t_window not in WINDOW_RULES:
            raise ValueError(f"t_window = {t_window!r}: expected 'records', 'auto', None or (t_min, t_max) in s")
        rule = t_window
        t_window = LEGACY_WINDOW if rule == "auto" else None
    if t_window is not None:
        try:
            t_window = (float(t_window[0]), float(t_window[1]))
        except (TypeError, ValueError, IndexError):
            raise ValueError(f"t_window = {t_window!r}: expected (t_min, t_max) in s") from None
        if not (math.isfinite(t_window[0]) and math.isfinite(t_window[1]) and t_window[0] < t_window[1]):
            raise ValueError(f"t_window = {t_window}: expected (t_min, t_max) with t_min < t_max")
    return rule, t_window, need_grid


def choose_window(ok, rule, t_window, *, delay, v0_nominal, s_max):
    """The common window of the ok shots: ``(t_window, WindowChoice, ok)``.

    `ok` is the list of ``(record, conversion)`` of the ok shots; with the "records" rule the short
    records are rejected here and left out of the returned `ok`.  With no ok shot and no explicit window:
    an empty window ``(0, 0)``.
    """
    if not ok and t_window is None:
        # nothing to align ("records" rule): an empty grid; the records say why
        return (0.0, 0.0), WindowChoice((0.0, 0.0), rule, "no ok shot: no common window"), ok
    if t_window is None and rule == "records":
        t_window, window = _window_from_records(ok, delay, v0_nominal)
        return t_window, window, [(rec, conv) for rec, conv in ok if rec.ok]
    if t_window is None:          # the legacy fallback
        lo = max(c.t_first - r.impact_time_s - delay for r, c in ok)
        hi = min((c.t_last - r.impact_time_s - delay) / s_max for r, c in ok)
        t_window = (lo, hi)
        window = WindowChoice(t_window, rule, f"no shot's record covers the default window "
                                              f"{LEGACY_WINDOW[0] * 1e3:g}..{LEGACY_WINDOW[1] * 1e3:g} ms from the "
                                              f"impact: aligned on the largest window every ok shot covers, "
                                              f"{lo * 1e3:.4g}..{hi * 1e3:.4g} ms")
        return t_window, window, ok
    what = "the legacy default" if rule == "auto" else "chosen explicitly"
    window = WindowChoice(t_window, rule, f"common window {t_window[0] * 1e3:.4g}..{t_window[1] * 1e3:.4g} ms "
                                          f"from the impact ({what})")
    return t_window, window, ok


def grid(t_window, dt: float) -> np.ndarray:
    """The common grid: the multiples of `dt` (s) inside `t_window` (s).

    Raises
    ------
    ValueError
        When the window holds no sample.
    """
    k0 = math.ceil(t_window[0] / dt - 1e-6)
    k1 = math.floor(t_window[1] / dt + 1e-6)
    if k1 <= k0:
        raise ValueError(f"t_window {t_window} holds no sample of step {dt:g} s")
    return np.arange(k0, k1 + 1) * dt


def _coverage(rec, conv, delay, v0_nominal):
    """(start, end) from the impact, s, that the shot's record covers for its raw and its rescaled trace."""
    ts, _, _ = hertz_scales(rec.v0_m_s, v0_nominal)
    s = max(ts, 1.0)
    return (conv.t_first - rec.impact_time_s - delay) / s, (conv.t_last - rec.impact_time_s - delay) / s


def _window_from_records(ok, delay, v0_nominal):
    """The span every ok shot covers; short records rejected (< half the median span) or flagged."""
    cov = [_coverage(rec, conv, delay, v0_nominal) for rec, conv in ok]
    span = np.array([hi - lo for lo, hi in cov])
    med = float(np.median(span))
    rejected, flagged, keep = [], [], []
    for (rec, _), (lo, hi), sp in zip(ok, cov, span):
        if sp < SHORT_RECORD_FRACTION * med:
            rec.reject(ReasonCode.SHORT_RECORD,
                       f"short record: covers {lo * 1e3:.4g}..{hi * 1e3:.4g} ms from the impact "
                       f"({sp * 1e3:.4g} ms), less than {SHORT_RECORD_FRACTION:g} of the median span "
                       f"{med * 1e3:.4g} ms of the ok shots; it would shorten everyone's window")
            rejected.append(rec.file)
        else:
            keep.append((lo, hi))
            if sp < SHORT_FLAG_FRACTION * med:
                rec.flag(FlagCode.SHORT_RECORD,
                         f"short record: covers {lo * 1e3:.4g}..{hi * 1e3:.4g} ms from the impact "
                         f"({sp * 1e3:.4g} ms, median {med * 1e3:.4g} ms); the common window is limited by it")
                flagged.append(rec.file)
    lo = max(k[0] for k in keep)
    hi = min(k[1] for k in keep)
    note = (f"common window {lo * 1e3:.4g}..{hi * 1e3:.4g} ms from the impact: the span every ok shot's "
            f"record covers (latest start to earliest end; median record span {med * 1e3:.4g} ms)")
    if rejected:
        note += (f"; {len(rejected)} record(s) covering less than {SHORT_RECORD_FRACTION:g} of the median span "
                 f"rejected as short (first: {rejected[0]})")
    if flagged:
        note += f"; {len(flagged)} shorter record(s) limit it (flagged; first: {flagged[0]})"
    return (lo, hi), WindowChoice((lo, hi), "records", note, med, rejected, flagged)


def _short_of_legacy(rule, t_window) -> bool:
    """``options["window_fallback"]`` (kept for the report's former note): the window comes from the
    records and does not hold the former default -0.1..1.5 ms."""
    if rule == "records (fallback)":
        return True
    return rule == "records" and not (t_window[0] <= LEGACY_WINDOW[0] + 1e-12 and t_window[1] >= LEGACY_WINDOW[1] - 1e-12)
