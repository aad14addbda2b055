"""Memory handling of the alignment: no converted copy of every record, released (lazily read) shots.

* :class:`_Conversion`: how one ok shot converts to velocity (the raw shot and the recipe), rebuilt
  when needed instead of held;
* :class:`_Arena`: one buffer for the kept LDV samples of released shots, from their first stage until
  their traces are on the common grid;
* :func:`_kept_range`: the part of a record its trace can use (an explicit window keeps only that).

How a shot is read, checked and released in turn: :func:`ldvkit.align.shot_checks._first_stage`.
"""
from __future__ import annotations

import copy
import math

import numpy as np

from ..shot import Shot
from .bandlimited import HALF_WIDTH
from .convert import remove_baseline, to_velocity

#: Samples (float64) per buffer of a growing :class:`_Arena` (16 MiB).
_ARENA_BLOCK = 2 ** 21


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
                 "velocity", "velocity_first", "processing")

    def __init__(self, raw, log, scale, angle, baseline_end):
        self.raw, self.log, self.scale, self.angle, self.baseline_end = raw, log, scale, angle, baseline_end
        self.t_first, self.t_last, self.sample_interval = raw.t0, raw.t_last, raw.sample_interval
        self.velocity = None                # kept LDV samples, m/s: the record's from `velocity_first` on
        self.velocity_first = 0
        self.processing = ()                # the converted shot's processing log (set by its first build)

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
        self.processing = tuple(conv.meta.processing)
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

    def __init__(self, n: int, grow: int = 0):
        self.buf = np.empty(int(n))
        self.used = 0
        self.grow = int(grow)               # > 0: a full arena starts a new buffer of at least this many samples

    @classmethod
    def for_shots(cls, shots):
        """An arena for the released shots' samples (None when every shot is held)."""
        n = sum(s.n_samples for s in shots if s.releasable and not s.held)
        return cls(n) if n else None

    @classmethod
    def growing(cls, block: int | None = None):
        """An arena for shots not known in advance (a folder's shots as they are read): buffers of `block`
        samples (default :data:`_ARENA_BLOCK`; one record's, when longer), each handed back when its last view
        goes."""
        return cls(0, grow=_ARENA_BLOCK if block is None else block)

    def put(self, a):
        """A view of the arena holding a copy of `a` (a copy of its own when the arena is full and does not grow)."""
        n = a.size
        if self.used + n > self.buf.size:
            if not self.grow:
                return np.array(a)
            self.buf, self.used = np.empty(max(n, self.grow)), 0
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

