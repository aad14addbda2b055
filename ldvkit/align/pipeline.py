"""The quality-control pipeline: :func:`process` turns raw shots into :class:`Processed`.

For every input shot: impact detection (:mod:`.impact`), conversion to velocity (:mod:`.convert`),
checks with reasons (saturation, the record's edge, duplicates, short records), the common time
window, the Hertz-rescaled trace of every ok shot on that window (computed once, here; the
repetition cross-check and :func:`ldvkit.stitch.stitch` use it), and the cross-check of each
particle's repetitions.  Every input ends as one :class:`~ldvkit.records.ShotRecord`.
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np

from ..records import FlagCode, ReasonCode, ShotRecord
from ..shot import Shot, ShotSet, UnreadableFile, inventory_gaps
from .bandlimited import HALF_WIDTH, INTERPOLATION, xcorr_lag
from .convert import align_shot, aligned_trace, hertz_scales, remove_baseline, to_velocity
from .impact import EDGE_REASON, METHODS, find_impact
from .v0 import estimate_v0, trigger_peak

__all__ = ["AlignedShot", "Processed", "WindowChoice", "process", "DEFAULT_WINDOW", "LEGACY_WINDOW",
           "WINDOW_RULES", "SHORT_RECORD_FRACTION", "SHORT_FLAG_FRACTION"]

#: The former fixed default window from the impact, s (-0.1..1.5 ms: the leading pulse and its
#: wall reflection in the paper's 31-bead chains).  No longer a default: pass it as ``t_window=``.
LEGACY_WINDOW = (-0.1e-3, 1.5e-3)
#: Former name of :data:`LEGACY_WINDOW` (kept for old imports).
DEFAULT_WINDOW = LEGACY_WINDOW

#: Named window rules of :func:`process`.
WINDOW_RULES = ("records", "auto")

#: A record covering less than this fraction of the median span of the ok shots is rejected.
SHORT_RECORD_FRACTION = 0.5
#: A record covering less than this fraction of the median span (but not rejected) is flagged.
SHORT_FLAG_FRACTION = 0.9

#: The repetition cross-check compares traces where their median exceeds this many noise sigmas
#: (the span from the first to the last such sample, plus :data:`_SPAN_MARGIN` samples each side) ...
_SPAN_SIGMAS = 5.0
#: ... and only when the median's peak reaches this many noise sigmas (else: "no signal to cross-check").
_SIGNAL_SIGMAS = 10.0
_SPAN_MARGIN = 2 * HALF_WIDTH


# ---------------------------------------------------------------------------------------------------
# results
# ---------------------------------------------------------------------------------------------------
@dataclass
class WindowChoice:
    """The common time window and why it was chosen.

    Attributes
    ----------
    t_window : (float, float), s
        Requested range from the impact (the grid holds the samples of step ``dt`` inside it).
    rule : str
        ``"explicit"`` (passed as ``t_window=``), ``"records"`` (the span every ok shot's record covers),
        ``"auto"`` (the legacy default -0.1..1.5 ms, or its fallback) or ``"records (fallback)"``.
    note : str
        One sentence for the report: which window and why.
    median_span_s : float or None, s
        Median span the ok shots' records cover (rule "records").
    short_rejected, short_flagged : list of str
        Files rejected / flagged as short records.
    """

    t_window: tuple
    rule: str
    note: str
    median_span_s: float | None = None
    short_rejected: list = field(default_factory=list)
    short_flagged: list = field(default_factory=list)

    def to_json(self) -> dict:
        return {"t_window_s": [float(self.t_window[0]), float(self.t_window[1])], "rule": self.rule,
                "note": self.note, "median_span_s": self.median_span_s,
                "short_rejected": list(self.short_rejected), "short_flagged": list(self.short_flagged)}


class AlignedShot:
    """One ok shot after :func:`process`: its record, its converted source and its aligned trace.

    Attributes
    ----------
    record : ShotRecord
        The same object as in ``Processed.records``.
    source : Shot
        The shot on its own time axis, LDV channel in m/s, pre-impact baseline removed (time axis
        and other channels shared with the raw shot, not copied); rebuilt from the raw shot at each
        access (a scale and a mean: cheap), so no converted copy of every record is held.
    trace : ndarray, shape (n_t,), m/s
        The LDV trace on the common grid, Hertz-rescaled to ``Processed.v0_nominal`` when
        `rescaled` (else raw); NaN where the record does not reach.
    time_scale, amplitude_scale : float
        The rescaling factors used for `trace` (1 when not rescaled).
    rescaled : bool
    aligned : Shot
        Every channel on the common grid, not rescaled (built on first access, then kept).
    """

    __slots__ = ("record", "_conversion", "trace", "time_scale", "amplitude_scale", "rescaled", "_t", "_delay",
                 "_aligned")

    def __init__(self, record, conversion, trace, t, delay_s, time_scale=1.0, amplitude_scale=1.0, rescaled=False):
        self.record = record
        self._conversion = conversion
        self.trace = trace
        self._t = t
        self._delay = float(delay_s)
        self.time_scale = float(time_scale)
        self.amplitude_scale = float(amplitude_scale)
        self.rescaled = bool(rescaled)
        self._aligned = None

    @property
    def impact_time_s(self) -> float:
        """Impact moment on the source's own axis, s."""
        return self.record.impact_time_s

    @property
    def source(self) -> Shot:
        return self._conversion.build()

    @property
    def raw(self) -> Shot:
        """The input shot, as given to :func:`process` (never modified)."""
        return self._conversion.raw

    @property
    def aligned(self) -> Shot:
        if self._aligned is None:
            a = self.source.copy()
            align_shot(a, self.record.impact_time_s, self._t, delay_s=self._delay)
            self._aligned = a
        return self._aligned

    def __iter__(self):
        # (record, source, aligned), like a named tuple
        return iter((self.record, self.source, self.aligned))

    def __repr__(self) -> str:
        return f"AlignedShot({self.raw.label}, rescaled={self.rescaled})"


@dataclass
class Processed:
    """Aligned, velocity-converted shots of one experiment, with a record of every input shot.

    Attributes
    ----------
    items : list of AlignedShot
        The ok shots, in input order.
    records : list of ShotRecord
        One per input shot, in input order, then one per unreadable file (``shotset.errors``).
    t : ndarray, s
        The common time grid (t = 0 at the impact).
    experiment : Experiment or None
    folder : str or None
    options : dict
        The options :func:`process` ran with (``options["window"]`` is ``window.to_json()``).
    delay_s : float
        Decoder delay removed from the LDV channel, s.
    ignored_files : list of str
    v0_nominal : float or None, m/s
        The velocity the traces are Hertz-rescaled to (None: none rescaled).
    window : WindowChoice or None
        The common window and why.
    n_beads : int or None
        Chain length (particles beyond it are not counted in the particle range).
    traces : ndarray, shape (len(repetitions), len(particle_range), n_t), m/s
        The ok shots' traces (``item.trace`` is a view of its cell), NaN where no ok shot:
        :func:`ldvkit.stitch.stitch` hands this array on as the map's ``v`` (no copy) when it
        stitches to the same nominal v0.

    Notes
    -----
    Memory: a reference to each ok raw shot (no copy; ``source`` is rebuilt from it when asked for)
    and `traces` (one float64 array the size of the stitched map, which the map then shares).
    While processing, one converted record exists at a time.  The aligned multi-channel shots
    (``shots``) are built only when asked for.
    """

    items: list
    records: list
    t: np.ndarray
    experiment: object = None
    folder: str | None = None
    options: dict = field(default_factory=dict)
    delay_s: float = 0.0
    ignored_files: list = field(default_factory=list)
    v0_nominal: float | None = None
    window: WindowChoice | None = None
    n_beads: int | None = None
    traces: np.ndarray | None = None

    # ---- the ok shots ---------------------------------------------------------------------------
    @property
    def shots(self) -> list:
        """The ok shots aligned on `t` (every channel; LDV in m/s, not rescaled)."""
        return [it.aligned for it in self.items]

    @property
    def sources(self) -> list:
        """For each ok shot, the converted shot on its own time axis."""
        return [it.source for it in self.items]

    @property
    def impact_times_s(self) -> list:
        """Impact moment of each ok shot on its own axis, s."""
        return [it.record.impact_time_s for it in self.items]

    @property
    def ok(self) -> list:
        """Records of the ok shots."""
        return [r for r in self.records if r.status == "ok"]

    @property
    def rejected(self) -> list:
        """Records of the rejected shots (and unreadable files)."""
        return [r for r in self.records if r.status != "ok"]

    # ---- the inventory ----------------------------------------------------------------------------
    def _in_chain(self, p) -> bool:
        return p is not None and (self.n_beads is None or 1 <= p <= self.n_beads)

    @property
    def particle_range(self) -> list:
        """Particles from the first to the last one any record names (inside the chain)."""
        ps = [r.particle for r in self.records if self._in_chain(r.particle)]
        return list(range(min(ps), max(ps) + 1)) if ps else []

    @property
    def particles(self) -> list:
        """Sorted particle numbers with at least one ok shot."""
        return sorted({r.particle for r in self.records if r.status == "ok"})

    @property
    def repetitions(self) -> list:
        """Sorted repetition numbers any record names (unreadable files of known identity included)."""
        return sorted({r.repetition for r in self.records if r.repetition is not None})

    @property
    def missing(self) -> dict:
        """``{particle: [repetitions without an ok shot]}`` over :attr:`particle_range`."""
        have = {(r.particle, r.repetition) for r in self.records if r.status == "ok"}
        return inventory_gaps(self.particle_range, self.repetitions, have)

    @property
    def unrecorded(self) -> dict:
        """``{particle: [repetitions with no record at all]}``: never recorded (a rejected or unreadable
        shot of known identity is not counted here)."""
        have = {(r.particle, r.repetition) for r in self.records if r.particle is not None}
        return inventory_gaps(self.particle_range, self.repetitions, have)

    @property
    def stitching(self) -> str:
        """``"rescaled"`` when at least one ok shot's trace is Hertz-rescaled, else ``"raw"``."""
        return "rescaled" if any(it.rescaled for it in self.items) else "raw"

    def __len__(self) -> int:
        return len(self.items)

    def __repr__(self) -> str:
        return (f"Processed({len(self.items)} ok of {len(self.records)} records, {self.t.size} samples from "
                f"{self.t[0] if self.t.size else float('nan'):.3g} s, missing {self.missing})")

    def _repr_html_(self) -> str:
        """Jupyter: a table of the records' status, the rejected ones counted by reason."""
        from collections import Counter

        from .._html import table
        ok = self.ok
        rows = [("ok", len(ok), ", ".join(str(p) for p in sorted({r.particle for r in ok if r.particle}))[:200])]
        def why(r):
            return str(r.reason_code) if r.reason_code is not None else (r.reason or "rejected")
        by = Counter(why(r) for r in self.rejected)
        for reason, n in by.most_common():
            parts = sorted({r.particle for r in self.rejected if r.particle is not None and why(r) == reason})
            rows.append((f"rejected: {reason}", n, ", ".join(str(p) for p in parts)[:200]))
        n_miss = sum(len(v) for v in self.unrecorded.values())
        if n_miss:
            rows.append(("never recorded (particle x repetition)", n_miss,
                         ", ".join(str(p) for p in sorted(self.unrecorded))[:200]))
        t = self.t
        span = f", t {t[0] * 1e3:.4g}..{t[-1] * 1e3:.4g} ms ({t.size} samples)" if t.size else ""
        title = (f"Processed: {len(ok)} ok of {len(self.records)} records, {self.stitching}, "
                 f"repetitions {self.repetitions}{span}")
        return table(title, rows, header=("status", "shots", "particles"))


# ---------------------------------------------------------------------------------------------------
# first stage: one shot
# ---------------------------------------------------------------------------------------------------
def _new_record(shot: Shot, method: str) -> ShotRecord:
    m = shot.meta
    return ShotRecord(m.source, m.particle, m.repetition, method=method, notes=getattr(m, "notes", None),
                      striker_velocity_m_s=None if m.striker_velocity_m_s is None else float(m.striker_velocity_m_s))


def _converted(shot: Shot) -> Shot:
    """A shot sharing `shot`'s arrays (time axis, channels) with its own metadata: conversion replaces
    the LDV array instead of writing into it, so the raw shot is never touched."""
    out = Shot.__new__(Shot)
    out.time, out.channels, out.units, out.meta = shot.time, dict(shot.channels), dict(shot.units), \
        copy.deepcopy(shot.meta)
    return out


class _Conversion:
    """How one ok shot converts to velocity: the raw shot and the recipe, not a converted copy.

    ``build()`` returns the converted shot (own axis, LDV in m/s, baseline removed, logs included),
    sharing the raw shot's time axis and other channels; it is rebuilt when needed (two array
    operations) so a Processed never holds a second copy of every record.  A raw shot that can read
    its samples again (a lazily read folder, :meth:`ldvkit.shot.Shot.release`) is released after its
    first stage: only the part of its converted LDV samples its trace can use (``velocity``, from
    sample ``velocity_first``) is kept, until its trace on the common grid is computed; later
    ``build()`` calls read the file again.
    """

    __slots__ = ("raw", "log", "scale", "angle", "baseline_end", "t_first", "t_last", "sample_interval",
                 "velocity", "velocity_first")

    def __init__(self, raw, log, scale, angle, baseline_end):
        self.raw, self.log, self.scale, self.angle, self.baseline_end = raw, log, scale, angle, baseline_end
        self.t_first, self.t_last, self.sample_interval = raw.t0, raw.t_last, raw.sample_interval
        self.velocity = None                # kept LDV samples, m/s: the record's from `velocity_first` on
        self.velocity_first = 0

    @property
    def time(self):
        return self.raw.time

    def build(self) -> Shot:
        held = self.raw.held
        conv = _converted(self.raw)
        if not held:
            self.raw.release()              # the converted shot keeps the arrays it shares
        conv.log(self.log)
        to_velocity(conv, scale_m_s_per_V=self.scale, angle_deg=self.angle)
        remove_baseline(conv, self.baseline_end)
        return conv

    def samples(self):
        """(LDV in m/s on the own axis, t0, sample interval, first sample) for the trace: the kept part of
        the velocity, else the whole record built."""
        if self.velocity is not None:
            return self.velocity, self.t_first, self.sample_interval, self.velocity_first
        src = self.build()
        return src.ldv, src.t0, src.sample_interval, 0


class _Arena:
    """One buffer for the kept LDV samples of a lazily read folder's ok shots, from their first stage until
    their traces are on the grid.  Thousands of separate arrays, all alive together and then freed, would
    leave their memory in the process's heap (not handed back to the system, so later stages would add
    to it); one buffer is one allocation, returned at once when the last view of it goes.  Only the
    part written is resident (``np.empty``: pages are touched when written)."""

    def __init__(self, n: int):
        self.buf = np.empty(int(n))
        self.used = 0

    @classmethod
    def for_shots(cls, shots):
        """An arena for the released shots' samples (None when every shot is held)."""
        n = sum(s.n_samples for s in shots if s.releasable and not s.held)
        return cls(n) if n else None

    def put(self, a):
        """A view of the arena holding a copy of `a` (a copy of its own when the arena is full)."""
        n = a.size
        if self.used + n > self.buf.size:
            return np.array(a)
        out = self.buf[self.used:self.used + n]
        out[:] = a
        self.used += n
        return out


def _kept_range(conv, rec, opts, n):
    """Samples [lo, hi) of a record that its trace can use: all of it for the "records" rule (the window
    is not known yet), else the window's own-axis span (with room for the Hertz time rescaling) plus
    the interpolation kernel's reach, which grows when the grid is coarser than the record."""
    tw = opts["t_window"]
    if tw is None or n < 2:
        return 0, n
    dt, s_max = conv.sample_interval, opts["time_scale_max"]
    t_imp = rec.impact_time_s + opts["delay_s"]
    need_lo = t_imp + tw[0] * (s_max if tw[0] < 0 else 1.0)
    need_hi = t_imp + tw[1] * (s_max if tw[1] > 0 else 1.0)
    step = max(1.1, opts["grid_dt_max"] * s_max / dt)
    reach = int(math.ceil(HALF_WIDTH * step)) + 2
    lo = max(0, int(math.floor((need_lo - conv.t_first) / dt)) - reach)
    hi = min(n, int(math.ceil((need_hi - conv.t_first) / dt)) + reach + 1)
    return (lo, hi) if lo < hi else (0, n)


def _first_stage(shot: Shot, opts: dict, keep=None):
    """Impact detection and conversion of one shot: (record, _Conversion or None).

    A released shot (:meth:`ldvkit.shot.Shot.release`) is read here, and released again after: an ok
    one keeps only the part of its converted LDV samples its trace can use (``_Conversion.velocity``,
    stored by ``keep(array)``, e.g. :meth:`_Arena.put`) until its trace is computed.  A shot whose file
    can no longer be read is rejected as unreadable.
    """
    held = shot.held
    if not held:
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


#: Shots per task of the first stage's worker processes, at most.
_CHUNK_SHOTS = 16


def _chunk_first_stage(args):
    shots, opts = args
    out = []
    for s in shots:
        rec, conv = _first_stage(s, opts, keep=np.array)      # (an own array: a view would pickle its base)
        if conv is not None:
            conv.raw = None                 # not sent back: the parent holds the raw shot
        out.append((rec, conv))
    return out


def _run_first_stage(shots, opts, *, progress, jobs):
    jobs = int(jobs)
    if jobs < 1:
        raise ValueError(f"jobs = {jobs}: expected >= 1")
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=len(shots), desc="align", unit="shot")
    out = []
    arena = _Arena.for_shots(shots)
    keep = None if arena is None else arena.put
    try:
        if jobs == 1 or len(shots) < 2 * jobs:
            for s in shots:
                out.append(_first_stage(s, opts, keep))
                if bar is not None:
                    bar.update(1)
        else:
            from .._pool import process_pool
            # chunks of at most _CHUNK_SHOTS: what comes back (each ok shot's kept samples) is copied into
            # the arena chunk by chunk, so few records are in flight at once
            size = max(1, min(len(shots) // (4 * jobs), _CHUNK_SHOTS))
            chunks = [(shots[i:i + size], opts) for i in range(0, len(shots), size)]
            with process_pool(jobs, fork=False) as ex:
                for res in ex.map(_chunk_first_stage, chunks):
                    for rec, conv in res:
                        if conv is not None:
                            conv.raw = shots[len(out)]
                            if conv.velocity is not None and keep is not None:
                                conv.velocity = keep(conv.velocity)   # the array that came back is dropped
                        out.append((rec, conv))
                    if bar is not None:
                        bar.update(len(res))
    finally:
        if bar is not None:
            bar.close()
    return out


# ---------------------------------------------------------------------------------------------------
# the common window
# ---------------------------------------------------------------------------------------------------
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


# ---------------------------------------------------------------------------------------------------
# the pipeline
# ---------------------------------------------------------------------------------------------------
def process(shotset, *, method: str = "hertz", t_window="records", dt: float | None = None,
            tolerance_samples: float = 2.0, xcorr_check: bool = True, xcorr_span: str = "signal",
            progress: bool = False, jobs: int = 1, polarity: int | None = None, threshold: float | None = None,
            v0_nominal: float | None = None, v0_reference=None) -> Processed:
    """Find every shot's impact, convert the LDV channel to velocity and align the shots on one grid.

    Parameters
    ----------
    shotset : ShotSet or sequence of Shot
        The raw shots (own time axes, volts); ``shotset.experiment`` supplies the decoder scale, beam
        angle, ``delay_s`` and trigger polarity where a shot's metadata lacks them.  Never modified.
    method : {"hertz", "threshold"}
        Impact detection (:func:`~ldvkit.align.find_impact`).
    t_window : "records", (float, float), None or "auto", s
        Common grid range from the impact.  ``"records"`` (default; None is the same, except that
        with no ok shot None raises while "records" returns a Processed with an empty grid): the span every
        ok shot's record covers, from the latest start to the earliest end relative to each shot's
        impact (with room for its Hertz time rescaling); a record covering less than half of the
        median span is rejected (``ReasonCode.SHORT_RECORD``), one shorter than 0.9 of it is
        flagged.  ``(t0, t1)``: that window, explicitly (shots whose record does not hold it are
        rejected at the record's edge).  ``"auto"``: the former default, :data:`LEGACY_WINDOW`
        (-0.1..1.5 ms) falling back to the records' span when no record holds it.
        ``Processed.window`` says which window was used and why.
    dt : float, optional, s
        Grid step (default: the median sample interval of the ok shots: the recorder's).
    tolerance_samples : float, samples
        A shot whose cross-correlation lag against the median of its particle's other repetitions
        exceeds this is rejected (needs 3 or more ok repetitions; with 2 the disagreement is flagged).
        The traces are Hertz-rescaled to the nominal v0 before correlating, so v0 scatter does not
        count; on the synthetic default the lags are ~0.03 sample RMS.  The default, 2 samples, leaves
        room for what synthetic data lacks (a v0 known to ~0.5 %, i.e. ~1 sample of time scale at
        1 ms, dissipation) while catching gross misalignments.
    xcorr_check : bool
        Run that check.
    xcorr_span : {"signal", "all"}
        ``"signal"`` (default): compare only where the particle's median trace exceeds 5 noise sigma
        (from its first to its last such sample, 32 samples margin each side); a particle whose
        median never reaches 10 sigma is flagged "no signal to cross-check" and not compared.
        ``"all"``: the whole window (the former rule).
    progress : bool
        Show a tqdm bar over the shots.
    jobs : int
        Worker processes for impact detection and conversion (1: in this process).
    polarity : {1, -1}, optional
        Trigger polarity (default ``experiment.trigger.polarity``, else 1).
    threshold : float, optional, V
        Trigger level (see :func:`~ldvkit.align.find_impact`).
    v0_nominal : float, optional, m/s
        Nominal striker velocity the traces are Hertz-rescaled to (default
        ``experiment.striker.velocity_m_s``, else the mean of the shots' known v0).
    v0_reference : callable, optional
        ``v0_reference(particle, t_max)`` -> the model's peak speed (m/s) of that particle within
        ``t_max`` s of an impact at the nominal v0 (the report passes its simulation's).  Used only when
        shots without a stated v0 fall into several velocity groups: the group the LDV traces say was
        struck at the nominal anchors the scale (:func:`ldvkit.align.v0.estimate_v0`).

    Returns
    -------
    Processed

    Raises
    ------
    ValueError
        For an unknown method or window rule, a bad window or grid step, or when no shot is ok and
        the window comes from the records (no grid; the reasons are in the message).  With an
        explicit window and no ok shot, a Processed without shots is returned (its records say why).

    Notes
    -----
    The records' reason codes (:class:`~ldvkit.records.ReasonCode`): no particle number, outside
    the chain, missing channel, no impact, record edge, saturated (over-range +-inf samples, or a
    clipped flat top: 4 or more consecutive samples at the record's extreme value where the flanks'
    parabola rises more than 3 noise sigma above it), bad LDV signal (NaN samples), conversion, short record,
    duplicate, repetitions disagree (the reason names the compared span), and unreadable for
    ``shotset.errors`` (with the manifest's particle, repetition and v0 when known).  Flags (kept,
    not rejected; :class:`~ldvkit.records.FlagCode`): v0 unknown (stitched without Hertz rescaling),
    a poor Hertz fit, possible clipping, a short record, two repetitions disagreeing, no signal to
    cross-check, at rest (a constant LDV record: no motion recorded).
    """
    if method not in METHODS:
        raise ValueError(f"Unknown method: {method!r}; use one of {list(METHODS)}")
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
    if dt is not None and not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt = {dt!r}: expected a positive grid step in s")
    if not tolerance_samples > 0:
        raise ValueError(f"tolerance_samples = {tolerance_samples!r}: expected > 0")
    if xcorr_span not in ("signal", "all"):
        raise ValueError(f"xcorr_span = {xcorr_span!r}: expected 'signal' or 'all'")
    if isinstance(shotset, ShotSet):
        shots, exp, folder = list(shotset.shots), shotset.experiment, shotset.folder
        errors, ignored = [UnreadableFile.of(e) for e in shotset.errors], list(shotset.ignored_files)
    else:
        shots, exp, folder, errors, ignored = list(shotset), None, None, [], []
    if polarity is None:
        polarity = exp.trigger.polarity if exp is not None else 1
    delay = float(exp.ldv.delay_s) if exp is not None else 0.0
    v0s = [s.meta.striker_velocity_m_s for s in shots if s.meta.striker_velocity_m_s]
    v0s = [v for v in v0s if math.isfinite(v) and v > 0]
    if v0_nominal is None:
        if exp is not None:
            v0_nominal = float(exp.striker.velocity_m_s)
        elif v0s:
            v0_nominal = float(np.mean(v0s))
    s_max = max([1.0] + [hertz_scales(v, v0_nominal)[0] for v in v0s])
    if len(v0s) < len(shots):
        # some v0 will be estimated (ldvkit.align.v0): room for shots down to half the nominal
        s_max = max(s_max, 2.0 ** 0.2)
    # the coarsest grid step possible (dt, else the median of the shots' intervals): how far the
    # interpolation kernel reaches into a record (the part of a released record kept, _kept_range)
    steps = [s.sample_interval for s in shots if s.n_samples > 1]
    grid_dt_max = float(dt) if dt is not None else float(max(steps, default=0.0))
    opts = dict(method=method, polarity=polarity, threshold=threshold, delay_s=delay, t_window=t_window,
                time_scale_max=s_max, experiment=exp, grid_dt_max=grid_dt_max)

    results = _run_first_stage(shots, opts, progress=progress, jobs=jobs)
    window = None
    if (rule == "auto" and not any(r.ok for r, _ in results)
            and any(r.reason_code is ReasonCode.RECORD_EDGE for r, _ in results)):
        # no record covers the legacy window: align on the largest window every shot covers
        retry = _run_first_stage(shots, {**opts, "t_window": None}, progress=progress, jobs=jobs)
        if any(r.ok for r, _ in retry):
            results, t_window, rule = retry, None, "records (fallback)"
    records = [r for r, _ in results]
    # duplicates: the first ok shot of a (particle, repetition) wins
    seen = {}
    for rec, conv in results:
        if not rec.ok:
            continue
        key = (rec.particle, rec.repetition)
        if key in seen:
            rec.reject(ReasonCode.DUPLICATE, f"duplicate of particle {key[0]} repetition {key[1]} "
                                             f"(also given by {seen[key]})")
        else:
            seen[key] = rec.file
    ok = [(rec, conv) for rec, conv in results if rec.ok]
    # shots without a stated striker velocity: estimated from their trigger peaks (ldvkit.align.v0)
    v0_estimate = estimate_v0([rec for rec, _ in ok], v0_nominal, reference=v0_reference)
    if not ok and (need_grid or rule == "records (fallback)" or not shots):
        lines = "; ".join(f"{r.file}: {r.reason}" for r in records[:10])
        raise ValueError(f"no shot could be aligned ({len(records)} shots) and t_window=None leaves no grid: {lines}")
    # window and grid
    if dt is None:
        dt = float(np.median([c.sample_interval for _, c in ok] if ok else [s.sample_interval for s in shots]))
    empty = not ok and t_window is None
    if empty:
        # nothing to align ("records" rule): an empty grid; the records say why
        window = WindowChoice((0.0, 0.0), rule, "no ok shot: no common window")
        t_window, t = (0.0, 0.0), np.zeros(0)
    elif t_window is None and rule == "records":
        t_window, window = _window_from_records(ok, delay, v0_nominal)
        ok = [(rec, conv) for rec, conv in ok if rec.ok]
    elif t_window is None:          # the legacy fallback
        lo = max(c.t_first - r.impact_time_s - delay for r, c in ok)
        hi = min((c.t_last - r.impact_time_s - delay) / s_max for r, c in ok)
        t_window = (lo, hi)
        window = WindowChoice(t_window, rule, f"no shot's record covers the default window "
                                              f"{LEGACY_WINDOW[0] * 1e3:g}..{LEGACY_WINDOW[1] * 1e3:g} ms from the "
                                              f"impact: aligned on the largest window every ok shot covers, "
                                              f"{lo * 1e3:.4g}..{hi * 1e3:.4g} ms")
    else:
        what = "the legacy default" if rule == "auto" else "chosen explicitly"
        window = WindowChoice(t_window, rule, f"common window {t_window[0] * 1e3:.4g}..{t_window[1] * 1e3:.4g} ms "
                                              f"from the impact ({what})")
    if not empty:
        k0 = math.ceil(t_window[0] / dt - 1e-6)
        k1 = math.floor(t_window[1] / dt + 1e-6)
        if k1 <= k0:
            raise ValueError(f"t_window {t_window} holds no sample of step {dt:g} s")
        t = np.arange(k0, k1 + 1) * dt
    for e in errors:
        rec = ShotRecord(e.file, e.particle, e.repetition, striker_velocity_m_s=e.striker_velocity_m_s,
                         notes=getattr(e, "notes", None))
        records.append(rec.reject(ReasonCode.UNREADABLE, f"unreadable: {e.reason}"))
    out = Processed([], records, t, exp, folder, {}, delay, ignored, v0_nominal, window,
                    exp.chain.n_beads if exp is not None else None)
    # the Hertz-rescaled trace of every ok shot, once, written into one (repetition, particle, time)
    # array over the inventory (stitch hands it on as the map's v without a copy)
    p_index = {p: i for i, p in enumerate(out.particle_range)}
    r_index = {r: i for i, r in enumerate(out.repetitions)}
    # (np.empty: a cell's pages are first touched when its trace is written; cells without an ok shot
    # are set to NaN after)
    cube = np.empty((len(r_index), len(p_index), t.size))
    filled = np.zeros(cube.shape[:2], dtype=bool)
    items = []
    for rec, conv in ok:
        ts, amp, rescaled = hertz_scales(rec.v0_m_s, v0_nominal)
        cell = (r_index[rec.repetition], p_index[rec.particle])
        row = cube[cell]
        ldv, t0, step, first = conv.samples()      # transient: one converted record at a time
        row[:] = aligned_trace(ldv, t0, step, rec.impact_time_s, t, delay_s=delay, time_scale=ts,
                               amplitude_scale=amp, first_sample=first)
        del ldv
        conv.velocity = None
        filled[cell] = True
        items.append(AlignedShot(rec, conv, row, t, delay, ts, amp, rescaled))
    cube[~filled] = np.nan
    for _, conv in results:                 # the last views of the kept samples: their arena is freed now
        if conv is not None:
            conv.velocity = None
    if xcorr_check:
        _xcorr_check(items, t, tolerance_samples, xcorr_span)
    for it in items:
        if not it.record.ok:
            it.trace[:] = np.nan            # a rejected shot leaves its cell of the inventory empty
    out.items = [it for it in items if it.record.ok]
    out.traces = cube
    out.options = dict(method=method, t_window=tuple(float(x) for x in t_window), dt=dt,
                       tolerance_samples=tolerance_samples, xcorr_check=xcorr_check, xcorr_span=xcorr_span,
                       polarity=polarity, threshold=threshold, delay_s=delay,
                       window_fallback=not empty and _short_of_legacy(rule, t_window), window=window.to_json(),
                       v0_nominal=v0_nominal, interpolation=INTERPOLATION, v0_estimate=v0_estimate.to_json())
    return out


# ---------------------------------------------------------------------------------------------------
# the repetition cross-check
# ---------------------------------------------------------------------------------------------------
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
