"""Reading a shot folder: ``experiment.toml``, the optional ``shots.csv`` manifest and the shot files.

Rules (see :func:`read_folder`): with a manifest exactly the listed files are read; without one,
every ``*.csv`` / ``*.csv.gz`` below the folder is read as a native ldvkit shot.  Every other file
(and, without a manifest, a CSV that is not a native shot) is listed in ``ShotSet.ignored_files``
with its reason in ``ShotSet.ignored_reasons``; a listed file that cannot be read (or does not
exist) is an entry of ``ShotSet.errors`` and reading goes on.  Byte-identical copies are read once
(``ShotSet.duplicate_files``); manifest rows marked ``exclude`` are listed in ``ShotSet.excluded``.
"""
from __future__ import annotations

import csv
import hashlib
import math
import warnings
from dataclasses import dataclass
from fnmatch import fnmatchcase
from pathlib import Path, PurePosixPath

from tqdm.auto import tqdm

from ..experiment import read_experiment
from ..shot import ExcludedShot, Shot, ShotSet, UnreadableFile
from ._common import ShotReadError, open_bytes
from .api import _merge, _read_one

__all__ = ["read_folder", "read_manifest", "ManifestRow", "identical_groups", "collapse_copies"]

MANIFEST = "shots.csv"
EXPERIMENT = "experiment.toml"
_REQUIRED = ("file", "particle", "repetition")
_OPTIONAL = ("striker_velocity_m_s", "notes", "exclude")
_TRUE = ("true", "1", "yes")
_FALSE = ("false", "0", "no", "")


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
    notes : str or None
        The ``notes`` cell (free text, shown in the report's shot table); None when empty.
    exclude : bool
        The ``exclude`` cell (``true/1/yes`` vs ``false/0/no``/empty): an excluded shot is listed
        (``ShotSet.excluded``), not read and not rejected.
    """

    line: int
    file: str
    parts: list
    record: int | None
    particle: int
    repetition: int
    striker_velocity_m_s: float | None
    notes: str | None = None
    exclude: bool = False
    records: list | None = None

    def __post_init__(self):
        if self.records is None:
            self.records = [self.record] * len(self.parts)


def _positive_int(path, line, col, value, column=None) -> int:
    """A positive integer cell; ``1.0`` (what spreadsheets write for 1) is 1, ``1.5`` an error."""
    s = value.strip()
    try:
        v = int(s)
    except ValueError:
        try:
            f = float(s)
        except ValueError:
            f = math.nan
        if not (math.isfinite(f) and f.is_integer()):
            raise ShotReadError(path, f"{col} {value!r}, expected a positive integer", line=line,
                                column=column) from None
        v = int(f)
    if v < 1:
        raise ShotReadError(path, f"{col} {v}, expected a positive integer (1-based)", line=line, column=column)
    return v


def _delimiter(header_line: str) -> str:
    """The separator of a manifest: ``,``, or ``;`` / tab when the header holds more of them (what
    spreadsheets in a decimal-comma locale write)."""
    counts = {d: header_line.count(d) for d in (",", ";", "\t")}
    best = max(counts, key=lambda d: (counts[d], d == ","))
    return best if counts[best] else ","


def _decode(raw: bytes) -> str:
    """Manifest text: UTF-16 with a BOM (spreadsheets' "Unicode text"), UTF-8 with or without a BOM,
    else Latin-1."""
    if raw[:2] in (b"\xff\xfe", b"\xfe\xff"):
        return raw.decode("utf-16")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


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

    Accepts what spreadsheets write: a UTF-8 BOM (or UTF-16 with its BOM), CRLF line ends, ``\\``
    path separators, ``;`` or tab separators (detected from the header row; with ``;`` a decimal
    comma ``0,94`` is accepted in the velocity), and ``1.0`` for the integer 1 (``1.5`` is an
    error).  Columns ``file``, ``particle``, ``repetition`` are required; optional are
    ``striker_velocity_m_s`` (empty cell = unknown), ``notes`` (free text carried on the shot) and
    ``exclude`` (``true/1/yes`` or ``false/0/no``/empty, any case: an excluded row is listed, not
    read).  Column names are matched in any case.  Other columns are ignored with a warning.

    Raises
    ------
    ShotReadError
        Naming ``shots.csv``, the line and the expected value: missing column, non-integer
        particle/repetition, bad velocity, bad path, a (particle, repetition) or file given twice.
    """
    path = Path(path)
    text = _decode(path.read_bytes())
    lines = text.splitlines()
    delim = _delimiter(lines[0]) if lines else ","
    reader = csv.reader(lines, delimiter=delim)
    try:
        header = next(reader)
    except StopIteration:
        raise ShotReadError(path, f"empty manifest, expected a header row with {','.join(_REQUIRED)}", line=1) from None
    header = [h.strip() for h in header]
    header = [h.lower() if h.lower() in _REQUIRED + _OPTIONAL else h for h in header]    # "File", "Particle"
    missing = [c for c in _REQUIRED if c not in header]
    if missing:
        raise ShotReadError(path, f"missing column(s) {missing}; header is {header}, expected "
                                  f"{','.join(_REQUIRED)}[,striker_velocity_m_s][,notes][,exclude]", line=1)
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
        particle = _positive_int(path, lineno, "particle", cells[idx["particle"]], idx["particle"] + 1)
        rep = _positive_int(path, lineno, "repetition", cells[idx["repetition"]], idx["repetition"] + 1)
        v0 = None
        if "striker_velocity_m_s" in idx:
            s = cells[idx["striker_velocity_m_s"]].strip()
            if delim == ";" and s.count(",") == 1 and "." not in s:
                s = s.replace(",", ".")          # decimal comma
            if s:
                try:
                    v0 = float(s)
                except ValueError:
                    raise ShotReadError(path, f"striker_velocity_m_s {s!r}, expected a number in m/s "
                                              "(or an empty cell when unknown)", line=lineno) from None
                if not (math.isfinite(v0) and v0 > 0):
                    raise ShotReadError(path, f"striker_velocity_m_s {s!r}, expected a positive finite "
                                              "velocity in m/s", line=lineno)
        notes = cells[idx["notes"]].strip() if "notes" in idx else ""
        exclude = False
        if "exclude" in idx:
            x = cells[idx["exclude"]].strip().lower()
            if x not in _TRUE + _FALSE:
                raise ShotReadError(path, f"exclude {cells[idx['exclude']]!r}, expected true/1/yes or false/0/no "
                                          "(or an empty cell)", line=lineno, column=idx["exclude"] + 1)
            exclude = x in _TRUE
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
        rows.append(ManifestRow(lineno, label, parts, rec, particle, rep, v0, notes or None, exclude, list(recs)))
    return rows


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def identical_groups(folder, files, *, hashes: dict | None = None) -> list[list[str]]:
    """The groups (two or more) of byte-identical files among `files`.

    Sizes are compared first; only files of equal size are hashed (SHA-256).  Empty and missing
    files are never grouped (each stays an error of its own).

    Parameters
    ----------
    folder : str or Path
    files : iterable of str
        Paths relative to `folder`.
    hashes : dict, optional
        ``{file: SHA-256}`` of files hashed before (filled in here), so that a file is hashed once.

    Returns
    -------
    list of list of str
        Each group in the order of `files`; groups in order of their first file.
    """
    folder = Path(folder)
    by_size: dict = {}
    for f in dict.fromkeys(files):
        try:
            size = (folder / f).stat().st_size
        except OSError:
            continue
        if size:
            by_size.setdefault(size, []).append(f)
    groups = []
    for same in by_size.values():
        if len(same) > 1:
            by_hash: dict = {}
            for f in same:
                digest = hashes[f] if hashes is not None and f in hashes else _sha256(folder / f)
                if hashes is not None:
                    hashes[f] = digest
                by_hash.setdefault(digest, []).append(f)
            groups += [g for g in by_hash.values() if len(g) > 1]
    order = {f: i for i, f in enumerate(dict.fromkeys(files))}
    return sorted(groups, key=lambda g: order[g[0]])


def _original_rank(path: str):
    """Sort key of the copy to keep: not named like a copy ("copy", "backup"), then the shortest path,
    then alphabetical."""
    low = path.lower()
    return (any(w in low for w in ("copy", "backup")), len(path), path)


def collapse_copies(folder, files) -> tuple[list[str], list[tuple[str, str]]]:
    """Keep one file of each byte-identical group (:func:`identical_groups`): the original.

    The original is the path without "copy" / "backup" in it, else the shortest, else the first
    alphabetically (deterministic: ``backup/p01_r1.csv`` and ``p01_r1 - Copy.csv`` give way to
    ``p01_r1.csv``).

    Returns
    -------
    kept : list of str
        `files` without the dropped copies (order kept).
    duplicates : list of (str, str)
        ``(kept_file, dropped_file)``, sorted by the dropped file.
    """
    dups = []
    for g in identical_groups(folder, files):
        keep = min(g, key=_original_rank)
        dups += [(keep, f) for f in g if f != keep]
    dropped = {d for _, d in dups}
    return [f for f in files if f not in dropped], sorted(dups, key=lambda kd: kd[1])


def _collapse_rows(folder: Path, rows: list, hashes: dict) -> tuple[list, list]:
    """Manifest rows whose files (and record) hold the same bytes as an earlier row's are dropped:
    ``(rows kept, [(kept row, dropped row), ...])``."""
    canon = {}
    for g in identical_groups(folder, [p for r in rows for p in r.parts], hashes=hashes):
        for f in g:
            canon[f] = g[0]
    seen, kept, dups = {}, [], []
    for r in rows:
        key = (tuple(canon.get(p, p) for p in r.parts), tuple(r.records))
        if key in seen:
            dups.append((seen[key], r))
            continue
        seen.setdefault(key, r)
        kept.append(r)
    return kept, dups


class _NotAShot(ValueError):
    """Without a manifest: a CSV that is not a native ldvkit shot (ignored, with this reason)."""


def _looks_native(path: Path) -> bool:
    """True when the file starts like a native ldvkit shot (a ``# ldvkit_shot`` header line)."""
    try:
        head = open_bytes(path)[:4096]
    except (OSError, ValueError):
        return False
    return b"ldvkit_shot" in head


def _all_files(folder: Path) -> list[str]:
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file())


def _channel_key(name) -> str:
    """A channel name without case, blanks and a 'channel'/'ch' prefix: 'Channel A', 'A', 'ch a' -> 'a'."""
    k = "".join(str(name).lower().split())
    for prefix in ("channel", "chan", "ch"):
        if k.startswith(prefix) and len(k) > len(prefix):
            return k[len(prefix):]
    return k


def _did_you_mean(name, channels) -> str:
    """``"; did you mean 'Channel A'?"`` when exactly one channel differs from `name` only by case, blanks or a
    'channel'/'CH' prefix, else ``""``."""
    near = [c for c in channels if _channel_key(c) == _channel_key(name)]
    return f"; did you mean {near[0]!r}?" if len(near) == 1 else ""


def _aliases(shot: Shot) -> dict:
    """``meta.header["channel_aliases"]``: {the file's channel name: [names or fnmatch patterns another export of
    the same record gives it]} (see the Tektronix readers)."""
    h = shot.meta.header if isinstance(shot.meta.header, dict) else {}
    a = h.get("channel_aliases")
    return a if isinstance(a, dict) else {}


def _by_alias(names, aliases: dict, wanted: str) -> list[str]:
    """The channels of `names` that another export of the same record calls `wanted`."""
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
                         f"channels are {list(shot.channels)}{_alias_text(aliases)}{_did_you_mean(name, shot.channels)}")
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


def read_folder(folder, *, progress: bool = False, lazy: bool = False, on_shot=None, **options) -> ShotSet:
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
    on_shot : callable, optional
        ``on_shot(shot, experiment)`` is called with every shot read (not with the errors), while its samples
        are in memory, before a lazy read releases them: work on the samples there needs no second read of
        the file (:class:`ldvkit.align.ReadPass`, the alignment's first stage, is such a callable).  What it
        raises is not caught.
    **options
        Passed to the readers (e.g. ``format=``, ``columns=``).

    Returns
    -------
    ShotSet
        Shots with metadata filled; ``ignored_files`` (relative paths, sorted) with
        ``ignored_reasons`` (``{file: reason}``); ``errors`` (:class:`~ldvkit.shot.UnreadableFile`:
        ``(file, reason)`` pairs that also carry the manifest's particle, repetition, striker velocity
        and notes when there is a manifest); ``duplicate_files`` (``(kept_file, dropped_file)`` of
        byte-identical content, read once); ``excluded`` (:class:`~ldvkit.shot.ExcludedShot` of the
        manifest rows marked ``exclude``, not read).

    Notes
    -----
    * With ``shots.csv`` exactly the listed files are read (``a+b`` per-channel files, LDV first;
      ``file#k`` = record k); without it every ``*.csv``/``*.csv.gz`` below the folder is read and
      read as a native ldvkit shot: a CSV of another format, or one that is no shot at all (no time
      column, unrecognized), is ignored with its reason (not an error entry: list instrument files in
      a manifest, ``ldvkit init`` writes one); a native file that fails to read is an error entry.
      All other files go to ``ignored_files``.
    * Identical copies (same size, same SHA-256): without a manifest one file of each group is read,
      the original (a path without "copy"/"backup", else the shortest; :func:`collapse_copies`);
      with one, a row whose files hold the same bytes as an earlier row's is dropped.  Each dropped
      copy is a ``(kept, dropped)`` entry of ``duplicate_files``.
    * ``exclude`` rows are not read; ``notes`` goes to ``meta.notes``.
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
    not_shots: dict = {}                 # without a manifest: CSV files that are not native shots -> why
    excluded = []
    if man_path.is_file():
        rows = read_manifest(man_path)
        for r in rows:
            if r.exclude:
                excluded.append(ExcludedShot(r.file, r.particle, r.repetition, r.notes))
                used.update(r.parts)
        hashes: dict = {}
        rows, pairs = _collapse_rows(folder, [r for r in rows if not r.exclude], hashes)
        duplicates = [(kept.file, dropped.file) for kept, dropped in pairs]
        for _, dropped in pairs:
            used.update(dropped.parts)
        jobs = [(r.file, r.parts, r.records, r.particle, r.repetition, r.striker_velocity_m_s, r.notes)
                for r in rows]
    else:
        csvs, duplicates = collapse_copies(folder, [f for f in files if f.lower().endswith((".csv", ".csv.gz"))])
        used.update(d for _, d in duplicates)
        jobs = [(f, [f], [None], None, None, None, None) for f in csvs]
    it = tqdm(jobs, desc=f"reading {folder.name}", unit="shot", disable=not progress)
    cache: dict = {}
    uses: dict = {}
    for job in jobs:
        for p in job[1]:
            uses[p] = uses.get(p, 0) + 1
    left = dict(uses)                    # rows still to read per file: a file's records are dropped after its last
    manifest = man_path.is_file()
    last = _LastFile()
    for label, parts, records, particle, rep, v0, notes in it:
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
                raise _NotAShot(f"a {per[0].meta.format} file, not a native ldvkit shot: without {MANIFEST} only "
                                f"native shots are read (list instrument files in {MANIFEST} with their particle "
                                f"and repetition; `ldvkit init FOLDER` writes one)")
            names = None
            if len(per) > 1:
                shot, names = _merge_named(_part_labels(parts, records), per)
            else:
                shot = per[0]
            shot = _fill(shot, experiment, particle=particle, repetition=rep, v0=v0, source=label,
                         names_per_file=names, disagree=disagree)
            if notes:
                shot.meta.notes = notes
            shot.attach_loader(_ShotLoader(folder, parts, records, options, last))
        except (ValueError, OSError, KeyError) as e:
            if not manifest and (isinstance(e, _NotAShot) or not _looks_native(folder / label)):
                # no time column, another format, not data at all: not a shot, so not a rejected one
                not_shots[label] = str(e) if isinstance(e, _NotAShot) else \
                    f"not a shot file: {getattr(e, 'reason', None) or e}"
                continue
            # the shot keeps its identity (the manifest's particle, repetition, v0) in the inventory
            errors.append(UnreadableFile(label, str(e), particle, rep, v0, notes))
        else:
            if on_shot is not None:
                on_shot(shot, experiment)        # while the samples are in memory (not a reading error)
            shots.append(shot.release() if lazy else shot)
        finally:
            for p in parts:
                left[p] -= 1
                if left[p] == 0:
                    cache.pop(p, None)
    if disagree:
        more = f" (and {len(disagree) - 1} more)" if len(disagree) > 1 else ""
        warnings.warn(f"{folder}: {disagree[0]}{more}", stacklevel=2)
    ignored = sorted(f for f in files if f not in used or f in not_shots)
    other = (f"not listed in {MANIFEST}" if manifest else
             "not a .csv/.csv.gz file (without shots.csv only native ldvkit CSV shots are read)")
    reasons = {f: not_shots.get(f, other) for f in ignored}
    if manifest and ignored:             # an unlisted copy of a listed file says so
        listed = sorted(used - set(ignored))
        for g in identical_groups(folder, listed + ignored, hashes=hashes):
            orig = [f for f in g if f not in reasons]
            for f in g:
                if f in reasons and orig:
                    reasons[f] = f"byte-identical copy of {orig[0]} (not listed in {MANIFEST})"
    return ShotSet(shots, experiment, str(folder), ignored, errors, ignored_reasons=reasons,
                   duplicate_files=duplicates, excluded=excluded)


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
