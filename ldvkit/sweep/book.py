"""The results book of a sweep: which points are done, their rows and arrays, the checkpoints of OUT, resume.

:class:`Book` keeps what came back from the tasks (rows by point index, arrays, the beads each metric used,
the reasons of NaNs) and writes it to OUT (:mod:`.outputs`: ``sweep.csv``, ``runs.h5``, ``sweep.json``) at
most every :data:`CHECKPOINT_S` seconds and at the end. :func:`resume` fills a book from a previous run of the
same sweep in OUT (its ok points are not computed again) and refuses a different sweep there.
"""
from __future__ import annotations

import contextlib
import importlib.metadata as _md
import json
import sys
import time
from pathlib import Path

import numpy as np

from .._version import __version__
from . import outputs as _out
from .grid import PARAMETERS, GridError

__all__ = ["CHECKPOINT_S", "Book", "resume", "bead_groups", "notes_json", "versions"]

#: Least seconds between checkpoints of OUT while a sweep runs (more when writing takes long: at most ~10 % of
#: the time); OUT is also written at the end, interruption included.
CHECKPOINT_S = 2.0

#: The columns of a row that are neither parameters nor metrics.
ROW_COLUMNS = ("status", "error", "wall_s")


def versions():
    """Versions of Python, ldvkit and the libraries a sweep's numbers depend on (for ``sweep.json``)."""
    out = {"python": sys.version.split()[0], "ldvkit": __version__}
    for pkg in ("numpy", "numba", "scipy", "pandas", "dask", "distributed"):
        with contextlib.suppress(_md.PackageNotFoundError):
            out[pkg] = _md.version(pkg)
    return out


class Book:
    """The task list and what came back: rows by point index, arrays, checkpoints to OUT.

    Parameters
    ----------
    points : list of Point
        Every point of the sweep (indexed by ``Point.index``).
    metric_columns : list of str
        The metric columns known before the run (more are added as rows bring them).
    out : path or None
        OUT, or None for a sweep that writes nothing.
    info : dict
        What ``sweep.json`` holds; the counts, columns, ``metric_beads`` and ``notes`` are updated at each
        checkpoint.
    progress : bool
        A tqdm bar (points done, failed).
    """

    def __init__(self, points, metric_columns, out, info, progress):
        self.points = points
        self.rows = {}
        self.arrays = {}
        self.beads = {}                            # point index -> {column: [first, last]} (ok points)
        self.notes = {}                            # point index -> {column: why it is NaN} (ok points)
        self.columns = list(metric_columns)
        self.out = None if out is None else Path(out)
        self.info = info
        self.n_failed = 0
        self._last = 0.0
        self._interval = CHECKPOINT_S
        self.bar = None
        if progress:
            from tqdm import tqdm  # lazy: tqdm (~50 ms) only for a progress bar (the CLI's -q has none)
            self.bar = tqdm(total=len(points), unit="point", desc="sweep", dynamic_ncols=True)

    def add(self, r):
        """Record one row that came back from a task (:func:`~ldvkit.sweep.tasks.run_task`'s dicts)."""
        p = self.points[r["index"]]
        row = dict(p.params)
        bad = [k for k in r["values"] if k in PARAMETERS or k in ROW_COLUMNS]
        if bad:
            r = dict(r, values={}, arrays={}, status="failed",
                     error=f"a metric returned the reserved column name {bad[0]!r}")
        row.update(r["values"])
        self.columns.extend(k for k in r["values"] if k not in self.columns)
        row.update(status=r["status"], error=r["error"], wall_s=float(r.get("wall_s", float("nan"))))
        self.rows[p.index] = row
        self.arrays[p.index] = r.get("arrays", {}) if r["status"] == "ok" else {}
        ok = r["status"] == "ok"
        self.beads[p.index] = dict(r.get("beads") or {}) if ok else {}
        self.notes[p.index] = dict(r.get("notes") or {}) if ok else {}
        if r["status"] != "ok":
            self.n_failed += 1
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_postfix(failed=self.n_failed, refresh=False)
        if "result" in r and self.out is not None:
            maps = self.out / "maps"
            maps.mkdir(parents=True, exist_ok=True)
            r["result"].save(maps / f"{p.index:06d}.h5")

    def all_columns(self):
        """The columns of ``sweep.csv``: parameters, metrics, status, error, wall_s."""
        return list(PARAMETERS) + self.columns + list(ROW_COLUMNS)

    def frame(self, indices=None):
        """The rows as a DataFrame (default: every row recorded, by point index)."""
        import pandas as pd  # lazy: pandas (~0.3 s) loads at the first checkpoint, while the pool's workers compute
        idx = sorted(self.rows) if indices is None else indices
        cols = self.all_columns()
        recs = [{c: self.rows[i].get(c, np.nan) for c in cols} for i in idx]
        df = pd.DataFrame.from_records(recs, columns=cols)
        if "n_pulses" in df and df["n_pulses"].notna().all():
            df["n_pulses"] = df["n_pulses"].astype(int)
        df["n_beads"] = df["n_beads"].astype(int)
        return df

    def checkpoint(self, force=False, complete=False):
        """Write OUT when the last checkpoint is old enough (always with `force`)."""
        if self.out is None or (not force and time.monotonic() - self._last < self._interval):
            return
        t0 = time.monotonic()
        self.out.mkdir(parents=True, exist_ok=True)
        # arrays first: a sweep.csv row (what resume trusts) never lacks its arrays in runs.h5
        _out.write_runs(self.out / _out.H5_NAME, self.rows, self.arrays)
        _out.write_csv(self.out / _out.CSV_NAME, self.frame())
        n_ok = sum(1 for r in self.rows.values() if r["status"] == "ok")
        self.info.update(n_points=len(self.points), n_done=len(self.rows), n_ok=n_ok,
                         n_failed=len(self.rows) - n_ok, complete=bool(complete), columns=self.all_columns(),
                         metric_beads=bead_groups(self.beads), notes=notes_json(self.notes))
        _out.write_json(self.out / _out.JSON_NAME, self.info)
        self._last = time.monotonic()
        # at most ~10 % of the time goes to checkpoints, however large the sweep grows
        self._interval = max(CHECKPOINT_S, 10.0 * (self._last - t0))

    def close(self):
        if self.bar is not None:
            self.bar.close()


def bead_groups(beads):
    """``{column: [{"beads": [first, last], "points": [index, ...]}, ...]}``: the beads each column used, with
    the points that used them (one entry when every point used the same)."""
    groups = {}                                     # column -> {(first, last): [index, ...]} (insertion order)
    for i in sorted(beads):
        for col, rng in beads[i].items():
            groups.setdefault(col, {}).setdefault((int(rng[0]), int(rng[1])), []).append(int(i))
    return {col: [{"beads": list(rng), "points": pts} for rng, pts in g.items()] for col, g in groups.items()}


def notes_json(notes):
    """``{"index": {column: reason}}`` for the ok points with a NaN metric."""
    return {str(i): dict(n) for i, n in sorted(notes.items()) if n}


def _same(a, b):
    return _out._clean(a) == _out._clean(b)


def resume(out, settings, points, book):
    """Take the finished ok rows of a previous run of the same sweep in OUT into `book`; refuse a different sweep.

    Parameters
    ----------
    out : path
        OUT (may not exist yet: nothing to resume).
    settings : dict
        The sweep's ``settings`` (as written to ``sweep.json``): every one must equal the previous run's.
    points : list of Point
    book : Book

    Raises
    ------
    GridError
        OUT holds a different sweep, a ``sweep.csv`` without ``sweep.json``, or files that cannot be read.
    """
    out = Path(out)
    js = out / _out.JSON_NAME
    if not js.is_file():
        if (out / _out.CSV_NAME).exists():
            raise GridError(f"{out}: holds a sweep.csv but no sweep.json; not a resumable ldvkit sweep")
        return
    try:
        prev = json.loads(js.read_text(encoding="utf-8"))
    except ValueError as e:
        raise GridError(f"{js}: not valid JSON ({e}); remove it or use another -o") from e
    diff = [k for k in settings if not _same(prev.get("settings", {}).get(k), settings[k])]
    if diff:
        raise GridError(f"{out} holds a different sweep ({', '.join(diff)} differ); resume only runs the same "
                        "sweep: use another output folder")
    csv = out / _out.CSV_NAME
    if not csv.is_file():
        return
    frame = _out.read_csv(csv)
    arrays = {}
    h5 = out / _out.H5_NAME
    if h5.is_file():
        try:
            keys, by_row = _out._read_h5(h5)
        except (OSError, ValueError) as e:
            raise GridError(f"{h5}: cannot be read ({e}); remove it or use another output folder") from e
        arrays = {keys[r]: a for r, a in by_row.items()}
    index_of = {_out.param_key(p.params): p.index for p in points}
    prev_beads = {}                                 # the same sweep (settings and grid checked above): the
    for col, gs in (prev.get("metric_beads") or {}).items():     # same point indices as when it was written
        for g in gs:
            for i in g["points"]:
                prev_beads.setdefault(int(i), {})[col] = list(g["beads"])
    for c in frame.columns:
        if c not in PARAMETERS and c not in ROW_COLUMNS and c not in book.columns:
            book.columns.append(c)
    for rec in frame.to_dict("records"):
        key = _out.param_key(rec)
        i = index_of.get(key)
        if i is None or rec["status"] != "ok":
            continue                                # failed points are run again
        rec["n_beads"] = int(rec["n_beads"])
        book.rows[i] = rec
        book.arrays[i] = arrays.get(key, {})
        book.beads[i] = prev_beads.get(i, {})
        book.notes[i] = dict((prev.get("notes") or {}).get(str(i), {}))
    if book.bar is not None:
        book.bar.update(len(book.rows))
