"""Shot and ShotSet: one LDV acquisition and the shots of one experiment.

The design follows ObsPy's Trace/Stats: samples live in arrays, metadata in
:class:`ShotMeta`; derived quantities (number of samples, sample interval,
duration) are computed from the data and never stored twice.  Processing
methods work in place, return ``self`` so calls chain, and append one line to
``shot.meta.processing`` only after they succeeded.
"""
from __future__ import annotations

import copy as _copy
from dataclasses import dataclass, field
from typing import Iterator, Mapping, NamedTuple

import numpy as np

from ._html import table

__all__ = ["Shot", "ShotMeta", "ShotSet", "UnreadableFile", "ExcludedShot", "inventory_gaps"]


@dataclass
class ShotMeta:
    """Metadata of one shot.

    Attributes
    ----------
    particle : int or None
        Measured particle, 1-based (particle 1 is the sensor bead the striker hits).
    repetition : int or None
        Repetition number, 1-based.
    angle_deg : float or None
        LDV beam angle to the chain axis, degrees (velocity = measured / cos(angle)).
    scale_m_s_per_V : float or None
        Decoder sensitivity, (m/s)/V, for an LDV channel recorded in volts.
    striker_velocity_m_s : float or None
        Striker impact velocity of this shot, m/s; None when unknown.
    ldv_channel, trigger_channel : str or None
        Names of the LDV and trigger (sensor bead) channels in ``Shot.channels``.
    source : str or None
        File (or ``file1+file2`` / ``file#k``) the shot was read from.
    format : str or None
        Reader format name (``native``, ``keysight``, ...).
    record : int or None
        Record number (1-based) within a multi-record file.
    case : str or None
        Paper case name (AR1, R1, AR2, R2) when known.
    notes : str or None
        Free text about the shot (the manifest's ``notes`` column), shown in the report's shot table.
    header : dict
        Raw header key/values as read from the file (strings, never evaluated).
    processing : list of str
        Operations applied, in order; appended only after success.
    """

    particle: int | None = None
    repetition: int | None = None
    angle_deg: float | None = None
    scale_m_s_per_V: float | None = None
    striker_velocity_m_s: float | None = None
    ldv_channel: str | None = None
    trigger_channel: str | None = None
    source: str | None = None
    format: str | None = None
    record: int | None = None
    case: str | None = None
    notes: str | None = None
    header: dict = field(default_factory=dict)
    processing: list = field(default_factory=list)


class Shot:
    """One acquisition: a time axis, named channels with units, and metadata.

    Parameters
    ----------
    time : array_like, shape (n_t,), s
        Sample times on the recorder's own axis (strictly increasing).
    channels : mapping of str to array_like, each shape (n_t,)
        Channel samples (volts for raw LDV/trigger channels; m/s after conversion).
    units : mapping of str to str, optional
        Unit of each channel (default ``"V"``).
    meta : ShotMeta or dict, optional
        Metadata; a dict is passed to :class:`ShotMeta`.

    Raises
    ------
    ValueError
        If the time axis is not 1-D, not strictly increasing, or a channel's
        length differs from it.

    Notes
    -----
    A shot read from a file (:func:`ldvkit.io.read_folder`) knows how to read its samples again
    (its *loader*): :meth:`release` drops ``time`` and ``channels`` from memory, and the next
    access to either reads the file again (the file is only read, never written).  While released,
    ``n_samples``, ``t0``, ``duration``, ``sample_interval`` and ``sample_rate`` are answered
    without reading, and pickling sends the loader instead of the samples (a worker process reads
    the file itself).  A shot built in memory has no loader and always holds its samples.
    """

    # samples (None while released), how to read them again, and (n, t0, t_last) while released
    _time = None
    _channels = None
    _loader = None
    _span = None

    def __init__(self, time, channels: Mapping[str, np.ndarray], units: Mapping[str, str] | None = None,
                 meta: ShotMeta | dict | None = None):
        t = np.asarray(time)
        if t.dtype.kind != "f":
            t = t.astype(np.float64)
        if t.ndim != 1:
            raise ValueError(f"time must be 1-D, got shape {t.shape}")
        if t.size >= 2 and not np.all(np.diff(t) > 0):
            i = int(np.argmax(~(np.diff(t) > 0)))
            raise ValueError(f"time must be strictly increasing; sample {i + 1} ({t[i + 1]!r} s) "
                             f"does not follow sample {i} ({t[i]!r} s)")
        chans = {}
        for name, data in channels.items():
            a = np.asarray(data)
            if a.dtype.kind != "f":
                a = a.astype(np.float64)
            if a.shape != t.shape:
                raise ValueError(f"channel {name!r} has shape {a.shape}, expected {t.shape} like the time axis")
            chans[str(name)] = a
        self.time = t
        self.channels = chans
        self.units = {name: "V" for name in chans}
        if units:
            unknown = set(units) - set(chans)
            if unknown:
                raise ValueError(f"units given for unknown channels {sorted(unknown)}; channels are {sorted(chans)}")
            self.units.update({str(k): str(v) for k, v in units.items()})
        if meta is None:
            meta = ShotMeta()
        elif isinstance(meta, dict):
            meta = ShotMeta(**meta)
        self.meta = meta

    # ---- samples: held, or read again from the file ------------------------------------------
    @property
    def time(self) -> np.ndarray:
        """Sample times on the recorder's own axis, s (read again from the file after :meth:`release`)."""
        if self._time is None and self._loader is not None:
            self._load()
        return self._time

    @time.setter
    def time(self, value):
        self._time = value

    @property
    def channels(self) -> dict:
        """``{name: samples}`` (read again from the file after :meth:`release`)."""
        if self._channels is None and self._loader is not None:
            self._load()
        return self._channels

    @channels.setter
    def channels(self, value):
        self._channels = value

    @property
    def held(self) -> bool:
        """True while the samples are in memory (always, for a shot without a loader)."""
        return self._time is not None

    @property
    def releasable(self) -> bool:
        """True when the shot can read its samples again (:meth:`release` frees memory)."""
        return self._loader is not None

    def attach_loader(self, loader) -> "Shot":
        """Give the shot a way to read its samples again: ``loader() -> (time, channels, units)``.

        The loader must return the samples the shot holds now (a picklable callable, so that a
        worker process can call it).  Returns ``self``.
        """
        self._loader = loader
        return self

    def release(self) -> "Shot":
        """Drop the samples from memory; the next access to ``time`` or ``channels`` reads them again.

        Only a shot with a loader (read from a file) releases; for any other shot this does nothing.
        Metadata (``meta``, ``units``) is kept.  Returns ``self``.
        """
        if self._loader is not None and self._time is not None:
            t = self._time
            self._span = (int(t.size), float(t[0]) if t.size else float("nan"),
                          float(t[-1]) if t.size else float("nan"))
            self._time = self._channels = None
        return self

    def load(self) -> "Shot":
        """Read the samples again now, if released (for an error at a chosen place); returns ``self``."""
        if self._time is None and self._loader is not None:
            self._load()
        return self

    def _load(self):
        time, channels, units = self._loader()
        new = Shot(time, channels, units)
        n, t0, t1 = self._span if self._span is not None else (None, None, None)
        if n is not None and (new.n_samples != n or (n and (float(new._time[0]) != t0 or float(new._time[-1]) != t1))):
            raise ValueError(f"{self.meta.source or 'shot'}: the file changed since it was first read "
                             f"({n} samples from {t0!r} to {t1!r} s then, {new.n_samples} samples from "
                             f"{float(new._time[0]) if new.n_samples else float('nan')!r} s now)")
        self._time, self._channels = new._time, new._channels
        self.units = {**new.units, **self.units}

    def __getstate__(self):
        state = dict(self.__dict__)
        if self._loader is not None and self._time is None:
            state.pop("_time", None)
            state.pop("_channels", None)
        return state

    # ---- derived quantities (never stored) ---------------------------------------------------
    @property
    def n_samples(self) -> int:
        """Number of samples."""
        if self._time is None and self._span is not None:
            return self._span[0]
        return int(self.time.size)

    def _ends(self):
        """(n, first time, last time) without reading a released shot again."""
        if self._time is None and self._span is not None:
            return self._span
        t = self.time
        return int(t.size), (float(t[0]) if t.size else float("nan")), (float(t[-1]) if t.size else float("nan"))

    @property
    def sample_interval(self) -> float:
        """Mean sample interval, s (from the time axis)."""
        n, t0, t1 = self._ends()
        if n < 2:
            return float("nan")
        return float((t1 - t0) / (n - 1))

    @property
    def sample_rate(self) -> float:
        """Sample rate, Hz (1 / sample_interval)."""
        return 1.0 / self.sample_interval

    @property
    def t0(self) -> float:
        """Time of the first sample, s."""
        n, t0, _ = self._ends()
        if n == 0:
            raise IndexError("t0 of a shot without samples")
        return t0

    @property
    def t_last(self) -> float:
        """Time of the last sample, s."""
        n, _, t1 = self._ends()
        if n == 0:
            raise IndexError("t_last of a shot without samples")
        return t1

    @property
    def duration(self) -> float:
        """Time spanned by the record, s (last minus first sample time)."""
        n, t0, t1 = self._ends()
        return float(t1 - t0) if n else 0.0

    @property
    def saturated(self) -> bool:
        """True when any sample of any channel is +-inf (instrument over-range)."""
        return any(bool(np.isinf(a).any()) for a in self.channels.values())

    def saturated_channels(self) -> list[str]:
        """Names of channels holding over-range (+-inf) samples."""
        return [n for n, a in self.channels.items() if np.isinf(a).any()]

    @property
    def ldv(self) -> np.ndarray:
        """Samples of the LDV channel (``meta.ldv_channel``)."""
        return self.channel(self.meta.ldv_channel, "LDV")

    @property
    def trigger(self) -> np.ndarray:
        """Samples of the trigger channel (``meta.trigger_channel``)."""
        return self.channel(self.meta.trigger_channel, "trigger")

    def channel(self, name: str | None, role: str = "requested") -> np.ndarray:
        """Samples of channel `name`; KeyError naming the available channels otherwise."""
        if name is None:
            raise KeyError(f"no {role} channel set for shot {self.label}; channels are {list(self.channels)}")
        if name not in self.channels:
            raise KeyError(f"{role} channel {name!r} not in shot {self.label}; channels are {list(self.channels)}")
        return self.channels[name]

    @property
    def label(self) -> str:
        """Short human label: source file and particle/repetition."""
        parts = []
        if self.meta.source:
            parts.append(str(self.meta.source))
        if self.meta.particle is not None:
            parts.append(f"particle {self.meta.particle}")
        if self.meta.repetition is not None:
            parts.append(f"repetition {self.meta.repetition}")
        return ", ".join(parts) if parts else "<unnamed shot>"

    # ---- bookkeeping -------------------------------------------------------------------------
    def log(self, message: str) -> "Shot":
        """Append `message` to the processing log (call only after the operation succeeded).

        Returns
        -------
        Shot
            ``self`` (modified in place).
        """
        self.meta.processing.append(str(message))
        return self

    def copy(self) -> "Shot":
        """Deep copy (arrays and metadata), held in memory (a released shot is read, copied and
        released again; the copy has no loader: it is no longer the file's)."""
        held = self.held
        out = Shot(self.time.copy(), {k: v.copy() for k, v in self.channels.items()}, dict(self.units),
                   _copy.deepcopy(self.meta))
        if not held:
            self.release()
        return out

    def replace_data(self, time, channels: Mapping[str, np.ndarray] | None = None,
                     units: Mapping[str, str] | None = None) -> "Shot":
        """Replace the time axis and (optionally) channels in place, re-validating shapes.

        Returns
        -------
        Shot
            ``self`` (modified in place). The processing log is not touched: the caller logs.
        """
        new = Shot(time, self.channels if channels is None else channels,
                   {**self.units, **(units or {})} if channels is None else units, self.meta)
        self.time, self.channels, self.units = new.time, new.channels, new.units
        self._loader = self._span = None     # the samples no longer are the file's
        return self

    def __repr__(self) -> str:
        return (f"Shot({self.label}: {self.n_samples} samples, dt={self.sample_interval:.4g} s, "
                f"t0={self.t0 if self.n_samples else float('nan'):.4g} s, channels={list(self.channels)})")


def inventory_gaps(particles, repetitions, have) -> dict[int, list[int]]:
    """The gaps of a particle x repetition inventory: the one rule behind every ``missing``.

    Parameters
    ----------
    particles : iterable of int
        The particle range to look at (e.g. first to last listed).
    repetitions : iterable of int
        The repetitions expected of every particle.
    have : set of (int, int)
        The (particle, repetition) pairs present.

    Returns
    -------
    dict of int to list of int
        ``{particle: [repetitions not in have]}``, only for particles with a gap.

    Examples
    --------
    >>> inventory_gaps(range(1, 4), [1, 2], {(1, 1), (1, 2), (3, 2)})
    {2: [1, 2], 3: [1]}
    """
    reps = list(repetitions)
    out = {}
    for p in particles:
        gap = [r for r in reps if (p, r) not in have]
        if gap:
            out[int(p)] = gap
    return out


class UnreadableFile(tuple):
    """A listed file that could not be read: ``(file, reason)``, keeping what the manifest said of it.

    It is a 2-tuple (``file, reason = item`` and ``dict(shotset.errors)`` work) with the manifest's
    identity of the shot as attributes, so the shot keeps its place in the inventory.

    Parameters
    ----------
    file : str
        The file as named in the manifest (or the relative path).
    reason : str
        Why it could not be read.
    particle, repetition : int, optional
        From the manifest row (None without a manifest).
    striker_velocity_m_s : float, optional, m/s
        From the manifest row (None when not given).
    notes : str, optional
        The manifest row's ``notes`` cell (None when empty).

    Examples
    --------
    >>> e = UnreadableFile("p03_r2.csv", "line 4: 'x' is not a number", particle=3, repetition=2)
    >>> file, reason = e
    >>> e == ("p03_r2.csv", "line 4: 'x' is not a number"), e.particle
    (True, 3)
    """

    def __new__(cls, file, reason, particle=None, repetition=None, striker_velocity_m_s=None, notes=None):
        self = super().__new__(cls, (str(file), str(reason)))
        self.notes = None if notes is None else str(notes)
        self.particle = None if particle is None else int(particle)
        self.repetition = None if repetition is None else int(repetition)
        self.striker_velocity_m_s = None if striker_velocity_m_s is None else float(striker_velocity_m_s)
        return self

    @classmethod
    def of(cls, item) -> "UnreadableFile":
        """An UnreadableFile from one ``ShotSet.errors`` entry (an UnreadableFile or a (file, reason) pair)."""
        if isinstance(item, cls):
            return item
        return cls(item[0], item[1])

    @property
    def file(self) -> str:
        return self[0]

    @property
    def reason(self) -> str:
        return self[1]

    def __getnewargs__(self):
        return (self[0], self[1], self.particle, self.repetition, self.striker_velocity_m_s, self.notes)

    def __repr__(self) -> str:
        return (f"UnreadableFile({self[0]!r}, {self[1]!r}, particle={self.particle!r}, "
                f"repetition={self.repetition!r}, striker_velocity_m_s={self.striker_velocity_m_s!r})")


class ExcludedShot(NamedTuple):
    """A manifest row marked ``exclude``: listed in the report, never read, not a rejection.

    Attributes
    ----------
    file : str
        The file as named in the manifest (``+`` / ``#k`` included).
    particle, repetition : int
        From the manifest row.
    notes : str or None
        The row's ``notes`` cell (e.g. why it was excluded).
    """

    file: str
    particle: int
    repetition: int
    notes: str | None = None


class ShotSet:
    """The shots of one experiment, with its description.

    Parameters
    ----------
    shots : sequence of Shot
    experiment : ldvkit.experiment.Experiment, optional
        Chain, striker, LDV and trigger setup (from ``experiment.toml``).
    folder : str, optional
        Folder the shots were read from.
    ignored_files : list of str, optional
        Files in the folder that were not read (relative paths).
    errors : list of UnreadableFile or (str, str), optional
        ``(file, reason)`` for listed files that could not be read at all (each kept as an
        :class:`UnreadableFile`, which also carries the manifest's particle, repetition and v0).
    ignored_reasons : dict of str to str, optional
        Why each ignored file was not read (``{file: reason}``; files of `ignored_files`).
    duplicate_files : list of (str, str), optional
        ``(kept_file, dropped_file)``: files (or manifest rows) with byte-identical content, read once
        (:meth:`duplicates` is another thing: shots that give the same particle and repetition).
    excluded : list of ExcludedShot, optional
        Manifest rows marked ``exclude``: ``(file, particle, repetition, notes)``, not read.
    """

    def __init__(self, shots=(), experiment=None, folder=None, ignored_files=None, errors=None, *,
                 ignored_reasons=None, duplicate_files=None, excluded=None):
        self.shots = list(shots)
        self.experiment = experiment
        self.folder = folder
        self.ignored_files = list(ignored_files or [])
        self.errors = [UnreadableFile.of(e) for e in (errors or [])]
        self.ignored_reasons = dict(ignored_reasons or {})
        self.duplicate_files = [(str(k), str(d)) for k, d in (duplicate_files or [])]
        self.excluded = [ExcludedShot(*e) for e in (excluded or [])]

    def __iter__(self) -> Iterator[Shot]:
        return iter(self.shots)

    def __len__(self) -> int:
        return len(self.shots)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return self._with(self.shots[i])
        return self.shots[i]

    def _with(self, shots) -> "ShotSet":
        return ShotSet(shots, self.experiment, self.folder, self.ignored_files, self.errors,
                       ignored_reasons=self.ignored_reasons, duplicate_files=self.duplicate_files, excluded=self.excluded)

    def select(self, particle=None, repetition=None) -> "ShotSet":
        """Shots of the given particle(s) and/or repetition(s) (an int or a collection)."""
        def ok(value, want):
            if want is None:
                return True
            if np.isscalar(want):
                return value == want
            return value in set(want)
        return self._with([s for s in self.shots if ok(s.meta.particle, particle) and ok(s.meta.repetition, repetition)])

    @property
    def particles(self) -> list[int]:
        """Sorted particle numbers present."""
        return sorted({s.meta.particle for s in self.shots if s.meta.particle is not None})

    @property
    def repetitions(self) -> list[int]:
        """Sorted repetition numbers present."""
        return sorted({s.meta.repetition for s in self.shots if s.meta.repetition is not None})

    def missing(self) -> dict[int, list[int]]:
        """Repetitions missing per particle, relative to the union of repetitions.

        Also lists particles absent between the first and last measured particle
        (with every repetition missing).

        Returns
        -------
        dict of int to list of int
            ``{particle: [missing repetitions]}``, only for particles with gaps.
        """
        parts = self.particles
        have = {(s.meta.particle, s.meta.repetition) for s in self.shots}
        return inventory_gaps(range(parts[0], parts[-1] + 1) if parts else [], self.repetitions, have)

    def duplicates(self) -> dict[tuple[int, int], list[str]]:
        """(particle, repetition) pairs given by more than one shot, with their sources (files of
        identical content are in :attr:`duplicate_files` instead: they were read once)."""
        seen: dict[tuple, list] = {}
        for s in self.shots:
            seen.setdefault((s.meta.particle, s.meta.repetition), []).append(s.meta.source)
        return {k: v for k, v in seen.items() if len(v) > 1}

    def copy(self) -> "ShotSet":
        """Deep copy of every shot (experiment shared, it is not modified by processing)."""
        return ShotSet([s.copy() for s in self.shots], self.experiment, self.folder,
                       list(self.ignored_files), list(self.errors), ignored_reasons=self.ignored_reasons,
                       duplicate_files=self.duplicate_files, excluded=self.excluded)

    def __repr__(self) -> str:
        return (f"ShotSet({len(self.shots)} shots, particles {self.particles[:1]}..{self.particles[-1:]}, "
                f"repetitions {self.repetitions}, folder={self.folder!r})")

    def _repr_html_(self) -> str:
        """Jupyter: a table of the set (shots, particles, repetitions, gaps, files not read)."""
        parts = self.particles
        gaps = self.missing()
        rows = [("shots", len(self.shots)),
                ("particles", f"{parts[0]}..{parts[-1]} ({len(parts)})" if parts else "none"),
                ("repetitions", ", ".join(str(r) for r in self.repetitions) or "none"),
                ("missing (particle: repetitions)",
                 "; ".join(f"{p}: {', '.join(map(str, r))}" for p, r in list(gaps.items())[:20])
                 + (" ..." if len(gaps) > 20 else "") or "none"),
                ("duplicates", len(self.duplicates())),
                ("unreadable files", len(self.errors)),
                ("ignored files", len(self.ignored_files))]
        if self.folder:
            rows.append(("folder", self.folder))
        return table("ShotSet", rows)
