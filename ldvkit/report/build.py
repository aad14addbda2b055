"""Build the report of a shot folder: HTML page, summary.json, stitched.h5 and figures.

:func:`build_report` (also ``ldvkit.build_report``) only sequences the stages; each lives in its
own module:

====================  ==========================================================================
read                  :func:`ldvkit.io.read_folder` (experiment.toml, manifest, shot files)
align                 :func:`ldvkit.align.process` (impact moments, velocity, quality control)
stitch                :func:`ldvkit.stitch.stitch` (the surface map, Hertz-rescaled or raw)
analyse               :mod:`ldvkit.report.quantities` (which analyses run, on which particles, notes)
                      and :func:`~ldvkit.report.quantities.simulate_chain` (the bundled simulator)
figures               :mod:`ldvkit.report.tasks` (what each figure shows, captions) rendered by
                      :func:`ldvkit.report.figures.render_all`
write                 :mod:`ldvkit.report.summary` (the summary.json contract), :mod:`.page` (HTML),
                      :func:`ldvkit.io.hdf5.save_map`; staged in a temporary sibling of OUT and
                      swapped in at the end (:mod:`ldvkit.report.outdir`). FOLDER is only read.
====================  ==========================================================================
"""
from __future__ import annotations

import datetime as _dt
import os
import platform
import shlex
import shutil
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from .. import align, io
from .. import stitch as _stitch
from .._files import default_permissions
from .._version import __version__
from ..io import hdf5
from . import figures as _figs
from .outdir import check_out, staging_dir, swap_in
from .page import render_page
from .quantities import (Quantities, choose_runs, compute_quantities, energy_window, longest_run, sim_on_grid,
                         simulate_chain)
from .summary import build_summary, json_safe, shot_entries, time_window, write_json
from .tasks import early_tasks, late_tasks, pick_overlay_particles, pick_triplet, trim_spectra

__all__ = ["build_report", "default_jobs", "parse_window",
           # re-exported from the modules they moved to (issue 13), for existing callers
           "Quantities", "compute_quantities", "choose_runs", "longest_run", "energy_window", "simulate_chain",
           "pick_triplet", "pick_overlay_particles"]

_sim_on_grid = sim_on_grid          # old private name (tests and scripts used it)


def default_jobs() -> int:
    """Worker processes used when ``jobs`` is None: the CPUs available to this process, at most 4."""
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:                 # not on Linux
        n = os.cpu_count() or 1
    return max(1, min(4, n))


def parse_window(text):
    """``"T0,T1"`` (seconds after the impact) -> ``(T0, T1)``; None, ``"records"`` and ``"auto"`` (the rules
    of :func:`ldvkit.align.process`) pass through.

    Raises
    ------
    ValueError
        Not two numbers separated by a comma, not finite, or ``T0 >= T1``.
    """
    if text is None or text in ("records", "auto"):
        return text                   # align.process's named rules
    if isinstance(text, (tuple, list)):
        parts = list(text)
    else:
        parts = str(text).split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        t0, t1 = float(parts[0]), float(parts[1])
    except (TypeError, ValueError):
        raise ValueError(f"--window {text!r}: expected T0,T1 in seconds after the impact, e.g. -1e-4,4e-3") \
            from None
    if not (np.isfinite(t0) and np.isfinite(t1) and t0 < t1):
        raise ValueError(f"--window {text!r}: expected finite T0 < T1 (seconds after the impact)")
    return t0, t1


def build_report(folder, out, *, compare_sim: bool | None = None, rescale: bool = True, method: str = "hertz",
                 t_window=None, jobs: int | None = None, progress: bool = True, dpi: float = _figs.DPI,
                 fit: str | None = None) -> dict:
    """Build the report of a shot folder.

    Parameters
    ----------
    folder : path
        The shot folder (``experiment.toml``, optional ``shots.csv``, shot files); only read.
    out : path
        Output folder: ``report.html``, ``summary.json``, ``stitched.h5``, ``figures/*.png``.
        Refused inside FOLDER (or containing it); an existing report there is replaced atomically.
    compare_sim : bool, optional
        Overlay the bundled simulator's prediction for the described chain (default: on when the
        chain in experiment.toml can be built as a :class:`sim.Chain`).
    rescale : bool
        Hertz-rescale each shot to the nominal impact velocity before stitching (DESIGN.md).
    method : str
        Impact-detection method passed to :func:`ldvkit.align.process`.
    t_window : (float, float) or str, optional, s
        The common time window (seconds after the impact; ``"T0,T1"`` is accepted), or a rule name
        (``"records"``, ``"auto"``), passed to :func:`ldvkit.align.process`; default (None) its default
        rule, the span every ok shot's record covers. The window used and why is stated in
        the page and in summary.json ``time_window_s``.
    jobs : int, optional
        Worker processes for alignment, the simulation and figures (1: all in this process; default
        :func:`default_jobs`, the available CPUs up to 4).
    progress : bool
        Progress bars (tqdm) while shots are read and processed.
    dpi : float
        PNG resolution.
    fit : str, optional
        A law of :mod:`ldvkit.fit` (or ``"all"``): fit it to this folder and add its section (budget figure and
        table; OUT/fit.json); the measured-vs-model figures then show the fitted model beside the lossless one.

    Returns
    -------
    dict
        The summary, as written to ``OUT/summary.json`` (:mod:`ldvkit.report.summary`).

    Raises
    ------
    ValueError
        Unsafe OUT; no shot could be read; every shot rejected (the message says why); a bad window.
    OSError
        FOLDER missing or unreadable.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        summary = _build(folder, out, compare_sim=compare_sim, rescale=rescale, method=method,
                         t_window=parse_window(t_window), jobs=jobs, progress=progress, dpi=dpi, caught=caught,
                         fit=fit)
    return summary


def _warning_lines(caught) -> list[str]:
    seen, out = set(), []
    for w in caught:
        if issubclass(w.category, (DeprecationWarning, PendingDeprecationWarning)):
            continue          # library housekeeping, not about the data
        line = f"{w.category.__name__}: {w.message}"
        if line not in seen:
            seen.add(line)
            out.append(line)
    return out


def _sim_args(experiment, shotset, compare_sim, folder, notes):
    """Arguments of :func:`simulate_chain` for the described chain, or None (with a note) when skipped."""
    if compare_sim is not None and not compare_sim:
        return None
    try:
        sim_chain = experiment.chain.to_sim()
    except (ValueError, ImportError) as e:
        if compare_sim:
            raise ValueError(f"--compare-sim: the chain in {folder}/experiment.toml cannot be simulated: {e}") from e
        notes.append(f"simulation comparison skipped: the chain cannot be simulated ({e})")
        return None
    # long enough for every record after its impact, at the shots' sample rate
    fs = float(np.median([s.sample_rate for s in shotset.shots]))
    t_end = max(s.duration for s in shotset.shots)          # (a released shot answers without reading)
    return sim_chain, experiment.striker.radius_m, experiment.striker.velocity_m_s, t_end, fs


def _build(folder, out, *, compare_sim, rescale, method, t_window, jobs, progress, dpi, caught, fit=None):
    t_start = time.perf_counter()
    folder = Path(folder)
    if not folder.is_dir():
        raise OSError(f"shot folder {folder} does not exist or is not a directory")
    jobs = default_jobs() if jobs is None else int(jobs)
    if jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs}")
    out_r = check_out(folder, out)
    timings = {}

    # read
    t0 = time.perf_counter()
    # lazy: every file is read and checked now, its samples dropped and read again by align.process,
    # which keeps only each ok shot's converted LDV samples until its trace is on the common grid:
    # no more than one raw record is held at a time (issue 9)
    shotset = io.read_folder(folder, progress=progress, lazy=True)
    timings["read_s"] = time.perf_counter() - t0
    experiment = shotset.experiment
    if len(shotset.shots) == 0:
        why = "; ".join(f"{f}: {r}" for f, r in list(shotset.errors)[:3])
        raise ValueError(f"{folder}: no shot could be read ({len(shotset.errors)} unreadable"
                         f"{', e.g. ' + why if why else ''}; {len(shotset.ignored_files)} files ignored)")
    notes = []
    sim_args = _sim_args(experiment, shotset, compare_sim, folder, notes)

    executor = sim_future = staged = None
    if jobs > 1:
        # one pool for the simulation (its first run compiles the kernel: start it now) and the figures
        _figs.warm_up()
        executor = ProcessPoolExecutor(max_workers=jobs, mp_context=_figs._pool_context())
        if sim_args is not None:
            sim_future = executor.submit(simulate_chain, *sim_args)
    try:
        # align
        t0 = time.perf_counter()
        align_kw = {} if t_window is None else {"t_window": t_window}
        processed = align.process(shotset, method=method, progress=progress, jobs=jobs, **align_kw)
        entries = shot_entries(processed.records)
        window = time_window(processed, t_window)
        # every report states the window it used and why (issue 9), first among the notes
        how = "chosen with --window" if window["rule"] == "explicit" else f"default window rule ({window['rule']})"
        notes.append(f"time window {how}: {window['reason']}")
        timings["align_s"] = time.perf_counter() - t0
        if not any(e["status"] == "ok" for e in entries):
            reasons = sorted({e["reason"] for e in entries})
            raise ValueError(f"{folder}: no usable shot: all {len(entries)} rejected ({'; '.join(reasons[:3])})")

        # stitch
        t0 = time.perf_counter()
        smap = _stitch.stitch(processed, experiment, rescale=rescale)
        timings["stitch_s"] = time.perf_counter() - t0

        # analyse
        t0 = time.perf_counter()
        meas = compute_quantities(smap, what="measured")
        timings["analysis_s"] = time.perf_counter() - t0
        notes += meas.notes
        sim_map = sim_q = None
        if sim_args is not None:
            t0 = time.perf_counter()
            sim_full = sim_future.result() if sim_future is not None else simulate_chain(*sim_args)
            # the same particles as measured (the chain may be longer than the measured stretch)
            span = (int(smap.particles[0]), int(smap.particles[-1]))
            sim_map = sim_on_grid(sim_full, smap.t)
            del sim_full                      # (and the future's reference) only the map on the grid is kept
            sim_future = None
            if (int(sim_map.particles[0]), int(sim_map.particles[-1])) != span:
                sim_map = sim_map.select(particles=span)     # (a copy: only when the chain is longer)
            timings["simulate_wait_s"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            sim_q = compute_quantities(sim_map, what="simulation", runs=meas.runs)
            timings["sim_analysis_s"] = time.perf_counter() - t0
            notes += sim_q.notes

        fit_part = None
        if fit is not None:                   # --fit LAW (issue 18): ldvkit.fit on this folder
            from ..fit.run import report_fit
            t0 = time.perf_counter()
            fit_part = report_fit(folder, fit, smap, jobs=jobs)
            timings["fit_s"] = time.perf_counter() - t0

        # figures
        t0 = time.perf_counter()
        trim_spectra(meas, sim_q)             # only the spectrum rows the figures show are kept
        tasks = early_tasks(entries, smap) + late_tasks(smap, meas, sim_map, sim_q, fit=fit_part)
        pngs = _figs.render_all(tasks, jobs=jobs, dpi=dpi, progress=progress, executor=executor)
        timings["figures_s"] = time.perf_counter() - t0

        # write
        staged = staging_dir(out_r)
        (staged / "figures").mkdir()
        for task in tasks:
            (staged / "figures" / f"{task.name}.png").write_bytes(pngs[task.name])
        options = {"compare_sim": sim_map is not None, "rescale": bool(rescale), "method": method, "jobs": jobs,
                   "dpi": dpi, "t_window": list(t_window) if isinstance(t_window, tuple) else t_window}
        command = " ".join(["ldvkit report", shlex.quote(str(folder)), "-o", shlex.quote(str(out))]
                           + ([] if sim_map is not None else ["--no-compare-sim"]) + ([] if rescale else ["--raw"])
                           + ([] if method == "hertz" else ["--method", shlex.quote(method)])
                           + ([] if not isinstance(t_window, tuple) else [f"--window={t_window[0]!r},{t_window[1]!r}"]))
        provenance = {"source_folder": str(folder.resolve()), "command": command, "ldvkit_version": __version__,
                      "created_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
                      "python": _machine(), "options": options}
        hdf5.save_map(smap, staged / "stitched.h5", provenance=provenance)
        summary = build_summary(version=__version__, shotset=shotset, processed=processed, entries=entries,
                                smap=smap, meas=meas, sim_map=sim_map, sim_q=sim_q, options=options, notes=notes,
                                provenance=provenance, window=window)
        summary["warnings"] = _warning_lines(caught)
        if fit_part is not None:
            summary["fit"] = fit_part["summary"]
            write_json(fit_part["doc"], staged / "fit.json")
        timings["total_s"] = time.perf_counter() - t_start
        summary["timings_s"] = {k: round(v, 3) for k, v in timings.items()}
        write_json(summary, staged / "summary.json")
        page = render_page(summary, tasks, pngs, experiment, shotset, smap, meas, sim_q, processed,
                           fit=None if fit_part is None else fit_part["doc"])
        (staged / "report.html").write_text(page, encoding="utf-8")
        default_permissions(staged)
        swap_in(staged, out_r)
        staged = None
    finally:
        if staged is not None:
            shutil.rmtree(staged, ignore_errors=True)
        if executor is not None:
            executor.shutdown(cancel_futures=True)
    return json_safe(summary)


def _machine():
    return f"{platform.python_implementation()} {platform.python_version()} on {platform.system()} ({os.cpu_count()} CPUs)"
