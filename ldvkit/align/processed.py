"""The processed-set type: :class:`Processed` (what :func:`ldvkit.align.process` returns), the
:class:`AlignedShot` of each ok shot and the :class:`WindowChoice` of the common window."""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from .._html import table
from ..shot import Shot, inventory_gaps
from .convert import align_shot, aligned_message

__all__ = ["AlignedShot", "Processed", "WindowChoice"]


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
    """One ok shot after :func:`~ldvkit.align.process`: its record, its converted source and its aligned trace.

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
        """The input shot, as given to :func:`~ldvkit.align.process` (never modified)."""
        return self._conversion.raw

    @property
    def processing(self) -> list:
        """The processing log of :attr:`aligned` (``aligned.meta.processing``), without reading a released
        shot again: the converted shot's log, kept from the first stage, and the alignment line."""
        if self._aligned is not None:
            return list(self._aligned.meta.processing)
        return list(self._conversion.processing) + [aligned_message(self.record.impact_time_s, self._t,
                                                                    delay_s=self._delay)]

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
        The options :func:`~ldvkit.align.process` ran with (``options["window"]`` is ``window.to_json()``).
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
