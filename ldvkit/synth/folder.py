"""Writing a synthetic run as a shot folder: shot files, shots.csv, experiment.toml and truth.json
(:func:`write_folder`; :func:`make_folder` generates and writes in one call).
"""
from __future__ import annotations

import dataclasses
import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from .._files import default_permissions
from ..io import CHANNEL_NAMES, write_shot
from ..io.formats._registry import writer
from .acquisition import generate
from .config import FORMATS, TRUTH_FILE, SynthRun

__all__ = ["write_folder", "make_folder"]


# ------------------------------------------------------------------------------------ writing
#: Channel names the readers give each format's LDV and trigger channels (LDV written first).
_FORMAT_CHANNELS = {"native": ("ldv", "trigger")}


def _format_channels(fmt):
    if fmt in _FORMAT_CHANNELS:
        return _FORMAT_CHANNELS[fmt]
    name = CHANNEL_NAMES[fmt]
    return name(0), name(1)


def _native_digits(shot, lsb):
    """Fewest significant digits (>= 4) keeping the time axis exact and every ADC code recoverable."""
    t = shot.time
    chans = [shot.ldv, shot.trigger]
    codes = [np.rint(c[np.isfinite(c)] / lsb) for c in chans]
    for d in range(4, 18):
        f = f"%.{d}g"
        tt = np.array([float(f % x) for x in t.tolist()])
        if not np.array_equal(tt, t):
            continue
        ok = True
        for c, code in zip(chans, codes):
            fin = c[np.isfinite(c)]
            back = np.array([float(f % x) for x in fin.tolist()])
            if not np.array_equal(np.rint(back / lsb), code):
                ok = False
                break
        if ok:
            return d
    return None


def _shot_name(p, rep, width_p, width_r):
    return f"p{p:0{width_p}d}_r{rep:0{width_r}d}"


def _is_synth_folder(folder: Path):
    """Files of a folder written by :func:`write_folder` (None when it holds anything else)."""
    truth = folder / TRUTH_FILE
    try:
        data = json.loads(truth.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("ldvkit_synth_truth") is None:
        return None
    mine = {TRUTH_FILE, "experiment.toml", "shots.csv"}
    for e in data.get("shots", []):
        for f in str(e.get("file") or "").split("+"):
            if f:
                mine.add(f)
    present = {str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file() or p.is_symlink()}
    foreign = present - mine
    return None if foreign else present


def write_folder(run: SynthRun, folder, *, format="native", gzip=False, digits="auto", force=False) -> Path:  # noqa: A002
    """Write a synthetic run as a shot folder: experiment.toml, shots.csv, shot files, truth.json.

    The folder is built in a temporary sibling and renamed into place, so it appears complete or
    not at all.

    Parameters
    ----------
    run : SynthRun
        From :func:`generate`.
    folder : str or Path
        Output folder; must not exist or be empty, unless `force`.
    format : {"native", "keysight", "tektronix", "tektronix-tds", "picoscope", "keysight-bin", "uff58"}
        Shot file format (:func:`ldvkit.io.write_shot`). Native files are named ``pNN_rM.csv``;
        instrument files ``pNN_rM.csv`` in that instrument's layout (``tektronix-tds``: one file per
        channel, ``pNN_rMCH1.csv`` + ``pNN_rMCH2.csv``, joined with ``+`` in shots.csv; the binary formats
        ``pNN_rM.bin`` (Keysight/Agilent) and ``pNN_rM.uff`` (UFF58b), for rehearsing those readers),
        listed in shots.csv with the experiment.toml channels set to the instrument's names (``1``/``2``,
        ``CH1``/``CH2``, ``Channel A``/``Channel B``, ``Vib``/``Ref1``).
    gzip : bool
        Compress shot files (``.csv.gz``, deterministic: no name, mtime 0).
    digits : "auto", int or None
        Native only: significant digits of every value. ``"auto"``: the fewest that keep the time
        axis exact and every ADC code recoverable (``round(V / lsb)``); None: exact float round trip.
    force : bool
        Replace an existing folder, but only one written by this function before (it holds a
        synth ``truth.json`` and nothing but the files that truth lists); anything else is refused.

    Returns
    -------
    Path
        The folder.

    Raises
    ------
    ValueError
        Unknown format; a non-empty folder without `force`; a folder with foreign files.
    """
    if format not in FORMATS:
        raise ValueError(f"Unknown format: {format!r}; use one of {', '.join(FORMATS)}")
    if digits != "auto" and digits is not None and (isinstance(digits, bool) or not isinstance(digits, int)
                                                    or not 1 <= digits <= 17):
        raise ValueError(f"digits = {digits!r}: expected 'auto', None or an integer in 1..17")
    if format != "native" and digits not in ("auto", None):
        raise ValueError("digits applies to the native format only")
    folder = Path(folder)
    old_files = None
    if folder.exists():
        if not folder.is_dir():
            raise ValueError(f"{folder}: exists and is not a folder")
        if any(folder.iterdir()):
            if not force:
                raise ValueError(f"{folder}: folder is not empty; choose a new folder or use force "
                                 "(which replaces only a folder written by ldvkit synth)")
            old_files = _is_synth_folder(folder)
            if old_files is None:
                raise ValueError(f"{folder}: not a folder written by ldvkit synth (no synth {TRUTH_FILE}, or "
                                 "files it does not list); refusing to replace it")
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", suffix=".tmp", dir=folder.parent))
    try:
        ldv_ch, trig_ch = _format_channels(format)
        exp = dataclasses.replace(run.experiment, ldv=dataclasses.replace(run.experiment.ldv, channel=ldv_ch),
                                  trigger=dataclasses.replace(run.experiment.trigger, channel=trig_ch))
        shots = list(run.shots)
        truth = json.loads(json.dumps(run.truth))
        truth["config"]["format"] = format
        wp = max(2, len(str(max(s.meta.particle for s in shots))))
        wr = max(1, len(str(max(s.meta.repetition for s in shots))))
        lsb = run.config.adc_lsb_V
        rows = ["file,particle,repetition,striker_velocity_m_s"]
        suffix = writer(format).suffix
        for shot, entry in zip(shots, truth["shots"]):
            name = _shot_name(shot.meta.particle, shot.meta.repetition, wp, wr) + suffix + (".gz" if gzip else "")
            kw = {}
            if format == "native":
                kw["digits"] = _native_digits(shot, lsb) if digits == "auto" else digits
            paths = write_shot(shot, tmp / name, format=format, **kw)
            rel = "+".join(p.relative_to(tmp).as_posix() for p in map(Path, paths))
            entry["file"] = rel
            rows.append(f"{rel},{shot.meta.particle},{shot.meta.repetition},{shot.meta.striker_velocity_m_s!r}")
        _write_text(tmp / "shots.csv", "\n".join(rows) + "\n")
        _write_text(tmp / "experiment.toml", exp.to_toml())
        _write_text(tmp / TRUTH_FILE, json.dumps(truth, separators=(",", ":"), allow_nan=False) + "\n")
        default_permissions(tmp)
        if old_files is not None:
            trash = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", suffix=".old", dir=folder.parent))
            os.replace(folder, trash / "old")
            os.replace(tmp, folder)
            shutil.rmtree(trash)
        else:
            if folder.exists():
                folder.rmdir()              # empty
            os.replace(tmp, folder)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return folder


def _write_text(path: Path, text: str) -> None:
    with open(path, "w", encoding="utf-8", newline="\n") as f:
        f.write(text)


def make_folder(case_or_chain, folder, *, repetitions=5, particles=None, config=None, seed=None, n_beads=None,
                format="native", gzip=False, digits="auto", force=False, progress=False) -> Path:  # noqa: A002
    """:func:`generate` then :func:`write_folder` (see both for the parameters).

    Returns
    -------
    Path
        The folder written.
    """
    run = generate(case_or_chain, repetitions=repetitions, particles=particles, config=config, seed=seed,
                   n_beads=n_beads, progress=progress)
    return write_folder(run, folder, format=format, gzip=gzip, digits=digits, force=force)

