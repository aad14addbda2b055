"""``ldvkit inspect``: what a shot file holds (format, samples, interval, start time, channels, units).

Text output is one line per file (per record for multi-record files).  ``--json`` prints JSON
Lines: one object per file, or per record for files holding several records (segments, LVM
segments, TDMS groups; those objects add ``record``, 1-based, and ``file`` is ``FILE#k``), with
keys ``file``, ``format``, ``n_samples``, ``sample_interval_s``, ``t0_s``, ``channels`` (names),
``units`` (one per channel) and ``saturated`` (and ``notes`` when the reader noted something, e.g. an
LVM ``Samples`` count that differs from the rows, and ``aliases``: {channel: [the names another export of the
same record gives it]}, e.g. a Tek MSO CSV's ``REF7`` is ``CH1`` in its ``.wfm``); an unreadable file gives
``{"file", "error"}``.
``sample_interval_s`` is the interval the file states when its reader reports one (LVM ``Delta_X``), null
for irregular sampling, else the mean step of the time axis.  Binary formats: ``rigol-wfm``,
``rigol-bin``, ``tektronix-wfm``, ``tektronix-isf``, ``lecroy-trc``, ``keysight-bin``, ``uff58``,
``picoscope-mat``.
Per-channel files of one acquisition may be given joined with ``+`` (``F0000CH1.CSV+F0000CH2.CSV``).

A FOLDER lists every file below it (hidden ones left out), by its path relative to FOLDER, in order: the
shot folder's own files (``experiment.toml``, ``shots.csv``, ``truth.json``) as one line each with their
``role`` (``experiment``, ``manifest``, ``truth``) and no format; the per-channel files a ``shots.csv`` joins
with ``+`` as one acquisition (``file`` is the joined name); every other file read and described as above.
With a ``shots.csv``, each shot file's object adds ``listed`` (whether the manifest names it: the report
reads exactly those).  Exit status 0 when every file was read, 1 otherwise.
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

__all__ = ["add_parser", "run", "inspect_file", "inspect_folder", "FOLDER_FILES"]


def add_parser(subparsers):
    """Register ``inspect`` and its options (imports nothing heavy)."""
    p = subparsers.add_parser(
        "inspect", help="show the format, samples, sample interval, start time and channels of shot files",
        description="Read each FILE with ldvkit's readers and describe it. Exit status 1 if any file "
                    "could not be read.")
    p.add_argument("files", nargs="+", metavar="FILE",
                   help="shot file(s), or a folder (every file below it); join per-channel files of one "
                        "acquisition with '+'")
    p.add_argument("--json", action="store_true", help="JSON Lines: one object per file (per record)")
    p.add_argument("--format", default=None, help="force a reader format instead of detecting it")
    p.add_argument("-o", "--out", default=None, help="write the output to this file instead of stdout")
    p.add_argument("-q", "--quiet", action="store_true", help="(no progress output to silence; accepted)")
    return p


def _float(x):
    x = float(x)
    return x if math.isfinite(x) else None


def inspect_file(spec: str, fmt: str | None = None) -> list[dict]:
    """Describe one file (or ``a+b`` per-channel files): a list of dicts, one per record."""
    from ..io import read_records     # lazy: io loads when the command runs, not at start-up

    paths = [spec] if Path(spec).exists() or "+" not in spec else spec.split("+")
    try:
        shots = read_records(paths if len(paths) > 1 else paths[0], format=fmt)
    except (ValueError, OSError) as e:
        return [{"file": spec, "error": str(e)}]
    out = []
    for s in shots:
        hdr = s.meta.header if isinstance(s.meta.header, dict) else {}
        # a reader that knows the interval better than the mean step states it (None: irregular sampling)
        dt = hdr["sample_interval_s"] if "sample_interval_s" in hdr else s.sample_interval
        d = {"file": spec if len(shots) == 1 else f"{spec}#{s.meta.record}", "format": s.meta.format,
             "n_samples": s.n_samples, "sample_interval_s": None if dt is None else _float(dt),
             "t0_s": _float(s.t0) if s.n_samples else None, "channels": list(s.channels),
             "units": [s.units[c] for c in s.channels], "saturated": s.saturated}
        if len(shots) > 1:
            d["record"] = s.meta.record
        if hdr.get("notes"):
            d["notes"] = list(hdr["notes"])
        if isinstance(hdr.get("channel_aliases"), dict) and hdr["channel_aliases"]:
            d["aliases"] = {c: list(a) for c, a in hdr["channel_aliases"].items()}
        out.append(d)
    return out


#: A shot folder's own files (not shot files), by name at the folder's top: their role.
FOLDER_FILES = {"experiment.toml": "experiment", "shots.csv": "manifest", "truth.json": "truth"}


def inspect_folder(folder, fmt: str | None = None) -> list[dict]:
    """Describe every file below `folder` (see the module notes): a list of dicts, files in path order.

    Parameters
    ----------
    folder : str or Path
    fmt : str, optional
        Force a reader format for the shot files.

    Returns
    -------
    list of dict
        :func:`inspect_file`'s dicts with ``file`` relative to `folder` (and ``listed`` when the folder has a
        ``shots.csv``), and ``{"file", "role"}`` for ``experiment.toml``, ``shots.csv`` and ``truth.json``.
    """
    from ..io.folder import read_manifest     # lazy: io loads when the command runs, not at start-up

    folder = Path(folder)
    files = sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*")
                   if p.is_file() and not any(part.startswith(".") for part in p.relative_to(folder).parts))
    joined, listed, notes = {}, None, []
    if (folder / "shots.csv").is_file():
        listed = set()
        try:
            rows = read_manifest(folder / "shots.csv")
        except (ValueError, OSError) as e:
            rows = []
            notes.append(str(e))
        for r in rows:
            listed.update(r.parts)
            if len(set(r.parts)) == len(r.parts) > 1 and all(q in files for q in r.parts) and \
                    all(k is None for k in r.records):        # per-channel files (records: listed one by one)
                joined.setdefault(r.parts[0], "+".join(r.parts))
    in_pair = {q for spec in joined.values() for q in spec.split("+")}
    out = []
    for f in files:
        if f in FOLDER_FILES:
            d = {"file": f, "role": FOLDER_FILES[f]}
            if f == "shots.csv" and notes:
                d["error"] = notes[0]
            out.append(d)
            continue
        if f in in_pair and f not in joined:
            continue                                   # described with the first file of its acquisition
        spec = joined.get(f, f)
        parts = spec.split("+")
        rows = inspect_file("+".join(str(folder / q) for q in parts), fmt)
        for d in rows:
            d["file"] = spec + d["file"][len("+".join(str(folder / q) for q in parts)):]
            if "error" in d:
                d["error"] = d["error"].replace(str(folder) + "/", "")
            if listed is not None:
                d["listed"] = all(q in listed for q in parts)
        out.extend(rows)
    return out


def _text(d: dict) -> str:
    if "role" in d:
        what = {"experiment": "experiment setup", "manifest": "shot manifest", "truth": "synthetic truth"}[d["role"]]
        return f"{d['file']}: {what}" + (f"; ERROR {d['error']}" if "error" in d else "")
    if "error" in d:
        return f"{d['file']}: ERROR {d['error']}"
    al = d.get("aliases", {})
    chans = ", ".join(f"{c} [{u}]" + (f" (another export: {' / '.join(al[c])})" if al.get(c) else "")
                      for c, u in zip(d["channels"], d["units"]))
    dt = d["sample_interval_s"]
    sat = "; saturated (over-range samples)" if d["saturated"] else ""
    sat += "".join(f"; note: {n}" for n in d.get("notes", ()))
    if d.get("listed") is False:
        sat += "; not in shots.csv (the report does not read it)"
    return (f"{d['file']}: {d['format']}, {d['n_samples']} samples, interval "
            f"{'n/a' if dt is None else f'{dt:.6g} s'}, t0 {d['t0_s']:.6g} s, channels {chans}{sat}")


def run(args) -> int:
    """Inspect every file of ``args.files``; exit code 0 when all were read, else 1."""
    rows = []
    for spec in args.files:
        if Path(spec).is_dir():
            found = inspect_folder(spec, args.format)
            if len(args.files) > 1:                    # several arguments: say which folder each file is in
                for d in found:
                    d["file"] = "+".join(f"{Path(spec).as_posix().rstrip('/')}/{q}" for q in d["file"].split("+"))
            rows.extend(found)
        else:
            rows.extend(inspect_file(spec, args.format))
    if args.json:
        text = "".join(json.dumps(r, ensure_ascii=False) + "\n" for r in rows)
    else:
        text = "".join(_text(r) + "\n" for r in rows)
    if args.out:
        from ..io._writers import write_text     # lazy: io loads when the command runs, not at start-up
        write_text(args.out, text)
    else:
        sys.stdout.write(text)
    return 1 if any("error" in r for r in rows) else 0
