"""Per-shot checks: one shot's first stage (impact, conversion) and the reasons it is rejected or flagged.

:func:`_first_stage` turns one raw shot into its :class:`~ldvkit.records.ShotRecord` (and the
:class:`~ldvkit.align.memory._Conversion` of an ok one): particle number and chain, the trigger's
impact (:func:`~ldvkit.align.find_impact`), the LDV channel (over-range, NaN, constant, clipped flat
tops: :func:`_flat_extreme`), an explicit window's record edges, the conversion to velocity.
"""
from __future__ import annotations

import math

import numpy as np

from ..records import FlagCode, ReasonCode, ShotRecord
from ..shot import Shot
from .impact import EDGE_REASON, find_impact
from .memory import _Conversion, _kept_range
from .v0 import trigger_peak


def _new_record(shot: Shot, method: str) -> ShotRecord:
    m = shot.meta
    return ShotRecord(m.source, m.particle, m.repetition, method=method, notes=getattr(m, "notes", None),
                      striker_velocity_m_s=None if m.striker_velocity_m_s is None else float(m.striker_velocity_m_s))



def _first_stage(shot: Shot, opts: dict, keep=None, *, releasing: bool = False):
    """Impact detection and conversion of one shot: (record, _Conversion or None).

    A released shot (:meth:`ldvkit.shot.Shot.release`) is read here, and released again after: an ok
    one keeps only the part of its converted LDV samples its trace can use (``_Conversion.velocity``,
    stored by ``keep(array)``, e.g. :meth:`_Arena.put`) until its trace is computed.  A shot whose file
    can no longer be read is rejected as unreadable.  `releasing`: the shot is held now and its reader
    releases it after this call (a folder read, :class:`ldvkit.align.ReadPass`): the same as a released
    shot, without reading the file again (the caller releases it).
    """
    held = shot.held and not releasing
    if not held and not releasing:
        try:
            shot.load()                     # read the file again here, so that only reading errors are caught
        except (OSError, ValueError) as e:
            return _new_record(shot, opts["method"]).reject(ReasonCode.UNREADABLE, f"unreadable: {e}"), None
    rec, conv = _first_stage_held(shot, opts, keep_velocity=not held)
    if not held:
        if conv is not None:
            v = conv.velocity               # the conversion checked in the first stage, whole record
            lo, hi = _kept_range(conv, rec, opts, v.size)
            conv.velocity = v[lo:hi] if keep is None else keep(v[lo:hi])
            conv.velocity_first = lo
            del v
        if not releasing:
            shot.release()
    return rec, conv


def _first_stage_held(shot: Shot, opts: dict, keep_velocity: bool = False):
    """:func:`_first_stage` of a shot whose samples are in memory; with `keep_velocity`, the converted
    LDV samples its check computed are left in ``_Conversion.velocity`` (not computed twice)."""
    rec = _new_record(shot, opts["method"])
    v0 = shot.meta.striker_velocity_m_s
    if v0 is None:
        rec.flag(FlagCode.V0_UNKNOWN)
    elif not (math.isfinite(v0) and v0 > 0):
        rec.flag(FlagCode.V0_UNKNOWN)
        rec.striker_velocity_m_s = None
    if shot.meta.particle is None or shot.meta.repetition is None:
        rec.reject(ReasonCode.NO_NUMBER, "no particle/repetition number for this shot")
        return rec, None
    exp = opts["experiment"]
    if exp is not None and not 1 <= shot.meta.particle <= exp.chain.n_beads:
        rec.reject(ReasonCode.OUTSIDE_CHAIN, f"particle {shot.meta.particle} is not in the chain of "
                                             f"{exp.chain.n_beads} beads ({exp.source or 'experiment.toml'})")
        return rec, None
    try:
        est = find_impact(shot, method=opts["method"], polarity=opts["polarity"], threshold=opts["threshold"])
    except KeyError as e:
        rec.reject(ReasonCode.MISSING_CHANNEL, f"missing channel: {e.args[0] if e.args else e}")
        return rec, None
    rec.threshold_time_s = est.threshold_time_s
    if not est.ok:
        rec.opposite_peak_V = _opposite_peak(shot, opts["polarity"])
        rec.reject(est.reason_code, est.reason)
        return rec, None
    y_trig = opts["polarity"] * np.asarray(shot.trigger, dtype=float)
    top = _flat_extreme(y_trig, est.noise_V or 0.0, est.baseline_V or 0.0)
    rec.trigger_peak_V, rec.trigger_peak_std_V = trigger_peak(
        y_trig, est.baseline_V, est.noise_V, clipped=top is not None and top[3] and top[1] > 0)
    rec.impact_time_s = float(est.time_s)
    off = est.impact_offset_samples
    rec.impact_offset_samples = None if off is None else float(off)
    rec.fit_residual_V = est.fit_residual_V
    q = est.fit_quality
    if q is not None and q > 3.0:
        rec.flag(FlagCode.POOR_FIT, f"Hertz fit residual {q:.1f} x the trigger noise")
    try:
        ldv = shot.ldv
    except KeyError as e:
        rec.reject(ReasonCode.MISSING_CHANNEL, f"missing channel: {e.args[0] if e.args else e}")
        return rec, None
    n_inf = int(np.count_nonzero(np.isinf(ldv)))
    if n_inf:
        first = float(shot.time[np.flatnonzero(np.isinf(ldv))[0]])
        rec.reject(ReasonCode.SATURATED, f"saturated LDV: {n_inf} samples over range (first at t = {first:.6g} s)")
        return rec, None
    if np.isnan(ldv).any():
        rec.reject(ReasonCode.BAD_LDV, "LDV channel holds NaN samples")
        return rec, None
    if ldv.size and np.min(ldv) == np.max(ldv):
        # a particle the pulse does not reach within the record reads as constant on a quantized
        # recorder: kept (at rest, velocity 0 after the baseline), flagged, never rejected
        rec.flag(FlagCode.AT_REST, f"LDV channel is constant ({float(ldv[0]):.6g}) over the whole record: no "
                                   f"motion recorded (the pulse did not reach the particle, or the signal was lost)")
    n_pre = int(np.count_nonzero(shot.time < est.time_s - 2 * shot.sample_interval))
    noise = float(np.std(ldv[:n_pre])) if n_pre > 2 else 0.0
    rest = float(np.mean(ldv[:n_pre])) if n_pre > 2 else float(np.median(ldv))
    run = _flat_extreme(ldv, noise, rest)
    unit = shot.units.get(shot.meta.ldv_channel, '')
    if run is not None and not run[3]:
        rec.flag(FlagCode.POSSIBLE_CLIPPING, f"possible LDV clipping: flat top of {run[0]} samples at {run[1]:.6g} "
                                             f"{unit}, within 3 noise sigma of the pulse shape")
    elif run is not None:
        rec.reject(ReasonCode.SATURATED, f"saturated LDV: flat top of {run[0]} samples at {run[1]:.6g} {unit} "
                                         f"(clipped at the recorder's range, first at t = "
                                         f"{float(shot.time[run[2]]):.6g} s)")
        return rec, None
    # edges: an explicit window (with room for the Hertz time rescaling and the kernel) must lie in the record
    t_imp = est.time_s
    dt = shot.sample_interval
    delay = opts["delay_s"]
    tw = opts["t_window"]
    if tw is not None:
        s_max = opts["time_scale_max"]
        need_lo = t_imp + delay + tw[0] * (s_max if tw[0] < 0 else 1.0)
        need_hi = t_imp + delay + tw[1] * (s_max if tw[1] > 0 else 1.0)
        if need_lo < shot.time[0] or need_hi > shot.time[-1]:
            rec.reject(ReasonCode.RECORD_EDGE,
                       f"{EDGE_REASON}: the window {tw[0]:.6g}..{tw[1]:.6g} s from the impact "
                       f"needs own-axis times {need_lo:.6g}..{need_hi:.6g} s; the record spans "
                       f"{shot.time[0]:.6g}..{shot.time[-1]:.6g} s")
            return rec, None
    log = (f"impact at t = {t_imp:.9g} s on the own axis ({est.method}"
           + (f" onset fit, residual {est.fit_residual_V:.3g} V" if est.fit_residual_V is not None else " crossing")
           + (f", trigger crossing {off:.3f} samples later)" if off is not None else ")"))
    # the folder reader decided between the file's header and experiment.toml (ldvkit.io.folder);
    # experiment.toml only fills what a shot built elsewhere lacks
    scale, angle = shot.meta.scale_m_s_per_V, shot.meta.angle_deg
    if exp is not None:
        scale = exp.ldv.scale_m_s_per_V if scale is None else scale
        angle = exp.ldv.angle_deg if angle is None else angle
    conv = _Conversion(shot, log, scale, angle, t_imp + min(delay, 0.0) - 2 * dt)
    try:
        built = conv.build()                # checked here, rebuilt when the trace is computed
    except ValueError as e:
        rec.reject(ReasonCode.CONVERSION, str(e))
        return rec, None
    after = built.time >= t_imp
    if after.any():
        v_after = np.abs(built.ldv[after])
        rec.ldv_peak_m_s = float(np.max(v_after))
        rec.ldv_peak_time_s = float(built.time[after][-1] - t_imp)      # the span it was taken over
    if keep_velocity:
        conv.velocity = built.ldv
    return rec, conv


def _opposite_peak(shot, polarity):
    """Height (V) of the trigger's pulse of the opposite polarity when it stands 20 noise sigma clear of the
    record's start and above the pulse of the stated polarity (a wrong ``[trigger] polarity``), else None."""
    try:
        y = -polarity * np.asarray(shot.trigger, dtype=float)
    except KeyError:
        return None
    y = y[np.isfinite(y)]
    if y.size < 40:
        return None
    m0 = max(10, min(y.size // 10, 50, int(np.argmax(y)) // 4))     # before the pulse, as find_impact's baseline
    b = float(np.median(y[:m0]))
    noise = float(1.4826 * np.median(np.abs(y[:m0] - b)))
    up, down = float(np.max(y)) - b, b - float(np.min(y))
    return up if up > 20.0 * max(noise, 1e-12) and up > 2.0 * down else None


def _flat_extreme(x, noise: float, rest: float = 0.0, min_run: int = 4, flank: int = 6):
    """(length, value, first index, clipped) of the longest flat top at the record's extreme, or None.

    A candidate is a run of >= `min_run` consecutive samples equal to the record's maximum (or
    minimum) and away from the level at rest: a particle the pulse has not reached (a quantized
    record at its pre-impact level, possibly all of it) is at rest, not at a rail, so an extreme
    within ``max(3 noise, 2 ADC steps)`` of `rest` is no candidate.  Runs at the rail also happen by
    chance at a slow, quantized peak, so the run counts as clipped only when a parabola fitted to
    the `flank` samples on each side rises above the run by more than 3 x `noise` (the pulse would
    have gone beyond the rail); otherwise ``clipped`` is False (a possible, harmless clip: within
    the noise), unless the run is no longer than a smooth peak of the flanks' curvature stays within one
    ADC step and one noise sigma of its top (``2 sqrt(tol / curvature) + 1`` samples): that is a quantized
    peak, not a clip, and no candidate.  A run at the record's start or end has no flank to tell by:
    possible, not clipped.
    """
    levels = np.unique(x)
    step = float(np.min(np.diff(levels))) if levels.size > 1 else 0.0
    floor = max(3.0 * noise, 2.0 * step)
    best = None
    for sign in (1.0, -1.0):
        y = sign * x
        val = np.max(y)
        if abs(sign * val - rest) <= floor:
            continue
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
                excess = 0.0             # at the record's edge: cannot tell, a possible clip
            else:
                c = np.polyfit(idx - a, y[idx], 2)
                excess = float(np.max(np.polyval(c, np.arange(length))) - val)
                # a smooth peak stays within one ADC step (and the noise) of its top for about
                # 2 sqrt(tol / curvature) samples: a run no longer than that is the quantized peak, no clip
                tol = step + noise
                if c[0] < 0 and excess <= 3.0 * noise and length <= 2.0 * math.sqrt(tol / -c[0]) + 1.0:
                    continue
            clipped = bool(excess > 3.0 * noise)
            if best is None or (clipped, length) > (best[3], best[0]):
                best = (length, float(sign * val), int(a), clipped)
    return best

