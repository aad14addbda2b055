"""Reading a shot folder: ``experiment.toml``, the optional ``shots.csv`` manifest and the shot files.

Rules (see :func:`read_folder`): with a manifest exactly the listed files are read; without one,
every ``*.csv`` / ``*.csv.gz`` below the folder is read as a native ldvkit shot.  Every other file
is listed in ``ShotSet.ignored_files``; a listed file that cannot be read (or does not exist) is an
entry of ``ShotSet.errors`` and reading goes on.
"""
from __future__ import annotations

import csv
import math
import warnings
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from ..experiment import read_experiment
from ..shot import Shot, ShotSet, UnreadableFile
from ._common import ShotReadError
from .api import _merge, _read_one

__all__ = ["read_folder", "read_manifest", "ManifestRow"]

MANIFEST = "shots.csv"
EXPERIMENT = "experiment.toml"
_REQUIRED = ("file", "particle", "repetition")
_OPTIONAL = ("striker_velocity_m_s",)


@dataclass
class ManifestRow:
    """One row of ``shots.csv``.

    Attributes
    ----------
    line : int
        1-based line in ``shots.csv``.
    file : str
        The ``file`` cell as written, normalized to ``/`` separators.
    parts : list of str
        The per-channel files (``+`` joined in the cell), LDV first, relative to the folder.
    record : int or None
        The ``#k`` record number, when every part gives the same one (None when none is given or the parts
        give different ones: see `records`).
    records : list of (int or None)
        Each part's ``#k`` record number (None: the file's only record).  Parts may name different records,
        also of one file (``scan.uff#1+scan.uff#2``: two records the file does not say were acquired together
        but the experimenter knows were).
    particle, repetition : int
    striker_velocity_m_s : float or None
    """

    line: int
    file: str
    parts: list
    record: int | None
    particle: int
    repetition: int
    striker_velocity_m_s: float | None
    records: list | None = None

    def __post_init__(self):
        if self.records is None:
            self.records = [self.record] * len(self.parts)


def _positive_int(path, line, col, value) -> int:
    s = value.strip()
    try:
        v = int(s)
    except ValueError:
        raise ShotReadError(path, f"{col} {value!r}, expected a positive integer", line=line) from None
    if v < 1:
        raise ShotReadError(path, f"{col} {v}, expected a positive integer (1-based)", line=line)
    return v


def _split_file_cell(path, line, cell) -> tuple[list[str], list]:
    parts, records = [], []
    for raw in cell.split("+"):
        p = raw.strip().replace("\\", "/")
        rec = None
        if "#" in p:
            p, r = p.rsplit("#", 1)
            rec = _positive_int(path, line, "record number after '#'", r)
        if not p:
            raise ShotReadError(path, f"file {cell!r}: empty file name, expected path[#k][+path[#k]]", line=line)
        pp = PurePosixPath(p)
        if pp.is_absolute() or ".." in pp.parts or (len(p) > 1 and p[1] == ":"):
            raise ShotReadError(path, f"file {p!r} must be a relative path inside the folder", line=line)
        parts.append(str(pp))
        records.append(rec)
    if len(set(zip(parts, records))) != len(parts):
        raise ShotReadError(path, f"file {cell!r}: a '+' joined part is given twice", line=line)
    return parts, records


def read_manifest(path) -> list[ManifestRow]:
    """Parse and validate ``shots.csv``.

    Accepts a UTF-8 BOM, CRLF line ends and ``\\`` path separators.  Columns ``file``,
    ``particle``, ``repetition`` are required, ``striker_velocity_m_s`` optional (empty cell =
    unknown); other columns are ignored with a warning.

    Raises
    ------
    ShotReadError
        Naming ``shots.csv``, the line and the expected value: missing column, non-integer
        particle/repetition, bad velocity, bad path, a (particle, repetition) or file given twice.
    """
    path = Path(path)
    raw = path.read_bytes()
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    lines = text.splitlines()
    reader = csv.reader(lines)
    try:
        header = next(reader)
    except StopIteration:
        raise ShotReadError(path, f"empty manifest, expected a header row with {','.join(_REQUIRED)}", line=1) from None
    header = [h.strip() for h in header]
    missing = [c for c in _REQUIRED if c not in header]
    if missing:
        raise ShotReadError(path, f"missing column(s) {missing}; header is {header}, expected "
                                  f"{','.join(_REQUIRED)}[,striker_velocity_m_s]", line=1)
    extra = [c for c in header if c not in _REQUIRED + _OPTIONAL and c]
    if extra:
        warnings.warn(f"{path}: columns {extra} are not used (known: {', '.join(_REQUIRED + _OPTIONAL)})",
                      stacklevel=3)
    idx = {c: header.index(c) for c in header}
    rows: list[ManifestRow] = []
    seen_pr: dict = {}
    seen_file: dict = {}
    for lineno, cells in enumerate(reader, start=2):
        if not any(c.strip() for c in cells):
            continue
        if len(cells) < len(header):
            cells = cells + [""] * (len(header) - len(cells))
        if len(cells) > len(header) and any(c.strip() for c in cells[len(header):]):
            raise ShotReadError(path, f"{len(cells)} fields, expected {len(header)} like the header", line=lineno)
        cell = cells[idx["file"]].strip()
        if not cell:
            raise ShotReadError(path, "empty file cell, expected a path relative to the folder", line=lineno)
        parts, recs = _split_file_cell(path, lineno, cell)
        rec = recs[0] if len(set(recs)) == 1 else None
        particle = _positive_int(path, lineno, "particle", cells[idx["particle"]])
        rep = _positive_int(path, lineno, "repetition", cells[idx["repetition"]])
        v0 = None
        if "striker_velocity_m_s" in idx:
            s = cells[idx["striker_velocity_m_s"]].strip()
            if s:
                try:
                    v0 = float(s)
                except ValueError:
                    raise ShotReadError(path, f"striker_velocity_m_s {s!r}, expected a number in m/s "
                                              "(or an empty cell when unknown)", line=lineno) from None
                if not (math.isfinite(v0) and v0 > 0):
                    raise ShotReadError(path, f"striker_velocity_m_s {s!r}, expected a positive finite "
                                              "velocity in m/s", line=lineno)
        label = "+".join(p + (f"#{r}" if r is not None else "") for p, r in zip(parts, recs))
        norm = label
        if (particle, rep) in seen_pr:
            raise ShotReadError(path, f"particle {particle} repetition {rep} already given on line "
                                      f"{seen_pr[(particle, rep)]}; expected one row per shot", line=lineno)
        if norm in seen_file:
            raise ShotReadError(path, f"file {cell!r} already listed on line {seen_file[norm]}; expected each "
                                      "file (record) once", line=lineno)
        seen_pr[(particle, rep)] = lineno
        seen_file[norm] = lineno
        rows.append(ManifestRow(lineno, label, parts, rec, particle, rep, v0, list(recs)))
    return rows


def _all_files(folder: Path) -> list[str]:
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file())


def _aliases(shot: Shot) -> dict:
    """``meta.header["channel_aliases"]``: {the file's channel name: [names or fnmatch patterns another export of
    the same record gives it]} (see the Tektronix readers)."""
    h = shot.meta.header if isinstance(shot.meta.header, dict) else {}
    a = h.get("channel_aliases")
    return a if isinstance(a, dict) else {}


def _by_alias(names, aliases: dict, wanted: str) -> list[str]:
    """The channels of `names` that another export of the same record calls `wanted`."""
    from fnmatch import fnmatchcase
    return [c for c in names if any(fnmatchcase(str(wanted), str(p)) for p in aliases.get(c, ()))]


def _alias_text(aliases: dict) -> str:
    """'; REF7 is 'CH1' in another export of the same record' (empty without aliases), for error messages."""
    if not aliases:
        return ""
    said = [f"{c} is {' / '.join(repr(a) for a in al)}" for c, al in aliases.items()]
    return f"; in another export of the same record {', '.join(said)}"


def _role_channel(shot_names, exp_name, role, file, aliases=None):
    if len(shot_names) == 1:
        return shot_names[0][1]
    for orig, new in shot_names:
        if orig == exp_name:
            return new
    hits = _by_alias([o for o, _ in shot_names], aliases or {}, exp_name)
    if len(hits) == 1:
        return dict(shot_names)[hits[0]]
    raise ValueError(f"{file} holds channels {[o for o, _ in shot_names]}; cannot tell which is the {role} "
                     f"(experiment.toml names it {exp_name!r}{_alias_text(aliases or {})})")


def _fill(shot: Shot, experiment, *, particle, repetition, v0, source, names_per_file, disagree) -> Shot:
    m = shot.meta
    hp, hr = m.particle, m.repetition
    if particle is not None:
        if hp is not None and (hp, hr) != (particle, repetition):
            disagree.append(f"{source}: manifest says particle {particle} repetition {repetition}, file header "
                            f"{hp}/{hr} (manifest used)")
        m.particle, m.repetition = particle, repetition
    if m.particle is None or m.repetition is None:
        raise ValueError(f"{source}: particle/repetition unknown (give them in shots.csv or the native header)")
    if v0 is not None:
        m.striker_velocity_m_s = v0
    if names_per_file is not None:          # '+' joined per-channel files: order wins over names
        m.ldv_channel = _role_channel(names_per_file[0][1], experiment.ldv.channel, "LDV", names_per_file[0][0],
                                      names_per_file[0][2])
        m.trigger_channel = _role_channel(names_per_file[1][1], experiment.trigger.channel, "trigger",
                                          names_per_file[1][0], names_per_file[1][2])
    elif m.format != "native":
        m.ldv_channel, m.trigger_channel = experiment.ldv.channel, experiment.trigger.channel
    aliases = _aliases(shot) if names_per_file is None else {}
    for role, attr, key in (("LDV", "ldv_channel", "[ldv] channel"), ("trigger", "trigger_channel",
                                                                     "[trigger] channel")):
        name = getattr(m, attr)
        if name in shot.channels:
            continue
        # the file's own name is kept; experiment.toml may use the name another export of the record gives it
        other = m.trigger_channel if attr == "ldv_channel" else m.ldv_channel
        hits = [c for c in _by_alias(list(shot.channels), aliases, name) if c != other]
        if len(hits) == 1:
            setattr(m, attr, hits[0])
            continue
        raise ValueError(f"{source}: {role} channel {name!r} ({key} in experiment.toml) not in the file; "
                         f"channels are {list(shot.channels)}{_alias_text(aliases)}")
    for key, exp_value in (("angle_deg", experiment.ldv.angle_deg),
                           ("scale_m_s_per_V", experiment.ldv.scale_m_s_per_V)):
        mine = getattr(m, key)
        if mine is None:
            setattr(m, key, float(exp_value))
        elif not math.isclose(mine, exp_value, rel_tol=1e-9, abs_tol=1e-12):
            disagree.append(f"{source}: {key} {mine!r} in the file, {exp_value!r} in experiment.toml (file used)")
    m.source = source
    return shot


class _LastFile:
    """The records of the multi-record file read last, shared by the loaders of one folder read: reading
    record k of a FastFrame/sequence file again does not parse the whole file once per record.  At most
    one file is held; it is not pickled (a worker process keeps its own)."""

    def __init__(self):
        self.key = self.records = None

    def read(self, path: Path, options: dict) -> list:
        st = path.stat()
        key = (str(path), st.st_mtime_ns, st.st_size, repr(sorted(options.items())))
        if key == self.key:
            return self.records
        recs = _read_one(path, **options)
        self.key, self.records = (key, recs) if len(recs) > 1 else (None, None)
        return recs

    def __getstate__(self):
        return {}

    def __setstate__(self, state):
        self.key = self.records = None


class _ShotLoader:
    """Reads one folder shot's samples again (:meth:`ldvkit.shot.Shot.release`): its file(s), its record,
    the per-channel merge, exactly as :func:`read_folder` did.  Module-level and small, so it pickles."""

    __slots__ = ("folder", "parts", "records", "options", "last")

    def __init__(self, folder, parts, records, options, last):
        self.folder, self.parts, self.records, self.options, self.last = folder, list(parts), list(records), \
            options, last

    def __call__(self):
        per = []
        for p, record in zip(self.parts, self.records):
            recs = self.last.read(self.folder / p, self.options)
            k = 0 if record is None else record - 1
            if k >= len(recs):
                raise ShotReadError(self.folder / p, f"record #{k + 1} no longer in the file ({len(recs)} records)")
            per.append(recs[k])
        shot = _merge_named(_part_labels(self.parts, self.records), per)[0] if len(per) > 1 else per[0]
        return shot.time, shot.channels, shot.units


def read_folder(folder, *, progress: bool = False, lazy: bool = False, **options) -> ShotSet:
    """Read a shot folder into a :class:`~ldvkit.shot.ShotSet`.

    Parameters
    ----------
    folder : str or Path
        Holds ``experiment.toml`` (required), optionally ``shots.csv``, and the shot files.
    progress : bool
        Show a tqdm progress bar.
    lazy : bool
        Every file is read and checked now either way (``errors`` is complete), but with ``lazy=True``
        each shot's samples are dropped as soon as it has been read (:meth:`~ldvkit.shot.Shot.release`)
        and read again from its file when next needed, so the ShotSet holds only metadata: a folder
        larger than memory can be processed one shot at a time (``ldvkit report`` does this;
        :func:`ldvkit.align.process` reads, converts and drops each shot in turn).  The files must not
        change meanwhile (a changed length or time span raises when the shot is read again).
    **options
        Passed to the readers (e.g. ``format=``, ``columns=``).

    Returns
    -------
    ShotSet
        Shots with metadata filled; ``ignored_files`` (relative paths, sorted) and ``errors``
        (:class:`~ldvkit.shot.UnreadableFile`: ``(file, reason)`` pairs that also carry the
        manifest's particle, repetition and striker velocity when there is a manifest).

    Notes
    -----
    * With ``shots.csv`` exactly the listed files are read (``a+b`` per-channel files, LDV first;
      ``file#k`` = record k); without it every ``*.csv``/``*.csv.gz`` below the folder is read and
      must be a native ldvkit shot (a CSV of another format becomes an error entry: list it in a
      manifest).  All other files go to ``ignored_files``.
    * ``meta.source`` is the file as named in the manifest (relative, ``/`` separators, with
      ``#k``/``+``), or the relative path.
    * particle/repetition: the manifest wins over a native header (a difference is warned).
    * LDV/trigger channels: native files by column role (``ldv``, ``trigger``); ``+`` joined
      files by order (first file LDV, second trigger; a file with several channels picks the one
      experiment.toml names); other files by ``[ldv] channel`` / ``[trigger] channel``.  A channel keeps
      the file's own name; where experiment.toml uses the name another export of the same record gives it
      (a reader's ``meta.header["channel_aliases"]``: a Tek MSO CSV's ``REF7`` is ``CH1`` in the record's
      ``.wfm``), that alias picks it when it picks exactly one channel; the error for a name not found says
      the aliases.
    * ``angle_deg`` / ``scale_m_s_per_V``: a value in the native header wins (it was recorded with
      that shot); a difference from experiment.toml is warned.  Otherwise experiment.toml's.  This
      is the one place that decides: :func:`ldvkit.align.process` uses the shot's metadata as filled here.
    * ``striker_velocity_m_s``: the manifest, else the native header, else None (unknown; the
      nominal is *not* filled in).

    Raises
    ------
    FileNotFoundError
        No folder or no ``experiment.toml``.
    ValueError
        A bad ``experiment.toml`` or ``shots.csv`` (ShotReadError naming the line).
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: not a folder")
    exp_path = folder / EXPERIMENT
    if not exp_path.is_file():
        raise FileNotFoundError(f"{folder}: no {EXPERIMENT}; a shot folder needs one describing the chain, "
                                "striker, LDV and trigger")
    experiment = read_experiment(exp_path)
    files = [f for f in _all_files(folder) if f not in (EXPERIMENT, MANIFEST)]
    man_path = folder / MANIFEST
    shots, errors, used, disagree = [], [], set(), []
    if man_path.is_file():
        rows = read_manifest(man_path)
        jobs = [(r.file, r.parts, r.records, r.particle, r.repetition, r.striker_velocity_m_s) for r in rows]
    else:
        jobs = [(f, [f], [None], None, None, None) for f in files if f.lower().endswith((".csv", ".csv.gz"))]
    try:
        from tqdm.auto import tqdm
        it = tqdm(jobs, desc=f"reading {folder.name}", unit="shot", disable=not progress)
    except ImportError:     # pragma: no cover - tqdm is a dependency
        it = jobs
    cache: dict = {}
    uses: dict = {}
    for job in jobs:
        for p in job[1]:
            uses[p] = uses.get(p, 0) + 1
    left = dict(uses)                    # rows still to read per file: a file's records are dropped after its last
    manifest = man_path.is_file()
    last = _LastFile()
    for label, parts, records, particle, rep, v0 in it:
        used.update(parts)
        try:
            missing = [p for p in parts if not (folder / p).is_file()]
            if missing:
                raise FileNotFoundError(f"{', '.join(missing)}: listed in {MANIFEST} but no such file")
            per = []
            for p, record in zip(parts, records):
                if p not in cache:
                    cache[p] = _read_one(folder / p, **options)
                recs = cache[p]
                if record is None:
                    if len(recs) != 1:
                        raise ShotReadError(folder / p, f"file holds {len(recs)} records; list them as "
                                                        f"{p}#1 .. {p}#{len(recs)} in {MANIFEST}")
                    s = recs[0]
                else:
                    if record > len(recs):
                        raise ShotReadError(folder / p, f"record #{record} listed, the file holds {len(recs)}")
                    s = recs[record - 1]
                per.append(s.copy() if uses[p] > 1 else s)   # a record read for several rows: own copy each
            if not manifest and per[0].meta.format != "native":
                raise ValueError(f"{label}: not a native ldvkit shot (detected {per[0].meta.format}); list instrument "
                                 f"files in {MANIFEST} with their particle and repetition")
            names = None
            if len(per) > 1:
                shot, names = _merge_named(_part_labels(parts, records), per)
            else:
                shot = per[0]
            shot = _fill(shot, experiment, particle=particle, repetition=rep, v0=v0, source=label,
                         names_per_file=names, disagree=disagree)
            shot.attach_loader(_ShotLoader(folder, parts, records, options, last))
            shots.append(shot.release() if lazy else shot)
        except (ValueError, OSError, KeyError) as e:
            # the shot keeps its identity (the manifest's particle, repetition, v0) in the inventory
            errors.append(UnreadableFile(label, str(e), particle, rep, v0))
        finally:
            for p in parts:
                left[p] -= 1
                if left[p] == 0:
                    cache.pop(p, None)
    if disagree:
        more = f" (and {len(disagree) - 1} more)" if len(disagree) > 1 else ""
        warnings.warn(f"{folder}: {disagree[0]}{more}", stacklevel=2)
    ignored = sorted(f for f in files if f not in used)
    return ShotSet(shots, experiment, str(folder), ignored, errors)


def _part_labels(parts, records):
    """``file#k`` per part (``file`` for a file's only record): distinct names for two records of one file."""
    return [p + (f"#{r}" if r is not None else "") for p, r in zip(parts, records)]


def _merge_named(parts, per):
    """Merge per-channel shots; also return [(file, [(original name, merged name), ...]), ...]."""
    merged = _merge(parts, per)
    names, taken = [], set()
    for k, (p, s) in enumerate(zip(parts, per), start=1):
        pairs = []
        for n in s.channels:
            new = n if n not in taken else f"{n}_{k}"
            taken.add(new)
            pairs.append((n, new))
        names.append((p, pairs, _aliases(s)))
    merged.meta.format = "+".join(dict.fromkeys(s.meta.format for s in per))
    return merged, names
